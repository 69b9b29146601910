//! The episodic memory changes what the robot does: in a kitchen where the left
//! hand loses cups most of the time (`weak-grip:left:cup:0.8`), a robot that
//! keeps episodes (`spoac run --episodes FILE`, one file across tasks) soon
//! grasps cups with the right hand and reaches its goals; the same tasks with
//! the step costs switched off (`--step-costs off`) keep using the left hand.
//!
//! Every task runs on virtual time, so both arms see the same slips at the same
//! ticks until their choices differ.

mod run_support;

use std::path::{Path, PathBuf};

use run_support::{executed, spoac_run};
use spoac_episodes::{EpisodeStore, Filter, Outcome};

const FAULT: &str = "weak-grip:left:cup:0.8@0s";
const TASKS: usize = 4;

struct Task {
    first_cup_grasp: String,
    achieved: bool,
}

fn temp_file(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("spoac-episodic-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir.join("episodes.sqlite")
}

fn run_tasks(episodes: &Path, step_costs: &str) -> Vec<Task> {
    (0..TASKS)
        .map(|task| {
            let (summary, _) = spoac_run(&[
                "--clock",
                "virtual",
                "--faults",
                FAULT,
                "--episodes",
                episodes.to_str().unwrap(),
                "--step-costs",
                step_costs,
            ]);
            let first_cup_grasp = executed(&summary)
                .into_iter()
                .find(|a| a.starts_with("grasp(cup1"))
                .unwrap_or_else(|| panic!("task {task} grasped no cup: {summary:#}"));
            let achieved = summary["goal_achieved"] == true;
            eprintln!("step costs {step_costs}, task {task}: first {first_cup_grasp}, achieved {achieved}");
            Task { first_cup_grasp, achieved }
        })
        .collect()
}

#[test]
fn the_robot_learns_to_grasp_cups_with_the_right_hand_and_only_because_of_the_statistics() {
    let learning = temp_file("learning");
    let with = run_tasks(&learning, "episodes");
    let control = temp_file("control");
    let without = run_tasks(&control, "off");

    // Without statistics every task plans the left hand, as the first one did.
    assert!(without.iter().all(|t| t.first_cup_grasp.ends_with("leftHand)")), "control arm switched hands");
    // With them the robot switches, and stays switched.
    let switched = with
        .iter()
        .position(|t| t.first_cup_grasp.ends_with("rightHand)"))
        .expect("the robot never planned a right-hand grasp of a cup");
    assert!(with[switched..].iter().all(|t| t.first_cup_grasp.ends_with("rightHand)") && t.achieved));
    let achieved = |tasks: &[Task]| tasks.iter().filter(|t| t.achieved).count();
    assert!(achieved(&with) > achieved(&without), "{} vs {} tasks achieved", achieved(&with), achieved(&without));

    // The file says why: left-hand cup grasps slipped.
    let store = EpisodeStore::open_read_only(&learning).unwrap();
    let mut left = (0, 0);
    store
        .for_each(&Filter { oac: Some("grasp".into()), ..Filter::default() }, None, |e| {
            if e.hand.as_deref() == Some("leftHand") && e.object_class.as_deref() == Some("cup") {
                left.0 += 1;
                if e.outcome == Outcome::Failed {
                    assert_eq!(e.reason.as_deref(), Some("object-slipped"));
                    left.1 += 1;
                }
            }
        })
        .unwrap();
    assert!(left.1 > 0, "no left-hand slip was recorded: {left:?}");
}
