//! Compiles a PKS domain, knowledge state and goal into the lifted [`Task`].
//!
//! Knowledge operators become conditions on atoms (see [`crate::ir`]):
//! `K(p)` → `p`; `K(!p)` → `!p` (or "not `p`" under LCW); `!K(p)` → not `p`;
//! `Kw(p)` → `p ∨ !p ∨ kw:p`; `K(f = c)` → `f(c)`; `Kv(f)` → `kv:f ∨ ∃c f(c)`.
//! `add(Kf, p)` adds `p` and deletes `!p` and `kw:p`; `add(Kf, f = c)` also
//! deletes every other value; `add(Kw, p)` is a sensing effect (two outcomes);
//! `add(Kv, f)` adds `kv:f` and senses the value (one outcome per value of the
//! function's domain, [`crate::ground::value_domains`]).

use super::ast::{Atom, Db, Effect, EffectLit, Formula, Lit, Term};
use super::domain::Domain;
use super::state::KnowledgeState;
use crate::hash::Map;
use crate::ir::{Cond, Dialect, GAtom, LAtom, LEff, LTerm, ObjId, PredId, PredKind, Schema, Task};
use std::collections::BTreeSet;

/// The domain, state and goal do not fit together.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum CompileError {
    /// A variable is used but neither a parameter nor quantified.
    #[error("{context}: unbound variable '?{var}'")]
    UnboundVariable {
        /// Action, rule or `goal`.
        context: String,
        /// The variable.
        var: String,
    },
    /// A predicate or function is used with two different arities.
    #[error("{context}: '{name}' used with {found} arguments, elsewhere with {expected}")]
    Arity {
        /// Action, rule, `goal` or `state`.
        context: String,
        /// Predicate or function.
        name: String,
        /// Arity seen first.
        expected: usize,
        /// Arity here.
        found: usize,
    },
    /// The construct is parsed but not supported by the planner.
    #[error("{context}: {what} is not supported by the planner")]
    Unsupported {
        /// Action, rule or `goal`.
        context: String,
        /// What.
        what: String,
    },
}

pub(crate) struct Compiler<'a> {
    pub task: Task,
    functions: BTreeSet<String>,
    state: &'a KnowledgeState,
    arity: Map<String, usize>,
}

pub(crate) struct Scope<'s> {
    context: &'s str,
    vars: Vec<(String, u32)>,
    next: u32,
}

impl Scope<'_> {
    fn lookup(&self, v: &str) -> Result<u32, CompileError> {
        self.vars
            .iter()
            .rev()
            .find(|(n, _)| n == v)
            .map(|(_, s)| *s)
            .ok_or_else(|| CompileError::UnboundVariable { context: self.context.to_string(), var: v.to_string() })
    }
    fn bind(&mut self, names: &[String]) -> Vec<(u32, u32)> {
        names
            .iter()
            .map(|n| {
                let slot = self.next;
                self.next += 1;
                self.vars.push((n.clone(), slot));
                (slot, 0)
            })
            .collect()
    }
    fn unbind(&mut self, n: usize) {
        self.vars.truncate(self.vars.len() - n);
    }
}

fn collect_names_formula(f: &Formula, out: &mut BTreeSet<String>) {
    let term = |t: &Term, out: &mut BTreeSet<String>| match t {
        Term::Name(n) => {
            out.insert(n.clone());
        }
        Term::App(_, args) => {
            for a in args {
                if let Term::Name(n) = a {
                    out.insert(n.clone());
                }
            }
        }
        Term::Var(_) => {}
    };
    let atom = |a: &Atom, out: &mut BTreeSet<String>| a.args.iter().for_each(|t| term(t, out));
    match f {
        Formula::True => {}
        Formula::K(l) | Formula::NotK(l) => match l {
            Lit::Pos(a) | Lit::Neg(a) => atom(a, out),
            Lit::Eq(a, b) | Lit::Neq(a, b) => {
                term(a, out);
                term(b, out);
            }
        },
        Formula::Kw(a) | Formula::NotKw(a) => atom(a, out),
        Formula::Kv(t) | Formula::NotKv(t) => term(t, out),
        Formula::And(items) | Formula::Or(items) => items.iter().for_each(|i| collect_names_formula(i, out)),
        Formula::ExistsK(_, b) | Formula::ForallK(_, b) => collect_names_formula(b, out),
    }
}

fn collect_names_effects(effs: &[Effect], out: &mut BTreeSet<String>, fns: &mut BTreeSet<String>) {
    for e in effs {
        match e {
            Effect::Add(_, l) | Effect::Del(_, l) => {
                let f = match l {
                    EffectLit::Atom(a) | EffectLit::NotAtom(a) => Formula::K(Lit::Pos(a.clone())),
                    EffectLit::Assign(a, b) => {
                        if let Term::Name(n) | Term::App(n, _) = a {
                            fns.insert(n.clone());
                        }
                        Formula::K(Lit::Eq(a.clone(), b.clone()))
                    }
                    EffectLit::Function(t) => Formula::Kv(t.clone()),
                    EffectLit::Exclusive(atoms) => {
                        Formula::And(atoms.iter().map(|a| Formula::K(Lit::Pos(a.clone()))).collect())
                    }
                };
                collect_names_formula(&f, out);
            }
            Effect::When(c, inner) => {
                collect_names_formula(c, out);
                collect_names_effects(inner, out, fns);
            }
            Effect::ForallK(_, inner) => collect_names_effects(std::slice::from_ref(inner), out, fns),
        }
    }
}

impl<'a> Compiler<'a> {
    pub fn new(domain: &Domain, state: &'a KnowledgeState, goal: &Formula) -> Self {
        let mut functions: BTreeSet<String> = domain.functions.clone();
        functions.extend(state.function_names().map(str::to_string));
        let mut names = BTreeSet::new();
        for a in &domain.actions {
            collect_names_formula(&a.precondition, &mut names);
            collect_names_effects(&a.effects, &mut names, &mut functions);
        }
        for r in &domain.rules {
            collect_names_effects(&r.effects, &mut names, &mut functions);
        }
        collect_names_formula(goal, &mut names);
        let mut objects: BTreeSet<String> = names.into_iter().filter(|n| !functions.contains(n)).collect();
        objects.extend(domain.constants.iter().cloned());
        objects.extend(state.constants());
        let mut task = Task::new(Dialect::Pks);
        let ids: Vec<ObjId> = objects.iter().map(|o| task.object(o)).collect();
        task.add_type("object", ids);
        Compiler { task, functions, state, arity: Default::default() }
    }

    fn check_arity(&mut self, context: &str, name: &str, n: usize) -> Result<(), CompileError> {
        match self.arity.get(name) {
            Some(&e) if e != n => {
                Err(CompileError::Arity { context: context.to_string(), name: name.to_string(), expected: e, found: n })
            }
            Some(_) => Ok(()),
            None => {
                self.arity.insert(name.to_string(), n);
                Ok(())
            }
        }
    }

    fn is_fn(&self, t: &Term) -> bool {
        match t {
            Term::Name(n) => self.functions.contains(n),
            Term::App(..) => true,
            Term::Var(_) => false,
        }
    }

    fn lterm(&mut self, t: &Term, sc: &Scope) -> Result<LTerm, CompileError> {
        Ok(match t {
            Term::Var(v) => LTerm::Var(sc.lookup(v)?),
            Term::Name(n) | Term::App(n, _) => LTerm::Obj(self.task.object(n)),
        })
    }

    fn pred(&mut self, kind: PredKind, name: &str, arity: usize) -> PredId {
        let key = match kind {
            PredKind::PksPos => name.to_string(),
            PredKind::PksNeg => format!("!{name}"),
            PredKind::PksKw => format!("kw:{name}"),
            PredKind::PksFn => format!("fn:{name}"),
            PredKind::PksKv => format!("kv:{name}"),
            PredKind::Plain | PredKind::Type => name.to_string(),
        };
        self.task.pred(&key, name, arity, kind)
    }

    fn atom(&mut self, kind: PredKind, a: &Atom, sc: &Scope) -> Result<LAtom, CompileError> {
        self.check_arity(sc.context, &a.pred, a.args.len())?;
        let args = a.args.iter().map(|t| self.lterm(t, sc)).collect::<Result<Vec<_>, _>>()?;
        Ok(LAtom { pred: self.pred(kind, &a.pred, args.len()), args })
    }

    /// `f(args) = value` as an atom over the function predicate.
    fn fn_atom(&mut self, kind: PredKind, f: &Term, value: Option<LTerm>, sc: &Scope) -> Result<LAtom, CompileError> {
        let (name, args): (&str, &[Term]) = match f {
            Term::Name(n) => (n, &[]),
            Term::App(n, args) => (n, args),
            Term::Var(v) => {
                return Err(CompileError::Unsupported {
                    context: sc.context.into(),
                    what: format!("variable '?{v}' used as a function"),
                });
            }
        };
        self.check_arity(sc.context, name, args.len())?;
        let mut largs = args.iter().map(|t| self.lterm(t, sc)).collect::<Result<Vec<_>, _>>()?;
        largs.extend(value);
        Ok(LAtom { pred: self.pred(kind, name, largs.len()), args: largs })
    }

    fn lcw(&self, pred: &str) -> bool {
        self.state.is_closed_world(pred)
    }

    /// `K(lit)` (`positive`) or `!K(lit)`.
    fn known(&mut self, l: &Lit, positive: bool, sc: &mut Scope) -> Result<Cond, CompileError> {
        Ok(match l {
            Lit::Pos(a) => Cond::Lit(self.atom(PredKind::PksPos, a, sc)?, positive),
            Lit::Neg(a) => {
                if self.lcw(&a.pred) {
                    Cond::Lit(self.atom(PredKind::PksPos, a, sc)?, !positive)
                } else {
                    Cond::Lit(self.atom(PredKind::PksNeg, a, sc)?, positive)
                }
            }
            Lit::Eq(a, b) | Lit::Neq(a, b) => {
                let eq = matches!(l, Lit::Eq(..));
                let (fa, fb) = (self.is_fn(a), self.is_fn(b));
                match (fa, fb) {
                    (false, false) => Cond::Eq(self.lterm(a, sc)?, self.lterm(b, sc)?, eq == positive),
                    (true, false) | (false, true) => {
                        let (f, v) = if fa { (a, b) } else { (b, a) };
                        let v = self.lterm(v, sc)?;
                        if eq {
                            Cond::Lit(self.fn_atom(PredKind::PksFn, f, Some(v), sc)?, positive)
                        } else {
                            // K(f != v): f is known to have some other value.
                            let slots = sc.bind(&["__w".to_string()]);
                            let w = LTerm::Var(slots[0].0);
                            let at = self.fn_atom(PredKind::PksFn, f, Some(w), sc)?;
                            sc.unbind(1);
                            let body = Cond::And(vec![Cond::Eq(w, v, false), Cond::Lit(at, true)]);
                            let c = Cond::Exists(slots, Box::new(body));
                            if positive { c } else { negate(c) }
                        }
                    }
                    (true, true) => {
                        let slots = sc.bind(&["__w".to_string(), "__u".to_string()]);
                        let (w, u) = (LTerm::Var(slots[0].0), LTerm::Var(slots[1].0));
                        let at_a = self.fn_atom(PredKind::PksFn, a, Some(w), sc)?;
                        let at_b = self.fn_atom(PredKind::PksFn, b, Some(u), sc)?;
                        sc.unbind(2);
                        let body = Cond::And(vec![Cond::Lit(at_a, true), Cond::Lit(at_b, true), Cond::Eq(w, u, eq)]);
                        let c = Cond::Exists(slots, Box::new(body));
                        if positive { c } else { negate(c) }
                    }
                }
            }
        })
    }

    pub fn formula(&mut self, f: &Formula, sc: &mut Scope) -> Result<Cond, CompileError> {
        Ok(match f {
            Formula::True => Cond::True,
            Formula::K(l) => self.known(l, true, sc)?,
            Formula::NotK(l) => self.known(l, false, sc)?,
            Formula::Kw(a) | Formula::NotKw(a) => {
                let pos = matches!(f, Formula::Kw(_));
                if self.lcw(&a.pred) {
                    if pos { Cond::True } else { Cond::False }
                } else {
                    let p = self.atom(PredKind::PksPos, a, sc)?;
                    let n = self.atom(PredKind::PksNeg, a, sc)?;
                    let w = self.atom(PredKind::PksKw, a, sc)?;
                    if pos {
                        Cond::Or(vec![Cond::Lit(p, true), Cond::Lit(n, true), Cond::Lit(w, true)])
                    } else {
                        Cond::And(vec![Cond::Lit(p, false), Cond::Lit(n, false), Cond::Lit(w, false)])
                    }
                }
            }
            Formula::Kv(t) | Formula::NotKv(t) => {
                let pos = matches!(f, Formula::Kv(_));
                if !self.is_fn(t) {
                    return Ok(if pos { Cond::True } else { Cond::False });
                }
                let kv = self.fn_atom(PredKind::PksKv, t, None, sc)?;
                let slots = sc.bind(&["__w".to_string()]);
                let at = self.fn_atom(PredKind::PksFn, t, Some(LTerm::Var(slots[0].0)), sc)?;
                sc.unbind(1);
                let c = Cond::Or(vec![Cond::Lit(kv, true), Cond::Exists(slots, Box::new(Cond::Lit(at, true)))]);
                if pos { c } else { negate(c) }
            }
            Formula::And(items) => Cond::And(items.iter().map(|i| self.formula(i, sc)).collect::<Result<_, _>>()?),
            Formula::Or(items) => Cond::Or(items.iter().map(|i| self.formula(i, sc)).collect::<Result<_, _>>()?),
            Formula::ExistsK(vars, body) | Formula::ForallK(vars, body) => {
                let slots = sc.bind(vars);
                let b = self.formula(body, sc);
                sc.unbind(vars.len());
                let b = Box::new(b?);
                if matches!(f, Formula::ExistsK(..)) { Cond::Exists(slots, b) } else { Cond::Forall(slots, b) }
            }
        })
    }

    pub fn effects(&mut self, effs: &[Effect], sc: &mut Scope) -> Result<Vec<LEff>, CompileError> {
        let mut out = Vec::new();
        for e in effs {
            self.effect(e, sc, &mut out)?;
        }
        Ok(out)
    }

    fn effect(&mut self, e: &Effect, sc: &mut Scope, out: &mut Vec<LEff>) -> Result<(), CompileError> {
        match e {
            Effect::Add(db, l) | Effect::Del(db, l) => {
                let add = matches!(e, Effect::Add(..));
                match (db, l) {
                    (Db::Kf, EffectLit::Atom(a)) => {
                        let p = self.atom(PredKind::PksPos, a, sc)?;
                        if add {
                            out.push(LEff::Add(p));
                            if !self.lcw(&a.pred) {
                                out.push(LEff::Del(self.atom(PredKind::PksNeg, a, sc)?));
                            }
                            out.push(LEff::Del(self.atom(PredKind::PksKw, a, sc)?));
                        } else {
                            out.push(LEff::Del(p));
                        }
                    }
                    (Db::Kf, EffectLit::NotAtom(a)) => {
                        if self.lcw(&a.pred) {
                            if add {
                                out.push(LEff::Del(self.atom(PredKind::PksPos, a, sc)?));
                            }
                        } else {
                            let n = self.atom(PredKind::PksNeg, a, sc)?;
                            if add {
                                out.push(LEff::Add(n));
                                out.push(LEff::Del(self.atom(PredKind::PksPos, a, sc)?));
                                out.push(LEff::Del(self.atom(PredKind::PksKw, a, sc)?));
                            } else {
                                out.push(LEff::Del(n));
                            }
                        }
                    }
                    (Db::Kf, EffectLit::Assign(f, v)) => {
                        if !self.is_fn(f) {
                            return Err(CompileError::Unsupported {
                                context: sc.context.into(),
                                what: format!("assigning to '{f}', which is not a function"),
                            });
                        }
                        let val = self.lterm(v, sc)?;
                        let at = self.fn_atom(PredKind::PksFn, f, Some(val), sc)?;
                        if add {
                            out.push(LEff::Add(at));
                            let slots = sc.bind(&["__w".to_string()]);
                            let w = LTerm::Var(slots[0].0);
                            let other = self.fn_atom(PredKind::PksFn, f, Some(w), sc)?;
                            sc.unbind(1);
                            out.push(LEff::Forall(
                                slots,
                                vec![LEff::When(Cond::Eq(w, val, false), vec![LEff::Del(other)])],
                            ));
                            out.push(LEff::Del(self.fn_atom(PredKind::PksKv, f, None, sc)?));
                        } else {
                            out.push(LEff::Del(at));
                        }
                    }
                    (Db::Kw, EffectLit::Atom(a)) => {
                        if add {
                            let p = self.atom(PredKind::PksPos, a, sc)?;
                            let n = if self.lcw(&a.pred) { None } else { Some(self.atom(PredKind::PksNeg, a, sc)?) };
                            out.push(LEff::Sense(p, n));
                        } else {
                            out.push(LEff::Del(self.atom(PredKind::PksKw, a, sc)?));
                        }
                    }
                    (Db::Kv, EffectLit::Function(t)) => {
                        let at = self.fn_atom(PredKind::PksKv, t, None, sc)?;
                        if add {
                            out.push(LEff::Add(at));
                            // The value is sensed: one outcome per object.
                            let mut value = self.fn_atom(PredKind::PksFn, t, Some(LTerm::Var(u32::MAX)), sc)?;
                            value.args.pop();
                            out.push(LEff::SenseValue(value.pred, value.args));
                        } else {
                            out.push(LEff::Del(at));
                        }
                    }
                    (Db::Kx, _) => {
                        return Err(CompileError::Unsupported {
                            context: sc.context.into(),
                            what: "changing Kx in an effect (declare exclusive sets in the state)".into(),
                        });
                    }
                    (db, l) => {
                        return Err(CompileError::Unsupported {
                            context: sc.context.into(),
                            what: format!("'{l}' in database {db}"),
                        });
                    }
                }
            }
            Effect::When(c, inner) => {
                let cond = self.formula(c, sc)?;
                let effs = self.effects(inner, sc)?;
                out.push(LEff::When(cond, effs));
            }
            Effect::ForallK(vars, inner) => {
                let slots = sc.bind(vars);
                let mut effs = Vec::new();
                let r = self.effect(inner, sc, &mut effs);
                sc.unbind(vars.len());
                r?;
                out.push(LEff::Forall(slots, effs));
            }
        }
        Ok(())
    }
}

/// Negation of a compiled condition (NNF).
pub(crate) fn negate(c: Cond) -> Cond {
    match c {
        Cond::True => Cond::False,
        Cond::False => Cond::True,
        Cond::Lit(a, p) => Cond::Lit(a, !p),
        Cond::Eq(a, b, p) => Cond::Eq(a, b, !p),
        Cond::And(items) => Cond::Or(items.into_iter().map(negate).collect()),
        Cond::Or(items) => Cond::And(items.into_iter().map(negate).collect()),
        Cond::Exists(v, b) => Cond::Forall(v, Box::new(negate(*b))),
        Cond::Forall(v, b) => Cond::Exists(v, Box::new(negate(*b))),
    }
}

fn free_vars_effects(effs: &[Effect], bound: &mut Vec<String>, out: &mut Vec<String>) {
    fn f_vars(f: &Formula, bound: &mut Vec<String>, out: &mut Vec<String>) {
        let t = |t: &Term, bound: &Vec<String>, out: &mut Vec<String>| {
            let mut visit = |v: &str| {
                if !bound.iter().any(|b| b == v) && !out.iter().any(|o| o == v) {
                    out.push(v.to_string());
                }
            };
            match t {
                Term::Var(v) => visit(v),
                Term::App(_, args) => args.iter().for_each(|a| {
                    if let Term::Var(v) = a {
                        visit(v)
                    }
                }),
                Term::Name(_) => {}
            }
        };
        match f {
            Formula::True => {}
            Formula::K(l) | Formula::NotK(l) => match l {
                Lit::Pos(a) | Lit::Neg(a) => a.args.iter().for_each(|x| t(x, bound, out)),
                Lit::Eq(a, b) | Lit::Neq(a, b) => {
                    t(a, bound, out);
                    t(b, bound, out);
                }
            },
            Formula::Kw(a) | Formula::NotKw(a) => a.args.iter().for_each(|x| t(x, bound, out)),
            Formula::Kv(x) | Formula::NotKv(x) => t(x, bound, out),
            Formula::And(items) | Formula::Or(items) => items.iter().for_each(|i| f_vars(i, bound, out)),
            Formula::ExistsK(vs, b) | Formula::ForallK(vs, b) => {
                let n = bound.len();
                bound.extend(vs.iter().cloned());
                f_vars(b, bound, out);
                bound.truncate(n);
            }
        }
    }
    for e in effs {
        match e {
            Effect::Add(_, l) | Effect::Del(_, l) => {
                let f = match l {
                    EffectLit::Atom(a) | EffectLit::NotAtom(a) => Formula::K(Lit::Pos(a.clone())),
                    EffectLit::Assign(a, b) => Formula::K(Lit::Eq(a.clone(), b.clone())),
                    EffectLit::Function(x) => Formula::Kv(x.clone()),
                    EffectLit::Exclusive(atoms) => {
                        Formula::And(atoms.iter().map(|a| Formula::K(Lit::Pos(a.clone()))).collect())
                    }
                };
                f_vars(&f, bound, out);
            }
            Effect::When(c, inner) => {
                f_vars(c, bound, out);
                free_vars_effects(inner, bound, out);
            }
            Effect::ForallK(vs, inner) => {
                let n = bound.len();
                bound.extend(vs.iter().cloned());
                free_vars_effects(std::slice::from_ref(inner), bound, out);
                bound.truncate(n);
            }
        }
    }
}

/// Compiles a PKS domain, state and goal into the lifted task.
pub(crate) fn compile(domain: &Domain, state: &KnowledgeState, goal: &Formula) -> Result<Task, CompileError> {
    let mut c = Compiler::new(domain, state, goal);
    type Entry<'d> = (String, Vec<String>, &'d Formula, &'d [Effect], bool);
    let actions: Vec<Entry> = domain
        .actions
        .iter()
        .map(|a| (a.name.clone(), a.params.clone(), &a.precondition, a.effects.as_slice(), false))
        .chain(domain.rules.iter().map(|r| {
            let mut free = Vec::new();
            free_vars_effects(&r.effects, &mut Vec::new(), &mut free);
            (r.name.clone(), free, &Formula::True, r.effects.as_slice(), true)
        }))
        .collect();
    for (name, params, pre, effs, is_rule) in actions {
        let mut sc = Scope { context: &name, vars: vec![], next: 0 };
        sc.bind(&params);
        let pre = c.formula(pre, &mut sc)?;
        let eff = c.effects(effs, &mut sc)?;
        let mut var_names = params.clone();
        while var_names.len() < sc.next as usize {
            var_names.push(format!("__q{}", var_names.len()));
        }
        let schema =
            Schema { name: name.clone(), params: params.iter().map(|p| (p.clone(), 0)).collect(), var_names, pre, eff };
        if is_rule { c.task.rules.push(schema) } else { c.task.schemas.push(schema) }
    }
    // Goal.
    let mut sc = Scope { context: "goal", vars: vec![], next: 0 };
    c.task.goal = c.formula(goal, &mut sc)?;
    c.task.goal_vars = sc.next as usize;
    // Initial state.
    let mut init = Vec::new();
    for (g, v) in state.facts() {
        c.check_arity("state", &g.name, g.args.len())?;
        let args: Vec<ObjId> = g.args.iter().map(|a| c.task.object(a)).collect();
        if v {
            init.push(GAtom { pred: c.pred(PredKind::PksPos, &g.name, args.len()), args });
        } else if !c.lcw(&g.name) {
            init.push(GAtom { pred: c.pred(PredKind::PksNeg, &g.name, args.len()), args });
        }
    }
    for (g, v) in state.functions() {
        c.check_arity("state", &g.name, g.args.len())?;
        let mut args: Vec<ObjId> = g.args.iter().map(|a| c.task.object(a)).collect();
        args.push(c.task.object(v));
        init.push(GAtom { pred: c.pred(PredKind::PksFn, &g.name, args.len()), args });
    }
    for g in state.kw() {
        let args: Vec<ObjId> = g.args.iter().map(|a| c.task.object(a)).collect();
        init.push(GAtom { pred: c.pred(PredKind::PksKw, &g.name, args.len()), args });
    }
    for g in state.kv() {
        let args: Vec<ObjId> = g.args.iter().map(|a| c.task.object(a)).collect();
        init.push(GAtom { pred: c.pred(PredKind::PksKv, &g.name, args.len()), args });
    }
    for set in state.exclusive_sets() {
        let mut group = Vec::new();
        for g in set {
            let args: Vec<ObjId> = g.args.iter().map(|a| c.task.object(a)).collect();
            let p = GAtom { pred: c.pred(PredKind::PksPos, &g.name, args.len()), args: args.clone() };
            let n = if c.lcw(&g.name) {
                None
            } else {
                Some(GAtom { pred: c.pred(PredKind::PksNeg, &g.name, args.len()), args })
            };
            group.push((p, n));
        }
        c.task.exclusive.push(group);
    }
    c.task.init = init;
    // Objects created while compiling (e.g. constants only in the state) join the universe.
    let all: Vec<ObjId> = (0..c.task.objects.len() as ObjId).collect();
    c.task.types[0].objects = all;
    // A reach that fails here (too many operators) fails the same way when
    // the task is grounded, which reports it.
    c.task.value_domains = crate::ground::value_domains(&c.task).unwrap_or_default();
    Ok(c.task)
}

/// Converts an atom set of a compiled task back into a knowledge state, keeping
/// the structural parts (LCW, Kx, constants) of `template`.
pub(crate) fn state_from_atoms(task: &Task, atoms: &crate::ir::AtomSet, template: &KnowledgeState) -> KnowledgeState {
    let mut s = KnowledgeState::new();
    for p in template.closed_world() {
        s.set_closed_world(p);
    }
    for c in template.declared_constants() {
        s.add_constant(c);
    }
    for f in template.function_names() {
        s.declare_function(f);
    }
    let mut sorted: Vec<&GAtom> = atoms.iter().collect();
    sorted.sort();
    for a in sorted {
        let info = &task.preds[a.pred as usize];
        let names: Vec<&str> = a.args.iter().map(|&o| task.objects[o as usize].as_str()).collect();
        match info.kind {
            PredKind::PksPos => s.set_fact(&info.name, &names, true),
            PredKind::PksNeg => s.set_fact(&info.name, &names, false),
            PredKind::PksKw => s.add_kw(&info.name, &names),
            PredKind::PksKv => s.add_kv(&info.name, &names),
            PredKind::PksFn => {
                if let Some((v, args)) = names.split_last() {
                    s.set_function(&info.name, args, v);
                }
            }
            PredKind::Plain | PredKind::Type => {}
        }
    }
    for set in template.exclusive_sets() {
        // add_exclusive would re-derive negatives; facts already carry them.
        s.push_exclusive_raw(set.clone());
    }
    s
}
