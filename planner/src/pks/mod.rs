//! The PKS language: parser, printer, knowledge state, domains, and planning
//! and validation on PKS domains.

mod ast;
mod compile;
mod domain;
mod parser;
mod penalty;
mod state;

pub use ast::{Atom, Db, Effect, EffectLit, Formula, Lit, Term, effects_to_string};
pub use compile::CompileError;
pub use domain::{
    ActionDef, ActionError, Domain, FileError, InitError, PksTask, UpdateRule, init_from_formula, parse_domain,
    parse_task,
};
pub(crate) use parser::parse_ground_call;
pub use parser::{ParseError, parse_effects, parse_formula, substitute_placeholders};
pub(crate) use penalty::apply_penalties;
pub use penalty::{LEXICOGRAPHIC_STEPS, MAX_STEP_PENALTY, STEP_COST, StepPenalty, plan_penalty, plan_with_penalties};
pub use state::{EvalError, Ground, KnowledgeState};

use crate::ground::GroundError;
use crate::plan::{Plan, PlanOutcome, PlanStep, plan_task};
use crate::search::SearchConfig;
use crate::validate::{ValidationError, apply_step, check_step};

/// Planning on a PKS domain failed before search.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum PlanError {
    /// The domain, state and goal do not fit together.
    #[error(transparent)]
    Compile(#[from] CompileError),
    /// Grounding failed.
    #[error(transparent)]
    Ground(#[from] GroundError),
}

/// Replaying a plan on a PKS domain failed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum ReplayError {
    /// The domain, state and goal do not fit together.
    #[error(transparent)]
    Compile(#[from] CompileError),
    /// A step or the goal failed.
    #[error(transparent)]
    Invalid(#[from] ValidationError),
}

/// Plans from `state` to `goal` with the actions of `domain`.
///
/// Every step costs 1 ([`PlanOutcome::Solved`]'s `cost` counts steps; the
/// longest branch for a contingent plan). To prefer some steps over others
/// among plans of equal length, see [`plan_with_penalties`].
///
/// ```
/// use spoac_planner::pks::{parse_domain, parse_task, plan};
/// use spoac_planner::SearchConfig;
/// let d = parse_domain("action go(?a, ?b)\npre: K(at(?a)) & K(?a != ?b)\neff: add(Kf, at(?b)), del(Kf, at(?a))").unwrap();
/// let t = parse_task("init: K(at(home))\nconstants shop\ngoal: K(at(shop))").unwrap();
/// let outcome = plan(&d, &t.state, &t.goal, &SearchConfig::default()).unwrap();
/// assert_eq!(outcome.plan().unwrap().steps.len(), 1);
/// ```
pub fn plan(
    domain: &Domain,
    state: &KnowledgeState,
    goal: &Formula,
    config: &SearchConfig,
) -> Result<PlanOutcome, PlanError> {
    let task = compile::compile(domain, state, goal)?;
    Ok(plan_task(&task, config)?)
}

/// Replays a plan (branches included) from `state` and checks `goal` at every
/// leaf; returns the predicted knowledge state after each step of the linear
/// prefix (index 0 is `state` itself, as the planner sees it).
pub fn replay(
    domain: &Domain,
    state: &KnowledgeState,
    goal: &Formula,
    plan: &Plan,
) -> Result<Vec<KnowledgeState>, ReplayError> {
    let task = compile::compile(domain, state, goal)?;
    let r = crate::validate::validate(&task, plan)?;
    Ok(r.states.iter().map(|s| compile::state_from_atoms(&task, s, state)).collect())
}

/// Whether the preconditions of `step` hold in `state`; on failure the error
/// names the first failing literal.
pub fn check_preconditions(domain: &Domain, state: &KnowledgeState, step: &PlanStep) -> Result<(), ReplayError> {
    let task = compile::compile(domain, state, &Formula::True)?;
    let atoms = crate::validate::initial_atoms(&task);
    check_step(&task, &atoms, step, 1)?;
    Ok(())
}

/// The knowledge state after applying `step` in `state` (preconditions checked).
/// Sensed facts stay unknown (the executive observes them).
pub fn apply_step_to(domain: &Domain, state: &KnowledgeState, step: &PlanStep) -> Result<KnowledgeState, ReplayError> {
    let task = compile::compile(domain, state, &Formula::True)?;
    let mut atoms = crate::validate::initial_atoms(&task);
    let (si, mut binding) = check_step(&task, &atoms, step, 1)?;
    apply_step(&task, &mut atoms, si, &mut binding);
    Ok(compile::state_from_atoms(&task, &atoms, state))
}

/// Every step of `domain` whose preconditions hold in `state`, each once, in
/// the grounder's order (by action, then arguments): the first steps a plan
/// from `state` can take.
///
/// ```
/// use spoac_planner::pks::{applicable_steps, parse_domain, parse_task};
/// let d = parse_domain("action go(?a, ?b)\npre: K(at(?a)) & K(?a != ?b)\neff: add(Kf, at(?b)), del(Kf, at(?a))").unwrap();
/// let t = parse_task("init: K(at(home))\nconstants shop park\ngoal: K(at(shop))").unwrap();
/// let steps: Vec<String> = applicable_steps(&d, &t.state).unwrap().iter().map(ToString::to_string).collect();
/// assert_eq!(steps, ["go(home, park)", "go(home, shop)"]);
/// ```
pub fn applicable_steps(domain: &Domain, state: &KnowledgeState) -> Result<Vec<PlanStep>, PlanError> {
    let task = compile::compile(domain, state, &Formula::True)?;
    let gt = crate::ground::ground_until(&task, None)?;
    let mut steps: Vec<PlanStep> = gt
        .ops
        .iter()
        .filter(|op| op.schema != u32::MAX && crate::search::applicable_in(op, &gt.init))
        .map(|op| PlanStep {
            action: task.schemas[op.schema as usize].name.clone(),
            args: op.args.iter().map(|&a| task.objects[a as usize].clone()).collect(),
        })
        .collect();
    steps.sort_by(|a, b| (&a.action, &a.args).cmp(&(&b.action, &b.args)));
    steps.dedup();
    Ok(steps)
}

#[cfg(test)]
pub(crate) fn compile_for_tests(domain: &Domain, state: &KnowledgeState, goal: &Formula) -> crate::ir::Task {
    compile::compile(domain, state, goal).expect("compiles")
}
