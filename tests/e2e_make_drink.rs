//! End to end with real processes: `spoac run` starts ltm, sim, executive and
//! planner, and the task must reach its goal in the simulated world (the sim's
//! ground truth), not only in the planner's belief. Each test is one run of a
//! thesis section 5.4 task, or of a task with an injected fault.
//!
//! These runs take real time (the robot moves at its real speed: one to three
//! minutes each); the hang guard is `spoac run`'s own `--timeout-s`. They run
//! one at a time: four groups of four processes at once would starve a 2-core
//! machine and measure the scheduler, not the robot.

use std::process::Command;
use std::sync::Mutex;

/// One process group at a time.
static ONE_GROUP: Mutex<()> = Mutex::new(());

use serde_json::Value;

/// Runs `spoac run --format json` with `args`; returns its summary and exit code.
fn spoac_run(args: &[&str]) -> (Value, i32) {
    let _one = ONE_GROUP.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    let output = Command::new(env!("CARGO_BIN_EXE_spoac"))
        .args(["run", "--format", "json", "--timeout-s", "420"])
        .args(args)
        .output()
        .expect("run spoac");
    let stdout = String::from_utf8_lossy(&output.stdout);
    let line = stdout.lines().rev().find(|l| l.starts_with('{')).unwrap_or_else(|| {
        panic!("no JSON summary; stdout:\n{stdout}\nstderr:\n{}", String::from_utf8_lossy(&output.stderr))
    });
    (serde_json::from_str(line).expect("summary is JSON"), output.status.code().unwrap_or(-1))
}

fn object_surface<'a>(summary: &'a Value, object: &str) -> &'a str {
    summary["world"]["objects"]
        .as_array()
        .and_then(|objects| objects.iter().find(|o| o["id"] == object))
        .and_then(|o| o["surface"].as_str())
        .unwrap_or("none")
}

fn executed(summary: &Value) -> Vec<String> {
    summary["actions_executed"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| a["action"].as_str().unwrap().split('#').next().unwrap().to_owned())
        .collect()
}

fn assert_achieved(summary: &Value, code: i32) {
    assert_eq!(summary["goal_achieved"], true, "failure: {}\n{summary:#}", summary["failure"]);
    assert_eq!(code, 0);
    assert_eq!(summary["loop"]["loop_allocations"], 0, "the executive's loop allocated: {:#}", summary["loop"]);
}

#[test]
fn make_drink_brings_cup1_and_applejuice_to_the_sideboard_and_closes_the_fridge() {
    let (summary, code) = spoac_run(&[]);
    assert_achieved(&summary, code);
    assert_eq!(object_surface(&summary, "cup1"), "Sideboard");
    assert_eq!(object_surface(&summary, "applejuice"), "Sideboard");
    assert!(summary["world"]["fridge_door_angle"].as_f64().unwrap().abs() < 0.1);
    // Found after exploring (the robot first has to see cup1): 11 steps, optimal.
    let plan = summary["plan"].as_str().unwrap();
    assert_eq!(plan.split("; ").count(), 11, "{plan}");
    let actions = executed(&summary);
    for oac in ["open-partial(Fridge, rightHand)", "open-complete(Fridge, leftHand)", "close(Fridge, rightHand)"] {
        assert!(actions.iter().any(|a| a == oac), "{oac} not executed: {actions:?}");
    }
    assert!(actions.iter().any(|a| a.starts_with("remove-from(applejuice, Fridge")), "{actions:?}");
}

#[test]
fn stacked_cups_are_unstacked_and_brought_to_the_sideboard() {
    let (summary, code) =
        spoac_run(&["--layout", "stacked", "--goal", "bring-two-cups", "--bind", "CUP2=cup2", "--seed", "3"]);
    assert_achieved(&summary, code);
    assert_eq!(object_surface(&summary, "cup1"), "Sideboard");
    assert_eq!(object_surface(&summary, "cup2"), "Sideboard");
    let actions = executed(&summary);
    assert!(actions.iter().any(|a| a.starts_with("grasp-from(cup2, Stove")), "cup2 is taken off cup1: {actions:?}");
}

#[test]
fn holding_cup1_the_robot_puts_it_down_first_and_fetches_the_juice() {
    let (summary, code) = spoac_run(&["--layout", "holding-cup"]);
    assert_achieved(&summary, code);
    assert_eq!(object_surface(&summary, "cup1"), "Sideboard");
    assert_eq!(object_surface(&summary, "applejuice"), "Sideboard");
    let plan = summary["plans"][0].as_str().unwrap();
    // Thesis 5.4: the shorter plan starts with putting the held cup down (9 steps).
    assert!(plan.starts_with("put-down(cup1, Sideboard, rightHand)"), "{plan}");
    assert_eq!(plan.split("; ").count(), 9, "{plan}");
    // Everything the first step needs is known at the start: the goal reaches the
    // robot within two ticks of the planner's reply (the first action is the planner's).
    assert_eq!(
        summary["handoff"]["first_action"].as_str().unwrap().split('#').next(),
        Some("put-down(cup1, Sideboard, rightHand)")
    );
}

#[test]
fn the_combined_task_brings_both_stacked_cups_and_the_juice() {
    let (summary, code) =
        spoac_run(&["--layout", "combined", "--goal", "make-drink-two-cups", "--bind", "CUP2=cup2", "--seed", "5"]);
    assert_achieved(&summary, code);
    for object in ["cup1", "cup2", "applejuice"] {
        assert_eq!(object_surface(&summary, object), "Sideboard", "{object}");
    }
    assert!(summary["world"]["fridge_door_angle"].as_f64().unwrap().abs() < 0.1);
}

#[test]
fn a_cup_moved_by_a_person_is_searched_for_and_the_goal_is_still_reached() {
    // While the robot is at the fridge, a person carries cup1 from the Stove to the Sideboard.
    let (summary, code) = spoac_run(&["--faults", "move:cup1:Sideboard@15s", "--seed", "11"]);
    assert_achieved(&summary, code);
    assert_eq!(object_surface(&summary, "cup1"), "Sideboard");
    assert_eq!(object_surface(&summary, "applejuice"), "Sideboard");
    // The plan made before the cup moved fetched it from the Stove; it had to change.
    assert!(summary["plans"].as_array().unwrap().len() >= 2, "replanned: {summary:#}");
    let actions = executed(&summary);
    assert!(
        !actions.iter().any(|a| a.starts_with("put-down(cup1")),
        "the cup is where it belongs: no need to carry it ({actions:?})"
    );
}

#[test]
fn a_grasp_that_slips_is_replanned_and_the_goal_is_still_reached() {
    // The first grasp of either hand slips 10 ticks after the fingers close.
    let (summary, code) = spoac_run(&["--faults", "slip:after=10@0s", "--seed", "7"]);
    assert_achieved(&summary, code);
    let replans = summary["replans"].as_array().unwrap();
    assert!(!replans.is_empty(), "the slip must cause a replan: {summary:#}");
    let cause = replans[0]["cause"].as_str().unwrap();
    // The first grasp of the plan slips: grasp, grasp-from or remove-from, by plan order.
    assert!(cause.contains("failed: object-slipped"), "cause names the failed step and why: {cause}");
    let failed: Vec<&Value> =
        summary["actions_executed"].as_array().unwrap().iter().filter(|a| a["outcome"] != "done").collect();
    assert!(!failed.is_empty(), "the slipped grasp is reported as failed");
}
