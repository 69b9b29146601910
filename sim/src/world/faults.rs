//! Faults in the world: applying one now, scheduling more relative to now, and
//! where a person puts an object they move.

use rapier3d::dynamics::{JointAxis, RigidBodyType};
use rapier3d::math::{Pose, Vector};
use spoac_ipc_schema::HAND_COUNT;

use super::build::check_fault_objects;
use super::{FaultError, Holding, World, WorldError};
use crate::fault::{Fault, FaultSchedule};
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
        }
        Ok(())
    }

    /// Schedules `faults` relative to now: an entry at tick `t` applies `t` ticks
    /// from the current tick (tick 0 = before the next step). Entries already
    /// scheduled stay. Fails, changing nothing, when an entry names an object the
    /// world does not have.
    pub fn schedule(&mut self, faults: &FaultSchedule) -> Result<(), WorldError> {
        check_fault_objects(faults, self.layout_name, |id| self.object_index(id.as_str()).is_some())?;
        let mut pending = FaultSchedule::new();
        for entry in &self.faults.entries()[self.next_fault..] {
            pending.push(entry.tick, entry.fault);
        }
        pending.merge(&faults.shifted(self.tick));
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
