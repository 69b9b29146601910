//! The episode writer: a thread of its own that commits episodes to the file,
//! so that a slow, locked or broken file never holds up the process that
//! records them.
//!
//! [`EpisodeWriter::record`] never blocks: it puts the episode in a bounded
//! buffer ([`EPISODE_BUFFER`]) or, when that is full, counts it as lost. The
//! thread commits what it has in one transaction at a time (at most
//! [`BATCH_MAX`] episodes). When the file cannot be opened or a commit fails
//! (locked, damaged, the disk full), it keeps the episodes it holds, says why
//! once per distinct error, and tries again every [`RETRY_INTERVAL`]; the
//! buffer fills meanwhile and what does not fit is counted as lost.

use std::path::Path;
use std::sync::Arc;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crossbeam::channel::{self, Receiver, RecvTimeoutError, Sender, TrySendError};
use serde::Serialize;

use crate::episode::Episode;
use crate::store::EpisodeStore;

/// Episodes waiting for the writer thread.
pub const EPISODE_BUFFER: usize = 1024;
/// Most episodes in one transaction.
pub const BATCH_MAX: usize = 256;
/// Time between two attempts to open the file or to commit after a failure.
pub const RETRY_INTERVAL: Duration = Duration::from_secs(1);
/// Longest wait for an episode when none is buffered (an episode that arrives
/// is committed at once, with whatever else has arrived by then).
pub const COMMIT_INTERVAL: Duration = Duration::from_millis(100);

/// What the writer did.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize)]
pub struct WriterStats {
    /// Episodes handed to [`EpisodeWriter::record`].
    pub recorded: u64,
    /// Episodes committed to the file.
    pub committed: u64,
    /// Episodes lost: the buffer was full, or the file still failed when the writer stopped.
    pub lost: u64,
    /// Failed opens and commits.
    pub failures: u64,
    /// The last failure, if any.
    pub last_error: Option<String>,
}

impl core::fmt::Display for WriterStats {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "{} episodes recorded, {} committed, {} lost", self.recorded, self.committed, self.lost)?;
        if let Some(error) = &self.last_error {
            write!(f, " ({} failures, last: {error})", self.failures)?;
        }
        Ok(())
    }
}

#[derive(Default)]
struct Shared {
    /// Set by [`EpisodeWriter::finish`]: one last attempt, then stop.
    stopping: AtomicBool,
    recorded: AtomicU64,
    committed: AtomicU64,
    lost: AtomicU64,
    failures: AtomicU64,
    last_error: Mutex<Option<String>>,
}

impl Shared {
    fn stats(&self) -> WriterStats {
        WriterStats {
            recorded: self.recorded.load(Ordering::Relaxed),
            committed: self.committed.load(Ordering::Relaxed),
            lost: self.lost.load(Ordering::Relaxed),
            failures: self.failures.load(Ordering::Relaxed),
            last_error: self.last_error.lock().map(|e| e.clone()).unwrap_or_default(),
        }
    }

    fn fail(&self, error: String) {
        self.failures.fetch_add(1, Ordering::Relaxed);
        if let Ok(mut last) = self.last_error.lock() {
            if last.as_deref() != Some(error.as_str()) {
                tracing::warn!("episodes are not being written: {error}");
            }
            *last = Some(error);
        }
    }
}

/// Commits episodes to one file from a thread of its own.
#[derive(Debug)]
pub struct EpisodeWriter {
    sender: Option<Sender<Episode>>,
    shared: Arc<Shared>,
    thread: Option<JoinHandle<()>>,
}

impl core::fmt::Debug for Shared {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        self.stats().fmt(f)
    }
}

impl EpisodeWriter {
    /// Starts writing to `path`. `store` is the file already open (the caller
    /// opened it to read what it holds); `None` = the thread opens it and keeps
    /// trying until it can.
    pub fn start(path: &Path, store: Option<EpisodeStore>) -> std::io::Result<EpisodeWriter> {
        let (sender, receiver) = channel::bounded(EPISODE_BUFFER);
        let shared = Arc::new(Shared::default());
        let thread_shared = Arc::clone(&shared);
        let path = path.to_path_buf();
        let thread = std::thread::Builder::new()
            .name("episode-writer".to_owned())
            .spawn(move || write_loop(&path, store, &receiver, &thread_shared))?;
        Ok(EpisodeWriter { sender: Some(sender), shared, thread: Some(thread) })
    }

    /// Hands `episode` to the writer; `false` (and counted lost) when the buffer is full.
    pub fn record(&self, episode: Episode) -> bool {
        self.shared.recorded.fetch_add(1, Ordering::Relaxed);
        let Some(sender) = &self.sender else { return false };
        match sender.try_send(episode) {
            Ok(()) => true,
            Err(TrySendError::Full(_) | TrySendError::Disconnected(_)) => {
                self.shared.lost.fetch_add(1, Ordering::Relaxed);
                false
            }
        }
    }

    /// What the writer did so far.
    pub fn stats(&self) -> WriterStats {
        self.shared.stats()
    }

    /// Commits what is buffered (one more attempt if the file fails) and stops.
    pub fn finish(mut self) -> WriterStats {
        self.stop();
        self.shared.stats()
    }

    fn stop(&mut self) {
        self.shared.stopping.store(true, Ordering::SeqCst);
        self.sender = None;
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

impl Drop for EpisodeWriter {
    fn drop(&mut self) {
        self.stop();
    }
}

fn write_loop(path: &Path, mut store: Option<EpisodeStore>, receiver: &Receiver<Episode>, shared: &Shared) {
    let mut pending: Vec<Episode> = Vec::with_capacity(BATCH_MAX);
    let mut next_try = Instant::now();
    let mut connected = true;
    while connected || !pending.is_empty() {
        // Once asked to stop, a failing file gets one more attempt, not more.
        let stopping = shared.stopping.load(Ordering::SeqCst);
        // Collect while there is room; with a failing file, `pending` stays full
        // and the bounded channel in front of it takes the overflow.
        if connected && pending.len() < BATCH_MAX {
            match receiver.recv_timeout(COMMIT_INTERVAL) {
                Ok(episode) => {
                    pending.push(episode);
                    while pending.len() < BATCH_MAX {
                        match receiver.try_recv() {
                            Ok(episode) => pending.push(episode),
                            Err(_) => break,
                        }
                    }
                }
                Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => connected = false,
            }
        } else if connected && !stopping {
            std::thread::sleep(COMMIT_INTERVAL.min(next_try.saturating_duration_since(Instant::now())));
        }
        if pending.is_empty() || Instant::now() < next_try {
            if (!connected || stopping) && !pending.is_empty() {
                // Stopping: one last attempt below, after the retry wait.
                std::thread::sleep(next_try.saturating_duration_since(Instant::now()));
            } else {
                continue;
            }
        }
        if store.is_none() {
            match EpisodeStore::open(path) {
                Ok(opened) => store = Some(opened),
                Err(e) => {
                    shared.fail(e.to_string());
                    next_try = Instant::now() + RETRY_INTERVAL;
                    if !connected || stopping {
                        break;
                    }
                    continue;
                }
            }
        }
        let Some(open) = store.as_mut() else { continue };
        match open.insert(&pending) {
            Ok(()) => {
                shared.committed.fetch_add(pending.len() as u64, Ordering::Relaxed);
                pending.clear();
            }
            Err(e) => {
                shared.fail(e.to_string());
                // Reopen next time: the file may have been replaced or repaired.
                store = None;
                next_try = Instant::now() + RETRY_INTERVAL;
                if !connected || stopping {
                    break;
                }
            }
        }
    }
    // Whatever could not be committed before the writer stopped.
    let mut left = pending.len() as u64;
    while receiver.try_recv().is_ok() {
        left += 1;
    }
    shared.lost.fetch_add(left, Ordering::Relaxed);
}
