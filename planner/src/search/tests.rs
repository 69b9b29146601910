//! Heuristic sanity checks on the thesis tasks.

use super::lmcut::LmCut;
use super::relaxed::{HKind, Relaxed};
use super::successor::get;
use crate::ground::GroundTask;
use crate::pks::{parse_domain, parse_task};

fn armar(task: &str) -> GroundTask {
    armar_with_ir(task).1
}

fn armar_with_ir(task: &str) -> (crate::ir::Task, GroundTask) {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/fixtures/armar3/");
    let d = parse_domain(&std::fs::read_to_string(format!("{dir}domain.pks")).unwrap()).unwrap();
    let t = parse_task(&std::fs::read_to_string(format!("{dir}{task}")).unwrap()).unwrap();
    let ir = crate::pks::compile_for_tests(&d, &t.state, &t.goal);
    let gt = crate::ground::ground(&ir).unwrap();
    (ir, gt)
}

/// The thesis tasks (section 5.4) and the cost of their optimal plans.
const THESIS_OPTIMA: [(&str, i64); 4] = [
    ("task-cup1-applejuice.pks", 11),
    ("task-holding-cup1.pks", 9),
    ("task-stacked-cups.pks", 6),
    ("task-combined.pks", 14),
];

#[test]
fn lmcut_is_between_hmax_and_the_optimal_cost() {
    for (task, optimum) in THESIS_OPTIMA {
        let gt = armar(task);
        let hmax = Relaxed::new(&gt, true).eval(&gt.init, HKind::Max, None).unwrap();
        let lmcut = LmCut::new(&gt).eval(&gt.init).unwrap();
        assert!(hmax <= lmcut && lmcut <= optimum, "{task}: h^max {hmax}, LM-cut {lmcut}, optimum {optimum}");
    }
}

#[test]
fn goal_state_has_heuristic_zero() {
    let mut gt = armar("task-stacked-cups.pks");
    gt.goal_pos.retain(|&g| get(&gt.init, g));
    gt.goal_neg.clear();
    assert_eq!(LmCut::new(&gt).eval(&gt.init), Some(0));
    assert_eq!(Relaxed::new(&gt, true).eval(&gt.init, HKind::Ff, None), Some(0));
}

/// Uniform-cost search with h = 0 (Dijkstra) over the ground task, written
/// here with nothing of the planner's searches: no heuristic, no open list or
/// state registry of theirs, only the transition semantics
/// ([`applicable`](super::successor::applicable), [`apply`](super::successor::apply)).
/// Returns the cost of a cheapest plan and how many states it expanded.
fn blind_optimum(gt: &GroundTask) -> Option<(i64, usize)> {
    use super::successor::{applicable, apply, is_goal};
    use std::cmp::Reverse;
    use std::collections::{BinaryHeap, HashMap};
    let mut best: HashMap<Vec<u64>, i64> = HashMap::from([(gt.init.clone(), 0)]);
    let mut open = BinaryHeap::from([(Reverse(0i64), gt.init.clone())]);
    let mut next = Vec::new();
    let mut expanded = 0;
    while let Some((Reverse(g), state)) = open.pop() {
        if best.get(&state).is_some_and(|&known| known < g) {
            continue;
        }
        if is_goal(gt, &state) {
            return Some((g, expanded));
        }
        expanded += 1;
        // The artificial goal operator (schema u32::MAX) is not an action.
        for op in gt.ops.iter().filter(|op| op.schema != u32::MAX && applicable(op, &state)) {
            apply(gt, op, &state, &mut next);
            let cost = g + op.cost;
            if best.get(&next).is_none_or(|&known| cost < known) {
                best.insert(next.clone(), cost);
                open.push((Reverse(cost), next.clone()));
            }
        }
    }
    None
}

#[test]
fn blind_uniform_cost_search_confirms_the_thesis_optima() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/fixtures/armar3/");
    let domain = parse_domain(&std::fs::read_to_string(format!("{dir}domain.pks")).unwrap()).unwrap();
    for (task, optimum) in THESIS_OPTIMA {
        let gt = armar(task);
        assert!(!gt.has_sensing, "{task}: a blind search over one state needs a task without sensing");
        let (blind, expanded) = blind_optimum(&gt).unwrap_or_else(|| panic!("{task}: no plan at all"));
        assert_eq!(blind, optimum, "{task}: the cheapest plan, found blind ({expanded} states expanded)");
        // The planner's optimal A* (h^max or LM-cut) finds a plan of that cost.
        let t = parse_task(&std::fs::read_to_string(format!("{dir}{task}")).unwrap()).unwrap();
        match crate::pks::plan(&domain, &t.state, &t.goal, &super::SearchConfig::default()).unwrap() {
            crate::PlanOutcome::Solved { cost, .. } => assert_eq!(cost, blind, "{task}: A* against blind search"),
            other => panic!("{task}: {other:?}"),
        }
    }
}

/// Two exclusive sets, each with one member known: the others' negations are
/// implied, and each schema is triggered by one set's negations.
const KX_DOMAIN: &str = "domain kx-order
action mark-place(?x)
pre:
    K(isPlace(?x)) & K(!at(?x))
eff:
    add(Kf, markedPlace(?x))
action mark-colour(?y)
pre:
    K(isColour(?y)) & K(!col(?y))
eff:
    add(Kf, markedColour(?y))
action stay(?x)
pre:
    K(at(?x))
eff:
    add(Kf, at(?x))
action keep(?y)
pre:
    K(col(?y))
eff:
    add(Kf, col(?y))
";

const KX_TASK: &str = "task kx-order
init:
    K(isPlace(p1)) & K(isPlace(p2)) & K(isPlace(p3)) & K(isPlace(p4)) &
    K(isColour(red)) & K(isColour(green)) & K(isColour(blue)) & K(isColour(grey)) &
    K(at(p1)) & K(col(red))
kx:
    K(at(p1)) | K(at(p2)) | K(at(p3)) | K(at(p4))
kx:
    K(col(red)) | K(col(green)) | K(col(blue)) | K(col(grey))
goal:
    K(markedPlace(p2)) & K(markedColour(green))
";

#[test]
fn grounding_orders_operators_alike_every_time() {
    // In unit tests each grounding's hash sets get other random keys
    // (crate::hash): an order taken from one would show as a different
    // operator order here (checked: queueing the initial atoms through a hash
    // set makes this fail; with FxHash in the tests too, it passes).
    let domain = parse_domain(KX_DOMAIN).unwrap();
    let task = parse_task(KX_TASK).unwrap();
    let order = || {
        let ir = crate::pks::compile_for_tests(&domain, &task.state, &task.goal);
        let gt = crate::ground::ground(&ir).unwrap();
        gt.ops.iter().map(|op| (op.schema, op.args.clone())).collect::<Vec<_>>()
    };
    let first = order();
    assert!(first.len() >= 8, "{first:?}");
    for _ in 0..16 {
        assert_eq!(order(), first);
    }
}

/// Deterministic pseudo-random step penalties in 0..1200 (some clamped).
fn random_penalty(seed: u64) -> impl Fn(&str, &[&str]) -> u32 {
    move |action: &str, args: &[&str]| {
        let mut h = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ 0xcbf2_9ce4_8422_2325;
        for b in action.bytes().chain(args.iter().flat_map(|a| a.bytes().chain([b',']))) {
            h = (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
        }
        ((h >> 17) % 1200) as u32
    }
}

/// Runs A* on `gt` and returns the cost of its plan (artificial goal operators
/// cost nothing).
fn astar_cost(gt: &GroundTask) -> i64 {
    let mut budget =
        super::Budget { start: std::time::Instant::now(), time: None, nodes: None, memory: None, ticks: 0 };
    let mut stats = super::SearchStats::default();
    match super::astar::astar(gt, &mut budget, &mut stats) {
        super::RawOutcome::Plan(p) => {
            p.steps.iter().map(|&o| &gt.ops[o as usize]).filter(|op| op.schema != u32::MAX).map(|op| op.cost).sum()
        }
        _ => panic!("no plan"),
    }
}

#[test]
fn penalised_costs_keep_the_heuristics_admissible_and_astar_optimal() {
    use crate::pks::{MAX_STEP_PENALTY, STEP_COST};
    let step = i64::from(STEP_COST);
    for (task, optimum) in THESIS_OPTIMA {
        for seed in 0..3 {
            let (ir, mut gt) = armar_with_ir(task);
            assert!(crate::pks::apply_penalties(&ir, &mut gt, &random_penalty(seed)));
            assert!(
                gt.ops
                    .iter()
                    .all(|o| o.schema == u32::MAX || (step..=step + i64::from(MAX_STEP_PENALTY)).contains(&o.cost))
            );
            let (blind, _) = blind_optimum(&gt).unwrap();
            // Length first: the cheapest penalised plan is a shortest plan.
            assert_eq!(blind / step, optimum, "{task}, seed {seed}: {blind}");
            let hmax = Relaxed::new(&gt, false).eval(&gt.init, HKind::Max, None).unwrap();
            let lmcut = LmCut::new(&gt).eval(&gt.init).unwrap();
            assert!(hmax <= lmcut && lmcut <= blind, "{task}: h^max {hmax}, LM-cut {lmcut}, optimum {blind}");
            // A* with h^max (these tasks are small) ...
            assert!(gt.ops.len() <= super::astar::SMALL_TASK_OPS, "{task}: {} operators", gt.ops.len());
            assert_eq!(astar_cost(&gt), blind, "{task}, seed {seed}: A* with h^max");
            // ... and with LM-cut, forced by operators without effects (never
            // useful, ignored by the heuristics).
            let filler = crate::ground::GOp {
                schema: 0,
                args: vec![],
                pre_pos: vec![],
                pre_neg: vec![],
                add: vec![],
                del: vec![],
                cond: vec![],
                sense: vec![],
                sense_values: vec![],
                cost: step,
            };
            gt.ops.extend(std::iter::repeat_n(filler, super::astar::SMALL_TASK_OPS));
            assert_eq!(astar_cost(&gt), blind, "{task}, seed {seed}: A* with LM-cut");
        }
    }
}

/// A domain with what the relaxed actions are built from besides plain
/// operators: a conditional effect, an update rule (cost 0) and an action
/// that needs nothing; a cup once dropped cannot be picked up again, so the
/// task has dead ends.
const RULES_DOMAIN: &str = "domain rules-and-whens
action drop(?x)
pre:
    K(holding(?x))
eff:
    add(Kf, dropped(?x)), del(Kf, holding(?x)), (K(glass(?x)) => add(Kf, broken(?x)))
action pick(?x)
pre:
    K(onFloor(?x))
eff:
    add(Kf, holding(?x)), del(Kf, onFloor(?x))
action sweep()
eff:
    add(Kf, swept)
action glaze(?x)
pre:
    K(onFloor(?x))
eff:
    add(Kf, glass(?x))
rule fragile
eff:
    (K(dropped(?x)) & K(broken(?x)) => add(Kf, shards(?x)))
";

const RULES_TASK: &str = "task shards
init:
    K(onFloor(cup)) & K(onFloor(vase)) & K(glass(vase))
goal:
    K(shards(vase)) & K(swept) & K(holding(cup))
";

/// Every state reachable from `gt`'s initial state, breadth first, up to `limit`.
fn reachable_states(gt: &GroundTask, limit: usize) -> Vec<Vec<u64>> {
    use super::successor::{applicable, apply};
    let mut seen = std::collections::HashSet::from([gt.init.clone()]);
    let mut states = vec![gt.init.clone()];
    let mut next = Vec::new();
    let mut i = 0;
    while i < states.len() && states.len() < limit {
        let s = states[i].clone();
        i += 1;
        for op in gt.ops.iter().filter(|op| applicable(op, &s)) {
            apply(gt, op, &s, &mut next);
            if seen.insert(next.clone()) {
                states.push(next.clone());
            }
        }
    }
    states
}

#[test]
fn layered_hmax_agrees_with_the_explored_one_on_every_reachable_state() {
    use super::relaxed::LayeredMax;
    let ipc = |domain: &str, problem: &str| {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/ipc").join(domain);
        let task = crate::pddl::PddlTask::from_files(&dir.join("domain.pddl"), &dir.join(problem)).unwrap();
        (format!("{domain}/{problem}"), crate::ground::ground(&task.task).unwrap())
    };
    let pks = |name: &str, domain: &str, task: &str| {
        let (d, t) = (parse_domain(domain).unwrap(), parse_task(task).unwrap());
        (name.to_string(), crate::ground::ground(&crate::pks::compile_for_tests(&d, &t.state, &t.goal)).unwrap())
    };
    let mut tasks: Vec<(String, GroundTask)> = THESIS_OPTIMA.iter().map(|(t, _)| (t.to_string(), armar(t))).collect();
    tasks.push(pks("rules-and-whens", RULES_DOMAIN, RULES_TASK));
    tasks.push(pks("kx-order", KX_DOMAIN, KX_TASK));
    for (d, p) in [
        ("gripper", "prob01.pddl"),
        ("blocks", "probBLOCKS-4-0.pddl"),
        ("miconic", "s1-0.pddl"),
        ("logistics00", "probLOGISTICS-4-0.pddl"),
    ] {
        tasks.push(ipc(d, p));
    }
    let (mut compared, mut dead_ends) = (0, 0);
    for (name, gt) in &tasks {
        if name == "rules-and-whens" {
            assert!(
                !gt.rules.is_empty() && gt.ops.iter().any(|o| !o.cond.is_empty()),
                "{name}: a rule and a `when`: {} rules, {:?}",
                gt.rules.len(),
                gt.ops.iter().map(|o| o.cond.len()).collect::<Vec<_>>()
            );
        }
        for unit in [true, false] {
            let Some(mut layered) = LayeredMax::new(gt, unit) else {
                assert!(!unit && !gt.unit_cost, "{name}: a unit-cost task");
                continue;
            };
            let mut explored = Relaxed::new(gt, unit);
            for s in reachable_states(gt, 3000) {
                let want = explored.eval(&s, HKind::Max, None);
                assert_eq!(layered.eval(&s), want, "{name} (unit {unit}): state {s:?}");
                compared += 1;
                dead_ends += usize::from(want.is_none());
            }
        }
    }
    // The comparison covered relaxed dead ends too (the dropped cup).
    assert!(compared > 10_000 && dead_ends > 0, "{compared} states compared, {dead_ends} dead ends");
}
