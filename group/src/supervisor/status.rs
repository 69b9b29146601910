//! What the supervisor knows about its group: each process's state, the event
//! log, the group's phase (also the state file's content), faults it injects and
//! what a stop did.

use std::collections::VecDeque;
use std::path::PathBuf;
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use crate::child::{ExitInfo, StopMethod};
use crate::launch::{GroupRole, RestartPolicy};
use crate::shm::IpcResource;

/// Where a process is in its life.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ProcessState {
    /// Not started yet (launch order).
    Pending,
    /// Spawned, waiting for its ready line.
    Starting,
    /// Ready and running.
    Running,
    /// Stopped with SIGSTOP (fault injection) until resumed.
    Paused,
    /// Exited; restarts after the backoff.
    Backoff,
    /// Exited and will not be restarted (policy).
    Exited,
    /// Restarted too often within the window; the supervisor gave up.
    GaveUp,
    /// Being stopped.
    Stopping,
    /// Stopped by the supervisor.
    Stopped,
}

impl ProcessState {
    /// The spelling used in status output.
    pub const fn as_str(self) -> &'static str {
        match self {
            ProcessState::Pending => "pending",
            ProcessState::Starting => "starting",
            ProcessState::Running => "running",
            ProcessState::Paused => "paused",
            ProcessState::Backoff => "backoff",
            ProcessState::Exited => "exited",
            ProcessState::GaveUp => "gave-up",
            ProcessState::Stopping => "stopping",
            ProcessState::Stopped => "stopped",
        }
    }
}

impl std::fmt::Display for ProcessState {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// One process as the supervisor sees it.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ProcessStatus {
    /// Name from the launch file.
    pub name: String,
    /// Role.
    pub role: GroupRole,
    /// Living pid, if any.
    pub pid: Option<u32>,
    /// State.
    pub state: ProcessState,
    /// Restarts since `spoac up`.
    pub restarts: u32,
    /// How the latest run ended.
    pub last_exit: Option<ExitInfo>,
    /// When the current (or latest) run started (Unix ms).
    pub started_unix_ms: Option<u64>,
    /// Restart policy.
    pub policy: RestartPolicy,
    /// Its log file.
    pub log: PathBuf,
}

/// What happened to a process, for the event log.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum EventKind {
    /// A child was spawned.
    Spawned,
    /// It printed its ready line.
    Ready,
    /// It exited.
    Exited,
    /// It will be restarted after the backoff.
    Restarting,
    /// Restarted too often; not restarted again.
    GaveUp,
    /// A fault was injected (kill, pause, resume, signal).
    Fault,
    /// It was stopped by the supervisor.
    Stopped,
}

/// One entry of the supervisor's event log.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct SupervisorEvent {
    /// When (Unix ms).
    pub unix_ms: u64,
    /// Which process.
    pub process: String,
    /// What.
    pub kind: EventKind,
    /// Details in words.
    pub detail: String,
}

/// Where the group as a whole is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum GroupPhase {
    /// Starting the processes in order.
    Launching,
    /// Every process was started; supervising.
    Running,
    /// Stopping.
    Stopping,
    /// Stopped.
    Stopped,
}

/// The supervisor's whole view; also the content of the state file.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GroupStatus {
    /// Group.
    pub group: String,
    /// Scenario.
    pub scenario: String,
    /// The launch file (`None` = the shipped default).
    pub launch_file: Option<PathBuf>,
    /// The supervising process.
    pub supervisor_pid: u32,
    /// When the supervisor started (Unix ms).
    pub started_unix_ms: u64,
    /// When this view was taken (Unix ms).
    pub updated_unix_ms: u64,
    /// Phase.
    pub phase: GroupPhase,
    /// The processes, in launch order.
    pub processes: Vec<ProcessStatus>,
    /// Recent events, oldest first (at most [`EVENT_LOG_CAPACITY`](super::EVENT_LOG_CAPACITY)).
    pub events: VecDeque<SupervisorEvent>,
}

impl GroupPhase {
    /// The spelling used in status output.
    pub const fn as_str(self) -> &'static str {
        match self {
            GroupPhase::Launching => "launching",
            GroupPhase::Running => "running",
            GroupPhase::Stopping => "stopping",
            GroupPhase::Stopped => "stopped",
        }
    }
}

impl GroupStatus {
    /// The process named `name`.
    pub fn process(&self, name: &str) -> Option<&ProcessStatus> {
        self.processes.iter().find(|p| p.name == name)
    }
}

/// A fault to inject into a child.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fault {
    /// SIGKILL: the process dies without cleaning up; the restart policy applies.
    Kill,
    /// SIGSTOP: the process freezes (state `paused`) until [`Fault::Resume`].
    Pause,
    /// SIGCONT after a pause.
    Resume,
    /// Any other signal.
    Signal(i32),
}

/// One process's end in a [`StopReport`].
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct StoppedProcess {
    /// Name.
    pub name: String,
    /// How it was ended.
    pub method: StopMethod,
    /// Its exit.
    pub exit: Option<ExitInfo>,
    /// From the stop request to its exit.
    pub took: Duration,
}

/// What [`Supervisor::stop`](super::Supervisor::stop) did.
#[derive(Debug, Clone, PartialEq)]
pub struct StopReport {
    /// Each process, in stop order (reverse launch order).
    pub processes: Vec<StoppedProcess>,
    /// Dead nodes whose resources the final cleanup removed.
    pub cleaned_nodes: u64,
    /// iceoryx2 resources of the group still on the host afterwards (should be none).
    pub stale: Vec<IpcResource>,
}

/// Milliseconds since the Unix epoch.
pub fn unix_ms() -> u64 {
    SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| d.as_millis() as u64)
}
