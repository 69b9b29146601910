//! The skills against the simulated kitchen (`spoac_sim::World`) with the
//! thesis's perception handler chain and the shipped long-term memory: each skill
//! succeeds in the nominal kitchen, and fails with the reason it can detect under
//! the matching injected fault.

mod common;

use common::{Kitchen, Outcome, failed};
use spoac_ipc_schema::{FailureReason, GripState, LEFT_HAND, Name, RIGHT_HAND, Value};
use spoac_sim::{Fault, Layout, ObjectSpec, Placement, Shape, Surface, Workspace};
use spoac_skills::{DoorPhase, GraspPhase, Skill};

#[test]
fn the_make_drink_plan_of_thesis_5_4_runs_in_the_kitchen() {
    let mut k = Kitchen::preset("make-drink");
    k.must("move", &["Sideboard", "Fridge"]);
    assert_eq!(k.reference("self", "robotLocation").as_deref(), Some("Fridge"));
    k.must("open-partial", &["Fridge", "rightHand"]);
    assert!(k.world.fridge_door_angle() >= 0.5 && k.believes("Fridge", "objPartialOpen"));
    k.must("open-complete", &["Fridge", "leftHand"]);
    assert!(k.world.fridge_door_angle() >= 1.4 && k.believes("Fridge", "objOpen"));
    assert!(!k.believes("Fridge", "objPartialOpen"));
    k.must("remove-from", &["applejuice", "Fridge", "rightHand"]);
    assert_eq!(k.world.held_by(RIGHT_HAND), Some("applejuice"));
    k.must("pass-object", &["applejuice", "rightHand", "leftHand"]);
    assert_eq!(k.world.held_by(LEFT_HAND), Some("applejuice"));
    assert_eq!(k.world.held_by(RIGHT_HAND), None);
    k.must("close", &["Fridge", "rightHand"]);
    assert!(k.world.fridge_door_angle() < 0.05 && !k.believes("Fridge", "objOpen"));
    k.must("move", &["Fridge", "Stove"]);
    k.must("grasp", &["cup1", "Stove", "rightHand"]);
    assert_eq!(k.world.held_by(RIGHT_HAND), Some("cup1"));
    k.must("move", &["Stove", "Sideboard"]);
    k.must("put-down", &["applejuice", "Sideboard", "leftHand"]);
    k.must("put-down", &["cup1", "Sideboard", "rightHand"]);
    k.idle(30);
    assert_eq!(k.world.object_on("applejuice"), Some(Surface::Sideboard));
    assert_eq!(k.world.object_on("cup1"), Some(Surface::Sideboard));
    assert_eq!(k.reference("cup1", "objLocation").as_deref(), Some("Sideboard"));
    assert_eq!(k.reference("applejuice", "objLocation").as_deref(), Some("Sideboard"));
    let gap = {
        let a = k.world.object_position("applejuice").unwrap();
        let c = k.world.object_position("cup1").unwrap();
        ((a[0] - c[0]).powi(2) + (a[1] - c[1]).powi(2)).sqrt()
    };
    assert!(gap > 0.15, "the two objects stand apart: {gap}");
}

fn at_stove() -> Kitchen {
    let mut k = Kitchen::preset("make-drink");
    k.must("move", &["Sideboard", "Stove"]);
    k.must("look-around", &[]);
    k
}

fn grasp_phase(skill: &Skill) -> GraspPhase {
    match skill {
        Skill::Grasp(g) => g.core().phase(),
        Skill::BoxGrasp(g) => g.core().phase(),
        other => panic!("not a grasp: {}", other.action_name()),
    }
}

#[test]
fn look_around_at_a_workspace_sees_what_is_on_it() {
    let mut k = Kitchen::preset("make-drink");
    k.must("move", &["Sideboard", "Stove"]);
    let before = k.ticks;
    k.must("look-around", &[]);
    assert!(k.ticks - before > 60, "a sweep takes seconds, not {} ticks", k.ticks - before);
    assert!(k.believes("cup1", "ivt.seen"));
    assert_eq!(k.reference("cup1", "objLocation").as_deref(), Some("Stove"));
    assert!(k.believes("cup1", "onSurface"));
}

#[test]
fn grasp_of_a_hidden_cup_fails_with_target_not_seen() {
    let mut k = at_stove();
    k.world.inject(Fault::Hide { object: Name::new("cup1").unwrap() }).unwrap();
    assert_eq!(k.run("grasp", &["cup1", "Stove", "rightHand"], 600), failed(FailureReason::TargetNotSeen));
    assert!(k.believes("rightHand", "handEmpty"), "no effect written");
    assert_eq!(k.world.held_by(RIGHT_HAND), None);
}

#[test]
fn grasp_of_a_cup_a_person_takes_away_while_the_fingers_close_fails_with_grasp_missed() {
    let mut k = at_stove();
    let mut grasp = k.start("grasp", &["cup1", "Stove", "rightHand"]).unwrap();
    k.tick_until(&mut grasp, 600, |s| grasp_phase(s) == GraspPhase::Close);
    k.world.inject(Fault::MoveObject { object: Name::new("cup1").unwrap(), to: Workspace::Sideboard }).unwrap();
    assert_eq!(k.finish(&mut grasp, 300), failed(FailureReason::GraspMissed));
    assert_eq!(k.frame.hands[RIGHT_HAND].grip, GripState::ClosedEmpty);
    assert_eq!(k.stm.value("cup1", "inHand"), None);
}

#[test]
fn a_grasp_that_slips_while_lifting_fails_with_object_slipped() {
    let mut k = at_stove();
    k.world.inject(Fault::SlipAfter { hand: Some(RIGHT_HAND), ticks: 4 }).unwrap();
    assert_eq!(k.run("grasp", &["cup1", "Stove", "rightHand"], 600), failed(FailureReason::ObjectSlipped));
    assert_eq!(k.world.held_by(RIGHT_HAND), None);
    assert_eq!(k.stm.value("cup1", "inHand"), None);
}

#[test]
fn a_cup_carried_to_another_workspace_during_the_approach_fails_with_target_not_seen() {
    let mut k = at_stove();
    let mut grasp = k.start("grasp", &["cup1", "Stove", "leftHand"]).unwrap();
    k.tick_until(&mut grasp, 600, |s| grasp_phase(s) == GraspPhase::Approach);
    k.world.inject(Fault::MoveObject { object: Name::new("cup1").unwrap(), to: Workspace::Sideboard }).unwrap();
    assert_eq!(k.finish(&mut grasp, 600), failed(FailureReason::TargetNotSeen));
    assert_eq!(k.frame.hands[LEFT_HAND].grip, GripState::Open, "never closed on the empty spot");
}

#[test]
fn a_box_is_grasped_top_down_with_box_grasp() {
    let mut layout = Layout::make_drink();
    let [x, y, _] = Surface::Stove.place_point();
    layout.objects.push(ObjectSpec {
        id: Name::new("burti1").unwrap(),
        class: Name::new("burti").unwrap(),
        colour: Name::new("green").unwrap(),
        size: [0.06, 0.06, 0.16],
        mass_kg: 0.3,
        shape: Shape::Box,
        placement: Placement::OnSurface { surface: Surface::Stove, x: x - 0.25, y },
    });
    let mut k = Kitchen::with(layout, "");
    k.must("move", &["Sideboard", "Stove"]);
    k.must("look-around", &[]);
    let grasp = k.start("grasp", &["burti1", "Stove", "rightHand"]).unwrap();
    assert_eq!(grasp.action_name(), "BoxGrasp", "LTM's match rule on ivt.name");
    k.must("grasp", &["burti1", "Stove", "rightHand"]);
    assert_eq!(k.world.held_by(RIGHT_HAND), Some("burti1"));
    assert_eq!(k.reference("burti1", "inHand").as_deref(), Some("rightHand"));
}

#[test]
fn remove_from_a_closed_fridge_is_refused_because_the_juice_was_never_seen() {
    let mut k = Kitchen::preset("make-drink");
    k.must("move", &["Sideboard", "Fridge"]);
    k.must("look-around", &[]);
    assert_eq!(
        k.run("remove-from", &["applejuice", "Fridge", "rightHand"], 300),
        Outcome::Refused(FailureReason::UnknownObject),
        "behind the closed door IVT has never recognised it"
    );
}

#[test]
fn a_blocked_fridge_door_fails_open_partial_with_door_did_not_open() {
    let mut k = Kitchen::with(Layout::make_drink(), "block-door@0s");
    k.must("move", &["Sideboard", "Fridge"]);
    assert_eq!(k.run("open-partial", &["Fridge", "rightHand"], 1500), failed(FailureReason::DoorDidNotOpen));
    assert!(!k.believes("Fridge", "objPartialOpen"));
    assert_eq!(k.frame.hands[RIGHT_HAND].grip, GripState::Open, "the handle is let go");
    assert!(!k.world.holds_handle(RIGHT_HAND));
}

#[test]
fn a_door_blocked_half_way_fails_open_complete_with_sub_oac_failed() {
    let mut k = Kitchen::preset("make-drink");
    k.must("move", &["Sideboard", "Fridge"]);
    k.must("open-partial", &["Fridge", "rightHand"]);
    k.world.inject(Fault::BlockDoor { max_angle_rad: 0.9 }).unwrap();
    assert_eq!(k.run("open-complete", &["Fridge", "leftHand"], 2000), failed(FailureReason::SubOacFailed));
    assert!(!k.believes("Fridge", "objOpen"));
    assert!(k.believes("Fridge", "objPartialOpen"), "still only partly open");
    assert!(k.world.fridge_door_angle() > 0.85, "the failed push left the door where it stuck");
    let mut direct = k.start("open-complete-not-looking", &["Fridge", "leftHand"]).unwrap();
    let opened = |s: &Skill| matches!(s, Skill::OpenDoor(o) if o.motion().phase() == DoorPhase::Move);
    k.tick_until(&mut direct, 900, opened);
    assert_eq!(k.finish(&mut direct, 1500), failed(FailureReason::DoorDidNotOpen));
}

#[test]
fn close_after_a_partial_opening_shuts_the_door() {
    let mut k = Kitchen::preset("make-drink");
    k.must("move", &["Sideboard", "Fridge"]);
    k.must("open-partial", &["Fridge", "rightHand"]);
    k.must("close", &["Fridge", "rightHand"]);
    assert!(k.world.fridge_door_angle() < 0.05);
    assert_eq!(k.stm.bool("Fridge", "objPartialOpen"), Some(false));
}

#[test]
fn passing_an_object_that_slips_fails_with_object_slipped() {
    let mut k = Kitchen::preset("holding-cup");
    believe_cup_in_right_hand(&mut k);
    let mut pass = k.start("pass-object", &["cup1", "rightHand", "leftHand"]).unwrap();
    for _ in 0..20 {
        k.tick(&mut pass);
    }
    k.world.inject(Fault::Slip { hand: Some(RIGHT_HAND) }).unwrap();
    assert_eq!(k.finish(&mut pass, 600), failed(FailureReason::ObjectSlipped));
    assert_eq!(k.reference("cup1", "inHand").as_deref(), Some("rightHand"), "belief untouched");
}

/// The `holding-cup` start (thesis 5.4): what the robot assumes about its hand.
fn believe_cup_in_right_hand(k: &mut Kitchen) {
    let now = k.world.time_ns();
    k.stm.set("cup1", "isObject", Value::Bool(true), now).unwrap();
    k.stm.set("cup1", "inHand", Value::Ref(Name::new("rightHand").unwrap()), now).unwrap();
    k.stm.set("rightHand", "handEmpty", Value::Bool(false), now).unwrap();
}

#[test]
fn the_holding_cup_plan_puts_the_cup_down_first() {
    let mut k = Kitchen::preset("holding-cup");
    believe_cup_in_right_hand(&mut k);
    k.must("put-down", &["cup1", "Sideboard", "rightHand"]);
    k.idle(30);
    assert_eq!(k.world.object_on("cup1"), Some(Surface::Sideboard));
    assert!(k.believes("rightHand", "handEmpty"));
    assert_eq!(k.reference("cup1", "objLocation").as_deref(), Some("Sideboard"));
}

#[test]
fn put_down_after_a_slip_is_refused_with_not_holding() {
    let mut k = Kitchen::preset("holding-cup");
    believe_cup_in_right_hand(&mut k);
    k.world.inject(Fault::Slip { hand: Some(RIGHT_HAND) }).unwrap();
    k.idle(2);
    assert_eq!(
        k.run("put-down", &["cup1", "Sideboard", "rightHand"], 300),
        Outcome::Refused(FailureReason::NotHolding)
    );
}

#[test]
fn hand_over_at_the_deliver_node_lets_the_operator_take_the_cup() {
    let mut k = Kitchen::preset("holding-cup");
    believe_cup_in_right_hand(&mut k);
    k.must("move", &["Sideboard", "DeliverNode"]);
    k.must("hand-over", &["cup1", "DeliverNode", "rightHand"]);
    assert!(k.world.handed_over("cup1"));
    assert!(k.believes("cup1", "handedOver"));
    assert!(k.believes("rightHand", "handEmpty"));
    assert_eq!(k.stm.value("cup1", "inHand"), None);
}

/// The cup slipped out of the hand and lies on the floor, where no arm reaches;
/// STM knows the hand is empty and the cup on the floor.
fn cup_on_the_floor() -> Kitchen {
    let mut k = Kitchen::preset("holding-cup");
    believe_cup_in_right_hand(&mut k);
    k.world.inject(Fault::Slip { hand: Some(RIGHT_HAND) }).unwrap();
    k.idle(60);
    assert!(k.world.object_position("cup1").unwrap()[2] < spoac_sim::kitchen::OFF_SURFACE_BELOW_M);
    let now = k.world.time_ns();
    k.stm.unset("cup1", "inHand");
    k.stm.set("rightHand", "handEmpty", Value::Bool(true), now).unwrap();
    k.stm.set("cup1", "onFloor", Value::Bool(true), now).unwrap();
    k
}

#[test]
fn receive_at_the_deliver_node_takes_the_cup_the_operator_picked_up_from_the_floor() {
    let mut k = cup_on_the_floor();
    k.must("move", &["Sideboard", "DeliverNode"]);
    k.must("receive", &["cup1", "DeliverNode", "rightHand"]);
    assert_eq!(k.world.held_by(RIGHT_HAND), Some("cup1"));
    assert_eq!(k.world.grip(RIGHT_HAND), GripState::ClosedOnObject);
    assert_eq!(k.stm.reference("cup1", "inHand").unwrap().as_str(), "rightHand");
    assert_eq!(k.stm.bool("rightHand", "handEmpty"), Some(false));
    assert_eq!(k.stm.value("cup1", "onFloor"), None);
    // And it goes on as any held cup: put down on the sideboard.
    k.must("move", &["DeliverNode", "Sideboard"]);
    k.must("put-down", &["cup1", "Sideboard", "rightHand"]);
    assert_eq!(k.world.object_on("cup1"), Some(Surface::Sideboard));
}

#[test]
fn receive_waits_in_vain_when_nothing_lies_on_the_floor() {
    let mut k = Kitchen::preset("make-drink");
    let now = k.world.time_ns();
    k.stm.set("cup1", "isObject", Value::Bool(true), now).unwrap();
    k.must("move", &["Sideboard", "DeliverNode"]);
    assert_eq!(k.run("receive", &["cup1", "DeliverNode", "rightHand"], 900), failed(FailureReason::NotTakenOver));
    assert_eq!(k.world.held_by(RIGHT_HAND), None);
    assert_eq!(k.stm.value("cup1", "inHand"), None);
}

#[test]
fn hand_over_refuses_outside_the_deliver_node() {
    let mut k = Kitchen::preset("holding-cup");
    believe_cup_in_right_hand(&mut k);
    assert_eq!(
        k.run("hand-over", &["cup1", "DeliverNode", "rightHand"], 300),
        Outcome::Refused(FailureReason::WrongLocation)
    );
}

/// Regression (issue 7): after `grasp-from(cup2)` the held cup hid cup1 from the
/// camera and `grasp(cup1)` failed with `target-not-seen`, again and again.
#[test]
fn the_stacked_cups_plan_of_thesis_5_4_runs_in_the_kitchen() {
    let mut k = Kitchen::preset("stacked");
    k.must("move", &["Sideboard", "Stove"]);
    k.must("look-around", &[]);
    k.must("grasp-from", &["cup2", "Stove", "leftHand"]);
    assert_eq!(k.world.held_by(LEFT_HAND), Some("cup2"));
    k.must("grasp", &["cup1", "Stove", "rightHand"]);
    assert_eq!(k.world.held_by(RIGHT_HAND), Some("cup1"));
    k.must("move", &["Stove", "Sideboard"]);
    k.must("put-down", &["cup2", "Sideboard", "leftHand"]);
    k.must("put-down", &["cup1", "Sideboard", "rightHand"]);
    k.idle(30);
    assert_eq!(k.world.object_on("cup1"), Some(Surface::Sideboard));
    assert_eq!(k.world.object_on("cup2"), Some(Surface::Sideboard));
}

/// A sweep that does not see an object where STM places it removes the location
/// (negative evidence): a person moved the cup while the robot was away.
#[test]
fn a_sweep_that_misses_a_moved_cup_forgets_where_it_was() {
    let mut k = at_stove();
    assert_eq!(k.reference("cup1", "objLocation").as_deref(), Some("Stove"));
    k.world.inject(Fault::MoveObject { object: Name::new("cup1").unwrap(), to: Workspace::Sideboard }).unwrap();
    k.idle(45); // the old sighting ages past the next sweep's start
    k.must("look-around", &[]);
    assert_eq!(k.reference("cup1", "objLocation"), None, "not seen at the Stove: location forgotten");
    assert!(!k.believes("cup1", "onSurface"));
    assert!(k.believes("cup1", "isObject"), "the cup is still known, only lost");
    k.must("move", &["Stove", "Sideboard"]);
    k.must("look-around", &[]);
    assert_eq!(k.reference("cup1", "objLocation").as_deref(), Some("Sideboard"), "found where the person put it");
}

/// A sweep speaks for its end: a cup the camera saw at the start of the sweep
/// and a person carried off while the head looked elsewhere is not believed
/// where it was (soak: the goal reported while the cup was gone).
#[test]
fn a_cup_carried_off_during_the_sweep_after_the_camera_saw_it_is_forgotten() {
    let mut k = Kitchen::preset("make-drink");
    k.must("move", &["Sideboard", "Stove"]);
    let start_ns = k.world.time_ns();
    let mut look = k.start("look-around", &[]).unwrap();
    let index = |s: &Skill| match s {
        Skill::LookAround(l) => l.index(),
        other => panic!("not a sweep: {}", other.action_name()),
    };
    k.tick_until(&mut look, 600, |s| index(s) >= 2);
    let seen_ns = k.stm.object("cup1").and_then(|o| o.get("ivt.seen")).map(|p| p.stamp_ns);
    assert!(seen_ns.is_some_and(|t| t >= start_ns), "the sweep saw the cup: {seen_ns:?} vs {start_ns}");
    assert_eq!(k.reference("cup1", "objLocation").as_deref(), Some("Stove"));
    k.world.inject(Fault::MoveObject { object: Name::new("cup1").unwrap(), to: Workspace::Sideboard }).unwrap();
    assert_eq!(k.finish(&mut look, 900), Outcome::Ended(spoac_skills::Status::Succeeded));
    assert_eq!(k.reference("cup1", "objLocation"), None, "the glance at its last sighting found nothing");
    assert!(!k.believes("cup1", "onSurface"));
    // Control: a cup that stays is still believed where it is, and seen lately.
    let mut k = Kitchen::preset("make-drink");
    k.must("move", &["Sideboard", "Stove"]);
    k.must("look-around", &[]);
    let end_ns = k.world.time_ns();
    assert_eq!(k.reference("cup1", "objLocation").as_deref(), Some("Stove"));
    let seen_ns = k.stm.object("cup1").and_then(|o| o.get("ivt.seen")).map(|p| p.stamp_ns).unwrap();
    assert!(
        end_ns - seen_ns <= 1_000_000_000,
        "seen in the sweep's last second: {} ns before its end",
        end_ns - seen_ns
    );
}

/// Regression (issue 7): the same hand put a second object down on the first
/// one's place point, and physics flung the first one off the sideboard.
#[test]
fn two_objects_put_down_by_the_same_hand_stand_side_by_side() {
    let mut k = Kitchen::preset("holding-cup");
    believe_cup_in_right_hand(&mut k);
    k.must("put-down", &["cup1", "Sideboard", "rightHand"]);
    k.must("move", &["Sideboard", "Fridge"]);
    k.must("open-partial", &["Fridge", "rightHand"]);
    k.must("open-complete", &["Fridge", "leftHand"]);
    k.must("remove-from", &["applejuice", "Fridge", "rightHand"]);
    k.must("move", &["Fridge", "Sideboard"]);
    k.must("put-down", &["applejuice", "Sideboard", "rightHand"]);
    k.idle(30);
    assert_eq!(k.world.object_on("cup1"), Some(Surface::Sideboard));
    assert_eq!(k.world.object_on("applejuice"), Some(Surface::Sideboard));
    assert_eq!(k.world.object_on_top_of("applejuice"), None, "not stacked onto the cup");
    let (c, a) = (k.world.object_position("cup1").unwrap(), k.world.object_position("applejuice").unwrap());
    let apart = ((a[0] - c[0]).powi(2) + (a[1] - c[1]).powi(2)).sqrt();
    assert!(apart > 0.09, "side by side, not in one place: {apart} m apart ({c:?}, {a:?})");
}

/// check-door: at the fridge the head turns to the handle, and the
/// DoorPerceptor says how the door stands — shut, partially or completely open.
/// Positive control: without the DoorPerceptor in the chain nothing says so, and
/// the check fails with `TargetNotSeen` instead of guessing.
#[test]
fn check_door_finds_out_how_the_fridge_door_stands() {
    let door_perceptor = || spoac_perception::PerceptionChain::builtin("DoorPerceptor").unwrap();
    for (door, open, partial) in [("closed", false, false), ("partial", false, true), ("open", true, false)] {
        let layout = Layout::from_spec(&format!("at=Fridge,door={door}")).unwrap();
        let mut k = Kitchen::with(layout, "");
        k.chain.push(door_perceptor()).unwrap();
        k.idle(10);
        // Standing still with the head straight ahead, the camera has not seen the handle.
        k.stm.unset("Fridge", "objOpen");
        k.stm.unset("Fridge", "objPartialOpen");
        k.must("check-door", &["Fridge"]);
        assert_eq!(k.stm.bool("Fridge", "objOpen"), Some(open), "door {door}");
        assert_eq!(k.stm.bool("Fridge", "objPartialOpen"), Some(partial), "door {door}");
        let angle = k.world.fridge_door_angle();
        assert!((angle - Layout::from_spec(&format!("door={door}")).unwrap().door_rad).abs() < 0.05, "{angle}");
    }
    let mut k = Kitchen::with(Layout::from_spec("at=Fridge,door=open").unwrap(), "");
    assert_eq!(k.run("check-door", &["Fridge"], 300), failed(FailureReason::TargetNotSeen));
    assert_eq!(k.stm.value("Fridge", "objOpen"), None);
}

/// The door angles and the camera the skills work with are perception's: the
/// DoorPerceptor reads a door's state by the same angles the door skills open
/// and close it to, and CheckDoor aims the camera perception sees with.
#[test]
fn the_skills_and_perception_share_door_angles_and_camera() {
    use spoac_perception::kitchen;
    assert_eq!(spoac_skills::PARTIAL_OPEN_RAD, kitchen::PARTIAL_OPEN_RAD);
    assert_eq!(spoac_skills::COMPLETE_OPEN_RAD, kitchen::COMPLETE_OPEN_RAD);
    assert_eq!(spoac_skills::CLOSED_RAD, kitchen::CLOSED_RAD);
    assert_eq!(spoac_skills::body::CAMERA_FORWARD_M, kitchen::CAMERA_OFFSET[0]);
    assert_eq!(spoac_skills::body::CAMERA_HEIGHT_M, kitchen::CAMERA_OFFSET[2]);
    assert_eq!(kitchen::CAMERA_OFFSET[1], 0.0, "CheckDoor's gaze assumes a camera on the base's centre line");
}
