//! Runs the planner on every instance under a benchmark folder and prints one
//! line per instance: `cargo run --release -p spoac-planner --example ipc_sweep -- [DIR] [SECONDS] [opt|anytime]`.
//! `DIR` defaults to `$SPOAC_BENCHMARKS`, else `shared/benchmarks/pddl` beside the repository.

use spoac_planner::pddl::{PddlTask, plan, validate};
use spoac_planner::{PlanOutcome, SearchConfig, SearchMode};
use std::path::PathBuf;
use std::time::{Duration, Instant};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let root = match args.get(1) {
        Some(dir) => PathBuf::from(dir),
        None => std::env::var("SPOAC_BENCHMARKS")
            .map(PathBuf::from)
            .unwrap_or_else(|_| std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/benchmarks/pddl")),
    };
    let secs: f64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(10.0);
    let mode = match args.get(3).map(String::as_str) {
        Some("opt") => SearchMode::Optimal,
        Some("anytime") => SearchMode::Anytime,
        _ => SearchMode::Satisficing,
    };
    let mut dirs: Vec<PathBuf> =
        std::fs::read_dir(&root).unwrap().map(|e| e.unwrap().path()).filter(|p| p.is_dir()).collect();
    dirs.sort();
    let (mut solved, mut total) = (0, 0);
    for dir in dirs {
        let domain = dir.join("domain.pddl");
        let mut probs: Vec<PathBuf> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "pddl") && !p.ends_with("domain.pddl"))
            .collect();
        probs.sort();
        for p in probs {
            total += 1;
            let t0 = Instant::now();
            let task = match PddlTask::from_files(&domain, &p) {
                Ok(t) => t,
                Err(e) => {
                    println!("{} PARSE-ERROR {e}", p.display());
                    continue;
                }
            };
            let config = SearchConfig {
                mode,
                time_limit: Some(Duration::from_secs_f64(secs)),
                node_limit: None,
                memory_limit_bytes: Some(4 << 30),
            };
            let name =
                format!("{}/{}", dir.file_name().unwrap().to_string_lossy(), p.file_name().unwrap().to_string_lossy());
            match plan(&task, &config) {
                Ok(PlanOutcome::Solved { plan, cost, stats }) => {
                    let v = validate(&task, &plan.steps);
                    solved += 1;
                    println!(
                        "{name} solved len={} cost={cost} time={:.3} ground={:.3} atoms={} ops={} exp={} landmarks={} valid={}",
                        plan.steps.len(),
                        t0.elapsed().as_secs_f64(),
                        stats.grounding_time.as_secs_f64(),
                        stats.atoms,
                        stats.operators,
                        stats.expanded,
                        stats.landmarks,
                        match v {
                            Ok(c) => format!("ok({c})"),
                            Err(e) => format!("INVALID {e}"),
                        }
                    );
                }
                Ok(PlanOutcome::Unsolvable { stats }) => {
                    println!("{name} unsolvable time={:.3} exp={}", t0.elapsed().as_secs_f64(), stats.expanded)
                }
                Ok(PlanOutcome::LimitReached { limit, stats }) => println!(
                    "{name} limit={limit} time={:.3} ground={:.3} ops={} exp={} landmarks={}",
                    t0.elapsed().as_secs_f64(),
                    stats.grounding_time.as_secs_f64(),
                    stats.operators,
                    stats.expanded,
                    stats.landmarks
                ),
                Ok(_) => println!("{name} ?"),
                Err(e) => println!("{name} GROUND-ERROR {e}"),
            }
        }
    }
    println!("solved {solved}/{total}");
}
