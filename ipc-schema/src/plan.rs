//! The planner's interfaces (thesis 4.6.4–4.6.5): `PlanControllerTopic` =
//! [`PlanCommand`], `PlannerInfo` = [`PlannerInfoRequest`] → [`PlannerInfoResponse`].
//! Action definitions and symbols are variable-size and travel as postcard bytes
//! (see [`crate::docs`]).

use iceoryx2::prelude::ZeroCopySend;

use crate::capacity::{CapacityError, PLAN_LIST_CAPACITY};
use crate::name::{Name, Text};
use crate::oac::{ActionOutcome, FailureReason, OacInstance};

/// What a [`PlanCommand`] asks of the planner.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[repr(C)]
#[type_name("spoac.v1.PlanCommandKind")]
pub enum PlanCommandKind {
    /// Set the goal: `text` is a PKS goal formula.
    SetGoal = 0,
    /// Re-read the latest `StmSnapshot` now (the planner follows snapshots anyway).
    UpdateState = 1,
    /// An OAC ended: `action`, `outcome`, `reason`.
    ActionFinished = 2,
    /// Plan toward the goal and start executing.
    StartPlan = 3,
    /// Stop executing the plan; the planner starts over on the next startPlan.
    StopPlan = 4,
    /// Forget the knowledge state (STM was reinitialised).
    ResetState = 5,
    /// Load the scenario named in `text` from long-term memory.
    LoadScenario = 6,
    /// Select the execution-monitor policy named in `text` (`preconds-true`, …).
    SetPolicy = 7,
}

/// A command on `plan/commands` (PlanControllerTopic).
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("spoac.v1.PlanCommand")]
pub struct PlanCommand {
    /// The sender's sequence number.
    pub sequence: u64,
    /// Which command.
    pub kind: PlanCommandKind,
    /// For ActionFinished.
    pub outcome: ActionOutcome,
    /// For ActionFinished with a failure.
    pub reason: FailureReason,
    /// For ActionFinished.
    pub action: OacInstance,
    /// Goal formula, scenario name or policy name.
    pub text: Text,
}

impl PlanCommand {
    /// A command without arguments.
    pub const fn simple(sequence: u64, kind: PlanCommandKind) -> PlanCommand {
        PlanCommand {
            sequence,
            kind,
            outcome: ActionOutcome::None,
            reason: FailureReason::None,
            action: OacInstance::NONE,
            text: Text::EMPTY,
        }
    }

    /// A command with a text argument (goal, scenario, policy).
    pub fn with_text(sequence: u64, kind: PlanCommandKind, text: &str) -> Result<PlanCommand, CapacityError> {
        Ok(PlanCommand { text: Text::new(text)?, ..PlanCommand::simple(sequence, kind) })
    }
}

/// The planner's state as reported by `plan/info`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[repr(C)]
#[type_name("spoac.v1.PlannerState")]
pub enum PlannerState {
    /// No scenario loaded yet.
    Unconfigured = 0,
    /// Scenario loaded, no plan running.
    Idle = 1,
    /// Searching for a plan.
    Planning = 2,
    /// Sending and following the plan.
    Executing = 3,
    /// The goal holds in the observed knowledge.
    GoalReached = 4,
    /// No plan reaches the goal from what is known; waiting for new knowledge.
    GoalUnreachable = 5,
}

/// What a [`PlannerInfoRequest`] asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[repr(C)]
#[type_name("spoac.v1.PlannerInfoQuery")]
pub enum PlannerInfoQuery {
    /// getCurrentAction.
    CurrentAction = 0,
    /// getGoal.
    Goal = 1,
    /// getNextActions(max).
    NextActions = 2,
    /// Everything fixed-size.
    All = 3,
}

/// A query on `plan/info` (PlannerInfo).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[repr(C)]
#[type_name("spoac.v1.PlannerInfoRequest")]
pub struct PlannerInfoRequest {
    /// What is asked.
    pub query: PlannerInfoQuery,
    /// For NextActions: at most this many.
    pub max: u32,
}

/// The answer on `plan/info`.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("spoac.v1.PlannerInfoResponse")]
pub struct PlannerInfoResponse {
    /// State.
    pub state: PlannerState,
    /// The loaded scenario.
    pub scenario: Name,
    /// The monitor policy in force.
    pub policy: Name,
    /// Replans since the goal was set.
    pub replans: u32,
    /// The action the planner believes should run now.
    pub current: OacInstance,
    /// The goal formula.
    pub goal: Text,
    /// Cause of the last replan (policy and differing facts), or why unreachable.
    pub last_replan_cause: Text,
    next_count: u32,
    next: [OacInstance; PLAN_LIST_CAPACITY],
}

impl PlannerInfoResponse {
    /// An empty answer.
    pub const EMPTY: PlannerInfoResponse = PlannerInfoResponse {
        state: PlannerState::Unconfigured,
        scenario: Name::EMPTY,
        policy: Name::EMPTY,
        replans: 0,
        current: OacInstance::NONE,
        goal: Text::EMPTY,
        last_replan_cause: Text::EMPTY,
        next_count: 0,
        next: [OacInstance::NONE; PLAN_LIST_CAPACITY],
    };

    /// The next planned actions (the current one first).
    pub fn next_actions(&self) -> &[OacInstance] {
        &self.next[..(self.next_count as usize).min(PLAN_LIST_CAPACITY)]
    }

    /// Appends a planned action; fails past [`PLAN_LIST_CAPACITY`].
    pub fn push_next(&mut self, oac: OacInstance) -> Result<(), CapacityError> {
        let count = self.next_actions().len();
        if count == PLAN_LIST_CAPACITY {
            return Err(CapacityError::Full { what: "planned actions", capacity: PLAN_LIST_CAPACITY });
        }
        self.next[count] = oac;
        self.next_count = count as u32 + 1;
        Ok(())
    }
}

/// What a [`PlannerEvent`] reports (PlannerInfoTopic).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[repr(C)]
#[type_name("spoac.v1.PlannerEventKind")]
pub enum PlannerEventKind {
    /// A goal was set (`text`: the formula).
    GoalSet = 0,
    /// A plan was found (`text`: the steps; `plan_length`).
    PlanFound = 1,
    /// A step was sent to the executive (`action`, `step_index`).
    StepSent = 2,
    /// The monitor replanned (`text`: the cause: policy and differing facts, or the failure).
    Replanned = 3,
    /// The goal holds in the observed knowledge.
    GoalReached = 4,
    /// No plan reaches the goal from what is known (`text`: why); the planner waits
    /// for new knowledge and sends nothing.
    GoalUnreachable = 5,
    /// Execution was stopped (stopPlan or reset).
    PlanStopped = 6,
}

/// An event on `plan/events`.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("spoac.v2.PlannerEvent")]
pub struct PlannerEvent {
    /// Increments with every event.
    pub sequence: u64,
    /// When the planner emitted it (`CLOCK_MONOTONIC`, ns; see [`crate::monotonic_ns`]).
    pub timestamp_ns: u64,
    /// What happened.
    pub kind: PlannerEventKind,
    /// Index of the step concerned (StepSent), 0-based.
    pub step_index: u32,
    /// Length of the current plan.
    pub plan_length: u32,
    /// Replans since the goal was set.
    pub replans: u32,
    /// Search time of the last planning run (ns).
    pub search_ns: u64,
    /// The step concerned.
    pub action: OacInstance,
    /// Formula, plan text or cause.
    pub text: Text,
}

/// How often a planner says on [`PLAN_ALIVE`](crate::services::PLAN_ALIVE)
/// that it is there (its clock: wall time, or virtual time on a virtual clock).
pub const PLANNER_ALIVE_PERIOD_NS: u64 = 1_000_000_000;

/// The planner's heartbeat on `plan/alive`, every [`PLANNER_ALIVE_PERIOD_NS`]:
/// that it runs, whether it works on a goal, and how fresh the executive's
/// snapshots are where it runs. It crosses a link, so the executive on the
/// robot hears an offboard planner that has nothing else to say (a step can
/// take many seconds), and misses it when the planner or its host is gone.
///
/// Not a decision: it is kept off `plan/events`, whose events a decision
/// replay compares, because when it comes depends on the wall clock.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[repr(C)]
#[type_name("spoac.v1.PlannerAlive")]
pub struct PlannerAlive {
    /// Increments with every heartbeat of this planner process.
    pub sequence: u64,
    /// When it was sent (the planner's clock: `monotonic_ns` of its host).
    pub timestamp_ns: u64,
    /// The newest snapshot's executive tick the planner read; 0: none yet.
    pub snapshot_tick: u64,
    /// How long ago (the planner's clock) that snapshot arrived; 0: none yet.
    pub snapshot_age_ns: u64,
    /// Times the snapshots went stale since the planner started.
    pub stale_spells: u32,
    /// The planner works on a goal (set, not reached or stopped).
    pub goal_active: bool,
    /// The snapshots are stale: none for longer than the planner allows; it
    /// judges nothing and sends no new step until they come again.
    pub snapshots_stale: bool,
}

impl PlannerAlive {
    /// A heartbeat before any snapshot.
    pub const fn new(sequence: u64, timestamp_ns: u64) -> PlannerAlive {
        PlannerAlive {
            sequence,
            timestamp_ns,
            snapshot_tick: 0,
            snapshot_age_ns: 0,
            stale_spells: 0,
            goal_active: false,
            snapshots_stale: false,
        }
    }
}
