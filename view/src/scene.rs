//! The 3D scene: the kitchen, the fridge door at its angle, the robot, and each
//! object twice — where the simulator says it is (`truth/<id>`) and where STM
//! believes it is (`belief/<id>`). Every entity is in [`WORLD_FRAME`] and every
//! update replaces the whole scene (a delete-all, then the entities), so an object
//! that is handed over or forgotten disappears instead of lingering.

use foxglove::messages::{
    ArrowPrimitive, Color, CubePrimitive, CylinderPrimitive, KeyValuePair, Pose, SceneEntity, SceneEntityDeletion,
    SceneUpdate, SpherePrimitive, TextPrimitive, Vector3, scene_entity_deletion,
};
use spoac_ipc_schema::keys::{self, ids};
use spoac_ipc_schema::{Property, StmObject, StmSnapshot, Value};
use spoac_sim::kitchen::{
    self, DOOR_HINGE, DOOR_THICKNESS, DOOR_WIDTH, DOOR_Z, Surface, Workspace, door_direction, handle_position,
};
use spoac_sim::{
    BASE_RADIUS, GroundTruth, KitchenPart, ObjectTruth, Placement, Shape, applejuice, cup1, cup2, kitchen_boxes,
};

use crate::frames::{WORLD_FRAME, world_to_base_xy, yaw};
use crate::timestamp;

/// Entity-id prefix of the fixed kitchen (`kitchen/Stove`, `kitchen/Fridge/door`).
pub const KITCHEN_PREFIX: &str = "kitchen/";
/// Entity-id prefix of the robot (`robot/base`, `robot/rightHand`).
pub const ROBOT_PREFIX: &str = "robot/";
/// Entity-id prefix of an object where the simulator says it is (`truth/cup1`).
pub const TRUTH_PREFIX: &str = "truth/";
/// Entity-id prefix of an object where STM believes it is (`belief/cup1`).
pub const BELIEF_PREFIX: &str = "belief/";

/// Where the simulator says an object is: solid green.
pub const TRUTH_COLOUR: [f64; 4] = [0.15, 0.75, 0.3, 1.0];
/// Where STM believes an object is, from a fresh property: translucent blue.
pub const BELIEF_COLOUR: [f64; 4] = [0.2, 0.45, 1.0, 0.55];
/// A belief whose property is past its decay horizon: faint red, so a stale
/// belief stands out from a fresh one at a glance.
pub const STALE_BELIEF_COLOUR: [f64; 4] = [0.9, 0.2, 0.2, 0.25];

const COUNTER_COLOUR: [f64; 4] = [0.55, 0.4, 0.25, 1.0];
const FRIDGE_COLOUR: [f64; 4] = [0.9, 0.9, 0.95, 0.35];
const WALL_COLOUR: [f64; 4] = [0.7, 0.7, 0.7, 0.5];
const DOOR_COLOUR: [f64; 4] = [0.85, 0.85, 0.9, 0.7];
const BLOCKED_DOOR_COLOUR: [f64; 4] = [0.95, 0.35, 0.3, 0.8];
const BASE_COLOUR: [f64; 4] = [0.3, 0.3, 0.35, 1.0];
const HAND_OPEN_COLOUR: [f64; 4] = [0.2, 0.8, 0.8, 1.0];
const HAND_CLOSED_COLOUR: [f64; 4] = [1.0, 0.6, 0.1, 1.0];
const LABEL_COLOUR: [f64; 4] = [1.0, 1.0, 1.0, 1.0];

/// The wall right of the fridge (not a workspace, so no id of its own in `keys`).
const WALL_ENTITY: &str = "kitchen/wall";
/// The base's entity.
const BASE_ENTITY: &str = "robot/base";
/// Suffix of the fridge door's entity under the fridge's.
const DOOR_SUFFIX: &str = "/door";
/// Metadata keys: which side an entity shows, and whether its belief is fresh.
const SOURCE_KEY: &str = "source";
const FRESH_KEY: &str = "fresh";
/// Height of the robot's body (m).
const BASE_HEIGHT_M: f64 = 1.2;
/// Size of an object drawn when neither the simulator nor STM knows its extent (m).
const DEFAULT_OBJECT_SIZE_M: [f32; 3] = [0.08, 0.08, 0.1];
const LABEL_FONT_SIZE: f64 = 14.0;

/// The whole scene at `at_ns`: the kitchen and the robot and objects of `truth`,
/// and, with a `belief` snapshot, where STM places each object. A belief is
/// [`STALE_BELIEF_COLOUR`] when the property it is drawn from is no longer fresh at
/// the snapshot's time ([`Property::is_fresh`]).
pub fn scene(truth: &GroundTruth, belief: Option<&StmSnapshot>, at_ns: u64) -> SceneUpdate {
    let mut entities = kitchen_entities(at_ns);
    entities.push(door_entity(truth, at_ns));
    entities.extend(robot_entities(truth, at_ns));
    entities.extend(truth.objects.iter().filter_map(|o| truth_entity(o, at_ns)));
    if let Some(snapshot) = belief {
        entities.extend(snapshot.objects().iter().filter_map(|o| belief_entity(snapshot, o, at_ns)));
    }
    let delete_all = SceneEntityDeletion {
        timestamp: Some(timestamp(at_ns)),
        r#type: scene_entity_deletion::Type::All as i32,
        id: String::new(),
    };
    SceneUpdate { deletions: vec![delete_all], entities }
}

fn kitchen_entities(at_ns: u64) -> Vec<SceneEntity> {
    let fridge_id = format!("{KITCHEN_PREFIX}{}", ids::FRIDGE);
    let mut fridge = entity(&fridge_id, at_ns);
    let mut wall = entity(WALL_ENTITY, at_ns);
    let mut counters = Vec::new();
    for part in kitchen_boxes() {
        let min = part.min.map(f64::from);
        let max = part.max.map(f64::from);
        let centre = [(min[0] + max[0]) / 2.0, (min[1] + max[1]) / 2.0, (min[2] + max[2]) / 2.0];
        let cube = |colour| CubePrimitive {
            pose: Some(pose(centre, 0.0)),
            size: Some(vec3([max[0] - min[0], max[1] - min[1], max[2] - min[2]])),
            color: Some(color(colour)),
        };
        match part.part {
            // The floor is the viewer's grid; a 20 m slab would hide it.
            KitchenPart::Floor => {}
            KitchenPart::Counter(surface) => {
                let mut counter = entity(&format!("{KITCHEN_PREFIX}{}", surface.name()), at_ns);
                counter.cubes.push(cube(COUNTER_COLOUR));
                counter.texts.push(label([centre[0], centre[1], max[2] + 0.35], surface.name()));
                counters.push(counter);
            }
            KitchenPart::FridgeCabinet | KitchenPart::FridgeShelf => fridge.cubes.push(cube(FRIDGE_COLOUR)),
            KitchenPart::Wall => wall.cubes.push(cube(WALL_COLOUR)),
        }
    }
    let [fx, fy, _] = Surface::FridgeShelf.place_point().map(f64::from);
    fridge.texts.push(label([fx, fy, f64::from(kitchen::FRIDGE_HEIGHT) + 0.15], ids::FRIDGE));
    counters.push(fridge);
    counters.push(wall);
    counters
}

/// The door slab turned about its hinge by the truth's angle (a NaN angle, unknown,
/// is drawn closed), and its handle.
fn door_entity(truth: &GroundTruth, at_ns: u64) -> SceneEntity {
    let angle = if truth.fridge_door_angle.is_finite() { truth.fridge_door_angle } else { 0.0 };
    let [ux, uy] = door_direction(angle);
    let half = DOOR_WIDTH / 2.0;
    let centre = [DOOR_HINGE[0] + half * ux, DOOR_HINGE[1] + half * uy, (DOOR_Z[0] + DOOR_Z[1]) / 2.0];
    let mut door = entity(&format!("{KITCHEN_PREFIX}{}{DOOR_SUFFIX}", ids::FRIDGE), at_ns);
    let colour = if truth.fridge_door_blocked { BLOCKED_DOOR_COLOUR } else { DOOR_COLOUR };
    door.cubes.push(CubePrimitive {
        pose: Some(pose(centre.map(f64::from), f64::from(angle))),
        size: Some(vec3([f64::from(DOOR_WIDTH), f64::from(DOOR_THICKNESS), f64::from(DOOR_Z[1] - DOOR_Z[0])])),
        color: Some(color(colour)),
    });
    door.spheres.push(sphere(handle_position(angle).map(f64::from), 0.04, DOOR_COLOUR));
    door
}

fn robot_entities(truth: &GroundTruth, at_ns: u64) -> Vec<SceneEntity> {
    let [x, y, heading] = truth.base_pose.map(f64::from);
    let mut base = entity(BASE_ENTITY, at_ns);
    let radius = f64::from(BASE_RADIUS);
    base.cylinders.push(CylinderPrimitive {
        pose: Some(pose([x, y, BASE_HEIGHT_M / 2.0], heading)),
        size: Some(vec3([2.0 * radius, 2.0 * radius, BASE_HEIGHT_M])),
        bottom_scale: 1.0,
        top_scale: 1.0,
        color: Some(color(BASE_COLOUR)),
    });
    // The heading: an arrow from the body's centre forward, above the body.
    base.arrows.push(ArrowPrimitive {
        pose: Some(pose([x, y, BASE_HEIGHT_M + 0.05], heading)),
        shaft_length: radius + 0.1,
        shaft_diameter: 0.05,
        head_length: 0.12,
        head_diameter: 0.12,
        color: Some(color(HAND_CLOSED_COLOUR)),
    });
    let place = truth.robot_location.as_deref().unwrap_or("between workspaces");
    base.texts.push(label([x, y, BASE_HEIGHT_M + 0.4], &format!("{} @ {place}", ids::SELF)));
    let mut entities = vec![base];
    for hand in &truth.hands {
        let mut e = entity(&format!("{ROBOT_PREFIX}{}", hand.id), at_ns);
        let colour = if hand.grip == keys::grip::OPEN { HAND_OPEN_COLOUR } else { HAND_CLOSED_COLOUR };
        e.spheres.push(sphere(hand.position.map(f64::from), 0.08, colour));
        // Keep the hand's place relative to the base in the metadata, for a reader
        // checking reach without the frames.
        let [fx, fy] = world_to_base_xy(truth.base_pose, hand.position);
        e.metadata.push(kv("base_xy", &format!("{fx:.3},{fy:.3}")));
        e.metadata.push(kv(keys::HAND_GRIP, &hand.grip));
        entities.push(e);
    }
    entities
}

fn truth_entity(object: &ObjectTruth, at_ns: u64) -> Option<SceneEntity> {
    // Handed over: the operator has it, it is no longer in the kitchen.
    let position = object.position?;
    let (size, shape) = known_shape(&object.id);
    let mut e = entity(&format!("{TRUTH_PREFIX}{}", object.id), at_ns);
    push_body(&mut e, position, size, shape, TRUTH_COLOUR);
    let text = if object.hidden { format!("{} (hidden)", object.id) } else { object.id.clone() };
    e.texts.push(label(above(position, size), &text));
    e.metadata.push(kv(SOURCE_KEY, "truth"));
    Some(e)
}

fn belief_entity(snapshot: &StmSnapshot, object: &StmObject, at_ns: u64) -> Option<SceneEntity> {
    if object.value(keys::IS_OBJECT) != Some(Value::Bool(true)) && object.get(keys::IVT_WORLD_POINT).is_none() {
        return None;
    }
    let id = object.id().as_str();
    let (known_size, shape) = known_shape(id);
    let size = match object.value(keys::IVT_SIZE) {
        Some(Value::Vec3(s)) if s.iter().all(|x| x.is_finite() && *x > 0.0) => s,
        _ => known_size,
    };
    let (position, property) = believed_position(snapshot, object, size)?;
    let fresh = property.is_fresh(snapshot.timestamp_ns);
    let mut e = entity(&format!("{BELIEF_PREFIX}{id}"), at_ns);
    push_body(&mut e, position, size, shape, if fresh { BELIEF_COLOUR } else { STALE_BELIEF_COLOUR });
    let age_s = snapshot.timestamp_ns.saturating_sub(property.stamp_ns) as f64 / 1e9;
    let text = if fresh {
        format!("{id} (belief: {})", property.key)
    } else {
        format!("{id} (stale belief: {} {age_s:.1} s old)", property.key)
    };
    e.texts.push(label(above(position, size), &text));
    e.metadata.push(kv(SOURCE_KEY, "belief"));
    e.metadata.push(kv(FRESH_KEY, if fresh { "true" } else { "false" }));
    e.metadata.push(kv("from", property.key.as_str()));
    Some(e)
}

/// Where STM places an object, and the property that says so: the first fresh one
/// of the camera's world point, the hand holding it, and the workspace it is at;
/// when none is fresh, the first that is there (drawn stale).
fn believed_position<'a>(
    snapshot: &'a StmSnapshot,
    object: &'a StmObject,
    size: [f32; 3],
) -> Option<([f32; 3], &'a Property)> {
    let world_point = object.get(keys::IVT_WORLD_POINT).and_then(|p| match p.value {
        Value::Vec3(v) if v.iter().all(|x| x.is_finite()) => Some((v, p)),
        _ => None,
    });
    let in_hand = object.get(keys::IN_HAND).and_then(|p| match p.value {
        Value::Ref(hand) => match snapshot.object(hand.as_str())?.value(keys::HAND_POSITION)? {
            Value::Vec3(v) => Some((v, p)),
            _ => None,
        },
        _ => None,
    });
    let at_workspace = object.get(keys::OBJ_LOCATION).and_then(|p| match p.value {
        Value::Ref(place) => {
            let [x, y, z] = Workspace::from_id(place.as_str())?.surface()?.place_point();
            Some(([x, y, z + size[2] / 2.0], p))
        }
        _ => None,
    });
    let candidates = [world_point, in_hand, at_workspace];
    let now = snapshot.timestamp_ns;
    candidates.iter().flatten().find(|(_, p)| p.is_fresh(now)).or_else(|| candidates.iter().flatten().next()).copied()
}

/// Size and shape of an object the simulator knows by id (its layout specs),
/// else a cup-sized box.
fn known_shape(id: &str) -> ([f32; 3], Shape) {
    let anywhere = Placement::InHand(0);
    [cup1(anywhere), cup2(anywhere), applejuice()]
        .into_iter()
        .find(|spec| spec.id == id)
        .map_or((DEFAULT_OBJECT_SIZE_M, Shape::Box), |spec| (spec.size, spec.shape))
}

fn push_body(e: &mut SceneEntity, centre: [f32; 3], size: [f32; 3], shape: Shape, colour: [f64; 4]) {
    let pose = Some(pose(centre.map(f64::from), 0.0));
    let size = Some(vec3(size.map(f64::from)));
    match shape {
        Shape::Cylinder => e.cylinders.push(CylinderPrimitive {
            pose,
            size,
            bottom_scale: 1.0,
            top_scale: 1.0,
            color: Some(color(colour)),
        }),
        Shape::Box => e.cubes.push(CubePrimitive { pose, size, color: Some(color(colour)) }),
    }
}

fn above(centre: [f32; 3], size: [f32; 3]) -> [f64; 3] {
    [f64::from(centre[0]), f64::from(centre[1]), f64::from(centre[2] + size[2] / 2.0) + 0.08]
}

fn entity(id: &str, at_ns: u64) -> SceneEntity {
    SceneEntity {
        timestamp: Some(timestamp(at_ns)),
        frame_id: WORLD_FRAME.to_owned(),
        id: id.to_owned(),
        ..SceneEntity::default()
    }
}

fn label(at: [f64; 3], text: &str) -> TextPrimitive {
    TextPrimitive {
        pose: Some(pose(at, 0.0)),
        billboard: true,
        font_size: LABEL_FONT_SIZE,
        scale_invariant: true,
        color: Some(color(LABEL_COLOUR)),
        text: text.to_owned(),
    }
}

fn sphere(at: [f64; 3], diameter: f64, colour: [f64; 4]) -> SpherePrimitive {
    SpherePrimitive { pose: Some(pose(at, 0.0)), size: Some(vec3([diameter; 3])), color: Some(color(colour)) }
}

fn kv(key: &str, value: &str) -> KeyValuePair {
    KeyValuePair { key: key.to_owned(), value: value.to_owned() }
}

pub(crate) fn pose(at: [f64; 3], heading: f64) -> Pose {
    Pose { position: Some(vec3(at)), orientation: Some(yaw(heading)) }
}

pub(crate) fn vec3([x, y, z]: [f64; 3]) -> Vector3 {
    Vector3 { x, y, z }
}

fn color([r, g, b, a]: [f64; 4]) -> Color {
    Color { r, g, b, a }
}
