//! `Grasp` (OACs `grasp`, `grasp-from`, `remove-from`) and `BoxGrasp` (`grasp` of
//! the objects VisualGrasp does not know, thesis 5.2): closed-loop visual servoing
//! of one hand onto the perceived object centre `x.ivt.world_point`, re-read (and
//! smoothed) every tick while it is fresh.
//!
//! State machine, shared by both skills ([`GraspCore`]):
//! `PreGrasp` (fingers open, hand to the pre-grasp point) → `Approach` (slowly onto
//! the grasp point) → `Close` (`closed-on-object` → on, `closed-empty` →
//! `GraspMissed`) → `Lift` → `Retract` (fingers must stay on the object, else
//! `ObjectSlipped`) → success, writing `inHand`/`handEmpty` and removing
//! `objLocation`, `onSurface`, `onTopOf`. While servoing, a target not seen for
//! [`TARGET_LOST_TICKS`] → `TargetNotSeen`.
//!
//! Approaches ([`Approach`]): `front` (Grasp on a surface: pre-grasp in front of and
//! above the object, lift up), `horizontal` (remove-from in the fridge: straight in
//! at the object's height and straight out, no room above), `top` (BoxGrasp:
//! top-down onto the upper part of the box, with a higher pre-grasp for the wider
//! opening). LTM configuration `approach` = `front`/`horizontal`/`top` overrides
//! the default.

use spoac_ipc_schema::{ActionConfigResponse, FailureReason, GripCommand, GripState, Name, OacInstance, Value};

use crate::action::{Action, ActionContext, Status};
use crate::body::{self, ARM_SPEED_M_S, FINE_SPEED_M_S, GRIP_TIMEOUT_TICKS, REACH_TIMEOUT_TICKS, TICK_NS, Ticks};
use crate::geom::{self, UP, Vec3};

/// A sighting counts as fresh for servoing up to this age (ns): two ticks.
pub const TARGET_FRESH_NS: u64 = 2 * TICK_NS;
/// Ticks without a fresh sighting while servoing before `TargetNotSeen` (1 s).
pub const TARGET_LOST_TICKS: u32 = 30;
/// Weight of a new sighting in the smoothed target (noise filter).
pub const TARGET_SMOOTHING: f32 = 0.3;
/// The hand closes when within this distance of the grasp point (m).
pub const GRASP_TOLERANCE_M: f32 = 0.015;
/// Front approach: pre-grasp distance in front of the object (m).
pub const PREGRASP_DISTANCE_M: f32 = 0.12;
/// Front approach: pre-grasp height above the object centre (m).
pub const PREGRASP_LIFT_M: f32 = 0.05;
/// Horizontal (fridge) approach: pre-grasp distance in front (m).
pub const FRIDGE_PREGRASP_DISTANCE_M: f32 = 0.15;
/// Horizontal (fridge) approach: lift off the shelf before pulling out (m).
pub const FRIDGE_LIFT_M: f32 = 0.02;
/// Horizontal (fridge) approach: pull back out of the fridge (m).
pub const FRIDGE_RETRACT_M: f32 = 0.25;
/// Top-down approach: pre-grasp height above the grasp point (m).
pub const BOX_PREGRASP_HEIGHT_M: f32 = 0.15;
/// Top-down approach: how far below the box's top the fingers close (m).
pub const BOX_GRIP_DEPTH_M: f32 = 0.04;
/// Lift after closing (m).
pub const LIFT_M: f32 = 0.08;
/// Retract toward the body after lifting (m).
pub const RETRACT_M: f32 = 0.15;

/// How the hand approaches the object.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Approach {
    /// From the robot's side, pre-grasp above and in front; lift up afterwards.
    #[default]
    Front,
    /// Straight in at the object's height and straight out (inside the fridge).
    Horizontal,
    /// From above, onto the upper part of a box.
    TopDown,
}

impl Approach {
    /// The LTM configuration symbol.
    pub fn from_symbol(symbol: &str) -> Option<Approach> {
        match symbol {
            "front" => Some(Approach::Front),
            "horizontal" => Some(Approach::Horizontal),
            "top" => Some(Approach::TopDown),
            _ => None,
        }
    }
}

/// Where a grasp is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum GraspPhase {
    /// Not started.
    #[default]
    Idle,
    /// Fingers open, hand to the pre-grasp point.
    PreGrasp,
    /// Slowly onto the grasp point.
    Approach,
    /// Fingers closing.
    Close,
    /// Lifting the object.
    Lift,
    /// Pulling the object toward the body.
    Retract,
    /// Finished.
    Done,
}

/// The visual-servoing grasp shared by [`Grasp`] and [`BoxGrasp`].
#[derive(Debug, Clone, Copy, Default)]
pub struct GraspCore {
    object: Name,
    hand: usize,
    approach: Approach,
    /// Horizontal unit direction from the base toward the object (fixed at start).
    dir: Vec3,
    size: Vec3,
    /// Smoothed perceived object centre.
    target: Vec3,
    lift_goal: Vec3,
    retract_goal: Vec3,
    unseen: Ticks,
    phase: GraspPhase,
    phase_ticks: Ticks,
}

impl GraspCore {
    const fn new() -> GraspCore {
        GraspCore {
            object: Name::EMPTY,
            hand: 0,
            approach: Approach::Front,
            dir: [1.0, 0.0, 0.0],
            size: [0.0; 3],
            target: [0.0; 3],
            lift_goal: [0.0; 3],
            retract_goal: [0.0; 3],
            unseen: Ticks(0),
            phase: GraspPhase::Idle,
            phase_ticks: Ticks(0),
        }
    }

    /// The current phase.
    pub fn phase(&self) -> GraspPhase {
        self.phase
    }

    /// The approach in use.
    pub fn approach(&self) -> Approach {
        self.approach
    }

    fn start(
        &mut self,
        oac: &OacInstance,
        config: &ActionConfigResponse,
        ctx: &mut ActionContext<'_>,
        default_approach: Approach,
    ) -> Result<(), FailureReason> {
        let [object, location, hand] = body::params::<3>(oac)?;
        let hand = body::require_hand(&hand)?;
        body::require_object(ctx.stm, &object)?;
        body::require_object(ctx.stm, &location)?;
        body::require_robot_at(ctx.stm, &location)?;
        if body::hand_busy(ctx, hand) {
            return Err(FailureReason::HandNotEmpty);
        }
        let (point, _age) =
            body::perceived_vec3(ctx, object.as_str(), "ivt.world_point").ok_or(FailureReason::TargetNotSeen)?;
        let approach = match config.config_value("approach") {
            Some(Value::Symbol(s)) => Approach::from_symbol(s.as_str()).unwrap_or(default_approach),
            _ => default_approach,
        };
        *self = GraspCore {
            object,
            hand,
            approach,
            dir: body::direction_from_base(ctx, point),
            size: ctx.stm.vec3(object.as_str(), "ivt.size").unwrap_or([0.0; 3]),
            target: point,
            phase: GraspPhase::PreGrasp,
            ..GraspCore::new()
        };
        Ok(())
    }

    fn grasp_point(&self) -> Vec3 {
        match self.approach {
            Approach::Front | Approach::Horizontal => self.target,
            Approach::TopDown => geom::add_scaled(self.target, UP, (self.size[2] * 0.5 - BOX_GRIP_DEPTH_M).max(0.0)),
        }
    }

    fn pregrasp_point(&self) -> Vec3 {
        let grasp = self.grasp_point();
        match self.approach {
            Approach::Front => {
                geom::add_scaled(geom::add_scaled(grasp, self.dir, -PREGRASP_DISTANCE_M), UP, PREGRASP_LIFT_M)
            }
            Approach::Horizontal => geom::add_scaled(grasp, self.dir, -FRIDGE_PREGRASP_DISTANCE_M),
            Approach::TopDown => geom::add_scaled(grasp, UP, BOX_PREGRASP_HEIGHT_M),
        }
    }

    fn enter(&mut self, phase: GraspPhase) {
        self.phase = phase;
        self.phase_ticks = Ticks(0);
    }

    fn fail(&mut self, ctx: &mut ActionContext<'_>, reason: FailureReason) -> Status {
        body::hold_arm(ctx, self.hand);
        self.phase = GraspPhase::Done;
        Status::Failed(reason)
    }

    /// Follows the object while it is seen; `false` when it has been lost too long.
    fn track(&mut self, ctx: &ActionContext<'_>) -> bool {
        match body::fresh_vec3(ctx, self.object.as_str(), "ivt.world_point", TARGET_FRESH_NS) {
            Some(point) => {
                self.target = geom::smooth(self.target, point, TARGET_SMOOTHING);
                self.unseen = Ticks(0);
                true
            }
            None => self.unseen.bump() <= TARGET_LOST_TICKS,
        }
    }

    fn write_effects(&self, ctx: &mut ActionContext<'_>) -> Result<(), FailureReason> {
        let x = self.object.as_str();
        body::write(ctx.stm, x, "inHand", body::hand_ref(self.hand), ctx.now_ns)?;
        body::write(ctx.stm, body::hand_id(self.hand), "handEmpty", Value::Bool(false), ctx.now_ns)?;
        ctx.stm.unset(x, "objLocation");
        ctx.stm.unset(x, "onSurface");
        ctx.stm.unset(x, "onTopOf");
        Ok(())
    }

    fn tick(&mut self, ctx: &mut ActionContext<'_>) -> Status {
        let hand = self.hand;
        body::hold_base(ctx);
        body::hold_arm(ctx, body::other_hand(hand));
        let elapsed = self.phase_ticks.bump();
        let at = body::hand_position(ctx, hand);
        let grip = body::hand_grip(ctx, hand);
        match self.phase {
            GraspPhase::Idle | GraspPhase::Done => {
                body::hold_all(ctx);
                return Status::Failed(FailureReason::InvalidCommand);
            }
            GraspPhase::PreGrasp | GraspPhase::Approach => {
                if !self.track(ctx) {
                    return self.fail(ctx, FailureReason::TargetNotSeen);
                }
                body::look_at(ctx, self.target);
                if elapsed > REACH_TIMEOUT_TICKS {
                    return self.fail(ctx, FailureReason::Timeout);
                }
                if self.phase == GraspPhase::PreGrasp {
                    let goal = self.pregrasp_point();
                    body::reach(ctx, hand, goal, ARM_SPEED_M_S, GripCommand::Open);
                    if geom::dist(at, goal) <= body::REACH_TOLERANCE_M && grip == GripState::Open {
                        self.enter(GraspPhase::Approach);
                    }
                } else {
                    let goal = self.grasp_point();
                    body::reach(ctx, hand, goal, FINE_SPEED_M_S, GripCommand::Open);
                    if geom::dist(at, goal) <= GRASP_TOLERANCE_M {
                        self.enter(GraspPhase::Close);
                    }
                }
            }
            GraspPhase::Close => {
                body::look_at(ctx, self.target);
                body::hold_arm_grip(ctx, hand, GripCommand::Close);
                match grip {
                    GripState::ClosedOnObject => {
                        self.lift_goal = match self.approach {
                            Approach::Horizontal => geom::add_scaled(at, UP, FRIDGE_LIFT_M),
                            Approach::Front | Approach::TopDown => geom::add_scaled(at, UP, LIFT_M),
                        };
                        let back = if self.approach == Approach::Horizontal { FRIDGE_RETRACT_M } else { RETRACT_M };
                        self.retract_goal = geom::add_scaled(self.lift_goal, self.dir, -back);
                        self.enter(GraspPhase::Lift);
                    }
                    GripState::ClosedEmpty => return self.fail(ctx, FailureReason::GraspMissed),
                    GripState::Open | GripState::Moving if elapsed > GRIP_TIMEOUT_TICKS => {
                        return self.fail(ctx, FailureReason::Timeout);
                    }
                    GripState::Open | GripState::Moving => {}
                }
            }
            GraspPhase::Lift | GraspPhase::Retract => {
                if grip != GripState::ClosedOnObject {
                    return self.fail(ctx, FailureReason::ObjectSlipped);
                }
                if elapsed > REACH_TIMEOUT_TICKS {
                    return self.fail(ctx, FailureReason::Timeout);
                }
                let goal = if self.phase == GraspPhase::Lift { self.lift_goal } else { self.retract_goal };
                body::reach(ctx, hand, goal, ARM_SPEED_M_S, GripCommand::Close);
                body::look_at(ctx, goal);
                if geom::dist(at, goal) <= body::REACH_TOLERANCE_M {
                    if self.phase == GraspPhase::Lift {
                        self.enter(GraspPhase::Retract);
                    } else {
                        body::hold_arm(ctx, hand);
                        self.phase = GraspPhase::Done;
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
}

/// Grasp of an object VisualGrasp knows (cups, the juice carton), from a surface
/// or out of the fridge.
#[derive(Debug, Clone, Copy, Default)]
pub struct Grasp {
    core: GraspCore,
}

impl Grasp {
    /// An unstarted Grasp.
    pub const fn new() -> Grasp {
        Grasp { core: GraspCore::new() }
    }

    /// The shared state machine.
    pub fn core(&self) -> &GraspCore {
        &self.core
    }
}

impl Action for Grasp {
    fn start(
        &mut self,
        oac: &OacInstance,
        config: &ActionConfigResponse,
        ctx: &mut ActionContext<'_>,
    ) -> Result<(), FailureReason> {
        let default = if oac.name == "remove-from" { Approach::Horizontal } else { Approach::Front };
        self.core.start(oac, config, ctx, default)
    }

    fn tick(&mut self, ctx: &mut ActionContext<'_>) -> Status {
        self.core.tick(ctx)
    }

    fn pause(&mut self, ctx: &mut ActionContext<'_>) {
        body::hold_all(ctx);
    }

    fn abort(&mut self, ctx: &mut ActionContext<'_>) {
        body::hold_all(ctx);
    }
}

/// Grasp of an unknown box (`sprueflasche`, `burti`): top-down, wider opening.
#[derive(Debug, Clone, Copy, Default)]
pub struct BoxGrasp {
    core: GraspCore,
}

impl BoxGrasp {
    /// An unstarted BoxGrasp.
    pub const fn new() -> BoxGrasp {
        BoxGrasp { core: GraspCore::new() }
    }

    /// The shared state machine.
    pub fn core(&self) -> &GraspCore {
        &self.core
    }
}

impl Action for BoxGrasp {
    fn start(
        &mut self,
        oac: &OacInstance,
        config: &ActionConfigResponse,
        ctx: &mut ActionContext<'_>,
    ) -> Result<(), FailureReason> {
        self.core.start(oac, config, ctx, Approach::TopDown)
    }

    fn tick(&mut self, ctx: &mut ActionContext<'_>) -> Status {
        self.core.tick(ctx)
    }

    fn pause(&mut self, ctx: &mut ActionContext<'_>) {
        body::hold_all(ctx);
    }

    fn abort(&mut self, ctx: &mut ActionContext<'_>) {
        body::hold_all(ctx);
    }
}
