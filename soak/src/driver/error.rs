//! What can end a soak run early, each saying what was being done.

use std::path::PathBuf;
use std::time::Duration;

use spoac_executive::assume::AssumptionError;
use spoac_group::{LaunchErrors, SupervisorError};
use spoac_ipc_schema::ltm_client::LtmQueryError;
use spoac_ipc_schema::{CapacityError, PortError, TransportError};
use spoac_planner::pks::ParseError;
use spoac_roles::sim::SimControlError;

/// A soak run could not go on.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SoakError {
    /// `--duration` is longer than [`MAX_DURATION`](super::MAX_DURATION).
    #[error("--duration {asked:?} is longer than the longest soak run ({max:?})")]
    TooLong {
        /// Asked for.
        asked: Duration,
        /// The limit.
        max: Duration,
    },
    /// The launch file does not load.
    #[error("{0}")]
    Launch(#[from] LaunchErrors),
    /// The launch file lacks a process the soak drives.
    #[error(
        "the launch file {} has no process named {name}; the soak needs ltm, sim, executive and planner",
        file.display()
    )]
    MissingProcess {
        /// The launch file.
        file: PathBuf,
        /// The process.
        name: &'static str,
    },
    /// `--clock` asks for another clock than the `--launch` file's group runs on.
    #[error(
        "soak --clock {asked}, but the launch file {} runs its group on the {group_clock} clock \
         (its [group] table's `clock`): give one or the other",
        file.display()
    )]
    ClockMismatch {
        /// The clock asked for.
        asked: spoac_ipc_schema::ClockKind,
        /// The launch file.
        file: PathBuf,
        /// Its group's clock.
        group_clock: spoac_ipc_schema::ClockKind,
    },
    /// The group did not start, or a fault could not be injected.
    #[error(transparent)]
    Supervisor(#[from] SupervisorError),
    /// The soak's own iceoryx2 node or ports failed.
    #[error(transparent)]
    Transport(#[from] TransportError),
    /// A command could not be published.
    #[error("publishing a command: {0}")]
    Publish(#[from] PortError),
    /// A command's text does not fit.
    #[error(transparent)]
    Capacity(#[from] CapacityError),
    /// The scenario could not be read from LTM.
    #[error("reading the make-drink scenario from LTM: {0}")]
    Scenario(#[from] LtmQueryError),
    /// The scenario has no goal the task needs.
    #[error("scenario {scenario} has no goal {goal}")]
    NoGoal {
        /// The scenario.
        scenario: String,
        /// The goal asked for.
        goal: String,
    },
    /// A goal template or its formula does not parse.
    #[error("goal {formula:?}: {source}")]
    Goal {
        /// The formula (or template).
        formula: String,
        /// Why.
        source: ParseError,
    },
    /// The sim's control service failed.
    #[error("the sim's control service: {0}")]
    SimControl(#[from] SimControlError),
    /// The sim refused a request.
    #[error("the sim answered {answer} to {what}")]
    SimRefused {
        /// What was asked.
        what: String,
        /// Its answer.
        answer: String,
    },
    /// The sim did not answer a reset in time.
    #[error("the sim did not reset to {variant}: {source}")]
    SimReset {
        /// The variant asked for.
        variant: String,
        /// The last error.
        source: SimControlError,
    },
    /// The sim's ground truth did not parse.
    #[error("the sim's ground truth: {0}")]
    Truth(#[from] serde_json::Error),
    /// A fact told to the executive does not parse.
    #[error(transparent)]
    Assumption(#[from] AssumptionError),
    /// The group was not running when a task was due.
    #[error("the group is not running before task {task}: {processes}")]
    NotRunning {
        /// The task.
        task: usize,
        /// The processes as the supervisor sees them.
        processes: String,
    },
    /// The supervisor gave up restarting a process the soak needs.
    #[error(
        "the supervisor gave up on {name} before task {task} ({restarts} restarts; last exit: {last_exit}): \
         the group cannot go on"
    )]
    GaveUp {
        /// The task that was due.
        task: usize,
        /// The process.
        name: String,
        /// Its restarts.
        restarts: u32,
        /// How it last ended.
        last_exit: String,
    },
    /// A role did not acknowledge a command in time.
    #[error("{what} within {timeout:?}")]
    NoAnswer {
        /// What did not happen (`the executive did not report resetted`).
        what: String,
        /// How long it was given.
        timeout: Duration,
    },
    /// The OAC ledger did not close at the last reset.
    #[error("the OAC ledger did not close at the executive's last reset")]
    LedgerOpen,
    /// Closing the run failed.
    #[error("closing the run (resetting planner and executive): {0}")]
    Closing(Box<SoakError>),
}

/// Why a world fault was skipped.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum WorldFaultError {
    /// The sim's ground truth could not be read.
    #[error("no ground truth: {0}")]
    NoTruth(Box<SoakError>),
    /// The kitchen offers nothing to apply it to.
    #[error("{0}")]
    Nothing(&'static str),
    /// The fault kind is not applied in the world.
    #[error("{0} is not a world fault")]
    NotInWorld(String),
}
