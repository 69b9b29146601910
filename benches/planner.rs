//! Planner benchmarks: the make-drink plans of thesis section 5.4 in optimal
//! mode (target: each under 1 ms in release, parse excluded, compile + ground +
//! search included), and a few small IPC instances in both modes.
//!
//! `cargo bench -p spoac --bench planner`

use criterion::{Criterion, criterion_group, criterion_main};
use spoac_bench::planner::{IPC_INSTANCES, MAKE_DRINK_TASKS, default_fixtures, default_ipc_dir};
use spoac_planner::pddl::{self, PddlTask};
use spoac_planner::pks;
use spoac_planner::{PlanOutcome, SearchConfig};
use std::hint::black_box;

fn fixture(name: &str) -> String {
    let p = default_fixtures().join(name);
    std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn make_drink(c: &mut Criterion) {
    let domain = pks::parse_domain(&fixture("domain.pks")).expect("domain");
    let mut group = c.benchmark_group("make-drink-optimal");
    for (task, len) in MAKE_DRINK_TASKS {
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
    let Some(root) = default_ipc_dir() else {
        eprintln!("ipc benchmarks skipped: no shared/benchmarks/pddl beside the repository");
        return;
    };
    let mut group = c.benchmark_group("ipc");
    group.sample_size(10);
    for (dom, prob, mode) in IPC_INSTANCES {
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
