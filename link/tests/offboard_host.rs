//! The planner's host on its own terms, with two real hosts on one machine (as
//! in two_hosts.rs):
//!
//! 1. it comes up before the robot's: its planner says it waits for the
//!    robot's library and is ready, instead of giving up at start;
//! 2. mid-task its planner alone is killed (SIGKILL): the supervisor restarts
//!    it, it takes the goal up from the executive's `cea/state`, and the robot
//!    runs the next OAC it sends;
//! 3. then the host crashes for good (every process killed, its shared memory
//!    gone): the executive ends the OAC it runs, starts no other of the
//!    planner's, goes on ticking and says the planner is silent;
//! 4. a replacement planner host comes up (the same launch file): its planner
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

use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

use groups::{Group, TASK_GUARD_S, TwoHosts, launch_file, log_of, make_drink_goal, planner_oac_running, text};
use spoac_link::netns::{Host, Hosts};

/// How long the robot is watched with no planner host at all.
const ALONE: Duration = Duration::from_secs(3);

#[test]
fn a_planner_host_comes_up_first_restarts_its_planner_dies_and_its_replacement_finishes_the_task() {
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
    let (first, first_id, _) = planner_oac_running(&robot, hosts, spoac, group, 0);
    let planner_log = log_of(&offboard_runs, group, "planner");
    assert!(planner_log.contains("serves the same library"), "the planner took goals once it had: {planner_log}");

    // 2. The planner alone is killed while the robot runs its OAC: its
    // supervisor restarts it, and it takes the goal up from cea/state.
    kill_role(hosts, Host::Offboard, "planner");
    let took_up = log_line(&offboard_runs, group, "planner", "took up the goal the executive keeps");
    assert!(took_up.contains("cea/state"), "{took_up}");
    eprintln!("after a kill: {}", took_up.split_once(" spoac_roles::").map_or(took_up.as_str(), |(_, rest)| rest));
    // The task goes on: an OAC above every one the executive had when the
    // goal was taken up (the running one it names, the one killed under).
    let running = took_up.rsplit_once("; OAC #").and_then(|(_, id)| id.split(' ').next()?.parse::<u64>().ok());
    let (action, id, _) = planner_oac_running(&robot, hosts, spoac, group, running.unwrap_or(0).max(first_id));
    eprintln!("the restarted planner's {action} runs (the first was {first})");

    // 3. The planner's host dies for good while the robot runs that OAC.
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

    // 4. A replacement host: its planner takes the goal up and finishes the task.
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

    robot.wait_idle(hosts, spoac, group);
    for host in [&replacement, &robot] {
        host.down(hosts, spoac, group);
    }
    // No OAC lost or run twice across the two planners.
    test.finish();
}

/// Kills (SIGKILL) the process of `role` on `host` (`spoac ROLE …`, as its
/// supervisor starts it); there must be one.
pub fn kill_role(hosts: &Hosts, host: Host, role: &str) {
    let pids = Command::new("ip").args(["netns", "pids", hosts.namespace(host)]).output().expect("ip netns pids");
    let pids = String::from_utf8_lossy(&pids.stdout).into_owned();
    let pid = pids.split_whitespace().find(|pid| {
        let argv = std::fs::read(format!("/proc/{pid}/cmdline")).unwrap_or_default();
        argv.split(|b| *b == 0).nth(1) == Some(role.as_bytes())
    });
    let pid = pid.unwrap_or_else(|| panic!("no {role} process on {host:?} among {pids}"));
    assert!(Command::new("kill").args(["-KILL", pid]).status().unwrap().success(), "kill -9 {pid}");
}

/// The first line of `process`'s log with `needle`, once there is one.
pub fn log_line(run_dir: &Path, group: &str, process: &str, needle: &str) -> String {
    let deadline = Instant::now() + Duration::from_secs(TASK_GUARD_S);
    loop {
        let log = log_of(run_dir, group, process);
        if let Some(line) = log.lines().find(|l| l.contains(needle)) {
            return line.to_owned();
        }
        assert!(Instant::now() < deadline, "no {needle:?} in {process}'s log:\n{log}");
        std::thread::sleep(Duration::from_millis(200));
    }
}
