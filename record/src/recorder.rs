//! The recorder role (`spoac record`): a subscriber like any other on every
//! service of a group, writing what it receives to an MCAP file.
//!
//! Three threads, so that nothing the recorder does can hold up a publisher or its
//! own receiving:
//!
//! * the **receive** thread (the role's `serve`) drains every subscriber each
//!   [`POLL_PERIOD`], copies each payload's exact bytes, counts gaps in sequence
//!   numbers (messages the group sent that it never got), and hands the bytes to
//!   the writer through a bounded queue ([`WRITE_QUEUE_CAPACITY`]); a full queue
//!   is counted as dropped, never waited on;
//! * the **ask** thread, on a node of its own, asks the simulator for its ground
//!   truth every [`TRUTH_PERIOD`] and the planner and long-term memory for the
//!   scenario in use, and queues the answers;
//! * the **write** thread owns the file: it writes each message with its publish
//!   and receive time, derives Foxglove's well-known channels
//!   ([`crate::foxglove::Derive`]) and flushes a chunk at least every
//!   [`crate::writer::FLUSH_PERIOD`].
//!
//! Every topic of the group has safe overflow (see `spoac_ipc_schema::services`):
//! a publisher replaces a slow subscriber's oldest sample instead of waiting, so
//! the recorder cannot slow the executive down; what it loses shows up as a gap.

use core::sync::atomic::{AtomicBool, Ordering};
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crossbeam::channel::{Receiver, Sender, TrySendError, bounded};
use spoac_ipc_schema::exact::ExactBytes;
use spoac_ipc_schema::iceoryx2::prelude::ZeroCopySend;
use spoac_ipc_schema::services;
use spoac_ipc_schema::{
    CeaCommand, CeaEvent, ClockKind, ClockMismatch, ClockPhase, LoopStats, MotorCommand, PlanCommand, PlannerEvent,
    SensorFrame, StmSnapshot, TopicSubscriber, Transport, TransportError,
};
use spoac_roles::clock::ClockFollower;

use crate::ask::{AskOptions, ask_loop};
use crate::channels::{RECORDED_TOPICS, RecorderStats, TopicId, single_publisher, topic_id};
use crate::write_loop::Sink;
use crate::writer::{RecordingInfo, RecordingWriter, WriteError, monotonic_to_unix_ns, to_unix, unix_ns};

/// Longest time between two looks at the subscribers: well inside the two-sample
/// buffers of the 30 Hz topics.
pub const POLL_PERIOD: Duration = Duration::from_millis(5);
/// Messages waiting for the writer at most.
pub const WRITE_QUEUE_CAPACITY: usize = 512;
/// How often the simulator's ground truth is asked for.
pub const TRUTH_PERIOD: Duration = Duration::from_secs(1);
/// How often the recorder's statistics are written.
pub const STATS_PERIOD: Duration = Duration::from_secs(1);

/// Where a recorder's messages go.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Destination {
    /// An MCAP file (replaced if it exists).
    File(PathBuf),
    /// A live Foxglove WebSocket server on this address (`spoac view`).
    Live(SocketAddr),
}

impl core::fmt::Display for Destination {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Destination::File(path) => write!(f, "{}", path.display()),
            Destination::Live(addr) => write!(f, "ws://{addr}"),
        }
    }
}

/// How to record.
#[derive(Debug, Clone)]
pub struct RecorderOptions {
    /// Where to.
    pub output: Destination,
    /// Ask the simulator for its ground truth (off for a real robot, which has none).
    pub truth: bool,
    /// Write Foxglove's well-known channels (scene, frames, logs, plan) beside the raw ones.
    pub foxglove: bool,
    /// The group's clock. On virtual time a file recorder joins the barrier
    /// ([`ClockPhase::Record`]): each tick waits until it has taken everything of
    /// the tick, and it waits for its writer instead of dropping, so nothing is
    /// missed. The live view stays an observer.
    pub clock: ClockKind,
}

impl RecorderOptions {
    /// Everything on, to `output`.
    pub fn new(output: impl Into<PathBuf>) -> RecorderOptions {
        RecorderOptions {
            output: Destination::File(output.into()),
            truth: true,
            foxglove: true,
            clock: ClockKind::Wall,
        }
    }
}

/// The recorder could not start or could not write.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RecorderError {
    /// A port could not be opened.
    #[error(transparent)]
    Transport(#[from] TransportError),
    /// The group runs on another clock.
    #[error(transparent)]
    Clock(#[from] ClockMismatch),
    /// The file could not be created or written.
    #[error(transparent)]
    Write(#[from] WriteError),
    /// The live view's server did not start.
    #[error(transparent)]
    View(#[from] spoac_view::ViewError),
    /// A thread could not be started.
    #[error("cannot start the recorder's {thread} thread")]
    Thread {
        /// Which.
        thread: &'static str,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// A recorder thread panicked.
    #[error("a recorder thread panicked")]
    WriterPanicked,
    /// A background recorder that did not start has nothing to stop.
    #[error("the recorder did not start")]
    NotStarted,
}

/// One thing for the write thread.
#[derive(Debug)]
pub enum Item {
    /// A message of recorded service `topic`.
    Message {
        /// Which service.
        topic: TopicId,
        /// Sent (Unix ns).
        publish_ns: u64,
        /// Received (Unix ns).
        log_ns: u64,
        /// Exact bytes.
        bytes: Vec<u8>,
    },
    /// The simulator's `sim/control` answer to a truth request (postcard).
    Truth {
        /// Received (Unix ns).
        log_ns: u64,
        /// The answer's bytes.
        bytes: Vec<u8>,
    },
    /// The scenario in use (postcard [`crate::channels::RecordedScenario`]).
    Scenario {
        /// Received (Unix ns).
        log_ns: u64,
        /// The document's bytes.
        bytes: Vec<u8>,
    },
    /// What the planner's step costs started from (postcard [`crate::channels::RecordedStepCosts`]).
    StepCosts {
        /// Received (Unix ns).
        log_ns: u64,
        /// The document's bytes.
        bytes: Vec<u8>,
    },
    /// The recorder's counts so far.
    Stats {
        /// When (Unix ns).
        log_ns: u64,
        /// The counts.
        stats: RecorderStats,
    },
}

/// What every recorded payload tells the recorder about itself.
pub trait Recorded: ExactBytes + core::fmt::Debug + ZeroCopySend + 'static {
    /// The publisher's sequence number, if the payload carries one.
    fn sequence(&self) -> Option<u64>;
    /// When it was sent (`CLOCK_MONOTONIC` ns), if the payload says.
    fn sent_ns(&self) -> Option<u64>;
}

macro_rules! recorded {
    ($($ty:ty => |$v:ident| $stamp:expr;)*) => {$(
        impl Recorded for $ty {
            fn sequence(&self) -> Option<u64> {
                Some(self.sequence)
            }
            fn sent_ns(&self) -> Option<u64> {
                let $v = self;
                $stamp
            }
        }
    )*};
}

recorded! {
    StmSnapshot => |v| Some(v.timestamp_ns);
    CeaEvent => |v| Some(v.timestamp_ns);
    CeaCommand => |_v| None;
    PlanCommand => |_v| None;
    PlannerEvent => |v| Some(v.timestamp_ns);
    SensorFrame => |_v| None;
    MotorCommand => |_v| None;
}

impl Recorded for LoopStats {
    /// Statistics carry no sequence (the tick count grows, but by a second's worth).
    fn sequence(&self) -> Option<u64> {
        None
    }
    fn sent_ns(&self) -> Option<u64> {
        None
    }
}

struct Ports {
    snapshots: TopicSubscriber<StmSnapshot>,
    cea_events: TopicSubscriber<CeaEvent>,
    cea_commands: TopicSubscriber<CeaCommand>,
    cea_stats: TopicSubscriber<LoopStats>,
    plan_commands: TopicSubscriber<PlanCommand>,
    plan_events: TopicSubscriber<PlannerEvent>,
    sensors: TopicSubscriber<SensorFrame>,
    motor: TopicSubscriber<MotorCommand>,
}

impl Ports {
    fn open(transport: &Transport) -> Result<Ports, TransportError> {
        Ok(Ports {
            snapshots: transport.subscriber(&services::CEA_SNAPSHOT)?,
            cea_events: transport.subscriber(&services::CEA_EVENTS)?,
            cea_commands: transport.subscriber(&services::CEA_COMMANDS)?,
            cea_stats: transport.subscriber(&services::CEA_STATS)?,
            plan_commands: transport.subscriber(&services::PLAN_COMMANDS)?,
            plan_events: transport.subscriber(&services::PLAN_EVENTS)?,
            sensors: transport.subscriber(&services::ROBOT_SENSORS)?,
            motor: transport.subscriber(&services::ROBOT_COMMANDS)?,
        })
    }
}

/// Counts and hands over what the receive thread gets.
struct Tally {
    stats: RecorderStats,
    last: [Option<u64>; RECORDED_TOPICS.len()],
    offset: i128,
    queue: Sender<Item>,
    /// Virtual time: block on a full writer queue (the group waits) instead of dropping.
    wait_for_writer: bool,
}

impl Tally {
    fn take<T: Recorded>(&mut self, id: TopicId, subscriber: &TopicSubscriber<T>) {
        while let Ok(Some(sample)) = subscriber.receive() {
            let log_ns = unix_ns();
            let value: &T = &sample;
            if let Some(sequence) = value.sequence() {
                self.count_sequence(id, sequence);
            }
            let mut bytes = Vec::with_capacity(T::SIZE);
            value.encode_into(&mut bytes);
            let publish_ns = value.sent_ns().map_or(log_ns, |ns| to_unix(ns, self.offset));
            drop(sample);
            self.stats.received[id] += 1;
            let item = Item::Message { topic: id, publish_ns, log_ns, bytes };
            let sent = if self.wait_for_writer {
                self.queue.send(item).is_ok()
            } else {
                !matches!(self.queue.try_send(item), Err(TrySendError::Full(_) | TrySendError::Disconnected(_)))
            };
            if !sent {
                self.stats.received[id] -= 1;
                self.stats.dropped[id] += 1;
            }
        }
    }

    fn count_sequence(&mut self, id: TopicId, sequence: u64) {
        // Many publishers number their own messages: neither a gap nor a step back means anything.
        if !single_publisher(id) {
            return;
        }
        if let Some(last) = self.last[id] {
            if sequence <= last {
                self.stats.restarts[id] += 1;
            } else {
                self.stats.missed[id] += sequence - last - 1;
            }
        }
        self.last[id] = Some(sequence);
    }
}

/// The `spoac record` process.
pub struct Recorder {
    ports: Ports,
    tally: Tally,
    output: String,
    writer: JoinHandle<Result<u64, WriteError>>,
    asker: Option<JoinHandle<()>>,
    ask_stop: Arc<AtomicBool>,
    truths: Receiver<AskReport>,
    /// Virtual time: the recorder's place in the barrier.
    clock: Option<ClockFollower>,
    group: String,
}

/// The ask thread's counts, sent to the receive thread for the statistics.
#[derive(Debug, Clone, Copy)]
pub enum AskReport {
    /// A ground truth was queued.
    Truth,
    /// The simulator did not answer in time.
    TruthTimeout,
}

impl core::fmt::Debug for Recorder {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Recorder").field("group", &self.group).field("output", &self.output).finish_non_exhaustive()
    }
}

/// What a recording run did.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RecorderSummary {
    /// The file (or the live view's address).
    pub output: String,
    /// Its counts.
    pub stats: RecorderStats,
    /// Bytes of the file.
    pub bytes: u64,
}

impl core::fmt::Display for RecorderSummary {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let received: u64 = self.stats.received.iter().sum();
        write!(
            f,
            "{}: {received} messages, {} missed, {} dropped, {} ground truths, {} bytes",
            self.output,
            self.stats.missed.iter().sum::<u64>(),
            self.stats.dropped.iter().sum::<u64>(),
            self.stats.truths,
            self.bytes
        )
    }
}

impl spoac_roles::Role for Recorder {
    const NAME: &'static str = "record";
    const TRANSPORT: spoac_ipc_schema::Role = spoac_ipc_schema::Role::Recorder;
    type Options = RecorderOptions;
    type Summary = RecorderSummary;
    type Error = RecorderError;

    fn open(options: RecorderOptions, transport: &Transport) -> Result<Recorder, RecorderError> {
        let offset = monotonic_to_unix_ns();
        let clock = match (&options.output, options.clock) {
            (Destination::File(_), clock) => {
                spoac_roles::clock::check_group_clock(transport, "record", clock)?;
                match clock {
                    // On the clock before any port: nothing of a tick is published unseen.
                    ClockKind::Virtual => Some(ClockFollower::open(transport, ClockPhase::Record)?),
                    ClockKind::Wall => None,
                }
            }
            (Destination::Live(_), _) => None,
        };
        let (file, output) = match &options.output {
            Destination::File(path) => {
                let info = RecordingInfo { group: transport.group().to_owned(), monotonic_to_unix_ns: offset };
                (Sink::File(Box::new(RecordingWriter::create(path, &info)?)), path.display().to_string())
            }
            Destination::Live(addr) => {
                let live = spoac_view::LiveView::start(*addr, &format!("spoac {}", transport.group()))?;
                let url = live.url();
                (Sink::Live(live), url)
            }
        };
        let ports = Ports::open(transport)?;
        let (queue, items) = bounded(WRITE_QUEUE_CAPACITY);
        let foxglove = options.foxglove;
        let writer = std::thread::Builder::new()
            .name("recorder-write".into())
            .spawn(move || crate::write_loop::write_loop(file, &items, foxglove))
            .map_err(|source| RecorderError::Thread { thread: "write", source })?;
        let ask_stop = Arc::new(AtomicBool::new(false));
        let (reports, truths) = bounded(64);
        let asker = if options.truth {
            let ask = AskOptions {
                group: transport.group().to_owned(),
                queue: queue.clone(),
                reports,
                stop: ask_stop.clone(),
            };
            Some(
                std::thread::Builder::new()
                    .name("recorder-ask".into())
                    .spawn(move || ask_loop(ask))
                    .map_err(|source| RecorderError::Thread { thread: "ask", source })?,
            )
        } else {
            None
        };
        let wait_for_writer = clock.is_some();
        let tally =
            Tally { stats: RecorderStats::new(), last: [None; RECORDED_TOPICS.len()], offset, queue, wait_for_writer };
        Ok(Recorder {
            ports,
            tally,
            output,
            writer,
            asker,
            ask_stop,
            truths,
            clock,
            group: transport.group().to_owned(),
        })
    }

    fn ready_detail(&self) -> String {
        format!("group {}, writing {}", self.group, self.output)
    }

    fn serve(mut self, stop: &AtomicBool) -> Result<RecorderSummary, RecorderError> {
        let mut next_stats = Instant::now() + STATS_PERIOD;
        let clock = self.clock.take();
        while !stop.load(Ordering::SeqCst) {
            let tick = match &clock {
                // Virtual time: everything of a tick is published by its Record phase.
                Some(clock) => clock.next(POLL_PERIOD).unwrap_or_else(|e| {
                    tracing::warn!(error = %e, "waiting for the clock");
                    None
                }),
                None => {
                    let _ = self.ports.snapshots.wait(POLL_PERIOD);
                    None
                }
            };
            self.receive_all();
            if let (Some(clock), Some(tick)) = (&clock, tick)
                && let Err(e) = clock.ack(&tick)
            {
                tracing::warn!(error = %e, "acknowledging a clock tick");
            }
            if Instant::now() >= next_stats {
                next_stats += STATS_PERIOD;
                self.send_stats();
            }
        }
        self.receive_all();
        self.ask_stop.store(true, Ordering::SeqCst);
        if let Some(asker) = self.asker.take() {
            let _ = asker.join();
        }
        self.count_truths();
        let stats = self.tally.stats.clone();
        // The last statistics may wait for room: nothing is published any more.
        let _ = self.tally.queue.send(Item::Stats { log_ns: unix_ns(), stats: stats.clone() });
        let Recorder { tally, writer, output, .. } = self;
        drop(tally);
        let bytes = writer.join().map_err(|_| RecorderError::WriterPanicked)??;
        Ok(RecorderSummary { output, stats, bytes })
    }
}

impl Recorder {
    fn receive_all(&mut self) {
        let ports = &self.ports;
        let tally = &mut self.tally;
        // The planner's order: plan commands, then the executive's events, then
        // the newest snapshot (a decision replay feeds them in receive order).
        tally.take(topic_id(&services::PLAN_COMMANDS), &ports.plan_commands);
        tally.take(topic_id(&services::CEA_EVENTS), &ports.cea_events);
        tally.take(topic_id(&services::CEA_COMMANDS), &ports.cea_commands);
        tally.take(topic_id(&services::PLAN_EVENTS), &ports.plan_events);
        tally.take(topic_id(&services::CEA_STATS), &ports.cea_stats);
        tally.take(topic_id(&services::ROBOT_SENSORS), &ports.sensors);
        tally.take(topic_id(&services::ROBOT_COMMANDS), &ports.motor);
        tally.take(topic_id(&services::CEA_SNAPSHOT), &ports.snapshots);
        let _ = ports.snapshots.clear_wakeups();
    }

    fn count_truths(&mut self) {
        while let Ok(report) = self.truths.try_recv() {
            match report {
                AskReport::Truth => self.tally.stats.truths += 1,
                AskReport::TruthTimeout => self.tally.stats.truth_timeouts += 1,
            }
        }
    }

    fn send_stats(&mut self) {
        self.count_truths();
        let stats = self.tally.stats.clone();
        // Statistics are not worth a wait: a full queue shows in the next ones.
        let _ = self.tally.queue.try_send(Item::Stats { log_ns: unix_ns(), stats });
    }
}

/// How to run the live view.
#[derive(Debug, Clone)]
pub struct ViewOptions {
    /// The Foxglove WebSocket server's address (`127.0.0.1:8765`; port 0 picks one).
    pub addr: SocketAddr,
    /// Ask the simulator for its ground truth (the scene's truth entities).
    pub truth: bool,
}

/// The live view (`spoac view`): the recorder's receive and ask threads, with a
/// Foxglove WebSocket server in place of the file, so that the Foxglove app shows a
/// running group's scene, frames, logs and plan.
#[derive(Debug)]
pub struct Viewer(Recorder);

impl spoac_roles::Role for Viewer {
    const NAME: &'static str = "view";
    const TRANSPORT: spoac_ipc_schema::Role = spoac_ipc_schema::Role::Viewer;
    type Options = ViewOptions;
    type Summary = RecorderSummary;
    type Error = RecorderError;

    fn open(options: ViewOptions, transport: &Transport) -> Result<Viewer, RecorderError> {
        let recorder_options = RecorderOptions {
            output: Destination::Live(options.addr),
            truth: options.truth,
            foxglove: true,
            clock: ClockKind::Wall,
        };
        Ok(Viewer(Recorder::open(recorder_options, transport)?))
    }

    fn ready_detail(&self) -> String {
        format!("group {}, Foxglove WebSocket server at {}", self.0.group, self.0.output)
    }

    fn serve(self, stop: &AtomicBool) -> Result<RecorderSummary, RecorderError> {
        self.0.serve(stop)
    }
}
