use spoac_sim::{GroundTruth, ObjectTruth};

use super::*;

fn object(id: &str, surface: &str) -> ObjectTruth {
    ObjectTruth {
        id: id.into(),
        position: Some([0.0, 1.85, 0.95]),
        surface: Some(surface.into()),
        workspace: Some(surface.into()),
        on_top_of: None,
        held_by: None,
        handed_over: false,
        hidden: false,
    }
}

fn truth(objects: Vec<ObjectTruth>, door: f32) -> GroundTruth {
    GroundTruth {
        tick: 1,
        time_s: 0.1,
        seed: 0,
        layout: "variant".into(),
        base_pose: [0.0, 1.3, 1.57],
        robot_location: Some("Sideboard".into()),
        fridge_door_angle: door,
        fridge_door_blocked: false,
        hands: Vec::new(),
        objects,
    }
}

#[test]
fn the_world_check_follows_the_variants_task() {
    let one = Variant::default();
    let done = truth(vec![object("cup1", "Sideboard"), object("applejuice", "Sideboard")], 0.0);
    assert!(world_problems(&done, &one).is_empty());
    let open = truth(vec![object("cup1", "Sideboard"), object("applejuice", "Sideboard")], 0.8);
    assert!(world_problems(&open, &one)[0].contains("fridge door"));
    let two = Variant::parse("cups=2,stacked,juice=no").unwrap();
    // No juice in this kitchen: the door does not matter, cup2 does.
    let half = truth(vec![object("cup1", "Sideboard"), object("cup2", "Stove")], 0.8);
    let problems = world_problems(&half, &two);
    assert_eq!(problems.len(), 1, "{problems:?}");
    assert!(problems[0].contains("cup2 is on Stove"));
}

#[test]
fn task_variants_are_seeded_and_leave_the_hands_empty_unless_asked() {
    assert_eq!(task_variant(3, 1, false), task_variant(3, 1, false));
    assert!((0..200).all(|i| task_variant(5, i, false).hold.is_none()));
    assert!((0..200).any(|i| task_variant(5, i, true).hold.is_some()));
}
