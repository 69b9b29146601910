//! JSON values as the values they stand for: an outcome's `config` entries
//! ([`Value`]) checked against the registry of action-configuration keys
//! (`keys::ACTION_CONFIG_KEYS`: which keys an action reads, of which kind, which
//! symbols it accepts), and the value a `match` condition compares against
//! ([`Expected`]).

use spoac_ipc_schema::keys::{ConfigKeySpec, ValueKind};
use spoac_ipc_schema::{CONFIG_CAPACITY, Name, Value};

use super::doc::Doc;
use super::oac::ReadOutcome;
use crate::ltm::ACTION_CONFIG_KEYS;
use crate::ltm::json::{Json, Member, Node, Pos};
use crate::ltm::report::ProblemKind;
use crate::ltm::rules::Expected;

/// Reads a `config` object into `read` (a rule's entries replace the default's of
/// the same key); false when it has problems (all reported).
pub(super) fn read_config(doc: &mut Doc<'_>, config: &Member, read: &mut ReadOutcome) -> bool {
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
        let entries = &mut read.outcome.config;
        match entries.iter().position(|(k, _)| *k == key) {
            Some(i) => {
                entries[i].1 = value;
                read.config_pos[i] = member.value.pos;
            }
            None => {
                entries.push((key, value));
                read.config_pos.push(member.value.pos);
            }
        }
    }
    let count = read.outcome.config.len();
    if count > CONFIG_CAPACITY {
        doc.report(
            config.value.pos,
            ProblemKind::Capacity { what: "config".into(), found: count, capacity: CONFIG_CAPACITY },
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

/// The configuration keys the action of `read` reads ([`ACTION_CONFIG_KEYS`]): a
/// required key is given, and each value is of the key's kind (a symbol one of its
/// values). An integer given for a number key is stored as a float, the kind the
/// action reads. `context` says which outcome of OAC `oac` it is.
pub(super) fn check_config_keys(doc: &mut Doc<'_>, read: &mut ReadOutcome, pos: Pos, context: &str, oac: &str) -> bool {
    let mut ok = true;
    for spec in ACTION_CONFIG_KEYS.iter().filter(|s| read.outcome.action == s.action) {
        let Some(i) = read.outcome.config.iter().position(|(k, _)| *k == spec.key) else {
            if spec.required {
                doc.invalid(
                    pos,
                    format!("{context} action {}", spec.action),
                    format!("needs config {:?}: {}", spec.key, expected(spec)),
                );
                ok = false;
            }
            continue;
        };
        let value = &mut read.outcome.config[i].1;
        match accepted(spec, *value) {
            Some(accepted) => *value = accepted,
            None => {
                doc.report(
                    read.config_pos[i],
                    ProblemKind::ConfigValue {
                        oac: oac.to_owned(),
                        context: context.to_owned(),
                        action: spec.action.to_owned(),
                        key: spec.key.to_owned(),
                        found: written(*value),
                        expected: expected(spec),
                    },
                );
                ok = false;
            }
        }
    }
    ok
}

/// `value` as the action reads it, if `spec` accepts it.
fn accepted(spec: &ConfigKeySpec, value: Value) -> Option<Value> {
    match (spec.kind, value) {
        (ValueKind::Symbol, Value::Symbol(s)) if spec.values.is_empty() || spec.values.contains(&s.as_str()) => {
            Some(value)
        }
        (ValueKind::Float, Value::Float(_)) => Some(value),
        (ValueKind::Float, Value::Int(i)) => Some(Value::Float(i as f64)),
        (ValueKind::Bool, Value::Bool(_)) | (ValueKind::Vec3, Value::Vec3(_)) => Some(value),
        (ValueKind::Ref, Value::Symbol(_) | Value::Ref(_)) => Some(value),
        _ => None,
    }
}

/// What `spec` accepts, for problems.
fn expected(spec: &ConfigKeySpec) -> String {
    match spec.kind {
        ValueKind::Symbol if spec.values.is_empty() => "a string".to_owned(),
        ValueKind::Symbol => format!("one of {}", spec.values.join(", ")),
        ValueKind::Float => "a number".to_owned(),
        ValueKind::Bool => "true or false".to_owned(),
        ValueKind::Vec3 => "an array of 3 numbers".to_owned(),
        ValueKind::Ref => "an object id".to_owned(),
    }
}

/// A configuration value as it is written in a document.
fn written(value: Value) -> String {
    match value {
        Value::Bool(b) => b.to_string(),
        Value::Int(i) => i.to_string(),
        Value::Float(f) => f.to_string(),
        Value::Symbol(name) | Value::Ref(name) => format!("{name:?}"),
        Value::Vec3([x, y, z]) => format!("[{x}, {y}, {z}]"),
    }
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
