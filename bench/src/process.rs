//! Child processes of a benchmark: spawned pinned to a CPU, waited for until they
//! print their readiness line, paced through their stdin, and killed on drop so
//! that a failed run never leaves a peer behind. Their stderr is kept (bounded)
//! for error messages.

use std::io::{BufRead, BufReader, Read, Write};
use std::path::Path;
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use crate::BenchError;
use crate::machine::pin_child;

/// How long a child may take to print its readiness line.
pub const READY_TIMEOUT: Duration = Duration::from_secs(30);
/// Bytes of a child's stderr kept for error messages.
pub const STDERR_KEEP_BYTES: usize = 4096;
/// The byte that lets a paced sender send its next message.
pub const GO: u8 = b'n';
/// The byte that tells a paced sender to stop.
pub const QUIT: u8 = b'q';

/// A child process, killed and reaped on drop.
pub struct ChildProcess {
    name: String,
    child: Child,
    stdin: Option<ChildStdin>,
    lines: Receiver<String>,
    stderr: Arc<Mutex<String>>,
}

impl std::fmt::Debug for ChildProcess {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ChildProcess").field("name", &self.name).field("pid", &self.child.id()).finish()
    }
}

impl ChildProcess {
    /// Spawns `exe args…` (pinned to `cpu` when given) with piped stdio.
    pub fn spawn(name: &str, exe: &Path, args: &[&str], cpu: Option<usize>) -> Result<ChildProcess, BenchError> {
        let mut command = Command::new(exe);
        command.args(args).stdin(Stdio::piped()).stdout(Stdio::piped()).stderr(Stdio::piped());
        if let Some(cpu) = cpu {
            pin_child(&mut command, cpu);
        }
        let mut child = command.spawn().map_err(|source| BenchError::Io {
            what: format!("spawning {name} ({} {})", exe.display(), args.join(" ")),
            source,
        })?;
        let stdout = child.stdout.take().expect("piped stdout");
        let (sender, lines) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines().map_while(Result::ok) {
                if sender.send(line).is_err() {
                    break;
                }
            }
        });
        let stderr = Arc::new(Mutex::new(String::new()));
        let mut pipe = child.stderr.take().expect("piped stderr");
        let keep = Arc::clone(&stderr);
        std::thread::spawn(move || {
            let mut chunk = [0u8; 1024];
            while let Ok(n) = pipe.read(&mut chunk) {
                if n == 0 {
                    break;
                }
                let mut text = keep.lock().unwrap_or_else(|e| e.into_inner());
                text.push_str(&String::from_utf8_lossy(&chunk[..n]));
                if text.len() > STDERR_KEEP_BYTES {
                    let cut = text.len() - STDERR_KEEP_BYTES;
                    let cut = (cut..text.len()).find(|&i| text.is_char_boundary(i)).unwrap_or(text.len());
                    text.drain(..cut);
                }
            }
        });
        let stdin = child.stdin.take();
        Ok(ChildProcess { name: name.to_owned(), child, stdin, lines, stderr })
    }

    /// The process id.
    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// The last bytes of its stderr.
    pub fn stderr_tail(&self) -> String {
        self.stderr.lock().unwrap_or_else(|e| e.into_inner()).trim().to_owned()
    }

    /// An error about this child, with its stderr.
    pub fn failure(&mut self, what: &str) -> BenchError {
        let status = match self.child.try_wait() {
            Ok(Some(status)) => format!("exited with {status}"),
            _ => "still running".to_owned(),
        };
        // Give the stderr reader a moment to collect the child's last words.
        std::thread::sleep(Duration::from_millis(50));
        BenchError::Failed {
            what: format!("{} (pid {}): {what}", self.name, self.child.id()),
            message: format!("{status}; stderr: {:?}", self.stderr_tail()),
        }
    }

    /// Waits for a stdout line starting with `prefix` (earlier lines are skipped).
    pub fn wait_for_line(&mut self, prefix: &str, timeout: Duration) -> Result<String, BenchError> {
        let deadline = Instant::now() + timeout;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.lines.recv_timeout(left) {
                Ok(line) if line.starts_with(prefix) => return Ok(line),
                Ok(_) => continue,
                Err(RecvTimeoutError::Timeout) => {
                    return Err(self.failure(&format!("no {prefix:?} line within {timeout:?}")));
                }
                Err(RecvTimeoutError::Disconnected) => {
                    return Err(self.failure(&format!("closed stdout before printing {prefix:?}")));
                }
            }
        }
    }

    /// Lets a paced sender send its next message.
    pub fn go(&mut self) -> Result<(), BenchError> {
        self.send_byte(GO)
    }

    fn send_byte(&mut self, byte: u8) -> Result<(), BenchError> {
        let result = match self.stdin.as_mut() {
            Some(stdin) => stdin.write_all(&[byte]),
            None => Err(std::io::Error::new(std::io::ErrorKind::BrokenPipe, "stdin closed")),
        };
        match result {
            Ok(()) => Ok(()),
            Err(_) => Err(self.failure("cannot be paced (stdin closed)")),
        }
    }

    /// Tells a paced sender to stop and waits up to `timeout` for it to exit.
    pub fn finish(mut self, timeout: Duration) -> Result<(), BenchError> {
        let _ = self.send_byte(QUIT);
        self.stdin = None;
        let deadline = Instant::now() + timeout;
        loop {
            match self.child.try_wait() {
                Ok(Some(status)) if status.success() => return Ok(()),
                Ok(Some(_)) => return Err(self.failure("failed")),
                Ok(None) if Instant::now() < deadline => std::thread::sleep(Duration::from_millis(5)),
                _ => return Err(self.failure(&format!("did not exit within {timeout:?}"))),
            }
        }
    }
}

/// How long a child gets to stop after SIGTERM before it is killed.
pub const TERMINATE_GRACE: Duration = Duration::from_secs(2);

impl Drop for ChildProcess {
    fn drop(&mut self) {
        // SIGTERM first: role processes then drop their iceoryx2 ports cleanly.
        if let Ok(None) = self.child.try_wait() {
            // SAFETY: plain syscall on our own child's pid.
            unsafe { libc::kill(self.child.id() as libc::pid_t, libc::SIGTERM) };
            let deadline = Instant::now() + TERMINATE_GRACE;
            while matches!(self.child.try_wait(), Ok(None)) && Instant::now() < deadline {
                std::thread::sleep(Duration::from_millis(5));
            }
            if let Ok(None) = self.child.try_wait() {
                let _ = self.child.kill();
            }
        }
        let _ = self.child.wait();
    }
}
