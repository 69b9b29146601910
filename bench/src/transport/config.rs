//! What a transport run measures: paths, receiver modes, payload sizes, and
//! the run's settings, parsed from the command line.

use std::mem::size_of;
use std::path::PathBuf;

use serde::Serialize;
use spoac_ipc_schema::StmSnapshot;

use crate::ArgError;
use crate::payload::{BenchPayload, EmptySnapshot, Payload1K, Payload16K, Payload64, Payload64K};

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
    pub fn parse(text: &str) -> Result<PathKind, ArgError> {
        PathKind::ALL.into_iter().find(|p| p.as_str() == text).ok_or_else(|| ArgError::Unknown {
            what: "transport",
            text: text.to_owned(),
            expected: "one of iceoryx2, iceoryx2-raw, uds, crossbeam",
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
    pub fn parse(text: &str) -> Result<Mode, ArgError> {
        Mode::ALL.into_iter().find(|m| m.as_str() == text).ok_or_else(|| ArgError::Unknown {
            what: "mode",
            text: text.to_owned(),
            expected: "busy or event",
        })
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
    pub fn parse(text: &str) -> Result<Size, ArgError> {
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
        Size::ALL.into_iter().filter(|s| *s != Size::Snapshot).find(|s| Some(s.bytes()) == bytes).ok_or_else(|| {
            ArgError::Unknown {
                what: "payload size",
                text: text.to_owned(),
                expected: "one of 64, 1KiB, 16KiB, 64KiB, snapshot",
            }
        })
    }
}

/// Parses a comma-separated list with `parse`, naming the option in errors.
pub fn parse_list<T>(
    option: &str,
    text: &str,
    parse: impl Fn(&str) -> Result<T, ArgError>,
) -> Result<Vec<T>, ArgError> {
    let items: Vec<&str> = text.split(',').map(str::trim).filter(|s| !s.is_empty()).collect();
    if items.is_empty() {
        return Err(ArgError::EmptyList { option: option.to_owned() });
    }
    items
        .into_iter()
        .map(|item| parse(item).map_err(|e| ArgError::InList { option: option.to_owned(), source: Box::new(e) }))
        .collect()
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
