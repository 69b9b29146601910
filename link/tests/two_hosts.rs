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

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::time::{Duration, Instant};

use serde_json::Value as Json;
use spoac_ipc_schema::{CeaCommand, CeaEvent, CeaEventKind, services};
use spoac_link::netns::{self, Host, Hosts};
use spoac_record::Recording;
use spoac_soak::ledger::Ledger;

/// The robot's address the shipped offboard launch file has, to be replaced.
const SHIPPED_ROBOT_ADDRESS: &str = "192.168.1.20";
/// How long a group may take to say it is up.
const UP_GUARD: Duration = Duration::from_secs(120);
/// How long the task may take end to end (debug build, 2-core machine).
const TASK_GUARD_S: u64 = 400;
/// How long the link is down mid-task.
const OUTAGE: Duration = Duration::from_secs(5);

fn run(command: &mut Command) -> Output {
    command.output().unwrap_or_else(|e| panic!("{command:?}: {e}"))
}

/// One host's supervisor (`spoac up FILE`) with its own `/dev/shm` and
/// `/tmp/iceoryx2`, and its output lines.
struct Group {
    /// `spoac up` in the foreground: the supervisor (reaped when the hosts go).
    _supervisor: Child,
    lines: Receiver<String>,
    seen: Vec<String>,
    host: Host,
}

impl Group {
    fn up(hosts: &Hosts, host: Host, spoac: &Path, launch: &Path, run_dir: &Path) -> Group {
        let mut child = hosts
            .command(host, spoac)
            .arg("up")
            .arg(launch)
            .env("SPOAC_RUN_DIR", run_dir)
            .env_remove("SPOAC_LIBRARY")
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("spawn `nsenter … spoac up`");
        let lines = common::lines(&mut child);
        let mut group = Group { _supervisor: child, lines, seen: Vec::new(), host };
        group.wait_for("ready: `spoac goal", UP_GUARD, &format!("{host:?}"));
        group
    }

    fn wait_for(&mut self, needle: &str, guard: Duration, what: &str) {
        let deadline = Instant::now() + guard;
        while Instant::now() < deadline {
            match self.lines.recv_timeout(Duration::from_millis(200)) {
                Ok(line) => {
                    let found = line.contains(needle);
                    self.seen.push(line);
                    if found {
                        return;
                    }
                }
                Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => break,
            }
        }
        panic!("{what}: no line with {needle:?} within {guard:?}; it said:\n{}", self.seen.join("\n"))
    }

    /// `spoac ARGS` on this group's host.
    fn spoac(&self, hosts: &Hosts, spoac: &Path, args: &[&str], run_dir: &Path) -> Output {
        run(hosts.command(self.host, spoac).args(args).env("SPOAC_RUN_DIR", run_dir))
    }

    /// `spoac status --format json` on this group's host.
    fn status(&self, hosts: &Hosts, spoac: &Path, group: &str, run_dir: &Path) -> Json {
        let args = ["status", "--group", group, "--format", "json", "--timeout-s", "0.5"];
        let output = self.spoac(hosts, spoac, &args, run_dir);
        serde_json::from_slice(&output.stdout).unwrap_or_else(|e| panic!("spoac status: {e}:\n{}", text(&output)))
    }
}

/// The shipped launch file `name` for group `group`, with the robot at
/// [`netns::ROBOT_ADDRESS`], written into `dir`.
fn launch_file(dir: &Path, name: &str, group: &str, recording: Option<&Path>) -> PathBuf {
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("../launch").join(name);
    let text = std::fs::read_to_string(&shipped).unwrap_or_else(|e| panic!("{}: {e}", shipped.display()));
    assert!(text.contains("name = \"armar\""), "{name} names its group armar");
    let mut text = text.replace("name = \"armar\"", &format!("name = \"{group}\""));
    if name == "offboard.toml" {
        assert!(text.contains(SHIPPED_ROBOT_ADDRESS), "offboard.toml connects to {SHIPPED_ROBOT_ADDRESS}");
        text = text.replace(SHIPPED_ROBOT_ADDRESS, netns::ROBOT_ADDRESS);
    }
    if let Some(recording) = recording {
        text.push_str(&format!(
            "\n[[process]]\nname = \"record\"\nrole = \"record\"\nargs = [\"--output\", {:?}]\nready = \"record ready\"\n",
            recording.display().to_string()
        ));
    }
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

fn text(output: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&output.stdout), String::from_utf8_lossy(&output.stderr))
}

/// The ledger over the robot's recording: every OAC the executive started,
/// started once and ended once; no event missing. With `run_one_twice`, the
/// first `actionStarted` is fed twice (the positive control: an OAC run twice
/// must break the books).
fn ledger_of(recording: &Recording, run_one_twice: bool) -> Ledger {
    let mut twice = run_one_twice;
    let mut ledger = Ledger::new();
    // The recorder started before the goal, with the executive idle.
    ledger.open_books();
    let first = recording.messages.first().map_or(0, |m| m.log_ns);
    let mut last = Duration::ZERO;
    for (index, message) in recording.messages.iter().enumerate() {
        last = Duration::from_nanos(message.log_ns.saturating_sub(first));
        if message.topic == services::CEA_EVENTS.path {
            let event = recording.decode::<CeaEvent>(index).unwrap();
            ledger.event(&event);
            if twice && event.kind == CeaEventKind::ActionStarted {
                twice = false;
                ledger.event(&CeaEvent { sequence: event.sequence, ..*event });
            }
        } else if message.topic == services::CEA_COMMANDS.path {
            ledger.command(&recording.decode::<CeaCommand>(index).unwrap(), last);
        }
    }
    ledger.expire_commands(last + spoac_soak::ledger::COMMAND_ACK_TIMEOUT * 2, |_| false);
    ledger.close_all("the end of the recording");
    ledger
}

fn log_of(run_dir: &Path, group: &str, process: &str) -> String {
    let path = run_dir.join(group).join("logs").join(format!("{process}.log"));
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn make_drink_reaches_its_goal_across_two_hosts_through_a_link_outage() {
    let (_link, spoac) = common::binaries();
    let Some(hosts) = common::hosts(&format!("{}", std::process::id() % 100_000), "the two-host test") else {
        return;
    };
    let dir = std::env::temp_dir().join(format!("spoac-two-hosts-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let group = format!("th{}", std::process::id());
    let (robot_runs, offboard_runs) = (dir.join("robot"), dir.join("offboard"));
    let recording = dir.join("robot.mcap");

    let robot_launch = launch_file(&dir, "robot.toml", &group, Some(&recording));
    let robot = Group::up(&hosts, Host::Robot, &spoac, &robot_launch, &robot_runs);
    let offboard =
        Group::up(&hosts, Host::Offboard, &spoac, &launch_file(&dir, "offboard.toml", &group, None), &offboard_runs);

    // The planner's host has no sim, no executive; the robot's no planner.
    let status = text(&robot.spoac(&hosts, &spoac, &["status", "--group", &group], &robot_runs));
    assert!(status.contains("planner: no answer on plan/info"), "request-response stays on its host:\n{status}");

    let timeout = TASK_GUARD_S.to_string();
    let goal_args =
        ["goal", "--group", &group, "--cup", "cup1", "--juice", "applejuice", "--wait", "--timeout-s", &timeout];
    let goal = hosts
        .command(Host::Robot, &spoac)
        .args(goal_args)
        .env("SPOAC_RUN_DIR", &robot_runs)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn spoac goal");

    // Mid-task: the robot runs an OAC the remote planner sent.
    let deadline = Instant::now() + Duration::from_secs(TASK_GUARD_S);
    let running = loop {
        let status = robot.status(&hosts, &spoac, &group, &robot_runs);
        let action = status["executive"]["current_action"].as_str().unwrap_or_default();
        // The planner's OAC (an id below the executive's own), not the robot's exploring.
        let planners =
            action.rsplit_once('#').and_then(|(_, id)| id.parse::<u64>().ok()).is_some_and(|id| id < 1 << 62);
        if planners {
            break (action.to_owned(), status["executive"]["tick"].as_u64().unwrap());
        }
        assert!(Instant::now() < deadline, "the robot never ran an OAC:\n{status:#}");
        std::thread::sleep(Duration::from_millis(200));
    };
    hosts.set_link(Host::Robot, false).expect("take the link down");
    let down = Instant::now();
    // The executive goes on without the link.
    std::thread::sleep(Duration::from_secs(1));
    let during = robot.status(&hosts, &spoac, &group, &robot_runs);
    std::thread::sleep(OUTAGE.saturating_sub(down.elapsed()));
    hosts.set_link(Host::Robot, true).expect("bring the link up");
    let tick_during = during["executive"]["tick"].as_u64().expect("the executive answers during the outage");
    assert!(tick_during > running.1, "the executive's loop went on while the link was down: {during:#}");

    let goal = goal.wait_with_output().expect("spoac goal");
    let said = text(&goal);
    let offboard_status = text(&offboard.spoac(&hosts, &spoac, &["status", "--group", &group], &offboard_runs));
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
    let heartbeat = &offboard.status(&hosts, &spoac, &group, &offboard_runs)["planner_heartbeat"];
    assert!(heartbeat["stale_spells"].as_u64() >= Some(1), "the planner saw its snapshots go stale: {heartbeat:#}");
    assert_eq!(heartbeat["snapshots_stale"], false, "and come again: {heartbeat:#}");
    let planner_log = log_of(&offboard_runs, &group, "planner");
    let executive_log = log_of(&robot_runs, &group, "executive");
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
    let robot_status = text(&robot.spoac(&hosts, &spoac, &["status", "--group", &group], &robot_runs));
    assert!(robot_status.contains("planner heartbeat (plan/alive)"), "{robot_status}");
    for (status, remote) in [(&offboard_status, "cea/snapshot"), (&robot_status, "cea/commands")] {
        assert!(status.contains("link: the other host is connected"), "{status}");
        let line = status
            .lines()
            .find(|l| l.trim_start().starts_with(&format!("{remote} ")))
            .unwrap_or_else(|| panic!("no {remote} line:\n{status}"));
        assert!(line.contains(" bridged ") && line.contains("newest from the other host"), "{line}");
    }

    for (host, runs) in [(&offboard, &offboard_runs), (&robot, &robot_runs)] {
        let down = host.spoac(&hosts, &spoac, &["down", "--group", &group], runs);
        assert!(down.status.success(), "spoac down:\n{}", text(&down));
    }
    drop(hosts);

    // No OAC lost or run twice across the outage.
    let recording = Recording::open(&recording).unwrap_or_else(|e| panic!("{}: {e}", recording.display()));
    let ledger = ledger_of(&recording, false);
    eprintln!("the OAC ledger over the robot's recording: {:?}", ledger.counts);
    assert!(ledger.counts.started >= 3, "the task ran its OACs: {:?}", ledger.counts);
    assert_eq!(ledger.counts.breaks(), 0, "{:?}\n{}", ledger.counts, ledger.details.join("\n"));
    assert_eq!(ledger.counts.event_gap, 0, "no executive event went missing: {:?}", ledger.counts);
    assert!(ledger.counts.began_before_books <= 1, "only what ran as the recorder started: {:?}", ledger.counts);
    let tampered = ledger_of(&recording, true);
    assert_eq!(tampered.counts.duplicate_starts, 1, "the ledger sees an OAC started twice: {:?}", tampered.counts);
    let _ = std::fs::remove_dir_all(&dir);
}
