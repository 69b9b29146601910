//! The executive's loop in its real process: zero heap allocations in the loop
//! thread over hundreds of ticks while commands, events and snapshots flow and
//! while peer processes join and leave (a monitor-like reader, a commander).
//! The executive counts its loop thread's allocations with the counting global
//! allocator and reports them in `--json`.

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use spoac_ipc_schema::{
    CeaCommand, CeaCommandKind, CeaInfoQuery, CeaInfoRequest, CeaInfoResponse, OacInstance, PlannerEvent,
    PlannerEventKind, Role, Text, TopicSubscriber, Transport, services, wait_response,
};

struct Killed(Child);

impl Drop for Killed {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn spawn(args: &[&str], ready: &str) -> Killed {
    let mut child = Command::new(env!("CARGO_BIN_EXE_spoac"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("spawn spoac");
    let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
    loop {
        let line = lines.next().expect("child exited before it was ready").unwrap();
        if line.contains(ready) {
            break;
        }
    }
    // Keep draining its stdout so it never blocks on a full pipe.
    std::thread::spawn(move || for _ in lines {});
    Killed(child)
}

#[test]
fn the_loop_allocates_nothing_while_peers_join_leave_and_commands_flow() {
    let group = format!("t-loop-{}", std::process::id());
    let _ltm = spawn(&["ltm", "--group", &group], "ltm ready");
    let _sim = spawn(&["sim", "--group", &group], "sim ready");
    let ticks: u64 = 600;
    let executive = Command::new(env!("CARGO_BIN_EXE_spoac"))
        .args(["executive", "--group", &group, "--ticks", &ticks.to_string(), "--json"])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("spawn the executive");
    let executive = Killed(executive);

    // Peers come and go while the loop runs: each opens its own node, follows the
    // snapshots and events, sends commands, asks cea/info, and leaves.
    let started = Instant::now();
    let mut infos = 0;
    let mut id = 1;
    while started.elapsed() < Duration::from_secs(12) {
        let peer = Transport::open(&group, Role::Monitor).unwrap();
        let snapshots = peer.subscriber(&services::CEA_SNAPSHOT).unwrap();
        let events = peer.subscriber(&services::CEA_EVENTS).unwrap();
        let commands = peer.publisher(&services::CEA_COMMANDS).unwrap();
        let info = peer.client(&services::CEA_INFO).unwrap();
        for _ in 0..3 {
            id += 1;
            let look = OacInstance::new(id, "look-around", &[]).unwrap();
            commands.publish(CeaCommand::with_action(id, CeaCommandKind::StartAction, look)).unwrap();
        }
        commands.publish(CeaCommand::simple(id, CeaCommandKind::Pause)).unwrap();
        commands.publish(CeaCommand::simple(id + 1, CeaCommandKind::Unpause)).unwrap();
        if let Ok(pending) = info.request(CeaInfoRequest { query: CeaInfoQuery::All })
            && let Ok(Some(_)) = wait_response(&pending, Duration::from_secs(2))
        {
            infos += 1;
        }
        std::thread::sleep(Duration::from_millis(400));
        while let Ok(Some(_)) = snapshots.receive() {}
        while let Ok(Some(_)) = events.receive() {}
        drop((snapshots, events, commands, info, peer));
        std::thread::sleep(Duration::from_millis(200));
    }
    assert!(infos > 0, "cea/info never answered");

    let stats = finished(executive, ticks);
    assert_eq!(stats["loop_allocations"], 0, "the loop thread allocated: {stats:#}");
    assert_eq!(stats["loop_frees"], 0, "the loop thread freed: {stats:#}");
}

/// `cea/state` samples until one satisfies `wanted` (returned), within a guard.
fn state_until(
    states: &TopicSubscriber<CeaInfoResponse>,
    what: &str,
    wanted: impl Fn(&CeaInfoResponse) -> bool,
) -> CeaInfoResponse {
    let deadline = Instant::now() + Duration::from_secs(20);
    while Instant::now() < deadline {
        while let Ok(Some(state)) = states.receive() {
            if wanted(&state) {
                return *state;
            }
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    panic!("no cea/state sample {what}")
}

/// What a planner on another host takes the goal up from: the executive says on
/// `cea/state` what `cea/info` would answer, when the goal or the OACs change,
/// and once a second while nothing does (not every tick).
#[test]
fn the_executive_says_its_state_on_cea_state_when_it_changes_and_each_second() {
    let group = format!("t-state-{}", std::process::id());
    let _ltm = spawn(&["ltm", "--group", &group], "ltm ready");
    let _sim = spawn(&["sim", "--group", &group], "sim ready");
    let peer = Transport::open(&group, Role::Monitor).unwrap();
    let states = peer.subscriber(&services::CEA_STATE).unwrap();
    let _executive = spawn(&["executive", "--group", &group], "executive ready");

    // Idle, nothing changes: about one a second.
    let first = state_until(&states, "at start", |_| true);
    assert!(!first.goal_active && first.current.instance_id == 0, "{first:?}");
    // (Read every 10 ms: the subscriber keeps only the newest two.)
    let quiet_since = Instant::now();
    let mut quiet = 0;
    while quiet_since.elapsed() < Duration::from_secs(3) {
        while let Ok(Some(_)) = states.receive() {
            quiet += 1;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    assert!((2..=6).contains(&quiet), "{quiet} samples in 3 s (90 ticks) with nothing changing");

    // A planner's goal, then an OAC: each is said when it comes, well before
    // the next of the once-a-second samples (30 ticks after the one before).
    let before = state_until(&states, "once a second", |_| true);
    let goal = "K(objLocation(cup1, Sideboard))";
    let events = peer.publisher(&services::PLAN_EVENTS).unwrap();
    events
        .publish(PlannerEvent {
            sequence: 1,
            timestamp_ns: 0,
            kind: PlannerEventKind::GoalSet,
            step_index: 0,
            plan_length: 0,
            replans: 0,
            search_ns: 0,
            action: OacInstance::NONE,
            text: Text::new(goal).unwrap(),
        })
        .unwrap();
    let set = state_until(&states, "with the goal", |s| s.goal_active);
    assert_eq!(set.goal.as_str(), goal);
    assert!(
        set.tick < before.tick + 15,
        "the goal was said at tick {}, the sample before at {}",
        set.tick,
        before.tick
    );
    let commands = peer.publisher(&services::CEA_COMMANDS).unwrap();
    let look = OacInstance::new(7, "look-around", &[]).unwrap();
    commands.publish(CeaCommand::with_action(1, CeaCommandKind::StartAction, look)).unwrap();
    let running = state_until(&states, "with the OAC", |s| {
        s.current.instance_id == 7 || s.queue().iter().any(|o| o.instance_id == 7)
    });
    assert!(running.goal_active && running.goal.as_str() == goal, "the goal stays with it: {running:?}");
}

/// The positive control of the audit: the loop, told to allocate and free one
/// box at tick 100 (a hidden, test-only flag), reports exactly one of each.
#[test]
fn the_audit_counts_a_single_allocation_and_free_in_the_loop() {
    let group = format!("t-loop-alloc-{}", std::process::id());
    let _ltm = spawn(&["ltm", "--group", &group], "ltm ready");
    let _sim = spawn(&["sim", "--group", &group], "sim ready");
    let ticks = 150;
    let executive = Command::new(env!("CARGO_BIN_EXE_spoac"))
        .args([
            "executive",
            "--group",
            &group,
            "--ticks",
            &ticks.to_string(),
            "--json",
            "--test-allocate-at-tick",
            "100",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("spawn the executive");
    let stats = finished(Killed(executive), ticks);
    assert_eq!(stats["loop_allocations"], 1, "{stats:#}");
    assert_eq!(stats["loop_frees"], 1, "{stats:#}");
}

/// The snapshot goes to shared memory with one copy: the loop writes each one
/// straight into a sample the I/O thread loaned (`snapshots_in_place`), none
/// into a buffer for the I/O thread to copy, and a reader gets every one
/// whole. The copying baseline (`--snapshot-copy`, for the benchmark) is the
/// control: the same run counts every snapshot as copied.
#[test]
fn the_loop_writes_each_snapshot_once_into_shared_memory() {
    for (copy, label) in [(false, "in-place"), (true, "copy")] {
        let group = format!("t-loop-snap-{label}-{}", std::process::id());
        let _ltm = spawn(&["ltm", "--group", &group], "ltm ready");
        let _sim = spawn(&["sim", "--group", &group], "sim ready");
        let reader = Transport::open(&group, Role::Monitor).unwrap();
        let snapshots = reader.subscriber(&services::CEA_SNAPSHOT).unwrap();
        let ticks: u64 = 200;
        let mut args = vec!["executive", "--group", &group, "--ticks", "200", "--json"];
        if copy {
            args.push("--snapshot-copy");
        }
        let executive = Killed(
            Command::new(env!("CARGO_BIN_EXE_spoac"))
                .args(&args)
                .stdout(Stdio::piped())
                .stderr(Stdio::null())
                .spawn()
                .expect("spawn the executive"),
        );
        let mut sequences = Vec::new();
        let started = Instant::now();
        while started.elapsed() < Duration::from_secs(60) && sequences.last().is_none_or(|&s| s < ticks) {
            let _ = snapshots.wait(Duration::from_millis(100));
            while let Ok(Some(sample)) = snapshots.receive() {
                let snapshot = sample.payload();
                assert!(
                    snapshot.object(spoac_ipc_schema::keys::ids::SELF).is_some(),
                    "{label}: snapshot {} has no robot in it",
                    snapshot.sequence
                );
                sequences.push(snapshot.sequence);
            }
        }
        let stats = finished(executive, ticks);
        let counters = &stats["counters"];
        let (in_place, copied) = if copy { (0, ticks) } else { (ticks, 0) };
        assert_eq!(counters["snapshots_in_place"], in_place, "{label}: {stats:#}");
        assert_eq!(counters["snapshots_copied"], copied, "{label}: {stats:#}");
        assert_eq!(counters["snapshots_skipped"], 0, "{label}: {stats:#}");
        assert_eq!(stats["loop_allocations"], 0, "{label}: {stats:#}");
        assert!(sequences.windows(2).all(|w| w[0] < w[1]), "{label}: out of order: {sequences:?}");
        assert_eq!(sequences.last(), Some(&ticks), "{label}: the reader missed the last snapshots");
        assert!(sequences.len() as u64 > ticks * 9 / 10, "{label}: the reader got only {} snapshots", sequences.len());
    }
}

/// Waits for an executive started with `--ticks ticks --json` to finish; its statistics.
fn finished(mut executive: Killed, ticks: u64) -> serde_json::Value {
    let deadline = Instant::now() + Duration::from_secs(60);
    let status = loop {
        if let Some(status) = executive.0.try_wait().unwrap() {
            break status;
        }
        assert!(Instant::now() < deadline, "the executive did not finish its {ticks} ticks");
        std::thread::sleep(Duration::from_millis(50));
    };
    assert!(status.success(), "executive failed: {status}");
    let mut stdout = String::new();
    std::io::Read::read_to_string(executive.0.stdout.as_mut().unwrap(), &mut stdout).unwrap();
    let line = stdout.lines().rev().find(|l| l.starts_with('{')).expect("JSON statistics");
    let stats: serde_json::Value = serde_json::from_str(line).unwrap();
    assert_eq!(stats["ticks"], ticks);
    assert_eq!(
        stats["allocation_audit"], true,
        "the counting allocator must be installed for the count to mean anything"
    );
    stats
}
