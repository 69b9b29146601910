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
//! # use spoac_roles::planner::replay::{Replay, Timed, Input, Decision, instance_base_of};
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
//! for input in inputs() {
//!     replay.feed(input);
//! }
//! println!("{}", replay.compare(&recorded));
//! # Ok::<(), spoac_roles::planner::DomainError>(())
//! ```
//!
//! # Every snapshot, or only the newest
//!
//! The live planner reads only the newest snapshot at each wake-up (its
//! subscriber keeps two and drops older ones, so which snapshots it saw depends on
//! timing and is not in any recording); the replay feeds every recorded snapshot.
//! Both decide the same because the core reacts to a snapshot only through the
//! knowledge observed in it and a few thresholds:
//!
//! * a snapshot whose observed knowledge equals the previous one's decides
//!   nothing new (planning, a goal that holds and a changed knowledge after an
//!   unreachable goal all look at the knowledge only);
//! * a threshold — the first snapshot taken at or after an OAC's end, after a
//!   transient retry's delay, after a resumed OAC's end — is crossed by the
//!   replay on the first such snapshot and by the live planner on the newest one
//!   of that wake-up, a few milliseconds later; with the same knowledge in both
//!   the decision is the same;
//! * whether an OAC's end or the snapshot after it is read first does not matter:
//!   an end whose "after" snapshot was already read is judged on it at once.
//!
//! So a replay differs only where the knowledge changed between two snapshots the
//! live planner read in one wake-up — a real race in the run, which the replay
//! reports with what the planner knew.
//!
//! # What is compared
//!
//! Before comparing, both streams are normalised ([`compare`]):
//!
//! * dropped: wall-clock stamps (`timestamp_ns`, `search_ns`), sequence numbers
//!   and receive times (a decision's time is only reported);
//! * instance ids: a planner numbers its OACs from its start time
//!   ([`instance_base`](super::instance_base)), so ids are compared by their
//!   order of first appearance (commands first, then events): the first id of
//!   each run matches the first id of the other, and so on;
//! * kept: the kind of each decision, the OAC's name and arguments, event texts
//!   (plan text, replan cause, why a goal is unreachable), step indices, plan
//!   lengths and replan counts.
//!
//! Commands and events travel on two topics whose relative order a recording
//! does not keep, so each is compared in its own order; the first difference is
//! the earliest of the two. `loadScenario` needs long-term memory and is not
//! replayed: it is reported as an unsupported input ([`DifferenceKind::Unsupported`]).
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
use super::{PLANNER_INSTANCE_BASE, PLANNER_INSTANCE_LIMIT};

/// A message the planner received.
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
