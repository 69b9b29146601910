//! Bitset states and transitions: operator applicability, application with
//! conditional effects and update rules, and the successor generator.

use crate::ground::{GOp, GroundTask};
use crate::hash::Map;

#[inline]
pub(super) fn get(s: &[u64], a: u32) -> bool {
    s[a as usize / 64] >> (a % 64) & 1 == 1
}
#[inline]
pub(super) fn set(s: &mut [u64], a: u32) {
    s[a as usize / 64] |= 1 << (a % 64);
}
#[inline]
pub(super) fn clear(s: &mut [u64], a: u32) {
    s[a as usize / 64] &= !(1 << (a % 64));
}

pub(crate) fn applicable(op: &GOp, s: &[u64]) -> bool {
    op.pre_pos.iter().all(|&a| get(s, a)) && op.pre_neg.iter().all(|&a| !get(s, a))
}

pub(crate) fn is_goal(gt: &GroundTask, s: &[u64]) -> bool {
    gt.goal_pos.iter().all(|&a| get(s, a)) && gt.goal_neg.iter().all(|&a| !get(s, a))
}

/// Applies the deterministic part of an operator and the update rules.
pub(crate) fn apply(gt: &GroundTask, op: &GOp, s: &[u64], out: &mut Vec<u64>) {
    out.clear();
    out.extend_from_slice(s);
    for &d in &op.del {
        clear(out, d);
    }
    if op.cond.is_empty() {
        for &a in &op.add {
            set(out, a);
        }
    } else {
        let fired: Vec<bool> =
            op.cond.iter().map(|c| c.pos.iter().all(|&a| get(s, a)) && c.neg.iter().all(|&a| !get(s, a))).collect();
        for (c, &f) in op.cond.iter().zip(&fired) {
            if f {
                for &d in &c.del {
                    clear(out, d);
                }
            }
        }
        for &a in &op.add {
            set(out, a);
        }
        for (c, &f) in op.cond.iter().zip(&fired) {
            if f {
                for &a in &c.add {
                    set(out, a);
                }
            }
        }
    }
    apply_rules(gt, out);
}

pub(super) fn apply_rules(gt: &GroundTask, s: &mut [u64]) {
    if gt.rules.is_empty() {
        return;
    }
    for _round in 0..64 {
        let mut changed = false;
        for r in &gt.rules {
            if r.pos.iter().all(|&a| get(s, a)) && r.neg.iter().all(|&a| !get(s, a)) {
                for &d in &r.del {
                    if get(s, d) && !r.add.contains(&d) {
                        clear(s, d);
                        changed = true;
                    }
                }
                for &a in &r.add {
                    if !get(s, a) {
                        set(s, a);
                        changed = true;
                    }
                }
            }
        }
        if !changed {
            break;
        }
    }
}

/// What a sensing step leaves for the plan to branch on.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(super) enum Pending {
    /// A fact (its atom and its negative twin, if any): true or false.
    Fact(u32, Option<u32>),
    /// A function's value: exactly one of these atoms holds.
    Value(Vec<u32>),
}

/// Outcomes of sensing after `apply`: the unresolved sensed facts and values.
pub(super) fn unresolved_senses(op: &GOp, s: &[u64]) -> Vec<Pending> {
    let facts = op.sense.iter().filter(|(p, n)| !get(s, *p) && !n.is_some_and(|n| get(s, n)));
    let values = op.sense_values.iter().filter(|v| !v.iter().any(|&a| get(s, a)));
    facts.map(|&(p, n)| Pending::Fact(p, n)).chain(values.map(|v| Pending::Value(v.clone()))).collect()
}

/// Successor generator: each operator is filed under one positive precondition
/// atom, so only operators whose key atom is true get checked.
pub(crate) struct SuccessorGen {
    by_key: Vec<Vec<u32>>,
    no_key: Vec<u32>,
}

impl SuccessorGen {
    pub fn new(gt: &GroundTask) -> Self {
        let mut pred_size: Map<u32, usize> = Map::default();
        for a in &gt.atoms {
            *pred_size.entry(a.pred).or_default() += 1;
        }
        let mut by_key = vec![Vec::new(); gt.atoms.len()];
        let mut no_key = Vec::new();
        for (i, op) in gt.ops.iter().enumerate() {
            match op.pre_pos.iter().max_by_key(|&&a| (pred_size[&gt.atoms[a as usize].pred], a)) {
                Some(&k) => by_key[k as usize].push(i as u32),
                None => no_key.push(i as u32),
            }
        }
        SuccessorGen { by_key, no_key }
    }

    pub fn applicable(&self, gt: &GroundTask, s: &[u64], out: &mut Vec<u32>) {
        out.clear();
        for &o in &self.no_key {
            if applicable(&gt.ops[o as usize], s) {
                out.push(o);
            }
        }
        for (w, &word) in s.iter().enumerate() {
            let mut bits = word;
            while bits != 0 {
                let b = bits.trailing_zeros();
                bits &= bits - 1;
                let atom = w * 64 + b as usize;
                if let Some(list) = self.by_key.get(atom) {
                    for &o in list {
                        if applicable(&gt.ops[o as usize], s) {
                            out.push(o);
                        }
                    }
                }
            }
        }
        out.sort_unstable();
    }
}
