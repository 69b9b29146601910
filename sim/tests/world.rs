//! The simulated kitchen: physics, motion, grasping, the fridge door, the camera.

mod common;

use common::*;
use spoac_ipc_schema::{ArmMode, BaseMode, GripCommand, GripState, LEFT_HAND, MotorCommand, RIGHT_HAND, SensorFrame};
use spoac_sim::{Layout, Surface, Workspace, World, WorldConfig, kitchen};

fn world(layout: &str) -> World {
    World::new(WorldConfig::with_layout(Layout::preset(layout).unwrap())).unwrap()
}

#[test]
fn objects_rest_on_their_surfaces_and_stacked_cups_stay_stacked() {
    let mut w = world("combined");
    let start = w.object_position("cup2").unwrap();
    idle(&mut w, 150);
    assert_eq!(w.object_on("cup1"), Some(Surface::Stove));
    assert_eq!(w.object_on_top_of("cup2"), Some("cup1"));
    assert_eq!(w.object_on("cup2"), Some(Surface::Stove), "through the stack");
    assert_eq!(w.object_on("applejuice"), Some(Surface::FridgeShelf));
    assert_eq!(w.object_workspace("applejuice"), Some(Workspace::Fridge));
    assert!(dist(start, w.object_position("cup2").unwrap()) < 0.01, "cup2 did not slide off");
}

#[test]
fn the_base_drives_at_a_realistic_speed() {
    let mut w = world("make-drink");
    let ticks = go_to(&mut w, Workspace::Fridge);
    // 3.7 m at 0.4 m/s is over 9 s.
    assert!(ticks > 9 * 30, "{ticks} ticks");
    assert_eq!(w.robot_location(), Some(Workspace::Fridge));
}

#[test]
fn a_grasped_cup_follows_the_hand_and_falls_onto_the_surface_below_when_released() {
    let mut w = world("make-drink");
    go_to(&mut w, Workspace::Stove);
    let cup = w.object_position("cup1").unwrap();
    let ticks = reach(&mut w, RIGHT_HAND, cup);
    assert!(ticks > 15, "an arm move takes time: {ticks}");
    grip(&mut w, RIGHT_HAND, true);
    assert_eq!(w.grip(RIGHT_HAND), GripState::ClosedOnObject);
    assert_eq!(w.held_by(RIGHT_HAND), Some("cup1"));
    // Lift: the cup follows.
    reach(&mut w, RIGHT_HAND, [cup[0], cup[1], cup[2] + 0.2]);
    let lifted = w.object_position("cup1").unwrap();
    assert!(lifted[2] > cup[2] + 0.15, "{lifted:?}");
    assert!(dist(lifted, w.hand_position(RIGHT_HAND)) < 0.02);
    assert_eq!(w.object_on("cup1"), None, "held, not on a surface");
    // Carry it to the sideboard: it moves with the base.
    go_to(&mut w, Workspace::Sideboard);
    let carried = w.object_position("cup1").unwrap();
    assert!(Surface::Sideboard.contains_xy(carried[0], carried[1], 0.0), "{carried:?}");
    // Put it down from 5 cm above the counter: it falls and stands there.
    reach(&mut w, RIGHT_HAND, [carried[0], carried[1], kitchen::COUNTER_HEIGHT + 0.05 + 0.05]);
    grip(&mut w, RIGHT_HAND, false);
    assert_eq!(w.held_by(RIGHT_HAND), None);
    let mut cmd = hold(&w);
    cmd.hands[RIGHT_HAND].mode = ArmMode::Rest;
    run(&mut w, &cmd, 60);
    assert_eq!(w.object_on("cup1"), Some(Surface::Sideboard), "{}", w.truth().to_json());
    assert_eq!(w.object_workspace("cup1"), Some(Workspace::Sideboard));
}

#[test]
fn a_grip_closing_on_nothing_reports_closed_empty() {
    let mut w = world("make-drink");
    grip(&mut w, LEFT_HAND, true);
    assert_eq!(w.grip(LEFT_HAND), GripState::ClosedEmpty);
    assert_eq!(w.held_by(LEFT_HAND), None);
    grip(&mut w, LEFT_HAND, false);
    assert_eq!(w.grip(LEFT_HAND), GripState::Open);
}

#[test]
fn a_grip_beyond_the_tolerance_misses() {
    let mut w = world("make-drink");
    go_to(&mut w, Workspace::Stove);
    let cup = w.object_position("cup1").unwrap();
    reach(&mut w, RIGHT_HAND, [cup[0] - 0.06, cup[1], cup[2]]);
    grip(&mut w, RIGHT_HAND, true);
    assert_eq!(w.grip(RIGHT_HAND), GripState::ClosedEmpty);
}

#[test]
fn the_arm_cannot_reach_beyond_its_sphere() {
    let mut w = world("make-drink");
    reach(&mut w, RIGHT_HAND, [0.0, 3.0, 1.0]);
    let p = w.hand_position(RIGHT_HAND);
    assert!(p[1] < 1.3 + 0.91, "{p:?}");
}

#[test]
fn the_right_hand_opens_the_door_partly_the_left_fully_and_the_right_closes_it() {
    let mut w = world("make-drink");
    go_to(&mut w, Workspace::Fridge);
    assert!(w.fridge_door_angle().abs() < 0.02);
    let (partial, full) = open_fridge(&mut w);
    assert!((0.5..=0.7).contains(&partial), "right hand pulls partly open: {partial}");
    assert!(full > 1.5, "left hand pushes fully open: {full}");
    // Close with the right hand on the handle.
    let handle = kitchen::handle_position(w.fridge_door_angle());
    reach(&mut w, RIGHT_HAND, handle);
    grip(&mut w, RIGHT_HAND, true);
    assert!(w.holds_handle(RIGHT_HAND));
    let mut cmd = hold(&w);
    cmd.hands[RIGHT_HAND].mode = ArmMode::Reach;
    cmd.hands[RIGHT_HAND].target = kitchen::handle_position(0.0);
    run_until(&mut w, &cmd, 400, "close the door", |w| w.fridge_door_angle() < 0.03);
    // The hand went with the handle.
    assert!(dist(w.hand_position(RIGHT_HAND), kitchen::handle_position(w.fridge_door_angle())) < 0.01);
}

#[test]
fn the_camera_sees_only_what_is_in_its_cone_and_not_through_the_fridge_door() {
    let mut w = world("make-drink");
    // Straight ahead from the sideboard: nothing on the sideboard, the cup far right.
    let frame = sense(&w);
    assert!(frame.detections().iter().all(|d| d.id != "applejuice"));
    go_to(&mut w, Workspace::Stove);
    let cup = w.object_position("cup1").unwrap();
    look(&mut w, cup);
    let frame = sense(&w);
    let d = frame.detections().iter().find(|d| d.id == "cup1").expect("cup1 seen");
    assert_eq!((d.class.as_str(), d.colour.as_str()), ("cup", "blue"));
    assert!(dist(d.world_point, cup) < 0.05);
    // Looking up at the ceiling: out of the cone.
    let mut cmd = hold(&w);
    cmd.head = [0.0, -0.5];
    run(&mut w, &cmd, 60);
    assert!(sense(&w).detections().is_empty());
    // The juice is in the closed fridge: not visible even when looked at.
    go_to(&mut w, Workspace::Fridge);
    let juice = w.object_position("applejuice").unwrap();
    look(&mut w, juice);
    assert!(sense(&w).detections().iter().all(|d| d.id != "applejuice"), "door closed");
    open_fridge(&mut w);
    look(&mut w, juice);
    let frame = sense(&w);
    assert!(frame.detections().iter().any(|d| d.id == "applejuice"), "door open: {frame:?}");
}

fn same_frame(a: &SensorFrame, b: &SensorFrame) -> bool {
    a.sequence == b.sequence
        && a.time_ns == b.time_ns
        && a.base == b.base
        && a.hands == b.hands
        && a.head == b.head
        && a.doors() == b.doors()
        && a.detections() == b.detections()
}

fn scripted(seed: u64) -> Vec<SensorFrame> {
    let mut config = WorldConfig::with_layout(Layout::preset("make-drink").unwrap());
    config.seed = seed;
    config.noise = 0.01;
    config.dropout = 0.2;
    let mut w = World::new(config).unwrap();
    let mut frames = Vec::new();
    let mut cmd = MotorCommand::HOLD;
    cmd.base.mode = BaseMode::GoTo;
    cmd.base.target = Workspace::Stove.standing_pose();
    cmd.head = [-0.3, 0.8];
    for tick in 0..240 {
        if tick == 150 {
            cmd.hands[RIGHT_HAND].mode = ArmMode::Reach;
            cmd.hands[RIGHT_HAND].target = [2.0, 1.85, 0.95];
            cmd.head = [0.0, 0.85];
        }
        if tick == 220 {
            cmd.hands[RIGHT_HAND].grip = GripCommand::Close;
        }
        w.step(&cmd);
        let mut frame = SensorFrame::EMPTY;
        w.sense(&mut frame);
        frames.push(frame);
    }
    frames
}

#[test]
fn the_same_seed_and_commands_give_the_same_frames() {
    let a = scripted(11);
    let b = scripted(11);
    assert!(a.iter().zip(&b).all(|(x, y)| same_frame(x, y)));
    assert!(a.iter().any(|f| !f.detections().is_empty()), "the script sees something");
    let c = scripted(12);
    assert!(a.iter().zip(&c).any(|(x, y)| !same_frame(x, y)), "another seed, other noise");
}

#[test]
fn sensing_twice_gives_the_same_frame() {
    let w = world("make-drink");
    assert!(same_frame(&sense(&w), &sense(&w)));
}

#[test]
fn the_operator_pulls_on_an_object_held_out_and_takes_it_when_the_hand_opens() {
    let mut w = world("holding-cup");
    assert_eq!(w.held_by(RIGHT_HAND), Some("cup1"));
    go_to(&mut w, Workspace::DeliverNode);
    assert_eq!(sense(&w).hands[RIGHT_HAND].wrist_force_n, 0.0, "not held out yet");
    let pose = w.base_pose();
    // Hold the cup out 0.6 m in front of the robot.
    let out = [pose[0] + 0.6 * pose[2].cos(), pose[1] + 0.6 * pose[2].sin(), 1.1];
    reach(&mut w, RIGHT_HAND, out);
    idle(&mut w, 30);
    assert!(sense(&w).hands[RIGHT_HAND].wrist_force_n > 10.0, "the operator pulls");
    grip(&mut w, RIGHT_HAND, false);
    assert!(w.handed_over("cup1"));
    assert_eq!(w.object_position("cup1"), None);
    assert_eq!(sense(&w).hands[RIGHT_HAND].wrist_force_n, 0.0);
}

/// A cup that falls out of the hand while the base drives lands on its side
/// more often than not, and rapier has no rolling resistance: a soak found one
/// 9 m from the kitchen a minute later. Each of these slips (along the drives of
/// a task, at the times that rolled away before `OBJECT_ANGULAR_DAMPING`) leaves
/// it at rest on the floor within a metre or so of where it fell (the base may push it).
#[test]
fn a_cup_that_falls_out_of_the_hand_while_driving_comes_to_rest_near_where_it_fell() {
    let drives = [
        (Workspace::Stove, 35),
        (Workspace::Stove, 50),
        (Workspace::Stove, 95),
        (Workspace::DeliverNode, 50),
        (Workspace::DeliverNode, 80),
        (Workspace::DeliverNode, 215),
    ];
    for (to, after) in drives {
        let mut w = world("holding-cup");
        let mut cmd = hold(&w);
        cmd.base.mode = BaseMode::GoTo;
        cmd.base.target = to.standing_pose();
        cmd.base.max_speed = 0.4;
        run(&mut w, &cmd, after);
        let fell_from = w.hand_position(RIGHT_HAND);
        w.inject(spoac_sim::Fault::Slip { hand: Some(RIGHT_HAND) }).unwrap();
        run(&mut w, &cmd, 450);
        let rest = w.object_position("cup1").unwrap();
        run(&mut w, &cmd, 150);
        let later = w.object_position("cup1").unwrap();
        let case = format!("to {to:?}, slipped after {after} ticks at {fell_from:?}");
        assert!(rest[2] < kitchen::OFF_SURFACE_BELOW_M, "{case}: on the floor, {rest:?}");
        assert!(dist(rest, later) < 0.01, "{case}: still rolling, {rest:?} → {later:?}");
        let (dx, dy) = (rest[0] - fell_from[0], rest[1] - fell_from[1]);
        assert!(dx.hypot(dy) < 1.5, "{case}: rests {:.2} m from where it fell, {rest:?}", dx.hypot(dy));
    }
}

#[test]
fn the_operator_hands_an_object_from_the_floor_to_an_open_empty_hand_held_out() {
    let mut w = world("holding-cup");
    assert_eq!(w.held_by(RIGHT_HAND), Some("cup1"));
    // It falls out of the hand on the way and lies on the floor.
    w.inject(spoac_sim::Fault::Slip { hand: Some(RIGHT_HAND) }).unwrap();
    idle(&mut w, 60);
    let fallen = w.object_position("cup1").unwrap();
    assert!(fallen[2] < kitchen::OFF_SURFACE_BELOW_M, "on the floor: {fallen:?}");
    go_to(&mut w, Workspace::DeliverNode);
    let pose = w.base_pose();
    let out = [pose[0] + 0.6 * pose[2].cos(), pose[1] + 0.6 * pose[2].sin(), 1.1];
    // A closed hand held out gets nothing.
    reach(&mut w, RIGHT_HAND, out);
    idle(&mut w, 30);
    assert_eq!(sense(&w).hands[RIGHT_HAND].wrist_force_n, 0.0, "fingers closed: nothing offered");
    assert!(w.object_position("cup1").unwrap()[2] < kitchen::OFF_SURFACE_BELOW_M, "still on the floor");
    // Open and empty, held out: the operator picks the cup up and holds it in the palm.
    grip(&mut w, RIGHT_HAND, false);
    idle(&mut w, 30);
    assert!(sense(&w).hands[RIGHT_HAND].wrist_force_n > 1.0, "it rests in the palm");
    assert!(dist(w.object_position("cup1").unwrap(), w.hand_position(RIGHT_HAND)) < 0.02);
    assert!(sense(&w).detections().iter().all(|d| d.id != "cup1"), "in the hand, not recognised");
    grip(&mut w, RIGHT_HAND, true);
    assert_eq!(w.grip(RIGHT_HAND), GripState::ClosedOnObject);
    assert_eq!(w.held_by(RIGHT_HAND), Some("cup1"));
    assert_eq!(sense(&w).hands[RIGHT_HAND].wrist_force_n, 0.0, "the operator let go");
    // It follows the hand back.
    let back = [pose[0] + 0.3 * pose[2].cos(), pose[1] + 0.3 * pose[2].sin(), 1.0];
    reach(&mut w, RIGHT_HAND, back);
    idle(&mut w, 30);
    assert!(dist(w.object_position("cup1").unwrap(), w.hand_position(RIGHT_HAND)) < 0.02, "held");
}

#[test]
fn a_hand_drawn_back_before_closing_leaves_the_offered_object_at_the_operators_feet() {
    let mut w = world("holding-cup");
    w.inject(spoac_sim::Fault::Slip { hand: Some(RIGHT_HAND) }).unwrap();
    idle(&mut w, 60);
    go_to(&mut w, Workspace::DeliverNode);
    let pose = w.base_pose();
    reach(&mut w, RIGHT_HAND, [pose[0] + 0.6 * pose[2].cos(), pose[1] + 0.6 * pose[2].sin(), 1.1]);
    grip(&mut w, RIGHT_HAND, false);
    idle(&mut w, 30);
    assert!(dist(w.object_position("cup1").unwrap(), w.hand_position(RIGHT_HAND)) < 0.02, "offered");
    reach(&mut w, RIGHT_HAND, [pose[0] + 0.2 * pose[2].cos(), pose[1] + 0.2 * pose[2].sin(), 0.9]);
    idle(&mut w, 60);
    assert_eq!(w.held_by(RIGHT_HAND), None);
    assert!(w.object_position("cup1").unwrap()[2] < kitchen::OFF_SURFACE_BELOW_M, "fell again");
}

#[test]
fn an_object_passed_between_hands_stays_held() {
    let mut w = world("holding-cup");
    let cup = w.object_position("cup1").unwrap();
    let meet = [cup[0] - 0.1, cup[1] + 0.25, 1.1];
    reach(&mut w, RIGHT_HAND, meet);
    let at = w.object_position("cup1").unwrap();
    reach(&mut w, LEFT_HAND, at);
    grip(&mut w, LEFT_HAND, true);
    grip(&mut w, RIGHT_HAND, false);
    assert_eq!(w.held_by(LEFT_HAND), Some("cup1"));
    assert_eq!(w.held_by(RIGHT_HAND), None);
    let before = w.object_position("cup1").unwrap();
    idle(&mut w, 30);
    assert!(dist(before, w.object_position("cup1").unwrap()) < 0.005, "did not fall");
    let mut cmd = hold(&w);
    cmd.hands[LEFT_HAND].mode = ArmMode::Rest;
    run(&mut w, &cmd, 60);
    assert!(dist(w.object_position("cup1").unwrap(), w.hand_position(LEFT_HAND)) < 0.02, "follows the left hand");
}

#[test]
fn objects_at_another_workspace_are_out_of_recognition_range() {
    let mut w = world("make-drink");
    // From the sideboard, turn the head toward the cup on the stove 2 m away.
    let cup = w.object_position("cup1").unwrap();
    look(&mut w, cup);
    assert!(sense(&w).detections().is_empty(), "too far to recognise");
}
