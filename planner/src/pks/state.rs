//! The PKS knowledge state: Kf, Kw, Kv, Kx and LCW, and open-world query
//! evaluation against it.

use super::ast::{Atom, Formula, Lit, Term};
use std::collections::{BTreeMap, BTreeSet};
use std::fmt;

/// A ground fact or function term: name and constant arguments.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Ground {
    /// Predicate or function name.
    pub name: String,
    /// Constant arguments.
    pub args: Vec<String>,
}

impl Ground {
    /// Builds a ground fact/term.
    pub fn new(name: &str, args: &[&str]) -> Self {
        Ground { name: name.to_string(), args: args.iter().map(|a| a.to_string()).collect() }
    }
}

impl fmt::Display for Ground {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.name)?;
        if !self.args.is_empty() {
            write!(f, "({})", self.args.join(", "))?;
        }
        Ok(())
    }
}

/// Evaluating a query failed (not: the query is false).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum EvalError {
    /// The formula has a variable that no quantifier binds.
    #[error("free variable '?{0}' in a ground query")]
    FreeVariable(String),
}

/// What the planner knows (not what is true in the world).
///
/// * Kf: facts known true or known false, and known function values.
/// * Kw: facts whose truth value will be known at execution time.
/// * Kv: function terms whose value will be known at execution time.
/// * Kx: exclusive sets; exactly one member holds.
/// * LCW: predicates with a local closed world (unknown means false).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct KnowledgeState {
    facts: BTreeMap<Ground, bool>,
    functions: BTreeMap<Ground, String>,
    declared_functions: BTreeSet<String>,
    kw: BTreeSet<Ground>,
    kv: BTreeSet<Ground>,
    kx: Vec<Vec<Ground>>,
    lcw: BTreeSet<String>,
    constants: BTreeSet<String>,
}

impl KnowledgeState {
    /// An empty state: nothing known.
    pub fn new() -> Self {
        Self::default()
    }

    /// Records `K(p(args))` (`value = true`) or `K(!p(args))` (`false`) in Kf.
    /// Knowing a member of an exclusive set true makes the others known false.
    pub fn set_fact(&mut self, pred: &str, args: &[&str], value: bool) {
        let g = Ground::new(pred, args);
        self.kw.remove(&g);
        if value {
            let others: Vec<Ground> = self
                .kx
                .iter()
                .filter(|set| set.contains(&g))
                .flat_map(|set| set.iter().filter(|o| **o != g).cloned())
                .collect();
            for o in others {
                self.facts.insert(o, false);
            }
        }
        self.facts.insert(g, value);
    }

    /// Forgets a fact (it becomes unknown, or false under LCW).
    pub fn forget_fact(&mut self, pred: &str, args: &[&str]) {
        self.facts.remove(&Ground::new(pred, args));
    }

    /// The fact's truth value if known (LCW turns unknown into `Some(false)`).
    pub fn fact(&self, pred: &str, args: &[&str]) -> Option<bool> {
        self.fact_g(&Ground::new(pred, args))
    }

    fn fact_g(&self, g: &Ground) -> Option<bool> {
        match self.facts.get(g) {
            Some(v) => Some(*v),
            None if self.lcw.contains(&g.name) => Some(false),
            None => None,
        }
    }

    /// Records a known function value `K(name(args) = value)`.
    pub fn set_function(&mut self, name: &str, args: &[&str], value: &str) {
        self.declared_functions.insert(name.to_string());
        let g = Ground::new(name, args);
        self.kv.remove(&g);
        self.functions.insert(g, value.to_string());
    }

    /// Forgets a function value.
    pub fn forget_function(&mut self, name: &str, args: &[&str]) {
        self.functions.remove(&Ground::new(name, args));
    }

    /// The known value of a function term.
    pub fn function(&self, name: &str, args: &[&str]) -> Option<&str> {
        self.functions.get(&Ground::new(name, args)).map(String::as_str)
    }

    /// Declares a function symbol without a known value (so `name` in a query
    /// is read as a function, not a constant).
    pub fn declare_function(&mut self, name: &str) {
        self.declared_functions.insert(name.to_string());
    }

    /// Adds `p(args)` to Kw.
    pub fn add_kw(&mut self, pred: &str, args: &[&str]) {
        self.kw.insert(Ground::new(pred, args));
    }

    /// Adds a function term to Kv.
    pub fn add_kv(&mut self, name: &str, args: &[&str]) {
        self.declared_functions.insert(name.to_string());
        self.kv.insert(Ground::new(name, args));
    }

    /// Adds an exclusive set to Kx (exactly one member holds). A member already
    /// known true makes the others known false.
    pub fn add_exclusive(&mut self, members: Vec<Ground>) {
        let known: Option<Ground> = members.iter().find(|m| self.facts.get(*m) == Some(&true)).cloned();
        self.kx.push(members.clone());
        if let Some(k) = known {
            for m in members {
                if m != k {
                    self.facts.insert(m, false);
                }
            }
        }
    }

    pub(crate) fn push_exclusive_raw(&mut self, members: Vec<Ground>) {
        self.kx.push(members);
    }

    /// Puts a predicate under local closed world: unknown means false.
    pub fn set_closed_world(&mut self, pred: &str) {
        self.lcw.insert(pred.to_string());
    }

    /// Adds a constant to the universe the quantifiers range over.
    pub fn add_constant(&mut self, name: &str) {
        self.constants.insert(name.to_string());
    }

    /// All constants: declared ones and those mentioned in any database.
    pub fn constants(&self) -> BTreeSet<String> {
        let mut out = self.constants.clone();
        let mut add = |g: &Ground| out.extend(g.args.iter().cloned());
        self.facts.keys().for_each(&mut add);
        self.functions.keys().for_each(&mut add);
        self.kw.iter().for_each(&mut add);
        self.kv.iter().for_each(&mut add);
        self.kx.iter().flatten().for_each(&mut add);
        out.extend(self.functions.values().cloned());
        out
    }

    /// Kf facts with their value.
    pub fn facts(&self) -> impl Iterator<Item = (&Ground, bool)> {
        self.facts.iter().map(|(g, v)| (g, *v))
    }

    /// Known function values.
    pub fn functions(&self) -> impl Iterator<Item = (&Ground, &str)> {
        self.functions.iter().map(|(g, v)| (g, v.as_str()))
    }

    /// Declared function symbols.
    pub fn function_names(&self) -> impl Iterator<Item = &str> {
        self.declared_functions.iter().map(String::as_str)
    }

    /// Kw entries.
    pub fn kw(&self) -> impl Iterator<Item = &Ground> {
        self.kw.iter()
    }

    /// Kv entries.
    pub fn kv(&self) -> impl Iterator<Item = &Ground> {
        self.kv.iter()
    }

    /// Kx sets.
    pub fn exclusive_sets(&self) -> &[Vec<Ground>] {
        &self.kx
    }

    /// LCW predicates.
    pub fn closed_world(&self) -> impl Iterator<Item = &str> {
        self.lcw.iter().map(String::as_str)
    }

    pub(crate) fn is_closed_world(&self, pred: &str) -> bool {
        self.lcw.contains(pred)
    }

    pub(crate) fn declared_constants(&self) -> &BTreeSet<String> {
        &self.constants
    }

    /// Evaluates a ground query with the open-world semantics of PKS: unknown is
    /// neither true nor false, so `K(p)` and `K(!p)` can both fail, and `!K(p)`
    /// holds whenever `p` is not known true. Quantifiers range over
    /// [`constants`](Self::constants).
    pub fn holds(&self, f: &Formula) -> Result<bool, EvalError> {
        let consts: Vec<String> = self.constants().into_iter().collect();
        self.eval(f, &mut Vec::new(), &consts)
    }

    fn term(&self, t: &Term, env: &[(String, String)]) -> Result<TermVal, EvalError> {
        Ok(match t {
            Term::Var(v) => TermVal::Const(lookup(env, v)?),
            Term::Name(n) if self.declared_functions.contains(n) => TermVal::Fn(
                self.functions.get(&Ground { name: n.clone(), args: vec![] }).cloned(),
                Ground { name: n.clone(), args: vec![] },
            ),
            Term::Name(n) => TermVal::Const(n.clone()),
            Term::App(n, args) => {
                let g =
                    Ground { name: n.clone(), args: args.iter().map(|a| self.arg(a, env)).collect::<Result<_, _>>()? };
                TermVal::Fn(self.functions.get(&g).cloned(), g)
            }
        })
    }

    fn arg(&self, t: &Term, env: &[(String, String)]) -> Result<String, EvalError> {
        match t {
            Term::Var(v) => lookup(env, v),
            Term::Name(n) | Term::App(n, _) => Ok(n.clone()),
        }
    }

    fn ground_atom(&self, a: &Atom, env: &[(String, String)]) -> Result<Ground, EvalError> {
        Ok(Ground { name: a.pred.clone(), args: a.args.iter().map(|t| self.arg(t, env)).collect::<Result<_, _>>()? })
    }

    /// `K(lit)`.
    fn known(&self, l: &Lit, env: &[(String, String)]) -> Result<bool, EvalError> {
        Ok(match l {
            Lit::Pos(a) => self.fact_g(&self.ground_atom(a, env)?) == Some(true),
            Lit::Neg(a) => self.fact_g(&self.ground_atom(a, env)?) == Some(false),
            Lit::Eq(a, b) | Lit::Neq(a, b) => {
                let (x, y) = (self.term(a, env)?.value(), self.term(b, env)?.value());
                match (x, y) {
                    (Some(x), Some(y)) => (x == y) == matches!(l, Lit::Eq(..)),
                    _ => false,
                }
            }
        })
    }

    fn eval(&self, f: &Formula, env: &mut Vec<(String, String)>, consts: &[String]) -> Result<bool, EvalError> {
        Ok(match f {
            Formula::True => true,
            Formula::K(l) => self.known(l, env)?,
            Formula::NotK(l) => !self.known(l, env)?,
            Formula::Kw(a) | Formula::NotKw(a) => {
                let g = self.ground_atom(a, env)?;
                let kw = self.fact_g(&g).is_some() || self.kw.contains(&g);
                kw == matches!(f, Formula::Kw(_))
            }
            Formula::Kv(t) | Formula::NotKv(t) => {
                let kv = match self.term(t, env)? {
                    TermVal::Fn(v, g) => v.is_some() || self.kv.contains(&g),
                    TermVal::Const(_) => true,
                };
                kv == matches!(f, Formula::Kv(_))
            }
            Formula::And(items) => {
                for i in items {
                    if !self.eval(i, env, consts)? {
                        return Ok(false);
                    }
                }
                true
            }
            Formula::Or(items) => {
                for i in items {
                    if self.eval(i, env, consts)? {
                        return Ok(true);
                    }
                }
                false
            }
            Formula::ExistsK(vars, body) | Formula::ForallK(vars, body) => {
                let exists = matches!(f, Formula::ExistsK(..));
                self.quant(vars, body, exists, env, consts)?
            }
        })
    }

    fn quant(
        &self,
        vars: &[String],
        body: &Formula,
        exists: bool,
        env: &mut Vec<(String, String)>,
        consts: &[String],
    ) -> Result<bool, EvalError> {
        let Some((v, rest)) = vars.split_first() else { return self.eval(body, env, consts) };
        for c in consts {
            env.push((v.clone(), c.clone()));
            let r = self.quant(rest, body, exists, env, consts);
            env.pop();
            if r? == exists {
                return Ok(exists);
            }
        }
        Ok(!exists)
    }
}

enum TermVal {
    Const(String),
    Fn(Option<String>, Ground),
}

impl TermVal {
    fn value(self) -> Option<String> {
        match self {
            TermVal::Const(c) => Some(c),
            TermVal::Fn(v, _) => v,
        }
    }
}

fn lookup(env: &[(String, String)], v: &str) -> Result<String, EvalError> {
    env.iter().rev().find(|(n, _)| n == v).map(|(_, c)| c.clone()).ok_or_else(|| EvalError::FreeVariable(v.to_string()))
}

impl fmt::Display for KnowledgeState {
    /// Prints the state as the `init:` formula of a task file.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut parts: Vec<String> = Vec::new();
        for (g, v) in &self.facts {
            parts.push(if *v { format!("K({g})") } else { format!("K(!{g})") });
        }
        for (g, v) in &self.functions {
            parts.push(format!("K({g} = {v})"));
        }
        for g in &self.kw {
            parts.push(format!("Kw({g})"));
        }
        for g in &self.kv {
            parts.push(format!("Kv({g})"));
        }
        if parts.is_empty() {
            return f.write_str("true");
        }
        f.write_str(&parts.join(" &\n"))
    }
}
