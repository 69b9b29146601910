//! `ReceiveObject` (OAC `receive(x, l, h)`, at DeliverNode): hold an open, empty
//! hand out toward the operator and close it on what they put into it. The way
//! back for an object the arm cannot reach any more: one that fell to the floor
//! (`onFloor`), which the operator picks up and hands over. The mirror of
//! [`HandOverObject`](crate::HandOverObject), on the same hand-over point.
//!
//! State machine: `Extend` (fingers open, hand to the hand-over point) → `Settle`
//! (hand still: measure the empty hand's wrist force over
//! [`HANDOVER_BASELINE_TICKS`]) → `Wait` (wrist force off it by
//! [`RECEIVE_WEIGHT_N`] for [`HANDOVER_PULL_TICKS`] = an object rests in the palm;
//! none within [`HANDOVER_WAIT_TICKS`] → `NotTakenOver`, the hand still empty,
//! and `onFloor` removed: nobody had it to hand over, so where it is is not known
//! and the search controller looks for it) →
//! `Close` (`closed-on-object` → on, `closed-empty` → `GraspMissed`) → `Withdraw`
//! → success, writing `inHand(x, h)`, `handEmpty(h)` false and removing `onFloor`,
//! `objLocation`, `onSurface` and `onTopOf`.

use spoac_ipc_schema::keys;
use spoac_ipc_schema::{ActionConfigResponse, FailureReason, GripCommand, GripState, Name, OacInstance, Value};

use crate::action::{Action, ActionContext, Status};
use crate::body::{self, ARM_SPEED_M_S, GRIP_TIMEOUT_TICKS, REACH_TIMEOUT_TICKS, Ticks};
use crate::geom::{self, Vec3};
use crate::handover::{HANDOVER_BASELINE_TICKS, HANDOVER_PULL_TICKS, HANDOVER_WAIT_TICKS, handover_points};

/// Change of the wrist force from the empty hand's that counts as an object put
/// into it (N): less than a full cup weighs, more than the sensor's noise.
pub const RECEIVE_WEIGHT_N: f32 = 1.0;

/// Where a receive is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ReceivePhase {
    /// Not started.
    #[default]
    Idle,
    /// Open hand to the hand-over point.
    Extend,
    /// Measuring the empty hand's wrist force.
    Settle,
    /// Waiting for the operator to put the object in.
    Wait,
    /// Fingers closing on it.
    Close,
    /// Hand back toward the body.
    Withdraw,
    /// Finished.
    Done,
}

/// Takes an object the operator hands over.
#[derive(Debug, Clone, Copy, Default)]
pub struct ReceiveObject {
    object: Name,
    hand: usize,
    offer: Vec3,
    withdraw: Vec3,
    force_sum: f32,
    baseline_n: f32,
    weighed: Ticks,
    phase: ReceivePhase,
    phase_ticks: Ticks,
}

impl ReceiveObject {
    /// An unstarted ReceiveObject.
    pub const fn new() -> ReceiveObject {
        ReceiveObject {
            object: Name::EMPTY,
            hand: 0,
            offer: Vec3::ZERO,
            withdraw: Vec3::ZERO,
            force_sum: 0.0,
            baseline_n: 0.0,
            weighed: Ticks(0),
            phase: ReceivePhase::Idle,
            phase_ticks: Ticks(0),
        }
    }

    /// The current phase.
    pub fn phase(&self) -> ReceivePhase {
        self.phase
    }

    fn enter(&mut self, phase: ReceivePhase) {
        self.phase = phase;
        self.phase_ticks = Ticks(0);
    }

    fn fail(&mut self, ctx: &mut ActionContext<'_>, reason: FailureReason) -> Status {
        body::hold_arm(ctx, self.hand);
        self.phase = ReceivePhase::Done;
        Status::Failed(reason)
    }

    fn write_effects(&self, ctx: &mut ActionContext<'_>) -> Result<(), FailureReason> {
        let x = self.object.as_str();
        body::write(ctx.stm, x, keys::IN_HAND, body::hand_ref(self.hand), ctx.now_ns)?;
        body::write(ctx.stm, body::hand_id(self.hand), keys::HAND_EMPTY, Value::Bool(false), ctx.now_ns)?;
        for key in [keys::ON_FLOOR, keys::OBJ_LOCATION, keys::ON_SURFACE, keys::ON_TOP_OF, keys::HANDED_OVER] {
            ctx.stm.unset(x, key);
        }
        Ok(())
    }
}

impl Action for ReceiveObject {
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
        if body::hand_busy(ctx, hand) {
            return Err(FailureReason::HandNotEmpty);
        }
        let (offer, withdraw) = handover_points(ctx, hand);
        *self = ReceiveObject { object, hand, offer, withdraw, phase: ReceivePhase::Extend, ..ReceiveObject::new() };
        Ok(())
    }

    fn tick(&mut self, ctx: &mut ActionContext<'_>) -> Status {
        let hand = self.hand;
        body::hold_base(ctx);
        body::hold_arm(ctx, body::other_hand(hand));
        body::look_at(ctx, self.offer);
        let elapsed = self.phase_ticks.bump();
        let at = body::hand_position(ctx, hand);
        let grip = body::hand_grip(ctx, hand);
        let force = body::hand_force(ctx, hand);
        match self.phase {
            ReceivePhase::Idle | ReceivePhase::Done => {
                body::hold_all(ctx);
                return Status::Failed(FailureReason::InvalidCommand);
            }
            ReceivePhase::Extend => {
                if elapsed > REACH_TIMEOUT_TICKS {
                    return self.fail(ctx, FailureReason::Timeout);
                }
                body::reach(ctx, hand, self.offer, ARM_SPEED_M_S, GripCommand::Open);
                if geom::dist(at, self.offer) <= body::REACH_TOLERANCE_M && grip == GripState::Open {
                    self.enter(ReceivePhase::Settle);
                }
            }
            ReceivePhase::Settle => {
                body::hold_arm_grip(ctx, hand, GripCommand::Open);
                self.force_sum += force;
                if elapsed >= HANDOVER_BASELINE_TICKS {
                    self.baseline_n = self.force_sum / elapsed as f32;
                    self.weighed = Ticks(0);
                    self.enter(ReceivePhase::Wait);
                }
            }
            ReceivePhase::Wait => {
                body::hold_arm_grip(ctx, hand, GripCommand::Open);
                if (force - self.baseline_n).abs() >= RECEIVE_WEIGHT_N {
                    if self.weighed.bump() >= HANDOVER_PULL_TICKS {
                        self.enter(ReceivePhase::Close);
                    }
                } else {
                    self.weighed = Ticks(0);
                }
                if self.phase == ReceivePhase::Wait && elapsed > HANDOVER_WAIT_TICKS {
                    ctx.stm.unset(self.object.as_str(), keys::ON_FLOOR);
                    return self.fail(ctx, FailureReason::NotTakenOver);
                }
            }
            ReceivePhase::Close => {
                body::hold_arm_grip(ctx, hand, GripCommand::Close);
                match grip {
                    GripState::ClosedOnObject => self.enter(ReceivePhase::Withdraw),
                    GripState::ClosedEmpty => return self.fail(ctx, FailureReason::GraspMissed),
                    GripState::Open | GripState::Moving if elapsed > GRIP_TIMEOUT_TICKS => {
                        return self.fail(ctx, FailureReason::Timeout);
                    }
                    GripState::Open | GripState::Moving => {}
                }
            }
            ReceivePhase::Withdraw => {
                if grip != GripState::ClosedOnObject {
                    return self.fail(ctx, FailureReason::ObjectSlipped);
                }
                if elapsed > REACH_TIMEOUT_TICKS {
                    return self.fail(ctx, FailureReason::Timeout);
                }
                body::reach(ctx, hand, self.withdraw, ARM_SPEED_M_S, GripCommand::Close);
                if geom::dist(at, self.withdraw) <= body::REACH_TOLERANCE_M {
                    body::hold_arm(ctx, hand);
                    self.phase = ReceivePhase::Done;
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

    fn resume(&mut self, _ctx: &mut ActionContext<'_>) {
        // Weigh afresh: what the hand felt before the pause says nothing now.
        self.weighed = Ticks(0);
        if self.phase == ReceivePhase::Settle {
            self.force_sum = 0.0;
            self.phase_ticks = Ticks(0);
        }
    }

    fn abort(&mut self, ctx: &mut ActionContext<'_>) {
        body::hold_all(ctx);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rig::{Rig, config, oac};
    use spoac_ipc_schema::RIGHT_HAND;

    fn rig_with_juice_on_the_floor() -> (Rig, usize) {
        let mut rig = Rig::kitchen().standing_at("DeliverNode");
        let juice = rig.add_object("applejuice", [1.0, 1.0, 0.1], [0.07, 0.07, 0.2]);
        rig.stm.set("applejuice", "onFloor", Value::Bool(true), 0).unwrap();
        (rig, juice)
    }

    #[test]
    fn receive_closes_on_what_the_operator_puts_into_the_open_hand() {
        let (mut rig, juice) = rig_with_juice_on_the_floor();
        rig.operator_offers = Some(juice);
        let mut receive = ReceiveObject::new();
        rig.start(&mut receive, &oac("receive", &["applejuice", "DeliverNode", "rightHand"]), &config()).unwrap();
        let (status, ticks) = rig.run(&mut receive, 2000);
        assert_eq!(status, Status::Succeeded, "after {ticks} ticks");
        assert_eq!(rig.sensors.hands[RIGHT_HAND].grip, GripState::ClosedOnObject);
        assert_eq!(rig.stm.reference("applejuice", "inHand").unwrap().as_str(), "rightHand");
        assert_eq!(rig.stm.bool("rightHand", "handEmpty"), Some(false));
        assert_eq!(rig.stm.value("applejuice", "onFloor"), None, "no longer on the floor");
        let hand = Vec3::from(rig.sensors.hands[RIGHT_HAND].position);
        assert!(geom::dist(Vec3::from(rig.objects[juice].pos), hand) < 0.05, "it follows the hand");
    }

    #[test]
    fn nobody_handing_anything_over_means_not_taken_over_and_the_hand_stays_empty() {
        let (mut rig, _) = rig_with_juice_on_the_floor();
        let mut receive = ReceiveObject::new();
        rig.start(&mut receive, &oac("receive", &["applejuice", "DeliverNode", "rightHand"]), &config()).unwrap();
        let (status, ticks) = rig.run(&mut receive, 2000);
        assert_eq!(status, Status::Failed(FailureReason::NotTakenOver));
        assert!(ticks > HANDOVER_WAIT_TICKS, "waited {ticks} ticks");
        assert_eq!(rig.stm.bool("rightHand", "handEmpty"), Some(true));
        assert_eq!(rig.stm.value("applejuice", "inHand"), None);
        assert_eq!(rig.stm.value("applejuice", "onFloor"), None, "nobody had it: not believed on the floor any more");
    }

    #[test]
    fn receive_needs_an_empty_hand_at_the_deliver_node() {
        let (mut rig, _) = rig_with_juice_on_the_floor();
        let mut receive = ReceiveObject::new();
        let elsewhere = oac("receive", &["applejuice", "Sideboard", "rightHand"]);
        assert_eq!(rig.start(&mut receive, &elsewhere, &config()), Err(FailureReason::WrongLocation));
        rig.stm.set("rightHand", "handEmpty", Value::Bool(false), 0).unwrap();
        let busy = oac("receive", &["applejuice", "DeliverNode", "rightHand"]);
        assert_eq!(rig.start(&mut receive, &busy, &config()), Err(FailureReason::HandNotEmpty));
    }
}
