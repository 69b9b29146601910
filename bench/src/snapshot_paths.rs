//! `spoac bench loop --snapshot-paths`: how the executive's snapshot reaches
//! shared memory, in alternating phases (copy, in place, copy, …; each a fresh
//! make-drink group and `spoac executive --ticks N`):
//!
//! * **copy** (the baseline, `spoac executive --snapshot-copy`): the loop
//!   writes the STM into a preallocated buffer; the I/O thread copies it into a
//!   loaned sample and, for configurations fetched ahead, once more into its
//!   own buffer;
//! * **in place** (the default): the I/O thread loans samples ahead and hands
//!   them to the loop, which writes the STM straight into one; the I/O thread
//!   sends it and reads it back from shared memory when it fetches ahead.
//!
//! Per kind of phase: the executive's tick time and wake-up lateness (its own
//! HDR statistics; the mean of the phases' percentiles, the maximum of the
//! maxima), the snapshot delivery (loop wake-up → a sleeping reader holds the
//! snapshot, all phases' samples together), and the loop and I/O threads' CPU
//! time per tick; then the ratios in place ÷ copy.

use serde_json::{Value, json};

use crate::BenchError;
use crate::executive_loop::{self, LoopConfig, LoopResults};
use crate::recording::loop_phases::{Figures, ratio};
use crate::report::Section;
use crate::stats::{Latency, Summary, micros, times};

/// One phase of the alternating run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SnapshotPath {
    /// The loop writes a buffer; the I/O thread copies it into shared memory.
    Copy,
    /// The loop writes straight into a loaned shared-memory sample.
    InPlace,
}

impl SnapshotPath {
    /// `copy` or `in-place`.
    pub fn as_str(self) -> &'static str {
        match self {
            SnapshotPath::Copy => "copy",
            SnapshotPath::InPlace => "in-place",
        }
    }
}

/// The phases run, in order.
#[derive(Debug, Clone)]
pub struct SnapshotPathRun {
    /// Each phase and its loop run.
    pub phases: Vec<(SnapshotPath, LoopResults)>,
}

/// What one kind of phase measured.
#[derive(Debug, Clone, PartialEq)]
pub struct PathFigures {
    /// Tick compute time (ns).
    pub tick: Figures,
    /// Wake-up lateness (ns).
    pub lateness: Figures,
    /// Snapshot delivery to a sleeping reader.
    pub delivery: Summary,
    /// Loop thread CPU per tick (ns).
    pub loop_cpu_per_tick: f64,
    /// I/O thread CPU per tick (ns).
    pub io_cpu_per_tick: f64,
    /// Loop allocations, summed over the phases.
    pub loop_allocations: u64,
    /// Snapshots written in place, copied and skipped, summed.
    pub snapshots: [u64; 3],
}

/// Runs `2 × rounds` phases, the copying baseline first; `progress` hears of each before it runs.
pub fn run(
    base: &LoopConfig,
    rounds: usize,
    mut progress: impl FnMut(usize, SnapshotPath),
) -> Result<SnapshotPathRun, BenchError> {
    let mut phases = Vec::new();
    let order = (0..rounds).flat_map(|_| [SnapshotPath::Copy, SnapshotPath::InPlace]);
    for (index, path) in order.enumerate() {
        progress(index, path);
        let config = LoopConfig { snapshot_copy: path == SnapshotPath::Copy, ..base.clone() };
        phases.push((path, executive_loop::run(&config)?));
    }
    Ok(SnapshotPathRun { phases })
}

fn counter(results: &LoopResults, key: &str) -> u64 {
    results.executive["counters"][key].as_u64().unwrap_or(0)
}

impl SnapshotPathRun {
    fn of(&self, path: SnapshotPath) -> impl Iterator<Item = &LoopResults> {
        self.phases.iter().filter(move |(p, _)| *p == path).map(|(_, r)| r)
    }

    /// The figures of the phases of `path`.
    pub fn figures(&self, path: SnapshotPath) -> PathFigures {
        let phases: Vec<&LoopResults> = self.of(path).collect();
        let mut delivery = Latency::new();
        for phase in &phases {
            for t in &phase.observed {
                delivery.record_interval(t.woke_ns, t.received_ns);
            }
        }
        let ticks: u64 = phases.iter().map(|r| r.executive["ticks"].as_u64().unwrap_or(0)).sum();
        let sum = |key: &str| phases.iter().map(|r| counter(r, key)).sum::<u64>();
        let per_tick = |key: &str| if ticks > 0 { sum(key) as f64 / ticks as f64 } else { f64::NAN };
        PathFigures {
            tick: Figures::aggregate(&phases.iter().map(|r| Figures::of(r, "tick_ns")).collect::<Vec<_>>()),
            lateness: Figures::aggregate(&phases.iter().map(|r| Figures::of(r, "lateness_ns")).collect::<Vec<_>>()),
            delivery: delivery.summary(),
            loop_cpu_per_tick: per_tick("loop_cpu_ns"),
            io_cpu_per_tick: per_tick("io_cpu_ns"),
            loop_allocations: phases.iter().map(|r| r.executive["loop_allocations"].as_u64().unwrap_or(0)).sum(),
            snapshots: [sum("snapshots_in_place"), sum("snapshots_copied"), sum("snapshots_skipped")],
        }
    }
}

fn finite(x: f64) -> Value {
    if x.is_finite() { json!(x) } else { Value::Null }
}

/// The section of a snapshot-path run.
pub fn section(run: &SnapshotPathRun) -> Section {
    let (copy, in_place) = (run.figures(SnapshotPath::Copy), run.figures(SnapshotPath::InPlace));
    let us = |ns: f64| micros(ns.round() as u64);
    let mut text = format!(
        "Executive loop at 30 Hz: the snapshot copied by the I/O thread vs written in place\n{:<30} {:>10} {:>10} {:>10} {:>10}\n",
        "", "p50 µs", "p99 µs", "p99.9 µs", "max µs"
    );
    for (index, (path, results)) in run.phases.iter().enumerate() {
        let tick = Figures::of(results, "tick_ns");
        let delivery = results.delivery().summary();
        let ticks = results.executive["ticks"].as_u64().unwrap_or(0).max(1) as f64;
        text.push_str(&format!(
            "{:<30} {:>10} {:>10} {:>10} {:>10}   delivery p50 {} p99 {} µs, I/O {} µs per tick\n",
            format!("{index} {} tick", path.as_str()),
            us(tick.p50),
            us(tick.p99),
            us(tick.p999),
            us(tick.max),
            micros(delivery.p50),
            micros(delivery.p99),
            us(counter(results, "io_cpu_ns") as f64 / ticks)
        ));
    }
    let mut json_kinds = serde_json::Map::new();
    for (path, f) in [(SnapshotPath::Copy, &copy), (SnapshotPath::InPlace, &in_place)] {
        let name = path.as_str();
        for (what, fig) in [("tick", &f.tick), ("lateness", &f.lateness)] {
            text.push_str(&format!(
                "{:<30} {:>10} {:>10} {:>10} {:>10}\n",
                format!("all {name} {what}"),
                us(fig.p50),
                us(fig.p99),
                us(fig.p999),
                us(fig.max)
            ));
        }
        let d = &f.delivery;
        text.push_str(&format!(
            "{:<30} {:>10} {:>10} {:>10} {:>10}\n",
            format!("all {name} delivery"),
            micros(d.p50),
            micros(d.p99),
            micros(d.p999),
            micros(d.max)
        ));
        text.push_str(&format!(
            "{:<30} loop {} µs, I/O {} µs per tick; loop allocations {}; snapshots in place {}, copied {}, skipped {}\n",
            format!("all {name} CPU"),
            us(f.loop_cpu_per_tick),
            us(f.io_cpu_per_tick),
            f.loop_allocations,
            f.snapshots[0],
            f.snapshots[1],
            f.snapshots[2]
        ));
        json_kinds.insert(
            name.into(),
            json!({
                "tick_ns": f.tick, "lateness_ns": f.lateness,
                "delivery_ns": { "p50": d.p50, "p99": d.p99, "p999": d.p999, "max": d.max, "count": d.count },
                "loop_cpu_ns_per_tick": finite(f.loop_cpu_per_tick),
                "io_cpu_ns_per_tick": finite(f.io_cpu_per_tick),
                "loop_allocations": f.loop_allocations,
                "snapshots": { "in_place": f.snapshots[0], "copied": f.snapshots[1], "skipped": f.snapshots[2] },
            }),
        );
    }
    let ratios = json!({
        "tick_p50": finite(ratio(in_place.tick.p50, copy.tick.p50)),
        "tick_p99": finite(ratio(in_place.tick.p99, copy.tick.p99)),
        "delivery_p50": finite(ratio(in_place.delivery.p50 as f64, copy.delivery.p50 as f64)),
        "delivery_p99": finite(ratio(in_place.delivery.p99 as f64, copy.delivery.p99 as f64)),
        "io_cpu_per_tick": finite(ratio(in_place.io_cpu_per_tick, copy.io_cpu_per_tick)),
        "loop_cpu_per_tick": finite(ratio(in_place.loop_cpu_per_tick, copy.loop_cpu_per_tick)),
    });
    let r = |key: &str| times(ratios[key].as_f64().unwrap_or(f64::NAN));
    text.push_str(&format!(
        "in place ÷ copy: tick p50 {}, p99 {}; delivery p50 {}, p99 {}; CPU per tick loop {}, I/O {}\n",
        r("tick_p50"),
        r("tick_p99"),
        r("delivery_p50"),
        r("delivery_p99"),
        r("loop_cpu_per_tick"),
        r("io_cpu_per_tick")
    ));
    let markdown = format!(
        "Alternating phases (copy, in place, …) of `spoac executive --ticks N` with the make-drink group. \
         \"copy\": the loop writes the snapshot into a buffer that the I/O thread copies into shared memory \
         (`--snapshot-copy`, the baseline); \"in place\": the loop writes it into a sample the I/O thread \
         loaned. Tick and lateness per kind are the mean of the phases' percentiles (the maximum of the \
         maxima); delivery is loop wake-up → a sleeping reader holds the snapshot.\n\n```\n{text}```\n"
    );
    Section {
        title: "Executive loop: the snapshot in place".into(),
        text,
        markdown,
        json: json!({
            "bench": "loop-snapshot-paths",
            "phases": run.phases.iter().map(|(p, r)| json!({
                "path": p.as_str(),
                "tick_ns": Figures::of(r, "tick_ns"),
                "lateness_ns": Figures::of(r, "lateness_ns"),
                "counters": r.executive["counters"],
            })).collect::<Vec<_>>(),
            "copy": json_kinds.get("copy"),
            "in_place": json_kinds.get("in-place"),
            "ratio_in_place_to_copy": ratios,
        }),
        plots: Vec::new(),
    }
}

#[cfg(test)]
mod tests {
    use std::path::PathBuf;

    use super::*;
    use crate::executive_loop::ObservedTick;

    fn phase(path: SnapshotPath, tick_p99: u64, io_cpu: u64, delay: u64) -> (SnapshotPath, LoopResults) {
        let figures = |p99: u64| json!({ "p50": p99 / 2, "p99": p99, "p999": p99 + 1, "max": p99 * 3 });
        let copy = path == SnapshotPath::Copy;
        let results = LoopResults {
            config: LoopConfig {
                exe: PathBuf::new(),
                ticks: 10,
                load: 0,
                plan: false,
                record: None,
                snapshot_copy: copy,
            },
            executive: json!({
                "ticks": 10, "tick_ns": figures(tick_p99), "lateness_ns": figures(100), "loop_allocations": 0,
                "counters": {
                    "io_cpu_ns": io_cpu, "loop_cpu_ns": 1_000,
                    "snapshots_in_place": if copy { 0 } else { 10 }, "snapshots_copied": if copy { 10 } else { 0 },
                    "snapshots_skipped": 0,
                },
            }),
            baseline: Latency::new(),
            baseline_series: Vec::new(),
            baseline_missed: 0,
            baseline_fifo: false,
            start_ns: 0,
            observed: (0..10)
                .map(|t| ObservedTick { tick: t, woke_ns: 1_000 * t, received_ns: 1_000 * t + delay })
                .collect(),
            recorder: None,
        };
        (path, results)
    }

    #[test]
    fn the_ratios_compare_in_place_with_the_copying_baseline() {
        let run = SnapshotPathRun {
            phases: vec![
                phase(SnapshotPath::Copy, 200, 4_000, 80_000),
                phase(SnapshotPath::InPlace, 100, 1_000, 40_000),
                phase(SnapshotPath::Copy, 400, 4_000, 80_000),
                phase(SnapshotPath::InPlace, 200, 1_000, 40_000),
            ],
        };
        assert_eq!(run.figures(SnapshotPath::Copy).tick.p99, 300.0);
        assert_eq!(run.figures(SnapshotPath::Copy).io_cpu_per_tick, 400.0);
        assert_eq!(run.figures(SnapshotPath::InPlace).snapshots, [20, 0, 0]);
        let json = section(&run).json;
        assert_eq!(json["bench"], "loop-snapshot-paths");
        assert_eq!(json["ratio_in_place_to_copy"]["tick_p99"], 0.5);
        assert_eq!(json["ratio_in_place_to_copy"]["io_cpu_per_tick"], 0.25);
        let delivery = json["ratio_in_place_to_copy"]["delivery_p50"].as_f64().unwrap();
        assert!((delivery - 0.5).abs() < 0.01, "{delivery}");
        assert_eq!(json["phases"][1]["path"], "in-place");
    }

    #[test]
    fn no_copying_phase_gives_no_ratio() {
        let run = SnapshotPathRun { phases: vec![phase(SnapshotPath::InPlace, 1, 1, 1)] };
        assert!(section(&run).json["ratio_in_place_to_copy"]["tick_p99"].is_null());
    }
}
