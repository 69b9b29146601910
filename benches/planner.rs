//! Planner benchmarks: the make-drink plans of thesis section 5.4 in optimal
//! mode (target: each under 1 ms in release, parse excluded, compile + ground +
//! search included), and a few small IPC instances in both modes.
//!
//! `cargo bench -p spoac --bench planner`

use criterion::{Criterion, criterion_group, criterion_main};
use spoac_planner::pddl::{self, PddlTask};
use spoac_planner::pks;
use spoac_planner::{PlanOutcome, SearchConfig, SearchMode};
use std::hint::black_box;
use std::path::Path;

fn fixture(name: &str) -> String {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("planner/fixtures/armar3").join(name);
    std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn make_drink(c: &mut Criterion) {
    let domain = pks::parse_domain(&fixture("domain.pks")).expect("domain");
    let mut group = c.benchmark_group("make-drink-optimal");
    for (task, len) in [
        ("task-cup1-applejuice.pks", 11),
        ("task-holding-cup1.pks", 9),
        ("task-stacked-cups.pks", 6),
        ("task-combined.pks", 14),
    ] {
        let t = pks::parse_task(&fixture(task)).expect("task");
        let config = SearchConfig::default();
        // Check once outside the timing loop that the benchmark measures a real plan.
        let outcome = pks::plan(&domain, &t.state, &t.goal, &config).expect("plans");
        assert_eq!(outcome.plan().map(|p| p.steps.len()), Some(len), "{task}");
        group.bench_function(task.trim_end_matches(".pks"), |b| {
            b.iter(|| pks::plan(black_box(&domain), black_box(&t.state), black_box(&t.goal), &config))
        });
    }
    group.finish();
}

fn ipc(c: &mut Criterion) {
    // `shared/` beside the repository (as CI lays it out), else the workplace copy.
    let beside = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/benchmarks/pddl");
    let root = if beside.is_dir() { beside.as_path() } else { Path::new("/work/shared/benchmarks/pddl") };
    if !root.is_dir() {
        eprintln!("ipc benchmarks skipped: no shared/benchmarks/pddl beside the repository");
        return;
    }
    let mut group = c.benchmark_group("ipc");
    group.sample_size(10);
    for (dom, prob, mode) in [
        ("gripper", "prob01.pddl", SearchMode::Optimal),
        ("blocks", "probBLOCKS-6-0.pddl", SearchMode::Optimal),
        ("logistics00", "probLOGISTICS-6-0.pddl", SearchMode::Satisficing),
        ("depot", "p03.pddl", SearchMode::Satisficing),
        ("elevators-sat08-strips", "p05.pddl", SearchMode::Satisficing),
        ("satellite", "p05-pfile5.pddl", SearchMode::Satisficing),
    ] {
        let d = root.join(dom);
        let (dp, pp) = (d.join("domain.pddl"), d.join(prob));
        if !pp.exists() {
            continue;
        }
        let task = PddlTask::from_files(&dp, &pp).expect("parses");
        let config = SearchConfig { mode, ..SearchConfig::default() };
        let outcome = pddl::plan(&task, &config).expect("grounds");
        assert!(matches!(outcome, PlanOutcome::Solved { .. }), "{dom}/{prob}: {outcome:?}");
        let name = format!("{dom}/{}/{mode:?}", prob.trim_end_matches(".pddl"));
        group.bench_function(name, |b| b.iter(|| pddl::plan(black_box(&task), &config)));
    }
    group.finish();
}

criterion_group!(benches, make_drink, ipc);
criterion_main!(benches);
