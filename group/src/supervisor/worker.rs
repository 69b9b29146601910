//! The supervisor's thread. It alone spawns, reaps, restarts, signals and stops
//! the children (a child's parent-death signal fires when the thread that spawned
//! it ends, which is when supervision ends), and publishes every change into the
//! shared view and the state file.

use std::collections::VecDeque;
use std::io;
use std::path::PathBuf;
use std::process::{Child, Stdio};
use std::sync::{Arc, mpsc};
use std::time::{Duration, Instant};

use super::clock_hold::ClockHolder;
use super::log::{LOG_TAIL_LINES, LogScan, log_tail, open_log, rotate_if_big};
use super::status::{
    EventKind, Fault, GroupPhase, GroupStatus, ProcessState, ProcessStatus, StopReport, StoppedProcess,
    SupervisorEvent, unix_ms,
};
use super::{EVENT_LOG_CAPACITY, POLL_INTERVAL, Request, Shared, SupervisorError, SupervisorOptions};
use crate::child::{ChildError, ExitInfo, Launch, ReadyWhen, StopMethod, StopStep, signal_name, stop_escalating};
use crate::launch::{GroupRole, LaunchSpec, ProcessSpec};
use crate::rundir::RunLock;
use crate::shm::group_resources;

/// How often log sizes are checked.
const LOG_CHECK_INTERVAL: Duration = Duration::from_secs(1);
/// How long a SIGKILLed child may take to be reaped.
const KILL_WAIT: Duration = Duration::from_secs(10);

/// One process of the group as the worker keeps it.
struct Proc {
    spec: ProcessSpec,
    /// The line that says it is ready (`None`: ready once spawned).
    ready: Option<ReadyWhen>,
    child: Option<Child>,
    /// The pid of the latest start (for errors once it is gone).
    pid: u32,
    log: PathBuf,
    /// Restarts within the window (for the limit and the backoff).
    recent_restarts: VecDeque<Instant>,
    restart_at: Option<Instant>,
    /// Virtual time: the robot time its backoff ends at, from which the clock
    /// holds until it is ready again (see [`ClockHolder`]).
    hold_at_ns: Option<u64>,
    ready_deadline: Option<Instant>,
    /// Where the ready scan continues in the log.
    scan: LogScan,
    starts: u32,
}

/// The supervisor's thread: owns the children, follows them every
/// [`POLL_INTERVAL`] and publishes what it sees into [`Shared`].
pub(super) struct Worker {
    spec: LaunchSpec,
    options: SupervisorOptions,
    shared: Arc<Shared>,
    procs: Vec<Proc>,
    launch_cursor: usize,
    dirty: bool,
    last_log_check: Instant,
    /// Given to each child's exit watcher: a death wakes the worker at once.
    wake: mpsc::Sender<Request>,
    _lock: RunLock,
}

impl Worker {
    pub(super) fn new(
        spec: LaunchSpec,
        options: SupervisorOptions,
        shared: Arc<Shared>,
        lock: RunLock,
        wake: mpsc::Sender<Request>,
    ) -> Worker {
        let procs = spec
            .processes
            .iter()
            .map(|p| Proc {
                spec: p.clone(),
                ready: p.ready.as_deref().map(|text| ReadyWhen::launch_text(p.role.as_str(), text)),
                child: None,
                pid: 0,
                log: options.run_dir.log_path(&p.name),
                recent_restarts: VecDeque::new(),
                restart_at: None,
                hold_at_ns: None,
                ready_deadline: None,
                scan: LogScan::default(),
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
            wake,
            _lock: lock,
        }
    }

    pub(super) fn run(mut self, inbox: mpsc::Receiver<Request>) -> StopReport {
        // Opened on this thread: iceoryx2's ports stay on the thread that opened them.
        let mut clock = match self.spec.clock {
            spoac_ipc_schema::ClockKind::Virtual => match ClockHolder::open(&self.spec.group) {
                Ok(holder) => Some(holder),
                Err(e) => {
                    tracing::warn!(
                        "supervisor: cannot follow the group's clock ({e}); restarts stay on the wall clock"
                    );
                    None
                }
            },
            spoac_ipc_schema::ClockKind::Wall => None,
        };
        loop {
            match inbox.recv_timeout(POLL_INTERVAL) {
                Ok(Request::Inject(name, fault, reply)) => {
                    let _ = reply.send(self.inject(&name, fault));
                }
                Ok(Request::Stop) | Err(mpsc::RecvTimeoutError::Disconnected) => break,
                Ok(Request::Exited) => {}
                Err(mpsc::RecvTimeoutError::Timeout) => {}
            }
            let now = Instant::now();
            self.reap(now, &mut clock);
            self.check_ready(now);
            self.restart_due(now, &mut clock);
            if let Err(error) = self.advance_launch(now) {
                *self.shared.launch_error.lock().unwrap() = Some(error);
                break;
            }
            if now.duration_since(self.last_log_check) >= LOG_CHECK_INTERVAL {
                self.last_log_check = now;
                self.rotate_logs();
            }
            self.publish_hold(&mut clock);
            self.publish();
        }
        self.stop_all(clock)
    }

    /// Holds the clock from the earliest backoff end of a process that is away.
    fn publish_hold(&mut self, clock: &mut Option<ClockHolder>) {
        let Some(clock) = clock.as_mut() else { return };
        let hold = self
            .procs
            .iter()
            .filter_map(|p| p.hold_at_ns.map(|at| (at, p.spec.name.as_str())))
            .min_by_key(|(at, _)| *at);
        clock.set(hold);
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

    fn spawn(&mut self, index: usize, now: Instant) -> Result<u32, ChildError> {
        let group = self.spec.group.clone();
        let argv = self.procs[index].spec.command_args(&group, &self.spec.scenario, self.spec.clock);
        let proc = &mut self.procs[index];
        proc.starts += 1;
        let mut launch = Launch::new(proc.spec.name.clone(), &self.options.exe)
            .args(&argv)
            // Its own process group: a Ctrl-C in the terminal reaches only the
            // supervisor, which stops the children in order.
            .own_process_group()
            // SIGTERM when this thread ends (or the supervisor dies).
            .die_with_parent();
        for (key, value) in &self.options.env {
            launch = launch.env(key, value);
        }
        let spawn_error =
            |source| ChildError::Spawn { name: launch.name().to_owned(), command: launch.command_line(), source };
        let log = open_log(&proc.log, proc.starts, &proc.spec.name, &argv).map_err(spawn_error)?;
        let offset = log.metadata().map_err(spawn_error)?.len();
        proc.scan.start_at(offset);
        let mut command = launch.command();
        command.stdin(Stdio::null()).stdout(Stdio::from(log.try_clone().map_err(spawn_error)?)).stderr(log);
        let child = command.spawn().map_err(spawn_error)?;
        let pid = child.id();
        watch_exit(pid, self.wake.clone());
        proc.child = Some(child);
        proc.pid = pid;
        let ready = proc.ready.is_some();
        proc.ready_deadline = ready.then(|| now + proc.spec.ready_timeout);
        if !ready {
            // Running once spawned: nothing to hold the clock for.
            proc.hold_at_ns = None;
        }
        let started = unix_ms();
        self.set(index, |p| {
            p.pid = Some(pid);
            p.state = if ready { ProcessState::Starting } else { ProcessState::Running };
            p.started_unix_ms = Some(started);
        });
        self.event(index, EventKind::Spawned, format!("started pid {pid}: spoac {}", argv.join(" ")));
        Ok(pid)
    }

    fn launch_failure(&self, index: usize, reason: ChildError) -> SupervisorError {
        let proc = &self.procs[index];
        SupervisorError::Launch {
            process: proc.spec.name.clone(),
            role: proc.spec.role,
            reason: Box::new(reason),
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
                        return Err(self.launch_failure(index, e));
                    }
                }
                ProcessState::Starting => {
                    if self.procs[index].ready_deadline.is_some_and(|d| now >= d) {
                        let proc = &self.procs[index];
                        let reason = ChildError::NotReady {
                            name: proc.spec.name.clone(),
                            pid: proc.pid,
                            waited_for: proc.ready.as_ref().map(ReadyWhen::text).unwrap_or_default(),
                            timeout: proc.spec.ready_timeout,
                            stderr: String::new(),
                        };
                        return Err(self.launch_failure(index, reason));
                    }
                    return Ok(());
                }
                ProcessState::Running | ProcessState::Paused => self.launch_cursor += 1,
                _ => {
                    let proc = &self.procs[index];
                    let reason = ChildError::ExitedEarly {
                        name: proc.spec.name.clone(),
                        pid: proc.pid,
                        waited_for: proc.ready.as_ref().map(ReadyWhen::text).unwrap_or_default(),
                        exit: self.shared.status.lock().unwrap().processes[index].last_exit,
                        stderr: String::new(),
                    };
                    return Err(self.launch_failure(index, reason));
                }
            }
        }
        if self.shared.status.lock().unwrap().phase == GroupPhase::Launching {
            self.update(|s| s.phase = GroupPhase::Running);
        }
        Ok(())
    }

    fn reap(&mut self, now: Instant, clock: &mut Option<ClockHolder>) {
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
            self.procs[index].hold_at_ns = None;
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
            // The sim owns the clock: its own restart stays on the wall clock.
            let on_clock = proc.spec.role != GroupRole::Sim;
            let group_now = if on_clock { clock.as_mut().and_then(|c| c.group_time(now)) } else { None };
            let held = match group_now {
                Some(now_ns) => {
                    let at = now_ns.saturating_add(delay.as_nanos() as u64);
                    self.procs[index].hold_at_ns = Some(at);
                    format!(" of robot time; the clock holds at {:.3} s until it is ready", at as f64 / 1e9)
                }
                None => String::new(),
            };
            self.event(
                index,
                EventKind::Restarting,
                format!(
                    "restarting in {:.2} s{held} ({} policy)",
                    delay.as_secs_f64(),
                    self.procs[index].spec.restart.policy.as_str()
                ),
            );
            self.set(index, |p| p.state = ProcessState::Backoff);
        }
    }

    fn restart_due(&mut self, now: Instant, clock: &mut Option<ClockHolder>) {
        let group_now = match self.procs.iter().any(|p| p.restart_at.is_some() && p.hold_at_ns.is_some()) {
            true => clock.as_mut().and_then(|c| c.group_time(now)),
            false => None,
        };
        for index in 0..self.procs.len() {
            let Some(at) = self.procs[index].restart_at else { continue };
            // A backoff in robot time ends on the group's clock; without a
            // ticking clock, on the wall clock.
            let due = match (self.procs[index].hold_at_ns, group_now) {
                (Some(at_ns), Some(now_ns)) => ClockHolder::due(at_ns, now_ns),
                _ => now >= at,
            };
            if !due {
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
                    self.procs[index].hold_at_ns = None;
                    self.event(index, EventKind::GaveUp, format!("not restarted: spawning failed {in_window} times"));
                    self.set(index, |p| p.state = ProcessState::GaveUp);
                } else {
                    self.procs[index].restart_at = Some(now + restart.delay(in_window));
                    self.procs[index].hold_at_ns = None;
                }
            }
        }
    }

    fn check_ready(&mut self, now: Instant) {
        for index in 0..self.procs.len() {
            if self.procs[index].child.is_none() || self.state(index) != ProcessState::Starting {
                continue;
            }
            let proc = &mut self.procs[index];
            let Some(ready) = proc.ready.as_ref() else { continue };
            let marker = ready.text();
            if proc.scan.found(&proc.log, ready) {
                self.procs[index].ready_deadline = None;
                self.procs[index].hold_at_ns = None;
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

    fn stop_all(mut self, mut clock: Option<ClockHolder>) -> StopReport {
        for proc in &mut self.procs {
            proc.hold_at_ns = None;
        }
        self.publish_hold(&mut clock);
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
            let steps = [
                StopStep { method: StopMethod::Request, signal: libc::SIGINT, grace: self.spec.stop_grace },
                StopStep { method: StopMethod::Terminate, signal: libc::SIGTERM, grace: self.spec.term_grace },
                StopStep { method: StopMethod::Kill, signal: libc::SIGKILL, grace: KILL_WAIT },
            ];
            let (method, exit) = match stop_escalating(&mut child, &steps) {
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
        // The supervisor's own node goes before the group is looked at.
        drop(clock);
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
            if rotate_if_big(&proc.log) {
                proc.scan.start_at(0);
            }
        }
    }
}

/// Wakes the worker when child `pid` exits, without reaping it (the worker
/// reaps): on virtual time a death seen a poll later is seconds of robot time
/// later. A watcher that outlives its child (reaped by the worker first) wakes
/// the worker once for nothing.
fn watch_exit(pid: u32, wake: mpsc::Sender<Request>) {
    let watcher = move || {
        // SAFETY: a zeroed siginfo_t is a valid out-parameter.
        let mut info: libc::siginfo_t = unsafe { std::mem::zeroed() };
        loop {
            // SAFETY: waitid(2) with a valid out-pointer; WNOWAIT leaves the child waitable.
            let result = unsafe { libc::waitid(libc::P_PID, pid, &mut info, libc::WEXITED | libc::WNOWAIT) };
            if result == 0 || io::Error::last_os_error().raw_os_error() != Some(libc::EINTR) {
                break;
            }
        }
        let _ = wake.send(Request::Exited);
    };
    if let Err(e) = std::thread::Builder::new().name(format!("exit-{pid}")).spawn(watcher) {
        tracing::warn!("no exit watcher for pid {pid} ({e}): its death is seen at the next poll");
    }
}
