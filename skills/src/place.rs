//! `Place` (OAC `put-down(x, l, h)`): put the object held in hand `h` on the free
//! placing area `l.surface.place`, shifted sideways toward the hand's own side by
//! [`PLACE_LATERAL_OFFSET_M`] so that the two hands' objects do not collide.
//!
//! State machine: `Carry` (hand above the place point) → `Lower` (slowly down until
//! the object's bottom is at the surface) → `Release` (fingers open) → `Retract`
//! (back and up) → success, writing `handEmpty(h)`, `objLocation(x) = l`,
//! `onSurface(x)` and removing `inHand(x)`. Not holding at start → `NotHolding`;
//! the object leaving the fingers before `Release` → `ObjectSlipped`.

use spoac_ipc_schema::keys;
use spoac_ipc_schema::{ActionConfigResponse, FailureReason, GripCommand, GripState, Name, OacInstance, Value};

use crate::action::{Action, ActionContext, Status};
use crate::body::{self, ARM_SPEED_M_S, FINE_SPEED_M_S, GRIP_TIMEOUT_TICKS, REACH_TIMEOUT_TICKS, Ticks};
use crate::geom::{self, UP, Vec3};

/// Sideways shift of the place point per hand (m): right hand to the right, left to the left.
pub const PLACE_LATERAL_OFFSET_M: f32 = 0.12;
/// Height above the final pose from which the object is lowered (m).
pub const PLACE_ABOVE_M: f32 = 0.08;
/// Gap left between the object's bottom and the surface at release (m).
pub const PLACE_CLEARANCE_M: f32 = 0.005;
/// The object is released when the hand is this close to the release pose (m).
pub const PLACE_LOWER_TOLERANCE_M: f32 = 0.005;
/// Retract back toward the body (m) and up (m) after releasing.
pub const PLACE_RETRACT_BACK_M: f32 = 0.15;
/// See [`PLACE_RETRACT_BACK_M`].
pub const PLACE_RETRACT_UP_M: f32 = 0.06;
/// Sideways spacing between place points tried in turn (m).
pub const PLACE_SPACING_M: f32 = 0.15;
/// A place point must be this far (horizontally) from every object STM knows on
/// the surface (m): the hands' objects are 7–8 cm wide.
pub const PLACE_CLEARANCE_XY_M: f32 = 0.11;
/// Sideways shifts tried, in units of [`PLACE_SPACING_M`] toward the hand's own
/// side from its default point: the default, further out, further in, further out.
pub const PLACE_SHIFTS: [f32; 4] = [0.0, 1.0, -1.0, 2.0];

/// Half height assumed for a held object the camera never measured (one the
/// robot was told it holds): that of the kitchen's cups. Released this high, a
/// smaller object drops a little; without it, the object would be pushed into
/// the surface.
pub const UNKNOWN_HALF_HEIGHT_M: f32 = 0.05;

/// Where a place is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PlacePhase {
    /// Not started.
    #[default]
    Idle,
    /// Hand above the place point.
    Carry,
    /// Lowering onto the surface.
    Lower,
    /// Fingers opening.
    Release,
    /// Hand back and up.
    Retract,
    /// Finished.
    Done,
}

/// Puts a held object down on a workspace surface.
#[derive(Debug, Clone, Copy, Default)]
pub struct Place {
    object: Name,
    location: Name,
    hand: usize,
    /// Hand pose at release.
    release_at: Vec3,
    /// Where in the hand the object sits.
    grip_offset: Vec3,
    dir: Vec3,
    phase: PlacePhase,
    phase_ticks: Ticks,
}

impl Place {
    /// An unstarted Place.
    pub const fn new() -> Place {
        Place {
            object: Name::EMPTY,
            location: Name::EMPTY,
            hand: 0,
            release_at: Vec3::ZERO,
            grip_offset: Vec3::ZERO,
            dir: Vec3::X,
            phase: PlacePhase::Idle,
            phase_ticks: Ticks(0),
        }
    }

    /// The current phase.
    pub fn phase(&self) -> PlacePhase {
        self.phase
    }

    /// Where the hand releases the object.
    pub fn release_point(&self) -> Vec3 {
        self.release_at
    }

    fn enter(&mut self, phase: PlacePhase) {
        self.phase = phase;
        self.phase_ticks = Ticks(0);
    }

    fn fail(&mut self, ctx: &mut ActionContext<'_>, reason: FailureReason) -> Status {
        body::hold_arm(ctx, self.hand);
        self.phase = PlacePhase::Done;
        Status::Failed(reason)
    }

    fn write_effects(&self, ctx: &mut ActionContext<'_>) -> Result<(), FailureReason> {
        let x = self.object.as_str();
        ctx.stm.unset(x, keys::IN_HAND);
        ctx.stm.unset(x, body::GRASP_OFFSET_KEY);
        body::write(ctx.stm, body::hand_id(self.hand), keys::HAND_EMPTY, Value::Bool(true), ctx.now_ns)?;
        body::write(ctx.stm, x, keys::OBJ_LOCATION, Value::Ref(self.location), ctx.now_ns)?;
        body::write(
            ctx.stm,
            x,
            PLACED_AT_KEY,
            Value::Vec3((self.release_at - self.grip_offset).to_array()),
            ctx.now_ns,
        )?;
        body::write(ctx.stm, x, keys::ON_SURFACE, Value::Bool(true), ctx.now_ns)
    }
}

/// Whether no other object STM places at `location` stands within
/// [`PLACE_CLEARANCE_XY_M`] of `point` (its last seen or placed position).
fn place_is_free(ctx: &ActionContext<'_>, object: &Name, location: &Name, point: Vec3) -> bool {
    ctx.stm.objects().iter().all(|other| {
        if other.id() == object || other.value(keys::OBJ_LOCATION) != Some(Value::Ref(*location)) {
            return true;
        }
        // The newer of where it was put and where it was last seen.
        let newest = match (other.get(PLACED_AT_KEY), other.get(keys::IVT_WORLD_POINT)) {
            (Some(placed), Some(seen)) => Some(if placed.stamp_ns >= seen.stamp_ns { placed } else { seen }),
            (placed, seen) => placed.or(seen),
        };
        match newest.map(|p| p.value) {
            Some(Value::Vec3(at)) => {
                let (dx, dy) = (at[0] - point[0], at[1] - point[1]);
                (dx * dx + dy * dy).sqrt() >= PLACE_CLEARANCE_XY_M
            }
            _ => true,
        }
    })
}

/// Where Place released an object (world point of its centre), until IVT sees it.
pub const PLACED_AT_KEY: &str = "place.point";

impl Action for Place {
    fn start(
        &mut self,
        oac: &OacInstance,
        _config: &ActionConfigResponse,
        ctx: &mut ActionContext<'_>,
    ) -> Result<(), FailureReason> {
        let [object, location, hand] = body::params::<3>(oac)?;
        let hand = body::require_hand(&hand)?;
        body::require_object(ctx.stm, &object)?;
        body::require_object(ctx.stm, &location)?;
        body::require_robot_at(ctx.stm, &location)?;
        let believed = ctx.stm.reference(object.as_str(), keys::IN_HAND);
        if believed.is_none_or(|h| body::hand_index(&h) != Some(hand))
            || body::hand_grip(ctx, hand) != GripState::ClosedOnObject
        {
            return Err(FailureReason::NotHolding);
        }
        let place =
            ctx.stm.vec3(location.as_str(), keys::SURFACE_PLACE).map(Vec3::from).ok_or(FailureReason::WrongLocation)?;
        let surface_z = ctx.stm.float(location.as_str(), keys::SURFACE_HEIGHT).map_or(place.z, |h| h as f32);
        // Where in the hand the object sits (the camera does not see it there).
        let grip_offset = ctx.stm.vec3(object.as_str(), body::GRASP_OFFSET_KEY).map_or(Vec3::ZERO, Vec3::from);
        let half_height = ctx.stm.vec3(object.as_str(), keys::IVT_SIZE).map_or(UNKNOWN_HALF_HEIGHT_M, |s| s[2] * 0.5);
        let dir = body::direction_from_base(ctx, place);
        let side = if hand == spoac_ipc_schema::LEFT_HAND { -1.0 } else { 1.0 };
        let object_goal = Vec3::new(place.x, place.y, surface_z + half_height + PLACE_CLEARANCE_M);
        let default_goal = object_goal + geom::right_of(dir) * (side * PLACE_LATERAL_OFFSET_M);
        // Not onto something already standing there (an object put down before).
        let object_goal = PLACE_SHIFTS
            .iter()
            .map(|k| default_goal + geom::right_of(dir) * (side * k * PLACE_SPACING_M))
            .find(|candidate| place_is_free(ctx, &object, &location, *candidate))
            .unwrap_or(default_goal);
        *self = Place {
            object,
            location,
            hand,
            release_at: object_goal + grip_offset,
            grip_offset,
            dir,
            phase: PlacePhase::Carry,
            ..Place::new()
        };
        Ok(())
    }

    fn tick(&mut self, ctx: &mut ActionContext<'_>) -> Status {
        let hand = self.hand;
        body::hold_base(ctx);
        body::hold_arm(ctx, body::other_hand(hand));
        body::look_at(ctx, self.release_at);
        let elapsed = self.phase_ticks.bump();
        let at = body::hand_position(ctx, hand);
        let grip = body::hand_grip(ctx, hand);
        if matches!(self.phase, PlacePhase::Carry | PlacePhase::Lower) && grip != GripState::ClosedOnObject {
            return self.fail(ctx, FailureReason::ObjectSlipped);
        }
        let timeout = if self.phase == PlacePhase::Release { GRIP_TIMEOUT_TICKS } else { REACH_TIMEOUT_TICKS };
        if elapsed > timeout {
            return self.fail(ctx, FailureReason::Timeout);
        }
        match self.phase {
            PlacePhase::Idle | PlacePhase::Done => {
                body::hold_all(ctx);
                return Status::Failed(FailureReason::InvalidCommand);
            }
            PlacePhase::Carry => {
                let goal = self.release_at + UP * PLACE_ABOVE_M;
                body::reach(ctx, hand, goal, ARM_SPEED_M_S, GripCommand::Close);
                if geom::dist(at, goal) <= body::REACH_TOLERANCE_M {
                    self.enter(PlacePhase::Lower);
                }
            }
            PlacePhase::Lower => {
                body::reach(ctx, hand, self.release_at, FINE_SPEED_M_S, GripCommand::Close);
                if geom::dist(at, self.release_at) <= PLACE_LOWER_TOLERANCE_M {
                    self.enter(PlacePhase::Release);
                }
            }
            PlacePhase::Release => {
                body::hold_arm_grip(ctx, hand, GripCommand::Open);
                if grip == GripState::Open {
                    self.enter(PlacePhase::Retract);
                }
            }
            PlacePhase::Retract => {
                let back = self.release_at + self.dir * -PLACE_RETRACT_BACK_M;
                let goal = back + UP * PLACE_RETRACT_UP_M;
                body::reach(ctx, hand, goal, ARM_SPEED_M_S, GripCommand::Open);
                if geom::dist(at, goal) <= body::REACH_TOLERANCE_M {
                    body::hold_arm(ctx, hand);
                    self.phase = PlacePhase::Done;
                    return match self.write_effects(ctx) {
                        Ok(()) => Status::Succeeded,
                        Err(reason) => Status::Failed(reason),
                    };
                }
            }
        }
        Status::Running
    }

    fn pause(&mut self, ctx: &mut ActionContext<'_>) {
        body::hold_all(ctx);
    }

    fn abort(&mut self, ctx: &mut ActionContext<'_>) {
        body::hold_all(ctx);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rig::{Rig, STOVE_PLACE, config, oac};
    use spoac_ipc_schema::{LEFT_HAND, RIGHT_HAND};

    fn rig_holding(hand: usize) -> (Rig, usize) {
        let mut rig = Rig::kitchen();
        let cup = rig.add_object("cup1", [0.0; 3], [0.08, 0.08, 0.10]);
        rig.give(cup, hand);
        (rig, cup)
    }

    #[test]
    fn place_puts_the_cup_on_the_surface_beside_the_place_point_and_lets_go() {
        let (mut rig, cup) = rig_holding(RIGHT_HAND);
        let mut place = Place::new();
        rig.start(&mut place, &oac("put-down", &["cup1", "Stove", "rightHand"]), &config()).unwrap();
        let (status, ticks) = rig.run(&mut place, 2000);
        assert_eq!(status, Status::Succeeded, "after {ticks} ticks");
        let at = rig.objects[cup].pos;
        assert!((at[2] - (0.9 + 0.05)).abs() < 0.01, "standing on the stove: {at:?}");
        assert!((at[1] + PLACE_LATERAL_OFFSET_M).abs() < 0.01, "right of the place point: {at:?}");
        assert!((at[0] - STOVE_PLACE[0]).abs() < 0.01);
        assert_eq!(rig.sensors.hands[RIGHT_HAND].grip, GripState::Open);
        assert_eq!(rig.stm.value("cup1", "inHand"), None);
        assert_eq!(rig.stm.bool("rightHand", "handEmpty"), Some(true));
        assert_eq!(rig.stm.reference("cup1", "objLocation").unwrap().as_str(), "Stove");
        assert_eq!(rig.stm.bool("cup1", "onSurface"), Some(true));
        assert!(geom::dist(rig.sensors.hands[RIGHT_HAND].position, at) > 0.1, "hand retracted");
    }

    #[test]
    fn the_two_hands_place_on_opposite_sides() {
        let (mut rig, _) = rig_holding(LEFT_HAND);
        let mut left = Place::new();
        rig.start(&mut left, &oac("put-down", &["cup1", "Stove", "leftHand"]), &config()).unwrap();
        let (mut rig2, _) = rig_holding(RIGHT_HAND);
        let mut right = Place::new();
        rig2.start(&mut right, &oac("put-down", &["cup1", "Stove", "rightHand"]), &config()).unwrap();
        let gap = geom::dist(left.release_point(), right.release_point());
        assert!((gap - 2.0 * PLACE_LATERAL_OFFSET_M).abs() < 1e-3, "{gap}");
        assert_eq!(rig.run(&mut left, 2000).0, Status::Succeeded);
    }

    #[test]
    fn placing_without_holding_is_refused_with_not_holding() {
        let (mut rig, _) = rig_holding(RIGHT_HAND);
        let mut place = Place::new();
        let wrong_hand = oac("put-down", &["cup1", "Stove", "leftHand"]);
        assert_eq!(rig.start(&mut place, &wrong_hand, &config()), Err(FailureReason::NotHolding));
        // Believed in hand, but the fingers are empty (it slipped unnoticed).
        rig.slip_at_tick = Some(rig.tick + 1);
        rig.step();
        let believed = oac("put-down", &["cup1", "Stove", "rightHand"]);
        assert_eq!(rig.start(&mut place, &believed, &config()), Err(FailureReason::NotHolding));
    }

    #[test]
    fn a_slip_while_carrying_fails_with_object_slipped_and_writes_nothing() {
        let (mut rig, _) = rig_holding(RIGHT_HAND);
        let mut place = Place::new();
        rig.start(&mut place, &oac("put-down", &["cup1", "Stove", "rightHand"]), &config()).unwrap();
        rig.slip_at_tick = Some(rig.tick + 10);
        assert_eq!(rig.run(&mut place, 2000).0, Status::Failed(FailureReason::ObjectSlipped));
        assert_eq!(rig.stm.reference("cup1", "inHand").unwrap().as_str(), "rightHand", "belief untouched");
        assert_eq!(rig.stm.value("cup1", "objLocation"), None);
    }

    #[test]
    fn a_workspace_without_a_surface_is_the_wrong_location() {
        let (mut rig, _) = rig_holding(RIGHT_HAND);
        rig.stm.unset("Stove", "surface.place");
        let mut place = Place::new();
        let oac = oac("put-down", &["cup1", "Stove", "rightHand"]);
        assert_eq!(rig.start(&mut place, &oac, &config()), Err(FailureReason::WrongLocation));
    }
}
