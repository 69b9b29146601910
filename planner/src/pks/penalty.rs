//! Step penalties: small extra costs of individual ground steps, so that among
//! plans of equal length the planner prefers the cheaper ones
//! ([`plan_with_penalties`], which documents the semantics).

use super::{Domain, Formula, KnowledgeState, PlanError, compile};
use crate::ground::GroundTask;
use crate::ir::{ObjId, Task};
use crate::plan::{Plan, PlanOutcome, PlanStep, plan_task_with};
use crate::search::SearchConfig;
use std::collections::HashMap;

/// The cost of one step in a penalised search, before its penalty.
pub const STEP_COST: u32 = 1 << 20;

/// Penalties above this are clamped to it (so that plan length always comes
/// first, see [`LEXICOGRAPHIC_STEPS`]).
pub const MAX_STEP_PENALTY: u32 = 1000;

/// Plans of up to this many steps are ordered lexicographically by (length,
/// penalty sum): the largest `n` with `n * MAX_STEP_PENALTY < STEP_COST`, so a
/// plan of `n` steps always costs less than any plan of `n + 1` steps
/// (`n * (STEP_COST + MAX_STEP_PENALTY) < (n + 1) * STEP_COST`). It is 1048.
pub const LEXICOGRAPHIC_STEPS: u32 = (STEP_COST - 1) / MAX_STEP_PENALTY;

const _: () = assert!((LEXICOGRAPHIC_STEPS as u64) * (MAX_STEP_PENALTY as u64) < STEP_COST as u64);
const _: () = assert!((LEXICOGRAPHIC_STEPS as u64 + 1) * (MAX_STEP_PENALTY as u64) >= STEP_COST as u64);

/// Extra costs of ground steps: how much the planner should avoid a step
/// (0: not at all). Values above [`MAX_STEP_PENALTY`] count as
/// [`MAX_STEP_PENALTY`]. A step can also be left out of the task altogether
/// ([`StepPenalty::excluded`]: a step that failed twice from the same
/// knowledge, say).
///
/// Implemented for closures `Fn(&str, &[&str]) -> u32` and for maps from
/// [`PlanStep`] to penalty (steps not in the map have penalty 0).
pub trait StepPenalty {
    /// The penalty of the step `action(args…)`, e.g. `("grasp", ["cup",
    /// "Sideboard", "leftHand"])`.
    fn penalty(&self, action: &str, args: &[&str]) -> u32;

    /// Whether the step `action(args…)` must not be planned at all (by
    /// default none is).
    fn excluded(&self, _action: &str, _args: &[&str]) -> bool {
        false
    }
}

impl<F: Fn(&str, &[&str]) -> u32 + ?Sized> StepPenalty for F {
    fn penalty(&self, action: &str, args: &[&str]) -> u32 {
        self(action, args)
    }
}

impl StepPenalty for HashMap<PlanStep, u32> {
    fn penalty(&self, action: &str, args: &[&str]) -> u32 {
        self.get(&PlanStep::new(action, args)).copied().unwrap_or(0)
    }
}

/// Plans like [`super::plan`], but every step costs [`STEP_COST`] plus its
/// penalty, clamped to [`MAX_STEP_PENALTY`]: plan cost then orders plans
/// lexicographically, by length first and penalty sum second — exactly so for
/// every plan of at most [`LEXICOGRAPHIC_STEPS`] (1048) steps. A penalty never
/// makes the planner trade a shorter plan for a longer one within that bound.
///
/// # Where the penalty is applied
///
/// After grounding (and h^2 pruning), once per ground operator, asked by the
/// operator's PKS action name and its argument names — the object names as
/// the plan prints them: `grasp(cup, Sideboard, leftHand)` asks
/// `penalty("grasp", &["cup", "Sideboard", "leftHand"])`. The operators of
/// one action instantiation (a disjunctive precondition splits it) are asked
/// once. The plan's steps keep their action names and arguments.
///
/// # What each search guarantees
///
/// * Optimal mode, no sensing (A* with h^max or LM-cut, both admissible for
///   any non-negative costs): a shortest plan, and among the shortest one with
///   the minimum penalty sum (when the shortest plans have at most
///   [`LEXICOGRAPHIC_STEPS`] steps).
/// * Satisficing mode, no sensing (lazy greedy best-first search): as without
///   penalties, neither length nor penalty sum is guaranteed minimal; the FF
///   heuristic is computed with the step costs, so the relaxed plans — and the
///   preferred operators the search tries first — favour cheaper steps.
/// * Sensing (`Kw` effects; AND-OR search in both modes): the plan has the
///   depth (longest branch, in steps) it has without penalties, the least
///   AND-OR search finds (the depth bound does not depend on costs); at every
///   choice the cheaper steps are tried first, so a cheap alternative wins
///   over an equally deep costly one there, but the penalty sum is not
///   guaranteed minimal.
///
/// # Outcome
///
/// [`PlanOutcome::Solved`]'s `cost` counts steps, as for [`super::plan`]
/// (the longest branch for a contingent plan); the plan's penalty sum is
/// [`plan_penalty`]. With every ground step's penalty 0 the task keeps unit
/// costs and the search is exactly that of [`super::plan`]: the same plan,
/// cost and statistics (but for timings).
///
/// ```
/// use spoac_planner::pks::{parse_domain, parse_task, plan_penalty, plan_with_penalties};
/// use spoac_planner::SearchConfig;
/// let d = parse_domain(
///     "action grasp(?o, ?h)\npre: K(isHand(?h)) & K(free(?h))\neff: add(Kf, holding(?o)), del(Kf, free(?h))",
/// )
/// .unwrap();
/// let t = parse_task(
///     "init: K(isHand(left)) & K(isHand(right)) & K(free(left)) & K(free(right))\ngoal: K(holding(cup))",
/// )
/// .unwrap();
/// // The left hand failed often.
/// let penalty = |action: &str, args: &[&str]| if action == "grasp" && args[1] == "left" { 50 } else { 0 };
/// let outcome = plan_with_penalties(&d, &t.state, &t.goal, &SearchConfig::default(), &penalty).unwrap();
/// let plan = outcome.plan().unwrap();
/// assert_eq!(plan.steps[0].to_string(), "grasp(cup, right)");
/// assert_eq!(plan_penalty(plan, &penalty), 0);
/// ```
pub fn plan_with_penalties(
    domain: &Domain,
    state: &KnowledgeState,
    goal: &Formula,
    config: &SearchConfig,
    penalties: &dyn StepPenalty,
) -> Result<PlanOutcome, PlanError> {
    let task = compile::compile(domain, state, goal)?;
    Ok(plan_task_with(&task, config, Some(penalties))?)
}

/// The penalty sum of `plan` as [`plan_with_penalties`] counts it: every
/// step's penalty clamped to [`MAX_STEP_PENALTY`]; for a contingent plan, that
/// of its worst branch by (steps, penalty sum), the branch whose cost
/// (`STEP_COST` a step plus penalties) is highest.
pub fn plan_penalty(plan: &Plan, penalties: &dyn StepPenalty) -> u64 {
    worst_branch(plan, penalties).1
}

/// (Steps, penalty sum) of the worst branch.
fn worst_branch(plan: &Plan, penalties: &dyn StepPenalty) -> (usize, u64) {
    let mut sum: u64 = plan
        .steps
        .iter()
        .map(|s| {
            let args: Vec<&str> = s.args.iter().map(String::as_str).collect();
            u64::from(penalties.penalty(&s.action, &args).min(MAX_STEP_PENALTY))
        })
        .sum();
    let mut steps = plan.steps.len();
    if let Some(b) = &plan.branch {
        let (d, p) = worst_branch(&b.if_true, penalties).max(worst_branch(&b.if_false, penalties));
        steps += d;
        sum += p;
    }
    (steps, sum)
}

/// Removes the ground steps that are [`StepPenalty::excluded`], and sets every
/// other one's cost to `STEP_COST * cost + penalty` (PKS tasks have unit
/// costs: `STEP_COST + penalty`); the artificial goal operators keep cost 0.
/// Returns `false`, and leaves the costs as they are, when every penalty of
/// the steps left is 0.
pub(crate) fn apply_penalties(task: &Task, gt: &mut GroundTask, penalties: &dyn StepPenalty) -> bool {
    // Marks an excluded operator below (penalties are clamped far below it).
    const EXCLUDED: u32 = u32::MAX;
    let mut per_op: Vec<u32> = Vec::with_capacity(gt.ops.len());
    let mut names: Vec<&str> = Vec::new();
    // Operators of one instantiation (one per precondition disjunct) are adjacent.
    let mut last: Option<(u32, &[ObjId], u32)> = None;
    for op in &gt.ops {
        if op.schema == u32::MAX {
            per_op.push(0);
            continue;
        }
        if let Some((schema, args, p)) = last
            && schema == op.schema
            && args == op.args.as_slice()
        {
            per_op.push(p);
            continue;
        }
        names.clear();
        names.extend(op.args.iter().map(|&o| task.objects[o as usize].as_str()));
        let name = &task.schemas[op.schema as usize].name;
        let p = if penalties.excluded(name, &names) {
            EXCLUDED
        } else {
            penalties.penalty(name, &names).min(MAX_STEP_PENALTY)
        };
        last = Some((op.schema, op.args.as_slice(), p));
        per_op.push(p);
    }
    if per_op.contains(&EXCLUDED) {
        let mut kept = per_op.iter().map(|&p| p != EXCLUDED);
        gt.ops.retain(|_| kept.next().unwrap_or(true));
        per_op.retain(|&p| p != EXCLUDED);
    }
    if per_op.iter().all(|&p| p == 0) {
        return false;
    }
    for (op, p) in gt.ops.iter_mut().zip(per_op) {
        if op.schema != u32::MAX {
            op.cost = op.cost * i64::from(STEP_COST) + i64::from(p);
        }
    }
    gt.unit_cost = false;
    gt.penalised = true;
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pks::{parse_domain, parse_task};

    const DOMAIN: &str =
        "action grasp(?o, ?h)\npre: K(isHand(?h)) & K(free(?h))\neff: add(Kf, holding(?o)), del(Kf, free(?h))";
    const TASK: &str =
        "init: K(isHand(left)) & K(isHand(right)) & K(free(left)) & K(free(right))\ngoal: K(holding(cup))";

    /// No penalty; the grasps with the hands in `.0` left out.
    struct Without<'a>(&'a [&'a str]);

    impl StepPenalty for Without<'_> {
        fn penalty(&self, _: &str, _: &[&str]) -> u32 {
            0
        }

        fn excluded(&self, action: &str, args: &[&str]) -> bool {
            action == "grasp" && self.0.contains(&args[1])
        }
    }

    fn plan_excluding(excluded: &[&str]) -> PlanOutcome {
        let d = parse_domain(DOMAIN).unwrap();
        let t = parse_task(TASK).unwrap();
        plan_with_penalties(&d, &t.state, &t.goal, &SearchConfig::default(), &Without(excluded)).unwrap()
    }

    #[test]
    fn an_excluded_step_is_not_planned_and_excluding_every_way_leaves_no_plan() {
        for (excluded, hand) in [(&[][..], None), (&["right"][..], Some("left")), (&["left"][..], Some("right"))] {
            match (plan_excluding(excluded), hand) {
                (PlanOutcome::Solved { plan, cost, .. }, Some(hand)) => {
                    assert_eq!(plan.steps[0].to_string(), format!("grasp(cup, {hand})"));
                    assert_eq!(cost, 1, "an exclusion is no cost: the plan still counts steps");
                }
                (PlanOutcome::Solved { plan, .. }, None) => assert_eq!(plan.steps.len(), 1),
                (other, _) => panic!("excluding {excluded:?}: {other:?}"),
            }
        }
        assert!(matches!(plan_excluding(&["left", "right"]), PlanOutcome::Unsolvable { .. }));
    }
}
