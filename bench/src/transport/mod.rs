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
//! * `iceoryx2` — SPOAC's [`Transport`](spoac_ipc_schema::Transport): `publish_in_place` (loan, write in place,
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

use std::mem::size_of;
use std::time::Duration;

use spoac_ipc_schema::StmSnapshot;

use crate::BenchError;
use crate::machine::{FifoGuard, PinGuard, clock_overhead, cpu_count, monotonic_ns, sleep_until_ns};
use crate::payload::{BenchHeader, BenchPayload, EmptySnapshot, Payload1K, Payload16K, Payload64, Payload64K};

mod config;
mod crossbeam;
mod iceoryx2;
mod peer;
mod results;
mod uds;

pub use config::{BENCH_PRIORITY, Mode, PathKind, Size, TransportConfig, parse_list};
pub use peer::{PeerSpec, run_peer};
pub use results::{Cell, TargetCheck, TransportResults};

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
/// The role name in a sender peer's ready line (`peer ready: iceoryx2 busy 64`).
pub const PEER_ROLE: &str = "peer";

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

/// How one cell sends: messages before and after the warm-up, the pause before
/// each send, real-time or not.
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
        PathKind::Crossbeam => (crossbeam::crossbeam_cell::<P>(mode, &plan)?, size_of::<P>()),
        PathKind::Iceoryx2 | PathKind::Iceoryx2Raw => {
            (iceoryx2::iceoryx2_cell::<P>(&config.exe, &group, path, mode, size, &plan)?, size_of::<P>())
        }
        PathKind::Uds => uds::uds_cell::<P>(&config.exe, &group, mode, size, &plan)?,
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

#[cfg(test)]
mod tests;
