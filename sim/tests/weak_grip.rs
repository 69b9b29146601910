//! The weak-grip fault (`weak-grip:<hand>:<class>:<probability>`): its spec, and
//! in the world one hand's grasps of one class slipping with a seeded probability.

mod common;

use common::*;
use spoac_ipc_schema::{GripState, LEFT_HAND, Name, RIGHT_HAND};
use spoac_sim::{
    Fault, FaultError, FaultSchedule, FaultSpecErrorKind, Layout, MAX_WEAK_GRIPS, ObjectSpec, Placement, Shape,
    Surface, WEAK_GRIP_SLIP_TICKS, Workspace, World, WorldConfig, WorldError,
};

fn name(s: &str) -> Name {
    Name::new(s).unwrap()
}

fn entries(spec: &str) -> Vec<(u64, Fault)> {
    FaultSchedule::parse(spec).unwrap().entries().iter().map(|e| (e.tick, e.fault)).collect()
}

fn world(seed: u64, faults: &str) -> World {
    let config = WorldConfig { seed, faults: FaultSchedule::parse(faults).unwrap(), ..WorldConfig::default() };
    World::new(config).unwrap()
}

// ---- the spec ----

#[test]
fn a_weak_grip_parses_with_a_hand_or_for_either_hand_and_a_range_ends_it() {
    assert_eq!(
        entries("weak-grip:left:cup:0.8@0s"),
        vec![(0, Fault::WeakGrip { hand: Some(LEFT_HAND), class: name("cup"), probability: 0.8 })]
    );
    assert_eq!(
        entries("weak-grip:left:cup:0.8@0s-600s"),
        vec![
            (0, Fault::WeakGrip { hand: Some(LEFT_HAND), class: name("cup"), probability: 0.8 }),
            (18_000, Fault::EndWeakGrip { hand: Some(LEFT_HAND), class: name("cup") }),
        ]
    );
    assert_eq!(
        entries(" weak-grip:right:applejuice:1@2s , weak-grip:cup:0@90t"),
        vec![
            (60, Fault::WeakGrip { hand: Some(RIGHT_HAND), class: name("applejuice"), probability: 1.0 }),
            (90, Fault::WeakGrip { hand: None, class: name("cup"), probability: 0.0 }),
        ]
    );
}

#[test]
fn a_weak_grip_round_trips_through_its_text() {
    let faults = [
        Fault::WeakGrip { hand: Some(LEFT_HAND), class: name("cup"), probability: 0.8 },
        Fault::WeakGrip { hand: Some(RIGHT_HAND), class: name("applejuice"), probability: 1.0 },
        Fault::WeakGrip { hand: None, class: name("cup"), probability: 0.0 },
        Fault::WeakGrip { hand: None, class: name("cup"), probability: 0.123_456_79 },
    ];
    for fault in faults {
        let text = fault.to_string();
        assert_eq!(entries(&format!("{text}@1s")), vec![(30, fault)], "{text}");
    }
    assert_eq!(faults[0].to_string(), "weak-grip:left:cup:0.8");
    assert_eq!(faults[2].to_string(), "weak-grip:cup:0");
    assert_eq!(
        Fault::EndWeakGrip { hand: Some(RIGHT_HAND), class: name("cup") }.to_string(),
        "end-weak-grip:right:cup"
    );
    assert_eq!(Fault::EndWeakGrip { hand: None, class: name("cup") }.to_string(), "end-weak-grip:cup");
}

#[test]
fn malformed_weak_grips_name_the_column_and_the_problem() {
    let cases: &[(&str, usize, &str)] = &[
        ("weak-grip:middle:cup:0.5@0s", 11, "unknown hand `middle`: expected left or right"),
        ("weak-grip::cup:0.5@0s", 11, "unknown hand ``"),
        ("weak-grip:left:0.5@0s", 16, "`weak-grip` needs an object class"),
        ("weak-grip:left::0.5@0s", 16, "`weak-grip` needs an object class"),
        ("weak-grip:left@0s", 15, "`weak-grip` needs an object class"),
        ("weak-grip@0s", 10, "`weak-grip` needs an object class"),
        ("weak-grip:0.5@0s", 11, "`weak-grip` needs an object class"),
        ("weak-grip:left:cup@0s", 19, "`weak-grip` needs a probability"),
        ("weak-grip:cup@0s", 14, "`weak-grip` needs a probability"),
        ("weak-grip:left:cup:1.5@0s", 20, "bad number `1.5`: expected a probability, 0 to 1"),
        ("weak-grip:left:cup:-0.1@0s", 20, "bad number `-0.1`: expected a probability"),
        ("weak-grip:left:cup:often@0s", 20, "bad number `often`: expected a probability"),
        ("weak-grip:left:cup:NaN@0s", 20, "bad number `NaN`"),
        ("weak-grip:left:cup:@0s", 20, "bad number ``"),
        ("weak-grip:cup:2@0s", 15, "bad number `2`"),
        ("weak-grip:left:cup:0.5:x@0s", 24, "unexpected argument `x` for `weak-grip`"),
        ("weak-grip:cup:0.5:x@0s", 19, "unexpected argument `x` for `weak-grip`"),
        ("weak-grip:left:a_class_name_that_is_far_too_long:0.5@0s", 16, "longer than 31 bytes"),
        ("weak-grip:left:cup:0.5@5s-2s", 27, "not after its start"),
        ("hide:cup1@1s, weak-grip:left:cüp:x@1s", 34, "bad number `x`"),
    ];
    for (spec, column, message) in cases {
        let err = FaultSchedule::parse(spec).expect_err(spec);
        assert_eq!(err.column, *column, "{spec}: {err}");
        assert!(err.to_string().contains(message), "{spec}: {err}");
    }
    let err = FaultSchedule::parse("weak-grip:middle:cup:0.5@0s").unwrap_err();
    assert_eq!(err.kind, FaultSpecErrorKind::UnknownHand { name: "middle".to_owned() });
    assert_eq!(err.entry, "weak-grip:middle:cup:0.5@0s");
    // The lists of fault names know it.
    let unknown = FaultSchedule::parse("weak-grasp:left:cup:1@0s").unwrap_err().to_string();
    assert!(unknown.contains("confuse or weak-grip"), "{unknown}");
    let instant = FaultSchedule::parse("slip@0s-1s").unwrap_err().to_string();
    assert!(instant.contains("weak-grip"), "{instant}");
}

// ---- in the world ----

/// Grasps cup1 (on the stove) with hand `h` and lifts it 15 cm: whether the
/// hand still holds it then.
fn grasp_and_lift_cup1(w: &mut World, h: usize) -> bool {
    go_to(w, Workspace::Stove);
    let cup = w.object_position("cup1").unwrap();
    reach(w, h, cup);
    grip(w, h, true);
    assert_eq!(w.held_by(h), Some("cup1"), "the fingers closed on the cup");
    assert_eq!(w.grip(h), GripState::ClosedOnObject);
    reach(w, h, [cup[0], cup[1], cup[2] + 0.15]);
    w.held_by(h) == Some("cup1")
}

#[test]
fn a_certain_weak_grip_of_the_left_hand_on_cups_loses_the_cup_while_lifting() {
    let mut w = world(1, "weak-grip:left:cup:1@0s");
    assert_eq!(w.weak_grip(LEFT_HAND, "cup"), 0.0, "not before the first step");
    idle(&mut w, 1);
    assert_eq!(w.weak_grip(LEFT_HAND, "cup"), 1.0);
    assert_eq!(w.weak_grip(RIGHT_HAND, "cup"), 0.0);
    assert_eq!(w.weak_grip(LEFT_HAND, "applejuice"), 0.0);
    let start = w.object_position("cup1").unwrap();
    assert!(!grasp_and_lift_cup1(&mut w, LEFT_HAND), "the left hand lost the cup");
    assert_eq!(w.grip(LEFT_HAND), GripState::ClosedEmpty, "the fingers report closing on nothing");
    idle(&mut w, 60);
    assert_eq!(w.object_on("cup1"), Some(Surface::Stove), "fell back onto the stove: {}", w.truth().to_json());
    let end = w.object_position("cup1").unwrap();
    assert!(dist(start, end) < 0.05, "where it was lifted from: {start:?} → {end:?}");
    assert_eq!(w.fault_counts(), (1, 0));
}

#[test]
fn the_slip_comes_a_few_ticks_after_the_fingers_close_while_they_report_the_object() {
    let mut w = world(1, "weak-grip:left:cup:1@0s");
    go_to(&mut w, Workspace::Stove);
    let cup = w.object_position("cup1").unwrap();
    reach(&mut w, LEFT_HAND, cup);
    let mut cmd = hold(&w);
    cmd.hands[LEFT_HAND].grip = spoac_ipc_schema::GripCommand::Close;
    w.step(&cmd);
    run_until(&mut w, &cmd, 30, "close", |w| w.grip(LEFT_HAND) != GripState::Moving);
    // The frames from closing until the slip show the object in the hand...
    for tick in 0..WEAK_GRIP_SLIP_TICKS {
        assert_eq!(sense(&w).hands[LEFT_HAND].grip, GripState::ClosedOnObject, "tick {tick} after closing");
        assert_eq!(w.held_by(LEFT_HAND), Some("cup1"));
        idle(&mut w, 1);
    }
    // ...then the fingers close on nothing.
    assert_eq!(sense(&w).hands[LEFT_HAND].grip, GripState::ClosedEmpty);
    assert_eq!(w.held_by(LEFT_HAND), None);
}

#[test]
fn the_other_hand_and_a_zero_probability_keep_the_cup() {
    let mut w = world(1, "weak-grip:left:cup:1@0s");
    assert!(grasp_and_lift_cup1(&mut w, RIGHT_HAND), "the right hand is not weak");
    idle(&mut w, 30);
    assert_eq!(w.held_by(RIGHT_HAND), Some("cup1"));

    let mut w = world(1, "weak-grip:left:cup:0@0s");
    assert!(grasp_and_lift_cup1(&mut w, LEFT_HAND), "p = 0: the left keeps it");
    idle(&mut w, 30);
    assert_eq!(w.held_by(LEFT_HAND), Some("cup1"));
}

#[test]
fn a_weak_grip_without_a_hand_applies_to_both_and_its_range_ends_it() {
    let mut w = world(1, "weak-grip:cup:1@0s");
    assert!(!grasp_and_lift_cup1(&mut w, RIGHT_HAND), "either hand");

    let mut w = world(1, "weak-grip:left:cup:1@0s-1s");
    idle(&mut w, 1);
    assert_eq!(w.weak_grip(LEFT_HAND, "cup"), 1.0);
    assert!(grasp_and_lift_cup1(&mut w, LEFT_HAND), "over before the grasp (tick {})", w.tick());
    assert_eq!(w.weak_grip(LEFT_HAND, "cup"), 0.0);

    // The largest probability of those that apply counts; ending one leaves the other.
    let mut w = world(1, "weak-grip:cup:0.3@0s,weak-grip:left:cup:0.8@0s");
    idle(&mut w, 1);
    assert_eq!((w.weak_grip(LEFT_HAND, "cup"), w.weak_grip(RIGHT_HAND, "cup")), (0.8, 0.3));
    w.inject(Fault::EndWeakGrip { hand: Some(LEFT_HAND), class: name("cup") }).unwrap();
    assert_eq!(w.weak_grip(LEFT_HAND, "cup"), 0.3);
    w.inject(Fault::WeakGrip { hand: None, class: name("cup"), probability: 0.6 }).unwrap();
    assert_eq!(w.weak_grip(LEFT_HAND, "cup"), 0.6, "the same hand and class replaces");
}

/// `grasps` grasps of cup1 by the left hand in place (close, wait past the slip,
/// open): whether each one slipped.
fn slips(seed: u64, faults: &str, grasps: usize) -> Vec<bool> {
    let mut w = world(seed, faults);
    go_to(&mut w, Workspace::Stove);
    let cup = w.object_position("cup1").unwrap();
    reach(&mut w, LEFT_HAND, cup);
    (0..grasps)
        .map(|n| {
            grip(&mut w, LEFT_HAND, true);
            assert_eq!(w.grip(LEFT_HAND), GripState::ClosedOnObject, "grasp {n} closed on the cup");
            idle(&mut w, u64::from(WEAK_GRIP_SLIP_TICKS) + 1);
            let slipped = w.held_by(LEFT_HAND).is_none();
            grip(&mut w, LEFT_HAND, false);
            idle(&mut w, 2);
            slipped
        })
        .collect()
}

#[test]
fn an_even_weak_grip_slips_about_half_the_grasps_the_same_for_the_same_seed() {
    const GRASPS: usize = 120;
    let first = slips(7, "weak-grip:left:cup:0.5@0s", GRASPS);
    let count = first.iter().filter(|&&s| s).count();
    // Binomial(120, 0.5): σ ≈ 5.5; ±4σ.
    assert!((38..=82).contains(&count), "{count} of {GRASPS} slipped");
    assert_eq!(slips(7, "weak-grip:left:cup:0.5@0s", GRASPS), first, "the same seed, the same slips");
    assert_ne!(slips(8, "weak-grip:left:cup:0.5@0s", GRASPS), first, "another seed, other slips");
}

fn layout_with_boxes(boxes: usize) -> Layout {
    let mut layout = Layout::make_drink();
    for i in 0..boxes {
        layout.objects.push(ObjectSpec {
            id: Name::new(&format!("box{i}")).unwrap(),
            class: Name::new(&format!("boxclass{i}")).unwrap(),
            colour: name("green"),
            size: [0.06, 0.06, 0.1],
            mass_kg: 0.2,
            shape: Shape::Box,
            placement: Placement::OnSurface { surface: Surface::Sideboard, x: 1.0 + 0.15 * i as f32, y: 2.8 },
        });
    }
    layout
}

#[test]
fn more_weak_grips_than_the_set_holds_are_refused_up_front_and_at_inject() {
    let layout = layout_with_boxes(4);
    let classes: Vec<String> = layout.objects.iter().map(|o| o.class.to_string()).collect();
    let mut keys = Vec::new();
    for class in &classes {
        for hand in ["", "left:", "right:"] {
            keys.push(format!("weak-grip:{hand}{class}:0.5"));
        }
    }
    assert!(keys.len() > MAX_WEAK_GRIPS);
    let config = |spec: &str| WorldConfig {
        faults: FaultSchedule::parse(spec).unwrap(),
        ..WorldConfig::with_layout(layout.clone())
    };
    // As many as fit, all at once.
    let fitting: Vec<String> = keys[..MAX_WEAK_GRIPS].iter().map(|k| format!("{k}@0s")).collect();
    World::new(config(&fitting.join(","))).unwrap();
    // One more at the same time: refused, naming it.
    let too_many = format!("{},{}@1s", fitting.join(","), keys[MAX_WEAK_GRIPS]);
    let err = World::new(config(&too_many)).unwrap_err();
    assert!(matches!(err, WorldError::TooManyWeakGrips { tick: 30, .. }), "{err}");
    assert!(err.to_string().contains(&keys[MAX_WEAK_GRIPS]), "{err}");
    // One after another, with ranges that end them, more than fit: accepted.
    let in_turn: Vec<String> = keys.iter().enumerate().map(|(i, k)| format!("{k}@{i}s-{}s", i + 1)).collect();
    World::new(config(&in_turn.join(","))).unwrap();
    // Setting the same hand and class again takes no second place.
    let again: Vec<String> = (0..2 * MAX_WEAK_GRIPS).map(|i| format!("{}@{i}t", keys[0])).collect();
    World::new(config(&again.join(","))).unwrap();

    // At inject: the full set refuses a new one, never panics, and keeps its grips.
    let mut w = World::new(config("")).unwrap();
    for key in &keys[..MAX_WEAK_GRIPS] {
        let fault = FaultSchedule::parse(&format!("{key}@0s")).unwrap().entries()[0].fault;
        w.inject(fault).unwrap();
    }
    let extra = FaultSchedule::parse(&format!("{}@0s", keys[MAX_WEAK_GRIPS])).unwrap().entries()[0].fault;
    assert_eq!(w.inject(extra), Err(FaultError::TooManyWeakGrips));
    let first = FaultSchedule::parse(&format!("{}@0s", keys[0])).unwrap().entries()[0].fault;
    w.inject(first).expect("replacing one in force still works");
    // And schedule() refuses, changing nothing, what would overflow the set.
    let err = w.schedule(&FaultSchedule::parse(&format!("{}@1s", keys[MAX_WEAK_GRIPS])).unwrap()).unwrap_err();
    assert!(matches!(err, WorldError::TooManyWeakGrips { .. }), "{err}");
    w.inject(Fault::EndWeakGrip { hand: None, class: layout.objects[0].class }).unwrap();
    w.schedule(&FaultSchedule::parse(&format!("{}@1s", keys[MAX_WEAK_GRIPS])).unwrap()).unwrap();
}

#[test]
fn a_weak_grip_of_a_class_the_layout_lacks_is_refused() {
    let config = WorldConfig {
        faults: FaultSchedule::parse("weak-grip:left:teapot:0.5@1s").unwrap(),
        ..WorldConfig::with_layout(Layout::preset("stacked").unwrap())
    };
    let err = World::new(config).unwrap_err();
    assert!(matches!(err, WorldError::UnknownFaultClass { tick: 30, .. }), "{err}");
    assert!(err.to_string().contains("teapot") && err.to_string().contains("stacked"), "{err}");
    let mut w = world(1, "");
    let teapot = Fault::WeakGrip { hand: Some(LEFT_HAND), class: name("teapot"), probability: 0.5 };
    assert_eq!(w.inject(teapot), Err(FaultError::UnknownClass(name("teapot"))));
    let err = w.schedule(&FaultSchedule::parse("weak-grip:teapot:1@0s").unwrap()).unwrap_err();
    assert!(matches!(err, WorldError::UnknownFaultClass { .. }), "{err}");
}
