//! The LM-cut heuristic for optimal search.

use super::INF;
use super::successor::get;
use crate::ground::GroundTask;
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// The LM-cut heuristic (Helmert & Domshlak 2009): admissible and much more
/// informed than h^max; used by optimal A*.
pub(crate) struct LmCut {
    pre: Vec<Vec<u32>>,
    add: Vec<Vec<u32>>,
    base_cost: Vec<i64>,
    cost: Vec<i64>,
    pre_of: Vec<Vec<u32>>,
    achievers: Vec<Vec<u32>>,
    goal: Vec<u32>,
    hmax: Vec<i64>,
    unsat: Vec<u32>,
    pcf: Vec<u32>,
    zone: Vec<bool>,
    reached: Vec<bool>,
    heap: BinaryHeap<Reverse<(i64, u32)>>,
}

impl LmCut {
    pub fn new(gt: &GroundTask) -> Self {
        let n = gt.atoms.len() + 2; // + artificial init and goal atoms
        let (init_atom, goal_atom) = ((n - 2) as u32, (n - 1) as u32);
        let mut pre = Vec::new();
        let mut add = Vec::new();
        let mut base_cost = Vec::new();
        let mut push = |p: Vec<u32>, a: Vec<u32>, c: i64| {
            let mut p = p;
            if p.is_empty() {
                p.push(init_atom);
            }
            pre.push(p);
            add.push(a);
            base_cost.push(c);
        };
        // The delete relaxation with the task's costs (actions that add
        // nothing are left out: they are never in a cut), then the goal.
        for act in super::relaxed::relaxed_actions(gt, false) {
            push(act.pre, act.add, act.cost);
        }
        let mut goal = gt.goal_pos.clone();
        goal.sort_unstable();
        goal.dedup();
        push(goal, vec![goal_atom], 0);
        let na = pre.len();
        let mut pre_of = vec![Vec::new(); n];
        let mut achievers = vec![Vec::new(); n];
        for i in 0..na {
            for &p in &pre[i] {
                pre_of[p as usize].push(i as u32);
            }
            for &e in &add[i] {
                achievers[e as usize].push(i as u32);
            }
        }
        LmCut {
            cost: base_cost.clone(),
            pre,
            add,
            base_cost,
            pre_of,
            achievers,
            goal: vec![goal_atom],
            hmax: vec![INF; n],
            unsat: vec![0; na],
            pcf: vec![0; na],
            zone: vec![false; n],
            reached: vec![false; n],
            heap: BinaryHeap::new(),
        }
    }

    fn compute_hmax(&mut self, s: &[u64]) {
        let n = self.hmax.len();
        self.hmax.fill(INF);
        self.heap.clear();
        for i in 0..self.pre.len() {
            self.unsat[i] = self.pre[i].len() as u32;
        }
        let init_atom = (n - 2) as u32;
        self.hmax[init_atom as usize] = 0;
        self.heap.push(Reverse((0, init_atom)));
        for a in 0..(n - 2) as u32 {
            if get(s, a) {
                self.hmax[a as usize] = 0;
                self.heap.push(Reverse((0, a)));
            }
        }
        while let Some(Reverse((c, atom))) = self.heap.pop() {
            if c > self.hmax[atom as usize] {
                continue;
            }
            for k in 0..self.pre_of[atom as usize].len() {
                let ai = self.pre_of[atom as usize][k] as usize;
                self.unsat[ai] -= 1;
                if self.unsat[ai] == 0 {
                    // The last precondition reached has the maximal h^max.
                    self.pcf[ai] = atom;
                    let cand = c + self.cost[ai];
                    for j in 0..self.add[ai].len() {
                        let e = self.add[ai][j] as usize;
                        if cand < self.hmax[e] {
                            self.hmax[e] = cand;
                            self.heap.push(Reverse((cand, e as u32)));
                        }
                    }
                }
            }
        }
    }

    /// LM-cut value of `s`; `None` for a relaxed dead end.
    pub fn eval(&mut self, s: &[u64]) -> Option<i64> {
        self.cost.copy_from_slice(&self.base_cost);
        let goal = self.goal[0] as usize;
        let n = self.hmax.len();
        let mut h = 0i64;
        for _round in 0..100_000 {
            self.compute_hmax(s);
            if self.hmax[goal] >= INF {
                return None;
            }
            if self.hmax[goal] == 0 {
                return Some(h);
            }
            // Goal zone: backwards from the goal through zero-cost achievers' pcf.
            self.zone.fill(false);
            let mut stack = vec![goal as u32];
            self.zone[goal] = true;
            while let Some(p) = stack.pop() {
                for &ai in &self.achievers[p as usize] {
                    let ai = ai as usize;
                    if self.unsat[ai] == 0 && self.cost[ai] == 0 {
                        let q = self.pcf[ai] as usize;
                        if !self.zone[q] {
                            self.zone[q] = true;
                            stack.push(q as u32);
                        }
                    }
                }
            }
            // Forward from the initial atoms without entering the zone; collect the cut.
            self.reached.fill(false);
            let mut queue: Vec<u32> = Vec::new();
            let init_atom = n - 2;
            self.reached[init_atom] = true;
            queue.push(init_atom as u32);
            for a in 0..n - 2 {
                if get(s, a as u32) {
                    self.reached[a] = true;
                    queue.push(a as u32);
                }
            }
            let mut cut: Vec<u32> = Vec::new();
            while let Some(p) = queue.pop() {
                for &ai in &self.pre_of[p as usize] {
                    let a = ai as usize;
                    if self.unsat[a] != 0 || self.pcf[a] != p {
                        continue;
                    }
                    let mut in_cut = false;
                    for &e in &self.add[a] {
                        if self.zone[e as usize] {
                            in_cut = true;
                        } else if !self.reached[e as usize] {
                            self.reached[e as usize] = true;
                            queue.push(e);
                        }
                    }
                    if in_cut {
                        cut.push(ai);
                    }
                }
            }
            cut.sort_unstable();
            cut.dedup();
            let m = cut.iter().map(|&a| self.cost[a as usize]).min().unwrap_or(0);
            if m <= 0 {
                // Only zero-cost operators cross: h^max would be 0; cannot happen
                // with a positive goal cost, but never loop.
                return Some(h);
            }
            h += m;
            for &a in &cut {
                self.cost[a as usize] -= m;
            }
        }
        Some(h)
    }
}
