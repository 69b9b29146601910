//! AND-OR search over both outcomes of sensing actions, giving branching plans.

use super::relaxed::{HKind, Relaxed};
use super::successor::{SuccessorGen, apply, apply_rules, clear, is_goal, set, unresolved_senses};
use super::{Budget, Limit, RawOutcome, RawPlan, SearchConfig, SearchStats};
use crate::ground::GroundTask;
use std::collections::HashMap;

/// AND-OR search for tasks with sensing: iterative deepening on the plan depth
/// (longest branch, in steps), pruned by h^max, with a table of states proved
/// unsolvable within a depth. Action costs do not count; with step penalties
/// the cheaper steps are tried first at every choice.
pub(super) fn and_or(
    gt: &GroundTask,
    config: &SearchConfig,
    budget: &mut Budget,
    stats: &mut SearchStats,
) -> RawOutcome {
    let succ = SuccessorGen::new(gt);
    let mut h = Relaxed::new(gt, true);
    let mut failed: HashMap<Vec<u64>, i64> = HashMap::new();
    let Some(h0) = h.eval(&gt.init, HKind::Max, None) else { return RawOutcome::Unsolvable };
    let max_depth = 256;
    let mut bound = h0;
    let _ = config;
    while bound <= max_depth {
        let mut ctx = AoCtx { gt, succ: &succ, h: &mut h, failed: &mut failed, budget, stats, limit: None };
        let r = ctx.solve(&gt.init, bound);
        if let Some(l) = ctx.limit {
            return RawOutcome::Limit(l);
        }
        if let Some(p) = r {
            stats.generated = failed.len() as u64;
            return RawOutcome::Plan(p);
        }
        bound += 1;
    }
    RawOutcome::Limit(Limit::Nodes)
}

struct AoCtx<'a> {
    gt: &'a GroundTask,
    succ: &'a SuccessorGen,
    h: &'a mut Relaxed,
    failed: &'a mut HashMap<Vec<u64>, i64>,
    budget: &'a mut Budget,
    stats: &'a mut SearchStats,
    limit: Option<Limit>,
}

impl AoCtx<'_> {
    fn solve(&mut self, s: &[u64], bound: i64) -> Option<RawPlan> {
        if self.limit.is_some() {
            return None;
        }
        if is_goal(self.gt, s) {
            return Some(RawPlan { steps: vec![], branch: None });
        }
        if bound <= 0 {
            return None;
        }
        if self.failed.get(s).is_some_and(|&b| b >= bound) {
            return None;
        }
        self.stats.evaluated += 1;
        match self.h.eval(s, HKind::Max, None) {
            Some(hv) if hv <= bound => {}
            _ => return None,
        }
        let mem = (self.failed.len() * (self.gt.words * 8 + 48)) as u64;
        self.stats.memory_bytes = self.stats.memory_bytes.max(mem);
        if let Some(l) = self.budget.check(self.failed.len() as u64, mem) {
            self.limit = Some(l);
            return None;
        }
        self.stats.expanded += 1;
        let mut app = Vec::new();
        self.succ.applicable(self.gt, s, &mut app);
        if self.gt.penalised {
            // Cheaper steps first (stable: ties keep the operator order).
            app.sort_by_key(|&o| self.gt.ops[o as usize].cost);
        }
        let mut next = Vec::new();
        for o in app {
            let op = &self.gt.ops[o as usize];
            apply(self.gt, op, s, &mut next);
            let unresolved = unresolved_senses(op, &next);
            let sub = self.solve_outcomes(&next, &unresolved, bound - 1);
            if let Some(mut p) = sub {
                p.steps.insert(0, o);
                return Some(p);
            }
            if self.limit.is_some() {
                return None;
            }
        }
        self.failed.insert(s.to_vec(), bound);
        None
    }

    /// Solves every outcome of the unresolved sensed facts.
    fn solve_outcomes(&mut self, s: &[u64], unresolved: &[(u32, Option<u32>)], bound: i64) -> Option<RawPlan> {
        let Some((&(p, n), rest)) = unresolved.split_first() else { return self.solve(s, bound) };
        let mut yes = s.to_vec();
        set(&mut yes, p);
        if let Some(n) = n {
            clear(&mut yes, n);
        }
        apply_rules(self.gt, &mut yes);
        let mut no = s.to_vec();
        clear(&mut no, p);
        if let Some(n) = n {
            set(&mut no, n);
        }
        apply_rules(self.gt, &mut no);
        let t = self.solve_outcomes(&yes, rest, bound)?;
        let f = self.solve_outcomes(&no, rest, bound)?;
        Some(RawPlan { steps: vec![], branch: Some((p, Box::new(t), Box::new(f))) })
    }
}
