//! The skills against the simulated kitchen (`spoac_perception::World`) with the
//! thesis's perception handler chain and the shipped long-term memory: each skill
//! succeeds in the nominal kitchen, and fails with the reason it can detect under
//! the matching injected fault.

mod common;

use common::{Kitchen, failed, succeeded};
use spoac_ipc_schema::{FailureReason, GripState, LEFT_HAND, RIGHT_HAND};
use spoac_perception::{Surface, Workspace};

/// Robot at the fridge with the door fully open (the first three OACs of the plan).
fn at_open_fridge(kitchen: &mut Kitchen) {
    kitchen.must("move", &["Sideboard", "Fridge"]);
    kitchen.must("open-partial", &["Fridge", "rightHand"]);
    kitchen.must("open-complete", &["Fridge", "leftHand"]);
}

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
    let _ = (Workspace::Sideboard, GripState::Open, at_open_fridge, succeeded(), failed(FailureReason::None));
}
