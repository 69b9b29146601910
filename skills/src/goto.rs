//! `GoTo` (OAC `move(l1, l2)`): drive the base to the standing pose of workspace
//! `l2` (`l2.base.pose`), arms at rest.
//!
//! State machine: `Driving` (base GoTo the pose; within tolerance and not moving for
//! [`GOTO_SETTLE_TICKS`]) → success; out of time → `BaseNotArrived`.

use spoac_ipc_schema::keys;
use spoac_ipc_schema::{ActionConfigResponse, BaseMode, FailureReason, LEFT_HAND, OacInstance, RIGHT_HAND};

use crate::action::{Action, ActionContext, Status};
use crate::body::{self, TICK_HZ, Ticks};
use crate::geom::{self, Pose};

/// Base speed limit (m/s).
pub const BASE_SPEED_M_S: f32 = 0.4;
/// Position tolerance of arrival (m).
pub const BASE_POSITION_TOLERANCE_M: f32 = 0.05;
/// Heading tolerance of arrival (rad).
pub const BASE_HEADING_TOLERANCE_RAD: f32 = 0.08;
/// Ticks the base must stand within tolerance before success.
pub const GOTO_SETTLE_TICKS: u32 = 3;
/// Fixed part of the time budget (ticks): start-up, turning and settling (10 s).
pub const GOTO_BASE_TIMEOUT_TICKS: u32 = 10 * TICK_HZ;
/// Budget per metre of distance, as a multiple of the time at full speed.
pub const GOTO_TIMEOUT_SLACK: f32 = 2.0;

/// Head pan/tilt while driving (rad): ahead, toward counter height.
pub const GOTO_HEAD: [f32; 2] = [0.0, 0.4];

/// Drives the base to a workspace's standing pose.
#[derive(Debug, Clone, Copy, Default)]
pub struct GoTo {
    target: Pose,
    budget_ticks: u32,
    elapsed: Ticks,
    settled: Ticks,
}

impl GoTo {
    /// An unstarted GoTo.
    pub const fn new() -> GoTo {
        GoTo { target: [0.0; 3], budget_ticks: 0, elapsed: Ticks(0), settled: Ticks(0) }
    }

    /// The standing pose it drives to (x, y, heading).
    pub fn target(&self) -> Pose {
        self.target
    }

    fn arrived(&self, pose: Pose) -> bool {
        geom::dist_xy(pose, self.target) <= BASE_POSITION_TOLERANCE_M
            && geom::wrap_angle(pose[2] - self.target[2]).abs() <= BASE_HEADING_TOLERANCE_RAD
    }
}

impl Action for GoTo {
    fn start(
        &mut self,
        oac: &OacInstance,
        _config: &ActionConfigResponse,
        ctx: &mut ActionContext<'_>,
    ) -> Result<(), FailureReason> {
        let [_from, to] = body::params::<2>(oac)?;
        body::require_object(ctx.stm, &to)?;
        let target = ctx.stm.vec3(to.as_str(), keys::BASE_POSE).ok_or(FailureReason::WrongLocation)?;
        let distance = geom::dist_xy(body::base_pose(ctx), target);
        let drive_ticks = distance / BASE_SPEED_M_S * TICK_HZ as f32 * GOTO_TIMEOUT_SLACK;
        *self = GoTo { target, budget_ticks: GOTO_BASE_TIMEOUT_TICKS + drive_ticks as u32, ..GoTo::new() };
        Ok(())
    }

    fn tick(&mut self, ctx: &mut ActionContext<'_>) -> Status {
        let pose = body::base_pose(ctx);
        if self.arrived(pose) && !ctx.sensors.base.moving {
            if self.settled.bump() >= GOTO_SETTLE_TICKS {
                body::hold_base(ctx);
                return Status::Succeeded;
            }
        } else {
            self.settled = Ticks(0);
        }
        if self.elapsed.bump() > self.budget_ticks {
            body::hold_base(ctx);
            return Status::Failed(FailureReason::BaseNotArrived);
        }
        ctx.motor.base.mode = BaseMode::GoTo;
        ctx.motor.base.target = self.target;
        ctx.motor.base.max_speed = BASE_SPEED_M_S;
        body::rest_arm(ctx, RIGHT_HAND);
        body::rest_arm(ctx, LEFT_HAND);
        // Look ahead and down (tilt positive = down), where the next workspace will be.
        ctx.motor.head = GOTO_HEAD;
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
    use crate::rig::{Rig, config, oac};

    #[test]
    fn drives_to_the_workspace_pose_and_stops() {
        let mut rig = Rig::kitchen();
        let mut goto = GoTo::new();
        rig.start(&mut goto, &oac("move", &["Stove", "Sideboard"]), &config()).unwrap();
        let (status, ticks) = rig.run(&mut goto, 3000);
        assert_eq!(status, Status::Succeeded, "after {ticks} ticks");
        let pose = rig.sensors.base.pose;
        assert!(geom::dist_xy(pose, [3.0, 1.0, 0.0]) <= BASE_POSITION_TOLERANCE_M, "{pose:?}");
        assert_eq!(rig.motor.base.mode, BaseMode::Hold);
        assert!(ticks > 3 * TICK_HZ, "3.2 m at 0.4 m/s takes seconds, not {ticks} ticks");
    }

    #[test]
    fn a_blocked_base_fails_with_base_not_arrived_after_its_budget() {
        let mut rig = Rig::kitchen();
        rig.base_blocked_at = Some(1.0);
        let mut goto = GoTo::new();
        rig.start(&mut goto, &oac("move", &["Stove", "Sideboard"]), &config()).unwrap();
        let (status, ticks) = rig.run(&mut goto, 10_000);
        assert_eq!(status, Status::Failed(FailureReason::BaseNotArrived));
        assert!(ticks > GOTO_BASE_TIMEOUT_TICKS, "gave up after {ticks} ticks");
        assert_eq!(rig.motor.base.mode, BaseMode::Hold, "left standing");
    }

    #[test]
    fn bad_parameters_are_refused_at_start() {
        let mut rig = Rig::kitchen();
        let mut goto = GoTo::new();
        assert_eq!(rig.start(&mut goto, &oac("move", &["Sideboard"]), &config()), Err(FailureReason::WrongArity));
        assert_eq!(
            rig.start(&mut goto, &oac("move", &["Stove", "Kitchen"]), &config()),
            Err(FailureReason::UnknownObject)
        );
        assert_eq!(
            rig.start(&mut goto, &oac("move", &["Stove", "rightHand"]), &config()),
            Err(FailureReason::WrongLocation),
            "a hand has no standing pose"
        );
    }

    #[test]
    fn pause_stops_the_base_and_resume_drives_on() {
        let mut rig = Rig::kitchen();
        let mut goto = GoTo::new();
        rig.start(&mut goto, &oac("move", &["Stove", "Sideboard"]), &config()).unwrap();
        assert_eq!(rig.run(&mut goto, 30).0, Status::Running);
        assert_eq!(rig.motor.base.mode, BaseMode::GoTo);
        goto.pause(&mut rig.ctx());
        assert_eq!(rig.motor.base.mode, BaseMode::Hold);
        let held = rig.sensors.base.pose;
        rig.step();
        rig.step();
        assert!(geom::dist_xy(rig.sensors.base.pose, held) < 0.02, "base stands while paused");
        goto.resume(&mut rig.ctx());
        assert_eq!(rig.run(&mut goto, 3000).0, Status::Succeeded);
    }
}
