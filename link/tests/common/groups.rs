//! What the two-host tests share: one host's group under `spoac up`, the
//! shipped launch files adapted to the test's namespaces, the OAC ledger over
//! the robot's recording, and waiting for the remote planner's first OAC.

use std::path::{Path, PathBuf};
use std::process::{Child, Output, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value as Json;
use spoac_ipc_schema::{CeaCommand, CeaEvent, CeaEventKind, services};
use spoac_link::netns::{Host, Hosts};
pub use spoac_link::split::text;
use spoac_link::split::{self, HostGroup};
use spoac_record::Recording;
use spoac_soak::ledger::Ledger;

use crate::common;

/// How long a group may take to say it is up.
pub const UP_GUARD: Duration = Duration::from_secs(120);
/// How long the task may take end to end (debug build, 2-core machine).
pub const TASK_GUARD_S: u64 = 400;

/// What a two-host test starts from: the `spoac` binary, the two hosts, a
/// temporary directory of its own (a recording of the robot's half goes to
/// `recording`) and a group name of its own.
pub struct TwoHosts {
    pub hosts: Hosts,
    pub spoac: PathBuf,
    pub dir: PathBuf,
    pub group: String,
    pub recording: PathBuf,
}

impl TwoHosts {
    /// `None` (the test `what` says it skipped, and why) where network
    /// namespaces cannot be made; `tag` names its directory and group.
    pub fn make(tag: &str, what: &str) -> Option<TwoHosts> {
        let (_link, spoac) = common::binaries();
        let hosts = common::hosts(&format!("{}", std::process::id() % 100_000), what)?;
        let dir = std::env::temp_dir().join(format!("spoac-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let group = format!("{}{}", &tag[..2], std::process::id());
        let recording = dir.join("robot.mcap");
        Some(TwoHosts { hosts, spoac, dir, group, recording })
    }

    /// Both hosts gone, the robot's recording read: no OAC lost, started
    /// twice or ended twice, and no executive event missing. The positive
    /// control too: the same recording with one `actionStarted` fed twice
    /// must show one duplicate start.
    pub fn finish(self) {
        let TwoHosts { hosts, dir, recording, .. } = self;
        drop(hosts);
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
}

/// One host's supervisor (`spoac up FILE`) with its own `/dev/shm` and
/// `/tmp/iceoryx2`, and its output lines.
pub struct Group(HostGroup);

impl Group {
    pub fn up(hosts: &Hosts, host: Host, spoac: &Path, launch: &Path, run_dir: &Path) -> Group {
        Group(HostGroup::up(hosts, host, spoac, launch, run_dir, UP_GUARD).unwrap_or_else(|e| panic!("{e}")))
    }

    /// `spoac ARGS` on this group's host.
    pub fn spoac(&self, hosts: &Hosts, spoac: &Path, args: &[&str]) -> Output {
        self.0.spoac(hosts, spoac, args).unwrap_or_else(|e| panic!("{e}"))
    }

    /// `spoac status --format json` on this group's host.
    pub fn status(&self, hosts: &Hosts, spoac: &Path, group: &str) -> Json {
        let args = ["status", "--group", group, "--format", "json", "--timeout-s", "0.5"];
        let output = self.spoac(hosts, spoac, &args);
        serde_json::from_slice(&output.stdout).unwrap_or_else(|e| panic!("spoac status: {e}:\n{}", text(&output)))
    }

    /// Waits (at most 30 s) until the executive of this group's host runs no
    /// OAC: the task's goal may be reported while the sweep the executive
    /// starts on arriving somewhere still runs, and a group taken down then
    /// would leave that OAC without an end in the recording.
    pub fn wait_idle(&self, hosts: &Hosts, spoac: &Path, group: &str) {
        let deadline = std::time::Instant::now() + std::time::Duration::from_secs(30);
        loop {
            let status = self.status(hosts, spoac, group);
            let running = status["executive"]["current_action"].as_str().unwrap_or_default().to_owned();
            if running.is_empty() || std::time::Instant::now() > deadline {
                assert!(running.is_empty(), "the executive still runs {running} after 30 s: {status:#}");
                return;
            }
            std::thread::sleep(std::time::Duration::from_millis(200));
        }
    }

    /// `spoac down --group group`, which must succeed.
    pub fn down(&self, hosts: &Hosts, spoac: &Path, group: &str) {
        self.0.down(hosts, spoac, group).unwrap_or_else(|e| panic!("{e}"));
    }
}

/// The shipped launch file `name` for group `group`, with the robot at
/// [`netns::ROBOT_ADDRESS`](spoac_link::netns::ROBOT_ADDRESS) and a recorder
/// writing `recording` if given, written into `dir`.
pub fn launch_file(dir: &Path, name: &str, group: &str, recording: Option<&Path>) -> PathBuf {
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("../launch");
    let recorder = recording.map(|recording| {
        format!(
            "\n[[process]]\nname = \"record\"\nrole = \"record\"\nargs = [\"--output\", {:?}]\nready = \"record ready\"\n",
            recording.display().to_string()
        )
    });
    let path = split::launch_file(&shipped, dir, name, group, &recorder.unwrap_or_default());
    path.unwrap_or_else(|e| panic!("{e}"))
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

pub fn log_of(run_dir: &Path, group: &str, process: &str) -> String {
    let path = run_dir.join(group).join("logs").join(format!("{process}.log"));
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Whether `action` (`name(args)#id`, as `spoac status` gives it) is one the
/// planner sent: its id is below the executive's own.
pub fn sent_by_the_planner(action: &str) -> Option<u64> {
    action.rsplit_once('#').and_then(|(_, id)| id.parse::<u64>().ok()).filter(|id| *id < 1 << 62)
}

/// Waits until the robot runs an OAC the planner sent whose id is above
/// `after`: its name and id, and the executive's tick then.
pub fn planner_oac_running(robot: &Group, hosts: &Hosts, spoac: &Path, group: &str, after: u64) -> (String, u64, u64) {
    let deadline = Instant::now() + Duration::from_secs(TASK_GUARD_S);
    loop {
        let status = robot.status(hosts, spoac, group);
        let action = status["executive"]["current_action"].as_str().unwrap_or_default();
        if let Some(id) = sent_by_the_planner(action).filter(|id| *id > after) {
            return (action.to_owned(), id, status["executive"]["tick"].as_u64().unwrap());
        }
        assert!(Instant::now() < deadline, "the robot never ran an OAC of the planner's after #{after}:\n{status:#}");
        std::thread::sleep(Duration::from_millis(200));
    }
}

/// `spoac goal … --wait` for make-drink on the robot's host, running.
pub fn make_drink_goal(hosts: &Hosts, spoac: &Path, group: &str, runs: &Path) -> Child {
    let timeout = TASK_GUARD_S.to_string();
    let goal_args =
        ["goal", "--group", group, "--cup", "cup1", "--juice", "applejuice", "--wait", "--timeout-s", &timeout];
    hosts
        .command(Host::Robot, spoac)
        .args(goal_args)
        .env("SPOAC_RUN_DIR", runs)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn spoac goal")
}
