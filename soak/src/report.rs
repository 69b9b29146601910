//! The verdicts of a soak run and its report: Markdown, hand-written SVG plots and
//! the JSON summary.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use serde_json::{Value as Json, json};

use super::ledger::LedgerCounts;
use super::metrics::{Growth, GrowthRule, Verdict, growth};
use super::record::{HOST_STALL_MATCH_S, Records, StatsPoint, TaskOutcome, Totals, Window, cause_key};

/// Host stalls listed in the report (the rest are in `records.json`).
pub const MAX_LISTED_STALLS: usize = 50;
/// Stats samples (one a second) per point of the lateness plot.
pub const LATENESS_PLOT_SAMPLES: usize = 10;
/// RSS may grow at most this much per hour (the issue's target).
pub const MAX_GROWTH_PERCENT_PER_HOUR: f64 = 1.0;
/// RSS rises (KiB) over the measured span below this always pass (allocator noise).
pub const RSS_FLOOR_KIB: f64 = 1024.0;
/// Open-fd rises below this always pass.
pub const FD_FLOOR: f64 = 2.0;
/// Group shared-memory rises (bytes) below this always pass.
pub const SHM_FLOOR_BYTES: f64 = 64.0 * 1024.0;
/// Shortest span (s) after the warm-up for a growth verdict.
pub const MIN_GROWTH_SPAN_S: f64 = 300.0;
/// Fewest samples for a growth verdict.
pub const MIN_GROWTH_SAMPLES: usize = 60;

/// One invariant and its verdict.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Invariant {
    /// Short name (`oac-once`).
    pub name: &'static str,
    /// What it asks.
    pub rule: &'static str,
    /// Verdict.
    pub verdict: Verdict,
    /// What was found.
    pub detail: String,
}

/// One growth series.
#[derive(Debug, Clone, serde::Serialize)]
pub struct SeriesGrowth {
    /// `rss sim (pid 4711)`.
    pub series: String,
    /// Unit of the values.
    pub unit: &'static str,
    /// Whether the verdict counts (the soak's own process and the anonymous-RSS
    /// breakdown are shown for diagnosis only).
    pub judged: bool,
    /// The verdict.
    pub growth: Growth,
}

fn rule(floor: f64) -> GrowthRule {
    GrowthRule {
        max_percent_per_hour: MAX_GROWTH_PERCENT_PER_HOUR,
        absolute_floor: floor,
        min_span_s: MIN_GROWTH_SPAN_S,
        min_samples: MIN_GROWTH_SAMPLES,
    }
}

/// Growth of every RSS and fd series (one per process incarnation, samples after
/// `warmup_s` from the incarnation's first sample) and of the group's shared memory.
pub fn growth_series(records: &Records, warmup_s: f64) -> Vec<SeriesGrowth> {
    // (name, pid) → (t, RSS KiB, anonymous RSS KiB, fds)
    type Samples = Vec<(f64, u64, u64, u32)>;
    let mut incarnations: BTreeMap<(&str, u32), Samples> = BTreeMap::new();
    for p in &records.processes {
        let s = p.sample;
        incarnations.entry((p.name, s.pid)).or_default().push((p.t_s, s.rss_kib, s.rss_anon_kib, s.fds));
    }
    let mut out = Vec::new();
    for ((name, pid), samples) in &incarnations {
        let first = samples.first().map_or(0.0, |s| s.0);
        let after: Vec<&(f64, u64, u64, u32)> = samples.iter().filter(|s| s.0 >= first + warmup_s).collect();
        let rss: Vec<(f64, f64)> = after.iter().map(|s| (s.0, s.1 as f64)).collect();
        let anon: Vec<(f64, f64)> = after.iter().map(|s| (s.0, s.2 as f64)).collect();
        let fds: Vec<(f64, f64)> = after.iter().map(|s| (s.0, f64::from(s.3))).collect();
        // The soak's own records grow by design: shown, not judged.
        let judged = *name != "soak";
        out.push(SeriesGrowth {
            series: format!("rss {name} (pid {pid})"),
            unit: "KiB",
            judged,
            growth: growth(&rss, &rule(RSS_FLOOR_KIB)),
        });
        out.push(SeriesGrowth {
            series: format!("anon-rss {name} (pid {pid})"),
            unit: "KiB",
            judged: false,
            growth: growth(&anon, &rule(RSS_FLOOR_KIB)),
        });
        out.push(SeriesGrowth {
            series: format!("fds {name} (pid {pid})"),
            unit: "fds",
            judged,
            growth: growth(&fds, &rule(FD_FLOOR)),
        });
    }
    let first = records.shm.first().map_or(0.0, |s| s.t_s);
    let shm: Vec<(f64, f64)> =
        records.shm.iter().filter(|s| s.t_s >= first + warmup_s).map(|s| (s.t_s, s.bytes as f64)).collect();
    out.push(SeriesGrowth {
        series: "group /dev/shm bytes".into(),
        unit: "B",
        judged: true,
        growth: growth(&shm, &rule(SHM_FLOOR_BYTES)),
    });
    let files: Vec<(f64, f64)> =
        records.shm.iter().filter(|s| s.t_s >= first + warmup_s).map(|s| (s.t_s, f64::from(s.files))).collect();
    out.push(SeriesGrowth {
        series: "group /dev/shm files".into(),
        unit: "files",
        judged: true,
        growth: growth(&files, &rule(0.5)),
    });
    out
}

fn combine(verdicts: impl IntoIterator<Item = Verdict>) -> Verdict {
    let mut any_pass = false;
    for v in verdicts {
        match v {
            Verdict::Fail => return Verdict::Fail,
            Verdict::Pass => any_pass = true,
            Verdict::Inconclusive => {}
        }
    }
    if any_pass { Verdict::Pass } else { Verdict::Inconclusive }
}

fn pass_if(ok: bool) -> Verdict {
    if ok { Verdict::Pass } else { Verdict::Fail }
}

/// The totals of a run.
pub fn totals(records: &Records, oacs: LedgerCounts, elapsed_s: f64, final_lateness_ns: [u64; 4]) -> Totals {
    let mut faults_by_kind = BTreeMap::new();
    for fault in records.faults.iter().filter(|f| f.injected_s.is_some()) {
        *faults_by_kind.entry(fault.kind.clone()).or_insert(0) += 1;
    }
    Totals {
        elapsed_s,
        tasks: records.tasks.len(),
        achieved: records.tasks.iter().filter(|t| t.outcome == TaskOutcome::Achieved).count(),
        failed: records.tasks.iter().filter(|t| t.outcome == TaskOutcome::Failed).count(),
        failed_without_reason: records
            .tasks
            .iter()
            .filter(|t| t.outcome == TaskOutcome::Failed && !t.reason_reported)
            .count(),
        replans: records.replans.len(),
        faults_injected: records.faults.iter().filter(|f| f.injected_s.is_some()).count(),
        faults_skipped: records.faults.iter().filter(|f| f.injected_s.is_none()).count(),
        faults_by_kind,
        oacs,
        executive_ticks: records.stats.last().map_or(0, |s| s.ticks),
        missed_deadlines: records.stats.iter().map(|s| s.missed).sum(),
        unexcused_missed_deadlines: records.stats.iter().filter(|s| !s.excused).map(|s| s.missed).sum(),
        loop_allocations: records.stats.iter().map(|s| s.allocations).sum(),
        lateness_us: final_lateness_ns.map(|ns| ns as f64 / 1e3),
        unexpected_exits: records.unexpected_exits.len(),
        host_stalls: records.host_stalls.len(),
        host_stall_max_ms: records.host_stalls.iter().map(|s| s.late_ms).fold(0.0, f64::max),
        unexcused_misses_in_host_stalls: records
            .stats
            .iter()
            .filter(|s| !s.excused && s.missed > 0 && records.host_stall_near(s.t_s).is_some())
            .map(|s| s.missed)
            .sum(),
    }
}

/// Every invariant of the issue, judged.
pub fn invariants(
    records: &Records,
    totals: &Totals,
    ledger_details: &[String],
    growth: &[SeriesGrowth],
) -> Vec<Invariant> {
    let unreasoned: Vec<String> = records
        .tasks
        .iter()
        .filter(|t| t.outcome == TaskOutcome::Failed && !t.reason_reported)
        .map(|t| format!("task {} ({}): {}", t.index, t.variant, t.reason.as_deref().unwrap_or("no reason")))
        .collect();
    let oacs = &totals.oacs;
    let unrecovered: Vec<String> = records
        .faults
        .iter()
        .filter(|f| f.kind.starts_with("kill:") && f.injected_s.is_some() && f.recovered_s.is_none())
        .map(|f| format!("{} at {:.0} s", f.kind, f.injected_s.unwrap_or(0.0)))
        .collect();
    let judged = |prefix: &'static str| growth.iter().filter(move |g| g.judged && g.series.starts_with(prefix));
    let verdict_of = |prefix: &'static str| combine(judged(prefix).map(|g| g.growth.verdict));
    // The worst judged series: a failing one first, then a passing one, then an inconclusive one.
    let rank = |v: Verdict| match v {
        Verdict::Fail => 2,
        Verdict::Pass => 1,
        Verdict::Inconclusive => 0,
    };
    let worst = |prefix: &'static str| {
        judged(prefix)
            .max_by(|a, b| {
                (rank(a.growth.verdict), a.growth.percent_per_hour)
                    .partial_cmp(&(rank(b.growth.verdict), b.growth.percent_per_hour))
                    .unwrap_or(std::cmp::Ordering::Equal)
            })
            .map(|g| {
                format!(
                    "worst: {} {:+.2} %/h ({:+.0} {} over {:.0} s, {})",
                    g.series,
                    g.growth.percent_per_hour,
                    g.growth.rise,
                    g.unit,
                    g.growth.span_s,
                    g.growth.verdict.as_str()
                )
            })
            .unwrap_or_else(|| "no samples".into())
    };
    vec![
        Invariant {
            name: "task-reasons",
            rule: "every task achieved, or failed with a reason the system reported",
            verdict: pass_if(unreasoned.is_empty()),
            detail: if unreasoned.is_empty() {
                format!("{} tasks: {} achieved, {} failed with a reason", totals.tasks, totals.achieved, totals.failed)
            } else {
                unreasoned.join("; ")
            },
        },
        Invariant {
            name: "oac-once",
            rule: "every OAC instance started at most once and ended exactly once; every start command answered",
            verdict: pass_if(oacs.breaks() == 0),
            detail: format!(
                "{} started, {} finished, {} stopped; lost {}, duplicate starts {}, duplicate ends {}, duplicate ids {}, \
                 lost commands {} (+{} excused by a kill); reported: {} ids reused after a planner restart, {} queued \
                 OACs cleared by a reset without an event{}",
                oacs.started,
                oacs.finished,
                oacs.stopped,
                oacs.lost,
                oacs.duplicate_starts,
                oacs.duplicate_ends,
                oacs.duplicate_instances,
                oacs.lost_commands,
                oacs.excused_lost_commands,
                oacs.reused_after_restart,
                oacs.cleared_by_reset,
                if ledger_details.is_empty() { String::new() } else { format!(": {}", ledger_details.join("; ")) }
            ),
        },
        Invariant {
            name: "event-stream",
            rule: "no executive event lost between the executive and the soak (sequence numbers without gaps)",
            verdict: pass_if(oacs.event_gap == 0),
            detail: format!("{} events missing", oacs.event_gap),
        },
        Invariant {
            name: "loop-allocations",
            rule: "zero heap allocations in the executive's loop",
            verdict: pass_if(totals.loop_allocations == 0 && !records.stats.is_empty()),
            detail: if records.stats.is_empty() {
                "no loop statistics received".into()
            } else {
                format!("{} allocations over {} ticks", totals.loop_allocations, totals.executive_ticks)
            },
        },
        Invariant {
            name: "deadlines",
            rule: "zero missed deadlines outside injected SIGSTOP and CPU-stall windows",
            verdict: pass_if(totals.unexcused_missed_deadlines == 0 && !records.stats.is_empty()),
            detail: format!(
                "{} missed deadlines, {} outside injected windows, over {} ticks; of those outside, {} fell in a \
                 second in which the host probe saw the machine stall ({} host stalls ≥ 10 ms in the run, longest \
                 {:.1} ms)",
                totals.missed_deadlines,
                totals.unexcused_missed_deadlines,
                totals.executive_ticks,
                totals.unexcused_misses_in_host_stalls,
                totals.host_stalls,
                totals.host_stall_max_ms
            ),
        },
        Invariant {
            name: "rss-flat",
            rule: "no process's RSS grows more than 1 %/h (least-squares slope after the warm-up)",
            verdict: verdict_of("rss "),
            detail: worst("rss "),
        },
        Invariant {
            name: "fds-flat",
            rule: "no process's open file descriptors grow",
            verdict: verdict_of("fds "),
            detail: worst("fds "),
        },
        Invariant {
            name: "shm-flat",
            rule: "the group's /dev/shm use does not grow",
            verdict: verdict_of("group /dev/shm"),
            detail: worst("group /dev/shm"),
        },
        Invariant {
            name: "recovery",
            rule: "every killed process came back; no process exited unless killed",
            verdict: pass_if(unrecovered.is_empty() && records.unexpected_exits.is_empty()),
            detail: {
                let mut parts = Vec::new();
                if !unrecovered.is_empty() {
                    parts.push(format!("not back: {}", unrecovered.join(", ")));
                }
                for (t, name, what) in &records.unexpected_exits {
                    parts.push(format!("{name} at {t:.0} s: {what}"));
                }
                if parts.is_empty() { "every kill recovered".into() } else { parts.join("; ") }
            },
        },
    ]
}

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
    let _ = writeln!(md, "# Soak report — group {}\n", info.group);
    let _ = writeln!(md, "* command: `{}`", info.command);
    let _ = writeln!(
        md,
        "* seed {}, asked duration {:.0} s, ran {:.0} s, windows of {:.0} s, growth warm-up {:.0} s",
        info.seed, info.duration_s, totals.elapsed_s, info.window_s, info.warmup_s
    );
    let _ = writeln!(md, "* fault plan: `{}`", if info.faults.is_empty() { "none" } else { &info.faults });
    let _ = writeln!(
        md,
        "* host: {}; executive under SCHED_FIFO: {}\n",
        info.host,
        info.realtime.map_or("unknown", |r| if r { "yes" } else { "no" })
    );

    let _ = writeln!(md, "## Verdicts\n\n| invariant | verdict | rule | found |\n|---|---|---|---|");
    for i in invariants {
        let _ =
            writeln!(md, "| {} | **{}** | {} | {} |", i.name, i.verdict.as_str(), i.rule, i.detail.replace('|', "\\|"));
    }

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

    let _ = writeln!(md, "\n## Host stalls\n");
    let (threads, realtime) = records.probe_threads;
    let _ = writeln!(
        md,
        "A probe thread per CPU ({threads} threads, {realtime} of them pinned under SCHED_FIFO {}) sleeps 1 ms at a \
         time and records every wake-up at least {} ms late: the machine, not the executive, stalled then. {} \
         stalls, longest {:.1} ms{}; {} of the {} missed deadlines outside injected windows fell in a second with one.\n",
        super::probe::PROBE_PRIORITY,
        super::probe::PROBE_STALL_NS / 1_000_000,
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

    let _ = writeln!(
        md,
        "## How the verdicts are judged\n\n\
         * **task-reasons**: a task fails when the planner reports the goal but the sim's ground truth disagrees, \
         when the goal stays unreachable, or at the per-task timeout. A failure counts as reasoned when the system \
         itself reported something during the task (an OAC that failed, a replan, an unreachable goal) or a fault \
         was injected; a timeout with none of these is a task left unfinished without a reason.\n\
         * **oac-once**: from `cea/events` and `cea/commands` (see `src/soak/ledger.rs`): a second start or end \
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
    md
}

/// A line chart as SVG: `series` are (label, points); `markers` vertical lines at x with a label.
pub fn line_chart(
    title: &str,
    y_label: &str,
    series: &[(String, Vec<(f64, f64)>)],
    markers: &[(f64, String)],
) -> String {
    const W: f64 = 900.0;
    const H: f64 = 360.0;
    const LEFT: f64 = 70.0;
    const RIGHT: f64 = 180.0;
    const TOP: f64 = 40.0;
    const BOTTOM: f64 = 45.0;
    const COLOURS: [&str; 8] = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf", "#8c564b", "#7f7f7f"];
    let points = series.iter().flat_map(|(_, p)| p.iter());
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for (x, y) in points {
        x0 = x0.min(*x);
        x1 = x1.max(*x);
        y0 = y0.min(*y);
        y1 = y1.max(*y);
    }
    if x0 > x1 {
        (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
    }
    y0 = y0.min(0.0);
    if y1 <= y0 {
        y1 = y0 + 1.0;
    }
    y1 += (y1 - y0) * 0.05;
    if x1 <= x0 {
        x1 = x0 + 1.0;
    }
    let sx = |x: f64| LEFT + (x - x0) / (x1 - x0) * (W - LEFT - RIGHT);
    let sy = |y: f64| H - BOTTOM - (y - y0) / (y1 - y0) * (H - TOP - BOTTOM);
    let mut svg = String::new();
    let _ = writeln!(
        svg,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" viewBox="0 0 {W} {H}" font-family="sans-serif" font-size="12">"#
    );
    let _ = writeln!(svg, r#"<rect width="{W}" height="{H}" fill="white"/>"#);
    let _ = writeln!(svg, r#"<text x="{LEFT}" y="22" font-size="15" font-weight="bold">{}</text>"#, escape(title));
    // Axes and ticks.
    let _ = writeln!(svg, r#"<path d="M{LEFT},{TOP} V{} H{}" fill="none" stroke="black"/>"#, H - BOTTOM, W - RIGHT);
    for fy in nice_ticks(y0, y1) {
        let _ = writeln!(
            svg,
            r##"<line x1="{LEFT}" x2="{}" y1="{y:.1}" y2="{y:.1}" stroke="#ddd"/><text x="{}" y="{:.1}" text-anchor="end">{}</text>"##,
            W - RIGHT,
            LEFT - 6.0,
            sy(fy) + 4.0,
            short_number(fy),
            y = sy(fy)
        );
    }
    for fx in nice_ticks(x0, x1) {
        let _ = writeln!(
            svg,
            r#"<text x="{:.1}" y="{}" text-anchor="middle">{}</text>"#,
            sx(fx),
            H - BOTTOM + 16.0,
            short_number(fx)
        );
    }
    let _ =
        writeln!(svg, r#"<text x="{}" y="{}" text-anchor="middle">time (s)</text>"#, (LEFT + W - RIGHT) / 2.0, H - 8.0);
    let _ = writeln!(
        svg,
        r#"<text transform="translate(16,{}) rotate(-90)" text-anchor="middle">{}</text>"#,
        (TOP + H - BOTTOM) / 2.0,
        escape(y_label)
    );
    for (x, label) in markers {
        let _ = writeln!(
            svg,
            r##"<line x1="{x:.1}" x2="{x:.1}" y1="{TOP}" y2="{}" stroke="#bbb" stroke-dasharray="3,3"><title>{}</title></line>"##,
            H - BOTTOM,
            escape(label),
            x = sx(*x)
        );
    }
    for (i, (label, pts)) in series.iter().enumerate() {
        let colour = COLOURS[i % COLOURS.len()];
        let mut path = String::new();
        // Thin very long series to at most ~2 points per pixel.
        let step = (pts.len() / 1500).max(1);
        for (k, (x, y)) in pts.iter().step_by(step).enumerate() {
            let _ = write!(path, "{}{:.1},{:.1} ", if k == 0 { "M" } else { "L" }, sx(*x), sy(*y));
        }
        let _ = writeln!(svg, r#"<path d="{path}" fill="none" stroke="{colour}" stroke-width="1.5"/>"#);
        let ly = TOP + 14.0 + 18.0 * i as f64;
        let _ = writeln!(
            svg,
            r#"<rect x="{}" y="{:.1}" width="12" height="3" fill="{colour}"/><text x="{}" y="{:.1}">{}</text>"#,
            W - RIGHT + 12.0,
            ly - 4.0,
            W - RIGHT + 30.0,
            ly,
            escape(label)
        );
    }
    svg.push_str("</svg>\n");
    svg
}

/// Round tick values (steps of 1, 2 or 5 × 10^k) covering `[lo, hi]`, about five of them.
fn nice_ticks(lo: f64, hi: f64) -> Vec<f64> {
    let span = hi - lo;
    if !(span.is_finite() && span > 0.0) {
        return vec![lo];
    }
    let raw = span / 5.0;
    let magnitude = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0].into_iter().map(|m| m * magnitude).find(|s| *s >= raw).unwrap_or(raw);
    let first = (lo / step).ceil() * step;
    (0..=12).map(|i| first + step * f64::from(i)).take_while(|v| *v <= hi + step * 1e-9).collect()
}

fn short_number(v: f64) -> String {
    if v.abs() >= 100.0 || v == 0.0 {
        format!("{v:.0}")
    } else if v.abs() >= 1.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.3}")
    }
}

fn escape(text: &str) -> String {
    text.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// Writes the plots into `dir`; returns (file, title) pairs.
pub fn write_plots(dir: &Path, records: &Records) -> std::io::Result<Vec<(&'static str, &'static str)>> {
    let markers: Vec<(f64, String)> =
        records.faults.iter().filter_map(|f| f.injected_s.map(|t| (t, format!("{} {}", f.kind, f.detail)))).collect();
    type Series = Vec<(f64, f64)>;
    let mut by_process: BTreeMap<String, (Series, Series)> = BTreeMap::new();
    for p in &records.processes {
        let entry = by_process.entry(p.name.to_owned()).or_default();
        entry.0.push((p.t_s, mib(p.sample.rss_kib)));
        entry.1.push((p.t_s, f64::from(p.sample.fds)));
    }
    let rss: Vec<(String, Vec<(f64, f64)>)> = by_process.iter().map(|(n, (r, _))| (n.clone(), r.clone())).collect();
    let fds: Vec<(String, Vec<(f64, f64)>)> = by_process.iter().map(|(n, (_, f))| (n.clone(), f.clone())).collect();
    let shm = vec![
        ("group MiB".to_owned(), records.shm.iter().map(|s| (s.t_s, s.bytes as f64 / 1048576.0)).collect()),
        ("group files".to_owned(), records.shm.iter().map(|s| (s.t_s, f64::from(s.files))).collect()),
    ];
    // Per 10-s interval: the interval's own wake-ups (bucket upper bounds).
    let mut intervals: Vec<(f64, [f64; 4])> = Vec::new();
    for chunk in records.stats.chunks(LATENESS_PLOT_SAMPLES) {
        let samples: Vec<&StatsPoint> = chunk.iter().collect();
        if let Some(last) = chunk.last() {
            intervals.push((last.t_s, super::record::window_lateness_us(&samples)));
        }
    }
    let ms = |i: usize| -> Vec<(f64, f64)> { intervals.iter().map(|(t, l)| (*t, l[i] / 1e3)).collect() };
    let lateness = vec![("p50".to_owned(), ms(0)), ("p99".to_owned(), ms(1)), ("max".to_owned(), ms(3))];
    let cumulative = |f: &dyn Fn(&super::record::TaskRecord) -> bool| {
        // A step line: the count jumps when a task ends.
        let mut n = 0.0;
        let mut pts = vec![(0.0, 0.0)];
        for t in records.tasks.iter().filter(|t| f(t)) {
            pts.push((t.ended_s, n));
            n += 1.0;
            pts.push((t.ended_s, n));
        }
        pts
    };
    let achieved = cumulative(&|t| t.outcome == TaskOutcome::Achieved);
    let failed = cumulative(&|t| t.outcome == TaskOutcome::Failed);
    let mut missed = vec![(0.0, 0.0)];
    let mut n = 0.0;
    for s in records.stats.iter().filter(|s| s.missed > 0) {
        missed.push((s.t_s, n));
        n += s.missed as f64;
        missed.push((s.t_s, n));
    }
    if let Some(last) = records.stats.last() {
        missed.push((last.t_s, n));
    }
    let tasks = vec![
        ("tasks achieved".to_owned(), achieved),
        ("tasks failed".to_owned(), failed),
        ("missed deadlines".to_owned(), missed),
    ];
    let plots = [
        ("rss.svg", "Resident memory per process (MiB)", "RSS (MiB)", rss),
        ("fds.svg", "Open file descriptors per process", "fds", fds),
        ("shm.svg", "The group's shared memory in /dev/shm", "MiB / files", shm),
        ("lateness.svg", "Executive wake-up lateness per 10 s (ms, bucket upper bounds)", "ms", lateness),
        ("tasks.svg", "Tasks and missed deadlines (cumulative)", "count", tasks),
    ];
    let mut written = Vec::new();
    for (file, title, y, series) in plots {
        std::fs::write(dir.join(file), line_chart(title, y, &series, &markers))?;
        written.push((file, title));
    }
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::super::metrics::ProcSample;
    use super::super::record::{FaultRecord, ProcPoint, ShmPoint, StatsPoint, TaskRecord};
    use super::*;

    fn records() -> Records {
        let mut r = Records::default();
        for t in 0..1200 {
            let t_s = f64::from(t);
            r.processes.push(ProcPoint {
                t_s,
                name: "sim",
                sample: ProcSample {
                    pid: 7,
                    rss_kib: 40_000 + (t as u64 % 3),
                    rss_anon_kib: 9_000,
                    fds: 20,
                    threads: 4,
                    cpu_s: 0.0,
                    stopped: false,
                },
            });
            // A leak: 10 MiB over 20 minutes.
            r.processes.push(ProcPoint {
                t_s,
                name: "planner",
                sample: ProcSample {
                    pid: 8,
                    rss_kib: 20_000 + t as u64 * 8,
                    rss_anon_kib: 5_000 + t as u64 * 8,
                    fds: 12,
                    threads: 2,
                    cpu_s: 0.0,
                    stopped: false,
                },
            });
            r.shm.push(ShmPoint { t_s, files: 30, bytes: 8 << 20, fs_used_bytes: 9 << 20 });
            r.stats.push(StatsPoint {
                t_s,
                ticks: t as u64 * 30,
                missed: u64::from(t == 500),
                excused: false,
                allocations: 0,
                overruns: 0,
                lateness_ns: [50_000, 900_000, 5_000_000, 20_000_000],
                tick_ns_p99: 1_000_000,
                lateness_buckets: {
                    let mut b = [0; spoac_ipc_schema::LATENESS_BUCKETS];
                    b[5] = 29;
                    b[10] = 1;
                    b
                },
            });
        }
        r.tasks.push(TaskRecord {
            index: 0,
            variant: "cups=1".into(),
            goal: "make-drink".into(),
            formula: "K(x)".into(),
            started_s: 5.0,
            ended_s: 130.0,
            outcome: TaskOutcome::Achieved,
            reason: None,
            reason_reported: false,
            replans: 0,
            oac_failures: vec![],
            faults: vec![],
        });
        r.tasks.push(TaskRecord {
            index: 1,
            variant: "cups=2,stacked".into(),
            goal: "bring-two-cups".into(),
            formula: "K(y)".into(),
            started_s: 135.0,
            ended_s: 600.0,
            outcome: TaskOutcome::Failed,
            reason: Some("timed out".into()),
            reason_reported: false,
            replans: 0,
            oac_failures: vec![],
            faults: vec![],
        });
        r.faults.push(FaultRecord {
            index: 0,
            kind: "stop:sim".into(),
            planned_s: 499.0,
            injected_s: Some(499.5),
            detail: "SIGSTOP for 2 s".into(),
            window_s: Some((499.5, 503.5)),
            recovered_s: None,
        });
        r
    }

    #[test]
    fn verdicts_find_the_leak_the_unreasoned_failure_and_the_missed_deadline() {
        let mut r = records();
        let growth = growth_series(&r, 120.0);
        let t = totals(&r, LedgerCounts::default(), 1200.0, [1, 2, 3, 4]);
        let inv = invariants(&r, &t, &[], &growth);
        let verdict = |name: &str| inv.iter().find(|i| i.name == name).unwrap().verdict;
        assert_eq!(verdict("rss-flat"), Verdict::Fail, "{inv:#?}");
        // The soak's own process may grow: it keeps the records.
        r.processes.retain(|p| p.name != "planner");
        for p in r.processes.clone().iter().filter(|p| p.name == "sim") {
            let mut soak = *p;
            soak.name = "soak";
            soak.sample.rss_kib = 20_000 + soak.t_s as u64 * 8;
            r.processes.push(soak);
        }
        let soak_growth = growth_series(&r, 120.0);
        let t2 = totals(&r, LedgerCounts::default(), 1200.0, [1, 2, 3, 4]);
        let inv2 = invariants(&r, &t2, &[], &soak_growth);
        assert_eq!(inv2.iter().find(|i| i.name == "rss-flat").unwrap().verdict, Verdict::Pass, "{inv2:#?}");
        let mut r = records();
        assert!(inv.iter().find(|i| i.name == "rss-flat").unwrap().detail.contains("planner"));
        assert_eq!(verdict("fds-flat"), Verdict::Pass);
        assert_eq!(verdict("shm-flat"), Verdict::Pass);
        assert_eq!(verdict("task-reasons"), Verdict::Fail);
        assert_eq!(verdict("deadlines"), Verdict::Fail, "the stats were not marked excused");
        assert_eq!(verdict("oac-once"), Verdict::Pass);
        assert_eq!(verdict("loop-allocations"), Verdict::Pass);
        assert!(r.in_stall_window(499.0, 500.0) && !r.in_stall_window(504.0, 505.0));
        // Marked as excused (as the driver does when the interval overlaps the window), it passes.
        r.stats[500].excused = true;
        let t = totals(&r, LedgerCounts::default(), 1200.0, [1, 2, 3, 4]);
        assert_eq!(t.unexcused_missed_deadlines, 0);
    }

    #[test]
    fn a_short_run_is_inconclusive_on_growth() {
        let mut r = records();
        r.processes.retain(|p| p.t_s < 200.0);
        r.shm.retain(|p| p.t_s < 200.0);
        let growth = growth_series(&r, 120.0);
        assert!(growth.iter().all(|g| g.growth.verdict == Verdict::Inconclusive));
        let t = totals(&r, LedgerCounts::default(), 200.0, [0; 4]);
        let inv = invariants(&r, &t, &[], &growth);
        assert_eq!(inv.iter().find(|i| i.name == "rss-flat").unwrap().verdict, Verdict::Inconclusive);
    }

    #[test]
    fn ticks_are_round_numbers_covering_the_range() {
        assert_eq!(nice_ticks(0.0, 1884.0), vec![0.0, 500.0, 1000.0, 1500.0]);
        assert_eq!(nice_ticks(0.0, 11.6), vec![0.0, 5.0, 10.0]);
        assert_eq!(nice_ticks(0.02, 0.9), vec![0.2, 0.4, 0.6000000000000001, 0.8]);
        assert_eq!(nice_ticks(3.0, 3.0), vec![3.0]);
    }

    #[test]
    fn the_report_and_plots_render() {
        let mut r = records();
        // The machine stalled just before the missed deadline at 500 s, and once at 900 s.
        r.probe_threads = (2, 2);
        r.host_stalls.push(super::super::record::HostStall { t_s: 499.4, cpu: 1, late_ms: 41.0 });
        r.host_stalls.push(super::super::record::HostStall { t_s: 900.0, cpu: 0, late_ms: 12.5 });
        let growth = growth_series(&r, 120.0);
        let t = totals(&r, LedgerCounts::default(), 1200.0, [1, 2, 3, 4]);
        assert_eq!((t.host_stalls, t.host_stall_max_ms, t.unexcused_misses_in_host_stalls), (2, 41.0, 1));
        let inv = invariants(&r, &t, &[], &growth);
        let windows = r.windows(300.0, 1200.0);
        assert_eq!(windows.len(), 4);
        assert_eq!(windows[0].achieved, 1);
        assert_eq!(windows[1].missed_deadlines + windows[2].missed_deadlines, 1);
        // Each sample: 29 wake-ups under 64 µs late, one under 2.048 ms: 1 in 30 is over the p99.
        assert_eq!(windows[0].window_lateness_us, [64.0, 2048.0, 2048.0, 2048.0]);
        assert_eq!(windows[0].lateness_us, [50.0, 900.0, 5000.0, 20000.0], "since start, as published");
        let info = RunInfo {
            command: "spoac soak --duration 20m".into(),
            group: "g".into(),
            seed: 1,
            duration_s: 1200.0,
            window_s: 300.0,
            warmup_s: 120.0,
            faults: "every=60s".into(),
            host: "2 cores".into(),
            realtime: Some(false),
            started_unix_ms: 0,
        };
        let md = markdown(&info, &r, &t, &inv, &growth, &windows, &[("rss.svg", "RSS")]);
        assert!(md.contains("| rss-flat | **FAIL** |"), "{md}");
        assert!(md.contains("![RSS](rss.svg)"));
        assert!(md.contains("| 499.4 | 1 | 41.0 | yes (1) |"), "{md}");
        assert!(md.contains("| 900.0 | 0 | 12.5 | no |"), "{md}");
        assert!(md.contains("1 of the 1 missed deadlines outside injected windows fell in a second with one"), "{md}");
        assert!(md.contains("| 0–300 | 2 / 1 / 0 |"), "{md}");
        let svg = line_chart("t", "y", &[("a".into(), vec![(0.0, 1.0), (10.0, 2.0)])], &[(5.0, "kill<sim>".into())]);
        assert!(svg.starts_with("<svg") && svg.contains("kill&lt;sim&gt;") && svg.trim_end().ends_with("</svg>"));
        let empty = line_chart("t", "y", &[], &[]);
        assert!(empty.contains("</svg>"));
        let json = summary_json(&info, &t, &inv, &growth);
        assert_eq!(json["ok"], false);
        assert!(
            json["invariants"].as_array().unwrap().iter().any(|i| i["name"] == "oac-once" && i["verdict"] == "pass")
        );
    }
}
