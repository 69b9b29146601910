//! `spoac soak`: leave the whole process group running through randomised
//! make-drink tasks while faults strike, and prove that nothing degrades.
//!
//! Starts the group under the supervisor (`spoac_group`) on the wall clock or on
//! virtual time (`--clock virtual`), runs task after task
//! (each a seeded [`Variant`](spoac_sim::Variant) of the kitchen) for
//! `--duration`, injects the `--faults` plan, and writes a Markdown report with SVG
//! plots and a JSON summary to `--out`. Exit 0 when every invariant holds (or
//! cannot be judged yet: a run too short for a growth verdict), 1 when one breaks,
//! 2 on bad input or a group that does not start. See `spoac_soak` and the README.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;

use spoac_soak::driver::{self, SoakOptions};
use spoac_soak::metrics::Verdict;
use spoac_soak::plan::{FaultPlanSpec, duration};
use spoac_soak::report::{self, RunInfo};

/// Arguments of `spoac soak`.
#[derive(Debug, clap::Args)]
pub struct SoakArgs {
    /// How long to run (e.g. `20m`, `1h`, `300s`); the task running then is finished.
    #[arg(long, value_parser = parse_duration)]
    pub duration: std::time::Duration,
    /// Seed of the variants and the faults: the same seed gives the same plan.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Fault plan, e.g. `every=60s`, `none`, `every=30s,kinds=slip+kill:planner`, `stall@5m`
    /// (grammar in soak/src/plan.rs).
    #[arg(long, default_value = "every=60s")]
    pub faults: String,
    /// Output: text (a line per task, fault and window, then the verdicts) or json (the summary).
    #[arg(long, value_enum, default_value_t)]
    pub format: super::Format,
    /// Directory for report.md, summary.json and the plots (default: `soak-<group>`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Process group (default: `soak-<pid>`).
    #[arg(long)]
    pub group: Option<String>,
    /// Window length of the report (e.g. `60s`).
    #[arg(long, default_value = "60s", value_parser = parse_duration)]
    pub window: std::time::Duration,
    /// Samples younger than this (from each process's start) are left out of the growth verdicts.
    #[arg(long, default_value = "120s", value_parser = parse_duration)]
    pub warmup: std::time::Duration,
    /// Per-task timeout (default: 300 s with one cup, 420 s with two).
    #[arg(long, value_parser = parse_duration)]
    pub task_timeout: Option<std::time::Duration>,
    /// Detection noise σ (m) between faults.
    #[arg(long, default_value_t = 0.005)]
    pub noise: f32,
    /// Launch file of the group (default: launch/default.toml as shipped).
    #[arg(long)]
    pub launch: Option<PathBuf>,
    /// Leave out the variants in which the robot starts with a cup in a hand (by default
    /// they are drawn, and the soak tells the executive what it holds after the reset).
    #[arg(long)]
    pub no_hold_variants: bool,
    /// Record each task into `OUT/recordings/task-NNNN.mcap`: keep only the failed
    /// tasks' files, or all of them.
    #[arg(long, value_enum)]
    pub record: Option<KeepArg>,
    /// The group's clock: `wall` (real time) or `virtual` (the sim's time, as fast as
    /// the CPUs allow; every time of the run and its report is virtual). Default:
    /// the launch file's (`wall` for the shipped one).
    #[arg(long, value_name = "wall|virtual")]
    pub clock: Option<spoac_ipc_schema::ClockKind>,
    /// Episode file the LTM records every OAC into (SQLite; `spoac episodes stats`).
    /// A file from an earlier soak is where this one's planner starts from.
    #[arg(long, value_name = "FILE")]
    pub episodes: Option<PathBuf>,
    /// The planner's step costs with `--episodes`: `episodes` (learn) or `off` (record only).
    #[arg(long, value_enum, default_value_t = super::planner::StepCostsArg::Episodes, requires = "episodes")]
    pub step_costs: super::planner::StepCostsArg,
    /// Sim faults in force in every task from its reset on, besides the fault plan's,
    /// e.g. `weak-grip:left:cup:0.8@0s` (the grammar of `spoac sim --faults`).
    #[arg(long, default_value = "")]
    pub world_faults: String,
}

/// `--record failed|all`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum KeepArg {
    /// Only the failed tasks' recordings.
    Failed,
    /// Every task's recording.
    All,
}

/// A `--duration` that is not a number with a unit.
#[derive(Debug, thiserror::Error)]
#[error("bad duration {0:?}: expected a number with unit ms, s, m or h")]
pub(crate) struct BadDuration(String);

pub(crate) fn parse_duration(text: &str) -> Result<std::time::Duration, BadDuration> {
    duration(text).ok_or_else(|| BadDuration(text.to_owned()))
}

/// Runs `spoac soak`.
pub fn run(args: SoakArgs) -> anyhow::Result<ExitCode> {
    let group = args.group.clone().unwrap_or_else(|| format!("soak-{}", std::process::id()));
    spoac_ipc_schema::validate_group(&group)?;
    let plan = FaultPlanSpec::parse(&args.faults)?;
    spoac_sim::FaultSchedule::parse(&args.world_faults)
        .with_context(|| format!("--world-faults {:?}", args.world_faults))?;
    let faults = plan.schedule(args.seed, args.duration);
    let out = args.out.clone().unwrap_or_else(|| PathBuf::from(format!("soak-{group}")));
    std::fs::create_dir_all(&out).with_context(|| format!("create the report directory {}", out.display()))?;
    let text = args.format == super::Format::Text;
    spoac_ipc_schema::shutdown::install().context("installing the SIGINT/SIGTERM handlers")?;
    let started_unix_ms = spoac_group::unix_ms();
    let options = SoakOptions {
        group: group.clone(),
        duration: args.duration,
        seed: args.seed,
        faults,
        task_timeout: args.task_timeout,
        noise_m: args.noise,
        launch: args.launch.clone(),
        verbose: text,
        window: args.window,
        hold_variants: !args.no_hold_variants,
        record: match args.record {
            Some(keep) => {
                let dir = out.join("recordings");
                std::fs::create_dir_all(&dir).with_context(|| format!("create {}", dir.display()))?;
                let keep = match keep {
                    KeepArg::Failed => driver::KeepRecordings::Failed,
                    KeepArg::All => driver::KeepRecordings::All,
                };
                Some(driver::RecordTasks { keep, dir })
            }
            None => None,
        },
        clock: args.clock,
        episodes: args.episodes.clone(),
        step_costs: args.step_costs == super::planner::StepCostsArg::Episodes,
        world_faults: args.world_faults.clone(),
    };
    let outcome = driver::run(options)?;

    let records = &outcome.records;
    let final_lateness = outcome.last_stats.map_or([0; 4], |s| spoac_soak::record::StatsPoint::lateness(&s));
    let totals = report::totals(records, outcome.ledger.counts, outcome.elapsed_s, final_lateness);
    let growth = report::growth_series(records, args.warmup.as_secs_f64());
    let mut invariants = report::invariants(records, &totals, &outcome.ledger.details, &growth);
    invariants.push(report::Invariant {
        name: "clean-stop",
        rule: "nothing of the group left in /dev/shm or /tmp/iceoryx2 after the supervisor stopped it",
        verdict: if outcome.stale.is_empty() { Verdict::Pass } else { Verdict::Fail },
        detail: if outcome.stale.is_empty() {
            "nothing left".into()
        } else {
            let shown: Vec<&str> = outcome.stale.iter().take(4).map(String::as_str).collect();
            format!("{} resources left, e.g. {}", outcome.stale.len(), shown.join(", "))
        },
    });
    invariants.push(report::Invariant {
        name: "run-complete",
        rule: "the soak ran its whole duration: the group kept working to the end",
        verdict: if outcome.ended_early.is_none() { Verdict::Pass } else { Verdict::Fail },
        detail: match &outcome.ended_early {
            None => format!("ran {:.0} s of {:.0} s asked", outcome.elapsed_s, args.duration.as_secs_f64()),
            Some(why) => format!("ended after {:.0} s: {why}", outcome.elapsed_s),
        },
    });
    let info = RunInfo {
        command: std::env::args().collect::<Vec<_>>().join(" "),
        group: group.clone(),
        seed: args.seed,
        duration_s: args.duration.as_secs_f64(),
        window_s: args.window.as_secs_f64(),
        warmup_s: args.warmup.as_secs_f64(),
        faults: args.faults.clone(),
        host: host_description(),
        realtime: outcome.last_stats.map(|s| s.realtime_scheduling),
        started_unix_ms,
        clock: outcome.clock.to_string(),
        wall_s: outcome.wall_s,
    };
    let windows = records.windows(args.window.as_secs_f64(), outcome.elapsed_s);
    let plots =
        report::write_plots(&out, records).with_context(|| format!("write the plots into {}", out.display()))?;
    let markdown = report::markdown(&info, records, &totals, &invariants, &growth, &windows, &plots);
    std::fs::write(out.join("report.md"), markdown).with_context(|| format!("write {}/report.md", out.display()))?;
    let summary = report::summary_json(&info, &totals, &invariants, &growth);
    std::fs::write(out.join("summary.json"), serde_json::to_string_pretty(&summary)?)
        .with_context(|| format!("write {}/summary.json", out.display()))?;
    let records_json = serde_json::to_string(records)?;
    std::fs::write(out.join("records.json"), records_json)
        .with_context(|| format!("write {}/records.json", out.display()))?;

    let ok = invariants.iter().all(|i| i.verdict != Verdict::Fail);
    if text {
        match outcome.clock {
            spoac_ipc_schema::ClockKind::Wall => {
                println!("--- soak summary ({:.0} s, report in {}) ---", outcome.elapsed_s, out.display());
            }
            spoac_ipc_schema::ClockKind::Virtual => println!(
                "--- soak summary ({:.0} s of virtual time in {:.0} s of wall time, {:.1}× real time; report in {}) ---",
                outcome.elapsed_s,
                outcome.wall_s,
                outcome.elapsed_s / outcome.wall_s.max(1e-9),
                out.display()
            ),
        }
        println!(
            "tasks {} ({} achieved, {} failed), replans {}, faults {} injected, OACs {} started",
            totals.tasks, totals.achieved, totals.failed, totals.replans, totals.faults_injected, totals.oacs.started
        );
        for i in &invariants {
            println!("{:<16} {:<12} {}", i.name, i.verdict.as_str(), i.detail);
        }
    } else {
        println!("{summary}");
    }
    Ok(if ok { ExitCode::SUCCESS } else { ExitCode::from(1) })
}

fn host_description() -> String {
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    let kernel = std::fs::read_to_string("/proc/sys/kernel/osrelease").unwrap_or_default();
    format!("{cores} cores, Linux {}", kernel.trim())
}
