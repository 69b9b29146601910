//! How a child ended, and stopping one: the stop request, then stronger signals.

use std::fmt;
use std::os::unix::process::ExitStatusExt as _;
use std::process::{Child, ExitStatus};
use std::time::{Duration, Instant};

/// Sleep between looks at a child that has not exited yet.
const EXIT_POLL: Duration = Duration::from_millis(5);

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
    /// The exit of a reaped process.
    pub fn from_status(status: ExitStatus) -> ExitInfo {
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

impl fmt::Display for ExitInfo {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ExitInfo::Code(code) => write!(f, "exit code {code}"),
            ExitInfo::Signal(signal) => write!(f, "killed by signal {signal} ({})", signal_name(*signal)),
        }
    }
}

/// The name of a signal the supervisor and the launchers send or see.
pub fn signal_name(signal: i32) -> &'static str {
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

/// How a child was ended.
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

/// One step of stopping a child: send `signal`, then wait up to `grace`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StopStep {
    /// What it counts as when the child exits during this step.
    pub method: StopMethod,
    /// The signal.
    pub signal: i32,
    /// How long to wait for the exit after it.
    pub grace: Duration,
}

/// Sends each step's signal in turn (SIGCONT before each, so that a paused child
/// can act on it) until `child` exits; the step it exited in and how, or `None`
/// when it outlived every step.
pub fn stop_escalating(child: &mut Child, steps: &[StopStep]) -> Option<(StopMethod, ExitInfo)> {
    let pid = child.id() as libc::pid_t;
    for step in steps {
        // SAFETY: kill(2) on our own child, not reaped yet (we hold its `Child`),
        // so the pid cannot have been reused.
        unsafe {
            libc::kill(pid, libc::SIGCONT);
            libc::kill(pid, step.signal);
        }
        if let Some(status) = wait_child(child, step.grace) {
            return Some((step.method, ExitInfo::from_status(status)));
        }
    }
    None
}

/// Waits up to `grace` for `child` to exit.
pub fn wait_child(child: &mut Child, grace: Duration) -> Option<ExitStatus> {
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
        std::thread::sleep(EXIT_POLL);
    }
}
