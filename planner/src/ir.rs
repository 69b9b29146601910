//! The lifted task both front ends (PKS, PDDL) compile to, and a direct
//! (ungrounded) evaluator used by the plan validator.
//!
//! PKS knowledge is flattened into ordinary atoms: for a PKS predicate `p` the
//! task has `p` ("K(p) holds", Kf positive), `!p` ("K(!p)", Kf negative, absent
//! under LCW), `kw:p` (in Kw); a function `f` becomes the atom `f(args, value)`,
//! and `kv:f` marks Kv. Everything downstream (grounding, search, validation)
//! only sees atoms, which keeps the search state a plain bitset.

use crate::hash::{Map, Set};

/// Predicate index.
pub(crate) type PredId = u32;
/// Object (constant) index.
pub(crate) type ObjId = u32;
/// Type index.
pub(crate) type TypeId = u32;

/// A term of a lifted atom: a variable slot of the schema, or an object.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub(crate) enum LTerm {
    Var(u32),
    Obj(ObjId),
}

/// A lifted atom.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub(crate) struct LAtom {
    pub pred: PredId,
    pub args: Vec<LTerm>,
}

/// A ground atom.
#[derive(Debug, Clone, Default, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub(crate) struct GAtom {
    pub pred: PredId,
    pub args: Vec<ObjId>,
}

/// A condition in negation normal form.
#[derive(Debug, Clone)]
pub(crate) enum Cond {
    True,
    False,
    /// Atom with polarity (`false`: the atom must not hold).
    Lit(LAtom, bool),
    /// Equality of two terms with polarity.
    Eq(LTerm, LTerm, bool),
    And(Vec<Cond>),
    Or(Vec<Cond>),
    Exists(Vec<(u32, TypeId)>, Box<Cond>),
    Forall(Vec<(u32, TypeId)>, Box<Cond>),
}

/// A lifted effect.
#[derive(Debug, Clone)]
pub(crate) enum LEff {
    Add(LAtom),
    Del(LAtom),
    When(Cond, Vec<LEff>),
    Forall(Vec<(u32, TypeId)>, Vec<LEff>),
    /// Sensing: the positive atom and, unless the predicate is closed-world, its
    /// negative twin. The outcome is unknown at plan time.
    Sense(LAtom, Option<LAtom>),
    /// Sensing a function's value (`add(Kv, f)`): the function's atom
    /// predicate and its arguments without the value; one outcome per object.
    SenseValue(PredId, Vec<LTerm>),
    Cost(CostExpr),
}

/// An action cost term (`increase (total-cost) …`).
#[derive(Debug, Clone)]
pub(crate) enum CostExpr {
    Const(i64),
    Fluent(String, Vec<LTerm>),
}

/// How an atom of a predicate is printed (and what it means).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum PredKind {
    /// A PDDL predicate.
    Plain,
    /// PKS `K(p)`.
    PksPos,
    /// PKS `K(!p)`.
    PksNeg,
    /// PKS `Kw(p)`.
    PksKw,
    /// PKS function value `f(args) = last arg`.
    PksFn,
    /// PKS `Kv(f)`.
    PksKv,
    /// Type membership (static).
    Type,
}

#[derive(Debug, Clone)]
pub(crate) struct PredInfo {
    /// Base name (without PKS decoration).
    pub name: String,
    #[allow(dead_code)] // kept for diagnostics and debugging output
    pub arity: usize,
    pub kind: PredKind,
}

#[derive(Debug, Clone)]
pub(crate) struct TypeInfo {
    pub name: String,
    /// Objects of this type, including those of its subtypes.
    pub objects: Vec<ObjId>,
    /// Membership predicate.
    pub pred: PredId,
}

#[derive(Debug, Clone)]
pub(crate) struct Schema {
    pub name: String,
    /// Parameters occupy variable slots `0..params.len()`.
    pub params: Vec<(String, TypeId)>,
    /// Names of all variable slots (parameters then quantified variables).
    pub var_names: Vec<String>,
    pub pre: Cond,
    pub eff: Vec<LEff>,
}

/// Whether messages and plans print in PDDL or PKS style.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Dialect {
    Pddl,
    Pks,
}

#[derive(Debug, Clone)]
pub(crate) struct Task {
    pub dialect: Dialect,
    pub preds: Vec<PredInfo>,
    pub pred_index: Map<String, PredId>,
    pub objects: Vec<String>,
    pub object_index: Map<String, ObjId>,
    pub types: Vec<TypeInfo>,
    pub schemas: Vec<Schema>,
    /// Domain update rules: applied after every action until nothing changes.
    pub rules: Vec<Schema>,
    pub init: Vec<GAtom>,
    pub numeric: Map<(String, Vec<ObjId>), i64>,
    pub goal: Cond,
    pub goal_vars: usize,
    /// Exclusive sets (Kx): (positive atom, negative twin if not closed-world).
    pub exclusive: Vec<Vec<(GAtom, Option<GAtom>)>>,
    /// Action costs are taken from `Cost` effects (otherwise unit cost).
    pub use_costs: bool,
    /// The values each sensed function (`LEff::SenseValue`) can take, sorted:
    /// filled by [`crate::ground::value_domains`] once the task is complete.
    pub value_domains: Map<PredId, Vec<ObjId>>,
}

impl Task {
    pub fn new(dialect: Dialect) -> Self {
        Task {
            dialect,
            preds: Vec::new(),
            pred_index: Map::default(),
            objects: Vec::new(),
            object_index: Map::default(),
            types: Vec::new(),
            schemas: Vec::new(),
            rules: Vec::new(),
            init: Vec::new(),
            numeric: Map::default(),
            goal: Cond::True,
            goal_vars: 0,
            exclusive: Vec::new(),
            use_costs: false,
            value_domains: Map::default(),
        }
    }

    /// Interns a predicate under a unique key.
    pub fn pred(&mut self, key: &str, name: &str, arity: usize, kind: PredKind) -> PredId {
        if let Some(&p) = self.pred_index.get(key) {
            return p;
        }
        let id = self.preds.len() as PredId;
        self.preds.push(PredInfo { name: name.to_string(), arity, kind });
        self.pred_index.insert(key.to_string(), id);
        id
    }

    pub fn object(&mut self, name: &str) -> ObjId {
        if let Some(&o) = self.object_index.get(name) {
            return o;
        }
        let id = self.objects.len() as ObjId;
        self.objects.push(name.to_string());
        self.object_index.insert(name.to_string(), id);
        id
    }

    pub fn add_type(&mut self, name: &str, objects: Vec<ObjId>) -> TypeId {
        let pred = self.pred(&format!("type:{name}"), name, 1, PredKind::Type);
        self.types.push(TypeInfo { name: name.to_string(), objects, pred });
        (self.types.len() - 1) as TypeId
    }

    /// Renders a ground atom with a polarity in the task's dialect.
    pub fn render(&self, pred: PredId, args: &[ObjId], positive: bool) -> String {
        let info = &self.preds[pred as usize];
        let names: Vec<&str> = args.iter().map(|&a| self.objects[a as usize].as_str()).collect();
        let pks_args = |n: &[&str]| if n.is_empty() { String::new() } else { format!("({})", n.join(", ")) };
        match (self.dialect, info.kind) {
            (_, PredKind::Type) => {
                format!("{}{} is a {}", if positive { "" } else { "not: " }, names.join(" "), info.name)
            }
            (Dialect::Pddl, _) => {
                let a = if names.is_empty() {
                    format!("({})", info.name)
                } else {
                    format!("({} {})", info.name, names.join(" "))
                };
                if positive { a } else { format!("(not {a})") }
            }
            (Dialect::Pks, kind) => {
                let neg = if positive { "" } else { "!" };
                match kind {
                    PredKind::PksPos | PredKind::Plain => format!("{neg}K({}{})", info.name, pks_args(&names)),
                    PredKind::PksNeg => format!("{neg}K(!{}{})", info.name, pks_args(&names)),
                    PredKind::PksKw => format!("{neg}Kw({}{}) (from Kw)", info.name, pks_args(&names)),
                    PredKind::PksKv => format!("{neg}Kv({}{}) (from Kv)", info.name, pks_args(&names)),
                    PredKind::PksFn => {
                        let (value, fargs) = names.split_last().map(|(v, r)| (*v, r)).unwrap_or(("?", &[]));
                        format!("{neg}K({}{} = {value})", info.name, pks_args(fargs))
                    }
                    PredKind::Type => unreachable!("handled above"),
                }
            }
        }
    }

    pub fn render_schema_call(&self, schema: &Schema, args: &[ObjId]) -> String {
        let names: Vec<&str> = args.iter().map(|&a| self.objects[a as usize].as_str()).collect();
        match self.dialect {
            Dialect::Pddl => format!("({} {})", schema.name, names.join(" ")).replace(" )", ")"),
            Dialect::Pks => format!("{}({})", schema.name, names.join(", ")),
        }
    }

    pub fn type_objects(&self, t: TypeId) -> &[ObjId] {
        &self.types[t as usize].objects
    }
}

/// Resolves a term under a (possibly partial) binding.
#[inline]
pub(crate) fn resolve(t: LTerm, binding: &[ObjId]) -> ObjId {
    match t {
        LTerm::Obj(o) => o,
        LTerm::Var(v) => binding[v as usize],
    }
}

/// The atoms `f(args, v)` of a sensed function value, one per value `v` of
/// its domain.
pub(crate) fn value_atoms(domain: &[ObjId], pred: PredId, args: &[LTerm], binding: &[ObjId]) -> Vec<GAtom> {
    let args: Vec<ObjId> = args.iter().map(|&t| resolve(t, binding)).collect();
    domain.iter().map(|&v| GAtom { pred, args: args.iter().copied().chain([v]).collect() }).collect()
}

pub(crate) fn ground_atom(a: &LAtom, binding: &[ObjId]) -> GAtom {
    GAtom { pred: a.pred, args: a.args.iter().map(|&t| resolve(t, binding)).collect() }
}

/// A set-of-atoms state for direct (ungrounded) evaluation.
pub(crate) type AtomSet = Set<GAtom>;

/// Enumerates every assignment of `vars` (over their types) and calls `f`; stops
/// early when `f` returns `true`, and returns whether it did.
pub(crate) fn any_assignment(
    task: &Task,
    vars: &[(u32, TypeId)],
    binding: &mut Vec<ObjId>,
    f: &mut dyn FnMut(&mut Vec<ObjId>) -> bool,
) -> bool {
    match vars.split_first() {
        None => f(binding),
        Some((&(v, t), rest)) => {
            for &o in task.type_objects(t) {
                if binding.len() <= v as usize {
                    binding.resize(v as usize + 1, 0);
                }
                binding[v as usize] = o;
                if any_assignment(task, rest, binding, f) {
                    return true;
                }
            }
            false
        }
    }
}

/// Whether `c` holds in `state` (static type atoms are answered from the types).
pub(crate) fn holds(task: &Task, c: &Cond, binding: &mut Vec<ObjId>, state: &AtomSet) -> bool {
    first_failure(task, c, binding, state).is_none()
}

/// `None` when the condition holds; otherwise a readable description of the
/// first literal (or disjunction) that fails.
pub(crate) fn first_failure(task: &Task, c: &Cond, binding: &mut Vec<ObjId>, state: &AtomSet) -> Option<String> {
    match c {
        Cond::True => None,
        Cond::False => Some("false".into()),
        Cond::Lit(a, positive) => {
            let g = ground_atom(a, binding);
            let present = atom_true(task, &g, state);
            if present == *positive { None } else { Some(task.render(g.pred, &g.args, *positive)) }
        }
        Cond::Eq(a, b, positive) => {
            let (x, y) = (resolve(*a, binding), resolve(*b, binding));
            if (x == y) == *positive {
                None
            } else {
                let (xn, yn) = (&task.objects[x as usize], &task.objects[y as usize]);
                Some(match (task.dialect, positive) {
                    (Dialect::Pddl, true) => format!("(= {xn} {yn})"),
                    (Dialect::Pddl, false) => format!("(not (= {xn} {yn}))"),
                    (Dialect::Pks, true) => format!("K({xn} = {yn})"),
                    (Dialect::Pks, false) => format!("K({xn} != {yn})"),
                })
            }
        }
        Cond::And(items) => items.iter().find_map(|i| first_failure(task, i, binding, state)),
        Cond::Or(items) => {
            let mut fails = Vec::new();
            for i in items {
                match first_failure(task, i, binding, state) {
                    None => return None,
                    Some(f) => fails.push(f),
                }
            }
            Some(format!("none of: {}", fails.join(" | ")))
        }
        Cond::Exists(vars, body) => {
            let found = any_assignment(task, vars, binding, &mut |b| holds(task, body, b, state));
            if found { None } else { Some("an existential condition (no witness)".into()) }
        }
        Cond::Forall(vars, body) => {
            let mut failure = None;
            any_assignment(task, vars, binding, &mut |b| {
                failure = first_failure(task, body, b, state);
                failure.is_some()
            });
            failure.map(|f| format!("{f} (in a universal condition)"))
        }
    }
}

fn atom_true(task: &Task, g: &GAtom, state: &AtomSet) -> bool {
    if task.preds[g.pred as usize].kind == PredKind::Type {
        return task.types.iter().any(|t| t.pred == g.pred && t.objects.contains(&g.args[0]));
    }
    state.contains(g)
}

/// The changes an action (or rule) makes, collected in the state before it.
#[derive(Debug, Default)]
pub(crate) struct Delta {
    pub adds: Vec<GAtom>,
    pub dels: Vec<GAtom>,
    pub senses: Vec<(GAtom, Option<GAtom>)>,
    /// Sensed function values: the atom for each possible value.
    pub sense_values: Vec<Vec<GAtom>>,
    pub cost: i64,
}

pub(crate) fn collect_effects(task: &Task, effs: &[LEff], binding: &mut Vec<ObjId>, state: &AtomSet, out: &mut Delta) {
    for e in effs {
        match e {
            LEff::Add(a) => out.adds.push(ground_atom(a, binding)),
            LEff::Del(a) => out.dels.push(ground_atom(a, binding)),
            LEff::When(c, inner) => {
                if holds(task, c, binding, state) {
                    collect_effects(task, inner, binding, state, out);
                }
            }
            LEff::Forall(vars, inner) => {
                any_assignment(task, vars, binding, &mut |b| {
                    collect_effects(task, inner, b, state, out);
                    false
                });
            }
            LEff::Sense(p, n) => {
                out.senses.push((ground_atom(p, binding), n.as_ref().map(|n| ground_atom(n, binding))))
            }
            LEff::SenseValue(pred, args) => {
                let domain = task.value_domains.get(pred).map_or(&[][..], Vec::as_slice);
                out.sense_values.push(value_atoms(domain, *pred, args, binding))
            }
            LEff::Cost(c) => {
                out.cost += match c {
                    CostExpr::Const(k) => *k,
                    CostExpr::Fluent(name, args) => {
                        let key = (name.clone(), args.iter().map(|&t| resolve(t, binding)).collect());
                        task.numeric.get(&key).copied().unwrap_or(0)
                    }
                }
            }
        }
    }
}

/// Applies a delta: deletes first, then adds (an atom both added and deleted
/// stays true, as in PDDL), then the exclusive-set closure.
pub(crate) fn apply_delta(task: &Task, state: &mut AtomSet, delta: &Delta) {
    for d in &delta.dels {
        state.remove(d);
    }
    for a in &delta.adds {
        state.insert(a.clone());
        for group in &task.exclusive {
            if group.iter().any(|(p, _)| p == a) {
                for (p, n) in group {
                    if p != a {
                        state.remove(p);
                        if let Some(n) = n {
                            state.insert(n.clone());
                        }
                    }
                }
            }
        }
    }
}

/// Runs the update rules to a fixpoint (bounded).
pub(crate) fn apply_rules(task: &Task, state: &mut AtomSet) {
    for _round in 0..64 {
        let mut changed = false;
        for rule in &task.rules {
            let mut deltas = Vec::new();
            let vars: Vec<(u32, TypeId)> = rule.params.iter().enumerate().map(|(i, (_, t))| (i as u32, *t)).collect();
            let mut binding = vec![0; rule.var_names.len()];
            any_assignment(task, &vars, &mut binding, &mut |b| {
                if holds(task, &rule.pre, b, state) {
                    let mut d = Delta::default();
                    collect_effects(task, &rule.eff, b, state, &mut d);
                    deltas.push(d);
                }
                false
            });
            for d in deltas {
                let before = state.len();
                let snapshot_has: Vec<bool> = d.adds.iter().map(|a| state.contains(a)).collect();
                let dels_present: Vec<bool> = d.dels.iter().map(|a| state.contains(a)).collect();
                apply_delta(task, state, &d);
                if state.len() != before
                    || snapshot_has.iter().any(|h| !h)
                    || dels_present.iter().zip(&d.dels).any(|(p, a)| *p && !state.contains(a))
                {
                    changed = true;
                }
            }
        }
        if !changed {
            break;
        }
    }
}
