//! Whole runs on virtual time beside the same run on the wall clock
//! (`spoac bench clock`): how much faster than real time `spoac run --clock
//! virtual` does a task, and whether every repetition decided the same.
//!
//! Each repetition is a fresh `spoac run … --format json` child (four processes,
//! started and stopped); its wall time is measured around the whole child,
//! start-up and shut-down included, because that is what a user and a test
//! wait for. The baseline is the same task on the wall clock, in the same
//! bench run.

use std::path::PathBuf;
use std::process::Command;
use std::time::Instant;

use serde_json::{Value, json};

use crate::BenchError;
use crate::report::Section;
use crate::stats::{Latency, Summary, times};

/// What to run.
#[derive(Debug, Clone)]
pub struct ClockBenchConfig {
    /// The `spoac` binary.
    pub exe: PathBuf,
    /// Repetitions on virtual time.
    pub runs: usize,
    /// Repetitions on the wall clock (the baseline).
    pub wall_runs: usize,
    /// Arguments of `spoac run` for both (layout, goal, seed, faults).
    pub run_args: Vec<String>,
}

/// One finished `spoac run`.
#[derive(Debug, Clone, PartialEq)]
pub struct RunTiming {
    /// The child's wall time, start to exit, ns.
    pub wall_ns: u64,
    /// Robot time to the goal: virtual seconds on virtual time, the run's own
    /// elapsed seconds on the wall clock.
    pub robot_s: f64,
    /// The decision digest.
    pub digest: String,
    /// Whether the world reached the goal.
    pub achieved: bool,
}

/// Both sets of runs.
#[derive(Debug, Clone)]
pub struct ClockBenchResults {
    /// What ran.
    pub config: ClockBenchConfig,
    /// On virtual time.
    pub virtual_runs: Vec<RunTiming>,
    /// On the wall clock.
    pub wall_runs: Vec<RunTiming>,
}

/// Runs `spoac run --format json [--clock virtual] args` once.
fn run_once(config: &ClockBenchConfig, virtual_time: bool) -> Result<RunTiming, BenchError> {
    let mut command = Command::new(&config.exe);
    command.args(["run", "--format", "json", "--timeout-s", "900"]).args(&config.run_args);
    if virtual_time {
        command.args(["--clock", "virtual"]);
    }
    let started = Instant::now();
    let output = command.output().map_err(|source| BenchError::Io { what: "starting spoac run".into(), source })?;
    let wall_ns = started.elapsed().as_nanos() as u64;
    let stdout = String::from_utf8_lossy(&output.stdout);
    let failed = |message: String| BenchError::Failed { what: "spoac run".into(), message };
    let line = stdout.lines().rev().find(|l| l.starts_with('{')).ok_or_else(|| {
        failed(format!(
            "no JSON summary (exit {:?}): {}",
            output.status.code(),
            String::from_utf8_lossy(&output.stderr)
        ))
    })?;
    let summary: Value = serde_json::from_str(line).map_err(|e| failed(format!("its summary is not JSON: {e}")))?;
    let robot_s = if virtual_time { summary["virtual_s"].as_f64() } else { summary["elapsed_s"].as_f64() };
    Ok(RunTiming {
        wall_ns,
        robot_s: robot_s.ok_or_else(|| failed(format!("its summary has no robot time: {line}")))?,
        digest: summary["digest"]["decisions"].as_str().unwrap_or("").to_owned(),
        achieved: summary["goal_achieved"] == true,
    })
}

/// Runs the wall-clock baseline first, then the virtual repetitions;
/// `progress(clock, index)` before each.
pub fn run(config: &ClockBenchConfig, mut progress: impl FnMut(&str, usize)) -> Result<ClockBenchResults, BenchError> {
    let mut wall_runs = Vec::with_capacity(config.wall_runs);
    for index in 0..config.wall_runs {
        progress("wall", index);
        wall_runs.push(run_once(config, false)?);
    }
    let mut virtual_runs = Vec::with_capacity(config.runs);
    for index in 0..config.runs {
        progress("virtual", index);
        virtual_runs.push(run_once(config, true)?);
    }
    Ok(ClockBenchResults { config: config.clone(), virtual_runs, wall_runs })
}

impl ClockBenchResults {
    /// Wall time per run, for one clock.
    fn wall(runs: &[RunTiming]) -> Summary {
        let mut latency = Latency::new();
        for run in runs {
            latency.record(run.wall_ns);
        }
        latency.summary()
    }

    /// Robot seconds per wall second of each virtual run, sorted.
    pub fn speed_ups(&self) -> Vec<f64> {
        let mut speed: Vec<f64> =
            self.virtual_runs.iter().map(|r| r.robot_s / (r.wall_ns as f64 / 1e9).max(f64::MIN_POSITIVE)).collect();
        speed.sort_by(f64::total_cmp);
        speed
    }

    /// Whether every virtual run decided the same (one digest).
    pub fn one_digest(&self) -> bool {
        self.virtual_runs.windows(2).all(|w| w[0].digest == w[1].digest)
    }
}

fn seconds(ns: u64) -> String {
    format!("{:.2}", ns as f64 / 1e9)
}

/// The section of a report.
pub fn section(results: &ClockBenchResults) -> Section {
    let (virtual_wall, wall_wall) =
        (ClockBenchResults::wall(&results.virtual_runs), ClockBenchResults::wall(&results.wall_runs));
    let ratio = wall_wall.ratio_to(&virtual_wall);
    let speed = results.speed_ups();
    let pick = |q: f64| speed.get(((speed.len() as f64 - 1.0) * q).round() as usize).copied().unwrap_or(f64::NAN);
    let robot = |runs: &[RunTiming]| runs.first().map_or(f64::NAN, |r| r.robot_s);
    let achieved = |runs: &[RunTiming]| runs.iter().filter(|r| r.achieved).count();
    let mut text = format!(
        "spoac run {} — {} on virtual time, {} on the wall clock (baseline)\n{:<22} {:>8} {:>8} {:>8} {:>8} {:>10} {:>9}\n",
        results.config.run_args.join(" "),
        results.virtual_runs.len(),
        results.wall_runs.len(),
        "wall time per run",
        "p50 s",
        "p90 s",
        "max s",
        "min s",
        "robot s",
        "achieved"
    );
    for (name, summary, runs) in
        [("virtual time", &virtual_wall, &results.virtual_runs), ("wall clock", &wall_wall, &results.wall_runs)]
    {
        text.push_str(&format!(
            "{name:<22} {:>8} {:>8} {:>8} {:>8} {:>10.1} {:>5} of {}\n",
            seconds(summary.p50),
            seconds(summary.p90),
            seconds(summary.max),
            seconds(summary.min),
            robot(runs),
            achieved(runs),
            runs.len()
        ));
    }
    text.push_str(&format!(
        "faster than real time (robot s / wall s of each virtual run): p50 {}, min {}, max {}\n\
         wall-clock run / virtual run, wall time: p50 {}, p90 {}\n\
         the same decisions in every virtual run: {}\n",
        times(pick(0.5)),
        times(pick(0.0)),
        times(pick(1.0)),
        times(ratio.p50),
        times(ratio.p90),
        if results.one_digest() { "yes" } else { "NO" }
    ));
    let json_runs = |runs: &[RunTiming]| -> Vec<Value> {
        runs.iter()
            .map(|r| json!({ "wall_s": r.wall_ns as f64 / 1e9, "robot_s": r.robot_s, "digest": r.digest, "achieved": r.achieved }))
            .collect()
    };
    Section {
        title: "Virtual time vs the wall clock".into(),
        markdown: format!("```\n{text}```\n"),
        json: json!({
            "bench": "clock",
            "run_args": results.config.run_args,
            "virtual": { "wall_ns": virtual_wall, "runs": json_runs(&results.virtual_runs) },
            "wall": { "wall_ns": wall_wall, "runs": json_runs(&results.wall_runs) },
            "faster_than_real_time": { "p50": pick(0.5), "min": pick(0.0), "max": pick(1.0) },
            "wall_run_over_virtual_run": ratio,
            "one_digest": results.one_digest(),
        }),
        text,
        plots: Vec::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn timing(wall_s: f64, robot_s: f64, digest: &str) -> RunTiming {
        RunTiming { wall_ns: (wall_s * 1e9) as u64, robot_s, digest: digest.into(), achieved: true }
    }

    fn results(virtual_runs: Vec<RunTiming>) -> ClockBenchResults {
        ClockBenchResults {
            config: ClockBenchConfig { exe: "spoac".into(), runs: virtual_runs.len(), wall_runs: 1, run_args: vec![] },
            virtual_runs,
            wall_runs: vec![timing(120.0, 114.0, "x")],
        }
    }

    #[test]
    fn the_speed_up_is_robot_time_over_wall_time_and_a_changed_decision_shows() {
        let same = results(vec![timing(4.0, 114.0, "a"), timing(6.0, 114.0, "a"), timing(5.0, 114.0, "a")]);
        let tenths: Vec<f64> = same.speed_ups().iter().map(|s| (s * 10.0).round() / 10.0).collect();
        assert_eq!(tenths, vec![19.0, 22.8, 28.5]);
        assert!(same.one_digest());
        let section = section(&same);
        assert!(section.text.contains("p50 22.8"), "{}", section.text);
        assert!(section.text.contains("every virtual run: yes"), "{}", section.text);
        assert_eq!(section.json["wall_run_over_virtual_run"]["p50"].as_f64().map(|r| r.round()), Some(24.0));

        let changed = results(vec![timing(4.0, 114.0, "a"), timing(4.0, 114.0, "b")]);
        assert!(!changed.one_digest());
        assert!(section_text(&changed).contains("every virtual run: NO"));
    }

    fn section_text(results: &ClockBenchResults) -> String {
        section(results).text
    }
}
