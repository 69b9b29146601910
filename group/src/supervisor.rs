//! The supervisor: starts a group's processes, restarts them by policy, stops them
//! gracefully, and answers questions about them. See the [module docs](super).

use std::collections::VecDeque;
use std::fs::{File, OpenOptions};
use std::io::{self, Read as _, Seek as _, SeekFrom, Write as _};
use std::os::unix::process::{CommandExt as _, ExitStatusExt as _};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::{Arc, Condvar, Mutex, mpsc};
use std::thread::JoinHandle;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use super::launch::{GroupRole, LaunchSpec, ProcessSpec, RestartPolicy};
use super::rundir::{RunDir, RunLock};
use super::shm::{IpcResource, group_resources};

/// How often the supervisor thread looks at its children (it sleeps in between).
pub const POLL_INTERVAL: Duration = Duration::from_millis(20);
/// Recent supervisor events kept in [`GroupStatus::events`].
pub const EVENT_LOG_CAPACITY: usize = 64;
/// A process log is rotated (copied to `<name>.log.1`, then truncated) past this size.
pub const LOG_MAX_BYTES: u64 = 16 << 20;
/// Lines of a process's log quoted in an error about it.
pub const LOG_TAIL_LINES: usize = 12;
/// How often log sizes are checked.
const LOG_CHECK_INTERVAL: Duration = Duration::from_secs(1);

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
    #[error("process {process} ({role}) did not start: {reason}\n--- last lines of {log} ---\n{tail}")]
    Launch {
        /// The process.
        process: String,
        /// Its role.
        role: GroupRole,
        /// Why (exit status, ready timeout, spawn error).
        reason: String,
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

/// How a process ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ExitInfo {
    /// Exit code.
    Code(i32),
    /// Killed by this signal.
    Signal(i32),
}

impl ExitInfo {
    fn from_status(status: ExitStatus) -> ExitInfo {
        match (status.code(), status.signal()) {
            (Some(code), _) => ExitInfo::Code(code),
            (None, Some(signal)) => ExitInfo::Signal(signal),
            (None, None) => ExitInfo::Code(-1),
        }
    }

    /// Exit code 0.
    pub fn success(self) -> bool {
        self == ExitInfo::Code(0)
    }
}

impl std::fmt::Display for ExitInfo {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ExitInfo::Code(code) => write!(f, "exit code {code}"),
            ExitInfo::Signal(signal) => write!(f, "killed by signal {signal} ({})", signal_name(*signal)),
        }
    }
}

fn signal_name(signal: i32) -> &'static str {
    match signal {
        libc::SIGINT => "SIGINT",
        libc::SIGTERM => "SIGTERM",
        libc::SIGKILL => "SIGKILL",
        libc::SIGSEGV => "SIGSEGV",
        libc::SIGABRT => "SIGABRT",
        libc::SIGSTOP => "SIGSTOP",
        libc::SIGCONT => "SIGCONT",
        libc::SIGHUP => "SIGHUP",
        libc::SIGPIPE => "SIGPIPE",
        libc::SIGUSR1 => "SIGUSR1",
        _ => "signal",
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
    /// Recent events, oldest first (at most [`EVENT_LOG_CAPACITY`]).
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

/// How the supervisor ended one process.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum StopMethod {
    /// It was not running.
    NotRunning,
    /// It exited after the stop request (SIGINT).
    Request,
    /// It needed SIGTERM.
    Terminate,
    /// It needed SIGKILL.
    Kill,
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

/// What [`Supervisor::stop`] did.
#[derive(Debug, Clone, PartialEq)]
pub struct StopReport {
    /// Each process, in stop order (reverse launch order).
    pub processes: Vec<StoppedProcess>,
    /// Dead nodes whose resources the final cleanup removed.
    pub cleaned_nodes: u64,
    /// iceoryx2 resources of the group still on the host afterwards (should be none).
    pub stale: Vec<IpcResource>,
}

enum Request {
    Inject(String, Fault, mpsc::Sender<Result<u32, SupervisorError>>),
    Stop,
}

struct Shared {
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
        let worker = Worker::new(spec.clone(), options, Arc::clone(&shared), lock);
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

struct Proc {
    spec: ProcessSpec,
    child: Option<Child>,
    log: PathBuf,
    /// Restarts within the window (for the limit and the backoff).
    recent_restarts: VecDeque<Instant>,
    restart_at: Option<Instant>,
    ready_deadline: Option<Instant>,
    /// Where the ready scan continues in the log, and the unmatched tail.
    scan_offset: u64,
    scan_tail: String,
    starts: u32,
}

struct Worker {
    spec: LaunchSpec,
    options: SupervisorOptions,
    shared: Arc<Shared>,
    procs: Vec<Proc>,
    launch_cursor: usize,
    dirty: bool,
    last_log_check: Instant,
    _lock: RunLock,
}

impl Worker {
    fn new(spec: LaunchSpec, options: SupervisorOptions, shared: Arc<Shared>, lock: RunLock) -> Worker {
        let procs = spec
            .processes
            .iter()
            .map(|p| Proc {
                spec: p.clone(),
                child: None,
                log: options.run_dir.log_path(&p.name),
                recent_restarts: VecDeque::new(),
                restart_at: None,
                ready_deadline: None,
                scan_offset: 0,
                scan_tail: String::new(),
                starts: 0,
            })
            .collect();
        Worker {
            spec,
            options,
            shared,
            procs,
            launch_cursor: 0,
            dirty: true,
            last_log_check: Instant::now(),
            _lock: lock,
        }
    }

    fn run(mut self, inbox: mpsc::Receiver<Request>) -> StopReport {
        loop {
            match inbox.recv_timeout(POLL_INTERVAL) {
                Ok(Request::Inject(name, fault, reply)) => {
                    let _ = reply.send(self.inject(&name, fault));
                }
                Ok(Request::Stop) | Err(mpsc::RecvTimeoutError::Disconnected) => break,
                Err(mpsc::RecvTimeoutError::Timeout) => {}
            }
            let now = Instant::now();
            self.reap(now);
            self.check_ready(now);
            self.restart_due(now);
            if let Err(error) = self.advance_launch(now) {
                *self.shared.launch_error.lock().unwrap() = Some(error);
                break;
            }
            if now.duration_since(self.last_log_check) >= LOG_CHECK_INTERVAL {
                self.last_log_check = now;
                self.rotate_logs();
            }
            self.publish();
        }
        self.stop_all()
    }

    fn update(&mut self, change: impl FnOnce(&mut GroupStatus)) {
        let mut status = self.shared.status.lock().unwrap();
        change(&mut status);
        status.updated_unix_ms = unix_ms();
        drop(status);
        self.shared.changed.notify_all();
        self.dirty = true;
    }

    fn set(&mut self, index: usize, change: impl FnOnce(&mut ProcessStatus)) {
        self.update(|status| change(&mut status.processes[index]));
    }

    fn event(&mut self, index: usize, kind: EventKind, detail: String) {
        let process = self.procs[index].spec.name.clone();
        match kind {
            EventKind::Exited | EventKind::GaveUp | EventKind::Fault => {
                tracing::info!(process = %process, "{detail}")
            }
            _ => tracing::debug!(process = %process, "{detail}"),
        }
        self.update(|status| {
            if status.events.len() == EVENT_LOG_CAPACITY {
                status.events.pop_front();
            }
            status.events.push_back(SupervisorEvent { unix_ms: unix_ms(), process, kind, detail });
        });
    }

    fn publish(&mut self) {
        if !self.dirty {
            return;
        }
        self.dirty = false;
        let status = self.shared.status.lock().unwrap().clone();
        if let Err(e) = self.options.run_dir.write_state(&status) {
            tracing::warn!("cannot write the state file: {e}");
        }
    }

    fn state(&self, index: usize) -> ProcessState {
        self.shared.status.lock().unwrap().processes[index].state
    }

    fn spawn(&mut self, index: usize, now: Instant) -> Result<u32, io::Error> {
        let group = self.spec.group.clone();
        let argv = self.procs[index].spec.command_args(&group, &self.spec.scenario);
        let proc = &mut self.procs[index];
        proc.starts += 1;
        let mut log = OpenOptions::new().create(true).append(true).open(&proc.log)?;
        writeln!(
            log,
            "==> spoac supervisor: start #{} of {} at unix {} ms: spoac {}",
            proc.starts,
            proc.spec.name,
            unix_ms(),
            argv.join(" ")
        )?;
        proc.scan_offset = log.metadata()?.len();
        proc.scan_tail.clear();
        let mut command = Command::new(&self.options.exe);
        command
            .args(&argv)
            .envs(self.options.env.iter().map(|(k, v)| (k.as_str(), v.as_str())))
            .stdin(Stdio::null())
            .stdout(Stdio::from(log.try_clone()?))
            .stderr(Stdio::from(log))
            // Its own process group: a Ctrl-C in the terminal reaches only the
            // supervisor, which stops the children in order.
            .process_group(0);
        // SAFETY: only async-signal-safe calls (prctl, getppid, kill) between fork and exec.
        unsafe {
            command.pre_exec(|| {
                // The child gets SIGTERM when the supervisor thread ends (or the supervisor dies).
                if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM as libc::c_ulong, 0, 0, 0) != 0 {
                    return Err(io::Error::last_os_error());
                }
                Ok(())
            });
        }
        let child = command.spawn()?;
        let pid = child.id();
        proc.child = Some(child);
        let ready = proc.spec.ready.is_some();
        proc.ready_deadline = ready.then(|| now + proc.spec.ready_timeout);
        let started = unix_ms();
        self.set(index, |p| {
            p.pid = Some(pid);
            p.state = if ready { ProcessState::Starting } else { ProcessState::Running };
            p.started_unix_ms = Some(started);
        });
        self.event(index, EventKind::Spawned, format!("started pid {pid}: spoac {}", argv.join(" ")));
        Ok(pid)
    }

    fn launch_failure(&self, index: usize, reason: String) -> SupervisorError {
        let proc = &self.procs[index];
        SupervisorError::Launch {
            process: proc.spec.name.clone(),
            role: proc.spec.role,
            reason,
            log: proc.log.clone(),
            tail: log_tail(&proc.log, LOG_TAIL_LINES),
        }
    }

    fn advance_launch(&mut self, now: Instant) -> Result<(), SupervisorError> {
        while self.launch_cursor < self.procs.len() {
            let index = self.launch_cursor;
            match self.state(index) {
                ProcessState::Pending => {
                    if let Err(e) = self.spawn(index, now) {
                        return Err(
                            self.launch_failure(index, format!("cannot spawn {}: {e}", self.options.exe.display()))
                        );
                    }
                }
                ProcessState::Starting => {
                    if self.procs[index].ready_deadline.is_some_and(|d| now >= d) {
                        let timeout = self.procs[index].spec.ready_timeout;
                        let marker = self.procs[index].spec.ready.clone().unwrap_or_default();
                        return Err(self.launch_failure(index, format!("no {marker:?} line within {timeout:?}")));
                    }
                    return Ok(());
                }
                ProcessState::Running | ProcessState::Paused => self.launch_cursor += 1,
                state => {
                    let exit = self.shared.status.lock().unwrap().processes[index].last_exit;
                    let how = exit.map_or_else(|| state.to_string(), |e| e.to_string());
                    return Err(self.launch_failure(index, format!("it exited before it was ready ({how})")));
                }
            }
        }
        if self.shared.status.lock().unwrap().phase == GroupPhase::Launching {
            self.update(|s| s.phase = GroupPhase::Running);
        }
        Ok(())
    }

    fn reap(&mut self, now: Instant) {
        for index in 0..self.procs.len() {
            let Some(child) = self.procs[index].child.as_mut() else { continue };
            let status = match child.try_wait() {
                Ok(Some(status)) => status,
                Ok(None) => continue,
                Err(e) => {
                    tracing::warn!("waiting for {}: {e}", self.procs[index].spec.name);
                    continue;
                }
            };
            self.procs[index].child = None;
            self.procs[index].ready_deadline = None;
            let exit = ExitInfo::from_status(status);
            let launching = index >= self.launch_cursor;
            self.set(index, |p| {
                p.pid = None;
                p.last_exit = Some(exit);
            });
            self.event(index, EventKind::Exited, format!("exited: {exit}"));
            if launching {
                // A process that dies during the launch is a launch failure (advance_launch reports it).
                self.set(index, |p| p.state = ProcessState::Exited);
                continue;
            }
            let proc = &mut self.procs[index];
            let restart = proc.spec.restart;
            if !restart.restarts_after(exit.success()) {
                self.set(index, |p| p.state = ProcessState::Exited);
                continue;
            }
            while proc.recent_restarts.front().is_some_and(|t| now.duration_since(*t) > restart.window) {
                proc.recent_restarts.pop_front();
            }
            let in_window = proc.recent_restarts.len() as u32;
            // Event first, state second: a waiter woken by the state sees the event too.
            if in_window >= restart.max_restarts {
                self.event(
                    index,
                    EventKind::GaveUp,
                    format!(
                        "not restarted: {in_window} restarts within {:.0} s already (max_restarts {})",
                        restart.window.as_secs_f64(),
                        restart.max_restarts
                    ),
                );
                self.set(index, |p| p.state = ProcessState::GaveUp);
                continue;
            }
            let delay = restart.delay(in_window);
            proc.restart_at = Some(now + delay);
            self.event(
                index,
                EventKind::Restarting,
                format!("restarting in {:.2} s ({} policy)", delay.as_secs_f64(), restart.policy.as_str()),
            );
            self.set(index, |p| p.state = ProcessState::Backoff);
        }
    }

    fn restart_due(&mut self, now: Instant) {
        for index in 0..self.procs.len() {
            if self.procs[index].restart_at.is_none_or(|t| now < t) {
                continue;
            }
            self.procs[index].restart_at = None;
            self.procs[index].recent_restarts.push_back(now);
            self.set(index, |p| p.restarts += 1);
            if let Err(e) = self.spawn(index, now) {
                // Counts as a failed run: the policy decides again on the next look.
                self.event(index, EventKind::Exited, format!("cannot spawn: {e}"));
                let restart = self.procs[index].spec.restart;
                let in_window = self.procs[index].recent_restarts.len() as u32;
                if in_window >= restart.max_restarts {
                    self.event(index, EventKind::GaveUp, format!("not restarted: spawning failed {in_window} times"));
                    self.set(index, |p| p.state = ProcessState::GaveUp);
                } else {
                    self.procs[index].restart_at = Some(now + restart.delay(in_window));
                }
            }
        }
    }

    fn check_ready(&mut self, now: Instant) {
        for index in 0..self.procs.len() {
            if self.procs[index].child.is_none() || self.state(index) != ProcessState::Starting {
                continue;
            }
            let Some(marker) = self.procs[index].spec.ready.clone() else { continue };
            if scan_for(&mut self.procs[index], &marker) {
                self.procs[index].ready_deadline = None;
                self.set(index, |p| p.state = ProcessState::Running);
                self.event(index, EventKind::Ready, format!("ready ({marker:?})"));
                continue;
            }
            let launching = index >= self.launch_cursor;
            if !launching && self.procs[index].ready_deadline.is_some_and(|d| now >= d) {
                // A restarted process that never gets ready counts as failed: kill it,
                // and the restart policy decides when it is reaped.
                let timeout = self.procs[index].spec.ready_timeout;
                self.procs[index].ready_deadline = None;
                if let Some(child) = self.procs[index].child.as_mut() {
                    let _ = child.kill();
                }
                self.event(index, EventKind::Fault, format!("no {marker:?} line within {timeout:?}: killed"));
            }
        }
    }

    fn inject(&mut self, name: &str, fault: Fault) -> Result<u32, SupervisorError> {
        let Some(index) = self.procs.iter().position(|p| p.spec.name == name) else {
            return Err(SupervisorError::UnknownProcess {
                name: name.to_owned(),
                group: self.spec.group.clone(),
                known: self.procs.iter().map(|p| p.spec.name.as_str()).collect::<Vec<_>>().join(", "),
            });
        };
        let state = self.state(index);
        let Some(pid) = self.procs[index].child.as_ref().map(|c| c.id()) else {
            return Err(SupervisorError::NotRunning { name: name.to_owned(), state });
        };
        let (signal, word) = match fault {
            Fault::Kill => (libc::SIGKILL, "SIGKILL".to_owned()),
            Fault::Pause => (libc::SIGSTOP, "SIGSTOP".to_owned()),
            Fault::Resume => (libc::SIGCONT, "SIGCONT".to_owned()),
            Fault::Signal(signal) => (signal, format!("signal {signal} ({})", signal_name(signal))),
        };
        // SAFETY: kill(2) on our own child's pid; the child is not reaped yet (we hold
        // its `Child`), so the pid cannot have been reused.
        if unsafe { libc::kill(pid as libc::pid_t, signal) } != 0 {
            return Err(SupervisorError::Io {
                what: format!("send {word} to {name} (pid {pid})"),
                source: io::Error::last_os_error(),
            });
        }
        match fault {
            Fault::Pause => self.set(index, |p| p.state = ProcessState::Paused),
            Fault::Resume if state == ProcessState::Paused => {
                let ready = self.procs[index].ready_deadline.is_none();
                self.set(index, |p| p.state = if ready { ProcessState::Running } else { ProcessState::Starting });
            }
            _ => {}
        }
        self.event(index, EventKind::Fault, format!("fault injected: {word} to pid {pid}"));
        Ok(pid)
    }

    fn stop_all(mut self) -> StopReport {
        self.update(|s| s.phase = GroupPhase::Stopping);
        self.publish();
        let mut processes = Vec::new();
        for index in (0..self.procs.len()).rev() {
            self.procs[index].restart_at = None;
            let name = self.procs[index].spec.name.clone();
            let started = Instant::now();
            let Some(mut child) = self.procs[index].child.take() else {
                let state = self.state(index);
                if matches!(state, ProcessState::Backoff | ProcessState::Pending) {
                    self.set(index, |p| p.state = ProcessState::Stopped);
                }
                processes.push(StoppedProcess {
                    name,
                    method: StopMethod::NotRunning,
                    exit: None,
                    took: Duration::ZERO,
                });
                continue;
            };
            self.set(index, |p| p.state = ProcessState::Stopping);
            self.publish();
            let pid = child.id() as libc::pid_t;
            let steps = [
                (StopMethod::Request, libc::SIGINT, self.spec.stop_grace),
                (StopMethod::Terminate, libc::SIGTERM, self.spec.term_grace),
                (StopMethod::Kill, libc::SIGKILL, Duration::from_secs(10)),
            ];
            let mut ended = None;
            for (method, signal, grace) in steps {
                // SAFETY: kill(2) on our unreaped child (see `inject`). SIGCONT first so
                // that a paused child can act on the request.
                unsafe {
                    libc::kill(pid, libc::SIGCONT);
                    libc::kill(pid, signal);
                }
                if let Some(status) = wait_child(&mut child, grace) {
                    ended = Some((method, ExitInfo::from_status(status)));
                    break;
                }
            }
            let (method, exit) = match ended {
                Some((method, exit)) => (method, Some(exit)),
                None => (StopMethod::Kill, None),
            };
            self.set(index, |p| {
                p.pid = None;
                p.state = ProcessState::Stopped;
                p.last_exit = exit;
            });
            let how = match method {
                StopMethod::Request => "after the stop request",
                StopMethod::Terminate => "after SIGTERM",
                StopMethod::Kill => "after SIGKILL",
                StopMethod::NotRunning => "",
            };
            let exit_text = exit.map_or_else(|| "not reaped".to_owned(), |e| e.to_string());
            self.event(index, EventKind::Stopped, format!("stopped {how} ({exit_text})"));
            processes.push(StoppedProcess { name, method, exit, took: started.elapsed() });
        }
        // What SIGKILLed (or crashed) children left behind is removed by the
        // dead-node cleanup that every node creation runs.
        let cleaned_nodes = match spoac_ipc_schema::Transport::open(&self.spec.group, spoac_ipc_schema::Role::Cli) {
            Ok(transport) => transport.cleanup_report().cleaned + transport.cleanup_dead_nodes().cleaned,
            Err(e) => {
                tracing::warn!("cannot open a node for the final cleanup: {e}");
                0
            }
        };
        let stale = group_resources(&self.spec.group);
        self.update(|s| s.phase = GroupPhase::Stopped);
        self.publish();
        self.options.run_dir.remove_state();
        StopReport { processes, cleaned_nodes, stale }
    }

    fn rotate_logs(&mut self) {
        for proc in &mut self.procs {
            let Ok(meta) = std::fs::metadata(&proc.log) else { continue };
            if meta.len() <= LOG_MAX_BYTES {
                continue;
            }
            // copytruncate: the child keeps writing (O_APPEND) into the emptied file.
            let mut rotated = proc.log.clone().into_os_string();
            rotated.push(".1");
            if std::fs::copy(&proc.log, &rotated).is_ok() {
                if let Ok(file) = OpenOptions::new().write(true).open(&proc.log) {
                    let _ = file.set_len(0);
                }
                proc.scan_offset = 0;
            }
        }
    }
}

/// Reads what the child wrote since the last look and checks for `marker`.
fn scan_for(proc: &mut Proc, marker: &str) -> bool {
    let Ok(mut file) = File::open(&proc.log) else { return false };
    let Ok(len) = file.metadata().map(|m| m.len()) else { return false };
    if len < proc.scan_offset {
        proc.scan_offset = 0; // rotated
    }
    if file.seek(SeekFrom::Start(proc.scan_offset)).is_err() {
        return false;
    }
    let mut fresh = Vec::new();
    // Bounded read per look; the rest comes on the next one.
    let Ok(read) = (&mut file).take(1 << 20).read_to_end(&mut fresh) else { return false };
    proc.scan_offset += read as u64;
    proc.scan_tail.push_str(&String::from_utf8_lossy(&fresh));
    if proc.scan_tail.contains(marker) {
        return true;
    }
    // Keep only what could still be the start of the marker.
    let keep = marker.len().saturating_sub(1);
    if proc.scan_tail.len() > keep {
        let mut cut = proc.scan_tail.len() - keep;
        while !proc.scan_tail.is_char_boundary(cut) {
            cut += 1;
        }
        proc.scan_tail.drain(..cut);
    }
    false
}

fn wait_child(child: &mut Child, grace: Duration) -> Option<ExitStatus> {
    let deadline = Instant::now() + grace;
    loop {
        match child.try_wait() {
            Ok(Some(status)) => return Some(status),
            Ok(None) => {}
            Err(_) => return None,
        }
        if Instant::now() >= deadline {
            return None;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// The last `lines` lines of a log file (empty when it cannot be read).
pub fn log_tail(path: &Path, lines: usize) -> String {
    let Ok(mut file) = File::open(path) else { return String::new() };
    let len = file.metadata().map(|m| m.len()).unwrap_or(0);
    let start = len.saturating_sub(64 * 1024);
    let mut text = Vec::new();
    if file.seek(SeekFrom::Start(start)).is_err() || file.read_to_end(&mut text).is_err() {
        return String::new();
    }
    let text = String::from_utf8_lossy(&text);
    let all: Vec<&str> = text.lines().collect();
    all[all.len().saturating_sub(lines)..].join("\n")
}

/// Milliseconds since the Unix epoch.
pub fn unix_ms() -> u64 {
    SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| d.as_millis() as u64)
}

#[cfg(test)]
mod tests {
    use std::path::Path;
    use std::sync::atomic::{AtomicU32, Ordering};

    use super::*;

    /// A stand-in for the spoac binary: `fake <role> --group G [--exit-after S CODE]
    /// [--ignore SIGNALS] [--quiet]` prints `<role> ready` (unless quiet), then exits
    /// after S seconds with CODE, or sleeps (ignoring SIGNALS) until signalled.
    const FAKE: &str = r#"#!/bin/sh
role="$1"; shift
exit_after=""; code=0; ignore=""; quiet=""
while [ $# -gt 0 ]; do
  case "$1" in
    --exit-after) exit_after="$2"; code="$3"; shift 3 ;;
    --ignore) ignore="$2"; shift 2 ;;
    --quiet) quiet=1; shift ;;
    *) shift ;;
  esac
done
[ -n "$ignore" ] && trap '' $ignore
[ -z "$quiet" ] && echo "$role ready"
if [ -n "$exit_after" ]; then sleep "$exit_after"; exit "$code"; fi
exec sleep 600
"#;

    /// Removes a test's scratch directory.
    struct Scratch(PathBuf);

    impl Drop for Scratch {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }

    fn setup(processes: &str) -> (LaunchSpec, SupervisorOptions, Scratch) {
        static COUNT: AtomicU32 = AtomicU32::new(0);
        let n = COUNT.fetch_add(1, Ordering::Relaxed);
        let group = format!("t-sup-{}-{n}", std::process::id());
        let root = std::env::temp_dir().join(format!("spoac-unit-{group}"));
        let _ = std::fs::remove_dir_all(&root);
        std::fs::create_dir_all(&root).unwrap();
        let exe = root.join("fake-spoac");
        std::fs::write(&exe, FAKE).unwrap();
        std::os::unix::fs::PermissionsExt::set_mode(&mut std::fs::metadata(&exe).unwrap().permissions(), 0o755);
        std::fs::set_permissions(&exe, std::os::unix::fs::PermissionsExt::from_mode(0o755)).unwrap();
        let source = format!(
            "[group]\nname = \"{group}\"\nscenario = \"s\"\nstop_grace_s = 0.3\nterm_grace_s = 0.3\n\
             [defaults]\nbackoff_s = 0.05\nbackoff_max_s = 0.2\nready_timeout_s = 5\n{processes}"
        );
        let spec = LaunchSpec::parse(&source, Path::new("unit.toml")).unwrap();
        let options =
            SupervisorOptions { exe, run_dir: RunDir { root: root.join("run") }, env: Vec::new(), launch_file: None };
        (spec, options, Scratch(root))
    }

    fn state_of(status: &GroupStatus, name: &str) -> ProcessState {
        status.process(name).unwrap().state
    }

    #[test]
    fn on_failure_restarts_with_backoff_until_the_limit_then_gives_up() {
        let (spec, options, _scratch) = setup(
            "[[process]]\nname = \"crashy\"\nrole = \"sim\"\nargs = [\"--exit-after\", \"0.1\", \"3\"]\nmax_restarts = 2\n",
        );
        let supervisor = Supervisor::start(spec, options).unwrap();
        let status = supervisor
            .wait_until(Duration::from_secs(20), |s| state_of(s, "crashy") == ProcessState::GaveUp)
            .unwrap_or_else(|last| panic!("never gave up: {last:#?}"));
        let crashy = status.process("crashy").unwrap();
        assert_eq!(crashy.restarts, 2);
        assert_eq!(crashy.last_exit, Some(ExitInfo::Code(3)));
        let kinds: Vec<EventKind> = status.events.iter().map(|e| e.kind).collect();
        assert_eq!(kinds.iter().filter(|k| **k == EventKind::Restarting).count(), 2, "{:#?}", status.events);
        assert_eq!(kinds.last(), Some(&EventKind::GaveUp));
        let report = supervisor.stop();
        assert_eq!(report.processes[0].method, StopMethod::NotRunning);
    }

    #[test]
    fn policies_decide_which_exits_are_restarted() {
        let (spec, options, _scratch) = setup(
            "[[process]]\nname = \"never\"\nrole = \"ltm\"\nrestart = \"never\"\nargs = [\"--exit-after\", \"0.2\", \"1\"]\n\
             [[process]]\nname = \"clean\"\nrole = \"sim\"\nargs = [\"--exit-after\", \"0.2\", \"0\"]\n\
             [[process]]\nname = \"always\"\nrole = \"planner\"\nrestart = \"always\"\nmax_restarts = 1\nargs = [\"--exit-after\", \"0.2\", \"0\"]\n",
        );
        let supervisor = Supervisor::start(spec, options).unwrap();
        let status = supervisor
            .wait_until(Duration::from_secs(20), |s| {
                state_of(s, "never") == ProcessState::Exited
                    && state_of(s, "clean") == ProcessState::Exited
                    && state_of(s, "always") == ProcessState::GaveUp
            })
            .unwrap_or_else(|last| panic!("{last:#?}"));
        assert_eq!(status.process("never").unwrap().restarts, 0, "never restarts a failure");
        assert_eq!(status.process("never").unwrap().last_exit, Some(ExitInfo::Code(1)));
        assert_eq!(status.process("clean").unwrap().restarts, 0, "on-failure does not restart a clean exit");
        assert_eq!(status.process("always").unwrap().restarts, 1, "always restarts a clean exit");
    }

    #[test]
    fn injected_faults_kill_pause_and_resume_a_child() {
        let (spec, options, _scratch) =
            setup("[[process]]\nname = \"victim\"\nrole = \"executive\"\nready = \"executive ready\"\n");
        let run_dir = options.run_dir.clone();
        let supervisor = Supervisor::start(spec, options).unwrap();
        let first = supervisor.process("victim").unwrap().pid.unwrap();
        let on_disk = run_dir.read_state().unwrap().expect("state file");
        assert_eq!(on_disk.process("victim").unwrap().pid, Some(first));
        assert!(run_dir.supervisor_alive());

        assert_eq!(supervisor.inject("victim", Fault::Pause).unwrap(), first);
        assert_eq!(supervisor.process("victim").unwrap().state, ProcessState::Paused);
        supervisor.inject("victim", Fault::Resume).unwrap();
        assert_eq!(supervisor.process("victim").unwrap().state, ProcessState::Running);

        supervisor.inject("victim", Fault::Kill).unwrap();
        let status = supervisor
            .wait_until(Duration::from_secs(20), |s| {
                let p = s.process("victim").unwrap();
                p.restarts == 1 && p.state == ProcessState::Running
            })
            .unwrap_or_else(|last| panic!("not restarted: {last:#?}"));
        let victim = status.process("victim").unwrap();
        assert_ne!(victim.pid, Some(first));
        assert_eq!(victim.last_exit, Some(ExitInfo::Signal(libc::SIGKILL)));
        let log = std::fs::read_to_string(&victim.log).unwrap();
        assert_eq!(log.matches("executive ready").count(), 2, "both runs log to one file:\n{log}");

        let error = supervisor.inject("nobody", Fault::Kill).unwrap_err().to_string();
        assert!(error.contains("no process \"nobody\"") && error.contains("victim"), "{error}");
        let report = supervisor.stop();
        assert_eq!(report.processes[0].method, StopMethod::Request);
        assert_eq!(run_dir.read_state().unwrap(), None, "the state file goes with the supervisor");
        assert!(!run_dir.supervisor_alive());
    }

    #[test]
    fn stopping_escalates_to_sigterm_and_sigkill_in_reverse_order() {
        let (spec, options, _scratch) = setup(
            "[[process]]\nname = \"polite\"\nrole = \"ltm\"\n\
             [[process]]\nname = \"deaf\"\nrole = \"sim\"\nargs = [\"--ignore\", \"INT\"]\n\
             [[process]]\nname = \"stubborn\"\nrole = \"planner\"\nargs = [\"--ignore\", \"INT TERM\"]\n",
        );
        let supervisor = Supervisor::start(spec, options).unwrap();
        // Give the shells time to install their traps before the signals come.
        std::thread::sleep(Duration::from_millis(300));
        let report = supervisor.stop();
        let order: Vec<(&str, StopMethod)> = report.processes.iter().map(|p| (p.name.as_str(), p.method)).collect();
        assert_eq!(
            order,
            [("stubborn", StopMethod::Kill), ("deaf", StopMethod::Terminate), ("polite", StopMethod::Request)]
        );
        assert_eq!(report.processes[0].exit, Some(ExitInfo::Signal(libc::SIGKILL)));
    }

    #[test]
    fn a_process_that_fails_to_start_stops_the_launch() {
        let (spec, options, _scratch) = setup(
            "[[process]]\nname = \"first\"\nrole = \"ltm\"\nready = \"ltm ready\"\n\
             [[process]]\nname = \"broken\"\nrole = \"sim\"\nready = \"sim ready\"\nargs = [\"--quiet\", \"--exit-after\", \"0.1\", \"2\"]\n\
             [[process]]\nname = \"never-started\"\nrole = \"planner\"\n",
        );
        let run_dir = options.run_dir.clone();
        let error = Supervisor::start(spec, options).unwrap_err();
        let text = error.to_string();
        assert!(matches!(error, SupervisorError::Launch { ref process, .. } if process == "broken"), "{text}");
        assert!(text.contains("exited before it was ready (exit code 2)"), "{text}");
        assert!(text.contains("==> spoac supervisor: start #1 of broken"), "the log tail is quoted: {text}");
        assert_eq!(run_dir.read_state().unwrap(), None);
        let first_log = std::fs::read_to_string(run_dir.log_path("first")).unwrap();
        assert!(first_log.contains("ltm ready"));
        assert!(!run_dir.log_path("never-started").exists(), "nothing after the failed process was started");

        let (spec, options, _scratch) = setup(
            "[[process]]\nname = \"silent\"\nrole = \"sim\"\nready = \"sim ready\"\nready_timeout_s = 0.3\nargs = [\"--quiet\"]\n",
        );
        let text = Supervisor::start(spec, options).unwrap_err().to_string();
        assert!(text.contains("no \"sim ready\" line within 300ms"), "{text}");
    }

    #[test]
    fn a_group_has_one_supervisor_at_a_time() {
        let (spec, options, _scratch) = setup("[[process]]\nname = \"one\"\nrole = \"ltm\"\n");
        let supervisor = Supervisor::start(spec.clone(), options.clone()).unwrap();
        let error = Supervisor::start(spec.clone(), options.clone()).unwrap_err().to_string();
        assert!(error.contains("is already up") && error.contains(&format!("pid {}", std::process::id())), "{error}");
        drop(supervisor);
        // A child another test of this binary is spawning holds a duplicate of every
        // descriptor between its fork and its exec (the lock's too, until exec closes
        // it): under load that can last a moment, so the lock is taken again for a while.
        let deadline = std::time::Instant::now() + Duration::from_secs(5);
        let again = loop {
            match Supervisor::start(spec.clone(), options.clone()) {
                Err(SupervisorError::AlreadyUp { .. }) if std::time::Instant::now() < deadline => {
                    std::thread::sleep(Duration::from_millis(50));
                }
                other => break other,
            }
        };
        again.expect("the lock is released with the supervisor").stop();
    }
}
