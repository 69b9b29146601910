//! Checking one OAC document: its name and parameters, the default outcome
//! (`action`, `config`, `sequence`), its `match` rules and its planner side
//! (`precondition` and `effect`, PKS text).

use std::path::Path;

use spoac_ipc_schema::docs::ActionDefinition;
use spoac_ipc_schema::{Name, OAC_MAX_PARAMS};

use super::doc::{Doc, PksText, parse_root};
use super::matching::match_rules;
use super::pks::{check_effect_text, check_formula_text};
use super::sequence::read_sequence;
use super::value::{check_config_keys, read_config};
use super::{OacDoc, Reference, Scope};
use crate::ltm::json::{Member, Node, Pos};
use crate::ltm::report::{DocKind, Problem, ProblemKind};
use crate::ltm::rules::{CompiledOac, Outcome};
use crate::ltm::{KNOWN_ACTIONS, SUPER_OAC_ACTION};
use spoac_ipc_schema::keys::ids;

/// Top-level keys of an OAC document.
const OAC_KEYS: &[&str] =
    &["name", "description", "params", "action", "config", "sequence", "match", "precondition", "effect"];
/// Keys of a match rule besides the subjects (parameter names and `self`).
const RULE_OUTCOME_KEYS: &[&str] = &["action", "config", "sequence"];
/// Where the top-level keys are, for problems.
const CONTEXT: &str = "OAC document";

/// Checks one OAC document; `None` when it has problems (all reported).
pub(crate) fn check_oac(file: &Path, text: &str, problems: &mut Vec<Problem>) -> Option<OacDoc> {
    let mut doc = Doc::new(file, problems);
    let root = parse_root(&mut doc, text, DocKind::Oac)?;
    let members = root.as_object()?;
    let [name, description, params, action, config, sequence, matches, precondition, effect] =
        doc.fields(members, OAC_KEYS, CONTEXT)[..]
    else {
        unreachable!("fields returns one slot per allowed key")
    };
    let name_member = doc.require(name, "name", root.pos, CONTEXT);
    let oac_name = name_member.and_then(|m| doc.identifier(&m.value, "OAC name")).unwrap_or("?").to_owned();
    if let Some(m) = description {
        doc.string(&m.value, "description");
    }
    let param_names =
        doc.require(params, "params", root.pos, CONTEXT).map_or_else(Vec::new, |m| read_params(&mut doc, m));
    let scope = Scope { oac: &oac_name, params: &param_names };

    // The default outcome.
    if action.is_none() {
        doc.report(root.pos, ProblemKind::MissingKey { key: "action", context: CONTEXT.into() });
    }
    let mut references = Vec::new();
    let mut default = outcome(&mut doc, &scope, [action, config, sequence], None, &mut references);
    let default_pos = action.map_or(root.pos, |m| m.value.pos);
    let default_ok = default.as_mut().is_some_and(|d| check_outcome(&mut doc, &scope, d, default_pos, "the default"));

    let rules = matches
        .map_or_else(Vec::new, |m| match_rules(&mut doc, &scope, m, default.as_ref(), default_ok, &mut references));
    let (pre, eff) = planner_side(&mut doc, &scope, &root, precondition, effect);

    if !doc.is_clean() {
        return None;
    }
    let (default, name_member) = (default?, name_member?);
    let plannable = pre.is_some() && eff.is_some();
    Some(OacDoc {
        file: file.to_owned(),
        name_pos: name_member.value.pos,
        definition: ActionDefinition {
            name: oac_name,
            params: param_names.clone(),
            precondition: pre.map(|p| p.text).unwrap_or_default(),
            effect: eff.map(|e| e.text).unwrap_or_default(),
            plannable,
        },
        compiled: CompiledOac { param_count: param_names.len(), default: default.outcome, rules },
        references,
    })
}

/// The parameter names of `params`: identifiers, neither reserved nor repeated.
fn read_params(doc: &mut Doc<'_>, params: &Member) -> Vec<String> {
    let mut names: Vec<String> = Vec::new();
    let Some(items) = doc.string_array(&params.value, "params") else { return names };
    if items.len() > OAC_MAX_PARAMS {
        doc.report(
            params.value.pos,
            ProblemKind::Capacity { what: "params".into(), found: items.len(), capacity: OAC_MAX_PARAMS },
        );
    }
    for item in items {
        let Some(p) = doc.identifier(item, "parameter") else { continue };
        if p == ids::SELF || RULE_OUTCOME_KEYS.contains(&p) {
            doc.invalid(item.pos, format!("parameter {p:?}"), "is reserved (self, action, config, sequence)");
        } else if names.iter().any(|q| q == p) {
            doc.invalid(item.pos, format!("parameter {p:?}"), "appears twice");
        } else {
            names.push(p.to_owned());
        }
    }
    names
}

/// The `precondition` and `effect` (both or neither), checked as PKS text whose
/// variables are the OAC's parameters.
fn planner_side(
    doc: &mut Doc<'_>,
    scope: &Scope<'_>,
    root: &Node,
    precondition: Option<&Member>,
    effect: Option<&Member>,
) -> (Option<PksText>, Option<PksText>) {
    let pre = precondition.and_then(|m| doc.pks_text(&m.value, "precondition"));
    let eff = effect.and_then(|m| doc.pks_text(&m.value, "effect"));
    match (precondition, effect) {
        (Some(_), None) => doc.report(
            precondition.map_or(root.pos, |m| m.key_pos),
            ProblemKind::MissingKey { key: "effect", context: "an OAC with a precondition".into() },
        ),
        (None, Some(_)) => doc.report(
            effect.map_or(root.pos, |m| m.key_pos),
            ProblemKind::MissingKey { key: "precondition", context: "an OAC with an effect".into() },
        ),
        _ => {}
    }
    if let Some(pre) = &pre {
        check_formula_text(doc, pre, "precondition", Some(scope));
    }
    if let Some(eff) = &eff {
        check_effect_text(doc, eff, "effect", Some(scope));
    }
    (pre, eff)
}

/// An outcome as read, with where each of its config values is written, for
/// problems about them (`config_pos[i]` is the position of `outcome.config[i]`).
#[derive(Debug, Clone)]
pub(super) struct ReadOutcome {
    pub outcome: Outcome,
    pub config_pos: Vec<Pos>,
}

/// Reads `[action, config, sequence]` (of the document or of a rule), on top of
/// `base` (the default outcome, for rules).
pub(super) fn outcome(
    doc: &mut Doc<'_>,
    scope: &Scope<'_>,
    [action, config, sequence]: [Option<&Member>; 3],
    base: Option<&ReadOutcome>,
    references: &mut Vec<Reference>,
) -> Option<ReadOutcome> {
    let mut ok = true;
    let action_name = match action {
        Some(m) => action_name(doc, &m.value),
        None => base.map(|b| b.outcome.action),
    };
    ok &= action_name.is_some();

    let mut read = match base {
        Some(base) => base.clone(),
        None => ReadOutcome {
            outcome: Outcome { action: Name::EMPTY, config: Vec::new(), sequence: Vec::new() },
            config_pos: Vec::new(),
        },
    };
    if let Some(m) = config {
        ok &= read_config(doc, m, &mut read);
    }
    if let Some(m) = sequence {
        match read_sequence(doc, scope, m, references) {
            Some(steps) => read.outcome.sequence = steps,
            None => ok = false,
        }
    }
    read.outcome.action = action_name?;
    ok.then_some(read)
}

/// An `action`: one the executive has a skill for.
fn action_name(doc: &mut Doc<'_>, node: &Node) -> Option<Name> {
    match doc.string(node, "action") {
        Some(a) if KNOWN_ACTIONS.contains(&a) => Name::new(a).ok(),
        Some(a) => {
            doc.report(node.pos, ProblemKind::UnknownAction { action: a.to_owned(), known: KNOWN_ACTIONS.join(", ") });
            None
        }
        None => None,
    }
}

/// Rules that hold between an outcome's action, its configuration and its sequence.
pub(super) fn check_outcome(
    doc: &mut Doc<'_>,
    scope: &Scope<'_>,
    read: &mut ReadOutcome,
    pos: Pos,
    context: &str,
) -> bool {
    let mut ok = true;
    let outcome = &read.outcome;
    let is_super = outcome.action == SUPER_OAC_ACTION;
    if is_super && outcome.sequence.is_empty() {
        doc.invalid(pos, format!("{context} action {SUPER_OAC_ACTION}"), "needs a \"sequence\" of sub-OACs");
        ok = false;
    }
    if !is_super && !outcome.sequence.is_empty() {
        doc.invalid(
            pos,
            format!("{context} action {}", outcome.action),
            format!("has a \"sequence\", which only {SUPER_OAC_ACTION} runs"),
        );
        ok = false;
    }
    ok &= check_config_keys(doc, read, pos, context, scope.oac);
    ok
}
