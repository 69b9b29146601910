//! The soak's Markdown report: header, verdicts, totals, one row per window,
//! tasks, replan causes, faults, growth, host stalls and the plots, then how each
//! verdict is judged.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use super::verdicts::{
    FD_FLOOR, Invariant, MAX_GROWTH_PERCENT_PER_HOUR, MIN_GROWTH_SAMPLES, MIN_GROWTH_SPAN_S, RSS_FLOOR_KIB,
    SHM_FLOOR_BYTES, SeriesGrowth,
};
use super::{RunInfo, mib};
use crate::record::{HOST_STALL_MATCH_S, Records, TaskOutcome, Totals, Window, cause_key};

/// Host stalls listed in the report (the rest are in `records.json`).
pub const MAX_LISTED_STALLS: usize = 50;

/// The Markdown report.
pub fn markdown(
    info: &RunInfo,
    records: &Records,
    totals: &Totals,
    invariants: &[Invariant],
    growth: &[SeriesGrowth],
    windows: &[Window],
    plots: &[(&str, &str)],
) -> String {
    let mut md = String::new();
    header(&mut md, info, totals);
    verdicts(&mut md, invariants);
    totals_list(&mut md, totals);
    windows_table(&mut md, windows);
    tasks_table(&mut md, records);
    replan_causes(&mut md, records);
    faults_table(&mut md, records);
    growth_table(&mut md, growth);
    host_stalls(&mut md, records, totals);
    if !records.unexpected_exits.is_empty() {
        let _ = writeln!(md, "\n## Unexpected exits\n");
        for (t, name, what) in &records.unexpected_exits {
            let _ = writeln!(md, "* {t:.1} s: {name}: {what}");
        }
    }
    let _ = writeln!(md, "\n## Plots\n");
    for (file, title) in plots {
        let _ = writeln!(md, "![{title}]({file})\n");
    }
    how_judged(&mut md);
    md
}

fn header(md: &mut String, info: &RunInfo, totals: &Totals) {
    let _ = writeln!(md, "# Soak report — group {}\n", info.group);
    let _ = writeln!(md, "* command: `{}`", info.command);
    let _ = writeln!(
        md,
        "* seed {}, asked duration {:.0} s, ran {:.0} s, windows of {:.0} s, growth warm-up {:.0} s",
        info.seed, info.duration_s, totals.elapsed_s, info.window_s, info.warmup_s
    );
    if info.clock == "virtual" {
        let _ = writeln!(
            md,
            "* clock: virtual — every time in this report is the group's virtual time; the run took {:.0} s of wall \
             time ({:.1}× faster than real time)",
            info.wall_s,
            if info.wall_s > 0.0 { totals.elapsed_s / info.wall_s } else { 0.0 }
        );
    }
    let _ = writeln!(md, "* fault plan: `{}`", if info.faults.is_empty() { "none" } else { &info.faults });
    let _ = writeln!(
        md,
        "* host: {}; executive under SCHED_FIFO: {}\n",
        info.host,
        info.realtime.map_or("unknown", |r| if r { "yes" } else { "no" })
    );
}

fn verdicts(md: &mut String, invariants: &[Invariant]) {
    let _ = writeln!(md, "## Verdicts\n\n| invariant | verdict | rule | found |\n|---|---|---|---|");
    for i in invariants {
        let _ =
            writeln!(md, "| {} | **{}** | {} | {} |", i.name, i.verdict.as_str(), i.rule, i.detail.replace('|', "\\|"));
    }
}

fn totals_list(md: &mut String, totals: &Totals) {
    let _ = writeln!(md, "\n## Totals\n");
    let _ = writeln!(
        md,
        "* tasks: {} — {} achieved, {} failed ({} without a reported reason)",
        totals.tasks, totals.achieved, totals.failed, totals.failed_without_reason
    );
    let _ = writeln!(md, "* replans: {}", totals.replans);
    let kinds: Vec<String> = totals.faults_by_kind.iter().map(|(k, n)| format!("{k} ×{n}")).collect();
    let _ = writeln!(
        md,
        "* faults injected: {} ({}); planned but not injected: {}",
        totals.faults_injected,
        kinds.join(", "),
        totals.faults_skipped
    );
    let _ = writeln!(
        md,
        "* OACs: {} started, {} finished, {} stopped",
        totals.oacs.started, totals.oacs.finished, totals.oacs.stopped
    );
    let l = totals.lateness_us;
    let _ = writeln!(
        md,
        "* executive: {} ticks, {} loop allocations, {} missed deadlines ({} outside injected windows), wake-up \
         lateness p50 {:.0} µs / p99 {:.0} µs / p99.9 {:.0} µs / max {:.0} µs (whole run)",
        totals.executive_ticks,
        totals.loop_allocations,
        totals.missed_deadlines,
        totals.unexcused_missed_deadlines,
        l[0],
        l[1],
        l[2],
        l[3]
    );
}

fn windows_table(md: &mut String, windows: &[Window]) {
    let names: Vec<String> = {
        let mut n: Vec<String> = windows.iter().flat_map(|w| w.processes.keys().cloned()).collect();
        n.sort();
        n.dedup();
        n
    };
    let _ = writeln!(md, "\n## Windows\n");
    let _ = writeln!(
        md,
        "Lateness columns are the window's own wake-ups (the difference of the executive's cumulative \
         power-of-two lateness buckets at the window's ends; a figure is the upper bound of its bucket). \
         RSS in MiB / open fds at the window's last sample.\n"
    );
    let mut header = String::from(
        "| window (s) | tasks started / achieved / failed | replans | OACs | faults | missed (outside) | allocs | lateness p99 / max (ms) |",
    );
    let mut rule_line = String::from("|---|---|---|---|---|---|---|---|");
    for n in &names {
        let _ = write!(header, " {n} |");
        rule_line.push_str("---|");
    }
    header.push_str(" shm files / MiB | load |");
    rule_line.push_str("---|---|");
    let _ = writeln!(md, "{header}\n{rule_line}");
    for w in windows {
        let mut row = format!(
            "| {:.0}–{:.0} | {} / {} / {} | {} | {} | {} | {} ({}) | {} | {:.1} / {:.1} |",
            w.start_s,
            w.end_s,
            w.tasks_started,
            w.achieved,
            w.failed,
            w.replans,
            w.oacs_started,
            if w.faults.is_empty() { "–".to_owned() } else { w.faults.join(" ") },
            w.missed_deadlines,
            w.unexcused_missed_deadlines,
            w.loop_allocations,
            w.window_lateness_us[1] / 1e3,
            w.window_lateness_us[3] / 1e3
        );
        for n in &names {
            match w.processes.get(n) {
                Some((_, rss, fds, _)) => {
                    let _ = write!(row, " {:.1} / {fds} |", mib(*rss));
                }
                None => row.push_str(" – |"),
            }
        }
        let _ = write!(row, " {} / {:.1} | {:.2} |", w.shm.0, w.shm.1 as f64 / 1048576.0, w.load);
        let _ = writeln!(md, "{row}");
    }
}

fn tasks_table(md: &mut String, records: &Records) {
    let _ = writeln!(
        md,
        "\n## Tasks\n\n| # | variant | goal | start (s) | took (s) | outcome | replans | reason |\n|---|---|---|---|---|---|---|---|"
    );
    for t in &records.tasks {
        let _ = writeln!(
            md,
            "| {} | `{}` | {} | {:.0} | {:.0} | {} | {} | {} |",
            t.index,
            t.variant,
            t.goal,
            t.started_s,
            t.ended_s - t.started_s,
            match t.outcome {
                TaskOutcome::Achieved => "achieved",
                TaskOutcome::Failed if t.reason_reported => "failed",
                TaskOutcome::Failed => "**failed, no reason reported**",
            },
            t.replans,
            t.reason.as_deref().unwrap_or("").replace('|', "\\|")
        );
    }
    let recorded: Vec<_> = records.tasks.iter().filter_map(|t| Some((t.index, t.recording.as_deref()?))).collect();
    if !recorded.is_empty() {
        let _ = writeln!(md, "\nRecordings (`spoac inspect FILE`, `spoac replay FILE --decide planner`, Foxglove):\n");
        for (index, path) in recorded {
            let _ = writeln!(md, "* task {index}: `{path}`");
        }
    }
}

fn replan_causes(md: &mut String, records: &Records) {
    let mut causes: BTreeMap<String, usize> = BTreeMap::new();
    for r in &records.replans {
        *causes.entry(cause_key(&r.cause)).or_insert(0) += 1;
    }
    let _ = writeln!(md, "\n## Replan causes\n");
    if causes.is_empty() {
        let _ = writeln!(md, "No replans.");
    }
    let mut causes: Vec<(String, usize)> = causes.into_iter().collect();
    causes.sort_by_key(|c| std::cmp::Reverse(c.1));
    for (cause, n) in causes {
        let _ = writeln!(md, "* {n} × {cause}");
    }
}

fn faults_table(md: &mut String, records: &Records) {
    let _ = writeln!(
        md,
        "\n## Faults\n\n| # | kind | planned (s) | injected (s) | what | excused window (s) | back after (s) |\n|---|---|---|---|---|---|---|"
    );
    for f in &records.faults {
        let _ = writeln!(
            md,
            "| {} | {} | {:.0} | {} | {} | {} | {} |",
            f.index,
            f.kind,
            f.planned_s,
            f.injected_s.map_or("–".into(), |t| format!("{t:.1}")),
            f.detail.replace('|', "\\|"),
            f.window_s.map_or("–".into(), |(a, b)| format!("{a:.1}–{b:.1}")),
            match (f.injected_s, f.recovered_s) {
                (Some(a), Some(b)) => format!("{:.1}", b - a),
                _ => "–".into(),
            }
        );
    }
}

fn growth_table(md: &mut String, growth: &[SeriesGrowth]) {
    let _ = writeln!(
        md,
        "\n## Growth\n\nOne series per process incarnation (a killed process starts a new one). `anon-rss` (the heap \
         part of RSS) and the soak's own process are shown for diagnosis, not judged.\n\n\
         | series | samples | span (s) | mean | slope /h | %/h | fitted rise | verdict |\n|---|---|---|---|---|---|---|---|"
    );
    for g in growth {
        let x = &g.growth;
        let _ = writeln!(
            md,
            "| {} | {} | {:.0} | {:.1} {} | {:+.1} | {:+.3} | {:+.1} | {} |",
            g.series,
            x.samples,
            x.span_s,
            x.mean,
            g.unit,
            x.slope_per_hour,
            x.percent_per_hour,
            x.rise,
            if g.judged { x.verdict.as_str().to_owned() } else { format!("({}, not judged)", x.verdict.as_str()) }
        );
    }
}

fn host_stalls(md: &mut String, records: &Records, totals: &Totals) {
    let _ = writeln!(md, "\n## Host stalls\n");
    let (threads, realtime) = records.probe_threads;
    let _ = writeln!(
        md,
        "A probe thread per CPU ({threads} threads, {realtime} of them pinned under SCHED_FIFO {}) sleeps 1 ms at a \
         time and records every wake-up at least {} ms late: the machine, not the executive, stalled then. {} \
         stalls, longest {:.1} ms{}; {} of the {} missed deadlines outside injected windows fell in a second with one.\n",
        crate::probe::PROBE_PRIORITY,
        crate::probe::PROBE_STALL_NS / 1_000_000,
        totals.host_stalls,
        totals.host_stall_max_ms,
        if records.host_stalls_dropped > 0 {
            format!(" ({} more not kept: the probe's queue was full)", records.host_stalls_dropped)
        } else {
            String::new()
        },
        totals.unexcused_misses_in_host_stalls,
        totals.unexcused_missed_deadlines,
    );
    if !records.host_stalls.is_empty() {
        let _ = writeln!(md, "| t (s) | CPU | late (ms) | executive missed a deadline then |\n|---|---|---|---|");
        for stall in records.host_stalls.iter().take(MAX_LISTED_STALLS) {
            let missed = records
                .stats
                .iter()
                .filter(|s| s.missed > 0 && stall.t_s >= s.t_s - HOST_STALL_MATCH_S && stall.t_s <= s.t_s + 0.1)
                .map(|s| s.missed)
                .sum::<u64>();
            let _ = writeln!(
                md,
                "| {:.1} | {} | {:.1} | {} |",
                stall.t_s,
                stall.cpu,
                stall.late_ms,
                if missed > 0 { format!("yes ({missed})") } else { "no".to_owned() }
            );
        }
        if records.host_stalls.len() > MAX_LISTED_STALLS {
            let _ = writeln!(md, "\n({} more in `records.json`)", records.host_stalls.len() - MAX_LISTED_STALLS);
        }
    }
}

fn how_judged(md: &mut String) {
    let _ = writeln!(
        md,
        "## How the verdicts are judged\n\n\
         * **task-reasons**: a task fails when the planner reports the goal but the sim's ground truth disagrees, \
         when the goal stays unreachable, or at the per-task timeout. A failure counts as reasoned when the system \
         itself reported something during the task (an OAC that failed, a replan, an unreachable goal) or a fault \
         was injected; a timeout with none of these is a task left unfinished without a reason.\n\
         * **oac-once**: from `cea/events` and `cea/commands` (see `soak/src/ledger.rs`): a second start or end \
         of one instance, an id queued while still open or again within one planner process, a started OAC not \
         ended when the executive reports `resetted` (each task begins with a reset) or at the end, a start command \
         the executive never answered within 10 s.\n\
         * **deadlines**: the executive's `missed_deadlines` counter (wake-ups more than one period late), read once \
         a second; an increase is excused when its one-second interval overlaps a SIGSTOP or CPU-stall window \
         (injection to resume/end, plus 2 s). Kills are not excused.\n\
         * **growth**: least-squares slope through the 1 Hz samples after the warm-up (per process incarnation: a \
         killed and restarted process starts a new series; the soak's own process, which keeps every record in \
         memory, is shown but not judged); fails when it exceeds {MAX_GROWTH_PERCENT_PER_HOUR} % of \
         the mean per hour *and* the fitted rise over the span exceeds a floor (RSS {RSS_FLOOR_KIB} KiB, fds \
         {FD_FLOOR}, shm {} KiB); inconclusive with fewer than {MIN_GROWTH_SAMPLES} samples or a span under \
         {MIN_GROWTH_SPAN_S} s. The group's /dev/shm use counts the allocated blocks of the shared-memory files that \
         iceoryx2's service and node records tie to the group.",
        SHM_FLOOR_BYTES / 1024.0
    );
}
