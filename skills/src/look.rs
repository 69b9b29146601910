//! `LookAround` (OAC `look-around()`): sweep the head over the workspace so the
//! camera sees everything reachable there (thesis 5.2; injected after each move
//! and after opening the fridge).
//!
//! State machine: for each of the [`SWEEP_POINTS`] (pan, tilt) waypoints, `Turn`
//! (head toward it until within [`HEAD_TOLERANCE_RAD`] and still) → `Dwell`
//! ([`DWELL_TICKS`], so perception gets frames) → next; the last waypoint is the
//! centre. A waypoint not reached within [`HEAD_TURN_TIMEOUT_TICKS`] → `Timeout`.
//! LTM configuration `pan` and `tilt` (Float, rad) scale the sweep (a developer
//! tunes the trajectory, thesis 3.2.2).
//!
//! A finished sweep is also negative evidence, and it speaks for the moment it
//! ends, not for the moment it saw an object: a person may take a cup while the
//! head looks elsewhere. After the centre, `Confirm` glances (turn, then
//! [`DWELL_TICKS`]) at the last sighting of each object STM places at this
//! workspace (`objLocation`) that the camera did not see at the centre, at most
//! [`MAX_MISSING_PER_SWEEP`]. An object not seen during its glance, or (with no
//! point to glance at, or a glance the head cannot reach within
//! [`GLANCE_TURN_TIMEOUT_TICKS`]) not seen during the whole sweep, is no longer
//! believed to be here: its `objLocation`, `onSurface` and `onTopOf` are removed,
//! so the planner stops planning with a stale location and the robot searches for
//! it instead. Every object the sweep leaves placed here was seen in its last
//! second or so → success.

use spoac_ipc_schema::keys::{self, ids};
use spoac_ipc_schema::{ActionConfigResponse, FailureReason, Name, OacInstance, Value};

use crate::action::{Action, ActionContext, Status};
use crate::body::{self, TICK_HZ, Ticks};
use crate::geom::Vec3;

/// Default pan amplitude of the sweep (rad).
pub const DEFAULT_PAN_RAD: f32 = 0.6;
/// Default tilt of the sweep's lower row (rad; positive is down): the front of a
/// counter seen from the standing pose.
pub const DEFAULT_TILT_RAD: f32 = 0.8;
/// Sweep waypoints as fractions of (pan amplitude, tilt): lower row right to
/// left, upper row left to right, centre.
pub const SWEEP_POINTS: [[f32; 2]; 7] =
    [[0.0, 1.0], [-1.0, 1.0], [1.0, 1.0], [1.0, 0.5], [0.0, 0.5], [-1.0, 0.5], [0.0, 0.6]];
/// A waypoint is reached within this angle (rad).
pub const HEAD_TOLERANCE_RAD: f32 = 0.03;
/// Ticks to hold still at each waypoint (0.4 s).
pub const DWELL_TICKS: u32 = 12;
/// Ticks to reach one waypoint (3 s).
pub const HEAD_TURN_TIMEOUT_TICKS: u32 = 3 * TICK_HZ;
/// Objects one sweep can find missing (more are left for the next sweep).
pub const MAX_MISSING_PER_SWEEP: usize = 8;
/// The facts a sweep removes from an object that was not where STM placed it.
pub const LOCATION_FACTS: [&str; 3] = [keys::OBJ_LOCATION, keys::ON_SURFACE, keys::ON_TOP_OF];
/// Ticks to turn the head to one object's last sighting in `Confirm` (1 s): a
/// glance the head cannot reach is given up, and the whole sweep judges.
pub const GLANCE_TURN_TIMEOUT_TICKS: u32 = TICK_HZ;

/// Sweeps the head over the workspace.
#[derive(Debug, Clone, Copy, Default)]
pub struct LookAround {
    pan_rad: f32,
    tilt_rad: f32,
    index: usize,
    dwelling: bool,
    phase_ticks: Ticks,
    started: bool,
    started_ns: u64,
    /// When the dwell at the current waypoint or glance began (ns).
    dwell_ns: u64,
    /// `Confirm`: the objects to glance at (those the centre did not see).
    confirm: [Name; MAX_MISSING_PER_SWEEP],
    confirm_count: usize,
    /// The glance being made (`confirm_count` once all are made).
    confirm_index: usize,
    /// Whether the sweep is in `Confirm`.
    confirming: bool,
}

impl LookAround {
    /// An unstarted LookAround.
    pub const fn new() -> LookAround {
        LookAround {
            pan_rad: 0.0,
            tilt_rad: 0.0,
            index: 0,
            dwelling: false,
            phase_ticks: Ticks(0),
            started: false,
            started_ns: 0,
            dwell_ns: 0,
            confirm: [Name::EMPTY; MAX_MISSING_PER_SWEEP],
            confirm_count: 0,
            confirm_index: 0,
            confirming: false,
        }
    }

    /// The head target of waypoint `i`.
    pub fn waypoint(&self, i: usize) -> [f32; 2] {
        let [p, t] = SWEEP_POINTS[i.min(SWEEP_POINTS.len() - 1)];
        [p * self.pan_rad, t * self.tilt_rad]
    }

    /// Index of the waypoint being approached.
    pub fn index(&self) -> usize {
        self.index
    }

    /// Whether the sweep is glancing at objects the centre did not see.
    pub fn confirming(&self) -> bool {
        self.confirming
    }

    /// The objects placed here that the camera did not see during the centre's
    /// dwell: `Confirm` glances at them.
    fn enter_confirm(&mut self, ctx: &ActionContext<'_>) {
        self.confirming = true;
        self.confirm_index = 0;
        self.confirm_count = 0;
        self.dwelling = false;
        self.phase_ticks = Ticks(0);
        let Some(here) = ctx.stm.reference(ids::SELF, keys::ROBOT_LOCATION) else { return };
        for object in ctx.stm.objects() {
            if self.confirm_count == MAX_MISSING_PER_SWEEP {
                break;
            }
            let placed_here = object.value(keys::OBJ_LOCATION) == Some(Value::Ref(here));
            let held = object.get(keys::IN_HAND).is_some();
            let seen_at_centre = object.get(keys::IVT_SEEN).is_some_and(|p| p.stamp_ns >= self.dwell_ns);
            if placed_here && !held && !seen_at_centre {
                self.confirm[self.confirm_count] = *object.id();
                self.confirm_count += 1;
            }
        }
    }

    /// One tick of `Confirm`; `true` once every glance is made.
    fn confirm_tick(&mut self, ctx: &mut ActionContext<'_>) -> bool {
        while self.confirm_index < self.confirm_count {
            let id = self.confirm[self.confirm_index];
            let Some(point) = last_sighting(ctx, id.as_str()) else {
                // Nothing to glance at: the whole sweep judges it.
                self.confirm_index += 1;
                continue;
            };
            let goal = body::gaze_at(ctx, point);
            ctx.motor.head = goal;
            let elapsed = self.phase_ticks.bump();
            if self.dwelling {
                let seen = ctx.stm.object(id.as_str()).and_then(|o| o.get(keys::IVT_SEEN)).map(|p| p.stamp_ns);
                if seen.is_some_and(|s| s >= self.dwell_ns) {
                    self.next_glance();
                } else if elapsed >= DWELL_TICKS {
                    // Looked where it was and did not see it: it is not here.
                    for key in LOCATION_FACTS {
                        ctx.stm.unset(id.as_str(), key);
                    }
                    self.next_glance();
                }
                return false;
            }
            if !self.dwell_if_there(ctx, goal) && elapsed > GLANCE_TURN_TIMEOUT_TICKS {
                self.next_glance();
                continue;
            }
            return false;
        }
        true
    }

    /// Starts the dwell when the head is at `goal` (within [`HEAD_TOLERANCE_RAD`])
    /// and still; whether it did.
    fn dwell_if_there(&mut self, ctx: &ActionContext<'_>, goal: [f32; 2]) -> bool {
        if body::head_at(ctx, goal, HEAD_TOLERANCE_RAD) {
            self.dwelling = true;
            self.dwell_ns = ctx.now_ns;
            self.phase_ticks = Ticks(0);
        }
        self.dwelling
    }

    fn next_glance(&mut self) {
        self.confirm_index += 1;
        self.dwelling = false;
        self.phase_ticks = Ticks(0);
    }
}

/// Where the camera last saw `id` (any age).
fn last_sighting(ctx: &ActionContext<'_>, id: &str) -> Option<Vec3> {
    match ctx.stm.object(id)?.get(keys::IVT_WORLD_POINT)?.value {
        Value::Vec3(v) => Some(Vec3::from(v)),
        _ => None,
    }
}

fn config_angle(config: &ActionConfigResponse, key: &str, default: f32) -> f32 {
    match config.config_value(key) {
        Some(Value::Float(v)) => v as f32,
        Some(Value::Int(v)) => v as f32,
        _ => default,
    }
}

/// Removes the location of every object STM places at the robot's workspace that
/// was not seen since `since_ns` (held objects are exempt: IVT does not see them).
/// Returns how many were found missing.
pub fn forget_unseen(ctx: &mut ActionContext<'_>, since_ns: u64) -> usize {
    let Some(here) = ctx.stm.reference(ids::SELF, keys::ROBOT_LOCATION) else { return 0 };
    let mut missing = [Name::EMPTY; MAX_MISSING_PER_SWEEP];
    let mut count = 0;
    for object in ctx.stm.objects() {
        let placed_here = object.value(keys::OBJ_LOCATION) == Some(Value::Ref(here));
        let held = object.get(keys::IN_HAND).is_some();
        let seen = object.get(keys::IVT_SEEN).is_some_and(|p| p.stamp_ns >= since_ns);
        if placed_here && !held && !seen && count < MAX_MISSING_PER_SWEEP {
            missing[count] = *object.id();
            count += 1;
        }
    }
    for id in &missing[..count] {
        for key in LOCATION_FACTS {
            ctx.stm.unset(id.as_str(), key);
        }
    }
    count
}

impl Action for LookAround {
    fn start(
        &mut self,
        oac: &OacInstance,
        config: &ActionConfigResponse,
        ctx: &mut ActionContext<'_>,
    ) -> Result<(), FailureReason> {
        body::params::<0>(oac)?;
        *self = LookAround {
            pan_rad: config_angle(config, keys::config::PAN, DEFAULT_PAN_RAD),
            tilt_rad: config_angle(config, keys::config::TILT, DEFAULT_TILT_RAD),
            started: true,
            started_ns: ctx.now_ns,
            ..LookAround::new()
        };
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
        if self.confirming {
            if self.confirm_tick(ctx) {
                body::hold_head(ctx);
                forget_unseen(ctx, self.started_ns);
                return Status::Succeeded;
            }
            return Status::Running;
        }
        let goal = self.waypoint(self.index);
        ctx.motor.head = goal;
        let elapsed = self.phase_ticks.bump();
        if self.dwelling {
            if elapsed >= DWELL_TICKS {
                self.index += 1;
                self.dwelling = false;
                self.phase_ticks = Ticks(0);
                if self.index == SWEEP_POINTS.len() {
                    self.enter_confirm(ctx);
                    return Status::Running;
                }
                ctx.motor.head = self.waypoint(self.index);
            }
            return Status::Running;
        }
        if !self.dwell_if_there(ctx, goal) && elapsed > HEAD_TURN_TIMEOUT_TICKS {
            body::hold_head(ctx);
            return Status::Failed(FailureReason::Timeout);
        }
        Status::Running
    }

    fn pause(&mut self, ctx: &mut ActionContext<'_>) {
        body::hold_all(ctx);
    }

    fn resume(&mut self, _ctx: &mut ActionContext<'_>) {
        // Turn to the current waypoint again with a fresh budget.
        self.dwelling = false;
        self.phase_ticks = Ticks(0);
    }

    fn abort(&mut self, ctx: &mut ActionContext<'_>) {
        body::hold_all(ctx);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rig::{Rig, config, config_with, oac};

    #[test]
    fn look_around_visits_every_waypoint_and_ends_centred() {
        let mut rig = Rig::kitchen();
        let mut look = LookAround::new();
        rig.start(&mut look, &oac("look-around", &[]), &config()).unwrap();
        let (mut min_pan, mut max_pan) = (0.0f32, 0.0f32);
        let mut ticks = 0;
        loop {
            let (status, _) = rig.run(&mut look, 1);
            ticks += 1;
            min_pan = min_pan.min(rig.sensors.head[0]);
            max_pan = max_pan.max(rig.sensors.head[0]);
            if status != Status::Running {
                assert_eq!(status, Status::Succeeded);
                break;
            }
            assert!(ticks < 1000, "sweep does not end");
        }
        assert!(min_pan <= -DEFAULT_PAN_RAD + HEAD_TOLERANCE_RAD && max_pan >= DEFAULT_PAN_RAD - HEAD_TOLERANCE_RAD);
        assert!(ticks >= (SWEEP_POINTS.len() as u32) * DWELL_TICKS, "dwelled at each waypoint");
        assert!(ticks < 15 * TICK_HZ, "a few seconds, not {ticks} ticks");
    }

    #[test]
    fn configuration_scales_the_sweep_and_a_stuck_head_times_out() {
        let mut rig = Rig::kitchen();
        let mut look = LookAround::new();
        rig.start(&mut look, &oac("look-around", &[]), &config_with("pan", Value::Float(0.3))).unwrap();
        assert_eq!(look.waypoint(1), [-0.3, DEFAULT_TILT_RAD]);
        rig.head_frozen = true;
        rig.sensors.head = [0.0, 0.0];
        assert_eq!(rig.run(&mut look, 1000).0, Status::Failed(FailureReason::Timeout));
        assert_eq!(rig.start(&mut look, &oac("look-around", &["Stove"]), &config()), Err(FailureReason::WrongArity));
    }
}
