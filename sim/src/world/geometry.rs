//! The base frame (forward, left, up) and the small vector helpers every job of the
//! world shares.

use core::f32::consts::{PI, TAU};

use rapier3d::math::{Pose, Rotation, Vector};

pub(super) fn v(a: [f32; 3]) -> Vector {
    Vector::new(a[0], a[1], a[2])
}

pub(super) fn arr(p: Vector) -> [f32; 3] {
    [p.x, p.y, p.z]
}

pub(super) fn wrap_angle(a: f32) -> f32 {
    let mut a = (a + PI) % TAU;
    if a < 0.0 {
        a += TAU;
    }
    a - PI
}

/// Base frame (forward, left, up) → world, for a base at `pose`.
pub(super) fn base_to_world(pose: [f32; 3], p: Vector) -> Vector {
    let (s, c) = pose[2].sin_cos();
    Vector::new(pose[0] + c * p.x - s * p.y, pose[1] + s * p.x + c * p.y, p.z)
}

/// World → base frame (forward, left, up), for a base at `pose`.
pub(super) fn world_to_base(pose: [f32; 3], p: Vector) -> Vector {
    let (s, c) = pose[2].sin_cos();
    let dx = p.x - pose[0];
    let dy = p.y - pose[1];
    Vector::new(c * dx + s * dy, -s * dx + c * dy, p.z)
}

pub(super) fn finite3(a: [f32; 3]) -> bool {
    a.iter().all(|x| x.is_finite())
}

pub(super) fn pose_of(base_pose: [f32; 3]) -> Pose {
    Pose::from_parts(Vector::new(base_pose[0], base_pose[1], 0.0), Rotation::from_rotation_z(base_pose[2]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_round_trip() {
        let pose = [1.0, 2.0, 0.7];
        let p = Vector::new(0.3, -0.2, 1.1);
        let back = world_to_base(pose, base_to_world(pose, p));
        assert!((back - p).length() < 1e-5);
    }
}
