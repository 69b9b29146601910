//! The soak's verdicts: growth of every process's memory and descriptors and of
//! the group's shared memory, the run's totals, and every invariant judged.

use std::collections::BTreeMap;

use crate::ledger::LedgerCounts;
use crate::metrics::{Growth, GrowthRule, Verdict, growth};
use crate::record::{Records, TaskOutcome, Totals};

/// RSS may grow at most this much per hour.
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
/// Every invariant of the soak, judged.
pub fn invariants(
    records: &Records,
    totals: &Totals,
    ledger_details: &[String],
    growth: &[SeriesGrowth],
) -> Vec<Invariant> {
    vec![
        task_reasons(records, totals),
        oac_once(totals, ledger_details),
        Invariant {
            name: "event-stream",
            rule: "no executive event lost between the executive and the soak (sequence numbers without gaps)",
            verdict: pass_if(totals.oacs.event_gap == 0),
            detail: format!("{} events missing", totals.oacs.event_gap),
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
        deadlines(records, totals),
        growth_invariant(
            growth,
            "rss-flat",
            "no process's RSS grows more than 1 %/h (least-squares slope after the warm-up)",
            "rss ",
        ),
        growth_invariant(growth, "fds-flat", "no process's open file descriptors grow", "fds "),
        growth_invariant(growth, "shm-flat", "the group's /dev/shm use does not grow", "group /dev/shm"),
        recovery(records),
    ]
}

fn task_reasons(records: &Records, totals: &Totals) -> Invariant {
    let unreasoned: Vec<String> = records
        .tasks
        .iter()
        .filter(|t| t.outcome == TaskOutcome::Failed && !t.reason_reported)
        .map(|t| format!("task {} ({}): {}", t.index, t.variant, t.reason.as_deref().unwrap_or("no reason")))
        .collect();
    Invariant {
        name: "task-reasons",
        rule: "every task achieved, or failed with a reason the system reported",
        verdict: pass_if(unreasoned.is_empty()),
        detail: if unreasoned.is_empty() {
            format!("{} tasks: {} achieved, {} failed with a reason", totals.tasks, totals.achieved, totals.failed)
        } else {
            unreasoned.join("; ")
        },
    }
}

fn oac_once(totals: &Totals, ledger_details: &[String]) -> Invariant {
    let oacs = &totals.oacs;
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
    }
}

fn deadlines(records: &Records, totals: &Totals) -> Invariant {
    Invariant {
        name: "deadlines",
        rule: "zero missed deadlines outside injected SIGSTOP and CPU-stall windows",
        verdict: pass_if(totals.unexcused_missed_deadlines == 0 && !records.stats.is_empty()),
        detail: format!(
            "{} missed deadlines, {} outside injected windows, over {} ticks; {}",
            totals.missed_deadlines,
            totals.unexcused_missed_deadlines,
            totals.executive_ticks,
            if records.probe_threads.0 == 0 {
                // No probe: a virtual-time run (no deadlines to miss) or a host that refused it.
                "the host probe did not run".to_owned()
            } else {
                format!(
                    "of those outside, {} fell in a second in which the host probe saw the machine stall ({} host \
                     stalls ≥ 10 ms in the run, longest {:.1} ms)",
                    totals.unexcused_misses_in_host_stalls, totals.host_stalls, totals.host_stall_max_ms
                )
            }
        ),
    }
}

/// The growth verdict over the judged series whose name starts with `prefix`,
/// with the worst of them: a failing one first, then a passing one, then an
/// inconclusive one.
fn growth_invariant(growth: &[SeriesGrowth], name: &'static str, rule: &'static str, prefix: &str) -> Invariant {
    let judged = || growth.iter().filter(|g| g.judged && g.series.starts_with(prefix));
    let rank = |v: Verdict| match v {
        Verdict::Fail => 2,
        Verdict::Pass => 1,
        Verdict::Inconclusive => 0,
    };
    let worst = judged()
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
        .unwrap_or_else(|| "no samples".into());
    Invariant { name, rule, verdict: combine(judged().map(|g| g.growth.verdict)), detail: worst }
}

fn recovery(records: &Records) -> Invariant {
    let unrecovered: Vec<String> = records
        .faults
        .iter()
        .filter(|f| f.kind.starts_with("kill:") && f.injected_s.is_some() && f.recovered_s.is_none())
        .map(|f| format!("{} at {:.0} s", f.kind, f.injected_s.unwrap_or(0.0)))
        .collect();
    let mut parts = Vec::new();
    if !unrecovered.is_empty() {
        parts.push(format!("not back: {}", unrecovered.join(", ")));
    }
    for (t, name, what) in &records.unexpected_exits {
        parts.push(format!("{name} at {t:.0} s: {what}"));
    }
    Invariant {
        name: "recovery",
        rule: "every killed process came back; no process exited unless killed",
        verdict: pass_if(unrecovered.is_empty() && records.unexpected_exits.is_empty()),
        detail: if parts.is_empty() { "every kill recovered".into() } else { parts.join("; ") },
    }
}
