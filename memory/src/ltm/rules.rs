//! The compiled form of an OAC's `match` rules and the getActionConfig query over
//! it. Everything a query touches is resolved when the library loads: subjects are
//! parameter indices, keys and symbols are fixed-size [`Name`]s, each rule's
//! configuration is already merged with the default, and a super-OAC's sequence
//! holds argument indices. A query therefore only compares and copies — it never
//! allocates, formats or looks anything up by string in a map it could grow.

use core::mem::MaybeUninit;

use spoac_ipc_schema::{ActionConfigRequest, ActionConfigResponse, ConfigStatus, Name, OacInstance, StmObject, Value};

use spoac_ipc_schema::keys::ids;

const SELF_NAME: Name = Name::from_static(ids::SELF);

/// Whose property a condition tests.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Subject {
    /// The OAC's parameter at this index.
    Param(usize),
    /// The robot (`self`).
    Robot,
}

/// A comparison operator of a `cmp` expression.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum CmpOp {
    Lt,
    Le,
    Gt,
    Ge,
    Eq,
    Ne,
}

impl CmpOp {
    /// The operators as written in documents.
    pub(crate) const ALL: [(&'static str, CmpOp); 6] = [
        ("<", CmpOp::Lt),
        ("<=", CmpOp::Le),
        (">", CmpOp::Gt),
        (">=", CmpOp::Ge),
        ("==", CmpOp::Eq),
        ("!=", CmpOp::Ne),
    ];

    pub(crate) fn parse(s: &str) -> Option<CmpOp> {
        CmpOp::ALL.iter().find(|(text, _)| *text == s).map(|(_, op)| *op)
    }

    pub(crate) fn is_ordering(self) -> bool {
        matches!(self, CmpOp::Lt | CmpOp::Le | CmpOp::Gt | CmpOp::Ge)
    }
}

/// The value a condition compares against.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Expected {
    Bool(bool),
    Number(f64),
    /// Matches a `Symbol` or a `Ref` of the same name.
    Name(Name),
}

/// One test of one property of one object.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Condition {
    pub subject: Subject,
    pub key: Name,
    pub op: CmpOp,
    pub expected: Expected,
}

impl Condition {
    /// True when `object` has the property and it compares as asked. A missing
    /// object or property fails every operator, `!=` included; a value of another
    /// type is unequal (`!=` holds, ordering fails).
    fn holds(&self, object: Option<&StmObject>) -> bool {
        let Some(value) = object.and_then(|o| o.value(self.key.as_str())) else {
            return false;
        };
        let ordering = match (self.expected, value) {
            (Expected::Bool(e), Value::Bool(v)) => Some(v.cmp(&e)),
            (Expected::Number(e), Value::Int(v)) => (v as f64).partial_cmp(&e),
            (Expected::Number(e), Value::Float(v)) => v.partial_cmp(&e),
            (Expected::Name(e), Value::Symbol(v) | Value::Ref(v)) => {
                return match self.op {
                    CmpOp::Eq => v == e,
                    CmpOp::Ne => v != e,
                    _ => false,
                };
            }
            _ => None,
        };
        use core::cmp::Ordering::{Equal, Greater, Less};
        match (self.op, ordering) {
            (CmpOp::Eq, Some(o)) => o == Equal,
            (CmpOp::Ne, Some(o)) => o != Equal,
            (CmpOp::Ne, None) => true,
            (CmpOp::Lt, Some(o)) => o == Less,
            (CmpOp::Le, Some(o)) => o != Greater,
            (CmpOp::Gt, Some(o)) => o == Greater,
            (CmpOp::Ge, Some(o)) => o != Less,
            _ => false,
        }
    }
}

/// An argument of a sub-OAC: one of the parent's parameters, or `self`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum ArgRef {
    Param(usize),
    Robot,
}

/// One entry of a super-OAC sequence.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct SubOac {
    pub oac: Name,
    pub args: Vec<ArgRef>,
}

/// What a rule (or the default) selects: the action, its configuration and, for
/// `SuperOAC`, the sequence.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Outcome {
    pub action: Name,
    pub config: Vec<(Name, Value)>,
    pub sequence: Vec<SubOac>,
}

/// A rule: every condition must hold.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Rule {
    pub conditions: Vec<Condition>,
    pub outcome: Outcome,
}

/// An OAC's execution side, compiled.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct CompiledOac {
    pub param_count: usize,
    pub default: Outcome,
    pub rules: Vec<Rule>,
}

impl CompiledOac {
    /// Whether every condition of `rule` holds for `request`'s objects.
    fn holds(rule: &Rule, request: &ActionConfigRequest) -> bool {
        let params = request.oac.params();
        rule.conditions.iter().all(|condition| {
            let id = match condition.subject {
                Subject::Param(i) => params.get(i).map_or("", |n| n.as_str()),
                Subject::Robot => ids::SELF,
            };
            condition.holds(request.object(id))
        })
    }

    /// The rule that holds with the highest score (`score(index)`; ties, and
    /// rules of equal score, go to the earlier one), with its index. With every
    /// score equal this is the first rule that holds.
    fn select(&self, request: &ActionConfigRequest, score: &dyn Fn(usize) -> f64) -> Option<(usize, &Outcome)> {
        let mut best: Option<(usize, &Outcome, f64)> = None;
        for (index, rule) in self.rules.iter().enumerate() {
            if !Self::holds(rule, request) {
                continue;
            }
            let this = score(index);
            if best.is_none_or(|(_, _, b)| this > b) {
                best = Some((index, &rule.outcome, this));
            }
        }
        best.map(|(index, outcome, _)| (index, outcome))
    }

    /// Answers getActionConfig for `request` (whose name is this OAC's) in `slot`.
    pub(crate) fn configure<'a>(
        &self,
        request: &ActionConfigRequest,
        slot: &'a mut MaybeUninit<ActionConfigResponse>,
    ) -> &'a mut ActionConfigResponse {
        self.configure_ranked(request, slot, &|_| 0.0)
    }

    /// [`CompiledOac::configure`], choosing among the rules that hold by `score`.
    pub(crate) fn configure_ranked<'a>(
        &self,
        request: &ActionConfigRequest,
        slot: &'a mut MaybeUninit<ActionConfigResponse>,
        score: &dyn Fn(usize) -> f64,
    ) -> &'a mut ActionConfigResponse {
        if request.oac.params().len() != self.param_count {
            return slot.write(ActionConfigResponse::empty(request.request_id, ConfigStatus::WrongArity));
        }
        let (status, matched_rule, outcome) = match self.select(request, score) {
            Some((index, outcome)) => (ConfigStatus::Matched, index as i16, outcome),
            None => (ConfigStatus::Default, -1, &self.default),
        };
        let response = slot.write(ActionConfigResponse::empty(request.request_id, status));
        response.matched_rule = matched_rule;
        response.action = outcome.action;
        // The loader rejects documents whose config or sequence exceed the response's
        // capacities, so `TooLarge` is only a guard against a future loader bug.
        for (key, value) in &outcome.config {
            if response.push_config(*key, *value).is_err() {
                response.status = ConfigStatus::TooLarge;
            }
        }
        let params = request.oac.params();
        for sub in &outcome.sequence {
            // instance_id 0: the executive assigns ids when it queues the sub-OAC.
            let mut instance = OacInstance::NONE;
            instance.name = sub.oac;
            for arg in &sub.args {
                let object = match arg {
                    ArgRef::Param(i) => params[*i],
                    ArgRef::Robot => SELF_NAME,
                };
                if instance.push_param(object).is_err() {
                    response.status = ConfigStatus::TooLarge;
                }
            }
            if response.push_sub_oac(instance).is_err() {
                response.status = ConfigStatus::TooLarge;
            }
        }
        response
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn name(s: &str) -> Name {
        Name::new(s).unwrap()
    }

    fn object(props: &[(&str, Value)]) -> StmObject {
        let mut o = StmObject::new(name("o"));
        for (k, v) in props {
            o.set(name(k), *v, 0, 0).unwrap();
        }
        o
    }

    fn cond(op: CmpOp, expected: Expected) -> Condition {
        Condition { subject: Subject::Robot, key: name("battery"), op, expected }
    }

    #[test]
    fn numeric_comparisons_follow_the_operator() {
        let o = object(&[("battery", Value::Int(7))]);
        let ten = Expected::Number(10.0);
        assert!(cond(CmpOp::Lt, ten).holds(Some(&o)));
        assert!(cond(CmpOp::Le, ten).holds(Some(&o)));
        assert!(!cond(CmpOp::Gt, ten).holds(Some(&o)));
        assert!(!cond(CmpOp::Ge, ten).holds(Some(&o)));
        assert!(!cond(CmpOp::Eq, ten).holds(Some(&o)));
        assert!(cond(CmpOp::Ne, ten).holds(Some(&o)));
        assert!(cond(CmpOp::Eq, Expected::Number(7.0)).holds(Some(&o)));
        assert!(cond(CmpOp::Ge, Expected::Number(7.0)).holds(Some(&object(&[("battery", Value::Float(7.0))]))));
    }

    #[test]
    fn a_missing_property_or_object_fails_every_operator() {
        let empty = object(&[]);
        for (_, op) in CmpOp::ALL {
            assert!(!cond(op, Expected::Number(1.0)).holds(Some(&empty)), "{op:?}");
            assert!(!cond(op, Expected::Number(1.0)).holds(None), "{op:?}");
        }
    }

    #[test]
    fn names_match_symbols_and_refs_and_other_types_are_unequal() {
        let sym = object(&[("battery", Value::Symbol(name("low")))]);
        let reference = object(&[("battery", Value::Ref(name("low")))]);
        let low = Expected::Name(name("low"));
        assert!(cond(CmpOp::Eq, low).holds(Some(&sym)));
        assert!(cond(CmpOp::Eq, low).holds(Some(&reference)));
        assert!(!cond(CmpOp::Ne, low).holds(Some(&sym)));
        let number = object(&[("battery", Value::Int(3))]);
        assert!(!cond(CmpOp::Eq, low).holds(Some(&number)));
        assert!(cond(CmpOp::Ne, low).holds(Some(&number)));
        assert!(!cond(CmpOp::Lt, Expected::Number(5.0)).holds(Some(&sym)));
        let flag = object(&[("battery", Value::Bool(true))]);
        assert!(cond(CmpOp::Eq, Expected::Bool(true)).holds(Some(&flag)));
        assert!(!cond(CmpOp::Eq, Expected::Bool(false)).holds(Some(&flag)));
    }
}
