//! The planner's state machine, without IPC ([`PlannerCore`]): goals and plan
//! commands come in, snapshots and the executive's ends of OACs are judged by the
//! monitor, and the commands for the executive and the events for `plan/events`
//! go out in [`PlannerCore::commands`] and [`PlannerCore::events`] for the
//! process to send.

use std::collections::BTreeSet;
use std::time::Instant;

use spoac_executive::controllers::LOOK_AROUND;
use spoac_ipc_schema::docs::{
    ActionDefinition, PlannerDefinitionsRequest, PlannerDefinitionsResponse, ScenarioDefinition, SymbolDefinitions,
};
use spoac_ipc_schema::keys;
use spoac_ipc_schema::{
    ActionOutcome, CeaCommand, CeaCommandKind, CeaEvent, CeaEventKind, FailureReason, Name, OacInstance, PlanCommand,
    PlanCommandKind, PlannerEvent, PlannerEventKind, PlannerInfoResponse, PlannerState, StmSnapshot, Text,
};
use spoac_planner::monitor::{Comparison, Policy, UnknownPolicy, judge};
use spoac_planner::pks::{
    self, ActionDef, ActionError, Domain, Formula, KnowledgeState, Lit, ParseError, Term, parse_formula,
};
use spoac_planner::{Plan, PlanBranch, PlanOutcome, PlanStep, SearchConfig, SensedFact};

use super::costs::StepCosts;
use super::observe::{DefaultFact, Symbols, observe_with_defaults};
use super::{
    PLANNER_INSTANCE_BASE, PLANNER_INSTANCE_LIMIT, TRANSIENT_FAILURES, TRANSIENT_RETRIES, TRANSIENT_RETRY_DELAY_NS,
    instance_base, instance_base_at,
};

/// An OAC definition does not make a planning action.
#[derive(Debug, thiserror::Error)]
#[error("scenario {scenario:?}: OAC {oac} is not a planning action")]
pub struct DomainError {
    /// The scenario.
    pub scenario: String,
    /// The OAC.
    pub oac: String,
    /// What is wrong with its precondition or effect.
    #[source]
    pub source: ActionError,
}

/// A goal object counts as seen where the goal wants it when the camera saw it
/// within this long (ns) of the snapshot that shows the goal holding.
pub const GOAL_SEEN_HORIZON_NS: u64 = 10_000_000_000;
/// At the workspace of a goal object seen too long ago, the planner waits this
/// long (ns) for the executive's sweep to end (a sweep takes 7.5 s, and its
/// glances at what the centre did not see up to 8 × 1.4 s more).
pub const GOAL_LOOK_WAIT_NS: u64 = 20_000_000_000;
/// Looks again per goal at most: then a goal that holds is reported reached.
pub const GOAL_LOOK_ROUNDS: u32 = 3;

/// A goal that is not a PKS formula.
#[derive(Debug, thiserror::Error)]
#[error("goal {text:?} is not a PKS formula")]
pub struct GoalError {
    /// The goal as given.
    pub text: String,
    /// Where and why it does not parse.
    #[source]
    pub source: ParseError,
}

/// A plan command the core could not carry out.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PlanCommandError {
    /// setGoal with a text that is not a PKS formula.
    #[error("setGoal: {0}")]
    Goal(#[from] GoalError),
    /// setPolicy with a name no policy has.
    #[error("setPolicy: {0}")]
    Policy(#[from] UnknownPolicy),
}

/// What is left to the caller after [`PlannerCore::plan_command`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PlanCommandFollowUp {
    /// Nothing: the core has taken the command.
    Done,
    /// loadScenario: the caller asks long-term memory for this scenario and
    /// replaces the core (the core cannot reach long-term memory).
    LoadScenario(String),
}

/// Builds the planning domain from OAC definitions (the plannable ones).
pub fn build_domain(scenario: &str, actions: &[ActionDefinition]) -> Result<Domain, DomainError> {
    let mut domain = Domain::new(scenario);
    for action in actions.iter().filter(|a| a.plannable) {
        let params: Vec<&str> = action.params.iter().map(String::as_str).collect();
        let def = ActionDef::parse(&action.name, &params, &action.precondition, &action.effect)
            .map_err(|source| DomainError { scenario: scenario.to_owned(), oac: action.name.clone(), source })?;
        domain.add_action(def);
    }
    Ok(domain)
}

/// A step that ended, waiting for the first snapshot taken after it.
#[derive(Debug, Clone, Copy)]
struct Boundary {
    tick: u64,
    outcome: ActionOutcome,
    reason: FailureReason,
}

/// A goal conjunct `K(objLocation(x, l))` and when `x` was last seen.
#[derive(Debug, Clone, PartialEq, Eq)]
struct GoalPlace {
    object: String,
    location: String,
    seen_ns: Option<u64>,
}

impl GoalPlace {
    /// The `K(objLocation(x, l))` conjuncts of `goal` with names for `x` and `l`.
    fn of(goal: &Formula) -> Vec<GoalPlace> {
        let mut places = Vec::new();
        let mut todo = vec![goal];
        while let Some(f) = todo.pop() {
            match f {
                Formula::And(parts) => todo.extend(parts.iter().rev()),
                Formula::K(Lit::Pos(atom)) if atom.pred == keys::OBJ_LOCATION => {
                    if let [Term::Name(object), Term::Name(location)] = atom.args.as_slice() {
                        places.push(GoalPlace { object: object.clone(), location: location.clone(), seen_ns: None });
                    }
                }
                _ => {}
            }
        }
        places
    }
}

/// The planner's state machine, without IPC (the process feeds it).
pub struct PlannerCore {
    scenario: ScenarioDefinition,
    actions: Vec<ActionDefinition>,
    domain: Domain,
    symbols: Symbols,
    policy: Policy,
    search: SearchConfig,
    state: PlannerState,
    goal_text: String,
    goal: Option<Formula>,
    plan: Vec<PlanStep>,
    /// A contingent plan's continuations after the last step of `plan` (a
    /// sensing OAC): followed once its end is observed ([`PlannerCore::follow_branch`]).
    branch: Option<Box<PlanBranch>>,
    predicted: Vec<KnowledgeState>,
    next_step: usize,
    in_flight: Option<(u64, usize)>,
    boundary: Option<Boundary>,
    observed: Option<KnowledgeState>,
    observed_tick: u64,
    /// Snapshot time of `observed` (ns).
    observed_ns: u64,
    /// Background facts `observed` holds because perception said nothing.
    defaults_applied: Vec<usize>,
    /// Transient failures retried in a row (see [`TRANSIENT_FAILURES`]).
    transient_retries: u32,
    /// Planning waits for a snapshot taken at or after this time (a transient retry).
    retry_at_ns: Option<u64>,
    unreachable_at: Option<BTreeSet<String>>,
    replans: u32,
    last_cause: String,
    /// The last failed step, its reason and the knowledge it failed in.
    last_failure: Option<(PlanStep, FailureReason, BTreeSet<String>)>,
    /// Steps that failed twice the same way from the same knowledge in this
    /// task, with that knowledge: from it, the planner plans without them
    /// (another hand, another way), or does something else first
    /// ([`PlannerCore::plan_deferring`]); from other knowledge they are steps
    /// like any other.
    avoided: Vec<(PlanStep, BTreeSet<String>)>,
    /// The knowledge in which a plan last put its avoided steps off (see
    /// [`PlannerCore::plan_deferring`]); from the same knowledge again the
    /// planner waits for new observations instead.
    deferred_at: Option<BTreeSet<String>>,
    /// The goal's `objLocation(x, l)` conjuncts, and when the camera last saw
    /// each `x` (its `ivt.seen` stamp in the newest snapshot).
    goal_places: Vec<GoalPlace>,
    /// Waiting at a goal object's workspace since this snapshot time (ns) for a
    /// sighting of it (see [`PlannerCore::finish`]).
    looking_since: Option<u64>,
    /// While looking: the tick a `look-around` ended (the sweep's verdict is in
    /// the first snapshot from then on).
    swept_tick: Option<u64>,
    /// A look plan (the walk back to a goal workspace) was adopted: on arrival
    /// the planner waits for the executive's sweep there, whatever the
    /// approach saw.
    arriving_to_look: bool,
    /// Looks again taken for this goal.
    look_rounds: u32,
    /// The plan being executed only takes the robot where it looks again.
    look_plan: bool,
    next_instance: u64,
    /// An OAC that was already running when this planner took the task up (after a
    /// restart); planning waits until it has ended and its effects are observed.
    awaiting: Option<u64>,
    resume_after_tick: Option<u64>,
    /// Commands for the executive, taken by the process.
    pub commands: Vec<CeaCommand>,
    /// Events for `plan/events`, taken by the process.
    pub events: Vec<PlannerEvent>,
    command_sequence: u64,
    event_sequence: u64,
    last_search_ns: u64,
    /// Stamp events with the time of the newest snapshot (virtual time) instead of the wall clock.
    snapshot_time_stamps: bool,
    /// Virtual time: the first OAC sent sets the numbering from its snapshot's time.
    numbered_by_snapshot_time: bool,
    /// Whether an OAC has been numbered yet.
    numbered: bool,
    /// Step costs from the episodic memory (`None`: every step costs the same).
    costs: Option<StepCosts>,
    /// The sequence number and text of the last setGoal taken, and the sequence
    /// number of the last startPlan: a sender that heard no acknowledgement
    /// sends the same command again, which is taken once.
    last_set_goal: Option<(u64, Text)>,
    last_start_plan: Option<u64>,
}

impl PlannerCore {
    /// A planner for a scenario and its OAC definitions.
    pub fn new(
        scenario: ScenarioDefinition,
        actions: Vec<ActionDefinition>,
        policy: Policy,
        search: SearchConfig,
    ) -> Result<PlannerCore, DomainError> {
        let domain = build_domain(&scenario.name, &actions)?;
        let symbols = Symbols::of(&scenario).sensing(&domain);
        Ok(PlannerCore {
            scenario,
            actions,
            domain,
            symbols,
            policy,
            search,
            state: PlannerState::Idle,
            goal_text: String::new(),
            goal: None,
            plan: Vec::new(),
            branch: None,
            predicted: Vec::new(),
            next_step: 0,
            in_flight: None,
            boundary: None,
            observed: None,
            observed_tick: 0,
            observed_ns: 0,
            defaults_applied: Vec::new(),
            transient_retries: 0,
            retry_at_ns: None,
            unreachable_at: None,
            replans: 0,
            last_cause: String::new(),
            last_failure: None,
            avoided: Vec::new(),
            deferred_at: None,
            goal_places: Vec::new(),
            looking_since: None,
            swept_tick: None,
            arriving_to_look: false,
            look_rounds: 0,
            look_plan: false,
            next_instance: instance_base(),
            awaiting: None,
            resume_after_tick: None,
            commands: Vec::new(),
            events: Vec::new(),
            command_sequence: 0,
            event_sequence: 0,
            last_search_ns: 0,
            snapshot_time_stamps: false,
            numbered_by_snapshot_time: false,
            numbered: false,
            costs: None,
            last_set_goal: None,
            last_start_plan: None,
        })
    }

    /// Costs steps by the episodic memory from now on: among the shortest plans,
    /// the one whose steps have worked best (see [`StepCosts`]).
    pub fn use_step_costs(&mut self, costs: StepCosts) {
        self.costs = Some(costs);
    }

    /// The step costs in use, if any.
    pub fn step_costs(&self) -> Option<&StepCosts> {
        self.costs.as_ref()
    }

    /// The state.
    pub fn state(&self) -> PlannerState {
        self.state
    }

    /// The current plan.
    pub fn plan(&self) -> &[PlanStep] {
        &self.plan
    }

    /// Replans since the goal was set.
    pub fn replans(&self) -> u32 {
        self.replans
    }

    /// The monitor policy.
    pub fn policy(&self) -> Policy {
        self.policy
    }

    /// The literals of the observed knowledge over the scenario's symbols
    /// (`objLocation(cup1, Stove)`, `!objOpen(Fridge)`): what the planner knew
    /// after the last snapshot, empty before the first one or after a reset.
    pub fn observed_facts(&self) -> BTreeSet<String> {
        self.observed_literals()
    }

    /// Numbers the planner's OACs from `base + 1` on. A planner process numbers
    /// from its start time ([`instance_base`]); a replay of a recorded run numbers
    /// like the run did, so that the recorded executive events name its OACs.
    pub fn set_instance_base(&mut self, base: u64) {
        self.next_instance = base;
        self.numbered_by_snapshot_time = false;
    }

    /// Whether the core has numbered an OAC yet (past `base`, or taken over a running one).
    pub fn instance_id(&self) -> u64 {
        self.next_instance
    }

    /// On virtual time, events carry the time of the snapshot they were decided
    /// on (the group's clock), not the wall clock, and OACs are numbered from
    /// the virtual time of the snapshot the first one was sent on
    /// ([`instance_base_at`]), not from the process's start on the wall clock: a
    /// run repeats both exactly, and a planner restarted later in the run
    /// numbers above its predecessor (it also never goes below an id it took
    /// over, [`PlannerCore::resume`]).
    pub fn follow_virtual_time(&mut self) {
        self.snapshot_time_stamps = true;
        if !self.numbered_by_snapshot_time && !self.numbered {
            self.numbered_by_snapshot_time = true;
            self.next_instance = PLANNER_INSTANCE_BASE;
        }
    }

    /// Takes over from `other`, the core this one replaces in the same process
    /// (for another scenario): its clock (virtual time or not) and its
    /// numbering, so that no OAC id is used twice.
    pub fn take_over_from(&mut self, other: &PlannerCore) {
        if other.snapshot_time_stamps {
            self.follow_virtual_time();
        }
        self.next_instance = self.next_instance.max(other.next_instance);
        self.numbered |= other.numbered;
    }

    /// Takes `other`'s step costs (the core this one replaces).
    pub fn take_step_costs_from(&mut self, other: &mut PlannerCore) {
        if let Some(costs) = other.costs.take() {
            self.costs = Some(costs);
        }
    }

    /// Carries out a `plan/commands` message, the one mapping from a received
    /// command to the core (the process and the decision replay both use it, so
    /// that a replay decides as the live planner did).
    ///
    /// A setGoal or startPlan with the sequence number (not 0) of the last one
    /// taken of its kind, and for setGoal the same goal, is a sender's repeat
    /// (`spoac goal` sends again until the goal is acknowledged: across a link
    /// that is still coming up, the first may be lost): it is not taken again.
    pub fn plan_command(&mut self, command: &PlanCommand) -> Result<PlanCommandFollowUp, PlanCommandError> {
        if self.is_repeat(command) {
            tracing::debug!("planner: {:?} #{} again: taken once", command.kind, command.sequence);
            return Ok(PlanCommandFollowUp::Done);
        }
        match command.kind {
            PlanCommandKind::SetGoal => self.set_goal(command.text.as_str())?,
            PlanCommandKind::StartPlan => self.start_plan(),
            PlanCommandKind::StopPlan => self.stop_plan(),
            PlanCommandKind::ResetState => self.reset_state(),
            PlanCommandKind::SetPolicy => self.set_policy(command.text.as_str())?,
            PlanCommandKind::LoadScenario => {
                return Ok(PlanCommandFollowUp::LoadScenario(command.text.as_str().to_owned()));
            }
            // The planner follows the executive's events directly; the bridge's
            // copies and explicit updateState requests need nothing more.
            PlanCommandKind::ActionFinished | PlanCommandKind::UpdateState => {}
        }
        Ok(PlanCommandFollowUp::Done)
    }

    /// Whether `command` repeats the last setGoal or startPlan taken; notes it if not.
    fn is_repeat(&mut self, command: &PlanCommand) -> bool {
        let numbered = command.sequence != 0;
        match command.kind {
            PlanCommandKind::SetGoal => {
                let this = (command.sequence, command.text);
                let repeat = numbered && self.last_set_goal == Some(this);
                self.last_set_goal = Some(this);
                repeat
            }
            PlanCommandKind::StartPlan => {
                let repeat = numbered && self.last_start_plan == Some(command.sequence);
                self.last_start_plan = Some(command.sequence);
                repeat
            }
            _ => false,
        }
    }

    /// Takes a `cea/events` message: the ends of OACs matter, the rest does not.
    pub fn cea_event(&mut self, event: &CeaEvent) {
        // Counted first, so that a replan this failure causes already knows it.
        if let Some(costs) = self.costs.as_mut() {
            costs.cea_event(event);
        }
        if matches!(event.kind, CeaEventKind::ActionFinished | CeaEventKind::ActionStopped) {
            if self.looking_since.is_some() && event.action.name == LOOK_AROUND {
                self.swept_tick = Some(event.tick);
            }
            self.action_ended(event.action.instance_id, event.tick, event.outcome, event.reason);
        }
    }

    fn event(&mut self, kind: PlannerEventKind, action: OacInstance, text: &str) {
        self.event_sequence += 1;
        let mut body = Text::EMPTY;
        // Longer texts are cut; the log has the full text.
        body.set_truncated(text);
        self.events.push(PlannerEvent {
            sequence: self.event_sequence,
            timestamp_ns: if self.snapshot_time_stamps { self.observed_ns } else { spoac_ipc_schema::monotonic_ns() },
            kind,
            step_index: self.in_flight.map_or(self.next_step as u32, |(_, i)| i as u32),
            plan_length: self.plan.len() as u32,
            replans: self.replans,
            search_ns: self.last_search_ns,
            action,
            text: body,
        });
    }

    fn command(&mut self, kind: CeaCommandKind, action: OacInstance) {
        self.command_sequence += 1;
        self.commands.push(CeaCommand::with_action(self.command_sequence, kind, action));
    }

    /// setGoal: `text` is a PKS formula (placeholders already substituted).
    pub fn set_goal(&mut self, text: &str) -> Result<(), GoalError> {
        let goal = parse_formula(text).map_err(|source| GoalError { text: text.to_owned(), source })?;
        self.stop_plan();
        self.goal_text = text.to_owned();
        self.goal_places = GoalPlace::of(&goal);
        self.looking_since = None;
        self.look_rounds = 0;
        self.look_plan = false;
        self.arriving_to_look = false;
        self.goal = Some(goal);
        self.replans = 0;
        self.transient_retries = 0;
        self.retry_at_ns = None;
        self.last_failure = None;
        self.avoided.clear();
        self.deferred_at = None;
        if self.symbols.defeated.iter().any(|d| *d) {
            // What was observed was derived without the retracted defaults: plan
            // from the next snapshot instead.
            self.symbols.restore_background();
            self.observed = None;
        }
        self.last_cause.clear();
        self.state = PlannerState::Idle;
        self.event(PlannerEventKind::GoalSet, OacInstance::NONE, text);
        Ok(())
    }

    /// startPlan.
    pub fn start_plan(&mut self) {
        if self.goal.is_none() {
            self.last_cause = "startPlan without a goal".into();
            return;
        }
        self.state = PlannerState::Planning;
        self.unreachable_at = None;
        if self.observed.is_some() && self.awaiting.is_none() {
            self.plan_now();
        }
    }

    /// Takes up a task another planner process was working on (this one was
    /// restarted): the goal the executive kept, the OAC it is running (planning
    /// waits until that one has ended) and the OACs still queued from the old plan
    /// (stopped: the new plan replaces them). `base` is the first instance id this
    /// planner may use (above every id the executive knows).
    pub fn resume(&mut self, goal: &str, running: Option<u64>, queued: &[OacInstance]) -> Result<(), GoalError> {
        self.set_goal(goal)?;
        for oac in queued {
            if oac.instance_id >= PLANNER_INSTANCE_BASE && oac.instance_id < PLANNER_INSTANCE_LIMIT {
                self.command(CeaCommandKind::StopAction, *oac);
            }
        }
        let highest = queued.iter().map(|o| o.instance_id).chain(running).filter(|id| *id < PLANNER_INSTANCE_LIMIT);
        self.next_instance = self.next_instance.max(highest.max().unwrap_or(0));
        self.awaiting = running;
        let cause = match running {
            Some(id) => format!("resumed after a planner restart; waiting for OAC #{id} to end"),
            None => "resumed after a planner restart".to_owned(),
        };
        self.last_cause = cause.clone();
        tracing::info!("{cause}; goal {goal}");
        self.start_plan();
        Ok(())
    }

    /// stopPlan: stop the running OAC and forget the plan.
    pub fn stop_plan(&mut self) {
        self.stop_in_flight();
        let was_running = matches!(self.state, PlannerState::Executing | PlannerState::Planning);
        self.clear_plan();
        self.boundary = None;
        self.looking_since = None;
        self.state = PlannerState::Idle;
        if was_running {
            self.event(PlannerEventKind::PlanStopped, OacInstance::NONE, "stopPlan");
        }
    }

    /// resetState: forget the knowledge and the plan.
    pub fn reset_state(&mut self) {
        let had_goal = self.goal.is_some() && self.state == PlannerState::Idle;
        self.stop_plan();
        if had_goal {
            // stopPlan announced nothing (nothing ran); the goal is dropped all the same.
            self.event(PlannerEventKind::PlanStopped, OacInstance::NONE, "resetState");
        }
        self.awaiting = None;
        self.resume_after_tick = None;
        self.retry_at_ns = None;
        self.symbols.restore_background();
        self.avoided.clear();
        self.observed = None;
        self.goal = None;
        self.goal_text.clear();
    }

    /// setPolicy.
    pub fn set_policy(&mut self, name: &str) -> Result<(), UnknownPolicy> {
        self.policy = Policy::parse(name)?;
        Ok(())
    }

    fn oac_of(&self, index: usize) -> OacInstance {
        let step = &self.plan[index];
        let args: Vec<&str> = step.args.iter().map(String::as_str).collect();
        OacInstance::new(0, &step.action, &args).unwrap_or(OacInstance::NONE)
    }

    /// The executive ended an OAC (its actionFinished/actionStopped event).
    pub fn action_ended(&mut self, instance_id: u64, tick: u64, outcome: ActionOutcome, reason: FailureReason) {
        if self.awaiting == Some(instance_id) {
            self.awaiting = None;
            // Plan on the first snapshot taken after the OAC's end.
            self.resume_after_tick = Some(tick);
        }
        if self.in_flight.is_some_and(|(id, _)| id == instance_id) {
            let boundary = Boundary { tick, outcome, reason };
            if self.state == PlannerState::Executing && self.observed.is_some() && self.observed_tick >= tick {
                // A snapshot taken after the end was already read (the event came
                // late): judge on it now. The verdict then does not depend on
                // whether the event or that snapshot was read first, which a
                // recording's receive order cannot promise to repeat.
                self.at_boundary(boundary);
            } else {
                self.boundary = Some(boundary);
            }
        }
    }

    /// A new snapshot arrived.
    pub fn snapshot(&mut self, snapshot: &StmSnapshot) {
        if let Some(costs) = self.costs.as_mut() {
            costs.snapshot(snapshot);
        }
        for place in &mut self.goal_places {
            place.seen_ns = snapshot.object(&place.object).and_then(|o| o.get(keys::IVT_SEEN)).map(|p| p.stamp_ns);
        }
        let (observed, defaults) = observe_with_defaults(snapshot, &self.symbols);
        self.observed = Some(observed);
        self.defaults_applied = defaults;
        self.observed_tick = snapshot.tick;
        self.observed_ns = snapshot.timestamp_ns;
        match self.state {
            PlannerState::Planning => {
                let settled = self.resume_after_tick.is_none_or(|t| snapshot.tick >= t)
                    && self.retry_at_ns.is_none_or(|t| snapshot.timestamp_ns >= t);
                if self.awaiting.is_none() && settled {
                    self.resume_after_tick = None;
                    self.retry_at_ns = None;
                    self.plan_now();
                }
            }
            PlannerState::GoalUnreachable => {
                // Replan only when what is known has changed.
                let now = self.observed_literals();
                if self.unreachable_at.as_ref() != Some(&now) {
                    self.plan_now();
                }
            }
            PlannerState::Executing => {
                if let Some(boundary) = self.boundary {
                    if snapshot.tick >= boundary.tick {
                        self.boundary = None;
                        self.at_boundary(boundary);
                    }
                } else if let Some(since) = self.looking_since {
                    self.keep_looking(since);
                } else if self.in_flight.is_some() && !self.look_plan && self.goal_holds() {
                    // The plan changed under the running OAC: someone else finished
                    // the task. Stop the OAC; nothing is left to do.
                    let step = self.in_flight.map(|(_, i)| self.plan[i].to_string()).unwrap_or_default();
                    self.stop_in_flight();
                    self.last_cause = format!("the goal holds while {step} was running: stopped it");
                    tracing::info!("{}", self.last_cause);
                    self.finish();
                }
            }
            _ => {}
        }
    }

    /// Stops the planner's running OAC (if any) without changing the state.
    fn stop_in_flight(&mut self) {
        if let Some((id, index)) = self.in_flight.take() {
            let mut oac = self.oac_of(index);
            oac.instance_id = id;
            self.command(CeaCommandKind::StopAction, oac);
        }
    }

    fn observed_literals(&self) -> BTreeSet<String> {
        let names = self.symbols.names();
        self.observed.as_ref().map(|o| spoac_planner::monitor::literals(o, &names)).unwrap_or_default()
    }

    fn goal_holds(&self) -> bool {
        match (&self.goal, &self.observed) {
            (Some(goal), Some(observed)) => observed.holds(goal).unwrap_or(false),
            _ => false,
        }
    }

    /// The goal holds in what the robot knows. Before saying so, every object
    /// the goal places must have been seen within [`GOAL_SEEN_HORIZON_NS`]: a
    /// person may have carried it off since the robot last looked. For the
    /// first that was not, the robot goes to the goal's workspace for it (the
    /// executive sweeps the workspace on arrival) and the planner waits there
    /// for the sweep's end ([`GOAL_LOOK_WAIT_NS`]), even when the approach saw
    /// everything (a person may take a cup meanwhile); a sweep that does not find it
    /// removes its location, the goal no longer holds and the planner replans.
    /// At most [`GOAL_LOOK_ROUNDS`] looks per goal; a workspace no plan reaches
    /// cannot be looked at, and the goal is then reported as it is known. An
    /// object the camera never saw is known from elsewhere (told by `spoac
    /// tell`, a scenario default) and is taken as known.
    fn finish(&mut self) {
        let now = self.observed_ns;
        if std::mem::take(&mut self.arriving_to_look) {
            let at = self.observed.as_ref().and_then(|o| o.function(keys::ROBOT_LOCATION, &[]));
            if let Some(place) = self.goal_places.iter().find(|p| at.is_some_and(|at| at == p.location)).cloned() {
                // Arrived to look: the look is the arrival sweep's end, not what
                // the approach saw (a person may take a cup meanwhile).
                self.wait_for_sweep(
                    now,
                    &format!("the goal holds; {} is looked for at {}", place.object, place.location),
                );
                return;
            }
        }
        let stale = self
            .goal_places
            .iter()
            .find(|p| p.seen_ns.is_some_and(|seen| now.saturating_sub(seen) > GOAL_SEEN_HORIZON_NS))
            .cloned();
        let Some(place) = stale.filter(|_| self.look_rounds < GOAL_LOOK_ROUNDS) else {
            self.reach_goal();
            return;
        };
        let Some(observed) = self.observed.clone() else { return };
        self.look_rounds += 1;
        let age = format!("last seen {:.1} s ago", now.saturating_sub(place.seen_ns.unwrap_or(0)) as f64 / 1e9);
        if observed.function(keys::ROBOT_LOCATION, &[]).is_some_and(|at| at == place.location) {
            self.look_here(&observed, &format!("the goal holds, but {} was {age}: looking again", place.object));
            return;
        }
        let there = parse_formula(&format!("K({} = {})", keys::ROBOT_LOCATION, place.location));
        let started = Instant::now();
        let outcome = there.as_ref().ok().map(|there| pks::plan(&self.domain, &observed, there, &self.search));
        self.last_search_ns = started.elapsed().as_nanos() as u64;
        let (Ok(there), Some(Ok(PlanOutcome::Solved { plan, .. }))) = (there, outcome) else {
            tracing::info!(
                "the goal holds; {} ({age}) cannot be looked at: no plan reaches {}",
                place.object,
                place.location
            );
            self.reach_goal();
            return;
        };
        let cause = format!("the goal holds, but {} was {age}: going back to {} to look", place.object, place.location);
        tracing::info!("{cause}");
        self.replans += 1;
        self.last_cause = cause.clone();
        self.event(PlannerEventKind::Replanned, OacInstance::NONE, &cause);
        self.look_plan = true;
        self.arriving_to_look = true;
        if let Err(why) = self.adopt(plan, &observed, &there) {
            tracing::info!("{why}");
            self.look_plan = false;
            self.arriving_to_look = false;
            self.reach_goal();
        }
    }

    /// Waits (from `now`, ns) at a goal workspace for the executive's sweep to end.
    fn wait_for_sweep(&mut self, now: u64, cause: &str) {
        self.clear_plan();
        self.next_step = 0;
        self.state = PlannerState::Executing;
        self.looking_since = Some(now);
        self.swept_tick = None;
        self.last_cause = cause.to_owned();
        tracing::info!("{cause}");
    }

    /// Waiting at a goal object's workspace (since `since`, ns) for the sweep to
    /// see it. The sweep's end is awaited, not its first sighting: a sweep speaks
    /// for the moment it ends (it glances again at what it saw before its last
    /// waypoint and forgets what is gone), and a person may carry a cup off while
    /// the head looks elsewhere.
    fn keep_looking(&mut self, since: u64) {
        if !self.goal_holds() {
            // The sweep did not find an object where the goal wants it.
            self.looking_since = None;
            self.replan("a goal object was not where the goal wants it when the robot looked again");
            return;
        }
        let swept = self.swept_tick.is_some_and(|tick| self.observed_tick >= tick);
        let seen = self.goal_places.iter().all(|p| p.seen_ns.is_none_or(|seen| seen >= since));
        if swept && seen {
            self.looking_since = None;
            self.finish();
        } else if swept || self.observed_ns.saturating_sub(since) > GOAL_LOOK_WAIT_NS {
            // No sweep came (or it did not see them all): the robot looks itself.
            self.looking_since = None;
            if let Some(observed) = self.observed.clone() {
                self.look_here(&observed, "no sweep saw the goal's objects again: looking again");
            }
        }
    }

    /// Sends `look-around()` (an OAC the planning domain does not model: it
    /// changes no planned fact) as a one-step plan predicted to change nothing,
    /// so that its end is judged like any step's: a sweep that does not find an
    /// object where STM places it removes its location, and the monitor replans.
    fn look_here(&mut self, observed: &KnowledgeState, cause: &str) {
        tracing::info!("{cause}");
        self.replans += 1;
        self.last_cause = cause.to_owned();
        self.event(PlannerEventKind::Replanned, OacInstance::NONE, cause);
        self.plan = vec![PlanStep { action: LOOK_AROUND.to_owned(), args: Vec::new() }];
        self.branch = None;
        self.predicted = vec![observed.clone(), observed.clone()];
        self.next_step = 0;
        self.state = PlannerState::Executing;
        self.look_plan = true;
        self.event(PlannerEventKind::PlanFound, OacInstance::NONE, LOOK_AROUND);
        self.send_next();
    }

    fn reach_goal(&mut self) {
        self.state = PlannerState::GoalReached;
        self.plan_done();
        // Nothing is left to do: plan/info lists no next action.
        self.next_step = self.plan.len();
        self.command(CeaCommandKind::TaskComplete, OacInstance::NONE);
        let text = format!("goal holds: {}", self.goal_text);
        self.event(PlannerEventKind::GoalReached, OacInstance::NONE, &text);
    }

    fn plan_done(&mut self) {
        self.in_flight = None;
        self.boundary = None;
    }

    fn at_boundary(&mut self, boundary: Boundary) {
        let Some((_, index)) = self.in_flight.take() else { return };
        if self.goal_holds() {
            self.finish();
            return;
        }
        if boundary.outcome != ActionOutcome::Succeeded {
            self.step_failed(index, boundary);
            return;
        }
        self.next_step = index + 1;
        self.last_failure = None;
        self.transient_retries = 0;
        let (Some(goal), Some(observed)) = (self.goal.clone(), self.observed.clone()) else { return };
        if self.next_step == self.plan.len()
            && let Some(branch) = self.branch.take()
        {
            // The sensing step ended: the branch taken is judged from here on.
            self.follow_branch(*branch, &observed, &goal);
            return;
        }
        if self.next_step + 1 == self.plan.len()
            && let Some(outcome) = self.branch.as_ref().and_then(|b| sensed_outcome(&observed, &b.sensed))
            && let Some(branch) = self.branch.take()
        {
            // What the sensing step would find out is known before it runs (the
            // camera saw the door shut on the way): no need to look.
            let sensing = self.plan.pop().map(|step| step.to_string()).unwrap_or_default();
            self.take_branch(*branch, outcome, &observed, &goal, Some(&sensing));
            return;
        }
        let Some(predicted) = self.predicted.get(self.next_step) else {
            self.replan("no predicted state for the step");
            return;
        };
        let names = self.symbols.names();
        let comparison = Comparison {
            domain: &self.domain,
            predicted,
            observed: &observed,
            next: self.plan.get(self.next_step),
            goal: &goal,
            symbols: &names,
        };
        let verdict = judge(self.policy, &comparison);
        if verdict.matched && self.next_step < self.plan.len() {
            self.send_next();
        } else if verdict.matched {
            self.replan(&format!("plan exhausted but the goal does not hold ({})", verdict.cause()));
        } else {
            self.replan(&verdict.cause());
        }
    }

    /// Step `index` failed or was stopped: try it again later when the failure
    /// says nothing about the world, plan without it when it failed the same way
    /// from the same knowledge before (and wait for new observations once no
    /// plan is left), replan otherwise.
    fn step_failed(&mut self, index: usize, boundary: Boundary) {
        let step = self.plan[index].clone();
        let cause = format!("{step} {}: {}", outcome_word(boundary.outcome), boundary.reason);
        if TRANSIENT_FAILURES.contains(&boundary.reason) && self.transient_retries < TRANSIENT_RETRIES {
            // Nothing learnt about the world: the same plan, a little later.
            self.transient_retries += 1;
            self.replans += 1;
            self.clear_plan();
            self.state = PlannerState::Planning;
            self.retry_at_ns = Some(self.observed_ns.saturating_add(TRANSIENT_RETRY_DELAY_NS));
            self.last_cause = format!(
                "{cause} (transient: trying again after {} ms, {}/{TRANSIENT_RETRIES})",
                TRANSIENT_RETRY_DELAY_NS / 1_000_000,
                self.transient_retries
            );
            tracing::info!(replans = self.replans, "{}", self.last_cause);
            let text = self.last_cause.clone();
            self.event(PlannerEventKind::Replanned, OacInstance::NONE, &text);
            return;
        }
        if boundary.reason == FailureReason::TargetNotSeen {
            self.defeat_defaults(&step);
        }
        let known = self.observed_literals();
        let again =
            self.last_failure.as_ref().is_some_and(|(s, r, k)| *s == step && *r == boundary.reason && *k == known);
        if again {
            // The same step failed the same way from the same knowledge: a new
            // plan would repeat it. Plan without it (another hand, another
            // way); when no plan is left without it, the planner waits for new
            // knowledge (`plan_now`).
            tracing::warn!("{cause} twice from the same knowledge; planning without {step}");
            self.avoided.push((step.clone(), known));
            self.last_failure = None;
            self.replan(&format!("{cause} twice from the same knowledge; planning without {step}"));
            return;
        }
        self.last_failure = Some((step, boundary.reason, known));
        self.replan(&cause);
    }

    /// The target of `step` was not seen where the plan expected it: a background
    /// (default) fact relating the step's objects that perception never confirmed is
    /// retracted, so that the next plan does not rely on it (the apple juice the
    /// scenario assumes in the fridge was taken away by someone).
    fn defeat_defaults(&mut self, step: &PlanStep) {
        let Some(observed) = self.observed.as_mut() else { return };
        for &index in &self.defaults_applied {
            let Some(DefaultFact { predicate, args, .. }) = self.symbols.background.get(index) else { continue };
            if args.len() >= 2 && args.iter().all(|a| step.args.contains(a)) {
                let parts: Vec<&str> = args.iter().map(String::as_str).collect();
                observed.forget_fact(predicate, &parts);
                tracing::info!("{step} did not find its target: no longer assuming {predicate}({})", parts.join(", "));
                if let Some(defeated) = self.symbols.defeated.get_mut(index) {
                    *defeated = true;
                }
            }
        }
    }

    fn replan(&mut self, cause: &str) {
        self.replans += 1;
        self.last_cause = cause.to_owned();
        tracing::info!(replans = self.replans, "replanning: {cause}");
        self.event(PlannerEventKind::Replanned, OacInstance::NONE, cause);
        self.plan_now();
    }

    fn plan_now(&mut self) {
        let (Some(goal), Some(observed)) = (self.goal.clone(), self.observed.clone()) else { return };
        if observed.holds(&goal).unwrap_or(false) {
            self.finish();
            return;
        }
        self.look_plan = false;
        let started = Instant::now();
        let costs = self.costs.as_ref().filter(|c| !c.is_empty());
        let known = self.observed_literals();
        let avoided: Vec<PlanStep> =
            self.avoided.iter().filter(|(_, k)| *k == known).map(|(step, _)| step.clone()).collect();
        let outcome = if costs.is_some() || !avoided.is_empty() {
            let penalty = TaskPenalty { costs, avoided: &avoided };
            pks::plan_with_penalties(&self.domain, &observed, &goal, &self.search, &penalty)
        } else {
            pks::plan(&self.domain, &observed, &goal, &self.search)
        };
        self.last_search_ns = started.elapsed().as_nanos() as u64;
        let unreachable = |core: &mut PlannerCore, why: String| {
            core.clear_plan();
            core.state = PlannerState::GoalUnreachable;
            core.unreachable_at = Some(core.observed_literals());
            core.last_cause = why.clone();
            // A normal state while the robot explores; the event carries it to
            // every reader, so the log needs it only when asked for detail.
            tracing::info!("goal unreachable: {why}");
            core.event(PlannerEventKind::GoalUnreachable, OacInstance::NONE, &why);
        };
        match outcome {
            Ok(PlanOutcome::Solved { plan, .. }) => {
                if let Err(why) = self.adopt(plan, &observed, &goal) {
                    unreachable(self, why);
                }
            }
            Ok(PlanOutcome::Unsolvable { .. }) if !avoided.is_empty() => {
                let deferring = if self.deferred_at.as_ref() == Some(&known) {
                    None
                } else {
                    // Its searches count into the time this plan took.
                    let plan = self.plan_deferring(&observed, &goal, &avoided);
                    self.last_search_ns = started.elapsed().as_nanos() as u64;
                    plan
                };
                let avoided: Vec<String> = avoided.iter().map(ToString::to_string).collect();
                if let Some(plan) = deferring {
                    // Do something else first; the steps that kept failing may
                    // come later, from other knowledge (the fridge door closes
                    // once the carton that blocked it is picked up).
                    self.deferred_at = Some(known);
                    let first = plan.steps.first().map(ToString::to_string).unwrap_or_default();
                    self.last_cause = format!(
                        "no plan reaches the goal without {}: {first} first, the rest with every step",
                        avoided.join(", ")
                    );
                    tracing::info!("{}", self.last_cause);
                    if let Err(why) = self.adopt(plan, &observed, &goal) {
                        unreachable(self, why);
                    }
                } else {
                    // Nothing is left without the steps that kept failing, not
                    // even by doing something else first: wait for new
                    // knowledge, then plan with every step again.
                    unreachable(
                        self,
                        format!(
                            "no plan reaches the goal without {}; waiting for new observations",
                            avoided.join(", ")
                        ),
                    )
                }
            }
            Ok(PlanOutcome::Unsolvable { .. }) => {
                let known: Vec<String> = self.observed_literals().into_iter().collect();
                unreachable(self, format!("no plan reaches the goal from what is known: {}", known.join(", ")))
            }
            Ok(PlanOutcome::LimitReached { limit, .. }) => unreachable(self, format!("search stopped: {limit:?}")),
            Ok(other) => unreachable(self, format!("the planner gave no plan: {other:?}")),
            Err(e) => unreachable(self, format!("planning failed: {e}")),
        }
    }

    /// Takes `plan` (found from `observed`) as the plan to execute: replays it
    /// for the monitor's predictions and sends its first step; `Err` says why
    /// it cannot be taken.
    fn adopt(&mut self, plan: Plan, observed: &KnowledgeState, goal: &Formula) -> Result<(), String> {
        // A branch before any step (on what is known whether at the start, or
        // a value's further cases) is decided by what is observed now.
        let plan = resolve_known(plan, observed)?;
        let predicted = pks::replay(&self.domain, observed, goal, &plan)
            .map_err(|e| format!("the plan found does not replay: {e}"))?;
        self.plan = plan.steps;
        self.branch = plan.branch;
        self.predicted = predicted;
        self.next_step = 0;
        self.state = PlannerState::Executing;
        let mut text: Vec<String> = self.plan.iter().map(ToString::to_string).collect();
        if let Some(b) = &self.branch {
            text.push(format!("then on what it senses of {}", b.sensed));
        }
        self.event(PlannerEventKind::PlanFound, OacInstance::NONE, &text.join("; "));
        if self.plan.is_empty() {
            self.finish();
        } else {
            self.send_next();
        }
        Ok(())
    }

    /// Forgets the plan, its predictions and its branches.
    fn clear_plan(&mut self) {
        self.plan.clear();
        self.branch = None;
        self.predicted.clear();
    }

    /// The sensing OAC at the end of the plan ended and its effects are
    /// observed: the plan goes on with the continuation for what it sensed,
    /// judged from here on against that branch (replayed from what is
    /// observed). A fact the sensing left unknown, or a continuation that does
    /// not apply to what is observed, is a replan.
    fn follow_branch(&mut self, branch: PlanBranch, observed: &KnowledgeState, goal: &Formula) {
        let Some(outcome) = sensed_outcome(observed, &branch.sensed) else {
            let sensor = self.plan.last().map(ToString::to_string).unwrap_or_default();
            self.replan(&format!("{sensor} ended but {} is still not known", branch.sensed));
            return;
        };
        self.take_branch(branch, outcome, observed, goal, None);
    }

    /// Goes on with `branch`'s continuation for `outcome`, the value
    /// `observed` holds of its fact: sensed, or known before the sensing step
    /// `skipped` ran.
    fn take_branch(
        &mut self,
        branch: PlanBranch,
        outcome: bool,
        observed: &KnowledgeState,
        goal: &Formula,
        skipped: Option<&str>,
    ) {
        let (side, chosen) = if outcome { ("true", branch.if_true) } else { ("false", branch.if_false) };
        let cause = match skipped {
            None => format!("sensed {} {side}: following its branch", branch.sensed),
            Some(step) => format!("{} {side} already known before {step}: following its branch", branch.sensed),
        };
        tracing::info!("{cause}");
        self.last_cause = cause;
        if let Err(why) = self.adopt(chosen, observed, goal) {
            self.replan(&format!("the branch for {} {side} cannot be followed: {why}", branch.sensed));
        }
    }

    /// A plan for when no plan is left without the avoided steps: one first
    /// step that is not avoided and changes what the robot knows, then the
    /// shortest plan from there with every step allowed — the steps that kept
    /// failing are tried again only from other knowledge. The shortest such
    /// plan over every applicable first step (the first in the grounder's order
    /// among equals); `None` when there is none.
    fn plan_deferring(&self, observed: &KnowledgeState, goal: &Formula, avoided: &[PlanStep]) -> Option<Plan> {
        let names = self.symbols.names();
        let here = spoac_planner::monitor::literals(observed, &names);
        let costs = self.costs.as_ref().filter(|c| !c.is_empty());
        let mut best: Option<Plan> = None;
        for first in pks::applicable_steps(&self.domain, observed).ok()? {
            if avoided.contains(&first) {
                continue;
            }
            let Ok(next) = pks::apply_step_to(&self.domain, observed, &first) else { continue };
            if spoac_planner::monitor::literals(&next, &names) == here {
                continue;
            }
            let outcome = match costs {
                Some(costs) => {
                    let penalty = TaskPenalty { costs: Some(costs), avoided: &[] };
                    pks::plan_with_penalties(&self.domain, &next, goal, &self.search, &penalty)
                }
                None => pks::plan(&self.domain, &next, goal, &self.search),
            };
            let Ok(PlanOutcome::Solved { plan: rest, .. }) = outcome else { continue };
            if rest.branch.is_some() || best.as_ref().is_some_and(|b| b.steps.len() <= rest.steps.len() + 1) {
                continue;
            }
            let mut steps = Vec::with_capacity(rest.steps.len() + 1);
            steps.push(first);
            steps.extend(rest.steps);
            best = Some(Plan { steps, branch: None });
        }
        best
    }

    fn send_next(&mut self) {
        let index = self.next_step;
        let mut oac = self.oac_of(index);
        if self.numbered_by_snapshot_time && !self.numbered {
            self.next_instance = self.next_instance.max(instance_base_at(self.observed_ns));
        }
        self.numbered = true;
        self.next_instance += 1;
        oac.instance_id = self.next_instance;
        self.in_flight = Some((oac.instance_id, index));
        self.command(CeaCommandKind::StartAction, oac);
        self.event(PlannerEventKind::StepSent, oac, &self.plan[index].to_string());
    }

    /// The fixed-size `plan/info` answer.
    pub fn info(&self) -> PlannerInfoResponse {
        let mut info = PlannerInfoResponse::EMPTY;
        info.state = self.state;
        info.scenario = Name::new(&self.scenario.name).unwrap_or_default();
        info.policy = Name::new(self.policy.name()).unwrap_or_default();
        info.replans = self.replans;
        if let Some((id, index)) = self.in_flight {
            info.current = self.oac_of(index);
            info.current.instance_id = id;
        }
        let _ = info.goal.set(&self.goal_text);
        info.last_replan_cause.set_truncated(&self.last_cause);
        let start = self.in_flight.map_or(self.next_step, |(_, i)| i);
        for index in start..self.plan.len() {
            if info.push_next(self.oac_of(index)).is_err() {
                break;
            }
        }
        info
    }

    /// `plan/definitions` answers.
    pub fn definitions(&self, request: &PlannerDefinitionsRequest) -> PlannerDefinitionsResponse {
        match request {
            PlannerDefinitionsRequest::ActionDefinitions => {
                PlannerDefinitionsResponse::ActionDefinitions(self.actions.clone())
            }
            PlannerDefinitionsRequest::Symbols => PlannerDefinitionsResponse::Symbols(SymbolDefinitions {
                predicates: self.scenario.predicates.clone(),
                functions: self.scenario.functions.clone(),
                constants: self.observed.as_ref().map(|o| o.constants().into_iter().collect()).unwrap_or_default(),
            }),
            PlannerDefinitionsRequest::StepCosts => PlannerDefinitionsResponse::StepCosts {
                enabled: self.costs.is_some(),
                rows: self.costs.as_ref().map(|c| c.served_rows().to_vec()).unwrap_or_default(),
            },
        }
    }
}

/// Whether the true side of a branch on `sensed` holds in `observed` (`None`:
/// it is not known).
fn sensed_outcome(observed: &KnowledgeState, sensed: &SensedFact) -> Option<bool> {
    let args: Vec<&str> = sensed.args.iter().map(String::as_str).collect();
    match &sensed.value {
        None => observed.fact(&sensed.pred, &args),
        Some(value) => observed.function(&sensed.pred, &args).map(|v| v == value),
    }
}

/// `plan` with every branch that comes before its first step decided by
/// `observed` (an initial `Kw` fact, the remaining cases of a sensed value).
fn resolve_known(mut plan: Plan, observed: &KnowledgeState) -> Result<Plan, String> {
    while plan.steps.is_empty()
        && let Some(branch) = plan.branch.take()
    {
        let Some(outcome) = sensed_outcome(observed, &branch.sensed) else {
            return Err(format!("the plan branches on {} first, which is not known", branch.sensed));
        };
        plan = if outcome { branch.if_true } else { branch.if_false };
    }
    Ok(plan)
}

fn outcome_word(outcome: ActionOutcome) -> &'static str {
    match outcome {
        ActionOutcome::Failed => "failed",
        ActionOutcome::Stopped => "was stopped",
        _ => "ended",
    }
}

/// What the planner's search pays for a step in this task: the episodic
/// memory's step costs, and the steps that failed twice left out.
struct TaskPenalty<'a> {
    costs: Option<&'a StepCosts>,
    avoided: &'a [PlanStep],
}

impl pks::StepPenalty for TaskPenalty<'_> {
    fn penalty(&self, action: &str, args: &[&str]) -> u32 {
        self.costs.map_or(0, |c| c.penalty(action, args))
    }

    fn excluded(&self, action: &str, args: &[&str]) -> bool {
        self.avoided.iter().any(|s| s.action == action && s.args.iter().map(String::as_str).eq(args.iter().copied()))
    }
}
