//! A recorder on a thread of the calling process, for tools that record part of
//! what they drive (`spoac soak --record`, tests): started, it records until
//! [`Background::stop`], which finishes the file.

use core::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::sync::mpsc;
use std::thread::JoinHandle;

use spoac_ipc_schema::Transport;
use spoac_roles::Role;

use crate::recorder::{Recorder, RecorderError, RecorderOptions, RecorderSummary};

/// A recorder running on its own thread.
#[derive(Debug)]
pub struct Background {
    stop: Arc<AtomicBool>,
    thread: JoinHandle<Result<RecorderSummary, RecorderError>>,
}

impl Background {
    /// Opens the recorder (node, ports, file) on a new thread and returns once it
    /// records, or with the reason it could not start.
    pub fn start(group: &str, options: RecorderOptions) -> Result<Background, RecorderError> {
        let stop = Arc::new(AtomicBool::new(false));
        let (opened_tx, opened_rx) = mpsc::channel();
        let group = group.to_owned();
        let flag = stop.clone();
        let thread = std::thread::Builder::new()
            .name("recorder".into())
            .spawn(move || {
                let opened = Transport::open(&group, spoac_ipc_schema::Role::Recorder)
                    .map_err(RecorderError::from)
                    .and_then(|transport| Recorder::open(options, &transport).map(|r| (transport, r)));
                match opened {
                    Ok((_transport, recorder)) => {
                        let _ = opened_tx.send(Ok(()));
                        recorder.serve(&flag)
                    }
                    Err(e) => {
                        let _ = opened_tx.send(Err(e));
                        Err(RecorderError::NotStarted)
                    }
                }
            })
            .map_err(|source| RecorderError::Thread { thread: "recorder", source })?;
        match opened_rx.recv() {
            Ok(Ok(())) => Ok(Background { stop, thread }),
            Ok(Err(e)) => {
                let _ = thread.join();
                Err(e)
            }
            Err(_) => Err(RecorderError::WriterPanicked),
        }
    }

    /// Stops recording and finishes the file.
    pub fn stop(self) -> Result<RecorderSummary, RecorderError> {
        self.stop.store(true, Ordering::SeqCst);
        self.thread.join().map_err(|_| RecorderError::WriterPanicked)?
    }
}
