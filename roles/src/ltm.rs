//! The `spoac ltm` role: serves a loaded [`Library`] on the group's `ltm/query`
//! (postcard bytes: getScenario, getAction, …) and `ltm/action-config` (fixed
//! size: getActionConfig, answered in place) services.
//!
//! [`LtmRole::open`] loads the library and refuses to start when it has problems
//! ([`LtmError::Problems`] carries the report). Serving sleeps on an iceoryx2
//! waitset over both servers' wake-up listeners and wakes when a client notifies
//! (or every [`IDLE_WAKE`] to look at the stop flag); it never spins.

use core::sync::atomic::{AtomicBool, Ordering};
use core::time::Duration;
use std::path::PathBuf;

use spoac_ipc_schema::iceoryx2::prelude::{CallbackProgression, SignalHandlingMode, WaitSetBuilder};
use spoac_ipc_schema::iceoryx2::waitset::{WaitSet, WaitSetAttachmentError, WaitSetCreateError, WaitSetRunError};
use spoac_ipc_schema::services::{LTM_ACTION_CONFIG, LTM_QUERY};
use spoac_ipc_schema::{
    ActionConfigRequest, ActionConfigResponse, InPlace, Ipc, PortError, RpcServer, Transport, TransportError,
    respond_bytes, respond_in_place,
};
use spoac_memory::{Library, LibraryError, Report};

use crate::role::Role;

/// Longest sleep between two looks at the stop flag when no request comes.
pub const IDLE_WAKE: Duration = Duration::from_millis(100);

/// What `spoac ltm` was asked to serve.
#[derive(Debug, Clone, Default)]
pub struct LtmOptions {
    /// Library directory; `None` = [`spoac_memory::default_library_dir`].
    pub library: Option<PathBuf>,
}

/// Counters of a service run.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ServiceStats {
    /// `ltm/query` requests answered.
    pub queries: u64,
    /// `ltm/action-config` requests answered.
    pub action_configs: u64,
    /// Responses that could not be delivered (the client left, no loan available).
    pub failed_responses: u64,
    /// Times the loop woke up.
    pub wakeups: u64,
}

impl core::fmt::Display for ServiceStats {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(
            f,
            "{} queries, {} action configurations, {} failed responses, {} wake-ups",
            self.queries, self.action_configs, self.failed_responses, self.wakeups
        )
    }
}

/// The LTM could not start or its ports failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LtmError {
    /// The library directory could not be read.
    #[error("cannot load the LTM library {}", dir.display())]
    Load {
        /// The directory.
        dir: PathBuf,
        /// What went wrong.
        #[source]
        source: LibraryError,
    },
    /// The library has problems; the report lists them (`spoac validate` checks it).
    #[error("the LTM library {} has problems:\n{report}", report.dir.display())]
    Problems {
        /// Every problem found.
        report: Box<Report>,
    },
    /// Opening a server failed (schema mismatch, a second LTM).
    #[error(transparent)]
    Transport(#[from] TransportError),
    /// Receiving a request failed.
    #[error("receiving from {service} failed")]
    Receive {
        /// The full service name.
        service: String,
        /// The port error.
        #[source]
        source: PortError,
    },
    /// The waitset could not be created.
    #[error("cannot create the waitset")]
    WaitSetCreate(#[source] WaitSetCreateError),
    /// A server's listener could not be attached to the waitset.
    #[error("cannot attach {service} to the waitset")]
    WaitSetAttach {
        /// The full service name.
        service: String,
        /// iceoryx2's error.
        #[source]
        source: WaitSetAttachmentError,
    },
    /// Waiting on the waitset failed.
    #[error("waiting on the waitset failed")]
    WaitSetRun(#[source] WaitSetRunError),
}

/// The two servers of the LTM role.
pub struct LtmServers {
    query: RpcServer<[u8], [u8]>,
    config: RpcServer<ActionConfigRequest, ActionConfigResponse>,
}

impl core::fmt::Debug for LtmServers {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("LtmServers")
            .field("query", &self.query.service())
            .field("config", &self.config.service())
            .finish()
    }
}

impl LtmServers {
    /// Opens `ltm/query` and `ltm/action-config` on `transport`.
    pub fn open(transport: &Transport) -> Result<LtmServers, LtmError> {
        Ok(LtmServers { query: transport.byte_server(&LTM_QUERY)?, config: transport.server(&LTM_ACTION_CONFIG)? })
    }

    /// Answers every request waiting on both servers; returns how many.
    pub fn serve_pending(&self, library: &Library, stats: &mut ServiceStats) -> Result<usize, LtmError> {
        let mut served = 0;
        loop {
            let mut progress = false;
            let received = self
                .query
                .receive_bytes()
                .map_err(|source| LtmError::Receive { service: self.query.service().to_owned(), source })?;
            if let Some(request) = received {
                let answer = library.answer_bytes(request.payload());
                match respond_bytes(&request, &answer) {
                    Ok(()) => stats.queries += 1,
                    Err(_) => stats.failed_responses += 1,
                }
                served += 1;
                progress = true;
            }
            let received = self
                .config
                .receive()
                .map_err(|source| LtmError::Receive { service: self.config.service().to_owned(), source })?;
            if let Some(request) = received {
                let sent = respond_in_place(&request, |slot| {
                    library.action_config(request.payload(), slot);
                    // SAFETY: `action_config` writes the whole response into `slot`.
                    unsafe { InPlace::written() }
                });
                match sent {
                    Ok(()) => stats.action_configs += 1,
                    Err(_) => stats.failed_responses += 1,
                }
                served += 1;
                progress = true;
            }
            if !progress {
                return Ok(served);
            }
        }
    }

    /// Drops the wake-ups received so far (before serving, so that a request that
    /// arrives while serving wakes the next wait).
    fn clear_wakeups(&self) {
        let _ = self.query.listener().try_wait(|_| {});
        let _ = self.config.listener().try_wait(|_| {});
    }
}

/// The `spoac ltm` process: a clean library on its two servers.
pub struct LtmRole {
    library: Library,
    dir: PathBuf,
    group: String,
    servers: LtmServers,
    waitset: WaitSet<Ipc>,
}

impl core::fmt::Debug for LtmRole {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("LtmRole").field("dir", &self.dir).field("servers", &self.servers).finish_non_exhaustive()
    }
}

impl LtmRole {
    /// Loads the library `options` name; refuses one with problems.
    pub fn load(options: &LtmOptions) -> Result<(PathBuf, Library), LtmError> {
        let dir = options.library.clone().unwrap_or_else(spoac_memory::default_library_dir);
        let loaded = Library::load(&dir).map_err(|source| LtmError::Load { dir: dir.clone(), source })?;
        let library = loaded.into_clean().map_err(|report| LtmError::Problems { report: Box::new(report) })?;
        Ok((dir, library))
    }

    /// The library served.
    pub fn library(&self) -> &Library {
        &self.library
    }
}

impl Role for LtmRole {
    const NAME: &'static str = "ltm";
    const TRANSPORT: spoac_ipc_schema::Role = spoac_ipc_schema::Role::Ltm;
    type Options = LtmOptions;
    type Summary = ServiceStats;
    type Error = LtmError;

    fn open(options: LtmOptions, transport: &Transport) -> Result<LtmRole, LtmError> {
        let (dir, library) = LtmRole::load(&options)?;
        let servers = LtmServers::open(transport)?;
        let waitset = WaitSetBuilder::new()
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<Ipc>()
            .map_err(LtmError::WaitSetCreate)?;
        Ok(LtmRole { library, dir, group: transport.group().to_owned(), servers, waitset })
    }

    fn ready_detail(&self) -> String {
        let oacs = self.library.oac_names().count();
        let scenarios = self.library.scenario_names().count();
        format!("group {}, library {} ({oacs} OACs, {scenarios} scenario(s))", self.group, self.dir.display())
    }

    fn serve(self, stop: &AtomicBool) -> Result<ServiceStats, LtmError> {
        let LtmRole { library, servers, waitset, .. } = &self;
        let _query_guard = waitset
            .attach_notification(servers.query.listener())
            .map_err(|source| LtmError::WaitSetAttach { service: servers.query.service().to_owned(), source })?;
        let _config_guard = waitset
            .attach_notification(servers.config.listener())
            .map_err(|source| LtmError::WaitSetAttach { service: servers.config.service().to_owned(), source })?;
        let mut stats = ServiceStats::default();
        while !stop.load(Ordering::SeqCst) {
            servers.clear_wakeups();
            servers.serve_pending(library, &mut stats)?;
            // Returns on a wake-up, after IDLE_WAKE, or when a signal interrupts it.
            waitset
                .wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, IDLE_WAKE)
                .map_err(LtmError::WaitSetRun)?;
            stats.wakeups += 1;
        }
        Ok(stats)
    }
}
