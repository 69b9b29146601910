//! Plan validation by direct replay on the lifted task (independent of the
//! grounder and the search, so it catches their mistakes).

use crate::ir::{AtomSet, Delta, GAtom, ObjId, Task, apply_delta, apply_rules, collect_effects, first_failure};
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
    replay.cost = run(task, plan, state, 0, &mut Some(&mut replay.states))?;
    Ok(replay)
}

fn run(
    task: &Task,
    plan: &Plan,
    mut state: AtomSet,
    offset: usize,
    trace: &mut Option<&mut Vec<AtomSet>>,
) -> Result<i64, ValidationError> {
    let mut cost = 0;
    let mut pending: Vec<(GAtom, Option<GAtom>)> = Vec::new();
    for (i, step) in plan.steps.iter().enumerate() {
        let index = offset + i + 1;
        if let Some((p, _)) = pending.first() {
            return Err(ValidationError::UnhandledSensing {
                step: index - 1,
                action: plan.steps[i - 1].action.clone(),
                fact: task.render(p.pred, &p.args, true),
            });
        }
        let (si, mut binding) = check_step(task, &state, step, index)?;
        let d = apply_step(task, &mut state, si, &mut binding);
        cost += d.cost;
        pending = d
            .senses
            .into_iter()
            .filter(|(p, n)| !state.contains(p) && !n.as_ref().is_some_and(|n| state.contains(n)))
            .collect();
        if let Some(t) = trace.as_deref_mut() {
            t.push(state.clone());
        }
    }
    match &plan.branch {
        None => {
            if let Some((p, _)) = pending.first() {
                // Sensing at the very end is harmless only if the goal holds anyway.
                let _ = p;
            }
            let mut binding = vec![0; task.goal_vars];
            if let Some(unmet) = first_failure(task, &task.goal, &mut binding, &state) {
                return Err(ValidationError::GoalNotReached { unmet });
            }
            Ok(cost)
        }
        Some(b) => {
            let pos = task.pred_index.get(&b.sensed.pred).copied();
            let neg = task.pred_index.get(&format!("!{}", b.sensed.pred)).copied();
            let args: Vec<ObjId> = b.sensed.args.iter().filter_map(|a| task.object_index.get(a).copied()).collect();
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
            let at = offset + plan.steps.len();
            let ct = run(task, &b.if_true, yes, at, &mut None)?;
            let cf = run(task, &b.if_false, no, at, &mut None)?;
            Ok(cost + ct.max(cf))
        }
    }
}
