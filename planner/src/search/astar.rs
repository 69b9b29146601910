//! Optimal search: A* with an admissible heuristic, reopening on cheaper paths;
//! the same best-first search weighted and bounded for the anytime restarts.

use super::lmcut::LmCut;
use super::registry::StateRegistry;
use super::relaxed::MaxH;
use super::successor::{SuccessorGen, apply, is_goal};
use super::{Budget, INF, Limit, Node, RawOutcome, RawPlan, SearchStats, extract};
use crate::ground::{GOp, GroundTask};
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// Operator count up to which A* uses h^max instead of LM-cut: on tiny tasks
/// (the make-drink domain has ~50 ground operators) a cheap evaluation beats
/// fewer expansions (measured, combined make-drink: 0.55 ms with h^max on
/// bitset layers and 694 expansions, 5.0 ms with LM-cut and 241).
pub(super) const SMALL_TASK_OPS: usize = 128;

/// The admissible heuristic of optimal search.
enum OptimalH {
    Max(MaxH),
    LmCut(LmCut),
}

impl OptimalH {
    fn new(gt: &GroundTask) -> Self {
        if gt.ops.len() <= SMALL_TASK_OPS {
            OptimalH::Max(MaxH::new(gt, gt.unit_cost))
        } else {
            OptimalH::LmCut(LmCut::new(gt))
        }
    }

    fn eval(&mut self, s: &[u64]) -> Option<i64> {
        match self {
            OptimalH::Max(r) => r.eval(s),
            OptimalH::LmCut(l) => l.eval(s),
        }
    }
}

pub(super) fn astar(gt: &GroundTask, budget: &mut Budget, stats: &mut SearchStats) -> RawOutcome {
    let mut h = OptimalH::new(gt);
    match best_first(gt, 1, INF, |s| h.eval(s), budget, stats) {
        Found::Plan(plan, _) => RawOutcome::Plan(plan),
        Found::Exhausted => RawOutcome::Unsolvable,
        Found::Stopped(limit) => RawOutcome::Limit(limit),
    }
}

/// What an operator adds to a path's cost (the artificial goal operator nothing).
pub(super) fn step_cost(op: &GOp) -> i64 {
    if op.schema == u32::MAX { 0 } else { op.cost }
}

/// What a search of the A* family found.
pub(super) enum Found {
    /// A plan and its cost.
    Plan(RawPlan, i64),
    /// Every path cheaper than the bound was searched: none reaches the goal.
    Exhausted,
    /// A limit stopped it.
    Stopped(Limit),
}

/// Best-first search on f = g + weight·h (`h`: `None` for a dead end), pruning
/// every path whose cost reaches `bound`, reopening states reached more
/// cheaply: A* with weight 1 and no bound; the anytime search's restarts
/// ([`super::anytime`]) with a weight and the best plan's cost.
pub(super) fn best_first(
    gt: &GroundTask,
    weight: i64,
    bound: i64,
    mut h: impl FnMut(&[u64]) -> Option<i64>,
    budget: &mut Budget,
    stats: &mut SearchStats,
) -> Found {
    let succ = SuccessorGen::new(gt);
    let mut reg = StateRegistry::new(gt.words);
    let mut nodes: Vec<Node> = Vec::new();
    let mut closed: Vec<bool> = Vec::new();
    let mut open: BinaryHeap<Reverse<(i64, i64, u32)>> = BinaryHeap::new();
    stats.evaluated += 1;
    let Some(h0) = h(&gt.init) else { return Found::Exhausted };
    let (root, _) = reg.insert(&gt.init);
    nodes.push(Node { parent: u32::MAX, op: u32::MAX, g: 0, h: h0 });
    closed.push(false);
    open.push(Reverse((weight * h0, h0, root)));
    let mut app = Vec::new();
    let mut next = Vec::with_capacity(gt.words);
    let mut cur = Vec::with_capacity(gt.words);
    let stop = |stats: &mut SearchStats, reg: &StateRegistry, found: Found| {
        stats.generated += reg.len() as u64;
        found
    };
    while let Some(Reverse((f, _, id))) = open.pop() {
        let node = nodes[id as usize];
        if closed[id as usize] || f > node.g + weight * node.h {
            continue;
        }
        closed[id as usize] = true;
        cur.clear();
        cur.extend_from_slice(reg.get(id));
        if is_goal(gt, &cur) {
            return stop(stats, &reg, Found::Plan(RawPlan { steps: extract(&nodes, id), branch: None }, node.g));
        }
        let mem = reg.bytes() + (nodes.len() * 32 + open.len() * 24) as u64;
        stats.memory_bytes = stats.memory_bytes.max(mem);
        if let Some(l) = budget.check(reg.len() as u64, mem) {
            return stop(stats, &reg, Found::Stopped(l));
        }
        stats.expanded += 1;
        succ.applicable(gt, &cur, &mut app);
        for (k, &o) in app.iter().enumerate() {
            if k % 16 == 15
                && let Some(l) = budget.time_up()
            {
                return stop(stats, &reg, Found::Stopped(l));
            }
            let op = &gt.ops[o as usize];
            let g = node.g + step_cost(op);
            if g >= bound {
                continue;
            }
            apply(gt, op, &cur, &mut next);
            let (sid, new) = reg.insert(&next);
            if new {
                stats.evaluated += 1;
                match h(&next) {
                    Some(hv) => {
                        nodes.push(Node { parent: id, op: o, g, h: hv });
                        closed.push(false);
                        open.push(Reverse((g + weight * hv, hv, sid)));
                    }
                    // A dead end: never expanded.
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
    stop(stats, &reg, Found::Exhausted)
}
