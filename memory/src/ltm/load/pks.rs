//! Checking PKS text in documents (preconditions, effects, update rules) with
//! the planner's parser, and the walks over parsed PKS the checks need: the free
//! variables of a formula or effect, and the predicates it uses.

use spoac_ipc_schema::docs::ActionDefinition;
use spoac_planner::pks::{self, Effect, EffectLit, Formula, Lit, Term};

use super::Scope;
use super::doc::{Doc, PksText};
use crate::ltm::report::ProblemKind;

pub(super) fn check_formula_text(doc: &mut Doc<'_>, text: &PksText, field: &str, scope: Option<&Scope<'_>>) {
    match pks::parse_formula(&text.text) {
        Err(e) => doc.report(
            text.source_pos(e.line, e.column),
            ProblemKind::PksSyntax { field: field.to_owned(), message: e.message },
        ),
        Ok(formula) => {
            if let Some(scope) = scope {
                let mut free = Vec::new();
                formula_vars(&formula, &mut Vec::new(), &mut free);
                report_unbound(doc, text, field, scope, &free);
            }
        }
    }
}

pub(super) fn check_effect_text(doc: &mut Doc<'_>, text: &PksText, field: &str, scope: Option<&Scope<'_>>) {
    match pks::parse_effects(&text.text) {
        Err(e) => doc.report(
            text.source_pos(e.line, e.column),
            ProblemKind::PksSyntax { field: field.to_owned(), message: e.message },
        ),
        Ok(effects) => {
            if let Some(scope) = scope {
                let mut free = Vec::new();
                let mut bound = Vec::new();
                for effect in &effects {
                    effect_vars(effect, &mut bound, &mut free);
                }
                report_unbound(doc, text, field, scope, &free);
            }
        }
    }
}

fn report_unbound(doc: &mut Doc<'_>, text: &PksText, field: &str, scope: &Scope<'_>, free: &[String]) {
    let field: &'static str = if field == "precondition" { "precondition" } else { "effect" };
    for variable in free.iter().filter(|v| !scope.params.contains(v)) {
        let pos = find_variable(&text.text, variable).map_or(text.pos, |offset| text.offset_pos(offset));
        doc.report(
            pos,
            ProblemKind::UnboundVariable {
                field,
                variable: variable.clone(),
                oac: scope.oac.to_owned(),
                params: scope.params_list(),
            },
        );
    }
}

/// Character offset of the first `word(`.
pub(super) fn find_word(text: &str, word: &str) -> Option<usize> {
    let byte = text.match_indices(word).map(|(i, _)| i).find(|&i| text[i + word.len()..].starts_with('('))?;
    Some(text[..byte].chars().count())
}

/// Character offset of the first `?variable` that is not the prefix of a longer name.
fn find_variable(text: &str, variable: &str) -> Option<usize> {
    let chars: Vec<char> = text.chars().collect();
    let needle: Vec<char> = core::iter::once('?').chain(variable.chars()).collect();
    (0..chars.len()).find(|&i| {
        chars[i..].starts_with(&needle)
            && chars.get(i + needle.len()).is_none_or(|c| !(c.is_alphanumeric() || *c == '_' || *c == '-'))
    })
}

fn term_vars(term: &Term, bound: &[String], out: &mut Vec<String>) {
    match term {
        Term::Var(v) => {
            if !bound.contains(v) && !out.contains(v) {
                out.push(v.clone());
            }
        }
        Term::Name(_) => {}
        Term::App(_, args) => args.iter().for_each(|t| term_vars(t, bound, out)),
    }
}

fn lit_vars(lit: &Lit, bound: &[String], out: &mut Vec<String>) {
    match lit {
        Lit::Pos(a) | Lit::Neg(a) => a.args.iter().for_each(|t| term_vars(t, bound, out)),
        Lit::Eq(a, b) | Lit::Neq(a, b) => {
            term_vars(a, bound, out);
            term_vars(b, bound, out);
        }
    }
}

fn formula_vars(formula: &Formula, bound: &mut Vec<String>, out: &mut Vec<String>) {
    match formula {
        Formula::True => {}
        Formula::K(l) | Formula::NotK(l) => lit_vars(l, bound, out),
        Formula::Kw(a) | Formula::NotKw(a) => a.args.iter().for_each(|t| term_vars(t, bound, out)),
        Formula::Kv(t) | Formula::NotKv(t) => term_vars(t, bound, out),
        Formula::And(items) | Formula::Or(items) => items.iter().for_each(|f| formula_vars(f, bound, out)),
        Formula::ExistsK(vars, body) | Formula::ForallK(vars, body) => {
            let depth = bound.len();
            bound.extend(vars.iter().cloned());
            formula_vars(body, bound, out);
            bound.truncate(depth);
        }
    }
}

fn effect_vars(effect: &Effect, bound: &mut Vec<String>, out: &mut Vec<String>) {
    match effect {
        Effect::Add(_, item) | Effect::Del(_, item) => match item {
            EffectLit::Atom(a) | EffectLit::NotAtom(a) => a.args.iter().for_each(|t| term_vars(t, bound, out)),
            EffectLit::Assign(f, v) => {
                term_vars(f, bound, out);
                term_vars(v, bound, out);
            }
            EffectLit::Function(f) => term_vars(f, bound, out),
            EffectLit::Exclusive(atoms) => {
                atoms.iter().flat_map(|a| &a.args).for_each(|t| term_vars(t, bound, out));
            }
        },
        Effect::When(condition, effects) => {
            formula_vars(condition, bound, out);
            effects.iter().for_each(|e| effect_vars(e, bound, out));
        }
        Effect::ForallK(vars, body) => {
            let depth = bound.len();
            bound.extend(vars.iter().cloned());
            effect_vars(body, bound, out);
            bound.truncate(depth);
        }
    }
}

/// Every (predicate, arity) an OAC's precondition and effect use, in order of appearance.
pub(super) fn predicates_of(definition: &ActionDefinition) -> Vec<(String, usize)> {
    let mut out = Vec::new();
    if definition.plannable {
        // Both texts passed the parser when the document was checked.
        if let Ok(formula) = pks::parse_formula(&definition.precondition) {
            formula_atoms(&formula, &mut out);
        }
        if let Ok(effects) = pks::parse_effects(&definition.effect) {
            effects.iter().for_each(|e| effect_atoms(e, &mut out));
        }
    }
    out
}

fn push_atom(atom: &pks::Atom, out: &mut Vec<(String, usize)>) {
    if !out.iter().any(|(p, a)| *p == atom.pred && *a == atom.args.len()) {
        out.push((atom.pred.clone(), atom.args.len()));
    }
}

pub(super) fn formula_atoms(formula: &Formula, out: &mut Vec<(String, usize)>) {
    match formula {
        Formula::K(Lit::Pos(a) | Lit::Neg(a)) | Formula::NotK(Lit::Pos(a) | Lit::Neg(a)) => push_atom(a, out),
        Formula::Kw(a) | Formula::NotKw(a) => push_atom(a, out),
        Formula::And(items) | Formula::Or(items) => items.iter().for_each(|f| formula_atoms(f, out)),
        Formula::ExistsK(_, body) | Formula::ForallK(_, body) => formula_atoms(body, out),
        _ => {}
    }
}

fn effect_atoms(effect: &Effect, out: &mut Vec<(String, usize)>) {
    match effect {
        Effect::Add(_, item) | Effect::Del(_, item) => match item {
            EffectLit::Atom(a) | EffectLit::NotAtom(a) => push_atom(a, out),
            EffectLit::Exclusive(atoms) => atoms.iter().for_each(|a| push_atom(a, out)),
            EffectLit::Assign(..) | EffectLit::Function(_) => {}
        },
        Effect::When(condition, effects) => {
            formula_atoms(condition, out);
            effects.iter().for_each(|e| effect_atoms(e, out));
        }
        Effect::ForallK(_, body) => effect_atoms(body, out),
    }
}
