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
