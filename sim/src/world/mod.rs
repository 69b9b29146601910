//! The simulated ARMAR-III kitchen: a rapier3d scene stepped at 30 Hz.
//!
//! What rapier simulates: the fixed kitchen (floor, sideboard and stove counters,
//! the fridge cabinet with its shelf, the wall on its right), the objects (dynamic
//! rigid bodies that rest, stack and fall), the fridge door (a dynamic body on a
//! revolute joint with limits, driven by a position motor), and the mobile base
//! (a kinematic body that pushes loose objects out of its way).
//!
//! What the world models on top, each tick ([`World::step`]):
//! * the base drives toward a `GoTo` pose, holonomic like ARMAR-III's platform,
//!   velocity-limited (0.4 m/s, 0.5 rad/s by default);
//! * each hand is a kinematic tool point that moves toward its target at a speed
//!   limit, clamped to a sphere of [`ARM_REACH`] around its shoulder; the fingers
//!   take [`GRIP_CLOSE_TICKS`] to close and [`GRIP_OPEN_TICKS`] to open;
//! * a grip that finishes closing within [`GRASP_TOLERANCE`] of a graspable
//!   object's centre holds it: the object turns kinematic and follows the hand;
//!   opening turns it dynamic again and it falls onto whatever is below;
//! * the door: a hand holding the handle drives the door's motor target along the
//!   arc toward its commanded target; a hand touching the door slab pushes it
//!   (one-sided contact). The right arm cannot move the door open past
//!   [`RIGHT_ARM_DOOR_LIMIT`](crate::kitchen::RIGHT_ARM_DOOR_LIMIT); the left can push
//!   it to the hinge limit;
//! * the operator at `DeliverNode` takes hold of an object held out to them and
//!   pulls (wrist force); opening the hand then hands the object over. To an open,
//!   empty hand held out to them for [`OPERATOR_REACH_TICKS`] they hand an object
//!   that lies on the floor (one that fell: they pick it up wherever it lies) and
//!   hold it in the palm, pressing with [`OPERATOR_OFFER_N`], until the fingers
//!   close on it; a hand drawn back first leaves it at their feet;
//! * faults ([`Fault`](crate::Fault)) from the schedule or [`World::inject`]; a
//!   weak grip ([`Fault::WeakGrip`](crate::Fault::WeakGrip)) draws, each time the
//!   fingers close on an object of its class, whether the object slips
//!   [`WEAK_GRIP_SLIP_TICKS`] later.
//!
//! [`World::sense`] writes the [`SensorFrame`](spoac_ipc_schema::SensorFrame) of
//! the current tick: proprioception exactly, the door, and camera detections of
//! the objects in the head camera's cone that a ray from the camera reaches (so a
//! closed door hides the fridge's contents), with seeded Gaussian noise and
//! dropout. Sensing is a pure function of the world state, the seed and the tick.
//!
//! The code is split by job: `build` (the kitchen, the door, the base and the
//! layout's objects), `motion` (one tick of motors and physics), `grip` (closing,
//! holding, releasing, slipping), `faults`, `sense` (the sensor frame), `queries`
//! (ground truth) and `geometry` (the base frame). This module holds the world's
//! state and its limits.

use rapier3d::dynamics::{ImpulseJointHandle, RigidBodyHandle};
use rapier3d::geometry::ColliderHandle;
use rapier3d::math::{Rotation, Vector};
use rapier3d::pipeline::PhysicsWorld;
use spoac_ipc_schema::{GripState, HAND_COUNT, Name};

use crate::fault::{FaultSchedule, MAX_WEAK_GRIPS};
use crate::layout::{Layout, MAX_OBJECTS, ObjectSpec};
use spoac_perception::kitchen::{Surface, Workspace};

mod build;
mod faults;
mod geometry;
mod grip;
mod motion;
mod queries;
mod sense;

pub use build::{KitchenBox, KitchenPart, kitchen_boxes};
pub use sense::look_at;

/// Simulation rate (ticks per second), the executive's rate.
pub use spoac_ipc_schema::keys::TICK_HZ;
/// Physics substeps per tick (rapier steps at 60 Hz for stable stacking).
pub const PHYSICS_SUBSTEPS: usize = 2;
/// Angular damping of every object (1/s): rapier has no rolling resistance, so
/// a cup that falls on its side would roll across the floor for ever (a soak
/// found one 9 m from the kitchen a minute after it fell); with this it comes
/// to rest within a few seconds, near where it fell, as a real one does.
pub const OBJECT_ANGULAR_DAMPING: f32 = 8.0;
/// Default base speed limit (m/s) when a command gives none.
pub const BASE_DEFAULT_SPEED: f32 = 0.4;
/// Largest base speed (m/s) whatever the command says.
pub const BASE_MAX_SPEED: f32 = 0.5;
/// Base turning rate (rad/s).
pub const BASE_TURN_RATE: f32 = 0.5;
/// Default hand speed (m/s) when a command gives none.
pub const HAND_DEFAULT_SPEED: f32 = 0.3;
/// Largest hand speed (m/s).
pub const HAND_MAX_SPEED: f32 = 0.6;
/// Reach of each arm from its shoulder (m).
pub const ARM_REACH: f32 = 0.9;
/// Shoulders in the base frame (forward, left, up), indexed by hand.
pub const SHOULDERS: [[f32; 3]; HAND_COUNT] = [[0.0, -0.22, 1.30], [0.0, 0.22, 1.30]];
/// Rest poses of the hands in the base frame, indexed by hand.
pub const REST_POSES: [[f32; 3]; HAND_COUNT] = [[0.25, -0.30, 0.95], [0.25, 0.30, 0.95]];
/// Ticks for the fingers to close (0.4 s).
pub const GRIP_CLOSE_TICKS: u32 = 12;
/// Ticks for the fingers to open (0.3 s).
pub const GRIP_OPEN_TICKS: u32 = 9;
/// A closing grip holds an object whose centre is at most this far (m) from the
/// tool point, or the door handle.
pub const GRASP_TOLERANCE: f32 = 0.04;
/// Radius of the hand for pushing (m).
pub const HAND_RADIUS: f32 = 0.04;
/// Head speed (rad/s).
pub const HEAD_RATE: f32 = 1.0;
/// Head pan limits (rad, positive = left).
pub const HEAD_PAN_LIMITS: [f32; 2] = [-1.5, 1.5];
/// Head tilt limits (rad, positive = down).
pub const HEAD_TILT_LIMITS: [f32; 2] = [-0.5, 1.2];
// The camera model is the robot's, shared with perception (which tells from it
// what the camera sees without the world to test against).
pub use spoac_perception::kitchen::{CAMERA_HALF_ANGLE, CAMERA_OFFSET, CAMERA_RANGE};
/// Ticks the operator needs to take hold of an object held out to them.
pub const OPERATOR_REACH_TICKS: u32 = 20;
/// Force (N) the operator pulls with once they hold the object.
pub const OPERATOR_PULL_N: f32 = 15.0;
/// Force (N) at the wrist while the operator holds an object in an open palm.
pub const OPERATOR_OFFER_N: f32 = 3.0;
/// Base collision radius (m).
pub const BASE_RADIUS: f32 = 0.3;
/// Ticks between the fingers closing on an object and a weak grip
/// ([`Fault::WeakGrip`](crate::Fault::WeakGrip)) letting it slip (0.1 s). The
/// frames of these ticks report `closed-on-object`, so a grasp sees its fingers
/// close on the object and starts to lift; the slip comes while it lifts, long
/// before it has lifted and retracted (about 20 ticks at least), so the grasp
/// fails with `ObjectSlipped` and the object falls back onto the surface it stood on.
pub const WEAK_GRIP_SLIP_TICKS: u32 = 3;

// Acceleration-based motor: natural frequency 14 rad/s, damping ratio 1.
const DOOR_MOTOR_STIFFNESS: f32 = 200.0;
const DOOR_MOTOR_DAMPING: f32 = 28.0;

/// How a world is set up.
#[derive(Debug, Clone, PartialEq)]
pub struct WorldConfig {
    /// Seed of every random draw (sensor noise, dropout).
    pub seed: u64,
    /// Standard deviation (m) of the Gaussian noise on each detected point's axes.
    pub noise: f32,
    /// Probability that a visible object is not detected in a frame.
    pub dropout: f32,
    /// Probability that a detection names another object of its class (identity
    /// confusion; 0 by default: identity, class, colour and size are exact).
    pub confusion: f32,
    /// Initial layout ([`Layout::preset`]).
    pub layout: Layout,
    /// Faults applied while stepping.
    pub faults: FaultSchedule,
}

impl Default for WorldConfig {
    /// `make-drink`, seed 0, 5 mm noise, no dropout, no confusion, no faults.
    fn default() -> Self {
        WorldConfig {
            seed: 0,
            noise: 0.005,
            dropout: 0.0,
            confusion: 0.0,
            layout: Layout::make_drink(),
            faults: FaultSchedule::new(),
        }
    }
}

impl WorldConfig {
    /// The default configuration with `layout`.
    pub fn with_layout(layout: Layout) -> WorldConfig {
        WorldConfig { layout, ..WorldConfig::default() }
    }
}

/// A world could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum WorldError {
    /// More objects than [`MAX_OBJECTS`].
    #[error("layout {layout} has {count} objects; at most {MAX_OBJECTS} are supported")]
    TooManyObjects {
        /// Layout name.
        layout: &'static str,
        /// Objects in it.
        count: usize,
    },
    /// Two objects share an id.
    #[error("layout {layout}: object id {id} appears twice")]
    DuplicateObject {
        /// Layout name.
        layout: &'static str,
        /// The id.
        id: Name,
    },
    /// `OnTopOf` names an object that does not come earlier in the layout.
    #[error("layout {layout}: object {id} is placed on object #{index}, which does not come before it")]
    BadPlacement {
        /// Layout name.
        layout: &'static str,
        /// The object placed.
        id: Name,
        /// The index it refers to.
        index: usize,
    },
    /// Two objects start in the same hand, or a hand index is not 0 or 1.
    #[error("layout {layout}: object {id} cannot start in hand {hand}")]
    BadHand {
        /// Layout name.
        layout: &'static str,
        /// The object.
        id: Name,
        /// The hand index.
        hand: usize,
    },
    /// Noise or dropout out of range.
    #[error("bad sensor configuration: {what} = {value} (expected {expected})")]
    BadSensorConfig {
        /// `noise` or `dropout`.
        what: &'static str,
        /// The value.
        value: f32,
        /// The valid range.
        expected: &'static str,
    },
    /// A scheduled weak grip names a class no object of the layout has.
    #[error(
        "fault schedule entry at tick {tick} ({fault}) names class {class}, which no object of layout {layout} has"
    )]
    UnknownFaultClass {
        /// Tick of the entry.
        tick: u64,
        /// The fault, as text.
        fault: String,
        /// The class.
        class: Name,
        /// Layout name.
        layout: &'static str,
    },
    /// A schedule would have more weak grips in force at once than [`MAX_WEAK_GRIPS`].
    #[error(
        "fault schedule entry at tick {tick} ({fault}) would be weak grip number {}; at most {MAX_WEAK_GRIPS} can be \
         in force at once",
        MAX_WEAK_GRIPS + 1
    )]
    TooManyWeakGrips {
        /// World tick at which the entry applies.
        tick: u64,
        /// The fault, as text.
        fault: String,
    },
    /// A scheduled fault names an object the layout does not have.
    #[error("fault schedule entry at tick {tick} ({fault}) names object {id}, which layout {layout} does not have")]
    UnknownFaultObject {
        /// Tick of the entry.
        tick: u64,
        /// The fault, as text.
        fault: String,
        /// The id.
        id: Name,
        /// Layout name.
        layout: &'static str,
    },
}

/// A fault could not be applied.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum FaultError {
    /// No object of that id.
    #[error("no object {0} in the world")]
    UnknownObject(Name),
    /// The workspace has no surface to put an object on.
    #[error("workspace {0} has no surface")]
    NoSurface(Workspace),
    /// No free spot on the destination surface.
    #[error("no free spot for {object} on {surface}")]
    NoFreeSpot {
        /// The object.
        object: Name,
        /// The surface.
        surface: Surface,
    },
    /// No object of that class in the world (a weak grip would never apply).
    #[error("no object of class {0} in the world")]
    UnknownClass(Name),
    /// [`MAX_WEAK_GRIPS`] weak grips are in force already; the new one is refused.
    #[error("{MAX_WEAK_GRIPS} weak grips are in force already; end one first")]
    TooManyWeakGrips,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Holding {
    Nothing,
    Object(usize),
    Handle,
}

#[derive(Debug, Clone)]
struct Hand {
    /// Tool point in the base frame (forward, left, up).
    position: Vector,
    moving: bool,
    grip: GripState,
    /// Fingers commanded closed (closing or closed).
    closed: bool,
    grip_ticks_left: u32,
    holding: Holding,
    /// Which side of the door slab the hand was last on: +1 inside, -1 outside, 0 unknown.
    door_side: f32,
    slip_armed: Option<u32>,
    slip_countdown: Option<u32>,
    wrist_force_n: f32,
}

#[derive(Debug, Clone)]
struct SimObject {
    spec: ObjectSpec,
    body: RigidBodyHandle,
    collider: ColliderHandle,
    holders: [bool; HAND_COUNT],
    /// The hand the object follows while held.
    primary: Option<usize>,
    /// Object centre relative to the primary hand's tool point, base frame.
    grasp_offset: Vector,
    /// Object rotation relative to the base while held.
    grasp_rotation: Rotation,
    hidden: bool,
    handed_over: bool,
}

#[derive(Debug, Clone)]
struct Door {
    body: RigidBodyHandle,
    joint: ImpulseJointHandle,
    target: f32,
    held_by: Option<usize>,
    blocked_at: Option<f32>,
}

#[derive(Debug, Clone, Copy, Default)]
struct Operator {
    hand: Option<usize>,
    reach_ticks: u32,
    /// The open, empty hand held out to the operator, and for how many ticks.
    open_hand: Option<usize>,
    open_ticks: u32,
    /// (hand, object): the object the operator holds in that hand's palm.
    offering: Option<(usize, usize)>,
}

/// The simulated kitchen with ARMAR-III in it. See the module docs.
pub struct World {
    physics: PhysicsWorld,
    seed: u64,
    /// Detection noise, dropout and confusion in force (a fault may change them) and as configured.
    noise: f32,
    dropout: f32,
    confusion: f32,
    configured_noise: f32,
    configured_dropout: f32,
    configured_confusion: f32,
    layout_name: &'static str,
    tick: u64,
    base_pose: [f32; 3],
    base_moving: bool,
    base_body: RigidBodyHandle,
    head: [f32; 2],
    head_moving: bool,
    hands: [Hand; HAND_COUNT],
    objects: Vec<SimObject>,
    door: Door,
    operator: Operator,
    faults: FaultSchedule,
    next_fault: usize,
    faults_applied: u64,
    fault_errors: u64,
    weak_grips: faults::WeakGrips,
}

impl core::fmt::Debug for World {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("World")
            .field("layout", &self.layout_name)
            .field("tick", &self.tick)
            .field("base_pose", &self.base_pose)
            .field("door_angle", &self.fridge_door_angle())
            .finish_non_exhaustive()
    }
}
