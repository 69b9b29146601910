//! JSON values as the values they stand for: an outcome's `config` entries
//! ([`Value`]) checked against the registry of action-configuration keys, and the
//! value a `match` condition compares against ([`Expected`]).

use spoac_ipc_schema::{CONFIG_CAPACITY, Name, Value};

use super::doc::Doc;
use crate::ltm::ACTION_CONFIG_KEYS;
use crate::ltm::json::{Json, Member, Node, Pos};
use crate::ltm::report::ProblemKind;
use crate::ltm::rules::{Expected, Outcome};

/// Reads a `config` object into `entries` (a rule's entries replace the default's
/// of the same key); false when it has problems (all reported).
pub(super) fn read_config(doc: &mut Doc<'_>, config: &Member, entries: &mut Vec<(Name, Value)>) -> bool {
    let Some(members) = config.value.as_object() else {
        doc.wrong_type(&config.value, "config", "an object of key: value");
        return false;
    };
    let mut ok = true;
    let mut seen: Vec<&Member> = Vec::new();
    for member in members {
        if !doc.first_of_its_key(&mut seen, member) {
            ok = false;
            continue;
        }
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
            config.value.pos,
            ProblemKind::Capacity { what: "config".into(), found: entries.len(), capacity: CONFIG_CAPACITY },
        );
        ok = false;
    }
    ok
}

/// One `config` value: a boolean, an integer or other number, a string (a symbol)
/// or an array of three numbers.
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

/// The configuration keys the action of `outcome` reads ([`ACTION_CONFIG_KEYS`]):
/// the required ones are given and the values are ones the action accepts.
pub(super) fn check_config_keys(doc: &mut Doc<'_>, outcome: &Outcome, pos: Pos, context: &str) -> bool {
    let mut ok = true;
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

/// The value a `match` condition compares against: a boolean, a number or a name.
pub(super) fn expected_value(doc: &mut Doc<'_>, node: &Node, what: &str) -> Option<Expected> {
    match &node.value {
        Json::Bool(b) => Some(Expected::Bool(*b)),
        Json::Number(n) => Some(Expected::Number(n.as_f64())),
        Json::String(s) => match Name::new(&s.text) {
            Ok(name) => Some(Expected::Name(name)),
            Err(_) => {
                doc.invalid(node.pos, what, "the value is longer than 31 bytes");
                None
            }
        },
        _ => {
            doc.wrong_type(node, what, "a string, a number, a boolean or {\"cmp\": …, \"val\": …}");
            None
        }
    }
}
