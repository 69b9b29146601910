//! The kitchen map: where the workspaces, surfaces and the fridge are. Both the
//! simulated world (which builds its colliders from it) and the robot's own
//! perception (`LocationPerceptor`, which knows the map as ARMAR-III did) read these
//! constants, so they cannot drift apart.
//!
//! Frame: x right, y forward (away from the operator toward the counters), z up;
//! metres and radians. A heading is measured counter-clockwise from +x, so a robot
//! facing the counters has heading π/2.
//!
//! ```text
//!   y
//!   ^        Sideboard          Stove                 Fridge  |wall
//!   |     [x -0.6 .. 0.6]    [x 1.5 .. 2.5]         [3.7..4.3]|
//!   |      top z 0.90         top z 0.90            shelf 1.00|
//! 1.3 -      (robot)           (robot)            (robot)     |
//!   |
//! -0.4 -                      (robot, facing -y)
//! -1.0 -                      operator = DeliverNode
//!   +---------------------------------------------------------> x
//! ```
//!
//! This module must never depend on the simulator: it is the robot's prior
//! knowledge, not ground truth about objects.

use core::f32::consts::FRAC_PI_2;
use core::fmt;

use spoac_ipc_schema::keys::ids;

/// The workspaces ARMAR-III moves between (thesis section 5).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Workspace {
    /// The counter where drinks are served.
    Sideboard,
    /// The stove counter (the blue cup starts here).
    Stove,
    /// The fridge (apple juice inside, door hinged on its right).
    Fridge,
    /// Where the operator stands for hand-overs.
    DeliverNode,
}

impl Workspace {
    /// Every workspace, in map order.
    pub const ALL: [Workspace; 4] = [Workspace::Sideboard, Workspace::Stove, Workspace::Fridge, Workspace::DeliverNode];

    /// The STM id (`Sideboard`), from [`ids`].
    pub const fn id(self) -> &'static str {
        match self {
            Workspace::Sideboard => ids::SIDEBOARD,
            Workspace::Stove => ids::STOVE,
            Workspace::Fridge => ids::FRIDGE,
            Workspace::DeliverNode => ids::DELIVER_NODE,
        }
    }

    /// Parses an id, ignoring ASCII case (`stove` → `Stove`).
    pub fn from_id(id: &str) -> Option<Workspace> {
        Workspace::ALL.into_iter().find(|w| w.id().eq_ignore_ascii_case(id))
    }

    /// Where the base stands to work here: x, y (m) and heading (rad).
    pub const fn standing_pose(self) -> [f32; 3] {
        match self {
            Workspace::Sideboard => [0.0, 1.3, FRAC_PI_2],
            Workspace::Stove => [2.0, 1.3, FRAC_PI_2],
            // Left of the door's swing: the wall on the fridge's right keeps the
            // robot from standing in front of the hinge (thesis section 5).
            Workspace::Fridge => [3.7, 1.3, FRAC_PI_2],
            Workspace::DeliverNode => [2.0, -0.4, -FRAC_PI_2],
        }
    }

    /// The surface objects are placed on here, if any.
    pub const fn surface(self) -> Option<Surface> {
        match self {
            Workspace::Sideboard => Some(Surface::Sideboard),
            Workspace::Stove => Some(Surface::Stove),
            Workspace::Fridge => Some(Surface::FridgeShelf),
            Workspace::DeliverNode => None,
        }
    }
}

impl fmt::Display for Workspace {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.id())
    }
}

/// A horizontal surface objects can rest on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Surface {
    /// The sideboard counter top.
    Sideboard,
    /// The stove top.
    Stove,
    /// The shelf board inside the fridge.
    FridgeShelf,
    /// The floor (where dropped things end up).
    Floor,
}

impl Surface {
    /// Every surface.
    pub const ALL: [Surface; 4] = [Surface::Sideboard, Surface::Stove, Surface::FridgeShelf, Surface::Floor];

    /// Name for reports (`Sideboard`, `FridgeShelf`, `Floor`). A counter is named
    /// after its workspace, so a ground-truth surface compares with a workspace id.
    pub const fn name(self) -> &'static str {
        match self {
            Surface::Sideboard => ids::SIDEBOARD,
            Surface::Stove => ids::STOVE,
            Surface::FridgeShelf => "FridgeShelf",
            Surface::Floor => "Floor",
        }
    }

    /// The workspace the surface belongs to (`None` for the floor).
    pub const fn workspace(self) -> Option<Workspace> {
        match self {
            Surface::Sideboard => Some(Workspace::Sideboard),
            Surface::Stove => Some(Workspace::Stove),
            Surface::FridgeShelf => Some(Workspace::Fridge),
            Surface::Floor => None,
        }
    }

    /// Top height (m).
    pub const fn height(self) -> f32 {
        match self {
            Surface::Sideboard | Surface::Stove => COUNTER_HEIGHT,
            Surface::FridgeShelf => FRIDGE_SHELF_HEIGHT,
            Surface::Floor => 0.0,
        }
    }

    /// Footprint of the top: `[x_min, x_max, y_min, y_max]`.
    pub const fn footprint(self) -> [f32; 4] {
        match self {
            Surface::Sideboard => [-0.6, 0.6, 1.7, 2.3],
            Surface::Stove => [1.5, 2.5, 1.7, 2.3],
            Surface::FridgeShelf => {
                [FRIDGE_X_MIN + FRIDGE_WALL, FRIDGE_X_MAX - FRIDGE_WALL, FRIDGE_FRONT_Y, FRIDGE_BACK_Y - FRIDGE_WALL]
            }
            Surface::Floor => [-10.0, 10.0, -10.0, 10.0],
        }
    }

    /// Centre of the free placing area, at the top height (`surface.place`,
    /// `shelf.point`): near the front edge, within the arms' reach from the
    /// standing pose.
    pub const fn place_point(self) -> [f32; 3] {
        match self {
            Surface::Sideboard => [0.0, 1.85, COUNTER_HEIGHT],
            Surface::Stove => [2.0, 1.85, COUNTER_HEIGHT],
            Surface::FridgeShelf => [3.95, 2.08, FRIDGE_SHELF_HEIGHT],
            Surface::Floor => [0.0, 0.0, 0.0],
        }
    }

    /// Whether a point's x, y lie on the footprint, `margin` m inside its edges.
    pub fn contains_xy(self, x: f32, y: f32, margin: f32) -> bool {
        let [x0, x1, y0, y1] = self.footprint();
        x >= x0 + margin && x <= x1 - margin && y >= y0 + margin && y <= y1 - margin
    }
}

impl fmt::Display for Surface {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Height of the sideboard and stove tops (m).
pub const COUNTER_HEIGHT: f32 = 0.90;
/// An object whose bottom is below this height (m) rests on no workspace's
/// surface: it lies on the floor, or is falling. Halfway between the floor and
/// the lowest counter, far beyond detection noise.
pub const OFF_SURFACE_BELOW_M: f32 = COUNTER_HEIGHT / 2.0;

/// Whether an object seen at `point` (its centre) with extent `size` rests
/// below every workspace surface (on the floor, or falling).
pub fn below_every_surface(point: [f32; 3], size: [f32; 3]) -> bool {
    point[2] - size[2] / 2.0 < OFF_SURFACE_BELOW_M
}
/// Height of the fridge shelf's top (m).
pub const FRIDGE_SHELF_HEIGHT: f32 = 1.00;
/// Fridge cabinet: left outer side (m).
pub const FRIDGE_X_MIN: f32 = 3.7;
/// Fridge cabinet: right outer side (m).
pub const FRIDGE_X_MAX: f32 = 4.3;
/// Fridge cabinet: front plane, where the door closes (m).
pub const FRIDGE_FRONT_Y: f32 = 2.0;
/// Fridge cabinet: back outer side (m).
pub const FRIDGE_BACK_Y: f32 = 2.6;
/// Fridge cabinet height (m).
pub const FRIDGE_HEIGHT: f32 = 1.8;
/// Fridge wall thickness (m).
pub const FRIDGE_WALL: f32 = 0.03;
/// The wall right of the fridge: its inner face (m). It keeps the robot and the
/// door's swing on the left.
pub const WALL_X: f32 = 4.45;

/// Door hinge axis position (x, y); vertical axis on the fridge's right front edge.
pub const DOOR_HINGE: [f32; 2] = [FRIDGE_X_MAX, FRIDGE_FRONT_Y - DOOR_THICKNESS / 2.0];
/// Door width, hinge to free edge (m).
pub const DOOR_WIDTH: f32 = 0.6;
/// Door thickness (m).
pub const DOOR_THICKNESS: f32 = 0.05;
/// Door bottom and top edges (m).
pub const DOOR_Z: [f32; 2] = [0.05, 1.75];
/// Handle: distance from the hinge along the door (m).
pub const HANDLE_RADIUS: f32 = 0.55;
/// Handle: stand-off in front of the door's outer face (m).
pub const HANDLE_STANDOFF: f32 = 0.06;
/// Handle height (m).
pub const HANDLE_Z: f32 = 1.05;
/// Largest opening angle the hinge allows (rad): "fully open".
pub const DOOR_MAX_ANGLE: f32 = 1.65;
/// The right arm cannot move the door open beyond this angle from the fridge
/// standing pose (the wall keeps the robot from stepping right; thesis section 5).
pub const RIGHT_ARM_DOOR_LIMIT: f32 = 0.65;
/// The left arm can push the door up to the hinge limit.
pub const LEFT_ARM_DOOR_LIMIT: f32 = DOOR_MAX_ANGLE;

/// Where the operator stands at `DeliverNode` (x, y).
pub const OPERATOR_POSITION: [f32; 2] = [2.0, -1.0];

/// How far (m) the base may be from a workspace's standing pose for the robot to
/// be "at" it (`robotLocation`; `docs/stm-keys.md`).
pub const LOCATION_TOLERANCE: f32 = 0.3;

/// The workspace whose standing pose is nearest to `pose` (x, y, heading) and
/// within [`LOCATION_TOLERANCE`], if any.
pub fn workspace_at(pose: [f32; 3]) -> Option<Workspace> {
    let mut best: Option<(Workspace, f32)> = None;
    for workspace in Workspace::ALL {
        let [x, y, _] = workspace.standing_pose();
        let distance = ((pose[0] - x).powi(2) + (pose[1] - y).powi(2)).sqrt();
        if distance <= LOCATION_TOLERANCE && best.is_none_or(|(_, d)| distance < d) {
            best = Some((workspace, distance));
        }
    }
    best.map(|(w, _)| w)
}

/// The door's unit direction from the hinge toward its free edge at `angle` rad.
pub fn door_direction(angle: f32) -> [f32; 2] {
    [-angle.cos(), -angle.sin()]
}

/// The door's inner-face normal (toward the cabinet when closed) at `angle` rad.
pub fn door_inner_normal(angle: f32) -> [f32; 2] {
    [-angle.sin(), angle.cos()]
}

/// Handle position (world) at door `angle` rad.
pub fn handle_position(angle: f32) -> [f32; 3] {
    let [ux, uy] = door_direction(angle);
    let [nx, ny] = door_inner_normal(angle);
    let offset = DOOR_THICKNESS / 2.0 + HANDLE_STANDOFF;
    [DOOR_HINGE[0] + HANDLE_RADIUS * ux - offset * nx, DOOR_HINGE[1] + HANDLE_RADIUS * uy - offset * ny, HANDLE_Z]
}

/// The door's opening (rad) at which it counts as partially open: room for the
/// left hand to get behind it (`objPartialOpen`).
pub const PARTIAL_OPEN_RAD: f32 = 0.5;
/// The door's opening (rad) at which it counts as completely open (`objOpen`).
pub const COMPLETE_OPEN_RAD: f32 = 1.4;
/// Below this opening (rad) the door counts as closed.
pub const CLOSED_RAD: f32 = 0.05;

/// What a door's opening says of the thesis's door facts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DoorOpening {
    /// Below [`CLOSED_RAD`]: `objOpen` and `objPartialOpen` are false.
    Closed,
    /// From [`PARTIAL_OPEN_RAD`] to [`COMPLETE_OPEN_RAD`]: `objPartialOpen`.
    Partial,
    /// From [`COMPLETE_OPEN_RAD`]: `objOpen`.
    Complete,
    /// Between closed and partially open: neither state a plan knows.
    Ajar,
}

impl DoorOpening {
    /// The state of a door open by `angle` rad.
    pub fn of(angle: f32) -> DoorOpening {
        if angle < CLOSED_RAD {
            DoorOpening::Closed
        } else if angle >= COMPLETE_OPEN_RAD {
            DoorOpening::Complete
        } else if angle >= PARTIAL_OPEN_RAD {
            DoorOpening::Partial
        } else {
            DoorOpening::Ajar
        }
    }
}

/// The robot's camera: position in the base frame (forward, left, up).
pub const CAMERA_OFFSET: [f32; 3] = [0.05, 0.0, 1.55];
/// Half-angle of the camera's field-of-view cone (rad).
pub const CAMERA_HALF_ANGLE: f32 = 0.6;
/// Farthest distance at which the camera recognises something (m). Shorter than
/// the distance between workspaces (about 2 m), so an object is only recognised
/// from the workspace it is at — which is what `objLocation` assumes (thesis 5.1).
pub const CAMERA_RANGE: f32 = 1.6;

/// The camera's position (world) on a base at `base_pose` (x, y, yaw).
pub fn camera_position(base_pose: [f32; 3]) -> [f32; 3] {
    let (s, c) = base_pose[2].sin_cos();
    let [fx, ly, up] = CAMERA_OFFSET;
    [base_pose[0] + c * fx - s * ly, base_pose[1] + s * fx + c * ly, up]
}

/// The camera's unit viewing direction (world) for a base at `base_pose` and the
/// head at `head` (pan, tilt; positive tilt looks down).
pub fn camera_direction(base_pose: [f32; 3], head: [f32; 2]) -> [f32; 3] {
    let yaw = base_pose[2] + head[0];
    let pitch = head[1];
    [pitch.cos() * yaw.cos(), pitch.cos() * yaw.sin(), -pitch.sin()]
}

/// How far off the camera's axis (rad) `point` lies, if it is within the
/// camera's range and cone (no occlusion test: callers that need one have the
/// world to test against).
pub fn off_camera_axis(base_pose: [f32; 3], head: [f32; 2], point: [f32; 3]) -> Option<f32> {
    let camera = camera_position(base_pose);
    let view = camera_direction(base_pose, head);
    let to = [point[0] - camera[0], point[1] - camera[1], point[2] - camera[2]];
    let distance = (to[0] * to[0] + to[1] * to[1] + to[2] * to[2]).sqrt();
    if !(0.05..=CAMERA_RANGE).contains(&distance) {
        return None;
    }
    let cos = (to[0] * view[0] + to[1] * view[1] + to[2] * view[2]) / distance;
    let off_axis = cos.clamp(-1.0, 1.0).acos();
    (off_axis <= CAMERA_HALF_ANGLE).then_some(off_axis)
}

/// Polar coordinates of `(x, y)` around the door hinge, in the door's angle
/// convention: `(radius, angle)` where a point on the door at opening θ has angle θ.
pub fn around_hinge(x: f32, y: f32) -> (f32, f32) {
    let vx = x - DOOR_HINGE[0];
    let vy = y - DOOR_HINGE[1];
    ((vx * vx + vy * vy).sqrt(), (-vy).atan2(-vx))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_standing_pose_is_its_own_location() {
        for workspace in Workspace::ALL {
            assert_eq!(workspace_at(workspace.standing_pose()), Some(workspace));
        }
        assert_eq!(workspace_at([1.0, 0.5, 0.0]), None, "between workspaces");
    }

    #[test]
    fn the_map_s_workspaces_are_the_registered_ids() {
        assert_eq!(Workspace::ALL.map(Workspace::id), ids::WORKSPACES);
        assert_eq!(Workspace::Stove.id(), "Stove");
        assert_eq!(Surface::Sideboard.name(), Workspace::Sideboard.id());
        assert_eq!(Surface::FridgeShelf.name(), "FridgeShelf");
    }

    #[test]
    fn workspace_ids_parse_case_insensitively() {
        assert_eq!(Workspace::from_id("stove"), Some(Workspace::Stove));
        assert_eq!(Workspace::from_id("Kitchen"), None);
    }

    #[test]
    fn the_handle_swings_toward_the_robot_as_the_door_opens() {
        let closed = handle_position(0.0);
        let open = handle_position(1.0);
        assert!(closed[1] < FRIDGE_FRONT_Y, "handle in front of the door");
        assert!(open[1] < closed[1] && open[0] > closed[0], "opens toward the right and out");
        let (radius, angle) = around_hinge(open[0], open[1]);
        assert!(radius > HANDLE_RADIUS && (angle - 1.0).abs() < 0.2, "{radius} {angle}");
    }
}
