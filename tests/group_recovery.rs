//! Recovery with real processes under `spoac up`: a peer is killed with SIGKILL
//! mid-task, the supervisor restarts it, and the group carries on.
//!
//! * planner and LTM killed during the make-drink task (on virtual time: they
//!   are the loop's peers, and die the same on either clock) → both restarted,
//!   running actions keep going, the task completes in the simulated world;
//! * on the wall clock, because these are the real loop's crashes: sim killed →
//!   the running action fails with SensorsLost (or had just finished) and every
//!   motor command while the sim is down holds the robot; executive killed →
//!   restarted, allocation-free, and no stale resource blocks its ports;
//! * through all of it the executive's loop keeps running and allocates nothing;
//!   its missed deadlines (`cea/stats`) are printed, not asserted — timing on a
//!   non-real-time kernel is for `spoac bench loop` and `spoac soak` to report.
//!
//! * on virtual time (`launch/virtual.toml`) the planner is killed mid-task: the
//!   sim's clock goes on without it for its backoff of robot time, then the
//!   supervisor holds the clock until the restarted planner is ready (so it is
//!   away for its backoff of robot time, however long its start takes on this
//!   machine), it rejoins the clock's barrier and the task completes; then the
//!   sim is killed, and its restart takes virtual time up where it was.
//!
//! The test watches the group through its own iceoryx2 node (events, statistics,
//! motor commands) and kills by pid, so the supervisor learns of each death the
//! way it would of a crash.

mod group_support;

use std::sync::Mutex;
use std::time::{Duration, Instant};

/// One group at a time: two groups of four processes on a 2-core machine make
/// the executive miss deadlines that no peer's death caused.
static ONE_GROUP: Mutex<()> = Mutex::new(());

use group_support::{GroupGuard, ipc_files_of_group, process, run, run_base, status_json, unique_group, wait_status};
use spoac_ipc_schema::{
    ActionOutcome, CeaEvent, CeaEventKind, ClockHold, ClockTick, FailureReason, LoopStats, MotorCommand, PlannerEvent,
    PlannerEventKind, Role, StmSnapshot, TopicSubscriber, Transport, services,
};

/// Watches a group: everything it publishes, kept in arrival order.
struct Observer {
    _transport: Transport,
    cea_events: TopicSubscriber<CeaEvent>,
    plan_events: TopicSubscriber<PlannerEvent>,
    stats: TopicSubscriber<LoopStats>,
    motor: TopicSubscriber<MotorCommand>,
    snapshots: TopicSubscriber<StmSnapshot>,
    cea: Vec<CeaEvent>,
    plan: Vec<PlannerEvent>,
    latest_stats: Option<LoopStats>,
    latest_motor: Option<MotorCommand>,
    motor_samples: u64,
    /// Every motor command with the time it was read (the observer pumps every 20 ms or sooner).
    motors: Vec<(Instant, MotorCommand)>,
    latest_snapshot_sequence: Option<u64>,
}

impl Observer {
    fn open(group: &str) -> Observer {
        let transport = Transport::open(group, Role::Bench).unwrap();
        Observer {
            cea_events: transport.subscriber(&services::CEA_EVENTS).unwrap(),
            plan_events: transport.subscriber(&services::PLAN_EVENTS).unwrap(),
            stats: transport.subscriber(&services::CEA_STATS).unwrap(),
            motor: transport.subscriber(&services::ROBOT_COMMANDS).unwrap(),
            snapshots: transport.subscriber(&services::CEA_SNAPSHOT).unwrap(),
            _transport: transport,
            cea: Vec::new(),
            plan: Vec::new(),
            latest_stats: None,
            latest_motor: None,
            motor_samples: 0,
            motors: Vec::new(),
            latest_snapshot_sequence: None,
        }
    }

    fn pump(&mut self) {
        while let Ok(Some(event)) = self.cea_events.receive() {
            self.cea.push(*event);
        }
        while let Ok(Some(event)) = self.plan_events.receive() {
            self.plan.push(*event);
        }
        if let Ok(Some(stats)) = self.stats.latest() {
            self.latest_stats = Some(*stats);
        }
        while let Ok(Some(motor)) = self.motor.receive() {
            self.latest_motor = Some(*motor);
            self.motor_samples += 1;
            self.motors.push((Instant::now(), *motor));
        }
        if let Ok(Some(snapshot)) = self.snapshots.latest() {
            self.latest_snapshot_sequence = Some(snapshot.sequence);
        }
    }

    /// Pumps until `done` holds; panics with `what` and the recent events after `timeout`.
    fn wait(&mut self, timeout: Duration, what: &str, mut done: impl FnMut(&Observer) -> bool) {
        let deadline = Instant::now() + timeout;
        loop {
            self.pump();
            if done(self) {
                return;
            }
            if Instant::now() >= deadline {
                panic!("{what}: not within {timeout:?}\n{}", self.recent());
            }
            let _ = self.cea_events.wait(Duration::from_millis(20));
        }
    }

    fn recent(&self) -> String {
        let cea: Vec<String> = self
            .cea
            .iter()
            .rev()
            .take(15)
            .rev()
            .map(|e| format!("{:?} {} {:?} {}", e.kind, e.action, e.outcome, e.reason))
            .collect();
        let plan: Vec<String> =
            self.plan.iter().rev().take(10).rev().map(|e| format!("{:?} {}", e.kind, e.text)).collect();
        format!("executive events:\n  {}\nplanner events:\n  {}", cea.join("\n  "), plan.join("\n  "))
    }

    fn started(&self) -> usize {
        self.cea.iter().filter(|e| e.kind == CeaEventKind::ActionStarted).count()
    }

    fn last_started(&self) -> CeaEvent {
        *self.cea.iter().rev().find(|e| e.kind == CeaEventKind::ActionStarted).expect("an action started")
    }

    fn ended(&self, instance_id: u64) -> Option<CeaEvent> {
        self.cea
            .iter()
            .find(|e| {
                matches!(e.kind, CeaEventKind::ActionFinished | CeaEventKind::ActionStopped)
                    && e.action.instance_id == instance_id
            })
            .copied()
    }

    /// Pumps until `to`, then asserts that every motor command read from `from`
    /// to `to` holds the base and both arms, and that there were some.
    fn assert_motors_held(&mut self, from: Instant, to: Instant, what: &str) {
        while Instant::now() < to {
            self.pump();
            std::thread::sleep(Duration::from_millis(10));
        }
        let window: Vec<&MotorCommand> =
            self.motors.iter().filter(|(at, _)| (from..=to).contains(at)).map(|(_, m)| m).collect();
        assert!(window.len() >= 5, "{what}: only {} motor commands in {:?}", window.len(), to - from);
        let hold = MotorCommand::HOLD;
        for motor in window {
            assert!(
                motor.base.mode == hold.base.mode
                    && motor.hands.iter().zip(&hold.hands).all(|(h, held)| (h.mode, h.grip) == (held.mode, held.grip)),
                "{what}: the executive moved the robot (tick {}: {motor:?})\n{}",
                motor.tick,
                self.recent()
            );
        }
    }

    /// Waits for the next `cea/stats` sample and returns it.
    fn fresh_stats(&mut self) -> LoopStats {
        let before = self.latest_stats.map_or(0, |s| s.ticks);
        self.wait(Duration::from_secs(10), "fresh loop statistics", |o| {
            o.latest_stats.is_some_and(|s| s.ticks > before)
        });
        self.latest_stats.unwrap()
    }
}

/// Missed deadlines are timing, which a loaded non-real-time CI kernel decides
/// (this VM misses a few at start-up with no peer dying): reported, not asserted.
/// The loop must have kept running through the deaths.
fn report_deadlines(what: &str, before: &LoopStats, after: &LoopStats) {
    assert!(after.ticks > before.ticks, "the executive's loop stopped ({what}): {before:?} → {after:?}");
    eprintln!(
        "{what}: missed deadlines {} → {} over {} ticks (loop allocations {})",
        before.missed_deadlines,
        after.missed_deadlines,
        after.ticks - before.ticks,
        after.loop_allocations
    );
    assert_eq!(after.loop_allocations, 0, "the loop allocated ({what})");
}

fn pid_of(group: &str, name: &str) -> u32 {
    process(&status_json(group), name)["pid"].as_u64().unwrap_or_else(|| panic!("{name} has no pid")) as u32
}

fn kill9(pid: u32) {
    // SAFETY: kill(2) on a pid the supervisor reported as its living child.
    assert_eq!(unsafe { libc::kill(pid as libc::pid_t, libc::SIGKILL) }, 0, "kill -9 {pid}");
}

fn wait_restarted(group: &str, name: &str, restarts: u64) -> serde_json::Value {
    wait_status(group, Duration::from_secs(60), &format!("{name} restarted"), |s| {
        let p = process(s, name);
        p["restarts"] == restarts && p["state"] == "running"
    })
}

/// `spoac up --detach` of the launch file `launch`.
fn up_launch(group: &str, launch: &str) {
    let up = run(&["up", launch, "--group", group, "--detach"], Duration::from_secs(120));
    assert!(up.status.success(), "spoac up --detach {launch} failed:\n{}\n{}", up.stdout, up.stderr);
}

/// `spoac up --detach` of the shipped `launch/<file>`.
fn up_file(group: &str, file: &str) {
    up_launch(group, &format!("{}/launch/{file}", env!("CARGO_MANIFEST_DIR")));
}

fn give_goal(group: &str) {
    let goal = run(&["goal", "--group", group, "--cup", "cup1", "--juice", "applejuice"], Duration::from_secs(60));
    assert!(goal.status.success(), "{}\n{}", goal.stdout, goal.stderr);
}

/// `spoac up --detach` of the shipped `launch/<file>`, but with `process`
/// restarted only after 2 s; returns the launch file written for it.
fn up_with_slow_restart(group: &str, file: &str, process: &str) -> std::path::PathBuf {
    let shipped = std::fs::read_to_string(format!("{}/launch/{file}", env!("CARGO_MANIFEST_DIR"))).unwrap();
    let ready = format!("ready = \"{process} ready\"");
    let slow = shipped.replacen(&ready, &format!("{ready}\nbackoff_s = 2.0"), 1);
    assert_ne!(slow, shipped, "the shipped launch file names the {process}'s ready line");
    let launch = std::env::temp_dir().join(format!("{group}.toml"));
    std::fs::write(&launch, slow).unwrap();
    up_launch(group, launch.to_str().unwrap());
    launch
}

/// The sim's ground truth (printed into its log when it stops), checked to have
/// cup1 and the apple juice on the Sideboard.
fn world_truth(group: &str) -> serde_json::Value {
    let sim_log = std::fs::read_to_string(run_base().join(group).join("logs/sim.log")).unwrap();
    let truth: serde_json::Value =
        serde_json::from_str(sim_log.lines().rev().find(|l| l.starts_with('{')).expect("ground truth line")).unwrap();
    assert_delivered(&truth);
    truth
}

/// cup1 and the apple juice are on the Sideboard in the ground truth `truth`.
fn assert_delivered(truth: &serde_json::Value) {
    for object in ["cup1", "applejuice"] {
        let surface =
            truth["objects"].as_array().unwrap().iter().find(|o| o["id"] == object).unwrap()["surface"].clone();
        assert_eq!(surface, "Sideboard", "{object} in the world: {truth:#}");
    }
}

/// The running sim's ground truth (over `sim/control`), checked like [`world_truth`].
fn world_truth_now(group: &str) -> serde_json::Value {
    let transport = Transport::open(group, Role::Cli).unwrap();
    let sim = spoac_roles::sim::SimControl::open(&transport).unwrap();
    let json = match sim.ask(&spoac_ipc_schema::docs::SimRequest::Truth, Duration::from_secs(10)).unwrap() {
        spoac_ipc_schema::docs::SimResponse::Truth { json, .. } => json,
        other => panic!("the sim answered a truth request with {other:?}"),
    };
    let truth: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_delivered(&truth);
    truth
}

fn down_clean(group: &str) {
    let down = run(&["down", "--group", group], Duration::from_secs(90));
    assert!(down.status.success(), "spoac down:\n{}\n{}", down.stdout, down.stderr);
    assert_eq!(ipc_files_of_group(group), Vec::<std::path::PathBuf>::new(), "stale after down");
}

#[test]
fn the_planner_and_the_ltm_die_mid_task_and_the_drink_is_still_made() {
    let _one = ONE_GROUP.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    let group = unique_group("rec-plan");
    let _guard = GroupGuard(group.clone());
    // On virtual time: the planner and the LTM are peers of the loop, not the
    // loop; their deaths are the same on either clock, and virtual time runs
    // the task in seconds. The sim and the executive die on the wall clock below.
    up_file(&group, "virtual.toml");
    let mut watch = Observer::open(&group);
    give_goal(&group);

    // Mid-plan: the second action has started.
    watch.wait(Duration::from_secs(120), "two actions started", |o| o.started() >= 2);
    let before = watch.fresh_stats();

    // The LTM dies while an action runs: the action keeps going, the LTM comes back.
    let running = watch.last_started();
    kill9(pid_of(&group, "ltm"));
    wait_restarted(&group, "ltm", 1);
    watch.wait(Duration::from_secs(120), "the action running while the LTM died ended", |o| {
        o.ended(running.action.instance_id).is_some()
    });
    let ended = watch.ended(running.action.instance_id).unwrap();
    assert_eq!(
        (ended.outcome, ended.reason),
        (ActionOutcome::Succeeded, FailureReason::None),
        "{} ended badly after the LTM died\n{}",
        running.action,
        watch.recent()
    );

    // The planner dies while the next action runs; the restarted planner takes the
    // task up from the executive's state and the group finishes it.
    let started = watch.started();
    watch.wait(Duration::from_secs(120), "another action started", |o| o.started() > started);
    let plans_before = watch.plan.len();
    kill9(pid_of(&group, "planner"));
    wait_restarted(&group, "planner", 1);
    watch.wait(Duration::from_secs(300), "the goal reached after the planner restart", |o| {
        o.plan[plans_before..].iter().any(|e| e.kind == PlannerEventKind::GoalReached)
    });

    let after = watch.fresh_stats();
    report_deadlines("planner and LTM killed", &before, &after);
    let status = status_json(&group);
    assert_eq!(process(&status, "executive")["restarts"], 0, "{status:#}");
    assert_eq!(process(&status, "sim")["restarts"], 0, "{status:#}");
    // No action may fail because the planner or the LTM died. A `sensors-lost`
    // failure says something else: the sim (never restarted here) was starved of
    // CPU for half a second, which a machine busy with builds does to it; the
    // planner replans those, and the goal check below still has to pass.
    let failed: Vec<String> = watch
        .cea
        .iter()
        .filter(|e| e.kind == CeaEventKind::ActionFinished && e.outcome == ActionOutcome::Failed)
        .filter(|e| e.reason != FailureReason::SensorsLost)
        // A configuration request in flight when the LTM dies fails with
        // ltm-timeout; the planner retries it (a transient failure) and the goal
        // check below still has to pass. Resending such a request instead is not
        // built yet (docs/virtual-time.md, Limits).
        .filter(|e| e.reason != FailureReason::LtmTimeout)
        .map(|e| format!("{} {}", e.action, e.reason))
        .collect();
    assert!(failed.is_empty(), "actions failed: {failed:?}\n{}", watch.recent());

    // The world agrees: the sim's ground truth (printed when it stops) has both
    // objects on the Sideboard and the fridge closed.
    std::thread::sleep(Duration::from_millis(300));
    drop(watch);
    down_clean(&group);
    let truth = world_truth(&group);
    assert!(truth["fridge_door_angle"].as_f64().unwrap().abs() < 0.1, "fridge open in the world: {truth:#}");
    let _ = std::fs::remove_dir_all(run_base().join(&group));
}

#[test]
fn the_sim_and_the_executive_die_and_the_group_recovers_safely() {
    let _one = ONE_GROUP.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    let group = unique_group("rec-exec");
    let _guard = GroupGuard(group.clone());
    // The shipped group, but the sim comes back only after 2 s: a restart within
    // the executive's 0.5 s sensor timeout would hide the loss this test is about.
    let launch = up_with_slow_restart(&group, "default.toml", "sim");
    let mut watch = Observer::open(&group);
    give_goal(&group);
    watch.wait(Duration::from_secs(120), "an action started", |o| o.started() >= 1);
    let before = watch.fresh_stats();

    // The sim dies mid-action: the executive fails the action with SensorsLost and
    // holds the motors; the sim comes back.
    let running = watch.last_started();
    kill9(pid_of(&group, "sim"));
    let killed_at = Instant::now();
    watch.wait(Duration::from_secs(30), "the running action ended after the sim died", |o| {
        o.ended(running.action.instance_id).is_some()
    });
    let ended = watch.ended(running.action.instance_id).unwrap();
    if ended.outcome == ActionOutcome::Succeeded {
        // It reached its end in the half second before the missing frames counted
        // as lost (a move arriving). Let the sensor timeout pass and look at what
        // the executive did meanwhile.
        let from = watch.cea.len();
        let until = Instant::now() + Duration::from_millis(1500);
        while Instant::now() < until {
            watch.pump();
            std::thread::sleep(Duration::from_millis(20));
        }
        // Whatever started on the last fresh frames failed for the lost sensors.
        let started: Vec<u64> = watch.cea[from..]
            .iter()
            .filter(|e| e.kind == CeaEventKind::ActionStarted)
            .map(|e| e.action.instance_id)
            .collect();
        for id in started {
            let end = watch.ended(id).map(|e| (e.outcome, e.reason));
            assert_eq!(end, Some((ActionOutcome::Failed, FailureReason::SensorsLost)), "{}", watch.recent());
        }
    } else {
        assert_eq!(
            (ended.outcome, ended.reason),
            (ActionOutcome::Failed, FailureReason::SensorsLost),
            "{}",
            watch.recent()
        );
    }
    // Either way, while the sim is down (it comes back 2 s after its death at the
    // earliest) the robot is held: from when the 0.5 s sensor timeout has
    // surely passed until just before the sim could be back.
    watch.assert_motors_held(
        killed_at + Duration::from_millis(900),
        killed_at + Duration::from_millis(1800),
        "the sim is down",
    );
    wait_restarted(&group, "sim", 1);
    let after_sim = watch.fresh_stats();
    report_deadlines("sim killed", &before, &after_sim);

    // The executive dies: the supervisor restarts it and the new one publishes and
    // answers (its single-publisher services were not blocked by the dead one).
    let old_pid = pid_of(&group, "executive");
    let old_sequence = watch.latest_snapshot_sequence.expect("snapshots");
    kill9(old_pid);
    let status = wait_restarted(&group, "executive", 1);
    assert_ne!(process(&status, "executive")["pid"], old_pid);
    watch.wait(Duration::from_secs(30), "snapshots from the new executive", |o| {
        o.latest_snapshot_sequence.is_some_and(|s| s < old_sequence)
    });
    let status = wait_status(&group, Duration::from_secs(30), "the new executive answers cea/info", |s| {
        s["executive"]["tick"].as_u64().is_some_and(|t| t > 0)
    });
    let new_stats = watch.fresh_stats();
    assert!(new_stats.ticks > 0, "the restarted executive's loop runs: {new_stats:?}");
    assert_eq!(new_stats.loop_allocations, 0, "the restarted executive's loop allocated: {new_stats:?}");
    eprintln!("restarted executive: {} missed deadlines in {} ticks", new_stats.missed_deadlines, new_stats.ticks);
    let log = std::fs::read_to_string(run_base().join(&group).join("logs/executive.log")).unwrap();
    let second_run = log.split("==> spoac supervisor: start #2 of executive").nth(1).unwrap_or_else(|| panic!("{log}"));
    assert!(!second_run.to_lowercase().contains("error"), "the restarted executive reported an error:\n{second_run}");
    for name in ["ltm", "planner"] {
        assert_eq!(process(&status, name)["restarts"], 0, "{status:#}");
    }
    drop(watch);
    down_clean(&group);
    let _ = std::fs::remove_file(&launch);
    let _ = std::fs::remove_dir_all(run_base().join(&group));
}

#[test]
fn on_virtual_time_the_planner_dies_mid_task_the_clock_goes_on_and_the_drink_is_made() {
    let _one = ONE_GROUP.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    let group = unique_group("rec-virtual");
    let _guard = GroupGuard(group.clone());
    // The shipped virtual group, but the planner comes back only after 2 s, so
    // that its absence is long enough to watch.
    let launch = up_with_slow_restart(&group, "virtual.toml", "planner");
    let mut watch = Observer::open(&group);
    let clock = watch._transport.subscriber(&services::CLOCK_TICK).unwrap();
    let latest_tick = |clock: &TopicSubscriber<ClockTick>, last: &mut u64| {
        while let Ok(Some(tick)) = clock.receive() {
            *last = (*last).max(tick.tick);
        }
        *last
    };
    let mut last_tick = 0;
    give_goal(&group);
    watch.wait(Duration::from_secs(120), "two actions started", |o| o.started() >= 2);

    let plans_before = watch.plan.len();
    let holds = watch._transport.subscriber(&services::CLOCK_HOLD).unwrap();
    while let Ok(Some(_)) = holds.receive() {}
    let planner_pid = pid_of(&group, "planner");
    let mut now_at_kill = 0;
    while let Ok(Some(tick)) = clock.receive() {
        last_tick = last_tick.max(tick.tick);
        now_at_kill = now_at_kill.max(tick.now_ns);
    }
    kill9(planner_pid);
    // While the planner is gone the clock goes on without it for its backoff
    // (2 s of robot time), then holds until it is ready again.
    let deadline = Instant::now() + Duration::from_secs(60);
    let mut newest_ns = now_at_kill;
    let mut hold: Option<ClockHold> = None;
    let mut lifted = false;
    // Ticks at or after the hold's time, seen before its lift was seen.
    let mut ticks_past_the_hold = Vec::new();
    loop {
        while let Ok(Some(tick)) = clock.receive() {
            last_tick = last_tick.max(tick.tick);
            newest_ns = newest_ns.max(tick.now_ns);
        }
        // Read after the ticks: a tick past the hold is published only after
        // the lift, so its lift is seen in this same round at the latest.
        while let Ok(Some(sample)) = holds.receive() {
            if sample.from_ns == ClockHold::NONE {
                lifted = hold.is_some();
            } else if hold.is_none() {
                hold = Some(*sample);
            }
        }
        if let Some(h) = hold
            && !lifted
            && newest_ns >= h.from_ns
        {
            ticks_past_the_hold.push(newest_ns);
        }
        let planner = process(&status_json(&group), "planner").clone();
        if planner["restarts"] == 1 && planner["state"] == "running" && lifted {
            break;
        }
        assert!(Instant::now() < deadline, "the planner was not restarted, or the hold not lifted: {planner:#}");
        std::thread::sleep(Duration::from_millis(20));
    }
    let hold = hold.expect("the supervisor held the clock for the restart");
    assert_eq!(hold.process.as_str(), "planner", "{hold:?}");
    let away_s = (hold.from_ns - now_at_kill) as f64 / 1e9;
    // Its backoff (2 s) of robot time, plus the ticks the supervisor takes to
    // see the death (a 20 ms poll of wall time), not the restart's wall time.
    assert!(
        (2.0..3.5).contains(&away_s),
        "the clock held {away_s:.3} s of robot time after the kill (at {now_at_kill} ns): {hold:?}"
    );
    assert!(ticks_past_the_hold.is_empty(), "ticks ran past the hold before it was lifted: {ticks_past_the_hold:?}");
    println!(
        "planner killed at {now_at_kill} ns of robot time; the clock held from {} ns ({away_s:.3} s later)",
        hold.from_ns
    );
    // The clock went on without the planner up to its hold (the newest ticks
    // stay in the subscriber's buffer while the clock holds).
    assert!(
        newest_ns + 100_000_000 >= hold.from_ns,
        "virtual time stopped with the planner: {now_at_kill} ns at the kill, {newest_ns} ns at most before the hold at {}",
        hold.from_ns
    );
    watch.wait(Duration::from_secs(300), "the goal reached after the planner restart", |o| {
        o.plan[plans_before..].iter().any(|e| e.kind == PlannerEventKind::GoalReached)
    });
    let stats = watch.fresh_stats();
    assert_eq!(stats.loop_allocations, 0, "the loop allocated: {stats:?}");
    assert_eq!(stats.missed_deadlines, 0, "virtual time has no deadlines to miss: {stats:?}");
    let status = status_json(&group);
    for name in ["executive", "sim", "ltm"] {
        assert_eq!(process(&status, name)["restarts"], 0, "{name}: {status:#}");
    }
    let world = world_truth_now(&group);

    // The sim dies too. Its restart takes the group's time up where the executive
    // left it: virtual time never goes back for the processes that outlived it.
    kill9(pid_of(&group, "sim"));
    std::thread::sleep(Duration::from_millis(100));
    let tick_at_kill = latest_tick(&clock, &mut last_tick);
    wait_restarted(&group, "sim", 1);
    let deadline = Instant::now() + Duration::from_secs(30);
    let first_new = loop {
        if let Ok(Some(tick)) = clock.receive() {
            break tick.tick;
        }
        assert!(Instant::now() < deadline, "no tick from the restarted sim");
        std::thread::sleep(Duration::from_millis(5));
    };
    assert!(
        first_new > tick_at_kill,
        "the restarted sim started time over: tick {first_new} after tick {tick_at_kill} before the kill"
    );
    let after = watch.fresh_stats();
    assert!(after.ticks > stats.ticks, "the executive's loop stopped with the sim: {stats:?} → {after:?}");
    assert_eq!(after.loop_allocations, 0, "the loop allocated: {after:?}");
    assert_eq!(process(&status_json(&group), "executive")["restarts"], 0, "the executive survived the sim");
    assert!(world.is_object(), "{world}");

    drop((clock, holds));
    drop(watch);
    down_clean(&group);
    let _ = std::fs::remove_file(&launch);
    let _ = std::fs::remove_dir_all(run_base().join(&group));
}
