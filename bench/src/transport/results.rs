//! A transport run's results, its ratios and the targets it is judged on.

use serde::Serialize;

use super::{Mode, PathKind, Size, TransportConfig};
use crate::stats::{Latency, Ratio};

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
