//! Grounding: from the lifted [`Task`] to a [`GroundTask`] over interned atom ids.
//!
//! Actions are instantiated by a semi-naive relaxed-reachability fixpoint (like
//! Fast Downward's translator): an action is instantiated only once every
//! positive top-level precondition atom is reachable, found by joining against
//! the atoms reached so far. Static atoms (never changed by any effect) are
//! evaluated away; unreachable atoms make positive literals false. When the goal
//! mentions an unreachable atom, the task is proved unsolvable before search.
//!
//! Phases: which predicates are fluent (`fluent_predicates`), the reachability
//! fixpoint (`reach`), interning the reached fluent atoms, grounding operators
//! and rules (`instantiate`, using `cond` for conditions and effects), the
//! initial bitset state and the goal. `h2` prunes the result further.

mod cond;
mod h2;
mod instantiate;
mod reach;

pub(crate) use h2::h2_prune;

use crate::hash::{Map, Set};
use crate::ir::{GAtom, LEff, ObjId, PredId, PredKind, Task};
use cond::{Ctx, dnf};
use reach::{Reach, schema_infos};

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
    /// Sensed function values: the atom of each reachable value.
    pub sense_values: Vec<Vec<u32>>,
    pub cost: i64,
}

impl GOp {
    /// Whether the operator senses anything (a fact or a function's value).
    pub fn senses(&self) -> bool {
        !self.sense.is_empty() || !self.sense_values.is_empty()
    }
}

/// The grounded task the search works on.
#[derive(Debug, Clone)]
pub(crate) struct GroundTask {
    pub atoms: Vec<GAtom>,
    pub atom_index: Map<GAtom, u32>,
    pub ops: Vec<GOp>,
    pub rules: Vec<CondEff>,
    pub init: Vec<u64>,
    pub words: usize,
    pub goal_pos: Vec<u32>,
    pub goal_neg: Vec<u32>,
    /// The goal needs an atom no action can reach: unsolvable.
    pub goal_unreachable: bool,
    pub has_sensing: bool,
    /// Facts known at execution but not at plan time (initial `Kw` facts whose
    /// value is unknown and that a precondition or the goal asks about), as
    /// sensed facts: the plan branches on them before its first step.
    pub init_senses: Vec<(u32, Option<u32>)>,
    pub unit_cost: bool,
    /// Step costs are `STEP_COST + penalty` ([`crate::pks::plan_with_penalties`]
    /// with some penalty non-zero): satisficing search then uses the costs in
    /// its heuristic and AND-OR search tries cheaper steps first.
    pub penalised: bool,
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
    /// The time limit ran out while grounding (the planner reports it as
    /// [`crate::Limit::Time`]).
    #[error("the time limit ran out while grounding")]
    TimeLimit,
}

/// Instantiations (or reached atoms) between two looks at the clock.
pub(super) const DEADLINE_EVERY: usize = 256;

const DNF_LIMIT: usize = 256;
const OP_LIMIT: usize = 5_000_000;

/// Grounds a lifted task.
#[cfg(test)]
pub(crate) fn ground(task: &Task) -> Result<GroundTask, GroundError> {
    ground_until(task, None)
}

/// Grounds a lifted task; gives up with [`GroundError::TimeLimit`] at `deadline`.
pub(crate) fn ground_until(task: &Task, deadline: Option<std::time::Instant>) -> Result<GroundTask, GroundError> {
    let mut fluent = fluent_predicates(task);
    let known_whether = initial_kw(task);
    for (p, n) in &known_whether {
        fluent[p.pred as usize] = true;
        if let Some(n) = n {
            fluent[n.pred as usize] = true;
        }
    }
    let init_atoms = initial_atoms(task);
    let init_static: Set<GAtom> = init_atoms.iter().filter(|a| !fluent[a.pred as usize]).cloned().collect();
    let ctx = Ctx { task, fluent, init_static, reached: None, deadline, scratch: Default::default() };
    let infos = schema_infos(task);
    // Either value of a fact known whether may hold once the plan branches on it.
    let reach_from = init_atoms
        .into_iter()
        .chain(known_whether.iter().flat_map(|(p, n)| [Some(p.clone()), n.clone()]).flatten())
        .collect();
    let (reached, inst_order) = Reach::new(&ctx, &infos).run(reach_from)?;

    // Intern reachable fluent atoms.
    let mut atoms: Vec<GAtom> = reached.iter().filter(|a| ctx.fluent[a.pred as usize]).cloned().collect();
    atoms.sort();
    let atom_index: Map<GAtom, u32> = atoms.iter().enumerate().map(|(i, a)| (a.clone(), i as u32)).collect();
    let words = atoms.len().div_ceil(64).max(1);
    let final_ctx = Ctx { reached: Some(&reached), ..ctx };

    let (mut ops, rules) = final_ctx.instantiate(inst_order, &atom_index)?;
    let init = initial_state(task, &atom_index, words);
    drop_sensing_of_known_facts(&mut ops, &rules, &init);
    let mut gt = GroundTask {
        atoms,
        atom_index,
        has_sensing: ops.iter().any(GOp::senses),
        init_senses: vec![],
        unit_cost: ops.iter().all(|o| o.cost == 1),
        penalised: false,
        ops,
        rules,
        init,
        words,
        goal_pos: vec![],
        goal_neg: vec![],
        goal_unreachable: false,
    };
    final_ctx.set_goal(&mut gt)?;
    gt.init_senses = initial_senses(&gt, &known_whether);
    gt.has_sensing |= !gt.init_senses.is_empty();
    Ok(gt)
}

/// Sensing a fact that no reachable state leaves unknown tells nothing: it is
/// known (true or false) at the start, and every effect that deletes one side
/// (`K(p)` or `K(!p)`) adds the other, as `add(Kf, p)` and `add(Kf, !p)` do and
/// `del(Kf, p)` does not. Such facts are taken out of the operators' sensed
/// facts, so that a domain with a sensing action plans a task in which it never
/// needs it with the linear searches (A*, GBFS) instead of AND-OR search. A fact
/// with no negative twin (`K(!p)` appears nowhere) can always be unknown.
fn drop_sensing_of_known_facts(ops: &mut [GOp], rules: &[CondEff], init: &[u64]) {
    let holds = |a: u32| holds(init, a);
    let sensed: Vec<(u32, u32)> = ops.iter().flat_map(|o| o.sense.iter().filter_map(|&(p, n)| Some((p, n?)))).collect();
    if sensed.is_empty() {
        return;
    }
    // Whether an effect (its adds and deletes) can leave the pair (p, n) unknown.
    let forgets = |add: &[u32], del: &[u32], p: u32, n: u32| {
        (del.contains(&p) && !add.contains(&n)) || (del.contains(&n) && !add.contains(&p))
    };
    let always_known = |&(p, n): &(u32, u32)| {
        (holds(p) || holds(n))
            && ops.iter().all(|o| {
                !forgets(&o.add, &o.del, p, n)
                    && o.cond.iter().all(|c| {
                        let add: Vec<u32> = o.add.iter().chain(&c.add).copied().collect();
                        !forgets(&add, &c.del, p, n)
                    })
            })
            && rules.iter().all(|r| !forgets(&r.add, &r.del, p, n))
    };
    let known: Vec<(u32, u32)> = sensed.iter().filter(|pair| always_known(pair)).copied().collect();
    if known.is_empty() {
        return;
    }
    for op in ops {
        op.sense.retain(|&(p, n)| !n.is_some_and(|n| known.contains(&(p, n))));
    }
}

/// The values each sensed function can take, from the task's constants: every
/// value an action or the initial state can give the function (for any
/// arguments), found by relaxed reachability with sensed values left out,
/// and every constant a condition or the goal compares it with. A sensing
/// step's plan branches over exactly these. Empty if nothing senses a value.
pub(crate) fn value_domains(task: &Task) -> Result<Map<PredId, Vec<ObjId>>, GroundError> {
    fn sensed(effs: &[LEff], out: &mut Set<PredId>) {
        for e in effs {
            match e {
                LEff::SenseValue(pred, _) => {
                    out.insert(*pred);
                }
                LEff::When(_, inner) | LEff::Forall(_, inner) => sensed(inner, out),
                _ => {}
            }
        }
    }
    fn compared(c: &crate::ir::Cond, preds: &Set<PredId>, out: &mut Map<PredId, Vec<ObjId>>) {
        use crate::ir::{Cond, LTerm};
        match c {
            Cond::Lit(a, _) if preds.contains(&a.pred) => {
                if let Some(&LTerm::Obj(v)) = a.args.last() {
                    out.entry(a.pred).or_default().push(v);
                }
            }
            Cond::And(items) | Cond::Or(items) => items.iter().for_each(|i| compared(i, preds, out)),
            Cond::Exists(_, inner) | Cond::Forall(_, inner) => compared(inner, preds, out),
            _ => {}
        }
    }
    fn conditions<'a>(effs: &'a [LEff], out: &mut Vec<&'a crate::ir::Cond>) {
        for e in effs {
            match e {
                LEff::When(c, inner) => {
                    out.push(c);
                    conditions(inner, out);
                }
                LEff::Forall(_, inner) => conditions(inner, out),
                _ => {}
            }
        }
    }
    let mut preds = Set::default();
    for s in task.schemas.iter().chain(&task.rules) {
        sensed(&s.eff, &mut preds);
    }
    let mut domains: Map<PredId, Vec<ObjId>> = Map::default();
    if preds.is_empty() {
        return Ok(domains);
    }
    let mut conds = vec![&task.goal];
    for s in task.schemas.iter().chain(&task.rules) {
        conds.push(&s.pre);
        conditions(&s.eff, &mut conds);
    }
    for c in conds {
        compared(c, &preds, &mut domains);
    }
    // With `task.value_domains` still empty, sensing adds nothing here.
    let fluent = fluent_predicates(task);
    let init_atoms = initial_atoms(task);
    let init_static: Set<GAtom> = init_atoms.iter().filter(|a| !fluent[a.pred as usize]).cloned().collect();
    let ctx = Ctx { task, fluent, init_static, reached: None, deadline: None, scratch: Default::default() };
    let infos = schema_infos(task);
    let (reached, _) = Reach::new(&ctx, &infos).run(init_atoms)?;
    for a in reached.iter().filter(|a| preds.contains(&a.pred)) {
        if let Some(&v) = a.args.last() {
            domains.entry(a.pred).or_default().push(v);
        }
    }
    for values in domains.values_mut() {
        values.sort_unstable();
        values.dedup();
    }
    Ok(domains)
}

/// Whether atom `a` is set in the bitset state `s`.
fn holds(s: &[u64], a: u32) -> bool {
    s[a as usize / 64] >> (a % 64) & 1 == 1
}

/// At most this many initial `Kw` facts are branched on (the first, in atom
/// order); the plan treats any others as unknown, which is sound but may find
/// no plan where one exists.
pub(crate) const MAX_INITIAL_BRANCHES: usize = 6;

/// Every initial `Kw(p)` as the pair of atoms `K(p)` and `K(!p)` (none for a
/// closed-world predicate).
fn initial_kw(task: &Task) -> Vec<(GAtom, Option<GAtom>)> {
    let twin = |kw: PredId, kind: PredKind| {
        let info = &task.preds[kw as usize];
        task.preds
            .iter()
            .position(|p| p.kind == kind && p.name == info.name && p.arity == info.arity)
            .map(|i| i as PredId)
    };
    task.init
        .iter()
        .filter(|a| task.preds[a.pred as usize].kind == PredKind::PksKw)
        .filter_map(|a| {
            let pos = twin(a.pred, PredKind::PksPos)?;
            let neg = twin(a.pred, PredKind::PksNeg);
            Some((GAtom { pred: pos, args: a.args.clone() }, neg.map(|n| GAtom { pred: n, args: a.args.clone() })))
        })
        .collect()
}

/// The initial `Kw` facts the plan can branch on: value unknown in the initial
/// state, and asked about by a precondition, an effect's condition, an update
/// rule or the goal (a fact nothing asks about cannot change the plan).
fn initial_senses(gt: &GroundTask, known_whether: &[(GAtom, Option<GAtom>)]) -> Vec<(u32, Option<u32>)> {
    let mut asked = vec![false; gt.atoms.len()];
    let conds = gt.ops.iter().flat_map(|o| &o.cond).chain(&gt.rules);
    let pres = gt.ops.iter().flat_map(|o| o.pre_pos.iter().chain(&o.pre_neg));
    for &a in pres.chain(conds.flat_map(|c| c.pos.iter().chain(&c.neg))).chain(&gt.goal_pos).chain(&gt.goal_neg) {
        asked[a as usize] = true;
    }
    let holds = |a: u32| holds(&gt.init, a);
    let mut senses: Vec<(u32, Option<u32>)> = known_whether
        .iter()
        .filter_map(|(p, n)| {
            let p = *gt.atom_index.get(p)?;
            let n = n.as_ref().and_then(|n| gt.atom_index.get(n).copied());
            let unknown = !holds(p) && !n.is_some_and(holds);
            (unknown && (asked[p as usize] || n.is_some_and(|n| asked[n as usize]))).then_some((p, n))
        })
        .collect();
    senses.sort_unstable();
    senses.dedup();
    senses.truncate(MAX_INITIAL_BRANCHES);
    senses
}

/// Predicates some effect (or an exclusive set) can change; all others are
/// static and evaluated away during grounding.
fn fluent_predicates(task: &Task) -> Vec<bool> {
    let mut fluent = vec![false; task.preds.len()];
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
    fluent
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
            LEff::SenseValue(pred, _) => fluent[*pred as usize] = true,
            LEff::When(_, inner) | LEff::Forall(_, inner) => collect_fluent(inner, fluent),
            LEff::Cost(_) => {}
        }
    }
}

/// The initial atoms plus one type atom per object and type.
fn initial_atoms(task: &Task) -> Vec<GAtom> {
    let mut init_atoms: Vec<GAtom> = task.init.clone();
    for t in &task.types {
        for &o in &t.objects {
            init_atoms.push(GAtom { pred: t.pred, args: vec![o] });
        }
    }
    init_atoms
}

/// The initial bitset state, closed under the exclusive sets.
fn initial_state(task: &Task, atom_index: &Map<GAtom, u32>, words: usize) -> Vec<u64> {
    let mut init = vec![0u64; words];
    for a in &task.init {
        if let Some(&id) = atom_index.get(a) {
            init[id as usize / 64] |= 1 << (id % 64);
        }
    }
    // Exclusive-set closure on the initial state.
    for group in &task.exclusive {
        if let Some((p, _)) = group.iter().find(|(p, _)| atom_index.get(p).is_some_and(|&i| holds(&init, i))) {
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
    init
}

impl Ctx<'_> {
    /// Grounds the goal into `gt`: a conjunction becomes `goal_pos`/`goal_neg`,
    /// an unsatisfiable goal sets `goal_unreachable`, and a disjunctive goal
    /// becomes an artificial atom reached by one zero-cost operator per disjunct.
    fn set_goal(&self, gt: &mut GroundTask) -> Result<(), GroundError> {
        let mut binding = vec![0; self.task.goal_vars];
        let goal = self.simplify(&self.task.goal, &mut binding);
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
                        sense_values: vec![],
                        cost: 0,
                    });
                }
                gt.goal_pos.push(id);
                gt.unit_cost = false;
            }
        }
        Ok(())
    }
}
