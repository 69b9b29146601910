//! Checking a super-OAC's `sequence`: each entry is `name(arg, …)`, a sub-OAC
//! called with the parent's parameters (or `self`). Whether the sub-OAC exists and
//! takes that many arguments is a cross-document check.

use spoac_ipc_schema::{Name, OAC_MAX_PARAMS, SUB_OAC_CAPACITY};

use super::doc::{Doc, identifier_error};
use super::{Reference, Scope};
use crate::ltm::json::{Member, Node};
use crate::ltm::report::ProblemKind;
use crate::ltm::rules::{ArgRef, SubOac};
use spoac_ipc_schema::keys::ids;

/// The sub-OACs of a `sequence` array; `None` when it has problems (all reported).
/// Every entry is remembered in `references` for the cross-checks.
pub(super) fn read_sequence(
    doc: &mut Doc<'_>,
    scope: &Scope<'_>,
    sequence: &Member,
    references: &mut Vec<Reference>,
) -> Option<Vec<SubOac>> {
    let items = doc.string_array(&sequence.value, "sequence")?;
    let mut ok = true;
    if items.len() > SUB_OAC_CAPACITY {
        doc.report(
            sequence.value.pos,
            ProblemKind::Capacity { what: "sequence".into(), found: items.len(), capacity: SUB_OAC_CAPACITY },
        );
        ok = false;
    }
    if items.is_empty() {
        doc.invalid(sequence.value.pos, "sequence", "must name at least one sub-OAC");
        ok = false;
    }
    let mut steps = Vec::new();
    for (index, item) in items.iter().enumerate() {
        match sub_oac(doc, scope, item, index, references) {
            Some(step) => steps.push(step),
            None => ok = false,
        }
    }
    ok.then_some(steps)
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
        if *arg == ids::SELF {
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

/// Splits `name(a, b)` into its name and arguments with their character offsets
/// (through the one call parser of the contracts); the problem, if any, as
/// (offset, message).
fn parse_call(text: &str) -> (Call, Option<(usize, String)>) {
    let parsed = match spoac_ipc_schema::call::parse_call(text) {
        Ok(parsed) => parsed,
        Err(error) => {
            let empty = Call { name: (0, String::new()), args: Vec::new() };
            return (empty, Some((error.column - 1, format!("expected {}", error.expected))));
        }
    };
    let call = Call {
        name: (parsed.column - 1, parsed.name.to_owned()),
        args: parsed.args.iter().map(|a| (a.column - 1, a.text.to_owned())).collect(),
    };
    if let Some(message) = identifier_error(parsed.name) {
        let offset = call.name.0;
        return (call, Some((offset, format!("OAC name {message}"))));
    }
    (call, None)
}
