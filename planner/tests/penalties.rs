//! Step penalties ([`pks::plan_with_penalties`]): among plans of equal length
//! the planner prefers the one with the least penalty sum, a penalty never
//! lengthens the plan, penalties are clamped, and all-zero penalties plan
//! exactly as [`pks::plan`].

use spoac_planner::pks::{
    self, Domain, KnowledgeState, LEXICOGRAPHIC_STEPS, MAX_STEP_PENALTY, PksTask, STEP_COST, StepPenalty, parse_domain,
    parse_task, plan_penalty, plan_with_penalties,
};
use spoac_planner::{Plan, PlanOutcome, PlanStep, SearchConfig, SearchMode};
use std::collections::{BTreeMap, HashMap};

/// Fetch-and-place with two hands: either hand gives a plan of four steps.
const HANDS_DOMAIN: &str = "domain two-hands
action move(?a, ?b)
pre: K(isLoc(?a)) & K(isLoc(?b)) & K(?a != ?b) & K(robotAt(?a))
eff: add(Kf, robotAt(?b)), del(Kf, robotAt(?a))
action grasp(?o, ?l, ?h)
pre: K(isObject(?o)) & K(isHand(?h)) & K(robotAt(?l)) & K(objAt(?o, ?l)) & K(handEmpty(?h))
eff: add(Kf, inHand(?o, ?h)), del(Kf, handEmpty(?h)), del(Kf, objAt(?o, ?l))
action put(?o, ?l, ?h)
pre: K(isLoc(?l)) & K(inHand(?o, ?h)) & K(robotAt(?l))
eff: add(Kf, objAt(?o, ?l)), del(Kf, inHand(?o, ?h)), add(Kf, handEmpty(?h))
";

const HANDS_TASK: &str = "task fetch-cup
init:
    K(isLoc(Table)) & K(isLoc(Sideboard)) & K(robotAt(Table)) &
    K(isHand(leftHand)) & K(isHand(rightHand)) & K(handEmpty(leftHand)) & K(handEmpty(rightHand)) &
    K(isObject(cup)) & K(objAt(cup, Sideboard))
goal:
    K(objAt(cup, Table))
";

fn load(domain: &str, task: &str) -> (Domain, PksTask) {
    (parse_domain(domain).expect("domain parses"), parse_task(task).expect("task parses"))
}

fn config(mode: SearchMode) -> SearchConfig {
    SearchConfig { mode, ..SearchConfig::default() }
}

const MODES: [SearchMode; 2] = [SearchMode::Optimal, SearchMode::Satisficing];

/// Plans with penalties and checks the plan replays; returns the plan and its cost.
fn solve(d: &Domain, t: &PksTask, mode: SearchMode, penalties: &dyn StepPenalty) -> (Plan, i64) {
    match plan_with_penalties(d, &t.state, &t.goal, &config(mode), penalties).expect("plans") {
        PlanOutcome::Solved { plan, cost, .. } => {
            pks::replay(d, &t.state, &t.goal, &plan).unwrap_or_else(|e| panic!("invalid plan {plan}: {e}"));
            (plan, cost)
        }
        other => panic!("expected a plan, got {other:?}"),
    }
}

/// Penalty `p` on every step that uses `hand`.
fn avoid_hand(hand: &'static str, p: u32) -> impl Fn(&str, &[&str]) -> u32 {
    move |_action: &str, args: &[&str]| if args.contains(&hand) { p } else { 0 }
}

fn hands_used(plan: &Plan) -> Vec<&str> {
    let mut hands: Vec<&str> = plan.steps.iter().filter(|s| s.action != "move").map(|s| s.args[2].as_str()).collect();
    hands.dedup();
    hands
}

#[test]
fn zero_penalties_plan_exactly_as_pks_plan() {
    let armar =
        |f: &str| std::fs::read_to_string(format!("{}/fixtures/armar3/{f}", env!("CARGO_MANIFEST_DIR"))).unwrap();
    let tasks = [
        load(HANDS_DOMAIN, HANDS_TASK),
        load(&armar("domain.pks"), &armar("task-cup1-applejuice.pks")),
        load(&armar("domain.pks"), &armar("task-combined.pks")),
    ];
    let zero = |_: &str, _: &[&str]| 0u32;
    let empty: HashMap<PlanStep, u32> = HashMap::new();
    for (d, t) in &tasks {
        for mode in MODES {
            let plain = pks::plan(d, &t.state, &t.goal, &config(mode)).unwrap();
            for penalties in [&zero as &dyn StepPenalty, &empty] {
                let with = plan_with_penalties(d, &t.state, &t.goal, &config(mode), penalties).unwrap();
                match (&plain, &with) {
                    (
                        PlanOutcome::Solved { plan: p, cost: c, stats: s },
                        PlanOutcome::Solved { plan: q, cost: k, stats: r },
                    ) => {
                        assert_eq!(p, q, "{mode:?}: the same plan");
                        assert_eq!(c, k, "{mode:?}: the same cost");
                        // The same search, state for state.
                        assert_eq!(
                            (s.atoms, s.operators, s.expanded, s.generated, s.evaluated),
                            (r.atoms, r.operators, r.expanded, r.generated, r.evaluated),
                            "{mode:?}"
                        );
                        assert_eq!(plan_penalty(q, penalties), 0);
                    }
                    other => panic!("{mode:?}: {other:?}"),
                }
            }
        }
    }
}

#[test]
fn a_penalty_on_one_hand_makes_the_plan_use_the_other_in_both_directions() {
    let (d, t) = load(HANDS_DOMAIN, HANDS_TASK);
    for mode in MODES {
        let unpenalised = pks::plan(&d, &t.state, &t.goal, &config(mode)).unwrap().plan().unwrap().clone();
        assert_eq!(unpenalised.steps.len(), 4, "{unpenalised}");
        for (avoid, expect) in [("leftHand", "rightHand"), ("rightHand", "leftHand")] {
            let penalty = avoid_hand(avoid, 7);
            let (plan, cost) = solve(&d, &t, mode, &penalty);
            assert_eq!(plan.steps.len(), 4, "{mode:?}, avoiding {avoid}: {plan}");
            assert_eq!(cost, 4, "cost counts steps");
            assert_eq!(hands_used(&plan), [expect], "{mode:?}, avoiding {avoid}: {plan}");
            assert_eq!(plan_penalty(&plan, &penalty), 0);
            assert_eq!(plan_penalty(&unpenalised, &penalty) > 0, hands_used(&unpenalised) == [avoid]);
        }
        // Only the one ground step the memory knows about, by its printed form.
        let (plan, _) = solve(&d, &t, mode, &|action: &str, args: &[&str]| {
            u32::from(format!("{action}({})", args.join(", ")) == "grasp(cup, Sideboard, leftHand)")
        });
        assert_eq!(plan.steps[1].to_string(), "grasp(cup, Sideboard, rightHand)", "{mode:?}: {plan}");
        let memory = HashMap::from([(PlanStep::new("grasp", &["cup", "Sideboard", "rightHand"]), 3)]);
        let (plan, _) = solve(&d, &t, mode, &memory);
        assert_eq!(plan.steps[1].to_string(), "grasp(cup, Sideboard, leftHand)", "{mode:?}: {plan}");
    }
}

/// Three routes from `s` to `g`: `a` (3 steps), `c` (3 steps, only when
/// `with_c`), and `b` (4 steps).
const ROADS_DOMAIN: &str = "domain roads
action drive(?x, ?y)
pre: K(at(?x)) & K(road(?x, ?y))
eff: add(Kf, at(?y)), del(Kf, at(?x))
";

fn roads_task(with_c: bool) -> String {
    let mut roads = vec!["s a1", "a1 a2", "a2 g", "s b1", "b1 b2", "b2 b3", "b3 g"];
    if with_c {
        roads.extend(["s c1", "c1 c2", "c2 g"]);
    }
    let facts: Vec<String> = roads.iter().map(|r| format!("K(road({}))", r.replace(' ', ", "))).collect();
    format!("init: K(at(s)) & {}\ngoal: K(at(g))", facts.join(" & "))
}

fn route(plan: &Plan) -> String {
    plan.steps.iter().map(|s| s.args[1].as_str()).collect::<Vec<_>>().join(" ")
}

#[test]
fn a_penalty_never_makes_the_plan_longer() {
    let d = parse_domain(ROADS_DOMAIN).unwrap();
    // Every step of the only shortest route is penalised, as much as allowed
    // and far beyond (u32::MAX is far above STEP_COST: unclamped it would make
    // the longer route cheaper).
    for p in [1, MAX_STEP_PENALTY, u32::MAX] {
        let on_a = move |_: &str, args: &[&str]| if args.iter().any(|a| a.starts_with('a')) { p } else { 0 };
        let t = parse_task(&roads_task(false)).unwrap();
        let (plan, cost) = solve(&d, &t, SearchMode::Optimal, &on_a);
        assert_eq!(route(&plan), "a1 a2 g", "penalty {p}: {plan}");
        assert_eq!(cost, 3);
        assert_eq!(plan_penalty(&plan, &on_a), 3 * u64::from(p.min(MAX_STEP_PENALTY)));
        // Positive control: an equally short penalty-free route is taken.
        let t = parse_task(&roads_task(true)).unwrap();
        let (plan, _) = solve(&d, &t, SearchMode::Optimal, &on_a);
        assert_eq!(route(&plan), "c1 c2 g", "penalty {p}: {plan}");
        assert_eq!(plan_penalty(&plan, &on_a), 0);
    }
}

#[test]
fn penalties_are_clamped_to_the_maximum() {
    let (d, t) = load(HANDS_DOMAIN, HANDS_TASK);
    assert_eq!(LEXICOGRAPHIC_STEPS, 1048);
    assert!(
        u64::from(LEXICOGRAPHIC_STEPS) * u64::from(STEP_COST + MAX_STEP_PENALTY)
            < (u64::from(LEXICOGRAPHIC_STEPS) + 1) * u64::from(STEP_COST)
    );
    let both = |left: u32, right: u32| {
        move |_: &str, args: &[&str]| {
            if args.contains(&"leftHand") {
                left
            } else if args.contains(&"rightHand") {
                right
            } else {
                0
            }
        }
    };
    for mode in MODES {
        let max = MAX_STEP_PENALTY;
        // Above the maximum is the maximum: the same task, the same plan.
        let at_max = solve(&d, &t, mode, &both(max, max)).0;
        for (left, right) in [(u32::MAX, max), (max, u32::MAX), (max + 1, u32::MAX), (u32::MAX, u32::MAX)] {
            assert_eq!(solve(&d, &t, mode, &both(left, right)).0, at_max, "{mode:?}: {left}, {right}");
        }
        // Just below the maximum still counts as cheaper than anything above.
        let plan = solve(&d, &t, mode, &both(u32::MAX, max - 1)).0;
        assert_eq!(hands_used(&plan), ["rightHand"], "{mode:?}: {plan}");
        let plan = solve(&d, &t, mode, &both(max - 1, max + 1)).0;
        assert_eq!(hands_used(&plan), ["leftHand"], "{mode:?}: {plan}");
        assert_eq!(plan_penalty(&plan, &both(max - 1, max + 1)), 2 * u64::from(max - 1));
        assert_eq!(plan_penalty(&plan, &|_: &str, _: &[&str]| u32::MAX), 4 * u64::from(max));
    }
}

/// Two objects, three places, two hands: many shortest plans (which hand,
/// which order), so penalties have much to choose from.
const BRUTE_TASK: &str = "task fetch-two
init:
    K(isLoc(Table)) & K(isLoc(Sideboard)) & K(isLoc(Stove)) & K(robotAt(Table)) &
    K(isHand(leftHand)) & K(isHand(rightHand)) & K(handEmpty(leftHand)) & K(handEmpty(rightHand)) &
    K(isObject(cup)) & K(isObject(bowl)) & K(objAt(cup, Sideboard)) & K(objAt(bowl, Stove))
goal:
    K(objAt(cup, Table)) & K(objAt(bowl, Sideboard))
";

const CONSTANTS: [&str; 7] = ["Table", "Sideboard", "Stove", "leftHand", "rightHand", "cup", "bowl"];

/// Every state reachable in at most `depth` steps, keyed by its printed form,
/// with its successors; found with the validator's step semantics
/// ([`pks::check_preconditions`], [`pks::apply_step_to`]), not the planner's.
struct StateGraph {
    states: BTreeMap<String, (KnowledgeState, Vec<(PlanStep, String)>)>,
    init: String,
}

fn state_graph(d: &Domain, init: &KnowledgeState, depth: usize) -> StateGraph {
    let mut steps = Vec::new();
    for a in &d.actions {
        let mut tuples: Vec<Vec<&str>> = vec![vec![]];
        for _ in &a.params {
            tuples = tuples.into_iter().flat_map(|t| CONSTANTS.map(|c| [t.as_slice(), &[c]].concat())).collect();
        }
        steps.extend(tuples.iter().map(|args| PlanStep::new(&a.name, args)));
    }
    let key = |s: &KnowledgeState| s.to_string();
    let mut g = StateGraph { states: BTreeMap::new(), init: key(init) };
    let mut frontier = vec![init.clone()];
    g.states.insert(key(init), (init.clone(), Vec::new()));
    for _ in 0..depth {
        let mut next = Vec::new();
        for s in frontier {
            let mut succ = Vec::new();
            for step in &steps {
                if pks::check_preconditions(d, &s, step).is_ok() {
                    let after = pks::apply_step_to(d, &s, step).unwrap();
                    let k = key(&after);
                    if !g.states.contains_key(&k) {
                        g.states.insert(k.clone(), (after.clone(), Vec::new()));
                        next.push(after);
                    }
                    succ.push((step.clone(), k));
                }
            }
            g.states.get_mut(&key(&s)).unwrap().1 = succ;
        }
        frontier = next;
    }
    g
}

/// The least (length, penalty sum) of all plans up to `depth` steps: layer by
/// layer, the least penalty of the plans of exactly that length into each state.
fn brute_force_optimum(g: &StateGraph, goal: &pks::Formula, p: &dyn StepPenalty, depth: usize) -> (usize, u64) {
    let mut layer: BTreeMap<&str, u64> = BTreeMap::from([(g.init.as_str(), 0)]);
    for len in 0..=depth {
        let best = layer.iter().filter(|(k, _)| g.states[**k].0.holds(goal).unwrap()).map(|(_, &c)| c).min();
        if let Some(best) = best {
            return (len, best);
        }
        let mut next: BTreeMap<&str, u64> = BTreeMap::new();
        for (k, &c) in &layer {
            for (step, to) in &g.states[*k].1 {
                let args: Vec<&str> = step.args.iter().map(String::as_str).collect();
                let c = c + u64::from(p.penalty(&step.action, &args).min(MAX_STEP_PENALTY));
                let e = next.entry(to.as_str()).or_insert(u64::MAX);
                *e = (*e).min(c);
            }
        }
        layer = next;
    }
    panic!("no plan within {depth} steps");
}

/// Deterministic pseudo-random penalties in 0..1200 (some above the maximum).
fn random_penalty(seed: u64) -> impl Fn(&str, &[&str]) -> u32 {
    move |action: &str, args: &[&str]| {
        let mut h = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ 0xcbf2_9ce4_8422_2325;
        for b in action.bytes().chain(args.iter().flat_map(|a| a.bytes().chain([b',']))) {
            h = (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
        }
        ((h >> 17) % 1200) as u32
    }
}

#[test]
fn optimal_plans_minimise_length_then_penalty_as_brute_force_confirms() {
    let (d, t) = load(HANDS_DOMAIN, BRUTE_TASK);
    let depth = 8;
    let graph = state_graph(&d, &t.state, depth);
    assert!(graph.states.len() > 50, "{} states", graph.states.len());
    let unpenalised = pks::plan(&d, &t.state, &t.goal, &config(SearchMode::Optimal)).unwrap().plan().unwrap().clone();
    let mut improved = 0;
    for seed in 0..12 {
        let p = random_penalty(seed);
        let (len, pen) = brute_force_optimum(&graph, &t.goal, &p, depth);
        assert_eq!(len, unpenalised.steps.len(), "penalties do not change the shortest length");
        let (plan, cost) = solve(&d, &t, SearchMode::Optimal, &p);
        assert_eq!((plan.steps.len(), plan_penalty(&plan, &p)), (len, pen), "seed {seed}: {plan}");
        assert_eq!(cost, len as i64);
        if plan_penalty(&unpenalised, &p) > pen {
            improved += 1;
        }
        // Satisficing: a valid plan (checked by `solve`), no optimality promised.
        let (plan, _) = solve(&d, &t, SearchMode::Satisficing, &p);
        assert!((plan.steps.len(), plan_penalty(&plan, &p)) >= (len, pen));
    }
    // The check is not vacuous: the penalties do change the plan chosen.
    assert!(improved >= 6, "only {improved} of 12 seeds improved on the unpenalised plan");
}

#[test]
fn contingent_plans_keep_their_depth_and_try_cheaper_steps_first() {
    let d = parse_domain(
        "action look(?c)\npre: K(isCup(?c)) & !Kw(full(?c))\neff: add(Kw, full(?c))\n\
         action drink(?c)\npre: K(full(?c))\neff: add(Kf, satisfied)\n\
         action fill(?c, ?h)\npre: K(isCup(?c)) & K(isHand(?h)) & K(!full(?c))\neff: add(Kf, full(?c))\n",
    )
    .unwrap();
    let t = parse_task("init: K(isCup(c1)) & K(isHand(leftHand)) & K(isHand(rightHand))\ngoal: K(satisfied)").unwrap();
    for mode in MODES {
        for (avoid, expect) in [("leftHand", "rightHand"), ("rightHand", "leftHand")] {
            let penalty = avoid_hand(avoid, 5);
            let (plan, cost) = solve(&d, &t, mode, &penalty);
            assert_eq!(plan.steps, vec![PlanStep::new("look", &["c1"])], "{plan}");
            let b = plan.branch.as_ref().expect("branch on full(c1)");
            assert_eq!(b.if_true.steps, vec![PlanStep::new("drink", &["c1"])]);
            assert_eq!(
                b.if_false.steps,
                vec![PlanStep::new("fill", &["c1", expect]), PlanStep::new("drink", &["c1"])],
                "{mode:?}, avoiding {avoid}: {plan}"
            );
            assert_eq!((cost, plan.depth()), (3, 3));
            assert_eq!(plan_penalty(&plan, &penalty), 0);
            // The worst branch counts: fill with the avoided hand costs 5.
            assert_eq!(plan_penalty(&plan, &avoid_hand(expect, 5)), 5);
        }
    }
}

#[test]
fn thesis_tasks_keep_their_optimal_length_with_penalties() {
    let armar =
        |f: &str| std::fs::read_to_string(format!("{}/fixtures/armar3/{f}", env!("CARGO_MANIFEST_DIR"))).unwrap();
    let d = parse_domain(&armar("domain.pks")).unwrap();
    for (task, len) in [("task-cup1-applejuice.pks", 11), ("task-stacked-cups.pks", 6), ("task-combined.pks", 14)] {
        let t = parse_task(&armar(task)).unwrap();
        let unpenalised = pks::plan(&d, &t.state, &t.goal, &SearchConfig::default()).unwrap().plan().unwrap().clone();
        let mut improved = 0;
        for seed in 0..4 {
            let p = random_penalty(seed);
            let (plan, cost) = solve(&d, &t, SearchMode::Optimal, &p);
            assert_eq!((plan.steps.len(), cost), (len, len as i64), "{task}, seed {seed}: {plan}");
            let (before, after) = (plan_penalty(&unpenalised, &p), plan_penalty(&plan, &p));
            assert!(after <= before, "{task}, seed {seed}: penalty {after} > {before} without penalties: {plan}");
            improved += usize::from(after < before);
        }
        assert!(improved > 0, "{task}: no seed found a cheaper plan than the unpenalised one");
    }
}
