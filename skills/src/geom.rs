//! Small `[f32; 3]` vector helpers (world frame, metres, radians; z up).
//!
//! Every direction the skills use is derived from perceived geometry (base pose,
//! object, hinge), never from a fixed axis, so the skills hold in any right-handed
//! world frame with z up.

/// A point or direction in the world frame.
pub type Vec3 = [f32; 3];

/// Straight up.
pub const UP: Vec3 = [0.0, 0.0, 1.0];

/// `a + b`.
pub fn add(a: Vec3, b: Vec3) -> Vec3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

/// `a - b`.
pub fn sub(a: Vec3, b: Vec3) -> Vec3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// `a * k`.
pub fn scale(a: Vec3, k: f32) -> Vec3 {
    [a[0] * k, a[1] * k, a[2] * k]
}

/// `a + b * k`.
pub fn add_scaled(a: Vec3, b: Vec3, k: f32) -> Vec3 {
    add(a, scale(b, k))
}

/// Dot product.
pub fn dot(a: Vec3, b: Vec3) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Euclidean length.
pub fn norm(a: Vec3) -> f32 {
    dot(a, a).sqrt()
}

/// Distance between two points.
pub fn dist(a: Vec3, b: Vec3) -> f32 {
    norm(sub(a, b))
}

/// Distance in the horizontal plane.
pub fn dist_xy(a: Vec3, b: Vec3) -> f32 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// The horizontal unit vector of `v`, or `None` when `v` is (nearly) vertical.
pub fn unit_xy(v: Vec3) -> Option<Vec3> {
    let len = v[0].hypot(v[1]);
    (len > 1e-6).then(|| [v[0] / len, v[1] / len, 0.0])
}

/// The horizontal direction 90° clockwise of `forward` seen from above: the
/// robot's right when it faces `forward` (z up, right-handed frame).
pub fn right_of(forward: Vec3) -> Vec3 {
    [forward[1], -forward[0], 0.0]
}

/// The unit direction of a heading angle (counter-clockwise from +x).
pub fn heading_dir(heading: f32) -> Vec3 {
    [heading.cos(), heading.sin(), 0.0]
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

/// Moves `from` toward `to` by at most `step`.
pub fn step_toward(from: Vec3, to: Vec3, step: f32) -> Vec3 {
    let d = sub(to, from);
    let len = norm(d);
    if len <= step || len < 1e-9 { to } else { add_scaled(from, d, step / len) }
}

/// Exponential smoothing of a noisy measurement: `prev + (new - prev) * alpha`.
pub fn smooth(prev: Vec3, new: Vec3, alpha: f32) -> Vec3 {
    add_scaled(prev, sub(new, prev), alpha)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn right_of_forward_is_clockwise_in_both_project_frames() {
        // robot.rs frame: x forward, y left → right is -y.
        assert_eq!(right_of([1.0, 0.0, 0.0]), [0.0, -1.0, 0.0]);
        // stm-keys frame: x right, y forward → right is +x.
        assert_eq!(right_of([0.0, 1.0, 0.0]), [1.0, -0.0, 0.0]);
    }

    #[test]
    fn wrap_angle_stays_in_half_open_range() {
        assert!((wrap_angle(3.5 * core::f32::consts::PI) + 0.5 * core::f32::consts::PI).abs() < 1e-5);
        assert!((wrap_angle(-0.25) + 0.25).abs() < 1e-6);
        assert!(wrap_angle(core::f32::consts::PI) > 0.0);
    }

    #[test]
    fn step_toward_never_overshoots() {
        assert_eq!(step_toward([0.0; 3], [0.1, 0.0, 0.0], 0.5), [0.1, 0.0, 0.0]);
        let p = step_toward([0.0; 3], [1.0, 0.0, 0.0], 0.25);
        assert!((p[0] - 0.25).abs() < 1e-6);
    }
}
