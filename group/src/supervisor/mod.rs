//! The supervisor: starts a group's processes, restarts them by policy, stops them
//! gracefully, and answers questions about them. See the [crate docs](crate).
//!
//! The handle ([`Supervisor`]) lives here; the thread that owns the children is
//! `worker`, their logs `log`, and the view it publishes [`status`].

use std::collections::VecDeque;
use std::io;
use std::path::PathBuf;
use std::sync::{Arc, Condvar, Mutex, mpsc};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crate::child::ChildError;
use crate::launch::{GroupRole, LaunchSpec};
use crate::rundir::{RunDir, RunLock};

mod clock_hold;
mod log;
pub mod status;
mod worker;

pub use crate::child::{ExitInfo, StopMethod};
pub use clock_hold::{CLOCK_STALL, DUE_SLACK_NS};
pub use log::{LOG_MAX_BYTES, LOG_TAIL_LINES, log_tail};
pub use status::{
    EventKind, Fault, GroupPhase, GroupStatus, ProcessState, ProcessStatus, StopReport, StoppedProcess,
    SupervisorEvent, unix_ms,
};
use worker::Worker;

/// How often the supervisor thread looks at its children (it sleeps in between).
pub const POLL_INTERVAL: Duration = Duration::from_millis(20);
/// Recent supervisor events kept in [`GroupStatus::events`].
pub const EVENT_LOG_CAPACITY: usize = 64;

/// How to run a [`Supervisor`].
#[derive(Debug, Clone)]
pub struct SupervisorOptions {
    /// The `spoac` binary the children run (`spoac <role> --group G …`).
    pub exe: PathBuf,
    /// Where state file, lock and logs go.
    pub run_dir: RunDir,
    /// Extra environment of every child.
    pub env: Vec<(String, String)>,
    /// The launch file, for the state file (`None` = the shipped default).
    pub launch_file: Option<PathBuf>,
}

impl SupervisorOptions {
    /// This binary, and the group's default run directory.
    pub fn for_group(group: &str) -> Result<SupervisorOptions, SupervisorError> {
        let exe = std::env::current_exe()
            .map_err(|source| SupervisorError::Io { what: "locate the spoac binary".into(), source })?;
        // Log files are not terminals: no colour codes from the children's tracing.
        let env = vec![("NO_COLOR".to_owned(), "1".to_owned())];
        Ok(SupervisorOptions { exe, run_dir: RunDir::for_group(group), env, launch_file: None })
    }
}

/// A supervisor operation failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SupervisorError {
    /// A file or directory of the run directory could not be used.
    #[error("{what}: {source}")]
    Io {
        /// What was being done.
        what: String,
        /// The error.
        source: io::Error,
    },
    /// Another supervisor runs this group.
    #[error(
        "group {group} is already up (supervisor pid {pid}; run directory {run_dir}); `spoac down --group {group}` stops it"
    )]
    AlreadyUp {
        /// The group.
        group: String,
        /// The other supervisor's pid, from its state file (0 = unknown).
        pid: u32,
        /// Its run directory.
        run_dir: PathBuf,
    },
    /// A process did not start during the launch; everything was stopped again.
    #[error("process {process} ({role}) did not start: {reason}\n--- last lines of {} ---\n{tail}", log.display())]
    Launch {
        /// The process.
        process: String,
        /// Its role.
        role: GroupRole,
        /// Why (spawn error, ready timeout, exit before the ready line).
        reason: Box<ChildError>,
        /// Its log file.
        log: PathBuf,
        /// The last lines of its log.
        tail: String,
    },
    /// No process of that name.
    #[error("no process {name:?} in group {group}; the group has {known}")]
    UnknownProcess {
        /// The name asked for.
        name: String,
        /// The group.
        group: String,
        /// The names it has, comma-separated.
        known: String,
    },
    /// The process has no living pid now.
    #[error("process {name} is not running (it is {state})")]
    NotRunning {
        /// The process.
        name: String,
        /// Its state.
        state: ProcessState,
    },
    /// The supervisor already stopped.
    #[error("the supervisor of group {0} has stopped")]
    Stopped(String),
}

pub(crate) enum Request {
    Inject(String, Fault, mpsc::Sender<Result<u32, SupervisorError>>),
    Stop,
    /// A child exited (from its exit watcher): look now, not at the next poll.
    Exited,
}

pub(crate) struct Shared {
    status: Mutex<GroupStatus>,
    changed: Condvar,
    launch_error: Mutex<Option<SupervisorError>>,
}

/// A running group. Dropping it stops the group gracefully.
pub struct Supervisor {
    shared: Arc<Shared>,
    requests: mpsc::Sender<Request>,
    thread: Option<JoinHandle<StopReport>>,
    spec: LaunchSpec,
    run_dir: RunDir,
}

impl std::fmt::Debug for Supervisor {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Supervisor").field("group", &self.spec.group).field("run_dir", &self.run_dir).finish()
    }
}

impl Supervisor {
    /// Takes the group's lock, starts every process in launch order (each once the
    /// one before printed its ready line) and returns when all are up. When one
    /// fails to start, everything started is stopped again and the error quotes
    /// the end of its log.
    pub fn start(spec: LaunchSpec, options: SupervisorOptions) -> Result<Supervisor, SupervisorError> {
        let run_dir = options.run_dir.clone();
        let io_error = |what: String| move |source| SupervisorError::Io { what, source };
        run_dir.create().map_err(io_error(format!("create the run directory {}", run_dir.root.display())))?;
        let lock = RunLock::try_acquire(&run_dir)
            .map_err(io_error(format!("lock {}", run_dir.lock_path().display())))?
            .ok_or_else(|| SupervisorError::AlreadyUp {
                group: spec.group.clone(),
                pid: run_dir.read_state().ok().flatten().map_or(0, |s| s.supervisor_pid),
                run_dir: run_dir.root.clone(),
            })?;
        let now = unix_ms();
        let status = GroupStatus {
            group: spec.group.clone(),
            scenario: spec.scenario.clone(),
            launch_file: options.launch_file.clone(),
            supervisor_pid: std::process::id(),
            started_unix_ms: now,
            updated_unix_ms: now,
            phase: GroupPhase::Launching,
            processes: spec
                .processes
                .iter()
                .map(|p| ProcessStatus {
                    name: p.name.clone(),
                    role: p.role,
                    pid: None,
                    state: ProcessState::Pending,
                    restarts: 0,
                    last_exit: None,
                    started_unix_ms: None,
                    policy: p.restart.policy,
                    log: run_dir.log_path(&p.name),
                })
                .collect(),
            events: VecDeque::new(),
        };
        run_dir.write_state(&status).map_err(io_error(format!("write {}", run_dir.state_path().display())))?;
        let shared =
            Arc::new(Shared { status: Mutex::new(status), changed: Condvar::new(), launch_error: Mutex::new(None) });
        let (requests, inbox) = mpsc::channel();
        let worker = Worker::new(spec.clone(), options, Arc::clone(&shared), lock, requests.clone());
        // Children are spawned from this thread only: PR_SET_PDEATHSIG fires when the
        // thread that forked them ends, which is when supervision ends.
        let thread = std::thread::Builder::new()
            .name(format!("supervisor-{}", spec.group))
            .spawn(move || worker.run(inbox))
            .map_err(io_error("start the supervisor thread".into()))?;
        let mut supervisor = Supervisor { shared, requests, thread: Some(thread), spec, run_dir };
        let phase = supervisor.wait_for_phase(|p| p != GroupPhase::Launching);
        if phase != GroupPhase::Running {
            if let Some(thread) = supervisor.thread.take() {
                let _ = thread.join();
            }
            let error = supervisor.shared.launch_error.lock().unwrap().take();
            return Err(error.unwrap_or_else(|| SupervisorError::Stopped(supervisor.spec.group.clone())));
        }
        Ok(supervisor)
    }

    fn wait_for_phase(&self, done: impl Fn(GroupPhase) -> bool) -> GroupPhase {
        let mut status = self.shared.status.lock().unwrap();
        while !done(status.phase) {
            status = self.shared.changed.wait(status).unwrap();
        }
        status.phase
    }

    /// The launch spec.
    pub fn spec(&self) -> &LaunchSpec {
        &self.spec
    }

    /// The run directory.
    pub fn run_dir(&self) -> &RunDir {
        &self.run_dir
    }

    /// A copy of the current view.
    pub fn status(&self) -> GroupStatus {
        self.shared.status.lock().unwrap().clone()
    }

    /// The process named `name`, now.
    pub fn process(&self, name: &str) -> Option<ProcessStatus> {
        self.shared.status.lock().unwrap().process(name).cloned()
    }

    /// Waits until `done` holds for the view (checked on every change), at most
    /// `timeout`; returns the view that satisfied it, or `Err` with the last view.
    pub fn wait_until(
        &self,
        timeout: Duration,
        mut done: impl FnMut(&GroupStatus) -> bool,
    ) -> Result<GroupStatus, Box<GroupStatus>> {
        let deadline = Instant::now() + timeout;
        let mut status = self.shared.status.lock().unwrap();
        loop {
            if done(&status) {
                return Ok(status.clone());
            }
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Err(Box::new(status.clone()));
            }
            status = self.shared.changed.wait_timeout(status, left).unwrap().0;
        }
    }

    /// Injects `fault` into the process `name`; returns the pid it hit.
    pub fn inject(&self, name: &str, fault: Fault) -> Result<u32, SupervisorError> {
        let (reply, answer) = mpsc::channel();
        self.requests
            .send(Request::Inject(name.to_owned(), fault, reply))
            .map_err(|_| SupervisorError::Stopped(self.spec.group.clone()))?;
        answer.recv().map_err(|_| SupervisorError::Stopped(self.spec.group.clone()))?
    }

    /// Stops the group: in reverse launch order, each process gets the stop request
    /// (SIGINT), then SIGTERM after the launch file's `stop_grace_s`, then SIGKILL
    /// after `term_grace_s`. Then removes what dead nodes left in shared memory,
    /// lists whatever of the group is still there, and removes the state file.
    pub fn stop(mut self) -> StopReport {
        self.stop_inner()
    }

    fn stop_inner(&mut self) -> StopReport {
        let _ = self.requests.send(Request::Stop);
        match self.thread.take().map(|t| t.join()) {
            Some(Ok(report)) => report,
            _ => StopReport { processes: Vec::new(), cleaned_nodes: 0, stale: Vec::new() },
        }
    }
}

impl Drop for Supervisor {
    fn drop(&mut self) {
        if self.thread.is_some() {
            self.stop_inner();
        }
    }
}

#[cfg(test)]
mod tests;
