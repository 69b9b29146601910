//! `spoac link`: one group's services across two hosts, over iceoryx2's own
//! link — `iceoryx2-link` with the tunnel backend (`iceoryx2-link-tunnel`) and
//! its Zenoh carrier (`iceoryx2-integrations-zenoh-link-carrier`). SPOAC writes
//! no network transport of its own.
//!
//! A link runs on each host of the group (`launch/robot.toml`,
//! `launch/offboard.toml`). Each exports its host's publishers of the services
//! it is allowed to carry and mirrors the other host's, so that a planner on
//! one host reads the snapshots of an executive on the other through its usual
//! `cea/snapshot` subscriber:
//!
//! * **Only an allowlist crosses**: [`CROSS_HOST_PATHS`] by default, or the
//!   subset `--services` names. Each is a publish-subscribe service and its wake
//!   event of the same name; request-response is not carried by the tunnel, so
//!   the planner's LTM queries go to a replica on its own host.
//! * **SPOAC's settings, not the tunnel's**: a service the tunnel finds only on
//!   the other host it would create here with iceoryx2's defaults, which the
//!   group's processes (history, buffers, nodes) could not open. The link opens
//!   every allowed service itself first with the group's settings
//!   ([`Transport::hold`]), so on both hosts it is a local service the tunnel
//!   exports, with the same types, and the samples meet.
//! * **Woken, not polling**: the link waits on the wake events of its services
//!   (a local publisher sent), on the tunnel's own listener (the peer sent), and
//!   every `--poll` for discovery.
//! * **Another schema version is refused, and named**: payload type names carry
//!   the schema version, and the tunnel keys each service's channel by its
//!   types, so no sample of a service the other host offers with another
//!   payload type is exchanged. The tunnel only says so in iceoryx2's own log;
//!   the link reads the other host's offers itself (a second carrier on its
//!   Zenoh session, which announces nothing) and names each disputed service
//!   with both types: its log, `link/status` (`spoac status`) and its summary.

pub mod bench;
mod endpoint;
pub mod first_oac;
pub mod netns;
pub mod split;

use core::sync::atomic::{AtomicBool, Ordering};
use core::time::Duration;
use std::path::PathBuf;
use std::time::Instant;

use iceoryx2::identifiers::UniqueNodeId;
use iceoryx2::node::NodeBuilder;
use iceoryx2::port::listener::Listener;
use iceoryx2::prelude::{CallbackProgression, NodeName, SignalHandlingMode, WaitSetBuilder};
use iceoryx2::prelude::{PayloadHeader as _, ZeroCopySend};
use iceoryx2::service::ipc;
use iceoryx2::service::service_hash::ServiceHash;
use iceoryx2_integrations_zenoh_link_carrier::ZenohCarrier;
use iceoryx2_link::Link;
use iceoryx2_link_backend::WakeService;
use iceoryx2_link_backend::service_description::ServiceTypes;
use iceoryx2_link_carrier::Carrier as _;
use iceoryx2_link_tunnel::Tunnel;
use spoac_ipc_schema::services::{self, CROSS_HOST_PATHS};
use spoac_ipc_schema::{
    Held, LINK_MAX_SERVICES, LinkService, LinkStatus, Name, PayloadType, TopicPublisher, TopicSubscriber, Transport,
    TransportError, monotonic_ns,
};
use spoac_roles::Role;

pub use endpoint::{Endpoint, EndpointError, Locator};

/// How often the link says on `link/status` how it is.
pub const STATUS_PERIOD: Duration = Duration::from_secs(1);

/// How often the link looks for services that came or went, by default.
pub const DEFAULT_POLL: Duration = Duration::from_millis(100);

/// What `spoac link` was asked to do.
#[derive(Debug, Clone)]
pub struct LinkOptions {
    /// Listen for, or connect to, the other host.
    pub endpoint: Endpoint,
    /// The service paths to carry (each in [`CROSS_HOST_PATHS`]).
    pub services: Vec<&'static str>,
    /// Discovery period (and the longest sleep).
    pub poll: Duration,
    /// A Zenoh configuration file to start from (the endpoint and the mode are
    /// set over it); `None` = Zenoh's defaults.
    pub zenoh_config: Option<PathBuf>,
}

/// The services `names` asks for: each a path of [`CROSS_HOST_PATHS`]; an
/// empty list means all of them.
pub fn allowed_services(names: &[String]) -> Result<Vec<&'static str>, LinkError> {
    if names.is_empty() {
        return Ok(CROSS_HOST_PATHS.to_vec());
    }
    let mut chosen = Vec::with_capacity(names.len());
    for name in names {
        let Some(path) = CROSS_HOST_PATHS.iter().find(|p| **p == name.as_str()) else {
            let why = if services::ALL_PATHS.contains(&name.as_str()) {
                "is not one a link carries (request-response, or it belongs to one host)"
            } else {
                "is not a service of a SPOAC group"
            };
            return Err(LinkError::Service { name: name.clone(), why, allowed: CROSS_HOST_PATHS.join(", ") });
        };
        if !chosen.contains(path) {
            chosen.push(*path);
        }
    }
    Ok(chosen)
}

/// The link could not start, or its waitset failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LinkError {
    /// A `--services` entry the link cannot carry.
    #[error("--services: {name:?} {why}; a link carries {allowed}")]
    Service {
        /// The name given.
        name: String,
        /// Why not.
        why: &'static str,
        /// What it can carry.
        allowed: String,
    },
    /// Opening a service or the link's node failed.
    #[error(transparent)]
    Transport(#[from] TransportError),
    /// The Zenoh configuration could not be read or set.
    #[error("the Zenoh configuration: {0}")]
    ZenohConfig(String),
    /// The Zenoh session could not be opened (a listen address in use or not
    /// on this host).
    #[error("cannot open the Zenoh session {endpoint}: {message}")]
    Session {
        /// Where.
        endpoint: Endpoint,
        /// What Zenoh said.
        message: String,
    },
    /// The tunnel's carrier could not be created on the session.
    #[error("cannot create the tunnel's Zenoh carrier: {0}")]
    Carrier(String),
    /// The link's own iceoryx2 node.
    #[error("cannot create the link's node: {0}")]
    Node(String),
    /// Its waitset.
    #[error("the link's waitset: {0}")]
    WaitSet(String),
}

/// What a link did.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct LinkSummary {
    /// Wake-ups that moved what was pending.
    pub propagations: u64,
    /// Discovery rounds.
    pub discoveries: u64,
    /// Rounds in which discovery or propagation reported an error.
    pub errors: u64,
    /// Services (of the allowlist) bridged to the peer at the end.
    pub bridged: usize,
    /// Times the peer came (a Zenoh session to it opened).
    pub peer_connections: u64,
    /// `link/status` samples published.
    pub status_sent: u64,
    /// Services the other host offered with another payload type (another
    /// schema version) at the end.
    pub disputed: Vec<String>,
}

impl core::fmt::Display for LinkSummary {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(
            f,
            "{} propagations, {} discoveries, {} rounds with errors, {} services bridged, the peer came {} time(s)",
            self.propagations, self.discoveries, self.errors, self.bridged, self.peer_connections
        )?;
        if !self.disputed.is_empty() {
            write!(f, "; refused for another schema version: {}", self.disputed.join(", "))?;
        }
        Ok(())
    }
}

type ZenohLink = Link<ipc::Service, Tunnel<ZenohCarrier>>;

/// The `spoac link` process.
pub struct LinkRole {
    link: ZenohLink,
    session: zenoh::Session,
    /// A carrier on the same session that only reads the other host's offers
    /// (it announces nothing, and skips its own session's).
    observer: ZenohCarrier,
    /// The allowed services, kept open with the group's settings, and watched.
    carried: Vec<Carried>,
    /// `link/status`, once a second.
    status: TopicPublisher<LinkStatus>,
    /// What wakes the link (taken by `serve`).
    wakes: Option<Wakes>,
    endpoint: Endpoint,
    group: String,
    poll: Duration,
    summary: LinkSummary,
    peers: usize,
}

impl core::fmt::Debug for LinkRole {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("LinkRole")
            .field("group", &self.group)
            .field("endpoint", &self.endpoint)
            .field("services", &self.carried.iter().map(|c| c.held.service()).collect::<Vec<_>>())
            .finish_non_exhaustive()
    }
}

/// The listeners the link waits on.
struct Wakes {
    /// The allowed services' wake events: a local publisher sent.
    services: Vec<Listener<ipc::Service>>,
    /// The tunnel's own wake: the peer sent.
    tunnel: Listener<WakeService>,
}

impl Wakes {
    /// Reads every pending notification, so that the next wait sleeps.
    fn drain(&self) {
        let _ = self.tunnel.try_wait(|_| {});
        for wake in &self.services {
            let _ = wake.try_wait(|_| {});
        }
    }
}

/// Counts a carried service's samples by where they come from.
trait Watch {
    /// Takes every pending sample: (from this host's publishers, from the
    /// tunnel's, i.e. the other host's).
    fn take(&self, tunnel: &UniqueNodeId) -> (u64, u64);
}

impl<T: core::fmt::Debug + ZeroCopySend + 'static> Watch for TopicSubscriber<T> {
    fn take(&self, tunnel: &UniqueNodeId) -> (u64, u64) {
        let (mut local, mut remote) = (0, 0);
        while let Ok(Some(sample)) = self.receive() {
            if sample.header().node_id() == *tunnel {
                remote += 1;
            } else {
                local += 1;
            }
        }
        (local, remote)
    }
}

/// A carried service: held open with the group's settings, and watched.
struct Carried {
    held: Held,
    watch: Box<dyn Watch>,
    status: LinkService,
}

/// Opens `path` (one of [`CROSS_HOST_PATHS`]) with its type and the group's settings.
fn hold(transport: &Transport, path: &'static str) -> Result<Carried, LinkError> {
    use services::*;
    fn both<T: core::fmt::Debug + ZeroCopySend + 'static>(
        transport: &Transport,
        topic: &services::Topic<T>,
    ) -> Result<(Held, Box<dyn Watch>), TransportError> {
        Ok((transport.hold(topic)?, Box::new(transport.subscriber(topic)?)))
    }
    let (held, watch) = match path {
        p if p == CEA_SNAPSHOT.path => both(transport, &CEA_SNAPSHOT),
        p if p == CEA_EVENTS.path => both(transport, &CEA_EVENTS),
        p if p == CEA_COMMANDS.path => both(transport, &CEA_COMMANDS),
        p if p == CEA_STATS.path => both(transport, &CEA_STATS),
        p if p == CEA_STATE.path => both(transport, &CEA_STATE),
        p if p == PLAN_COMMANDS.path => both(transport, &PLAN_COMMANDS),
        p if p == PLAN_EVENTS.path => both(transport, &PLAN_EVENTS),
        p if p == PLAN_ALIVE.path => both(transport, &PLAN_ALIVE),
        p if p == LTM_ABOUT.path => both(transport, &LTM_ABOUT),
        other => unreachable!("{other} is checked against CROSS_HOST_PATHS by allowed_services"),
    }?;
    let name = Name::new(path).map_err(|_| LinkError::Node(format!("service path {path:?} too long")))?;
    Ok(Carried { held, watch, status: LinkService::new(name) })
}

/// The prefix of the Zenoh key each carried service's frames cross on
/// (`iox2/v1/channel/<service hash>/<types' fingerprint>`), as the Zenoh
/// carrier 0.10 names them; [`zenoh_config`] sets their QoS by it.
const CHANNEL_KEY_PREFIX: &str = "iox2/v1/channel";

/// How each carried service's frames are sent: the snapshot at the lowest
/// data priority and dropped when Zenoh's queue is full (the next one, 33 ms
/// later, says everything it said); every other service (events, commands,
/// the heartbeat) ahead of it and never dropped. Zenoh's default puts them
/// all in one queue of two 64 KiB batches, which a 178 KiB snapshot fills,
/// and drops what waits more than 1 ms: an `actionFinished` lost so left a
/// remote planner waiting for it forever (the two-host test on a loaded
/// machine).
fn channel_qos(carried: &[Carried]) -> String {
    let hashes: Vec<(bool, String)> = carried
        .iter()
        .flat_map(|c| {
            let snapshot = c.status.path.as_str() == services::CEA_SNAPSHOT.path;
            c.held.hashes().map(|hash| (snapshot, hash.as_str().to_owned()))
        })
        .collect();
    qos_of_hashes(&hashes)
}

/// [`channel_qos`] of services named by their hashes, each marked whether it
/// is the snapshot (or its wake event).
fn qos_of_hashes(hashes: &[(bool, String)]) -> String {
    let keys = |snapshot: bool| {
        let keys: Vec<String> = hashes
            .iter()
            .filter(|(is_snapshot, _)| *is_snapshot == snapshot)
            .map(|(_, hash)| format!("\"{CHANNEL_KEY_PREFIX}/{hash}/*\""))
            .collect();
        keys.join(", ")
    };
    let mut entries = Vec::new();
    for (snapshot, qos) in [
        (true, r#"{ congestion_control: "drop", priority: "data_low" }"#),
        (false, r#"{ congestion_control: "block", priority: "data" }"#),
    ] {
        let keys = keys(snapshot);
        if !keys.is_empty() {
            entries.push(format!("{{ key_exprs: [{keys}], config: {qos} }}"));
        }
    }
    format!("[{}]", entries.join(", "))
}

/// Zenoh's configuration for `endpoint`: a peer that listens or connects
/// there and nowhere else, without multicast scouting (the other host is
/// named, not discovered), with [`channel_qos`] for the carried services.
fn zenoh_config(options: &LinkOptions, carried: &[Carried]) -> Result<zenoh::Config, LinkError> {
    let mut config = match &options.zenoh_config {
        Some(path) => zenoh::Config::from_file(path)
            .map_err(|e| LinkError::ZenohConfig(format!("cannot read {}: {e}", path.display())))?,
        None => zenoh::Config::default(),
    };
    let json = |locator: &Locator| format!("[\"{locator}\"]");
    let (listen, connect) = match &options.endpoint {
        Endpoint::Listen(locator) => (json(locator), "[]".to_owned()),
        Endpoint::Connect(locator) => ("[]".to_owned(), json(locator)),
    };
    for (key, value) in [
        ("mode", "\"peer\"".to_owned()),
        ("scouting/multicast/enabled", "false".to_owned()),
        ("listen/endpoints", listen),
        ("connect/endpoints", connect),
        ("qos/publication", channel_qos(carried)),
    ] {
        config.insert_json5(key, &value).map_err(|e| LinkError::ZenohConfig(format!("{key} = {value}: {e}")))?;
    }
    Ok(config)
}

impl Role for LinkRole {
    const NAME: &'static str = "link";
    const TRANSPORT: spoac_ipc_schema::Role = spoac_ipc_schema::Role::Link;
    type Options = LinkOptions;
    type Summary = LinkSummary;
    type Error = LinkError;

    fn open(options: LinkOptions, transport: &Transport) -> Result<LinkRole, LinkError> {
        let group = transport.group().to_owned();
        let carried = options.services.iter().map(|path| hold(transport, path)).collect::<Result<Vec<_>, _>>()?;
        let wakes = carried.iter().map(|c| c.held.wake_listener()).collect::<Result<Vec<_>, _>>()?;
        let names: Vec<String> = carried.iter().map(|c| c.held.service().to_owned()).collect();
        let status = transport.publisher(&services::LINK_STATUS)?;

        let config = zenoh_config(&options, &carried)?;
        let session = zenoh::Wait::wait(zenoh::open(config))
            .map_err(|e| LinkError::Session { endpoint: options.endpoint.clone(), message: e.to_string() })?;
        let carrier = ZenohCarrier::open(session.clone()).map_err(|e| LinkError::Carrier(format!("{e:?}")))?;
        let observer = ZenohCarrier::open(session.clone()).map_err(|e| LinkError::Carrier(format!("{e:?}")))?;
        // The link's own node: the services are held by the transport's, so the
        // tunnel sees them offered by another node and exports them.
        let node_name =
            NodeName::new(&format!("spoac/{group}/link-tunnel")).map_err(|e| LinkError::Node(format!("{e:?}")))?;
        let node = NodeBuilder::new()
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .name(&node_name)
            .create::<ipc::Service>()
            .map_err(|e| LinkError::Node(format!("{e:?}")))?;
        let mut link = Link::new(node, Tunnel::new(carrier, iceoryx2::config::Config::global_config()))
            .with_filter(move |name| names.iter().any(|n| n == name.as_str()));
        let tunnel_wake = link.listener().map_err(|e| LinkError::WaitSet(format!("the tunnel's listener: {e:?}")))?;
        Ok(LinkRole {
            link,
            session,
            observer,
            carried,
            status,
            wakes: Some(Wakes { services: wakes, tunnel: tunnel_wake }),
            endpoint: options.endpoint,
            group,
            poll: options.poll,
            summary: LinkSummary::default(),
            peers: 0,
        })
    }

    fn ready_detail(&self) -> String {
        let services: Vec<&str> = self.carried.iter().map(|c| c.status.path.as_str()).collect();
        format!(
            "group {}, {} (Zenoh peer {}), {} services: {}",
            self.group,
            self.endpoint,
            self.session.zid(),
            services.len(),
            services.join(", ")
        )
    }

    fn serve(mut self, stop: &AtomicBool) -> Result<LinkSummary, LinkError> {
        let waitset = WaitSetBuilder::new()
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(|e| LinkError::WaitSet(format!("{e:?}")))?;
        let attach_error = |e| LinkError::WaitSet(format!("attaching a listener: {e:?}"));
        let wakes = self.wakes.take().ok_or_else(|| LinkError::WaitSet("served twice".to_owned()))?;
        let mut guards = Vec::with_capacity(wakes.services.len() + 1);
        guards.push(waitset.attach_notification(&wakes.tunnel).map_err(attach_error)?);
        for wake in &wakes.services {
            guards.push(waitset.attach_notification(wake).map_err(attach_error)?);
        }
        let mut next_discovery = Instant::now();
        let mut next_status = Instant::now();
        while !stop.load(Ordering::SeqCst) {
            wakes.drain();
            if Instant::now() >= next_discovery {
                self.discover();
                next_discovery = Instant::now() + self.poll;
            }
            if let Err(e) = self.link.propagate() {
                self.summary.errors += 1;
                tracing::debug!("link: propagation: {e}");
            }
            self.summary.propagations += 1;
            self.watch();
            if Instant::now() >= next_status {
                self.publish_status();
                next_status = Instant::now() + STATUS_PERIOD;
            }
            let left = next_discovery.saturating_duration_since(Instant::now());
            waitset
                .wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, left)
                .map_err(|e| LinkError::WaitSet(format!("{e:?}")))?;
        }
        drop(guards);
        self.summary.bridged = self.bridged();
        self.summary.disputed =
            self.carried.iter().filter(|c| c.status.disputed != 0).map(|c| c.status.path.as_str().to_owned()).collect();
        Ok(self.summary)
    }
}

impl LinkRole {
    /// One discovery round, and what changed about the peer.
    fn discover(&mut self) {
        self.summary.discoveries += 1;
        if let Err(e) = self.link.discover() {
            self.summary.errors += 1;
            tracing::warn!("link: discovery: {e}");
        }
        let peers = zenoh::Wait::wait(self.session.info().peers_zid()).count();
        if peers > self.peers {
            self.summary.peer_connections += 1;
            tracing::info!("link: the other host is connected ({})", self.endpoint);
        } else if peers < self.peers {
            tracing::warn!("link: the other host is gone ({}); retrying", self.endpoint);
        }
        self.peers = peers;
        self.check_types();
    }

    /// Compares the payload type of each carried service with the one the
    /// other host offers it with, and names the ones that differ.
    fn check_types(&mut self) {
        let mut offered: Vec<(String, PayloadType)> = Vec::new();
        let listed = self.observer.offers(&mut |offer| {
            if let ServiceTypes::PublishSubscribe(types) = &offer.descriptor.types {
                let payload = &types.payload;
                offered.push((
                    offer.descriptor.name.as_str().to_owned(),
                    PayloadType { name: payload.type_name.clone(), size: payload.size, alignment: payload.alignment },
                ));
            }
        });
        if let Err(e) = listed {
            tracing::debug!("link: listing the other host's offers: {e:?}");
            return;
        }
        for carried in &mut self.carried {
            let ours = carried.held.payload();
            let theirs = offered.iter().find(|(name, t)| name == carried.held.service() && t != ours);
            let was = carried.status.disputed != 0;
            match (theirs, was) {
                (Some((_, theirs)), false) => tracing::warn!(
                    "link: {} is refused: the other host offers it as {theirs}, this host as {ours} \
                     (another schema version); no sample of it crosses",
                    carried.status.path
                ),
                (None, true) => tracing::warn!("link: {} is no longer disputed", carried.status.path),
                _ => {}
            }
            carried.status.disputed = u32::from(theirs.is_some());
        }
    }

    /// Allowed services bridged to the other host now.
    fn bridged(&self) -> usize {
        self.carried.iter().filter(|c| self.is_bridged(c)).count()
    }

    fn is_bridged(&self, carried: &Carried) -> bool {
        let bridged = |hash: &ServiceHash| self.link.bridges().contains(hash);
        carried.held.hashes().iter().all(bridged)
    }

    /// Counts what came on each carried service since the last look.
    fn watch(&mut self) {
        let tunnel = *self.link.node().id();
        let now = monotonic_ns();
        for carried in &mut self.carried {
            let (local, remote) = carried.watch.take(&tunnel);
            carried.status.local_samples += local;
            carried.status.remote_samples += remote;
            if remote > 0 {
                carried.status.newest_remote_ns = now;
            }
        }
    }

    /// Publishes `link/status`.
    fn publish_status(&mut self) {
        let mut services = [LinkService::new(Name::default()); LINK_MAX_SERVICES];
        let bridged: Vec<bool> = self.carried.iter().map(|c| self.is_bridged(c)).collect();
        for ((slot, carried), bridged) in services.iter_mut().zip(&self.carried).zip(bridged) {
            *slot = carried.status;
            slot.bridged = u32::from(bridged);
        }
        self.summary.status_sent += 1;
        let status = LinkStatus {
            sequence: self.summary.status_sent,
            timestamp_ns: monotonic_ns(),
            peers: u32::try_from(self.peers).unwrap_or(u32::MAX),
            count: self.carried.len().min(LINK_MAX_SERVICES) as u32,
            services,
        };
        if let Err(e) = self.status.publish(status) {
            tracing::warn!("link: link/status: {e}");
        }
    }
}

#[cfg(test)]
mod tests {
    use zenoh::Wait as _;
    use zenoh::qos::{CongestionControl, Priority};

    use super::*;

    /// The overwrite reaches a publisher declared on a channel key as the
    /// carrier forms it (`iox2/v1/channel/<hash>/<fingerprint>`), in a Zenoh
    /// session of its own that listens and connects nowhere.
    #[test]
    fn snapshots_may_drop_and_everything_else_is_sent_ahead_and_never_dropped() {
        let qos = qos_of_hashes(&[(true, "snapshothash".into()), (false, "eventshash".into())]);
        let mut config = zenoh::Config::default();
        for (key, value) in [
            ("mode", "\"peer\"".to_owned()),
            ("scouting/multicast/enabled", "false".to_owned()),
            ("listen/endpoints", "[]".to_owned()),
            ("connect/endpoints", "[]".to_owned()),
            ("qos/publication", qos),
        ] {
            config.insert_json5(key, &value).unwrap_or_else(|e| panic!("{key} = {value}: {e}"));
        }
        let session = zenoh::open(config).wait().expect("a local Zenoh session");
        let declare = |key: &str| session.declare_publisher(key.to_owned()).wait().expect("a publisher");
        let snapshot = declare(&format!("{CHANNEL_KEY_PREFIX}/snapshothash/fingerprint1"));
        let events = declare(&format!("{CHANNEL_KEY_PREFIX}/eventshash/fingerprint2"));
        let other = declare(&format!("{CHANNEL_KEY_PREFIX}/unknownhash/fingerprint3"));
        assert_eq!((snapshot.congestion_control(), snapshot.priority()), (CongestionControl::Drop, Priority::DataLow));
        assert_eq!((events.congestion_control(), events.priority()), (CongestionControl::Block, Priority::Data));
        assert_eq!(other.congestion_control(), CongestionControl::Drop, "Zenoh's default, for a service not carried");
    }
}
