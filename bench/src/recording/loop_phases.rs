//! `spoac bench loop --record`: the executive's 30 Hz loop with the make-drink
//! group running, in alternating phases without and with a `spoac record` child
//! on the group (each phase a fresh group and `spoac executive --ticks N`).
//!
//! Per phase the executive's own tick time and lateness (p50, p99, p99.9, max);
//! per kind of phase the mean of those percentiles over its phases (the maximum of
//! the maxima), and the ratio recorded ÷ unrecorded of the p99s — the recorder's
//! cost to the loop, which should stay at most [`TARGET_P99_RATIO`].

use std::path::PathBuf;

use serde::Serialize;
use serde_json::json;

use super::{Phase, RecorderCounts, alternate};
use crate::BenchError;
use crate::executive_loop::{self, LoopConfig, LoopResults};
use crate::report::Section;
use crate::stats::{micros, times};

/// The p99 ratio recorded ÷ unrecorded the recorder should stay within.
pub const TARGET_P99_RATIO: f64 = 1.10;

/// What to run.
#[derive(Debug, Clone)]
pub struct RecordedLoopConfig {
    /// Every phase's loop (its `record` is set per phase).
    pub base: LoopConfig,
    /// Pairs of phases (unrecorded, recorded).
    pub rounds: usize,
    /// Where the recordings go (each removed once read).
    pub dir: PathBuf,
}

/// Percentiles of one figure (ns).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Figures {
    /// Median.
    pub p50: f64,
    /// 99th percentile.
    pub p99: f64,
    /// 99.9th percentile.
    pub p999: f64,
    /// Maximum.
    pub max: f64,
}

impl Figures {
    /// The executive's figures under `key` (`tick_ns`, `lateness_ns`) of a phase.
    pub fn of(results: &LoopResults, key: &str) -> Figures {
        let f = |q: &str| results.executive_figure(key, q).unwrap_or(0) as f64;
        Figures { p50: f("p50"), p99: f("p99"), p999: f("p999"), max: f("max") }
    }

    /// The mean of each percentile over `phases`, the maximum of the maxima.
    pub fn aggregate(phases: &[Figures]) -> Figures {
        if phases.is_empty() {
            return Figures::default();
        }
        let n = phases.len() as f64;
        let mean = |f: fn(&Figures) -> f64| phases.iter().map(f).sum::<f64>() / n;
        Figures {
            p50: mean(|f| f.p50),
            p99: mean(|f| f.p99),
            p999: mean(|f| f.p999),
            max: phases.iter().map(|f| f.max).fold(0.0, f64::max),
        }
    }

    fn row(&self) -> String {
        let us = |ns: f64| micros(ns.round() as u64);
        format!("{:>10} {:>10} {:>10} {:>10}", us(self.p50), us(self.p99), us(self.p999), us(self.max))
    }
}

/// `recorded / unrecorded`, NaN when the unrecorded figure is 0.
pub fn ratio(recorded: f64, unrecorded: f64) -> f64 {
    if unrecorded > 0.0 { recorded / unrecorded } else { f64::NAN }
}

/// The phases run, in order.
#[derive(Debug, Clone)]
pub struct RecordedLoop {
    /// Each phase and its loop run (`recorder` set on recorded phases).
    pub phases: Vec<(Phase, LoopResults)>,
}

impl RecordedLoop {
    /// The aggregate figures under `key` of the phases of `kind`.
    pub fn figures(&self, kind: Phase, key: &str) -> Figures {
        let of: Vec<Figures> =
            self.phases.iter().filter(|(p, _)| *p == kind).map(|(_, r)| Figures::of(r, key)).collect();
        Figures::aggregate(&of)
    }

    /// The p99 ratio recorded ÷ unrecorded under `key`.
    pub fn p99_ratio(&self, key: &str) -> f64 {
        ratio(self.figures(Phase::Recorded, key).p99, self.figures(Phase::Unrecorded, key).p99)
    }

    /// The recorders' counts, summed over the recorded phases.
    pub fn recorder_totals(&self) -> (u64, u64, u64) {
        self.phases
            .iter()
            .filter_map(|(_, r)| r.recorder.as_ref())
            .fold((0, 0, 0), |(m, x, d), c| (m + c.messages, x + c.missed, d + c.dropped))
    }
}

/// Runs `2 × rounds` phases, unrecorded first; `progress` hears of each before it runs.
pub fn run(config: &RecordedLoopConfig, mut progress: impl FnMut(usize, Phase)) -> Result<RecordedLoop, BenchError> {
    std::fs::create_dir_all(&config.dir)
        .map_err(|source| BenchError::Io { what: format!("creating {}", config.dir.display()), source })?;
    let mut phases = Vec::new();
    for (index, phase) in alternate(config.rounds).into_iter().enumerate() {
        progress(index, phase);
        let mut loop_config = config.base.clone();
        let path = config.dir.join(format!("loop-{}-{index}.mcap", std::process::id()));
        if phase == Phase::Recorded {
            loop_config.record = Some(path.clone());
        }
        let results = executive_loop::run(&loop_config)?;
        if phase == Phase::Recorded {
            let _ = std::fs::remove_file(&path);
        }
        phases.push((phase, results));
    }
    Ok(RecordedLoop { phases })
}

fn counts_text(counts: Option<&RecorderCounts>) -> String {
    counts.map_or(String::new(), |c| {
        format!("  recorder: {} messages, {} missed, {} dropped, {} B", c.messages, c.missed, c.dropped, c.file_bytes)
    })
}

/// The section of a recorded loop run.
pub fn section(run: &RecordedLoop) -> Section {
    let header = format!("{:<24} {:>10} {:>10} {:>10} {:>10}", "", "p50 µs", "p99 µs", "p99.9 µs", "max µs");
    let mut text = format!("Executive loop at 30 Hz, without and with a recorder on the group\n{header}\n");
    let mut json_phases = Vec::new();
    for (index, (phase, results)) in run.phases.iter().enumerate() {
        let (tick, late) = (Figures::of(results, "tick_ns"), Figures::of(results, "lateness_ns"));
        text.push_str(&format!("{:<24} {}\n", format!("{index} {} tick", phase.as_str()), tick.row()));
        text.push_str(&format!(
            "{:<24} {}{}\n",
            format!("{index} {} lateness", phase.as_str()),
            late.row(),
            counts_text(results.recorder.as_ref())
        ));
        json_phases.push(json!({
            "phase": phase, "tick_ns": tick, "lateness_ns": late,
            "ticks": results.executive.get("ticks"), "recorder": results.recorder,
        }));
    }
    let mut kinds = serde_json::Map::new();
    for kind in [Phase::Unrecorded, Phase::Recorded] {
        let (tick, late) = (run.figures(kind, "tick_ns"), run.figures(kind, "lateness_ns"));
        text.push_str(&format!("{:<24} {}\n", format!("all {} tick", kind.as_str()), tick.row()));
        text.push_str(&format!("{:<24} {}\n", format!("all {} lateness", kind.as_str()), late.row()));
        kinds.insert(kind.as_str().into(), json!({ "tick_ns": tick, "lateness_ns": late }));
    }
    let (tick_ratio, late_ratio) = (run.p99_ratio("tick_ns"), run.p99_ratio("lateness_ns"));
    let (messages, missed, dropped) = run.recorder_totals();
    text.push_str(&format!(
        "p99 recorded ÷ unrecorded: tick {}, lateness {} (target ≤ {TARGET_P99_RATIO:.2}); \
         recorder: {messages} messages, {missed} missed, {dropped} dropped\n",
        times(tick_ratio),
        times(late_ratio)
    ));
    let markdown = format!(
        "Alternating phases (unrecorded, recorded, …) of `spoac executive --ticks N` with the make-drink \
         group; recorded phases have a `spoac record` child on the group. Figures per kind are the mean of \
         the phases' percentiles (the maximum of the maxima).\n\n```\n{text}```\n"
    );
    let finite = |x: f64| if x.is_finite() { json!(x) } else { serde_json::Value::Null };
    Section {
        title: "Executive loop with a recorder".into(),
        text,
        markdown,
        json: json!({
            "bench": "loop-record",
            "phases": json_phases,
            "unrecorded": kinds.get("unrecorded"),
            "recorded": kinds.get("recorded"),
            "p99_ratio": { "tick_ns": finite(tick_ratio), "lateness_ns": finite(late_ratio) },
            "target_p99_ratio": TARGET_P99_RATIO,
            "recorder": { "messages": messages, "missed": missed, "dropped": dropped, "lost": missed + dropped },
        }),
        plots: Vec::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stats::Latency;

    fn phase(kind: Phase, tick_p99: u64, late_p99: u64, recorded: Option<u64>) -> (Phase, LoopResults) {
        let figures = |p99: u64| json!({ "p50": p99 / 2, "p99": p99, "p999": p99 + 1, "max": p99 * 3 });
        let recorder = recorded.map(|messages| RecorderCounts {
            messages,
            missed: 1,
            dropped: 0,
            file_bytes: 10,
            message_bytes: 20,
            complete: true,
            topics: Vec::new(),
        });
        let results = LoopResults {
            config: LoopConfig {
                exe: PathBuf::new(),
                ticks: 1,
                load: 0,
                plan: false,
                record: None,
                snapshot_copy: false,
            },
            executive: json!({ "ticks": 1, "tick_ns": figures(tick_p99), "lateness_ns": figures(late_p99) }),
            baseline: Latency::new(),
            baseline_series: Vec::new(),
            baseline_missed: 0,
            baseline_fifo: false,
            start_ns: 0,
            observed: Vec::new(),
            recorder,
        };
        (kind, results)
    }

    #[test]
    fn the_ratio_compares_the_mean_p99_of_each_kind() {
        let run = RecordedLoop {
            phases: vec![
                phase(Phase::Unrecorded, 100, 1_000, None),
                phase(Phase::Recorded, 120, 1_000, Some(50)),
                phase(Phase::Unrecorded, 300, 3_000, None),
                phase(Phase::Recorded, 320, 3_400, Some(60)),
            ],
        };
        assert_eq!(run.figures(Phase::Unrecorded, "tick_ns").p99, 200.0);
        assert_eq!(run.figures(Phase::Recorded, "tick_ns").max, 960.0);
        assert!((run.p99_ratio("tick_ns") - 1.1).abs() < 1e-9);
        assert!((run.p99_ratio("lateness_ns") - 1.1).abs() < 1e-9);
        assert_eq!(run.recorder_totals(), (110, 2, 0));
        let json = section(&run).json;
        assert_eq!(json["bench"], "loop-record");
        assert_eq!(json["phases"].as_array().unwrap().len(), 4);
        assert_eq!(json["phases"][1]["phase"], "recorded");
        assert_eq!(json["recorder"]["lost"], 2);
        assert_eq!(json["recorded"]["lateness_ns"]["p99"], 2_200.0);
    }

    #[test]
    fn no_unrecorded_figure_gives_no_ratio() {
        assert!(ratio(5.0, 0.0).is_nan());
        assert_eq!(Figures::aggregate(&[]), Figures::default());
        let run = RecordedLoop { phases: vec![phase(Phase::Recorded, 1, 1, Some(1))] };
        assert!(section(&run).json["p99_ratio"]["tick_ns"].is_null());
    }
}
