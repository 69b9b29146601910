//! The verdicts of a soak run and its report: Markdown, SVG plots and the JSON
//! summary.
//!
//! * [`verdicts`] — growth of every series, the totals, every invariant judged;
//! * [`markdown`](mod@markdown) — the Markdown report;
//! * [`plots`] — the SVG plots (drawn by `spoac_plot`).

use serde_json::{Value as Json, json};

use crate::metrics::Verdict;
use crate::record::Totals;

pub mod markdown;
pub mod plots;
pub mod verdicts;

pub use markdown::{MAX_LISTED_STALLS, markdown};
pub use plots::{LATENESS_PLOT_SAMPLES, line_chart, write_plots};
pub use verdicts::{
    FD_FLOOR, Invariant, MAX_GROWTH_PERCENT_PER_HOUR, MIN_GROWTH_SAMPLES, MIN_GROWTH_SPAN_S, RSS_FLOOR_KIB,
    SHM_FLOOR_BYTES, SeriesGrowth, growth_series, invariants, totals,
};

/// Settings of the run, for the report's header.
#[derive(Debug, Clone, serde::Serialize)]
pub struct RunInfo {
    /// The command line.
    pub command: String,
    /// Group.
    pub group: String,
    /// Seed.
    pub seed: u64,
    /// Asked duration (s).
    pub duration_s: f64,
    /// Window length (s).
    pub window_s: f64,
    /// Warm-up excluded from growth (s).
    pub warmup_s: f64,
    /// The fault plan.
    pub faults: String,
    /// Host: cores, kernel.
    pub host: String,
    /// The executive ran under SCHED_FIFO.
    pub realtime: Option<bool>,
    /// Start (Unix ms).
    pub started_unix_ms: u64,
    /// The group's clock (`wall` or `virtual`): the report's times are on it.
    pub clock: String,
    /// The run's wall time (s): on virtual time, how long a day of robot time took.
    pub wall_s: f64,
}

/// The JSON summary: totals and verdicts (`--format json`, `summary.json`).
pub fn summary_json(info: &RunInfo, totals: &Totals, invariants: &[Invariant], growth: &[SeriesGrowth]) -> Json {
    let ok = invariants.iter().all(|i| i.verdict != Verdict::Fail);
    json!({
        "ok": ok,
        "run": info,
        "totals": totals,
        "invariants": invariants.iter().map(|i| json!({
            "name": i.name, "verdict": i.verdict, "rule": i.rule, "detail": i.detail,
        })).collect::<Vec<_>>(),
        "growth": growth,
    })
}

fn mib(kib: u64) -> f64 {
    kib as f64 / 1024.0
}

#[cfg(test)]
mod tests;
