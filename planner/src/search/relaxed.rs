//! Delete-relaxation heuristics: h^max and FF with preferred operators.

use super::INF;
use crate::ground::{GOp, GroundTask};
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// Cap of h^add sums: far above any real value, `ADD_CAP + cost < INF`.
const ADD_CAP: i64 = INF / 2;

/// Which relaxed heuristic to compute.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum HKind {
    Max,
    Ff,
}

/// A relaxed action: an operator (or one of its conditional effects, or an
/// update rule) with its delete effects and negative preconditions dropped.
pub(super) struct RAct {
    pub pre: Vec<u32>,
    pub add: Vec<u32>,
    pub cost: i64,
    /// The operator, `u32::MAX` for an update rule.
    pub op: u32,
}

/// The delete relaxation of `gt`: per operator one action for its
/// unconditional adds (sensed facts and values count as added) and one per
/// conditional effect (its condition joins the preconditions), and one per
/// update rule (cost 0). `unit`: every operator costs 1 (the goal operator 0).
pub(super) fn relaxed_actions(gt: &GroundTask, unit: bool) -> Vec<RAct> {
    let cost_of = |op: &GOp| {
        if op.schema == u32::MAX {
            0
        } else if unit {
            1
        } else {
            op.cost
        }
    };
    let mut acts = Vec::new();
    for (i, op) in gt.ops.iter().enumerate() {
        let mut pre = op.pre_pos.clone();
        pre.sort_unstable();
        pre.dedup();
        let mut add = op.add.clone();
        for (p, n) in &op.sense {
            add.push(*p);
            add.extend(n);
        }
        add.extend(op.sense_values.iter().flatten());
        if !add.is_empty() {
            acts.push(RAct { pre: pre.clone(), add, cost: cost_of(op), op: i as u32 });
        }
        for ce in &op.cond {
            let mut p = pre.clone();
            p.extend(&ce.pos);
            p.sort_unstable();
            p.dedup();
            if !ce.add.is_empty() {
                acts.push(RAct { pre: p, add: ce.add.clone(), cost: cost_of(op), op: i as u32 });
            }
        }
    }
    for r in &gt.rules {
        let mut p = r.pos.clone();
        p.sort_unstable();
        p.dedup();
        if !r.add.is_empty() {
            acts.push(RAct { pre: p, add: r.add.clone(), cost: 0, op: u32::MAX });
        }
    }
    acts
}

/// Lists of atom or action indices, one per index, in one flat array (each
/// list is `items[start[i]..start[i + 1]]`): the heuristic's inner loops walk
/// them without a pointer per list.
struct Lists {
    start: Vec<u32>,
    items: Vec<u32>,
}

impl Lists {
    fn new<'a>(lists: impl IntoIterator<Item = &'a [u32]>) -> Self {
        let mut start = vec![0];
        let mut items = Vec::new();
        for list in lists {
            items.extend_from_slice(list);
            start.push(items.len() as u32);
        }
        Lists { start, items }
    }

    #[inline]
    fn get(&self, i: usize) -> &[u32] {
        &self.items[self.start[i] as usize..self.start[i + 1] as usize]
    }
}

/// Delete-relaxation heuristics (h^max, FF with preferred operators).
pub(crate) struct Relaxed {
    /// Each relaxed action's preconditions, add effects, cost and operator.
    act_pre: Lists,
    act_add: Lists,
    act_cost: Vec<i64>,
    act_op: Vec<u32>,
    /// The relaxed actions each atom is a precondition of.
    pre_of: Lists,
    no_pre: Vec<u32>,
    goal: Vec<u32>,
    atom_cost: Vec<i64>,
    unsat: Vec<u32>,
    acc: Vec<i64>,
    supporter: Vec<u32>,
    queue: Queue,
    init_unsat: Vec<u32>,
    is_goal: Vec<bool>,
    marked: Vec<bool>,
    act_marked: Vec<bool>,
    /// The atoms still to trace back while extracting the relaxed plan.
    stack: Vec<u32>,
}

impl Relaxed {
    pub fn new(gt: &GroundTask, unit: bool) -> Self {
        let acts = relaxed_actions(gt, unit);
        let n = gt.atoms.len();
        let mut pre_of: Vec<Vec<u32>> = vec![Vec::new(); n];
        let mut no_pre = Vec::new();
        for (i, a) in acts.iter().enumerate() {
            if a.pre.is_empty() {
                no_pre.push(i as u32);
            }
            for &p in &a.pre {
                pre_of[p as usize].push(i as u32);
            }
        }
        let mut goal = gt.goal_pos.clone();
        goal.sort_unstable();
        goal.dedup();
        let na = acts.len();
        let init_unsat: Vec<u32> = acts.iter().map(|a| a.pre.len() as u32).collect();
        let mut is_goal = vec![false; n];
        for &g in &goal {
            is_goal[g as usize] = true;
        }
        Relaxed {
            queue: Queue::new(unit),
            init_unsat,
            is_goal,
            act_pre: Lists::new(acts.iter().map(|a| a.pre.as_slice())),
            act_add: Lists::new(acts.iter().map(|a| a.add.as_slice())),
            act_cost: acts.iter().map(|a| a.cost).collect(),
            act_op: acts.iter().map(|a| a.op).collect(),
            pre_of: Lists::new(pre_of.iter().map(Vec::as_slice)),
            no_pre,
            goal,
            atom_cost: vec![INF; n],
            unsat: vec![0; na],
            acc: vec![0; na],
            supporter: vec![u32::MAX; n],
            marked: vec![false; n],
            act_marked: vec![false; na],
            stack: Vec::new(),
        }
    }

    /// Heuristic value of `s`, `None` for a (relaxed) dead end. With FF,
    /// `preferred` receives the operators of the relaxed plan applicable in `s`.
    pub fn eval(&mut self, s: &[u64], kind: HKind, mut preferred: Option<&mut Vec<u32>>) -> Option<i64> {
        self.explore(s, kind == HKind::Max);
        let mut h = 0i64;
        for &g in &self.goal {
            let c = self.atom_cost[g as usize];
            if c >= INF {
                return None;
            }
            h = h.max(c);
        }
        if kind == HKind::Max {
            return Some(h);
        }
        // FF: extract a relaxed plan from best supporters.
        self.marked.fill(false);
        self.act_marked.fill(false);
        let mut stack = std::mem::take(&mut self.stack);
        stack.clone_from(&self.goal);
        let mut total = 0i64;
        while let Some(a) = stack.pop() {
            if self.marked[a as usize] {
                continue;
            }
            self.marked[a as usize] = true;
            if self.atom_cost[a as usize] == 0 {
                continue;
            }
            let sup = self.supporter[a as usize];
            if sup == u32::MAX || self.act_marked[sup as usize] {
                continue;
            }
            self.act_marked[sup as usize] = true;
            let pre = self.act_pre.get(sup as usize);
            total += self.act_cost[sup as usize];
            let op = self.act_op[sup as usize];
            if let Some(p) = preferred.as_deref_mut()
                && op != u32::MAX
                && pre.iter().all(|&q| self.atom_cost[q as usize] == 0)
            {
                p.push(op);
            }
            stack.extend_from_slice(pre);
        }
        self.stack = stack;
        Some(total)
    }

    /// The cost of every atom from `s` (h^max costs with `max`, else h^add),
    /// and each atom's best supporter; stops once every goal atom has its cost.
    fn explore(&mut self, s: &[u64], max: bool) {
        // The fields as locals: the loops below then keep them in registers.
        let Relaxed {
            act_add,
            act_cost,
            pre_of,
            no_pre,
            goal,
            atom_cost,
            unsat,
            acc,
            supporter,
            queue,
            init_unsat,
            is_goal,
            ..
        } = self;
        atom_cost.fill(INF);
        supporter.fill(u32::MAX);
        queue.clear();
        unsat.copy_from_slice(init_unsat);
        acc.fill(0);
        for (w, &word) in s.iter().enumerate() {
            let mut bits = word;
            while bits != 0 {
                let a = (w * 64) as u32 + bits.trailing_zeros();
                bits &= bits - 1;
                if (a as usize) < atom_cost.len() {
                    atom_cost[a as usize] = 0;
                    queue.push(0, a);
                }
            }
        }
        let mut fire = |ai: u32, base: i64, atom_cost: &mut [i64], queue: &mut Queue| {
            let cand = base + act_cost[ai as usize];
            for &a in act_add.get(ai as usize) {
                if cand < atom_cost[a as usize] {
                    atom_cost[a as usize] = cand;
                    supporter[a as usize] = ai;
                    queue.push(cand, a);
                }
            }
        };
        for &ai in no_pre.iter() {
            fire(ai, 0, atom_cost, queue);
        }
        let mut goals_left = goal.iter().filter(|&&g| atom_cost[g as usize] != 0).count();
        while let Some((c, atom)) = queue.pop() {
            if c > atom_cost[atom as usize] {
                continue;
            }
            if c > 0 && is_goal[atom as usize] {
                goals_left -= 1;
                if goals_left == 0 {
                    break;
                }
            }
            for &ai in pre_of.get(atom as usize) {
                let ai = ai as usize;
                unsat[ai] -= 1;
                // h^add can grow exponentially with the depth: capped so that
                // sums of many large costs never overflow (nor reach INF).
                acc[ai] = if max { acc[ai].max(c) } else { (acc[ai] + c).min(ADD_CAP) };
                if unsat[ai] == 0 {
                    fire(ai as u32, acc[ai], atom_cost, queue);
                }
            }
        }
    }
}

/// The open list of the relaxed exploration: a bucket queue (first in, first
/// out within a bucket: ties go to the earliest achiever) when costs are small
/// integers, else a binary heap.
struct Queue {
    heap: BinaryHeap<Reverse<(i64, u32)>>,
    buckets: Vec<Vec<u32>>,
    use_buckets: bool,
    /// The bucket being taken from, and the next entry in it.
    bucket: usize,
    cursor: usize,
}

impl Queue {
    fn new(use_buckets: bool) -> Self {
        Queue { heap: BinaryHeap::new(), buckets: Vec::new(), use_buckets, bucket: 0, cursor: 0 }
    }

    fn clear(&mut self) {
        self.heap.clear();
        for b in &mut self.buckets {
            b.clear();
        }
        self.bucket = 0;
        self.cursor = 0;
    }

    #[inline]
    fn push(&mut self, cost: i64, atom: u32) {
        if self.use_buckets {
            let c = cost as usize;
            if c >= self.buckets.len() {
                self.buckets.resize_with(c + 1, Vec::new);
            }
            self.buckets[c].push(atom);
        } else {
            self.heap.push(Reverse((cost, atom)));
        }
    }

    #[inline]
    fn pop(&mut self) -> Option<(i64, u32)> {
        if !self.use_buckets {
            return self.heap.pop().map(|Reverse(x)| x);
        }
        while self.bucket < self.buckets.len() && self.cursor >= self.buckets[self.bucket].len() {
            self.bucket += 1;
            self.cursor = 0;
        }
        let a = *self.buckets.get(self.bucket)?.get(self.cursor)?;
        self.cursor += 1;
        Some((self.bucket as i64, a))
    }
}

/// Operator count up to which h^max is computed by [`LayeredMax`] (when every
/// relaxed action costs 0 or 1) instead of the cost-ordered exploration of
/// [`Relaxed`]: a layer is a pass over every action, so the layered form pays
/// off only while passes are short.
pub(super) const LAYERED_MAX_OPS: usize = 128;

/// h^max when every relaxed action costs 0 or 1, computed on bitsets layer by
/// layer: layer k holds the atoms whose h^max cost is at most k (the
/// unit-cost actions applicable in layer k − 1 add to it, and the cost-0
/// actions, update rules and the goal operator, are applied within it until
/// nothing changes); h^max is the first layer holding every goal atom, and a
/// layer that adds nothing is a relaxed dead end. Each action's
/// preconditions and adds are word masks, so on a small task a layer is a
/// few hundred word operations: the same values as [`Relaxed`] with
/// [`HKind::Max`], several times faster on tasks of a few dozen operators.
pub(super) struct LayeredMax {
    words: usize,
    /// The unit-cost actions, each as its precondition mask followed by its
    /// add mask (`2 * words` words an action).
    units: Vec<u64>,
    /// The cost-0 actions, likewise.
    zeros: Vec<u64>,
    goal: Vec<u64>,
    reached: Vec<u64>,
    next: Vec<u64>,
}

/// Adds to `into` what every action of `acts` (masks as in [`LayeredMax`])
/// whose preconditions lie within `from` adds. Applying an action twice
/// changes nothing, so there is no record of which ones were applied; on a
/// one-word task this is a branch-free pass.
#[inline]
fn apply_layer(acts: &[u64], w: usize, from: &[u64], into: &mut [u64]) {
    if w == 1 {
        let (r, mut n) = (from[0], into[0]);
        for pa in acts.chunks_exact(2) {
            let fits = u64::from(pa[0] & !r == 0).wrapping_neg();
            n |= pa[1] & fits;
        }
        into[0] = n;
        return;
    }
    for act in acts.chunks_exact(2 * w) {
        let (pre, add) = act.split_at(w);
        if pre.iter().zip(from).all(|(p, f)| p & !f == 0) {
            for (i, &a) in into.iter_mut().zip(add) {
                *i |= a;
            }
        }
    }
}

impl LayeredMax {
    /// `None` unless every relaxed action of `gt` costs 0 or 1 (with `unit`,
    /// every operator counts 1) and `gt` has at most [`LAYERED_MAX_OPS`] operators.
    pub fn new(gt: &GroundTask, unit: bool) -> Option<Self> {
        if gt.ops.len() > LAYERED_MAX_OPS {
            return None;
        }
        let acts = relaxed_actions(gt, unit);
        if acts.iter().any(|a| a.cost != 0 && a.cost != 1) {
            return None;
        }
        let words = gt.words;
        let mask = |atoms: &[u32]| {
            let mut m = vec![0u64; words];
            for &a in atoms {
                m[a as usize / 64] |= 1 << (a % 64);
            }
            m
        };
        let masks = |cost: i64| -> Vec<u64> {
            acts.iter().filter(|a| a.cost == cost).flat_map(|a| mask(&a.pre).into_iter().chain(mask(&a.add))).collect()
        };
        Some(LayeredMax {
            words,
            units: masks(1),
            zeros: masks(0),
            goal: mask(&gt.goal_pos),
            reached: vec![0; words],
            next: vec![0; words],
        })
    }

    /// h^max of `s`, `None` for a relaxed dead end.
    pub fn eval(&mut self, s: &[u64]) -> Option<i64> {
        let w = self.words;
        self.reached.copy_from_slice(&s[..w]);
        self.close_at_no_cost();
        let mut layer = 0;
        loop {
            if self.goal.iter().zip(&self.reached).all(|(g, r)| g & !r == 0) {
                return Some(layer);
            }
            layer += 1;
            // The unit-cost actions applicable in the last layer, applied to a copy of it.
            self.next.copy_from_slice(&self.reached);
            apply_layer(&self.units, w, &self.reached, &mut self.next);
            if self.next == self.reached {
                return None;
            }
            std::mem::swap(&mut self.reached, &mut self.next);
            self.close_at_no_cost();
        }
    }

    /// Applies the cost-0 actions to `reached` until none adds anything.
    fn close_at_no_cost(&mut self) {
        if self.zeros.is_empty() {
            return;
        }
        let w = self.words;
        loop {
            self.next.copy_from_slice(&self.reached);
            apply_layer(&self.zeros, w, &self.next, &mut self.reached);
            if self.next == self.reached {
                return;
            }
        }
    }
}

/// h^max by [`LayeredMax`] where it applies, else by [`Relaxed`].
pub(super) enum MaxH {
    Layered(LayeredMax),
    Explored(Box<Relaxed>),
}

impl MaxH {
    /// `unit`: every operator counts 1.
    pub fn new(gt: &GroundTask, unit: bool) -> Self {
        match LayeredMax::new(gt, unit) {
            Some(l) => MaxH::Layered(l),
            None => MaxH::Explored(Box::new(Relaxed::new(gt, unit))),
        }
    }

    /// h^max of `s`, `None` for a relaxed dead end.
    pub fn eval(&mut self, s: &[u64]) -> Option<i64> {
        match self {
            MaxH::Layered(l) => l.eval(s),
            MaxH::Explored(r) => r.eval(s, HKind::Max, None),
        }
    }
}
