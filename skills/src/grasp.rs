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
//! `objLocation`, `onSurface`, `onTopOf` (and the private `grasp.offset`, where in
//! the hand the object sits). While servoing, a target not seen for
//! [`TARGET_LOST_TICKS`] → `TargetNotSeen`; a target perception places on the
//! floor (`onFloor`: it fell) → `WrongLocation` at once.
//!
//! A target STM last saw more than its decay horizon ago is looked at first
//! (`Verify`: the arm holds, the head turns to the last sighting) for up to
//! [`TARGET_LOST_TICKS`]; a target never seen is refused at start. A target the
//! camera looked at and did not see is negative evidence, as after a sweep: when
//! STM places the object at the grasp's location, that location is forgotten
//! (`objLocation`, `onSurface`, `onTopOf`), so the planner does not plan the same
//! grasp again and the search controller goes looking for it.
//!
//! Approaches ([`Approach`]): `front` (Grasp on a surface: pre-grasp in front of and
//! above the object, lift up), `horizontal` (remove-from in the fridge: straight in
//! at the object's height and straight out, no room above), `top` (BoxGrasp:
//! top-down onto the upper part of the box, with a higher pre-grasp for the wider
//! opening). LTM configuration `approach` = `front`/`horizontal`/`top` overrides
//! the default.

use spoac_ipc_schema::keys;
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
/// Top-down approach: the fingers close at most this far above the box's centre
/// (m), so the grip holds its centre of mass (the hand's capture radius is 4 cm).
pub const BOX_GRIP_ABOVE_CENTRE_MAX_M: f32 = 0.02;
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
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Default)]
pub enum GraspPhase {
    /// Not started.
    #[default]
    Idle,
    /// Arm still, the head on the last sighting, waiting for a fresh one.
    Verify,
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
    /// The workspace the OAC grasps at (its second parameter).
    location: Name,
    hand: usize,
    approach: Approach,
    /// Horizontal unit direction from the base toward the object (fixed at start).
    dir: Vec3,
    size: Vec3,
    /// Smoothed perceived object centre.
    target: Vec3,
    lift_goal: Vec3,
    retract_goal: Vec3,
    /// Hand tool point minus object centre when the fingers closed.
    grip_offset: Vec3,
    unseen: Ticks,
    phase: GraspPhase,
    phase_ticks: Ticks,
}

impl GraspCore {
    const fn new() -> GraspCore {
        GraspCore {
            object: Name::EMPTY,
            location: Name::EMPTY,
            hand: 0,
            approach: Approach::Front,
            dir: Vec3::X,
            size: Vec3::ZERO,
            target: Vec3::ZERO,
            lift_goal: Vec3::ZERO,
            retract_goal: Vec3::ZERO,
            grip_offset: Vec3::ZERO,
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
        // Seen within its decay horizon: servo at once; seen before: look first.
        let (point, phase) = match body::perceived_vec3(ctx, object.as_str(), keys::IVT_WORLD_POINT) {
            Some((point, _age)) => (point, GraspPhase::PreGrasp),
            None => (
                ctx.stm
                    .vec3(object.as_str(), keys::IVT_WORLD_POINT)
                    .map(Vec3::from)
                    .ok_or(FailureReason::TargetNotSeen)?,
                GraspPhase::Verify,
            ),
        };
        let approach = match config.config_value(keys::config::APPROACH) {
            Some(Value::Symbol(s)) => Approach::from_symbol(s.as_str()).unwrap_or(default_approach),
            _ => default_approach,
        };
        *self = GraspCore {
            object,
            location,
            hand,
            approach,
            dir: body::direction_from_base(ctx, point),
            size: ctx.stm.vec3(object.as_str(), keys::IVT_SIZE).map_or(Vec3::ZERO, Vec3::from),
            target: point,
            phase,
            ..GraspCore::new()
        };
        Ok(())
    }

    fn grasp_point(&self) -> Vec3 {
        match self.approach {
            Approach::Front | Approach::Horizontal => self.target,
            Approach::TopDown => {
                let above = (self.size[2] * 0.5 - BOX_GRIP_DEPTH_M).clamp(0.0, BOX_GRIP_ABOVE_CENTRE_MAX_M);
                self.target + UP * above
            }
        }
    }

    fn pregrasp_point(&self) -> Vec3 {
        let grasp = self.grasp_point();
        match self.approach {
            Approach::Front => grasp + self.dir * -PREGRASP_DISTANCE_M + UP * PREGRASP_LIFT_M,
            Approach::Horizontal => grasp + self.dir * -FRIDGE_PREGRASP_DISTANCE_M,
            Approach::TopDown => grasp + UP * BOX_PREGRASP_HEIGHT_M,
        }
    }

    fn enter(&mut self, phase: GraspPhase) {
        self.phase = phase;
        self.phase_ticks = Ticks(0);
    }

    fn fail(&mut self, ctx: &mut ActionContext<'_>, reason: FailureReason) -> Status {
        body::hold_arm(ctx, self.hand);
        self.phase = GraspPhase::Done;
        if reason == FailureReason::TargetNotSeen
            && ctx.stm.value(self.object.as_str(), keys::OBJ_LOCATION) == Some(Value::Ref(self.location))
        {
            // The camera looked where STM places it and did not see it there.
            for key in crate::look::LOCATION_FACTS {
                ctx.stm.unset(self.object.as_str(), key);
            }
        }
        Status::Failed(reason)
    }

    /// Follows the object while it is seen; `false` when it has been lost too long.
    fn track(&mut self, ctx: &ActionContext<'_>) -> bool {
        match body::fresh_vec3(ctx, self.object.as_str(), keys::IVT_WORLD_POINT, TARGET_FRESH_NS) {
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
        body::write(ctx.stm, x, keys::IN_HAND, body::hand_ref(self.hand), ctx.now_ns)?;
        body::write(ctx.stm, body::hand_id(self.hand), keys::HAND_EMPTY, Value::Bool(false), ctx.now_ns)?;
        body::write(ctx.stm, x, body::GRASP_OFFSET_KEY, Value::Vec3(self.grip_offset.to_array()), ctx.now_ns)?;
        ctx.stm.unset(x, keys::OBJ_LOCATION);
        ctx.stm.unset(x, keys::ON_SURFACE);
        ctx.stm.unset(x, keys::ON_TOP_OF);
        ctx.stm.unset(x, keys::ON_FLOOR);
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
            GraspPhase::Verify => {
                body::hold_arm(ctx, hand);
                body::look_at(ctx, self.target);
                if let Some(point) = body::fresh_vec3(ctx, self.object.as_str(), keys::IVT_WORLD_POINT, TARGET_FRESH_NS)
                {
                    self.target = point;
                    self.unseen = Ticks(0);
                    self.dir = body::direction_from_base(ctx, point);
                    self.enter(GraspPhase::PreGrasp);
                } else if elapsed > TARGET_LOST_TICKS {
                    return self.fail(ctx, FailureReason::TargetNotSeen);
                }
            }
            GraspPhase::PreGrasp | GraspPhase::Approach => {
                if !self.track(ctx) {
                    return self.fail(ctx, FailureReason::TargetNotSeen);
                }
                if ctx.stm.bool(self.object.as_str(), keys::ON_FLOOR) == Some(true) {
                    // It fell while the hand was on its way: it is no longer at
                    // the grasp's workspace, and the arm does not reach the floor.
                    return self.fail(ctx, FailureReason::WrongLocation);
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
                        self.grip_offset = at - self.target;
                        self.lift_goal = match self.approach {
                            Approach::Horizontal => at + UP * FRIDGE_LIFT_M,
                            Approach::Front | Approach::TopDown => at + UP * LIFT_M,
                        };
                        let back = if self.approach == Approach::Horizontal { FRIDGE_RETRACT_M } else { RETRACT_M };
                        self.retract_goal = self.lift_goal + self.dir * -back;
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rig::{Rig, config, config_with, oac, sym};
    use spoac_ipc_schema::{LEFT_HAND, RIGHT_HAND};

    const CUP: [f32; 3] = [0.55, -0.15, 0.95];
    const CUP_SIZE: [f32; 3] = [0.08, 0.08, 0.10];

    fn rig_with_cup() -> (Rig, usize) {
        let mut rig = Rig::kitchen();
        let cup = rig.add_object("cup1", CUP, CUP_SIZE);
        rig.stm.set("cup1", "objLocation", Value::Ref(Name::new("Stove").unwrap()), 0).unwrap();
        rig.stm.set("cup1", "onSurface", Value::Bool(true), 0).unwrap();
        (rig, cup)
    }

    fn run_until_phase(rig: &mut Rig, grasp: &mut Grasp, phase: GraspPhase) {
        for _ in 0..2000 {
            if grasp.core().phase() == phase {
                return;
            }
            assert_eq!(rig.run(grasp, 1).0, Status::Running);
        }
        panic!("never reached {phase:?}");
    }

    #[test]
    fn grasp_servos_onto_the_cup_closes_and_writes_in_hand() {
        let (mut rig, cup) = rig_with_cup();
        let mut grasp = Grasp::new();
        rig.start(&mut grasp, &oac("grasp", &["cup1", "Stove", "rightHand"]), &config()).unwrap();
        assert_eq!(grasp.core().approach(), Approach::Front);
        let (status, ticks) = rig.run(&mut grasp, 2000);
        assert_eq!(status, Status::Succeeded, "after {ticks} ticks");
        assert_eq!(rig.stm.reference("cup1", "inHand").unwrap().as_str(), "rightHand");
        assert_eq!(rig.stm.bool("rightHand", "handEmpty"), Some(false));
        assert_eq!(rig.stm.value("cup1", "objLocation"), None);
        assert_eq!(rig.stm.value("cup1", "onSurface"), None);
        assert_eq!(rig.sensors.hands[RIGHT_HAND].grip, GripState::ClosedOnObject);
        assert!(rig.objects[cup].pos[2] > CUP[2] + LIFT_M * 0.8, "lifted: {:?}", rig.objects[cup].pos);
        assert_eq!(rig.stm.bool("leftHand", "handEmpty"), Some(true), "the other hand is untouched");
    }

    #[test]
    fn the_servo_follows_an_object_that_moves_while_seen() {
        let (mut rig, cup) = rig_with_cup();
        let mut grasp = Grasp::new();
        rig.start(&mut grasp, &oac("grasp", &["cup1", "Stove", "leftHand"]), &config()).unwrap();
        run_until_phase(&mut rig, &mut grasp, GraspPhase::Approach);
        rig.objects[cup].pos = [CUP[0], CUP[1] + 0.05, CUP[2]];
        assert_eq!(rig.run(&mut grasp, 2000).0, Status::Succeeded);
        assert_eq!(rig.stm.reference("cup1", "inHand").unwrap().as_str(), "leftHand");
    }

    #[test]
    fn a_target_that_is_no_longer_seen_fails_with_target_not_seen() {
        let (mut rig, cup) = rig_with_cup();
        let mut grasp = Grasp::new();
        rig.start(&mut grasp, &oac("grasp", &["cup1", "Stove", "rightHand"]), &config()).unwrap();
        rig.objects[cup].visible = false;
        let (status, ticks) = rig.run(&mut grasp, 2000);
        assert_eq!(status, Status::Failed(FailureReason::TargetNotSeen));
        assert!(ticks > TARGET_LOST_TICKS, "a short dropout is tolerated ({ticks} ticks)");
        assert_eq!(rig.stm.bool("rightHand", "handEmpty"), Some(true), "no effect written");
    }

    #[test]
    fn a_target_lost_where_stm_places_it_is_forgotten_there() {
        let (mut rig, cup) = rig_with_cup();
        let mut grasp = Grasp::new();
        rig.start(&mut grasp, &oac("grasp", &["cup1", "Stove", "rightHand"]), &config()).unwrap();
        // A person takes the cup away while the hand approaches.
        rig.objects[cup].visible = false;
        assert_eq!(rig.run(&mut grasp, 2000).0, Status::Failed(FailureReason::TargetNotSeen));
        for key in crate::look::LOCATION_FACTS {
            assert!(rig.stm.value("cup1", key).is_none(), "{key} is negative evidence now");
        }
        assert_eq!(rig.stm.bool("cup1", "isObject"), Some(true), "the object is still known (lost)");
    }

    #[test]
    fn a_target_that_falls_to_the_floor_fails_the_grasp_at_once() {
        let (mut rig, _) = rig_with_cup();
        let mut grasp = Grasp::new();
        rig.start(&mut grasp, &oac("grasp", &["cup1", "Stove", "rightHand"]), &config()).unwrap();
        run_until_phase(&mut rig, &mut grasp, GraspPhase::PreGrasp);
        assert_eq!(rig.run(&mut grasp, 3).0, Status::Running);
        // Perception saw it below every surface (the IVT perceptor's `onFloor`).
        rig.stm.set("cup1", "onFloor", Value::Bool(true), rig.now_ns).unwrap();
        assert_eq!(rig.run(&mut grasp, 1), (Status::Failed(FailureReason::WrongLocation), 1));
        assert_eq!(rig.stm.bool("rightHand", "handEmpty"), Some(true), "no effect written");
    }

    #[test]
    fn a_target_placed_elsewhere_keeps_its_location_when_the_grasp_misses_it() {
        let (mut rig, cup) = rig_with_cup();
        rig.stm.set("cup1", "objLocation", Value::Ref(Name::new("Sideboard").unwrap()), rig.now_ns).unwrap();
        let mut grasp = Grasp::new();
        rig.start(&mut grasp, &oac("grasp", &["cup1", "Stove", "rightHand"]), &config()).unwrap();
        rig.objects[cup].visible = false;
        assert_eq!(rig.run(&mut grasp, 2000).0, Status::Failed(FailureReason::TargetNotSeen));
        assert_eq!(rig.stm.reference("cup1", "objLocation").unwrap().as_str(), "Sideboard", "not looked at there");
    }

    /// A rig whose STM lets sightings decay after 5 s, as the scenario does.
    fn rig_with_decaying_sightings() -> (Rig, usize) {
        let (mut rig, cup) = rig_with_cup();
        let mut decay = spoac_memory::DecayTable::new(0);
        decay.set("ivt.world_point", 5_000).unwrap();
        let mut stm = spoac_memory::Stm::new(decay);
        for object in rig.stm.objects() {
            for property in object.properties() {
                stm.set(object.id().as_str(), property.key.as_str(), property.value, property.stamp_ns).unwrap();
            }
        }
        rig.stm = stm;
        (rig, cup)
    }

    #[test]
    fn a_sighting_older_than_its_horizon_is_looked_at_before_the_arm_moves() {
        let (mut rig, cup) = rig_with_decaying_sightings();
        rig.objects[cup].visible = false;
        rig.now_ns += 6_000_000_000; // the last sighting is 6 s old
        let mut grasp = Grasp::new();
        rig.start(&mut grasp, &oac("grasp", &["cup1", "Stove", "rightHand"]), &config()).unwrap();
        assert_eq!(grasp.core().phase(), GraspPhase::Verify);
        let rest = rig.sensors.hands[spoac_ipc_schema::RIGHT_HAND].position;
        for _ in 0..5 {
            assert_eq!(rig.run(&mut grasp, 1).0, Status::Running);
        }
        assert_eq!(rig.sensors.hands[spoac_ipc_schema::RIGHT_HAND].position, rest, "the arm waits");
        // Seen again: the grasp goes on and succeeds.
        rig.objects[cup].visible = true;
        assert_eq!(rig.run(&mut grasp, 2000).0, Status::Succeeded);
        assert_eq!(rig.stm.reference("cup1", "inHand").unwrap().as_str(), "rightHand");
    }

    #[test]
    fn a_stale_sighting_that_is_not_confirmed_fails_as_negative_evidence() {
        let (mut rig, cup) = rig_with_decaying_sightings();
        rig.objects[cup].visible = false;
        rig.now_ns += 6_000_000_000;
        let mut grasp = Grasp::new();
        rig.start(&mut grasp, &oac("grasp", &["cup1", "Stove", "rightHand"]), &config()).unwrap();
        let (status, ticks) = rig.run(&mut grasp, 2000);
        assert_eq!(status, Status::Failed(FailureReason::TargetNotSeen));
        assert!(ticks > TARGET_LOST_TICKS, "looked for a second ({ticks} ticks)");
        assert!(rig.stm.value("cup1", "objLocation").is_none());
    }

    #[test]
    fn an_object_never_seen_is_refused_at_start() {
        let mut rig = Rig::kitchen();
        rig.stm.set("cup9", "isObject", Value::Bool(true), 0).unwrap();
        let mut grasp = Grasp::new();
        let oac = oac("grasp", &["cup9", "Stove", "rightHand"]);
        assert_eq!(rig.start(&mut grasp, &oac, &config()), Err(FailureReason::TargetNotSeen));
    }

    #[test]
    fn closing_on_nothing_fails_with_grasp_missed() {
        let (mut rig, cup) = rig_with_cup();
        let mut grasp = Grasp::new();
        rig.start(&mut grasp, &oac("grasp", &["cup1", "Stove", "rightHand"]), &config()).unwrap();
        run_until_phase(&mut rig, &mut grasp, GraspPhase::Close);
        // A person takes the cup away just as the fingers close.
        rig.objects[cup].pos = [2.0, 2.0, 0.9];
        rig.objects[cup].visible = false;
        assert_eq!(rig.run(&mut grasp, 200).0, Status::Failed(FailureReason::GraspMissed));
        assert_eq!(rig.stm.value("cup1", "inHand"), None);
    }

    #[test]
    fn an_object_slipping_while_lifting_fails_with_object_slipped() {
        let (mut rig, _) = rig_with_cup();
        let mut grasp = Grasp::new();
        rig.start(&mut grasp, &oac("grasp", &["cup1", "Stove", "rightHand"]), &config()).unwrap();
        run_until_phase(&mut rig, &mut grasp, GraspPhase::Lift);
        rig.slip_at_tick = Some(rig.tick + 3);
        assert_eq!(rig.run(&mut grasp, 200).0, Status::Failed(FailureReason::ObjectSlipped));
        assert_eq!(rig.stm.value("cup1", "inHand"), None);
    }

    #[test]
    fn a_busy_hand_or_the_wrong_place_is_refused() {
        let (mut rig, _) = rig_with_cup();
        let other = rig.add_object("cup2", [0.1, -0.25, 0.9], CUP_SIZE);
        rig.give(other, RIGHT_HAND);
        let mut grasp = Grasp::new();
        let right = oac("grasp", &["cup1", "Stove", "rightHand"]);
        assert_eq!(rig.start(&mut grasp, &right, &config()), Err(FailureReason::HandNotEmpty));
        let sideboard = oac("grasp", &["cup1", "Sideboard", "leftHand"]);
        assert_eq!(rig.start(&mut grasp, &sideboard, &config()), Err(FailureReason::WrongLocation));
        let no_hand = oac("grasp", &["cup1", "Stove", "cup2"]);
        assert_eq!(rig.start(&mut grasp, &no_hand, &config()), Err(FailureReason::UnknownObject));
        assert_eq!(rig.sensors.hands[LEFT_HAND].grip, GripState::Open);
    }

    #[test]
    fn grasp_from_a_stack_removes_on_top_of() {
        let (mut rig, _) = rig_with_cup();
        rig.stm.set("cup1", "onTopOf", Value::Ref(Name::new("cup0").unwrap()), 0).unwrap();
        let mut grasp = Grasp::new();
        rig.start(&mut grasp, &oac("grasp-from", &["cup1", "Stove", "rightHand"]), &config()).unwrap();
        assert_eq!(rig.run(&mut grasp, 2000).0, Status::Succeeded);
        assert_eq!(rig.stm.value("cup1", "onTopOf"), None);
    }

    #[test]
    fn remove_from_approaches_horizontally_at_the_object_height() {
        let (mut rig, _) = rig_with_cup();
        let mut grasp = Grasp::new();
        rig.start(&mut grasp, &oac("remove-from", &["cup1", "Stove", "rightHand"]), &config()).unwrap();
        assert_eq!(grasp.core().approach(), Approach::Horizontal);
        let mut max_z: f32 = 0.0;
        for _ in 0..2000 {
            let (status, _) = rig.run(&mut grasp, 1);
            if grasp.core().phase() <= GraspPhase::Approach {
                max_z = max_z.max(rig.motor.hands[RIGHT_HAND].target[2]);
            }
            if status != Status::Running {
                assert_eq!(status, Status::Succeeded);
                break;
            }
        }
        assert!((max_z - CUP[2]).abs() < 0.005, "never above the object inside the fridge: {max_z}");
    }

    #[test]
    fn box_grasp_comes_from_above_and_config_can_override_the_approach() {
        let mut rig = Rig::kitchen();
        rig.add_object("burti", [0.55, 0.1, 1.0], [0.07, 0.07, 0.20]);
        let mut grasp = BoxGrasp::new();
        rig.start(&mut grasp, &oac("grasp", &["burti", "Stove", "leftHand"]), &config()).unwrap();
        assert_eq!(grasp.core().approach(), Approach::TopDown);
        rig.run(&mut grasp, 1);
        let target = rig.motor.hands[LEFT_HAND].target;
        let grasp_z = 1.0 + BOX_GRIP_ABOVE_CENTRE_MAX_M;
        assert!((target[2] - (grasp_z + BOX_PREGRASP_HEIGHT_M)).abs() < 1e-3, "pre-grasp above the box: {target:?}");
        assert!(geom::dist_xy(target, [0.55, 0.1, 0.0]) < 0.01, "straight above it");
        assert_eq!(rig.run(&mut grasp, 2000).0, Status::Succeeded);

        let mut other = BoxGrasp::new();
        let (mut rig, _) = rig_with_cup();
        let cfg = config_with("approach", sym("front"));
        rig.start(&mut other, &oac("grasp", &["cup1", "Stove", "rightHand"]), &cfg).unwrap();
        assert_eq!(other.core().approach(), Approach::Front);
    }

    #[test]
    fn abort_holds_the_arm_without_opening_the_fingers() {
        let (mut rig, _) = rig_with_cup();
        let mut grasp = Grasp::new();
        rig.start(&mut grasp, &oac("grasp", &["cup1", "Stove", "rightHand"]), &config()).unwrap();
        run_until_phase(&mut rig, &mut grasp, GraspPhase::Lift);
        grasp.abort(&mut rig.ctx());
        let cmd = rig.motor.hands[RIGHT_HAND];
        assert_eq!((cmd.mode, cmd.grip), (spoac_ipc_schema::ArmMode::Hold, GripCommand::Keep));
        for _ in 0..10 {
            rig.step();
        }
        assert_eq!(rig.sensors.hands[RIGHT_HAND].grip, GripState::ClosedOnObject, "object not dropped");
    }
}
