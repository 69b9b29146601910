//! Ground truth: what the simulated world really is, for tests and end-to-end
//! checks of goals (never for the robot's own perception). `spoac sim` prints it as
//! one line of JSON on exit and on SIGUSR1.

use serde::{Deserialize, Serialize};
use spoac_ipc_schema::keys::ids;

/// The true state of the world at one tick.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GroundTruth {
    /// Tick.
    pub tick: u64,
    /// Simulation time (s).
    pub time_s: f64,
    /// Seed of the run.
    pub seed: u64,
    /// Layout name.
    pub layout: String,
    /// Base x, y, heading.
    pub base_pose: [f32; 3],
    /// Workspace the base stands at.
    pub robot_location: Option<String>,
    /// Fridge door angle (rad).
    pub fridge_door_angle: f32,
    /// A block-door fault is active.
    pub fridge_door_blocked: bool,
    /// Hands.
    pub hands: Vec<HandTruth>,
    /// Objects.
    pub objects: Vec<ObjectTruth>,
}

/// One hand.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HandTruth {
    /// `rightHand` or `leftHand`.
    pub id: String,
    /// Tool point (world).
    pub position: [f32; 3],
    /// `open`, `moving`, `closed-empty`, `closed-on-object`.
    pub grip: String,
    /// The object id held, [`FRIDGE_HANDLE_ID`], or nothing.
    pub holding: Option<String>,
}

/// One object.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObjectTruth {
    /// Id.
    pub id: String,
    /// Centre (world); `None` once handed over.
    pub position: Option<[f32; 3]>,
    /// Surface it stands on, directly or through a stack.
    pub surface: Option<String>,
    /// Workspace of that surface.
    pub workspace: Option<String>,
    /// Object it stands on.
    pub on_top_of: Option<String>,
    /// Hand it follows.
    pub held_by: Option<String>,
    /// The operator took it.
    pub handed_over: bool,
    /// Hidden from the camera by a fault.
    pub hidden: bool,
}

impl GroundTruth {
    /// One line of JSON.
    pub fn to_json(&self) -> String {
        // Cannot fail: every field is a plain value (no maps with non-string keys).
        serde_json::to_string(self).unwrap_or_else(|e| format!("{{\"error\":\"{e}\"}}"))
    }

    /// The object `id`.
    pub fn object(&self, id: &str) -> Option<&ObjectTruth> {
        self.objects.iter().find(|o| o.id == id)
    }

    /// What keeps a delivery goal from holding in the world: each of `objects` not
    /// on the Sideboard and, when `fridge_closed`, a fridge door that stands open.
    /// Empty when the goal holds.
    pub fn delivery_problems(&self, objects: &[&str], fridge_closed: bool) -> Vec<String> {
        let mut problems = Vec::new();
        for &object in objects {
            let surface = self.object(object).and_then(|o| o.surface.as_deref());
            if surface != Some(ids::SIDEBOARD) {
                problems.push(format!(
                    "{object} is on {} in the world, not on the Sideboard",
                    surface.unwrap_or("nothing")
                ));
            }
        }
        // A NaN angle (the door's state is unknown) counts as open: the goal is not
        // proved to hold.
        let angle = self.fridge_door_angle;
        let door_open = angle.is_nan() || angle.abs() >= DOOR_CLOSED_RAD;
        if fridge_closed && door_open {
            problems.push(format!("the fridge door stands open at {:.2} rad in the world", self.fridge_door_angle));
        }
        problems
    }

    /// Whether the kitchen-domain fact `pred(args)` holds in the world:
    /// `objLocation(x, l)` (x stands at workspace l, not in a hand),
    /// `inHand(x, h)`, `handEmpty(h)`, `handedOver(x)`, `onTopOf(x, y)`,
    /// `onSurface(x)`, `objOpen(Fridge)`, `objPartialOpen(Fridge)`, the function
    /// `robotLocation = l` (as `robotLocation(l)`), and the static `isObject`,
    /// `isHand`, `isLocation`. Anything else is [`WorldFact::Unknown`].
    pub fn fact(&self, pred: &str, args: &[&str]) -> WorldFact {
        let verdict = |holds: bool, why: String| if holds { WorldFact::Holds } else { WorldFact::Fails(why) };
        let unknown_object = |x: &str| WorldFact::Unknown(format!("the world has no object {x}"));
        let hand = |h: &str| self.hands.iter().find(|hand| hand.id == h);
        match (pred, args) {
            ("objLocation", [x, l]) => match self.object(x) {
                None => unknown_object(x),
                Some(o) => {
                    let at = match (&o.held_by, o.handed_over, &o.workspace) {
                        (Some(h), _, _) => format!("in {h}"),
                        (None, true, _) => "handed over".to_owned(),
                        (None, false, Some(w)) => format!("at {w}"),
                        (None, false, None) => "nowhere (not on any surface)".to_owned(),
                    };
                    verdict(at == format!("at {l}"), format!("{x} is {at} in the world, not at {l}"))
                }
            },
            ("inHand", [x, h]) => match self.object(x) {
                None => unknown_object(x),
                Some(o) => verdict(
                    o.held_by.as_deref() == Some(*h),
                    format!("{x} is not in {h} in the world (held by {})", o.held_by.as_deref().unwrap_or("no hand")),
                ),
            },
            ("handEmpty", [h]) => match hand(h) {
                None => WorldFact::Unknown(format!("the world has no hand {h}")),
                Some(hand) => verdict(
                    hand.holding.is_none(),
                    format!("{h} holds {} in the world", hand.holding.as_deref().unwrap_or("")),
                ),
            },
            ("handedOver", [x]) => match self.object(x) {
                None => unknown_object(x),
                Some(o) => verdict(o.handed_over, format!("{x} was not handed over in the world")),
            },
            ("onTopOf", [x, y]) => match self.object(x) {
                None => unknown_object(x),
                Some(o) => verdict(
                    o.on_top_of.as_deref() == Some(*y),
                    format!(
                        "{x} is not on top of {y} in the world (on {})",
                        o.on_top_of.as_deref().unwrap_or("nothing")
                    ),
                ),
            },
            ("onSurface", [x]) => match self.object(x) {
                None => unknown_object(x),
                Some(o) => verdict(
                    o.held_by.is_none() && o.on_top_of.is_none() && o.surface.is_some(),
                    format!("{x} does not stand on a surface in the world"),
                ),
            },
            ("objOpen" | "objPartialOpen", [door]) if *door == ids::FRIDGE => {
                let angle = self.fridge_door_angle.abs();
                if angle.is_nan() {
                    return WorldFact::Unknown("the fridge door's angle is not known".to_owned());
                }
                let (holds, state) = if pred == "objOpen" {
                    (angle >= DOOR_OPEN_RAD, "fully open")
                } else {
                    ((DOOR_CLOSED_RAD..DOOR_OPEN_RAD).contains(&angle), "partly open")
                };
                verdict(
                    holds,
                    format!("the fridge door is not {state} at {:.2} rad in the world", self.fridge_door_angle),
                )
            }
            ("robotLocation", [l]) => verdict(
                self.robot_location.as_deref() == Some(*l),
                format!(
                    "the robot is at {} in the world, not at {l}",
                    self.robot_location.as_deref().unwrap_or("no workspace")
                ),
            ),
            ("isObject", [x]) => verdict(self.object(x).is_some(), format!("the world has no object {x}")),
            ("isHand", [h]) => verdict(hand(h).is_some(), format!("the world has no hand {h}")),
            ("isLocation", [l]) => verdict(WORKSPACES.contains(l), format!("the world has no workspace {l}")),
            _ => WorldFact::Unknown(format!("the world does not model {pred}/{}", args.len())),
        }
    }
}

/// A door angle below which the fridge counts as closed in a goal check (rad).
pub const DOOR_CLOSED_RAD: f32 = 0.1;
/// A door angle from which the fridge counts as fully open (`objOpen`) in a
/// goal check, halfway between the door skill's partial (0.5 rad) and complete
/// (1.4 rad) openings; from [`DOOR_CLOSED_RAD`] up to it, partly open.
pub const DOOR_OPEN_RAD: f32 = 0.95;

/// The workspaces a location fact can name.
const WORKSPACES: [&str; 4] = [ids::SIDEBOARD, ids::STOVE, ids::FRIDGE, ids::DELIVER_NODE];

/// What a fact is in the world, for [`GroundTruth::fact`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum WorldFact {
    /// It holds.
    Holds,
    /// It does not, and why (in words).
    Fails(String),
    /// The world has no way to tell (a predicate it does not model, an
    /// unknown object, a door angle that is not a number).
    Unknown(String),
}

/// What [`HandTruth::holding`] says for a hand on the fridge door's handle: the
/// fridge's id with a `.handle` suffix, which no object id has.
pub const FRIDGE_HANDLE_ID: &str = "Fridge.handle";

#[cfg(test)]
mod tests {
    use super::*;

    fn truth(objects: &[(&str, &str)], door: f32) -> GroundTruth {
        GroundTruth {
            tick: 0,
            time_s: 0.0,
            seed: 0,
            layout: "make-drink".into(),
            base_pose: [0.0; 3],
            robot_location: None,
            fridge_door_angle: door,
            fridge_door_blocked: false,
            hands: Vec::new(),
            objects: objects
                .iter()
                .map(|(id, surface)| ObjectTruth {
                    id: (*id).into(),
                    position: Some([0.0; 3]),
                    surface: Some((*surface).into()),
                    workspace: Some((*surface).into()),
                    on_top_of: None,
                    held_by: None,
                    handed_over: false,
                    hidden: false,
                })
                .collect(),
        }
    }

    #[test]
    fn a_delivery_holds_only_with_every_object_on_the_sideboard_and_the_door_closed() {
        let done = truth(&[("cup1", "Sideboard"), ("applejuice", "Sideboard")], 0.0);
        assert!(done.delivery_problems(&["cup1", "applejuice"], true).is_empty());
        let stove = truth(&[("cup1", "Stove"), ("applejuice", "Sideboard")], 0.0);
        let problems = stove.delivery_problems(&["cup1", "applejuice"], true);
        assert_eq!(problems, ["cup1 is on Stove in the world, not on the Sideboard"]);
        let open = truth(&[("cup1", "Sideboard")], 0.8);
        assert!(open.delivery_problems(&["cup1"], true)[0].contains("fridge door"));
        assert!(open.delivery_problems(&["cup1"], false).is_empty());
        assert!(done.delivery_problems(&["cup2"], true)[0].contains("cup2 is on nothing"));
        let nan = truth(&[], f32::NAN);
        assert_eq!(nan.delivery_problems(&[], true).len(), 1, "an unknown door angle is not closed");
        let edge = truth(&[], DOOR_CLOSED_RAD);
        assert_eq!(edge.delivery_problems(&[], true).len(), 1, "the closed range excludes its bound");
        let minus = truth(&[], -0.05);
        assert!(minus.delivery_problems(&[], true).is_empty(), "a door a little past closed is closed");
    }

    #[test]
    fn every_fact_of_the_kitchen_domain_is_read_from_the_world() {
        let mut world = truth(&[("cup1", "Sideboard"), ("cup2", "Sideboard"), ("applejuice", "Stove")], 0.0);
        world.robot_location = Some("Stove".into());
        world.hands = ["rightHand", "leftHand"]
            .map(|id| HandTruth { id: id.into(), position: [0.0; 3], grip: "open".into(), holding: None })
            .to_vec();
        // cup2 stands on cup1; the juice is in the left hand.
        world.objects[1].on_top_of = Some("cup1".into());
        world.objects[2].held_by = Some("leftHand".into());
        world.hands[1].holding = Some("applejuice".into());
        let holds = |pred: &str, args: &[&str]| world.fact(pred, args) == WorldFact::Holds;
        let fails = |pred: &str, args: &[&str]| matches!(world.fact(pred, args), WorldFact::Fails(_));
        assert!(holds("objLocation", &["cup1", "Sideboard"]) && fails("objLocation", &["cup1", "Stove"]));
        assert!(fails("objLocation", &["applejuice", "Stove"]), "a held object is in its hand, not at a workspace");
        assert!(holds("inHand", &["applejuice", "leftHand"]) && fails("inHand", &["applejuice", "rightHand"]));
        assert!(holds("handEmpty", &["rightHand"]) && fails("handEmpty", &["leftHand"]));
        assert!(holds("onTopOf", &["cup2", "cup1"]) && fails("onTopOf", &["cup1", "cup2"]));
        assert!(holds("onSurface", &["cup1"]) && fails("onSurface", &["cup2"]) && fails("onSurface", &["applejuice"]));
        assert!(fails("handedOver", &["cup1"]));
        let mut handed = world.clone();
        handed.objects[0].handed_over = true;
        assert!(handed.fact("handedOver", &["cup1"]) == WorldFact::Holds);
        assert!(holds("robotLocation", &["Stove"]) && fails("robotLocation", &["Fridge"]));
        assert!(holds("isObject", &["cup1"]) && holds("isHand", &["leftHand"]) && holds("isLocation", &["Fridge"]));
        assert!(fails("isObject", &["cup9"]) && fails("isLocation", &["Garden"]));
        // The door: closed, partly open, fully open, unknown.
        assert!(fails("objOpen", &["Fridge"]) && fails("objPartialOpen", &["Fridge"]));
        for (angle, open, partial) in [(0.5, false, true), (-1.4, true, false), (DOOR_OPEN_RAD, true, false)] {
            let mut door = world.clone();
            door.fridge_door_angle = angle;
            assert_eq!(door.fact("objOpen", &["Fridge"]) == WorldFact::Holds, open, "{angle}");
            assert_eq!(door.fact("objPartialOpen", &["Fridge"]) == WorldFact::Holds, partial, "{angle}");
        }
        let mut unknown = world.clone();
        unknown.fridge_door_angle = f32::NAN;
        assert!(matches!(unknown.fact("objOpen", &["Fridge"]), WorldFact::Unknown(_)));
        // What the world does not model is said, not guessed.
        assert!(matches!(world.fact("objColour", &["cup1", "red"]), WorldFact::Unknown(_)));
        assert!(matches!(world.fact("inHand", &["cup9", "leftHand"]), WorldFact::Unknown(_)));
        assert!(matches!(world.fact("objOpen", &["Stove"]), WorldFact::Unknown(_)));
    }

    #[test]
    fn the_handle_id_is_the_fridge_s_own() {
        assert_eq!(FRIDGE_HANDLE_ID.strip_suffix(".handle"), Some(ids::FRIDGE));
    }
}
