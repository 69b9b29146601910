//! Forward heuristic search over grounded knowledge states.
//!
//! * Optimal: A* with LM-cut (h^max on tiny tasks), reopening on cheaper paths.
//! * Satisficing: lazy greedy best-first search with the FF heuristic and
//!   preferred operators in a boosted alternation queue (as in LAMA/Fast Downward).
//! * Tasks with sensing (`Kw` effects): AND-OR iterative-deepening search over
//!   both outcomes, giving a branching plan; depth-optimal in optimal mode.
//!
//! Every search is bounded by time, node and memory limits and never loops.

use crate::ground::{GOp, GroundTask};
use std::cmp::Reverse;
use std::collections::{BinaryHeap, HashMap};
use std::time::{Duration, Instant};

/// Which search to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SearchMode {
    /// A* with an admissible heuristic: cost-optimal plans.
    #[default]
    Optimal,
    /// Greedy best-first with FF and preferred operators: fast, not optimal.
    Satisficing,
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
    /// Time spent grounding.
    pub grounding_time: Duration,
    /// Time spent searching.
    pub search_time: Duration,
    /// Approximate peak memory of the search, in bytes.
    pub memory_bytes: u64,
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

#[inline]
fn get(s: &[u64], a: u32) -> bool {
    s[a as usize / 64] >> (a % 64) & 1 == 1
}
#[inline]
fn set(s: &mut [u64], a: u32) {
    s[a as usize / 64] |= 1 << (a % 64);
}
#[inline]
fn clear(s: &mut [u64], a: u32) {
    s[a as usize / 64] &= !(1 << (a % 64));
}

pub(crate) fn applicable(op: &GOp, s: &[u64]) -> bool {
    op.pre_pos.iter().all(|&a| get(s, a)) && op.pre_neg.iter().all(|&a| !get(s, a))
}

pub(crate) fn is_goal(gt: &GroundTask, s: &[u64]) -> bool {
    gt.goal_pos.iter().all(|&a| get(s, a)) && gt.goal_neg.iter().all(|&a| !get(s, a))
}

/// Applies the deterministic part of an operator and the update rules.
pub(crate) fn apply(gt: &GroundTask, op: &GOp, s: &[u64], out: &mut Vec<u64>) {
    out.clear();
    out.extend_from_slice(s);
    for &d in &op.del {
        clear(out, d);
    }
    if op.cond.is_empty() {
        for &a in &op.add {
            set(out, a);
        }
    } else {
        let fired: Vec<bool> =
            op.cond.iter().map(|c| c.pos.iter().all(|&a| get(s, a)) && c.neg.iter().all(|&a| !get(s, a))).collect();
        for (c, &f) in op.cond.iter().zip(&fired) {
            if f {
                for &d in &c.del {
                    clear(out, d);
                }
            }
        }
        for &a in &op.add {
            set(out, a);
        }
        for (c, &f) in op.cond.iter().zip(&fired) {
            if f {
                for &a in &c.add {
                    set(out, a);
                }
            }
        }
    }
    apply_rules(gt, out);
}

fn apply_rules(gt: &GroundTask, s: &mut [u64]) {
    if gt.rules.is_empty() {
        return;
    }
    for _round in 0..64 {
        let mut changed = false;
        for r in &gt.rules {
            if r.pos.iter().all(|&a| get(s, a)) && r.neg.iter().all(|&a| !get(s, a)) {
                for &d in &r.del {
                    if get(s, d) && !r.add.contains(&d) {
                        clear(s, d);
                        changed = true;
                    }
                }
                for &a in &r.add {
                    if !get(s, a) {
                        set(s, a);
                        changed = true;
                    }
                }
            }
        }
        if !changed {
            break;
        }
    }
}

/// Outcomes of sensing after `apply`: the unresolved sensed facts.
fn unresolved_senses(op: &GOp, s: &[u64]) -> Vec<(u32, Option<u32>)> {
    op.sense.iter().filter(|(p, n)| !get(s, *p) && !n.is_some_and(|n| get(s, n))).copied().collect()
}

/// Successor generator: each operator is filed under one positive precondition
/// atom, so only operators whose key atom is true get checked.
pub(crate) struct SuccessorGen {
    by_key: Vec<Vec<u32>>,
    no_key: Vec<u32>,
}

impl SuccessorGen {
    pub fn new(gt: &GroundTask) -> Self {
        let mut pred_size: HashMap<u32, usize> = HashMap::new();
        for a in &gt.atoms {
            *pred_size.entry(a.pred).or_default() += 1;
        }
        let mut by_key = vec![Vec::new(); gt.atoms.len()];
        let mut no_key = Vec::new();
        for (i, op) in gt.ops.iter().enumerate() {
            match op.pre_pos.iter().max_by_key(|&&a| (pred_size[&gt.atoms[a as usize].pred], a)) {
                Some(&k) => by_key[k as usize].push(i as u32),
                None => no_key.push(i as u32),
            }
        }
        SuccessorGen { by_key, no_key }
    }

    pub fn applicable(&self, gt: &GroundTask, s: &[u64], out: &mut Vec<u32>) {
        out.clear();
        for &o in &self.no_key {
            if applicable(&gt.ops[o as usize], s) {
                out.push(o);
            }
        }
        for (w, &word) in s.iter().enumerate() {
            let mut bits = word;
            while bits != 0 {
                let b = bits.trailing_zeros();
                bits &= bits - 1;
                let atom = w * 64 + b as usize;
                if let Some(list) = self.by_key.get(atom) {
                    for &o in list {
                        if applicable(&gt.ops[o as usize], s) {
                            out.push(o);
                        }
                    }
                }
            }
        }
        out.sort_unstable();
    }
}

/// Open-addressing hash set of states stored contiguously in one arena.
pub(crate) struct StateRegistry {
    words: usize,
    arena: Vec<u64>,
    table: Vec<u32>,
    len: usize,
}

fn hash_state(s: &[u64]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &w in s {
        h = (h ^ w).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        h ^= h >> 29;
    }
    h
}

impl StateRegistry {
    pub fn new(words: usize) -> Self {
        StateRegistry { words, arena: Vec::new(), table: vec![u32::MAX; 1024], len: 0 }
    }

    pub fn get(&self, id: u32) -> &[u64] {
        &self.arena[id as usize * self.words..(id as usize + 1) * self.words]
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn bytes(&self) -> u64 {
        (self.arena.capacity() * 8 + self.table.len() * 4) as u64
    }

    /// Returns (id, newly inserted).
    pub fn insert(&mut self, s: &[u64]) -> (u32, bool) {
        if (self.len + 1) * 10 > self.table.len() * 7 {
            self.grow();
        }
        let mask = self.table.len() - 1;
        let mut i = hash_state(s) as usize & mask;
        loop {
            let slot = self.table[i];
            if slot == u32::MAX {
                let id = self.len as u32;
                self.arena.extend_from_slice(s);
                self.table[i] = id;
                self.len += 1;
                return (id, true);
            }
            if self.get(slot) == s {
                return (slot, false);
            }
            i = (i + 1) & mask;
        }
    }

    fn grow(&mut self) {
        let new_len = self.table.len() * 2;
        let mut table = vec![u32::MAX; new_len];
        let mask = new_len - 1;
        for id in 0..self.len as u32 {
            let mut i = hash_state(self.get(id)) as usize & mask;
            while table[i] != u32::MAX {
                i = (i + 1) & mask;
            }
            table[i] = id;
        }
        self.table = table;
    }
}

/// Which relaxed heuristic to compute.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum HKind {
    Max,
    Ff,
}

struct RAct {
    pre: Vec<u32>,
    add: Vec<u32>,
    cost: i64,
    op: u32,
}

/// Delete-relaxation heuristics (h^max, FF with preferred operators).
pub(crate) struct Relaxed {
    acts: Vec<RAct>,
    pre_of: Vec<Vec<u32>>,
    no_pre: Vec<u32>,
    goal: Vec<u32>,
    atom_cost: Vec<i64>,
    unsat: Vec<u32>,
    acc: Vec<i64>,
    supporter: Vec<u32>,
    heap: BinaryHeap<Reverse<(i64, u32)>>,
    /// Bucket queue used instead of the heap when costs are small integers.
    buckets: Vec<Vec<u32>>,
    use_buckets: bool,
    init_unsat: Vec<u32>,
    is_goal: Vec<bool>,
    marked: Vec<bool>,
    act_marked: Vec<bool>,
}

const INF: i64 = i64::MAX / 4;

impl Relaxed {
    pub fn new(gt: &GroundTask, unit: bool) -> Self {
        let mut acts = Vec::new();
        let cost_of = |op: &GOp| {
            if op.schema == u32::MAX {
                0
            } else if unit {
                1
            } else {
                op.cost
            }
        };
        for (i, op) in gt.ops.iter().enumerate() {
            let mut pre = op.pre_pos.clone();
            pre.sort_unstable();
            pre.dedup();
            let mut add = op.add.clone();
            for (p, n) in &op.sense {
                add.push(*p);
                add.extend(n);
            }
            if !add.is_empty() {
                acts.push(RAct { pre: pre.clone(), add, cost: cost_of(op), op: i as u32 });
            }
            for ce in &op.cond {
                let mut p = pre.clone();
                p.extend(&ce.pos);
                p.sort_unstable();
                p.dedup();
                if !ce.add.is_empty() {
                    acts.push(RAct { pre: p, add: ce.add.clone(), cost: cost_of(op), op: i as u32 });
                }
            }
        }
        for r in &gt.rules {
            let mut p = r.pos.clone();
            p.sort_unstable();
            p.dedup();
            if !r.add.is_empty() {
                acts.push(RAct { pre: p, add: r.add.clone(), cost: 0, op: u32::MAX });
            }
        }
        let n = gt.atoms.len();
        let mut pre_of = vec![Vec::new(); n];
        let mut no_pre = Vec::new();
        for (i, a) in acts.iter().enumerate() {
            if a.pre.is_empty() {
                no_pre.push(i as u32);
            }
            for &p in &a.pre {
                pre_of[p as usize].push(i as u32);
            }
        }
        let mut goal = gt.goal_pos.clone();
        goal.sort_unstable();
        goal.dedup();
        let na = acts.len();
        let init_unsat: Vec<u32> = acts.iter().map(|a| a.pre.len() as u32).collect();
        let mut is_goal = vec![false; n];
        for &g in &goal {
            is_goal[g as usize] = true;
        }
        let use_buckets = unit;
        Relaxed {
            buckets: Vec::new(),
            use_buckets,
            init_unsat,
            is_goal,
            acts,
            pre_of,
            no_pre,
            goal,
            atom_cost: vec![INF; n],
            unsat: vec![0; na],
            acc: vec![0; na],
            supporter: vec![u32::MAX; n],
            heap: BinaryHeap::new(),
            marked: vec![false; n],
            act_marked: vec![false; na],
        }
    }

    /// Heuristic value of `s`, `None` for a (relaxed) dead end. With FF,
    /// `preferred` receives the operators of the relaxed plan applicable in `s`.
    pub fn eval(&mut self, s: &[u64], kind: HKind, mut preferred: Option<&mut Vec<u32>>) -> Option<i64> {
        let combine_max = kind == HKind::Max;
        self.atom_cost.fill(INF);
        self.supporter.fill(u32::MAX);
        self.heap.clear();
        for b in &mut self.buckets {
            b.clear();
        }
        self.unsat.copy_from_slice(&self.init_unsat);
        self.acc.fill(0);
        for (w, &word) in s.iter().enumerate() {
            let mut bits = word;
            while bits != 0 {
                let a = (w * 64) as u32 + bits.trailing_zeros();
                bits &= bits - 1;
                if (a as usize) < self.atom_cost.len() {
                    self.atom_cost[a as usize] = 0;
                    self.push(0, a);
                }
            }
        }
        for i in 0..self.no_pre.len() {
            let ai = self.no_pre[i];
            self.fire(ai, 0);
        }
        let mut goals_left = self.goal.iter().filter(|&&g| self.atom_cost[g as usize] != 0).count();
        let mut bucket = 0usize;
        let mut cursor = 0usize;
        loop {
            let (c, atom) = if self.use_buckets {
                // FIFO within a bucket: ties go to the earliest achiever.
                while bucket < self.buckets.len() && cursor >= self.buckets[bucket].len() {
                    bucket += 1;
                    cursor = 0;
                }
                match self.buckets.get(bucket).and_then(|b| b.get(cursor)) {
                    Some(&a) => {
                        cursor += 1;
                        (bucket as i64, a)
                    }
                    None => break,
                }
            } else {
                match self.heap.pop() {
                    Some(Reverse(x)) => x,
                    None => break,
                }
            };
            if c > self.atom_cost[atom as usize] {
                continue;
            }
            if c > 0 && self.is_goal[atom as usize] {
                goals_left -= 1;
                if goals_left == 0 {
                    break;
                }
            }
            for k in 0..self.pre_of[atom as usize].len() {
                let ai = self.pre_of[atom as usize][k] as usize;
                self.unsat[ai] -= 1;
                self.acc[ai] = if combine_max { self.acc[ai].max(c) } else { self.acc[ai] + c };
                if self.unsat[ai] == 0 {
                    let base = self.acc[ai];
                    self.fire(ai as u32, base);
                }
            }
        }
        let mut h = 0i64;
        for &g in &self.goal {
            let c = self.atom_cost[g as usize];
            if c >= INF {
                return None;
            }
            h = h.max(c);
        }
        if kind == HKind::Max {
            return Some(h);
        }
        // FF: extract a relaxed plan from best supporters.
        self.marked.fill(false);
        self.act_marked.fill(false);
        let mut stack: Vec<u32> = self.goal.clone();
        let mut total = 0i64;
        while let Some(a) = stack.pop() {
            if self.marked[a as usize] {
                continue;
            }
            self.marked[a as usize] = true;
            if self.atom_cost[a as usize] == 0 {
                continue;
            }
            let sup = self.supporter[a as usize];
            if sup == u32::MAX || self.act_marked[sup as usize] {
                continue;
            }
            self.act_marked[sup as usize] = true;
            let act = &self.acts[sup as usize];
            total += act.cost;
            if let Some(p) = preferred.as_deref_mut()
                && act.op != u32::MAX
                && act.pre.iter().all(|&q| self.atom_cost[q as usize] == 0)
            {
                p.push(act.op);
            }
            stack.extend_from_slice(&act.pre);
        }
        Some(total)
    }

    #[inline]
    fn push(&mut self, cost: i64, atom: u32) {
        if self.use_buckets {
            let c = cost as usize;
            if c >= self.buckets.len() {
                self.buckets.resize_with(c + 1, Vec::new);
            }
            self.buckets[c].push(atom);
        } else {
            self.heap.push(Reverse((cost, atom)));
        }
    }

    fn fire(&mut self, ai: u32, base: i64) {
        let cand = base + self.acts[ai as usize].cost;
        for k in 0..self.acts[ai as usize].add.len() {
            let a = self.acts[ai as usize].add[k];
            if cand < self.atom_cost[a as usize] {
                self.atom_cost[a as usize] = cand;
                self.supporter[a as usize] = ai;
                self.push(cand, a);
            }
        }
    }
}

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
        and_or(gt, config, &mut budget, stats)
    } else {
        match config.mode {
            SearchMode::Optimal => astar(gt, &mut budget, stats),
            SearchMode::Satisficing => lazy_gbfs(gt, &mut budget, stats),
        }
    };
    stats.search_time = t0.elapsed();
    out
}

/// Operator count up to which A* uses h^max instead of LM-cut: on tiny tasks
/// (the make-drink domain has ~50 ground operators) a cheap evaluation beats
/// fewer expansions (benchmarked: combined make-drink 2.1 ms with h^max,
/// 6.6 ms with LM-cut).
const SMALL_TASK_OPS: usize = 128;

/// The admissible heuristic of optimal search.
enum OptimalH {
    Max(Relaxed),
    LmCut(LmCut),
}

impl OptimalH {
    fn new(gt: &GroundTask) -> Self {
        if gt.ops.len() <= SMALL_TASK_OPS {
            OptimalH::Max(Relaxed::new(gt, gt.unit_cost))
        } else {
            OptimalH::LmCut(LmCut::new(gt))
        }
    }

    fn eval(&mut self, s: &[u64]) -> Option<i64> {
        match self {
            OptimalH::Max(r) => r.eval(s, HKind::Max, None),
            OptimalH::LmCut(l) => l.eval(s),
        }
    }
}

fn astar(gt: &GroundTask, budget: &mut Budget, stats: &mut SearchStats) -> RawOutcome {
    let succ = SuccessorGen::new(gt);
    let mut h = OptimalH::new(gt);
    let mut reg = StateRegistry::new(gt.words);
    let mut nodes: Vec<Node> = Vec::new();
    let mut closed: Vec<bool> = Vec::new();
    let mut open: BinaryHeap<Reverse<(i64, i64, u32)>> = BinaryHeap::new();
    stats.evaluated += 1;
    let Some(h0) = h.eval(&gt.init) else { return RawOutcome::Unsolvable };
    let (root, _) = reg.insert(&gt.init);
    nodes.push(Node { parent: u32::MAX, op: u32::MAX, g: 0, h: h0 });
    closed.push(false);
    open.push(Reverse((h0, h0, root)));
    let mut app = Vec::new();
    let mut next = Vec::with_capacity(gt.words);
    let mut cur = Vec::with_capacity(gt.words);
    while let Some(Reverse((f, _, id))) = open.pop() {
        let node = nodes[id as usize];
        if closed[id as usize] || f > node.g + node.h {
            continue;
        }
        closed[id as usize] = true;
        cur.clear();
        cur.extend_from_slice(reg.get(id));
        if is_goal(gt, &cur) {
            stats.generated = reg.len() as u64;
            return RawOutcome::Plan(RawPlan { steps: extract(&nodes, id), branch: None });
        }
        let mem = reg.bytes() + (nodes.len() * 32 + open.len() * 24) as u64;
        stats.memory_bytes = stats.memory_bytes.max(mem);
        if let Some(l) = budget.check(reg.len() as u64, mem) {
            stats.generated = reg.len() as u64;
            return RawOutcome::Limit(l);
        }
        stats.expanded += 1;
        succ.applicable(gt, &cur, &mut app);
        for (k, &o) in app.iter().enumerate() {
            if k % 16 == 15
                && let Some(l) = budget.time_up()
            {
                stats.generated = reg.len() as u64;
                return RawOutcome::Limit(l);
            }
            let op = &gt.ops[o as usize];
            apply(gt, op, &cur, &mut next);
            let g = node.g + if op.schema == u32::MAX { 0 } else { op.cost };
            let (sid, new) = reg.insert(&next);
            if new {
                stats.evaluated += 1;
                match h.eval(&next) {
                    Some(hv) => {
                        nodes.push(Node { parent: id, op: o, g, h: hv });
                        closed.push(false);
                        open.push(Reverse((g + hv, hv, sid)));
                    }
                    None => {
                        nodes.push(Node { parent: id, op: o, g, h: INF });
                        closed.push(true);
                    }
                }
            } else if g < nodes[sid as usize].g && nodes[sid as usize].h < INF {
                let n = &mut nodes[sid as usize];
                n.g = g;
                n.parent = id;
                n.op = o;
                closed[sid as usize] = false;
                open.push(Reverse((g + n.h, n.h, sid)));
            }
        }
    }
    stats.generated = reg.len() as u64;
    RawOutcome::Unsolvable
}

/// Lazy open-list entry: (h of the parent, insertion counter, parent, operator).
type LazyEntry = (i64, u64, u32, u32);

fn lazy_gbfs(gt: &GroundTask, budget: &mut Budget, stats: &mut SearchStats) -> RawOutcome {
    let succ = SuccessorGen::new(gt);
    let mut h = Relaxed::new(gt, true);
    let mut reg = StateRegistry::new(gt.words);
    let mut nodes: Vec<Node> = Vec::new();
    // Entries: (h of parent, insertion counter, parent id, operator).
    let mut open: [BinaryHeap<Reverse<LazyEntry>>; 2] = [BinaryHeap::new(), BinaryHeap::new()];
    let mut priority = [0i64; 2];
    let mut counter = 0u64;
    let mut best_h = INF;
    let mut app = Vec::new();
    let mut pref = Vec::new();
    let mut next = Vec::with_capacity(gt.words);
    let mut cur: Vec<u64> = gt.init.clone();
    let (root, _) = reg.insert(&cur);
    nodes.push(Node { parent: u32::MAX, op: u32::MAX, g: 0, h: 0 });
    let mut current = root;
    loop {
        // Evaluate and expand `current`.
        if is_goal(gt, &cur) {
            stats.generated = reg.len() as u64;
            return RawOutcome::Plan(RawPlan { steps: extract(&nodes, current), branch: None });
        }
        stats.evaluated += 1;
        pref.clear();
        if let Some(hv) = h.eval(&cur, HKind::Ff, Some(&mut pref)) {
            if hv < best_h {
                best_h = hv;
                priority[1] -= 1000;
            }
            stats.expanded += 1;
            succ.applicable(gt, &cur, &mut app);
            pref.sort_unstable();
            pref.dedup();
            for &o in &app {
                counter += 1;
                let is_pref = pref.binary_search(&o).is_ok();
                if is_pref {
                    open[1].push(Reverse((hv, counter, current, o)));
                }
                open[0].push(Reverse((hv, counter, current, o)));
            }
        }
        // Pick the next unseen successor.
        loop {
            let mem = reg.bytes() + (nodes.len() * 32 + (open[0].len() + open[1].len()) * 32) as u64;
            stats.memory_bytes = stats.memory_bytes.max(mem);
            if let Some(l) = budget.check(reg.len() as u64, mem) {
                stats.generated = reg.len() as u64;
                return RawOutcome::Limit(l);
            }
            let which = match (open[0].is_empty(), open[1].is_empty()) {
                (true, true) => {
                    stats.generated = reg.len() as u64;
                    return RawOutcome::Unsolvable;
                }
                (false, true) => 0,
                (true, false) => 1,
                (false, false) => {
                    if priority[1] <= priority[0] {
                        1
                    } else {
                        0
                    }
                }
            };
            priority[which] += 1;
            let Some(Reverse((_, _, parent, o))) = open[which].pop() else { continue };
            let op = &gt.ops[o as usize];
            apply(gt, op, reg.get(parent), &mut next);
            let (sid, new) = reg.insert(&next);
            if !new {
                continue;
            }
            let g = nodes[parent as usize].g + op.cost;
            nodes.push(Node { parent, op: o, g, h: 0 });
            current = sid;
            std::mem::swap(&mut cur, &mut next);
            break;
        }
    }
}

/// AND-OR search for tasks with sensing: iterative deepening on the plan depth
/// (longest branch, in steps), pruned by h^max, with a table of states proved
/// unsolvable within a depth.
fn and_or(gt: &GroundTask, config: &SearchConfig, budget: &mut Budget, stats: &mut SearchStats) -> RawOutcome {
    let succ = SuccessorGen::new(gt);
    let mut h = Relaxed::new(gt, true);
    let mut failed: HashMap<Vec<u64>, i64> = HashMap::new();
    let Some(h0) = h.eval(&gt.init, HKind::Max, None) else { return RawOutcome::Unsolvable };
    let max_depth = 256;
    let mut bound = h0;
    let _ = config;
    while bound <= max_depth {
        let mut ctx = AoCtx { gt, succ: &succ, h: &mut h, failed: &mut failed, budget, stats, limit: None };
        let r = ctx.solve(&gt.init, bound);
        if let Some(l) = ctx.limit {
            return RawOutcome::Limit(l);
        }
        if let Some(p) = r {
            stats.generated = failed.len() as u64;
            return RawOutcome::Plan(p);
        }
        bound += 1;
    }
    RawOutcome::Limit(Limit::Nodes)
}

struct AoCtx<'a> {
    gt: &'a GroundTask,
    succ: &'a SuccessorGen,
    h: &'a mut Relaxed,
    failed: &'a mut HashMap<Vec<u64>, i64>,
    budget: &'a mut Budget,
    stats: &'a mut SearchStats,
    limit: Option<Limit>,
}

impl AoCtx<'_> {
    fn solve(&mut self, s: &[u64], bound: i64) -> Option<RawPlan> {
        if self.limit.is_some() {
            return None;
        }
        if is_goal(self.gt, s) {
            return Some(RawPlan { steps: vec![], branch: None });
        }
        if bound <= 0 {
            return None;
        }
        if self.failed.get(s).is_some_and(|&b| b >= bound) {
            return None;
        }
        self.stats.evaluated += 1;
        match self.h.eval(s, HKind::Max, None) {
            Some(hv) if hv <= bound => {}
            _ => return None,
        }
        let mem = (self.failed.len() * (self.gt.words * 8 + 48)) as u64;
        self.stats.memory_bytes = self.stats.memory_bytes.max(mem);
        if let Some(l) = self.budget.check(self.failed.len() as u64, mem) {
            self.limit = Some(l);
            return None;
        }
        self.stats.expanded += 1;
        let mut app = Vec::new();
        self.succ.applicable(self.gt, s, &mut app);
        let mut next = Vec::new();
        for o in app {
            let op = &self.gt.ops[o as usize];
            apply(self.gt, op, s, &mut next);
            let unresolved = unresolved_senses(op, &next);
            let sub = self.solve_outcomes(&next, &unresolved, bound - 1);
            if let Some(mut p) = sub {
                p.steps.insert(0, o);
                return Some(p);
            }
            if self.limit.is_some() {
                return None;
            }
        }
        self.failed.insert(s.to_vec(), bound);
        None
    }

    /// Solves every outcome of the unresolved sensed facts.
    fn solve_outcomes(&mut self, s: &[u64], unresolved: &[(u32, Option<u32>)], bound: i64) -> Option<RawPlan> {
        let Some((&(p, n), rest)) = unresolved.split_first() else { return self.solve(s, bound) };
        let mut yes = s.to_vec();
        set(&mut yes, p);
        if let Some(n) = n {
            clear(&mut yes, n);
        }
        apply_rules(self.gt, &mut yes);
        let mut no = s.to_vec();
        clear(&mut no, p);
        if let Some(n) = n {
            set(&mut no, n);
        }
        apply_rules(self.gt, &mut no);
        let t = self.solve_outcomes(&yes, rest, bound)?;
        let f = self.solve_outcomes(&no, rest, bound)?;
        Some(RawPlan { steps: vec![], branch: Some((p, Box::new(t), Box::new(f))) })
    }
}

/// The LM-cut heuristic (Helmert & Domshlak 2009): admissible and much more
/// informed than h^max; used by optimal A*.
pub(crate) struct LmCut {
    pre: Vec<Vec<u32>>,
    add: Vec<Vec<u32>>,
    base_cost: Vec<i64>,
    cost: Vec<i64>,
    pre_of: Vec<Vec<u32>>,
    achievers: Vec<Vec<u32>>,
    goal: Vec<u32>,
    hmax: Vec<i64>,
    unsat: Vec<u32>,
    pcf: Vec<u32>,
    zone: Vec<bool>,
    reached: Vec<bool>,
    heap: BinaryHeap<Reverse<(i64, u32)>>,
}

impl LmCut {
    pub fn new(gt: &GroundTask) -> Self {
        let n = gt.atoms.len() + 2; // + artificial init and goal atoms
        let (init_atom, goal_atom) = ((n - 2) as u32, (n - 1) as u32);
        let mut pre = Vec::new();
        let mut add = Vec::new();
        let mut base_cost = Vec::new();
        let mut push = |p: Vec<u32>, a: Vec<u32>, c: i64| {
            let mut p = p;
            p.sort_unstable();
            p.dedup();
            if p.is_empty() {
                p.push(init_atom);
            }
            pre.push(p);
            add.push(a);
            base_cost.push(c);
        };
        for op in &gt.ops {
            let c = if op.schema == u32::MAX { 0 } else { op.cost };
            let mut a = op.add.clone();
            for (p, n) in &op.sense {
                a.push(*p);
                a.extend(n);
            }
            if !a.is_empty() {
                push(op.pre_pos.clone(), a, c);
            }
            for ce in &op.cond {
                let mut p = op.pre_pos.clone();
                p.extend(&ce.pos);
                push(p, ce.add.clone(), c);
            }
        }
        for r in &gt.rules {
            push(r.pos.clone(), r.add.clone(), 0);
        }
        push(gt.goal_pos.clone(), vec![goal_atom], 0);
        let na = pre.len();
        let mut pre_of = vec![Vec::new(); n];
        let mut achievers = vec![Vec::new(); n];
        for i in 0..na {
            for &p in &pre[i] {
                pre_of[p as usize].push(i as u32);
            }
            for &e in &add[i] {
                achievers[e as usize].push(i as u32);
            }
        }
        LmCut {
            cost: base_cost.clone(),
            pre,
            add,
            base_cost,
            pre_of,
            achievers,
            goal: vec![goal_atom],
            hmax: vec![INF; n],
            unsat: vec![0; na],
            pcf: vec![0; na],
            zone: vec![false; n],
            reached: vec![false; n],
            heap: BinaryHeap::new(),
        }
    }

    fn compute_hmax(&mut self, s: &[u64]) {
        let n = self.hmax.len();
        self.hmax.fill(INF);
        self.heap.clear();
        for i in 0..self.pre.len() {
            self.unsat[i] = self.pre[i].len() as u32;
        }
        let init_atom = (n - 2) as u32;
        self.hmax[init_atom as usize] = 0;
        self.heap.push(Reverse((0, init_atom)));
        for a in 0..(n - 2) as u32 {
            if get(s, a) {
                self.hmax[a as usize] = 0;
                self.heap.push(Reverse((0, a)));
            }
        }
        while let Some(Reverse((c, atom))) = self.heap.pop() {
            if c > self.hmax[atom as usize] {
                continue;
            }
            for k in 0..self.pre_of[atom as usize].len() {
                let ai = self.pre_of[atom as usize][k] as usize;
                self.unsat[ai] -= 1;
                if self.unsat[ai] == 0 {
                    // The last precondition reached has the maximal h^max.
                    self.pcf[ai] = atom;
                    let cand = c + self.cost[ai];
                    for j in 0..self.add[ai].len() {
                        let e = self.add[ai][j] as usize;
                        if cand < self.hmax[e] {
                            self.hmax[e] = cand;
                            self.heap.push(Reverse((cand, e as u32)));
                        }
                    }
                }
            }
        }
    }

    /// LM-cut value of `s`; `None` for a relaxed dead end.
    pub fn eval(&mut self, s: &[u64]) -> Option<i64> {
        self.cost.copy_from_slice(&self.base_cost);
        let goal = self.goal[0] as usize;
        let n = self.hmax.len();
        let mut h = 0i64;
        for _round in 0..100_000 {
            self.compute_hmax(s);
            if self.hmax[goal] >= INF {
                return None;
            }
            if self.hmax[goal] == 0 {
                return Some(h);
            }
            // Goal zone: backwards from the goal through zero-cost achievers' pcf.
            self.zone.fill(false);
            let mut stack = vec![goal as u32];
            self.zone[goal] = true;
            while let Some(p) = stack.pop() {
                for &ai in &self.achievers[p as usize] {
                    let ai = ai as usize;
                    if self.unsat[ai] == 0 && self.cost[ai] == 0 {
                        let q = self.pcf[ai] as usize;
                        if !self.zone[q] {
                            self.zone[q] = true;
                            stack.push(q as u32);
                        }
                    }
                }
            }
            // Forward from the initial atoms without entering the zone; collect the cut.
            self.reached.fill(false);
            let mut queue: Vec<u32> = Vec::new();
            let init_atom = n - 2;
            self.reached[init_atom] = true;
            queue.push(init_atom as u32);
            for a in 0..n - 2 {
                if get(s, a as u32) {
                    self.reached[a] = true;
                    queue.push(a as u32);
                }
            }
            let mut cut: Vec<u32> = Vec::new();
            while let Some(p) = queue.pop() {
                for &ai in &self.pre_of[p as usize] {
                    let a = ai as usize;
                    if self.unsat[a] != 0 || self.pcf[a] != p {
                        continue;
                    }
                    let mut in_cut = false;
                    for &e in &self.add[a] {
                        if self.zone[e as usize] {
                            in_cut = true;
                        } else if !self.reached[e as usize] {
                            self.reached[e as usize] = true;
                            queue.push(e);
                        }
                    }
                    if in_cut {
                        cut.push(ai);
                    }
                }
            }
            cut.sort_unstable();
            cut.dedup();
            let m = cut.iter().map(|&a| self.cost[a as usize]).min().unwrap_or(0);
            if m <= 0 {
                // Only zero-cost operators cross: h^max would be 0; cannot happen
                // with a positive goal cost, but never loop.
                return Some(h);
            }
            h += m;
            for &a in &cut {
                self.cost[a as usize] -= m;
            }
        }
        Some(h)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pks::{parse_domain, parse_task};

    fn armar(task: &str) -> GroundTask {
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/fixtures/armar3/");
        let d = parse_domain(&std::fs::read_to_string(format!("{dir}domain.pks")).unwrap()).unwrap();
        let t = parse_task(&std::fs::read_to_string(format!("{dir}{task}")).unwrap()).unwrap();
        let ir = crate::pks::compile_for_tests(&d, &t.state, &t.goal);
        crate::ground::ground(&ir).unwrap()
    }

    #[test]
    fn lmcut_is_between_hmax_and_the_optimal_cost() {
        for (task, optimum) in [
            ("task-cup1-applejuice.pks", 11),
            ("task-holding-cup1.pks", 9),
            ("task-stacked-cups.pks", 6),
            ("task-combined.pks", 14),
        ] {
            let gt = armar(task);
            let hmax = Relaxed::new(&gt, true).eval(&gt.init, HKind::Max, None).unwrap();
            let lmcut = LmCut::new(&gt).eval(&gt.init).unwrap();
            assert!(hmax <= lmcut && lmcut <= optimum, "{task}: h^max {hmax}, LM-cut {lmcut}, optimum {optimum}");
        }
    }

    #[test]
    fn goal_state_has_heuristic_zero() {
        let mut gt = armar("task-stacked-cups.pks");
        gt.goal_pos.retain(|&g| get(&gt.init, g));
        gt.goal_neg.clear();
        assert_eq!(LmCut::new(&gt).eval(&gt.init), Some(0));
        assert_eq!(Relaxed::new(&gt, true).eval(&gt.init, HKind::Ff, None), Some(0));
    }
}
