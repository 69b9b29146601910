//! Decision replay of the planner: today's [`PlannerCore`] re-run on the inputs a
//! recording holds, and its decisions compared with the recorded ones.
//!
//! A recording of a group holds, stamped with their receive times, every message
//! the planner received (`plan/commands`, `cea/events`, `cea/snapshot`) and every
//! decision it took (its `cea/commands`, picked out by [`is_planner_decision`], and
//! `plan/events`). [`Replay`] owns a fresh core built from the scenario and OAC
//! definitions the planner got from long-term memory; [`Replay::feed`] takes the
//! inputs in receive order and hands each to the core through the same methods
//! the planner process uses ([`PlannerCore::plan_command`],
//! [`PlannerCore::cea_event`], [`PlannerCore::snapshot`]), so the two can never
//! map a message differently. What the core decides in answer to an input is
//! stamped with that input's time. [`compare`] (or [`Replay::compare`], which also
//! says what the planner knew) finds the first decision that differs.
//!
//! ```no_run
//! # use spoac_roles::planner::replay::{Replay, Timed, Input, Decision, executive_order, instance_base_of};
//! # fn inputs() -> Vec<Timed<Input>> { vec![] }
//! # fn recorded() -> Vec<Timed<Decision>> { vec![] }
//! # fn definitions() -> (spoac_ipc_schema::docs::ScenarioDefinition, Vec<spoac_ipc_schema::docs::ActionDefinition>) { unimplemented!() }
//! let (scenario, actions) = definitions();
//! let recorded = recorded();
//! let policy = spoac_planner::monitor::Policy::PrecondsTrue;
//! let mut replay = Replay::new(scenario, actions, policy, Default::default())?;
//! if let Some(base) = instance_base_of(&recorded) {
//!     replay = replay.with_instance_base(base);
//! }
//! let mut inputs = inputs();
//! executive_order(&mut inputs);
//! for input in inputs {
//!     replay.feed(input);
//! }
//! println!("{}", replay.compare(&recorded));
//! # Ok::<(), spoac_roles::planner::DomainError>(())
//! ```
//!
//! # The order of the inputs, and which snapshots
//!
//! The planner process reads, at each wake-up, its plan commands, then every
//! snapshot its subscriber still holds (two at most; older ones are dropped)
//! merged by tick with the executive's events (an event of tick `t` before a
//! snapshot of tick `t` or later). A recorder's receive order can put an event and
//! a snapshot of nearby ticks either way round, so [`executive_order`] puts a
//! recording's inputs into that same order before they are fed.
//!
//! The replay then feeds every recorded snapshot, where the live planner may have
//! missed some. Both decide the same because the core reacts to a snapshot only
//! through the knowledge observed in it and a few thresholds:
//!
//! * a snapshot whose observed knowledge equals the previous one's decides
//!   nothing new (planning, a goal that holds and a changed knowledge after an
//!   unreachable goal all look at the knowledge only);
//! * a threshold — the first snapshot taken at or after an OAC's end, after a
//!   transient retry's delay, after a resumed OAC's end — is crossed by the
//!   replay on the first such snapshot and by the live planner on the first one
//!   it kept, a few milliseconds later; with the same knowledge in both the
//!   decision is the same;
//! * an OAC's end whose "after" snapshot was already read is judged on it at once.
//!
//! So a replay differs only where the knowledge in a snapshot the live planner
//! missed differs from the next one it read and decided on — a race in the run,
//! which the replay reports with what the planner knew.
//!
//! # What is compared
//!
//! Before comparing, both streams are normalised ([`compare`]):
//!
//! * dropped: wall-clock stamps (`timestamp_ns`, `search_ns`), sequence numbers
//!   and receive times (a decision's time is only reported);
//! * instance ids: a planner numbers its OACs from its start time
//!   ([`instance_base`](super::instance_base)), one more for each it sends, so an
//!   id is compared as its offset from the lowest planner id of its stream;
//! * one wake-up's commands and events go out together: when both topics differ
//!   within [`WAKE_TIMEOUT`](super::WAKE_TIMEOUT), the event is reported (it
//!   carries the plan and the cause);
//! * kept: the kind of each decision, the OAC's name and arguments, event texts
//!   (plan text, replan cause, why a goal is unreachable), step indices, plan
//!   lengths and replan counts.
//!
//! Commands and events travel on two topics whose relative order a recording
//! does not keep, so each is compared in its own order; the first difference is
//! the earliest of the two. `loadScenario` needs long-term memory and is not
//! replayed: it is reported as an unsupported input ([`DifferenceKind::Unsupported`]).
//! A planner that took a task up after a restart ([`PlannerCore::resume`]) learnt
//! it from the executive's `cea/info`, which no recording holds: replay a
//! recording from a planner's start.
//!
//! The replay never opens a port and never reads a clock for a decision.

mod compare;
#[cfg(test)]
mod tests;

use core::fmt;

use spoac_ipc_schema::docs::{ActionDefinition, ScenarioDefinition};
use spoac_ipc_schema::{CeaCommand, CeaCommandKind, CeaEvent, PlanCommand, PlannerEvent, StmSnapshot};
use spoac_planner::SearchConfig;
use spoac_planner::monitor::Policy;

pub use self::compare::{Comparison, Difference, DifferenceKind, FieldDifference, compare};
use super::core::{DomainError, PlanCommandFollowUp, PlannerCore};
use super::costs::StepCosts;
use super::{PLANNER_INSTANCE_BASE, PLANNER_INSTANCE_LIMIT};

/// A message the planner received.
// A plan command is 1.3 KiB, moved once from the reader into the core; boxing
// it would buy nothing but an allocation per message (the snapshot, 100 times
// larger, is boxed).
#[allow(clippy::large_enum_variant)]
#[derive(Clone)]
pub enum Input {
    /// On `plan/commands`.
    Plan(PlanCommand),
    /// On `cea/events`.
    Cea(CeaEvent),
    /// On `cea/snapshot`.
    Snapshot(Box<StmSnapshot>),
}

impl fmt::Debug for Input {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Input::Plan(command) => f.debug_tuple("Plan").field(&command.kind).field(&command.text).finish(),
            Input::Cea(event) => f.debug_tuple("Cea").field(&event.kind).field(&event.action).finish(),
            Input::Snapshot(snapshot) => f.debug_struct("Snapshot").field("tick", &snapshot.tick).finish(),
        }
    }
}

/// A value with the time it was received (ns, the recording's clock).
#[derive(Debug, Clone, PartialEq)]
pub struct Timed<T> {
    /// Receive time (ns).
    pub at_ns: u64,
    /// The value.
    pub value: T,
}

/// Something the planner decided.
// Both are the payloads as published (an event 1.4 KiB, a command 0.3 KiB);
// a run decides a few hundred times, so the padding does not matter.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Decision {
    /// A command for the executive (`cea/commands`).
    Command(CeaCommand),
    /// An event on `plan/events`.
    Event(PlannerEvent),
}

/// Whether a recorded `cea/commands` message is the planner's: it sends only
/// startAction and stopAction for OACs it numbered (ids in
/// [`PLANNER_INSTANCE_BASE`]`..`[`PLANNER_INSTANCE_LIMIT`]) and taskComplete.
/// The CLI's and tools' commands (assume, reset, pause, OACs numbered outside
/// that range) are not.
pub fn is_planner_decision(cmd: &CeaCommand) -> bool {
    match cmd.kind {
        CeaCommandKind::StartAction | CeaCommandKind::StopAction => {
            (PLANNER_INSTANCE_BASE..PLANNER_INSTANCE_LIMIT).contains(&cmd.action.instance_id)
        }
        CeaCommandKind::TaskComplete => true,
        _ => false,
    }
}

/// The instance base the recorded planner numbered from (its first startAction's
/// id less one), for [`Replay::with_instance_base`]: the recorded executive events
/// name the recorded ids, and the replayed core must use the same ones to follow them.
pub fn instance_base_of(recorded: &[Timed<Decision>]) -> Option<u64> {
    recorded.iter().find_map(|d| match d.value {
        Decision::Command(c) if c.kind == CeaCommandKind::StartAction && is_planner_decision(&c) => {
            Some(c.action.instance_id - 1)
        }
        _ => None,
    })
}

/// Puts a recording's inputs (in receive order) into the order the planner
/// process reads them: each executive event just before the first snapshot of
/// its tick or later (and after every earlier one), plan commands before the
/// next snapshot received after them; among inputs before the same snapshot,
/// receive order. Snapshots keep their order. A moved input takes the time of
/// the input after it where its own would run backwards, so times never decrease.
pub fn executive_order(inputs: &mut [Timed<Input>]) {
    let ticks: Vec<u64> = inputs
        .iter()
        .filter_map(|i| match &i.value {
            Input::Snapshot(s) => Some(s.tick),
            _ => None,
        })
        .collect();
    let mut seen = 0;
    let mut keys = Vec::with_capacity(inputs.len());
    for input in inputs.iter() {
        keys.push(match &input.value {
            Input::Snapshot(_) => {
                seen += 1;
                (seen - 1, 1)
            }
            Input::Plan(_) => (seen, 0),
            Input::Cea(event) => {
                // The first snapshot of the event's tick or later, looked for near
                // where it was received and never across a restart of the
                // executive (where ticks start again).
                let mut at = seen;
                while at > 0 && ticks[at - 1] >= event.tick && (at == 1 || ticks[at - 2] <= ticks[at - 1]) {
                    at -= 1;
                }
                while at < ticks.len() && ticks[at] < event.tick && (at == 0 || ticks[at - 1] <= ticks[at]) {
                    at += 1;
                }
                (at, 0)
            }
        });
    }
    let mut order: Vec<usize> = (0..inputs.len()).collect();
    order.sort_by_key(|&i| keys[i]);
    let mut sorted: Vec<Timed<Input>> = order.iter().map(|&i| inputs[i].clone()).collect();
    for i in (0..sorted.len().saturating_sub(1)).rev() {
        sorted[i].at_ns = sorted[i].at_ns.min(sorted[i + 1].at_ns);
    }
    for (slot, input) in inputs.iter_mut().zip(sorted) {
        *slot = input;
    }
}

/// An input the replay cannot carry out as the live planner did.
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub enum UnsupportedInput {
    /// loadScenario: the live planner asked long-term memory for another
    /// scenario; offline there is none to ask.
    LoadScenario {
        /// The scenario asked for.
        scenario: String,
    },
    /// An input older than the one before it: the caller must feed in receive order.
    OutOfOrder {
        /// The time of the input before it (ns).
        previous_ns: u64,
    },
}

impl fmt::Display for UnsupportedInput {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            UnsupportedInput::LoadScenario { scenario } => {
                write!(f, "loadScenario({scenario}) needs long-term memory and cannot be replayed offline")
            }
            UnsupportedInput::OutOfOrder { previous_ns } => {
                write!(f, "an input fed out of receive order (the one before it was at {previous_ns} ns)")
            }
        }
    }
}

/// Today's planner core re-run on a recording's inputs.
pub struct Replay {
    core: PlannerCore,
    decisions: Vec<Timed<Decision>>,
    /// What the core knew after an input, each time it changed.
    knowledge: Vec<Timed<Vec<String>>>,
    unsupported: Vec<Timed<UnsupportedInput>>,
    /// Plan commands the core refused (the live planner logs them and goes on).
    refused: Vec<Timed<String>>,
    first_ns: Option<u64>,
    last_ns: u64,
}

impl fmt::Debug for Replay {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Replay")
            .field("state", &self.core.state())
            .field("decisions", &self.decisions.len())
            .field("unsupported", &self.unsupported)
            .finish_non_exhaustive()
    }
}

impl Replay {
    /// A replay of a planner for this scenario, its OAC definitions, policy and
    /// search settings. It numbers its OACs from [`PLANNER_INSTANCE_BASE`] until
    /// told otherwise ([`Replay::with_instance_base`]).
    pub fn new(
        scenario: ScenarioDefinition,
        actions: Vec<ActionDefinition>,
        policy: Policy,
        search: SearchConfig,
    ) -> Result<Replay, DomainError> {
        let mut core = PlannerCore::new(scenario, actions, policy, search)?;
        core.set_instance_base(PLANNER_INSTANCE_BASE);
        Ok(Replay {
            core,
            decisions: Vec::new(),
            knowledge: Vec::new(),
            unsupported: Vec::new(),
            refused: Vec::new(),
            first_ns: None,
            last_ns: 0,
        })
    }

    /// Numbers the replayed OACs from `base + 1` (see [`instance_base_of`]).
    pub fn with_instance_base(mut self, base: u64) -> Replay {
        self.core.set_instance_base(base);
        self
    }

    /// Costs steps as the recorded planner did: from the counts it started from
    /// (and on from the recorded events, as it did).
    pub fn with_step_costs(mut self, costs: StepCosts) -> Replay {
        self.core.use_step_costs(costs);
        self
    }

    /// Hands one input to the core as the planner process does, and stamps what
    /// it decided with the input's time.
    pub fn feed(&mut self, input: Timed<Input>) {
        let at_ns = input.at_ns;
        if self.first_ns.is_some() && at_ns < self.last_ns {
            let previous_ns = self.last_ns;
            self.unsupported.push(Timed { at_ns, value: UnsupportedInput::OutOfOrder { previous_ns } });
        }
        self.first_ns.get_or_insert(at_ns);
        self.last_ns = self.last_ns.max(at_ns);
        match input.value {
            Input::Plan(command) => match self.core.plan_command(&command) {
                Ok(PlanCommandFollowUp::Done) => {}
                Ok(PlanCommandFollowUp::LoadScenario(scenario)) => {
                    self.unsupported.push(Timed { at_ns, value: UnsupportedInput::LoadScenario { scenario } });
                }
                Err(e) => self.refused.push(Timed { at_ns, value: crate::error_chain(&e) }),
            },
            Input::Cea(event) => self.core.cea_event(&event),
            Input::Snapshot(snapshot) => self.core.snapshot(&snapshot),
        }
        for command in self.core.commands.drain(..) {
            self.decisions.push(Timed { at_ns, value: Decision::Command(command) });
        }
        for event in self.core.events.drain(..) {
            self.decisions.push(Timed { at_ns, value: Decision::Event(event) });
        }
        let facts: Vec<String> = self.core.observed_facts().into_iter().collect();
        if self.knowledge.last().is_none_or(|k| k.value != facts) {
            self.knowledge.push(Timed { at_ns, value: facts });
        }
    }

    /// What the replayed planner decided, in order.
    pub fn decisions(&self) -> &[Timed<Decision>] {
        &self.decisions
    }

    /// Inputs the replay could not carry out as the live planner did.
    pub fn unsupported(&self) -> &[Timed<UnsupportedInput>] {
        &self.unsupported
    }

    /// Plan commands the core refused, with why (a malformed goal, an unknown policy).
    pub fn refused(&self) -> &[Timed<String>] {
        &self.refused
    }

    /// What the replayed planner knew at `at_ns` (after the inputs up to then).
    pub fn facts_at(&self, at_ns: u64) -> &[String] {
        let after = self.knowledge.partition_point(|k| k.at_ns <= at_ns);
        after.checked_sub(1).map_or(&[], |i| &self.knowledge[i].value)
    }

    /// The core, for its state, plan and answers.
    pub fn core(&self) -> &PlannerCore {
        &self.core
    }

    /// [`compare`] with the replay's own decisions, its first input as the origin
    /// of times, an unsupported input as a difference of its own (unless a
    /// decision differed before it), and what the planner knew at the difference.
    pub fn compare(&self, recorded: &[Timed<Decision>]) -> Comparison {
        let mut comparison = compare(recorded, &self.decisions);
        if let Some(unsupported) = self.unsupported.first() {
            let earlier = matches!(&comparison, Comparison::Differ(d) if d.at_ns < unsupported.at_ns);
            if !earlier {
                let index = recorded.iter().filter(|d| d.at_ns < unsupported.at_ns).count();
                comparison = Comparison::Differ(Box::new(Difference::unsupported(index, unsupported)));
            }
        }
        if let Comparison::Differ(difference) = &mut comparison {
            if let Some(origin) = self.first_ns {
                difference.origin_ns = origin.min(difference.at_ns);
            }
            let when = difference.replayed.as_ref().map_or(difference.at_ns, |d| d.at_ns);
            difference.knew = self.facts_at(when).to_vec();
        }
        comparison
    }
}
