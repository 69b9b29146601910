//! The scene, frames and logs built from the real simulator's ground truth and an
//! STM snapshot: truth and belief entities, stale beliefs, the fridge door.

use foxglove::messages::{Color, SceneEntity, SceneUpdate};
use spoac_ipc_schema::keys::{self, ids};
use spoac_ipc_schema::{Name, StmSnapshot, Value};
use spoac_sim::{GroundTruth, Layout, World, WorldConfig};
use spoac_view::{BASE_FRAME, BELIEF_COLOUR, STALE_BELIEF_COLOUR, TRUTH_COLOUR, WORLD_FRAME, frames, scene};

const NOW_NS: u64 = 10_000_000_000;

fn make_drink_truth() -> GroundTruth {
    World::new(WorldConfig::with_layout(Layout::make_drink())).unwrap().truth()
}

fn name(s: &str) -> Name {
    Name::new(s).unwrap()
}

/// STM believing cup1 at `at`, perceived `age_ns` before the snapshot, with a
/// one-second horizon.
fn snapshot_with_cup_at(at: [f32; 3], age_ns: u64) -> Box<StmSnapshot> {
    let mut snapshot = StmSnapshot::new_boxed();
    snapshot.timestamp_ns = NOW_NS;
    let cup = snapshot.push_object(name("cup1")).unwrap();
    cup.set(name(keys::IS_OBJECT), Value::Bool(true), 0, 0).unwrap();
    cup.set(name(keys::IVT_WORLD_POINT), Value::Vec3(at), NOW_NS - age_ns, 1_000).unwrap();
    cup.set(name(keys::OBJ_LOCATION), Value::Ref(name(ids::SIDEBOARD)), NOW_NS - age_ns, 1_000).unwrap();
    snapshot
}

fn entity<'a>(scene: &'a SceneUpdate, id: &str) -> &'a SceneEntity {
    let found: Vec<_> = scene.entities.iter().filter(|e| e.id == id).collect();
    assert_eq!(found.len(), 1, "one entity {id} in {:?}", scene.entities.iter().map(|e| &e.id).collect::<Vec<_>>());
    found[0]
}

/// Position and colour of the entity's one body (a cylinder for a cup).
fn body(e: &SceneEntity) -> ([f64; 3], Color) {
    let (pose, color) = match (e.cylinders.first(), e.cubes.first()) {
        (Some(c), _) => (c.pose.unwrap(), c.color.unwrap()),
        (None, Some(c)) => (c.pose.unwrap(), c.color.unwrap()),
        _ => panic!("{} has no body", e.id),
    };
    let p = pose.position.unwrap();
    ([p.x, p.y, p.z], color)
}

fn rgba(c: Color) -> [f64; 4] {
    [c.r, c.g, c.b, c.a]
}

fn close(a: [f64; 3], b: [f32; 3]) -> bool {
    a.iter().zip(b).all(|(a, b)| (a - f64::from(b)).abs() < 1e-4)
}

#[test]
fn truth_and_belief_of_a_cup_believed_elsewhere_are_two_entities_in_two_colours() {
    let truth = make_drink_truth();
    let cup_truth = truth.object("cup1").unwrap().position.unwrap();
    let believed = [0.1, 1.9, 0.95];
    let snapshot = snapshot_with_cup_at(believed, 100_000_000);
    let update = scene(&truth, Some(&snapshot), NOW_NS);

    let (truth_at, truth_colour) = body(entity(&update, "truth/cup1"));
    let (belief_at, belief_colour) = body(entity(&update, "belief/cup1"));
    assert!(close(truth_at, cup_truth), "{truth_at:?} vs {cup_truth:?}");
    assert!(close(belief_at, believed), "{belief_at:?} vs {believed:?}");
    assert!(truth_at[0] > 1.5, "the simulator's cup is on the Stove");
    assert_eq!(rgba(truth_colour), TRUTH_COLOUR);
    assert_eq!(rgba(belief_colour), BELIEF_COLOUR);
    assert_ne!(TRUTH_COLOUR, BELIEF_COLOUR);

    let label = &entity(&update, "belief/cup1").texts[0].text;
    assert!(label.starts_with("cup1"), "{label}");
    assert_eq!(entity(&update, "truth/cup1").texts[0].text, "cup1");
    // The juice is in the world but STM knows nothing of it: truth only.
    entity(&update, "truth/applejuice");
    assert!(update.entities.iter().all(|e| e.id != "belief/applejuice"));
    // Everything is in the world frame and the update replaces the whole scene.
    assert!(update.entities.iter().all(|e| e.frame_id == WORLD_FRAME));
    assert_eq!(update.deletions.len(), 1);
    for id in ["kitchen/Sideboard", "kitchen/Stove", "kitchen/Fridge", "kitchen/Fridge/door", "robot/base"] {
        entity(&update, id);
    }
    entity(&update, "robot/rightHand");
    entity(&update, "robot/leftHand");
}

#[test]
fn a_belief_past_its_horizon_gets_the_stale_colour() {
    let truth = make_drink_truth();
    let fresh = scene(&truth, Some(&snapshot_with_cup_at([0.1, 1.9, 0.95], 999_000_000)), NOW_NS);
    let stale = scene(&truth, Some(&snapshot_with_cup_at([0.1, 1.9, 0.95], 1_001_000_000)), NOW_NS);
    assert_eq!(rgba(body(entity(&fresh, "belief/cup1")).1), BELIEF_COLOUR);
    let stale_cup = entity(&stale, "belief/cup1");
    assert_eq!(rgba(body(stale_cup).1), STALE_BELIEF_COLOUR);
    assert!(stale_cup.texts[0].text.contains("stale"), "{}", stale_cup.texts[0].text);
    assert!(stale_cup.metadata.iter().any(|kv| kv.key == "fresh" && kv.value == "false"));
    assert_ne!(STALE_BELIEF_COLOUR, BELIEF_COLOUR);
}

#[test]
fn without_a_world_point_the_belief_stands_on_its_believed_workspace() {
    let truth = make_drink_truth();
    let mut snapshot = snapshot_with_cup_at([0.0; 3], 0);
    snapshot.object_mut("cup1").unwrap().remove(keys::IVT_WORLD_POINT);
    let update = scene(&truth, Some(&snapshot), NOW_NS);
    let (at, _) = body(entity(&update, "belief/cup1"));
    let place = spoac_sim::Surface::Sideboard.place_point();
    assert!((at[0] - f64::from(place[0])).abs() < 1e-4 && at[2] > f64::from(place[2]), "{at:?}");
}

#[test]
fn the_fridge_door_turns_with_its_angle() {
    let mut truth = make_drink_truth();
    let door = |truth: &GroundTruth| {
        let update = scene(truth, None, NOW_NS);
        let pose = entity(&update, "kitchen/Fridge/door").cubes[0].pose.unwrap();
        (pose.orientation.unwrap(), pose.position.unwrap())
    };
    truth.fridge_door_angle = 0.0;
    let (closed, closed_at) = door(&truth);
    truth.fridge_door_angle = 1.2;
    let (open, open_at) = door(&truth);
    assert_ne!(closed, open);
    assert!((closed.w - 1.0).abs() < 1e-9 && closed.z.abs() < 1e-9);
    assert!((2.0 * open.z.atan2(open.w) - 1.2).abs() < 1e-6, "{open:?}");
    assert!(open_at.y < closed_at.y, "the free edge swings out, toward the robot");
    assert!(scene(&truth, None, NOW_NS).entities.iter().all(|e| !e.id.starts_with("belief/")));
}

#[test]
fn frames_chain_world_base_and_hands() {
    let truth = make_drink_truth();
    let tf = frames(&truth, NOW_NS);
    let base = tf.transforms.iter().find(|t| t.child_frame_id == BASE_FRAME).unwrap();
    assert_eq!(base.parent_frame_id, WORLD_FRAME);
    let t = base.translation.unwrap();
    assert!((t.x - f64::from(truth.base_pose[0])).abs() < 1e-6 && (t.y - f64::from(truth.base_pose[1])).abs() < 1e-6);
    for hand in &truth.hands {
        let h = tf.transforms.iter().find(|t| t.child_frame_id == hand.id).unwrap();
        assert_eq!(h.parent_frame_id, BASE_FRAME);
        // A hand at rest is in front of the base (x forward).
        assert!(h.translation.unwrap().x > 0.0, "{:?}", h.translation);
    }
    assert_eq!(tf.transforms.iter().filter(|t| t.timestamp.unwrap().sec() == 10).count(), tf.transforms.len());
}
