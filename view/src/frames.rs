//! The robot's frames: `world` → `base` (the base pose), `base` → each hand (the
//! tool point, without orientation: the simulator models none), and `world` →
//! `fridge_door` (on the hinge axis, turned by the door's angle).

use foxglove::messages::{FrameTransform, FrameTransforms, Quaternion};
use spoac_sim::GroundTruth;
use spoac_sim::kitchen::{DOOR_HINGE, DOOR_Z};

use crate::scene::vec3;
use crate::timestamp;

/// The kitchen's frame (x right, y toward the counters, z up; metres).
pub const WORLD_FRAME: &str = "world";
/// The base: origin on the floor under its centre, x forward, y left.
pub const BASE_FRAME: &str = "base";
/// The fridge door: origin on the hinge axis at mid-height, x from the free edge
/// toward the hinge.
pub const DOOR_FRAME: &str = "fridge_door";

/// The frames of `truth` at `at_ns`. Each hand's frame is named by its id
/// (`rightHand`, `leftHand`).
pub fn frames(truth: &GroundTruth, at_ns: u64) -> FrameTransforms {
    let time = Some(timestamp(at_ns));
    let [x, y, heading] = truth.base_pose;
    let mut transforms = vec![FrameTransform {
        timestamp: time,
        parent_frame_id: WORLD_FRAME.to_owned(),
        child_frame_id: BASE_FRAME.to_owned(),
        translation: Some(vec3([f64::from(x), f64::from(y), 0.0])),
        rotation: Some(yaw(f64::from(heading))),
    }];
    for hand in &truth.hands {
        let [fx, fy] = world_to_base_xy(truth.base_pose, hand.position);
        transforms.push(FrameTransform {
            timestamp: time,
            parent_frame_id: BASE_FRAME.to_owned(),
            child_frame_id: hand.id.clone(),
            translation: Some(vec3([f64::from(fx), f64::from(fy), f64::from(hand.position[2])])),
            rotation: Some(yaw(0.0)),
        });
    }
    let angle = if truth.fridge_door_angle.is_finite() { truth.fridge_door_angle } else { 0.0 };
    transforms.push(FrameTransform {
        timestamp: time,
        parent_frame_id: WORLD_FRAME.to_owned(),
        child_frame_id: DOOR_FRAME.to_owned(),
        translation: Some(vec3([
            f64::from(DOOR_HINGE[0]),
            f64::from(DOOR_HINGE[1]),
            f64::from(DOOR_Z[0] + DOOR_Z[1]) / 2.0,
        ])),
        rotation: Some(yaw(f64::from(angle))),
    });
    FrameTransforms { transforms }
}

/// A rotation about +z by `heading` rad.
pub(crate) fn yaw(heading: f64) -> Quaternion {
    let (s, c) = (heading / 2.0).sin_cos();
    Quaternion { x: 0.0, y: 0.0, z: s, w: c }
}

/// A world point's x, y in the frame of a base at `pose` (x, y, heading).
pub(crate) fn world_to_base_xy(pose: [f32; 3], p: [f32; 3]) -> [f32; 2] {
    let (s, c) = pose[2].sin_cos();
    let (dx, dy) = (p[0] - pose[0], p[1] - pose[1]);
    [c * dx + s * dy, -s * dx + c * dy]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_base_quarter_turn_maps_world_y_to_base_forward() {
        let [fx, fy] = world_to_base_xy([1.0, 1.0, core::f32::consts::FRAC_PI_2], [1.0, 2.0, 0.9]);
        assert!((fx - 1.0).abs() < 1e-6 && fy.abs() < 1e-6, "{fx} {fy}");
        let q = yaw(core::f64::consts::PI);
        assert!((q.z - 1.0).abs() < 1e-12 && q.w.abs() < 1e-12);
    }
}
