//! Landmarks and the landmark-count heuristic (Richter & Westphal, JAIR 2010).
//!
//! A landmark is a fact (or a disjunction of facts) that every plan makes
//! true at some point. They are found by back-chaining from the goal in the
//! delete relaxation, in the manner of Richter, Helmert and Westphal (2008):
//! for a landmark `L` not true initially, its *possible first achievers* are
//! the (relaxed) actions adding `L` whose preconditions are reachable without
//! any action that adds `L`. A fact every first achiever needs is a landmark
//! ordered greedy-necessarily before `L`; facts of one predicate of which every
//! first achiever needs at least one form a disjunctive landmark (at most
//! [`MAX_DISJUNCTION`] facts). A fact only some first achievers need is a
//! landmark too when the landmark is not reachable at all without it (no
//! relaxed plan reaches the landmark without an action that adds the fact:
//! a place every road there passes), ordered naturally before it; these
//! tests explore the relaxation once each, at most [`MAX_NECESSITY_WORK`] in
//! all. Negative preconditions and delete effects are
//! ignored, conditional effects count as actions whose preconditions include
//! the condition, update rules as actions: every real plan is a relaxed plan,
//! so every landmark found is one of the real task.
//!
//! The landmark-count heuristic of a state counts the landmarks not yet
//! *accepted* on the path to it plus those accepted but needed again (false
//! now, and a goal or greedy-necessarily before a landmark not yet accepted).
//! A landmark is accepted when it is true and every landmark ordered before it
//! (greedy-necessarily or naturally) was accepted before; only greedy-necessary
//! orders make a landmark needed again. The accepted set depends on the path, so the search
//! stores it with each state ([`LmSet`] words per state).
//!
//! No preferred operators come from here (see [`super::gbfs`] for why).

use super::relaxed::{RAct, relaxed_actions};
use super::successor::get;
use crate::ground::GroundTask;
use crate::hash::Map;
use std::collections::VecDeque;
use std::time::Instant;

/// Most facts in a disjunctive landmark (larger disjunctions say little).
pub(crate) const MAX_DISJUNCTION: usize = 4;
/// Most landmarks kept (each costs a bit per stored state).
pub(crate) const MAX_LANDMARKS: usize = 2048;
/// Most work the necessity tests of landmark generation may do, in relaxed
/// actions visited (one test explores every action once): bounds generation
/// on big tasks to a fraction of a second.
pub(crate) const MAX_NECESSITY_WORK: u64 = 50_000_000;

/// The words of one landmark bitset.
pub(crate) type LmSet = [u64];

/// The landmark graph of a task.
pub(crate) struct LandmarkGraph {
    /// Facts of each landmark (one: a simple landmark).
    facts: Vec<Vec<u32>>,
    /// Greedy-necessary predecessors and successors of each landmark.
    parents: Vec<Vec<u32>>,
    children: Vec<Vec<u32>>,
    /// Natural predecessors and successors of each landmark (true at some
    /// point before it first holds, or when it does; not needed again after).
    natural_parents: Vec<Vec<u32>>,
    natural_children: Vec<Vec<u32>>,
    is_goal: Vec<bool>,
    /// The landmarks each atom belongs to.
    of_atom: Vec<Vec<u32>>,
    /// Words of a landmark bitset.
    pub words: usize,
}

/// Relaxed reachability from the initial state that never uses `excluded`
/// actions: which atoms are reached.
struct Explorer<'a> {
    acts: &'a [RAct],
    pre_of: Vec<Vec<u32>>,
    no_pre: Vec<u32>,
    unsat: Vec<u32>,
    reached: Vec<bool>,
    queue: Vec<u32>,
}

impl<'a> Explorer<'a> {
    fn new(acts: &'a [RAct], atoms: usize) -> Self {
        let mut pre_of = vec![Vec::new(); atoms];
        let mut no_pre = Vec::new();
        for (i, a) in acts.iter().enumerate() {
            if a.pre.is_empty() {
                no_pre.push(i as u32);
            }
            for &p in &a.pre {
                pre_of[p as usize].push(i as u32);
            }
        }
        Explorer { acts, pre_of, no_pre, unsat: vec![0; acts.len()], reached: vec![false; atoms], queue: Vec::new() }
    }

    fn explore(&mut self, init: &[u64], excluded: &[bool]) {
        for (u, a) in self.unsat.iter_mut().zip(self.acts) {
            *u = a.pre.len() as u32;
        }
        self.reached.fill(false);
        self.queue.clear();
        for a in 0..self.reached.len() as u32 {
            if get(init, a) {
                self.reached[a as usize] = true;
                self.queue.push(a);
            }
        }
        let fire = |i: u32, reached: &mut Vec<bool>, queue: &mut Vec<u32>| {
            if excluded[i as usize] {
                return;
            }
            for &a in &self.acts[i as usize].add {
                if !reached[a as usize] {
                    reached[a as usize] = true;
                    queue.push(a);
                }
            }
        };
        for &i in &self.no_pre {
            fire(i, &mut self.reached, &mut self.queue);
        }
        while let Some(a) = self.queue.pop() {
            for &i in &self.pre_of[a as usize] {
                let u = &mut self.unsat[i as usize];
                *u -= 1;
                if *u == 0 {
                    fire(i, &mut self.reached, &mut self.queue);
                }
            }
        }
    }
}

impl LandmarkGraph {
    /// Finds the landmarks of `gt` (stops adding at `deadline` or
    /// [`MAX_LANDMARKS`]; every landmark kept is sound either way).
    pub fn new(gt: &GroundTask, deadline: Option<Instant>) -> Self {
        let n = gt.atoms.len();
        let acts = relaxed_actions(gt, true);
        let mut achievers: Vec<Vec<u32>> = vec![Vec::new(); n];
        for (i, a) in acts.iter().enumerate() {
            for &p in &a.add {
                achievers[p as usize].push(i as u32);
            }
        }
        for list in &mut achievers {
            list.dedup();
        }
        let mut ex = Explorer::new(&acts, n);
        let mut excluded = vec![false; acts.len()];
        let mut g = LandmarkGraph {
            facts: Vec::new(),
            parents: Vec::new(),
            children: Vec::new(),
            natural_parents: Vec::new(),
            natural_children: Vec::new(),
            is_goal: Vec::new(),
            of_atom: vec![Vec::new(); n],
            words: 0,
        };
        let mut index: Map<Vec<u32>, u32> = Map::default();
        let mut queue: VecDeque<u32> = VecDeque::new();
        let mut goal = gt.goal_pos.clone();
        goal.sort_unstable();
        goal.dedup();
        for &a in &goal {
            let (id, _) = g.add(vec![a], &mut index);
            g.is_goal[id as usize] = true;
            queue.push_back(id);
        }
        let mut groups: Map<u32, (u32, Vec<u32>)> = Map::default();
        // Relaxed explorations of the necessity tests so far, in actions.
        let mut work = 0u64;
        let mut necessary: Vec<Vec<u32>> = Vec::new();
        while let Some(l) = queue.pop_front() {
            if deadline.is_some_and(|d| Instant::now() > d) {
                break;
            }
            let facts = g.facts[l as usize].clone();
            if facts.iter().any(|&a| get(&gt.init, a)) {
                continue;
            }
            for &a in &facts {
                for &i in &achievers[a as usize] {
                    excluded[i as usize] = true;
                }
            }
            ex.explore(&gt.init, &excluded);
            let mut first: Vec<u32> = Vec::new();
            for &a in &facts {
                for &i in &achievers[a as usize] {
                    excluded[i as usize] = false;
                    if acts[i as usize].pre.iter().all(|&p| ex.reached[p as usize]) {
                        first.push(i);
                    }
                }
            }
            first.sort_unstable();
            first.dedup();
            if first.is_empty() {
                continue;
            }
            // Facts every first achiever needs.
            let mut shared: Vec<u32> = acts[first[0] as usize].pre.clone();
            for &i in &first[1..] {
                let pre = &acts[i as usize].pre;
                shared.retain(|p| pre.binary_search(p).is_ok());
            }
            let mut found: Vec<Vec<u32>> = shared.iter().map(|&p| vec![p]).collect();
            // Predicates of which every first achiever needs some fact.
            groups.clear();
            for (k, &i) in first.iter().enumerate() {
                for &p in &acts[i as usize].pre {
                    if shared.binary_search(&p).is_ok() {
                        continue;
                    }
                    let pred = gt.atoms[p as usize].pred;
                    let e = groups.entry(pred).or_insert((0, Vec::new()));
                    if e.0 == k as u32 {
                        e.0 += 1;
                    }
                    if e.1.len() <= MAX_DISJUNCTION && !e.1.contains(&p) {
                        e.1.push(p);
                    }
                }
            }
            let mut preds: Vec<u32> = groups.keys().copied().collect();
            preds.sort_unstable();
            for pred in preds {
                let (count, mut set) = groups[&pred].clone();
                set.sort_unstable();
                set.dedup();
                if count as usize == first.len()
                    && set.len() > 1
                    && set.len() <= MAX_DISJUNCTION
                    && !set.iter().any(|&a| get(&gt.init, a) || index.contains_key(&vec![a]))
                {
                    found.push(set);
                }
            }
            // Facts only some first achievers need, without which the
            // landmark is not reached at all (every way to it passes through
            // them: a place on the only road there): landmarks naturally
            // ordered before it.
            let mut candidates: Vec<u32> = first.iter().flat_map(|&i| acts[i as usize].pre.iter().copied()).collect();
            candidates.sort_unstable();
            candidates.dedup();
            // (One that an achiever adds together with the landmark holds at
            // the latest when the landmark first does: the order is not
            // strict, and the landmark is accepted a step later.)
            candidates.retain(|p| shared.binary_search(p).is_err() && !get(&gt.init, *p));
            for q in candidates {
                if work > MAX_NECESSITY_WORK || deadline.is_some_and(|d| Instant::now() > d) {
                    break;
                }
                work += acts.len() as u64;
                for &i in &achievers[q as usize] {
                    excluded[i as usize] = true;
                }
                ex.explore(&gt.init, &excluded);
                for &i in &achievers[q as usize] {
                    excluded[i as usize] = false;
                }
                if !facts.iter().any(|&a| ex.reached[a as usize]) {
                    necessary.push(vec![q]);
                }
            }
            for (f, natural) in necessary.drain(..).map(|f| (f, true)).chain(found.into_iter().map(|f| (f, false))) {
                if g.facts.len() >= MAX_LANDMARKS && !index.contains_key(&f) {
                    continue;
                }
                let (id, new) = g.add(f, &mut index);
                if id != l && !g.reaches(l, id) {
                    let (parents, children) = if natural {
                        (&mut g.natural_parents, &mut g.natural_children)
                    } else {
                        (&mut g.parents, &mut g.children)
                    };
                    parents[l as usize].push(id);
                    children[id as usize].push(l);
                }
                if new {
                    queue.push_back(id);
                }
            }
        }
        g.words = g.facts.len().div_ceil(64).max(1);
        g
    }

    fn add(&mut self, facts: Vec<u32>, index: &mut Map<Vec<u32>, u32>) -> (u32, bool) {
        if let Some(&id) = index.get(&facts) {
            return (id, false);
        }
        let id = self.facts.len() as u32;
        for &a in &facts {
            self.of_atom[a as usize].push(id);
        }
        index.insert(facts.clone(), id);
        self.facts.push(facts);
        self.parents.push(Vec::new());
        self.children.push(Vec::new());
        self.natural_parents.push(Vec::new());
        self.natural_children.push(Vec::new());
        self.is_goal.push(false);
        (id, true)
    }

    /// Whether `to` is ordered (transitively) after `from`: adding the order
    /// `to` → `from` would close a cycle.
    fn reaches(&self, from: u32, to: u32) -> bool {
        let mut stack = vec![from];
        let mut seen = vec![false; self.facts.len()];
        while let Some(x) = stack.pop() {
            if x == to {
                return true;
            }
            if std::mem::replace(&mut seen[x as usize], true) {
                continue;
            }
            stack.extend(&self.children[x as usize]);
            stack.extend(&self.natural_children[x as usize]);
        }
        false
    }

    /// Number of landmarks.
    pub fn len(&self) -> usize {
        self.facts.len()
    }

    /// Number of orderings, greedy-necessary and natural.
    #[cfg(test)]
    pub fn orderings(&self) -> usize {
        self.parents.iter().chain(&self.natural_parents).map(Vec::len).sum()
    }

    /// Whether landmark `l` holds in `s`.
    #[cfg(test)]
    pub fn facts(&self, l: usize) -> &[u32] {
        &self.facts[l]
    }

    fn holds(&self, l: usize, s: &[u64]) -> bool {
        self.facts[l].iter().any(|&a| get(s, a))
    }

    /// The accepted set of the initial state `s`: every landmark true in it.
    pub fn initial(&self, s: &[u64], out: &mut [u64]) {
        out.fill(0);
        for l in 0..self.facts.len() {
            if self.holds(l, s) {
                out[l / 64] |= 1 << (l % 64);
            }
        }
    }

    /// The accepted set of `s` reached from a state whose accepted set is
    /// `parent`: `parent` plus each landmark true in `s` all of whose
    /// predecessors `parent` accepts.
    pub fn progress(&self, parent: &LmSet, s: &[u64], out: &mut [u64]) {
        out.copy_from_slice(parent);
        for (w, &word) in s.iter().enumerate() {
            let mut bits = word;
            while bits != 0 {
                let a = w * 64 + bits.trailing_zeros() as usize;
                bits &= bits - 1;
                let Some(lms) = self.of_atom.get(a) else { continue };
                for &l in lms {
                    let l = l as usize;
                    if !is_in(parent, l)
                        && self.parents[l].iter().chain(&self.natural_parents[l]).all(|&p| is_in(parent, p as usize))
                    {
                        out[l / 64] |= 1 << (l % 64);
                    }
                }
            }
        }
    }

    /// The landmark-count value of `s` with accepted set `acc`.
    pub fn eval(&self, acc: &LmSet, s: &[u64]) -> i64 {
        let mut h = 0;
        for l in 0..self.facts.len() {
            let needed_again =
                || !self.holds(l, s) && (self.is_goal[l] || self.children[l].iter().any(|&c| !is_in(acc, c as usize)));
            if !is_in(acc, l) || needed_again() {
                h += 1;
            }
        }
        h
    }
}

#[inline]
fn is_in(set: &LmSet, l: usize) -> bool {
    set[l / 64] >> (l % 64) & 1 == 1
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::search::astar::astar;
    use crate::search::successor::apply;
    use crate::search::{Budget, RawOutcome, SearchStats};

    fn ipc(domain: &str, problem: &str) -> GroundTask {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/ipc").join(domain);
        let task = crate::pddl::PddlTask::from_files(&dir.join("domain.pddl"), &dir.join(problem)).unwrap();
        let mut gt = crate::ground::ground(&task.task).unwrap();
        crate::ground::h2_prune(&mut gt, 50_000_000);
        gt
    }

    fn thesis(task: &str) -> GroundTask {
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/fixtures/armar3/");
        let d = crate::pks::parse_domain(&std::fs::read_to_string(format!("{dir}domain.pks")).unwrap()).unwrap();
        let t = crate::pks::parse_task(&std::fs::read_to_string(format!("{dir}{task}")).unwrap()).unwrap();
        crate::ground::ground(&crate::pks::compile_for_tests(&d, &t.state, &t.goal)).unwrap()
    }

    /// The states an optimal plan passes through, the initial one first.
    fn plan_states(gt: &GroundTask) -> Vec<Vec<u64>> {
        let mut budget = Budget { start: Instant::now(), time: None, nodes: Some(2_000_000), memory: None, ticks: 0 };
        let RawOutcome::Plan(plan) = astar(gt, &mut budget, &mut SearchStats::default()) else { panic!("no plan") };
        let mut states = vec![gt.init.clone()];
        let mut next = Vec::new();
        for &o in &plan.steps {
            apply(gt, &gt.ops[o as usize], states.last().unwrap(), &mut next);
            states.push(next.clone());
        }
        states
    }

    fn tasks() -> Vec<(String, GroundTask)> {
        let mut out: Vec<(String, GroundTask)> = [
            ("blocks", "probBLOCKS-4-0.pddl"),
            ("gripper", "prob01.pddl"),
            ("logistics00", "probLOGISTICS-4-0.pddl"),
            ("depot", "p01.pddl"),
            ("driverlog", "p01.pddl"),
            ("miconic", "s1-0.pddl"),
            ("rovers", "p01.pddl"),
        ]
        .into_iter()
        .map(|(d, p)| (format!("{d}/{p}"), ipc(d, p)))
        .collect();
        for t in ["task-cup1-applejuice.pks", "task-holding-cup1.pks", "task-stacked-cups.pks", "task-combined.pks"] {
            out.push((t.to_string(), thesis(t)));
        }
        out
    }

    /// Every landmark holds somewhere on an (optimal) plan, every ordering
    /// `p` → `l` finds `p` true just before `l` first holds (a natural one:
    /// some time before, or with it), and the
    /// landmark-count value falls to 0 at the goal with every landmark
    /// accepted.
    #[test]
    fn landmarks_and_their_orders_hold_on_plans() {
        let mut disjunctive = 0;
        let mut orderings = 0;
        let mut natural = 0;
        for (name, gt) in tasks() {
            let g = LandmarkGraph::new(&gt, None);
            assert!(g.len() >= gt.goal_pos.len().min(1), "{name}: no landmarks");
            orderings += g.orderings();
            let states = plan_states(&gt);
            for l in 0..g.len() {
                disjunctive += usize::from(g.facts(l).len() > 1);
                let first = states.iter().position(|s| g.holds(l, s));
                let first = first.unwrap_or_else(|| panic!("{name}: landmark {:?} never holds", g.facts(l)));
                for &p in &g.parents[l] {
                    assert!(
                        first > 0 && g.holds(p as usize, &states[first - 1]),
                        "{name}: {:?} is ordered before {:?} but does not hold before it",
                        g.facts(p as usize),
                        g.facts(l)
                    );
                }
                for &p in &g.natural_parents[l] {
                    natural += 1;
                    assert!(
                        states[..=first].iter().any(|s| g.holds(p as usize, s)),
                        "{name}: {:?} is naturally before {:?} but does not hold before it or with it",
                        g.facts(p as usize),
                        g.facts(l)
                    );
                }
            }
            let mut acc = vec![0u64; g.words];
            g.initial(&states[0], &mut acc);
            let mut next = vec![0u64; g.words];
            for s in &states[1..] {
                g.progress(&acc, s, &mut next);
                std::mem::swap(&mut acc, &mut next);
            }
            let accepted: u32 = acc.iter().map(|w| w.count_ones()).sum();
            assert_eq!(accepted as usize, g.len(), "{name}: landmarks left unaccepted at the goal");
            assert_eq!(g.eval(&acc, states.last().unwrap()), 0, "{name}");
        }
        assert!(disjunctive > 0, "no disjunctive landmark found anywhere");
        assert!(orderings > 0, "no ordering found anywhere");
        assert!(natural > 0, "no natural ordering found anywhere");
    }

    /// The initial value counts more than the goals not yet true, and the
    /// count guides: greedy search needs fewer evaluations with it than with
    /// FF alone (positive control: the same search without the landmark lists).
    #[test]
    fn the_count_sees_beyond_the_goals_and_guides_greedy_search() {
        let gt = ipc("logistics00", "probLOGISTICS-4-0.pddl");
        let g = LandmarkGraph::new(&gt, None);
        let mut acc = vec![0u64; g.words];
        g.initial(&gt.init, &mut acc);
        let open_goals = gt.goal_pos.iter().filter(|&&a| !get(&gt.init, a)).count() as i64;
        let h = g.eval(&acc, &gt.init);
        assert!(h > open_goals, "h {h}, open goals {open_goals}: the count should see more than the goals");

        let gt = ipc("childsnack-sat14-strips", "child-snack_pfile06-2.pddl");
        let evaluations = |landmarks: bool| {
            let mut budget = Budget { start: Instant::now(), time: None, nodes: Some(200_000), memory: None, ticks: 0 };
            let mut stats = SearchStats::default();
            let out = crate::search::gbfs::lazy_gbfs_with(&gt, landmarks, &mut budget, &mut stats);
            assert!(matches!(out, RawOutcome::Plan(_)), "landmarks {landmarks}: no plan");
            stats.evaluated
        };
        let (with, without) = (evaluations(true), evaluations(false));
        assert!(with * 2 < without, "evaluations with landmarks {with}, FF alone {without}");
    }
}
