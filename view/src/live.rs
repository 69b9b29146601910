//! The live view: Foxglove's WebSocket server with the four channels of
//! [`topics`](crate::topics), for the Foxglove app to connect to while a group runs.
//!
//! The server runs on a tokio runtime this type owns (multi-threaded with
//! [`LIVE_VIEW_THREADS`] workers: the SDK's server needs its tasks to run while the
//! caller does other work). Without one, the SDK would start a process-wide runtime
//! with a worker per core that is never shut down; owning it keeps the threads to
//! what the view needs and lets [`LiveView::stop`] end them. The channels live in
//! their own `foxglove::Context`, not the SDK's global one, so two views (or a test
//! and a view) in one process never see each other's channels. Call
//! [`LiveView::start`] from ordinary (non-async) code.
//!
//! Publishing never blocks: the SDK queues each message per client and drops the
//! oldest for a slow client. A message published while no client subscribes to its
//! topic is dropped.

use std::net::{Ipv4Addr, SocketAddr};
use std::sync::Arc;
use std::time::Duration;

use foxglove::messages::{FrameTransforms, Log, SceneUpdate};
use foxglove::{Channel, Context, WebSocketServer, WebSocketServerHandle};

use crate::{PlanText, ViewError, topics};

/// Where `spoac view` listens unless told otherwise: localhost, Foxglove's usual port.
pub const DEFAULT_ADDR: SocketAddr = SocketAddr::new(std::net::IpAddr::V4(Ipv4Addr::LOCALHOST), 8765);
/// Worker threads of the live view's runtime.
pub const LIVE_VIEW_THREADS: usize = 1;
/// How long [`LiveView::stop`] lets the runtime's tasks finish.
const SHUTDOWN_GRACE: Duration = Duration::from_secs(2);

/// A running Foxglove WebSocket server with the scene, frame, log and plan channels.
pub struct LiveView {
    addr: SocketAddr,
    scene: Channel<SceneUpdate>,
    frames: Channel<FrameTransforms>,
    log: Channel<Log>,
    plan: Channel<PlanText>,
    server: Option<WebSocketServerHandle>,
    runtime: Option<tokio::runtime::Runtime>,
    _context: Arc<Context>,
}

impl std::fmt::Debug for LiveView {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LiveView").field("addr", &self.addr).field("running", &self.server.is_some()).finish()
    }
}

impl LiveView {
    /// Starts the server on `bind` (port 0: any free port; [`LiveView::local_addr`]
    /// says which), announcing itself as `name`.
    pub fn start(bind: impl Into<SocketAddr>, name: &str) -> Result<LiveView, ViewError> {
        let bind = bind.into();
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(LIVE_VIEW_THREADS)
            .thread_name("spoac-view")
            .enable_all()
            .build()
            .map_err(ViewError::Runtime)?;
        let context = Context::new();
        let scene = context.channel_builder(topics::SCENE).build::<SceneUpdate>();
        let frames = context.channel_builder(topics::FRAMES).build::<FrameTransforms>();
        let log = context.channel_builder(topics::LOG).build::<Log>();
        let plan = context.channel_builder(topics::PLAN).build::<PlanText>();
        // Started inside `block_on`, the server spawns its tasks on this runtime.
        let server = runtime
            .block_on(
                WebSocketServer::new().name(name).bind(bind.ip().to_string(), bind.port()).context(&context).start(),
            )
            .map_err(|source| ViewError::Start { addr: bind, source })?;
        let addr = SocketAddr::new(bind.ip(), server.port());
        Ok(LiveView { addr, scene, frames, log, plan, server: Some(server), runtime: Some(runtime), _context: context })
    }

    /// The address the server listens on (with the port it was given).
    pub fn local_addr(&self) -> SocketAddr {
        self.addr
    }

    /// The `ws://` URL a Foxglove client opens.
    pub fn url(&self) -> String {
        format!("ws://{}", self.addr)
    }

    /// Clients connected now.
    pub fn client_count(&self) -> usize {
        self.server.as_ref().map_or(0, WebSocketServerHandle::client_count)
    }

    /// Whether any client subscribes to [`topics::SCENE`].
    pub fn scene_has_subscribers(&self) -> bool {
        self.scene.has_sinks()
    }

    /// Publishes a scene on [`topics::SCENE`] with log time `at_ns`.
    pub fn publish_scene(&self, scene: &SceneUpdate, at_ns: u64) {
        self.scene.log_with_time(scene, at_ns);
    }

    /// Publishes frames on [`topics::FRAMES`].
    pub fn publish_frames(&self, frames: &FrameTransforms, at_ns: u64) {
        self.frames.log_with_time(frames, at_ns);
    }

    /// Publishes a log line on [`topics::LOG`].
    pub fn publish_log(&self, log: &Log, at_ns: u64) {
        self.log.log_with_time(log, at_ns);
    }

    /// Publishes the plan on [`topics::PLAN`].
    pub fn publish_plan(&self, plan: &PlanText, at_ns: u64) {
        self.plan.log_with_time(plan, at_ns);
    }

    /// Stops the server (clients are disconnected) and its runtime, waiting up to
    /// a short grace period for the tasks to finish. Dropping the view does the same.
    pub fn stop(mut self) {
        self.shut_down();
    }

    fn shut_down(&mut self) {
        if let Some(server) = self.server.take() {
            server.stop().wait_blocking();
        }
        if let Some(runtime) = self.runtime.take() {
            runtime.shutdown_timeout(SHUTDOWN_GRACE);
        }
    }
}

impl Drop for LiveView {
    fn drop(&mut self) {
        self.shut_down();
    }
}
