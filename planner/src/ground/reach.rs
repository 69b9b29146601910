//! The relaxed-reachability fixpoint that decides which schema
//! instantiations to ground.

use super::cond::{Ctx, GCond};
use super::{GroundError, OP_LIMIT};
use crate::hash::{Map, Set};
use crate::ir::{Cond, GAtom, LAtom, LEff, LTerm, ObjId, Task};
use std::collections::VecDeque;

fn top_level_atoms(c: &Cond, nparams: usize, out: &mut Vec<LAtom>) {
    match c {
        Cond::Lit(a, true)
            if a.args.iter().all(|t| match t {
                LTerm::Var(v) => (*v as usize) < nparams,
                LTerm::Obj(_) => true,
            }) =>
        {
            out.push(a.clone())
        }
        Cond::And(items) => items.iter().for_each(|i| top_level_atoms(i, nparams, out)),
        _ => {}
    }
}

/// A schema (or update rule) as the fixpoint sees it: the atoms that trigger
/// it and the precondition and effects to check when they do.
pub(super) struct SchemaInfo<'a> {
    params: usize,
    reach: Vec<LAtom>,
    pre: &'a Cond,
    eff: &'a [LEff],
}

/// The schemas followed by the update rules, in that order (an index below
/// `task.schemas.len()` is a schema, above it a rule).
pub(super) fn schema_infos(task: &Task) -> Vec<SchemaInfo<'_>> {
    task.schemas
        .iter()
        .chain(&task.rules)
        .map(|s| {
            // Type atoms of the universal type are left out (the join binds such
            // parameters to every object at the end).
            let mut reach: Vec<LAtom> = s
                .params
                .iter()
                .enumerate()
                .filter(|(_, (_, t))| task.types[*t as usize].objects.len() < task.objects.len())
                .map(|(i, (_, t))| LAtom { pred: task.types[*t as usize].pred, args: vec![LTerm::Var(i as u32)] })
                .collect();
            top_level_atoms(&s.pre, s.params.len(), &mut reach);
            reach.dedup();
            reach.truncate(63);
            SchemaInfo { params: s.params.len(), reach, pre: &s.pre, eff: &s.eff }
        })
        .collect()
}

/// Exclusive-set membership: positive atom -> negative twins of the others.
fn exclusive_implications(task: &Task) -> Map<GAtom, Vec<GAtom>> {
    let mut kx_implied: Map<GAtom, Vec<GAtom>> = Map::default();
    for group in &task.exclusive {
        for (p, _) in group {
            let others: Vec<GAtom> = group.iter().filter(|(q, _)| q != p).filter_map(|(_, n)| n.clone()).collect();
            kx_implied.entry(p.clone()).or_default().extend(others);
        }
    }
    kx_implied
}

/// A schema index and its argument binding.
pub(super) type Instantiation = (usize, Vec<ObjId>);

/// The semi-naive fixpoint: every atom reached so far (also by predicate, for
/// joins), the queue of atoms not yet joined against, and the instantiations
/// found, in the order found (which fixes the operator order).
pub(super) struct Reach<'a> {
    ctx: &'a Ctx<'a>,
    infos: &'a [SchemaInfo<'a>],
    kx_implied: Map<GAtom, Vec<GAtom>>,
    all_objects: Vec<ObjId>,
    reached: Set<GAtom>,
    by_pred: Vec<Vec<Vec<ObjId>>>,
    queue: VecDeque<GAtom>,
    /// Per schema, the bindings already handled.
    instantiated: Vec<Set<Vec<ObjId>>>,
    inst_order: Vec<Instantiation>,
}

impl<'a> Reach<'a> {
    pub(super) fn new(ctx: &'a Ctx<'a>, infos: &'a [SchemaInfo<'a>]) -> Self {
        let task = ctx.task;
        Reach {
            ctx,
            infos,
            kx_implied: exclusive_implications(task),
            all_objects: (0..task.objects.len() as ObjId).collect(),
            reached: Set::default(),
            by_pred: vec![Vec::new(); task.preds.len()],
            queue: VecDeque::new(),
            instantiated: vec![Set::default(); infos.len()],
            inst_order: Vec::new(),
        }
    }

    /// Runs the fixpoint from `init_atoms`; returns every reached atom and the
    /// instantiations to ground, in order.
    pub(super) fn run(mut self, init_atoms: Vec<GAtom>) -> Result<(Set<GAtom>, Vec<Instantiation>), GroundError> {
        let infos = self.infos;
        let mut triggers: Vec<Vec<(usize, usize)>> = vec![Vec::new(); self.ctx.task.preds.len()];
        for (si, info) in infos.iter().enumerate() {
            for (ai, a) in info.reach.iter().enumerate() {
                triggers[a.pred as usize].push((si, ai));
            }
        }
        for a in init_atoms {
            self.push(a);
        }
        let mut probe = GAtom::default();
        for (si, info) in infos.iter().enumerate() {
            if info.reach.is_empty() {
                // Nothing to trigger on: instantiate over every object once.
                let mut found = Vec::new();
                let mut binding: Vec<Option<ObjId>> = vec![None; info.params];
                self.join(&info.reach, 0, &mut binding, &mut probe, &mut found);
                for b in found {
                    self.handle(si, b)?;
                }
            }
        }
        // Exclusive sets: initial members imply their twins, queued in atom
        // order (not the hash set's, which differs from one set to the next).
        let mut initial: Vec<GAtom> = self.reached.iter().cloned().collect();
        initial.sort();
        for a in initial {
            self.push_implied(&a);
        }
        let mut found = Vec::new();
        let mut binding: Vec<Option<ObjId>> = Vec::new();
        let mut popped = 0usize;
        while let Some(a) = self.queue.pop_front() {
            popped += 1;
            if popped.is_multiple_of(super::DEADLINE_EVERY) {
                self.ctx.check_deadline()?;
            }
            for &(si, ai) in &triggers[a.pred as usize] {
                let info = &infos[si];
                let lit = &info.reach[ai];
                binding.clear();
                binding.resize(info.params, None);
                let mut ok = true;
                for (t, &val) in lit.args.iter().zip(&a.args) {
                    match *t {
                        LTerm::Obj(o) => ok &= o == val,
                        LTerm::Var(v) => match binding[v as usize] {
                            Some(b) => ok &= b == val,
                            None => binding[v as usize] = Some(val),
                        },
                    }
                }
                if !ok {
                    continue;
                }
                found.clear();
                self.join(&info.reach, 1 << ai, &mut binding, &mut probe, &mut found);
                for b in found.drain(..) {
                    self.handle(si, b)?;
                }
            }
        }
        Ok((self.reached, self.inst_order))
    }

    /// The bindings of `atoms` that the reached atoms allow, the atoms in
    /// `used` already matched, into `found` ([`join`]).
    fn join(
        &self,
        atoms: &[LAtom],
        used: u64,
        binding: &mut Vec<Option<ObjId>>,
        probe: &mut GAtom,
        found: &mut Vec<Vec<ObjId>>,
    ) {
        join(atoms, used, binding, &self.by_pred, &self.reached, &self.all_objects, probe, found);
    }

    fn push(&mut self, a: GAtom) {
        if !self.reached.contains(&a) {
            self.reached.insert(a.clone());
            self.by_pred[a.pred as usize].push(a.args.clone());
            self.queue.push_back(a);
        }
    }

    /// Reaches the negative twins of the other members of `a`'s exclusive sets.
    fn push_implied(&mut self, a: &GAtom) {
        if let Some(implied) = self.kx_implied.get(a) {
            for n in implied.clone() {
                self.push(n);
            }
        }
    }

    /// Records instantiation `b` of schema `si` (once) and reaches its relaxed
    /// add effects, unless its precondition is false on static atoms.
    fn handle(&mut self, si: usize, b: Vec<ObjId>) -> Result<(), GroundError> {
        if self.instantiated[si].contains(b.as_slice()) {
            return Ok(());
        }
        let task = self.ctx.task;
        let info = &self.infos[si];
        let mut binding = b.clone();
        let nv = if si < task.schemas.len() {
            task.schemas[si].var_names.len()
        } else {
            task.rules[si - task.schemas.len()].var_names.len()
        };
        binding.resize(nv.max(info.params), 0);
        if matches!(self.ctx.simplify(info.pre, &mut binding), GCond::False) {
            self.instantiated[si].insert(b);
            return Ok(());
        }
        let mut adds = Vec::new();
        self.ctx.relaxed_adds(info.eff, &mut binding, &mut adds);
        for a in adds {
            self.push_implied(&a);
            self.push(a);
        }
        self.instantiated[si].insert(b.clone());
        self.inst_order.push((si, b));
        if self.inst_order.len() > OP_LIMIT {
            return Err(GroundError::TooManyOperators { limit: OP_LIMIT });
        }
        Ok(())
    }
}

#[allow(clippy::too_many_arguments)]
fn join(
    atoms: &[LAtom],
    used: u64,
    binding: &mut Vec<Option<ObjId>>,
    by_pred: &[Vec<Vec<ObjId>>],
    reached: &Set<GAtom>,
    all_objects: &[ObjId],
    probe: &mut GAtom,
    out: &mut Vec<Vec<ObjId>>,
) {
    // Choose the unused atom with the most bound arguments (fewest tuples on ties).
    let mut best: Option<(usize, usize, usize)> = None;
    for (i, a) in atoms.iter().enumerate() {
        if used & (1 << i) != 0 {
            continue;
        }
        let bound = a
            .args
            .iter()
            .filter(|t| match t {
                LTerm::Obj(_) => true,
                LTerm::Var(v) => binding[*v as usize].is_some(),
            })
            .count();
        let n = by_pred[a.pred as usize].len();
        let better = match best {
            None => true,
            Some((_, b, bn)) => bound > b || (bound == b && n < bn),
        };
        if better {
            best = Some((i, bound, n));
        }
    }
    let Some((i, bound, _)) = best else {
        // Parameters of the universal type that no atom binds: every object.
        match binding.iter().position(Option::is_none) {
            None => out.push(binding.iter().map(|b| b.unwrap_or(0)).collect()),
            Some(v) => {
                for &o in all_objects {
                    binding[v] = Some(o);
                    join(atoms, used, binding, by_pred, reached, all_objects, probe, out);
                }
                binding[v] = None;
            }
        }
        return;
    };
    let a = &atoms[i];
    if bound == a.args.len() {
        // Fully bound: a membership test instead of a scan.
        probe.pred = a.pred;
        probe.args.clear();
        probe.args.extend(a.args.iter().map(|t| match *t {
            LTerm::Obj(o) => o,
            LTerm::Var(v) => binding[v as usize].unwrap_or(0),
        }));
        if reached.contains(probe) {
            join(atoms, used | (1 << i), binding, by_pred, reached, all_objects, probe, out);
        }
        return;
    }
    let mut newly = Vec::with_capacity(a.args.len());
    'tuples: for tuple in &by_pred[a.pred as usize] {
        newly.clear();
        for (t, &val) in a.args.iter().zip(tuple) {
            match *t {
                LTerm::Obj(o) => {
                    if o != val {
                        for &v in &newly {
                            binding[v] = None;
                        }
                        continue 'tuples;
                    }
                }
                LTerm::Var(v) => match binding[v as usize] {
                    Some(b) if b != val => {
                        for &v in &newly {
                            binding[v] = None;
                        }
                        continue 'tuples;
                    }
                    Some(_) => {}
                    None => {
                        binding[v as usize] = Some(val);
                        newly.push(v as usize);
                    }
                },
            }
        }
        join(atoms, used | (1 << i), binding, by_pred, reached, all_objects, probe, out);
        for &v in &newly {
            binding[v] = None;
        }
    }
}
