//! The PDDL front end on the IPC benchmark set: plans found are valid, the
//! unsolvable mystery instances are reported unsolvable, malformed input gives
//! file:line:column, and the validator names the failing step and literal.
//!
//! The crate compiles at opt-level 0 in tests, so only the smallest instances
//! run here; `examples/ipc_sweep.rs` and `scripts/planner-vs-fd.py` cover the set.

use spoac_planner::pddl::{PddlTask, plan, validate};
use spoac_planner::{PlanOutcome, PlanStep, SearchConfig, SearchMode, ValidationError};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// The IPC instances these tests need: `$SPOAC_BENCHMARKS` when set (the
/// whole set, for a wider run), else the copies in `fixtures/ipc`. Missing is a
/// failure: these tests must not pass without their fixtures.
fn bench_dir() -> PathBuf {
    let dir = std::env::var("SPOAC_BENCHMARKS")
        .map(PathBuf::from)
        .unwrap_or_else(|_| Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/ipc"));
    assert!(dir.is_dir(), "IPC instances not found in {}", dir.display());
    dir
}

fn config(mode: SearchMode) -> SearchConfig {
    // A generous bound: these instances take milliseconds; the limit only
    // guards against a hang and turns it into a failure.
    SearchConfig {
        mode,
        time_limit: Some(Duration::from_secs(60)),
        node_limit: Some(2_000_000),
        memory_limit_bytes: Some(1 << 30),
    }
}

/// The `n` smallest problem files of a domain folder.
fn smallest(dir: &Path, n: usize) -> Vec<PathBuf> {
    let mut probs: Vec<(u64, PathBuf)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "pddl") && !p.ends_with("domain.pddl"))
        .map(|p| (std::fs::metadata(&p).unwrap().len(), p))
        .collect();
    probs.sort();
    probs.into_iter().take(n).map(|(_, p)| p).collect()
}

fn solve_and_validate(domain: &Path, problem: &Path, mode: SearchMode) -> (usize, i64) {
    let task = PddlTask::from_files(domain, problem).unwrap_or_else(|e| panic!("{e}"));
    match plan(&task, &config(mode)).unwrap() {
        PlanOutcome::Solved { plan, cost, .. } => {
            let replayed =
                validate(&task, &plan.steps).unwrap_or_else(|e| panic!("{}: invalid plan: {e}", problem.display()));
            assert_eq!(replayed, cost, "{}: cost reported by search and validator differ", problem.display());
            (plan.steps.len(), cost)
        }
        other => panic!("{}: expected a plan, got {other:?}", problem.display()),
    }
}

#[test]
fn small_ipc_instances_are_solved_with_valid_plans() {
    let root = bench_dir();
    let mut dirs: Vec<PathBuf> =
        std::fs::read_dir(&root).unwrap().map(|e| e.unwrap().path()).filter(|p| p.is_dir()).collect();
    dirs.sort();
    let mut solved = 0;
    for dir in dirs {
        let name = dir.file_name().unwrap().to_string_lossy().to_string();
        let picks = match name.as_str() {
            "mystery" => vec![], // covered below (several are unsolvable)
            // Hard domains: their easiest instance only (not the smallest file).
            "barman-sat11-strips" => vec![dir.join("pfile06-021.pddl")],
            "childsnack-sat14-strips" => vec![dir.join("child-snack_pfile06-2.pddl")],
            "tidybot-opt11-strips" => vec![dir.join("p01.pddl")],
            _ => smallest(&dir, 2),
        };
        for p in picks {
            solve_and_validate(&dir.join("domain.pddl"), &p, SearchMode::Satisficing);
            solved += 1;
        }
    }
    assert!(solved >= 25, "{solved}");
}

#[test]
fn optimal_mode_finds_known_optimal_lengths() {
    let root = bench_dir();
    // Known optima: blocks 4-0 has 6 steps, gripper prob01 11, logistics 4-0 20, miconic s1-0 4.
    for (dom, prob, len) in
        [("blocks", "probBLOCKS-4-0.pddl", 6), ("gripper", "prob01.pddl", 11), ("miconic", "s1-0.pddl", 4)]
    {
        let d = root.join(dom);
        assert!(d.join(prob).is_file(), "{dom}/{prob} is missing from {}", root.display());
        let (steps, _) = solve_and_validate(&d.join("domain.pddl"), &d.join(prob), SearchMode::Optimal);
        assert_eq!(steps, len, "{dom}/{prob}");
    }
}

#[test]
fn action_costs_are_used() {
    let root = bench_dir();
    let d = root.join("elevators-sat08-strips");
    let task = PddlTask::from_files(&d.join("domain.pddl"), &d.join("p01.pddl")).unwrap();
    assert!(task.uses_costs());
    let (steps, cost) = solve_and_validate(&d.join("domain.pddl"), &d.join("p01.pddl"), SearchMode::Satisficing);
    assert!(cost > steps as i64, "elevator moves cost more than one: {cost} vs {steps}");
}

#[test]
fn unsolvable_mystery_instances_are_reported_unsolvable() {
    let root = bench_dir();
    let d = root.join("mystery");
    // Proved by pair (h^2) reachability; the others are solvable.
    for prob in ["prob04", "prob05", "prob07", "prob08", "prob12", "prob16", "prob18"] {
        let task = PddlTask::from_files(&d.join("domain.pddl"), &d.join(format!("{prob}.pddl"))).unwrap();
        let outcome = plan(&task, &config(SearchMode::Satisficing)).unwrap();
        assert!(matches!(outcome, PlanOutcome::Unsolvable { .. }), "{prob}: {outcome:?}");
    }
    for prob in ["prob01", "prob03", "prob11"] {
        solve_and_validate(&d.join("domain.pddl"), &d.join(format!("{prob}.pddl")), SearchMode::Satisficing);
    }
}

const DOMAIN: &str = "(define (domain door)
  (:requirements :strips :typing :negative-preconditions :equality :conditional-effects :action-costs)
  (:types room - place door)
  (:predicates (at ?r - room) (open ?d - door) (connects ?d - door ?a ?b - room) (visited ?r - room))
  (:functions (total-cost) - number)
  (:action open :parameters (?d - door) :precondition (not (open ?d)) :effect (and (open ?d) (increase (total-cost) 2)))
  (:action go :parameters (?d - door ?a ?b - room)
    :precondition (and (at ?a) (not (= ?a ?b)) (or (connects ?d ?a ?b) (connects ?d ?b ?a)) (open ?d))
    :effect (and (not (at ?a)) (at ?b) (when (not (visited ?b)) (visited ?b))
                 (forall (?x - door) (when (open ?x) (not (open ?x))))
                 (increase (total-cost) 1))))";

const PROBLEM: &str = "(define (problem two) (:domain door)
  (:objects hall kitchen cellar - room d1 d2 - door)
  (:init (at hall) (connects d1 hall kitchen) (connects d2 kitchen cellar) (= (total-cost) 0))
  (:goal (and (at cellar) (exists (?r - room) (and (visited ?r) (not (= ?r cellar))))))
  (:metric minimize (total-cost)))";

#[test]
fn adl_features_and_costs_plan_and_validate() {
    let task = PddlTask::parse(DOMAIN, "door.pddl", PROBLEM, "two.pddl").unwrap();
    for mode in [SearchMode::Optimal, SearchMode::Satisficing] {
        let outcome = plan(&task, &config(mode)).unwrap();
        let PlanOutcome::Solved { plan, cost, .. } = outcome else { panic!("{outcome:?}") };
        let text: Vec<String> = plan.steps.iter().map(PlanStep::to_pddl).collect();
        assert_eq!(text, ["(open d1)", "(go d1 hall kitchen)", "(open d2)", "(go d2 kitchen cellar)"]);
        assert_eq!(cost, 6);
        assert_eq!(validate(&task, &plan.steps).unwrap(), 6);
    }
}

#[test]
fn validator_names_the_failing_step_and_literal() {
    let task = PddlTask::parse(DOMAIN, "door.pddl", PROBLEM, "two.pddl").unwrap();
    let steps = [
        PlanStep::new("open", &["d1"]),
        PlanStep::new("go", &["d1", "hall", "kitchen"]),
        PlanStep::new("go", &["d2", "kitchen", "cellar"]),
    ];
    match validate(&task, &steps) {
        Err(ValidationError::PreconditionFailed { step, action, literal }) => {
            assert_eq!((step, action.as_str(), literal.as_str()), (3, "(go d2 kitchen cellar)", "(open d2)"));
        }
        other => panic!("{other:?}"),
    }
    match validate(&task, &steps[..2]) {
        Err(ValidationError::GoalNotReached { unmet }) => assert_eq!(unmet, "(at cellar)"),
        other => panic!("{other:?}"),
    }
    assert!(matches!(
        validate(&task, &[PlanStep::new("fly", &[])]),
        Err(ValidationError::UnknownAction { step: 1, .. })
    ));
    assert!(matches!(
        validate(&task, &[PlanStep::new("open", &["hall"])]),
        Err(ValidationError::BadArgument { step: 1, .. })
    ));
    assert!(matches!(validate(&task, &[PlanStep::new("open", &[])]), Err(ValidationError::Arity { step: 1, .. })));
}

#[test]
fn malformed_pddl_reports_file_line_and_column() {
    let cases: [(&str, &str, &str); 6] = [
        (DOMAIN.replace("(:action open", "(:action open (").leak(), PROBLEM, "door.pddl:"),
        (
            DOMAIN,
            "(define (problem two) (:domain door)\n  (:objects hall - room)\n  (:init (at hal))\n  (:goal (at hall)))",
            "two.pddl:3:14: unknown constant 'hal'",
        ),
        (
            DOMAIN,
            "(define (problem two) (:domain door)\n  (:objects hall - room)\n  (:init (at hall kitchen))\n  (:goal (at hall)))",
            "two.pddl:3:10: predicate 'at' takes 1 arguments, found 2",
        ),
        (
            DOMAIN,
            "(define (problem two) (:domain door)\n  (:objects hall - rom)\n  (:goal (at hall)))",
            "two.pddl:2:13: unknown type 'rom'",
        ),
        (
            DOMAIN,
            "(define (problem two) (:domain other) (:goal (at hall)))",
            "two.pddl:1:23: problem is for domain 'other'",
        ),
        (DOMAIN.replace("(not (open ?d))", "(nope ?d)").leak(), PROBLEM, "door.pddl:6:56: unknown predicate 'nope'"),
    ];
    for (d, p, want) in cases {
        let err = PddlTask::parse(d, "door.pddl", p, "two.pddl").unwrap_err().to_string();
        assert!(err.starts_with(want), "got '{err}', want '{want}…'");
    }
    let err = PddlTask::parse("(define (domain d)\n  (:predicates (p))\n", "d.pddl", PROBLEM, "p.pddl").unwrap_err();
    assert_eq!(err.to_string(), "d.pddl:1:1: expected ')' to close this '(' before end of file");
}

#[test]
fn the_time_limit_also_stops_grounding() {
    // Barman's larger instance grounds thousands of operators; with no time at
    // all the planner gives up inside grounding, before any operator exists.
    let dir = bench_dir().join("barman-sat11-strips");
    let task = PddlTask::from_files(&dir.join("domain.pddl"), &dir.join("pfile10-040.pddl")).unwrap();
    let config = SearchConfig { time_limit: Some(Duration::ZERO), ..config(SearchMode::Satisficing) };
    match plan(&task, &config).unwrap() {
        PlanOutcome::LimitReached { limit, stats } => {
            assert_eq!(limit, spoac_planner::Limit::Time);
            assert_eq!((stats.atoms, stats.operators), (0, 0), "grounding ran to the end: {stats:?}");
        }
        other => panic!("expected the time limit, got {other:?}"),
    }
    // With time, the same task grounds (positive control).
    let roomy = SearchConfig { time_limit: Some(Duration::from_secs(60)), node_limit: Some(1), ..config };
    let outcome = plan(&task, &roomy).unwrap();
    assert!(outcome.stats().operators > 1000, "{outcome:?}");
}

/// Anytime search improves the greedy plan with weighted A* restarts: every
/// plan it returns is valid and no costlier than the greedy one, and when a
/// restart proves nothing cheaper exists, its cost is the optimal A*'s.
#[test]
fn anytime_search_improves_the_greedy_plan_down_to_the_optimum_when_it_can_prove_it() {
    let root = bench_dir();
    let mut improved = 0;
    for (domain, problem) in [
        ("gripper", "prob01.pddl"),
        ("gripper", "prob02.pddl"),
        ("blocks", "probBLOCKS-5-2.pddl"),
        ("driverlog", "p02.pddl"),
        ("movie", "prob01.pddl"),
        ("depot", "p01.pddl"),
    ] {
        let dir = root.join(domain);
        let name = format!("{domain}/{problem}");
        let (_, greedy) = solve_and_validate(&dir.join("domain.pddl"), &dir.join(problem), SearchMode::Satisficing);
        let (_, optimum) = solve_and_validate(&dir.join("domain.pddl"), &dir.join(problem), SearchMode::Optimal);
        let (_, anytime) = solve_and_validate(&dir.join("domain.pddl"), &dir.join(problem), SearchMode::Anytime);
        let task = PddlTask::from_files(&dir.join("domain.pddl"), &dir.join(problem)).unwrap();
        let stats = plan(&task, &config(SearchMode::Anytime)).unwrap().stats().clone();
        assert!(anytime <= greedy, "{name}: anytime {anytime} > greedy {greedy}");
        assert_eq!(stats.plan_costs.first(), Some(&greedy), "{name}: the first plan is the greedy one: {stats:?}");
        assert_eq!(stats.plan_costs.last(), Some(&anytime), "{name}: {stats:?}");
        assert!(stats.plan_costs.windows(2).all(|w| w[1] < w[0]), "{name}: each plan cheaper: {stats:?}");
        assert!(stats.proved_best, "{name}: these small tasks are searched out: {stats:?}");
        assert_eq!(anytime, optimum, "{name}: proved best, so optimal");
        improved += usize::from(anytime < greedy);
    }
    // The greedy plans of gripper, blocks, driverlog and movie are longer than
    // the optimum: the restarts must have done something.
    assert!(improved >= 4, "anytime improved {improved} of 6 greedy plans");
}

#[test]
fn an_anytime_search_stopped_by_a_limit_returns_its_best_plan() {
    let dir = bench_dir().join("gripper");
    let task = PddlTask::from_files(&dir.join("domain.pddl"), &dir.join("prob02.pddl")).unwrap();
    // The greedy search alone stores this many states; the restarts need more.
    let greedy = plan(&task, &config(SearchMode::Satisficing)).unwrap();
    let stored = greedy.stats().generated;
    let limited = SearchConfig { node_limit: Some(stored), ..config(SearchMode::Anytime) };
    match plan(&task, &limited).unwrap() {
        PlanOutcome::Solved { plan: found, cost, stats } => {
            assert!(!stats.proved_best, "{stats:?}");
            assert_eq!(validate(&task, &found.steps).unwrap(), cost);
            assert_eq!(stats.plan_costs.last(), Some(&cost), "{stats:?}");
        }
        other => panic!("expected the best plan so far, got {other:?}"),
    }
    // Control: the same limit on plain A* is a failure, not a plan.
    let optimal = SearchConfig { node_limit: Some(stored), ..config(SearchMode::Optimal) };
    assert!(matches!(plan(&task, &optimal).unwrap(), PlanOutcome::LimitReached { .. }));
}
