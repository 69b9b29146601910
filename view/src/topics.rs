//! The Foxglove channels' topic names, in one place: the live server advertises
//! them and a recording writes its Foxglove channels under the same names, so a
//! layout saved in the Foxglove app works for both.

/// The 3D scene (`foxglove.SceneUpdate`).
pub const SCENE: &str = "/scene";
/// The robot's frames (`foxglove.FrameTransforms`).
pub const FRAMES: &str = "/tf";
/// CEA and planner events (`foxglove.Log`).
pub const LOG: &str = "/log";
/// The current plan and OAC queue ([`PlanText`](crate::PlanText), JSON).
pub const PLAN: &str = "/plan";

/// Every topic, in the order above.
pub const ALL: [&str; 4] = [SCENE, FRAMES, LOG, PLAN];
