//! Reading and checking the documents of a library: one JSON file per OAC and per
//! scenario. Each file is checked on its own first (JSON, keys, types, PKS syntax,
//! actions, match rules), then across files (duplicate names, super-OAC sequences
//! and scenarios naming OACs, cycles). A document with any problem is left out;
//! every other document loads, and every problem is reported with its position.

use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

use spoac_ipc_schema::docs::{ActionDefinition, DecayHorizon, GoalTemplate, ScenarioDefinition, SymbolArity};
use spoac_ipc_schema::{CONFIG_CAPACITY, Name, OAC_MAX_PARAMS, SUB_OAC_CAPACITY, Value};
use spoac_planner::pks::{self, Effect, EffectLit, Formula, Lit, Term};

use super::json::{self, Json, JsonString, Member, Node, Pos};
use super::report::{DocKind, Problem, ProblemKind};
use super::rules::{ArgRef, CmpOp, CompiledOac, Condition, Expected, Outcome, Rule, SubOac, Subject};
use super::{
    ACTION_CONFIG_KEYS, KNOWN_ACTIONS, KNOWN_ACTIVITY_CONTROLLERS, KNOWN_PERCEPTION_HANDLERS, SUPER_OAC_ACTION,
};
use crate::stm::{DECAY_TABLE_CAPACITY, SELF_ID};

/// Top-level keys of an OAC document.
pub(crate) const OAC_KEYS: &[&str] =
    &["name", "description", "params", "action", "config", "sequence", "match", "precondition", "effect"];
/// Keys of a match rule besides the subjects (parameter names and `self`).
const RULE_OUTCOME_KEYS: &[&str] = &["action", "config", "sequence"];
/// Top-level keys of a scenario document.
pub(crate) const SCENARIO_KEYS: &[&str] = &[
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
const GOAL_KEYS: &[&str] = &["name", "formula"];
const CMP_KEYS: &[&str] = &["cmp", "val"];

/// A checked OAC document.
#[derive(Debug)]
pub(crate) struct OacDoc {
    pub file: PathBuf,
    pub name_pos: Pos,
    pub definition: ActionDefinition,
    pub compiled: CompiledOac,
    /// Every sub-OAC named in a sequence (default or rule), for the cross-checks.
    pub references: Vec<Reference>,
}

/// A checked scenario document.
#[derive(Debug)]
pub(crate) struct ScenarioDoc {
    pub file: PathBuf,
    pub name_pos: Pos,
    pub definition: ScenarioDefinition,
    pub references: Vec<Reference>,
}

/// An OAC named by another document.
#[derive(Debug, Clone)]
pub(crate) struct Reference {
    pub oac: String,
    /// Arguments given (sequences); `None` for a scenario's list.
    pub arity: Option<usize>,
    pub pos: Pos,
}

/// The problems of one document so far.
struct Doc<'a> {
    file: &'a Path,
    problems: &'a mut Vec<Problem>,
    count_at_start: usize,
}

impl<'a> Doc<'a> {
    fn new(file: &'a Path, problems: &'a mut Vec<Problem>) -> Doc<'a> {
        let count_at_start = problems.len();
        Doc { file, problems, count_at_start }
    }

    fn report(&mut self, pos: Pos, kind: ProblemKind) {
        self.problems.push(Problem::new(self.file, pos, kind));
    }

    fn is_clean(&self) -> bool {
        self.problems.len() == self.count_at_start
    }

    fn wrong_type(&mut self, node: &Node, what: impl Into<String>, expected: &'static str) {
        self.report(node.pos, ProblemKind::WrongType { what: what.into(), expected, found: node.kind() });
    }

    fn invalid(&mut self, pos: Pos, what: impl Into<String>, message: impl Into<String>) {
        self.report(pos, ProblemKind::InvalidValue { what: what.into(), message: message.into() });
    }

    /// The members of `members` named in `allowed`, indexed like `allowed`; reports
    /// unknown and duplicate keys.
    fn fields<'n>(&mut self, members: &'n [Member], allowed: &[&str], context: &str) -> Vec<Option<&'n Member>> {
        let mut found: Vec<Option<&Member>> = vec![None; allowed.len()];
        for member in members {
            match allowed.iter().position(|k| *k == member.key) {
                Some(i) => match found[i] {
                    Some(first) => self.report(
                        member.key_pos,
                        ProblemKind::DuplicateKey { key: member.key.clone(), first_line: first.key_pos.line },
                    ),
                    None => found[i] = Some(member),
                },
                None => self.report(
                    member.key_pos,
                    ProblemKind::UnknownKey {
                        key: member.key.clone(),
                        context: context.to_owned(),
                        expected: allowed.join(", "),
                    },
                ),
            }
        }
        found
    }

    fn require<'n>(
        &mut self,
        member: Option<&'n Member>,
        key: &'static str,
        pos: Pos,
        context: &str,
    ) -> Option<&'n Member> {
        if member.is_none() {
            self.report(pos, ProblemKind::MissingKey { key, context: context.to_owned() });
        }
        member
    }

    fn string<'n>(&mut self, node: &'n Node, what: &str) -> Option<&'n str> {
        let text = node.as_str();
        if text.is_none() {
            self.wrong_type(node, what, "a string");
        }
        text
    }

    /// An identifier (OAC, action, parameter, symbol name): non-empty, at most
    /// `NAME_CAPACITY` bytes, letters, digits, `_` and `-`, not starting with a digit or `-`.
    fn identifier<'n>(&mut self, node: &'n Node, what: &str) -> Option<&'n str> {
        let text = self.string(node, what)?;
        match identifier_error(text) {
            None => Some(text),
            Some(message) => {
                self.invalid(node.pos, format!("{what} {text:?}"), message);
                None
            }
        }
    }

    fn string_array<'n>(&mut self, node: &'n Node, what: &str) -> Option<Vec<&'n Node>> {
        let Some(items) = node.as_array() else {
            self.wrong_type(node, what, "an array of strings");
            return None;
        };
        let mut ok = true;
        for item in items {
            if item.as_str().is_none() {
                self.wrong_type(item, format!("an entry of {what}"), "a string");
                ok = false;
            }
        }
        ok.then(|| items.iter().collect())
    }

    /// PKS text: one string, or an array of strings (lines, joined with `\n`).
    fn pks_text(&mut self, node: &Node, what: &str) -> Option<PksText> {
        match &node.value {
            Json::String(s) => Some(PksText { text: s.text.clone(), pieces: vec![(1, s.clone())], pos: node.pos }),
            Json::Array(items) => {
                let mut text = String::new();
                let mut pieces = Vec::new();
                let mut line = 1;
                for item in items {
                    let Some(s) = item.as_string() else {
                        self.wrong_type(item, format!("a line of {what}"), "a string");
                        return None;
                    };
                    if !pieces.is_empty() {
                        text.push('\n');
                    }
                    text.push_str(&s.text);
                    pieces.push((line, s.clone()));
                    line += s.line_count();
                }
                Some(PksText { text, pieces, pos: node.pos })
            }
            _ => {
                self.wrong_type(node, what, "a string or an array of lines");
                None
            }
        }
    }
}

fn identifier_error(text: &str) -> Option<String> {
    let mut chars = text.chars();
    match chars.next() {
        None => return Some("must not be empty".into()),
        Some(c) if !(c.is_alphabetic() || c == '_') => {
            return Some("must start with a letter or '_'".into());
        }
        _ => {}
    }
    if let Some(bad) = text.chars().find(|c| !(c.is_alphanumeric() || *c == '_' || *c == '-')) {
        return Some(format!("contains {bad:?}; only letters, digits, '_' and '-' are allowed"));
    }
    if Name::new(text).is_err() {
        return Some(format!("is {} bytes long; at most {} fit", text.len(), spoac_ipc_schema::NAME_CAPACITY));
    }
    None
}

/// PKS text from a document, with the way back from a position in the text to the file.
#[derive(Debug, Clone)]
struct PksText {
    text: String,
    /// (first line of the piece in `text`, the JSON string it came from).
    pieces: Vec<(u32, JsonString)>,
    pos: Pos,
}

impl PksText {
    fn source_pos(&self, line: u32, column: u32) -> Pos {
        for (first_line, piece) in self.pieces.iter().rev() {
            if line >= *first_line {
                return piece.source_pos(line - first_line + 1, column);
            }
        }
        self.pos
    }

    /// The file position of character `offset` of the text.
    fn offset_pos(&self, offset: usize) -> Pos {
        let (mut line, mut column) = (1, 1);
        for c in self.text.chars().take(offset) {
            if c == '\n' {
                line += 1;
                column = 1;
            } else {
                column += 1;
            }
        }
        self.source_pos(line, column)
    }
}

/// Checks one OAC document; `None` when it has problems (all reported).
pub(crate) fn check_oac(file: &Path, text: &str, problems: &mut Vec<Problem>) -> Option<OacDoc> {
    let mut doc = Doc::new(file, problems);
    let root = parse_root(&mut doc, text, DocKind::Oac)?;
    let members = root.as_object()?;
    let [name, description, params, action, config, sequence, matches, precondition, effect] =
        doc.fields(members, OAC_KEYS, "OAC document")[..]
    else {
        unreachable!("fields returns one slot per allowed key")
    };
    let context = "OAC document";
    let name_member = doc.require(name, "name", root.pos, context);
    let oac_name = name_member.and_then(|m| doc.identifier(&m.value, "OAC name")).unwrap_or("?").to_owned();
    if let Some(m) = description {
        doc.string(&m.value, "description");
    }

    // Parameters.
    let mut param_names: Vec<String> = Vec::new();
    if let Some(m) = doc.require(params, "params", root.pos, context)
        && let Some(items) = doc.string_array(&m.value, "params")
    {
        if items.len() > OAC_MAX_PARAMS {
            doc.report(
                m.value.pos,
                ProblemKind::Capacity { what: "params".into(), found: items.len(), capacity: OAC_MAX_PARAMS },
            );
        }
        for item in items {
            let Some(p) = doc.identifier(item, "parameter") else { continue };
            if p == SELF_ID || RULE_OUTCOME_KEYS.contains(&p) {
                doc.invalid(item.pos, format!("parameter {p:?}"), "is reserved (self, action, config, sequence)");
            } else if param_names.iter().any(|q| q == p) {
                doc.invalid(item.pos, format!("parameter {p:?}"), "appears twice");
            } else {
                param_names.push(p.to_owned());
            }
        }
    }
    let scope = Scope { oac: &oac_name, params: &param_names };

    // The default outcome.
    if action.is_none() {
        doc.report(root.pos, ProblemKind::MissingKey { key: "action", context: context.into() });
    }
    let mut references = Vec::new();
    let default = outcome(&mut doc, &scope, action, config, sequence, None, &mut references);
    let default_pos = action.map_or(root.pos, |m| m.value.pos);
    let default_ok = default.as_ref().is_some_and(|d| check_outcome(&mut doc, d, default_pos, "the default"));

    // Match rules.
    let mut rules = Vec::new();
    if let Some(m) = matches {
        match m.value.as_array() {
            None => doc.wrong_type(&m.value, "match", "an array of rules"),
            Some(items) => {
                for (index, item) in items.iter().enumerate() {
                    if let Some(rule) =
                        match_rule(&mut doc, &scope, item, index, default.as_ref(), default_ok, &mut references)
                    {
                        rules.push(rule);
                    }
                }
            }
        }
    }

    // Planner side.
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
        check_formula_text(&mut doc, pre, "precondition", Some(&scope));
    }
    if let Some(eff) = &eff {
        check_effect_text(&mut doc, eff, "effect", Some(&scope));
    }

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
        compiled: CompiledOac { param_count: param_names.len(), default, rules },
        references,
    })
}

struct Scope<'s> {
    oac: &'s str,
    params: &'s [String],
}

impl Scope<'_> {
    fn params_list(&self) -> String {
        if self.params.is_empty() { "none".into() } else { self.params.join(", ") }
    }

    fn unknown(&self, context: String, name: &str) -> ProblemKind {
        ProblemKind::UnknownParameter {
            context,
            name: name.to_owned(),
            oac: self.oac.to_owned(),
            params: self.params_list(),
        }
    }
}

/// Reads `action`, `config` and `sequence` (of the document or of a rule), on top
/// of `base` (the default outcome, for rules).
fn outcome(
    doc: &mut Doc<'_>,
    scope: &Scope<'_>,
    action: Option<&Member>,
    config: Option<&Member>,
    sequence: Option<&Member>,
    base: Option<&Outcome>,
    references: &mut Vec<Reference>,
) -> Option<Outcome> {
    let mut ok = true;
    let action_name = match action {
        Some(m) => match doc.string(&m.value, "action") {
            Some(a) if KNOWN_ACTIONS.contains(&a) => Name::new(a).ok(),
            Some(a) => {
                doc.report(
                    m.value.pos,
                    ProblemKind::UnknownAction { action: a.to_owned(), known: KNOWN_ACTIONS.join(", ") },
                );
                None
            }
            None => None,
        },
        None => base.map(|b| b.action),
    };
    ok &= action_name.is_some();

    let mut entries: Vec<(Name, Value)> = base.map(|b| b.config.clone()).unwrap_or_default();
    if let Some(m) = config {
        match m.value.as_object() {
            None => {
                doc.wrong_type(&m.value, "config", "an object of key: value");
                ok = false;
            }
            Some(members) => {
                let mut seen: Vec<&Member> = Vec::new();
                for member in members {
                    if let Some(first) = seen.iter().find(|f| f.key == member.key) {
                        doc.report(
                            member.key_pos,
                            ProblemKind::DuplicateKey { key: member.key.clone(), first_line: first.key_pos.line },
                        );
                        ok = false;
                        continue;
                    }
                    seen.push(member);
                    let Ok(key) = Name::new(&member.key) else {
                        doc.invalid(member.key_pos, format!("config key {:?}", member.key), "longer than 31 bytes");
                        ok = false;
                        continue;
                    };
                    let Some(value) = config_value(doc, &member.value, &member.key) else {
                        ok = false;
                        continue;
                    };
                    match entries.iter_mut().find(|(k, _)| *k == key) {
                        Some(entry) => entry.1 = value,
                        None => entries.push((key, value)),
                    }
                }
                if entries.len() > CONFIG_CAPACITY {
                    doc.report(
                        m.value.pos,
                        ProblemKind::Capacity {
                            what: "config".into(),
                            found: entries.len(),
                            capacity: CONFIG_CAPACITY,
                        },
                    );
                    ok = false;
                }
            }
        }
    }

    let steps = match sequence {
        None => base.map(|b| b.sequence.clone()).unwrap_or_default(),
        Some(m) => match doc.string_array(&m.value, "sequence") {
            None => {
                ok = false;
                Vec::new()
            }
            Some(items) => {
                if items.len() > SUB_OAC_CAPACITY {
                    doc.report(
                        m.value.pos,
                        ProblemKind::Capacity {
                            what: "sequence".into(),
                            found: items.len(),
                            capacity: SUB_OAC_CAPACITY,
                        },
                    );
                    ok = false;
                }
                if items.is_empty() {
                    doc.invalid(m.value.pos, "sequence", "must name at least one sub-OAC");
                    ok = false;
                }
                let mut steps = Vec::new();
                for (index, item) in items.iter().enumerate() {
                    match sub_oac(doc, scope, item, index, references) {
                        Some(step) => steps.push(step),
                        None => ok = false,
                    }
                }
                steps
            }
        },
    };
    let action = action_name?;
    ok.then_some(Outcome { action, config: entries, sequence: steps })
}

/// Rules that hold between an outcome's action, its configuration and its sequence.
fn check_outcome(doc: &mut Doc<'_>, outcome: &Outcome, pos: Pos, context: &str) -> bool {
    let mut ok = true;
    let is_super = outcome.action == SUPER_OAC_ACTION;
    if is_super && outcome.sequence.is_empty() {
        doc.invalid(pos, format!("{context} action SuperOAC"), "needs a \"sequence\" of sub-OACs");
        ok = false;
    }
    if !is_super && !outcome.sequence.is_empty() {
        doc.invalid(
            pos,
            format!("{context} action {}", outcome.action),
            "has a \"sequence\", which only SuperOAC runs",
        );
        ok = false;
    }
    for spec in ACTION_CONFIG_KEYS.iter().filter(|s| outcome.action == s.action) {
        match outcome.config.iter().find(|(k, _)| *k == spec.key) {
            None if spec.required => {
                doc.invalid(
                    pos,
                    format!("{context} action {}", spec.action),
                    format!("needs config {:?}: one of {}", spec.key, spec.values.join(", ")),
                );
                ok = false;
            }
            None => {}
            Some((_, Value::Symbol(v))) if spec.values.contains(&v.as_str()) => {}
            Some((_, value)) => {
                doc.invalid(
                    pos,
                    format!("{context} config {:?} of {}", spec.key, spec.action),
                    format!("is {value:?}; expected one of {}", spec.values.join(", ")),
                );
                ok = false;
            }
        }
    }
    ok
}

fn config_value(doc: &mut Doc<'_>, node: &Node, key: &str) -> Option<Value> {
    const EXPECTED: &str = "a boolean, a number, a string or an array of 3 numbers";
    match &node.value {
        Json::Bool(b) => Some(Value::Bool(*b)),
        Json::Number(n) => Some(match n.as_i64() {
            Some(i) if n.is_integer() => Value::Int(i),
            _ => Value::Float(n.as_f64()),
        }),
        Json::String(s) => match Name::new(&s.text) {
            Ok(name) => Some(Value::Symbol(name)),
            Err(_) => {
                doc.invalid(node.pos, format!("config value {key:?}"), "a string value is longer than 31 bytes");
                None
            }
        },
        Json::Array(items) if items.len() == 3 => {
            let mut v = [0f32; 3];
            for (slot, item) in v.iter_mut().zip(items) {
                match &item.value {
                    Json::Number(n) => *slot = n.as_f64() as f32,
                    _ => {
                        doc.wrong_type(item, format!("a component of config value {key:?}"), "a number");
                        return None;
                    }
                }
            }
            Some(Value::Vec3(v))
        }
        _ => {
            doc.wrong_type(node, format!("config value {key:?}"), EXPECTED);
            None
        }
    }
}

/// One sequence entry: `"open-complete-not-looking(l, h)"`.
fn sub_oac(
    doc: &mut Doc<'_>,
    scope: &Scope<'_>,
    node: &Node,
    index: usize,
    references: &mut Vec<Reference>,
) -> Option<SubOac> {
    let s = node.as_string()?;
    let at = |offset: usize| s.source_pos(1, offset as u32 + 1);
    let context = format!("sequence entry {}", index + 1);
    let (call, problem) = parse_call(&s.text);
    if let Some((offset, message)) = problem {
        doc.invalid(at(offset), format!("{context} {:?}", s.text), message);
        return None;
    }
    let Call { name, args } = call;
    let mut resolved = Vec::new();
    let mut ok = true;
    for (offset, arg) in &args {
        if *arg == SELF_ID {
            resolved.push(ArgRef::Robot);
        } else if let Some(i) = scope.params.iter().position(|p| p == arg) {
            resolved.push(ArgRef::Param(i));
        } else {
            doc.report(at(*offset), scope.unknown(context.clone(), arg));
            ok = false;
        }
    }
    if args.len() > OAC_MAX_PARAMS {
        doc.report(
            node.pos,
            ProblemKind::Capacity { what: format!("{context} arguments"), found: args.len(), capacity: OAC_MAX_PARAMS },
        );
        ok = false;
    }
    references.push(Reference { oac: name.1.clone(), arity: Some(args.len()), pos: at(name.0) });
    let oac = Name::new(&name.1).ok()?;
    ok.then_some(SubOac { oac, args: resolved })
}

struct Call {
    /// (character offset, text).
    name: (usize, String),
    args: Vec<(usize, String)>,
}

/// Splits `name(a, b)` into its name and arguments with their character offsets;
/// the problem, if any, as (offset, message).
fn parse_call(text: &str) -> (Call, Option<(usize, String)>) {
    let chars: Vec<char> = text.chars().collect();
    let mut call = Call { name: (0, String::new()), args: Vec::new() };
    let mut i = 0;
    let skip = |i: &mut usize| {
        while *i < chars.len() && chars[*i].is_whitespace() {
            *i += 1;
        }
    };
    let word = |i: &mut usize| -> (usize, String) {
        let start = *i;
        while *i < chars.len() && (chars[*i].is_alphanumeric() || chars[*i] == '_' || chars[*i] == '-') {
            *i += 1;
        }
        (start, chars[start..*i].iter().collect())
    };
    let fail = |call, offset: usize, message: &str| (call, Some((offset, message.to_owned())));
    skip(&mut i);
    call.name = word(&mut i);
    if call.name.1.is_empty() {
        return fail(call, i, "expected an OAC name, as in \"look-around()\" or \"open-complete-not-looking(l, h)\"");
    }
    if let Some(message) = identifier_error(&call.name.1) {
        let offset = call.name.0;
        return fail(call, offset, &format!("OAC name {message}"));
    }
    skip(&mut i);
    if chars.get(i) != Some(&'(') {
        return fail(call, i, "expected '(' after the OAC name (write \"look-around()\" for no arguments)");
    }
    i += 1;
    skip(&mut i);
    if chars.get(i) == Some(&')') {
        i += 1;
    } else {
        loop {
            skip(&mut i);
            let arg = word(&mut i);
            if arg.1.is_empty() {
                return fail(call, i, "expected a parameter name");
            }
            call.args.push(arg);
            skip(&mut i);
            match chars.get(i) {
                Some(',') => i += 1,
                Some(')') => {
                    i += 1;
                    break;
                }
                _ => return fail(call, i, "expected ',' or ')'"),
            }
        }
    }
    skip(&mut i);
    if i < chars.len() {
        return fail(call, i, "unexpected text after ')'");
    }
    (call, None)
}

fn match_rule(
    doc: &mut Doc<'_>,
    scope: &Scope<'_>,
    node: &Node,
    index: usize,
    default: Option<&Outcome>,
    default_ok: bool,
    references: &mut Vec<Reference>,
) -> Option<Rule> {
    let context = format!("match rule {}", index + 1);
    let Some(members) = node.as_object() else {
        doc.wrong_type(node, context, "an object");
        return None;
    };
    let mut ok = true;
    let mut conditions = Vec::new();
    let (mut action, mut config, mut sequence) = (None, None, None);
    let mut seen: Vec<&Member> = Vec::new();
    for member in members {
        if let Some(first) = seen.iter().find(|f| f.key == member.key) {
            doc.report(
                member.key_pos,
                ProblemKind::DuplicateKey { key: member.key.clone(), first_line: first.key_pos.line },
            );
            ok = false;
            continue;
        }
        seen.push(member);
        match member.key.as_str() {
            "action" => action = Some(member),
            "config" => config = Some(member),
            "sequence" => sequence = Some(member),
            subject_name => {
                let subject = if subject_name == SELF_ID {
                    Subject::Robot
                } else if let Some(i) = scope.params.iter().position(|p| p == subject_name) {
                    Subject::Param(i)
                } else {
                    doc.report(member.key_pos, scope.unknown(context.clone(), subject_name));
                    ok = false;
                    continue;
                };
                ok &= subject_conditions(doc, subject, subject_name, &member.value, &mut conditions);
            }
        }
    }
    if conditions.is_empty() && ok {
        doc.invalid(node.pos, &context, "has no condition: name a parameter or \"self\" with the properties to match");
        ok = false;
    }
    if action.is_none() && config.is_none() && sequence.is_none() {
        doc.invalid(node.pos, &context, "selects nothing: give \"action\", \"config\" or \"sequence\"");
        ok = false;
    }
    let base = default?;
    let outcome = outcome(doc, scope, action, config, sequence, Some(base), references)?;
    let pos = action.or(config).or(sequence).map_or(node.pos, |m| m.value.pos);
    if default_ok {
        ok &= check_outcome(doc, &outcome, pos, &context);
    }
    ok.then_some(Rule { conditions, outcome })
}

/// `{"ivt.name": "burti", "battery": {"cmp": "<", "val": 10}}` for one subject.
fn subject_conditions(
    doc: &mut Doc<'_>,
    subject: Subject,
    subject_name: &str,
    node: &Node,
    out: &mut Vec<Condition>,
) -> bool {
    let Some(members) = node.as_object() else {
        doc.wrong_type(node, format!("the properties of {subject_name:?}"), "an object of property: value");
        return false;
    };
    if members.is_empty() {
        doc.invalid(node.pos, format!("the properties of {subject_name:?}"), "name at least one property");
        return false;
    }
    let mut ok = true;
    let mut seen: Vec<&Member> = Vec::new();
    for member in members {
        if let Some(first) = seen.iter().find(|f| f.key == member.key) {
            doc.report(
                member.key_pos,
                ProblemKind::DuplicateKey { key: member.key.clone(), first_line: first.key_pos.line },
            );
            ok = false;
            continue;
        }
        seen.push(member);
        let Ok(key) = Name::new(&member.key) else {
            doc.invalid(member.key_pos, format!("property {:?}", member.key), "longer than 31 bytes");
            ok = false;
            continue;
        };
        let what = format!("property {:?} of {subject_name:?}", member.key);
        let (op, value_node) = match &member.value.value {
            Json::Object(cmp) => {
                let [op, val] = doc.fields(cmp, CMP_KEYS, "a cmp expression")[..] else {
                    unreachable!("one slot per key")
                };
                let (Some(op), Some(val)) = (op, val) else {
                    doc.invalid(member.value.pos, &what, "a cmp expression needs \"cmp\" and \"val\"");
                    ok = false;
                    continue;
                };
                let Some(op_text) = doc.string(&op.value, "cmp") else {
                    ok = false;
                    continue;
                };
                let Some(parsed) = CmpOp::parse(op_text) else {
                    doc.invalid(op.value.pos, format!("cmp {op_text:?}"), "expected one of <, <=, >, >=, ==, !=");
                    ok = false;
                    continue;
                };
                (parsed, &val.value)
            }
            _ => (CmpOp::Eq, &member.value),
        };
        let expected = match &value_node.value {
            Json::Bool(b) => Expected::Bool(*b),
            Json::Number(n) => Expected::Number(n.as_f64()),
            Json::String(s) => match Name::new(&s.text) {
                Ok(name) => Expected::Name(name),
                Err(_) => {
                    doc.invalid(value_node.pos, &what, "the value is longer than 31 bytes");
                    ok = false;
                    continue;
                }
            },
            _ => {
                doc.wrong_type(value_node, &what, "a string, a number, a boolean or {\"cmp\": …, \"val\": …}");
                ok = false;
                continue;
            }
        };
        if op.is_ordering() && !matches!(expected, Expected::Number(_)) {
            doc.invalid(value_node.pos, &what, "<, <=, > and >= compare numbers only");
            ok = false;
            continue;
        }
        out.push(Condition { subject, key, op, expected });
    }
    ok
}

fn parse_root(doc: &mut Doc<'_>, text: &str, kind: DocKind) -> Option<Node> {
    let root = match json::parse(text) {
        Ok(root) => root,
        Err(e) => {
            doc.report(e.pos, ProblemKind::BadJson { message: e.message });
            return None;
        }
    };
    if root.as_object().is_none() {
        doc.wrong_type(&root, format!("an {kind} document"), "a JSON object");
        return None;
    }
    Some(root)
}

fn check_formula_text(doc: &mut Doc<'_>, text: &PksText, field: &str, scope: Option<&Scope<'_>>) {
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

fn check_effect_text(doc: &mut Doc<'_>, text: &PksText, field: &str, scope: Option<&Scope<'_>>) {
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
fn find_word(text: &str, word: &str) -> Option<usize> {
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

/// Checks one scenario document; `None` when it has problems (all reported).
pub(crate) fn check_scenario(file: &Path, text: &str, problems: &mut Vec<Problem>) -> Option<ScenarioDoc> {
    let mut doc = Doc::new(file, problems);
    let root = parse_root(&mut doc, text, DocKind::Scenario)?;
    let members = root.as_object()?;
    let [name, description, controllers, handlers, predicates, functions, oacs, goals, decay, update_rules, background] =
        doc.fields(members, SCENARIO_KEYS, "scenario document")[..]
    else {
        unreachable!("fields returns one slot per allowed key")
    };
    let context = "scenario document";
    let name_member = doc.require(name, "name", root.pos, context);
    let scenario_name = name_member.and_then(|m| doc.identifier(&m.value, "scenario name")).unwrap_or("?").to_owned();
    if let Some(m) = description {
        doc.string(&m.value, "description");
    }
    let mut components = |member: Option<&Member>, key: &'static str, what: &'static str, known: &[&str]| {
        let mut names = Vec::new();
        let Some(m) = doc.require(member, key, root.pos, context) else { return names };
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
    };
    let activity_controllers =
        components(controllers, "activity_controllers", "activity controller", KNOWN_ACTIVITY_CONTROLLERS);
    let perception_handlers =
        components(handlers, "perception_handlers", "perception handler", KNOWN_PERCEPTION_HANDLERS);

    let mut symbols = |member: Option<&Member>, key: &'static str| {
        let mut out = Vec::new();
        let Some(m) = doc.require(member, key, root.pos, context) else { return out };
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
    };
    let predicates = symbols(predicates, "predicates");
    let functions = symbols(functions, "functions");
    for f in &functions {
        if predicates.iter().any(|p| p.name == f.name) {
            let pos = name_member.map_or(root.pos, |m| m.value.pos);
            doc.invalid(pos, format!("symbol {:?}", f.name), "is both a predicate and a function");
        }
    }

    let mut references = Vec::new();
    let mut oac_names = Vec::new();
    if let Some(m) = doc.require(oacs, "oacs", root.pos, context) {
        for item in doc.string_array(&m.value, "oacs").unwrap_or_default() {
            let Some(oac) = doc.identifier(item, "OAC name") else { continue };
            if oac_names.iter().any(|n| n == oac) {
                doc.invalid(item.pos, format!("OAC {oac:?}"), "appears twice");
                continue;
            }
            oac_names.push(oac.to_owned());
            references.push(Reference { oac: oac.to_owned(), arity: None, pos: item.pos });
        }
    }

    let mut goal_templates = Vec::new();
    if let Some(m) = doc.require(goals, "goals", root.pos, context) {
        match m.value.as_array() {
            None => doc.wrong_type(&m.value, "goals", "an array of {\"name\": …, \"formula\": …}"),
            Some(items) => {
                for item in items {
                    if let Some(goal) = goal(&mut doc, item, &goal_templates, &predicates) {
                        goal_templates.push(goal);
                    }
                }
            }
        }
    }

    let mut decay_horizons = Vec::new();
    if let Some(m) = decay {
        match m.value.as_object() {
            None => doc.wrong_type(&m.value, "decay_ms", "an object of STM key: horizon in ms"),
            Some(entries) => {
                if entries.len() > DECAY_TABLE_CAPACITY {
                    doc.report(
                        m.value.pos,
                        ProblemKind::Capacity {
                            what: "decay_ms".into(),
                            found: entries.len(),
                            capacity: DECAY_TABLE_CAPACITY,
                        },
                    );
                }
                for entry in entries {
                    if Name::new(&entry.key).is_err() || entry.key.is_empty() {
                        doc.invalid(entry.key_pos, format!("STM key {:?}", entry.key), "must be 1 to 31 bytes");
                        continue;
                    }
                    if decay_horizons.iter().any(|d: &DecayHorizon| d.key == entry.key) {
                        doc.invalid(entry.key_pos, format!("STM key {:?}", entry.key), "appears twice");
                        continue;
                    }
                    let horizon = match &entry.value.value {
                        Json::Number(n) if n.is_integer() => n.as_i64().and_then(|h| u32::try_from(h).ok()),
                        _ => None,
                    };
                    match horizon {
                        Some(horizon_ms) => decay_horizons.push(DecayHorizon { key: entry.key.clone(), horizon_ms }),
                        None => doc.wrong_type(
                            &entry.value,
                            format!("the decay horizon of {:?}", entry.key),
                            "a whole number of ms from 0 (never decays) to 4294967295",
                        ),
                    }
                }
            }
        }
    }

    let mut rules = Vec::new();
    if let Some(m) = update_rules {
        match m.value.as_array() {
            None => doc.wrong_type(&m.value, "update_rules", "an array of PKS effect texts"),
            Some(items) => {
                for (index, item) in items.iter().enumerate() {
                    let field = format!("update rule {}", index + 1);
                    if let Some(text) = doc.pks_text(item, &field) {
                        check_effect_text(&mut doc, &text, &field, None);
                        rules.push(text.text);
                    }
                }
            }
        }
    }

    // Background knowledge: facts the robot knows from experience rather than
    // perception (the juice is kept in the fridge), each a PKS atom.
    let mut background_facts = Vec::new();
    if let Some(m) = background {
        match m.value.as_array() {
            None => doc.wrong_type(
                &m.value,
                "background",
                "an array of PKS facts such as \"objLocation(applejuice, Fridge)\"",
            ),
            Some(items) => {
                for (index, item) in items.iter().enumerate() {
                    let field = format!("background fact {}", index + 1);
                    if let Some(text) = doc.pks_text(item, &field) {
                        let fact = text.text.trim().to_owned();
                        let well_formed = !fact.is_empty()
                            && !fact.contains('?')
                            && matches!(
                                spoac_planner::pks::parse_formula(&format!("K({fact})")),
                                Ok(spoac_planner::pks::Formula::K(_))
                            );
                        if well_formed {
                            background_facts.push(fact);
                        } else {
                            doc.invalid(
                                item.pos,
                                field,
                                "must be one ground PKS fact such as objLocation(applejuice, Fridge)",
                            );
                        }
                    }
                }
            }
        }
    }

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
            goals: goal_templates,
            update_rules: rules,
            decay_horizons,
            background: background_facts,
        },
        references,
    })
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

/// The library's documents after the per-file checks.
pub(crate) struct Checked {
    pub oacs: Vec<OacDoc>,
    pub scenarios: Vec<ScenarioDoc>,
    /// Names of OAC documents that failed their own checks (as far as readable).
    pub rejected_oacs: HashSet<String>,
}

/// The top-level `"name"` of a document, if it is readable at all.
pub(crate) fn document_name(text: &str) -> Option<String> {
    let root = json::parse(text).ok()?;
    let member = root.as_object()?.iter().find(|m| m.key == "name")?;
    member.value.as_str().map(str::to_owned)
}

/// Cross-document checks: duplicate names, sequences and scenarios that name OACs
/// (that exist, with the right arity), super-OAC cycles. Leaves out the documents
/// with problems, repeating until what is left is consistent (a super-OAC whose
/// sub-OAC was left out is left out too).
pub(crate) fn cross_check(mut checked: Checked, problems: &mut Vec<Problem>) -> Checked {
    let mut rejected_oacs = std::mem::take(&mut checked.rejected_oacs);

    // Duplicate names: the first file (in path order) keeps the name.
    let mut first: HashMap<String, (PathBuf, Pos)> = HashMap::new();
    checked.oacs.retain(|oac| match first.get(&oac.definition.name) {
        Some((file, pos)) => {
            problems.push(Problem::new(
                &oac.file,
                oac.name_pos,
                ProblemKind::DuplicateName {
                    kind: DocKind::Oac,
                    name: oac.definition.name.clone(),
                    first: format!("{}:{pos}", file.display()),
                },
            ));
            false
        }
        None => {
            first.insert(oac.definition.name.clone(), (oac.file.clone(), oac.name_pos));
            true
        }
    });
    let mut first: HashMap<String, (PathBuf, Pos)> = HashMap::new();
    checked.scenarios.retain(|scenario| match first.get(&scenario.definition.name) {
        Some((file, pos)) => {
            problems.push(Problem::new(
                &scenario.file,
                scenario.name_pos,
                ProblemKind::DuplicateName {
                    kind: DocKind::Scenario,
                    name: scenario.definition.name.clone(),
                    first: format!("{}:{pos}", file.display()),
                },
            ));
            false
        }
        None => {
            first.insert(scenario.definition.name.clone(), (scenario.file.clone(), scenario.name_pos));
            true
        }
    });

    // Sequences, to a fixed point.
    loop {
        let arity: HashMap<&str, usize> =
            checked.oacs.iter().map(|o| (o.definition.name.as_str(), o.definition.params.len())).collect();
        let mut bad: Vec<usize> = Vec::new();
        for (index, oac) in checked.oacs.iter().enumerate() {
            let before = problems.len();
            for reference in &oac.references {
                let referrer = || format!("the super-OAC sequence of {}", oac.definition.name);
                match arity.get(reference.oac.as_str()) {
                    None => problems.push(Problem::new(
                        &oac.file,
                        reference.pos,
                        ProblemKind::UnknownOac {
                            referrer: referrer(),
                            oac: reference.oac.clone(),
                            reason: missing_reason(&rejected_oacs, &reference.oac),
                        },
                    )),
                    Some(&expected) if reference.arity.is_some_and(|found| found != expected) => {
                        problems.push(Problem::new(
                            &oac.file,
                            reference.pos,
                            ProblemKind::WrongArity {
                                oac: reference.oac.clone(),
                                expected,
                                found: reference.arity.unwrap_or_default(),
                            },
                        ))
                    }
                    Some(_) => {}
                }
            }
            if problems.len() > before {
                bad.push(index);
            }
        }
        bad.extend(cycles(&checked.oacs, problems));
        if bad.is_empty() {
            break;
        }
        bad.sort_unstable();
        bad.dedup();
        for index in bad.into_iter().rev() {
            rejected_oacs.insert(checked.oacs.remove(index).definition.name);
        }
    }

    // Scenarios: the OACs they name exist, and every predicate those OACs use is exposed.
    let known: HashMap<&str, &ActionDefinition> =
        checked.oacs.iter().map(|o| (o.definition.name.as_str(), &o.definition)).collect();
    checked.scenarios.retain(|scenario| {
        let before = problems.len();
        for reference in &scenario.references {
            if let Some(definition) = known.get(reference.oac.as_str()) {
                for (predicate, arity) in predicates_of(definition) {
                    let exposed = scenario.definition.predicates.iter().find(|p| p.name == predicate);
                    if exposed.is_some_and(|p| usize::from(p.arity) == arity) {
                        continue;
                    }
                    problems.push(Problem::new(
                        &scenario.file,
                        reference.pos,
                        ProblemKind::UnexposedPredicate {
                            user: format!("OAC {}", definition.name),
                            predicate,
                            arity,
                            exposed: exposed.map(|p| p.arity),
                        },
                    ));
                }
            } else {
                problems.push(Problem::new(
                    &scenario.file,
                    reference.pos,
                    ProblemKind::UnknownOac {
                        referrer: format!("scenario {}", scenario.definition.name),
                        oac: reference.oac.clone(),
                        reason: missing_reason(&rejected_oacs, &reference.oac),
                    },
                ));
            }
        }
        problems.len() == before
    });
    checked
}

/// Every (predicate, arity) an OAC's precondition and effect use, in order of appearance.
fn predicates_of(definition: &ActionDefinition) -> Vec<(String, usize)> {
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

fn formula_atoms(formula: &Formula, out: &mut Vec<(String, usize)>) {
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

fn missing_reason(rejected: &HashSet<String>, oac: &str) -> &'static str {
    if rejected.contains(oac) { "was not loaded because of its own problems" } else { "is not in the library" }
}

/// Indices of the OACs on a super-OAC cycle (each cycle reported once, at its
/// first member in path order).
fn cycles(oacs: &[OacDoc], problems: &mut Vec<Problem>) -> Vec<usize> {
    let index: HashMap<&str, usize> = oacs.iter().enumerate().map(|(i, o)| (o.definition.name.as_str(), i)).collect();
    let edges: Vec<Vec<usize>> =
        oacs.iter().map(|o| o.references.iter().filter_map(|r| index.get(r.oac.as_str()).copied()).collect()).collect();
    let mut on_cycle = vec![false; oacs.len()];
    for start in 0..oacs.len() {
        if on_cycle[start] {
            continue;
        }
        // Depth-first search for a path back to `start`.
        let mut path = vec![start];
        let mut next = vec![0usize];
        let mut visited = vec![false; oacs.len()];
        while let Some(&node) = path.last() {
            let edge = next.last_mut().expect("parallel to path");
            if let Some(&target) = edges[node].get(*edge) {
                *edge += 1;
                if target == start {
                    let names: Vec<&str> =
                        path.iter().chain([&start]).map(|&i| oacs[i].definition.name.as_str()).collect();
                    let reference = oacs[start].references.iter().find(|r| {
                        index.get(r.oac.as_str()).is_some_and(|&i| i == path.get(1).copied().unwrap_or(start))
                    });
                    problems.push(Problem::new(
                        &oacs[start].file,
                        reference.map_or(oacs[start].name_pos, |r| r.pos),
                        ProblemKind::SuperOacCycle { cycle: names.join(" -> ") },
                    ));
                    for &i in &path {
                        on_cycle[i] = true;
                    }
                    break;
                }
                if !visited[target] {
                    visited[target] = true;
                    path.push(target);
                    next.push(0);
                }
            } else {
                path.pop();
                next.pop();
            }
        }
    }
    (0..oacs.len()).filter(|&i| on_cycle[i]).collect()
}
