//! The plan execution monitor's policies (thesis 4.2): when do the predicted
//! knowledge state after an action and the observed one "match"? A mismatch
//! makes the planner replan from the observed state.
//!
//! Pure functions on [`KnowledgeState`]s; the planner process calls them at every
//! action boundary and logs the [`Verdict`] (policy, differing facts, failing
//! precondition) as the cause of a replan.

use std::collections::BTreeSet;
use std::fmt;

use crate::pks::{Domain, Formula, KnowledgeState, check_preconditions};
use crate::plan::PlanStep;

/// How predicted and observed states are compared.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Policy {
    /// Match only when the states are identical.
    Equal,
    /// Match when the observed state is a subset of the predicted state.
    SubsetObserved,
    /// Match when the predicted state is a subset of the observed state.
    SubsetPredicted,
    /// Match as long as the next planned action's preconditions hold in the
    /// observed state (the goal, when no action is left). The default.
    #[default]
    PrecondsTrue,
    /// Match when any of the four above matches.
    AnyEqual,
    /// Mismatch when any of the four above matches (as the thesis defines it).
    AnyUnequal,
    /// Always match.
    AlwaysEqual,
    /// Never match.
    AlwaysUnequal,
}

/// Every policy with its name, in the thesis's order.
pub const POLICIES: [(Policy, &str); 8] = [
    (Policy::Equal, "equal"),
    (Policy::SubsetObserved, "subset-observed"),
    (Policy::SubsetPredicted, "subset-predicted"),
    (Policy::PrecondsTrue, "preconds-true"),
    (Policy::AnyEqual, "any-equal"),
    (Policy::AnyUnequal, "any-unequal"),
    (Policy::AlwaysEqual, "always-equal"),
    (Policy::AlwaysUnequal, "always-unequal"),
];

impl Policy {
    /// The policy of `name` (`preconds-true`).
    pub fn parse(name: &str) -> Result<Policy, UnknownPolicy> {
        POLICIES.iter().find(|(_, n)| *n == name).map(|(p, _)| *p).ok_or_else(|| UnknownPolicy(name.to_owned()))
    }

    /// The policy's name.
    pub fn name(self) -> &'static str {
        POLICIES.iter().find(|(p, _)| *p == self).map_or("?", |(_, n)| n)
    }
}

impl fmt::Display for Policy {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A policy name that does not exist.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "unknown monitor policy {0:?}: expected equal, subset-observed, subset-predicted, preconds-true, any-equal, \
     any-unequal, always-equal or always-unequal"
)]
pub struct UnknownPolicy(pub String);

/// The outcome of comparing predicted and observed knowledge.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Verdict {
    /// The policy applied.
    pub policy: Policy,
    /// Whether the states match (no replan needed).
    pub matched: bool,
    /// Facts predicted but not observed.
    pub missing: Vec<String>,
    /// Facts observed but not predicted.
    pub unexpected: Vec<String>,
    /// For `preconds-true`: why the next step's preconditions (or the goal) fail.
    pub failing_precondition: Option<String>,
}

impl Verdict {
    /// The cause of a replan in one line: policy, failing precondition, differing facts.
    pub fn cause(&self) -> String {
        let mut parts = vec![format!("policy {}", self.policy)];
        if let Some(failing) = &self.failing_precondition {
            parts.push(failing.clone());
        }
        if !self.missing.is_empty() {
            parts.push(format!("predicted but not observed: {}", self.missing.join(", ")));
        }
        if !self.unexpected.is_empty() {
            parts.push(format!("observed but not predicted: {}", self.unexpected.join(", ")));
        }
        parts.join("; ")
    }
}

/// The facts of `state` about the given predicates and functions, as canonical
/// literals (`K(onTopOf(cup2, cup1))`, `K(!objOpen(Fridge))`, `robotLocation = Stove`).
/// An empty `symbols` means every predicate and function.
pub fn literals(state: &KnowledgeState, symbols: &[&str]) -> BTreeSet<String> {
    let wanted = |name: &str| symbols.is_empty() || symbols.contains(&name);
    let mut out = BTreeSet::new();
    for (ground, value) in state.facts() {
        if wanted(&ground.name) {
            let sign = if value { "" } else { "!" };
            out.insert(format!("K({sign}{}({}))", ground.name, ground.args.join(", ")));
        }
    }
    for (ground, value) in state.functions() {
        if wanted(&ground.name) {
            let args = if ground.args.is_empty() { String::new() } else { format!("({})", ground.args.join(", ")) };
            out.insert(format!("{}{args} = {value}", ground.name));
        }
    }
    out
}

/// What the monitor compares at one action boundary.
#[derive(Debug, Clone, Copy)]
pub struct Comparison<'a> {
    /// The domain (for preconditions).
    pub domain: &'a Domain,
    /// Predicted knowledge after the action that just ended.
    pub predicted: &'a KnowledgeState,
    /// Knowledge observed now.
    pub observed: &'a KnowledgeState,
    /// The next planned step, if any.
    pub next: Option<&'a PlanStep>,
    /// The goal (checked by `preconds-true` when no step is left).
    pub goal: &'a Formula,
    /// Predicates and functions compared by the set policies (the scenario's).
    pub symbols: &'a [&'a str],
}

/// Applies `policy` to a comparison.
pub fn judge(policy: Policy, c: &Comparison<'_>) -> Verdict {
    let predicted = literals(c.predicted, c.symbols);
    let observed = literals(c.observed, c.symbols);
    let missing: Vec<String> = predicted.difference(&observed).cloned().collect();
    let unexpected: Vec<String> = observed.difference(&predicted).cloned().collect();
    let equal = missing.is_empty() && unexpected.is_empty();
    let subset_observed = unexpected.is_empty();
    let subset_predicted = missing.is_empty();
    let (preconds_true, failing_precondition) = preconds_hold(c);
    let any = equal || subset_observed || subset_predicted || preconds_true;
    let matched = match policy {
        Policy::Equal => equal,
        Policy::SubsetObserved => subset_observed,
        Policy::SubsetPredicted => subset_predicted,
        Policy::PrecondsTrue => preconds_true,
        Policy::AnyEqual => any,
        Policy::AnyUnequal => !any,
        Policy::AlwaysEqual => true,
        Policy::AlwaysUnequal => false,
    };
    let failing_precondition = if matches!(policy, Policy::PrecondsTrue | Policy::AnyEqual | Policy::AnyUnequal) {
        failing_precondition
    } else {
        None
    };
    Verdict { policy, matched, missing, unexpected, failing_precondition }
}

fn preconds_hold(c: &Comparison<'_>) -> (bool, Option<String>) {
    match c.next {
        Some(step) => match check_preconditions(c.domain, c.observed, step) {
            Ok(()) => (true, None),
            Err(e) => (false, Some(format!("preconditions of {step} fail: {e}"))),
        },
        None => match c.observed.holds(c.goal) {
            Ok(true) => (true, None),
            Ok(false) => (false, Some("the goal does not hold".to_owned())),
            Err(e) => (false, Some(format!("the goal cannot be evaluated: {e}"))),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pks::{ActionDef, parse_formula};

    fn domain() -> Domain {
        let mut domain = Domain::new("doors");
        domain
            .add_action(ActionDef::parse("open", &["d"], "K(isDoor(?d)) & !K(open(?d))", "add(Kf, open(?d))").unwrap());
        domain.add_action(
            ActionDef::parse("fetch", &["d"], "K(isDoor(?d)) & K(open(?d))", "add(Kf, fetched(?d))").unwrap(),
        );
        domain
    }

    fn state(facts: &[(&str, &str)]) -> KnowledgeState {
        let mut s = KnowledgeState::new();
        for (pred, arg) in facts {
            s.set_fact(pred, &[arg], true);
        }
        s
    }

    /// Every policy on the four relations between predicted P and observed O:
    /// equal, O ⊂ P, P ⊂ O, and incomparable; and with the next step's
    /// preconditions holding or not.
    #[test]
    fn each_policy_decides_as_the_thesis_defines_it() {
        let d = domain();
        let goal = parse_formula("K(fetched(fridge))").unwrap();
        let next = PlanStep::new("fetch", &["fridge"]);
        let p = state(&[("isDoor", "fridge"), ("open", "fridge")]);
        let cases = [
            // (observed, name): equal / subset of P / superset of P / incomparable
            (state(&[("isDoor", "fridge"), ("open", "fridge")]), "equal"),
            (state(&[("isDoor", "fridge")]), "observed-subset"),
            (state(&[("isDoor", "fridge"), ("open", "fridge"), ("cold", "fridge")]), "predicted-subset"),
            (state(&[("isDoor", "fridge"), ("cold", "fridge")]), "incomparable"),
        ];
        // matched? per policy, per case, in the order of `cases`.
        let expected: [(Policy, [bool; 4]); 8] = [
            (Policy::Equal, [true, false, false, false]),
            (Policy::SubsetObserved, [true, true, false, false]),
            (Policy::SubsetPredicted, [true, false, true, false]),
            // fetch needs K(open(fridge)): holds in cases 0 and 2 only.
            (Policy::PrecondsTrue, [true, false, true, false]),
            (Policy::AnyEqual, [true, true, true, false]),
            (Policy::AnyUnequal, [false, false, false, true]),
            (Policy::AlwaysEqual, [true, true, true, true]),
            (Policy::AlwaysUnequal, [false, false, false, false]),
        ];
        for (policy, want) in expected {
            for ((observed, name), want) in cases.iter().zip(want) {
                let c =
                    Comparison { domain: &d, predicted: &p, observed, next: Some(&next), goal: &goal, symbols: &[] };
                let verdict = judge(policy, &c);
                assert_eq!(verdict.matched, want, "{policy} on {name}: {verdict:?}");
            }
        }
    }

    #[test]
    fn verdict_names_the_differing_facts_and_the_failing_precondition() {
        let d = domain();
        let goal = parse_formula("K(fetched(fridge))").unwrap();
        let next = PlanStep::new("fetch", &["fridge"]);
        let predicted = state(&[("isDoor", "fridge"), ("open", "fridge")]);
        let observed = state(&[("isDoor", "fridge"), ("cold", "fridge")]);
        let c = Comparison {
            domain: &d,
            predicted: &predicted,
            observed: &observed,
            next: Some(&next),
            goal: &goal,
            symbols: &[],
        };
        let verdict = judge(Policy::PrecondsTrue, &c);
        assert!(!verdict.matched);
        assert_eq!(verdict.missing, ["K(open(fridge))"]);
        assert_eq!(verdict.unexpected, ["K(cold(fridge))"]);
        let cause = verdict.cause();
        assert!(cause.contains("policy preconds-true") && cause.contains("fetch(fridge)"), "{cause}");
        assert!(cause.contains("K(open(fridge))"), "{cause}");
    }

    #[test]
    fn with_no_step_left_preconds_true_checks_the_goal() {
        let d = domain();
        let goal = parse_formula("K(open(fridge))").unwrap();
        let predicted = state(&[("open", "fridge")]);
        let c = Comparison {
            domain: &d,
            predicted: &predicted,
            observed: &predicted,
            next: None,
            goal: &goal,
            symbols: &[],
        };
        assert!(judge(Policy::PrecondsTrue, &c).matched);
        let empty = KnowledgeState::new();
        let c = Comparison { observed: &empty, ..c };
        assert!(!judge(Policy::PrecondsTrue, &c).matched);
    }

    #[test]
    fn symbols_restrict_what_the_set_policies_compare() {
        let d = domain();
        let goal = Formula::True;
        let predicted = state(&[("open", "fridge")]);
        let observed = state(&[("open", "fridge"), ("cold", "fridge")]);
        let c = Comparison {
            domain: &d,
            predicted: &predicted,
            observed: &observed,
            next: None,
            goal: &goal,
            symbols: &["open"],
        };
        assert!(judge(Policy::Equal, &c).matched, "`cold` is not a scenario symbol");
    }

    #[test]
    fn policy_names_round_trip_and_unknown_names_are_errors() {
        for (policy, name) in POLICIES {
            assert_eq!(Policy::parse(name), Ok(policy));
            assert_eq!(policy.to_string(), name);
        }
        let err = Policy::parse("mostly-equal").unwrap_err();
        assert!(err.to_string().contains("mostly-equal") && err.to_string().contains("preconds-true"));
        assert_eq!(Policy::default(), Policy::PrecondsTrue);
    }
}
