//! A thin layer over iceoryx2 0.10 that opens SPOAC ports by role.
//!
//! [`Transport::open`] creates the process's node (`spoac/<group>/<role>`), removes
//! the stale resources of dead nodes first (a crashed peer must not block a
//! restart), and hands out typed ports for the services of [`crate::services`].
//! Opening a service whose payload type name differs (another schema version)
//! fails with [`TransportError::SchemaMismatch`] naming the service and both
//! versions.
//!
//! Port operations on the hot path (`loan`, `send`, `receive`, `notify`) return
//! [`PortError`], which is `Copy` and never allocates. Everything that allocates
//! (node and port creation, error messages) happens before a loop starts.

use core::fmt::{self, Debug};
use core::mem::MaybeUninit;
use core::time::Duration;

use iceoryx2::active_request::ActiveRequest;
use iceoryx2::pending_response::PendingResponse;
use iceoryx2::port::client::Client;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::server::Server;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::response::Response;
use iceoryx2::sample::Sample;
use iceoryx2::service::static_config::message_type_details::TypeVariant;
use iceoryx2_bb_container::string::String as _;

use crate::services::{MAX_NODES_PER_SERVICE, Rpc, Topic, service_name};

/// The iceoryx2 service variant SPOAC uses between processes.
pub type Ipc = ipc::Service;
/// The thread-safe variant of [`Ipc`] (the same services; its ports lock, and
/// its loaned samples may move between threads): only for
/// [`Transport::loaning_publisher`].
pub type IpcThreadsafe = ipc_threadsafe::Service;

/// A request a server received and has not answered yet (no user header).
pub type Request<Req, Resp> = ActiveRequest<Ipc, Req, (), Resp, ()>;
/// A request a client sent, waiting for its response (no user header).
pub type Pending<Req, Resp> = PendingResponse<Ipc, Req, (), Resp, ()>;
type PubSubFactory<T> = iceoryx2::service::port_factory::publish_subscribe::PortFactory<Ipc, T, ()>;
type RpcFactory<Req, Resp> = iceoryx2::service::port_factory::request_response::PortFactory<Ipc, Req, (), Resp, ()>;
type ByteRpcFactory = RpcFactory<[u8], [u8]>;
/// A byte request a server received (postcard documents).
pub type ByteRequest = Request<[u8], [u8]>;
/// A service's full name, its iceoryx2 name and the opened factory.
type Opened<F> = (String, ServiceName, F);

/// Longest process-group name.
pub const GROUP_NAME_CAPACITY: usize = 32;

/// Which process opens the transport; names the node.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Role {
    /// The Central Executive Agent.
    Executive,
    /// The planner and plan execution monitor.
    Planner,
    /// Long-term memory.
    Ltm,
    /// The simulated robot.
    Sim,
    /// A command-line tool (`spoac goal`, `spoac status`).
    Cli,
    /// The terminal monitor.
    Monitor,
    /// A benchmark or test process.
    Bench,
    /// The recorder (`spoac record`): subscribes to every service, writes MCAP.
    Recorder,
    /// The live Foxglove view (`spoac view`).
    Viewer,
    /// `spoac replay`: publishes a recording into a group.
    Replay,
    /// The supervisor of a group (`spoac up`, `spoac soak`), on virtual time.
    Supervisor,
    /// The link to the group's other host (`spoac link`).
    Link,
}

impl Role {
    /// Lower-case name (`executive`).
    pub const fn as_str(self) -> &'static str {
        match self {
            Role::Executive => "executive",
            Role::Planner => "planner",
            Role::Ltm => "ltm",
            Role::Sim => "sim",
            Role::Cli => "cli",
            Role::Monitor => "monitor",
            Role::Bench => "bench",
            Role::Recorder => "record",
            Role::Viewer => "view",
            Role::Replay => "replay",
            Role::Supervisor => "supervisor",
            Role::Link => "link",
        }
    }
}

impl fmt::Display for Role {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Opening the transport or one of its ports failed. Cold path: may allocate.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TransportError {
    /// The group name is empty, too long or has characters other than
    /// `[A-Za-z0-9_-]`.
    #[error("invalid process-group name {group:?}: {reason}")]
    InvalidGroup {
        /// The rejected name.
        group: String,
        /// What is wrong with it.
        reason: &'static str,
    },
    /// iceoryx2 could not create the node.
    #[error("cannot create the iceoryx2 node for role {role} in group {group}: {message}")]
    Node {
        /// Role.
        role: Role,
        /// Group.
        group: String,
        /// iceoryx2's error.
        message: String,
    },
    /// The service exists with a payload type of another schema version.
    #[error(
        "service {service} carries {found} but this process was built for {expected}: \
         every process of the group must be built from the same SPOAC schema"
    )]
    SchemaMismatch {
        /// Full service name.
        service: String,
        /// The type name this process uses (`spoac.v1.StmSnapshot`).
        expected: String,
        /// The type name the existing service uses.
        found: String,
    },
    /// Opening or creating the service failed for another reason.
    #[error("cannot open service {service}: {message}")]
    Open {
        /// Full service name.
        service: String,
        /// iceoryx2's error.
        message: String,
    },
    /// Creating a port on an open service failed (e.g. too many publishers).
    #[error("cannot create a {port} on service {service}: {message}")]
    Port {
        /// Full service name.
        service: String,
        /// "publisher", "subscriber", "server", …
        port: &'static str,
        /// iceoryx2's error.
        message: String,
    },
}

/// A hot-path port operation failed. `Copy`, never allocates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum PortError {
    /// No sample or request could be loaned (all in flight).
    #[error("loan failed: {0:?}")]
    Loan(iceoryx2::port::LoanError),
    /// A sample or response could not be delivered.
    #[error("send failed: {0:?}")]
    Send(iceoryx2::port::SendError),
    /// A request could not be sent.
    #[error("request send failed: {0:?}")]
    RequestSend(iceoryx2::port::client::RequestSendError),
    /// Receiving failed.
    #[error("receive failed: {0:?}")]
    Receive(iceoryx2::port::ReceiveError),
    /// The wake-up notification failed.
    #[error("notify failed: {0:?}")]
    Notify(iceoryx2::port::notifier::NotifierNotifyError),
    /// Waiting for a wake-up failed (e.g. interrupted by a signal).
    #[error("wait failed: {0:?}")]
    Wait(iceoryx2::port::listener::ListenerWaitError),
    /// Connecting to new peers failed.
    #[error("connection update failed: {0:?}")]
    Connection(iceoryx2::port::update_connections::ConnectionFailure),
}

/// What [`Transport::open`] found and removed of dead nodes.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct CleanupReport {
    /// Dead nodes whose resources were removed.
    pub cleaned: u64,
    /// Dead nodes that could not be cleaned (permissions, busy).
    pub failed: u64,
}

/// Removes the stale resources of every dead node on this host now, without a
/// node of one's own (what [`Transport::cleanup_dead_nodes`] does). Cold path.
pub fn cleanup_dead_nodes() -> CleanupReport {
    let mut report = CleanupReport::default();
    let _ = Node::<Ipc>::list(Config::global_config(), |state| {
        if let NodeState::Dead(dead) = state {
            match dead.blocking_remove_stale_resources(Duration::ZERO) {
                Ok(_) => report.cleaned += 1,
                Err(_) => report.failed += 1,
            }
        }
        CallbackProgression::Continue
    });
    report
}

/// The node `spoac/<group>/<role>` of service variant `S`.
fn node_of<S: iceoryx2::service::Service>(group: &str, role: Role) -> Result<Node<S>, TransportError> {
    let node_error = |message: String| TransportError::Node { role, group: group.to_owned(), message };
    let node_name = NodeName::new(&format!("spoac/{group}/{role}")).map_err(|e| node_error(format!("{e:?}")))?;
    NodeBuilder::new()
        // The launcher and the processes handle SIGINT/SIGTERM themselves.
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .name(&node_name)
        .create::<S>()
        .map_err(|e| node_error(format!("{e:?}")))
}

/// Checks a process-group name.
pub fn validate_group(group: &str) -> Result<(), TransportError> {
    let reason = if group.is_empty() {
        Some("it is empty")
    } else if group.len() > GROUP_NAME_CAPACITY {
        Some("it is longer than 32 bytes")
    } else if !group.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'-' || b == b'_') {
        Some("only letters, digits, '-' and '_' are allowed")
    } else {
        None
    };
    match reason {
        Some(reason) => Err(TransportError::InvalidGroup { group: group.to_owned(), reason }),
        None => Ok(()),
    }
}

/// A service kept open by [`Transport::hold`].
pub struct Held {
    service: String,
    payload: PayloadType,
    pubsub_hash: iceoryx2::service::service_hash::ServiceHash,
    _pubsub: Box<dyn core::any::Any>,
    wake: iceoryx2::service::port_factory::event::PortFactory<Ipc>,
}

/// A payload type as iceoryx2 describes it in a service's static
/// configuration: its name (which carries SPOAC's schema version), size and
/// alignment. Two hosts exchange a service's samples only when these agree.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PayloadType {
    /// `spoac.v1.CeaEvent`.
    pub name: String,
    /// Bytes.
    pub size: usize,
    /// Bytes.
    pub alignment: usize,
}

impl core::fmt::Display for PayloadType {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "{} ({} bytes, aligned to {})", self.name, self.size, self.alignment)
    }
}

impl Held {
    /// The full service name.
    pub fn service(&self) -> &str {
        &self.service
    }

    /// The payload type the service carries on this host.
    pub fn payload(&self) -> &PayloadType {
        &self.payload
    }

    /// The iceoryx2 hashes of the publish-subscribe service and of its wake event.
    pub fn hashes(&self) -> [iceoryx2::service::service_hash::ServiceHash; 2] {
        use iceoryx2::service::port_factory::PortFactory as _;
        [self.pubsub_hash, *self.wake.service_hash()]
    }

    /// A listener on the service's wake event: notified whenever a publisher
    /// of the group sends on it.
    pub fn wake_listener(&self) -> Result<Listener<Ipc>, TransportError> {
        self.wake.listener_builder().create().map_err(|e| TransportError::Open {
            service: format!("{} (wake listener)", self.service),
            message: format!("{e:?}"),
        })
    }
}

impl Debug for Held {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Held").field("service", &self.service).finish_non_exhaustive()
    }
}

/// One process's connection to its group: an iceoryx2 node and typed port factories.
pub struct Transport {
    node: Node<Ipc>,
    /// A node of the thread-safe variant, made on the first [`Transport::loaning_publisher`].
    threadsafe_node: std::cell::OnceCell<Node<IpcThreadsafe>>,
    group: String,
    role: Role,
    cleanup: CleanupReport,
}

impl Debug for Transport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Transport").field("group", &self.group).field("role", &self.role).finish()
    }
}

impl Transport {
    /// Creates the node `spoac/<group>/<role>` and removes the resources of dead nodes.
    pub fn open(group: &str, role: Role) -> Result<Transport, TransportError> {
        validate_group(group)?;
        let node = node_of::<Ipc>(group, role)?;
        let state = node.try_cleanup_dead_nodes();
        let cleanup = CleanupReport { cleaned: state.cleanups, failed: state.failed_cleanups };
        Ok(Transport { node, threadsafe_node: std::cell::OnceCell::new(), group: group.to_owned(), role, cleanup })
    }

    /// The group.
    pub fn group(&self) -> &str {
        &self.group
    }

    /// The role.
    pub fn role(&self) -> Role {
        self.role
    }

    /// What was cleaned of dead nodes when the transport opened.
    pub fn cleanup_report(&self) -> CleanupReport {
        self.cleanup
    }

    /// Removes the stale resources of dead nodes now (e.g. after a peer crashed).
    pub fn cleanup_dead_nodes(&self) -> CleanupReport {
        let state = self.node.try_cleanup_dead_nodes();
        CleanupReport { cleaned: state.cleanups, failed: state.failed_cleanups }
    }

    /// The underlying iceoryx2 node (for waitsets and tools).
    pub fn node(&self) -> &Node<Ipc> {
        &self.node
    }

    /// Opens `topic` and its wake event service with the group's QoS, without a
    /// port, and keeps them open while the [`Held`] lives: how a link makes sure
    /// that a service it mirrors from another host has SPOAC's settings (a
    /// mirror it created itself would have iceoryx2's defaults, which the
    /// group's processes could not open).
    pub fn hold<T: Debug + ZeroCopySend + 'static>(&self, topic: &Topic<T>) -> Result<Held, TransportError> {
        use iceoryx2::service::port_factory::PortFactory as _;
        let (full, name, factory) = self.pubsub(topic)?;
        let wake = self.wake_service(&full, &name)?;
        let details = &factory.static_config().message_type_details().payload;
        let payload = PayloadType {
            name: details.type_name().as_str().to_owned(),
            size: details.size(),
            alignment: details.alignment(),
        };
        Ok(Held { service: full, payload, pubsub_hash: *factory.service_hash(), _pubsub: Box::new(factory), wake })
    }

    fn name(&self, path: &str) -> Result<(String, ServiceName), TransportError> {
        let full = service_name(&self.group, path);
        let name = ServiceName::new(&full)
            .map_err(|e| TransportError::Open { service: full.clone(), message: format!("invalid name: {e:?}") })?;
        Ok((full, name))
    }

    fn wake_service(
        &self,
        full: &str,
        name: &ServiceName,
    ) -> Result<iceoryx2::service::port_factory::event::PortFactory<Ipc>, TransportError> {
        self.node
            .service_builder(name)
            .event()
            .max_nodes(MAX_NODES_PER_SERVICE)
            .max_notifiers(MAX_NODES_PER_SERVICE)
            .max_listeners(MAX_NODES_PER_SERVICE)
            .open_or_create()
            .map_err(|e| TransportError::Open { service: format!("{full} (wake event)"), message: format!("{e:?}") })
    }

    fn pubsub<T: Debug + ZeroCopySend + 'static>(
        &self,
        topic: &Topic<T>,
    ) -> Result<Opened<PubSubFactory<T>>, TransportError> {
        self.pubsub_on(&self.node, topic)
    }

    /// Opens `topic` through `node`, a node of either service variant (the
    /// variants share their shared-memory layout: it is the same service).
    fn pubsub_on<S: iceoryx2::service::Service, T: Debug + ZeroCopySend + 'static>(
        &self,
        node: &Node<S>,
        topic: &Topic<T>,
    ) -> Result<Opened<iceoryx2::service::port_factory::publish_subscribe::PortFactory<S, T, ()>>, TransportError> {
        let (full, name) = self.name(topic.path)?;
        let result = node
            .service_builder(&name)
            .publish_subscribe::<T>()
            .history_size(topic.history)
            .subscriber_max_buffer_size(topic.subscriber_buffer)
            .max_publishers(topic.max_publishers)
            .max_subscribers(topic.max_subscribers)
            .max_nodes(MAX_NODES_PER_SERVICE)
            .enable_safe_overflow(topic.safe_overflow)
            .open_or_create();
        match result {
            Ok(factory) => Ok((full, name, factory)),
            Err(e) => Err(self.open_error(
                &full,
                &name,
                MessagingPattern::PublishSubscribe,
                type_name_of::<T>(),
                format!("{e:?}"),
            )),
        }
    }

    fn rpc_factory<Req: Debug + ZeroCopySend + 'static, Resp: Debug + ZeroCopySend + 'static>(
        &self,
        rpc: &Rpc<Req, Resp>,
    ) -> Result<Opened<RpcFactory<Req, Resp>>, TransportError> {
        let (full, name) = self.name(rpc.path)?;
        let result = self
            .node
            .service_builder(&name)
            .request_response::<Req, Resp>()
            .max_clients(rpc.max_clients)
            .max_servers(rpc.max_servers)
            .max_active_requests_per_client(rpc.max_active_requests_per_client)
            .max_response_buffer_size(rpc.max_response_buffer)
            .max_nodes(MAX_NODES_PER_SERVICE)
            .open_or_create();
        match result {
            Ok(factory) => Ok((full, name, factory)),
            Err(e) => Err(self.open_error(
                &full,
                &name,
                MessagingPattern::RequestResponse,
                format!("{} -> {}", type_name_of::<Req>(), type_name_of::<Resp>()),
                format!("{e:?}"),
            )),
        }
    }

    fn byte_rpc_factory(&self, rpc: &Rpc<[u8], [u8]>) -> Result<Opened<ByteRpcFactory>, TransportError> {
        let (full, name) = self.name(rpc.path)?;
        let result = self
            .node
            .service_builder(&name)
            .request_response::<[u8], [u8]>()
            .max_clients(rpc.max_clients)
            .max_servers(rpc.max_servers)
            .max_active_requests_per_client(rpc.max_active_requests_per_client)
            .max_response_buffer_size(rpc.max_response_buffer)
            .max_nodes(MAX_NODES_PER_SERVICE)
            .open_or_create();
        match result {
            Ok(factory) => Ok((full, name, factory)),
            Err(e) => Err(self.open_error(
                &full,
                &name,
                MessagingPattern::RequestResponse,
                "[u8] -> [u8]".to_owned(),
                format!("{e:?}"),
            )),
        }
    }

    /// Turns an open failure into [`TransportError::SchemaMismatch`] when the
    /// existing service's payload types differ from ours.
    fn open_error(
        &self,
        full: &str,
        name: &ServiceName,
        pattern: MessagingPattern,
        expected: String,
        message: String,
    ) -> TransportError {
        if message.contains("IncompatibleTypes") {
            let found = Ipc::details(name, self.node.config(), pattern)
                .ok()
                .flatten()
                .map(|details| describe_types(&details.static_details, pattern))
                .unwrap_or_else(|| "an unknown payload type".to_owned());
            return TransportError::SchemaMismatch { service: full.to_owned(), expected, found };
        }
        TransportError::Open { service: full.to_owned(), message }
    }

    /// A publisher on `topic`, with its wake-up notifier.
    pub fn publisher<T: Debug + ZeroCopySend + 'static>(
        &self,
        topic: &Topic<T>,
    ) -> Result<TopicPublisher<T>, TransportError> {
        let (full, name, factory) = self.pubsub(topic)?;
        let port_error = |port, e: String| TransportError::Port { service: full.clone(), port, message: e };
        let publisher = factory.publisher_builder().create().map_err(|e| port_error("publisher", format!("{e:?}")))?;
        let notifier = self
            .wake_service(&full, &name)?
            .notifier_builder()
            .create()
            .map_err(|e| port_error("notifier", format!("{e:?}")))?;
        Ok(TopicPublisher { publisher, notifier, service: full })
    }

    /// A publisher on `topic` whose samples are loaned ahead on one thread
    /// (the I/O thread) and written on another (the executive's loop), so a
    /// payload is written once, straight into shared memory.
    ///
    /// The publisher lives on a second node of this process, of iceoryx2's
    /// thread-safe service variant ([`IpcThreadsafe`]), named like the first:
    /// only that variant's samples may move between threads. At most
    /// `max_loans` samples are loaned at a time.
    pub fn loaning_publisher<T: Debug + ZeroCopySend + 'static>(
        &self,
        topic: &Topic<T>,
        max_loans: usize,
    ) -> Result<LoaningPublisher<T>, TransportError> {
        let node = match self.threadsafe_node.get() {
            Some(node) => node,
            None => {
                let node = node_of::<IpcThreadsafe>(&self.group, self.role)?;
                self.threadsafe_node.get_or_init(|| node)
            }
        };
        let (full, name, factory) = self.pubsub_on(node, topic)?;
        let port_error = |port, e: String| TransportError::Port { service: full.clone(), port, message: e };
        let publisher = factory
            .publisher_builder()
            .max_loaned_samples(max_loans)
            .create()
            .map_err(|e| port_error("publisher", format!("{e:?}")))?;
        let notifier = self
            .wake_service(&full, &name)?
            .notifier_builder()
            .create()
            .map_err(|e| port_error("notifier", format!("{e:?}")))?;
        Ok(LoaningPublisher { publisher, notifier, service: full })
    }

    /// A subscriber on `topic`, with its wake-up listener.
    pub fn subscriber<T: Debug + ZeroCopySend + 'static>(
        &self,
        topic: &Topic<T>,
    ) -> Result<TopicSubscriber<T>, TransportError> {
        let (full, name, factory) = self.pubsub(topic)?;
        let port_error = |port, e: String| TransportError::Port { service: full.clone(), port, message: e };
        let subscriber =
            factory.subscriber_builder().create().map_err(|e| port_error("subscriber", format!("{e:?}")))?;
        let listener = self
            .wake_service(&full, &name)?
            .listener_builder()
            .create()
            .map_err(|e| port_error("listener", format!("{e:?}")))?;
        Ok(TopicSubscriber { subscriber, listener, factory, service: full })
    }

    /// Publishers on `topic` now, without opening a port (0 when the service
    /// cannot be opened). Cold path: for checks of who is in the group.
    pub fn publishers<T: Debug + ZeroCopySend + 'static>(&self, topic: &Topic<T>) -> usize {
        use iceoryx2::service::port_factory::PortFactory as _;
        self.pubsub(topic).map_or(0, |(_, _, factory)| factory.dynamic_config().number_of_publishers())
    }

    /// The server of `rpc`, with the listener that clients wake.
    pub fn server<Req: Debug + ZeroCopySend + 'static, Resp: Debug + ZeroCopySend + 'static>(
        &self,
        rpc: &Rpc<Req, Resp>,
    ) -> Result<RpcServer<Req, Resp>, TransportError> {
        let (full, name, factory) = self.rpc_factory(rpc)?;
        let port_error = |port, e: String| TransportError::Port { service: full.clone(), port, message: e };
        let server = factory.server_builder().create().map_err(|e| port_error("server", format!("{e:?}")))?;
        let listener = self
            .wake_service(&full, &name)?
            .listener_builder()
            .create()
            .map_err(|e| port_error("listener", format!("{e:?}")))?;
        Ok(RpcServer { server, listener, service: full })
    }

    /// A client of `rpc`, with the notifier that wakes the server.
    pub fn client<Req: Debug + ZeroCopySend + 'static, Resp: Debug + ZeroCopySend + 'static>(
        &self,
        rpc: &Rpc<Req, Resp>,
    ) -> Result<RpcClient<Req, Resp>, TransportError> {
        let (full, name, factory) = self.rpc_factory(rpc)?;
        let port_error = |port, e: String| TransportError::Port { service: full.clone(), port, message: e };
        let client = factory.client_builder().create().map_err(|e| port_error("client", format!("{e:?}")))?;
        let notifier = self
            .wake_service(&full, &name)?
            .notifier_builder()
            .create()
            .map_err(|e| port_error("notifier", format!("{e:?}")))?;
        Ok(RpcClient { client, notifier, factory, service: full })
    }

    /// The server of a byte-slice `rpc` (postcard documents), with the listener that clients wake.
    pub fn byte_server(&self, rpc: &Rpc<[u8], [u8]>) -> Result<RpcServer<[u8], [u8]>, TransportError> {
        let (full, name, factory) = self.byte_rpc_factory(rpc)?;
        let port_error = |port, e: String| TransportError::Port { service: full.clone(), port, message: e };
        let server = factory
            .server_builder()
            .initial_max_slice_len(4096)
            .allocation_strategy(AllocationStrategy::PowerOfTwo)
            .create()
            .map_err(|e| port_error("server", format!("{e:?}")))?;
        let listener = self
            .wake_service(&full, &name)?
            .listener_builder()
            .create()
            .map_err(|e| port_error("listener", format!("{e:?}")))?;
        Ok(RpcServer { server, listener, service: full })
    }

    /// A client of a byte-slice `rpc`, with the notifier that wakes the server.
    pub fn byte_client(&self, rpc: &Rpc<[u8], [u8]>) -> Result<RpcClient<[u8], [u8]>, TransportError> {
        let (full, name, factory) = self.byte_rpc_factory(rpc)?;
        let port_error = |port, e: String| TransportError::Port { service: full.clone(), port, message: e };
        let client = factory
            .client_builder()
            .initial_max_slice_len(4096)
            .allocation_strategy(AllocationStrategy::PowerOfTwo)
            .create()
            .map_err(|e| port_error("client", format!("{e:?}")))?;
        let notifier = self
            .wake_service(&full, &name)?
            .notifier_builder()
            .create()
            .map_err(|e| port_error("notifier", format!("{e:?}")))?;
        Ok(RpcClient { client, notifier, factory, service: full })
    }
}

fn type_name_of<T: ZeroCopySend + ?Sized>() -> String {
    // SAFETY: `type_name` is unsafe only because implementors promise its uniqueness.
    unsafe { <T as ZeroCopySend>::type_name() }.to_owned()
}

fn describe_types(config: &iceoryx2::service::static_config::StaticConfig, pattern: MessagingPattern) -> String {
    let slice = |variant: TypeVariant| if matches!(variant, TypeVariant::Dynamic) { "[]" } else { "" };
    match pattern {
        MessagingPattern::PublishSubscribe => {
            let details = &config.publish_subscribe().message_type_details().payload;
            format!("{}{}", details.type_name().as_str(), slice(details.variant()))
        }
        MessagingPattern::RequestResponse => {
            let rr = config.request_response();
            format!(
                "{} -> {}",
                rr.request_message_type_details().payload.type_name().as_str(),
                rr.response_message_type_details().payload.type_name().as_str()
            )
        }
        _ => "another messaging pattern".to_owned(),
    }
}

/// Waits on a wake-up listener; zero means "check only", because iceoryx2's
/// `timed_wait` with a zero timeout blocks indefinitely.
fn wait_listener(listener: &Listener<Ipc>, timeout: Duration) -> Result<bool, PortError> {
    let woken = if timeout.is_zero() { listener.try_wait(|_| {}) } else { listener.timed_wait(|_| {}, timeout) }
        .map_err(PortError::Wait)?;
    Ok(woken > 0)
}

/// A publisher that wakes sleeping subscribers after each send.
pub struct TopicPublisher<T: Debug + ZeroCopySend + 'static> {
    publisher: Publisher<Ipc, T, ()>,
    notifier: Notifier<Ipc>,
    service: String,
}

impl<T: Debug + ZeroCopySend + 'static> TopicPublisher<T> {
    /// Loans a sample, lets `write` initialise it in place, sends it and wakes the
    /// subscribers. `write` must initialise every field that is not `MaybeUninit`
    /// (the payload types' `init` functions do). Returns the number of receivers.
    ///
    /// # Safety contract of `write`
    /// After `write` returns, the payload is treated as initialised; use the
    /// payload's `init` constructor (e.g. [`crate::StmSnapshot::init`]) or write the
    /// whole value.
    pub fn publish_in_place(&self, write: impl FnOnce(&mut MaybeUninit<T>) -> InPlace) -> Result<usize, PortError> {
        let mut sample = self.publisher.loan_uninit().map_err(PortError::Loan)?;
        let InPlace(()) = write(sample.payload_mut());
        // SAFETY: `write` returned an `InPlace` token, which only the payload
        // types' in-place constructors and `InPlace::written` hand out.
        let sample = unsafe { sample.assume_init() };
        let receivers = sample.send().map_err(PortError::Send)?;
        self.notifier.notify().map_err(PortError::Notify)?;
        Ok(receivers)
    }

    /// Connects subscribers that joined since the last send and delivers their
    /// history. Sending does this implicitly; call it when idle.
    pub fn update_connections(&self) -> Result<(), PortError> {
        use iceoryx2::port::update_connections::UpdateConnections;
        self.publisher.update_connections().map_err(PortError::Connection)
    }

    /// Sends a copy of `value` (for small payloads) and wakes the subscribers.
    pub fn publish(&self, value: T) -> Result<usize, PortError> {
        let sample = self.publisher.loan_uninit().map_err(PortError::Loan)?;
        let receivers = sample.write_payload(value).send().map_err(PortError::Send)?;
        self.notifier.notify().map_err(PortError::Notify)?;
        Ok(receivers)
    }

    /// The full service name.
    pub fn service(&self) -> &str {
        &self.service
    }
}

/// Proof that an in-place writer initialised its payload; see
/// [`TopicPublisher::publish_in_place`].
#[derive(Debug)]
pub struct InPlace(());

impl InPlace {
    /// Asserts that the payload was fully initialised.
    ///
    /// # Safety
    /// Every field of the payload that is not `MaybeUninit` must have been written.
    pub unsafe fn written() -> InPlace {
        InPlace(())
    }
}

/// A publisher of the thread-safe variant whose samples are loaned ahead and
/// written elsewhere; see [`Transport::loaning_publisher`].
pub struct LoaningPublisher<T: Debug + ZeroCopySend + 'static> {
    publisher: Publisher<IpcThreadsafe, T, ()>,
    notifier: Notifier<Ipc>,
    service: String,
}

impl<T: Debug + ZeroCopySend + 'static> LoaningPublisher<T> {
    /// Loans a sample to be written later, on any thread. May allocate
    /// (iceoryx2 0.10 does on every loan): not for the loop thread.
    pub fn loan(&self) -> Result<Loan<T>, PortError> {
        self.publisher.loan_uninit().map(Loan).map_err(PortError::Loan)
    }

    /// Sends a written sample and wakes the subscribers; returns the number of receivers.
    pub fn send(&self, written: Written<T>) -> Result<usize, PortError> {
        let receivers = written.0.send().map_err(PortError::Send)?;
        self.notifier.notify().map_err(PortError::Notify)?;
        Ok(receivers)
    }

    /// Connects subscribers that joined since the last send.
    pub fn update_connections(&self) -> Result<(), PortError> {
        use iceoryx2::port::update_connections::UpdateConnections;
        self.publisher.update_connections().map_err(PortError::Connection)
    }

    /// The full service name.
    pub fn service(&self) -> &str {
        &self.service
    }
}

/// A loaned, not yet written shared-memory sample. `Send`: it may be handed to
/// another thread (through a queue) to be written there. Writing it calls
/// nothing of iceoryx2 but the payload's address: no allocation, no system
/// call. Dropped unwritten, the sample goes back to the publisher.
pub struct Loan<T: Debug + ZeroCopySend + 'static>(
    iceoryx2::sample_mut_uninit::SampleMutUninit<IpcThreadsafe, MaybeUninit<T>, ()>,
);

impl<T: Debug + ZeroCopySend + 'static> Loan<T> {
    /// Lets `write` initialise the payload in place (see
    /// [`TopicPublisher::publish_in_place`] for the contract of `write`).
    pub fn write(mut self, write: impl FnOnce(&mut MaybeUninit<T>) -> InPlace) -> Written<T> {
        let InPlace(()) = write(self.0.payload_mut());
        // SAFETY: `write` returned an `InPlace` token, which only the payload
        // types' in-place constructors and `InPlace::written` hand out.
        Written(unsafe { self.0.assume_init() })
    }
}

impl<T: Debug + ZeroCopySend + 'static> Debug for Loan<T> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("Loan")
    }
}

/// A written sample, ready for [`LoaningPublisher::send`]. `Send`.
pub struct Written<T: Debug + ZeroCopySend + 'static>(iceoryx2::sample_mut::SampleMut<IpcThreadsafe, T, ()>);

impl<T: Debug + ZeroCopySend + 'static> Written<T> {
    /// The written payload (read by the sender before it sends, for example).
    pub fn payload(&self) -> &T {
        self.0.payload()
    }
}

impl<T: Debug + ZeroCopySend + 'static> Debug for Written<T> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("Written")
    }
}

/// A subscriber with the listener its publishers notify.
pub struct TopicSubscriber<T: Debug + ZeroCopySend + 'static> {
    subscriber: Subscriber<Ipc, T, ()>,
    listener: Listener<Ipc>,
    factory: PubSubFactory<T>,
    service: String,
}

impl<T: Debug + ZeroCopySend + 'static> TopicSubscriber<T> {
    /// The next sample, if any (non-blocking).
    pub fn receive(&self) -> Result<Option<Sample<Ipc, T, ()>>, PortError> {
        self.subscriber.receive().map_err(PortError::Receive)
    }

    /// Drains the buffer and returns the newest sample, if any (non-blocking).
    pub fn latest(&self) -> Result<Option<Sample<Ipc, T, ()>>, PortError> {
        let mut newest = None;
        while let Some(sample) = self.receive()? {
            newest = Some(sample);
        }
        Ok(newest)
    }

    /// Sleeps until a publisher notifies or `timeout` passes; returns whether it
    /// was woken. A zero timeout only checks (iceoryx2's own `timed_wait` would
    /// block forever on zero). Not for the executive's loop.
    pub fn wait(&self, timeout: Duration) -> Result<bool, PortError> {
        wait_listener(&self.listener, timeout)
    }

    /// Drops pending wake-ups without sleeping.
    pub fn clear_wakeups(&self) -> Result<(), PortError> {
        self.listener.try_wait(|_| {}).map_err(PortError::Wait).map(|_| ())
    }

    /// The wake-up listener, for attaching to a waitset.
    pub fn listener(&self) -> &Listener<Ipc> {
        &self.listener
    }

    /// Publishers on the service now (a dead process's publisher counts until its
    /// node is cleaned up: [`Transport::cleanup_dead_nodes`]). Cold path.
    pub fn publishers(&self) -> usize {
        use iceoryx2::service::port_factory::PortFactory as _;
        self.factory.dynamic_config().number_of_publishers()
    }

    /// The full service name.
    pub fn service(&self) -> &str {
        &self.service
    }
}

/// A request/response server with the listener that clients wake.
pub struct RpcServer<
    Req: Debug + ZeroCopySend + IceoryxSend + ?Sized + 'static,
    Resp: Debug + ZeroCopySend + IceoryxSend + ?Sized + 'static,
> {
    server: Server<Ipc, Req, (), Resp, ()>,
    listener: Listener<Ipc>,
    service: String,
}

impl<
    Req: Debug + ZeroCopySend + IceoryxSend + ?Sized + 'static,
    Resp: Debug + ZeroCopySend + IceoryxSend + ?Sized + 'static,
> RpcServer<Req, Resp>
{
    /// Sleeps until a client notifies or `timeout` passes; returns whether it was
    /// woken. A zero timeout only checks.
    pub fn wait(&self, timeout: Duration) -> Result<bool, PortError> {
        wait_listener(&self.listener, timeout)
    }

    /// Drops pending wake-ups without sleeping.
    pub fn clear_wakeups(&self) -> Result<(), PortError> {
        self.listener.try_wait(|_| {}).map_err(PortError::Wait).map(|_| ())
    }

    /// The wake-up listener, for attaching to a waitset.
    pub fn listener(&self) -> &Listener<Ipc> {
        &self.listener
    }

    /// The full service name.
    pub fn service(&self) -> &str {
        &self.service
    }
}

impl<Req: Debug + ZeroCopySend + 'static, Resp: Debug + ZeroCopySend + 'static> RpcServer<Req, Resp> {
    /// The next request, if any (non-blocking).
    pub fn receive(&self) -> Result<Option<Request<Req, Resp>>, PortError> {
        self.server.receive().map_err(PortError::Receive)
    }
}

impl RpcServer<[u8], [u8]> {
    /// The next byte request, if any (non-blocking).
    pub fn receive_bytes(&self) -> Result<Option<ByteRequest>, PortError> {
        self.server.receive().map_err(PortError::Receive)
    }
}

/// Answers a fixed-size request with a response written in place by `write`.
pub fn respond_in_place<Req: Debug + ZeroCopySend + 'static, Resp: Debug + ZeroCopySend + 'static>(
    request: &Request<Req, Resp>,
    write: impl FnOnce(&mut MaybeUninit<Resp>) -> InPlace,
) -> Result<(), PortError> {
    let mut response = request.loan_uninit().map_err(PortError::Loan)?;
    let InPlace(()) = write(response.payload_mut());
    // SAFETY: `write` returned an `InPlace` token (see `InPlace::written`).
    let response = unsafe { response.assume_init() };
    response.send().map_err(PortError::Send)
}

/// Answers a byte request with `bytes`.
pub fn respond_bytes(request: &Request<[u8], [u8]>, bytes: &[u8]) -> Result<(), PortError> {
    let response = request.loan_slice_uninit(bytes.len()).map_err(PortError::Loan)?;
    response.write_from_slice(bytes).send().map_err(PortError::Send)
}

/// A request/response client with the notifier that wakes the server.
pub struct RpcClient<
    Req: Debug + ZeroCopySend + IceoryxSend + ?Sized + 'static,
    Resp: Debug + ZeroCopySend + IceoryxSend + ?Sized + 'static,
> {
    client: Client<Ipc, Req, (), Resp, ()>,
    notifier: Notifier<Ipc>,
    factory: RpcFactory<Req, Resp>,
    service: String,
}

impl<
    Req: Debug + ZeroCopySend + IceoryxSend + ?Sized + 'static,
    Resp: Debug + ZeroCopySend + IceoryxSend + ?Sized + 'static,
> RpcClient<Req, Resp>
{
    /// Servers on the service now (a dead process's server counts until its
    /// node is cleaned up). Cold path.
    pub fn servers(&self) -> usize {
        use iceoryx2::service::port_factory::PortFactory as _;
        self.factory.dynamic_config().number_of_servers()
    }

    /// The full service name.
    pub fn service(&self) -> &str {
        &self.service
    }
}

impl<Req: Debug + ZeroCopySend + 'static, Resp: Debug + ZeroCopySend + 'static> RpcClient<Req, Resp> {
    /// Sends a request written in place by `write` and wakes the server. Poll the
    /// returned [`PendingResponse`] with `receive()` on later ticks.
    pub fn request_in_place(
        &self,
        write: impl FnOnce(&mut MaybeUninit<Req>) -> InPlace,
    ) -> Result<Pending<Req, Resp>, PortError> {
        let mut request = self.client.loan_uninit().map_err(PortError::Loan)?;
        let InPlace(()) = write(request.payload_mut());
        // SAFETY: `write` returned an `InPlace` token (see `InPlace::written`).
        let request = unsafe { request.assume_init() };
        let pending = request.send().map_err(PortError::RequestSend)?;
        self.notifier.notify().map_err(PortError::Notify)?;
        Ok(pending)
    }

    /// Sends a copy of `value` and wakes the server.
    pub fn request(&self, value: Req) -> Result<Pending<Req, Resp>, PortError> {
        let pending = self.client.send_copy(value).map_err(PortError::RequestSend)?;
        self.notifier.notify().map_err(PortError::Notify)?;
        Ok(pending)
    }
}

impl RpcClient<[u8], [u8]> {
    /// Sends `bytes` and wakes the server.
    pub fn request_bytes(&self, bytes: &[u8]) -> Result<Pending<[u8], [u8]>, PortError> {
        let request = self.client.loan_slice_uninit(bytes.len()).map_err(PortError::Loan)?;
        let pending = request.write_from_slice(bytes).send().map_err(PortError::RequestSend)?;
        self.notifier.notify().map_err(PortError::Notify)?;
        Ok(pending)
    }
}

/// Waits for the first response to `pending`, sleeping `poll` between checks, for
/// at most `timeout`. For tools and non-real-time processes only.
pub fn wait_response<Req: Debug + ZeroCopySend + 'static, Resp: Debug + ZeroCopySend + 'static>(
    pending: &Pending<Req, Resp>,
    timeout: Duration,
) -> Result<Option<Response<Ipc, Resp, ()>>, PortError> {
    let deadline = std::time::Instant::now() + timeout;
    loop {
        if let Some(response) = pending.receive().map_err(PortError::Receive)? {
            return Ok(Some(response));
        }
        if std::time::Instant::now() >= deadline {
            return Ok(None);
        }
        std::thread::sleep(Duration::from_micros(200));
    }
}

/// Waits for the first byte response to `pending`, sleeping `poll` between checks, for
/// at most `timeout`. For tools and non-real-time processes only.
pub fn wait_response_bytes(
    pending: &Pending<[u8], [u8]>,
    timeout: Duration,
) -> Result<Option<Response<Ipc, [u8], ()>>, PortError> {
    let deadline = std::time::Instant::now() + timeout;
    loop {
        if let Some(response) = pending.receive().map_err(PortError::Receive)? {
            return Ok(Some(response));
        }
        if std::time::Instant::now() >= deadline {
            return Ok(None);
        }
        std::thread::sleep(Duration::from_micros(200));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Regression: iceoryx2's `timed_wait(ZERO)` blocked the executive's I/O thread forever.
    #[test]
    fn waiting_with_a_zero_timeout_returns_at_once() {
        let (done_tx, done_rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let group = format!("t-zero-wait-{}", std::process::id());
            let transport = Transport::open(&group, Role::Bench).unwrap();
            let subscriber = transport.subscriber(&crate::services::CEA_EVENTS).unwrap();
            let server = transport.server(&crate::services::CEA_INFO).unwrap();
            let woken = (subscriber.wait(Duration::ZERO).unwrap(), server.wait(Duration::ZERO).unwrap());
            let _ = done_tx.send(woken);
        });
        let woken = done_rx.recv_timeout(Duration::from_secs(20)).expect("wait(ZERO) blocked");
        assert_eq!(woken, (false, false));
    }

    #[test]
    fn group_names_are_validated() {
        assert!(validate_group("default").is_ok());
        assert!(validate_group("ci-42_a").is_ok());
        for bad in ["", "a/b", "with space", &"x".repeat(33)] {
            let err = validate_group(bad).unwrap_err();
            assert!(err.to_string().contains("invalid process-group name"), "{err}");
        }
    }
}
