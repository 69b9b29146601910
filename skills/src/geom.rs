//! Vector helpers on [`glam::Vec3`] (world frame, metres, radians; z up) for what
//! glam does not say in one call: horizontal distances and directions, the
//! robot's right, headings, angle wrapping, bounded steps and smoothing.
//!
//! Skills compute with [`Vec3`]. STM values and the `SensorFrame`/`MotorCommand`
//! fields stay `[f32; 3]` (fixed-layout contracts shared with other processes), so
//! they are converted where they are read or written (`Vec3::from`, `to_array`);
//! [`dist`] and [`dist_xy`] take either. A base pose is not a vector: it stays a
//! [`Pose`] `[x, y, heading]`.
//!
//! Every direction the skills use is derived from perceived geometry (base pose,
//! object, hinge), never from a fixed axis, so the skills hold in any right-handed
//! world frame with z up.

pub use glam::Vec3;

/// A base pose `[x, y, heading]` as STM `base.pose` and the sensor frame hold it.
pub type Pose = [f32; 3];

/// Straight up.
pub const UP: Vec3 = Vec3::Z;

/// Distance between two points (vectors or `[f32; 3]` values).
pub fn dist(a: impl Into<Vec3>, b: impl Into<Vec3>) -> f32 {
    a.into().distance(b.into())
}

/// Distance in the horizontal plane (vectors, `[f32; 3]` values or poses).
pub fn dist_xy(a: impl Into<Vec3>, b: impl Into<Vec3>) -> f32 {
    let (a, b) = (a.into(), b.into());
    (a.x - b.x).hypot(a.y - b.y)
}

/// The horizontal unit vector of `v`, or `None` when `v` is (nearly) vertical.
pub fn unit_xy(v: Vec3) -> Option<Vec3> {
    let len = v.x.hypot(v.y);
    (len > 1e-6).then(|| Vec3::new(v.x / len, v.y / len, 0.0))
}

/// The horizontal direction 90° clockwise of `forward` seen from above: the
/// robot's right when it faces `forward` (z up, right-handed frame).
pub fn right_of(forward: Vec3) -> Vec3 {
    Vec3::new(forward.y, -forward.x, 0.0)
}

/// The unit direction of a heading angle (counter-clockwise from +x).
pub fn heading_dir(heading: f32) -> Vec3 {
    Vec3::new(heading.cos(), heading.sin(), 0.0)
}

/// `a` wrapped into (-π, π].
pub fn wrap_angle(a: f32) -> f32 {
    let two_pi = core::f32::consts::TAU;
    let mut w = a % two_pi;
    if w > core::f32::consts::PI {
        w -= two_pi;
    } else if w <= -core::f32::consts::PI {
        w += two_pi;
    }
    w
}

/// Moves `from` toward `to` by at most `step`. (`Vec3::move_towards` snaps to `to`
/// within 0.1 mm; this steps down to 1e-9 m, as the skills' timings assume.)
pub fn step_toward(from: Vec3, to: Vec3, step: f32) -> Vec3 {
    let d = to - from;
    let len = d.length();
    if len <= step || len < 1e-9 { to } else { from + d * (step / len) }
}

/// Exponential smoothing of a noisy measurement: `prev + (new - prev) * alpha`.
/// (`Vec3::lerp` computes `prev * (1 - alpha) + new * alpha`, which rounds differently.)
pub fn smooth(prev: Vec3, new: Vec3, alpha: f32) -> Vec3 {
    prev + (new - prev) * alpha
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn right_of_forward_is_clockwise_in_both_project_frames() {
        // robot.rs frame: x forward, y left → right is -y.
        assert_eq!(right_of(Vec3::X), Vec3::new(0.0, -1.0, 0.0));
        // stm-keys frame: x right, y forward → right is +x.
        assert_eq!(right_of(Vec3::Y), Vec3::new(1.0, -0.0, 0.0));
    }

    #[test]
    fn wrap_angle_stays_in_half_open_range() {
        assert!((wrap_angle(3.5 * core::f32::consts::PI) + 0.5 * core::f32::consts::PI).abs() < 1e-5);
        assert!((wrap_angle(-0.25) + 0.25).abs() < 1e-6);
        assert!(wrap_angle(core::f32::consts::PI) > 0.0);
    }

    #[test]
    fn step_toward_never_overshoots() {
        assert_eq!(step_toward(Vec3::ZERO, Vec3::new(0.1, 0.0, 0.0), 0.5), Vec3::new(0.1, 0.0, 0.0));
        let p = step_toward(Vec3::ZERO, Vec3::X, 0.25);
        assert!((p[0] - 0.25).abs() < 1e-6);
    }

    #[test]
    fn distances_take_vectors_and_contract_arrays_alike() {
        assert_eq!(dist([0.0, 0.0, 0.0], Vec3::new(3.0, 4.0, 0.0)), 5.0);
        assert_eq!(dist_xy([0.0, 0.0, 1.0], [3.0, 4.0, -1.0]), 5.0);
    }
}
