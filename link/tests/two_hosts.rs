//! Two real hosts on one machine: the robot's half of a group (LTM, sim,
//! executive, link: launch/robot.toml) in one network namespace, the planner's
//! half (LTM replica, link, planner: launch/offboard.toml) in another, joined by
//! a veth pair. Each "host" has its own mount namespace with its own `/dev/shm`
//! and `/tmp/iceoryx2`, so the only way between them is the link's TCP
//! connection. The make-drink task must reach its goal in the simulated world,
//! through a link outage: once the robot runs its first OAC the robot's end of
//! the veth pair goes down for [`OUTAGE`]. The executive must go on ticking
//! (it never waits on the link) and say its planner went silent; the planner
//! must say its snapshots went stale and go on from what the robot did
//! meanwhile; and the robot's recording, read by the soak's OAC ledger, must
//! show every OAC started once and ended once.
//!
//! Needs root (network namespaces): CI runs as root. Elsewhere the test says it
//! skipped and why. Every wait fails the test after a hang guard; nothing here
//! asserts how fast anything is.

mod common;
#[path = "common/groups.rs"]
mod groups;

use std::time::{Duration, Instant};

use groups::{Group, TwoHosts, launch_file, log_of, make_drink_goal, planner_oac_running, text};
use spoac_link::netns::Host;

/// How long the link is down mid-task.
const OUTAGE: Duration = Duration::from_secs(5);

#[test]
fn make_drink_reaches_its_goal_across_two_hosts_through_a_link_outage() {
    let Some(test) = TwoHosts::make("two-hosts", "the two-host test") else { return };
    let TwoHosts { hosts, spoac, dir, group, recording } = &test;
    let (robot_runs, offboard_runs) = (dir.join("robot"), dir.join("offboard"));

    let robot_launch = launch_file(dir, "robot.toml", group, Some(recording));
    let robot = Group::up(hosts, Host::Robot, spoac, &robot_launch, &robot_runs);
    let offboard =
        Group::up(hosts, Host::Offboard, spoac, &launch_file(dir, "offboard.toml", group, None), &offboard_runs);

    // The planner's host has no sim, no executive; the robot's no planner.
    let status = text(&robot.spoac(hosts, spoac, &["status", "--group", group]));
    assert!(status.contains("planner: no answer on plan/info"), "request-response stays on its host:\n{status}");

    let goal = make_drink_goal(hosts, spoac, group, &robot_runs);

    // Mid-task: the robot runs an OAC the remote planner sent (not its own exploring).
    let (action, _, tick) = planner_oac_running(&robot, hosts, spoac, group, 0);
    let running = (action, tick);
    hosts.set_link(Host::Robot, false).expect("take the link down");
    let down = Instant::now();
    // The executive goes on without the link.
    std::thread::sleep(Duration::from_secs(1));
    let during = robot.status(hosts, spoac, group);
    std::thread::sleep(OUTAGE.saturating_sub(down.elapsed()));
    hosts.set_link(Host::Robot, true).expect("bring the link up");
    let tick_during = during["executive"]["tick"].as_u64().expect("the executive answers during the outage");
    assert!(tick_during > running.1, "the executive's loop went on while the link was down: {during:#}");

    let goal = goal.wait_with_output().expect("spoac goal");
    let said = text(&goal);
    let offboard_status = text(&offboard.spoac(hosts, spoac, &["status", "--group", group]));
    assert!(
        goal.status.success() && said.contains("achieved in the simulated world"),
        "the goal (the link was down for {OUTAGE:?} while {} ran), from the robot's host:\n{said}\n\
         the planner's host:\n{offboard_status}",
        running.0
    );
    assert!(offboard_status.contains("planner: goal-reached"), "{offboard_status}");
    if let Some(first) = said.lines().find(|l| l.starts_with("the first OAC of the plan started")) {
        eprintln!("{first} (the planner on the other host)");
    }

    // Both sides said what the outage was to them.
    let heartbeat = &offboard.status(hosts, spoac, group)["planner_heartbeat"];
    assert!(heartbeat["stale_spells"].as_u64() >= Some(1), "the planner saw its snapshots go stale: {heartbeat:#}");
    assert_eq!(heartbeat["snapshots_stale"], false, "and come again: {heartbeat:#}");
    let planner_log = log_of(&offboard_runs, group, "planner");
    let executive_log = log_of(&robot_runs, group, "executive");
    for (log, said) in [
        (&planner_log, "no snapshot from the executive for"),
        (&planner_log, "snapshots again after"),
        (&executive_log, "no heartbeat from the planner for"),
        (&executive_log, "the planner is heard again after"),
    ] {
        let line = log.lines().find(|l| l.contains(said));
        let line = line.unwrap_or_else(|| panic!("no {said:?} in the log:\n{log}"));
        eprintln!("{}", line.split_once(" spoac_roles::").map_or(line, |(_, rest)| rest));
    }

    // Each host's status says what its link carries, and what came from the other.
    let robot_status = text(&robot.spoac(hosts, spoac, &["status", "--group", group]));
    assert!(robot_status.contains("planner heartbeat (plan/alive)"), "{robot_status}");
    for (status, remote) in [(&offboard_status, "cea/snapshot"), (&robot_status, "cea/commands")] {
        assert!(status.contains("link: the other host is connected"), "{status}");
        let line = status
            .lines()
            .find(|l| l.trim_start().starts_with(&format!("{remote} ")))
            .unwrap_or_else(|| panic!("no {remote} line:\n{status}"));
        assert!(line.contains(" bridged ") && line.contains("newest from the other host"), "{line}");
    }

    robot.wait_idle(hosts, spoac, group);
    for host in [&offboard, &robot] {
        host.down(hosts, spoac, group);
    }
    // No OAC lost or run twice across the outage.
    test.finish();
}
