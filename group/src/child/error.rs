//! What can go wrong with a child, each error naming it.

use std::io;
use std::time::Duration;

use super::ExitInfo;

/// Starting, waiting for or talking to a child failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ChildError {
    /// The current executable (the `spoac` binary) could not be found.
    #[error("cannot locate the spoac binary to start {name}: {source}")]
    Exe {
        /// The child.
        name: String,
        /// The error.
        source: io::Error,
    },
    /// The process could not be spawned.
    #[error("cannot spawn {name} ({command}): {source}")]
    Spawn {
        /// The child.
        name: String,
        /// The command line.
        command: String,
        /// The error.
        source: io::Error,
    },
    /// The ready line did not come in time.
    #[error("{name} (pid {pid}): no {waited_for:?} line within {timeout:?}{}", stderr_note(.stderr))]
    NotReady {
        /// The child.
        name: String,
        /// Its pid.
        pid: u32,
        /// The ready line waited for.
        waited_for: String,
        /// How long.
        timeout: Duration,
        /// The end of its stderr (empty when not kept).
        stderr: String,
    },
    /// The child exited (or closed its stdout) before its ready line.
    #[error("{name} (pid {pid}) exited before it was ready ({}){}", exit_text(*.exit), stderr_note(.stderr))]
    ExitedEarly {
        /// The child.
        name: String,
        /// Its pid.
        pid: u32,
        /// The ready line waited for.
        waited_for: String,
        /// How it ended (`None`: it closed its stdout but still ran).
        exit: Option<ExitInfo>,
        /// The end of its stderr (empty when not kept).
        stderr: String,
    },
    /// Its stdin could not be written (it exited, or stdin is not a pipe).
    #[error("{name} (pid {pid}): cannot write to its stdin: {source}")]
    Stdin {
        /// The child.
        name: String,
        /// Its pid.
        pid: u32,
        /// The error.
        source: io::Error,
    },
    /// It did not exit within the time given.
    #[error("{name} (pid {pid}) did not exit within {timeout:?}")]
    StillRunning {
        /// The child.
        name: String,
        /// Its pid.
        pid: u32,
        /// How long it was given.
        timeout: Duration,
    },
    /// A step of the caller's protocol with the child failed.
    #[error("{name} (pid {pid}): {what} ({}){}", exit_text(*.exit), stderr_note(.stderr))]
    Failed {
        /// The child.
        name: String,
        /// Its pid.
        pid: u32,
        /// What failed.
        what: String,
        /// How it ended, or `None` while it still runs.
        exit: Option<ExitInfo>,
        /// The end of its stderr (empty when not kept).
        stderr: String,
    },
}

fn stderr_note(stderr: &str) -> String {
    if stderr.is_empty() { String::new() } else { format!("; stderr: {stderr:?}") }
}

fn exit_text(exit: Option<ExitInfo>) -> String {
    exit.map_or_else(|| "still running".to_owned(), |e| e.to_string())
}
