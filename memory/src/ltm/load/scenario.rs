//! Checking one scenario document: the components it enables (activity
//! controllers, perception handlers), the predicates and functions it exposes to
//! the planner, its OACs, goals, STM decay horizons, update rules and background
//! knowledge.

use std::path::Path;

use spoac_ipc_schema::docs::{DecayHorizon, GoalTemplate, ScenarioDefinition, SymbolArity};
use spoac_ipc_schema::{Name, OAC_MAX_PARAMS};
use spoac_planner::pks;

use super::doc::{Doc, identifier_error, parse_root};
use super::pks::{check_effect_text, find_word, formula_atoms};
use super::{Reference, ScenarioDoc};
use crate::ltm::json::{Json, Member, Node, Pos};
use crate::ltm::report::{DocKind, Problem, ProblemKind};
use crate::ltm::{KNOWN_ACTIVITY_CONTROLLERS, KNOWN_PERCEPTION_HANDLERS};
use crate::stm::DECAY_TABLE_CAPACITY;

/// Top-level keys of a scenario document.
const SCENARIO_KEYS: &[&str] = &[
    "name",
    "description",
    "activity_controllers",
    "perception_handlers",
    "predicates",
    "functions",
    "oacs",
    "goals",
    "decay_ms",
    "update_rules",
    "background",
];
/// Keys of a goal.
const GOAL_KEYS: &[&str] = &["name", "formula"];
/// Where the top-level keys are, for problems.
const CONTEXT: &str = "scenario document";

/// Checks one scenario document; `None` when it has problems (all reported).
pub(crate) fn check_scenario(file: &Path, text: &str, problems: &mut Vec<Problem>) -> Option<ScenarioDoc> {
    let mut doc = Doc::new(file, problems);
    let root = parse_root(&mut doc, text, DocKind::Scenario)?;
    let members = root.as_object()?;
    let [name, description, controllers, handlers, predicates, functions, oacs, goals, decay, update_rules, background] =
        doc.fields(members, SCENARIO_KEYS, CONTEXT)[..]
    else {
        unreachable!("fields returns one slot per allowed key")
    };
    let name_member = doc.require(name, "name", root.pos, CONTEXT);
    let scenario_name = name_member.and_then(|m| doc.identifier(&m.value, "scenario name")).unwrap_or("?").to_owned();
    if let Some(m) = description {
        doc.string(&m.value, "description");
    }
    let activity_controllers = components(
        &mut doc,
        root.pos,
        controllers,
        ("activity_controllers", "activity controller"),
        KNOWN_ACTIVITY_CONTROLLERS,
    );
    let perception_handlers = components(
        &mut doc,
        root.pos,
        handlers,
        ("perception_handlers", "perception handler"),
        KNOWN_PERCEPTION_HANDLERS,
    );
    let predicates = symbols(&mut doc, root.pos, predicates, "predicates");
    let functions = symbols(&mut doc, root.pos, functions, "functions");
    for f in &functions {
        if predicates.iter().any(|p| p.name == f.name) {
            let pos = name_member.map_or(root.pos, |m| m.value.pos);
            doc.invalid(pos, format!("symbol {:?}", f.name), "is both a predicate and a function");
        }
    }
    let mut references = Vec::new();
    let oac_names = doc
        .require(oacs, "oacs", root.pos, CONTEXT)
        .map_or_else(Vec::new, |m| scenario_oacs(&mut doc, m, &mut references));
    let goals =
        doc.require(goals, "goals", root.pos, CONTEXT).map_or_else(Vec::new, |m| goals_of(&mut doc, m, &predicates));
    let decay_horizons = decay.map_or_else(Vec::new, |m| decay_horizons(&mut doc, m));
    let update_rules = update_rules.map_or_else(Vec::new, |m| update_rules_of(&mut doc, m));
    let background = background.map_or_else(Vec::new, |m| background_facts(&mut doc, m));

    if !doc.is_clean() {
        return None;
    }
    Some(ScenarioDoc {
        file: file.to_owned(),
        name_pos: name_member?.value.pos,
        definition: ScenarioDefinition {
            name: scenario_name,
            activity_controllers,
            perception_handlers,
            predicates,
            functions,
            oacs: oac_names,
            goals,
            update_rules,
            decay_horizons,
            background,
        },
        references,
    })
}

/// The component names of `member` (required, at `key`): each one of `known`, none twice.
fn components(
    doc: &mut Doc<'_>,
    root_pos: Pos,
    member: Option<&Member>,
    (key, what): (&'static str, &'static str),
    known: &[&str],
) -> Vec<String> {
    let mut names = Vec::new();
    let Some(m) = doc.require(member, key, root_pos, CONTEXT) else { return names };
    for item in doc.string_array(&m.value, key).unwrap_or_default() {
        let text = item.as_str().unwrap_or_default();
        if !known.contains(&text) {
            doc.report(
                item.pos,
                ProblemKind::UnknownComponent { what, name: text.to_owned(), known: known.join(", ") },
            );
        } else if names.iter().any(|n| n == text) {
            doc.invalid(item.pos, format!("{what} {text:?}"), "appears twice");
        } else {
            names.push(text.to_owned());
        }
    }
    names
}

/// The `name: arity` entries of `member` (required, at `key`: `predicates` or `functions`).
fn symbols(doc: &mut Doc<'_>, root_pos: Pos, member: Option<&Member>, key: &'static str) -> Vec<SymbolArity> {
    let mut out = Vec::new();
    let Some(m) = doc.require(member, key, root_pos, CONTEXT) else { return out };
    let Some(entries) = m.value.as_object() else {
        doc.wrong_type(&m.value, key, "an object of name: arity");
        return out;
    };
    for entry in entries {
        if let Some(message) = identifier_error(&entry.key) {
            doc.invalid(entry.key_pos, format!("{key} name {:?}", entry.key), message);
            continue;
        }
        if out.iter().any(|s: &SymbolArity| s.name == entry.key) {
            doc.invalid(entry.key_pos, format!("{key} name {:?}", entry.key), "appears twice");
            continue;
        }
        let arity = match &entry.value.value {
            Json::Number(n) if n.is_integer() => n.as_i64().and_then(|a| u8::try_from(a).ok()),
            _ => None,
        };
        match arity {
            Some(arity) if usize::from(arity) <= OAC_MAX_PARAMS => {
                out.push(SymbolArity { name: entry.key.clone(), arity })
            }
            _ => doc.wrong_type(&entry.value, format!("the arity of {:?}", entry.key), "an integer from 0 to 8"),
        }
    }
    out
}

/// The OAC names of `oacs`, none twice, each remembered in `references` for the cross-checks.
fn scenario_oacs(doc: &mut Doc<'_>, oacs: &Member, references: &mut Vec<Reference>) -> Vec<String> {
    let mut names: Vec<String> = Vec::new();
    for item in doc.string_array(&oacs.value, "oacs").unwrap_or_default() {
        let Some(oac) = doc.identifier(item, "OAC name") else { continue };
        if names.iter().any(|n| n == oac) {
            doc.invalid(item.pos, format!("OAC {oac:?}"), "appears twice");
            continue;
        }
        names.push(oac.to_owned());
        references.push(Reference { oac: oac.to_owned(), arity: None, pos: item.pos });
    }
    names
}

/// The goal templates of `goals`, each using only `exposed` predicates.
fn goals_of(doc: &mut Doc<'_>, goals: &Member, exposed: &[SymbolArity]) -> Vec<GoalTemplate> {
    let mut templates = Vec::new();
    match goals.value.as_array() {
        None => doc.wrong_type(&goals.value, "goals", "an array of {\"name\": …, \"formula\": …}"),
        Some(items) => {
            for item in items {
                if let Some(goal) = goal(doc, item, &templates, exposed) {
                    templates.push(goal);
                }
            }
        }
    }
    templates
}

/// The `decay_ms` object: STM key → horizon in ms.
fn decay_horizons(doc: &mut Doc<'_>, decay: &Member) -> Vec<DecayHorizon> {
    let mut horizons: Vec<DecayHorizon> = Vec::new();
    let Some(entries) = decay.value.as_object() else {
        doc.wrong_type(&decay.value, "decay_ms", "an object of STM key: horizon in ms");
        return horizons;
    };
    if entries.len() > DECAY_TABLE_CAPACITY {
        doc.report(
            decay.value.pos,
            ProblemKind::Capacity { what: "decay_ms".into(), found: entries.len(), capacity: DECAY_TABLE_CAPACITY },
        );
    }
    for entry in entries {
        if Name::new(&entry.key).is_err() || entry.key.is_empty() {
            doc.invalid(entry.key_pos, format!("STM key {:?}", entry.key), "must be 1 to 31 bytes");
            continue;
        }
        if horizons.iter().any(|d| d.key == entry.key) {
            doc.invalid(entry.key_pos, format!("STM key {:?}", entry.key), "appears twice");
            continue;
        }
        let horizon = match &entry.value.value {
            Json::Number(n) if n.is_integer() => n.as_i64().and_then(|h| u32::try_from(h).ok()),
            _ => None,
        };
        match horizon {
            Some(horizon_ms) => horizons.push(DecayHorizon { key: entry.key.clone(), horizon_ms }),
            None => doc.wrong_type(
                &entry.value,
                format!("the decay horizon of {:?}", entry.key),
                "a whole number of ms from 0 (never decays) to 4294967295",
            ),
        }
    }
    horizons
}

/// The `update_rules` array: PKS effect texts.
fn update_rules_of(doc: &mut Doc<'_>, update_rules: &Member) -> Vec<String> {
    let mut rules = Vec::new();
    let Some(items) = update_rules.value.as_array() else {
        doc.wrong_type(&update_rules.value, "update_rules", "an array of PKS effect texts");
        return rules;
    };
    for (index, item) in items.iter().enumerate() {
        let field = format!("update rule {}", index + 1);
        if let Some(text) = doc.pks_text(item, &field) {
            check_effect_text(doc, &text, &field, None);
            rules.push(text.text);
        }
    }
    rules
}

/// Background knowledge: facts the robot knows from experience rather than
/// perception (the juice is kept in the fridge), each a ground PKS atom.
fn background_facts(doc: &mut Doc<'_>, background: &Member) -> Vec<String> {
    let mut facts = Vec::new();
    let Some(items) = background.value.as_array() else {
        doc.wrong_type(
            &background.value,
            "background",
            "an array of PKS facts such as \"objLocation(applejuice, Fridge)\"",
        );
        return facts;
    };
    for (index, item) in items.iter().enumerate() {
        let field = format!("background fact {}", index + 1);
        let Some(text) = doc.pks_text(item, &field) else { continue };
        let fact = text.text.trim().to_owned();
        let well_formed = !fact.is_empty()
            && !fact.contains('?')
            && matches!(pks::parse_formula(&format!("K({fact})")), Ok(pks::Formula::K(_)));
        if well_formed {
            facts.push(fact);
        } else {
            doc.invalid(item.pos, field, "must be one ground PKS fact such as objLocation(applejuice, Fridge)");
        }
    }
    facts
}

fn goal(doc: &mut Doc<'_>, node: &Node, earlier: &[GoalTemplate], exposed: &[SymbolArity]) -> Option<GoalTemplate> {
    let Some(members) = node.as_object() else {
        doc.wrong_type(node, "a goal", "an object {\"name\": …, \"formula\": …}");
        return None;
    };
    let [name, formula] = doc.fields(members, GOAL_KEYS, "a goal")[..] else { unreachable!("one slot per key") };
    let name = doc.require(name, "name", node.pos, "a goal").and_then(|m| doc.identifier(&m.value, "goal name"));
    let formula = doc.require(formula, "formula", node.pos, "a goal").and_then(|m| doc.pks_text(&m.value, "goal"));
    let (name, formula) = (name?, formula?);
    if earlier.iter().any(|g| g.name == name) {
        doc.invalid(node.pos, format!("goal {name:?}"), "appears twice");
        return None;
    }
    // Placeholders become `_NAME` (same length, an identifier) so that the parser's
    // positions still point into the file.
    let mut placeholders = Vec::new();
    let chars: Vec<char> = formula.text.chars().collect();
    let mut checked = String::with_capacity(formula.text.len());
    let mut i = 0;
    while i < chars.len() {
        if chars[i] == '$' {
            let mut j = i + 1;
            while j < chars.len() && (chars[j].is_alphanumeric() || chars[j] == '_') {
                j += 1;
            }
            let placeholder: String = chars[i + 1..j].iter().collect();
            if placeholder.is_empty() {
                doc.invalid(
                    formula.offset_pos(i),
                    format!("goal {name:?}"),
                    "'$' must be followed by a placeholder name",
                );
                return None;
            }
            if !placeholders.contains(&placeholder) {
                placeholders.push(placeholder);
            }
            checked.push('_');
        } else {
            checked.push(chars[i]);
        }
        i += 1;
    }
    let field = format!("goal {name:?}");
    let parsed = match pks::parse_formula(&checked) {
        Ok(parsed) => parsed,
        Err(e) => {
            doc.report(formula.source_pos(e.line, e.column), ProblemKind::PksSyntax { field, message: e.message });
            return None;
        }
    };
    let mut atoms = Vec::new();
    formula_atoms(&parsed, &mut atoms);
    let mut ok = true;
    for (predicate, arity) in atoms {
        let found = exposed.iter().find(|p| p.name == predicate);
        if found.is_some_and(|p| usize::from(p.arity) == arity) {
            continue;
        }
        let pos = find_word(&formula.text, &predicate).map_or(formula.pos, |offset| formula.offset_pos(offset));
        doc.report(
            pos,
            ProblemKind::UnexposedPredicate {
                user: format!("goal {name}"),
                predicate,
                arity,
                exposed: found.map(|p| p.arity),
            },
        );
        ok = false;
    }
    if !ok {
        return None;
    }
    Some(GoalTemplate { name: name.to_owned(), formula: formula.text, placeholders })
}
