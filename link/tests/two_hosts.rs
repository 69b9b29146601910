//! Two real hosts on one machine: the robot's half of a group (LTM, sim,
//! executive, link: launch/robot.toml) in one network namespace, the planner's
//! half (LTM replica, link, planner: launch/offboard.toml) in another, joined by
//! a veth pair. Each "host" has its own mount namespace with its own `/dev/shm`
//! and `/tmp/iceoryx2`, so the only way between them is the link's TCP
//! connection. The make-drink task must reach its goal in the simulated world.
//!
//! Needs root (network namespaces): CI runs as root. Elsewhere the test says it
//! skipped and why. Every wait fails the test after a hang guard; nothing here
//! asserts how fast anything is.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::mpsc::{Receiver, RecvTimeoutError, channel};
use std::time::{Duration, Instant};

use spoac_link::netns::{self, Host, Hosts};

/// The robot's address the shipped offboard launch file has, to be replaced.
const SHIPPED_ROBOT_ADDRESS: &str = "192.168.1.20";
/// How long a group may take to say it is up.
const UP_GUARD: Duration = Duration::from_secs(120);
/// How long the task may take end to end (debug build, 2-core machine).
const TASK_GUARD_S: u64 = 400;

/// `spoac` and `spoac-link`, built side by side in the target directory.
fn binaries() -> (PathBuf, PathBuf) {
    let link = PathBuf::from(env!("CARGO_BIN_EXE_spoac-link"));
    let spoac = link.with_file_name("spoac");
    assert!(
        spoac.is_file(),
        "{} is missing: the two-host test runs the whole group; build it with `cargo build` \
         (or run `cargo test --workspace`, which builds both)",
        spoac.display()
    );
    (spoac, link)
}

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
        let (sender, lines) = channel();
        for pipe in [
            Box::new(child.stdout.take().unwrap()) as Box<dyn std::io::Read + Send>,
            Box::new(child.stderr.take().unwrap()),
        ] {
            let sender = sender.clone();
            std::thread::spawn(move || {
                for line in BufReader::new(pipe).lines().map_while(Result::ok) {
                    if sender.send(line).is_err() {
                        break;
                    }
                }
            });
        }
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
}

/// The shipped launch file `name` for group `group`, with the robot at
/// [`netns::ROBOT_ADDRESS`], written into `dir`.
fn launch_file(dir: &Path, name: &str, group: &str) -> PathBuf {
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("../launch").join(name);
    let text = std::fs::read_to_string(&shipped).unwrap_or_else(|e| panic!("{}: {e}", shipped.display()));
    assert!(text.contains("name = \"armar\""), "{name} names its group armar");
    let mut text = text.replace("name = \"armar\"", &format!("name = \"{group}\""));
    if name == "offboard.toml" {
        assert!(text.contains(SHIPPED_ROBOT_ADDRESS), "offboard.toml connects to {SHIPPED_ROBOT_ADDRESS}");
        text = text.replace(SHIPPED_ROBOT_ADDRESS, netns::ROBOT_ADDRESS);
    }
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

fn text(output: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&output.stdout), String::from_utf8_lossy(&output.stderr))
}

#[test]
fn make_drink_reaches_its_goal_with_the_planner_on_another_host() {
    let (spoac, _link) = binaries();
    let hosts = match Hosts::make(&format!("{}", std::process::id() % 100_000)) {
        Ok(hosts) => hosts,
        Err(why) => {
            eprintln!("SKIPPED: the two-host test needs network namespaces (run it as root): {why}");
            return;
        }
    };
    let dir = std::env::temp_dir().join(format!("spoac-two-hosts-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let group = format!("th{}", std::process::id());
    let (robot_runs, offboard_runs) = (dir.join("robot"), dir.join("offboard"));

    let robot = Group::up(&hosts, Host::Robot, &spoac, &launch_file(&dir, "robot.toml", &group), &robot_runs);
    let offboard =
        Group::up(&hosts, Host::Offboard, &spoac, &launch_file(&dir, "offboard.toml", &group), &offboard_runs);

    // The planner's host has no sim, no executive; the robot's no planner.
    let status = text(&robot.spoac(&hosts, &spoac, &["status", "--group", &group], &robot_runs));
    assert!(status.contains("planner: no answer on plan/info"), "request-response stays on its host:\n{status}");

    let goal = robot.spoac(
        &hosts,
        &spoac,
        &[
            "goal",
            "--group",
            &group,
            "--cup",
            "cup1",
            "--juice",
            "applejuice",
            "--wait",
            "--timeout-s",
            &TASK_GUARD_S.to_string(),
        ],
        &robot_runs,
    );
    let said = text(&goal);
    let offboard_status = text(&offboard.spoac(&hosts, &spoac, &["status", "--group", &group], &offboard_runs));
    assert!(
        goal.status.success() && said.contains("achieved in the simulated world"),
        "the goal, from the robot's host:\n{said}\nthe planner's host:\n{offboard_status}"
    );
    assert!(offboard_status.contains("planner: goal-reached"), "{offboard_status}");

    // Each host's status says what its link carries, and what came from the other.
    let robot_status = text(&robot.spoac(&hosts, &spoac, &["status", "--group", &group], &robot_runs));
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
    let _ = std::fs::remove_dir_all(&dir);
}
