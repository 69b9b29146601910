//! Checking an OAC's `match` rules (thesis 4.4, listing 3): which subject (a
//! parameter or `self`) must have which properties, and the outcome the rule
//! selects on top of the default one.

use spoac_ipc_schema::Name;

use super::doc::Doc;
use super::oac::{ReadOutcome, check_outcome, outcome};
use super::value::expected_value;
use super::{Reference, Scope};
use crate::ltm::json::{Json, Member, Node};
use crate::ltm::rules::{CmpOp, Condition, Expected, Rule, Subject};
use spoac_ipc_schema::keys::ids;

/// Keys of a `cmp` expression.
const CMP_KEYS: &[&str] = &["cmp", "val"];

/// The rules of a `match` array, in order; the ones with problems are left out
/// (and reported).
pub(super) fn match_rules(
    doc: &mut Doc<'_>,
    scope: &Scope<'_>,
    matches: &Member,
    default: Option<&ReadOutcome>,
    default_ok: bool,
    references: &mut Vec<Reference>,
) -> Vec<Rule> {
    let Some(items) = matches.value.as_array() else {
        doc.wrong_type(&matches.value, "match", "an array of rules");
        return Vec::new();
    };
    items
        .iter()
        .enumerate()
        .filter_map(|(index, item)| match_rule(doc, scope, item, index, default, default_ok, references))
        .collect()
}

fn match_rule(
    doc: &mut Doc<'_>,
    scope: &Scope<'_>,
    node: &Node,
    index: usize,
    default: Option<&ReadOutcome>,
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
        if !doc.first_of_its_key(&mut seen, member) {
            ok = false;
            continue;
        }
        match member.key.as_str() {
            "action" => action = Some(member),
            "config" => config = Some(member),
            "sequence" => sequence = Some(member),
            subject_name => {
                let subject = if subject_name == ids::SELF {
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
    let mut read = outcome(doc, scope, [action, config, sequence], Some(base), references)?;
    let pos = action.or(config).or(sequence).map_or(node.pos, |m| m.value.pos);
    if default_ok {
        ok &= check_outcome(doc, scope, &mut read, pos, &context);
    }
    ok.then_some(Rule { conditions, outcome: read.outcome })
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
        if !doc.first_of_its_key(&mut seen, member) {
            ok = false;
            continue;
        }
        let Ok(key) = Name::new(&member.key) else {
            doc.invalid(member.key_pos, format!("property {:?}", member.key), "longer than 31 bytes");
            ok = false;
            continue;
        };
        let what = format!("property {:?} of {subject_name:?}", member.key);
        let Some((op, value_node)) = comparison(doc, member, &what) else {
            ok = false;
            continue;
        };
        let Some(expected) = expected_value(doc, value_node, &what) else {
            ok = false;
            continue;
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

/// The operator and the value node of a property condition: `{"cmp": "<", "val": 10}`,
/// or a plain value (compared with `==`).
fn comparison<'n>(doc: &mut Doc<'_>, member: &'n Member, what: &str) -> Option<(CmpOp, &'n Node)> {
    let Json::Object(cmp) = &member.value.value else { return Some((CmpOp::Eq, &member.value)) };
    let [op, val] = doc.fields(cmp, CMP_KEYS, "a cmp expression")[..] else { unreachable!("one slot per key") };
    let (Some(op), Some(val)) = (op, val) else {
        doc.invalid(member.value.pos, what, "a cmp expression needs \"cmp\" and \"val\"");
        return None;
    };
    let op_text = doc.string(&op.value, "cmp")?;
    let Some(parsed) = CmpOp::parse(op_text) else {
        doc.invalid(op.value.pos, format!("cmp {op_text:?}"), "expected one of <, <=, >, >=, ==, !=");
        return None;
    };
    Some((parsed, &val.value))
}
