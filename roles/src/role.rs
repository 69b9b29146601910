//! The one shape of every process role: `Options → open(&Transport) → ready →
//! serve(stop) → Summary`.
//!
//! A role opens its ports (and whatever it needs before it can answer) in
//! [`Role::open`], says what it serves in [`Role::ready_detail`], and serves in
//! [`Role::serve`] until the stop flag is set. [`run`] is the only driver of a
//! role process: it installs [`shutdown`]'s SIGINT/SIGTERM/SIGUSR1 handlers,
//! opens the node, opens the role, prints the ready line through
//! [`ready::announce`] (the only place a role's ready line is printed) and serves
//! until a signal sets [`shutdown::flag`]. In-process callers (tests, benchmarks)
//! open and serve a role themselves with their own stop flag.
//!
//! ```no_run
//! use spoac_roles::ltm::{LtmOptions, LtmRole};
//!
//! let stats = spoac_roles::run::<LtmRole>("g1", LtmOptions::default())?;
//! println!("{stats}");
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use core::fmt::Display;
use core::sync::atomic::AtomicBool;

use spoac_ipc_schema::{Transport, TransportError, ready, shutdown};

/// One process of a SPOAC group.
pub trait Role: Sized {
    /// The role's name: the first word of its ready line (`ltm ready: …`).
    const NAME: &'static str;
    /// The node role its transport opens (`spoac/<group>/<role>`).
    const TRANSPORT: spoac_ipc_schema::Role;
    /// What the command line says.
    type Options;
    /// What a finished run reports.
    type Summary: Display;
    /// Why the role could not start or stopped on an error.
    type Error: std::error::Error + Send + Sync + 'static;

    /// Opens the role's ports on `transport` and gets ready to serve.
    fn open(options: Self::Options, transport: &Transport) -> Result<Self, Self::Error>;

    /// The ready line after `<name> ready: ` (`group g1, scenario make-drink`).
    fn ready_detail(&self) -> String;

    /// Serves until `stop` is set (or the role's own end, e.g. a tick limit).
    fn serve(self, stop: &AtomicBool) -> Result<Self::Summary, Self::Error>;
}

/// A role process could not start, or stopped on an error.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RunError<E: std::error::Error + 'static> {
    /// The stop signals could not be installed.
    #[error("{role}: cannot install the SIGINT/SIGTERM/SIGUSR1 handlers")]
    Signals {
        /// The role.
        role: &'static str,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// The iceoryx2 node could not be created.
    #[error("{role}: cannot open its node in group {group:?}")]
    Transport {
        /// The role.
        role: &'static str,
        /// The group.
        group: String,
        /// What iceoryx2 said.
        #[source]
        source: TransportError,
    },
    /// The role could not open its ports or load what it serves.
    #[error("{role}: cannot start")]
    Open {
        /// The role.
        role: &'static str,
        /// Why.
        #[source]
        source: E,
    },
    /// The ready line could not be written.
    #[error("{role}: cannot print its ready line")]
    Announce {
        /// The role.
        role: &'static str,
        /// The write error.
        #[source]
        source: std::io::Error,
    },
    /// Serving failed.
    #[error("{role}: stopped on an error")]
    Serve {
        /// The role.
        role: &'static str,
        /// Why.
        #[source]
        source: E,
    },
}

impl<E: std::error::Error + 'static> RunError<E> {
    /// The role's own error, if that is what stopped it.
    pub fn role_error(&self) -> Option<&E> {
        match self {
            RunError::Open { source, .. } | RunError::Serve { source, .. } => Some(source),
            _ => None,
        }
    }
}

/// Runs role `R` as this process's role in `group` until SIGINT/SIGTERM.
pub fn run<R: Role>(group: &str, options: R::Options) -> Result<R::Summary, RunError<R::Error>> {
    shutdown::install().map_err(|source| RunError::Signals { role: R::NAME, source })?;
    let transport = Transport::open(group, R::TRANSPORT).map_err(|source| RunError::Transport {
        role: R::NAME,
        group: group.to_owned(),
        source,
    })?;
    let role = R::open(options, &transport).map_err(|source| RunError::Open { role: R::NAME, source })?;
    ready::announce(R::NAME, &role.ready_detail()).map_err(|source| RunError::Announce { role: R::NAME, source })?;
    tracing::info!(group, "{} serving", R::NAME);
    let summary = role.serve(shutdown::flag()).map_err(|source| RunError::Serve { role: R::NAME, source })?;
    tracing::info!(role = R::NAME, "stopped: {summary}");
    Ok(summary)
}
