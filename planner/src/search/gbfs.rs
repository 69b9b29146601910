//! Satisficing search: lazy greedy best-first search with FF and preferred
//! operators in a boosted alternation queue.

use super::registry::StateRegistry;
use super::relaxed::{HKind, Relaxed};
use super::successor::{SuccessorGen, apply, is_goal};
use super::{Budget, INF, Node, RawOutcome, RawPlan, SearchStats, extract};
use crate::ground::GroundTask;
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// Lazy open-list entry: (h of the parent, insertion counter, parent, operator).
type LazyEntry = (i64, u64, u32, u32);

pub(super) fn lazy_gbfs(gt: &GroundTask, budget: &mut Budget, stats: &mut SearchStats) -> RawOutcome {
    let succ = SuccessorGen::new(gt);
    // Unit-cost FF (action costs are ignored), but with step penalties the
    // costs steer the relaxed plans and so the preferred operators.
    let mut h = Relaxed::new(gt, !gt.penalised);
    let mut reg = StateRegistry::new(gt.words);
    let mut nodes: Vec<Node> = Vec::new();
    // Entries: (h of parent, insertion counter, parent id, operator).
    let mut open: [BinaryHeap<Reverse<LazyEntry>>; 2] = [BinaryHeap::new(), BinaryHeap::new()];
    let mut priority = [0i64; 2];
    let mut counter = 0u64;
    let mut best_h = INF;
    let mut app = Vec::new();
    let mut pref = Vec::new();
    let mut next = Vec::with_capacity(gt.words);
    let mut cur: Vec<u64> = gt.init.clone();
    let (root, _) = reg.insert(&cur);
    nodes.push(Node { parent: u32::MAX, op: u32::MAX, g: 0, h: 0 });
    let mut current = root;
    loop {
        // Evaluate and expand `current`.
        if is_goal(gt, &cur) {
            stats.generated = reg.len() as u64;
            return RawOutcome::Plan(RawPlan { steps: extract(&nodes, current), branch: None });
        }
        stats.evaluated += 1;
        pref.clear();
        if let Some(hv) = h.eval(&cur, HKind::Ff, Some(&mut pref)) {
            if hv < best_h {
                best_h = hv;
                priority[1] -= 1000;
            }
            stats.expanded += 1;
            succ.applicable(gt, &cur, &mut app);
            pref.sort_unstable();
            pref.dedup();
            for &o in &app {
                counter += 1;
                let is_pref = pref.binary_search(&o).is_ok();
                if is_pref {
                    open[1].push(Reverse((hv, counter, current, o)));
                }
                open[0].push(Reverse((hv, counter, current, o)));
            }
        }
        // Pick the next unseen successor.
        loop {
            let mem = reg.bytes() + (nodes.len() * 32 + (open[0].len() + open[1].len()) * 32) as u64;
            stats.memory_bytes = stats.memory_bytes.max(mem);
            if let Some(l) = budget.check(reg.len() as u64, mem) {
                stats.generated = reg.len() as u64;
                return RawOutcome::Limit(l);
            }
            let which = match (open[0].is_empty(), open[1].is_empty()) {
                (true, true) => {
                    stats.generated = reg.len() as u64;
                    return RawOutcome::Unsolvable;
                }
                (false, true) => 0,
                (true, false) => 1,
                (false, false) => {
                    if priority[1] <= priority[0] {
                        1
                    } else {
                        0
                    }
                }
            };
            priority[which] += 1;
            let Some(Reverse((_, _, parent, o))) = open[which].pop() else { continue };
            let op = &gt.ops[o as usize];
            apply(gt, op, reg.get(parent), &mut next);
            let (sid, new) = reg.insert(&next);
            if !new {
                continue;
            }
            let g = nodes[parent as usize].g + op.cost;
            nodes.push(Node { parent, op: o, g, h: 0 });
            current = sid;
            std::mem::swap(&mut cur, &mut next);
            break;
        }
    }
}
