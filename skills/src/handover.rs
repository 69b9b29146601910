//! `HandOverObject` (OAC `hand-over(x, l, h)`, at DeliverNode): hold the object out
//! toward the operator and let go when the operator pulls (thesis 5.2: the
//! HandOverSkill measures wrist forces).
//!
//! State machine: `Settle` (arm still: measure the resting wrist force, the
//! object's weight, over [`HANDOVER_BASELINE_TICKS`], before anyone can touch it) →
//! `Extend` (hand to the hand-over point [`HANDOVER_REACH_M`] in front of the base)
//! → `Wait` (wrist force off the resting force by [`HANDOVER_PULL_N`] for
//! [`HANDOVER_PULL_TICKS`] = the operator pulls;
//! none within [`HANDOVER_WAIT_TICKS`] → `NotTakenOver`, still holding) → `Release`
//! (fingers open) → `Withdraw` → success, writing `handedOver(x)`,
//! `handEmpty(h)` and removing `inHand(x)`.

use spoac_ipc_schema::keys;
use spoac_ipc_schema::{ActionConfigResponse, FailureReason, GripCommand, GripState, Name, OacInstance, Value};

use crate::action::{Action, ActionContext, Status};
use crate::body::{self, ARM_SPEED_M_S, GRIP_TIMEOUT_TICKS, REACH_TIMEOUT_TICKS, TICK_HZ, Ticks};
use crate::geom::{self, Vec3};

/// Hand-over point distance in front of the base (m).
pub const HANDOVER_REACH_M: f32 = 0.55;
/// Hand-over point height above the floor (m).
pub const HANDOVER_HEIGHT_M: f32 = 1.1;
/// Hand-over point shift toward the hand's own side (m).
pub const HANDOVER_SIDE_M: f32 = 0.15;
/// Change of the wrist force from the resting force that counts as a pull (N).
pub const HANDOVER_PULL_N: f32 = 4.0;
/// Consecutive ticks of pull before letting go.
pub const HANDOVER_PULL_TICKS: u32 = 3;
/// Ticks over which the resting wrist force is averaged.
pub const HANDOVER_BASELINE_TICKS: u32 = 10;
/// Ticks to wait for the operator (20 s).
pub const HANDOVER_WAIT_TICKS: u32 = 20 * TICK_HZ;
/// Withdraw distance toward the body after letting go (m).
pub const HANDOVER_WITHDRAW_M: f32 = 0.25;

/// The hand-over point of `hand` ([`HANDOVER_REACH_M`] in front of the base at
/// [`HANDOVER_HEIGHT_M`], [`HANDOVER_SIDE_M`] toward the hand's own side) and the
/// point [`HANDOVER_WITHDRAW_M`] back toward the body the hand withdraws to:
/// where the operator takes an object from the robot or gives one to it.
pub(crate) fn handover_points(ctx: &ActionContext<'_>, hand: usize) -> (Vec3, Vec3) {
    let pose = body::base_pose(ctx);
    let forward = geom::heading_dir(pose[2]);
    let right = geom::right_of(forward);
    let side = if hand == spoac_ipc_schema::LEFT_HAND { -1.0 } else { 1.0 };
    let front = Vec3::new(pose[0], pose[1], HANDOVER_HEIGHT_M) + forward * HANDOVER_REACH_M;
    let offer = front + right * (side * HANDOVER_SIDE_M);
    (offer, offer + forward * -HANDOVER_WITHDRAW_M)
}

/// Where a hand-over is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum HandOverPhase {
    /// Not started.
    #[default]
    Idle,
    /// Measuring the resting wrist force.
    Settle,
    /// Holding the object out.
    Extend,
    /// Waiting for the operator's pull.
    Wait,
    /// Fingers opening.
    Release,
    /// Hand back toward the body.
    Withdraw,
    /// Finished.
    Done,
}

/// Hands a held object to the operator.
#[derive(Debug, Clone, Copy, Default)]
pub struct HandOverObject {
    object: Name,
    hand: usize,
    offer: Vec3,
    withdraw: Vec3,
    force_sum: f32,
    baseline_n: f32,
    pulled: Ticks,
    phase: HandOverPhase,
    phase_ticks: Ticks,
}

impl HandOverObject {
    /// An unstarted HandOverObject.
    pub const fn new() -> HandOverObject {
        HandOverObject {
            object: Name::EMPTY,
            hand: 0,
            offer: Vec3::ZERO,
            withdraw: Vec3::ZERO,
            force_sum: 0.0,
            baseline_n: 0.0,
            pulled: Ticks(0),
            phase: HandOverPhase::Idle,
            phase_ticks: Ticks(0),
        }
    }

    /// The current phase.
    pub fn phase(&self) -> HandOverPhase {
        self.phase
    }

    /// The resting wrist force measured before waiting (N).
    pub fn baseline_n(&self) -> f32 {
        self.baseline_n
    }

    fn enter(&mut self, phase: HandOverPhase) {
        self.phase = phase;
        self.phase_ticks = Ticks(0);
    }

    fn fail(&mut self, ctx: &mut ActionContext<'_>, reason: FailureReason) -> Status {
        body::hold_arm(ctx, self.hand);
        self.phase = HandOverPhase::Done;
        Status::Failed(reason)
    }

    fn write_effects(&self, ctx: &mut ActionContext<'_>) -> Result<(), FailureReason> {
        let x = self.object.as_str();
        body::write(ctx.stm, x, keys::HANDED_OVER, Value::Bool(true), ctx.now_ns)?;
        ctx.stm.unset(x, keys::IN_HAND);
        ctx.stm.unset(x, body::GRASP_OFFSET_KEY);
        body::write(ctx.stm, body::hand_id(self.hand), keys::HAND_EMPTY, Value::Bool(true), ctx.now_ns)
    }
}

impl Action for HandOverObject {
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
        let (offer, withdraw) = handover_points(ctx, hand);
        *self = HandOverObject { object, hand, offer, withdraw, phase: HandOverPhase::Settle, ..HandOverObject::new() };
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
        if matches!(self.phase, HandOverPhase::Extend | HandOverPhase::Settle) && grip != GripState::ClosedOnObject {
            return self.fail(ctx, FailureReason::ObjectSlipped);
        }
        match self.phase {
            HandOverPhase::Idle | HandOverPhase::Done => {
                body::hold_all(ctx);
                return Status::Failed(FailureReason::InvalidCommand);
            }
            HandOverPhase::Settle => {
                body::hold_arm_grip(ctx, hand, GripCommand::Close);
                self.force_sum += force;
                if elapsed >= HANDOVER_BASELINE_TICKS {
                    self.baseline_n = self.force_sum / elapsed as f32;
                    self.enter(HandOverPhase::Extend);
                }
            }
            HandOverPhase::Extend => {
                if elapsed > REACH_TIMEOUT_TICKS {
                    return self.fail(ctx, FailureReason::Timeout);
                }
                body::reach(ctx, hand, self.offer, ARM_SPEED_M_S, GripCommand::Close);
                if geom::dist(at, self.offer) <= body::REACH_TOLERANCE_M {
                    self.pulled = Ticks(0);
                    self.enter(HandOverPhase::Wait);
                }
            }
            HandOverPhase::Wait => {
                body::hold_arm_grip(ctx, hand, GripCommand::Close);
                if grip == GripState::ClosedEmpty || grip == GripState::Open {
                    // Gone without a pull that we felt: taken or dropped, we cannot tell.
                    return self.fail(ctx, FailureReason::ObjectSlipped);
                }
                if (force - self.baseline_n).abs() >= HANDOVER_PULL_N {
                    if self.pulled.bump() >= HANDOVER_PULL_TICKS {
                        self.enter(HandOverPhase::Release);
                    }
                } else {
                    self.pulled = Ticks(0);
                }
                if self.phase == HandOverPhase::Wait && elapsed > HANDOVER_WAIT_TICKS {
                    return self.fail(ctx, FailureReason::NotTakenOver);
                }
            }
            HandOverPhase::Release => {
                if elapsed > GRIP_TIMEOUT_TICKS {
                    return self.fail(ctx, FailureReason::Timeout);
                }
                body::hold_arm_grip(ctx, hand, GripCommand::Open);
                if grip == GripState::Open {
                    self.enter(HandOverPhase::Withdraw);
                }
            }
            HandOverPhase::Withdraw => {
                if elapsed > REACH_TIMEOUT_TICKS {
                    return self.fail(ctx, FailureReason::Timeout);
                }
                body::reach(ctx, hand, self.withdraw, ARM_SPEED_M_S, GripCommand::Open);
                if geom::dist(at, self.withdraw) <= body::REACH_TOLERANCE_M {
                    body::hold_arm(ctx, hand);
                    self.phase = HandOverPhase::Done;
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
        // Count the pull afresh: a pull before the pause is not one now.
        self.pulled = Ticks(0);
        if self.phase == HandOverPhase::Settle {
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

    fn rig_at_deliver_node() -> (Rig, usize) {
        let mut rig = Rig::kitchen().standing_at("DeliverNode");
        let cup = rig.add_object("cup1", [0.0; 3], [0.08, 0.08, 0.1]);
        rig.give(cup, RIGHT_HAND);
        (rig, cup)
    }

    #[test]
    fn hand_over_lets_go_when_the_operator_pulls() {
        let (mut rig, cup) = rig_at_deliver_node();
        rig.operator_pulls_after = Some(15);
        let mut hand_over = HandOverObject::new();
        rig.start(&mut hand_over, &oac("hand-over", &["cup1", "DeliverNode", "rightHand"]), &config()).unwrap();
        let (status, ticks) = rig.run(&mut hand_over, 2000);
        assert_eq!(status, Status::Succeeded, "after {ticks} ticks");
        assert!((hand_over.baseline_n() - crate::rig::OBJECT_WEIGHT_N).abs() < 0.01, "weight measured first");
        assert!(rig.objects[cup].taken, "the operator has it");
        assert_eq!(rig.stm.bool("cup1", "handedOver"), Some(true));
        assert_eq!(rig.stm.value("cup1", "inHand"), None);
        assert_eq!(rig.stm.bool("rightHand", "handEmpty"), Some(true));
    }

    #[test]
    fn an_operator_who_does_not_pull_means_not_taken_over_and_the_robot_keeps_the_object() {
        let (mut rig, _) = rig_at_deliver_node();
        let mut hand_over = HandOverObject::new();
        rig.start(&mut hand_over, &oac("hand-over", &["cup1", "DeliverNode", "rightHand"]), &config()).unwrap();
        let (status, ticks) = rig.run(&mut hand_over, 2000);
        assert_eq!(status, Status::Failed(FailureReason::NotTakenOver));
        assert!(ticks > HANDOVER_WAIT_TICKS, "waited {ticks} ticks");
        assert_eq!(rig.sensors.hands[RIGHT_HAND].grip, GripState::ClosedOnObject);
        assert_eq!(rig.stm.value("cup1", "handedOver"), None);
    }

    #[test]
    fn hand_over_needs_the_object_in_that_hand_at_the_deliver_node() {
        let (mut rig, _) = rig_at_deliver_node();
        let mut hand_over = HandOverObject::new();
        let left = oac("hand-over", &["cup1", "DeliverNode", "leftHand"]);
        assert_eq!(rig.start(&mut hand_over, &left, &config()), Err(FailureReason::NotHolding));
        let elsewhere = oac("hand-over", &["cup1", "Sideboard", "rightHand"]);
        assert_eq!(rig.start(&mut hand_over, &elsewhere, &config()), Err(FailureReason::WrongLocation));
    }

    #[test]
    fn a_pull_during_a_pause_does_not_count_after_resume() {
        let (mut rig, _) = rig_at_deliver_node();
        let mut hand_over = HandOverObject::new();
        rig.start(&mut hand_over, &oac("hand-over", &["cup1", "DeliverNode", "rightHand"]), &config()).unwrap();
        while hand_over.phase() != HandOverPhase::Wait {
            assert_eq!(rig.run(&mut hand_over, 1).0, Status::Running);
        }
        hand_over.pause(&mut rig.ctx());
        hand_over.resume(&mut rig.ctx());
        assert_eq!(rig.run(&mut hand_over, 5).0, Status::Running);
        assert_eq!(hand_over.phase(), HandOverPhase::Wait);
    }
}
