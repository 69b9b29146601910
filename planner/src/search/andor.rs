//! AND-OR search over both outcomes of sensing actions, giving branching plans.

use super::relaxed::MaxH;
use super::successor::{Pending, SuccessorGen, apply, apply_rules, clear, is_goal, set, unresolved_senses};
use super::{Budget, Limit, RawOutcome, RawPlan, SearchConfig, SearchStats};
use crate::ground::GroundTask;
use crate::hash::Map;

/// Longest plan branch the search tries, in steps.
const MAX_DEPTH: i64 = 256;

/// AND-OR search for tasks with sensing: iterative deepening on the plan depth
/// (longest branch, in steps), pruned by h^max, with a table of states proved
/// unsolvable within a depth. Action costs do not count; with step penalties
/// the cheaper steps are tried first at every choice.
///
/// Every branch is then as short as what is known there allows: the deepening
/// minimises only the longest branch, so after it each outcome of the
/// branch point's sensing is planned again on its own, from the state that
/// outcome leaves (recursively, so every subtree below a branch point is
/// depth-optimal from its root, and a branch without further sensing is a
/// shortest plan). The steps before the first branch point are the ones that
/// minimise the longest branch.
pub(super) fn and_or(
    gt: &GroundTask,
    config: &SearchConfig,
    budget: &mut Budget,
    stats: &mut SearchStats,
) -> RawOutcome {
    let succ = SuccessorGen::new(gt);
    let mut h = MaxH::new(gt, true);
    let mut failed: Map<Vec<u64>, i64> = Map::default();
    let _ = config;
    let mut ctx = AoCtx { gt, succ: &succ, h: &mut h, failed: &mut failed, budget, stats, limit: None };
    let out = if gt.init_senses.is_empty() {
        match ctx.shortest(&gt.init) {
            Ok(Some(p)) => RawOutcome::Plan(p),
            Ok(None) => RawOutcome::Unsolvable,
            Err(l) => RawOutcome::Limit(l),
        }
    } else {
        // Facts known whether at the start: branch on them before the first
        // step (an outcome with no plan makes the task unsolvable).
        let pending: Vec<Pending> = gt.init_senses.iter().map(|&(p, n)| Pending::Fact(p, n)).collect();
        match ctx.shortest_outcomes(&gt.init, &pending) {
            Ok(Some(p)) => RawOutcome::Plan(p),
            Ok(None) => RawOutcome::Unsolvable,
            Err(l) => RawOutcome::Limit(l),
        }
    };
    stats.generated = failed.len() as u64;
    out
}

struct AoCtx<'a> {
    gt: &'a GroundTask,
    succ: &'a SuccessorGen,
    h: &'a mut MaxH,
    failed: &'a mut Map<Vec<u64>, i64>,
    budget: &'a mut Budget,
    stats: &'a mut SearchStats,
    limit: Option<Limit>,
}

impl AoCtx<'_> {
    /// The depth-optimal plan from `s`, every branch re-planned from its own
    /// outcome. `Ok(None)`: h^max proves that no plan exists; no plan within
    /// [`MAX_DEPTH`] steps is [`Limit::Nodes`].
    fn shortest(&mut self, s: &[u64]) -> Result<Option<RawPlan>, Limit> {
        let Some(h0) = self.h.eval(s) else { return Ok(None) };
        let mut bound = h0;
        let plan = loop {
            if bound > MAX_DEPTH {
                return Err(Limit::Nodes);
            }
            let r = self.solve(s, bound);
            if let Some(l) = self.limit {
                return Err(l);
            }
            if let Some(p) = r {
                break p;
            }
            bound += 1;
        };
        let Some(&last) = plan.steps.last() else { return Ok(Some(plan)) };
        if plan.branch.is_none() {
            return Ok(Some(plan));
        }
        // The state the steps lead to, before the sensing is resolved.
        let mut cur = s.to_vec();
        let mut next = Vec::new();
        for &o in &plan.steps {
            apply(self.gt, &self.gt.ops[o as usize], &cur, &mut next);
            std::mem::swap(&mut cur, &mut next);
        }
        let unresolved = unresolved_senses(&self.gt.ops[last as usize], &cur);
        // The first search found a plan for every outcome within its bound, so
        // the deepening from each finds one no longer.
        let rest = self.shortest_outcomes(&cur, &unresolved)?.ok_or(Limit::Nodes)?;
        let mut steps = plan.steps;
        steps.extend(rest.steps);
        Ok(Some(RawPlan { steps, branch: rest.branch }))
    }

    /// [`Self::shortest`] for every outcome of the unresolved sensed facts;
    /// `Ok(None)` if some outcome has no plan. Two outcomes that take the same
    /// plan are no branch.
    fn shortest_outcomes(&mut self, s: &[u64], unresolved: &[Pending]) -> Result<Option<RawPlan>, Limit> {
        let Some((first, rest)) = unresolved.split_first() else { return self.shortest(s) };
        let (p, yes, no, no_rest) = match outcomes(self.gt, s, first, rest) {
            Outcomes::Branch { atom, yes, no, no_rest } => (atom, yes, no, no_rest),
            Outcomes::Forced(known) => return self.shortest_outcomes(&known, rest),
        };
        let Some(t) = self.shortest_outcomes(&yes, rest)? else { return Ok(None) };
        let Some(f) = self.shortest_outcomes(&no, &no_rest)? else { return Ok(None) };
        if t == f {
            return Ok(Some(t));
        }
        Ok(Some(RawPlan { steps: vec![], branch: Some((p, Box::new(t), Box::new(f))) }))
    }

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
        match self.h.eval(s) {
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
    fn solve_outcomes(&mut self, s: &[u64], unresolved: &[Pending], bound: i64) -> Option<RawPlan> {
        let Some((first, rest)) = unresolved.split_first() else { return self.solve(s, bound) };
        let (p, yes, no, no_rest) = match outcomes(self.gt, s, first, rest) {
            Outcomes::Branch { atom, yes, no, no_rest } => (atom, yes, no, no_rest),
            Outcomes::Forced(known) => return self.solve_outcomes(&known, rest, bound),
        };
        let t = self.solve_outcomes(&yes, rest, bound)?;
        let f = self.solve_outcomes(&no, &no_rest, bound)?;
        Some(RawPlan { steps: vec![], branch: Some((p, Box::new(t), Box::new(f))) })
    }
}

/// How the plan goes on after the first pending outcome.
enum Outcomes {
    /// A branch on `atom`: the state where it holds (the rest still pending)
    /// and the state where it does not, with what is pending there.
    Branch { atom: u32, yes: Vec<u64>, no: Vec<u64>, no_rest: Vec<Pending> },
    /// No branch: a value with one possible atom left holds it.
    Forced(Vec<u64>),
}

fn outcomes(gt: &GroundTask, s: &[u64], first: &Pending, rest: &[Pending]) -> Outcomes {
    let known = |atom: u32| {
        let mut k = s.to_vec();
        set(&mut k, atom);
        apply_rules(gt, &mut k);
        k
    };
    match first {
        &Pending::Fact(p, n) => {
            let mut yes = s.to_vec();
            set(&mut yes, p);
            if let Some(n) = n {
                clear(&mut yes, n);
            }
            apply_rules(gt, &mut yes);
            let mut no = s.to_vec();
            clear(&mut no, p);
            if let Some(n) = n {
                set(&mut no, n);
            }
            apply_rules(gt, &mut no);
            Outcomes::Branch { atom: p, yes, no, no_rest: rest.to_vec() }
        }
        Pending::Value(values) => match values.as_slice() {
            [] => Outcomes::Forced(s.to_vec()),
            &[only] => Outcomes::Forced(known(only)),
            [v, others @ ..] => {
                // Not this value: one of the others (nothing to record until one is known).
                let no_rest = std::iter::once(Pending::Value(others.to_vec())).chain(rest.iter().cloned()).collect();
                Outcomes::Branch { atom: *v, yes: known(*v), no: s.to_vec(), no_rest }
            }
        },
    }
}
