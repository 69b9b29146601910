//! The ARMAR-III make-drink scenario of thesis section 5.4: the planner must
//! find valid plans of the optimal lengths from the section's initial states.

use spoac_planner::pks::{self, Domain, PksTask, parse_domain, parse_task};
use spoac_planner::{Plan, PlanOutcome, SearchConfig, SearchMode, ValidationError, parse_plan};

fn fixture(name: &str) -> String {
    let path = format!("{}/fixtures/armar3/{name}", env!("CARGO_MANIFEST_DIR"));
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

fn load(task: &str) -> (Domain, PksTask) {
    let d = parse_domain(&fixture("domain.pks")).expect("domain parses");
    let t = parse_task(&fixture(task)).expect("task parses");
    (d, t)
}

fn solve(task: &str, mode: SearchMode) -> Plan {
    let (d, t) = load(task);
    let config = SearchConfig { mode, ..SearchConfig::default() };
    match pks::plan(&d, &t.state, &t.goal, &config).expect("plans") {
        PlanOutcome::Solved { plan, cost, .. } => {
            assert_eq!(cost as usize, plan.steps.len(), "unit cost");
            // Independent replay: every precondition holds and the goal is reached.
            pks::replay(&d, &t.state, &t.goal, &plan).unwrap_or_else(|e| panic!("invalid plan {plan}: {e}"));
            plan
        }
        other => panic!("{task}: expected a plan, got {other:?}"),
    }
}

#[test]
fn domain_has_the_ten_planning_oacs_and_no_undefined_ones() {
    let (d, _) = load("task-cup1-applejuice.pks");
    let mut names: Vec<&str> = d.actions.iter().map(|a| a.name.as_str()).collect();
    names.sort();
    assert_eq!(
        names,
        [
            "close",
            "grasp",
            "grasp-from",
            "hand-over",
            "move",
            "open-complete",
            "open-partial",
            "pass-object",
            "put-down",
            "remove-from"
        ]
    );
    assert!(d.action("look-around").is_none() && d.action("open-complete-not-looking").is_none());
}

#[test]
fn cup1_and_applejuice_optimal_plan_has_11_steps() {
    let plan = solve("task-cup1-applejuice.pks", SearchMode::Optimal);
    assert_eq!(plan.steps.len(), 11, "{plan}");
    assert_eq!(plan.steps[0].to_string(), "move(Sideboard, Fridge)");
}

#[test]
fn holding_cup1_optimal_plan_has_9_steps() {
    let plan = solve("task-holding-cup1.pks", SearchMode::Optimal);
    assert_eq!(plan.steps.len(), 9, "{plan}");
}

#[test]
fn stacked_cups_optimal_plan_has_6_steps() {
    let plan = solve("task-stacked-cups.pks", SearchMode::Optimal);
    assert_eq!(plan.steps.len(), 6, "{plan}");
    // cup2 must come off cup1 before cup1 can be grasped.
    let pos = |name: &str| plan.steps.iter().position(|s| s.action == name).expect(name);
    assert!(pos("grasp-from") < pos("grasp"), "{plan}");
}

#[test]
fn combined_task_optimal_plan_has_14_steps_not_the_thesis_16() {
    let plan = solve("task-combined.pks", SearchMode::Optimal);
    assert_eq!(plan.steps.len(), 14, "{plan}");
}

#[test]
fn satisficing_mode_finds_valid_plans_for_every_task() {
    for task in ["task-cup1-applejuice.pks", "task-holding-cup1.pks", "task-stacked-cups.pks", "task-combined.pks"] {
        let plan = solve(task, SearchMode::Satisficing);
        assert!(!plan.steps.is_empty(), "{task}");
    }
}

#[test]
fn thesis_plan_for_cup1_and_applejuice_validates() {
    let (d, t) = load("task-cup1-applejuice.pks");
    let steps = parse_plan(&fixture("plan-thesis-cup1-applejuice.txt")).unwrap();
    let states = pks::replay(&d, &t.state, &t.goal, &Plan::linear(steps)).expect("the thesis plan is valid");
    assert_eq!(states.len(), 12);
    // Predicted state after the first step: the robot is at the fridge.
    assert_eq!(states[1].function("robotLocation", &[]), Some("Fridge"));
}

#[test]
fn thesis_printed_combined_plan_is_rejected_at_step_10() {
    // Step 10 grasps cup1 while cup2 still stands on it.
    let (d, t) = load("task-combined.pks");
    let steps = parse_plan(&fixture("plan-thesis-combined.txt")).unwrap();
    match pks::replay(&d, &t.state, &t.goal, &Plan::linear(steps)) {
        Err(pks::ReplayError::Invalid(ValidationError::PreconditionFailed { step, action, literal })) => {
            assert_eq!(step, 10);
            assert_eq!(action, "grasp(cup1, Stove, rightHand)");
            assert!(literal.contains("onTopOf(cup2, cup1)"), "{literal}");
        }
        other => panic!("expected a precondition failure, got {other:?}"),
    }
}

#[test]
fn goal_not_reached_is_reported() {
    let (d, t) = load("task-cup1-applejuice.pks");
    let mut steps = parse_plan(&fixture("plan-thesis-cup1-applejuice.txt")).unwrap();
    steps.pop();
    match pks::replay(&d, &t.state, &t.goal, &Plan::linear(steps)) {
        Err(pks::ReplayError::Invalid(ValidationError::GoalNotReached { unmet })) => {
            assert_eq!(unmet, "K(objLocation(cup1, Sideboard))")
        }
        other => panic!("expected goal failure, got {other:?}"),
    }
}

#[test]
fn open_fridge_at_start_is_closed_by_the_plan() {
    // Variation: the fridge is already open; the plan must not re-open it and
    // must still close it.
    let (d, mut t) = load("task-cup1-applejuice.pks");
    t.state.set_fact("objOpen", &["Fridge"], true);
    let outcome = pks::plan(&d, &t.state, &t.goal, &SearchConfig::default()).unwrap();
    let plan = outcome.plan().expect("solved");
    assert!(plan.steps.iter().all(|s| s.action != "open-partial"), "{plan}");
    assert!(plan.steps.iter().any(|s| s.action == "close"), "{plan}");
    assert_eq!(plan.steps.len(), 9, "{plan}");
}

#[test]
fn unreachable_goal_is_unsolvable() {
    let (d, t) = load("task-cup1-applejuice.pks");
    let goal = pks::parse_formula("K(objLocation(cup1, Fridge))").unwrap();
    // No OAC puts anything into the fridge.
    let outcome = pks::plan(&d, &t.state, &goal, &SearchConfig::default()).unwrap();
    assert!(matches!(outcome, PlanOutcome::Unsolvable { .. }), "{outcome:?}");
}
