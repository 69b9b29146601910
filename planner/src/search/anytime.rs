//! Anytime satisficing search, in the manner of LAMA's: the first plan comes
//! from lazy greedy best-first search ([`super::gbfs`]); then weighted A*
//! restarts with FF (w = 5, 3, 2, 1, the last repeated), each pruning every
//! path that costs at least as much as the best plan so far, improve it while
//! the limits allow. A limit that stops a restart ends the search with the best
//! plan found; a restart that finds nothing cheaper proves the best plan
//! optimal (it pruned only paths that could not be cheaper and reopened every
//! state reached more cheaply), and ends the search.
//!
//! Differences from LAMA, on purpose: the restarts are eager (every successor
//! is evaluated when generated), use FF alone (no landmark heuristic yet) and no
//! preferred-operator queue.

use super::astar::{Found, best_first, step_cost};
use super::gbfs::lazy_gbfs;
use super::relaxed::{HKind, Relaxed};
use super::{Budget, RawOutcome, SearchStats};
use crate::ground::GroundTask;

/// The weights of the restarts, in order; the last repeats while it improves.
pub(crate) const ANYTIME_WEIGHTS: [i64; 4] = [5, 3, 2, 1];

/// The cost of a plan's steps.
pub(super) fn plan_cost(gt: &GroundTask, steps: &[u32]) -> i64 {
    steps.iter().map(|&o| step_cost(&gt.ops[o as usize])).sum()
}

pub(super) fn anytime(gt: &GroundTask, budget: &mut Budget, stats: &mut SearchStats) -> RawOutcome {
    let first = lazy_gbfs(gt, budget, stats);
    let RawOutcome::Plan(mut best) = first else { return first };
    let mut bound = plan_cost(gt, &best.steps);
    let mut h = Relaxed::new(gt, gt.unit_cost);
    stats.plan_costs.push(bound);
    let mut phase = 0;
    loop {
        let weight = ANYTIME_WEIGHTS[phase.min(ANYTIME_WEIGHTS.len() - 1)];
        match best_first(gt, weight, bound, |s| h.eval(s, HKind::Ff, None), budget, stats) {
            Found::Plan(plan, cost) => {
                best = plan;
                bound = cost;
                stats.plan_costs.push(bound);
                phase += 1;
            }
            Found::Exhausted => {
                stats.proved_best = true;
                break;
            }
            Found::Stopped(_) => break,
        }
    }
    RawOutcome::Plan(best)
}
