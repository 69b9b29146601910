//! End to end with real processes on the wall clock: `spoac run` starts ltm,
//! sim, executive and planner, and make-drink must reach its goal in the
//! simulated world (the sim's ground truth), not only in the planner's belief.
//!
//! This is the one thesis task that runs in real time (the robot moves at its
//! real speed: about two minutes), because it is the run a robot does: the
//! executive on its absolute deadlines, the handoff measured in wall time. The
//! other tasks and the faults run on virtual time, twice each
//! (tests/virtual_time.rs). The hang guard is `spoac run`'s own `--timeout-s`.

mod run_support;

use run_support::{assert_achieved, executed, object_surface, spoac_run};

#[test]
fn make_drink_brings_cup1_and_applejuice_to_the_sideboard_and_closes_the_fridge() {
    let (summary, code) = spoac_run(&[]);
    assert_achieved(&summary, code);
    assert_eq!(object_surface(&summary, "cup1"), "Sideboard");
    assert_eq!(object_surface(&summary, "applejuice"), "Sideboard");
    assert!(summary["world"]["fridge_door_angle"].as_f64().unwrap().abs() < 0.1);
    // Found after exploring (the robot first has to see cup1): 11 steps, optimal.
    // (The last plan may be the walk back to look at the sideboard once more.)
    let plan = summary["plans"][0].as_str().unwrap();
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
