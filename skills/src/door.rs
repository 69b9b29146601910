//! `OpenDoor` (OACs `open-partial`, `open-complete-not-looking`) and `CloseDoor`
//! (`close`): one hand moves the fridge door along its arc around the vertical
//! hinge axis `l.door.hinge`, closed-loop on the perceived opening `l.door.angle`.
//!
//! The arc ([`DoorArc`]) is built at start from the hinge, the handle `l.door.handle`
//! and the angle; the sense of rotation follows from the side of the hinge (the
//! fridge's is on the right, [`DOOR_RIGHT_HINGED`]; LTM configuration `hinge_side`),
//! and the slab lies [`DOOR_HANDLE_STANDOFF_M`] behind the handle.
//!
//! * OpenDoor `partial` (right hand, thesis 5): `Approach` (in front of the handle,
//!   fingers open) → `Contact` (onto the handle) → `Grip` (close on it) → `Move`
//!   (pull along the arc, leading the door by [`DOOR_LEAD_RAD`], until
//!   `door.angle` ≥ [`PARTIAL_OPEN_RAD`]) → `Release` → `BackOff` → success if the
//!   angle holds, writing `objPartialOpen(l)`.
//! * OpenDoor `complete` (left hand): `Approach` (outside the gap between door and
//!   fridge) → `Contact` (into the gap, on the door's inner side) → `Move` (push
//!   along the arc until `door.angle` ≥ [`COMPLETE_OPEN_RAD`]) → `BackOff` (away
//!   from the door) → `Clear` (out of the gap by the way in) → success, writing `objOpen(l)` and
//!   `objPartialOpen(l)` = false.
//! * CloseDoor (right hand): `Approach` (outside the door's outer face) → `Move`
//!   (push it closed until `door.angle` < [`CLOSED_RAD`]) → `BackOff` → success,
//!   writing `objOpen(l)` = `objPartialOpen(l)` = false.
//!
//! Meanwhile the other arm tucks in front of the body ([`body::tuck_point`]), out
//! of the door's swing, holding what it holds.
//!
//! A door that stops following for [`DOOR_STALL_TICKS`] (blocked) ends the move: the
//! hand lets go and backs off, then the skill reports `DoorDidNotOpen` /
//! `DoorDidNotClose`, leaving the arm free for the planner's next attempt.

use spoac_ipc_schema::keys;
use spoac_ipc_schema::{ActionConfigResponse, FailureReason, GripCommand, GripState, Name, OacInstance, Value};

use crate::action::{Action, ActionContext, Status};
use crate::body::{self, ARM_SPEED_M_S, FINE_SPEED_M_S, GRIP_TIMEOUT_TICKS, REACH_TIMEOUT_TICKS, TICK_HZ, Ticks};
use crate::geom::{self, Vec3};

// The three angles below are also perception's (`spoac_perception::kitchen`):
// its DoorPerceptor reads a door's state by them. Skills do not link
// perception; `tests/kitchen.rs` checks that the two agree.
/// Partial opening goal (rad): room for the left hand to get behind the door.
pub const PARTIAL_OPEN_RAD: f32 = 0.5;
/// Complete opening goal (rad).
pub const COMPLETE_OPEN_RAD: f32 = 1.4;
/// The door counts as closed below this angle (rad).
pub const CLOSED_RAD: f32 = 0.05;
/// Smallest opening at which the left hand can get behind the door (rad).
pub const COMPLETE_MIN_START_RAD: f32 = 0.3;
/// How far the commanded hand point leads the door along the arc when pulling the
/// handle (rad).
pub const DOOR_LEAD_RAD: f32 = 0.12;
/// How far past the door slab's mid-plane a pushing hand is commanded (m): less
/// than half the slab plus the hand's radius, so the hand presses on the slab and
/// the door moves ahead of it, but a door that does not move is not passed.
pub const DOOR_PUSH_AHEAD_M: f32 = 0.04;
/// The fridge door is hinged on its right (thesis 5: it "opens toward the right");
/// LTM configuration `hinge_side` = `left` / `right` says otherwise for other doors.
pub const DOOR_RIGHT_HINGED: bool = true;
/// Default distance of the handle's grip point in front of the door slab's
/// mid-plane (m): the door task's fixed knowledge of the appliance (thesis 5.2:
/// "hardcoded configuration"); LTM configuration `handle_standoff` overrides it.
pub const DOOR_HANDLE_STANDOFF_M: f32 = 0.085;
/// Overshoot of the commanded angle past the goal (rad), so the door reaches it.
pub const DOOR_OVERSHOOT_RAD: f32 = 0.08;
/// Progress that counts as the door following (rad).
pub const DOOR_PROGRESS_RAD: f32 = 0.01;
/// Ticks without progress before the door counts as blocked (1.5 s).
pub const DOOR_STALL_TICKS: u32 = TICK_HZ * 3 / 2;
/// Budget of the whole arc motion (ticks, 20 s).
pub const DOOR_MOVE_TIMEOUT_TICKS: u32 = 20 * TICK_HZ;
/// Distance of the pre-contact point from the door or handle (m).
pub const DOOR_PRE_CONTACT_M: f32 = 0.10;
/// Distance the hand backs off from the door after the motion (m).
pub const DOOR_BACK_OFF_M: f32 = 0.12;
/// Radius of the pushing contact as a fraction of the handle's radius.
pub const PUSH_RADIUS_FRACTION: f32 = 0.8;
/// Where in the gap between fridge and door the left hand goes in, as a fraction
/// of the door's opening angle (the middle).
pub const GAP_ENTRY_FRACTION: f32 = 0.5;
/// How far beyond the door's free edge the left hand enters the gap (m).
pub const GAP_ENTRY_MARGIN_M: f32 = 0.10;
/// Angle the left hand backs off from the door inside the gap (rad).
pub const GAP_BACK_OFF_RAD: f32 = 0.3;

/// A hinged door's arc in the horizontal plane.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DoorArc {
    hinge: Vec3,
    radius: f32,
    closed_phase: f32,
    sense: f32,
    height: f32,
    /// Angle by which the handle's radial line leads the slab's (rad).
    panel_offset: f32,
}

impl DoorArc {
    /// The arc through `handle` at opening `angle` around the vertical axis through
    /// `hinge`, opening in `sense` (+1 counter-clockwise seen from above, z up).
    /// `None` when the handle sits on the axis. Hinge and handle are perceived
    /// points: vectors or the `[f32; 3]` of STM and the sensor frame.
    pub fn new(hinge: impl Into<Vec3>, handle: impl Into<Vec3>, angle: f32, sense: f32) -> Option<DoorArc> {
        let (hinge, handle) = (hinge.into(), handle.into());
        let radius = geom::dist_xy(handle, hinge);
        if radius < 0.05 {
            return None;
        }
        let rel = handle - hinge;
        let phase = rel.y.atan2(rel.x);
        let sense = if sense < 0.0 { -1.0 } else { 1.0 };
        Some(DoorArc { hinge, radius, closed_phase: phase - sense * angle, sense, height: handle.z, panel_offset: 0.0 })
    }

    /// The sense of opening of a door hinged on the right (`true`) or left, as seen
    /// by someone standing in front of it, when it opens toward them: a right-hinged
    /// door swings counter-clockwise seen from above.
    ///
    /// Hinge, handle and angle alone cannot tell the sense of a door that is open
    /// near 90° (both senses put the closed door facing the robot), so the side of
    /// the hinge is prior knowledge of the appliance, like the hinge itself.
    pub fn sense_of_hinge(right_hinged: bool) -> f32 {
        if right_hinged { 1.0 } else { -1.0 }
    }

    /// This arc with the handle `standoff_m` in front of the slab's mid-plane (on
    /// the side the door opens toward), so that [`DoorArc::panel_point`] is on the slab.
    pub fn with_handle_standoff(mut self, standoff_m: f32) -> DoorArc {
        self.panel_offset = standoff_m.atan2(self.radius);
        self
    }

    /// The point at door `angle` on the slab's mid-plane, `radius` from the axis.
    pub fn panel_point(&self, angle: f32, radius: f32) -> Vec3 {
        self.point(angle - self.panel_offset, radius)
    }

    /// Radius of the handle (m).
    pub fn radius(&self) -> f32 {
        self.radius
    }

    /// The sense of opening (+1 counter-clockwise).
    pub fn sense(&self) -> f32 {
        self.sense
    }

    /// The point at door `angle`, distance `radius` from the axis, at handle height.
    pub fn point(&self, angle: f32, radius: f32) -> Vec3 {
        let phase = self.closed_phase + self.sense * angle;
        Vec3::new(self.hinge.x + radius * phase.cos(), self.hinge.y + radius * phase.sin(), self.height)
    }

    /// The unit direction in which the door at `angle` moves when opening.
    pub fn tangent(&self, angle: f32) -> Vec3 {
        let phase = self.closed_phase + self.sense * angle;
        Vec3::new(-self.sense * phase.sin(), self.sense * phase.cos(), 0.0)
    }

    /// The door angle of the radial line through `p`.
    pub fn angle_of(&self, p: Vec3) -> f32 {
        let rel = p - self.hinge;
        self.sense * geom::wrap_angle(rel.y.atan2(rel.x) - self.closed_phase)
    }
}

/// Where a door motion is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum DoorPhase {
    /// Not started.
    #[default]
    Idle,
    /// To the pre-contact point.
    Approach,
    /// Onto the contact point.
    Contact,
    /// Fingers closing on the handle (partial only).
    Grip,
    /// Moving the door along its arc.
    Move,
    /// Fingers opening (partial only).
    Release,
    /// Away from the door.
    BackOff,
    /// Out of the gap (complete only).
    Clear,
    /// Finished.
    Done,
}

/// Which door motion.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum DoorMode {
    /// Right hand pulls the handle to [`PARTIAL_OPEN_RAD`].
    #[default]
    Partial,
    /// Left hand pushes from the inner side to [`COMPLETE_OPEN_RAD`].
    Complete,
    /// Right hand pushes the door closed.
    Close,
}

/// The door state machine shared by [`OpenDoor`] and [`CloseDoor`].
#[derive(Debug, Clone, Copy, Default)]
pub struct DoorMotion {
    location: Name,
    hand: usize,
    mode: DoorMode,
    arc: DoorArc,
    start_angle: f32,
    best_angle: f32,
    phase: DoorPhase,
    phase_ticks: Ticks,
    stalled: Ticks,
    pending_failure: Option<FailureReason>,
}

impl DoorMotion {
    const fn new() -> DoorMotion {
        DoorMotion {
            location: Name::EMPTY,
            hand: 0,
            mode: DoorMode::Partial,
            arc: DoorArc {
                hinge: Vec3::ZERO,
                radius: 0.0,
                closed_phase: 0.0,
                sense: 1.0,
                height: 0.0,
                panel_offset: 0.0,
            },
            start_angle: 0.0,
            best_angle: 0.0,
            phase: DoorPhase::Idle,
            phase_ticks: Ticks(0),
            stalled: Ticks(0),
            pending_failure: None,
        }
    }

    /// The current phase.
    pub fn phase(&self) -> DoorPhase {
        self.phase
    }

    /// The mode.
    pub fn mode(&self) -> DoorMode {
        self.mode
    }

    /// The door's arc.
    pub fn arc(&self) -> &DoorArc {
        &self.arc
    }

    fn failure(&self) -> FailureReason {
        if self.mode == DoorMode::Close { FailureReason::DoorDidNotClose } else { FailureReason::DoorDidNotOpen }
    }

    fn reached(&self, angle: f32) -> bool {
        match self.mode {
            DoorMode::Partial => angle >= PARTIAL_OPEN_RAD,
            DoorMode::Complete => angle >= COMPLETE_OPEN_RAD,
            DoorMode::Close => angle < CLOSED_RAD,
        }
    }

    fn push_radius(&self) -> f32 {
        self.arc.radius * PUSH_RADIUS_FRACTION
    }

    fn start(
        &mut self,
        oac: &OacInstance,
        config: &ActionConfigResponse,
        ctx: &mut ActionContext<'_>,
        mode: DoorMode,
    ) -> Result<(), FailureReason> {
        let [location, hand] = body::params::<2>(oac)?;
        let hand = body::require_hand(&hand)?;
        body::require_object(ctx.stm, &location)?;
        body::require_robot_at(ctx.stm, &location)?;
        if body::hand_busy(ctx, hand) {
            return Err(FailureReason::HandNotEmpty);
        }
        let l = location.as_str();
        let hinge = ctx.stm.vec3(l, keys::DOOR_HINGE).map(Vec3::from).ok_or(FailureReason::WrongLocation)?;
        let handle = door_handle(ctx, l).ok_or(FailureReason::WrongLocation)?;
        let angle = door_angle(ctx, l).ok_or(FailureReason::WrongLocation)?;
        let right_hinged = match config.config_value(keys::config::HINGE_SIDE) {
            Some(Value::Symbol(side)) if side == "left" => false,
            Some(Value::Symbol(side)) if side == "right" => true,
            Some(_) => return Err(FailureReason::InvalidCommand),
            None => DOOR_RIGHT_HINGED,
        };
        let standoff = match config.config_value(keys::config::HANDLE_STANDOFF) {
            Some(Value::Float(m)) => m as f32,
            _ => DOOR_HANDLE_STANDOFF_M,
        };
        let arc = DoorArc::new(hinge, handle, angle, DoorArc::sense_of_hinge(right_hinged))
            .ok_or(FailureReason::WrongLocation)?
            .with_handle_standoff(standoff);
        if mode == DoorMode::Complete && angle < COMPLETE_MIN_START_RAD {
            // The left hand cannot get behind a door that is not partly open.
            return Err(FailureReason::DoorDidNotOpen);
        }
        *self = DoorMotion {
            location,
            hand,
            mode,
            arc,
            start_angle: angle,
            best_angle: angle,
            phase: DoorPhase::Approach,
            ..DoorMotion::new()
        };
        Ok(())
    }

    fn enter(&mut self, phase: DoorPhase) {
        self.phase = phase;
        self.phase_ticks = Ticks(0);
    }

    fn finish(&mut self, ctx: &mut ActionContext<'_>, angle: f32) -> Status {
        body::hold_arm(ctx, self.hand);
        self.phase = DoorPhase::Done;
        if let Some(reason) = self.pending_failure {
            return Status::Failed(reason);
        }
        if !self.reached(angle) {
            return Status::Failed(self.failure());
        }
        let l = self.location.as_str();
        let now = ctx.now_ns;
        let written = match self.mode {
            DoorMode::Partial => body::write(ctx.stm, l, keys::OBJ_PARTIAL_OPEN, Value::Bool(true), now),
            DoorMode::Complete => body::write(ctx.stm, l, keys::OBJ_OPEN, Value::Bool(true), now)
                .and_then(|()| body::write(ctx.stm, l, keys::OBJ_PARTIAL_OPEN, Value::Bool(false), now)),
            DoorMode::Close => body::write(ctx.stm, l, keys::OBJ_OPEN, Value::Bool(false), now)
                .and_then(|()| body::write(ctx.stm, l, keys::OBJ_PARTIAL_OPEN, Value::Bool(false), now)),
        };
        match written {
            Ok(()) => Status::Succeeded,
            Err(reason) => Status::Failed(reason),
        }
    }

    /// The pre-contact and contact points of the current mode.
    fn approach_goal(&self, ctx: &ActionContext<'_>, angle: f32) -> Vec3 {
        match self.mode {
            DoorMode::Partial => {
                let handle = door_handle(ctx, self.location.as_str()).unwrap_or(self.arc.point(angle, self.arc.radius));
                handle + self.arc.tangent(angle) * DOOR_PRE_CONTACT_M
            }
            DoorMode::Complete => {
                self.arc.point(self.start_angle * GAP_ENTRY_FRACTION, self.arc.radius + GAP_ENTRY_MARGIN_M)
            }
            DoorMode::Close => self.arc.point(angle, self.push_radius()) + self.arc.tangent(angle) * DOOR_PRE_CONTACT_M,
        }
    }

    fn contact_goal(&self, ctx: &ActionContext<'_>, angle: f32) -> Vec3 {
        match self.mode {
            DoorMode::Partial => {
                door_handle(ctx, self.location.as_str()).unwrap_or(self.arc.point(angle, self.arc.radius))
            }
            DoorMode::Complete => self.arc.panel_point(self.start_angle * GAP_ENTRY_FRACTION, self.push_radius()),
            DoorMode::Close => self.arc.panel_point(angle, self.push_radius()),
        }
    }

    /// The hand point that leads the door along its arc toward the goal.
    fn move_goal(&self, angle: f32) -> Vec3 {
        match self.mode {
            DoorMode::Partial => {
                let commanded = (angle + DOOR_LEAD_RAD).min(PARTIAL_OPEN_RAD + DOOR_OVERSHOOT_RAD);
                self.arc.point(commanded, self.arc.radius)
            }
            DoorMode::Complete => {
                let ahead = DOOR_PUSH_AHEAD_M / self.push_radius();
                let commanded = (angle + ahead).min(COMPLETE_OPEN_RAD + DOOR_OVERSHOOT_RAD);
                self.arc.panel_point(commanded, self.push_radius())
            }
            DoorMode::Close => {
                let ahead = DOOR_PUSH_AHEAD_M / self.push_radius();
                let commanded = (angle - ahead).max(-DOOR_OVERSHOOT_RAD);
                self.arc.panel_point(commanded, self.push_radius())
            }
        }
    }

    fn tick(&mut self, ctx: &mut ActionContext<'_>) -> Status {
        let hand = self.hand;
        body::hold_base(ctx);
        // The other arm (perhaps holding an object) keeps out of the door's swing.
        body::tuck_arm(ctx, body::other_hand(hand));
        let elapsed = self.phase_ticks.bump();
        let Some(angle) = door_angle(ctx, self.location.as_str()) else {
            body::hold_all(ctx);
            self.phase = DoorPhase::Done;
            return Status::Failed(self.failure());
        };
        let at = body::hand_position(ctx, hand);
        let grip = body::hand_grip(ctx, hand);
        body::look_at(ctx, self.arc.point(angle, self.arc.radius));
        let budget = match self.phase {
            DoorPhase::Move => DOOR_MOVE_TIMEOUT_TICKS,
            DoorPhase::Grip | DoorPhase::Release => GRIP_TIMEOUT_TICKS,
            _ => REACH_TIMEOUT_TICKS,
        };
        if elapsed > budget {
            if self.phase == DoorPhase::Move {
                // Out of time with the hand on the door: let go first, then report.
                self.pending_failure = Some(self.failure());
                self.enter(if self.mode == DoorMode::Partial { DoorPhase::Release } else { DoorPhase::BackOff });
                return Status::Running;
            }
            body::hold_arm(ctx, hand);
            self.phase = DoorPhase::Done;
            return Status::Failed(self.pending_failure.unwrap_or(FailureReason::Timeout));
        }
        let grip_cmd = if self.mode == DoorMode::Partial && matches!(self.phase, DoorPhase::Grip | DoorPhase::Move) {
            GripCommand::Close
        } else {
            GripCommand::Open
        };
        match self.phase {
            DoorPhase::Idle | DoorPhase::Done => {
                body::hold_all(ctx);
                return Status::Failed(FailureReason::InvalidCommand);
            }
            DoorPhase::Approach => {
                let goal = self.approach_goal(ctx, angle);
                body::reach(ctx, hand, goal, ARM_SPEED_M_S, grip_cmd);
                if geom::dist(at, goal) <= body::REACH_TOLERANCE_M && grip == GripState::Open {
                    self.enter(if self.mode == DoorMode::Close { DoorPhase::Move } else { DoorPhase::Contact });
                }
            }
            DoorPhase::Contact => {
                let goal = self.contact_goal(ctx, angle);
                body::reach(ctx, hand, goal, FINE_SPEED_M_S, grip_cmd);
                if geom::dist(at, goal) <= body::REACH_TOLERANCE_M {
                    self.enter(if self.mode == DoorMode::Partial { DoorPhase::Grip } else { DoorPhase::Move });
                }
            }
            DoorPhase::Grip => {
                body::hold_arm_grip(ctx, hand, grip_cmd);
                // Whether the fingers report the handle as an object or not, the pull
                // itself tells whether the door follows (checked on door.angle).
                if matches!(grip, GripState::ClosedOnObject | GripState::ClosedEmpty) {
                    self.best_angle = angle;
                    self.enter(DoorPhase::Move);
                }
            }
            DoorPhase::Move => {
                if self.reached(angle) {
                    self.enter(if self.mode == DoorMode::Partial { DoorPhase::Release } else { DoorPhase::BackOff });
                    return self.tick_hold(ctx);
                }
                let progressed = match self.mode {
                    DoorMode::Close => angle < self.best_angle - DOOR_PROGRESS_RAD,
                    DoorMode::Partial | DoorMode::Complete => angle > self.best_angle + DOOR_PROGRESS_RAD,
                };
                if progressed {
                    self.best_angle = angle;
                    self.stalled = Ticks(0);
                } else if self.stalled.bump() > DOOR_STALL_TICKS {
                    self.pending_failure = Some(self.failure());
                    self.enter(if self.mode == DoorMode::Partial { DoorPhase::Release } else { DoorPhase::BackOff });
                    return self.tick_hold(ctx);
                }
                let speed = if self.mode == DoorMode::Partial { FINE_SPEED_M_S * 2.0 } else { ARM_SPEED_M_S * 0.6 };
                body::reach(ctx, hand, self.move_goal(angle), speed, grip_cmd);
            }
            DoorPhase::Release => {
                body::hold_arm_grip(ctx, hand, GripCommand::Open);
                if grip == GripState::Open {
                    self.enter(DoorPhase::BackOff);
                }
            }
            DoorPhase::BackOff => {
                let goal = match self.mode {
                    DoorMode::Complete => self.arc.point(angle - GAP_BACK_OFF_RAD, self.push_radius()),
                    DoorMode::Partial | DoorMode::Close => {
                        self.arc.point(angle, self.arc.radius) + self.arc.tangent(angle) * DOOR_BACK_OFF_M
                    }
                };
                body::reach(ctx, hand, goal, ARM_SPEED_M_S, GripCommand::Open);
                if geom::dist(at, goal) <= body::REACH_TOLERANCE_M * 2.0 {
                    if self.mode == DoorMode::Complete {
                        self.enter(DoorPhase::Clear);
                    } else {
                        return self.finish(ctx, angle);
                    }
                }
            }
            DoorPhase::Clear => {
                // Out of the gap the way the hand came in: the entry point was
                // reachable, a point beyond the open door's edge may not be.
                let goal = self.approach_goal(ctx, angle);
                body::reach(ctx, hand, goal, ARM_SPEED_M_S, GripCommand::Open);
                if geom::dist(at, goal) <= body::REACH_TOLERANCE_M * 2.0 {
                    return self.finish(ctx, angle);
                }
            }
        }
        Status::Running
    }

    /// Keeps the arm where it is for the tick in which the phase changed.
    fn tick_hold(&mut self, ctx: &mut ActionContext<'_>) -> Status {
        body::hold_arm(ctx, self.hand);
        Status::Running
    }
}

/// `l.door.angle`, else the sensed door of that name.
pub fn door_angle(ctx: &ActionContext<'_>, location: &str) -> Option<f32> {
    ctx.stm
        .float(location, keys::DOOR_ANGLE)
        .map(|a| a as f32)
        .or_else(|| ctx.sensors.door(location).map(|d| d.angle_rad))
}

/// `l.door.handle`, else the sensed door of that name.
pub fn door_handle(ctx: &ActionContext<'_>, location: &str) -> Option<Vec3> {
    ctx.stm.vec3(location, keys::DOOR_HANDLE).or_else(|| ctx.sensors.door(location).map(|d| d.handle)).map(Vec3::from)
}

/// Opens a door partially (right hand pulls the handle) or completely (left hand
/// pushes from inside); LTM configuration `mode` = `partial` / `complete`.
#[derive(Debug, Clone, Copy, Default)]
pub struct OpenDoor {
    motion: DoorMotion,
}

impl OpenDoor {
    /// An unstarted OpenDoor.
    pub const fn new() -> OpenDoor {
        OpenDoor { motion: DoorMotion::new() }
    }

    /// The shared state machine.
    pub fn motion(&self) -> &DoorMotion {
        &self.motion
    }
}

impl Action for OpenDoor {
    fn start(
        &mut self,
        oac: &OacInstance,
        config: &ActionConfigResponse,
        ctx: &mut ActionContext<'_>,
    ) -> Result<(), FailureReason> {
        let mode = match config.config_value(keys::config::MODE) {
            Some(Value::Symbol(s)) if s == "partial" => DoorMode::Partial,
            Some(Value::Symbol(s)) if s == "complete" => DoorMode::Complete,
            Some(_) => return Err(FailureReason::InvalidCommand),
            // No configuration: the OAC's name says it (thesis 5.2 names).
            None if oac.name == "open-partial" => DoorMode::Partial,
            None => DoorMode::Complete,
        };
        self.motion.start(oac, config, ctx, mode)
    }

    fn tick(&mut self, ctx: &mut ActionContext<'_>) -> Status {
        self.motion.tick(ctx)
    }

    fn pause(&mut self, ctx: &mut ActionContext<'_>) {
        body::hold_all(ctx);
    }

    fn abort(&mut self, ctx: &mut ActionContext<'_>) {
        body::hold_all(ctx);
    }
}

/// Pushes a door closed with the right hand.
#[derive(Debug, Clone, Copy, Default)]
pub struct CloseDoor {
    motion: DoorMotion,
}

impl CloseDoor {
    /// An unstarted CloseDoor.
    pub const fn new() -> CloseDoor {
        CloseDoor { motion: DoorMotion::new() }
    }

    /// The shared state machine.
    pub fn motion(&self) -> &DoorMotion {
        &self.motion
    }
}

impl Action for CloseDoor {
    fn start(
        &mut self,
        oac: &OacInstance,
        config: &ActionConfigResponse,
        ctx: &mut ActionContext<'_>,
    ) -> Result<(), FailureReason> {
        self.motion.start(oac, config, ctx, DoorMode::Close)
    }

    fn tick(&mut self, ctx: &mut ActionContext<'_>) -> Status {
        self.motion.tick(ctx)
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
    use crate::rig::{FRIDGE_HANDLE_CLOSED, FRIDGE_HINGE, Rig, config, config_with, oac, sym};
    use spoac_ipc_schema::{LEFT_HAND, RIGHT_HAND};

    fn open_partial(rig: &mut Rig) -> (Status, u32) {
        let mut open = OpenDoor::new();
        let cfg = config_with("mode", sym("partial"));
        rig.start(&mut open, &oac("open-partial", &["Fridge", "rightHand"]), &cfg).unwrap();
        rig.run(&mut open, 3000)
    }

    #[test]
    fn the_arc_round_trips_and_a_right_hinged_door_opens_toward_the_robot() {
        let arc = DoorArc::new(FRIDGE_HINGE, FRIDGE_HANDLE_CLOSED, 0.0, DoorArc::sense_of_hinge(true)).unwrap();
        let p = arc.point(0.7, 0.3);
        assert!((arc.angle_of(p) - 0.7).abs() < 1e-5);
        assert!(geom::dist(arc.point(0.0, arc.radius()), FRIDGE_HANDLE_CLOSED) < 1e-5);
        assert!(arc.tangent(0.0)[0] < -0.99, "the handle first moves toward the robot (-x)");
        // Built from a door already wide open, the arc is the same (regression: a
        // sense guessed from the geometry came out wrong near 90°).
        let wide = arc.point(1.45, arc.radius());
        let again = DoorArc::new(FRIDGE_HINGE, wide, 1.45, 1.0).unwrap();
        assert!(geom::dist(again.point(0.0, again.radius()), FRIDGE_HANDLE_CLOSED) < 1e-4);
        assert!(DoorArc::new(FRIDGE_HINGE, FRIDGE_HINGE, 0.0, 1.0).is_none());
        // The simulator's kitchen (x right, y forward): hinge right of the door,
        // robot in front. Opening moves the handle toward the robot (-y) and right.
        let sim = DoorArc::new([4.3, 1.975, 1.05], [3.75, 1.89, 1.05], 0.0, DoorArc::sense_of_hinge(true)).unwrap();
        let t = sim.tangent(0.0);
        assert!(t[1] < -0.9, "{t:?}");
        // The slab is behind the handle.
        let slab = sim.with_handle_standoff(DOOR_HANDLE_STANDOFF_M);
        assert!(slab.panel_point(0.0, sim.radius())[1] > 1.95, "{:?}", slab.panel_point(0.0, sim.radius()));
    }

    #[test]
    fn open_partial_pulls_the_handle_to_half_a_radian_and_lets_go() {
        let mut rig = Rig::kitchen().with_fridge();
        let (status, ticks) = open_partial(&mut rig);
        assert_eq!(status, Status::Succeeded, "after {ticks} ticks");
        assert!(rig.door_angle() >= PARTIAL_OPEN_RAD, "{}", rig.door_angle());
        assert!(rig.door_angle() < COMPLETE_OPEN_RAD);
        assert_eq!(rig.stm.bool("Fridge", "objPartialOpen"), Some(true));
        assert_eq!(rig.stm.value("Fridge", "objOpen"), None);
        assert_eq!(rig.sensors.hands[RIGHT_HAND].grip, GripState::Open, "handle released");
        assert_eq!(rig.held[RIGHT_HAND], None);
    }

    #[test]
    fn a_blocked_door_fails_with_door_did_not_open_after_letting_go() {
        let mut rig = Rig::kitchen().with_fridge();
        rig.door.as_mut().unwrap().max_angle = 0.2;
        let (status, _) = open_partial(&mut rig);
        assert_eq!(status, Status::Failed(FailureReason::DoorDidNotOpen));
        assert_eq!(rig.stm.value("Fridge", "objPartialOpen"), None);
        assert_eq!(rig.sensors.hands[RIGHT_HAND].grip, GripState::Open, "the hand is free again");
    }

    #[test]
    fn open_complete_pushes_from_inside_to_fully_open() {
        let mut rig = Rig::kitchen().with_fridge();
        assert_eq!(open_partial(&mut rig).0, Status::Succeeded);
        let mut open = OpenDoor::new();
        let cfg = config_with("mode", sym("complete"));
        rig.start(&mut open, &oac("open-complete-not-looking", &["Fridge", "leftHand"]), &cfg).unwrap();
        assert_eq!(open.motion().mode(), DoorMode::Complete);
        let (status, ticks) = rig.run(&mut open, 3000);
        assert_eq!(status, Status::Succeeded, "after {ticks} ticks at {}", rig.door_angle());
        assert!(rig.door_angle() >= COMPLETE_OPEN_RAD);
        assert_eq!(rig.stm.bool("Fridge", "objOpen"), Some(true));
        assert_eq!(rig.stm.bool("Fridge", "objPartialOpen"), Some(false));
        let hand = rig.sensors.hands[LEFT_HAND].position;
        assert!(geom::dist_xy(hand, FRIDGE_HINGE) > open.motion().arc().radius(), "out of the gap: {hand:?}");
    }

    #[test]
    fn open_complete_needs_a_partly_open_door_and_fails_when_it_sticks() {
        let mut rig = Rig::kitchen().with_fridge();
        let mut open = OpenDoor::new();
        let cfg = config_with("mode", sym("complete"));
        let oac = oac("open-complete-not-looking", &["Fridge", "leftHand"]);
        assert_eq!(rig.start(&mut open, &oac, &cfg), Err(FailureReason::DoorDidNotOpen), "closed door");
        rig.set_door(0.55);
        rig.door.as_mut().unwrap().max_angle = 0.8;
        rig.start(&mut open, &oac, &cfg).unwrap();
        assert_eq!(rig.run(&mut open, 3000).0, Status::Failed(FailureReason::DoorDidNotOpen));
        assert_eq!(rig.stm.value("Fridge", "objOpen"), None);
    }

    #[test]
    fn close_pushes_the_door_shut_and_clears_both_flags() {
        let mut rig = Rig::kitchen().with_fridge();
        rig.set_door(1.45);
        rig.stm.set("Fridge", "objOpen", Value::Bool(true), 0).unwrap();
        let mut close = CloseDoor::new();
        rig.start(&mut close, &oac("close", &["Fridge", "rightHand"]), &config()).unwrap();
        let (status, ticks) = rig.run(&mut close, 3000);
        assert_eq!(status, Status::Succeeded, "after {ticks} ticks at {}", rig.door_angle());
        assert!(rig.door_angle() < CLOSED_RAD);
        assert_eq!(rig.stm.bool("Fridge", "objOpen"), Some(false));
        assert_eq!(rig.stm.bool("Fridge", "objPartialOpen"), Some(false));
    }

    #[test]
    fn a_stuck_door_fails_with_door_did_not_close() {
        let mut rig = Rig::kitchen().with_fridge();
        rig.set_door(0.5);
        rig.door.as_mut().unwrap().stuck = true;
        let mut close = CloseDoor::new();
        rig.start(&mut close, &oac("close", &["Fridge", "rightHand"]), &config()).unwrap();
        assert_eq!(rig.run(&mut close, 3000).0, Status::Failed(FailureReason::DoorDidNotClose));
        assert_eq!(rig.stm.value("Fridge", "objOpen"), None, "nothing written");
    }

    #[test]
    fn door_skills_check_hand_location_and_configuration() {
        let mut rig = Rig::kitchen().with_fridge();
        let cup = rig.add_object("cup1", [0.0; 3], [0.08, 0.08, 0.1]);
        rig.give(cup, RIGHT_HAND);
        let mut close = CloseDoor::new();
        let oac_close = oac("close", &["Fridge", "rightHand"]);
        assert_eq!(rig.start(&mut close, &oac_close, &config()), Err(FailureReason::HandNotEmpty));
        let mut open = OpenDoor::new();
        let odd = config_with("mode", sym("sideways"));
        let oac_open = oac("open-partial", &["Fridge", "leftHand"]);
        assert_eq!(rig.start(&mut open, &oac_open, &odd), Err(FailureReason::InvalidCommand));
        // Without configuration the OAC name decides.
        rig.start(&mut open, &oac_open, &config()).unwrap();
        assert_eq!(open.motion().mode(), DoorMode::Partial);
        rig.stm.unset("Fridge", "door.hinge");
        assert_eq!(rig.start(&mut open, &oac_open, &config()), Err(FailureReason::WrongLocation));
        let mut at_stove = Rig::kitchen();
        at_stove.stm.set("Fridge", "isLocation", Value::Bool(true), 0).unwrap();
        assert_eq!(at_stove.start(&mut open, &oac_open, &config()), Err(FailureReason::WrongLocation));
    }
}
