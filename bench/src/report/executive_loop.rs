//! The loop benchmark's section: per phase (idle, under load) the executive's
//! tick time and lateness beside the bare timer thread, the lateness
//! reconstructed from the snapshots, the snapshot delivery, and the plots.

use serde_json::{Value, json};
use spoac_plot::{Plot, Scale, Series, distribution_plot};

use super::{Section, curve, ratio_json, summary_json, table_header, table_row_with};
use crate::executive_loop::LoopResults;
use crate::stats::{Latency, Summary, micros, times};

/// The executive's own figures (its `LoopStats` have no p90 and no minimum).
fn executive_summary(results: &LoopResults, group: &str) -> Summary {
    let f = |key: &str| results.executive_figure(group, key).unwrap_or(0);
    Summary {
        count: results.executive.get("ticks").and_then(Value::as_u64).unwrap_or(0),
        min: 0,
        p50: f("p50"),
        p90: 0,
        p99: f("p99"),
        p999: f("p999"),
        max: f("max"),
        mean: f64::NAN,
        negative: 0,
    }
}

/// The loop benchmark's section, one phase (idle, under load) per result.
pub fn loop_section(phases: &[LoopResults]) -> Section {
    let mut text = String::new();
    let mut markdown = String::from(
        "The executive's 30 Hz loop (`spoac executive --ticks N`) with `spoac ltm`, `spoac sim` and — when \
         the planner works — `spoac planner` on the make-drink goal, beside a bare thread of the benchmark \
         process that only sleeps to the same absolute 30 Hz deadlines (the baseline). The executive's tick \
         time and lateness are its own HDR statistics (its `LoopStats` carry no p90: shown as —). \
         \"reconstructed\" lateness comes from a reader sleeping on `cea/snapshot`: the snapshots' wake-up \
         times against the 30 Hz grid, aligned to the executive's own p50. \"snapshot delivery\" is loop \
         wake-up → that reader holds the snapshot (tick compute + hand-off + I/O thread + iceoryx2 + wake-up).\n\n",
    );
    markdown.push_str(&table_header(&["phase", "what"], &["÷ baseline p50", "÷ baseline p99.9"]));
    let mut json_phases = Vec::new();
    let mut plots = Vec::new();
    for phase in phases {
        let figures = PhaseFigures::of(phase);
        text.push_str(&figures.text(phase));
        markdown.push_str(&figures.markdown_rows(phase));
        plots.extend(figures.plots(phase));
        json_phases.push(figures.json(phase));
    }
    Section {
        title: "Executive loop at 30 Hz".into(),
        text,
        markdown,
        json: json!({ "bench": "loop", "phases": json_phases }),
        plots,
    }
}

/// What one phase measured, summarised.
struct PhaseFigures {
    label: String,
    tick: Summary,
    late: Summary,
    base: Summary,
    reconstructed_series: Vec<(f64, u64)>,
    reconstructed: Latency,
    rec: Summary,
    delivery: Latency,
    del: Summary,
}

impl PhaseFigures {
    fn of(phase: &LoopResults) -> PhaseFigures {
        let reconstructed_series = phase.reconstructed_lateness();
        let mut reconstructed = Latency::new();
        for (_, ns) in &reconstructed_series {
            reconstructed.record(*ns);
        }
        let delivery = phase.delivery();
        PhaseFigures {
            label: phase.config.label(),
            tick: executive_summary(phase, "tick_ns"),
            late: executive_summary(phase, "lateness_ns"),
            base: phase.baseline.summary(),
            rec: reconstructed.summary(),
            reconstructed_series,
            reconstructed,
            del: delivery.summary(),
            delivery,
        }
    }

    fn text(&self, phase: &LoopResults) -> String {
        let ratio = self.late.ratio_to(&self.base);
        let what = format!(
            "{} ticks, {} CPU burner(s), planner {}",
            phase.config.ticks,
            phase.config.load,
            if phase.config.plan { "working on make-drink" } else { "off" }
        );
        let mut text = format!("spoac bench loop [{}]: {what}\n", self.label);
        text.push_str(&format!(
            "  {:<34} {:>9} {:>9} {:>9} {:>9} {:>9} (µs)\n",
            "", "p50", "p90", "p99", "p99.9", "max"
        ));
        let row = |name: &str, s: &Summary, has_p90: bool| {
            let p90 = if has_p90 { micros(s.p90) } else { "—".to_owned() };
            format!(
                "  {name:<34} {:>9} {:>9} {:>9} {:>9} {:>9}\n",
                micros(s.p50),
                p90,
                micros(s.p99),
                micros(s.p999),
                micros(s.max)
            )
        };
        text.push_str(&row("executive tick time", &self.tick, false));
        text.push_str(&row("executive wake-up lateness", &self.late, false));
        text.push_str(&row("  reconstructed from snapshots", &self.rec, true));
        text.push_str(&row("baseline timer lateness", &self.base, true));
        text.push_str(&row("snapshot delivery to a reader", &self.del, true));
        text.push_str(&format!(
            "  lateness ÷ baseline: p50 {}, p99 {}, p99.9 {}, max {}\n",
            times(ratio.p50),
            times(ratio.p99),
            times(ratio.p999),
            times(ratio.max)
        ));
        text.push_str(&format!(
            "  missed deadlines: executive {}, baseline {}; overruns {}; loop allocations {}; snapshots missed by the reader {}; {}\n\n",
            phase.executive["missed_deadlines"],
            phase.baseline_missed,
            phase.executive["overruns"],
            phase.executive["loop_allocations"],
            phase.missed_snapshots(),
            phase.executive["realtime"].as_str().unwrap_or("")
        ));
        text
    }

    fn markdown_rows(&self, _phase: &LoopResults) -> String {
        let ratio = self.late.ratio_to(&self.base);
        let rr = self.rec.ratio_to(&self.base);
        let row = |name: &str, s: &Summary, extra: &[String], has_p90: bool| {
            table_row_with(&[self.label.clone(), name.to_owned()], s, extra, has_p90)
        };
        let none = || ["".to_owned(), "".to_owned()];
        [
            row("executive tick time", &self.tick, &none(), false),
            row("executive wake-up lateness", &self.late, &[times(ratio.p50), times(ratio.p999)], false),
            row("— reconstructed from snapshots", &self.rec, &[times(rr.p50), times(rr.p999)], true),
            row("baseline timer lateness", &self.base, &["1.00×".into(), "1.00×".into()], true),
            row("snapshot delivery to a reader", &self.del, &none(), true),
        ]
        .concat()
    }

    fn plots(&self, phase: &LoopResults) -> [(String, String); 2] {
        let label = &self.label;
        let mut series = vec![
            Series {
                name: "executive (reconstructed)".into(),
                points: self.reconstructed_series.iter().map(|&(t, ns)| (t, ns.max(1) as f64 / 1e3)).collect(),
                dashed: false,
            },
            Series {
                name: "bare timer thread".into(),
                points: phase.baseline_series.iter().map(|&(t, ns)| (t, ns.max(1) as f64 / 1e3)).collect(),
                dashed: true,
            },
        ];
        series.retain(|s| !s.points.is_empty());
        let over_time = Plot {
            title: format!("wake-up lateness over time [{label}]"),
            x_label: "seconds since start".into(),
            y_label: "lateness (µs, log)".into(),
            x_scale: Scale::Linear,
            y_scale: Scale::Log,
            series,
            ..Plot::default()
        };
        let curves = vec![
            curve("executive lateness (reconstructed)".into(), &self.reconstructed, false),
            curve("bare timer lateness".into(), &phase.baseline, true),
            curve("snapshot delivery".into(), &self.delivery, false),
        ];
        [
            (format!("loop-{label}-lateness.svg"), over_time.render()),
            (
                format!("loop-{label}-distribution.svg"),
                distribution_plot(&format!("loop latencies [{label}]"), &curves).render(),
            ),
        ]
    }

    fn json(&self, phase: &LoopResults) -> Value {
        json!({
            "phase": self.label,
            "ticks": phase.config.ticks,
            "load_processes": phase.config.load,
            "planner_working": phase.config.plan,
            "executive": phase.executive,
            "executive_lateness_reconstructed_ns": summary_json(&self.rec),
            "baseline_timer_lateness_ns": summary_json(&self.base),
            "baseline_missed_deadlines": phase.baseline_missed,
            "baseline_realtime_scheduling": phase.baseline_fifo,
            "snapshot_delivery_ns": summary_json(&self.del),
            "snapshots_observed": phase.observed.len(),
            "snapshots_missed_by_reader": phase.missed_snapshots(),
            "lateness_ratio_vs_baseline": ratio_json(Some(self.late.ratio_to(&self.base))),
            "reconstructed_ratio_vs_baseline": ratio_json(Some(self.rec.ratio_to(&self.base))),
        })
    }
}
