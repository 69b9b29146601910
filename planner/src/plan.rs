//! Plans, planning outcomes and the planning entry points shared by the PKS and
//! PDDL front ends.

use crate::ground::{GroundError, GroundTask};
use crate::ir::{Dialect, Task};
use crate::pks::{ParseError, StepPenalty, apply_penalties, parse_ground_call};
use crate::search::{Limit, RawOutcome, RawPlan, SearchConfig, SearchStats, search};
use std::fmt;
use std::time::Instant;

/// One plan step: an action and its constant arguments.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct PlanStep {
    /// Action name.
    pub action: String,
    /// Arguments.
    pub args: Vec<String>,
}

impl PlanStep {
    /// Builds a step.
    pub fn new(action: &str, args: &[&str]) -> Self {
        PlanStep { action: action.to_string(), args: args.iter().map(|a| a.to_string()).collect() }
    }

    /// PDDL form `(name a b)`.
    pub fn to_pddl(&self) -> String {
        if self.args.is_empty() {
            format!("({})", self.action)
        } else {
            format!("({} {})", self.action, self.args.join(" "))
        }
    }
}

impl fmt::Display for PlanStep {
    /// PKS form `name(a, b)`, as the thesis prints plans.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}({})", self.action, self.args.join(", "))
    }
}

/// A sensed fact a contingent plan branches on: `pred(args)`, or for a
/// sensed function value (`add(Kv, f)`) the equality `pred(args) = value`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SensedFact {
    /// Predicate (or function).
    pub pred: String,
    /// Arguments.
    pub args: Vec<String>,
    /// For a function: the value the branch's true side has.
    pub value: Option<String>,
}

impl SensedFact {
    /// The fact `pred(args)`.
    pub fn fact(pred: &str, args: &[&str]) -> Self {
        SensedFact { pred: pred.into(), args: args.iter().map(|a| a.to_string()).collect(), value: None }
    }
}

impl fmt::Display for SensedFact {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.args.is_empty() {
            f.write_str(&self.pred)?;
        } else {
            write!(f, "{}({})", self.pred, self.args.join(", "))?;
        }
        match &self.value {
            Some(v) => write!(f, " = {v}"),
            None => Ok(()),
        }
    }
}

/// The two continuations after a sensing action.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PlanBranch {
    /// The fact whose value the last step sensed.
    pub sensed: SensedFact,
    /// Continuation when the fact turns out true.
    pub if_true: Plan,
    /// Continuation when it turns out false.
    pub if_false: Plan,
}

/// A plan: a sequence of steps, optionally followed by a branch on a sensed
/// fact (contingent plans from `Kw` effects).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Plan {
    /// Steps in order.
    pub steps: Vec<PlanStep>,
    /// Branch after the last step, if any.
    pub branch: Option<Box<PlanBranch>>,
}

impl Plan {
    /// A linear plan.
    pub fn linear(steps: Vec<PlanStep>) -> Self {
        Plan { steps, branch: None }
    }

    /// Whether the plan has no branches.
    pub fn is_linear(&self) -> bool {
        self.branch.is_none()
    }

    /// Branch points: sensing steps whose outcome the plan branches on.
    pub fn branches(&self) -> usize {
        self.branch.as_ref().map_or(0, |b| 1 + b.if_true.branches() + b.if_false.branches())
    }

    /// Leaves: the ways the plan can end, one per combination of sensed outcomes.
    pub fn leaves(&self) -> usize {
        self.branch.as_ref().map_or(1, |b| b.if_true.leaves() + b.if_false.leaves())
    }

    /// Number of steps on the shortest branch.
    pub fn shortest(&self) -> usize {
        self.steps.len() + self.branch.as_ref().map_or(0, |b| b.if_true.shortest().min(b.if_false.shortest()))
    }

    /// Every step of the plan tree, each branch's own counted once.
    pub fn total_steps(&self) -> usize {
        self.steps.len() + self.branch.as_ref().map_or(0, |b| b.if_true.total_steps() + b.if_false.total_steps())
    }

    /// Number of steps on the longest branch.
    pub fn depth(&self) -> usize {
        self.steps.len() + self.branch.as_ref().map_or(0, |b| b.if_true.depth().max(b.if_false.depth()))
    }

    fn write_indented(&self, f: &mut fmt::Formatter<'_>, indent: usize) -> fmt::Result {
        for s in &self.steps {
            writeln!(f, "{:indent$}{s}", "")?;
        }
        if let Some(b) = &self.branch {
            writeln!(f, "{:indent$}branch on {}:", "", b.sensed)?;
            writeln!(f, "{:indent$}  true:", "")?;
            b.if_true.write_indented(f, indent + 4)?;
            writeln!(f, "{:indent$}  false:", "")?;
            b.if_false.write_indented(f, indent + 4)?;
        }
        Ok(())
    }
}

impl fmt::Display for Plan {
    /// One step a line, in PKS form; branches indented.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.write_indented(f, 0)
    }
}

/// The result of planning.
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub enum PlanOutcome {
    /// A plan reaching the goal.
    Solved {
        /// The plan.
        plan: Plan,
        /// Its cost: steps for unit-cost tasks (every PKS plan, penalised
        /// ones from [`crate::pks::plan_with_penalties`] included; their
        /// penalty sum is [`crate::pks::plan_penalty`]), the sum of action
        /// costs for PDDL tasks with a metric; the worst branch for
        /// contingent plans.
        cost: i64,
        /// Statistics.
        stats: SearchStats,
    },
    /// The search space was exhausted (or reachability proved the goal impossible).
    Unsolvable {
        /// Statistics.
        stats: SearchStats,
    },
    /// A limit stopped the search before an answer.
    LimitReached {
        /// Which limit.
        limit: Limit,
        /// Statistics.
        stats: SearchStats,
    },
}

impl PlanOutcome {
    /// The plan, if solved.
    pub fn plan(&self) -> Option<&Plan> {
        match self {
            PlanOutcome::Solved { plan, .. } => Some(plan),
            _ => None,
        }
    }

    /// Statistics of the run.
    pub fn stats(&self) -> &SearchStats {
        match self {
            PlanOutcome::Solved { stats, .. }
            | PlanOutcome::Unsolvable { stats }
            | PlanOutcome::LimitReached { stats, .. } => stats,
        }
    }
}

pub(crate) fn to_plan(task: &Task, gt: &GroundTask, raw: &RawPlan) -> (Plan, i64) {
    let mut plan = Plan::default();
    let mut cost = 0;
    for &o in &raw.steps {
        let op = &gt.ops[o as usize];
        if op.schema == u32::MAX {
            continue;
        }
        cost += op.cost;
        let schema = &task.schemas[op.schema as usize];
        plan.steps.push(PlanStep {
            action: schema.name.clone(),
            args: op.args.iter().map(|&a| task.objects[a as usize].clone()).collect(),
        });
    }
    if let Some((atom, t, f)) = &raw.branch {
        let a = &gt.atoms[*atom as usize];
        let info = &task.preds[a.pred as usize];
        let (pt, ct) = to_plan(task, gt, t);
        let (pf, cf) = to_plan(task, gt, f);
        cost += ct.max(cf);
        plan.branch = Some(Box::new(PlanBranch {
            sensed: {
                let mut args: Vec<String> = a.args.iter().map(|&o| task.objects[o as usize].clone()).collect();
                let value = (info.kind == crate::ir::PredKind::PksFn).then(|| args.pop()).flatten();
                SensedFact { pred: info.name.clone(), args, value }
            },
            if_true: pt,
            if_false: pf,
        }));
    }
    (plan, cost)
}

/// Work cap of the h^2 pass (roughly, bit tests); about a second in release.
const H2_MAX_WORK: u64 = 400_000_000;

/// Grounds and searches a compiled task.
pub(crate) fn plan_task(task: &Task, config: &SearchConfig) -> Result<PlanOutcome, GroundError> {
    plan_task_with(task, config, None)
}

/// Grounds and searches a compiled task, with step penalties if given (see
/// [`crate::pks::plan_with_penalties`]). A penalised plan's `cost` counts its
/// steps (longest branch), as a unit-cost plan's does.
pub(crate) fn plan_task_with(
    task: &Task,
    config: &SearchConfig,
    penalties: Option<&dyn StepPenalty>,
) -> Result<PlanOutcome, GroundError> {
    let started = Instant::now();
    let deadline = config.time_limit.map(|limit| started + limit);
    let mut gt = match crate::ground::ground_until(task, deadline) {
        Ok(gt) => gt,
        Err(GroundError::TimeLimit) => {
            let stats = SearchStats { grounding_time: started.elapsed(), ..Default::default() };
            return Ok(PlanOutcome::LimitReached { limit: Limit::Time, stats });
        }
        Err(e) => return Err(e),
    };
    // Pair reachability: cheap next to search, and proves many dead tasks
    // (e.g. IPC mystery) unsolvable without search.
    crate::ground::h2_prune(&mut gt, H2_MAX_WORK);
    // All-zero penalties leave the task (and so the search) as it is.
    let penalised = penalties.is_some_and(|p| apply_penalties(task, &mut gt, p));
    let mut stats = SearchStats {
        atoms: gt.atoms.len(),
        operators: gt.ops.len(),
        grounding_time: started.elapsed(),
        ..Default::default()
    };
    let _ = Dialect::Pks;
    Ok(match search(&gt, config, started, &mut stats) {
        RawOutcome::Plan(raw) => {
            let (plan, cost) = to_plan(task, &gt, &raw);
            let cost = if penalised { plan.depth() as i64 } else { cost };
            PlanOutcome::Solved { plan, cost, stats }
        }
        RawOutcome::Unsolvable => PlanOutcome::Unsolvable { stats },
        RawOutcome::Limit(limit) => PlanOutcome::LimitReached { limit, stats },
    })
}

/// A plan text line is malformed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{line}:{column}: {message}")]
pub struct PlanParseError {
    /// 1-based line.
    pub line: u32,
    /// 1-based column.
    pub column: u32,
    /// What was expected.
    pub message: String,
}

impl From<ParseError> for PlanParseError {
    fn from(e: ParseError) -> Self {
        PlanParseError { line: e.line, column: e.column, message: e.message }
    }
}

/// Reads a linear plan, one step a line, in PKS form `name(a, b)` or PDDL form
/// `(name a b)`. Blank lines and `;`/`#` comments are skipped (so the output of
/// `spoac plan` reads back). PKS-form steps are read with the PKS lexer, so
/// names follow PKS rules; PDDL-form names are any whitespace-separated words.
pub fn parse_plan(text: &str) -> Result<Vec<PlanStep>, PlanParseError> {
    let mut steps = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line_no = i as u32 + 1;
        let line = raw.split([';', '#']).next().unwrap_or("");
        let t = line.trim();
        if t.is_empty() {
            continue;
        }
        let step = if let Some(inner) = t.strip_prefix('(') {
            let column = (line.len() - line.trim_start().len()) as u32 + 1;
            let err = |m: &str| PlanParseError { line: line_no, column, message: m.to_string() };
            let inner = inner.strip_suffix(')').ok_or_else(|| err("expected ')' at the end of a PDDL step"))?;
            let mut words = inner.split_whitespace();
            let name = words.next().ok_or_else(|| err("expected an action name after '('"))?;
            PlanStep { action: name.to_string(), args: words.map(str::to_string).collect() }
        } else {
            let (action, args) = parse_ground_call(line).map_err(|e| e.offset_by(line_no, 1))?;
            PlanStep { action, args }
        };
        steps.push(step);
    }
    Ok(steps)
}
