//! One way to start a child process and wait until it serves: `spoac <role> …`
//! for `spoac run`, a benchmark's peers and servers, and the supervisor's
//! children.
//!
//! * [`Launch`] says what to start: the executable (this binary for a role), its
//!   arguments and environment, whether its stdin is a pipe, where its stderr goes
//!   ([`Stderr`]), whether it gets its own process group and dies with its parent,
//!   and any last change to the [`Command`] (a benchmark pins the child to a CPU).
//! * [`Launch::spawn`] starts it with its stdout on a pipe; a thread moves the
//!   lines into a bounded queue ([`LINE_CAPACITY`]) that [`ChildProcess`] reads.
//! * [`ChildProcess::wait_ready`] waits, with a timeout, for the line that says the
//!   child serves ([`ReadyWhen`]: the role's ready line of
//!   [`spoac_ipc_schema::ready`], or a launch file's own `ready` text).
//! * [`ChildProcess::stop`] (also on drop) sends the stop request (SIGINT, which
//!   every role handles like Ctrl-C), waits, then SIGKILLs, and hands back the
//!   lines the child printed that nobody read (the sim's ground truth, the
//!   executive's statistics).
//!
//! Every error is a [`ChildError`] that names the child, its pid, what was waited
//! for and, when kept, the end of its stderr.
//!
//! ```no_run
//! use std::time::Duration;
//! use spoac_group::{Launch, ReadyWhen};
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let mut ltm = Launch::role("ltm")?.args(["--group", "g1"]).spawn()?;
//! let line = ltm.wait_ready(&ReadyWhen::role("ltm"), Duration::from_secs(30))?;
//! println!("{line}");
//! let stopped = ltm.stop(Duration::from_secs(3));
//! assert!(stopped.exit.is_some());
//! # Ok(()) }
//! ```
//!
//! This module must never block on a child's pipe from the caller's thread: every
//! read happens on the reader threads, so a silent child costs a timeout, not a hang.

use std::collections::VecDeque;
use std::ffi::OsString;
use std::fmt;
use std::io::{self, BufRead, BufReader, Read, Write};
use std::os::unix::process::CommandExt as _;
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

mod error;
mod exit;
mod ready;

pub use error::ChildError;
pub use exit::{ExitInfo, StopMethod, StopStep, signal_name, stop_escalating, wait_child};
pub use ready::ReadyWhen;

/// The signals a child gets to stop ([`StopMethod::Request`], [`StopMethod::Terminate`]):
/// reset to their default action in every child before it runs.
pub const STOP_SIGNALS: [libc::c_int; 2] = [libc::SIGINT, libc::SIGTERM];
/// Stdout lines kept that nobody has read yet; older ones are dropped first.
pub const LINE_CAPACITY: usize = 4096;
/// Longest stdout line kept (the rest of a longer line is dropped).
pub const LINE_MAX_BYTES: usize = 1 << 20;
/// Bytes of a child's stderr kept for error messages ([`Stderr::Keep`]).
pub const STDERR_KEEP_BYTES: usize = 4096;
/// How long a dropped child gets between the stop request and SIGKILL.
pub const DROP_GRACE: Duration = Duration::from_secs(2);
/// How long a child may take to say it is ready, unless told otherwise.
pub const DEFAULT_READY_TIMEOUT: Duration = Duration::from_secs(30);
/// How long [`ChildProcess::stop`] waits for the reader thread to pass on the
/// last lines after the child exited (a grandchild may hold the pipe open).
const DRAIN_TIMEOUT: Duration = Duration::from_secs(1);
/// How long a SIGKILLed child may take to be reaped.
const KILL_WAIT: Duration = Duration::from_secs(10);

/// Where a child's standard error goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stderr {
    /// To this process's stderr (the terminal).
    Inherit,
    /// Kept, its last [`STDERR_KEEP_BYTES`], for error messages.
    Keep,
    /// Nowhere.
    Null,
}

type Configure = Arc<dyn Fn(&mut Command) + Send + Sync>;

/// What child to start and how. Build it, then [`spawn`](Launch::spawn) it.
#[derive(Clone)]
pub struct Launch {
    name: String,
    exe: PathBuf,
    args: Vec<OsString>,
    env: Vec<(OsString, OsString)>,
    piped_stdin: bool,
    stderr: Stderr,
    own_process_group: bool,
    die_with_parent: bool,
    configure: Vec<Configure>,
}

impl fmt::Debug for Launch {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Launch").field("name", &self.name).field("command", &self.command_line()).finish()
    }
}

impl Launch {
    /// `exe` with no arguments, called `name` in messages; stdin `/dev/null`,
    /// stderr inherited.
    pub fn new(name: impl Into<String>, exe: impl Into<PathBuf>) -> Launch {
        Launch {
            name: name.into(),
            exe: exe.into(),
            args: Vec::new(),
            env: Vec::new(),
            piped_stdin: false,
            stderr: Stderr::Inherit,
            own_process_group: false,
            die_with_parent: false,
            configure: Vec::new(),
        }
    }

    /// `spoac <role>` of this binary, called `spoac <role>`.
    pub fn role(role: &str) -> Result<Launch, ChildError> {
        let name = format!("spoac {role}");
        let exe = std::env::current_exe().map_err(|source| ChildError::Exe { name: name.clone(), source })?;
        Ok(Launch::new(name, exe).arg(role))
    }

    /// `<exe> <role>`, called `spoac <role>`.
    pub fn role_of(exe: impl Into<PathBuf>, role: &str) -> Launch {
        Launch::new(format!("spoac {role}"), exe).arg(role)
    }

    /// One more argument.
    pub fn arg(mut self, arg: impl Into<OsString>) -> Launch {
        self.args.push(arg.into());
        self
    }

    /// More arguments.
    pub fn args<I, S>(mut self, args: I) -> Launch
    where
        I: IntoIterator<Item = S>,
        S: Into<OsString>,
    {
        self.args.extend(args.into_iter().map(Into::into));
        self
    }

    /// One more environment variable.
    pub fn env(mut self, key: impl Into<OsString>, value: impl Into<OsString>) -> Launch {
        self.env.push((key.into(), value.into()));
        self
    }

    /// Gives the child a pipe as stdin ([`ChildProcess::send`]).
    pub fn piped_stdin(mut self) -> Launch {
        self.piped_stdin = true;
        self
    }

    /// Where its stderr goes.
    pub fn stderr(mut self, stderr: Stderr) -> Launch {
        self.stderr = stderr;
        self
    }

    /// Starts it in a process group of its own: a Ctrl-C in the terminal then
    /// reaches only this process, which stops the child itself.
    pub fn own_process_group(mut self) -> Launch {
        self.own_process_group = true;
        self
    }

    /// The child gets SIGTERM when this process dies (`PR_SET_PDEATHSIG`). Linux
    /// sends it when the *thread* that spawned the child ends: spawn from a thread
    /// that lives as long as the child should.
    pub fn die_with_parent(mut self) -> Launch {
        self.die_with_parent = true;
        self
    }

    /// A last change to the command before it is spawned (e.g. pinning the child
    /// to a CPU with a `pre_exec` hook).
    pub fn configure(mut self, change: impl Fn(&mut Command) + Send + Sync + 'static) -> Launch {
        self.configure.push(Arc::new(change));
        self
    }

    /// The name used in messages.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The executable.
    pub fn exe(&self) -> &Path {
        &self.exe
    }

    /// `exe arg…`, for messages.
    pub fn command_line(&self) -> String {
        std::iter::once(self.exe.as_os_str())
            .chain(self.args.iter().map(OsString::as_os_str))
            .map(|s| s.to_string_lossy())
            .collect::<Vec<_>>()
            .join(" ")
    }

    /// The command with everything but its stdio: executable, arguments,
    /// environment, process group, parent-death signal and the hooks.
    pub fn command(&self) -> Command {
        let mut command = Command::new(&self.exe);
        command.args(&self.args).envs(self.env.iter().map(|(k, v)| (k, v)));
        if self.own_process_group {
            command.process_group(0);
        }
        // The stop request (SIGINT) and SIGTERM must reach the child whatever the
        // supervisor inherited: a shell that starts a job in the background
        // without job control (`nohup spoac up &` in a script) ignores SIGINT
        // for it, and an ignored signal stays ignored across fork and exec.
        // SAFETY: signal(2) is async-signal-safe; nothing else runs between fork and exec.
        unsafe {
            command.pre_exec(|| {
                for signal in STOP_SIGNALS {
                    if libc::signal(signal, libc::SIG_DFL) == libc::SIG_ERR {
                        return Err(io::Error::last_os_error());
                    }
                }
                Ok(())
            });
        }
        if self.die_with_parent {
            // SAFETY: prctl is async-signal-safe; nothing else runs between fork and exec.
            unsafe {
                command.pre_exec(|| {
                    if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM as libc::c_ulong, 0, 0, 0) != 0 {
                        return Err(io::Error::last_os_error());
                    }
                    Ok(())
                });
            }
        }
        for change in &self.configure {
            change(&mut command);
        }
        command
    }

    /// Spawns the child with its stdout on a pipe read by a thread.
    pub fn spawn(&self) -> Result<ChildProcess, ChildError> {
        let mut command = self.command();
        command.stdin(if self.piped_stdin { Stdio::piped() } else { Stdio::null() }).stdout(Stdio::piped());
        command.stderr(match self.stderr {
            Stderr::Inherit => Stdio::inherit(),
            Stderr::Keep => Stdio::piped(),
            Stderr::Null => Stdio::null(),
        });
        let mut child = command.spawn().map_err(|source| ChildError::Spawn {
            name: self.name.clone(),
            command: self.command_line(),
            source,
        })?;
        let lines = Arc::new(Lines::default());
        if let Some(stdout) = child.stdout.take() {
            let queue = Arc::clone(&lines);
            std::thread::spawn(move || queue.fill_from(stdout));
        }
        let (stderr, stderr_reader) = match child.stderr.take() {
            Some(pipe) => {
                let kept = Arc::new(Mutex::new(String::new()));
                let keep = Arc::clone(&kept);
                (Some(kept), Some(std::thread::spawn(move || keep_tail(pipe, &keep))))
            }
            None => (None, None),
        };
        let stdin = child.stdin.take();
        Ok(ChildProcess { name: self.name.clone(), child, stdin, lines, stderr, stderr_reader, exit: None })
    }
}

/// The stdout lines of a child not read yet, filled by its reader thread.
#[derive(Default)]
struct Lines {
    queue: Mutex<LineQueue>,
    arrived: Condvar,
}

#[derive(Default)]
struct LineQueue {
    lines: VecDeque<String>,
    dropped: u64,
    closed: bool,
}

enum Next {
    Line(String),
    Timeout,
    Closed,
}

impl Lines {
    fn fill_from(&self, stdout: impl Read) {
        let mut reader = BufReader::new(stdout);
        let mut line = Vec::new();
        while let Ok(true) = read_bounded_line(&mut reader, &mut line, LINE_MAX_BYTES) {
            let text = String::from_utf8_lossy(&line).trim_end_matches(['\n', '\r']).to_owned();
            let mut queue = self.queue.lock().unwrap_or_else(|e| e.into_inner());
            if queue.lines.len() == LINE_CAPACITY {
                queue.lines.pop_front();
                queue.dropped += 1;
            }
            queue.lines.push_back(text);
            drop(queue);
            self.arrived.notify_all();
        }
        self.queue.lock().unwrap_or_else(|e| e.into_inner()).closed = true;
        self.arrived.notify_all();
    }

    fn next(&self, deadline: Instant) -> Next {
        let mut queue = self.queue.lock().unwrap_or_else(|e| e.into_inner());
        loop {
            if let Some(line) = queue.lines.pop_front() {
                return Next::Line(line);
            }
            if queue.closed {
                return Next::Closed;
            }
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Next::Timeout;
            }
            queue = self.arrived.wait_timeout(queue, left).unwrap_or_else(|e| e.into_inner()).0;
        }
    }
}

/// Reads one line (with its newline) into `line`, keeping at most `max` bytes of
/// it; `false` at the end of input.
fn read_bounded_line(reader: &mut impl BufRead, line: &mut Vec<u8>, max: usize) -> io::Result<bool> {
    line.clear();
    let mut any = false;
    loop {
        let buffer = reader.fill_buf()?;
        if buffer.is_empty() {
            return Ok(any);
        }
        any = true;
        let (chunk, done) = match buffer.iter().position(|&b| b == b'\n') {
            Some(end) => (&buffer[..=end], true),
            None => (buffer, false),
        };
        let room = max.saturating_sub(line.len());
        line.extend_from_slice(&chunk[..chunk.len().min(room)]);
        let used = chunk.len();
        reader.consume(used);
        if done {
            return Ok(true);
        }
    }
}

/// Keeps the last [`STDERR_KEEP_BYTES`] of `pipe` in `kept`.
fn keep_tail(mut pipe: impl Read, kept: &Mutex<String>) {
    let mut chunk = [0u8; 1024];
    while let Ok(n) = pipe.read(&mut chunk) {
        if n == 0 {
            break;
        }
        let mut text = kept.lock().unwrap_or_else(|e| e.into_inner());
        text.push_str(&String::from_utf8_lossy(&chunk[..n]));
        if text.len() > STDERR_KEEP_BYTES {
            let cut = text.len() - STDERR_KEEP_BYTES;
            let cut = (cut..text.len()).find(|&i| text.is_char_boundary(i)).unwrap_or(text.len());
            text.drain(..cut);
        }
    }
}

/// What [`ChildProcess::stop`] did.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Stopped {
    /// How the child ended.
    pub method: StopMethod,
    /// Its exit (`None`: it could not be reaped).
    pub exit: Option<ExitInfo>,
    /// The stdout lines it printed that were not read before.
    pub lines: Vec<String>,
}

/// A running child with its stdout lines; stopped (SIGINT, then SIGKILL after
/// [`DROP_GRACE`]) and reaped on drop, so that a failed run leaves no peer behind.
pub struct ChildProcess {
    name: String,
    child: Child,
    stdin: Option<ChildStdin>,
    lines: Arc<Lines>,
    stderr: Option<Arc<Mutex<String>>>,
    /// The thread filling `stderr`; it ends when the pipe closes.
    stderr_reader: Option<std::thread::JoinHandle<()>>,
    exit: Option<ExitInfo>,
}

impl fmt::Debug for ChildProcess {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("ChildProcess").field("name", &self.name).field("pid", &self.child.id()).finish()
    }
}

impl ChildProcess {
    /// The name used in messages (`spoac ltm`).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The process id.
    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// Waits up to `timeout` for the ready line and returns it; the lines before
    /// it are read and dropped.
    pub fn wait_ready(&mut self, ready: &ReadyWhen, timeout: Duration) -> Result<String, ChildError> {
        let deadline = Instant::now() + timeout;
        loop {
            match self.lines.next(deadline) {
                Next::Line(line) if ready.matches(&line) => return Ok(line),
                Next::Line(_) => {}
                Next::Timeout => {
                    return Err(ChildError::NotReady {
                        name: self.name.clone(),
                        pid: self.pid(),
                        waited_for: ready.text(),
                        timeout,
                        stderr: self.stderr_tail(),
                    });
                }
                Next::Closed => {
                    // The pipe closes as the child exits: give the exit a moment to land,
                    // and the stderr reader the moment to take in its last words.
                    let exit = self.wait_exit(Duration::from_secs(1)).ok();
                    self.settle_stderr(Duration::from_secs(1));
                    return Err(ChildError::ExitedEarly {
                        name: self.name.clone(),
                        pid: self.pid(),
                        waited_for: ready.text(),
                        exit,
                        stderr: self.stderr_tail(),
                    });
                }
            }
        }
    }

    /// The next stdout line not read yet, waiting up to `timeout`; `None` at the
    /// timeout or once the child closed its stdout and every line was read.
    pub fn next_line(&mut self, timeout: Duration) -> Option<String> {
        match self.lines.next(Instant::now() + timeout) {
            Next::Line(line) => Some(line),
            Next::Timeout | Next::Closed => None,
        }
    }

    /// Stdout lines dropped because nobody read them ([`LINE_CAPACITY`]).
    pub fn dropped_lines(&self) -> u64 {
        self.lines.queue.lock().unwrap_or_else(|e| e.into_inner()).dropped
    }

    /// How it ended, once it has (`None` while it runs).
    pub fn try_exit(&mut self) -> Option<ExitInfo> {
        if self.exit.is_none()
            && let Ok(Some(status)) = self.child.try_wait()
        {
            self.exit = Some(ExitInfo::from_status(status));
        }
        self.exit
    }

    /// Waits up to `timeout` for it to exit.
    pub fn wait_exit(&mut self, timeout: Duration) -> Result<ExitInfo, ChildError> {
        if let Some(exit) = self.exit {
            return Ok(exit);
        }
        match wait_child(&mut self.child, timeout) {
            Some(status) => {
                let exit = ExitInfo::from_status(status);
                self.exit = Some(exit);
                Ok(exit)
            }
            None => Err(ChildError::StillRunning { name: self.name.clone(), pid: self.pid(), timeout }),
        }
    }

    /// Writes `bytes` to its stdin ([`Launch::piped_stdin`]) and flushes.
    pub fn send(&mut self, bytes: &[u8]) -> Result<(), ChildError> {
        let result = match self.stdin.as_mut() {
            Some(stdin) => stdin.write_all(bytes).and_then(|()| stdin.flush()),
            None => Err(io::Error::new(io::ErrorKind::BrokenPipe, "stdin is closed or not a pipe")),
        };
        result.map_err(|source| ChildError::Stdin { name: self.name.clone(), pid: self.pid(), source })
    }

    /// Closes its stdin: it reads the end of input.
    pub fn close_stdin(&mut self) {
        self.stdin = None;
    }

    /// Sends `signal` to it (unless it was reaped).
    pub fn signal(&mut self, signal: i32) -> io::Result<()> {
        if self.try_exit().is_some() {
            return Err(io::Error::new(io::ErrorKind::NotFound, "the child has exited"));
        }
        // SAFETY: kill(2) on our own child, not reaped yet (checked above).
        if unsafe { libc::kill(self.pid() as libc::pid_t, signal) } != 0 {
            return Err(io::Error::last_os_error());
        }
        Ok(())
    }

    /// Waits (at most `timeout`) for the stderr reader to reach the end of the pipe,
    /// which closes when the child and whatever inherited it have exited.
    fn settle_stderr(&mut self, timeout: Duration) {
        let deadline = Instant::now() + timeout;
        while self.stderr_reader.as_ref().is_some_and(|r| !r.is_finished()) && Instant::now() < deadline {
            std::thread::sleep(Duration::from_millis(5));
        }
        if self.stderr_reader.as_ref().is_some_and(std::thread::JoinHandle::is_finished)
            && let Some(reader) = self.stderr_reader.take()
        {
            let _ = reader.join();
        }
    }

    /// The end of its stderr ([`Stderr::Keep`]; empty otherwise).
    pub fn stderr_tail(&self) -> String {
        self.stderr
            .as_ref()
            .map_or_else(String::new, |kept| kept.lock().unwrap_or_else(|e| e.into_inner()).trim().to_owned())
    }

    /// An error about a step of the caller's protocol with this child, with its
    /// state and the end of its stderr.
    pub fn failure(&mut self, what: impl Into<String>) -> ChildError {
        let exit = self.try_exit();
        if self.stderr.is_some() {
            // Give the stderr reader a moment to collect the child's last words.
            std::thread::sleep(Duration::from_millis(50));
        }
        ChildError::Failed {
            name: self.name.clone(),
            pid: self.pid(),
            what: what.into(),
            exit: exit.or_else(|| self.try_exit()),
            stderr: self.stderr_tail(),
        }
    }

    /// Stops it: the stop request (SIGINT), up to `grace` for it to exit, then
    /// SIGKILL; returns how, and the stdout lines nobody read.
    pub fn stop(&mut self, grace: Duration) -> Stopped {
        let (method, exit) = self.end(grace);
        let deadline = Instant::now() + DRAIN_TIMEOUT;
        let mut lines = Vec::new();
        while let Next::Line(line) = self.lines.next(deadline) {
            lines.push(line);
        }
        Stopped { method, exit, lines }
    }

    fn end(&mut self, grace: Duration) -> (StopMethod, Option<ExitInfo>) {
        if let Some(exit) = self.try_exit() {
            return (StopMethod::NotRunning, Some(exit));
        }
        self.stdin = None;
        let steps = [
            StopStep { method: StopMethod::Request, signal: libc::SIGINT, grace },
            StopStep { method: StopMethod::Kill, signal: libc::SIGKILL, grace: KILL_WAIT },
        ];
        match stop_escalating(&mut self.child, &steps) {
            Some((method, exit)) => {
                self.exit = Some(exit);
                (method, Some(exit))
            }
            None => (StopMethod::Kill, None),
        }
    }
}

impl Drop for ChildProcess {
    fn drop(&mut self) {
        self.end(DROP_GRACE);
    }
}

#[cfg(test)]
mod tests;
