//! `PassObject` (OAC `pass-object(x, h1, h2)`): pass the object held in `h1` to
//! `h2` in front of the body.
//!
//! State machine: `Meet` (giving hand carries the object to the meeting point
//! [`PASS_REACH_M`] in front of the base; receiving hand opens and waits beside it)
//! → `Receive` (receiving hand onto the object from its own side) → `Close`
//! (receiving hand closes: `closed-on-object` → on, `closed-empty` → `GraspMissed`)
//! → `Release` (giving hand opens) → `Withdraw` (giving hand moves away; the
//! receiver must still hold, else `ObjectSlipped`) → success, writing
//! `inHand(x) = h2`, `handEmpty(h1)`, `handEmpty(h2)` = false.

use spoac_ipc_schema::keys;
use spoac_ipc_schema::{ActionConfigResponse, FailureReason, GripCommand, GripState, Name, OacInstance, Value};

use crate::action::{Action, ActionContext, Status};
use crate::body::{self, ARM_SPEED_M_S, FINE_SPEED_M_S, GRIP_TIMEOUT_TICKS, REACH_TIMEOUT_TICKS, Ticks};
use crate::geom::{self, Vec3};

/// Meeting point distance in front of the base (m).
pub const PASS_REACH_M: f32 = 0.40;
/// Meeting point height above the floor (m).
pub const PASS_HEIGHT_M: f32 = 1.0;
/// Receiving hand waits this far to its own side of the object (m).
pub const PASS_WAIT_SIDE_M: f32 = 0.12;
/// Receiving hand grips this far to its own side of the object centre (m).
pub const PASS_GRIP_SIDE_M: f32 = 0.02;
/// Giving hand withdraws this far to its own side (m).
pub const PASS_WITHDRAW_M: f32 = 0.15;

/// Where a pass is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PassPhase {
    /// Not started.
    #[default]
    Idle,
    /// Both hands to the meeting point.
    Meet,
    /// Receiving hand onto the object.
    Receive,
    /// Receiving hand closing.
    Close,
    /// Giving hand opening.
    Release,
    /// Giving hand away.
    Withdraw,
    /// Finished.
    Done,
}

/// Passes an object from one hand to the other.
#[derive(Debug, Clone, Copy, Default)]
pub struct PassObject {
    object: Name,
    giver: usize,
    receiver: usize,
    meet: Vec3,
    /// The giver's side (toward its own shoulder).
    giver_side: Vec3,
    withdraw: Vec3,
    /// Receiving hand tool point minus object centre when it closed.
    receiver_offset: Vec3,
    phase: PassPhase,
    phase_ticks: Ticks,
}

impl PassObject {
    /// An unstarted PassObject.
    pub const fn new() -> PassObject {
        PassObject {
            object: Name::EMPTY,
            giver: 0,
            receiver: 1,
            meet: Vec3::ZERO,
            giver_side: Vec3::ZERO,
            withdraw: Vec3::ZERO,
            receiver_offset: Vec3::ZERO,
            phase: PassPhase::Idle,
            phase_ticks: Ticks(0),
        }
    }

    /// The current phase.
    pub fn phase(&self) -> PassPhase {
        self.phase
    }

    fn enter(&mut self, phase: PassPhase) {
        self.phase = phase;
        self.phase_ticks = Ticks(0);
    }

    fn fail(&mut self, ctx: &mut ActionContext<'_>, reason: FailureReason) -> Status {
        body::hold_arm(ctx, self.giver);
        body::hold_arm(ctx, self.receiver);
        self.phase = PassPhase::Done;
        Status::Failed(reason)
    }

    /// The object's centre, from the giving hand and where that hand holds it.
    fn object_point(&self, ctx: &ActionContext<'_>) -> Vec3 {
        body::held_object_centre(ctx, self.object.as_str(), self.giver)
    }

    fn write_effects(&self, ctx: &mut ActionContext<'_>) -> Result<(), FailureReason> {
        let now = ctx.now_ns;
        let x = self.object.as_str();
        body::write(ctx.stm, x, keys::IN_HAND, body::hand_ref(self.receiver), now)?;
        body::write(ctx.stm, x, body::GRASP_OFFSET_KEY, Value::Vec3(self.receiver_offset.to_array()), now)?;
        body::write(ctx.stm, body::hand_id(self.giver), keys::HAND_EMPTY, Value::Bool(true), now)?;
        body::write(ctx.stm, body::hand_id(self.receiver), keys::HAND_EMPTY, Value::Bool(false), now)
    }
}

impl Action for PassObject {
    fn start(
        &mut self,
        oac: &OacInstance,
        _config: &ActionConfigResponse,
        ctx: &mut ActionContext<'_>,
    ) -> Result<(), FailureReason> {
        let [object, giver, receiver] = body::params::<3>(oac)?;
        let giver = body::require_hand(&giver)?;
        let receiver = body::require_hand(&receiver)?;
        body::require_object(ctx.stm, &object)?;
        let believed = ctx.stm.reference(object.as_str(), keys::IN_HAND);
        if believed.is_none_or(|h| body::hand_index(&h) != Some(giver))
            || body::hand_grip(ctx, giver) != GripState::ClosedOnObject
        {
            return Err(FailureReason::NotHolding);
        }
        if giver == receiver || body::hand_busy(ctx, receiver) {
            return Err(FailureReason::HandNotEmpty);
        }
        let pose = body::base_pose(ctx);
        let forward = geom::heading_dir(pose[2]);
        let right = geom::right_of(forward);
        let giver_side = if giver == spoac_ipc_schema::LEFT_HAND { -right } else { right };
        let meet = Vec3::new(pose[0], pose[1], PASS_HEIGHT_M) + forward * PASS_REACH_M;
        *self = PassObject {
            object,
            giver,
            receiver,
            meet,
            giver_side,
            withdraw: meet + giver_side * PASS_WITHDRAW_M,
            phase: PassPhase::Meet,
            ..PassObject::new()
        };
        Ok(())
    }

    fn tick(&mut self, ctx: &mut ActionContext<'_>) -> Status {
        body::hold_base(ctx);
        body::look_at(ctx, self.meet);
        let elapsed = self.phase_ticks.bump();
        let (giver, receiver) = (self.giver, self.receiver);
        let giver_at = body::hand_position(ctx, giver);
        let receiver_at = body::hand_position(ctx, receiver);
        let giver_grip = body::hand_grip(ctx, giver);
        let receiver_grip = body::hand_grip(ctx, receiver);
        // The receiver comes from the side opposite the giver's.
        let receiver_side = -self.giver_side;
        let timeout = if matches!(self.phase, PassPhase::Close | PassPhase::Release) {
            GRIP_TIMEOUT_TICKS
        } else {
            REACH_TIMEOUT_TICKS
        };
        if elapsed > timeout {
            return self.fail(ctx, FailureReason::Timeout);
        }
        if matches!(self.phase, PassPhase::Meet | PassPhase::Receive | PassPhase::Close)
            && giver_grip != GripState::ClosedOnObject
        {
            return self.fail(ctx, FailureReason::ObjectSlipped);
        }
        match self.phase {
            PassPhase::Idle | PassPhase::Done => {
                body::hold_all(ctx);
                return Status::Failed(FailureReason::InvalidCommand);
            }
            PassPhase::Meet => {
                let wait = self.meet + receiver_side * PASS_WAIT_SIDE_M;
                body::reach(ctx, giver, self.meet, ARM_SPEED_M_S, GripCommand::Close);
                body::reach(ctx, receiver, wait, ARM_SPEED_M_S, GripCommand::Open);
                if geom::dist(giver_at, self.meet) <= body::REACH_TOLERANCE_M
                    && geom::dist(receiver_at, wait) <= body::REACH_TOLERANCE_M
                    && receiver_grip == GripState::Open
                {
                    self.enter(PassPhase::Receive);
                }
            }
            PassPhase::Receive => {
                let goal = self.object_point(ctx) + receiver_side * PASS_GRIP_SIDE_M;
                body::hold_arm_grip(ctx, giver, GripCommand::Close);
                body::reach(ctx, receiver, goal, FINE_SPEED_M_S, GripCommand::Open);
                if geom::dist(receiver_at, goal) <= body::REACH_TOLERANCE_M * 0.75 {
                    self.enter(PassPhase::Close);
                }
            }
            PassPhase::Close => {
                body::hold_arm_grip(ctx, giver, GripCommand::Close);
                body::hold_arm_grip(ctx, receiver, GripCommand::Close);
                match receiver_grip {
                    GripState::ClosedOnObject => {
                        self.receiver_offset = receiver_at - self.object_point(ctx);
                        self.enter(PassPhase::Release);
                    }
                    GripState::ClosedEmpty => return self.fail(ctx, FailureReason::GraspMissed),
                    GripState::Open | GripState::Moving => {}
                }
            }
            PassPhase::Release | PassPhase::Withdraw => {
                if receiver_grip != GripState::ClosedOnObject {
                    return self.fail(ctx, FailureReason::ObjectSlipped);
                }
                body::hold_arm_grip(ctx, receiver, GripCommand::Close);
                if self.phase == PassPhase::Release {
                    body::hold_arm_grip(ctx, giver, GripCommand::Open);
                    if giver_grip == GripState::Open {
                        self.enter(PassPhase::Withdraw);
                    }
                } else {
                    body::reach(ctx, giver, self.withdraw, ARM_SPEED_M_S, GripCommand::Open);
                    if geom::dist(giver_at, self.withdraw) <= body::REACH_TOLERANCE_M {
                        body::hold_arm(ctx, giver);
                        self.phase = PassPhase::Done;
                        return match self.write_effects(ctx) {
                            Ok(()) => Status::Succeeded,
                            Err(reason) => Status::Failed(reason),
                        };
                    }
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
    use crate::rig::{Held, Rig, config, oac};
    use spoac_ipc_schema::{LEFT_HAND, RIGHT_HAND};

    fn rig_holding_right() -> (Rig, usize) {
        let mut rig = Rig::kitchen();
        let juice = rig.add_object("applejuice", [0.0; 3], [0.07, 0.07, 0.2]);
        rig.give(juice, RIGHT_HAND);
        (rig, juice)
    }

    #[test]
    fn pass_moves_the_object_to_the_other_hand_in_front_of_the_body() {
        let (mut rig, juice) = rig_holding_right();
        let mut pass = PassObject::new();
        rig.start(&mut pass, &oac("pass-object", &["applejuice", "rightHand", "leftHand"]), &config()).unwrap();
        let (status, ticks) = rig.run(&mut pass, 2000);
        assert_eq!(status, Status::Succeeded, "after {ticks} ticks");
        assert!(matches!(rig.held[LEFT_HAND], Some(Held::Object(i, _)) if i == juice));
        assert_eq!(rig.held[RIGHT_HAND], None);
        assert_eq!(rig.sensors.hands[RIGHT_HAND].grip, GripState::Open);
        assert_eq!(rig.stm.reference("applejuice", "inHand").unwrap().as_str(), "leftHand");
        assert_eq!(rig.stm.bool("rightHand", "handEmpty"), Some(true));
        assert_eq!(rig.stm.bool("leftHand", "handEmpty"), Some(false));
        let at = rig.objects[juice].pos;
        assert!(geom::dist_xy(at, [PASS_REACH_M, 0.0, 0.0]) < 0.1, "passed in front of the body: {at:?}");
    }

    #[test]
    fn pass_needs_the_object_in_the_giving_hand_and_a_free_receiving_hand() {
        let (mut rig, _) = rig_holding_right();
        let mut pass = PassObject::new();
        let backwards = oac("pass-object", &["applejuice", "leftHand", "rightHand"]);
        assert_eq!(rig.start(&mut pass, &backwards, &config()), Err(FailureReason::NotHolding));
        let same = oac("pass-object", &["applejuice", "rightHand", "rightHand"]);
        assert_eq!(rig.start(&mut pass, &same, &config()), Err(FailureReason::HandNotEmpty));
        let cup = rig.add_object("cup1", [0.0; 3], [0.08, 0.08, 0.1]);
        rig.give(cup, LEFT_HAND);
        let full = oac("pass-object", &["applejuice", "rightHand", "leftHand"]);
        assert_eq!(rig.start(&mut pass, &full, &config()), Err(FailureReason::HandNotEmpty));
    }

    #[test]
    fn a_slip_before_the_receiver_holds_fails_with_object_slipped() {
        let (mut rig, _) = rig_holding_right();
        let mut pass = PassObject::new();
        rig.start(&mut pass, &oac("pass-object", &["applejuice", "rightHand", "leftHand"]), &config()).unwrap();
        rig.slip_at_tick = Some(rig.tick + 20);
        assert_eq!(rig.run(&mut pass, 2000).0, Status::Failed(FailureReason::ObjectSlipped));
        assert_eq!(rig.stm.reference("applejuice", "inHand").unwrap().as_str(), "rightHand");
    }

    #[test]
    fn a_receiver_that_closes_beside_the_object_fails_with_grasp_missed() {
        let (mut rig, _) = rig_holding_right();
        // The believed grip is 10 cm off: the receiver reaches where the object is not.
        rig.stm.set("applejuice", "grasp.offset", Value::Vec3([0.0, 0.0, 0.10]), 0).unwrap();
        let mut pass = PassObject::new();
        rig.start(&mut pass, &oac("pass-object", &["applejuice", "rightHand", "leftHand"]), &config()).unwrap();
        assert_eq!(rig.run(&mut pass, 2000).0, Status::Failed(FailureReason::GraspMissed));
        assert_eq!(rig.sensors.hands[RIGHT_HAND].grip, GripState::ClosedOnObject, "the giver still holds it");
    }
}
