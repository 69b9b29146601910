//! Plan validation by direct replay on the lifted task (independent of the
//! grounder and the search, so it catches their mistakes).

use crate::ir::{AtomSet, Delta, GAtom, ObjId, PredId, Task, apply_delta, apply_rules, collect_effects, first_failure};
use crate::plan::{Plan, PlanStep};

/// A plan does not work.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum ValidationError {
    /// No action of that name.
    #[error("step {step}: unknown action '{action}'")]
    UnknownAction {
        /// 1-based step index.
        step: usize,
        /// The name.
        action: String,
    },
    /// Wrong number of arguments.
    #[error("step {step}: {action} takes {expected} arguments, got {found}")]
    Arity {
        /// 1-based step index.
        step: usize,
        /// Action.
        action: String,
        /// Parameters.
        expected: usize,
        /// Arguments given.
        found: usize,
    },
    /// An argument is not an object of the task (or not of the parameter's type).
    #[error("step {step}: {action}: '{object}' is not an object of type {type_name}")]
    BadArgument {
        /// 1-based step index.
        step: usize,
        /// Action.
        action: String,
        /// The argument.
        object: String,
        /// Expected type.
        type_name: String,
    },
    /// A precondition does not hold.
    #[error("step {step}: {action}: precondition {literal} does not hold")]
    PreconditionFailed {
        /// 1-based step index.
        step: usize,
        /// The step as written.
        action: String,
        /// The first failing literal.
        literal: String,
    },
    /// The plan ends without reaching the goal.
    #[error("the goal is not reached: {unmet} does not hold after the last step")]
    GoalNotReached {
        /// The first unmet goal literal.
        unmet: String,
    },
    /// A sensing step left a fact unknown, but the plan does not branch on it.
    #[error("step {step}: {action} senses {fact}, but the plan does not branch on it")]
    UnhandledSensing {
        /// 1-based step index.
        step: usize,
        /// Action.
        action: String,
        /// The sensed fact.
        fact: String,
    },
    /// The plan branches on a fact that the step before did not sense and that
    /// was not known whether (`Kw`) at that point.
    #[error(
        "after step {step}: the plan branches on {fact}, which the step before did not sense and which is not known whether"
    )]
    UnsensedBranch {
        /// 1-based index of the step before the branch (0: the start).
        step: usize,
        /// The fact branched on.
        fact: String,
    },
}

/// Result of a successful replay.
#[derive(Debug, Clone)]
pub(crate) struct Replay {
    pub cost: i64,
    /// State after each step of the linear prefix (index 0: initial state).
    pub states: Vec<AtomSet>,
}

pub(crate) fn initial_atoms(task: &Task) -> AtomSet {
    let mut s: AtomSet = task.init.iter().cloned().collect();
    // Exclusive-set closure.
    for group in &task.exclusive {
        if let Some((p, _)) = group.iter().find(|(p, _)| s.contains(p)).cloned() {
            for (q, n) in group {
                if *q != p {
                    s.remove(q);
                    if let Some(n) = n {
                        s.insert(n.clone());
                    }
                }
            }
        }
    }
    s
}

/// Checks one step in `state`; on success returns the binding.
pub(crate) fn check_step(
    task: &Task,
    state: &AtomSet,
    step: &PlanStep,
    index: usize,
) -> Result<(usize, Vec<ObjId>), ValidationError> {
    let Some(si) = task.schemas.iter().position(|s| s.name.eq_ignore_ascii_case(&step.action)) else {
        return Err(ValidationError::UnknownAction { step: index, action: step.action.clone() });
    };
    let schema = &task.schemas[si];
    if schema.params.len() != step.args.len() {
        return Err(ValidationError::Arity {
            step: index,
            action: schema.name.clone(),
            expected: schema.params.len(),
            found: step.args.len(),
        });
    }
    let mut binding = vec![0; schema.var_names.len().max(schema.params.len())];
    for (i, (arg, (_, t))) in step.args.iter().zip(&schema.params).enumerate() {
        let obj = task
            .object_index
            .get(arg)
            .or_else(|| task.object_index.get(&arg.to_lowercase()))
            .copied()
            .filter(|o| task.type_objects(*t).contains(o));
        match obj {
            Some(o) => binding[i] = o,
            None => {
                return Err(ValidationError::BadArgument {
                    step: index,
                    action: schema.name.clone(),
                    object: arg.clone(),
                    type_name: task.types[*t as usize].name.clone(),
                });
            }
        }
    }
    if let Some(lit) = first_failure(task, &schema.pre, &mut binding, state) {
        return Err(ValidationError::PreconditionFailed {
            step: index,
            action: task.render_schema_call(schema, &binding[..schema.params.len()]),
            literal: lit,
        });
    }
    Ok((si, binding))
}

/// Applies a checked step; returns the delta (for sensing and cost).
pub(crate) fn apply_step(task: &Task, state: &mut AtomSet, si: usize, binding: &mut Vec<ObjId>) -> Delta {
    let schema = &task.schemas[si];
    let mut d = Delta::default();
    collect_effects(task, &schema.eff, binding, state, &mut d);
    apply_delta(task, state, &d);
    apply_rules(task, state);
    if !task.use_costs {
        d.cost = 1;
    }
    d
}

/// Replays a plan from the task's initial state and checks the goal at every leaf.
pub(crate) fn validate(task: &Task, plan: &Plan) -> Result<Replay, ValidationError> {
    let mut replay = Replay { cost: 0, states: vec![] };
    let state = initial_atoms(task);
    replay.states.push(state.clone());
    replay.cost = run(task, plan, state, 0, &mut Some(&mut replay.states), Vec::new())?;
    Ok(replay)
}

fn run(
    task: &Task,
    plan: &Plan,
    mut state: AtomSet,
    offset: usize,
    trace: &mut Option<&mut Vec<AtomSet>>,
    // What the step before `plan` sensed and an enclosing branch left open.
    mut pending: Vec<Open>,
) -> Result<i64, ValidationError> {
    let mut cost = 0;
    for (i, step) in plan.steps.iter().enumerate() {
        let index = offset + i + 1;
        if let Some(open) = pending.first() {
            return Err(ValidationError::UnhandledSensing {
                step: index - 1,
                action: plan
                    .steps
                    .get(i.wrapping_sub(1))
                    .map_or_else(|| "the step before".into(), |s| s.action.clone()),
                fact: open.describe(task),
            });
        }
        let (si, mut binding) = check_step(task, &state, step, index)?;
        let d = apply_step(task, &mut state, si, &mut binding);
        cost += d.cost;
        let facts =
            d.senses.into_iter().filter(|(p, n)| !state.contains(p) && !n.as_ref().is_some_and(|n| state.contains(n)));
        let values = d.sense_values.into_iter().filter(|v| !v.iter().any(|a| state.contains(a)));
        pending = facts.map(|(p, _)| Open::Fact(p)).chain(values.map(Open::Value)).collect();
        if let Some(t) = trace.as_deref_mut() {
            t.push(state.clone());
        }
    }
    match &plan.branch {
        None => {
            // Sensing at the very end is harmless: the goal must hold anyway.
            let mut binding = vec![0; task.goal_vars];
            if let Some(unmet) = first_failure(task, &task.goal, &mut binding, &state) {
                return Err(ValidationError::GoalNotReached { unmet });
            }
            Ok(cost)
        }
        Some(b) if b.sensed.value.is_some() => {
            // A sensed function value: f(args) = value, or one of the others.
            let pred = task.pred_index.get(&format!("fn:{}", b.sensed.pred)).copied();
            let args: Vec<ObjId> =
                b.sensed.args.iter().chain(&b.sensed.value).filter_map(|a| task.object_index.get(a).copied()).collect();
            let at = offset + plan.steps.len();
            let atom = pred.map(|pred| GAtom { pred, args });
            let group = pending
                .iter()
                .position(|o| matches!(o, Open::Value(v) if atom.as_ref().is_some_and(|a| v.contains(a))));
            let (Some(atom), Some(gi)) = (atom, group) else {
                return Err(ValidationError::UnsensedBranch { step: at, fact: b.sensed.to_string() });
            };
            let Open::Value(mut others) = pending.remove(gi) else { unreachable!("a value group") };
            others.retain(|a| *a != atom);
            let mut yes = state.clone();
            yes.insert(atom);
            apply_rules(task, &mut yes);
            let mut no = state;
            let mut no_pending = pending.clone();
            match others.as_slice() {
                [only] => {
                    no.insert(only.clone());
                    apply_rules(task, &mut no);
                }
                _ => no_pending.insert(0, Open::Value(others)),
            }
            let ct = run(task, &b.if_true, yes, at, &mut None, pending)?;
            let cf = run(task, &b.if_false, no, at, &mut None, no_pending)?;
            Ok(cost + ct.max(cf))
        }
        Some(b) => {
            let pos = task.pred_index.get(&b.sensed.pred).copied();
            let neg = task.pred_index.get(&format!("!{}", b.sensed.pred)).copied();
            let args: Vec<ObjId> = b.sensed.args.iter().filter_map(|a| task.object_index.get(a).copied()).collect();
            let at = offset + plan.steps.len();
            let sensed =
                pending.iter().position(|o| matches!(o, Open::Fact(p) if Some(p.pred) == pos && p.args == args));
            let known_whether = task.pred_index.get(&format!("kw:{}", b.sensed.pred)).is_some_and(|&kw| {
                let atom = |p: Option<PredId>| p.map(|pred| GAtom { pred, args: args.clone() });
                state.contains(&GAtom { pred: kw, args: args.clone() })
                    && !atom(pos).is_some_and(|a| state.contains(&a))
                    && !atom(neg).is_some_and(|a| state.contains(&a))
            });
            match sensed {
                Some(i) => {
                    pending.remove(i);
                }
                None if known_whether => {}
                None => return Err(ValidationError::UnsensedBranch { step: at, fact: b.sensed.to_string() }),
            }
            let mut yes = state.clone();
            let mut no = state;
            if let Some(p) = pos {
                let a = GAtom { pred: p, args: args.clone() };
                yes.insert(a.clone());
                no.remove(&a);
            }
            if let Some(n) = neg {
                let a = GAtom { pred: n, args };
                yes.remove(&a);
                no.insert(a);
            }
            apply_rules(task, &mut yes);
            apply_rules(task, &mut no);
            let ct = run(task, &b.if_true, yes, at, &mut None, pending.clone())?;
            let cf = run(task, &b.if_false, no, at, &mut None, pending)?;
            Ok(cost + ct.max(cf))
        }
    }
}

/// Something a sensing step left for the plan to branch on.
#[derive(Debug, Clone)]
enum Open {
    /// A fact (its negative twin is not needed: the branch sets both).
    Fact(GAtom),
    /// A function's value: the atom of every possible value.
    Value(Vec<GAtom>),
}

impl Open {
    fn describe(&self, task: &Task) -> String {
        match self {
            Open::Fact(p) => task.render(p.pred, &p.args, true),
            Open::Value(values) => values.first().map_or_else(String::new, |a| {
                let args: Vec<&str> =
                    a.args[..a.args.len() - 1].iter().map(|&o| task.objects[o as usize].as_str()).collect();
                let name = &task.preds[a.pred as usize].name;
                if args.is_empty() {
                    format!("the value of {name}")
                } else {
                    format!("the value of {name}({})", args.join(", "))
                }
            }),
        }
    }
}
