//! Benchmark output: a [`Section`] per benchmark (text for the terminal, a JSON
//! object with every figure and ratio, Markdown, SVG plots), gathered into a
//! [`Report`] that prints or writes `report.md`, `report.json` and the plots to a
//! directory.

use std::path::{Path, PathBuf};

use serde_json::{Value, json};

use crate::bench::machine::Machine;
use crate::bench::stats::{Latency, Ratio, Summary, micros, times};
use crate::bench::svg::{Curve, Plot, Scale, Series, distribution_plot};
use crate::bench::transport::{Mode, PathKind, Size, TransportResults};

/// The output of one benchmark.
#[derive(Debug, Clone)]
pub struct Section {
    /// Heading (`Transport: one-way latency`).
    pub title: String,
    /// Terminal text.
    pub text: String,
    /// Markdown body (without the heading).
    pub markdown: String,
    /// Every figure and ratio.
    pub json: Value,
    /// (file name, SVG document).
    pub plots: Vec<(String, String)>,
}

/// Several sections with the machine they ran on.
#[derive(Debug, Clone)]
pub struct Report {
    /// Where and under what load.
    pub machine: Machine,
    /// The benchmarks, in run order.
    pub sections: Vec<Section>,
}

impl Report {
    /// Every figure as one JSON object: `{"machine": …, "<key>": …}`.
    pub fn json(&self) -> Value {
        let mut object = serde_json::Map::new();
        object.insert("machine".into(), serde_json::to_value(&self.machine).unwrap_or(Value::Null));
        for section in &self.sections {
            let key = section.json.get("bench").and_then(Value::as_str).unwrap_or("section").to_owned();
            object.insert(key, section.json.clone());
        }
        Value::Object(object)
    }

    /// The Markdown report.
    pub fn markdown(&self) -> String {
        let mut out = String::from("# SPOAC latency benchmarks\n\n## Machine\n\n");
        out.push_str(&self.machine.markdown());
        for section in &self.sections {
            out.push_str(&format!("\n## {}\n\n{}\n", section.title, section.markdown.trim_end()));
            for (file, _) in &section.plots {
                out.push_str(&format!("\n![{file}]({file})\n"));
            }
        }
        out
    }

    /// Writes `report.md`, `report.json` and every plot into `dir` (created if
    /// missing); returns the files written.
    pub fn write(&self, dir: &Path) -> std::io::Result<Vec<PathBuf>> {
        std::fs::create_dir_all(dir)?;
        let mut written = Vec::new();
        let mut put = |name: &str, contents: &str| -> std::io::Result<()> {
            let path = dir.join(name);
            std::fs::write(&path, contents)?;
            written.push(path);
            Ok(())
        };
        put("report.md", &self.markdown())?;
        put("report.json", &(serde_json::to_string_pretty(&self.json()).unwrap_or_default() + "\n"))?;
        for section in &self.sections {
            for (file, svg) in &section.plots {
                put(file, svg)?;
            }
        }
        Ok(written)
    }
}

/// A summary as JSON (ns).
pub fn summary_json(summary: &Summary) -> Value {
    serde_json::to_value(summary).unwrap_or(Value::Null)
}

/// A ratio as JSON (NaN becomes null).
pub fn ratio_json(ratio: Option<Ratio>) -> Value {
    match ratio {
        Some(r) => {
            let f = |v: f64| if v.is_finite() { json!(v) } else { Value::Null };
            json!({ "p50": f(r.p50), "p90": f(r.p90), "p99": f(r.p99), "p999": f(r.p999), "max": f(r.max) })
        }
        None => Value::Null,
    }
}

/// The Markdown header of a percentile table with `extra` columns.
pub fn table_header(first: &[&str], extra: &[&str]) -> String {
    let columns: Vec<&str> = first
        .iter()
        .copied()
        .chain(["n", "p50 µs", "p90 µs", "p99 µs", "p99.9 µs", "max µs"])
        .chain(extra.iter().copied())
        .collect();
    format!("| {} |\n|{}|\n", columns.join(" | "), columns.iter().map(|_| "---").collect::<Vec<_>>().join("|"))
}

/// A Markdown table row of percentiles after `first` cells and before `extra`.
pub fn table_row(first: &[String], summary: &Summary, extra: &[String]) -> String {
    let figures = [summary.p50, summary.p90, summary.p99, summary.p999, summary.max].map(micros);
    let cells: Vec<String> = first
        .iter()
        .cloned()
        .chain(std::iter::once(summary.count.to_string()))
        .chain(figures)
        .chain(extra.iter().cloned())
        .collect();
    format!("| {} |\n", cells.join(" | "))
}

/// A distribution curve for [`distribution_plot`].
pub fn curve(name: String, latency: &Latency, dashed: bool) -> Curve {
    (name, latency.curve(), dashed)
}

// ---------------------------------------------------------------- transport

fn cell_name(path: PathKind, mode: Mode) -> String {
    format!("{} {}", path.as_str(), mode.as_str())
}

/// The transport benchmark's section.
pub fn transport_section(results: &TransportResults) -> Section {
    let clock = results.clock.summary();
    let config = &results.config;
    let pinned = results.cells.iter().all(|c| c.pinned);
    let mut text = format!(
        "spoac bench transport: one-way latency, receiver CPU 0 / sender CPU 1 ({}), warm-up {}, event gap {} µs\n\
         clock read overhead (two reads): p50 {} µs, p99.9 {} µs, max {} µs\n\n",
        if pinned { "pinned" } else { "NOT pinned: fewer than 2 CPUs or refused" },
        config.warmup,
        config.event_gap_us,
        micros(clock.p50),
        micros(clock.p999),
        micros(clock.max),
    );
    text.push_str(&format!(
        "{:<9} {:<13} {:<6} {:>7} {:>8} | {:>9} {:>9} {:>9} {:>9} {:>9} (µs) | {:>9} {:>9}\n",
        "size", "path", "mode", "n", "wire B", "p50", "p90", "p99", "p99.9", "max", "/uds p50", "/xbeam p50"
    ));
    let mut markdown = String::new();
    markdown.push_str(
        "One-way latency: the sender writes `CLOCK_MONOTONIC` into the payload just before the send, the \
         receiver reads the clock as soon as it holds the message (a sample, a decoded document, a box). \
         Sender and receiver are pinned to different CPUs; sending is paced (the next message goes only \
         after the receiver handled the previous one), so nothing queues.\n\n",
    );
    for path in PathKind::ALL {
        if results.cells.iter().any(|c| c.path == path) {
            markdown.push_str(&format!("* `{}`: {}\n", path.as_str(), path.description()));
        }
    }
    markdown.push_str(&format!(
        "* modes: `busy` = receiver spins on a non-blocking receive; `event` = receiver sleeps (iceoryx2 \
         waitset on the wake-up listener / blocking socket read / blocking channel receive), the sender \
         pauses {} µs before each send so that it really sleeps.\n\
         * clock read overhead (two back-to-back reads): p50 {} µs, p99.9 {} µs — the floor of every figure.\n\n",
        config.event_gap_us,
        micros(clock.p50),
        micros(clock.p999)
    ));
    markdown.push_str(&table_header(&["size", "path", "mode"], &["wire bytes", "÷ uds p50", "÷ crossbeam p50"]));
    let mut cells_json = Vec::new();
    for cell in &results.cells {
        let s = cell.latency.summary();
        let vs_uds = results.ratio(cell, PathKind::Uds).filter(|_| cell.path != PathKind::Uds);
        let vs_floor = results.ratio(cell, PathKind::Crossbeam).filter(|_| cell.path != PathKind::Crossbeam);
        let vs_small = results.cell(cell.path, cell.mode, Size::B64).map(|b| s.ratio_to(&b.latency.summary()));
        let r = |ratio: Option<Ratio>| ratio.map_or("—".to_owned(), |r| times(r.p50));
        text.push_str(&format!(
            "{:<9} {:<13} {:<6} {:>7} {:>8} | {} (µs) | {:>9} {:>9}\n",
            cell.size.label(),
            cell.path.as_str(),
            cell.mode.as_str(),
            s.count,
            cell.wire_bytes,
            s.micros_row(),
            r(vs_uds),
            r(vs_floor)
        ));
        markdown.push_str(&table_row(
            &[cell.size.label().to_owned(), format!("`{}`", cell.path.as_str()), cell.mode.as_str().to_owned()],
            &s,
            &[cell.wire_bytes.to_string(), r(vs_uds), r(vs_floor)],
        ));
        cells_json.push(json!({
            "path": cell.path.as_str(),
            "path_description": cell.path.description(),
            "mode": cell.mode.as_str(),
            "size": cell.size.as_str(),
            "payload_bytes": cell.size.bytes(),
            "wire_bytes": cell.wire_bytes,
            "pinned": cell.pinned,
            "latency_ns": summary_json(&s),
            "ratio_vs_uds": ratio_json(vs_uds),
            "ratio_vs_crossbeam": ratio_json(vs_floor),
            "ratio_vs_64B": ratio_json(vs_small),
        }));
    }
    let targets = results.targets();
    text.push_str("\ntargets (SPOAC transport, busy-polling, full snapshot):\n");
    markdown.push_str(
        "\nTargets (issue 9), judged on the `iceoryx2` path (SPOAC's transport), busy-polling, full snapshot:\n\n\
         | target | wanted | measured | |\n|---|---|---|---|\n",
    );
    for t in &targets {
        let verdict = match t.met {
            Some(true) => "met",
            Some(false) => "MISSED",
            None => "not measured",
        };
        text.push_str(&format!("  {:<32} {:<20} {:<60} {verdict}\n", t.name, t.target, t.measured));
        markdown.push_str(&format!("| {} | {} | {} | {verdict} |\n", t.name, t.target, t.measured));
    }

    let mut plots = Vec::new();
    let sizes: Vec<Size> = Size::ALL.into_iter().filter(|s| results.cells.iter().any(|c| c.size == *s)).collect();
    for size in &sizes {
        let curves: Vec<_> = results
            .cells
            .iter()
            .filter(|c| c.size == *size)
            .map(|c| curve(cell_name(c.path, c.mode), &c.latency, c.mode == Mode::Event))
            .collect();
        let title = format!("one-way latency, {} ({} B)", size.label(), size.bytes());
        plots.push((format!("transport-{}.svg", size.as_str()), distribution_plot(&title, &curves).render()));
    }
    if sizes.len() > 1 {
        let mut series = Vec::new();
        for path in PathKind::ALL {
            for mode in Mode::ALL {
                let points: Vec<(f64, f64)> = results
                    .cells
                    .iter()
                    .filter(|c| c.path == path && c.mode == mode)
                    .map(|c| (c.size.bytes() as f64, c.latency.summary().p50 as f64 / 1e3))
                    .collect();
                if !points.is_empty() {
                    series.push(Series { name: cell_name(path, mode), points, dashed: mode == Mode::Event });
                }
            }
        }
        let plot = Plot {
            title: "p50 one-way latency against payload size".into(),
            x_label: "payload bytes (log)".into(),
            y_label: "p50 latency (µs, log)".into(),
            x_scale: Scale::Log,
            y_scale: Scale::Log,
            x_ticks: Vec::new(),
            series,
        };
        plots.push(("transport-size.svg".to_owned(), plot.render()));
    }
    let json = json!({
        "bench": "transport",
        "config": {
            "paths": config.paths.iter().map(|p| p.as_str()).collect::<Vec<_>>(),
            "modes": config.modes.iter().map(|m| m.as_str()).collect::<Vec<_>>(),
            "sizes": config.sizes.iter().map(|s| s.as_str()).collect::<Vec<_>>(),
            "busy_samples": config.busy_samples,
            "event_samples": config.event_samples,
            "warmup": config.warmup,
            "event_gap_us": config.event_gap_us,
        },
        "clock_overhead_ns": summary_json(&clock),
        "cells": cells_json,
        "targets": targets,
    });
    Section { title: "Transport: one-way latency".into(), text, markdown, json, plots }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_rows_have_as_many_cells_as_the_header() {
        let header = table_header(&["a", "b"], &["x"]);
        let mut latency = Latency::new();
        latency.record(1234);
        let row = table_row(&["1".into(), "2".into()], &latency.summary(), &["y".into()]);
        let count = |line: &str| line.matches('|').count();
        assert_eq!(count(header.lines().next().unwrap()), count(row.trim_end()));
    }

    #[test]
    fn ratios_that_are_undefined_become_null() {
        let r = Ratio { p50: 2.0, p90: f64::NAN, p99: 1.0, p999: 1.0, max: f64::INFINITY };
        let v = ratio_json(Some(r));
        assert_eq!(v["p50"], json!(2.0));
        assert!(v["p90"].is_null() && v["max"].is_null());
        assert!(ratio_json(None).is_null());
    }
}
