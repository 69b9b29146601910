//! Heuristic sanity checks on the thesis tasks.

use super::lmcut::LmCut;
use super::relaxed::{HKind, Relaxed};
use super::successor::get;
use crate::ground::GroundTask;
use crate::pks::{parse_domain, parse_task};

fn armar(task: &str) -> GroundTask {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/fixtures/armar3/");
    let d = parse_domain(&std::fs::read_to_string(format!("{dir}domain.pks")).unwrap()).unwrap();
    let t = parse_task(&std::fs::read_to_string(format!("{dir}{task}")).unwrap()).unwrap();
    let ir = crate::pks::compile_for_tests(&d, &t.state, &t.goal);
    crate::ground::ground(&ir).unwrap()
}

#[test]
fn lmcut_is_between_hmax_and_the_optimal_cost() {
    for (task, optimum) in [
        ("task-cup1-applejuice.pks", 11),
        ("task-holding-cup1.pks", 9),
        ("task-stacked-cups.pks", 6),
        ("task-combined.pks", 14),
    ] {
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
    for (task, optimum) in [
        ("task-cup1-applejuice.pks", 11),
        ("task-holding-cup1.pks", 9),
        ("task-stacked-cups.pks", 6),
        ("task-combined.pks", 14),
    ] {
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
