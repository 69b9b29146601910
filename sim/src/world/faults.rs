//! Faults in the world: applying one now, scheduling more relative to now,
//! where a person puts an object they move, and the weak grips in force.

use rapier3d::dynamics::{JointAxis, RigidBodyType};
use rapier3d::math::{Pose, Vector};
use spoac_ipc_schema::{HAND_COUNT, Name};

use super::build::check_fault_objects;
use super::{FaultError, Holding, World, WorldError};
use crate::fault::{Fault, FaultSchedule, MAX_WEAK_GRIPS, ScheduledFault};
use crate::rng::SplitMix64;
use spoac_perception::kitchen::{DOOR_MAX_ANGLE, Surface};

impl World {
    pub(super) fn apply_due_faults(&mut self) {
        while let Some(entry) = self.faults.entries().get(self.next_fault).copied() {
            if entry.tick > self.tick {
                break;
            }
            self.next_fault += 1;
            match self.inject(entry.fault) {
                Ok(()) => self.faults_applied += 1,
                Err(_) => self.fault_errors += 1,
            }
        }
    }

    /// Applies a fault now.
    pub fn inject(&mut self, fault: Fault) -> Result<(), FaultError> {
        let hands = |hand: Option<usize>| match hand {
            Some(h) => h.min(HAND_COUNT - 1)..h.min(HAND_COUNT - 1) + 1,
            None => 0..HAND_COUNT,
        };
        match fault {
            Fault::Slip { hand } => {
                for h in hands(hand) {
                    self.slip(h);
                }
            }
            Fault::SlipAfter { hand, ticks } => {
                for h in hands(hand) {
                    self.hands[h].slip_armed = Some(ticks);
                }
            }
            Fault::CancelSlip { hand } => {
                for h in hands(hand) {
                    self.hands[h].slip_armed = None;
                    self.hands[h].slip_countdown = None;
                }
            }
            Fault::MoveObject { object, to } => {
                let i = self.object_index(object.as_str()).ok_or(FaultError::UnknownObject(object))?;
                let surface = to.surface().ok_or(FaultError::NoSurface(to))?;
                let spot = self.free_spot(i, surface).ok_or(FaultError::NoFreeSpot { object, surface })?;
                for h in 0..HAND_COUNT {
                    if self.hands[h].holding == Holding::Object(i) {
                        self.slip(h);
                    }
                }
                let record = &mut self.objects[i];
                record.handed_over = false;
                record.primary = None;
                record.holders = [false; HAND_COUNT];
                let body = &mut self.physics.bodies[record.body];
                body.set_enabled(true);
                body.set_body_type(RigidBodyType::Dynamic, true);
                body.set_position(Pose::from_translation(spot), true);
                body.set_linvel(Vector::ZERO, true);
                body.set_angvel(Vector::ZERO, true);
            }
            Fault::Hide { object } => {
                let i = self.object_index(object.as_str()).ok_or(FaultError::UnknownObject(object))?;
                self.objects[i].hidden = true;
            }
            Fault::Show { object } => {
                let i = self.object_index(object.as_str()).ok_or(FaultError::UnknownObject(object))?;
                self.objects[i].hidden = false;
            }
            Fault::BlockDoor { max_angle_rad } => {
                let max = max_angle_rad.clamp(0.0, DOOR_MAX_ANGLE);
                self.door.blocked_at = Some(max);
                self.door.target = self.door.target.min(max);
                if let Some(joint) = self.physics.impulse_joints.get_mut(self.door.joint, true) {
                    joint.data.set_limits(JointAxis::AngX, [0.0, max]);
                }
            }
            Fault::UnblockDoor => {
                self.door.blocked_at = None;
                if let Some(joint) = self.physics.impulse_joints.get_mut(self.door.joint, true) {
                    joint.data.set_limits(JointAxis::AngX, [0.0, DOOR_MAX_ANGLE]);
                }
            }
            // The parser checks the ranges; a fault built in code is clamped the same way.
            Fault::Noise { sigma_m } => self.noise = if sigma_m.is_finite() { sigma_m.max(0.0) } else { 0.0 },
            Fault::EndNoise => self.noise = self.configured_noise,
            Fault::Dropout { probability } => {
                self.dropout = if probability.is_finite() { probability.clamp(0.0, 1.0) } else { 0.0 };
            }
            Fault::EndDropout => self.dropout = self.configured_dropout,
            Fault::Confuse { probability } => {
                self.confusion = if probability.is_finite() { probability.clamp(0.0, 1.0) } else { 0.0 };
            }
            Fault::EndConfuse => self.confusion = self.configured_confusion,
            Fault::WeakGrip { hand, class, probability } => {
                if !self.objects.iter().any(|o| o.spec.class == class) {
                    return Err(FaultError::UnknownClass(class));
                }
                let probability = if probability.is_finite() { probability.clamp(0.0, 1.0) } else { 0.0 };
                self.weak_grips.set(hand, class, probability).map_err(|Full| FaultError::TooManyWeakGrips)?;
            }
            Fault::EndWeakGrip { hand, class } => self.weak_grips.end(hand, class),
        }
        Ok(())
    }

    /// The probability with which a grasp of an object of `class` by hand `h`
    /// slips under the weak grips in force now (the largest of those that apply;
    /// 0 without one).
    pub fn weak_grip(&self, h: usize, class: &str) -> f32 {
        self.weak_grips.probability(h.min(HAND_COUNT - 1), class)
    }

    /// Whether the weak grips in force let an object of `class` that hand `h`'s
    /// fingers close on now slip: a draw from the seed, the tick and the hand
    /// only, so a seed and a command sequence replay exactly and no other draw
    /// of the seed moves.
    pub(super) fn weak_grip_slips(&self, h: usize, class: &str) -> bool {
        let probability = self.weak_grips.probability(h, class);
        if probability <= 0.0 {
            return false;
        }
        let stream = self.tick.wrapping_mul(HAND_COUNT as u64).wrapping_add(h as u64);
        SplitMix64::stream(self.seed ^ WEAK_GRIP_STREAM, stream).chance(probability)
    }

    /// Schedules `faults` relative to now: an entry at tick `t` applies `t` ticks
    /// from the current tick (tick 0 = before the next step). Entries already
    /// scheduled stay. Fails, changing nothing, when an entry names an object the
    /// world does not have.
    /// Fails too, changing nothing, when the entries would need more than
    /// [`MAX_WEAK_GRIPS`] weak grips in force at once.
    pub fn schedule(&mut self, faults: &FaultSchedule) -> Result<(), WorldError> {
        check_fault_objects(
            faults,
            self.layout_name,
            |id| self.object_index(id.as_str()).is_some(),
            |class| self.objects.iter().any(|o| o.spec.class == *class),
        )?;
        let mut pending = FaultSchedule::new();
        for entry in &self.faults.entries()[self.next_fault..] {
            pending.push(entry.tick, entry.fault);
        }
        pending.merge(&faults.shifted(self.tick));
        self.weak_grips.clone().check_schedule(pending.entries())?;
        self.faults = pending;
        self.next_fault = 0;
        Ok(())
    }

    /// Detection noise σ (m) and dropout probability in force now.
    pub fn sensor_noise(&self) -> (f32, f32) {
        (self.noise, self.dropout)
    }

    /// Identity-confusion probability in force now.
    pub fn confusion(&self) -> f32 {
        self.confusion
    }

    /// A spot on `surface` for object `i`, away from the other objects.
    fn free_spot(&self, i: usize, surface: Surface) -> Option<Vector> {
        let [px, py, height] = surface.place_point();
        let size = self.objects[i].spec.size;
        let margin = size[0].max(size[1]) / 2.0 + 0.01;
        const OFFSETS: [[f32; 2]; 9] = [
            [0.0, 0.0],
            [0.15, 0.0],
            [-0.15, 0.0],
            [0.0, 0.12],
            [0.15, 0.12],
            [-0.15, 0.12],
            [0.3, 0.0],
            [-0.3, 0.0],
            [0.0, 0.24],
        ];
        OFFSETS.iter().find_map(|[ox, oy]| {
            let (x, y) = (px + ox, py + oy);
            if !surface.contains_xy(x, y, margin) {
                return None;
            }
            let clear = self.objects.iter().enumerate().all(|(j, other)| {
                if j == i || other.handed_over {
                    return true;
                }
                let p = self.physics.bodies[other.body].translation();
                ((p.x - x).powi(2) + (p.y - y).powi(2)).sqrt() > 0.1
            });
            clear.then(|| Vector::new(x, y, height + size[2] / 2.0 + 0.005))
        })
    }
}

/// Mixed into the seed for the weak-grip draws (a stream apart from the sensors').
const WEAK_GRIP_STREAM: u64 = 0x7765_616b_6772_6970;

/// One weak grip in force.
#[derive(Debug, Clone, Copy, PartialEq)]
struct WeakGrip {
    /// Which hand (`None`: either).
    hand: Option<usize>,
    class: Name,
    probability: f32,
}

/// The set of weak grips is full.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct Full;

/// The weak grips in force: at most [`MAX_WEAK_GRIPS`], one per hand (or either
/// hand) and class, in a fixed array (no allocation while stepping).
#[derive(Debug, Clone, Default)]
pub(super) struct WeakGrips {
    grips: [Option<WeakGrip>; MAX_WEAK_GRIPS],
}

impl WeakGrips {
    /// `hand` as a key: a hand index past the last is the last, as elsewhere.
    fn key(hand: Option<usize>) -> Option<usize> {
        hand.map(|h| h.min(HAND_COUNT - 1))
    }

    /// Puts a weak grip in force, replacing one of the same hand and class.
    pub(super) fn set(&mut self, hand: Option<usize>, class: Name, probability: f32) -> Result<(), Full> {
        let hand = Self::key(hand);
        let grip = WeakGrip { hand, class, probability };
        let same = self.grips.iter().position(|g| g.is_some_and(|g| g.hand == hand && g.class == class));
        let slot = same.or_else(|| self.grips.iter().position(Option::is_none)).ok_or(Full)?;
        self.grips[slot] = Some(grip);
        Ok(())
    }

    /// Ends the weak grip of exactly `hand` and `class`, if one is in force.
    pub(super) fn end(&mut self, hand: Option<usize>, class: Name) {
        let hand = Self::key(hand);
        for slot in &mut self.grips {
            if slot.is_some_and(|g| g.hand == hand && g.class == class) {
                *slot = None;
            }
        }
    }

    /// The largest probability of the weak grips that apply to hand `h` and `class`.
    pub(super) fn probability(&self, h: usize, class: &str) -> f32 {
        self.grips
            .iter()
            .flatten()
            .filter(|g| g.hand.is_none_or(|gh| gh == h) && g.class == class)
            .fold(0.0, |p, g| p.max(g.probability))
    }

    /// Applies the weak grips of `entries` in order to this set: fails on the
    /// first that would find it full.
    pub(super) fn check_schedule(mut self, entries: &[ScheduledFault]) -> Result<(), WorldError> {
        for entry in entries {
            match entry.fault {
                Fault::WeakGrip { hand, class, probability } => {
                    self.set(hand, class, probability).map_err(|Full| WorldError::TooManyWeakGrips {
                        tick: entry.tick,
                        fault: entry.fault.to_string(),
                    })?;
                }
                Fault::EndWeakGrip { hand, class } => self.end(hand, class),
                _ => {}
            }
        }
        Ok(())
    }
}
