//! One home for every string contract between the components: STM keys, the
//! object ids and symbols the code relies on, the tick period, and the registry of
//! action, perception-handler, activity-controller and action-configuration names.
//!
//! Each component that implements one of these names (skills, perception handlers,
//! controllers, the LTM loader) checks its own list against this registry in a
//! test, and `docs/stm-keys.md` is checked against [`STM_KEYS`], so a name cannot
//! drift in one place only. Code writes `keys::IN_HAND`, never `"inHand"`.
//!
//! ```
//! use spoac_ipc_schema::keys::{self, ids};
//!
//! assert_eq!(keys::IN_HAND, "inHand");
//! assert_eq!(ids::hand(spoac_ipc_schema::LEFT_HAND), ids::LEFT_HAND);
//! assert!(keys::STM_KEYS.iter().any(|k| k.key == keys::HAND_EMPTY && k.planner_visible));
//! assert_eq!(spoac_ipc_schema::keys::TICK_NS * 30, 999_999_990);
//! ```

use crate::robot::GripState;

/// The executive's loop rate: 30 ticks a second.
pub const TICK_HZ: u32 = 30;
/// One tick of the loop in nanoseconds (1/30 s, rounded down).
pub const TICK_NS: u64 = 1_000_000_000 / TICK_HZ as u64;

// ---------------------------------------------------------------- STM keys ---

/// `isObject(?x)`: a graspable object (`Bool(true)`).
pub const IS_OBJECT: &str = "isObject";
/// `isHand(?h)`: a hand (`Bool(true)`).
pub const IS_HAND: &str = "isHand";
/// `isLocation(?l)`: a workspace (`Bool(true)`).
pub const IS_LOCATION: &str = "isLocation";
/// `inHand(?x, ?h)`: the hand that holds the object (`Ref(hand)`).
pub const IN_HAND: &str = "inHand";
/// `handEmpty(?h)`: the hand holds nothing (`Bool`).
pub const HAND_EMPTY: &str = "handEmpty";
/// `objLocation(?x, ?l)`: the workspace an object is at (`Ref(workspace)`).
pub const OBJ_LOCATION: &str = "objLocation";
/// `onTopOf(?x, ?y)`: the object an object stands on (`Ref(object)`).
pub const ON_TOP_OF: &str = "onTopOf";
/// `onSurface(?x)`: the object stands on a counter or shelf (`Bool`).
pub const ON_SURFACE: &str = "onSurface";
/// `onFloor(?x)`: the camera saw the object below every surface, where it fell
/// (`Bool(true)`); it has no workspace then.
pub const ON_FLOOR: &str = "onFloor";
/// `handedOver(?x)`: the object was given to the operator (`Bool(true)`).
pub const HANDED_OVER: &str = "handedOver";
/// `objOpen(?l)`: the fridge door is fully open (`Bool`).
pub const OBJ_OPEN: &str = "objOpen";
/// `objPartialOpen(?l)`: the fridge door is partly open (`Bool`).
pub const OBJ_PARTIAL_OPEN: &str = "objPartialOpen";
/// `robotLocation = ?l`: the workspace the robot stands at (`Ref(workspace)`).
pub const ROBOT_LOCATION: &str = "robotLocation";

/// Base pose `Vec3(x, y, heading)` of `self`, or where the base stands to work at a workspace.
pub const BASE_POSE: &str = "base.pose";
/// Counter top height (`Float`, m).
pub const SURFACE_HEIGHT: &str = "surface.height";
/// Centre of a counter's free placing area (`Vec3`).
pub const SURFACE_PLACE: &str = "surface.place";
/// Centre of the fridge shelf (`Vec3`).
pub const SHELF_POINT: &str = "shelf.point";
/// Fridge door angle (`Float`, rad, 0 = closed).
pub const DOOR_ANGLE: &str = "door.angle";
/// Fridge door handle position (`Vec3`).
pub const DOOR_HANDLE: &str = "door.handle";
/// A point on the fridge door's vertical hinge axis (`Vec3`).
pub const DOOR_HINGE: &str = "door.hinge";
/// Hand position (`Vec3`).
pub const HAND_POSITION: &str = "hand.position";
/// Hand grip state (`Symbol`, one of [`grip`]).
pub const HAND_GRIP: &str = "hand.grip";
/// Force at the wrist (`Float`, N).
pub const HAND_FORCE: &str = "hand.force";
/// Recognised object class (`Symbol`: `cup`, `applejuice`, …).
pub const IVT_NAME: &str = "ivt.name";
/// Recognised colour (`Symbol`).
pub const IVT_COLOR: &str = "ivt.color";
/// Detected centre (`Vec3`, noisy).
pub const IVT_WORLD_POINT: &str = "ivt.world_point";
/// Detected extent (`Vec3`).
pub const IVT_SIZE: &str = "ivt.size";
/// Stamped at each sighting (`Bool(true)`); decays.
pub const IVT_SEEN: &str = "ivt.seen";

/// The kind of value a key holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ValueKind {
    /// `Value::Bool`.
    Bool,
    /// `Value::Ref` (another object's id).
    Ref,
    /// `Value::Float`.
    Float,
    /// `Value::Vec3`.
    Vec3,
    /// `Value::Symbol`.
    Symbol,
}

/// One STM key of the shared contract (`docs/stm-keys.md`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StmKey {
    /// The key.
    pub key: &'static str,
    /// The kind of value it holds.
    pub value: ValueKind,
    /// Whether the planner export turns it into a PKS fact (thesis 5.1).
    pub planner_visible: bool,
    /// Whether the key is an assumption a skill writes (it never decays).
    pub assumption: bool,
}

const fn key(key: &'static str, value: ValueKind, planner_visible: bool, assumption: bool) -> StmKey {
    StmKey { key, value, planner_visible, assumption }
}

/// Every key of the shared contract. A key not listed is private to the component
/// that writes it and carries a dotted prefix (`sim.`, `grasp.`).
pub const STM_KEYS: &[StmKey] = &[
    key(IS_OBJECT, ValueKind::Bool, true, false),
    key(IS_HAND, ValueKind::Bool, true, false),
    key(IS_LOCATION, ValueKind::Bool, true, false),
    key(IN_HAND, ValueKind::Ref, true, true),
    key(HAND_EMPTY, ValueKind::Bool, true, true),
    key(OBJ_LOCATION, ValueKind::Ref, true, false),
    key(ON_TOP_OF, ValueKind::Ref, true, false),
    key(ON_SURFACE, ValueKind::Bool, true, false),
    key(ON_FLOOR, ValueKind::Bool, true, false),
    key(HANDED_OVER, ValueKind::Bool, true, true),
    key(OBJ_OPEN, ValueKind::Bool, true, true),
    key(OBJ_PARTIAL_OPEN, ValueKind::Bool, true, true),
    key(ROBOT_LOCATION, ValueKind::Ref, true, false),
    key(BASE_POSE, ValueKind::Vec3, false, false),
    key(SURFACE_HEIGHT, ValueKind::Float, false, false),
    key(SURFACE_PLACE, ValueKind::Vec3, false, false),
    key(SHELF_POINT, ValueKind::Vec3, false, false),
    key(DOOR_ANGLE, ValueKind::Float, false, false),
    key(DOOR_HANDLE, ValueKind::Vec3, false, false),
    key(DOOR_HINGE, ValueKind::Vec3, false, false),
    key(HAND_POSITION, ValueKind::Vec3, false, false),
    key(HAND_GRIP, ValueKind::Symbol, false, false),
    key(HAND_FORCE, ValueKind::Float, false, false),
    key(IVT_NAME, ValueKind::Symbol, false, false),
    key(IVT_COLOR, ValueKind::Symbol, false, false),
    key(IVT_WORLD_POINT, ValueKind::Vec3, false, false),
    key(IVT_SIZE, ValueKind::Vec3, false, false),
    key(IVT_SEEN, ValueKind::Bool, false, false),
];

/// The contract entry of `key`, if it is one.
pub fn stm_key(key: &str) -> Option<&'static StmKey> {
    STM_KEYS.iter().find(|k| k.key == key)
}

/// Object ids the code relies on: the robot, its hands and the kitchen's workspaces.
pub mod ids {
    use crate::robot::{LEFT_HAND as LEFT_INDEX, RIGHT_HAND as RIGHT_INDEX};

    /// The robot itself.
    pub const SELF: &str = "self";
    /// The right hand (index [`RIGHT_HAND`](crate::RIGHT_HAND) in a `SensorFrame`).
    pub const RIGHT_HAND: &str = "rightHand";
    /// The left hand (index [`LEFT_HAND`](crate::LEFT_HAND) in a `SensorFrame`).
    pub const LEFT_HAND: &str = "leftHand";
    /// Both hands, by `SensorFrame` index.
    pub const HANDS: [&str; crate::HAND_COUNT] = {
        let mut hands = [""; crate::HAND_COUNT];
        hands[RIGHT_INDEX] = RIGHT_HAND;
        hands[LEFT_INDEX] = LEFT_HAND;
        hands
    };
    /// The sideboard, where drinks are delivered.
    pub const SIDEBOARD: &str = "Sideboard";
    /// The stove counter.
    pub const STOVE: &str = "Stove";
    /// The fridge (a workspace and the door's object).
    pub const FRIDGE: &str = "Fridge";
    /// Where the operator takes objects handed over.
    pub const DELIVER_NODE: &str = "DeliverNode";
    /// Every workspace, in map order.
    pub const WORKSPACES: [&str; 4] = [SIDEBOARD, STOVE, FRIDGE, DELIVER_NODE];

    /// The id of the hand with `SensorFrame` index `index` (anything but the left hand's index is the right hand).
    pub const fn hand(index: usize) -> &'static str {
        if index == LEFT_INDEX { LEFT_HAND } else { RIGHT_HAND }
    }

    /// The `SensorFrame` index of hand `id`, if it names a hand.
    pub fn hand_index(id: &str) -> Option<usize> {
        match id {
            RIGHT_HAND => Some(RIGHT_INDEX),
            LEFT_HAND => Some(LEFT_INDEX),
            _ => None,
        }
    }
}

/// The symbols of [`HAND_GRIP`].
pub mod grip {
    /// The hand is open.
    pub const OPEN: &str = "open";
    /// The fingers are moving.
    pub const MOVING: &str = "moving";
    /// Closed on nothing.
    pub const CLOSED_EMPTY: &str = "closed-empty";
    /// Closed on an object.
    pub const CLOSED_ON_OBJECT: &str = "closed-on-object";
}

/// The [`HAND_GRIP`] symbol of a grip state.
pub const fn grip_symbol(state: GripState) -> &'static str {
    match state {
        GripState::Open => grip::OPEN,
        GripState::Moving => grip::MOVING,
        GripState::ClosedEmpty => grip::CLOSED_EMPTY,
        GripState::ClosedOnObject => grip::CLOSED_ON_OBJECT,
    }
}

// ---------------------------------------------------- component name registry ---

/// The action of a super-OAC: runs its `sequence` of sub-OACs in order (thesis 4.5).
pub const SUPER_OAC_ACTION: &str = "SuperOAC";

/// Every action the executive's skills implement; an OAC's `action` and every
/// `match` rule's `action` must be one of these.
pub const ACTIONS: [&str; 12] = [
    "GoTo",
    "Grasp",
    "BoxGrasp",
    "Place",
    "OpenDoor",
    "CloseDoor",
    "PassObject",
    "HandOverObject",
    "ReceiveObject",
    "LookAround",
    "CheckDoor",
    SUPER_OAC_ACTION,
];

/// Every perception handler a scenario may chain: the thesis's, in its order,
/// then `DoorPerceptor` (a door's state from the camera, for the sensing OAC
/// `check-door`). `PlannerExport` is the thesis's `PlanNetworkPerceptionHandler`.
pub const HANDLERS: [&str; 6] = [
    "SelfPerceptor",
    "LocationPerceptor",
    "IVTPerceptor",
    "RelativePositionPerceptor",
    "PlannerExport",
    "DoorPerceptor",
];

/// The thesis's name of the export handler (section 5.3), accepted as an alias of `PlannerExport`.
pub const PLAN_NETWORK_ALIAS: &str = "PlanNetworkPerceptionHandler";

/// Every activity controller a scenario may enable. `PlannerBridge` is the thesis's
/// `IceNetwork`/`PlanNetwork` pair (the link to the planner).
pub const CONTROLLERS: [&str; 3] = ["PlannerBridge", "SearchObjectsController", "DropRecoveryController"];

/// A configuration key an action reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ConfigKeySpec {
    /// The action (`OpenDoor`).
    pub action: &'static str,
    /// The key (`mode`).
    pub key: &'static str,
    /// The kind of value it takes.
    pub kind: ValueKind,
    /// The symbols it accepts (for [`ValueKind::Symbol`]).
    pub values: &'static [&'static str],
    /// Whether every outcome selecting the action must give it.
    pub required: bool,
}

/// Action-configuration keys the skills read (the `config` of an OAC outcome).
pub mod config {
    /// `OpenDoor`: `partial` (right hand pulls) or `complete` (left hand pushes).
    pub const MODE: &str = "mode";
    /// `OpenDoor`, `CloseDoor`: the side the door is hinged on (`left`, `right`).
    pub const HINGE_SIDE: &str = "hinge_side";
    /// `OpenDoor`, `CloseDoor`: distance kept from the handle (`Float`, m).
    pub const HANDLE_STANDOFF: &str = "handle_standoff";
    /// `Grasp`, `BoxGrasp`: the approach direction (`front`, `horizontal`, `top`).
    pub const APPROACH: &str = "approach";
    /// `LookAround`: the head's sweep in pan (`Float`, rad).
    pub const PAN: &str = "pan";
    /// `LookAround`: the head's tilt (`Float`, rad).
    pub const TILT: &str = "tilt";
}

const fn symbol_key(
    action: &'static str,
    key: &'static str,
    values: &'static [&'static str],
    required: bool,
) -> ConfigKeySpec {
    ConfigKeySpec { action, key, kind: ValueKind::Symbol, values, required }
}

const fn float_key(action: &'static str, key: &'static str) -> ConfigKeySpec {
    ConfigKeySpec { action, key, kind: ValueKind::Float, values: &[], required: false }
}

/// Every action-configuration key a skill reads, with the symbols it accepts.
/// The LTM loader refuses a symbol outside `values` and an outcome that lacks a
/// required key; skills check in a test that they read exactly these.
pub const ACTION_CONFIG_KEYS: &[ConfigKeySpec] = &[
    symbol_key("OpenDoor", config::MODE, &["partial", "complete"], true),
    symbol_key("OpenDoor", config::HINGE_SIDE, &["left", "right"], false),
    float_key("OpenDoor", config::HANDLE_STANDOFF),
    symbol_key("CloseDoor", config::HINGE_SIDE, &["left", "right"], false),
    float_key("CloseDoor", config::HANDLE_STANDOFF),
    symbol_key("Grasp", config::APPROACH, &["front", "horizontal", "top"], false),
    symbol_key("BoxGrasp", config::APPROACH, &["front", "horizontal", "top"], false),
    float_key("LookAround", config::PAN),
    float_key("LookAround", config::TILT),
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_stm_key_is_listed_once() {
        for (i, a) in STM_KEYS.iter().enumerate() {
            assert!(STM_KEYS[i + 1..].iter().all(|b| b.key != a.key), "{} listed twice", a.key);
        }
        assert_eq!(stm_key(IN_HAND).map(|k| k.value), Some(ValueKind::Ref));
        assert_eq!(stm_key("sim.private"), None);
    }

    /// The keys of the tables under the `## heading` of `docs/stm-keys.md`.
    fn documented_keys(doc: &str, heading: &str) -> Vec<String> {
        let section =
            doc.split("\n## ").find(|s| s.starts_with(heading)).unwrap_or_else(|| panic!("no section {heading}"));
        section
            .lines()
            .filter_map(|line| line.strip_prefix("| `"))
            .filter_map(|rest| rest.split_once('`').map(|(key, _)| key.to_owned()))
            .collect()
    }

    #[test]
    fn the_stm_keys_document_lists_exactly_the_registry() {
        let doc = include_str!("../../docs/stm-keys.md");
        let visible = documented_keys(doc, "Planner-visible keys");
        let raw = documented_keys(doc, "Geometry and raw perception keys");
        for key in &visible {
            let entry = stm_key(key).unwrap_or_else(|| panic!("docs/stm-keys.md lists {key}, the registry does not"));
            assert!(entry.planner_visible, "{key} is documented as planner-visible, registered as not");
        }
        for key in &raw {
            let entry = stm_key(key).unwrap_or_else(|| panic!("docs/stm-keys.md lists {key}, the registry does not"));
            assert!(!entry.planner_visible, "{key} is documented as raw, registered as planner-visible");
        }
        for entry in STM_KEYS {
            assert!(
                visible.iter().chain(&raw).any(|k| k == entry.key),
                "the registry has {}, docs/stm-keys.md does not document it",
                entry.key
            );
        }
        let decay = doc.split("\n## ").find(|s| s.starts_with("Decay")).expect("a Decay section");
        let never = decay.split("never decay").next().unwrap_or_default();
        for entry in STM_KEYS.iter().filter(|k| k.assumption) {
            assert!(
                never.contains(&format!("`{}`", entry.key)),
                "{} is an assumption: the Decay section must say so",
                entry.key
            );
        }
    }

    #[test]
    fn hand_ids_follow_the_sensor_frame_indices() {
        assert_eq!(ids::HANDS[crate::RIGHT_HAND], ids::RIGHT_HAND);
        assert_eq!(ids::HANDS[crate::LEFT_HAND], ids::LEFT_HAND);
        for (index, id) in ids::HANDS.iter().enumerate() {
            assert_eq!(ids::hand(index), *id);
            assert_eq!(ids::hand_index(id), Some(index));
        }
        assert_eq!(ids::hand_index(ids::SELF), None);
    }
}
