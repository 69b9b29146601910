//! Each fault has its visible effect in the world and in the sensor frames.

mod common;

use common::*;
use spoac_ipc_schema::{ArmMode, GripState, Name, RIGHT_HAND};
use spoac_sim::{Fault, FaultSchedule, Layout, Surface, Workspace, World, WorldConfig, WorldError, kitchen};

fn world_with(layout: &str, faults: &str) -> World {
    let mut config = WorldConfig::with_layout(Layout::preset(layout).unwrap());
    config.faults = FaultSchedule::parse(faults).unwrap();
    World::new(config).unwrap()
}

fn lift_cup1(w: &mut World) {
    go_to(w, Workspace::Stove);
    let cup = w.object_position("cup1").unwrap();
    reach(w, RIGHT_HAND, cup);
    grip(w, RIGHT_HAND, true);
    assert_eq!(w.held_by(RIGHT_HAND), Some("cup1"));
    reach(w, RIGHT_HAND, [cup[0], cup[1], cup[2] + 0.15]);
}

#[test]
fn a_slip_drops_the_held_object_and_the_fingers_close_on_nothing() {
    let mut w = world_with("holding-cup", "slip:right@1s");
    assert_eq!(w.held_by(RIGHT_HAND), Some("cup1"));
    idle(&mut w, 31);
    assert_eq!(w.held_by(RIGHT_HAND), None);
    assert_eq!(sense(&w).hands[RIGHT_HAND].grip, GripState::ClosedEmpty);
    idle(&mut w, 60);
    assert_eq!(w.object_on("cup1"), Some(Surface::Floor), "{}", w.truth().to_json());
}

#[test]
fn an_armed_slip_drops_the_next_grasp_after_n_ticks() {
    let mut w = world_with("make-drink", "slip:after=10@0s");
    lift_cup1(&mut w);
    // The lift takes more than 10 ticks: the cup is gone.
    assert_eq!(w.held_by(RIGHT_HAND), None);
    assert_eq!(w.grip(RIGHT_HAND), GripState::ClosedEmpty);
    idle(&mut w, 60);
    assert_eq!(w.object_on("cup1"), Some(Surface::Stove), "fell back onto the stove: {}", w.truth().to_json());
}

#[test]
fn a_person_moves_an_object_to_another_workspace() {
    let mut w = world_with("make-drink", "move:cup1:Sideboard@2s");
    idle(&mut w, 59);
    assert_eq!(w.object_workspace("cup1"), Some(Workspace::Stove));
    idle(&mut w, 40);
    assert_eq!(w.object_workspace("cup1"), Some(Workspace::Sideboard));
    assert_eq!(w.object_on("cup1"), Some(Surface::Sideboard));
    // Seen there by a robot standing at the sideboard.
    let cup = w.object_position("cup1").unwrap();
    look(&mut w, cup);
    assert!(sense(&w).detections().iter().any(|d| d.id == "cup1"));
}

#[test]
fn a_person_takes_an_object_out_of_the_hand() {
    let mut w = world_with("holding-cup", "");
    w.inject(Fault::MoveObject { object: Name::new("cup1").unwrap(), to: Workspace::Stove }).unwrap();
    assert_eq!(w.held_by(RIGHT_HAND), None);
    idle(&mut w, 30);
    assert_eq!(w.object_on("cup1"), Some(Surface::Stove));
}

#[test]
fn a_hidden_object_is_not_detected_until_the_fault_ends() {
    let mut w = world_with("make-drink", "hide:cup1@0s-10s");
    go_to(&mut w, Workspace::Stove);
    let cup = w.object_position("cup1").unwrap();
    look(&mut w, cup);
    assert!(w.tick() < 300);
    assert!(sense(&w).detections().iter().all(|d| d.id != "cup1"), "hidden");
    let remaining = 300 - w.tick() + 1;
    idle(&mut w, remaining);
    assert!(sense(&w).detections().iter().any(|d| d.id == "cup1"), "visible again");
}

#[test]
fn a_blocked_door_does_not_open_beyond_a_small_angle() {
    let mut w = world_with("make-drink", "block-door@0s");
    go_to(&mut w, Workspace::Fridge);
    let (partial, full) = open_fridge(&mut w);
    let limit = spoac_sim::DEFAULT_BLOCKED_DOOR_ANGLE + 0.03;
    assert!(partial <= limit && full <= limit, "{partial} {full}");
    let frame = sense(&w);
    assert!(frame.door("Fridge").unwrap().angle_rad <= limit);
    // And the juice stays out of sight.
    let juice = w.object_position("applejuice").unwrap();
    look(&mut w, juice);
    assert!(sense(&w).detections().iter().all(|d| d.id != "applejuice"));
}

#[test]
fn unblocking_the_door_lets_it_open() {
    let mut w = world_with("make-drink", "block-door:0.2@0s-1s");
    go_to(&mut w, Workspace::Fridge);
    let (partial, _) = open_fridge(&mut w);
    assert!(partial > 0.5, "{partial}");
    assert_eq!(w.door_blocked_at(), None);
}

#[test]
fn faults_naming_unknown_objects_are_rejected_up_front() {
    let mut config = WorldConfig::with_layout(Layout::preset("stacked").unwrap());
    config.faults = FaultSchedule::parse("hide:applejuice@1s").unwrap();
    let err = World::new(config).unwrap_err();
    assert!(matches!(err, WorldError::UnknownFaultObject { .. }), "{err}");
    assert!(err.to_string().contains("applejuice") && err.to_string().contains("stacked"), "{err}");
    let mut w = world_with("stacked", "");
    assert!(w.inject(Fault::Hide { object: Name::new("ghost").unwrap() }).is_err());
}

#[test]
fn the_right_arm_stops_at_its_limit_even_when_pulling_further() {
    let mut w = world_with("make-drink", "");
    go_to(&mut w, Workspace::Fridge);
    reach(&mut w, RIGHT_HAND, kitchen::handle_position(0.0));
    grip(&mut w, RIGHT_HAND, true);
    let mut cmd = hold(&w);
    cmd.hands[RIGHT_HAND].mode = ArmMode::Reach;
    cmd.hands[RIGHT_HAND].target = kitchen::handle_position(1.6);
    run(&mut w, &cmd, 200);
    assert!(w.fridge_door_angle() <= kitchen::RIGHT_ARM_DOOR_LIMIT + 0.03, "{}", w.fridge_door_angle());
}

#[test]
fn a_dropout_burst_hides_everything_and_the_configured_dropout_returns() {
    let mut w = world_with("make-drink", "dropout:1@1s-2s,noise:0.5@1s-2s");
    let cup = w.object_position("cup1").unwrap();
    go_to(&mut w, Workspace::Stove);
    look(&mut w, cup);
    assert!(w.tick() > 60, "the burst is over by now");
    assert_eq!(w.sensor_noise(), (0.005, 0.0));
    assert!(sense(&w).detections().iter().any(|d| d.id == "cup1"));

    let mut w = world_with("make-drink", "");
    go_to(&mut w, Workspace::Stove);
    look(&mut w, cup);
    assert!(sense(&w).detections().iter().any(|d| d.id == "cup1"));
    w.schedule(&FaultSchedule::parse("dropout:1@0s-1s,noise:0.3@0s-1s").unwrap()).unwrap();
    idle(&mut w, 1);
    assert_eq!(w.sensor_noise(), (0.3, 1.0));
    assert!(sense(&w).detections().is_empty(), "everything dropped out");
    idle(&mut w, 30);
    assert_eq!(w.sensor_noise(), (0.005, 0.0));
    assert!(sense(&w).detections().iter().any(|d| d.id == "cup1"), "seen again");
}

#[test]
fn identity_confusion_names_the_other_cup_at_the_true_position_and_ends_with_its_range() {
    let mut w = world_with("stacked", "confuse:1@0s-20s");
    let (cup1, cup2) = (w.object_position("cup1").unwrap(), w.object_position("cup2").unwrap());
    go_to(&mut w, Workspace::Stove);
    look(&mut w, cup1);
    assert!(w.tick() < 20 * 30, "still inside the range");
    assert_eq!(w.confusion(), 1.0);
    let near = |p: [f32; 3], q: [f32; 3]| (0..3).all(|i| (p[i] - q[i]).abs() < 0.05);
    let frame = sense(&w);
    let seen: Vec<_> = frame.detections().iter().filter(|d| d.class == "cup").collect();
    assert_eq!(seen.len(), 2, "{seen:?}");
    for d in seen {
        // Each cup is reported where it is, under the other cup's name.
        let truth = if near(d.world_point, cup1) { "cup1" } else { "cup2" };
        assert!(near(d.world_point, cup1) || near(d.world_point, cup2), "{d:?}");
        assert_ne!(d.id.as_str(), truth, "{d:?}");
    }
    idle(&mut w, 20 * 30);
    assert_eq!(w.confusion(), 0.0, "back to the configured confusion");
    look(&mut w, cup1);
    let frame = sense(&w);
    for d in frame.detections().iter().filter(|d| d.class == "cup") {
        let truth = if near(d.world_point, w.object_position("cup1").unwrap()) { "cup1" } else { "cup2" };
        assert_eq!(d.id.as_str(), truth, "exact again: {d:?}");
    }

    // An object with no look-alike keeps its name, whatever the confusion.
    let mut w = world_with("make-drink", "confuse:1@0s");
    let cup = w.object_position("cup1").unwrap();
    go_to(&mut w, Workspace::Stove);
    look(&mut w, cup);
    assert!(sense(&w).detections().iter().any(|d| d.id == "cup1"));
}

#[test]
fn identity_confusion_off_leaves_every_draw_of_a_seed_as_it_was() {
    // The same world with confusion configured but never drawn true (p = 0)
    // senses exactly what one without it does: confusion has a stream of its own.
    let run = |faults: &str| {
        let mut w = world_with("stacked", faults);
        go_to(&mut w, Workspace::Stove);
        let cup = w.object_position("cup1").unwrap();
        look(&mut w, cup);
        sense(&w).detections().iter().map(|d| (d.id, d.world_point.map(f32::to_bits))).collect::<Vec<_>>()
    };
    assert_eq!(run(""), run("confuse:0@0s"));
    assert_ne!(run(""), run("confuse:1@0s"), "the positive control: confusion on changes the names");
}

#[test]
fn faults_scheduled_later_count_from_the_current_tick() {
    let mut w = world_with("make-drink", "");
    idle(&mut w, 100);
    w.schedule(&FaultSchedule::parse("move:cup1:Sideboard@1s").unwrap()).unwrap();
    idle(&mut w, 29);
    assert_eq!(w.object_workspace("cup1"), Some(Workspace::Stove), "not yet: 1 s after tick 100");
    idle(&mut w, 30);
    assert_eq!(w.object_workspace("cup1"), Some(Workspace::Sideboard));
    assert_eq!(w.fault_counts(), (1, 0));
    let err = w.schedule(&FaultSchedule::parse("hide:cup2@0s").unwrap()).unwrap_err();
    assert!(matches!(err, WorldError::UnknownFaultObject { .. }), "{err}");
}

#[test]
fn a_reset_rebuilds_the_kitchen_while_the_clock_runs_on() {
    let mut w = world_with("make-drink", "hide:cup1@20s");
    go_to(&mut w, Workspace::Stove);
    let before = w.tick();
    assert!(before > 0);
    let mut config = WorldConfig::with_layout(Layout::from_spec("cups=2,stacked,juice=no,at=Stove").unwrap());
    config.faults = FaultSchedule::parse("move:cup2:Sideboard@1s").unwrap();
    w.reset(config).unwrap();
    assert_eq!(w.tick(), before, "frames keep their sequence numbers");
    assert_eq!(sense(&w).sequence, before);
    assert_eq!(w.object_ids().collect::<Vec<_>>(), ["cup1", "cup2"]);
    assert_eq!(w.object_on_top_of("cup2"), Some("cup1"));
    assert_eq!(w.robot_location(), Some(Workspace::Stove));
    idle(&mut w, 40);
    assert_eq!(w.object_workspace("cup2"), Some(Workspace::Sideboard), "the new faults count from the reset");
    // The old world's hide of cup1 at 20 s is gone with it.
    idle(&mut w, 600);
    assert!(!w.is_hidden("cup1"));
    // A bad configuration changes nothing.
    let mut bad = WorldConfig::with_layout(Layout::make_drink());
    bad.dropout = 3.0;
    assert!(w.reset(bad).is_err());
    assert_eq!(w.object_ids().count(), 2);
}

#[test]
fn a_world_continued_from_a_tick_takes_the_time_up_there_and_counts_its_faults_from_it() {
    for tick in [0, 1, 2, 29, 30, 31, 899, 1_000_003] {
        let mut w = world_with("make-drink", "");
        w.continue_from(tick);
        assert_eq!(World::tick_at(w.time_ns()), tick, "tick_at inverts time_ns at tick {tick}");
    }
    let mut w = world_with("make-drink", "move:cup1:Sideboard@1s");
    w.continue_from(9_000);
    assert_eq!(w.tick(), 9_000);
    assert_eq!(sense(&w).sequence, 9_000, "the frames take the sequence up too");
    idle(&mut w, 29);
    assert_eq!(w.object_workspace("cup1"), Some(Workspace::Stove), "not yet: 1 s after tick 9000");
    idle(&mut w, 2);
    assert_eq!(w.object_workspace("cup1"), Some(Workspace::Sideboard));
}
