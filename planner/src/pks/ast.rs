//! Abstract syntax of PKS formulas and effects, and their pretty-printer.
//!
//! The printer emits text that [`super::parse_formula`] / [`super::parse_effects`]
//! read back into the same tree (round trip), so it must never drop parentheses
//! that carry structure.

use std::fmt;

/// A term: a variable (`?x`), a name (a constant or a 0-ary function such as
/// `robotLocation`), or a function application with arguments (`f(?x, a)`).
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Term {
    /// `?name` (stored without the `?`).
    Var(String),
    /// A bare identifier; whether it is a constant or a 0-ary function is decided
    /// by the domain (declared or assigned functions).
    Name(String),
    /// `f(t1, …, tn)` with at least one argument: always a function term.
    App(String, Vec<Term>),
}

/// A predicate applied to arguments: `onTopOf(?x, cup1)`, or `p` with none.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Atom {
    /// Predicate name.
    pub pred: String,
    /// Arguments (variables or names).
    pub args: Vec<Term>,
}

/// What may appear inside `K(…)` / `!K(…)`.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum Lit {
    /// `p(…)`: the fact is true.
    Pos(Atom),
    /// `!p(…)`: the fact is false.
    Neg(Atom),
    /// `a = b` (variables, constants or function terms).
    Eq(Term, Term),
    /// `a != b`.
    Neq(Term, Term),
}

/// A PKS query (precondition, goal, effect condition).
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum Formula {
    /// `true`: the empty conjunction.
    True,
    /// `K(l)`: the literal is known.
    K(Lit),
    /// `!K(l)`: the literal is not known (open world: this is not `K(!l)`).
    NotK(Lit),
    /// `Kw(p)`: whether `p` holds is known (or will be at execution time).
    Kw(Atom),
    /// `!Kw(p)`.
    NotKw(Atom),
    /// `Kv(f)`: the value of the function term is known.
    Kv(Term),
    /// `!Kv(f)`.
    NotKv(Term),
    /// `a & b & …`.
    And(Vec<Formula>),
    /// `a | b | …`.
    Or(Vec<Formula>),
    /// `existsK(?y, …) body`: for some known constant.
    ExistsK(Vec<String>, Box<Formula>),
    /// `forallK(?y, …) body`: for every known constant.
    ForallK(Vec<String>, Box<Formula>),
}

/// A PKS database an effect updates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Db {
    /// Known facts and function values.
    Kf,
    /// Know-whether (sensing outcomes known at execution time).
    Kw,
    /// Know-value (function values known at execution time).
    Kv,
    /// Exclusive sets.
    Kx,
}

/// The item an effect adds to or deletes from a database.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum EffectLit {
    /// `p(…)`.
    Atom(Atom),
    /// `!p(…)` (Kf only).
    NotAtom(Atom),
    /// `f = v` (Kf only): the function's value.
    Assign(Term, Term),
    /// `f` (Kv only): a function term.
    Function(Term),
    /// `p(a) | p(b) | …` (Kx only): exactly one of them holds.
    Exclusive(Vec<Atom>),
}

/// A PKS effect.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum Effect {
    /// `add(DB, item)`.
    Add(Db, EffectLit),
    /// `del(DB, item)`.
    Del(Db, EffectLit),
    /// `(cond => e1, e2, …)`: applies the effects when the condition holds
    /// (evaluated in the state before the action).
    When(Formula, Vec<Effect>),
    /// `(forallK(?y, …) effect)`: the effect for every known constant.
    ForallK(Vec<String>, Box<Effect>),
}

impl fmt::Display for Term {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Term::Var(v) => write!(f, "?{v}"),
            Term::Name(n) => f.write_str(n),
            Term::App(n, args) => {
                write!(f, "{n}(")?;
                write_list(f, args)?;
                f.write_str(")")
            }
        }
    }
}

fn write_list<T: fmt::Display>(f: &mut fmt::Formatter<'_>, items: &[T]) -> fmt::Result {
    for (i, t) in items.iter().enumerate() {
        if i > 0 {
            f.write_str(", ")?;
        }
        write!(f, "{t}")?;
    }
    Ok(())
}

impl fmt::Display for Atom {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.pred)?;
        if !self.args.is_empty() {
            f.write_str("(")?;
            write_list(f, &self.args)?;
            f.write_str(")")?;
        }
        Ok(())
    }
}

impl fmt::Display for Lit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Lit::Pos(a) => write!(f, "{a}"),
            Lit::Neg(a) => write!(f, "!{a}"),
            Lit::Eq(a, b) => write!(f, "{a} = {b}"),
            Lit::Neq(a, b) => write!(f, "{a} != {b}"),
        }
    }
}

fn write_vars(f: &mut fmt::Formatter<'_>, vars: &[String]) -> fmt::Result {
    for (i, v) in vars.iter().enumerate() {
        if i > 0 {
            f.write_str(", ")?;
        }
        write!(f, "?{v}")?;
    }
    Ok(())
}

impl Formula {
    fn fmt_child(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Formula::And(_) | Formula::Or(_) => write!(f, "({self})"),
            _ => write!(f, "{self}"),
        }
    }
}

impl fmt::Display for Formula {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Formula::True => f.write_str("true"),
            Formula::K(l) => write!(f, "K({l})"),
            Formula::NotK(l) => write!(f, "!K({l})"),
            Formula::Kw(a) => write!(f, "Kw({a})"),
            Formula::NotKw(a) => write!(f, "!Kw({a})"),
            Formula::Kv(t) => write!(f, "Kv({t})"),
            Formula::NotKv(t) => write!(f, "!Kv({t})"),
            Formula::And(items) | Formula::Or(items) => {
                let sep = if matches!(self, Formula::And(_)) { " & " } else { " | " };
                if items.is_empty() {
                    // An empty conjunction/disjunction is only built by hand; print
                    // something parseable with the same meaning.
                    return f.write_str(if matches!(self, Formula::And(_)) { "true" } else { "!K(?empty = ?empty)" });
                }
                for (i, it) in items.iter().enumerate() {
                    if i > 0 {
                        f.write_str(sep)?;
                    }
                    it.fmt_child(f)?;
                }
                Ok(())
            }
            Formula::ExistsK(vars, body) | Formula::ForallK(vars, body) => {
                let q = if matches!(self, Formula::ExistsK(..)) { "existsK" } else { "forallK" };
                write!(f, "({q}(")?;
                write_vars(f, vars)?;
                f.write_str(") ")?;
                body.fmt_child(f)?;
                f.write_str(")")
            }
        }
    }
}

impl fmt::Display for Db {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Db::Kf => "Kf",
            Db::Kw => "Kw",
            Db::Kv => "Kv",
            Db::Kx => "Kx",
        })
    }
}

impl fmt::Display for EffectLit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            EffectLit::Atom(a) => write!(f, "{a}"),
            EffectLit::NotAtom(a) => write!(f, "!{a}"),
            EffectLit::Assign(l, r) => write!(f, "{l} = {r}"),
            EffectLit::Function(t) => write!(f, "{t}"),
            EffectLit::Exclusive(atoms) => {
                for (i, a) in atoms.iter().enumerate() {
                    if i > 0 {
                        f.write_str(" | ")?;
                    }
                    write!(f, "{a}")?;
                }
                Ok(())
            }
        }
    }
}

impl fmt::Display for Effect {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Effect::Add(db, l) => write!(f, "add({db}, {l})"),
            Effect::Del(db, l) => write!(f, "del({db}, {l})"),
            Effect::When(c, effs) => {
                write!(f, "({c} => ")?;
                write_list(f, effs)?;
                f.write_str(")")
            }
            Effect::ForallK(vars, body) => {
                f.write_str("(forallK(")?;
                write_vars(f, vars)?;
                write!(f, ") {body})")
            }
        }
    }
}

/// Prints a comma-separated effect list, as [`super::parse_effects`] reads it.
pub fn effects_to_string(effects: &[Effect]) -> String {
    effects.iter().map(|e| e.to_string()).collect::<Vec<_>>().join(", ")
}
