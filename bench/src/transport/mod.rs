//! One-way latency between two processes through SPOAC's iceoryx2 services,
//! against a Unix domain socket carrying the same content as postcard, and an
//! in-process crossbeam channel between two threads (the floor for handing data
//! to another core), in one run.
//!
//! A cell is (path, mode, payload size). The receiver is this process, pinned to
//! one CPU; the sender is a `spoac bench peer` child pinned to the other (or, for
//! crossbeam, a thread). Sending is paced: the receiver lets the sender send the
//! next message only after it has handled the previous one (one byte through the
//! child's stdin, or the box handed back for crossbeam), so no message ever waits
//! in a queue behind another and every sample is one message's latency.
//!
//! Paths:
//! * `iceoryx2` — SPOAC's [`Transport`]: `publish_in_place` (loan, write in place,
//!   send, notify the wake-up event) and a subscriber; the service has the QoS of
//!   `cea/snapshot` (the bench payloads travel on it retyped, in a group of their
//!   own).
//! * `iceoryx2-raw` — a bare iceoryx2 publish/subscribe service on the same node,
//!   no wake-up event (busy-polling only): what the wrapper costs.
//! * `uds` — `SOCK_STREAM` Unix socket, a length-prefixed postcard document with
//!   the same content ([`BenchPayload::Doc`]), decoded by the receiver.
//! * `crossbeam` — a bounded crossbeam channel of boxed payloads between two
//!   threads of this process.
//!
//! Modes: `busy` — the receiver spins on a non-blocking receive (benchmarks only);
//! `event` — it sleeps as the stack does: on an iceoryx2 waitset over the
//! subscriber's wake-up listener, in a blocking socket read, in a blocking
//! channel receive. In event mode the sender sleeps [`TransportConfig::event_gap_us`]
//! before each send so that the receiver is really asleep; in busy mode it spins
//! [`TransportConfig::busy_gap_us`] so that the receiver is back in its receive
//! loop (otherwise a sender woken within nanoseconds — crossbeam's receive spins
//! before it parks — stamps while the receiver is still finishing the previous
//! message, and that bookkeeping would be counted as latency).

use std::io::{Read, Write};
use std::mem::{MaybeUninit, size_of};
use std::os::unix::net::{UnixListener, UnixStream};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::update_connections::UpdateConnections as _;
use iceoryx2::prelude::*;
use iceoryx2::sample::Sample;
use serde::Serialize;
use spoac_ipc_schema::services::{CEA_SNAPSHOT, Topic, service_name};
use spoac_ipc_schema::{InPlace, Ipc, PortError, Role, StmSnapshot, Transport};

use crate::BenchError;
use crate::machine::{FifoGuard, PinGuard, clock_overhead, cpu_count, monotonic_ns, sleep_until_ns};
use crate::payload::{
    BenchHeader, BenchPayload, EmptySnapshot, Payload1K, Payload16K, Payload64, Payload64K, encode_frame,
    frame_capacity,
};
use crate::process::{ChildProcess, GO, READY_TIMEOUT};
use crate::stats::{Latency, Ratio};

/// How long a receiver waits for one message before the run fails.
pub const MESSAGE_TIMEOUT: Duration = Duration::from_secs(10);
/// Clock-overhead samples taken at the start of a run.
pub const CLOCK_SAMPLES: usize = 100_000;
/// The CPU the receiver is pinned to.
pub const RECEIVER_CPU: usize = 0;
/// The CPU the sender is pinned to.
pub const SENDER_CPU: usize = 1;
/// Path under the group prefix of the bare (`iceoryx2-raw`) service.
pub const RAW_SERVICE_PATH: &str = "bench/raw";
/// The readiness line of a sender peer.
pub const PEER_READY: &str = "peer ready";

/// How a message travels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum PathKind {
    /// SPOAC's iceoryx2 transport (publisher with wake-up notify, subscriber).
    Iceoryx2,
    /// A bare iceoryx2 publish/subscribe service.
    Iceoryx2Raw,
    /// Unix domain socket with postcard.
    Uds,
    /// In-process crossbeam channel.
    Crossbeam,
}

impl PathKind {
    /// Every path, in report order.
    pub const ALL: [PathKind; 4] = [PathKind::Iceoryx2, PathKind::Iceoryx2Raw, PathKind::Uds, PathKind::Crossbeam];

    /// The name on the command line and in reports.
    pub const fn as_str(self) -> &'static str {
        match self {
            PathKind::Iceoryx2 => "iceoryx2",
            PathKind::Iceoryx2Raw => "iceoryx2-raw",
            PathKind::Uds => "uds",
            PathKind::Crossbeam => "crossbeam",
        }
    }

    /// One line saying what is measured.
    pub const fn description(self) -> &'static str {
        match self {
            PathKind::Iceoryx2 => "SPOAC Transport: publish_in_place + wake-up notify → subscriber (2 processes)",
            PathKind::Iceoryx2Raw => "bare iceoryx2 publish/subscribe, no wake-up event (2 processes)",
            PathKind::Uds => "Unix stream socket, postcard document encode → write → read → decode (2 processes)",
            PathKind::Crossbeam => "crossbeam bounded channel of boxed payloads (2 threads, 1 process)",
        }
    }

    /// Parses a command-line name.
    pub fn parse(text: &str) -> Result<PathKind, String> {
        PathKind::ALL.into_iter().find(|p| p.as_str() == text).ok_or_else(|| {
            format!("unknown transport {text:?}: expected one of iceoryx2, iceoryx2-raw, uds, crossbeam")
        })
    }
}

/// How the receiver waits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Mode {
    /// Spins on a non-blocking receive.
    Busy,
    /// Sleeps until woken (waitset, blocking read, blocking receive).
    Event,
}

impl Mode {
    /// Both modes.
    pub const ALL: [Mode; 2] = [Mode::Busy, Mode::Event];

    /// The name on the command line and in reports.
    pub const fn as_str(self) -> &'static str {
        match self {
            Mode::Busy => "busy",
            Mode::Event => "event",
        }
    }

    /// Parses a command-line name.
    pub fn parse(text: &str) -> Result<Mode, String> {
        match text {
            "busy" => Ok(Mode::Busy),
            "event" => Ok(Mode::Event),
            _ => Err(format!("unknown mode {text:?}: expected busy or event")),
        }
    }
}

/// A payload size (each is a distinct shared-memory type).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
pub enum Size {
    /// [`Payload64`].
    B64,
    /// [`Payload1K`].
    K1,
    /// [`Payload16K`].
    K16,
    /// [`Payload64K`].
    K64,
    /// A full [`StmSnapshot`].
    Snapshot,
    /// An [`EmptySnapshot`]: the snapshot type, header written only.
    EmptySnapshot,
}

impl Size {
    /// Every size, smallest first; the empty snapshot last.
    pub const ALL: [Size; 6] = [Size::B64, Size::K1, Size::K16, Size::K64, Size::Snapshot, Size::EmptySnapshot];

    /// Bytes in shared memory.
    pub const fn bytes(self) -> usize {
        match self {
            Size::B64 => size_of::<Payload64>(),
            Size::K1 => size_of::<Payload1K>(),
            Size::K16 => size_of::<Payload16K>(),
            Size::K64 => size_of::<Payload64K>(),
            Size::Snapshot => size_of::<StmSnapshot>(),
            Size::EmptySnapshot => size_of::<EmptySnapshot>(),
        }
    }

    /// Label in tables.
    pub const fn label(self) -> &'static str {
        match self {
            Size::B64 => Payload64::LABEL,
            Size::K1 => Payload1K::LABEL,
            Size::K16 => Payload16K::LABEL,
            Size::K64 => Payload64K::LABEL,
            Size::Snapshot => StmSnapshot::LABEL,
            Size::EmptySnapshot => EmptySnapshot::LABEL,
        }
    }

    /// The command-line name (`64`, `1KiB`, `16KiB`, `64KiB`, `snapshot`).
    pub const fn as_str(self) -> &'static str {
        match self {
            Size::B64 => "64",
            Size::K1 => "1KiB",
            Size::K16 => "16KiB",
            Size::K64 => "64KiB",
            Size::Snapshot => "snapshot",
            Size::EmptySnapshot => "empty-snapshot",
        }
    }

    /// Parses a command-line size: `64`, `64B`, `1KiB`, `1024`, `16KiB`, `64KiB`,
    /// `snapshot`, `empty-snapshot`.
    pub fn parse(text: &str) -> Result<Size, String> {
        let t = text.trim();
        if t.eq_ignore_ascii_case("snapshot") {
            return Ok(Size::Snapshot);
        }
        if t.eq_ignore_ascii_case("empty-snapshot") {
            return Ok(Size::EmptySnapshot);
        }
        let (digits, multiplier) = if let Some(d) = t.strip_suffix("KiB").or_else(|| t.strip_suffix("K")) {
            (d, 1024)
        } else {
            (t.strip_suffix('B').unwrap_or(t), 1)
        };
        let bytes = digits.parse::<usize>().ok().map(|n| n * multiplier);
        Size::ALL
            .into_iter()
            .filter(|s| *s != Size::Snapshot)
            .find(|s| Some(s.bytes()) == bytes)
            .ok_or_else(|| format!("unknown payload size {text:?}: expected one of 64, 1KiB, 16KiB, 64KiB, snapshot"))
    }
}

/// Parses a comma-separated list with `parse`, naming the option in errors.
pub fn parse_list<T>(option: &str, text: &str, parse: impl Fn(&str) -> Result<T, String>) -> Result<Vec<T>, String> {
    let items: Vec<&str> = text.split(',').map(str::trim).filter(|s| !s.is_empty()).collect();
    if items.is_empty() {
        return Err(format!("{option}: empty list"));
    }
    items.into_iter().map(|item| parse(item).map_err(|e| format!("{option}: {e}"))).collect()
}

/// What to run.
#[derive(Debug, Clone)]
pub struct TransportConfig {
    /// The `spoac` binary (for the sender peers).
    pub exe: PathBuf,
    /// Paths to measure.
    pub paths: Vec<PathKind>,
    /// Modes to measure.
    pub modes: Vec<Mode>,
    /// Sizes to measure.
    pub sizes: Vec<Size>,
    /// Samples per busy-polling cell.
    pub busy_samples: usize,
    /// Samples per event-driven cell.
    pub event_samples: usize,
    /// Messages before the samples (not recorded).
    pub warmup: usize,
    /// Sender's pause before each event-driven send (µs, sleeping).
    pub event_gap_us: u64,
    /// Sender's pause before each busy-polled send (µs, spinning).
    pub busy_gap_us: u64,
    /// Run receiver and sender under SCHED_FIFO ([`BENCH_PRIORITY`]): opt-in,
    /// because a spinning real-time receiver takes its CPU from everyone else.
    pub realtime: bool,
}

/// SCHED_FIFO priority of receiver and sender with `realtime` (below the
/// executive's loop).
pub const BENCH_PRIORITY: i32 = 70;

impl TransportConfig {
    /// The defaults: every path, mode and size; 20 000 busy and 5 000 event
    /// samples per cell (each cell finishes in seconds).
    pub fn new(exe: PathBuf) -> TransportConfig {
        TransportConfig {
            exe,
            paths: PathKind::ALL.to_vec(),
            modes: Mode::ALL.to_vec(),
            sizes: Size::ALL.to_vec(),
            busy_samples: 20_000,
            event_samples: 5_000,
            warmup: 1_000,
            event_gap_us: 200,
            busy_gap_us: 20,
            realtime: false,
        }
    }
}

/// One measured cell.
#[derive(Debug, Clone)]
pub struct Cell {
    /// Path.
    pub path: PathKind,
    /// Mode.
    pub mode: Mode,
    /// Size.
    pub size: Size,
    /// Bytes moved per message (the postcard frame for `uds`).
    pub wire_bytes: usize,
    /// Both ends were pinned to different CPUs.
    pub pinned: bool,
    /// The receiver ran under SCHED_FIFO.
    pub realtime: bool,
    /// One-way latency.
    pub latency: Latency,
}

/// A whole transport run.
#[derive(Debug, Clone)]
pub struct TransportResults {
    /// The configuration.
    pub config: TransportConfig,
    /// Two clock reads back to back: the measurement floor.
    pub clock: Latency,
    /// The cells, in run order.
    pub cells: Vec<Cell>,
}

/// One benchmark target and how this run did against it.
#[derive(Debug, Clone, Serialize)]
pub struct TargetCheck {
    /// What is targeted.
    pub name: String,
    /// The target, in words.
    pub target: String,
    /// The measured figure, in words.
    pub measured: String,
    /// The measured number the target is about.
    pub value: f64,
    /// Met, missed, or `None` when the cells were not measured.
    pub met: Option<bool>,
}

impl TransportResults {
    /// The cell of `path`, `mode`, `size`.
    pub fn cell(&self, path: PathKind, mode: Mode, size: Size) -> Option<&Cell> {
        self.cells.iter().find(|c| c.path == path && c.mode == mode && c.size == size)
    }

    /// `cell / baseline` for the same mode and size.
    pub fn ratio(&self, cell: &Cell, baseline: PathKind) -> Option<Ratio> {
        let base = self.cell(baseline, cell.mode, cell.size)?;
        Some(cell.latency.summary().ratio_to(&base.latency.summary()))
    }

    /// The targets, judged on SPOAC's transport, busy-polling, full snapshot.
    pub fn targets(&self) -> Vec<TargetCheck> {
        let get = |path, size| self.cell(path, Mode::Busy, size).map(|c| c.latency.summary());
        let ours = get(PathKind::Iceoryx2, Size::Snapshot);
        let small = get(PathKind::Iceoryx2, Size::B64);
        let uds = get(PathKind::Uds, Size::Snapshot);
        let floor = get(PathKind::Crossbeam, Size::Snapshot);
        let us = |ns: u64| format!("{:.2} µs", ns as f64 / 1e3);
        let mut checks = Vec::new();
        let mut push = |name: &str, target: &str, measured: Option<(String, f64, bool)>| {
            let (measured, value, met) = match measured {
                Some((text, value, met)) => (text, value, Some(met)),
                None => ("not measured in this run".to_owned(), f64::NAN, None),
            };
            checks.push(TargetCheck { name: name.to_owned(), target: target.to_owned(), measured, value, met });
        };
        push(
            "snapshot one-way p50",
            "≤ 1 µs",
            ours.map(|s| (format!("p50 {}", us(s.p50)), s.p50 as f64 / 1e3, s.p50 <= 1_000)),
        );
        push(
            "snapshot one-way p99.9",
            "≤ 20 µs",
            ours.map(|s| (format!("p99.9 {}", us(s.p999)), s.p999 as f64 / 1e3, s.p999 <= 20_000)),
        );
        push(
            "64 B vs snapshot",
            "p50 within 20 %",
            ours.zip(small).map(|(s, b)| {
                let r = s.p50 as f64 / b.p50.max(1) as f64;
                (format!("snapshot/64 B p50 = {r:.2} ({} vs {})", us(s.p50), us(b.p50)), r, (0.8..=1.2).contains(&r))
            }),
        );
        push(
            "vs Unix socket (snapshot)",
            "≥ 20× faster (p50)",
            ours.zip(uds).map(|(s, u)| {
                let r = u.p50 as f64 / s.p50.max(1) as f64;
                (format!("UDS/iceoryx2 p50 = {r:.1}× ({} vs {})", us(u.p50), us(s.p50)), r, r >= 20.0)
            }),
        );
        push(
            "vs crossbeam floor (snapshot)",
            "within 3× (p50)",
            ours.zip(floor).map(|(s, f)| {
                let r = s.p50 as f64 / f.p50.max(1) as f64;
                (format!("iceoryx2/crossbeam p50 = {r:.2}× ({} vs {})", us(s.p50), us(f.p50)), r, r <= 3.0)
            }),
        );
        checks
    }
}

/// Runs every configured cell.
pub fn run(config: &TransportConfig, mut progress: impl FnMut(&Cell)) -> Result<TransportResults, BenchError> {
    let clock = clock_overhead(CLOCK_SAMPLES);
    let mut cells = Vec::new();
    let mut index = 0;
    for &size in &config.sizes {
        for &mode in &config.modes {
            for &path in &config.paths {
                if path == PathKind::Iceoryx2Raw && mode == Mode::Event {
                    continue; // the raw service has no wake-up event; `iceoryx2` is that path
                }
                index += 1;
                let cell = run_cell(config, path, mode, size, index)?;
                progress(&cell);
                cells.push(cell);
            }
        }
    }
    Ok(TransportResults { config: config.clone(), clock, cells })
}

fn run_cell(
    config: &TransportConfig,
    path: PathKind,
    mode: Mode,
    size: Size,
    index: usize,
) -> Result<Cell, BenchError> {
    match size {
        Size::B64 => run_typed::<Payload64>(config, path, mode, size, index),
        Size::K1 => run_typed::<Payload1K>(config, path, mode, size, index),
        Size::K16 => run_typed::<Payload16K>(config, path, mode, size, index),
        Size::K64 => run_typed::<Payload64K>(config, path, mode, size, index),
        Size::Snapshot => run_typed::<StmSnapshot>(config, path, mode, size, index),
        Size::EmptySnapshot => run_typed::<EmptySnapshot>(config, path, mode, size, index),
    }
}

struct Plan {
    warmup: usize,
    samples: usize,
    gap_ns: u64,
    realtime: bool,
}

impl Plan {
    fn total(&self) -> usize {
        self.warmup + self.samples
    }
}

fn run_typed<P: BenchPayload>(
    config: &TransportConfig,
    path: PathKind,
    mode: Mode,
    size: Size,
    index: usize,
) -> Result<Cell, BenchError> {
    let plan = Plan {
        warmup: config.warmup,
        samples: if mode == Mode::Busy { config.busy_samples } else { config.event_samples },
        gap_ns: match mode {
            Mode::Event => config.event_gap_us * 1_000,
            Mode::Busy => config.busy_gap_us * 1_000,
        },
        realtime: config.realtime,
    };
    let pin = PinGuard::pin(RECEIVER_CPU);
    let pinned = pin.pinned && cpu_count() > SENDER_CPU;
    // Never a spinning real-time receiver on the sender's CPU: it would starve it.
    let plan = Plan { realtime: plan.realtime && pinned, ..plan };
    let fifo = FifoGuard::new(plan.realtime, BENCH_PRIORITY);
    let group = format!("bt{}-{index}", std::process::id());
    let (latency, wire_bytes) = match path {
        PathKind::Crossbeam => (crossbeam_cell::<P>(mode, &plan)?, size_of::<P>()),
        PathKind::Iceoryx2 | PathKind::Iceoryx2Raw => {
            (iceoryx2_cell::<P>(&config.exe, &group, path, mode, size, &plan)?, size_of::<P>())
        }
        PathKind::Uds => uds_cell::<P>(&config.exe, &group, mode, size, &plan)?,
    };
    let realtime = fifo.granted;
    drop(fifo);
    drop(pin);
    Ok(Cell { path, mode, size, wire_bytes, pinned, realtime, latency })
}

/// The sender's pause before a send: sleeping in event mode, spinning in busy
/// mode (precise, and the sender's CPU stays awake as the receiver's does).
fn pause(gap_ns: u64, mode: Mode) {
    if gap_ns == 0 {
        return;
    }
    let until = monotonic_ns() + gap_ns;
    match mode {
        Mode::Event => sleep_until_ns(until),
        Mode::Busy => {
            while monotonic_ns() < until {
                std::hint::spin_loop();
            }
        }
    }
}

fn timeout_error(what: &str) -> BenchError {
    BenchError::Failed { what: what.to_owned(), message: format!("no message within {MESSAGE_TIMEOUT:?}") }
}

fn mismatch(path: &str, sequence: u64, header: BenchHeader) -> BenchError {
    BenchError::Failed {
        what: format!("{path} receiver"),
        message: format!("expected message {sequence}, got {header:?} (or its content was wrong)"),
    }
}

// ---------------------------------------------------------------- crossbeam

fn crossbeam_cell<P: BenchPayload>(mode: Mode, plan: &Plan) -> Result<Latency, BenchError> {
    use crossbeam::channel::{TryRecvError, bounded};
    let template: Arc<Box<P>> = Arc::new(P::template());
    let (to_receiver, from_sender) = bounded::<Box<P>>(1);
    let (to_sender, from_receiver) = bounded::<Box<P>>(1);
    let mut first = Box::<P>::new_uninit();
    P::write(&mut first, &template, 0);
    // SAFETY: `write` initialises the whole payload.
    let _ = to_sender.send(unsafe { first.assume_init() });
    let total = plan.total() as u64;
    let gap_ns = plan.gap_ns;
    let realtime = plan.realtime;
    let sender_template = Arc::clone(&template);
    let (ready_tx, ready_rx) = std::sync::mpsc::channel();
    let sender = std::thread::Builder::new()
        .name("bench-sender".into())
        .spawn(move || {
            let _pin = PinGuard::pin(SENDER_CPU);
            let _fifo = FifoGuard::new(realtime, BENCH_PRIORITY);
            let _ = ready_tx.send(());
            for sequence in 0..total {
                let Ok(mut boxed) = from_receiver.recv() else { return };
                pause(gap_ns, mode);
                P::write(as_uninit(&mut boxed), &sender_template, sequence);
                boxed.stamp(monotonic_ns());
                if to_receiver.send(boxed).is_err() {
                    return;
                }
            }
        })
        .map_err(|source| BenchError::Io { what: "spawning the crossbeam sender".into(), source })?;
    // Block until the sender has moved to its CPU: it starts on the receiver's
    // (inherited mask and, with `realtime`, inherited SCHED_FIFO), where a
    // spinning receiver of the same priority would never let it run.
    ready_rx.recv_timeout(MESSAGE_TIMEOUT).map_err(|_| timeout_error("crossbeam sender start"))?;
    let mut latency = Latency::new();
    for sequence in 0..total {
        let boxed = match mode {
            Mode::Busy => {
                let start = Instant::now();
                let mut spins = 0u32;
                loop {
                    match from_sender.try_recv() {
                        Ok(boxed) => break boxed,
                        Err(TryRecvError::Empty) => {}
                        Err(TryRecvError::Disconnected) => return Err(timeout_error("crossbeam sender ended")),
                    }
                    spins = spins.wrapping_add(1);
                    if spins.is_multiple_of(1 << 16) && start.elapsed() > MESSAGE_TIMEOUT {
                        return Err(timeout_error("crossbeam receiver"));
                    }
                    std::hint::spin_loop();
                }
            }
            Mode::Event => {
                from_sender.recv_timeout(MESSAGE_TIMEOUT).map_err(|_| timeout_error("crossbeam receiver"))?
            }
        };
        let received = monotonic_ns();
        let header = boxed.header();
        if !boxed.verify(&template, sequence) {
            return Err(mismatch("crossbeam", sequence, header));
        }
        if sequence >= plan.warmup as u64 {
            latency.record_interval(header.sent_ns, received);
        }
        let _ = to_sender.send(boxed);
    }
    let _ = sender.join();
    Ok(latency)
}

/// Views an initialised box as storage to be rewritten in place.
fn as_uninit<T>(value: &mut Box<T>) -> &mut MaybeUninit<T> {
    // SAFETY: `MaybeUninit<T>` has the layout of `T`; the only writer through it
    // (`BenchPayload::write`) re-initialises the whole value.
    unsafe { &mut *(value.as_mut() as *mut T).cast::<MaybeUninit<T>>() }
}

// ---------------------------------------------------------------- iceoryx2

/// The benchmark topic for `P`: the QoS of `cea/snapshot`, retyped (each cell
/// has its own group, so nothing else lives on it).
fn topic<P: BenchPayload>() -> Topic<P> {
    CEA_SNAPSHOT.retyped::<P>()
}

/// The bare service for `iceoryx2-raw`: same QoS as [`topic`], no event.
fn raw_service<P: BenchPayload>(
    transport: &Transport,
) -> Result<iceoryx2::service::port_factory::publish_subscribe::PortFactory<Ipc, P, ()>, BenchError> {
    let topic = topic::<P>();
    let full = service_name(transport.group(), RAW_SERVICE_PATH);
    let failed = |message: String| BenchError::Failed { what: format!("opening {full}"), message };
    let name = ServiceName::new(&full).map_err(|e| failed(format!("{e:?}")))?;
    transport
        .node()
        .service_builder(&name)
        .publish_subscribe::<P>()
        .history_size(topic.history)
        .subscriber_max_buffer_size(topic.subscriber_buffer)
        .max_publishers(topic.max_publishers)
        .max_subscribers(topic.max_subscribers)
        .enable_safe_overflow(topic.safe_overflow)
        .open_or_create()
        .map_err(|e| failed(format!("{e:?}")))
}

fn peer_args<'a>(path: PathKind, mode: Mode, size: Size, group: &'a str, socket: &'a str, plan: &Plan) -> Vec<String> {
    vec![
        "bench".into(),
        "peer".into(),
        "--path".into(),
        path.as_str().into(),
        "--mode".into(),
        mode.as_str().into(),
        "--size".into(),
        size.as_str().into(),
        "--group".into(),
        group.into(),
        "--socket".into(),
        socket.into(),
        "--count".into(),
        plan.total().to_string(),
        "--gap-ns".into(),
        plan.gap_ns.to_string(),
        "--realtime".into(),
        plan.realtime.to_string(),
    ]
}

fn spawn_peer(exe: &Path, args: &[String]) -> Result<ChildProcess, BenchError> {
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let mut peer = ChildProcess::spawn("sender peer", exe, &args, Some(SENDER_CPU))?;
    peer.wait_for_line(PEER_READY, READY_TIMEOUT)?;
    Ok(peer)
}

enum Receiver<P: BenchPayload> {
    Ours(Box<spoac_ipc_schema::TopicSubscriber<P>>),
    Raw(Subscriber<Ipc, P, ()>),
}

impl<P: BenchPayload> Receiver<P> {
    fn receive(&self) -> Result<Option<Sample<Ipc, P, ()>>, PortError> {
        match self {
            Receiver::Ours(subscriber) => subscriber.receive(),
            Receiver::Raw(subscriber) => subscriber.receive().map_err(PortError::Receive),
        }
    }
}

fn iceoryx2_cell<P: BenchPayload>(
    exe: &Path,
    group: &str,
    path: PathKind,
    mode: Mode,
    size: Size,
    plan: &Plan,
) -> Result<Latency, BenchError> {
    let transport = Transport::open(group, Role::Bench)?;
    let receiver = match path {
        PathKind::Iceoryx2 => Receiver::Ours(Box::new(transport.subscriber(&topic::<P>())?)),
        _ => Receiver::Raw(raw_service::<P>(&transport)?.subscriber_builder().create().map_err(|e| {
            BenchError::Failed { what: "creating the raw subscriber".into(), message: format!("{e:?}") }
        })?),
    };
    let waitset = WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<Ipc>()
        .map_err(|e| BenchError::Failed { what: "creating a waitset".into(), message: format!("{e:?}") })?;
    let _guard = match (&receiver, mode) {
        (Receiver::Ours(subscriber), Mode::Event) => {
            Some(waitset.attach_notification(subscriber.listener()).map_err(|e| BenchError::Failed {
                what: "attaching the wake-up listener".into(),
                message: format!("{e:?}"),
            })?)
        }
        _ => None,
    };
    let template = P::template();
    let mut peer = spawn_peer(exe, &peer_args(path, mode, size, group, "-", plan))?;
    let port = |e: PortError| BenchError::Failed { what: format!("{} receive", path.as_str()), message: e.to_string() };
    let mut latency = Latency::new();
    for sequence in 0..plan.total() as u64 {
        peer.go()?;
        let start = Instant::now();
        let mut spins = 0u32;
        let sample = loop {
            if let Some(sample) = receiver.receive().map_err(port)? {
                break sample;
            }
            match mode {
                Mode::Busy => {
                    spins = spins.wrapping_add(1);
                    if spins.is_multiple_of(1 << 16) && start.elapsed() > MESSAGE_TIMEOUT {
                        return Err(peer.failure("sent nothing within the message timeout"));
                    }
                    std::hint::spin_loop();
                }
                Mode::Event => {
                    waitset
                        .wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, MESSAGE_TIMEOUT)
                        .map_err(|e| BenchError::Failed { what: "waitset wait".into(), message: format!("{e:?}") })?;
                    if start.elapsed() > MESSAGE_TIMEOUT {
                        return Err(peer.failure("sent nothing within the message timeout"));
                    }
                }
            }
        };
        let received = monotonic_ns();
        let header = sample.payload().header();
        if !sample.payload().verify(&template, sequence) {
            return Err(mismatch(path.as_str(), sequence, header));
        }
        if sequence >= plan.warmup as u64 {
            latency.record_interval(header.sent_ns, received);
        }
        drop(sample);
        if let Receiver::Ours(subscriber) = &receiver {
            // Every send notifies; drop the wake-up of this message (busy mode too,
            // so the event's buffer never fills).
            let _ = subscriber.clear_wakeups();
        }
    }
    peer.finish(Duration::from_secs(10))?;
    Ok(latency)
}

// ---------------------------------------------------------------- UDS

fn read_exact_spin(stream: &mut UnixStream, buffer: &mut [u8], start: Instant) -> std::io::Result<()> {
    let mut filled = 0;
    let mut spins = 0u32;
    while filled < buffer.len() {
        match stream.read(&mut buffer[filled..]) {
            Ok(0) => return Err(std::io::ErrorKind::UnexpectedEof.into()),
            Ok(n) => filled += n,
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                spins = spins.wrapping_add(1);
                if spins.is_multiple_of(1 << 12) && start.elapsed() > MESSAGE_TIMEOUT {
                    return Err(std::io::ErrorKind::TimedOut.into());
                }
                std::hint::spin_loop();
            }
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(())
}

fn read_frame<'b>(
    stream: &mut UnixStream,
    buffer: &'b mut [u8],
    mode: Mode,
    start: Instant,
) -> std::io::Result<&'b [u8]> {
    let mut prefix = [0u8; 4];
    match mode {
        Mode::Busy => read_exact_spin(stream, &mut prefix, start)?,
        Mode::Event => stream.read_exact(&mut prefix)?,
    }
    let len = u32::from_le_bytes(prefix) as usize;
    if len > buffer.len() {
        return Err(std::io::Error::new(std::io::ErrorKind::InvalidData, format!("frame of {len} bytes")));
    }
    match mode {
        Mode::Busy => read_exact_spin(stream, &mut buffer[..len], start)?,
        Mode::Event => stream.read_exact(&mut buffer[..len])?,
    }
    Ok(&buffer[..len])
}

fn socket_path(group: &str) -> PathBuf {
    std::env::temp_dir().join(format!("spoac-{group}.sock"))
}

/// Removes the socket file when the cell ends, however it ends.
struct SocketFile(PathBuf);

impl Drop for SocketFile {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

fn accept(listener: &UnixListener, peer: &mut ChildProcess) -> Result<UnixStream, BenchError> {
    listener
        .set_nonblocking(true)
        .map_err(|source| BenchError::Io { what: "socket listener non-blocking".into(), source })?;
    let deadline = Instant::now() + READY_TIMEOUT;
    loop {
        match listener.accept() {
            Ok((stream, _)) => {
                stream
                    .set_nonblocking(false)
                    .map_err(|source| BenchError::Io { what: "socket blocking mode".into(), source })?;
                return Ok(stream);
            }
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock && Instant::now() < deadline => {
                std::thread::sleep(Duration::from_millis(1));
            }
            Err(_) => return Err(peer.failure("did not connect to the socket")),
        }
    }
}

fn uds_cell<P: BenchPayload>(
    exe: &Path,
    group: &str,
    mode: Mode,
    size: Size,
    plan: &Plan,
) -> Result<(Latency, usize), BenchError> {
    let path = socket_path(group);
    let _ = std::fs::remove_file(&path);
    let listener = UnixListener::bind(&path)
        .map_err(|source| BenchError::Io { what: format!("binding {}", path.display()), source })?;
    let _file = SocketFile(path.clone());
    let socket = path.to_string_lossy().into_owned();
    let args = peer_args(PathKind::Uds, mode, size, group, &socket, plan);
    let args_ref: Vec<&str> = args.iter().map(String::as_str).collect();
    let mut peer = ChildProcess::spawn("sender peer", exe, &args_ref, Some(SENDER_CPU))?;
    let mut stream = accept(&listener, &mut peer)?;
    peer.wait_for_line(PEER_READY, READY_TIMEOUT)?;
    let io = |source| BenchError::Io { what: "uds receiver".into(), source };
    match mode {
        Mode::Busy => stream.set_nonblocking(true).map_err(io)?,
        Mode::Event => stream.set_read_timeout(Some(MESSAGE_TIMEOUT)).map_err(io)?,
    }
    let mut buffer = vec![0u8; frame_capacity::<P>()];
    let mut latency = Latency::new();
    let mut wire_bytes = 0;
    for sequence in 0..plan.total() as u64 {
        peer.go()?;
        let start = Instant::now();
        let frame = match read_frame(&mut stream, &mut buffer, mode, start) {
            Ok(frame) => frame,
            Err(e) => return Err(peer.failure(&format!("socket read failed: {e}"))),
        };
        let doc: P::Doc<'_> = postcard::from_bytes(frame)
            .map_err(|e| BenchError::Failed { what: "uds receiver: decoding".into(), message: e.to_string() })?;
        let received = monotonic_ns();
        let header = P::doc_header(&doc);
        if header.sequence != sequence {
            return Err(mismatch("uds", sequence, header));
        }
        wire_bytes = 4 + frame.len();
        if sequence >= plan.warmup as u64 {
            latency.record_interval(header.sent_ns, received);
        }
    }
    peer.finish(Duration::from_secs(10))?;
    Ok((latency, wire_bytes))
}

// ---------------------------------------------------------------- the sender peer

/// What a `spoac bench peer` sender does.
#[derive(Debug, Clone)]
pub struct PeerSpec {
    /// Path (not crossbeam).
    pub path: PathKind,
    /// The receiver's mode: decides how the sender pauses.
    pub mode: Mode,
    /// Payload.
    pub size: Size,
    /// iceoryx2 group.
    pub group: String,
    /// Socket path for `uds`.
    pub socket: String,
    /// Messages to send.
    pub count: u64,
    /// Pause before each send (ns).
    pub gap_ns: u64,
    /// Send under SCHED_FIFO.
    pub realtime: bool,
}

/// Runs a sender peer: prints [`PEER_READY`], then sends one message per
/// [`GO`] byte on stdin until [`QUIT`](crate::process::QUIT), end of input
/// or `count` messages.
pub fn run_peer(spec: &PeerSpec) -> Result<(), BenchError> {
    match spec.size {
        Size::B64 => peer_typed::<Payload64>(spec),
        Size::K1 => peer_typed::<Payload1K>(spec),
        Size::K16 => peer_typed::<Payload16K>(spec),
        Size::K64 => peer_typed::<Payload64K>(spec),
        Size::Snapshot => peer_typed::<StmSnapshot>(spec),
        Size::EmptySnapshot => peer_typed::<EmptySnapshot>(spec),
    }
}

fn ready() {
    println!("{PEER_READY}");
    let _ = std::io::stdout().flush();
}

/// Blocks until the receiver lets the next message go; false on quit or EOF.
fn next_go(stdin: &mut std::io::StdinLock<'_>) -> bool {
    let mut byte = [0u8];
    matches!(stdin.read_exact(&mut byte), Ok(()) if byte[0] == GO)
}

fn peer_typed<P: BenchPayload>(spec: &PeerSpec) -> Result<(), BenchError> {
    let _fifo = FifoGuard::new(spec.realtime, BENCH_PRIORITY);
    let template = P::template();
    let mut stdin = std::io::stdin().lock();
    let port = |e: PortError| BenchError::Failed { what: "sender".into(), message: e.to_string() };
    match spec.path {
        PathKind::Iceoryx2 => {
            let transport = Transport::open(&spec.group, Role::Bench)?;
            let publisher = transport.publisher(&topic::<P>())?;
            publisher.update_connections().map_err(port)?;
            ready();
            for sequence in 0..spec.count {
                if !next_go(&mut stdin) {
                    break;
                }
                pause(spec.gap_ns, spec.mode);
                publisher
                    .publish_in_place(|slot| {
                        P::write(slot, &template, sequence);
                        // SAFETY: `write` initialised the whole payload.
                        unsafe { slot.assume_init_mut() }.stamp(monotonic_ns());
                        // SAFETY: as above.
                        unsafe { InPlace::written() }
                    })
                    .map_err(port)?;
            }
        }
        PathKind::Iceoryx2Raw => {
            let transport = Transport::open(&spec.group, Role::Bench)?;
            let publisher: Publisher<Ipc, P, ()> = raw_service::<P>(&transport)?
                .publisher_builder()
                .create()
                .map_err(|e| BenchError::Failed { what: "raw publisher".into(), message: format!("{e:?}") })?;
            publisher.update_connections().map_err(|e| port(PortError::Connection(e)))?;
            ready();
            for sequence in 0..spec.count {
                if !next_go(&mut stdin) {
                    break;
                }
                pause(spec.gap_ns, spec.mode);
                let mut sample = publisher.loan_uninit().map_err(|e| port(PortError::Loan(e)))?;
                P::write(sample.payload_mut(), &template, sequence);
                // SAFETY: `write` initialised the whole payload.
                let mut sample = unsafe { sample.assume_init() };
                sample.payload_mut().stamp(monotonic_ns());
                sample.send().map_err(|e| port(PortError::Send(e)))?;
            }
        }
        PathKind::Uds => {
            let mut stream = UnixStream::connect(&spec.socket)
                .map_err(|source| BenchError::Io { what: format!("connecting to {}", spec.socket), source })?;
            let mut doc = P::doc(&template);
            let mut buffer = vec![0u8; frame_capacity::<P>()];
            ready();
            for sequence in 0..spec.count {
                if !next_go(&mut stdin) {
                    break;
                }
                pause(spec.gap_ns, spec.mode);
                P::set_doc_header(&mut doc, BenchHeader { sequence, sent_ns: monotonic_ns() });
                let len = encode_frame(&doc, &mut buffer)
                    .map_err(|e| BenchError::Failed { what: "encoding".into(), message: e.to_string() })?;
                stream
                    .write_all(&buffer[..len])
                    .map_err(|source| BenchError::Io { what: "writing a frame".into(), source })?;
            }
        }
        PathKind::Crossbeam => {
            return Err(BenchError::Failed {
                what: "sender peer".into(),
                message: "crossbeam runs in process; no peer".into(),
            });
        }
    }
    // Keep the publisher (and its samples) alive until the receiver says quit.
    let mut rest = Vec::new();
    let _ = stdin.read_to_end(&mut rest);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse_in_their_spellings_and_reject_others() {
        assert_eq!(Size::parse("64").unwrap(), Size::B64);
        assert_eq!(Size::parse("64B").unwrap(), Size::B64);
        assert_eq!(Size::parse("1KiB").unwrap(), Size::K1);
        assert_eq!(Size::parse("1024").unwrap(), Size::K1);
        assert_eq!(Size::parse("16K").unwrap(), Size::K16);
        assert_eq!(Size::parse("snapshot").unwrap(), Size::Snapshot);
        assert_eq!(Size::parse("empty-snapshot").unwrap(), Size::EmptySnapshot);
        let err = Size::parse("100").unwrap_err();
        assert!(err.contains("\"100\"") && err.contains("64KiB"), "{err}");
    }

    #[test]
    fn lists_name_the_option_and_the_bad_item() {
        let err = parse_list("--paths", "uds,zmq", PathKind::parse).unwrap_err();
        assert!(err.starts_with("--paths:") && err.contains("\"zmq\""), "{err}");
        assert!(parse_list("--modes", " , ", Mode::parse).unwrap_err().contains("empty"));
        assert_eq!(parse_list("--modes", "busy, event", Mode::parse).unwrap(), vec![Mode::Busy, Mode::Event]);
    }

    #[test]
    fn crossbeam_cell_measures_every_sample_in_both_modes() {
        for mode in Mode::ALL {
            let plan = Plan { warmup: 5, samples: 50, gap_ns: 0, realtime: false };
            let latency = crossbeam_cell::<Payload1K>(mode, &plan).unwrap();
            assert_eq!(latency.count(), 50);
        }
    }
}
