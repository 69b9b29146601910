//! The transport benchmark's section: a row per cell with its ratios to the
//! Unix socket and to crossbeam, the targets, the size check and the plots.

use serde_json::{Value, json};
use spoac_plot::{Plot, Scale, Series, distribution_plot};

use super::{Section, curve, ratio_json, summary_json, table_header, table_row};
use crate::stats::{Ratio, Summary, micros, times};
use crate::transport::{Cell, Mode, PathKind, Size, TargetCheck, TransportResults};

fn cell_name(path: PathKind, mode: Mode) -> String {
    format!("{} {}", path.as_str(), mode.as_str())
}

/// The transport benchmark's section.
pub fn transport_section(results: &TransportResults) -> Section {
    let clock = results.clock.summary();
    let (mut text, mut markdown) = introduction(results, &clock);
    let cells_json: Vec<Value> =
        results.cells.iter().map(|cell| cell_row(results, cell, &mut text, &mut markdown)).collect();
    let targets = results.targets();
    targets_table(&targets, &mut text, &mut markdown);
    if let Some(line) = size_check(results) {
        text.push_str(&format!("\n{line}\n"));
        markdown.push_str(&format!("\n{line}\n"));
    }
    let config = &results.config;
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
    Section { title: "Transport: one-way latency".into(), text, markdown, json, plots: plots(results) }
}

/// The terminal header and the Markdown text before the table.
fn introduction(results: &TransportResults, clock: &Summary) -> (String, String) {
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
    let mut markdown = String::from(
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
    // ÷ uds: handing over a sample through shared memory vs encoding + sending +
    // decoding it over a Unix socket; ÷ crossbeam: vs an in-process channel.
    markdown.push_str(&table_header(
        &["size", "path", "mode"],
        &["wire bytes", "÷ uds p50 (hand over vs encode+send+decode)", "÷ crossbeam p50"],
    ));
    (text, markdown)
}

/// One cell's terminal and Markdown rows; its JSON.
fn cell_row(results: &TransportResults, cell: &Cell, text: &mut String, markdown: &mut String) -> Value {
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
    json!({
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
    })
}

fn targets_table(targets: &[TargetCheck], text: &mut String, markdown: &mut String) {
    text.push_str("\ntargets (SPOAC transport, busy-polling, full snapshot):\n");
    markdown.push_str(
        "\nTargets, judged on the `iceoryx2` path (SPOAC's transport), busy-polling, full snapshot:\n\n\
         | target | wanted | measured | |\n|---|---|---|---|\n",
    );
    for t in targets {
        let verdict = match t.met {
            Some(true) => "met",
            Some(false) => "MISSED",
            None => "not measured",
        };
        text.push_str(&format!("  {:<32} {:<20} {:<60} {verdict}\n", t.name, t.target, t.measured));
        markdown.push_str(&format!("| {} | {} | {} | {verdict} |\n", t.name, t.target, t.measured));
    }
}

/// Whether the transport itself depends on the payload size: 64 B, full and
/// empty snapshot on SPOAC's path, busy-polling.
fn size_check(results: &TransportResults) -> Option<String> {
    let p50 = |size| results.cell(PathKind::Iceoryx2, Mode::Busy, size).map(|c| c.latency.summary().p50);
    let (small, full, empty) = (p50(Size::B64)?, p50(Size::Snapshot)?, p50(Size::EmptySnapshot)?);
    let (full_ratio, empty_ratio) = (full as f64 / small.max(1) as f64, empty as f64 / small.max(1) as f64);
    let reading = if empty_ratio <= 1.2 && full > empty {
        ": the transport itself is size-independent; what the full snapshot adds comes from the sender \
         having just written 178.5 KiB before the send"
    } else {
        ""
    };
    Some(format!(
        "size check (iceoryx2, busy, p50): 64 B {} µs, full snapshot {} µs, empty snapshot (the same \
         178.5 KiB sample, header written only) {} µs — full/64 B {}, empty/64 B {}{reading}.",
        micros(small),
        micros(full),
        micros(empty),
        times(full_ratio),
        times(empty_ratio)
    ))
}

/// A distribution plot per size, and p50 against the size when there are several.
fn plots(results: &TransportResults) -> Vec<(String, String)> {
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
            series,
            ..Plot::default()
        };
        plots.push(("transport-size.svg".to_owned(), plot.render()));
    }
    plots
}
