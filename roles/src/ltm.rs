//! The `spoac ltm` process: serves a loaded [`Library`] on the group's
//! `ltm/query` (postcard bytes: getScenario, getAction, …) and `ltm/action-config`
//! (fixed size: getActionConfig, answered in place) services.
//!
//! The process sleeps on an iceoryx2 waitset over both servers' wake-up listeners
//! and wakes when a client notifies (or every [`IDLE_WAKE`] to check the stop
//! flag); it never spins. SIGINT and SIGTERM set a flag ([`install_stop_signals`])
//! and the loop returns cleanly. This is the only module of the crate that does IPC.

use core::sync::atomic::{AtomicBool, Ordering};
use core::time::Duration;

use spoac_ipc_schema::iceoryx2::prelude::{SignalHandlingMode, WaitSetBuilder};
use spoac_ipc_schema::services::{LTM_ACTION_CONFIG, LTM_QUERY};
use spoac_ipc_schema::{
    ActionConfigRequest, ActionConfigResponse, InPlace, Ipc, PortError, Role, RpcServer, Transport, TransportError,
    respond_bytes, respond_in_place,
};

use spoac_memory::Library;

/// Longest sleep between two looks at the stop flag when no request comes.
pub const IDLE_WAKE: Duration = Duration::from_millis(100);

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

/// The service could not start or its ports failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ServiceError {
    /// Opening the node or a server failed (bad group, schema mismatch, a second LTM).
    #[error(transparent)]
    Transport(#[from] TransportError),
    /// Receiving a request failed.
    #[error("ltm: receiving from {service} failed: {source}")]
    Receive {
        /// The full service name.
        service: String,
        /// The port error.
        #[source]
        source: PortError,
    },
    /// The waitset could not be created or waited on.
    #[error("ltm: waitset failed: {0}")]
    WaitSet(String),
    /// The stop signals could not be installed.
    #[error("ltm: cannot install the SIGINT/SIGTERM handlers: {0}")]
    Signals(#[source] std::io::Error),
}

static STOP: AtomicBool = AtomicBool::new(false);

extern "C" fn on_stop_signal(_signal: libc::c_int) {
    // Only an atomic store: async-signal-safe.
    STOP.store(true, Ordering::SeqCst);
}

/// Installs SIGINT and SIGTERM handlers that set the returned flag (without
/// `SA_RESTART`, so a sleeping wait returns at once).
pub fn install_stop_signals() -> Result<&'static AtomicBool, ServiceError> {
    for signal in [libc::SIGINT, libc::SIGTERM] {
        // SAFETY: a zeroed sigaction is a valid "no flags, empty mask" value; the
        // handler only stores to an atomic, which is async-signal-safe.
        let result = unsafe {
            let mut action: libc::sigaction = core::mem::zeroed();
            action.sa_sigaction = on_stop_signal as extern "C" fn(libc::c_int) as libc::sighandler_t;
            libc::sigemptyset(&mut action.sa_mask);
            libc::sigaction(signal, &action, core::ptr::null_mut())
        };
        if result != 0 {
            return Err(ServiceError::Signals(std::io::Error::last_os_error()));
        }
    }
    Ok(&STOP)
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
    pub fn open(transport: &Transport) -> Result<LtmServers, ServiceError> {
        Ok(LtmServers { query: transport.byte_server(&LTM_QUERY)?, config: transport.server(&LTM_ACTION_CONFIG)? })
    }

    /// Answers every request waiting on both servers; returns how many.
    pub fn serve_pending(&self, library: &Library, stats: &mut ServiceStats) -> Result<usize, ServiceError> {
        let mut served = 0;
        loop {
            let mut progress = false;
            let received = self
                .query
                .receive_bytes()
                .map_err(|source| ServiceError::Receive { service: self.query.service().to_owned(), source })?;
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
                .map_err(|source| ServiceError::Receive { service: self.config.service().to_owned(), source })?;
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

/// Serves `library` in `group` until `stop` is set.
pub fn serve(library: &Library, group: &str, stop: &AtomicBool) -> Result<ServiceStats, ServiceError> {
    let transport = Transport::open(group, Role::Ltm)?;
    let servers = LtmServers::open(&transport)?;
    serve_on(library, &servers, stop, || {})
}

/// Serves `library` on already opened servers until `stop` is set; calls `ready`
/// once the waitset is set up (a launcher's readiness line, a test's barrier).
pub fn serve_on(
    library: &Library,
    servers: &LtmServers,
    stop: &AtomicBool,
    ready: impl FnOnce(),
) -> Result<ServiceStats, ServiceError> {
    let waitset = WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<Ipc>()
        .map_err(|e| ServiceError::WaitSet(format!("{e:?}")))?;
    let _query_guard = waitset
        .attach_notification(servers.query.listener())
        .map_err(|e| ServiceError::WaitSet(format!("attach {}: {e:?}", servers.query.service())))?;
    let _config_guard = waitset
        .attach_notification(servers.config.listener())
        .map_err(|e| ServiceError::WaitSet(format!("attach {}: {e:?}", servers.config.service())))?;
    let mut stats = ServiceStats::default();
    ready();
    while !stop.load(Ordering::SeqCst) {
        servers.clear_wakeups();
        servers.serve_pending(library, &mut stats)?;
        // Returns on a wake-up, after IDLE_WAKE, or when a signal interrupts it.
        waitset
            .wait_and_process_once_with_timeout(
                |_| spoac_ipc_schema::iceoryx2::prelude::CallbackProgression::Continue,
                IDLE_WAKE,
            )
            .map_err(|e| ServiceError::WaitSet(format!("{e:?}")))?;
        stats.wakeups += 1;
    }
    Ok(stats)
}
