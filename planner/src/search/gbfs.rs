//! Satisficing search: lazy greedy best-first search in the manner of LAMA's
//! first iteration, with type-based exploration added. Two heuristics, FF
//! (with preferred operators) and landmark count ([`super::landmarks`]), give
//! four open lists — all successors by FF, FF's preferred ones by FF, all by
//! landmark count, FF's preferred ones by landmark count — and a fifth,
//! type-based list ([`TypeBuckets`]); the lists take turns, and progress (a
//! new best value of either heuristic) gives the preferred lists [`BOOST`]
//! turns. Evaluation is lazy: a successor waits in the lists under its
//! parent's values and is evaluated when taken.
//!
//! Measured, and why it is this way (the 16 IPC domains of the shared set,
//! 5 s a task): landmarks took barman from 10 to 16 solved; type-based
//! exploration then took tidybot from 9 to 18. LAMA also prefers the
//! operators that achieve an interesting landmark; here that cost childsnack 3
//! of its 6 and gained nothing elsewhere, so only FF's preferred operators
//! are used.

use super::landmarks::LandmarkGraph;
use super::registry::StateRegistry;
use super::relaxed::{HKind, Relaxed};
use super::successor::{SuccessorGen, apply, is_goal};
use super::{Budget, INF, Node, RawOutcome, RawPlan, SearchStats, extract};
use crate::ground::GroundTask;
use crate::hash::Map;
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// Turns given to the preferred lists on progress (as in Fast Downward).
const BOOST: i64 = 1000;

/// Lazy open-list entry: (the parent's value, insertion counter, parent,
/// operator), 16 bytes: a big task's lists hold millions. Values above
/// `i32::MAX` (only penalised costs reach them) tie there; the counter only
/// breaks ties (first in, first out) and wraps after 2^32 insertions.
type LazyEntry = (i32, u32, u32, u32);

/// A heuristic value as a list key.
fn key(v: i64) -> i32 {
    v.clamp(0, i64::from(i32::MAX)) as i32
}

/// Type-based exploration (Xie, Müller, Holte and Imai, AAAI 2014): entries in
/// buckets by their type (the parent's FF value and depth); a turn takes a
/// random entry of a random bucket. Greedy lists crowd into one plateau or
/// dead-end region; this list keeps reaching into the others. The random
/// numbers come from a fixed seed, so searches repeat exactly.
/// A type: the parent's FF value and depth.
type TypeKey = (i64, i64);

struct TypeBuckets {
    /// Each bucket's type and its (parent, operator) entries.
    buckets: Vec<(TypeKey, Vec<(u32, u32)>)>,
    index: Map<TypeKey, usize>,
    rng: u64,
    len: usize,
}

impl TypeBuckets {
    fn new() -> Self {
        TypeBuckets { buckets: Vec::new(), index: Default::default(), rng: 0x9E37_79B9_7F4A_7C15, len: 0 }
    }

    fn push(&mut self, key: TypeKey, parent: u32, op: u32) {
        let at = *self.index.entry(key).or_insert_with(|| {
            self.buckets.push((key, Vec::new()));
            self.buckets.len() - 1
        });
        self.buckets[at].1.push((parent, op));
        self.len += 1;
    }

    fn random(&mut self, n: usize) -> usize {
        // xorshift64*
        self.rng ^= self.rng >> 12;
        self.rng ^= self.rng << 25;
        self.rng ^= self.rng >> 27;
        (self.rng.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 32) as usize % n
    }

    fn pop(&mut self) -> Option<(u32, u32)> {
        if self.buckets.is_empty() {
            return None;
        }
        let b = self.random(self.buckets.len());
        let e = self.random(self.buckets[b].1.len());
        let entry = self.buckets[b].1.swap_remove(e);
        self.len -= 1;
        if self.buckets[b].1.is_empty() {
            let (key, _) = self.buckets.swap_remove(b);
            self.index.remove(&key);
            if let Some((moved, _)) = self.buckets.get(b) {
                self.index.insert(*moved, b);
            }
        }
        Some(entry)
    }
}

pub(super) fn lazy_gbfs(gt: &GroundTask, budget: &mut Budget, stats: &mut SearchStats) -> RawOutcome {
    lazy_gbfs_with(gt, true, budget, stats)
}

/// Lazy GBFS; `landmarks: false` leaves out the landmark-count lists (FF and
/// type-based exploration only).
pub(super) fn lazy_gbfs_with(
    gt: &GroundTask,
    landmarks: bool,
    budget: &mut Budget,
    stats: &mut SearchStats,
) -> RawOutcome {
    let succ = SuccessorGen::new(gt);
    // Unit-cost FF (action costs are ignored), but with step penalties the
    // costs steer the relaxed plans and so the preferred operators.
    let mut h = Relaxed::new(gt, !gt.penalised);
    let lm = landmarks.then(|| {
        let deadline = budget.time.map(|t| budget.start + t);
        let g = LandmarkGraph::new(gt, deadline);
        stats.landmarks = g.len();
        g
    });
    if let Some(l) = budget.time_up() {
        return RawOutcome::Limit(l);
    }
    let lm_words = lm.as_ref().map_or(0, |g| g.words);
    // The accepted landmarks of each stored state, `lm_words` words each.
    let mut accepted: Vec<u64> = Vec::new();
    let mut reg = StateRegistry::new(gt.words);
    let mut nodes: Vec<Node> = Vec::new();
    // Lists 0/1: FF all/preferred; 2/3: landmark count all/preferred.
    let lists = if lm.is_some() { 4 } else { 2 };
    let mut open: [BinaryHeap<Reverse<LazyEntry>>; 4] = Default::default();
    // List 4: type-based exploration.
    let mut typed = TypeBuckets::new();
    let mut priority = [0i64; 5];
    let mut counter = 0u32;
    let mut best = [INF; 2];
    let mut app = Vec::new();
    let mut pref = Vec::new();
    let mut next = Vec::with_capacity(gt.words);
    let mut cur: Vec<u64> = gt.init.clone();
    let (root, _) = reg.insert(&cur);
    nodes.push(Node { parent: u32::MAX, op: u32::MAX, g: 0, h: 0 });
    if let Some(g) = &lm {
        accepted.resize(lm_words, 0);
        g.initial(&cur, &mut accepted);
    }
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
            succ.applicable(gt, &cur, &mut app);
            // The artificial goal operator (a goal the compiler turned into
            // one) ends the search at once: no list should hold it back.
            if let Some(&o) = app.iter().find(|&&o| gt.ops[o as usize].schema == u32::MAX) {
                apply(gt, &gt.ops[o as usize], &cur, &mut next);
                if is_goal(gt, &next) {
                    let mut steps = extract(&nodes, current);
                    steps.push(o);
                    stats.generated = reg.len() as u64 + 1;
                    return RawOutcome::Plan(RawPlan { steps, branch: None });
                }
            }
            let lv = match &lm {
                Some(g) => g.eval(&accepted[current as usize * lm_words..(current as usize + 1) * lm_words], &cur),
                None => 0,
            };
            let mut progress = false;
            for (b, v) in best.iter_mut().zip([hv, lv]) {
                if v < *b {
                    *b = v;
                    progress = true;
                }
            }
            if progress {
                priority[1] -= BOOST;
                priority[3] -= BOOST;
            }
            stats.expanded += 1;
            pref.sort_unstable();
            pref.dedup();
            let depth = nodes[current as usize].g;
            let (hk, lk) = (key(hv), key(lv));
            for &o in &app {
                typed.push((hv, depth), current, o);
                counter = counter.wrapping_add(1);
                let is_pref = pref.binary_search(&o).is_ok();
                open[0].push(Reverse((hk, counter, current, o)));
                if is_pref {
                    open[1].push(Reverse((hk, counter, current, o)));
                }
                if lists == 4 {
                    open[2].push(Reverse((lk, counter, current, o)));
                    if is_pref {
                        open[3].push(Reverse((lk, counter, current, o)));
                    }
                }
            }
        }
        // Pick the next unseen successor.
        loop {
            // What the lists hold, by capacity (a heap's buffer doubles as it grows).
            let queued = open.iter().map(|h| h.capacity() * size_of::<LazyEntry>()).sum::<usize>() + typed.len * 8;
            let mem = reg.bytes() + (nodes.capacity() * size_of::<Node>() + accepted.capacity() * 8 + queued) as u64;
            stats.memory_bytes = stats.memory_bytes.max(mem);
            if let Some(l) = budget.check(reg.len() as u64, mem) {
                stats.generated = reg.len() as u64;
                return RawOutcome::Limit(l);
            }
            // The non-empty list with the fewest turns taken (boosts count as
            // turns given back); on ties preferred lists first, FF before
            // landmarks.
            let Some(which) = (0..lists)
                .filter(|&i| !open[i].is_empty())
                .chain((typed.len > 0).then_some(4))
                .min_by_key(|&i| (priority[i], i ^ 1))
            else {
                stats.generated = reg.len() as u64;
                return RawOutcome::Unsolvable;
            };
            priority[which] += 1;
            let taken = if which == 4 { typed.pop() } else { open[which].pop().map(|Reverse((_, _, p, o))| (p, o)) };
            let Some((parent, o)) = taken else { continue };
            let op = &gt.ops[o as usize];
            apply(gt, op, reg.get(parent), &mut next);
            let (sid, new) = reg.insert(&next);
            if !new {
                continue;
            }
            let g = nodes[parent as usize].g + op.cost;
            nodes.push(Node { parent, op: o, g, h: 0 });
            if let Some(lg) = &lm {
                let at = accepted.len();
                accepted.resize(at + lm_words, 0);
                let (before, after) = accepted.split_at_mut(at);
                let p = parent as usize * lm_words;
                lg.progress(&before[p..p + lm_words], &next, after);
            }
            current = sid;
            std::mem::swap(&mut cur, &mut next);
            break;
        }
    }
}
