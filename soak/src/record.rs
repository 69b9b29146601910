//! What a soak run records as it goes, and the per-window view of it.
//!
//! Everything is appended with its time since the start of the run (s); windows
//! are computed from the records afterwards (and for the live line each window
//! prints), so a window never double-counts and the raw records stay available.

use std::collections::BTreeMap;

use spoac_ipc_schema::{LATENESS_BUCKETS, LoopStats, bucket_quantile_ns};

use super::ledger::LedgerCounts;
use super::metrics::ProcSample;

/// Most samples of each kind kept (1 Hz for 48 hours; beyond, the run refuses to start).
pub const MAX_SAMPLES: usize = 48 * 3600 * 8;

/// How a task ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum TaskOutcome {
    /// The planner reported the goal and the sim's ground truth agrees.
    Achieved,
    /// Failed; see the reason.
    Failed,
}

/// One task of the run.
#[derive(Debug, Clone, serde::Serialize)]
pub struct TaskRecord {
    /// 0-based.
    pub index: usize,
    /// The variant spec (replay with `spoac sim --layout SPEC`).
    pub variant: String,
    /// Goal template.
    pub goal: String,
    /// Goal formula.
    pub formula: String,
    /// Start (s from the start of the run), after the reset.
    pub started_s: f64,
    /// End (s).
    pub ended_s: f64,
    /// Outcome.
    pub outcome: TaskOutcome,
    /// Why it failed (or what the world check found).
    pub reason: Option<String>,
    /// Whether the system itself reported something that explains a failure (an
    /// OAC failure, a replan, an unreachable goal, an injected fault); a failure
    /// without one is "unfinished without a reason".
    pub reason_reported: bool,
    /// Replans during the task.
    pub replans: u32,
    /// OACs that ended failed, with their reasons (`grasp(cup1, …): target-not-seen`).
    pub oac_failures: Vec<String>,
    /// Faults injected during the task.
    pub faults: Vec<String>,
    /// The task's MCAP recording, when one was kept (`spoac soak --record`).
    pub recording: Option<String>,
}

/// One injected (or skipped) fault.
#[derive(Debug, Clone, serde::Serialize)]
pub struct FaultRecord {
    /// Index in the plan.
    pub index: usize,
    /// Kind (`kill:planner`).
    pub kind: String,
    /// Planned time (s).
    pub planned_s: f64,
    /// When it was injected (s); `None` when skipped.
    pub injected_s: Option<f64>,
    /// The concrete fault (`hide:cup1@0s-7.2s`, `SIGSTOP pid 4711 for 3.1 s`) or why it was skipped.
    pub detail: String,
    /// Window of its effect, in which missed deadlines are excused (stop, stall): start, end (s).
    pub window_s: Option<(f64, f64)>,
    /// For kills: when the process was back (s).
    pub recovered_s: Option<f64>,
}

/// One look at one process.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct ProcPoint {
    /// Time (s).
    pub t_s: f64,
    /// Process name in the group.
    pub name: &'static str,
    /// The sample.
    pub sample: ProcSample,
}

/// One `cea/stats` sample of the executive.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct StatsPoint {
    /// Time it was received (s).
    pub t_s: f64,
    /// Ticks so far.
    pub ticks: u64,
    /// Missed deadlines since the previous sample.
    pub missed: u64,
    /// Whether those fell into an injected stop or stall window.
    pub excused: bool,
    /// Loop allocations since the previous sample.
    pub allocations: u64,
    /// Overruns since the previous sample.
    pub overruns: u64,
    /// Wake-up lateness percentiles since the executive started (ns).
    pub lateness_ns: [u64; 4],
    /// Tick compute time p99 since the executive started (ns).
    pub tick_ns_p99: u64,
    /// Wake-ups since the previous sample per lateness bucket (see
    /// [`spoac_ipc_schema::LATENESS_BUCKETS`]).
    #[serde(skip)]
    pub lateness_buckets: [u64; LATENESS_BUCKETS],
}

impl StatsPoint {
    /// Lateness p50, p99, p99.9, max of `stats`.
    pub fn lateness(stats: &LoopStats) -> [u64; 4] {
        [stats.lateness_ns_p50, stats.lateness_ns_p99, stats.lateness_ns_p999, stats.lateness_ns_max]
    }
}

/// Shared memory of the group and of the whole `/dev/shm`.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct ShmPoint {
    /// Time (s).
    pub t_s: f64,
    /// The group's shared-memory files.
    pub files: u32,
    /// Their allocated bytes.
    pub bytes: u64,
    /// Everything used on `/dev/shm` (every user's).
    pub fs_used_bytes: u64,
}

/// A replan.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ReplanRecord {
    /// Time (s).
    pub t_s: f64,
    /// Task index.
    pub task: usize,
    /// The planner's cause.
    pub cause: String,
}

/// Everything a run recorded.
#[derive(Debug, Default, serde::Serialize)]
pub struct Records {
    /// Tasks, in order.
    pub tasks: Vec<TaskRecord>,
    /// Faults, in plan order.
    pub faults: Vec<FaultRecord>,
    /// Process samples.
    pub processes: Vec<ProcPoint>,
    /// Executive statistics.
    pub stats: Vec<StatsPoint>,
    /// Shared memory.
    pub shm: Vec<ShmPoint>,
    /// Replans.
    pub replans: Vec<ReplanRecord>,
    /// OAC starts (s), for the per-window count.
    pub oac_started_s: Vec<f64>,
    /// Processes that exited or restarted without an injected kill: (s, name, what).
    pub unexpected_exits: Vec<(f64, String, String)>,
    /// Host load average (1 min) samples: (s, load).
    pub load: Vec<(f64, f64)>,
    /// Wake-ups of the host probe at least `probe::PROBE_STALL_NS` late.
    pub host_stalls: Vec<HostStall>,
    /// Probe threads that ran (0: no probe), and how many of them got SCHED_FIFO.
    pub probe_threads: (usize, usize),
    /// Host stalls the probe's queue could not keep (counted, not recorded).
    pub host_stalls_dropped: u64,
}

/// How far (s) before a stats sample a host stall may lie and still count for
/// the sample's missed deadlines (the executive publishes once a second).
pub const HOST_STALL_MATCH_S: f64 = 1.6;

/// A stall of the machine, seen by the host probe.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct HostStall {
    /// When the probe thread woke (s).
    pub t_s: f64,
    /// Its CPU.
    pub cpu: u32,
    /// How late it woke (ms).
    pub late_ms: f64,
}

/// One window of the run.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Window {
    /// Start (s).
    pub start_s: f64,
    /// End (s).
    pub end_s: f64,
    /// Tasks that started in the window.
    pub tasks_started: usize,
    /// Tasks that ended achieved in the window.
    pub achieved: usize,
    /// Tasks that ended failed in the window.
    pub failed: usize,
    /// Their reasons.
    pub failure_reasons: Vec<String>,
    /// Replans.
    pub replans: usize,
    /// Replan causes, shortened, with counts.
    pub replan_causes: BTreeMap<String, usize>,
    /// OACs started.
    pub oacs_started: usize,
    /// Faults injected (kinds).
    pub faults: Vec<String>,
    /// Missed deadlines, excused ones included.
    pub missed_deadlines: u64,
    /// Missed deadlines outside injected stop/stall windows.
    pub unexcused_missed_deadlines: u64,
    /// Loop allocations.
    pub loop_allocations: u64,
    /// Overruns.
    pub overruns: u64,
    /// Lateness p50, p99, p99.9, max (µs) since the executive started, at the window's end.
    pub lateness_us: [f64; 4],
    /// Lateness p50, p99, p99.9, max (µs) of the wake-ups in this window, as the
    /// upper bounds of the power-of-two buckets they fall in.
    pub window_lateness_us: [f64; 4],
    /// Per process: (pid, RSS KiB, fds, threads) at the window's last sample.
    pub processes: BTreeMap<String, (u32, u64, u32, u32)>,
    /// Group shared memory at the window's end: files, bytes.
    pub shm: (u32, u64),
    /// Host load average at the window's end.
    pub load: f64,
}

/// A short form of a replan cause for grouping (`grasp(cup1, …) failed: object-slipped` →
/// `failed: object-slipped`; a policy mismatch → `preconds-true: …` up to the first fact).
pub fn cause_key(cause: &str) -> String {
    if let Some(i) = cause.find("failed: ") {
        let rest = &cause[i..];
        return rest.split([';', ',', ' ']).take(2).collect::<Vec<_>>().join(" ");
    }
    let words: Vec<&str> = cause.split_whitespace().take(4).collect();
    words.join(" ")
}

/// p50, p99, p99.9 and max (µs, bucket upper bounds) of the samples' wake-ups.
pub fn window_lateness_us(samples: &[&StatsPoint]) -> [f64; 4] {
    let mut counts = [0u64; LATENESS_BUCKETS];
    for sample in samples {
        for (total, n) in counts.iter_mut().zip(sample.lateness_buckets) {
            *total += n;
        }
    }
    [0.5, 0.99, 0.999, 1.0].map(|q| bucket_quantile_ns(&counts, q) as f64 / 1e3)
}

impl Records {
    /// The windows of length `window_s` over `[0, end_s)`.
    pub fn windows(&self, window_s: f64, end_s: f64) -> Vec<Window> {
        let count = ((end_s / window_s).ceil() as usize).max(1);
        (0..count).map(|i| self.window(i as f64 * window_s, ((i + 1) as f64 * window_s).min(end_s))).collect()
    }

    /// One window `[start_s, end_s)`.
    pub fn window(&self, start_s: f64, end_s: f64) -> Window {
        let inside = |t: f64| t >= start_s && t < end_s;
        let ended: Vec<&TaskRecord> = self.tasks.iter().filter(|t| inside(t.ended_s)).collect();
        let mut replan_causes = BTreeMap::new();
        for replan in self.replans.iter().filter(|r| inside(r.t_s)) {
            *replan_causes.entry(cause_key(&replan.cause)).or_insert(0) += 1;
        }
        let stats: Vec<&StatsPoint> = self.stats.iter().filter(|s| inside(s.t_s)).collect();
        let last_stats = self.stats.iter().rev().find(|s| s.t_s < end_s);
        let mut processes = BTreeMap::new();
        for point in self.processes.iter().filter(|p| inside(p.t_s)) {
            let s = point.sample;
            processes.insert(point.name.to_owned(), (s.pid, s.rss_kib, s.fds, s.threads));
        }
        Window {
            start_s,
            end_s,
            tasks_started: self.tasks.iter().filter(|t| inside(t.started_s)).count(),
            achieved: ended.iter().filter(|t| t.outcome == TaskOutcome::Achieved).count(),
            failed: ended.iter().filter(|t| t.outcome == TaskOutcome::Failed).count(),
            failure_reasons: ended.iter().filter_map(|t| t.reason.clone()).collect(),
            replans: self.replans.iter().filter(|r| inside(r.t_s)).count(),
            replan_causes,
            oacs_started: self.oac_started_s.iter().filter(|t| inside(**t)).count(),
            faults: self.faults.iter().filter(|f| f.injected_s.is_some_and(inside)).map(|f| f.kind.clone()).collect(),
            missed_deadlines: stats.iter().map(|s| s.missed).sum(),
            unexcused_missed_deadlines: stats.iter().filter(|s| !s.excused).map(|s| s.missed).sum(),
            loop_allocations: stats.iter().map(|s| s.allocations).sum(),
            overruns: stats.iter().map(|s| s.overruns).sum(),
            lateness_us: last_stats.map_or([0.0; 4], |s| s.lateness_ns.map(|ns| ns as f64 / 1e3)),
            window_lateness_us: window_lateness_us(&stats),
            processes,
            shm: self.shm.iter().rev().find(|s| s.t_s < end_s).map_or((0, 0), |s| (s.files, s.bytes)),
            load: self.load.iter().rev().find(|l| l.0 < end_s).map_or(0.0, |l| l.1),
        }
    }

    /// The longest host stall (ms) that woke the probe in the second a stats sample
    /// at `t_s` covers (with the sample's delivery delay).
    pub fn host_stall_near(&self, t_s: f64) -> Option<f64> {
        self.host_stall_in(t_s - HOST_STALL_MATCH_S, t_s + 0.1)
    }

    /// The longest host stall (ms) that woke the probe in `[from_s, to_s]`.
    pub fn host_stall_in(&self, from_s: f64, to_s: f64) -> Option<f64> {
        self.host_stalls.iter().filter(|s| s.t_s >= from_s && s.t_s <= to_s).map(|s| s.late_ms).reduce(f64::max)
    }

    /// Whether `[from_s, to_s]` overlaps an injected stop or stall window.
    pub fn in_stall_window(&self, from_s: f64, to_s: f64) -> bool {
        self.faults.iter().filter_map(|f| f.window_s).any(|(a, b)| from_s <= b && to_s >= a)
    }
}

/// Totals of a run, for the summary and `--format json`.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Totals {
    /// Run length (s).
    pub elapsed_s: f64,
    /// Tasks.
    pub tasks: usize,
    /// Achieved.
    pub achieved: usize,
    /// Failed.
    pub failed: usize,
    /// Failed without a reason the system reported.
    pub failed_without_reason: usize,
    /// Replans.
    pub replans: usize,
    /// Faults injected.
    pub faults_injected: usize,
    /// Faults planned but not injected (the run ended, or they could not apply).
    pub faults_skipped: usize,
    /// Injected faults by kind.
    pub faults_by_kind: BTreeMap<String, usize>,
    /// OAC accounting.
    pub oacs: LedgerCounts,
    /// Executive ticks.
    pub executive_ticks: u64,
    /// Missed deadlines.
    pub missed_deadlines: u64,
    /// Outside injected stop/stall windows.
    pub unexcused_missed_deadlines: u64,
    /// Loop allocations.
    pub loop_allocations: u64,
    /// Lateness p50, p99, p99.9, max (µs) over the whole run (the executive's own histogram).
    pub lateness_us: [f64; 4],
    /// Process exits that were not injected.
    pub unexpected_exits: usize,
    /// Host stalls the probe saw, and the longest (ms).
    pub host_stalls: usize,
    /// See [`Totals::host_stalls`].
    pub host_stall_max_ms: f64,
    /// Missed deadlines outside injected windows in a second in which the probe saw a host stall.
    pub unexcused_misses_in_host_stalls: u64,
}
