//! Grounding: from the lifted [`Task`] to a [`GroundTask`] over interned atom ids.
//!
//! Actions are instantiated by a semi-naive relaxed-reachability fixpoint (like
//! Fast Downward's translator): an action is instantiated only once every
//! positive top-level precondition atom is reachable, found by joining against
//! the atoms reached so far. Static atoms (never changed by any effect) are
//! evaluated away; unreachable atoms make positive literals false. When the goal
//! mentions an unreachable atom, the task is proved unsolvable before search.

use crate::ir::{
    Cond, CostExpr, GAtom, LAtom, LEff, LTerm, ObjId, PredId, PredKind, Task, TypeId, ground_atom, resolve,
};
use std::collections::{HashMap, HashSet, VecDeque};

/// A ground literal: atom id and polarity.
pub(crate) type GLit = (u32, bool);

/// A conditional effect of a ground operator (or a ground update rule).
#[derive(Debug, Clone, Default)]
pub(crate) struct CondEff {
    pub pos: Vec<u32>,
    pub neg: Vec<u32>,
    pub add: Vec<u32>,
    pub del: Vec<u32>,
}

/// A ground operator (one disjunct of a disjunctive precondition).
#[derive(Debug, Clone)]
pub(crate) struct GOp {
    /// Index of the schema in [`Task::schemas`], or `u32::MAX` for the
    /// artificial goal operator (never printed).
    pub schema: u32,
    pub args: Vec<ObjId>,
    pub pre_pos: Vec<u32>,
    pub pre_neg: Vec<u32>,
    pub add: Vec<u32>,
    pub del: Vec<u32>,
    pub cond: Vec<CondEff>,
    /// Sensed facts: positive atom and its negative twin, if any.
    pub sense: Vec<(u32, Option<u32>)>,
    pub cost: i64,
}

/// The grounded task the search works on.
#[derive(Debug, Clone)]
pub(crate) struct GroundTask {
    pub atoms: Vec<GAtom>,
    pub atom_index: HashMap<GAtom, u32>,
    pub ops: Vec<GOp>,
    pub rules: Vec<CondEff>,
    pub init: Vec<u64>,
    pub words: usize,
    pub goal_pos: Vec<u32>,
    pub goal_neg: Vec<u32>,
    /// The goal needs an atom no action can reach: unsolvable.
    pub goal_unreachable: bool,
    pub has_sensing: bool,
    pub unit_cost: bool,
}

/// Grounding failed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum GroundError {
    /// A precondition, condition or goal expands into too many disjuncts.
    #[error("the {what} of {name} expands into more than {limit} disjuncts")]
    TooDisjunctive {
        /// Precondition, goal or condition.
        what: &'static str,
        /// Action name (or `goal`).
        name: String,
        /// The cap.
        limit: usize,
    },
    /// Grounding would exceed the operator limit.
    #[error("grounding produced more than {limit} operators")]
    TooManyOperators {
        /// The cap.
        limit: usize,
    },
}

const DNF_LIMIT: usize = 256;
const OP_LIMIT: usize = 5_000_000;

/// A ground condition (only fluent atoms left).
#[derive(Debug, Clone)]
enum GCond {
    True,
    False,
    Lit(GAtom, bool),
    And(Vec<GCond>),
    Or(Vec<GCond>),
}

fn and(items: Vec<GCond>) -> GCond {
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

fn or(items: Vec<GCond>) -> GCond {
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

struct Ctx<'a> {
    task: &'a Task,
    fluent: Vec<bool>,
    init_static: HashSet<GAtom>,
    /// `None` while reaching (fluent atoms unknown), `Some` in the final pass.
    reached: Option<&'a HashSet<GAtom>>,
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

    fn simplify(&self, c: &Cond, binding: &mut Vec<ObjId>) -> GCond {
        match c {
            Cond::True => GCond::True,
            Cond::False => GCond::False,
            Cond::Lit(a, pol) => {
                let g = ground_atom(a, binding);
                match self.atom_value(&g) {
                    Some(v) => {
                        if v == *pol {
                            GCond::True
                        } else {
                            GCond::False
                        }
                    }
                    None => GCond::Lit(g, *pol),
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

    fn each(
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
    fn relaxed_adds(&self, effs: &[LEff], binding: &mut Vec<ObjId>, out: &mut Vec<GAtom>) {
        for e in effs {
            match e {
                LEff::Add(a) => out.push(ground_atom(a, binding)),
                LEff::Sense(p, n) => {
                    out.push(ground_atom(p, binding));
                    if let Some(n) = n {
                        out.push(ground_atom(n, binding));
                    }
                }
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

fn collect_fluent(effs: &[LEff], fluent: &mut [bool]) {
    for e in effs {
        match e {
            LEff::Add(a) | LEff::Del(a) => fluent[a.pred as usize] = true,
            LEff::Sense(p, n) => {
                fluent[p.pred as usize] = true;
                if let Some(n) = n {
                    fluent[n.pred as usize] = true;
                }
            }
            LEff::When(_, inner) | LEff::Forall(_, inner) => collect_fluent(inner, fluent),
            LEff::Cost(_) => {}
        }
    }
}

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

struct SchemaInfo<'a> {
    params: usize,
    reach: Vec<LAtom>,
    pre: &'a Cond,
    eff: &'a [LEff],
}

#[allow(clippy::too_many_arguments)]
fn join(
    atoms: &[LAtom],
    used: u64,
    binding: &mut Vec<Option<ObjId>>,
    by_pred: &[Vec<Vec<ObjId>>],
    reached: &HashSet<GAtom>,
    all_objects: &[ObjId],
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
                    join(atoms, used, binding, by_pred, reached, all_objects, out);
                }
                binding[v] = None;
            }
        }
        return;
    };
    let a = &atoms[i];
    if bound == a.args.len() {
        // Fully bound: a membership test instead of a scan.
        let g = GAtom {
            pred: a.pred,
            args: a
                .args
                .iter()
                .map(|t| match *t {
                    LTerm::Obj(o) => o,
                    LTerm::Var(v) => binding[v as usize].unwrap_or(0),
                })
                .collect(),
        };
        if reached.contains(&g) {
            join(atoms, used | (1 << i), binding, by_pred, reached, all_objects, out);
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
        join(atoms, used | (1 << i), binding, by_pred, reached, all_objects, out);
        for &v in &newly {
            binding[v] = None;
        }
    }
}

fn dnf(c: &GCond, index: &HashMap<GAtom, u32>) -> Option<Vec<Vec<GLit>>> {
    fn go(c: &GCond, index: &HashMap<GAtom, u32>) -> Option<Vec<Vec<GLit>>> {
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
struct EffOut {
    add: Vec<u32>,
    del: Vec<u32>,
    cond: Vec<CondEff>,
    sense: Vec<(u32, Option<u32>)>,
    cost: i64,
}

impl Ctx<'_> {
    #[allow(clippy::too_many_arguments)]
    fn ground_effects(
        &self,
        effs: &[LEff],
        binding: &mut Vec<ObjId>,
        guard: &GCond,
        index: &HashMap<GAtom, u32>,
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

/// Grounds a lifted task.
pub(crate) fn ground(task: &Task) -> Result<GroundTask, GroundError> {
    let np = task.preds.len();
    let mut fluent = vec![false; np];
    for s in task.schemas.iter().chain(&task.rules) {
        collect_fluent(&s.eff, &mut fluent);
    }
    for group in &task.exclusive {
        for (p, n) in group {
            fluent[p.pred as usize] = true;
            if let Some(n) = n {
                fluent[n.pred as usize] = true;
            }
        }
    }
    let mut init_atoms: Vec<GAtom> = task.init.clone();
    for t in &task.types {
        for &o in &t.objects {
            init_atoms.push(GAtom { pred: t.pred, args: vec![o] });
        }
    }
    let init_static: HashSet<GAtom> = init_atoms.iter().filter(|a| !fluent[a.pred as usize]).cloned().collect();
    let ctx = Ctx { task, fluent: fluent.clone(), init_static, reached: None };

    let infos: Vec<SchemaInfo> = task
        .schemas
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
        .collect();
    let mut triggers: Vec<Vec<(usize, usize)>> = vec![Vec::new(); np];
    for (si, info) in infos.iter().enumerate() {
        for (ai, a) in info.reach.iter().enumerate() {
            triggers[a.pred as usize].push((si, ai));
        }
    }
    // Exclusive-set membership: positive atom -> negative twins of the others.
    let mut kx_implied: HashMap<GAtom, Vec<GAtom>> = HashMap::new();
    for group in &task.exclusive {
        for (p, _) in group {
            let others: Vec<GAtom> = group.iter().filter(|(q, _)| q != p).filter_map(|(_, n)| n.clone()).collect();
            kx_implied.entry(p.clone()).or_default().extend(others);
        }
    }

    let all_objects: Vec<ObjId> = (0..task.objects.len() as ObjId).collect();
    let mut reached: HashSet<GAtom> = HashSet::new();
    let mut by_pred: Vec<Vec<Vec<ObjId>>> = vec![Vec::new(); np];
    let mut queue: VecDeque<GAtom> = VecDeque::new();
    let push =
        |a: GAtom, reached: &mut HashSet<GAtom>, by_pred: &mut Vec<Vec<Vec<ObjId>>>, queue: &mut VecDeque<GAtom>| {
            if reached.insert(a.clone()) {
                by_pred[a.pred as usize].push(a.args.clone());
                queue.push_back(a);
            }
        };
    for a in init_atoms {
        push(a, &mut reached, &mut by_pred, &mut queue);
    }
    let mut instantiated: HashSet<(usize, Vec<ObjId>)> = HashSet::new();
    let mut inst_order: Vec<(usize, Vec<ObjId>)> = Vec::new();
    let mut handle = |si: usize,
                      b: Vec<ObjId>,
                      reached: &mut HashSet<GAtom>,
                      by_pred: &mut Vec<Vec<Vec<ObjId>>>,
                      queue: &mut VecDeque<GAtom>|
     -> Result<(), GroundError> {
        if instantiated.contains(&(si, b.clone())) {
            return Ok(());
        }
        let info = &infos[si];
        let mut binding = b.clone();
        let nv = if si < task.schemas.len() {
            task.schemas[si].var_names.len()
        } else {
            task.rules[si - task.schemas.len()].var_names.len()
        };
        binding.resize(nv.max(info.params), 0);
        if matches!(ctx.simplify(info.pre, &mut binding), GCond::False) {
            instantiated.insert((si, b));
            return Ok(());
        }
        let mut adds = Vec::new();
        ctx.relaxed_adds(info.eff, &mut binding, &mut adds);
        for a in adds {
            if let Some(implied) = kx_implied.get(&a) {
                for n in implied.clone() {
                    push(n, reached, by_pred, queue);
                }
            }
            push(a, reached, by_pred, queue);
        }
        instantiated.insert((si, b.clone()));
        inst_order.push((si, b));
        if inst_order.len() > OP_LIMIT {
            return Err(GroundError::TooManyOperators { limit: OP_LIMIT });
        }
        Ok(())
    };
    for (si, info) in infos.iter().enumerate() {
        if info.reach.is_empty() {
            // Nothing to trigger on: instantiate over every object once.
            let mut found = Vec::new();
            let mut binding: Vec<Option<ObjId>> = vec![None; info.params];
            join(&info.reach, 0, &mut binding, &by_pred, &reached, &all_objects, &mut found);
            for b in found {
                handle(si, b, &mut reached, &mut by_pred, &mut queue)?;
            }
        }
    }
    // Exclusive sets: initial members imply their twins.
    for a in reached.clone() {
        if let Some(implied) = kx_implied.get(&a) {
            for n in implied.clone() {
                push(n, &mut reached, &mut by_pred, &mut queue);
            }
        }
    }
    let mut found = Vec::new();
    while let Some(a) = queue.pop_front() {
        for &(si, ai) in &triggers[a.pred as usize] {
            let info = &infos[si];
            let lit = &info.reach[ai];
            let mut binding: Vec<Option<ObjId>> = vec![None; info.params];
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
            join(&info.reach, 1 << ai, &mut binding, &by_pred, &reached, &all_objects, &mut found);
            for b in found.drain(..) {
                handle(si, b, &mut reached, &mut by_pred, &mut queue)?;
            }
        }
    }

    // Intern reachable fluent atoms.
    let mut atoms: Vec<GAtom> = reached.iter().filter(|a| fluent[a.pred as usize]).cloned().collect();
    atoms.sort();
    let atom_index: HashMap<GAtom, u32> = atoms.iter().enumerate().map(|(i, a)| (a.clone(), i as u32)).collect();
    let words = atoms.len().div_ceil(64).max(1);
    let final_ctx = Ctx { reached: Some(&reached), ..ctx };

    let mut ops = Vec::new();
    let mut rules = Vec::new();
    for (si, b) in inst_order {
        let (schema, is_rule) = if si < task.schemas.len() {
            (&task.schemas[si], false)
        } else {
            (&task.rules[si - task.schemas.len()], true)
        };
        let mut binding = b.clone();
        binding.resize(schema.var_names.len().max(schema.params.len()), 0);
        let pre = final_ctx.simplify(&schema.pre, &mut binding);
        if matches!(pre, GCond::False) {
            continue;
        }
        let disjuncts = dnf(&pre, &atom_index).ok_or_else(|| GroundError::TooDisjunctive {
            what: "precondition",
            name: schema.name.clone(),
            limit: DNF_LIMIT,
        })?;
        if disjuncts.is_empty() {
            continue;
        }
        let mut eo = EffOut { add: vec![], del: vec![], cond: vec![], sense: vec![], cost: 0 };
        final_ctx.ground_effects(&schema.eff, &mut binding, &GCond::True, &atom_index, &mut eo, &schema.name)?;
        add_exclusive_effects(task, &atom_index, &mut eo);
        eo.add.sort_unstable();
        eo.add.dedup();
        eo.del.sort_unstable();
        eo.del.dedup();
        for conj in disjuncts {
            let mut pre_pos = Vec::new();
            let mut pre_neg = Vec::new();
            for (a, p) in conj {
                if p { pre_pos.push(a) } else { pre_neg.push(a) }
            }
            if is_rule {
                let mut base =
                    CondEff { pos: pre_pos.clone(), neg: pre_neg.clone(), add: eo.add.clone(), del: eo.del.clone() };
                if !base.add.is_empty() || !base.del.is_empty() {
                    rules.push(std::mem::take(&mut base));
                }
                for ce in &eo.cond {
                    let mut c = ce.clone();
                    c.pos.extend(&pre_pos);
                    c.neg.extend(&pre_neg);
                    rules.push(c);
                }
            } else {
                ops.push(GOp {
                    schema: si as u32,
                    args: b[..schema.params.len()].to_vec(),
                    pre_pos,
                    pre_neg,
                    add: eo.add.clone(),
                    del: eo.del.clone(),
                    cond: eo.cond.clone(),
                    sense: eo.sense.clone(),
                    cost: if task.use_costs { eo.cost } else { 1 },
                });
            }
        }
    }

    let mut init = vec![0u64; words];
    for a in &task.init {
        if let Some(&id) = atom_index.get(a) {
            init[id as usize / 64] |= 1 << (id % 64);
        }
    }
    // Exclusive-set closure on the initial state.
    for group in &task.exclusive {
        if let Some((p, _)) =
            group.iter().find(|(p, _)| atom_index.get(p).is_some_and(|&i| init[i as usize / 64] >> (i % 64) & 1 == 1))
        {
            for (q, n) in group {
                if q != p {
                    if let Some(&i) = atom_index.get(q) {
                        init[i as usize / 64] &= !(1 << (i % 64));
                    }
                    if let Some(&i) = n.as_ref().and_then(|n| atom_index.get(n)) {
                        init[i as usize / 64] |= 1 << (i % 64);
                    }
                }
            }
        }
    }

    let mut gt = GroundTask {
        atoms,
        atom_index,
        has_sensing: ops.iter().any(|o| !o.sense.is_empty()),
        unit_cost: ops.iter().all(|o| o.cost == 1),
        ops,
        rules,
        init,
        words,
        goal_pos: vec![],
        goal_neg: vec![],
        goal_unreachable: false,
    };
    let mut binding = vec![0; task.goal_vars];
    let goal = final_ctx.simplify(&task.goal, &mut binding);
    let goal_dnf = dnf(&goal, &gt.atom_index).ok_or_else(|| GroundError::TooDisjunctive {
        what: "goal",
        name: "the task".into(),
        limit: DNF_LIMIT,
    })?;
    match goal_dnf.len() {
        0 => gt.goal_unreachable = true,
        1 => {
            for &(a, p) in &goal_dnf[0] {
                if p { gt.goal_pos.push(a) } else { gt.goal_neg.push(a) }
            }
        }
        _ => {
            // Disjunctive goal: an artificial atom reached by zero-cost operators.
            let id = gt.atoms.len() as u32;
            gt.atoms.push(GAtom { pred: PredId::MAX, args: vec![] });
            gt.words = gt.atoms.len().div_ceil(64).max(1);
            gt.init.resize(gt.words, 0);
            for conj in goal_dnf {
                let (pos, neg): (Vec<GLit>, Vec<GLit>) = conj.into_iter().partition(|l| l.1);
                gt.ops.push(GOp {
                    schema: u32::MAX,
                    args: vec![],
                    pre_pos: pos.into_iter().map(|l| l.0).collect(),
                    pre_neg: neg.into_iter().map(|l| l.0).collect(),
                    add: vec![id],
                    del: vec![],
                    cond: vec![],
                    sense: vec![],
                    cost: 0,
                });
            }
            gt.goal_pos.push(id);
            gt.unit_cost = false;
        }
    }
    Ok(gt)
}

fn add_exclusive_effects(task: &Task, index: &HashMap<GAtom, u32>, eo: &mut EffOut) {
    if task.exclusive.is_empty() {
        return;
    }
    let atom_of: HashMap<u32, &GAtom> = index.iter().map(|(a, &i)| (i, a)).collect();
    let implied = |id: u32, add: &mut Vec<u32>, del: &mut Vec<u32>| {
        let Some(a) = atom_of.get(&id) else { return };
        for group in &task.exclusive {
            if group.iter().any(|(p, _)| p == *a) {
                for (q, n) in group {
                    if q != *a {
                        if let Some(&qi) = index.get(q) {
                            del.push(qi);
                        }
                        if let Some(&ni) = n.as_ref().and_then(|n| index.get(n)) {
                            add.push(ni);
                        }
                    }
                }
            }
        }
    };
    let (mut add, mut del) = (Vec::new(), Vec::new());
    for &a in &eo.add.clone() {
        implied(a, &mut add, &mut del);
    }
    eo.add.extend(add);
    eo.del.extend(del);
    for ce in &mut eo.cond {
        let (mut add, mut del) = (Vec::new(), Vec::new());
        for &a in &ce.add {
            implied(a, &mut add, &mut del);
        }
        ce.add.extend(add);
        ce.del.extend(del);
    }
}

/// h^2 reachability (pairs of atoms, Haslum & Geffner): proves more goals
/// unreachable than the relaxed (h^1) reachability of grounding, because it
/// respects delete effects for pairs. Operators whose preconditions contain an
/// unreachable pair are removed; an unreachable goal pair marks the task
/// unsolvable. Skipped (returns `false`) for tasks with conditional effects,
/// sensing or update rules, and abandoned when `max_work` is exceeded; negative
/// preconditions are ignored (a sound relaxation).
pub(crate) fn h2_prune(gt: &mut GroundTask, max_work: u64) -> bool {
    if !gt.rules.is_empty() || gt.ops.iter().any(|o| !o.cond.is_empty() || !o.sense.is_empty()) {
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
