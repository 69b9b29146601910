//! The `spoac sim` process loop over iceoryx2, in-process: lockstep stepping on
//! received commands, frames on `robot/sensors`, ground truth on the output.

use std::sync::atomic::AtomicBool;
use std::time::Duration;

use spoac_ipc_schema::ready::ready_line;
use spoac_ipc_schema::services::{ROBOT_COMMANDS, ROBOT_SENSORS};
use spoac_ipc_schema::{BaseMode, MotorCommand, Role, Transport};
use spoac_roles::Role as _;
use spoac_roles::sim::{Pacing, SimError, SimOptions, SimReport, SimRole};
use spoac_sim::{GroundTruth, Workspace};

/// Opens and serves the sim in this thread as `spoac sim` would: its ready line,
/// what it reported and what it wrote on its output.
fn run_sim(group: &str, options: SimOptions, stop: &AtomicBool) -> (String, Result<SimReport, SimError>, String) {
    let transport = Transport::open(group, SimRole::TRANSPORT).unwrap();
    let sim = SimRole::open(options, &transport).unwrap();
    let ready = ready_line(SimRole::NAME, &sim.ready_detail());
    let mut out = Vec::new();
    let report = sim.serve_to(stop, &mut out);
    (ready, report, String::from_utf8(out).unwrap())
}

#[test]
fn lockstep_sim_steps_once_per_command_and_prints_the_ground_truth() {
    let group = format!("perception-sim-{}", std::process::id());
    let options =
        SimOptions { layout: "stacked".into(), pacing: Pacing::Lockstep, max_ticks: Some(40), ..SimOptions::default() };
    let sim = {
        let group = group.clone();
        std::thread::spawn(move || run_sim(&group, options, &AtomicBool::new(false)))
    };

    let transport = Transport::open(&group, Role::Executive).unwrap();
    let sensors = transport.subscriber(&ROBOT_SENSORS).unwrap();
    let commands = transport.publisher(&ROBOT_COMMANDS).unwrap();
    let mut newest = None;
    // Bounded: the sim re-sends its frame every 100 ms while no command comes.
    for _ in 0..100 {
        if let Some(frame) = sensors.latest().unwrap() {
            newest = Some(frame.sequence);
            break;
        }
        sensors.wait(Duration::from_millis(50)).unwrap();
    }
    if newest.is_none() && sim.is_finished() {
        let (_, report, out) = sim.join().unwrap();
        panic!("no first frame; sim: {report:?}, output: {out}");
    }
    assert_eq!(newest, Some(0), "the sim publishes its first frame before any command");

    let mut command = MotorCommand::HOLD;
    command.base.mode = BaseMode::GoTo;
    command.base.target = Workspace::Stove.standing_pose();
    let mut last_x = 0.0;
    for k in 1..=40u64 {
        command.sequence = k;
        command.tick = k;
        commands.publish(command).unwrap();
        let mut got = None;
        for _ in 0..100 {
            if let Some(frame) = sensors.latest().unwrap()
                && frame.sequence >= k
            {
                got = Some((frame.sequence, frame.base.pose[0]));
                break;
            }
            sensors.wait(Duration::from_millis(50)).unwrap();
        }
        let (sequence, x) = got.unwrap_or_else(|| panic!("no frame for command {k}"));
        assert_eq!(sequence, k, "one tick per command");
        assert!(x > last_x, "the base drives toward the stove");
        last_x = x;
    }
    let (ready, report, out) = sim.join().unwrap();
    let report = report.unwrap();
    assert_eq!(report.ticks, 40);
    assert_eq!(report.commands, 40);
    assert!(ready.starts_with("sim ready: group perception-sim-"), "{ready}");
    assert!(ready.ends_with(", layout stacked, seed 0, lockstep"), "{ready}");
    let mut lines = out.lines();
    let truth: GroundTruth = serde_json::from_str(lines.next().expect("a ground-truth line")).unwrap();
    assert_eq!(truth.tick, 40);
    assert_eq!(truth.object("cup2").unwrap().on_top_of.as_deref(), Some("cup1"));
    assert!((truth.base_pose[0] - last_x).abs() < 1e-6);
}

#[test]
fn realtime_sim_keeps_stepping_without_commands_and_stops_at_max_ticks() {
    let group = format!("perception-rt-{}", std::process::id());
    let options = SimOptions { pacing: Pacing::Realtime, max_ticks: Some(12), ..SimOptions::default() };
    let (ready, report, text) = run_sim(&group, options, &AtomicBool::new(false));
    let report = report.unwrap();
    assert_eq!((report.ticks, report.commands), (12, 0));
    assert!(ready.ends_with("realtime 30 Hz"), "{ready}");
    let truth: GroundTruth = serde_json::from_str(text.lines().next().unwrap()).unwrap();
    assert_eq!(truth.tick, 12);
    assert_eq!(truth.robot_location.as_deref(), Some("Sideboard"), "held still");
}
