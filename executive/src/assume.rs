//! Facts the operator tells the robot, at start-up (`--assume`) or at run time
//! (the `assume` command on `cea/commands`): `inHand(cup1, rightHand)`,
//! `!handEmpty(rightHand)`.
//!
//! The thesis's second task (5.4) starts "with the robot already holding cup1":
//! nothing the robot senses says *which* object its closed hand holds (IVT does
//! not recognise held objects), so the knowledge has to come from outside, as it
//! would from the task before or from the operator. An assumption is written
//! into STM once, after the perception handlers' start-up, in the same encoding
//! the planner reads (`p(x)` = `x.p` true, `!p(x)` = `x.p` false, `p(x, y)` =
//! `x.p` → `y`), and from then on perception and skills own it like any fact.

use spoac_ipc_schema::call::{Arg, parse_call};
use spoac_ipc_schema::{CapacityError, CeaCommand, Name, OacInstance, Value};
use spoac_memory::{Stm, StmError};

/// One fact told at start-up.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Assumption {
    /// The object the fact is about (the predicate's first argument).
    pub object: Name,
    /// The STM key (the predicate's name).
    pub key: Name,
    /// `Bool(true)`, `Bool(false)` or `Ref(second argument)`.
    pub value: Value,
}

impl Assumption {
    /// The fact an `assume` command carries (see [`spoac_ipc_schema::CeaCommandKind::Assume`]);
    /// `None` when it is not one STM can hold. Allocation-free (the loop calls it).
    pub fn of_command(fact: &OacInstance) -> Option<Assumption> {
        let name = fact.name.as_str();
        let (negated, key) = match name.strip_prefix('!') {
            Some(rest) => (true, rest),
            None => (false, name),
        };
        let plain = |s: &str| !s.is_empty() && s.bytes().all(|b| b.is_ascii_alphanumeric() || b"-_.".contains(&b));
        if !plain(key) {
            return None;
        }
        let key = Name::new(key).ok()?;
        match (fact.params(), negated) {
            ([object], _) if plain(object.as_str()) => {
                Some(Assumption { object: *object, key, value: Value::Bool(!negated) })
            }
            ([object, target], false) if plain(object.as_str()) && plain(target.as_str()) => {
                Some(Assumption { object: *object, key, value: Value::Ref(*target) })
            }
            _ => None,
        }
    }

    /// Writes the fact into `stm` (at start-up, after the perception handlers' start).
    pub fn tell(&self, stm: &mut Stm, now_ns: u64) -> Result<(), StmError> {
        stm.set(self.object.as_str(), self.key.as_str(), self.value, now_ns)
    }

    /// The `assume` command that tells this fact.
    pub fn command(&self, sequence: u64) -> Result<CeaCommand, CapacityError> {
        let object = self.object.as_str();
        match self.value {
            Value::Ref(target) => CeaCommand::assume(sequence, self.key.as_str(), &[object, target.as_str()], true),
            Value::Bool(false) => CeaCommand::assume(sequence, self.key.as_str(), &[object], false),
            // Assumptions are made only of true, false or an object.
            _ => CeaCommand::assume(sequence, self.key.as_str(), &[object], true),
        }
    }
}

/// An assumption that is not a ground fact the STM can hold.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("assumption {text:?}, column {column}: {message}")]
pub struct AssumptionError {
    /// The text given.
    pub text: String,
    /// 1-based column of the problem.
    pub column: usize,
    /// What was expected.
    pub message: String,
}

/// Parses `[!]predicate(object[, object])` (the call syntax of
/// [`spoac_ipc_schema::call`]); a malformed fact names the column of its problem.
pub fn parse_assumption(text: &str) -> Result<Assumption, AssumptionError> {
    let error = |byte: usize, message: String| AssumptionError {
        text: text.to_owned(),
        column: text[..byte.min(text.len())].chars().count() + 1,
        message,
    };
    let start = text.len() - text.trim_start().len();
    let negated = text[start..].starts_with('!');
    let offset = if negated { start + 1 } else { start };
    let call = parse_call(&text[offset..]).map_err(|e| AssumptionError {
        text: text.to_owned(),
        column: text[..offset].chars().count() + e.column,
        message: call_message(e.expected),
    })?;
    // Columns of the call's parts, in the whole text.
    let column_of = |call_column: usize| text[..offset].chars().count() + call_column;
    let at = |call_column: usize, message: &str| AssumptionError {
        text: text.to_owned(),
        column: column_of(call_column),
        message: message.to_owned(),
    };
    let key = Name::new(call.name).map_err(|_| at(call.column, "predicate names have at most 31 bytes"))?;
    let object = |arg: &Arg<'_>| {
        if arg.text.starts_with('?') {
            return Err(at(arg.column, "expected an object name, not a variable (a told fact is ground)"));
        }
        Name::new(arg.text).map_err(|_| at(arg.column, "object names have at most 31 bytes"))
    };
    match (call.args.as_slice(), negated) {
        ([only], _) => Ok(Assumption { object: object(only)?, key, value: Value::Bool(!negated) }),
        ([first, second], false) => Ok(Assumption { object: object(first)?, key, value: Value::Ref(object(second)?) }),
        ([_, _], true) => {
            Err(error(start, "a negated fact with two objects cannot be told (STM keeps one value per key)".to_owned()))
        }
        _ => {
            let open = text.find('(').unwrap_or(text.len());
            Err(error(open + 1, "expected one or two objects".to_owned()))
        }
    }
}

/// The message of a call syntax error, in the words of a fact.
fn call_message(expected: &str) -> String {
    if expected.starts_with("a name") {
        "expected a predicate name (letters, digits, `-`, `_`, `.`)".to_owned()
    } else if expected.starts_with("an argument") {
        "expected an object name (letters, digits, `-`, `_`, `.`)".to_owned()
    } else if expected.starts_with("nothing after") {
        "nothing may follow the closing `)`".to_owned()
    } else {
        format!("expected {expected}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_told_fact_survives_the_trip_through_an_assume_command() {
        for text in ["inHand(cup1, rightHand)", "!handEmpty(rightHand)", "isObject(cup1)"] {
            let told = parse_assumption(text).unwrap();
            let command = told.command(7).unwrap();
            assert_eq!(command.kind, spoac_ipc_schema::CeaCommandKind::Assume);
            assert_eq!(Assumption::of_command(&command.action), Some(told), "{text}");
        }
    }

    #[test]
    fn assume_commands_with_facts_stm_cannot_hold_are_not_facts() {
        let fact = |name: &str, params: &[&str]| {
            let mut oac = OacInstance::NONE;
            oac.name = Name::new(name).unwrap();
            for p in params {
                oac.push_param(Name::new(p).unwrap()).unwrap();
            }
            Assumption::of_command(&oac)
        };
        assert!(fact("", &["cup1"]).is_none(), "no predicate");
        assert!(fact("!", &["cup1"]).is_none(), "only the negation");
        assert!(fact("in Hand", &["cup1"]).is_none(), "not a plain name");
        assert!(fact("isObject", &[]).is_none(), "no object");
        assert!(fact("p", &["a", "b", "c"]).is_none(), "three objects");
        assert!(fact("!inHand", &["cup1", "rightHand"]).is_none(), "a negated two-object fact");
        assert!(fact("isObject", &["cup 1"]).is_none(), "not a plain object name");
    }

    #[test]
    fn facts_of_one_and_two_objects_and_negations_parse() {
        let held = parse_assumption("inHand(cup1, rightHand)").unwrap();
        assert_eq!((held.object.as_str(), held.key.as_str()), ("cup1", "inHand"));
        assert_eq!(held.value, Value::Ref(Name::new("rightHand").unwrap()));
        let full = parse_assumption("  !handEmpty( rightHand ) ").unwrap();
        assert_eq!((full.object.as_str(), full.value), ("rightHand", Value::Bool(false)));
        assert_eq!(parse_assumption("isObject(cup1)").unwrap().value, Value::Bool(true));
    }

    #[test]
    fn malformed_assumptions_name_the_column() {
        let cases = [
            ("inHand cup1", 8, "expected `(`"),
            ("(cup1)", 1, "predicate name"),
            ("inHand(cup1, )", 14, "object name"),
            ("inHand(cup1", 12, "expected `)`"),
            ("inHand(cup1) x", 14, "nothing may follow"),
            ("!inHand(cup1, rightHand)", 1, "negated fact with two objects"),
            ("on(a, b, c)", 4, "one or two objects"),
            ("isObject(an-object-name-that-is-far-too-long-for-stm)", 10, "at most 31 bytes"),
            ("", 1, "expected `(`"),
            ("in Hand(cup1)", 3, "predicate name"),
            ("  !(cup1)", 4, "predicate name"),
            ("inHand(cu p1, rightHand)", 10, "object name"),
            ("inHand(, rightHand)", 8, "object name"),
            ("isObject()", 10, "one or two objects"),
            ("isObject(?x)", 10, "not a variable"),
            ("  !inHand(cup1, rightHand)", 3, "negated fact with two objects"),
            ("a-predicate-name-that-is-far-too-long(cup1)", 1, "at most 31 bytes"),
        ];
        for (text, column, message) in cases {
            let e = parse_assumption(text).expect_err(text);
            assert_eq!(e.column, column, "{text}: {e}");
            assert!(e.to_string().contains(message), "{text}: {e}");
        }
    }
}
