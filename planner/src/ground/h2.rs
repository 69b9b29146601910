//! Pair (h^2) reachability, run after grounding to prune operators and prove
//! goals unreachable.

use super::GroundTask;

/// h^2 reachability (pairs of atoms, Haslum & Geffner): proves more goals
/// unreachable than the relaxed (h^1) reachability of grounding, because it
/// respects delete effects for pairs. Operators whose preconditions contain an
/// unreachable pair are removed; an unreachable goal pair marks the task
/// unsolvable. Skipped (returns `false`) for tasks with conditional effects,
/// sensing (initial branches included) or update rules, and abandoned when `max_work` is exceeded; negative
/// preconditions are ignored (a sound relaxation).
pub(crate) fn h2_prune(gt: &mut GroundTask, max_work: u64) -> bool {
    if !gt.rules.is_empty() || !gt.init_senses.is_empty() || gt.ops.iter().any(|o| !o.cond.is_empty() || o.senses()) {
        return false;
    }
    let n = gt.atoms.len();
    let w = n.div_ceil(64).max(1);
    let mut rows = vec![0u64; n * w];
    let get = |rows: &[u64], p: usize, q: usize| rows[p * w + q / 64] >> (q % 64) & 1 == 1;
    let init: Vec<usize> = (0..n).filter(|&a| gt.init[a / 64] >> (a % 64) & 1 == 1).collect();
    for &p in &init {
        for &q in &init {
            rows[p * w + q / 64] |= 1 << (q % 64);
        }
    }
    let mut work = 0u64;
    let mut in_del = vec![false; n];
    let mut in_add = vec![false; n];
    loop {
        let mut changed = false;
        for op in &gt.ops {
            let pre = &op.pre_pos;
            // Applicable in the pair relaxation?
            if !pre.iter().all(|&p| pre.iter().all(|&q| get(&rows, p as usize, q as usize))) {
                continue;
            }
            for &a in &op.add {
                for &b in &op.add {
                    if !get(&rows, a as usize, b as usize) {
                        rows[a as usize * w + b as usize / 64] |= 1 << (b % 64);
                        changed = true;
                    }
                }
            }
            for &d in &op.del {
                in_del[d as usize] = true;
            }
            for &a in &op.add {
                in_add[a as usize] = true;
            }
            for q in 0..n {
                if in_del[q] || in_add[q] || !get(&rows, q, q) {
                    continue;
                }
                if op.add.iter().all(|&a| get(&rows, a as usize, q)) {
                    continue;
                }
                work += pre.len() as u64 + 1;
                if pre.iter().all(|&r| get(&rows, q, r as usize)) {
                    for &a in &op.add {
                        let a = a as usize;
                        if !get(&rows, a, q) {
                            rows[a * w + q / 64] |= 1 << (q % 64);
                            rows[q * w + a / 64] |= 1 << (a % 64);
                            changed = true;
                        }
                    }
                }
            }
            for &d in &op.del {
                in_del[d as usize] = false;
            }
            for &a in &op.add {
                in_add[a as usize] = false;
            }
            work += n as u64 / 8 + 1;
            if work > max_work {
                return false;
            }
        }
        if !changed {
            break;
        }
    }
    let pairs_ok = |atoms: &[u32]| atoms.iter().all(|&p| atoms.iter().all(|&q| get(&rows, p as usize, q as usize)));
    if !pairs_ok(&gt.goal_pos) {
        gt.goal_unreachable = true;
    }
    gt.ops.retain(|o| pairs_ok(&o.pre_pos));
    true
}
