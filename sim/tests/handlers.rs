//! The perception chain in the simulated kitchen yields the STM facts of thesis 5.1.

mod common;

use common::*;
use spoac_ipc_schema::keys::ids;
use spoac_ipc_schema::{Detection, Name, RIGHT_HAND, SensorFrame, Value};
use spoac_memory::{DecayTable, Stm};
use spoac_perception::{ChainError, IVTPerceptor, PerceptionChain, PerceptionHandler, PlannerExport};
use spoac_sim::{Layout, Workspace, World, WorldConfig};

struct Robot {
    world: World,
    chain: PerceptionChain,
    stm: Stm,
}

impl Robot {
    fn new(layout: &str) -> Robot {
        let world = World::new(WorldConfig::with_layout(Layout::preset(layout).unwrap())).unwrap();
        let mut chain = PerceptionChain::thesis();
        let mut stm = Stm::new(DecayTable::default());
        chain.start(&mut stm, 0).unwrap();
        let mut robot = Robot { world, chain, stm };
        robot.perceive();
        robot
    }

    fn perceive(&mut self) {
        let frame = sense(&self.world);
        self.chain.perceive(&frame, &mut self.stm, frame.time_ns).unwrap();
    }

    fn reference(&self, id: &str, key: &str) -> Option<String> {
        self.stm.reference(id, key).map(|n| n.as_str().to_owned())
    }
}

#[test]
fn start_up_enters_the_robot_its_hands_and_the_workspaces() {
    let r = Robot::new("make-drink");
    for hand in ["rightHand", "leftHand"] {
        assert_eq!(r.stm.bool(hand, "isHand"), Some(true));
        assert_eq!(r.stm.bool(hand, "handEmpty"), Some(true));
        assert_eq!(r.stm.reference(hand, "hand.grip").unwrap().as_str(), "open");
    }
    for ws in ["Sideboard", "Stove", "Fridge", "DeliverNode"] {
        assert_eq!(r.stm.bool(ws, "isLocation"), Some(true), "{ws}");
        assert!(r.stm.vec3(ws, "base.pose").is_some());
        assert_eq!(r.stm.value(ws, "isObject"), None, "a workspace is not graspable");
    }
    assert_eq!(r.reference(ids::SELF, "robotLocation").as_deref(), Some("Sideboard"));
    assert!(r.stm.float("Stove", "surface.height").is_some() && r.stm.vec3("Stove", "surface.place").is_some());
    assert!(r.stm.vec3("Fridge", "shelf.point").is_some() && r.stm.vec3("Fridge", "door.hinge").is_some());
    assert_eq!(r.stm.float("Fridge", "door.angle"), Some(0.0));
    assert!(r.stm.vec3("Fridge", "door.handle").is_some());
    // Nothing seen yet from the sideboard looking ahead.
    assert!(!r.stm.contains("cup1") && !r.stm.contains("applejuice"));
}

#[test]
fn cup1_seen_from_the_stove_is_located_at_the_stove_and_on_a_surface() {
    let mut r = Robot::new("make-drink");
    go_to(&mut r.world, Workspace::Stove);
    r.perceive();
    assert_eq!(r.reference(ids::SELF, "robotLocation").as_deref(), Some("Stove"));
    let cup = r.world.object_position("cup1").unwrap();
    look(&mut r.world, cup);
    r.perceive();
    assert_eq!(r.stm.bool("cup1", "isObject"), Some(true));
    assert_eq!(r.reference("cup1", "objLocation").as_deref(), Some("Stove"));
    assert_eq!(r.stm.bool("cup1", "onSurface"), Some(true));
    assert_eq!(r.stm.value("cup1", "onTopOf"), None);
    assert_eq!(r.reference("cup1", "ivt.name").as_deref(), Some("cup"));
    assert_eq!(r.reference("cup1", "ivt.color").as_deref(), Some("blue"));
    assert_eq!(r.stm.bool("cup1", "ivt.seen"), Some(true));
    assert!(dist(r.stm.vec3("cup1", "ivt.world_point").unwrap(), cup) < 0.05);
}

#[test]
fn robot_location_is_unknown_between_workspaces() {
    let mut r = Robot::new("make-drink");
    let mut cmd = hold(&r.world);
    cmd.base.mode = spoac_ipc_schema::BaseMode::GoTo;
    cmd.base.target = Workspace::Stove.standing_pose();
    run(&mut r.world, &cmd, 75);
    r.perceive();
    assert_eq!(r.stm.value(ids::SELF, "robotLocation"), None);
    assert!(r.stm.vec3(ids::SELF, "base.pose").unwrap()[0] > 0.5);
}

#[test]
fn the_apple_juice_is_perceived_only_once_the_door_is_open_and_the_camera_looks_in() {
    let mut r = Robot::new("make-drink");
    go_to(&mut r.world, Workspace::Fridge);
    let juice = r.world.object_position("applejuice").unwrap();
    look(&mut r.world, juice);
    r.perceive();
    assert!(!r.stm.contains("applejuice"), "the door is closed");
    open_fridge(&mut r.world);
    r.perceive();
    assert!(r.stm.float("Fridge", "door.angle").unwrap() > 1.5);
    look(&mut r.world, juice);
    r.perceive();
    assert_eq!(r.stm.bool("applejuice", "isObject"), Some(true));
    assert_eq!(r.reference("applejuice", "objLocation").as_deref(), Some("Fridge"));
    assert_eq!(r.stm.bool("applejuice", "onSurface"), Some(true), "on the fridge shelf");
    assert_eq!(r.reference("applejuice", "ivt.name").as_deref(), Some("applejuice"));
}

#[test]
fn stacked_cups_give_on_top_of() {
    let mut r = Robot::new("stacked");
    go_to(&mut r.world, Workspace::Stove);
    let cup = r.world.object_position("cup1").unwrap();
    look(&mut r.world, cup);
    for _ in 0..3 {
        r.world.step(&hold(&r.world));
        r.perceive();
    }
    assert_eq!(r.reference("cup2", "onTopOf").as_deref(), Some("cup1"));
    assert_eq!(r.stm.value("cup2", "onSurface"), None);
    assert_eq!(r.stm.bool("cup1", "onSurface"), Some(true));
    assert_eq!(r.stm.value("cup1", "onTopOf"), None);
    assert_eq!(r.reference("cup2", "objLocation").as_deref(), Some("Stove"));
}

/// Soak: cup2 slipped from the hand back onto cup1, a grasp of cup1 then could
/// not see it under cup2 and forgot where it was, and no plan was left. A cup
/// seen resting on the top of where cup1 was last seen is held up by cup1:
/// cup1 is where cup2 is.
#[test]
fn a_cup_hidden_under_a_stacked_one_is_where_the_one_on_top_is() {
    let mut r = Robot::new("stacked");
    go_to(&mut r.world, Workspace::Stove);
    let cup = r.world.object_position("cup1").unwrap();
    look(&mut r.world, cup);
    for _ in 0..3 {
        r.world.step(&hold(&r.world));
        r.perceive();
    }
    assert_eq!(r.reference("cup1", "objLocation").as_deref(), Some("Stove"));
    // The grasp's negative evidence; the camera cannot see cup1 now.
    for key in ["objLocation", "onSurface", "onTopOf"] {
        r.stm.unset("cup1", key);
    }
    r.world.inject(spoac_sim::Fault::Hide { object: Name::new("cup1").unwrap() }).unwrap();
    r.world.step(&hold(&r.world));
    r.perceive();
    assert!(sense(&r.world).detections().iter().all(|d| d.id != "cup1"), "cup1 is not seen");
    assert_eq!(r.reference("cup2", "onTopOf").as_deref(), Some("cup1"));
    assert_eq!(r.reference("cup1", "objLocation").as_deref(), Some("Stove"), "under cup2, at the Stove");
    assert_eq!(r.stm.bool("cup1", "onSurface"), Some(true), "standing on the stove, as last seen");
    // Control: with cup2 gone from the top, nothing speaks for cup1.
    let mut r = Robot::new("stacked");
    go_to(&mut r.world, Workspace::Stove);
    look(&mut r.world, cup);
    for _ in 0..3 {
        r.world.step(&hold(&r.world));
        r.perceive();
    }
    r.stm.unset("cup1", "objLocation");
    r.world.inject(spoac_sim::Fault::Hide { object: Name::new("cup1").unwrap() }).unwrap();
    r.world
        .inject(spoac_sim::Fault::MoveObject { object: Name::new("cup2").unwrap(), to: Workspace::Sideboard })
        .unwrap();
    r.world.step(&hold(&r.world));
    r.perceive();
    assert_eq!(r.reference("cup1", "objLocation"), None);
}

#[test]
fn an_object_believed_in_hand_is_not_relocated() {
    let mut stm = Stm::new(DecayTable::default());
    stm.set("cup1", "inHand", Value::Ref(Name::new("rightHand").unwrap()), 0).unwrap();
    stm.set("cup1", "isObject", Value::Bool(true), 0).unwrap();
    let mut frame = SensorFrame::EMPTY;
    frame.base.pose = Workspace::Stove.standing_pose();
    frame
        .push_detection(Detection {
            id: Name::new("cup1").unwrap(),
            class: Name::new("cup").unwrap(),
            colour: Name::new("blue").unwrap(),
            world_point: [2.0, 1.85, 0.95],
            size: [0.08, 0.08, 0.1],
            confidence: 0.9,
        })
        .unwrap();
    let mut ivt = IVTPerceptor::new();
    ivt.perceive(&frame, &mut stm, 10).unwrap();
    assert_eq!(stm.value("cup1", "objLocation"), None);
    assert_eq!(stm.value("cup1", "ivt.world_point"), None);
    // Once put down (inHand removed), the next sighting locates it again.
    stm.unset("cup1", "inHand");
    ivt.perceive(&frame, &mut stm, 20).unwrap();
    assert_eq!(stm.reference("cup1", "objLocation").unwrap().as_str(), "Stove");
}

#[test]
fn an_object_seen_on_the_floor_loses_its_location_and_its_surface_at_once_and_is_on_the_floor() {
    let mut stm = Stm::new(DecayTable::default());
    let mut frame = SensorFrame::EMPTY;
    frame.base.pose = Workspace::Sideboard.standing_pose();
    let juice = |z: f32| Detection {
        id: Name::new("applejuice").unwrap(),
        class: Name::new("applejuice").unwrap(),
        colour: Name::new("green").unwrap(),
        world_point: [0.1, 1.6, z],
        size: [0.07, 0.07, 0.2],
        confidence: 0.9,
    };
    let mut chain = PerceptionChain::from_names(&["IVTPerceptor", "RelativePositionPerceptor"]).unwrap();
    // On the sideboard: located there, on a surface.
    frame.push_detection(juice(0.90 + 0.1)).unwrap();
    chain.perceive(&frame, &mut stm, 10).unwrap();
    assert_eq!(stm.reference("applejuice", "objLocation").unwrap().as_str(), "Sideboard");
    assert_eq!(stm.value("applejuice", "onSurface"), Some(Value::Bool(true)));
    // It fell: seen on the floor in front of the sideboard, from the same spot.
    frame.clear_lists();
    frame.push_detection(juice(0.1)).unwrap();
    chain.perceive(&frame, &mut stm, 20).unwrap();
    assert_eq!(stm.value("applejuice", "objLocation"), None, "a fallen object is at no workspace");
    assert_eq!(stm.value("applejuice", "onSurface"), None);
    assert_eq!(stm.value("applejuice", "isObject"), Some(Value::Bool(true)), "still known as an object");
    assert_eq!(stm.value("applejuice", "onFloor"), Some(Value::Bool(true)), "known to lie on the floor");
    // Put back (by the operator, say): on a surface again, and no longer on the floor.
    frame.clear_lists();
    frame.push_detection(juice(0.90 + 0.1)).unwrap();
    chain.perceive(&frame, &mut stm, 30).unwrap();
    assert_eq!(stm.value("applejuice", "onFloor"), None);
    assert_eq!(stm.reference("applejuice", "objLocation").unwrap().as_str(), "Sideboard");
}

#[test]
fn a_held_cup_is_not_detected_and_keeps_its_last_facts() {
    let mut r = Robot::new("holding-cup");
    r.stm.set("cup1", "inHand", Value::Ref(Name::new("rightHand").unwrap()), 0).unwrap();
    let at = r.world.hand_position(RIGHT_HAND);
    look(&mut r.world, at);
    r.perceive();
    assert!(sense(&r.world).detections().iter().all(|d| d.id != "cup1"));
    assert_eq!(r.stm.value("cup1", "objLocation"), None);
}

#[test]
fn a_disabled_handler_does_not_run_and_a_slowed_one_runs_every_n_ticks() {
    let mut chain =
        PerceptionChain::from_names(&["SelfPerceptor", "LocationPerceptor:off", "IVTPerceptor:every=3"]).unwrap();
    let world = World::new(WorldConfig::default()).unwrap();
    let mut stm = Stm::new(DecayTable::default());
    chain.start(&mut stm, 0).unwrap();
    let frame = sense(&world);
    for tick in 0..9 {
        chain.perceive(&frame, &mut stm, tick).unwrap();
    }
    assert_eq!(chain.runs("SelfPerceptor"), Some(9));
    assert_eq!(chain.runs("LocationPerceptor"), Some(0));
    assert_eq!(chain.runs("IVTPerceptor"), Some(3));
    assert_eq!(stm.value("Fridge", "door.angle"), None, "LocationPerceptor is off");
    chain.set_enabled("LocationPerceptor", true).unwrap();
    chain.perceive(&frame, &mut stm, 9).unwrap();
    assert!(stm.value("Fridge", "door.angle").is_some());
    assert!(matches!(chain.set_period("IVTPerceptor", 0), Err(ChainError::ZeroPeriod { .. })));
    assert!(matches!(chain.set_enabled("PlannerExport", true), Err(ChainError::NotInChain { .. })));
}

#[test]
fn the_export_handler_raises_its_flag_and_calls_its_sink_each_time_it_runs() {
    let mut chain = PerceptionChain::from_names(&["SelfPerceptor", "PlanNetworkPerceptionHandler:every=2"]).unwrap();
    let calls = std::sync::Arc::new(std::sync::atomic::AtomicU64::new(0));
    let seen = calls.clone();
    chain.handler_mut::<PlannerExport>().unwrap().set_sink(Box::new(move |stm: &Stm, _| {
        assert!(stm.contains(ids::SELF));
        seen.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    }));
    let world = World::new(WorldConfig::default()).unwrap();
    let mut stm = Stm::new(DecayTable::default());
    chain.start(&mut stm, 0).unwrap();
    let frame = sense(&world);
    let mut requests = 0;
    for tick in 0..10 {
        chain.perceive(&frame, &mut stm, tick).unwrap();
        requests += u32::from(chain.take_export_request());
    }
    assert_eq!(requests, 5);
    assert_eq!(calls.load(std::sync::atomic::Ordering::Relaxed), 5);
    assert!(!chain.take_export_request(), "taken");
}

#[test]
fn a_full_stm_is_reported_and_the_other_handlers_still_run() {
    let mut stm = Stm::new(DecayTable::default());
    for i in 0..spoac_ipc_schema::STM_MAX_OBJECTS {
        stm.set(&format!("junk{i}"), "k", Value::Int(0), 0).unwrap();
    }
    let mut chain = PerceptionChain::from_names(&["LocationPerceptor", "PlannerExport"]).unwrap();
    let world = World::new(WorldConfig::default()).unwrap();
    let err = chain.perceive(&sense(&world), &mut stm, 1).unwrap_err();
    assert_eq!(err.handler, "LocationPerceptor");
    assert!(err.to_string().contains("full"), "{err}");
    assert!(chain.take_export_request(), "PlannerExport ran after the failure");
    assert_eq!(chain.error_count(), 1);
}
