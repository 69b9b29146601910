//! The run directory of a group: where its supervisor keeps the state file, the
//! lock that makes it the only supervisor of the group, and the processes' logs.
//!
//! `$SPOAC_RUN_DIR/<group>/` when set, else `$XDG_RUNTIME_DIR/spoac/<group>/`, else
//! `/tmp/spoac-<uid>/<group>/`:
//!
//! ```text
//! state.json          the supervisor's view (pid, state, restarts of each process), rewritten on change
//! supervisor.lock     flock(2)-held by the living supervisor
//! supervisor.log      the detached supervisor's own output (`spoac up --detach`)
//! logs/<name>.log     stdout and stderr of process <name>, across restarts
//! ```

use std::fs::{File, OpenOptions};
use std::io::{self, Write as _};
use std::os::fd::AsRawFd as _;
use std::path::{Path, PathBuf};

use super::supervisor::GroupStatus;

/// The run directory of one group.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RunDir {
    /// `…/<group>/`.
    pub root: PathBuf,
}

impl RunDir {
    /// The run directory of `group` (see the module docs for where).
    pub fn for_group(group: &str) -> RunDir {
        let base = if let Some(dir) = std::env::var_os("SPOAC_RUN_DIR").filter(|d| !d.is_empty()) {
            PathBuf::from(dir)
        } else if let Some(dir) = std::env::var_os("XDG_RUNTIME_DIR").filter(|d| !d.is_empty()) {
            PathBuf::from(dir).join("spoac")
        } else {
            // SAFETY: getuid has no preconditions and cannot fail.
            let uid = unsafe { libc::getuid() };
            std::env::temp_dir().join(format!("spoac-{uid}"))
        };
        RunDir { root: base.join(group) }
    }

    /// `state.json`.
    pub fn state_path(&self) -> PathBuf {
        self.root.join("state.json")
    }

    /// `supervisor.lock`.
    pub fn lock_path(&self) -> PathBuf {
        self.root.join("supervisor.lock")
    }

    /// `supervisor.log` (the detached supervisor's stdout and stderr).
    pub fn supervisor_log(&self) -> PathBuf {
        self.root.join("supervisor.log")
    }

    /// `logs/`.
    pub fn log_dir(&self) -> PathBuf {
        self.root.join("logs")
    }

    /// `logs/<process>.log`.
    pub fn log_path(&self, process: &str) -> PathBuf {
        self.log_dir().join(format!("{process}.log"))
    }

    /// Creates the directories.
    pub fn create(&self) -> io::Result<()> {
        std::fs::create_dir_all(self.log_dir())
    }

    /// The state file, if a supervisor wrote one (it removes it when it stops).
    pub fn read_state(&self) -> io::Result<Option<GroupStatus>> {
        let text = match std::fs::read_to_string(self.state_path()) {
            Ok(text) => text,
            Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(None),
            Err(e) => return Err(e),
        };
        serde_json::from_str(&text)
            .map(Some)
            .map_err(|e| io::Error::new(io::ErrorKind::InvalidData, format!("{}: {e}", self.state_path().display())))
    }

    /// Replaces the state file atomically (write a sibling, then rename).
    pub(crate) fn write_state(&self, status: &GroupStatus) -> io::Result<()> {
        let temporary = self.root.join("state.json.tmp");
        let mut file = File::create(&temporary)?;
        serde_json::to_writer_pretty(&mut file, status).map_err(io::Error::other)?;
        file.write_all(b"\n")?;
        drop(file);
        std::fs::rename(&temporary, self.state_path())
    }

    /// Removes the state file (the supervisor stopped).
    pub(crate) fn remove_state(&self) {
        let _ = std::fs::remove_file(self.state_path());
    }

    /// Whether a living supervisor holds the group's lock.
    pub fn supervisor_alive(&self) -> bool {
        if !self.lock_path().exists() {
            return false;
        }
        match RunLock::try_acquire(self) {
            Ok(Some(_)) => false,
            Ok(None) => true,
            Err(_) => false,
        }
    }
}

/// An exclusive `flock` on `supervisor.lock`, held for as long as this value lives.
/// The kernel drops it when the process dies, so a crashed supervisor never blocks
/// the next `spoac up`.
#[derive(Debug)]
pub struct RunLock {
    _file: File,
    path: PathBuf,
}

impl RunLock {
    /// Takes the lock; `Ok(None)` when another process holds it.
    pub fn try_acquire(dir: &RunDir) -> io::Result<Option<RunLock>> {
        std::fs::create_dir_all(&dir.root)?;
        let path = dir.lock_path();
        let file = OpenOptions::new().create(true).truncate(false).read(true).write(true).open(&path)?;
        // SAFETY: flock on a descriptor we own; no memory is passed.
        let rc = unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) };
        if rc == 0 {
            Ok(Some(RunLock { _file: file, path }))
        } else {
            let error = io::Error::last_os_error();
            if error.raw_os_error() == Some(libc::EWOULDBLOCK) { Ok(None) } else { Err(error) }
        }
    }

    /// The lock file.
    pub fn path(&self) -> &Path {
        &self.path
    }
}
