//! Virtual time across the group's processes (`--clock virtual`): the sim owns
//! time and steps only when the executive and the planner are done with a
//! tick, so a run takes as long as its computation and repeats exactly.
//!
//! Each thesis task and each fault runs twice with the same seed: the two
//! decision digests (every CEA event and command and every planner event, no
//! wall-clock stamps) must be equal, and the goal must hold in the sim's world.

mod run_support;

use std::process::{Command, Output};
use std::sync::Mutex;

use run_support::{executed, object_surface, spoac_run};
use serde_json::Value;

/// One process group at a time (a 2-core machine).
static ONE_GROUP: Mutex<()> = Mutex::new(());

fn spoac(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_spoac")).args(args).output().expect("run spoac")
}

/// `spoac args…`, killed if it has not exited within `limit` (a role that is
/// not refused would serve until stopped): its output, a kill counting as a failure.
fn spoac_within(args: &[&str], limit: std::time::Duration) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_spoac"))
        .args(args)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("run spoac");
    let deadline = std::time::Instant::now() + limit;
    while child.try_wait().unwrap().is_none() && std::time::Instant::now() < deadline {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let _ = child.kill();
    child.wait_with_output().unwrap()
}

/// `spoac run --clock virtual --format json` with `args`: its summary and exit code.
fn virtual_run(args: &[&str]) -> (Value, i32) {
    let _one = ONE_GROUP.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    let args: Vec<&str> = ["--clock", "virtual"].into_iter().chain(args.iter().copied()).collect();
    spoac_run(&args)
}

fn assert_achieved(summary: &Value, code: i32) {
    run_support::assert_achieved(summary, code);
    assert_eq!(summary["clock"], "virtual");
    assert!(summary["loop"]["ticks"].as_u64().unwrap() > 0, "{:#}", summary["loop"]);
    assert_eq!(summary["digest"]["complete"], true, "the run's reader missed events: {:#}", summary["digest"]);
    assert_numbered_from_virtual_time(summary);
}

/// The planner's OACs are numbered from the virtual time it first sent one at,
/// never from its process's start on the wall clock (which differs between two
/// runs, and is hours of machine uptime where virtual time is seconds).
fn assert_numbered_from_virtual_time(summary: &Value) {
    use spoac_roles::planner::{PLANNER_INSTANCE_BASE, PLANNER_INSTANCE_LIMIT, PLANNER_INSTANCE_SPAN_BITS};
    let virtual_end_ns = (summary["virtual_s"].as_f64().unwrap() * 1e9) as u64 + 1_000_000_000;
    let highest = spoac_roles::planner::instance_base_at(virtual_end_ns) + (1 << PLANNER_INSTANCE_SPAN_BITS);
    for action in summary["actions_executed"].as_array().unwrap() {
        let text = action["action"].as_str().unwrap();
        let id: u64 = text.rsplit_once('#').expect("name#id").1.parse().unwrap();
        if (PLANNER_INSTANCE_BASE..PLANNER_INSTANCE_LIMIT).contains(&id) {
            assert!(id < highest, "{text} is numbered from the wall clock, not from virtual time");
        }
    }
}

/// Runs `args` twice: both reach the goal, with the same decisions.
fn repeats_exactly(args: &[&str]) -> Value {
    let (first, code) = virtual_run(args);
    assert_achieved(&first, code);
    let (second, code) = virtual_run(args);
    assert_achieved(&second, code);
    assert_eq!(
        first["digest"], second["digest"],
        "two runs of {args:?} decided differently:\nfirst: {:#}\nsecond: {:#}",
        first["actions_executed"], second["actions_executed"]
    );
    assert_eq!(first["actions_executed"], second["actions_executed"]);
    assert_eq!(first["virtual_s"], second["virtual_s"]);
    first
}

#[test]
fn make_drink_repeats_exactly_and_another_seed_decides_otherwise() {
    let summary = repeats_exactly(&["--seed", "1"]);
    assert_eq!(object_surface(&summary, "cup1"), "Sideboard");
    assert_eq!(object_surface(&summary, "applejuice"), "Sideboard");
    assert!(summary["world"]["fridge_door_angle"].as_f64().unwrap().abs() < 0.1);
    assert_eq!(summary["plans"][0].as_str().unwrap().split("; ").count(), 11, "{}", summary["plans"]);
    // The task ends at the fridge, 24 s after the robot last saw the sideboard:
    // before the goal is reported the robot walks back and looks.
    assert_eq!(summary["plan"], "move(Fridge, Sideboard)", "{}", summary["plans"]);
    let look = summary["replans"].as_array().unwrap().last().unwrap()["cause"].as_str().unwrap();
    assert!(look.starts_with("the goal holds, but cup1 was last seen"), "{look}");
    let actions = executed(&summary);
    for oac in ["open-partial(Fridge, rightHand)", "open-complete(Fridge, leftHand)", "close(Fridge, rightHand)"] {
        assert!(actions.iter().any(|a| a == oac), "{oac} not executed: {actions:?}");
    }
    // Robot time passes as in wall time: the task takes its minute or two of it.
    let virtual_s = summary["virtual_s"].as_f64().unwrap();
    assert!(virtual_s > 30.0, "virtual time ran: {virtual_s} s");

    let (other, code) = virtual_run(&["--seed", "2"]);
    assert_achieved(&other, code);
    assert_ne!(summary["digest"]["decisions"], other["digest"]["decisions"], "the seed's noise changes the run");
}

/// Someone may have left the fridge open (`--unknown 'objOpen(Fridge)'`): the
/// plan goes to the fridge and branches on what `check-door` finds. An open
/// door is out of the camera's view as the robot arrives, so the robot looks
/// and takes the branch that goes straight to the juice; a shut door it sees as
/// it arrives, and takes the branch that opens it without looking. Both reach
/// the goal with no replan but the last look at the sideboard, and repeat
/// exactly.
#[test]
fn a_fridge_that_may_have_been_left_open_is_looked_at_and_each_door_takes_its_branch() {
    let unknown = ["--unknown", "objOpen(Fridge)"];
    let prefix = "grasp(cup1, Stove, leftHand); move(Stove, Sideboard); put-down(cup1, Sideboard, leftHand); \
                  move(Sideboard, Fridge); check-door(Fridge); then on what it senses of objOpen(Fridge)";
    for (door, looked, branch) in [
        ("open", true, "remove-from(applejuice, Fridge, rightHand); move(Fridge, Sideboard)"),
        ("closed", false, "open-partial(Fridge, rightHand); open-complete(Fridge, leftHand)"),
    ] {
        let layout = format!("door={door}");
        let args: Vec<&str> = ["--layout", layout.as_str()].into_iter().chain(unknown).collect();
        let summary = repeats_exactly(&args);
        let plans: Vec<&str> = summary["plans"].as_array().unwrap().iter().map(|p| p.as_str().unwrap()).collect();
        assert_eq!(plans[0], prefix, "door {door}");
        assert!(plans[1].starts_with(branch), "door {door}: the branch followed: {plans:?}");
        let replans = summary["replans"].as_array().unwrap();
        assert_eq!(replans.len(), 1, "door {door}: only the last look: {replans:?}");
        let actions = executed(&summary);
        assert_eq!(actions.iter().any(|a| a == "check-door(Fridge)"), looked, "door {door}: {actions:?}");
        assert_eq!(actions.iter().any(|a| a == "open-partial(Fridge, rightHand)"), !looked, "door {door}: {actions:?}");
        assert_eq!(object_surface(&summary, "applejuice"), "Sideboard");
        assert!(summary["world"]["fridge_door_angle"].as_f64().unwrap().abs() < 0.1, "door {door}: shut at the end");
    }
    // Control: assuming the fridge shut (the scenario's default), the plan
    // never looks, and the open door defeats it.
    let (assumed, _) = virtual_run(&["--layout", "door=open"]);
    let first = assumed["plans"][0].as_str().unwrap();
    assert!(!first.contains("check-door") && first.contains("open-partial(Fridge, rightHand)"), "{first}");
    assert_eq!(assumed["goal_achieved"], false, "{:#}", assumed["actions_executed"]);
}

#[test]
fn stacked_cups_repeat_exactly() {
    let summary =
        repeats_exactly(&["--layout", "stacked", "--goal", "bring-two-cups", "--bind", "CUP2=cup2", "--seed", "3"]);
    assert_eq!(object_surface(&summary, "cup1"), "Sideboard");
    assert_eq!(object_surface(&summary, "cup2"), "Sideboard");
    let actions = executed(&summary);
    assert!(actions.iter().any(|a| a.starts_with("grasp-from(cup2, Stove")), "cup2 is taken off cup1: {actions:?}");
}

#[test]
fn holding_a_cup_repeats_exactly() {
    let summary = repeats_exactly(&["--layout", "holding-cup"]);
    assert_eq!(object_surface(&summary, "applejuice"), "Sideboard");
    assert_eq!(object_surface(&summary, "cup1"), "Sideboard");
    // Thesis 5.4: the shorter plan starts with putting the held cup down (9 steps),
    // and that is the first thing the robot does.
    let plan = summary["plans"][0].as_str().unwrap();
    assert!(plan.starts_with("put-down(cup1, Sideboard, rightHand)"), "{plan}");
    assert_eq!(plan.split("; ").count(), 9, "{plan}");
    assert_eq!(executed(&summary).first().map(String::as_str), Some("put-down(cup1, Sideboard, rightHand)"));
}

#[test]
fn the_combined_task_repeats_exactly() {
    let summary = repeats_exactly(&[
        "--layout",
        "combined",
        "--goal",
        "make-drink-two-cups",
        "--bind",
        "CUP2=cup2",
        "--seed",
        "5",
    ]);
    for object in ["cup1", "cup2", "applejuice"] {
        assert_eq!(object_surface(&summary, object), "Sideboard", "{object}");
    }
    assert!(summary["world"]["fridge_door_angle"].as_f64().unwrap().abs() < 0.1);
}

#[test]
fn a_slipping_grasp_repeats_exactly() {
    let summary = repeats_exactly(&["--faults", "slip:after=10@0s", "--seed", "7"]);
    // The first grasp of the plan slips: grasp, grasp-from or remove-from, by plan order.
    let cause = summary["replans"][0]["cause"].as_str().unwrap();
    assert!(cause.contains("failed: object-slipped"), "cause names the failed step and why: {cause}");
    let failed = summary["actions_executed"].as_array().unwrap().iter().filter(|a| a["outcome"] != "done").count();
    assert!(failed > 0, "the slipped grasp is reported as failed");
}

#[test]
fn juice_that_falls_to_the_floor_comes_back_through_the_operator_and_repeats_exactly() {
    // The carton slips out of the hand as it leaves the fridge and lands on the
    // floor in front of it, in the door's swing, where no arm reaches.
    let summary = repeats_exactly(&["--faults", "slip:right:after=17@48s-60s", "--seed", "0"]);
    assert_eq!(object_surface(&summary, "applejuice"), "Sideboard");
    assert_eq!(object_surface(&summary, "cup1"), "Sideboard");
    assert!(summary["world"]["fridge_door_angle"].as_f64().unwrap().abs() < 0.1);
    let actions = executed(&summary);
    let outcome_of = |prefix: &str| -> Vec<String> {
        summary["actions_executed"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|a| a["action"].as_str().unwrap().starts_with(prefix))
            .map(|a| a["outcome"].as_str().unwrap().to_owned())
            .collect()
    };
    // The grasp that was on its way to the falling carton gave up at once (no
    // reach to the floor until its timeout), and no remove-from was tried again:
    // the carton on the floor is in the fridge by no default any more.
    let removes = outcome_of("remove-from(applejuice");
    assert!(removes.len() <= 2, "remove-from tried again on the floor: {actions:?}");
    let causes: Vec<&str> =
        summary["replans"].as_array().unwrap().iter().map(|r| r["cause"].as_str().unwrap()).collect();
    assert!(!causes.iter().any(|c| c.contains("remove-from") && c.contains("timeout")), "{causes:?}");
    // The operator handed it over at the DeliverNode.
    assert!(actions.iter().any(|a| a.starts_with("receive(applejuice, DeliverNode")), "{actions:?}");
    assert_eq!(outcome_of("receive(applejuice"), ["done"], "{actions:?}");
}

#[test]
fn a_cup_moved_by_a_person_repeats_exactly() {
    // While the robot is at the fridge, a person carries cup1 from the Stove to the Sideboard.
    let summary = repeats_exactly(&["--faults", "move:cup1:Sideboard@15s", "--seed", "11"]);
    assert_eq!(object_surface(&summary, "cup1"), "Sideboard");
    assert_eq!(object_surface(&summary, "applejuice"), "Sideboard");
    // The plan made before the cup moved fetched it from the Stove; it had to change.
    assert!(summary["plans"].as_array().unwrap().len() >= 2, "replanned: {summary:#}");
    let actions = executed(&summary);
    assert!(!actions.iter().any(|a| a.starts_with("put-down(cup1")), "the cup is where it belongs: {actions:?}");
}

#[test]
fn a_malformed_unknown_fact_is_refused_before_anything_runs_and_one_not_assumed_by_the_planner() {
    let output = spoac(&["run", "--clock", "virtual", "--unknown", "objOpen(Fridge"]);
    assert_eq!(output.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("unknown fact \"objOpen(Fridge\", column 15"), "{stderr}");
    assert!(!String::from_utf8_lossy(&output.stdout).contains("spoac run: group"), "nothing started");
    assert!(!stderr.contains("planner: cannot start"), "refused by spoac run, not by a planner it started: {stderr}");
    // Well formed, but not something the scenario assumes: the planner names what it does assume.
    let _one = ONE_GROUP.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    let output = spoac(&["run", "--clock", "virtual", "--unknown", "objOpen(Stove)"]);
    assert_eq!(output.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains(
            "unknown fact \"objOpen(Stove)\": scenario make-drink assumes nothing of it (its background facts: \
             isObject(applejuice), objLocation(applejuice, Fridge), !objOpen(Fridge))"
        ),
        "{stderr}"
    );
}

#[test]
fn an_unknown_clock_is_refused_before_anything_runs() {
    let output = spoac(&["run", "--clock", "simulated"]);
    assert_eq!(output.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("unknown clock \"simulated\"") && stderr.contains("\"virtual\""), "{stderr}");
    assert!(!String::from_utf8_lossy(&output.stdout).contains("spoac run: group"), "nothing started");
    for role in ["sim", "executive", "planner"] {
        let output = spoac(&[role, "--clock", "Virtual"]);
        assert_eq!(output.status.code(), Some(2), "{role}");
        assert!(String::from_utf8_lossy(&output.stderr).contains("unknown clock \"Virtual\""), "{role}");
    }
}

#[test]
fn a_role_on_another_clock_than_its_group_is_refused_naming_both() {
    let _one = ONE_GROUP.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    let group = format!("t-clock-mix-{}", std::process::id());
    // A virtual sim, held at tick 0.
    let mut sim = Command::new(env!("CARGO_BIN_EXE_spoac"))
        .args(["sim", "--group", &group, "--clock", "virtual", "--hold"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let mut ready = String::new();
    std::io::BufRead::read_line(&mut std::io::BufReader::new(sim.stdout.as_mut().unwrap()), &mut ready).unwrap();
    assert!(ready.starts_with("sim ready"), "{ready}");
    for role in ["executive", "planner"] {
        let output = spoac(&[role, "--group", &group, "--clock", "wall", "--ltm-timeout-s", "1"]);
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert!(!output.status.success(), "{role} started on the wall clock in a virtual group");
        assert!(
            stderr.contains(&format!("{role} was started with --clock wall"))
                && stderr.contains("runs on the virtual clock"),
            "{role}: {stderr}"
        );
    }
    // A recorder on the wall clock would not be in the barrier and miss most of a tick's samples.
    let file = std::env::temp_dir().join(format!("{group}.mcap"));
    let output = spoac_within(
        &["record", "--group", &group, "--clock", "wall", "--output", file.to_str().unwrap()],
        std::time::Duration::from_secs(30),
    );
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success(), "a wall-clock recorder started in a virtual group");
    assert!(stderr.contains("record was started with --clock wall"), "{stderr}");
    let _ = std::fs::remove_file(&file);
    let _ = sim.kill();
    let _ = sim.wait();
    // A wall sim refuses nothing of a group that has nobody on the clock, and
    // `--hold` without virtual time is a mistake.
    let output = spoac(&["sim", "--group", &group, "--hold", "--max-ticks", "1"]);
    assert!(!output.status.success());
    assert!(String::from_utf8_lossy(&output.stderr).contains("--hold holds a virtual clock"));
}

#[test]
fn the_world_check_judges_each_goal_conjunct_and_names_those_it_cannot() {
    let (summary, code) = virtual_run(&[
        "--seed",
        "1",
        "--also",
        "K(handEmpty(leftHand))",
        "--also",
        "(K(isHand(leftHand)) | K(isHand(rightHand)))",
    ]);
    assert_eq!(summary["goal_achieved"], true, "{summary:#}");
    assert_eq!(code, 0);
    let world = &summary["world_check"];
    let held: Vec<&str> = world["held"].as_array().unwrap().iter().map(|c| c.as_str().unwrap()).collect();
    assert_eq!(held.len(), 5, "the four make-drink conjuncts and the empty left hand: {world:#}");
    assert!(held.contains(&"K(handEmpty(leftHand))"), "{world:#}");
    let unchecked = world["unchecked"].as_array().unwrap();
    assert_eq!(unchecked.len(), 1, "{world:#}");
    assert!(unchecked[0].as_str().unwrap().contains("isHand(leftHand)"), "{world:#}");
}
