//! Activity controllers (thesis 3.2.3, 4.5): they are told of every state change
//! of the executive, may veto or replace an OAC at `actionStarting`, inject or
//! enqueue OACs, and are asked for instructions when the queue runs empty.
//!
//! * [`PlannerBridge`] — the planner's side of the executive: it turns the CEA's
//!   state changes into `PlanCommand`s (`actionFinished`, `resetState`) for the
//!   planner (the planner's OACs arrive as `CeaCommand`s).
//! * [`SearchObjectsController`] — injects `look-around` after the robot reaches a
//!   new workspace, explores the workspaces when nothing graspable is known, and
//!   drives an idle robot that stands at no workspace to the nearest one.
//! * [`DropRecoveryController`] — an instinct: a held object that the hand no
//!   longer holds (the fingers opened or closed on nothing outside a manipulation)
//!   is taken out of the hand in STM and a `look-around` is injected to find it.
//!   Dropped where no surface is under the hand (on the way between workspaces),
//!   it is on the floor (`onFloor`): the head camera cannot see the floor at the
//!   robot's feet, and no sweep at a workspace would find it.
//!
//! Controllers run inside the 30 Hz loop: bounded work, no allocation; their
//! outputs go into a fixed [`Instructions`] buffer that the executive applies.

use spoac_ipc_schema::call::find_calls;
use spoac_ipc_schema::keys::{self, grip, ids};
use spoac_ipc_schema::{
    ActionOutcome, CeaEvent, CeaEventKind, FailureReason, Name, OacInstance, PlanCommand, PlanCommandKind, Value,
};
use spoac_memory::Stm;
use spoac_perception::kitchen::Surface;

use crate::fixed::FixedVec;
use crate::queue::OacQueue;

/// Controllers one scenario can enable.
pub const MAX_CONTROLLERS: usize = 4;
/// OACs controllers can inject or enqueue in one tick.
pub const MAX_INSTRUCTIONS_PER_TICK: usize = 8;
/// Plan commands controllers can emit in one tick.
pub const MAX_PLAN_COMMANDS_PER_TICK: usize = 16;
/// Workspaces the search controller keeps track of.
pub const MAX_SEARCH_LOCATIONS: usize = 8;
/// Objects a goal may name that the search looks for (the rest are ignored).
pub const MAX_WANTED_OBJECTS: usize = 8;

/// Objects the planner's goal names, while the planner reports that goal
/// unreachable (empty otherwise): the search looks for those STM does not know.
pub type WantedObjects = FixedVec<Name, MAX_WANTED_OBJECTS>;

/// The constants a PKS goal names as arguments of its atoms (`objLocation(cup1,
/// Sideboard)` → `cup1`, `Sideboard`), in order, without repeats; variables,
/// functions (`robotLocation = Stove`) and names that do not fit a [`Name`] are
/// skipped. Run by the I/O thread when a goal is announced, not in the loop.
pub fn goal_constants(goal: &str) -> WantedObjects {
    let mut out = WantedObjects::default();
    for atom in find_calls(goal) {
        for arg in atom.arg_texts().filter(|arg| !arg.starts_with('?')) {
            if let Ok(name) = Name::new(arg)
                && !out.contains_by(|n| *n == name)
            {
                let _ = out.push(name);
            }
        }
    }
    out
}

/// Names of the controllers a scenario may list: the registry's, which a test
/// ties to [`Controller::by_name`] and to what the LTM loader accepts.
pub const CONTROLLER_NAMES: [&str; 3] = keys::CONTROLLERS;

/// [`PlannerBridge`]'s name.
pub const PLANNER_BRIDGE: &str = keys::CONTROLLERS[0];
/// [`SearchObjectsController`]'s name.
pub const SEARCH_OBJECTS: &str = keys::CONTROLLERS[1];
/// [`DropRecoveryController`]'s name.
pub const DROP_RECOVERY: &str = keys::CONTROLLERS[2];
/// The thesis's names of the planner link ([`PlannerBridge`]), still accepted.
pub const PLANNER_BRIDGE_ALIASES: [&str; 2] = ["PlanNetwork", "IceNetwork"];

/// What the executive shows a controller.
#[derive(Debug, Clone, Copy)]
pub struct View<'a> {
    /// Short-term memory after this tick's perception.
    pub stm: &'a Stm,
    /// Monotonic time (ns).
    pub now_ns: u64,
    /// The tick.
    pub tick: u64,
    /// The running OAC (innermost), if any.
    pub running: Option<&'a OacInstance>,
    /// The OAC queue.
    pub queue: &'a OacQueue,
    /// What the planner's unreachable goal names (see [`WantedObjects`]).
    pub wanted: &'a WantedObjects,
}

impl View<'_> {
    /// Whether an OAC of this name is running or queued.
    pub fn has_pending(&self, name: &str) -> bool {
        self.running.is_some_and(|o| o.name == name) || self.queue.iter().any(|o| o.name == name)
    }
}

/// A controller's answer at `actionStarting`.
// `Replace` carries a whole OAC by value: the verdict is returned inside the loop,
// where boxing it would allocate.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Verdict {
    /// Let it start.
    Proceed,
    /// Do not run it (reported as stopped, reason `Vetoed`).
    Veto,
    /// Run this OAC instead.
    Replace(OacInstance),
}

/// Where a controller wants an OAC.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Placement {
    /// In front of the queue.
    Inject,
    /// At the back of the queue.
    Enqueue,
}

/// Outputs of the controllers in one tick, applied by the executive afterwards.
#[derive(Debug, Default, Clone)]
pub struct Instructions {
    /// OACs to inject or enqueue (instance id 0 = the executive assigns one).
    pub oacs: FixedVec<(Placement, OacInstance), MAX_INSTRUCTIONS_PER_TICK>,
    /// Commands for the planner.
    pub plan_commands: FixedVec<PlanCommand, MAX_PLAN_COMMANDS_PER_TICK>,
    /// Instructions refused because a buffer was full (reported in statistics).
    pub overflows: u32,
}

impl Instructions {
    /// Asks for `name(params…)` at `placement`.
    pub fn push_oac(&mut self, placement: Placement, name: &str, params: &[Name]) {
        let mut oac = OacInstance::NONE;
        let Ok(oac_name) = Name::new(name) else {
            self.overflows += 1;
            return;
        };
        oac.name = oac_name;
        for param in params {
            if oac.push_param(*param).is_err() {
                self.overflows += 1;
                return;
            }
        }
        if self.oacs.push((placement, oac)).is_err() {
            self.overflows += 1;
        }
    }

    fn push_plan_command(&mut self, command: PlanCommand) {
        if self.plan_commands.push(command).is_err() {
            self.overflows += 1;
        }
    }

    /// Forgets everything.
    pub fn clear(&mut self) {
        self.oacs.clear();
        self.plan_commands.clear();
    }
}

/// The lifecycle every controller implements; all hooks default to doing nothing.
pub trait ActivityController {
    /// The name a scenario uses for it.
    fn name(&self) -> &'static str;
    /// Every event the executive emits.
    fn on_event(&mut self, _event: &CeaEvent, _view: &View<'_>, _out: &mut Instructions) {}
    /// An OAC is about to start.
    fn action_starting(&mut self, _oac: &OacInstance, _view: &View<'_>, _out: &mut Instructions) -> Verdict {
        Verdict::Proceed
    }
    /// The queue is empty and nothing runs.
    fn need_instructions(&mut self, _view: &View<'_>, _out: &mut Instructions) {}
    /// Every tick after perception, with write access to STM (instincts).
    fn observe(&mut self, _stm: &mut Stm, _view_running: Option<&OacInstance>, _now_ns: u64, _out: &mut Instructions) {}
    /// The executive was reset.
    fn reset(&mut self) {}
}

/// Forwards the executive's state changes to the planner (the thesis's
/// `PlanNetwork` controller).
#[derive(Debug, Default, Clone)]
pub struct PlannerBridge {
    sequence: u64,
}

impl ActivityController for PlannerBridge {
    fn name(&self) -> &'static str {
        PLANNER_BRIDGE
    }

    fn on_event(&mut self, event: &CeaEvent, _view: &View<'_>, out: &mut Instructions) {
        let kind = match event.kind {
            CeaEventKind::ActionFinished | CeaEventKind::ActionStopped => PlanCommandKind::ActionFinished,
            CeaEventKind::Resetted => PlanCommandKind::ResetState,
            _ => return,
        };
        self.sequence += 1;
        let mut command = PlanCommand::simple(self.sequence, kind);
        command.action = event.action;
        command.outcome = event.outcome;
        command.reason = event.reason;
        out.push_plan_command(command);
    }
}

/// Looks around after arriving at a workspace; explores when nothing is known,
/// when a known object has been lost (no location, not in a hand: a sweep did
/// not find it where STM had it), or when the planner's goal is unreachable and
/// names an object STM does not know at all (never seen, or only assumed by the
/// planner's background knowledge), at most [`MAX_SEARCH_ROUNDS`] rounds per object.
#[derive(Debug, Default, Clone)]
pub struct SearchObjectsController {
    visited: FixedVec<Name, MAX_SEARCH_LOCATIONS>,
    searching_for: Option<Name>,
    rounds: u32,
    /// The last OAC that ended was a sweep (`look-around`) that finished: the
    /// robot's workspace has just been searched.
    just_swept: bool,
    /// Idle ticks in a row with the robot at no workspace (see [`NOWHERE_PATIENCE_TICKS`]).
    idle_nowhere: u32,
}

/// Idle ticks the robot may stand at no workspace (a move stopped or failed
/// half-way) before the search drives it to the nearest one: without a
/// `robotLocation` no OAC's precondition holds, so nobody else will (1 s at 30 Hz).
pub const NOWHERE_PATIENCE_TICKS: u32 = 30;

/// Rounds over the workspaces the search makes for one lost object before it
/// gives up (the planner then reports the goal unreachable and the robot waits).
pub const MAX_SEARCH_ROUNDS: u32 = 2;

/// The OAC that sweeps the head over the workspace (the library's name).
pub const LOOK_AROUND: &str = "look-around";
const MOVE: &str = "move";
/// Workspaces the search never explores (the operator's place).
const NOT_EXPLORED: [&str; 1] = [ids::DELIVER_NODE];

impl SearchObjectsController {
    /// The workspace whose standing pose is nearest to the robot's base.
    fn nearest_workspace(stm: &Stm) -> Option<Name> {
        let [x, y, _] = stm.vec3(ids::SELF, keys::BASE_POSE)?;
        stm.objects()
            .iter()
            .filter(|o| o.value(keys::IS_LOCATION) == Some(Value::Bool(true)))
            .filter_map(|o| match o.value(keys::BASE_POSE) {
                Some(Value::Vec3([lx, ly, _])) => Some((*o.id(), (lx - x).powi(2) + (ly - y).powi(2))),
                _ => None,
            })
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(id, _)| id)
    }

    fn knows_any_object(stm: &Stm) -> bool {
        stm.objects().iter().any(|o| o.value(keys::IS_OBJECT) == Some(Value::Bool(true)))
    }

    /// A known object with no location that no hand holds (and that was neither
    /// handed over nor seen on the floor: there, the planner knows where it is).
    fn lost_object(stm: &Stm) -> Option<Name> {
        stm.objects()
            .iter()
            .find(|o| {
                o.value(keys::IS_OBJECT) == Some(Value::Bool(true))
                    && o.get(keys::OBJ_LOCATION).is_none()
                    && o.get(keys::IN_HAND).is_none()
                    && o.value(keys::HANDED_OVER) != Some(Value::Bool(true))
                    && o.value(keys::ON_FLOOR) != Some(Value::Bool(true))
            })
            .map(|o| *o.id())
    }

    /// A wanted object STM knows nothing about (not an object, location or hand).
    fn unknown_wanted(stm: &Stm, wanted: &WantedObjects) -> Option<Name> {
        wanted
            .iter()
            .find(|name| {
                stm.object(name.as_str()).is_none_or(|o| {
                    [keys::IS_OBJECT, keys::IS_LOCATION, keys::IS_HAND]
                        .iter()
                        .all(|key| o.value(key) != Some(Value::Bool(true)))
                })
            })
            .copied()
    }
}

impl ActivityController for SearchObjectsController {
    fn name(&self) -> &'static str {
        SEARCH_OBJECTS
    }

    fn on_event(&mut self, event: &CeaEvent, view: &View<'_>, out: &mut Instructions) {
        if event.kind == CeaEventKind::ActionStarted {
            self.idle_nowhere = 0;
        }
        if matches!(event.kind, CeaEventKind::ActionFinished | CeaEventKind::ActionStopped) {
            self.just_swept = event.action.name == LOOK_AROUND && event.outcome == ActionOutcome::Succeeded;
        }
        let arrived = event.kind == CeaEventKind::ActionFinished
            && event.outcome == ActionOutcome::Succeeded
            && event.action.name == MOVE;
        if arrived {
            if let Some(target) = event.action.params().get(1)
                && !self.visited.contains_by(|v| v == target)
            {
                let _ = self.visited.push(*target);
            }
            if !view.has_pending(LOOK_AROUND) {
                out.push_oac(Placement::Inject, LOOK_AROUND, &[]);
            }
        }
    }

    fn need_instructions(&mut self, view: &View<'_>, out: &mut Instructions) {
        if view.stm.reference(ids::SELF, keys::ROBOT_LOCATION).is_none() {
            // Between workspaces nothing can be planned: after a moment of
            // patience (the planner may be sending its next step), drive to the
            // nearest one. GoTo drives from wherever the base is.
            self.idle_nowhere += 1;
            if self.idle_nowhere >= NOWHERE_PATIENCE_TICKS
                && !view.has_pending(MOVE)
                && let Some(nearest) = Self::nearest_workspace(view.stm)
            {
                self.idle_nowhere = 0;
                out.push_oac(Placement::Enqueue, MOVE, &[nearest, nearest]);
            }
            return;
        }
        self.idle_nowhere = 0;
        let lost = Self::lost_object(view.stm).or_else(|| Self::unknown_wanted(view.stm, view.wanted));
        if Self::knows_any_object(view.stm) && lost.is_none() {
            self.searching_for = None;
            return;
        }
        let Some(here) = view.stm.reference(ids::SELF, keys::ROBOT_LOCATION) else {
            return;
        };
        if let Some(object) = lost
            && self.searching_for != Some(object)
        {
            // A new search: every workspace; this one first unless a sweep of it has
            // just ended (a grasp that lost sight of the object, or a moment it was
            // hidden, is no sweep).
            self.searching_for = Some(object);
            self.rounds = 1;
            self.visited.clear();
            if self.just_swept {
                let _ = self.visited.push(here);
            }
        }
        if !self.visited.contains_by(|v| *v == here) {
            // Nothing known and this workspace not searched yet: look here first.
            let _ = self.visited.push(here);
            out.push_oac(Placement::Enqueue, LOOK_AROUND, &[]);
            return;
        }
        let next = view.stm.objects().iter().find(|o| {
            o.value(keys::IS_LOCATION) == Some(Value::Bool(true))
                && !NOT_EXPLORED.contains(&o.id().as_str())
                && !self.visited.contains_by(|v| v == o.id())
        });
        if let Some(next) = next {
            out.push_oac(Placement::Enqueue, MOVE, &[here, *next.id()]);
        } else if lost.is_some() && self.rounds < MAX_SEARCH_ROUNDS {
            // Every workspace swept without finding it: one more round.
            self.rounds += 1;
            self.visited.clear();
            let _ = self.visited.push(here);
        }
    }

    fn reset(&mut self) {
        self.visited.clear();
        self.searching_for = None;
        self.rounds = 0;
        self.just_swept = false;
        self.idle_nowhere = 0;
    }
}

/// OACs during which a hand legitimately opens or closes on nothing.
const MANIPULATIONS: [&str; 9] =
    ["grasp", "grasp-from", "remove-from", "put-down", "pass-object", "hand-over", "receive", "open-partial", "close"];

/// A hand this close (m) outside a surface's footprint may still drop an object
/// onto it (the object's own size, a tumble): only a drop farther from every
/// surface is taken to land on the floor.
pub const DROP_SURFACE_MARGIN_M: f32 = 0.1;

/// Instinct: notices a dropped object and injects a search for it.
#[derive(Debug, Default, Clone)]
pub struct DropRecoveryController {
    /// Objects the controller has recovered (for tests and statistics).
    pub recoveries: u64,
}

impl ActivityController for DropRecoveryController {
    fn name(&self) -> &'static str {
        DROP_RECOVERY
    }

    fn observe(&mut self, stm: &mut Stm, running: Option<&OacInstance>, now_ns: u64, out: &mut Instructions) {
        if running.is_some_and(|oac| MANIPULATIONS.iter().any(|m| oac.name == *m)) {
            return;
        }
        let mut dropped: Option<(Name, Name)> = None;
        for object in stm.objects() {
            let Some(Value::Ref(hand)) = object.value(keys::IN_HAND) else { continue };
            let grip = stm.reference(hand.as_str(), keys::HAND_GRIP);
            let holding = grip.is_none_or(|g| g == grip::CLOSED_ON_OBJECT || g == grip::MOVING);
            if !holding {
                dropped = Some((*object.id(), hand));
                break;
            }
        }
        let Some((object, hand)) = dropped else { return };
        stm.unset(object.as_str(), keys::IN_HAND);
        if stm.set(hand.as_str(), keys::HAND_EMPTY, Value::Bool(true), now_ns).is_err() {
            out.overflows += 1;
        }
        let over_a_surface = match stm.value(hand.as_str(), keys::HAND_POSITION) {
            Some(Value::Vec3([x, y, _])) => {
                Surface::ALL.iter().any(|s| *s != Surface::Floor && s.contains_xy(x, y, -DROP_SURFACE_MARGIN_M))
            }
            // Where the hand was is not known: a sweep decides.
            _ => true,
        };
        if !over_a_surface && stm.set(object.as_str(), keys::ON_FLOOR, Value::Bool(true), now_ns).is_err() {
            out.overflows += 1;
        }
        self.recoveries += 1;
        out.push_oac(Placement::Inject, LOOK_AROUND, &[]);
    }
}

/// The controllers of a scenario, by value (no boxing in the loop).
// The search controller's fixed buffers make its variant the largest; boxing it
// would put a pointer chase into every tick and the controllers are few.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
pub enum Controller {
    /// See [`PlannerBridge`].
    PlannerBridge(PlannerBridge),
    /// See [`SearchObjectsController`].
    SearchObjects(SearchObjectsController),
    /// See [`DropRecoveryController`].
    DropRecovery(DropRecoveryController),
}

/// A scenario named a controller the executive does not have.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown activity controller {0:?}; known: {known}", known = CONTROLLER_NAMES.join(", "))]
pub struct UnknownController(pub String);

impl Controller {
    /// The controller of `name`.
    pub fn by_name(name: &str) -> Result<Controller, UnknownController> {
        match name {
            PLANNER_BRIDGE => Ok(Controller::PlannerBridge(PlannerBridge::default())),
            alias if PLANNER_BRIDGE_ALIASES.contains(&alias) => Ok(Controller::PlannerBridge(PlannerBridge::default())),
            SEARCH_OBJECTS => Ok(Controller::SearchObjects(SearchObjectsController::default())),
            DROP_RECOVERY => Ok(Controller::DropRecovery(DropRecoveryController::default())),
            other => Err(UnknownController(other.to_owned())),
        }
    }

    fn inner(&mut self) -> &mut dyn ActivityController {
        match self {
            Controller::PlannerBridge(c) => c,
            Controller::SearchObjects(c) => c,
            Controller::DropRecovery(c) => c,
        }
    }

    /// The controller's name.
    pub fn name(&self) -> &'static str {
        match self {
            Controller::PlannerBridge(c) => c.name(),
            Controller::SearchObjects(c) => c.name(),
            Controller::DropRecovery(c) => c.name(),
        }
    }
}

impl ActivityController for Controller {
    fn name(&self) -> &'static str {
        Controller::name(self)
    }
    fn on_event(&mut self, event: &CeaEvent, view: &View<'_>, out: &mut Instructions) {
        self.inner().on_event(event, view, out);
    }
    fn action_starting(&mut self, oac: &OacInstance, view: &View<'_>, out: &mut Instructions) -> Verdict {
        self.inner().action_starting(oac, view, out)
    }
    fn need_instructions(&mut self, view: &View<'_>, out: &mut Instructions) {
        self.inner().need_instructions(view, out);
    }
    fn observe(&mut self, stm: &mut Stm, running: Option<&OacInstance>, now_ns: u64, out: &mut Instructions) {
        self.inner().observe(stm, running, now_ns, out);
    }
    fn reset(&mut self) {
        self.inner().reset();
    }
}

/// Reason attached when a controller vetoes.
pub const VETO_REASON: FailureReason = FailureReason::Vetoed;

#[cfg(test)]
mod tests {
    use super::*;

    fn names(wanted: &WantedObjects) -> Vec<&str> {
        wanted.iter().map(Name::as_str).collect()
    }

    #[test]
    fn a_goal_names_its_atoms_constants_once_each_in_order() {
        let goal = "K(objLocation(cup1, Sideboard)) & K(objLocation(cup2, Sideboard)) & \
                    K(objLocation(applejuice, Sideboard)) & !K(objOpen(Fridge)) & !K(objPartialOpen(Fridge))";
        assert_eq!(names(&goal_constants(goal)), ["cup1", "Sideboard", "cup2", "applejuice", "Fridge"]);
    }

    #[test]
    fn functions_variables_and_malformed_goals_name_nothing_and_do_not_panic() {
        assert!(goal_constants("K(robotLocation = Stove)").is_empty());
        assert_eq!(names(&goal_constants("K(inHand(?x, rightHand))")), ["rightHand"]);
        for malformed in ["", "(", ")", "K(", "K(objLocation(cup1, ", "a((b)", "K(x(,,))", "p(a b, c)"] {
            let got = goal_constants(malformed);
            assert!(got.iter().all(|n| !n.as_str().contains(' ')), "{malformed:?} → {:?}", names(&got));
        }
        let many: String = (0..20).map(|i| format!("K(p(o{i}))&")).collect();
        assert_eq!(goal_constants(&many).len(), MAX_WANTED_OBJECTS, "bounded");
    }

    #[test]
    fn a_malformed_atom_is_skipped_whole_and_the_rest_of_the_goal_still_counts() {
        assert_eq!(names(&goal_constants("K(p(a b, c)) & K(q(d))")), ["d"]);
        assert!(goal_constants("K(p(x,,y)) & K(q(r").is_empty(), "an empty argument, no `)`: no atoms");
        let long = "K(p(an-object-name-that-is-far-too-long-for-a-name, cup1))";
        assert_eq!(names(&goal_constants(long)), ["cup1"], "a name that does not fit is skipped");
    }

    #[test]
    fn every_registered_controller_name_builds_that_controller() {
        for name in CONTROLLER_NAMES {
            assert_eq!(Controller::by_name(name).unwrap().name(), name);
        }
        for alias in PLANNER_BRIDGE_ALIASES {
            assert_eq!(Controller::by_name(alias).unwrap().name(), PLANNER_BRIDGE);
        }
        let error = Controller::by_name("Juggler").unwrap_err().to_string();
        assert!(error.contains("\"Juggler\"") && CONTROLLER_NAMES.iter().all(|n| error.contains(n)), "{error}");
    }

    #[test]
    fn the_library_accepts_exactly_the_controllers_the_executive_has() {
        assert_eq!(CONTROLLER_NAMES.as_slice(), spoac_memory::KNOWN_ACTIVITY_CONTROLLERS);
    }
}
