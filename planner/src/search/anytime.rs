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

use super::gbfs::lazy_gbfs;
use super::registry::StateRegistry;
use super::relaxed::{HKind, Relaxed};
use super::successor::{SuccessorGen, apply, is_goal};
use super::{Budget, INF, Node, RawOutcome, RawPlan, SearchStats, extract};
use crate::ground::{GOp, GroundTask};
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// The weights of the restarts, in order; the last repeats while it improves.
pub(crate) const ANYTIME_WEIGHTS: [i64; 4] = [5, 3, 2, 1];

/// What one weighted A* restart found.
enum Restart {
    /// A plan cheaper than the bound.
    Cheaper(RawPlan, i64),
    /// Every path cheaper than the bound was searched: none reaches the goal.
    NoneCheaper,
    /// A limit stopped it.
    Stopped,
}

/// What an operator adds to a path's cost (axiom-like derived operators cost nothing).
fn step_cost(op: &GOp) -> i64 {
    if op.schema == u32::MAX { 0 } else { op.cost }
}

/// The cost of a plan's steps.
pub(super) fn plan_cost(gt: &GroundTask, steps: &[u32]) -> i64 {
    steps.iter().map(|&o| step_cost(&gt.ops[o as usize])).sum()
}

pub(super) fn anytime(gt: &GroundTask, budget: &mut Budget, stats: &mut SearchStats) -> RawOutcome {
    let first = lazy_gbfs(gt, budget, stats);
    let RawOutcome::Plan(mut best) = first else { return first };
    let mut bound = plan_cost(gt, &best.steps);
    stats.plan_costs.push(bound);
    let mut phase = 0;
    loop {
        let weight = ANYTIME_WEIGHTS[phase.min(ANYTIME_WEIGHTS.len() - 1)];
        match weighted_astar(gt, weight, bound, budget, stats) {
            Restart::Cheaper(plan, cost) => {
                best = plan;
                bound = cost;
                stats.plan_costs.push(bound);
                phase += 1;
            }
            Restart::NoneCheaper => {
                stats.proved_best = true;
                break;
            }
            Restart::Stopped => break,
        }
    }
    RawOutcome::Plan(best)
}

/// Weighted A* (f = g + w·h with FF), pruning every path whose cost reaches
/// `bound`, reopening states reached more cheaply.
fn weighted_astar(gt: &GroundTask, weight: i64, bound: i64, budget: &mut Budget, stats: &mut SearchStats) -> Restart {
    let succ = SuccessorGen::new(gt);
    let mut h = Relaxed::new(gt, gt.unit_cost);
    let mut reg = StateRegistry::new(gt.words);
    let mut nodes: Vec<Node> = Vec::new();
    let mut closed: Vec<bool> = Vec::new();
    let mut open: BinaryHeap<Reverse<(i64, i64, u32)>> = BinaryHeap::new();
    stats.evaluated += 1;
    let Some(h0) = h.eval(&gt.init, HKind::Ff, None) else { return Restart::NoneCheaper };
    let (root, _) = reg.insert(&gt.init);
    nodes.push(Node { parent: u32::MAX, op: u32::MAX, g: 0, h: h0 });
    closed.push(false);
    open.push(Reverse((weight * h0, h0, root)));
    let mut app = Vec::new();
    let mut next = Vec::with_capacity(gt.words);
    let mut cur = Vec::with_capacity(gt.words);
    let finish = |stats: &mut SearchStats, reg: &StateRegistry| stats.generated += reg.len() as u64;
    while let Some(Reverse((f, _, id))) = open.pop() {
        let node = nodes[id as usize];
        if closed[id as usize] || f > node.g + weight * node.h {
            continue;
        }
        closed[id as usize] = true;
        cur.clear();
        cur.extend_from_slice(reg.get(id));
        if is_goal(gt, &cur) {
            finish(stats, &reg);
            return Restart::Cheaper(RawPlan { steps: extract(&nodes, id), branch: None }, node.g);
        }
        let mem = reg.bytes() + (nodes.len() * 32 + open.len() * 24) as u64;
        stats.memory_bytes = stats.memory_bytes.max(mem);
        if budget.check(reg.len() as u64, mem).is_some() {
            finish(stats, &reg);
            return Restart::Stopped;
        }
        stats.expanded += 1;
        succ.applicable(gt, &cur, &mut app);
        for &o in &app {
            let op = &gt.ops[o as usize];
            let g = node.g + step_cost(op);
            if g >= bound {
                continue;
            }
            apply(gt, op, &cur, &mut next);
            let (sid, new) = reg.insert(&next);
            if new {
                stats.evaluated += 1;
                match h.eval(&next, HKind::Ff, None) {
                    Some(hv) => {
                        nodes.push(Node { parent: id, op: o, g, h: hv });
                        closed.push(false);
                        open.push(Reverse((g + weight * hv, hv, sid)));
                    }
                    // A relaxed dead end: never expanded.
                    None => {
                        nodes.push(Node { parent: id, op: o, g, h: INF });
                        closed.push(true);
                    }
                }
            } else if g < nodes[sid as usize].g && nodes[sid as usize].h < INF {
                let n = &mut nodes[sid as usize];
                n.g = g;
                n.parent = id;
                n.op = o;
                closed[sid as usize] = false;
                open.push(Reverse((g + weight * n.h, n.h, sid)));
            }
        }
    }
    finish(stats, &reg);
    Restart::NoneCheaper
}
