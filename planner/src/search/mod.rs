//! Forward heuristic search over grounded knowledge states.
//!
//! * Optimal: A* with LM-cut (h^max on tiny tasks), reopening on cheaper paths.
//! * Satisficing: lazy greedy best-first search with FF (and its preferred
//!   operators) and the landmark-count heuristic in boosted alternating open
//!   lists, as in LAMA's first iteration, plus a type-based exploration list.
//! * Anytime: the satisficing plan, then weighted A* restarts with FF
//!   (w = 5, 3, 2, 1) bounded by the best plan's cost, while time remains.
//! * Tasks with sensing (`add(Kw, p)`: two outcomes; `add(Kv, f)`: one per
//!   value of `f`'s domain; initial `Kw` facts: branched on before the first
//!   step): AND-OR iterative-deepening search, giving a branching plan whose
//!   longest branch is as short as possible and each of whose branches is
//!   then re-planned as short as possible from its own outcome (in either
//!   mode). Outcomes that take the same plan are no branch. A fact no
//!   reachable state leaves unknown is not sensed (grounding drops it), so a
//!   domain with a sensing action searches linearly where it is never needed.
//!
//! Step penalties ([`crate::pks::plan_with_penalties`]) only change operator
//! costs (`STEP_COST + penalty`, flagged by `GroundTask::penalised`): A* then
//! minimises (length, penalty sum); satisficing search computes FF with the
//! costs; AND-OR search tries cheaper operators first.
//!
//! Overflow: costs are `i64`, `INF = i64::MAX / 4`. With penalised costs
//! (at most 2^20 + 1000 a step) g, h^max, LM-cut and g + h stay below about
//! 2^21 times the number of operators or plan steps, far below `INF`; h^add
//! (FF) sums, which can grow exponentially, are capped at `INF / 2`.
//!
//! Every search is bounded by time, node and memory limits and never loops.
//!
//! Layout: `successor` (bitset states, operator application, successor
//! generation), `registry` (the hash set of visited states), `relaxed`
//! (h^max and FF), `landmarks` (the landmark graph and landmark count),
//! `lmcut` (LM-cut), and one module per search:
//! `astar`, `gbfs`, `anytime`, `andor`.

mod andor;
mod anytime;
mod astar;
mod gbfs;
mod landmarks;
mod lmcut;
mod registry;
mod relaxed;
mod successor;
#[cfg(test)]
mod tests;

use crate::ground::GroundTask;
use std::time::{Duration, Instant};
pub(crate) use successor::applicable as applicable_in;

/// Which search to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SearchMode {
    /// A* with an admissible heuristic: cost-optimal plans.
    #[default]
    Optimal,
    /// Greedy best-first with FF and preferred operators: fast, not optimal.
    Satisficing,
    /// Satisficing, then weighted A* restarts (w = 5, 3, 2, 1) that keep the
    /// best plan while the limits allow (LAMA's anytime phase): a limit ends it
    /// with the best plan so far, not with a failure.
    Anytime,
}

/// Search bounds and mode.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SearchConfig {
    /// Optimal or satisficing.
    pub mode: SearchMode,
    /// Wall-clock limit for grounding plus search.
    pub time_limit: Option<Duration>,
    /// Maximum number of distinct states stored.
    pub node_limit: Option<u64>,
    /// Approximate limit on the memory the search keeps, in bytes.
    pub memory_limit_bytes: Option<u64>,
}

impl Default for SearchConfig {
    fn default() -> Self {
        SearchConfig {
            mode: SearchMode::Optimal,
            time_limit: Some(Duration::from_secs(30)),
            node_limit: Some(5_000_000),
            memory_limit_bytes: Some(2 << 30),
        }
    }
}

impl SearchConfig {
    /// Satisficing search with the default limits.
    pub fn satisficing() -> Self {
        SearchConfig { mode: SearchMode::Satisficing, ..Default::default() }
    }
}

/// Which bound stopped the search.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Limit {
    /// `time_limit`.
    Time,
    /// `node_limit`.
    Nodes,
    /// `memory_limit_bytes`.
    Memory,
}

impl std::fmt::Display for Limit {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Limit::Time => "time limit",
            Limit::Nodes => "node limit",
            Limit::Memory => "memory limit",
        })
    }
}

/// Search statistics.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct SearchStats {
    /// Reachable ground atoms (state variables).
    pub atoms: usize,
    /// Ground operators.
    pub operators: usize,
    /// States expanded.
    pub expanded: u64,
    /// Distinct states stored.
    pub generated: u64,
    /// Heuristic evaluations.
    pub evaluated: u64,
    /// Satisficing search: landmarks found (0 when none were looked for).
    pub landmarks: usize,
    /// Time spent grounding.
    pub grounding_time: Duration,
    /// Time spent searching.
    pub search_time: Duration,
    /// Approximate peak memory of the search, in bytes.
    pub memory_bytes: u64,
    /// Anytime search: the cost of each plan found, in order (the last is the
    /// plan returned).
    pub plan_costs: Vec<i64>,
    /// Anytime search: a restart found nothing cheaper than the plan returned,
    /// which is therefore optimal.
    pub proved_best: bool,
}

/// A plan over ground operator indices.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct RawPlan {
    pub steps: Vec<u32>,
    /// After the steps: the sensed atom and the plans for its true/false outcome.
    pub branch: Option<(u32, Box<RawPlan>, Box<RawPlan>)>,
}

pub(crate) enum RawOutcome {
    Plan(RawPlan),
    Unsolvable,
    Limit(Limit),
}

/// "Infinite" heuristic value and atom cost: large enough to dominate, small
/// enough that adding costs never overflows.
const INF: i64 = i64::MAX / 4;

struct Budget {
    start: Instant,
    time: Option<Duration>,
    nodes: Option<u64>,
    memory: Option<u64>,
    ticks: u64,
}

impl Budget {
    fn check(&mut self, nodes: u64, memory: u64) -> Option<Limit> {
        if self.nodes.is_some_and(|n| nodes > n) {
            return Some(Limit::Nodes);
        }
        if self.memory.is_some_and(|m| memory > m) {
            return Some(Limit::Memory);
        }
        self.ticks += 1;
        // Checked on every call: one expansion can be expensive (LM-cut on many
        // successors), so counting calls would overshoot the limit.
        self.time_up()
    }

    fn time_up(&self) -> Option<Limit> {
        if self.time.is_some_and(|t| self.start.elapsed() > t) { Some(Limit::Time) } else { None }
    }
}

#[derive(Clone, Copy)]
struct Node {
    parent: u32,
    op: u32,
    g: i64,
    h: i64,
}

fn extract(nodes: &[Node], mut id: u32) -> Vec<u32> {
    let mut steps = Vec::new();
    while nodes[id as usize].parent != u32::MAX {
        steps.push(nodes[id as usize].op);
        id = nodes[id as usize].parent;
    }
    steps.reverse();
    steps
}

/// Runs the configured search. `started` is when planning began (grounding
/// counts against the time limit).
pub(crate) fn search(gt: &GroundTask, config: &SearchConfig, started: Instant, stats: &mut SearchStats) -> RawOutcome {
    let t0 = Instant::now();
    let mut budget = Budget {
        start: started,
        time: config.time_limit,
        nodes: config.node_limit,
        memory: config.memory_limit_bytes,
        ticks: 0,
    };
    let out = if gt.goal_unreachable {
        RawOutcome::Unsolvable
    } else if gt.has_sensing {
        andor::and_or(gt, config, &mut budget, stats)
    } else {
        match config.mode {
            SearchMode::Optimal => astar::astar(gt, &mut budget, stats),
            SearchMode::Satisficing => gbfs::lazy_gbfs(gt, &mut budget, stats),
            SearchMode::Anytime => anytime::anytime(gt, &mut budget, stats),
        }
    };
    stats.search_time = t0.elapsed();
    out
}
