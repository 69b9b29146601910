//! End to end with real processes on the wall clock: `spoac run` starts ltm,
//! sim, executive and planner, and make-drink must reach its goal in the
//! simulated world (the sim's ground truth), not only in the planner's belief.
//!
//! This is the one thesis task that runs in real time (the robot moves at its
//! real speed: about two minutes), because it is the run a robot does: the
//! executive on its absolute deadlines, the handoff measured in wall time. The
//! other tasks and the faults run on virtual time, twice each
//! (tests/virtual_time.rs). The hang guard is `spoac run`'s own `--timeout-s`.

use std::process::Command;

use serde_json::Value;

/// Runs `spoac run --format json` with `args`; returns its summary and exit code.
fn spoac_run(args: &[&str]) -> (Value, i32) {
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
    // On the wall clock the summary is what it always was: the handoff measured
    // in wall time, no virtual time; the decisions' digest is there as well.
    assert_eq!(summary["clock"], "wall");
    assert!(summary["handoff"].is_object(), "{:#}", summary["handoff"]);
    assert!(summary["virtual_s"].is_null(), "{}", summary["virtual_s"]);
    assert!(summary["digest"]["decisions"].is_string(), "{:#}", summary["digest"]);
}
