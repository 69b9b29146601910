//! The `spoac planner` process: the PKS-style planner with its plan execution
//! monitor, connected to the executive (thesis 2.1.1, 3.2.3, 4.2, 4.6.4–4.6.5).
//!
//! * At start it asks long-term memory (`ltm/query`) for the scenario and its OAC
//!   definitions and builds the planning domain from the plannable ones.
//! * Every `StmSnapshot` becomes the observed knowledge: only the predicates and
//!   functions the scenario exposes, only facts within their decay horizon, plus
//!   the scenario's background knowledge where perception says nothing.
//! * `PlanCommand`s: setGoal, startPlan, stopPlan, resetState, loadScenario,
//!   setPolicy (actionFinished is read from the executive's events directly).
//! * Executing: one OAC at a time as `startAction`; at every boundary (the
//!   executive's actionFinished/actionStopped, judged on the first snapshot taken
//!   after it) the monitor compares predicted and observed knowledge with the
//!   policy in force and continues, or replans from the observed state and says
//!   why on `plan/events`. An unreachable goal is reported once and the planner
//!   sends nothing until the observed knowledge changes.
//! * `plan/info` and `plan/definitions` answer late joiners.
//!
//! The process sleeps on the snapshot topic's wake-ups; it never spins.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use spoac_ipc_schema::docs::{
    self, ActionDefinition, LtmRequest, LtmResponse, PlannerDefinitionsRequest, PlannerDefinitionsResponse,
    ScenarioDefinition, SymbolDefinitions,
};
use spoac_ipc_schema::ltm_client::{ask_ltm, get_scenario};
use spoac_ipc_schema::services;
use spoac_ipc_schema::{
    ActionOutcome, CeaCommand, CeaCommandKind, CeaEventKind, CeaInfoQuery, CeaInfoRequest, CeaInfoResponse,
    FailureReason, InPlace, Name, OacInstance, PlanCommandKind, PlannerEvent, PlannerEventKind, PlannerInfoResponse,
    PlannerState, Role, StmSnapshot, Text, Transport, TransportError, Value, respond_bytes, respond_in_place,
};

use spoac_planner::PlanStep;
use spoac_planner::monitor::{Comparison, Policy, judge};
use spoac_planner::pks::{self, ActionDef, Domain, Formula, KnowledgeState, parse_formula};
use spoac_planner::{PlanOutcome, SearchConfig};

/// Longest sleep between two looks at the inputs.
pub const WAKE_TIMEOUT: Duration = Duration::from_millis(5);
/// Instance ids of the planner's OACs start here (the executive's own start at 2^62).
pub const PLANNER_INSTANCE_BASE: u64 = 1 << 40;
/// Instance ids at and above this are not the planner's (the executive's own start at 2^62).
pub const PLANNER_INSTANCE_LIMIT: u64 = 1 << 62;
/// Instance ids one planner process may use before another one started a
/// millisecond later would reach them.
pub const PLANNER_INSTANCE_SPAN_BITS: u32 = 16;

/// The first instance id of a planner started now: each process numbers from its
/// own start time (milliseconds of `CLOCK_MONOTONIC`), so a restarted planner never
/// reuses an id the executive has already run (the soak found one executed twice).
pub fn instance_base() -> u64 {
    let ms = spoac_ipc_schema::monotonic_ns() / 1_000_000;
    PLANNER_INSTANCE_BASE + ((ms << PLANNER_INSTANCE_SPAN_BITS) % (PLANNER_INSTANCE_LIMIT - PLANNER_INSTANCE_BASE))
}
/// Failures that say nothing about the world: a process that was stopped or
/// starved (the long-term memory did not answer, no sensor frames, a skill ran out
/// of time), a full queue. The planner tries the step again after
/// [`TRANSIENT_RETRY_DELAY_NS`] instead of counting a repeat as "the same failure
/// from the same knowledge", at most [`TRANSIENT_RETRIES`] times in a row.
pub const TRANSIENT_FAILURES: [FailureReason; 4] =
    [FailureReason::LtmTimeout, FailureReason::SensorsLost, FailureReason::QueueFull, FailureReason::Timeout];
/// See [`TRANSIENT_FAILURES`].
pub const TRANSIENT_RETRIES: u32 = 5;
/// See [`TRANSIENT_FAILURES`] (snapshot time, ns).
pub const TRANSIENT_RETRY_DELAY_NS: u64 = 1_000_000_000;

/// The id of the robot's own STM object.
const SELF_ID: &str = "self";

/// How to run the planner.
#[derive(Debug, Clone)]
pub struct PlannerOptions {
    /// Process group.
    pub group: String,
    /// Scenario to load at start.
    pub scenario: String,
    /// Monitor policy.
    pub policy: Policy,
    /// Search settings for every (re)planning run.
    pub search: SearchConfig,
    /// How long to wait for `spoac ltm` at start.
    pub ltm_timeout: Duration,
}

/// The planner could not start.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PlannerError {
    /// iceoryx2 refused a node or port.
    #[error(transparent)]
    Transport(#[from] TransportError),
    /// The scenario or its OACs could not be obtained or used.
    #[error("scenario {scenario:?}: {message}")]
    Scenario {
        /// Scenario name.
        scenario: String,
        /// What went wrong.
        message: String,
    },
    /// The stop signals could not be installed.
    #[error("planner: cannot install the stop signals: {0}")]
    Signals(#[source] std::io::Error),
}

/// The scenario's planning symbols.
#[derive(Debug, Clone, Default)]
pub struct Symbols {
    predicates: BTreeMap<String, u8>,
    functions: BTreeMap<String, u8>,
    background: Vec<(String, Vec<String>)>,
    /// Background facts a failure contradicted ([`PlannerCore`] retracts a default
    /// the robot did not find true); they no longer apply until the next goal.
    defeated: Vec<bool>,
}

impl Symbols {
    /// From a scenario.
    pub fn of(scenario: &ScenarioDefinition) -> Symbols {
        let background: Vec<_> = scenario.background.iter().filter_map(|fact| parse_fact(fact)).collect();
        Symbols {
            predicates: scenario.predicates.iter().map(|s| (s.name.clone(), s.arity)).collect(),
            functions: scenario.functions.iter().map(|s| (s.name.clone(), s.arity)).collect(),
            defeated: vec![false; background.len()],
            background,
        }
    }

    /// Every background fact applies again (a new goal, a reset).
    pub fn restore_background(&mut self) {
        self.defeated.iter_mut().for_each(|d| *d = false);
    }

    /// Predicate and function names (what the monitor compares).
    pub fn names(&self) -> Vec<&str> {
        self.predicates.keys().chain(self.functions.keys()).map(String::as_str).collect()
    }
}

fn parse_fact(fact: &str) -> Option<(String, Vec<String>)> {
    let (name, rest) = fact.trim().split_once('(')?;
    let args = rest.strip_suffix(')')?;
    let args = args.split(',').map(|a| a.trim().to_owned()).filter(|a| !a.is_empty()).collect();
    Some((name.trim().to_owned(), args))
}

/// The observed knowledge in a snapshot: the scenario's predicates (1-ary from
/// `Bool(true)`, 2-ary from references) and functions (0-ary on `self`), only
/// while fresh, every object id as a constant, and the background facts whose
/// predicate perception says nothing about for their first argument.
pub fn observe(snapshot: &StmSnapshot, symbols: &Symbols) -> KnowledgeState {
    observe_with_defaults(snapshot, symbols).0
}

/// [`observe`], and which background facts (indices into the scenario's list) it
/// filled in because perception said nothing.
pub fn observe_with_defaults(snapshot: &StmSnapshot, symbols: &Symbols) -> (KnowledgeState, Vec<usize>) {
    let now = snapshot.timestamp_ns;
    let mut state = KnowledgeState::new();
    for name in symbols.functions.keys() {
        state.declare_function(name);
    }
    for object in snapshot.objects() {
        let id = object.id().as_str();
        if id != SELF_ID {
            state.add_constant(id);
        }
        for property in object.properties() {
            if !property.is_fresh(now) {
                continue;
            }
            let key = property.key.as_str();
            if let Some(&arity) = symbols.predicates.get(key) {
                match (arity, property.value) {
                    (1, Value::Bool(true)) => state.set_fact(key, &[id], true),
                    (2, Value::Ref(target)) => {
                        state.add_constant(target.as_str());
                        state.set_fact(key, &[id, target.as_str()], true);
                    }
                    _ => {}
                }
            } else if let Some(&arity) = symbols.functions.get(key)
                && let (0, Value::Ref(value) | Value::Symbol(value)) = (arity, property.value)
            {
                state.add_constant(value.as_str());
                state.set_function(key, &[], value.as_str());
            }
        }
    }
    let mut applied = Vec::new();
    for (index, (predicate, args)) in symbols.background.iter().enumerate() {
        let Some(first) = args.first() else { continue };
        if symbols.defeated.get(index).copied().unwrap_or(false) {
            continue;
        }
        let perceived = snapshot.object(first).and_then(|o| o.get(predicate)).is_some_and(|p| p.is_fresh(now));
        if !perceived {
            for arg in args {
                state.add_constant(arg);
            }
            let args: Vec<&str> = args.iter().map(String::as_str).collect();
            state.set_fact(predicate, &args, true);
            applied.push(index);
        }
    }
    (state, applied)
}

/// Builds the planning domain from OAC definitions (the plannable ones).
pub fn build_domain(scenario: &str, actions: &[ActionDefinition]) -> Result<Domain, String> {
    let mut domain = Domain::new(scenario);
    for action in actions.iter().filter(|a| a.plannable) {
        let params: Vec<&str> = action.params.iter().map(String::as_str).collect();
        let def = ActionDef::parse(&action.name, &params, &action.precondition, &action.effect)
            .map_err(|e| format!("OAC {}: {e}", action.name))?;
        domain.add_action(def);
    }
    Ok(domain)
}

/// Asks `spoac ltm` for the scenario and its OAC definitions, retrying until `timeout`.
pub fn fetch_scenario(
    transport: &Transport,
    scenario: &str,
    timeout: Duration,
) -> Result<(ScenarioDefinition, Vec<ActionDefinition>), PlannerError> {
    let error = |message: String| PlannerError::Scenario { scenario: scenario.to_owned(), message };
    let definition = get_scenario(transport, scenario, timeout).map_err(|e| error(e.to_string()))?;
    let actions = match ask_ltm(transport, &LtmRequest::GetScenarioActions(scenario.to_owned()), timeout) {
        Ok(LtmResponse::Actions(actions)) => actions,
        Ok(other) => return Err(error(format!("long-term memory answered {other:?}"))),
        Err(e) => return Err(error(e.to_string())),
    };
    Ok((definition, actions))
}

/// A step that ended, waiting for the first snapshot taken after it.
#[derive(Debug, Clone, Copy)]
struct Boundary {
    tick: u64,
    outcome: ActionOutcome,
    reason: FailureReason,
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
    unreachable_at: Option<std::collections::BTreeSet<String>>,
    replans: u32,
    last_cause: String,
    /// The last failed step, its reason and the knowledge it failed in.
    last_failure: Option<(PlanStep, FailureReason, std::collections::BTreeSet<String>)>,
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
}

impl PlannerCore {
    /// A planner for a scenario and its OAC definitions.
    pub fn new(
        scenario: ScenarioDefinition,
        actions: Vec<ActionDefinition>,
        policy: Policy,
        search: SearchConfig,
    ) -> Result<PlannerCore, String> {
        let domain = build_domain(&scenario.name, &actions)?;
        let symbols = Symbols::of(&scenario);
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
            next_instance: instance_base(),
            awaiting: None,
            resume_after_tick: None,
            commands: Vec::new(),
            events: Vec::new(),
            command_sequence: 0,
            event_sequence: 0,
            last_search_ns: 0,
        })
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

    fn event(&mut self, kind: PlannerEventKind, action: OacInstance, text: &str) {
        self.event_sequence += 1;
        let mut body = Text::EMPTY;
        // Longer texts are cut; the log has the full text.
        body.set_truncated(text);
        self.events.push(PlannerEvent {
            sequence: self.event_sequence,
            timestamp_ns: spoac_ipc_schema::monotonic_ns(),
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
    pub fn set_goal(&mut self, text: &str) -> Result<(), String> {
        let goal = parse_formula(text).map_err(|e| format!("goal {text:?}: {e}"))?;
        self.stop_plan();
        self.goal_text = text.to_owned();
        self.goal = Some(goal);
        self.replans = 0;
        self.transient_retries = 0;
        self.retry_at_ns = None;
        self.last_failure = None;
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
    pub fn resume(&mut self, goal: &str, running: Option<u64>, queued: &[OacInstance]) -> Result<(), String> {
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
        self.plan.clear();
        self.predicted.clear();
        self.boundary = None;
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
        self.observed = None;
        self.goal = None;
        self.goal_text.clear();
    }

    /// setPolicy.
    pub fn set_policy(&mut self, name: &str) -> Result<(), String> {
        self.policy = Policy::parse(name).map_err(|e| e.to_string())?;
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
            self.boundary = Some(Boundary { tick, outcome, reason });
        }
    }

    /// A new snapshot arrived.
    pub fn snapshot(&mut self, snapshot: &StmSnapshot) {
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
                } else if self.in_flight.is_some() && self.goal_holds() {
                    // The plan changed under the running OAC: someone else finished
                    // the task. Stop the OAC; nothing is left to do.
                    let step = self.in_flight.map(|(_, i)| self.plan[i].to_string()).unwrap_or_default();
                    self.stop_in_flight();
                    self.last_cause = format!("the goal holds while {step} was running: stopped it");
                    tracing::info!("{}", self.last_cause);
                    self.reach_goal();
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

    fn observed_literals(&self) -> std::collections::BTreeSet<String> {
        let names = self.symbols.names();
        self.observed.as_ref().map(|o| spoac_planner::monitor::literals(o, &names)).unwrap_or_default()
    }

    fn goal_holds(&self) -> bool {
        match (&self.goal, &self.observed) {
            (Some(goal), Some(observed)) => observed.holds(goal).unwrap_or(false),
            _ => false,
        }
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
            self.reach_goal();
            return;
        }
        if boundary.outcome != ActionOutcome::Succeeded {
            let step = self.plan[index].clone();
            let cause = format!("{step} {}: {}", outcome_word(boundary.outcome), boundary.reason);
            if TRANSIENT_FAILURES.contains(&boundary.reason) && self.transient_retries < TRANSIENT_RETRIES {
                // Nothing learnt about the world: the same plan, a little later.
                self.transient_retries += 1;
                self.replans += 1;
                self.plan.clear();
                self.predicted.clear();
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
                // plan would repeat it. Wait for the knowledge to change instead.
                self.replans += 1;
                self.plan.clear();
                self.predicted.clear();
                self.state = PlannerState::GoalUnreachable;
                self.unreachable_at = Some(known);
                self.last_cause = format!("{cause} twice from the same knowledge; waiting for new observations");
                tracing::warn!("{}", self.last_cause);
                let text = self.last_cause.clone();
                self.event(PlannerEventKind::GoalUnreachable, OacInstance::NONE, &text);
                return;
            }
            self.last_failure = Some((step, boundary.reason, known));
            self.replan(&cause);
            return;
        }
        self.next_step = index + 1;
        self.last_failure = None;
        self.transient_retries = 0;
        let (Some(goal), Some(observed)) = (self.goal.clone(), self.observed.clone()) else { return };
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

    /// The target of `step` was not seen where the plan expected it: a background
    /// (default) fact relating the step's objects that perception never confirmed is
    /// retracted, so that the next plan does not rely on it (the apple juice the
    /// scenario assumes in the fridge was taken away by someone).
    fn defeat_defaults(&mut self, step: &PlanStep) {
        let Some(observed) = self.observed.as_mut() else { return };
        for &index in &self.defaults_applied {
            let Some((predicate, args)) = self.symbols.background.get(index) else { continue };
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
            self.reach_goal();
            return;
        }
        let started = Instant::now();
        let outcome = pks::plan(&self.domain, &observed, &goal, &self.search);
        self.last_search_ns = started.elapsed().as_nanos() as u64;
        let unreachable = |core: &mut PlannerCore, why: String| {
            core.plan.clear();
            core.predicted.clear();
            core.state = PlannerState::GoalUnreachable;
            core.unreachable_at = Some(core.observed_literals());
            core.last_cause = why.clone();
            tracing::warn!("goal unreachable: {why}");
            core.event(PlannerEventKind::GoalUnreachable, OacInstance::NONE, &why);
        };
        match outcome {
            Ok(PlanOutcome::Solved { plan, .. }) => {
                let steps = plan.steps.clone();
                match pks::replay(&self.domain, &observed, &goal, &plan) {
                    Ok(predicted) => {
                        self.plan = steps;
                        self.predicted = predicted;
                        self.next_step = 0;
                        self.state = PlannerState::Executing;
                        let text: Vec<String> = self.plan.iter().map(ToString::to_string).collect();
                        self.event(PlannerEventKind::PlanFound, OacInstance::NONE, &text.join("; "));
                        if self.plan.is_empty() {
                            self.reach_goal();
                        } else {
                            self.send_next();
                        }
                    }
                    Err(e) => unreachable(self, format!("the plan found does not replay: {e}")),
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

    fn send_next(&mut self) {
        let index = self.next_step;
        let mut oac = self.oac_of(index);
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
        }
    }
}

fn outcome_word(outcome: ActionOutcome) -> &'static str {
    match outcome {
        ActionOutcome::Failed => "failed",
        ActionOutcome::Stopped => "was stopped",
        _ => "ended",
    }
}

/// How long a starting planner waits for the executive's `cea/info` answer.
pub const EXECUTIVE_INFO_TIMEOUT: Duration = Duration::from_millis(500);

/// The executive's state, if an executive answers (`None` when there is none yet).
fn ask_executive(transport: &Transport) -> Result<Option<CeaInfoResponse>, String> {
    let client = transport.client(&services::CEA_INFO).map_err(|e| e.to_string())?;
    let pending = client.request(CeaInfoRequest { query: CeaInfoQuery::All }).map_err(|e| e.to_string())?;
    if pending.number_of_server_connections() == 0 {
        return Ok(None);
    }
    let answer = spoac_ipc_schema::wait_response(&pending, EXECUTIVE_INFO_TIMEOUT).map_err(|e| e.to_string())?;
    Ok(answer.map(|a| *a))
}

/// Runs the planner process until SIGINT/SIGTERM.
pub fn run(options: PlannerOptions) -> Result<(), PlannerError> {
    spoac_ipc_schema::shutdown::install().map_err(PlannerError::Signals)?;
    let transport = Transport::open(&options.group, Role::Planner)?;
    let (scenario, actions) = fetch_scenario(&transport, &options.scenario, options.ltm_timeout)?;
    let mut core = PlannerCore::new(scenario, actions, options.policy, options.search.clone())
        .map_err(|message| PlannerError::Scenario { scenario: options.scenario.clone(), message })?;
    let snapshots = transport.subscriber(&services::CEA_SNAPSHOT)?;
    let cea_events = transport.subscriber(&services::CEA_EVENTS)?;
    let plan_commands = transport.subscriber(&services::PLAN_COMMANDS)?;
    let cea_commands = transport.publisher(&services::CEA_COMMANDS)?;
    let plan_events = transport.publisher(&services::PLAN_EVENTS)?;
    let info = transport.server(&services::PLAN_INFO)?;
    let definitions = transport.byte_server(&services::PLAN_DEFINITIONS)?;
    let report = |what: &str, e: &dyn std::fmt::Display| tracing::warn!("planner: {what}: {e}");
    // A planner that starts while the executive is working on a goal (this one
    // was restarted) takes the task up: the executive kept the goal.
    match ask_executive(&transport) {
        Ok(Some(info)) if info.goal_active => {
            let running = (info.current.instance_id != 0).then_some(info.current.instance_id);
            if let Err(e) = core.resume(info.goal.as_str(), running, info.queue()) {
                report("resuming the executive's goal", &e);
            }
        }
        Ok(_) => {}
        Err(e) => report("asking the executive for its goal", &e),
    }
    println!("planner ready: group {}, scenario {}, policy {}", options.group, options.scenario, core.policy());
    while !spoac_ipc_schema::shutdown::requested() {
        if let Err(e) = snapshots.wait(WAKE_TIMEOUT) {
            report("waiting", &e);
        }
        // Commands first, then the executive's events, then the newest snapshot:
        // a boundary is judged on a snapshot taken after the event.
        while let Ok(Some(command)) = plan_commands.receive() {
            match command.kind {
                PlanCommandKind::SetGoal => {
                    if let Err(e) = core.set_goal(command.text.as_str()) {
                        report("setGoal", &e);
                    }
                }
                PlanCommandKind::StartPlan => core.start_plan(),
                PlanCommandKind::StopPlan => core.stop_plan(),
                PlanCommandKind::ResetState => core.reset_state(),
                PlanCommandKind::SetPolicy => {
                    if let Err(e) = core.set_policy(command.text.as_str()) {
                        report("setPolicy", &e);
                    }
                }
                PlanCommandKind::LoadScenario => {
                    match fetch_scenario(&transport, command.text.as_str(), options.ltm_timeout)
                        .map_err(|e| e.to_string())
                        .and_then(|(s, a)| PlannerCore::new(s, a, core.policy(), options.search.clone()))
                    {
                        Ok(new_core) => core = new_core,
                        Err(e) => report("loadScenario", &e),
                    }
                }
                // The planner follows the executive's events directly; the bridge's
                // copies and explicit updateState requests need nothing more.
                PlanCommandKind::ActionFinished | PlanCommandKind::UpdateState => {}
            }
        }
        while let Ok(Some(event)) = cea_events.receive() {
            if matches!(event.kind, CeaEventKind::ActionFinished | CeaEventKind::ActionStopped) {
                core.action_ended(event.action.instance_id, event.tick, event.outcome, event.reason);
            }
        }
        if let Ok(Some(snapshot)) = snapshots.latest() {
            core.snapshot(&snapshot);
        }
        for command in core.commands.drain(..) {
            if let Err(e) = cea_commands.publish(command) {
                report("sending a command", &e);
            }
        }
        for event in core.events.drain(..) {
            if let Err(e) = plan_events.publish(event) {
                report("publishing an event", &e);
            }
        }
        while let Ok(Some(request)) = info.receive() {
            let answer = core.info();
            let _ = respond_in_place(&request, |slot| {
                slot.write(answer);
                // SAFETY: the whole value was written.
                unsafe { InPlace::written() }
            });
        }
        while let Ok(Some(request)) = definitions.receive_bytes() {
            let answer = match docs::decode::<PlannerDefinitionsRequest>(request.payload()) {
                Ok(asked) => core.definitions(&asked),
                Err(e) => PlannerDefinitionsResponse::Error(e.to_string()),
            };
            if let Ok(bytes) = docs::encode(&answer) {
                let _ = respond_bytes(&request, &bytes);
            }
        }
        let _ = cea_events.clear_wakeups();
        let _ = plan_commands.clear_wakeups();
        let _ = info.clear_wakeups();
        let _ = definitions.clear_wakeups();
    }
    Ok(())
}
