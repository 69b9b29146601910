//! Ground conditions and effects: conditions simplified against static and
//! reached atoms, their disjunctive normal form, and effects grounded under an
//! accumulated `when` guard.

use super::{CondEff, DNF_LIMIT, GLit, GroundError};
use crate::hash::{Map, Set};
use crate::ir::{
    Cond, CostExpr, GAtom, LEff, ObjId, PredId, PredKind, Task, TypeId, ground_atom, resolve, value_atoms,
};

/// A ground condition (only fluent atoms left).
#[derive(Debug, Clone)]
pub(super) enum GCond {
    True,
    False,
    Lit(GAtom, bool),
    And(Vec<GCond>),
    Or(Vec<GCond>),
}

pub(super) fn and(items: Vec<GCond>) -> GCond {
    let mut out = Vec::new();
    for i in items {
        match i {
            GCond::True => {}
            GCond::False => return GCond::False,
            GCond::And(v) => out.extend(v),
            other => out.push(other),
        }
    }
    match out.len() {
        0 => GCond::True,
        1 => out.pop().unwrap_or(GCond::True),
        _ => GCond::And(out),
    }
}

pub(super) fn or(items: Vec<GCond>) -> GCond {
    let mut out = Vec::new();
    for i in items {
        match i {
            GCond::False => {}
            GCond::True => return GCond::True,
            GCond::Or(v) => out.extend(v),
            other => out.push(other),
        }
    }
    match out.len() {
        0 => GCond::False,
        1 => out.pop().unwrap_or(GCond::False),
        _ => GCond::Or(out),
    }
}

/// What grounding knows about atoms: the task, which predicates effects can
/// change, the static initial atoms and (in the final pass) the reached ones.
pub(super) struct Ctx<'a> {
    pub(super) task: &'a Task,
    pub(super) fluent: Vec<bool>,
    pub(super) init_static: Set<GAtom>,
    /// `None` while reaching (fluent atoms unknown), `Some` in the final pass.
    pub(super) reached: Option<&'a Set<GAtom>>,
    /// When grounding gives up ([`super::GroundError::TimeLimit`]).
    pub(super) deadline: Option<std::time::Instant>,
    /// The atom a literal is ground into to look it up; cloned only when the
    /// literal stays in the condition (most are decided by static atoms).
    pub(super) scratch: std::cell::RefCell<GAtom>,
}

impl Ctx<'_> {
    fn domain(&self, pred: PredId) -> &[ObjId] {
        self.task.value_domains.get(&pred).map_or(&[], Vec::as_slice)
    }

    /// Fails once the deadline has passed.
    pub(super) fn check_deadline(&self) -> Result<(), super::GroundError> {
        match self.deadline {
            Some(deadline) if std::time::Instant::now() >= deadline => Err(super::GroundError::TimeLimit),
            _ => Ok(()),
        }
    }
}

impl Ctx<'_> {
    fn atom_value(&self, g: &GAtom) -> Option<bool> {
        let info = &self.task.preds[g.pred as usize];
        if info.kind == PredKind::Type || !self.fluent[g.pred as usize] {
            return Some(self.init_static.contains(g));
        }
        match self.reached {
            Some(r) if !r.contains(g) => Some(false),
            _ => None,
        }
    }

    pub(super) fn simplify(&self, c: &Cond, binding: &mut Vec<ObjId>) -> GCond {
        match c {
            Cond::True => GCond::True,
            Cond::False => GCond::False,
            Cond::Lit(a, pol) => {
                let mut g = self.scratch.borrow_mut();
                g.pred = a.pred;
                g.args.clear();
                g.args.extend(a.args.iter().map(|&t| resolve(t, binding)));
                match self.atom_value(&g) {
                    Some(v) => {
                        if v == *pol {
                            GCond::True
                        } else {
                            GCond::False
                        }
                    }
                    None => GCond::Lit(g.clone(), *pol),
                }
            }
            Cond::Eq(a, b, pol) => {
                if (resolve(*a, binding) == resolve(*b, binding)) == *pol {
                    GCond::True
                } else {
                    GCond::False
                }
            }
            Cond::And(items) => {
                let mut out = Vec::with_capacity(items.len());
                for i in items {
                    let s = self.simplify(i, binding);
                    if matches!(s, GCond::False) {
                        return GCond::False;
                    }
                    out.push(s);
                }
                and(out)
            }
            Cond::Or(items) => {
                let mut out = Vec::with_capacity(items.len());
                for i in items {
                    let s = self.simplify(i, binding);
                    if matches!(s, GCond::True) {
                        return GCond::True;
                    }
                    out.push(s);
                }
                or(out)
            }
            Cond::Exists(vars, body) | Cond::Forall(vars, body) => {
                let exists = matches!(c, Cond::Exists(..));
                let mut parts = Vec::new();
                let mut decided = false;
                self.each(vars, binding, &mut |ctx, b| {
                    let s = ctx.simplify(body, b);
                    match (&s, exists) {
                        (GCond::True, true) | (GCond::False, false) => {
                            decided = true;
                            return true;
                        }
                        (GCond::False, true) | (GCond::True, false) => {}
                        _ => parts.push(s),
                    }
                    false
                });
                match (decided, exists) {
                    (true, true) => GCond::True,
                    (true, false) => GCond::False,
                    (false, true) => or(parts),
                    (false, false) => and(parts),
                }
            }
        }
    }

    pub(super) fn each(
        &self,
        vars: &[(u32, TypeId)],
        binding: &mut Vec<ObjId>,
        f: &mut dyn FnMut(&Self, &mut Vec<ObjId>) -> bool,
    ) -> bool {
        match vars.split_first() {
            None => f(self, binding),
            Some((&(v, t), rest)) => {
                for &o in self.task.type_objects(t) {
                    if binding.len() <= v as usize {
                        binding.resize(v as usize + 1, 0);
                    }
                    binding[v as usize] = o;
                    if self.each(rest, binding, f) {
                        return true;
                    }
                }
                false
            }
        }
    }

    /// Relaxed add effects (conditions ignored unless statically false).
    pub(super) fn relaxed_adds(&self, effs: &[LEff], binding: &mut Vec<ObjId>, out: &mut Vec<GAtom>) {
        for e in effs {
            match e {
                LEff::Add(a) => out.push(ground_atom(a, binding)),
                LEff::Sense(p, n) => {
                    out.push(ground_atom(p, binding));
                    if let Some(n) = n {
                        out.push(ground_atom(n, binding));
                    }
                }
                LEff::SenseValue(pred, args) => out.extend(value_atoms(self.domain(*pred), *pred, args, binding)),
                LEff::When(c, inner) => {
                    if !matches!(self.simplify(c, binding), GCond::False) {
                        self.relaxed_adds(inner, binding, out);
                    }
                }
                LEff::Forall(vars, inner) => {
                    self.each(vars, binding, &mut |ctx, b| {
                        ctx.relaxed_adds(inner, b, out);
                        false
                    });
                }
                LEff::Del(_) | LEff::Cost(_) => {}
            }
        }
    }
}

pub(super) fn dnf(c: &GCond, index: &Map<GAtom, u32>) -> Option<Vec<Vec<GLit>>> {
    fn go(c: &GCond, index: &Map<GAtom, u32>) -> Option<Vec<Vec<GLit>>> {
        Some(match c {
            GCond::True => vec![vec![]],
            GCond::False => vec![],
            GCond::Lit(a, pol) => match index.get(a) {
                Some(&id) => vec![vec![(id, *pol)]],
                // Not interned: never reachable, so false.
                None => {
                    if *pol {
                        vec![]
                    } else {
                        vec![vec![]]
                    }
                }
            },
            GCond::Or(items) => {
                let mut out = Vec::new();
                for i in items {
                    out.extend(go(i, index)?);
                    if out.len() > DNF_LIMIT {
                        return None;
                    }
                }
                out
            }
            GCond::And(items) => {
                let mut acc: Vec<Vec<GLit>> = vec![vec![]];
                for i in items {
                    let d = go(i, index)?;
                    let mut next = Vec::new();
                    for a in &acc {
                        for b in &d {
                            let mut c = a.clone();
                            c.extend_from_slice(b);
                            next.push(c);
                        }
                    }
                    if next.len() > DNF_LIMIT {
                        return None;
                    }
                    acc = next;
                }
                acc
            }
        })
    }
    let mut out = go(c, index)?;
    out.retain_mut(|conj| {
        conj.sort_unstable();
        conj.dedup();
        !conj.windows(2).any(|w| w[0].0 == w[1].0)
    });
    Some(out)
}

/// Ground effects under an accumulated condition.
pub(super) struct EffOut {
    pub(super) add: Vec<u32>,
    pub(super) del: Vec<u32>,
    pub(super) cond: Vec<CondEff>,
    pub(super) sense: Vec<(u32, Option<u32>)>,
    pub(super) sense_values: Vec<Vec<u32>>,
    pub(super) cost: i64,
}

impl Ctx<'_> {
    #[allow(clippy::too_many_arguments)]
    pub(super) fn ground_effects(
        &self,
        effs: &[LEff],
        binding: &mut Vec<ObjId>,
        guard: &GCond,
        index: &Map<GAtom, u32>,
        out: &mut EffOut,
        name: &str,
    ) -> Result<(), GroundError> {
        for e in effs {
            match e {
                LEff::Add(a) | LEff::Del(a) => {
                    let g = ground_atom(a, binding);
                    let Some(&id) = index.get(&g) else { continue };
                    let is_add = matches!(e, LEff::Add(_));
                    if matches!(guard, GCond::True) {
                        if is_add { out.add.push(id) } else { out.del.push(id) }
                    } else {
                        let d = dnf(guard, index).ok_or_else(|| GroundError::TooDisjunctive {
                            what: "effect condition",
                            name: name.to_string(),
                            limit: DNF_LIMIT,
                        })?;
                        for conj in d {
                            let mut ce = CondEff::default();
                            for (a, p) in conj {
                                if p { ce.pos.push(a) } else { ce.neg.push(a) }
                            }
                            if is_add {
                                ce.add.push(id)
                            } else {
                                ce.del.push(id)
                            }
                            out.cond.push(ce);
                        }
                    }
                }
                LEff::Sense(p, n) => {
                    let gp = ground_atom(p, binding);
                    if let Some(&pid) = index.get(&gp) {
                        let nid = n.as_ref().and_then(|n| index.get(&ground_atom(n, binding)).copied());
                        out.sense.push((pid, nid));
                    }
                }
                LEff::SenseValue(pred, args) => {
                    let values: Vec<u32> = value_atoms(self.domain(*pred), *pred, args, binding)
                        .iter()
                        .filter_map(|a| index.get(a).copied())
                        .collect();
                    if !values.is_empty() {
                        out.sense_values.push(values);
                    }
                }
                LEff::When(c, inner) => {
                    let s = self.simplify(c, binding);
                    if matches!(s, GCond::False) {
                        continue;
                    }
                    let g = and(vec![guard.clone(), s]);
                    self.ground_effects(inner, binding, &g, index, out, name)?;
                }
                LEff::Forall(vars, inner) => {
                    let mut res = Ok(());
                    self.each(vars, binding, &mut |ctx, b| {
                        res = ctx.ground_effects(inner, b, guard, index, out, name);
                        res.is_err()
                    });
                    res?;
                }
                LEff::Cost(c) => {
                    out.cost += match c {
                        CostExpr::Const(k) => *k,
                        CostExpr::Fluent(fname, args) => {
                            let key = (fname.clone(), args.iter().map(|&t| resolve(t, binding)).collect());
                            self.task.numeric.get(&key).copied().unwrap_or(0)
                        }
                    }
                }
            }
        }
        Ok(())
    }
}
