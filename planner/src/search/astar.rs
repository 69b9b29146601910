//! Optimal search: A* with an admissible heuristic, reopening on cheaper paths.

use super::lmcut::LmCut;
use super::registry::StateRegistry;
use super::relaxed::{HKind, Relaxed};
use super::successor::{SuccessorGen, apply, is_goal};
use super::{Budget, INF, Node, RawOutcome, RawPlan, SearchStats, extract};
use crate::ground::GroundTask;
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// Operator count up to which A* uses h^max instead of LM-cut: on tiny tasks
/// (the make-drink domain has ~50 ground operators) a cheap evaluation beats
/// fewer expansions (benchmarked: combined make-drink 2.1 ms with h^max,
/// 6.6 ms with LM-cut).
pub(super) const SMALL_TASK_OPS: usize = 128;

/// The admissible heuristic of optimal search.
enum OptimalH {
    Max(Relaxed),
    LmCut(LmCut),
}

impl OptimalH {
    fn new(gt: &GroundTask) -> Self {
        if gt.ops.len() <= SMALL_TASK_OPS {
            OptimalH::Max(Relaxed::new(gt, gt.unit_cost))
        } else {
            OptimalH::LmCut(LmCut::new(gt))
        }
    }

    fn eval(&mut self, s: &[u64]) -> Option<i64> {
        match self {
            OptimalH::Max(r) => r.eval(s, HKind::Max, None),
            OptimalH::LmCut(l) => l.eval(s),
        }
    }
}

pub(super) fn astar(gt: &GroundTask, budget: &mut Budget, stats: &mut SearchStats) -> RawOutcome {
    let succ = SuccessorGen::new(gt);
    let mut h = OptimalH::new(gt);
    let mut reg = StateRegistry::new(gt.words);
    let mut nodes: Vec<Node> = Vec::new();
    let mut closed: Vec<bool> = Vec::new();
    let mut open: BinaryHeap<Reverse<(i64, i64, u32)>> = BinaryHeap::new();
    stats.evaluated += 1;
    let Some(h0) = h.eval(&gt.init) else { return RawOutcome::Unsolvable };
    let (root, _) = reg.insert(&gt.init);
    nodes.push(Node { parent: u32::MAX, op: u32::MAX, g: 0, h: h0 });
    closed.push(false);
    open.push(Reverse((h0, h0, root)));
    let mut app = Vec::new();
    let mut next = Vec::with_capacity(gt.words);
    let mut cur = Vec::with_capacity(gt.words);
    while let Some(Reverse((f, _, id))) = open.pop() {
        let node = nodes[id as usize];
        if closed[id as usize] || f > node.g + node.h {
            continue;
        }
        closed[id as usize] = true;
        cur.clear();
        cur.extend_from_slice(reg.get(id));
        if is_goal(gt, &cur) {
            stats.generated = reg.len() as u64;
            return RawOutcome::Plan(RawPlan { steps: extract(&nodes, id), branch: None });
        }
        let mem = reg.bytes() + (nodes.len() * 32 + open.len() * 24) as u64;
        stats.memory_bytes = stats.memory_bytes.max(mem);
        if let Some(l) = budget.check(reg.len() as u64, mem) {
            stats.generated = reg.len() as u64;
            return RawOutcome::Limit(l);
        }
        stats.expanded += 1;
        succ.applicable(gt, &cur, &mut app);
        for (k, &o) in app.iter().enumerate() {
            if k % 16 == 15
                && let Some(l) = budget.time_up()
            {
                stats.generated = reg.len() as u64;
                return RawOutcome::Limit(l);
            }
            let op = &gt.ops[o as usize];
            apply(gt, op, &cur, &mut next);
            let g = node.g + if op.schema == u32::MAX { 0 } else { op.cost };
            let (sid, new) = reg.insert(&next);
            if new {
                stats.evaluated += 1;
                match h.eval(&next) {
                    Some(hv) => {
                        nodes.push(Node { parent: id, op: o, g, h: hv });
                        closed.push(false);
                        open.push(Reverse((g + hv, hv, sid)));
                    }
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
                open.push(Reverse((g + n.h, n.h, sid)));
            }
        }
    }
    stats.generated = reg.len() as u64;
    RawOutcome::Unsolvable
}
