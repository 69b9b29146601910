//! Where an optimal make-drink plan's time goes: compile + ground, and search,
//! as the planner's own statistics split them, over many runs in one process.
//!
//! `cargo run --release -p spoac-planner --example make_drink_phases [RUNS]`

use spoac_planner::SearchConfig;
use spoac_planner::pks;
use std::time::{Duration, Instant};

const TASKS: [&str; 4] =
    ["task-cup1-applejuice.pks", "task-holding-cup1.pks", "task-stacked-cups.pks", "task-combined.pks"];

fn main() {
    let runs: u32 = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(2000);
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/fixtures/armar3/");
    let read = |f: &str| std::fs::read_to_string(format!("{dir}{f}")).unwrap();
    let domain = pks::parse_domain(&read("domain.pks")).unwrap();
    println!(
        "{:<26} {:>5} {:>10} {:>10} {:>10} {:>9} {:>9}",
        "task", "len", "p50 µs", "ground µs", "search µs", "expanded", "evaluated"
    );
    for task in TASKS {
        let t = pks::parse_task(&read(task)).unwrap();
        let config = SearchConfig::default();
        let mut totals = Vec::with_capacity(runs as usize);
        let (mut ground, mut search) = (Duration::ZERO, Duration::ZERO);
        let mut last = None;
        for _ in 0..runs {
            let started = Instant::now();
            let outcome = pks::plan(&domain, &t.state, &t.goal, &config).unwrap();
            totals.push(started.elapsed());
            ground += outcome.stats().grounding_time;
            search += outcome.stats().search_time;
            last = Some(outcome);
        }
        totals.sort();
        let outcome = last.unwrap();
        let us = |d: Duration| d.as_secs_f64() * 1e6;
        println!(
            "{:<26} {:>5} {:>10.1} {:>10.1} {:>10.1} {:>9} {:>9}",
            task,
            outcome.plan().map_or(0, |p| p.steps.len()),
            us(totals[totals.len() / 2]),
            us(ground) / f64::from(runs),
            us(search) / f64::from(runs),
            outcome.stats().expanded,
            outcome.stats().evaluated
        );
    }
}
