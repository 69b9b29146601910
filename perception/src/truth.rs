//! Ground truth: what the simulated world really is, for tests and end-to-end
//! checks of goals (never for the robot's own perception). `spoac sim` prints it as
//! one line of JSON on exit and on SIGUSR1.

use serde::{Deserialize, Serialize};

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
    /// The object id held, `Fridge.handle`, or nothing.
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
}
