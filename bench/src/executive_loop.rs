//! The executive's 30 Hz loop with the make-drink group running: `spoac ltm`,
//! `spoac sim`, `spoac planner` working on the make-drink goal (unless told not
//! to) and `spoac executive --ticks N`, optionally beside CPU-burning processes.
//!
//! Measured in the same run:
//! * the executive's own statistics (tick compute time and wake-up lateness, HDR
//!   histograms in the loop thread, printed by `spoac executive --json`);
//! * the baseline: a bare thread of this process that only sleeps to absolute
//!   30 Hz deadlines (what the kernel gives any periodic thread here), every tick
//!   recorded, so its lateness over time is exact;
//! * the executive's lateness over time and the snapshot delivery latency, from a
//!   reader that sleeps on `cea/snapshot` as the planner does. Each snapshot
//!   carries the loop's wake-up time; its phase against the 30 Hz grid gives the
//!   lateness up to a constant, which is fixed by aligning the median with the
//!   executive's own p50 ("reconstructed" in the report). Lateness beyond half a
//!   period would wrap and is not expected here.

use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};
use std::time::Duration;

use serde_json::Value;
use spoac_executive::rt::try_realtime;
use spoac_ipc_schema::services::CEA_SNAPSHOT;
use spoac_ipc_schema::{Role, Transport};

use crate::BenchError;
use crate::machine::{monotonic_ns, sleep_until_ns};
use crate::process::{self, READY_TIMEOUT};
use crate::recording::{self, RecorderCounts};
use crate::stats::Latency;

/// Runs so far in this process: each gets a group of its own.
static RUNS: AtomicU32 = AtomicU32::new(0);

/// The loop period (30 Hz), as the executive's default.
pub const PERIOD_NS: u64 = spoac_roles::executive::DEFAULT_PERIOD_NS;
/// SCHED_FIFO priority of the baseline thread (just below the executive's loop).
pub const BASELINE_PRIORITY: i32 = spoac_roles::executive::LOOP_PRIORITY - 1;
/// Snapshots the reader keeps (one per tick; more ticks are not recorded).
pub const MAX_OBSERVED_TICKS: usize = 1_000_000;

/// What to run.
#[derive(Debug, Clone)]
pub struct LoopConfig {
    /// The `spoac` binary.
    pub exe: PathBuf,
    /// Executive ticks.
    pub ticks: u64,
    /// CPU-burning processes beside the group.
    pub load: u32,
    /// Run the planner on the make-drink goal.
    pub plan: bool,
    /// Record the group into this MCAP file with a `spoac record` child.
    pub record: Option<PathBuf>,
    /// Run the executive's copying snapshot path (`--snapshot-copy`): the
    /// baseline of [`crate::snapshot_paths`].
    pub snapshot_copy: bool,
}

impl LoopConfig {
    /// A short name of the phase: `idle` or `load2`.
    pub fn label(&self) -> String {
        if self.load == 0 { "idle".to_owned() } else { format!("load{}", self.load) }
    }
}

/// One tick seen by the snapshot reader.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ObservedTick {
    /// The executive's tick.
    pub tick: u64,
    /// The loop's wake-up time carried by the snapshot.
    pub woke_ns: u64,
    /// When the reader held the snapshot.
    pub received_ns: u64,
}

/// A loop run.
#[derive(Debug, Clone)]
pub struct LoopResults {
    /// The configuration.
    pub config: LoopConfig,
    /// `spoac executive --json`'s statistics.
    pub executive: Value,
    /// Baseline lateness.
    pub baseline: Latency,
    /// Baseline lateness per tick: (seconds since start, ns).
    pub baseline_series: Vec<(f64, u64)>,
    /// Deadlines the baseline missed.
    pub baseline_missed: u64,
    /// The baseline got SCHED_FIFO.
    pub baseline_fifo: bool,
    /// When the baseline started: the time origin of both series.
    pub start_ns: u64,
    /// Ticks seen by the snapshot reader.
    pub observed: Vec<ObservedTick>,
    /// What the recorder wrote, when the phase was recorded.
    pub recorder: Option<RecorderCounts>,
}

impl LoopResults {
    /// A figure of the executive's JSON (`tick_ns`/`lateness_ns`, `p50`…).
    pub fn executive_figure(&self, group: &str, key: &str) -> Option<u64> {
        self.executive.get(group)?.get(key)?.as_u64()
    }

    /// Snapshot delivery: loop wake-up → a sleeping reader holds the snapshot.
    pub fn delivery(&self) -> Latency {
        let mut latency = Latency::new();
        for t in &self.observed {
            latency.record_interval(t.woke_ns, t.received_ns);
        }
        latency
    }

    /// Snapshots the reader missed (gaps in the tick numbers).
    pub fn missed_snapshots(&self) -> u64 {
        self.observed.windows(2).map(|w| w[1].tick.saturating_sub(w[0].tick + 1)).sum()
    }

    /// The executive's lateness per observed tick, reconstructed from the
    /// snapshots' wake-up times (see the module docs): (seconds, ns).
    ///
    /// Tick `k` woke at `D + (k + skipped) · P + L_k`: `D` is the unknown first
    /// deadline, `skipped` the deadlines the loop skipped after late ticks (a
    /// tick `L` late skips `⌊L / P⌋`). Walking the ticks in order recovers
    /// `L_k - L_first` exactly, however late a tick is; the constant is fixed by
    /// aligning the median with the executive's own p50.
    pub fn reconstructed_lateness(&self) -> Vec<(f64, u64)> {
        let Some(first) = self.observed.first() else { return Vec::new() };
        let period = PERIOD_NS as i128;
        let mut skipped = 0i128;
        let relative: Vec<i128> = self
            .observed
            .iter()
            .map(|t| {
                let grid = (t.tick as i128 - first.tick as i128 + skipped) * period;
                let late = t.woke_ns as i128 - first.woke_ns as i128 - grid;
                skipped += late.max(0) / period;
                late
            })
            .collect();
        let mut sorted = relative.clone();
        sorted.sort_unstable();
        let median = sorted[sorted.len() / 2];
        let anchor = self.executive_figure("lateness_ns", "p50").unwrap_or(0) as i128;
        let origin = if self.start_ns > 0 && self.start_ns <= first.woke_ns { self.start_ns } else { first.woke_ns };
        self.observed
            .iter()
            .zip(relative)
            .map(|(t, r)| {
                let seconds = t.woke_ns.saturating_sub(origin) as f64 / 1e9;
                (seconds, (r - median + anchor).max(0) as u64)
            })
            .collect()
    }
}

fn snapshot_reader(
    group: String,
    stop: Arc<AtomicBool>,
    ready: std::sync::mpsc::Sender<Result<(), BenchError>>,
) -> Vec<ObservedTick> {
    let setup = || -> Result<_, BenchError> {
        let transport = Transport::open(&group, Role::Bench)?;
        let subscriber = transport.subscriber(&CEA_SNAPSHOT)?;
        Ok((transport, subscriber))
    };
    let (_transport, subscriber) = match setup() {
        Ok(ports) => {
            let _ = ready.send(Ok(()));
            ports
        }
        Err(e) => {
            let _ = ready.send(Err(e));
            return Vec::new();
        }
    };
    let mut observed = Vec::new();
    while !stop.load(Ordering::Relaxed) {
        let _ = subscriber.wait(Duration::from_millis(100));
        while let Ok(Some(sample)) = subscriber.receive() {
            let received_ns = monotonic_ns();
            if observed.len() < MAX_OBSERVED_TICKS {
                observed.push(ObservedTick { tick: sample.tick, woke_ns: sample.timestamp_ns, received_ns });
            }
        }
    }
    observed
}

struct Baseline {
    lateness: Latency,
    series: Vec<(f64, u64)>,
    missed: u64,
    fifo: bool,
    start_ns: u64,
}

fn baseline(ticks: u64) -> Baseline {
    let realtime = try_realtime(BASELINE_PRIORITY);
    let mut lateness = Latency::new();
    let mut series = Vec::with_capacity(ticks as usize);
    let start = monotonic_ns();
    let mut deadline = start + PERIOD_NS;
    let mut missed = 0u64;
    for _ in 0..ticks {
        sleep_until_ns(deadline);
        let late = monotonic_ns().saturating_sub(deadline);
        lateness.record(late);
        series.push(((deadline - start) as f64 / 1e9, late));
        deadline += PERIOD_NS;
        while deadline <= monotonic_ns() {
            deadline += PERIOD_NS;
            missed += 1;
        }
    }
    Baseline { lateness, series, missed, fifo: realtime.fifo.is_ok(), start_ns: start }
}

/// Runs the group, the executive for `ticks` ticks, the baseline and the reader.
pub fn run(config: &LoopConfig) -> Result<LoopResults, BenchError> {
    let exe = &config.exe;
    let run = RUNS.fetch_add(1, Ordering::Relaxed);
    let group = format!("bl{}-{}-{run}", std::process::id(), config.label());
    // The recorder first, as `spoac run --record` starts it: it sees the group from its first message.
    let recorder = match &config.record {
        Some(path) => Some(recording::start_recorder(exe, &group, path, true)?),
        None => None,
    };
    let _ltm = process::spawn_role(exe, Role::Ltm, &group, &[], None)?;
    let _sim = process::spawn_role(exe, Role::Sim, &group, &[], None)?;
    let planner = if config.plan { Some(process::spawn_role(exe, Role::Planner, &group, &[], None)?) } else { None };
    let _burners: Vec<_> = (0..config.load)
        .map(|_| process::spawn("CPU burner", std::path::Path::new("sh"), &["-c", "while :; do :; done"], None))
        .collect::<Result<_, _>>()?;
    if config.plan {
        let status = Command::new(exe)
            .args(["goal", "--group", &group, "--cup", "cup1", "--juice", "applejuice"])
            .stdout(Stdio::null())
            .status()
            .map_err(|source| BenchError::Io { what: "running spoac goal".into(), source })?;
        if !status.success() {
            return Err(BenchError::Failed { what: "spoac goal".into(), message: format!("exited with {status}") });
        }
    }
    let stop = Arc::new(AtomicBool::new(false));
    let (ready_tx, ready_rx) = std::sync::mpsc::channel();
    let reader = {
        let (group, stop) = (group.clone(), Arc::clone(&stop));
        std::thread::spawn(move || snapshot_reader(group, stop, ready_tx))
    };
    match ready_rx.recv_timeout(READY_TIMEOUT) {
        Ok(Ok(())) => {}
        Ok(Err(error)) => return Err(error),
        Err(_) => return Err(BenchError::Failed { what: "snapshot reader".into(), message: "did not start".into() }),
    }
    let ticks = config.ticks;
    let baseline = std::thread::spawn(move || baseline(ticks));
    let mut executive_args = vec![Role::Executive.as_str().to_owned(), "--group".into(), group.clone()];
    executive_args.extend(["--ticks".into(), ticks.to_string(), "--json".into()]);
    if config.snapshot_copy {
        executive_args.push("--snapshot-copy".into());
    }
    let output = Command::new(exe)
        .args(&executive_args)
        .stderr(Stdio::piped())
        .output()
        .map_err(|source| BenchError::Io { what: "running spoac executive".into(), source })?;
    let baseline = baseline
        .join()
        .map_err(|_| BenchError::Failed { what: "baseline thread".into(), message: "panicked".into() })?;
    stop.store(true, Ordering::Relaxed);
    let observed = reader.join().unwrap_or_default();
    drop(planner);
    let recorder = match (recorder, &config.record) {
        (Some(child), Some(path)) => Some(recording::stop_recorder(child, path)?),
        _ => None,
    };
    let stdout = String::from_utf8_lossy(&output.stdout);
    let executive = stdout
        .lines()
        .rev()
        .find(|l| l.starts_with('{'))
        .and_then(|line| serde_json::from_str::<Value>(line).ok())
        .ok_or_else(|| BenchError::Failed {
            what: "spoac executive".into(),
            message: format!(
                "printed no statistics ({}); stderr: {}",
                output.status,
                String::from_utf8_lossy(&output.stderr).trim()
            ),
        })?;
    Ok(LoopResults {
        config: config.clone(),
        executive,
        baseline: baseline.lateness,
        baseline_series: baseline.series,
        baseline_missed: baseline.missed,
        baseline_fifo: baseline.fifo,
        start_ns: baseline.start_ns,
        observed,
        recorder,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn results(observed: Vec<ObservedTick>) -> LoopResults {
        LoopResults {
            config: LoopConfig {
                exe: PathBuf::new(),
                ticks: 0,
                load: 0,
                plan: false,
                record: None,
                snapshot_copy: false,
            },
            executive: serde_json::json!({ "lateness_ns": { "p50": 50_000 } }),
            baseline: Latency::new(),
            baseline_series: Vec::new(),
            baseline_missed: 0,
            baseline_fifo: false,
            start_ns: 0,
            observed,
            recorder: None,
        }
    }

    /// Ticks with these lateness values, skipping deadlines as the executive does.
    fn ticks(late: &[u64]) -> Vec<ObservedTick> {
        let mut deadline = 7_000_000_000u64;
        late.iter()
            .enumerate()
            .map(|(k, &l)| {
                let woke = deadline + l;
                deadline += PERIOD_NS;
                while deadline <= woke {
                    deadline += PERIOD_NS; // skipped, as the loop does after a late tick
                }
                ObservedTick { tick: k as u64 + 1, woke_ns: woke, received_ns: woke + 30_000 }
            })
            .collect()
    }

    #[test]
    fn lateness_is_reconstructed_from_the_phase_against_the_grid() {
        let late = [40_000u64, 50_000, 60_000, 2_000_000, 50_000];
        let observed = ticks(&late);
        let r = results(observed);
        let series: Vec<u64> = r.reconstructed_lateness().into_iter().map(|p| p.1).collect();
        assert_eq!(series, late.to_vec());
        let delivery = r.delivery().summary().p50;
        assert!(delivery.abs_diff(30_000) <= 30, "{delivery} (HDR precision is 0.1 %)");
        assert_eq!(r.missed_snapshots(), 0);
    }

    /// Regression: a tick more than half a period late wrapped around to 0.
    #[test]
    fn a_tick_later_than_half_a_period_or_a_whole_one_is_not_wrapped() {
        let late = [50_000u64, 25_000_000, 50_000, 40_000_000, 50_000, 60_000, 40_000];
        let series: Vec<u64> = results(ticks(&late)).reconstructed_lateness().into_iter().map(|p| p.1).collect();
        assert_eq!(series, late.to_vec());
    }

    #[test]
    fn gaps_in_tick_numbers_are_missed_snapshots() {
        let tick = |tick| ObservedTick { tick, woke_ns: tick * PERIOD_NS, received_ns: tick * PERIOD_NS + 1 };
        assert_eq!(results(vec![tick(1), tick(2), tick(5), tick(6)]).missed_snapshots(), 2);
    }
}
