//! Benchmark output: a [`Section`] per benchmark (text for the terminal, a JSON
//! object with every figure and ratio, Markdown, SVG plots), gathered into a
//! [`Report`] that prints or writes `report.md`, `report.json` and the plots to a
//! directory.

use std::path::{Path, PathBuf};

use serde_json::{Value, json};

use crate::executive_loop::LoopResults;
use crate::machine::Machine;
use crate::planner::{PlannerResults, TaskTiming};
use crate::rpc::{RpcService, TimedWait};
use crate::stats::{Latency, Ratio, Summary, micros, times};
use crate::transport::{Mode, PathKind, Size, TransportResults};
use spoac_plot::{Curve, Plot, Scale, Series, distribution_plot};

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
    table_row_with(first, summary, extra, true)
}

/// [`table_row`], with the p90 cell shown as `—` when the source has none.
pub fn table_row_with(first: &[String], summary: &Summary, extra: &[String], has_p90: bool) -> String {
    let mut figures = [summary.p50, summary.p90, summary.p99, summary.p999, summary.max].map(micros);
    if !has_p90 {
        figures[1] = "—".to_owned();
    }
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
    let scheduling = if results.cells.iter().all(|c| c.realtime) {
        "SCHED_FIFO"
    } else if config.realtime {
        "SCHED_FIFO asked, NOT granted for every cell"
    } else {
        "default scheduler"
    };
    let mut text = format!(
        "spoac bench transport: one-way latency, receiver CPU 0 / sender CPU 1 ({}, {scheduling}), warm-up {}, gap before each send {} µs busy / {} µs event\n\
         clock read overhead (two reads): p50 {} µs, p99.9 {} µs, max {} µs\n\n",
        if pinned { "pinned" } else { "NOT pinned: fewer than 2 CPUs or refused" },
        config.warmup,
        config.busy_gap_us,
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
        "* modes: `busy` = receiver spins on a non-blocking receive, the sender spins {} µs before each \
         send so that the receiver is back in its loop; `event` = receiver sleeps (iceoryx2 waitset on \
         the wake-up listener / blocking socket read / blocking channel receive), the sender sleeps {} µs \
         before each send so that the receiver really sleeps.\n\
         * clock read overhead (two back-to-back reads): p50 {} µs, p99.9 {} µs — the floor of every figure.\n\
         * scheduling: {scheduling}.\n\n",
        config.busy_gap_us,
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
            "realtime": cell.realtime,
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

    let p50 = |size| results.cell(PathKind::Iceoryx2, Mode::Busy, size).map(|c| c.latency.summary().p50);
    if let (Some(small), Some(full), Some(empty)) = (p50(Size::B64), p50(Size::Snapshot), p50(Size::EmptySnapshot)) {
        let (full_ratio, empty_ratio) = (full as f64 / small.max(1) as f64, empty as f64 / small.max(1) as f64);
        let reading = if empty_ratio <= 1.2 && full > empty {
            ": the transport itself is size-independent; what the full snapshot adds comes from the sender \
             having just written 178.5 KiB before the send"
        } else {
            ""
        };
        let line = format!(
            "size check (iceoryx2, busy, p50): 64 B {} µs, full snapshot {} µs, empty snapshot (the same \
             178.5 KiB sample, header written only) {} µs — full/64 B {}, empty/64 B {}{reading}.",
            micros(small),
            micros(full),
            micros(empty),
            times(full_ratio),
            times(empty_ratio)
        );
        text.push_str(&format!("\n{line}\n"));
        markdown.push_str(&format!("\n{line}\n"));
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
                    .filter(|c| c.path == path && c.mode == mode && c.size != Size::EmptySnapshot)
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
            "busy_gap_us": config.busy_gap_us,
            "realtime": config.realtime,
        },
        "clock_overhead_ns": summary_json(&clock),
        "cells": cells_json,
        "targets": targets,
    });
    Section { title: "Transport: one-way latency".into(), text, markdown, json, plots }
}

// ---------------------------------------------------------------- rpc

/// The request/response benchmark's section, with the timed-wait measurements.
pub fn rpc_section(services: &[RpcService], waits: &[TimedWait], requests: usize, warmup: usize) -> Section {
    let mut text = format!(
        "spoac bench rpc: round trips (client busy-polls on CPU 0, servers sleep on CPU 1), n recorded per row after {warmup} warm-up ({requests} requested for getActionConfig)\n\n"
    );
    text.push_str(&format!(
        "{:<16} {:<9} {:>7} | {:>9} {:>9} {:>9} {:>9} {:>9} (µs) | {:>9}  server\n",
        "service", "path", "n", "p50", "p90", "p99", "p99.9", "max", "/uds p50"
    ));
    let mut markdown = String::from(
        "Round trips from a client that busy-polls for the answer (CPU 0) to a server process that sleeps \
         until a request arrives (CPU 1). The socket baseline copies the same `#[repr(C)]` request and \
         response bytes (no encoding) through a `SOCK_STREAM` socket.\n\n",
    );
    markdown.push_str(&table_header(&["service", "path", "server"], &["÷ uds"]));
    let mut json_services = Vec::new();
    let mut curves = Vec::new();
    for service in services {
        let baseline = service.paths.iter().find(|p| p.transport == "uds").map(|p| p.latency.summary());
        let mut paths = Vec::new();
        for path in &service.paths {
            let s = path.latency.summary();
            let ratio = baseline.filter(|_| path.transport != "uds").map(|b| s.ratio_to(&b));
            let r = ratio.map_or("—".to_owned(), |r| times(r.p50));
            text.push_str(&format!(
                "{:<16} {:<9} {:>7} | {} (µs) | {:>9}  {}\n",
                service.name,
                path.transport,
                s.count,
                s.micros_row(),
                r,
                path.server
            ));
            markdown.push_str(&table_row(
                &[service.name.to_owned(), format!("`{}`", path.transport), path.server.clone()],
                &s,
                &[r],
            ));
            paths.push(json!({
                "transport": path.transport,
                "server": path.server,
                "round_trip_ns": summary_json(&s),
                "ratio_vs_uds": ratio_json(ratio),
            }));
            curves.push(curve(format!("{} {}", service.name, path.transport), &path.latency, path.transport == "uds"));
        }
        text.push_str(&format!(
            "  {}: request {} B, response {} B; {}\n",
            service.name, service.request_bytes, service.response_bytes, service.note
        ));
        json_services.push(json!({
            "service": service.name,
            "request_bytes": service.request_bytes,
            "response_bytes": service.response_bytes,
            "paths": paths,
            "note": service.note,
        }));
    }
    markdown.push('\n');
    for service in services {
        markdown.push_str(&format!(
            "* {}: request {} B, response {} B. {}\n",
            service.name, service.request_bytes, service.response_bytes, service.note
        ));
    }
    text.push_str("\ntimed waits with nothing to wake them (how long they really sleep):\n");
    markdown.push_str("\nTimed waits with nothing to wake them — how long they really sleep:\n\n");
    markdown.push_str(&table_header(&["wait", "timeout"], &[]));
    let mut json_waits = Vec::new();
    for wait in waits {
        let s = wait.slept.summary();
        let timeout = format!("{} ms", wait.timeout.as_millis());
        text.push_str(&format!("  {:<46} {:>6} → {} (µs)\n", wait.what, timeout, s.micros_row()));
        markdown.push_str(&table_row(&[format!("`{}`", wait.what), timeout], &s, &[]));
        json_waits.push(
            json!({ "wait": wait.what, "timeout_ns": wait.timeout.as_nanos() as u64, "slept_ns": summary_json(&s) }),
        );
    }
    markdown.push_str(
        "\n`Listener::timed_wait` blocks in a socket receive with `SO_RCVTIMEO`, which the kernel counts in \
         jiffies (CONFIG_HZ; 250 here = 4 ms): it sleeps about one to two jiffies longer than asked. The \
         waitset uses epoll's timeout and sleeps about what was asked.\n",
    );
    let plot = distribution_plot("request/response round trip", &curves);
    Section {
        title: "Request/response round trips".into(),
        text,
        markdown,
        json: json!({ "bench": "rpc", "requests": requests, "warmup": warmup, "services": json_services, "timed_waits": json_waits }),
        plots: vec![("rpc.svg".to_owned(), plot.render())],
    }
}

// ---------------------------------------------------------------- loop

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
        let label = phase.config.label();
        let tick = executive_summary(phase, "tick_ns");
        let late = executive_summary(phase, "lateness_ns");
        let base = phase.baseline.summary();
        let reconstructed_series = phase.reconstructed_lateness();
        let mut reconstructed = Latency::new();
        for (_, ns) in &reconstructed_series {
            reconstructed.record(*ns);
        }
        let rec = reconstructed.summary();
        let delivery = phase.delivery();
        let del = delivery.summary();
        let ratio = late.ratio_to(&base);
        let what = format!(
            "{} ticks, {} CPU burner(s), planner {}",
            phase.config.ticks,
            phase.config.load,
            if phase.config.plan { "working on make-drink" } else { "off" }
        );
        text.push_str(&format!("spoac bench loop [{label}]: {what}\n"));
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
        text.push_str(&row("executive tick time", &tick, false));
        text.push_str(&row("executive wake-up lateness", &late, false));
        text.push_str(&row("  reconstructed from snapshots", &rec, true));
        text.push_str(&row("baseline timer lateness", &base, true));
        text.push_str(&row("snapshot delivery to a reader", &del, true));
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
        let md_row = |name: &str, s: &Summary, extra: &[String], has_p90: bool| {
            table_row_with(&[label.clone(), name.to_owned()], s, extra, has_p90)
        };
        markdown.push_str(&md_row("executive tick time", &tick, &["".into(), "".into()], false));
        markdown.push_str(&md_row("executive wake-up lateness", &late, &[times(ratio.p50), times(ratio.p999)], false));
        let rr = rec.ratio_to(&base);
        markdown.push_str(&md_row("— reconstructed from snapshots", &rec, &[times(rr.p50), times(rr.p999)], true));
        markdown.push_str(&md_row("baseline timer lateness", &base, &["1.00×".into(), "1.00×".into()], true));
        markdown.push_str(&md_row("snapshot delivery to a reader", &del, &["".into(), "".into()], true));

        let mut series = vec![
            spoac_plot::Series {
                name: "executive (reconstructed)".into(),
                points: reconstructed_series.iter().map(|&(t, ns)| (t, ns.max(1) as f64 / 1e3)).collect(),
                dashed: false,
            },
            spoac_plot::Series {
                name: "bare timer thread".into(),
                points: phase.baseline_series.iter().map(|&(t, ns)| (t, ns.max(1) as f64 / 1e3)).collect(),
                dashed: true,
            },
        ];
        series.retain(|s| !s.points.is_empty());
        let plot = Plot {
            title: format!("wake-up lateness over time [{label}]"),
            x_label: "seconds since start".into(),
            y_label: "lateness (µs, log)".into(),
            x_scale: Scale::Linear,
            y_scale: Scale::Log,
            x_ticks: Vec::new(),
            series,
        };
        plots.push((format!("loop-{label}-lateness.svg"), plot.render()));
        let curves = vec![
            curve("executive lateness (reconstructed)".into(), &reconstructed, false),
            curve("bare timer lateness".into(), &phase.baseline, true),
            curve("snapshot delivery".into(), &delivery, false),
        ];
        plots.push((
            format!("loop-{label}-distribution.svg"),
            distribution_plot(&format!("loop latencies [{label}]"), &curves).render(),
        ));
        json_phases.push(json!({
            "phase": label,
            "ticks": phase.config.ticks,
            "load_processes": phase.config.load,
            "planner_working": phase.config.plan,
            "executive": phase.executive,
            "executive_lateness_reconstructed_ns": summary_json(&rec),
            "baseline_timer_lateness_ns": summary_json(&base),
            "baseline_missed_deadlines": phase.baseline_missed,
            "baseline_realtime_scheduling": phase.baseline_fifo,
            "snapshot_delivery_ns": summary_json(&del),
            "snapshots_observed": phase.observed.len(),
            "snapshots_missed_by_reader": phase.missed_snapshots(),
            "lateness_ratio_vs_baseline": ratio_json(Some(ratio)),
            "reconstructed_ratio_vs_baseline": ratio_json(Some(rr)),
        }));
    }
    Section {
        title: "Executive loop at 30 Hz".into(),
        text,
        markdown,
        json: json!({ "bench": "loop", "phases": json_phases }),
        plots,
    }
}

// ---------------------------------------------------------------- planner

fn mode_name(mode: spoac_planner::SearchMode) -> &'static str {
    match mode {
        spoac_planner::SearchMode::Optimal => "optimal",
        spoac_planner::SearchMode::Satisficing => "satisficing",
    }
}

fn timing_json(t: &TaskTiming) -> Value {
    json!({ "task": t.task, "mode": mode_name(t.mode), "plan_length": t.plan_length, "time_ns": summary_json(&t.latency.summary()) })
}

/// The planner benchmark's section.
pub fn planner_section(results: &PlannerResults) -> Section {
    let mut text = format!(
        "spoac bench planner: {} runs per make-drink task and mode (compile + ground + search, parse excluded)\n\n",
        results.runs
    );
    text.push_str(&format!(
        "{:<28} {:<11} {:>4} {:>6} | {:>9} {:>9} {:>9} {:>9} {:>9} (µs) | {:>11}\n",
        "task", "mode", "len", "n", "p50", "p90", "p99", "p99.9", "max", "÷ satisf."
    ));
    let mut markdown = String::from(
        "Make-drink tasks (thesis 5.4, `planner/fixtures/armar3/`), optimal A* against greedy best-first \
         (satisficing) on the same task in the same run. Times include compiling, grounding and search; \
         parsing is excluded.\n\n",
    );
    markdown.push_str(&table_header(&["task", "mode", "plan length"], &["÷ satisficing p50"]));
    let mut curves = Vec::new();
    let mut make_drink = Vec::new();
    for (optimal, satisficing) in &results.make_drink {
        let ratio = optimal.latency.summary().ratio_to(&satisficing.latency.summary());
        for (t, r) in [(optimal, times(ratio.p50)), (satisficing, "1.00×".to_owned())] {
            let s = t.latency.summary();
            text.push_str(&format!(
                "{:<28} {:<11} {:>4} {:>6} | {} (µs) | {:>11}\n",
                t.task,
                mode_name(t.mode),
                t.plan_length,
                s.count,
                s.micros_row(),
                r
            ));
            markdown.push_str(&table_row(
                &[t.task.clone(), mode_name(t.mode).into(), t.plan_length.to_string()],
                &s,
                &[r],
            ));
        }
        curves.push(curve(format!("{} optimal", optimal.task), &optimal.latency, false));
        make_drink.push(json!({
            "optimal": timing_json(optimal),
            "satisficing": timing_json(satisficing),
            "ratio_optimal_vs_satisficing": ratio_json(Some(ratio)),
        }));
    }
    if !results.ipc.is_empty() {
        text.push_str("\nIPC instances (in process):\n");
        markdown.push_str("\nIPC instances, in process:\n\n");
        markdown.push_str(&table_header(&["instance", "mode", "plan length"], &[]));
    }
    for t in &results.ipc {
        let s = t.latency.summary();
        text.push_str(&format!(
            "{:<28} {:<11} {:>4} {:>6} | {} (µs)\n",
            t.task,
            mode_name(t.mode),
            t.plan_length,
            s.count,
            s.micros_row()
        ));
        markdown.push_str(&table_row(&[t.task.clone(), mode_name(t.mode).into(), t.plan_length.to_string()], &s, &[]));
    }
    if let Some(note) = &results.ipc_note {
        text.push_str(&format!("note: {note}\n"));
        markdown.push_str(&format!("\nNote: {note}\n"));
    }
    match &results.fd {
        Some(fd) => {
            text.push_str(&format!("\nFast Downward comparison ({}):\n{}\n", fd.command, fd.summary));
            markdown.push_str(&format!(
                "\nFast Downward comparison (`{}`{}):\n\n```text\n{}\n```\n",
                fd.command,
                if fd.success { "" } else { ", FAILED" },
                fd.summary
            ));
        }
        None => markdown.push_str(
            "\nThe Fast Downward comparison on the whole IPC set is opt-in: `spoac bench planner --fd` \
             (runs `scripts/planner-vs-fd.py`, which needs a venv and a release build).\n",
        ),
    }
    let plot = distribution_plot("make-drink planning time (optimal)", &curves);
    Section {
        title: "Planner".into(),
        text,
        markdown,
        json: json!({
            "bench": "planner",
            "runs": results.runs,
            "make_drink": make_drink,
            "ipc": results.ipc.iter().map(timing_json).collect::<Vec<_>>(),
            "ipc_note": results.ipc_note,
            "fast_downward": results.fd.as_ref().map(|fd| json!({ "command": fd.command, "success": fd.success, "summary": fd.summary })),
        }),
        plots: vec![("planner.svg".to_owned(), plot.render())],
    }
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
