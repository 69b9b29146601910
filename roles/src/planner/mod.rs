//! The `spoac planner` role: the PKS-style planner with its plan execution
//! monitor, connected to the executive (thesis 2.1.1, 3.2.3, 4.2, 4.6.4–4.6.5).
//!
//! * At start it asks long-term memory (`ltm/query`) for the scenario and its OAC
//!   definitions and builds the planning domain from the plannable ones.
//! * Every `StmSnapshot` becomes the observed knowledge ([`observe`]): only the
//!   predicates and functions the scenario exposes, only facts within their decay
//!   horizon, plus the scenario's background knowledge where perception says nothing.
//! * `PlanCommand`s: setGoal, startPlan, stopPlan, resetState, loadScenario,
//!   setPolicy (actionFinished is read from the executive's events directly).
//! * Executing ([`PlannerCore`]): one OAC at a time as `startAction`; at every
//!   boundary (the executive's actionFinished/actionStopped, judged on the first
//!   snapshot taken after it) the monitor compares predicted and observed
//!   knowledge with the policy in force and continues, or replans from the
//!   observed state and says why on `plan/events`. An unreachable goal is
//!   reported once and the planner sends nothing until the observed knowledge changes.
//! * Contingent plans (an OAC with `add(Kw, p)`) are kept whole: when the sensing
//!   OAC at a branch point has ended, the snapshot after it says what was sensed
//!   (for a sensed predicate `Bool(false)` is known false), the plan goes on with
//!   that branch, replayed from what is observed, and the monitor judges its
//!   steps; a fact the sensing left unknown is a replan.
//! * `plan/info` and `plan/definitions` answer late joiners.
//! * [`Liveness`]: the planner says when the executive's snapshots go stale
//!   (a robot or a link gone) and come again, and sends its heartbeat on
//!   `plan/alive` once a second.
//!
//! * [`replay`] re-runs the core on a recording's inputs and compares its decisions.
//!
//! The process ([`PlannerRole`]) sleeps on the snapshot topic's wake-ups; it never spins.

mod alive;
mod core;
mod costs;
mod observe;
mod process;
pub mod replay;

use std::time::Duration;

use spoac_ipc_schema::FailureReason;

pub use self::core::{DomainError, GoalError, PlanCommandError, PlanCommandFollowUp, PlannerCore, build_domain};
pub use alive::{Liveness, SNAPSHOTS_STALE_AFTER_NS, SnapshotChange};
pub use costs::StepCosts;
pub use observe::{
    DefaultFact, Symbols, UnknownFactError, forget_defaults, observe, observe_with_defaults, parse_fact,
};
pub use process::{
    AskExecutiveError, EXECUTIVE_INFO_TIMEOUT, PlannerError, PlannerOptions, PlannerRole, PlannerSummary,
    fetch_scenario,
};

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
/// reuses an id the executive has already run.
pub fn instance_base() -> u64 {
    instance_base_at(spoac_ipc_schema::monotonic_ns())
}

/// The first instance id of a planner that starts at `now_ns` of its clock (on
/// virtual time: the first tick it sees, so two runs number alike).
pub fn instance_base_at(now_ns: u64) -> u64 {
    let ms = now_ns / 1_000_000;
    PLANNER_INSTANCE_BASE + ((ms << PLANNER_INSTANCE_SPAN_BITS) % (PLANNER_INSTANCE_LIMIT - PLANNER_INSTANCE_BASE))
}

/// Failures that say nothing about the world: a process that was stopped or
/// starved (the long-term memory did not answer, no sensor frames), a full
/// queue. The planner tries the step again after [`TRANSIENT_RETRY_DELAY_NS`]
/// instead of counting a repeat as "the same failure from the same knowledge",
/// at most [`TRANSIENT_RETRIES`] times in a row. A skill that ran out of time
/// (`timeout`) is not among them: it says the approach did not work (a grasp
/// of a moved carton timed out seven times in a row when it was), so a repeat
/// is planned around like any other failure.
pub const TRANSIENT_FAILURES: [FailureReason; 3] =
    [FailureReason::LtmTimeout, FailureReason::SensorsLost, FailureReason::QueueFull];
/// See [`TRANSIENT_FAILURES`].
pub const TRANSIENT_RETRIES: u32 = 5;
/// See [`TRANSIENT_FAILURES`] (snapshot time, ns).
pub const TRANSIENT_RETRY_DELAY_NS: u64 = 1_000_000_000;
