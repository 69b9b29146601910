//! `CheckDoor` (OAC `check-door(l)`): look at a door to find out whether it is
//! open — the sensing action of a contingent plan (`add(Kw, objOpen(l))`).
//!
//! State machine: `Turn` (the head toward the door's handle `l.door.handle`
//! until within [`HEAD_TOLERANCE_RAD`] and still) → `Dwell` (up to
//! [`CHECK_DWELL_TICKS`], until the camera's
//! [`DoorPerceptor`](spoac_perception::DoorPerceptor) has written the door's
//! facts since the dwell began) → success. A door whose state the camera cannot
//! tell (ajar, or no `DoorPerceptor` in the chain) → `TargetNotSeen` at the
//! dwell's end; a handle the head does not reach within
//! [`HEAD_TURN_TIMEOUT_TICKS`] → `Timeout`. The action moves only the head:
//! it knows nothing of door angles, what it finds out is perception's.

use spoac_ipc_schema::keys;
use spoac_ipc_schema::{ActionConfigResponse, FailureReason, Name, OacInstance, Value};

use crate::action::{Action, ActionContext, Status};
use crate::body::{self, Ticks};
use crate::geom::Vec3;
use crate::look::{HEAD_TOLERANCE_RAD, HEAD_TURN_TIMEOUT_TICKS};

/// Ticks to hold the head still on the handle before giving up (0.5 s).
pub const CHECK_DWELL_TICKS: u32 = 15;

/// Looks at a door until perception says whether it is open.
#[derive(Debug, Clone, Copy, Default)]
pub struct CheckDoor {
    location: Name,
    handle: Vec3,
    dwelling: bool,
    dwell_ns: u64,
    phase_ticks: Ticks,
    started: bool,
}

impl CheckDoor {
    /// An unstarted CheckDoor.
    pub const fn new() -> CheckDoor {
        CheckDoor {
            location: Name::EMPTY,
            handle: Vec3::new(0.0, 0.0, 0.0),
            dwelling: false,
            dwell_ns: 0,
            phase_ticks: Ticks(0),
            started: false,
        }
    }

    /// Whether the head has reached the handle and holds still on it.
    pub fn dwelling(&self) -> bool {
        self.dwelling
    }

    /// Perception has written the door's state since the dwell began.
    fn door_seen(&self, ctx: &ActionContext<'_>) -> bool {
        let object = ctx.stm.object(self.location.as_str());
        let fresh = |key| object.and_then(|o| o.get(key)).is_some_and(|p| p.stamp_ns >= self.dwell_ns);
        fresh(keys::OBJ_OPEN) && fresh(keys::OBJ_PARTIAL_OPEN)
    }
}

impl Action for CheckDoor {
    fn start(
        &mut self,
        oac: &OacInstance,
        _config: &ActionConfigResponse,
        ctx: &mut ActionContext<'_>,
    ) -> Result<(), FailureReason> {
        let [location] = body::params::<1>(oac)?;
        body::require_robot_at(ctx.stm, &location)?;
        let handle = match ctx.stm.value(location.as_str(), keys::DOOR_HANDLE) {
            Some(Value::Vec3(v)) => Vec3::from(v),
            // No door there (or none perceived): nothing to look at.
            _ => return Err(FailureReason::WrongLocation),
        };
        *self = CheckDoor { location, handle, started: true, ..CheckDoor::new() };
        Ok(())
    }

    fn tick(&mut self, ctx: &mut ActionContext<'_>) -> Status {
        body::hold_base(ctx);
        body::hold_arm(ctx, spoac_ipc_schema::RIGHT_HAND);
        body::hold_arm(ctx, spoac_ipc_schema::LEFT_HAND);
        if !self.started {
            body::hold_head(ctx);
            return Status::Failed(FailureReason::InvalidCommand);
        }
        let goal = body::gaze_at(ctx, self.handle);
        ctx.motor.head = goal;
        let elapsed = self.phase_ticks.bump();
        if self.dwelling {
            if self.door_seen(ctx) {
                return Status::Succeeded;
            }
            if elapsed >= CHECK_DWELL_TICKS {
                return Status::Failed(FailureReason::TargetNotSeen);
            }
            return Status::Running;
        }
        if body::head_at(ctx, goal, HEAD_TOLERANCE_RAD) {
            self.dwelling = true;
            self.dwell_ns = ctx.now_ns;
            self.phase_ticks = Ticks(0);
        } else if elapsed > HEAD_TURN_TIMEOUT_TICKS {
            body::hold_head(ctx);
            return Status::Failed(FailureReason::Timeout);
        }
        Status::Running
    }

    fn pause(&mut self, ctx: &mut ActionContext<'_>) {
        body::hold_all(ctx);
    }

    fn resume(&mut self, _ctx: &mut ActionContext<'_>) {
        // Turn to the handle again with a fresh budget.
        self.dwelling = false;
        self.phase_ticks = Ticks(0);
    }

    fn abort(&mut self, ctx: &mut ActionContext<'_>) {
        body::hold_all(ctx);
    }
}
