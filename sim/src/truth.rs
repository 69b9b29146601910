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
}

/// A door angle below which the fridge counts as closed in a goal check (rad).
pub const DOOR_CLOSED_RAD: f32 = 0.1;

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
    fn the_handle_id_is_the_fridge_s_own() {
        assert_eq!(FRIDGE_HANDLE_ID.strip_suffix(".handle"), Some(ids::FRIDGE));
    }
}
