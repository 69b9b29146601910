//! The planner's host on its own terms, with two real hosts on one machine (as
//! in two_hosts.rs):
//!
//! 1. it comes up before the robot's: its planner says it waits for the
//!    robot's library and is ready, instead of giving up at start;
//! 2. mid-task it crashes for good (every process killed, its shared memory
//!    gone): the executive ends the OAC it runs, starts no other of the
//!    planner's, goes on ticking and says the planner is silent;
//! 3. a replacement planner host comes up (the same launch file): its planner
//!    takes the goal up from the executive's `cea/state` (`cea/info`, which a
//!    planner on the robot's host asks, does not cross) and the task reaches its
//!    goal in the simulated world. The robot's recording, read by the soak's
//!    OAC ledger, shows every OAC started once and ended once.
//!
//! Needs root (network namespaces): CI runs as root. Elsewhere the test says it
//! skipped and why. Every wait fails the test after a hang guard; nothing here
//! asserts how fast anything is.

mod common;
#[path = "common/groups.rs"]
mod groups;

use std::time::{Duration, Instant};

use groups::{Group, TASK_GUARD_S, TwoHosts, launch_file, log_of, make_drink_goal, planner_oac_running, text};
use spoac_link::netns::Host;

/// How long the robot is watched with no planner host at all.
const ALONE: Duration = Duration::from_secs(3);

#[test]
fn a_planner_host_comes_up_first_then_dies_mid_task_and_its_replacement_finishes_the_task() {
    let Some(test) = TwoHosts::make("offboard-host", "the offboard-host test") else { return };
    let TwoHosts { hosts, spoac, dir, group, recording } = &test;
    let (robot_runs, offboard_runs, replacement_runs) = (dir.join("robot"), dir.join("offboard"), dir.join("again"));
    let offboard_launch = launch_file(dir, "offboard.toml", group, None);

    // 1. The planner's host first: up without the robot.
    let offboard = Group::up(hosts, Host::Offboard, spoac, &offboard_launch, &offboard_runs);
    let planner_log = log_of(&offboard_runs, group, "planner");
    assert!(planner_log.contains("no robot LTM has said yet what library it serves"), "{planner_log}");
    let robot_launch = launch_file(dir, "robot.toml", group, Some(recording));
    let robot = Group::up(hosts, Host::Robot, spoac, &robot_launch, &robot_runs);
    let goal = make_drink_goal(hosts, spoac, group, &robot_runs);
    let (action, id, _) = planner_oac_running(&robot, hosts, spoac, group, 0);
    let planner_log = log_of(&offboard_runs, group, "planner");
    assert!(planner_log.contains("serves the same library"), "the planner took goals once it had: {planner_log}");

    // 2. The planner's host dies for good while the robot runs its OAC.
    hosts.crash(Host::Offboard).expect("crash the planner's host");
    drop(offboard);
    let deadline = Instant::now() + Duration::from_secs(TASK_GUARD_S);
    let silent = loop {
        let status = robot.status(hosts, spoac, group);
        let executive = &status["executive"];
        let idle = executive["current_action"].as_str().is_none_or(|a| groups::sent_by_the_planner(a).is_none());
        if idle && executive["planner_silent_s"].as_f64().is_some_and(|s| s > 0.0) {
            break status;
        }
        assert!(
            Instant::now() < deadline,
            "the executive did not end {action} and say its planner is silent:\n{status:#}"
        );
        std::thread::sleep(Duration::from_millis(200));
    };
    // Alone, it goes on ticking, runs none of the planner's OACs, and says so.
    std::thread::sleep(ALONE);
    let alone = robot.status(hosts, spoac, group);
    let said = text(&robot.spoac(hosts, spoac, &["status", "--group", group]));
    assert!(alone["executive"]["tick"].as_u64() > silent["executive"]["tick"].as_u64(), "it ticks: {alone:#}");
    let now_running = alone["executive"]["current_action"].as_str().unwrap_or_default();
    assert!(groups::sent_by_the_planner(now_running).is_none(), "no OAC of the planner's after {action}: {alone:#}");
    assert!(alone["executive"]["planner_silent_s"].as_f64() > silent["executive"]["planner_silent_s"].as_f64());
    assert!(said.contains("the planner is SILENT"), "{said}");
    let executive_log = log_of(&robot_runs, group, "executive");
    assert!(executive_log.contains("no heartbeat from the planner for"), "{executive_log}");
    eprintln!("{}", said.lines().find(|l| l.contains("SILENT")).unwrap_or_default());

    // 3. A replacement host: its planner takes the goal up and finishes the task.
    let replacement = Group::up(hosts, Host::Offboard, spoac, &offboard_launch, &replacement_runs);
    let goal = goal.wait_with_output().expect("spoac goal");
    let said = text(&goal);
    let planner_log = log_of(&replacement_runs, group, "planner");
    assert!(
        goal.status.success() && said.contains("achieved in the simulated world"),
        "the goal, after the planner's host died while #{id} ran and another came:\n{said}\nits planner:\n{planner_log}"
    );
    let took_up = planner_log.lines().find(|l| l.contains("took up the goal the executive keeps"));
    let took_up = took_up.unwrap_or_else(|| panic!("the replacement did not take the goal up:\n{planner_log}"));
    assert!(took_up.contains("cea/state"), "{took_up}");
    eprintln!("{}", took_up.split_once(" spoac_roles::").map_or(took_up, |(_, rest)| rest));
    let executive_log = log_of(&robot_runs, group, "executive");
    assert!(executive_log.contains("the planner is heard again after"), "{executive_log}");

    for host in [&replacement, &robot] {
        host.down(hosts, spoac, group);
    }
    // No OAC lost or run twice across the two planners.
    test.finish();
}
