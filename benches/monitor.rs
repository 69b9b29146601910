//! Replanning benchmarks (target: replanning under 1 ms for make-drink).
//!
//! The planner process's state machine (`PlannerCore`, no IPC) on constructed STM
//! snapshots with the shipped library: one replan is the work the planner does
//! between the executive's event and its next command — turning the snapshot into
//! knowledge, judging the boundary, searching from the observed state and
//! replaying the plan for its predictions. Two divergences are measured, each
//! beside the baseline of the same run, planning the whole task from the start:
//!
//! * `replan-after-failed-grasp`: the robot at the Stove with the juice in its left
//!   hand, `grasp(cup1)` failed, the cup still on the Stove;
//! * `replan-after-moved-cup`: the same, but the cup was seen on the Sideboard.
//!
//! Criterion's report, then a percentile table (p50, p90, p99, p99.9, max over
//! 2 000 runs each) with the ratio to the baseline and the target verdict.
//!
//! `cargo bench -p spoac --bench monitor`

use std::hint::black_box;
use std::time::Instant;

use criterion::{BatchSize, Criterion};
use hdrhistogram::Histogram;
use spoac_ipc_schema::keys::{self, TICK_NS, ids};
use spoac_ipc_schema::{ActionOutcome, CeaCommandKind, FailureReason, Name, StmSnapshot, Value};
use spoac_memory::{DecayTable, Library, Stm, default_library_dir};
use spoac_planner::SearchConfig;
use spoac_planner::monitor::Policy;
use spoac_roles::planner::PlannerCore;

const GOAL: &str = "K(objLocation(cup1, Sideboard)) & K(objLocation(applejuice, Sideboard)) & \
                    !K(objOpen(Fridge)) & !K(objPartialOpen(Fridge))";
const RUNS: usize = 2_000;
/// The target for one replan: within one millisecond.
const TARGET_NS: u64 = 1_000_000;

/// Where things are in a constructed snapshot.
#[derive(Clone, Copy)]
struct Scene {
    robot_at: &'static str,
    cup_at: Option<&'static str>,
    juice_in_left_hand: bool,
}

const START: Scene = Scene { robot_at: ids::SIDEBOARD, cup_at: Some(ids::STOVE), juice_in_left_hand: false };

fn snapshot(scene: Scene, tick: u64) -> Box<StmSnapshot> {
    let name = |s: &str| Name::new(s).unwrap();
    let mut stm = Stm::new(DecayTable::default());
    let now = tick * TICK_NS;
    for location in ids::WORKSPACES {
        stm.set(location, keys::IS_LOCATION, Value::Bool(true), now).unwrap();
    }
    for hand in ids::HANDS {
        stm.set(hand, keys::IS_HAND, Value::Bool(true), now).unwrap();
    }
    stm.set(ids::RIGHT_HAND, keys::HAND_EMPTY, Value::Bool(true), now).unwrap();
    stm.set(ids::LEFT_HAND, keys::HAND_EMPTY, Value::Bool(!scene.juice_in_left_hand), now).unwrap();
    stm.set(ids::SELF, keys::ROBOT_LOCATION, Value::Ref(name(scene.robot_at)), now).unwrap();
    stm.set("cup1", keys::IS_OBJECT, Value::Bool(true), now).unwrap();
    if let Some(at) = scene.cup_at {
        stm.set("cup1", keys::OBJ_LOCATION, Value::Ref(name(at)), now).unwrap();
        stm.set("cup1", keys::ON_SURFACE, Value::Bool(true), now).unwrap();
    }
    if scene.juice_in_left_hand {
        stm.set("applejuice", keys::IS_OBJECT, Value::Bool(true), now).unwrap();
        stm.set("applejuice", keys::IN_HAND, Value::Ref(name(ids::LEFT_HAND)), now).unwrap();
    }
    let mut slot = Box::<StmSnapshot>::new_uninit();
    stm.write_snapshot(&mut slot, tick, tick, now);
    // SAFETY: write_snapshot initialises the snapshot.
    unsafe { slot.assume_init() }
}

fn new_core() -> PlannerCore {
    let library = Library::load(default_library_dir()).unwrap().into_clean().unwrap();
    let scenario = library.scenario("make-drink").unwrap().clone();
    let actions = library.scenario_actions("make-drink").unwrap();
    PlannerCore::new(scenario, actions, Policy::PrecondsTrue, SearchConfig::default()).unwrap()
}

/// A planner that has sent `grasp(cup1, Stove, rightHand)` with the juice in its
/// left hand; returns it and the grasp's instance id.
fn core_at_the_grasp() -> (PlannerCore, u64) {
    let mut core = new_core();
    core.set_goal(GOAL).unwrap();
    core.start_plan();
    let at_stove = Scene { robot_at: ids::STOVE, cup_at: Some(ids::STOVE), juice_in_left_hand: true };
    core.snapshot(&snapshot(at_stove, 100));
    let grasp = core.commands.iter().find(|c| c.kind == CeaCommandKind::StartAction).expect("a plan").action;
    assert_eq!(grasp.name.as_str(), "grasp", "the plan from the Stove starts with the grasp");
    core.commands.clear();
    core.events.clear();
    (core, grasp.instance_id)
}

/// One replan: the failure event and the first snapshot after it.
fn replan(core: &mut PlannerCore, grasp: u64, after: &StmSnapshot) {
    core.action_ended(grasp, 110, ActionOutcome::Failed, FailureReason::ObjectSlipped);
    core.snapshot(after);
    assert!(core.commands.iter().any(|c| c.kind == CeaCommandKind::StartAction), "the replan sent its first step");
}

fn plan_from_start(core: &mut PlannerCore, start: &StmSnapshot) {
    core.set_goal(GOAL).unwrap();
    core.start_plan();
    core.snapshot(start);
    assert_eq!(core.plan().len(), 11);
}

fn criterion_benches(c: &mut Criterion) {
    let start = snapshot(START, 1);
    let failed = snapshot(Scene { robot_at: ids::STOVE, cup_at: Some(ids::STOVE), juice_in_left_hand: true }, 111);
    let moved = snapshot(Scene { robot_at: ids::STOVE, cup_at: Some(ids::SIDEBOARD), juice_in_left_hand: true }, 111);
    let mut group = c.benchmark_group("monitor");
    group.bench_function("plan-from-start (baseline)", |b| {
        b.iter_batched(new_core, |mut core| plan_from_start(&mut core, black_box(&start)), BatchSize::LargeInput)
    });
    group.bench_function("replan-after-failed-grasp", |b| {
        b.iter_batched(
            core_at_the_grasp,
            |(mut core, grasp)| replan(&mut core, grasp, black_box(&failed)),
            BatchSize::LargeInput,
        )
    });
    group.bench_function("replan-after-moved-cup", |b| {
        b.iter_batched(
            core_at_the_grasp,
            |(mut core, grasp)| replan(&mut core, grasp, black_box(&moved)),
            BatchSize::LargeInput,
        )
    });
    group.finish();
}

fn percentiles(mut run: impl FnMut() -> u64) -> Histogram<u64> {
    let mut histogram = Histogram::<u64>::new_with_bounds(1, 10_000_000_000, 3).unwrap();
    for _ in 0..RUNS {
        histogram.record(run().max(1)).unwrap();
    }
    histogram
}

fn table() {
    let start = snapshot(START, 1);
    let failed = snapshot(Scene { robot_at: ids::STOVE, cup_at: Some(ids::STOVE), juice_in_left_hand: true }, 111);
    let moved = snapshot(Scene { robot_at: ids::STOVE, cup_at: Some(ids::SIDEBOARD), juice_in_left_hand: true }, 111);
    let baseline = percentiles(|| {
        let mut core = new_core();
        let t = Instant::now();
        plan_from_start(&mut core, &start);
        t.elapsed().as_nanos() as u64
    });
    let cases = [("replan-after-failed-grasp", &failed), ("replan-after-moved-cup", &moved)];
    println!();
    println!(
        "replanning ({RUNS} runs each; µs)      p50      p90      p99    p99.9      max  replan ÷ plan from start (p50)  target < 1 ms"
    );
    let row = |name: &str, h: &Histogram<u64>, ratio: Option<f64>, verdict: &str| {
        let us = |q: f64| h.value_at_quantile(q) as f64 / 1e3;
        println!(
            "{name:<36} {:>8.1} {:>8.1} {:>8.1} {:>8.1} {:>8.1}  {:>30}  {verdict}",
            us(0.5),
            us(0.9),
            us(0.99),
            us(0.999),
            h.max() as f64 / 1e3,
            ratio.map_or("-".to_owned(), |r| format!("{r:.2}")),
        );
    };
    row("plan-from-start (baseline)", &baseline, None, "");
    for (name, after) in cases {
        let h = percentiles(|| {
            let (mut core, grasp) = core_at_the_grasp();
            let t = Instant::now();
            replan(&mut core, grasp, after);
            t.elapsed().as_nanos() as u64
        });
        let ratio = h.value_at_quantile(0.5) as f64 / baseline.value_at_quantile(0.5) as f64;
        let met = |q: f64| if h.value_at_quantile(q) < TARGET_NS { "met" } else { "MISSED" };
        let verdict = format!("p50 {}, p99 {}", met(0.5), met(0.99));
        row(name, &h, Some(ratio), &verdict);
    }
}

fn main() {
    let mut criterion = Criterion::default().configure_from_args();
    criterion_benches(&mut criterion);
    criterion.final_summary();
    // `cargo bench -- --test` (or a filter) only checks the benchmarks run.
    if std::env::args().any(|a| a == "--test") {
        return;
    }
    table();
}
