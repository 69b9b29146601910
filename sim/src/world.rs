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
//!   pulls (wrist force); opening the hand then hands the object over;
//! * faults ([`Fault`]) from the schedule or [`World::inject`].
//!
//! [`World::sense`] writes the [`SensorFrame`] of the current tick: proprioception
//! exactly, the door, and camera detections of the objects in the head camera's
//! cone that a ray from the camera reaches (so a closed door hides the fridge's
//! contents), with seeded Gaussian noise and dropout. Sensing is a pure function
//! of the world state, the seed and the tick.

use core::f32::consts::{FRAC_PI_2, PI, TAU};

use rapier3d::dynamics::{
    ImpulseJointHandle, JointAxis, RevoluteJointBuilder, RigidBodyBuilder, RigidBodyHandle, RigidBodyType,
};
use rapier3d::geometry::{ColliderBuilder, ColliderHandle, Ray};
use rapier3d::math::{Pose, Rotation, Vector};
use rapier3d::pipeline::{PhysicsWorld, QueryFilter};
use spoac_ipc_schema::keys::{self, ids};
use spoac_ipc_schema::{
    ArmMode, BaseMode, BaseState, Detection, DoorState, GripCommand, GripState, HAND_COUNT, HandCommand, HandState,
    MotorCommand, Name, RIGHT_HAND, SensorFrame,
};

use crate::fault::{Fault, FaultSchedule};
use crate::layout::{Layout, MAX_OBJECTS, ObjectSpec, Placement, Shape};
use crate::rng::SplitMix64;
use crate::truth::{GroundTruth, HandTruth, ObjectTruth};
use spoac_perception::kitchen::{
    self, COUNTER_HEIGHT, DOOR_HINGE, DOOR_MAX_ANGLE, DOOR_THICKNESS, DOOR_WIDTH, DOOR_Z, FRIDGE_BACK_Y,
    FRIDGE_FRONT_Y, FRIDGE_HEIGHT, FRIDGE_SHELF_HEIGHT, FRIDGE_WALL, FRIDGE_X_MAX, FRIDGE_X_MIN, HANDLE_RADIUS,
    LEFT_ARM_DOOR_LIMIT, RIGHT_ARM_DOOR_LIMIT, Surface, WALL_X, Workspace,
};

/// Simulation rate (ticks per second), the executive's rate.
pub use spoac_ipc_schema::keys::TICK_HZ;
/// Physics substeps per tick (rapier steps at 60 Hz for stable stacking).
pub const PHYSICS_SUBSTEPS: usize = 2;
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
/// Camera position in the base frame (forward, left, up).
pub const CAMERA_OFFSET: [f32; 3] = [0.05, 0.0, 1.55];
/// Half-angle of the camera's field-of-view cone (rad).
pub const CAMERA_HALF_ANGLE: f32 = 0.6;
/// Farthest distance at which objects are recognised (m). Shorter than the
/// distance between workspaces (about 2 m), so an object is only recognised from
/// the workspace it is at — which is what `objLocation` assumes (thesis 5.1).
pub const CAMERA_RANGE: f32 = 1.6;
/// Ticks the operator needs to take hold of an object held out to them.
pub const OPERATOR_REACH_TICKS: u32 = 20;
/// Force (N) the operator pulls with once they hold the object.
pub const OPERATOR_PULL_N: f32 = 15.0;
/// Base collision radius (m).
pub const BASE_RADIUS: f32 = 0.3;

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
    /// Initial layout ([`Layout::preset`]).
    pub layout: Layout,
    /// Faults applied while stepping.
    pub faults: FaultSchedule,
}

impl Default for WorldConfig {
    /// `make-drink`, seed 0, 5 mm noise, no dropout, no faults.
    fn default() -> Self {
        WorldConfig { seed: 0, noise: 0.005, dropout: 0.0, layout: Layout::make_drink(), faults: FaultSchedule::new() }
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
}

/// The simulated kitchen with ARMAR-III in it. See the module docs.
pub struct World {
    physics: PhysicsWorld,
    seed: u64,
    /// Detection noise and dropout in force (a fault may change them) and as configured.
    noise: f32,
    dropout: f32,
    configured_noise: f32,
    configured_dropout: f32,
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

fn v(a: [f32; 3]) -> Vector {
    Vector::new(a[0], a[1], a[2])
}

fn arr(p: Vector) -> [f32; 3] {
    [p.x, p.y, p.z]
}

fn wrap_angle(a: f32) -> f32 {
    let mut a = (a + PI) % TAU;
    if a < 0.0 {
        a += TAU;
    }
    a - PI
}

/// Base frame (forward, left, up) → world, for a base at `pose`.
fn base_to_world(pose: [f32; 3], p: Vector) -> Vector {
    let (s, c) = pose[2].sin_cos();
    Vector::new(pose[0] + c * p.x - s * p.y, pose[1] + s * p.x + c * p.y, p.z)
}

/// World → base frame (forward, left, up), for a base at `pose`.
fn world_to_base(pose: [f32; 3], p: Vector) -> Vector {
    let (s, c) = pose[2].sin_cos();
    let dx = p.x - pose[0];
    let dy = p.y - pose[1];
    Vector::new(c * dx + s * dy, -s * dx + c * dy, p.z)
}

fn speed_limit(requested: f32, default: f32, max: f32) -> f32 {
    if requested.is_finite() && requested > 0.0 { requested.min(max) } else { default }
}

fn finite3(a: [f32; 3]) -> bool {
    a.iter().all(|x| x.is_finite())
}

/// The door's angle offset between the handle's polar angle and the door's.
fn handle_angle_offset() -> f32 {
    let h = kitchen::handle_position(0.0);
    kitchen::around_hinge(h[0], h[1]).1
}

impl World {
    /// Builds the kitchen, places the layout's objects and lets them settle.
    pub fn new(config: WorldConfig) -> Result<World, WorldError> {
        let WorldConfig { seed, noise, dropout, layout, faults } = config;
        if !(noise.is_finite() && noise >= 0.0) {
            return Err(WorldError::BadSensorConfig { what: "noise", value: noise, expected: "at least 0 m" });
        }
        if !(0.0..=1.0).contains(&dropout) {
            return Err(WorldError::BadSensorConfig { what: "dropout", value: dropout, expected: "0 to 1" });
        }
        validate_layout(&layout)?;
        check_fault_objects(&faults, layout.name, |id| layout.objects.iter().any(|o| o.id == *id))?;

        let mut physics = PhysicsWorld::new();
        physics.gravity = Vector::new(0.0, 0.0, -9.81);
        physics.integration_parameters.dt = 1.0 / (TICK_HZ as f32 * PHYSICS_SUBSTEPS as f32);

        let kitchen_body = physics.bodies.insert(RigidBodyBuilder::fixed());
        build_kitchen(&mut physics, kitchen_body);

        let door = build_door(&mut physics, kitchen_body);

        let base_pose = layout.robot_pose;
        let base_body = physics.bodies.insert(RigidBodyBuilder::kinematic_position_based().pose(Pose::from_parts(
            Vector::new(base_pose[0], base_pose[1], 0.0),
            Rotation::from_rotation_z(base_pose[2]),
        )));
        physics.colliders.insert_with_parent(
            ColliderBuilder::cylinder(0.6, BASE_RADIUS)
                .translation(Vector::new(0.0, 0.0, 0.6))
                .rotation(Vector::new(FRAC_PI_2, 0.0, 0.0)),
            base_body,
            &mut physics.bodies,
        );

        let hands = core::array::from_fn(|h| Hand {
            position: v(REST_POSES[h]),
            moving: false,
            grip: GripState::Open,
            closed: false,
            grip_ticks_left: 0,
            holding: Holding::Nothing,
            door_side: 0.0,
            slip_armed: None,
            slip_countdown: None,
            wrist_force_n: 0.0,
        });

        let mut world = World {
            physics,
            seed,
            noise,
            dropout,
            configured_noise: noise,
            configured_dropout: dropout,
            layout_name: layout.name,
            tick: 0,
            base_pose,
            base_moving: false,
            base_body,
            head: [0.0, 0.0],
            head_moving: false,
            hands,
            objects: Vec::with_capacity(MAX_OBJECTS),
            door,
            operator: Operator::default(),
            faults,
            next_fault: 0,
            faults_applied: 0,
            fault_errors: 0,
        };
        for spec in &layout.objects {
            world.place_object(*spec);
        }
        // Let the objects settle onto their supports before tick 0.
        for _ in 0..10 {
            world.step_physics(world.base_pose);
        }
        Ok(world)
    }

    fn place_object(&mut self, spec: ObjectSpec) {
        let [sx, sy, sz] = spec.size;
        let (centre, held_by) = match spec.placement {
            Placement::OnSurface { surface, x, y } => (Vector::new(x, y, surface.height() + sz / 2.0 + 0.001), None),
            Placement::OnTopOf(index) => {
                let below = &self.objects[index];
                let p = self.physics.bodies[below.body].translation();
                (Vector::new(p.x, p.y, p.z + below.spec.size[2] / 2.0 + sz / 2.0 + 0.001), None)
            }
            Placement::InHand(h) => (self.hand_world(h), Some(h)),
        };
        let builder =
            if held_by.is_some() { RigidBodyBuilder::kinematic_position_based() } else { RigidBodyBuilder::dynamic() };
        let body = self.physics.bodies.insert(builder.translation(centre).ccd_enabled(true));
        let collider = match spec.shape {
            Shape::Cylinder => {
                ColliderBuilder::cylinder(sz / 2.0, sx.max(sy) / 2.0).rotation(Vector::new(FRAC_PI_2, 0.0, 0.0))
            }
            Shape::Box => ColliderBuilder::cuboid(sx / 2.0, sy / 2.0, sz / 2.0),
        }
        .mass(spec.mass_kg)
        .friction(0.9);
        let collider = self.physics.colliders.insert_with_parent(collider, body, &mut self.physics.bodies);
        let index = self.objects.len();
        self.objects.push(SimObject {
            spec,
            body,
            collider,
            holders: [false; HAND_COUNT],
            primary: None,
            grasp_offset: Vector::ZERO,
            grasp_rotation: Rotation::IDENTITY,
            hidden: false,
            handed_over: false,
        });
        if let Some(h) = held_by {
            self.attach(index, h);
            let hand = &mut self.hands[h];
            hand.closed = true;
            hand.grip = GripState::ClosedOnObject;
            hand.holding = Holding::Object(index);
        }
    }

    // ---------------------------------------------------------------- stepping

    /// Advances one 30 Hz tick (1/30 s) under `command`.
    pub fn step(&mut self, command: &MotorCommand) {
        self.apply_due_faults();
        let old_pose = self.base_pose;
        self.step_base(command);
        self.step_head(command.head);
        for h in 0..HAND_COUNT {
            self.step_hand(h, &command.hands[h]);
        }
        self.step_door(command);
        for h in 0..HAND_COUNT {
            self.step_grip(h, command.hands[h].grip);
        }
        self.step_slips();
        self.step_operator();
        self.step_physics(old_pose);
        self.tick += 1;
    }

    fn apply_due_faults(&mut self) {
        while let Some(entry) = self.faults.entries().get(self.next_fault).copied() {
            if entry.tick > self.tick {
                break;
            }
            self.next_fault += 1;
            match self.inject(entry.fault) {
                Ok(()) => self.faults_applied += 1,
                Err(_) => self.fault_errors += 1,
            }
        }
    }

    fn step_base(&mut self, command: &MotorCommand) {
        let dt = 1.0 / TICK_HZ as f32;
        let cmd = &command.base;
        self.base_moving = false;
        if cmd.mode != BaseMode::GoTo || !finite3(cmd.target) {
            return;
        }
        let speed = speed_limit(cmd.max_speed, BASE_DEFAULT_SPEED, BASE_MAX_SPEED);
        let [x, y, heading] = self.base_pose;
        let (dx, dy) = (cmd.target[0] - x, cmd.target[1] - y);
        let distance = (dx * dx + dy * dy).sqrt();
        let step = distance.min(speed * dt);
        let (nx, ny) = if distance > 1e-6 { (x + dx / distance * step, y + dy / distance * step) } else { (x, y) };
        let dh = wrap_angle(cmd.target[2] - heading);
        let turn = dh.clamp(-BASE_TURN_RATE * dt, BASE_TURN_RATE * dt);
        self.base_pose = [nx, ny, wrap_angle(heading + turn)];
        self.base_moving = step > 1e-5 || turn.abs() > 1e-5;
    }

    fn step_head(&mut self, target: [f32; 2]) {
        let dt = 1.0 / TICK_HZ as f32;
        self.head_moving = false;
        let limits = [HEAD_PAN_LIMITS, HEAD_TILT_LIMITS];
        for axis in 0..2 {
            if !target[axis].is_finite() {
                continue;
            }
            let goal = target[axis].clamp(limits[axis][0], limits[axis][1]);
            let delta = (goal - self.head[axis]).clamp(-HEAD_RATE * dt, HEAD_RATE * dt);
            self.head[axis] += delta;
            self.head_moving |= delta.abs() > 1e-5;
        }
    }

    fn step_hand(&mut self, h: usize, cmd: &HandCommand) {
        let dt = 1.0 / TICK_HZ as f32;
        if self.hands[h].holding == Holding::Handle {
            // The door moves the hand (see step_door); the hand stays on the handle.
            return;
        }
        let hand = &mut self.hands[h];
        let target = match cmd.mode {
            ArmMode::Hold => hand.position,
            ArmMode::Reach if finite3(cmd.target) => world_to_base(self.base_pose, v(cmd.target)),
            ArmMode::Reach => hand.position,
            ArmMode::Rest => v(REST_POSES[h]),
        };
        let target = clamp_reach(h, target);
        let speed = speed_limit(cmd.max_speed, HAND_DEFAULT_SPEED, HAND_MAX_SPEED);
        let delta = target - hand.position;
        let distance = delta.length();
        let step = distance.min(speed * dt);
        if distance > 1e-6 {
            hand.position += delta * (step / distance);
        }
        hand.moving = step > 1e-4;
    }

    fn step_door(&mut self, command: &MotorCommand) {
        let dt = 1.0 / TICK_HZ as f32;
        let mut target = self.door.target;
        let limit_of = |h: usize| if h == RIGHT_HAND { RIGHT_ARM_DOOR_LIMIT } else { LEFT_ARM_DOOR_LIMIT };
        if let Some(h) = self.door.held_by {
            let cmd = &command.hands[h];
            if cmd.mode == ArmMode::Reach && finite3(cmd.target) {
                let (_, polar) = kitchen::around_hinge(cmd.target[0], cmd.target[1]);
                let desired = polar - handle_angle_offset();
                // Opening is limited by the arm; closing is always possible.
                let upper = limit_of(h).max(target);
                let desired = desired.clamp(0.0, upper);
                let rate = speed_limit(cmd.max_speed, HAND_DEFAULT_SPEED, HAND_MAX_SPEED) / HANDLE_RADIUS * dt;
                target += (desired - target).clamp(-rate, rate);
            }
        }
        let contact = DOOR_THICKNESS / 2.0 + HAND_RADIUS;
        // Contact is tested against the door's commanded angle, which the motor
        // tracks closely: a pushing hand stays on its side of the slab instead of
        // overtaking a door that lags behind it.
        let angle = target;
        for h in 0..HAND_COUNT {
            if self.hands[h].holding == Holding::Handle {
                continue;
            }
            let p = self.hand_world(h);
            if p.y > FRIDGE_FRONT_Y || p.z < DOOR_Z[0] || p.z > DOOR_Z[1] {
                self.hands[h].door_side = 0.0;
                continue;
            }
            let (rho, alpha) = kitchen::around_hinge(p.x, p.y);
            let s = rho * (angle - alpha).sin();
            if s.abs() >= contact {
                self.hands[h].door_side = s.signum();
                continue;
            }
            if !(0.03..=DOOR_WIDTH + HAND_RADIUS).contains(&rho) {
                continue;
            }
            let side = if self.hands[h].door_side != 0.0 { self.hands[h].door_side } else { -1.0 };
            let delta = (contact / rho).min(1.0).asin();
            if side > 0.0 {
                target = target.max((alpha + delta).min(limit_of(h)));
            } else {
                target = target.min(alpha - delta);
            }
        }
        let max = self.door.blocked_at.unwrap_or(DOOR_MAX_ANGLE).min(DOOR_MAX_ANGLE);
        target = target.clamp(0.0, max);
        self.door.target = target;
        if let Some(joint) = self.physics.impulse_joints.get_mut(self.door.joint, true) {
            joint.data.set_motor_position(JointAxis::AngX, target, DOOR_MOTOR_STIFFNESS, DOOR_MOTOR_DAMPING);
        }
    }

    fn step_grip(&mut self, h: usize, cmd: GripCommand) {
        match cmd {
            GripCommand::Close if !self.hands[h].closed => {
                let hand = &mut self.hands[h];
                hand.closed = true;
                hand.grip = GripState::Moving;
                hand.grip_ticks_left = GRIP_CLOSE_TICKS;
            }
            GripCommand::Open if self.hands[h].closed => {
                self.release(h);
                let hand = &mut self.hands[h];
                hand.closed = false;
                hand.grip = GripState::Moving;
                hand.grip_ticks_left = GRIP_OPEN_TICKS;
            }
            _ => {}
        }
        let hand = &mut self.hands[h];
        if hand.grip_ticks_left == 0 {
            return;
        }
        hand.grip_ticks_left -= 1;
        if hand.grip_ticks_left > 0 {
            return;
        }
        if !hand.closed {
            hand.grip = GripState::Open;
            return;
        }
        self.finish_closing(h);
    }

    /// The fingers have closed: hold the nearest object or the handle in reach.
    fn finish_closing(&mut self, h: usize) {
        let tcp = self.hand_world(h);
        let mut best: Option<(Holding, f32)> = None;
        for (i, object) in self.objects.iter().enumerate() {
            if object.handed_over {
                continue;
            }
            let d = (self.physics.bodies[object.body].translation() - tcp).length();
            if d <= GRASP_TOLERANCE && best.is_none_or(|(_, bd)| d < bd) {
                best = Some((Holding::Object(i), d));
            }
        }
        let handle = v(kitchen::handle_position(self.fridge_door_angle()));
        let d = (handle - tcp).length();
        if d <= GRASP_TOLERANCE && self.door.held_by.is_none() && best.is_none_or(|(_, bd)| d < bd) {
            best = Some((Holding::Handle, d));
        }
        let hand = &mut self.hands[h];
        match best {
            Some((Holding::Object(i), _)) => {
                hand.grip = GripState::ClosedOnObject;
                hand.holding = Holding::Object(i);
                hand.slip_countdown = hand.slip_armed.take();
                self.attach(i, h);
            }
            Some((Holding::Handle, _)) => {
                hand.grip = GripState::ClosedOnObject;
                hand.holding = Holding::Handle;
                self.door.held_by = Some(h);
            }
            _ => {
                hand.grip = GripState::ClosedEmpty;
                hand.holding = Holding::Nothing;
            }
        }
    }

    /// Object `i` is now held (also) by hand `h`.
    fn attach(&mut self, i: usize, h: usize) {
        self.objects[i].holders[h] = true;
        if self.objects[i].primary.is_none() {
            self.set_primary(i, h);
            let body = &mut self.physics.bodies[self.objects[i].body];
            body.set_body_type(RigidBodyType::KinematicPositionBased, true);
        }
    }

    fn set_primary(&mut self, i: usize, h: usize) {
        let tcp = self.hand_world(h);
        let body = &self.physics.bodies[self.objects[i].body];
        let centre = body.translation();
        let base_rotation = Rotation::from_rotation_z(self.base_pose[2]);
        let object = &mut self.objects[i];
        object.primary = Some(h);
        object.grasp_offset = world_to_base(self.base_pose, centre) - world_to_base(self.base_pose, tcp);
        object.grasp_rotation = base_rotation.inverse() * *body.rotation();
    }

    /// Hand `h` lets go of what it holds: the object stays with the other hand if
    /// that holds it too, goes to the operator if they are pulling, or falls.
    fn release(&mut self, h: usize) {
        match self.hands[h].holding {
            Holding::Nothing => {}
            Holding::Handle => self.door.held_by = None,
            Holding::Object(i) => {
                self.objects[i].holders[h] = false;
                self.hands[h].slip_countdown = None;
                let other = 1 - h;
                if self.objects[i].holders[other] {
                    if self.objects[i].primary == Some(h) {
                        self.set_primary(i, other);
                    }
                } else if self.operator.hand == Some(h) && self.operator.reach_ticks >= OPERATOR_REACH_TICKS {
                    let object = &mut self.objects[i];
                    object.primary = None;
                    object.handed_over = true;
                    self.physics.bodies[object.body].set_enabled(false);
                } else {
                    self.drop_object(i);
                }
            }
        }
        self.hands[h].holding = Holding::Nothing;
    }

    fn drop_object(&mut self, i: usize) {
        let object = &mut self.objects[i];
        object.primary = None;
        object.holders = [false; HAND_COUNT];
        let body = &mut self.physics.bodies[object.body];
        body.set_body_type(RigidBodyType::Dynamic, true);
        body.set_linvel(Vector::ZERO, true);
        body.set_angvel(Vector::ZERO, true);
    }

    /// The object in hand `h` falls out; the fingers close on nothing.
    fn slip(&mut self, h: usize) {
        if self.hands[h].holding == Holding::Nothing {
            return;
        }
        if let Holding::Object(i) = self.hands[h].holding {
            self.objects[i].holders[h] = false;
            let other = 1 - h;
            if self.objects[i].holders[other] {
                if self.objects[i].primary == Some(h) {
                    self.set_primary(i, other);
                }
            } else {
                self.drop_object(i);
            }
        } else {
            self.door.held_by = None;
        }
        let hand = &mut self.hands[h];
        hand.holding = Holding::Nothing;
        hand.slip_countdown = None;
        if hand.closed && hand.grip_ticks_left == 0 {
            hand.grip = GripState::ClosedEmpty;
        }
    }

    fn step_slips(&mut self) {
        for h in 0..HAND_COUNT {
            match self.hands[h].slip_countdown {
                Some(0) => self.slip(h),
                Some(n) => self.hands[h].slip_countdown = Some(n - 1),
                None => {}
            }
        }
    }

    fn step_operator(&mut self) {
        for hand in &mut self.hands {
            hand.wrist_force_n = 0.0;
        }
        let held_out = (self.robot_location() == Some(Workspace::DeliverNode))
            .then(|| {
                (0..HAND_COUNT).find(|&h| {
                    let hand = &self.hands[h];
                    matches!(hand.holding, Holding::Object(_)) && hand.position.x >= 0.45 && hand.position.z >= 0.8
                })
            })
            .flatten();
        match held_out {
            Some(h) if self.operator.hand == Some(h) => {
                self.operator.reach_ticks = (self.operator.reach_ticks + 1).min(OPERATOR_REACH_TICKS);
            }
            Some(h) => self.operator = Operator { hand: Some(h), reach_ticks: 1 },
            None => self.operator = Operator::default(),
        }
        if let Some(h) = self.operator.hand
            && self.operator.reach_ticks >= OPERATOR_REACH_TICKS
        {
            self.hands[h].wrist_force_n = OPERATOR_PULL_N;
        }
    }

    /// Moves the kinematic bodies from where they are to where this tick put them,
    /// in substeps, and steps rapier.
    fn step_physics(&mut self, old_pose: [f32; 3]) {
        let base_from = pose_of(old_pose);
        let base_to = pose_of(self.base_pose);
        // Held objects' end poses.
        let mut held: [(usize, Pose, Pose); MAX_OBJECTS] = [(usize::MAX, Pose::IDENTITY, Pose::IDENTITY); MAX_OBJECTS];
        let mut held_count = 0;
        for (i, object) in self.objects.iter().enumerate() {
            let Some(h) = object.primary else { continue };
            let tcp = self.hands[h].position;
            let centre = base_to_world(self.base_pose, tcp + object.grasp_offset);
            let rotation = Rotation::from_rotation_z(self.base_pose[2]) * object.grasp_rotation;
            let from = *self.physics.bodies[object.body].position();
            held[held_count] = (i, from, Pose::from_parts(centre, rotation));
            held_count += 1;
        }
        for s in 1..=PHYSICS_SUBSTEPS {
            let f = s as f32 / PHYSICS_SUBSTEPS as f32;
            self.physics.bodies[self.base_body].set_next_kinematic_position(base_from.lerp(&base_to, f));
            for &(i, from, to) in &held[..held_count] {
                let body = self.objects[i].body;
                self.physics.bodies[body].set_next_kinematic_position(from.lerp(&to, f));
            }
            self.physics.step();
        }
        // A hand on the handle goes where the door took it.
        if let Some(h) = self.door.held_by {
            let handle = v(kitchen::handle_position(self.fridge_door_angle()));
            let hand = &mut self.hands[h];
            let before = hand.position;
            hand.position = world_to_base(self.base_pose, handle);
            hand.moving = (hand.position - before).length() > 1e-4;
        }
    }

    // ---------------------------------------------------------------- faults

    /// Applies a fault now.
    pub fn inject(&mut self, fault: Fault) -> Result<(), FaultError> {
        let hands = |hand: Option<usize>| match hand {
            Some(h) => h.min(HAND_COUNT - 1)..h.min(HAND_COUNT - 1) + 1,
            None => 0..HAND_COUNT,
        };
        match fault {
            Fault::Slip { hand } => {
                for h in hands(hand) {
                    self.slip(h);
                }
            }
            Fault::SlipAfter { hand, ticks } => {
                for h in hands(hand) {
                    self.hands[h].slip_armed = Some(ticks);
                }
            }
            Fault::CancelSlip { hand } => {
                for h in hands(hand) {
                    self.hands[h].slip_armed = None;
                    self.hands[h].slip_countdown = None;
                }
            }
            Fault::MoveObject { object, to } => {
                let i = self.object_index(object.as_str()).ok_or(FaultError::UnknownObject(object))?;
                let surface = to.surface().ok_or(FaultError::NoSurface(to))?;
                let spot = self.free_spot(i, surface).ok_or(FaultError::NoFreeSpot { object, surface })?;
                for h in 0..HAND_COUNT {
                    if self.hands[h].holding == Holding::Object(i) {
                        self.slip(h);
                    }
                }
                let record = &mut self.objects[i];
                record.handed_over = false;
                record.primary = None;
                record.holders = [false; HAND_COUNT];
                let body = &mut self.physics.bodies[record.body];
                body.set_enabled(true);
                body.set_body_type(RigidBodyType::Dynamic, true);
                body.set_position(Pose::from_translation(spot), true);
                body.set_linvel(Vector::ZERO, true);
                body.set_angvel(Vector::ZERO, true);
            }
            Fault::Hide { object } => {
                let i = self.object_index(object.as_str()).ok_or(FaultError::UnknownObject(object))?;
                self.objects[i].hidden = true;
            }
            Fault::Show { object } => {
                let i = self.object_index(object.as_str()).ok_or(FaultError::UnknownObject(object))?;
                self.objects[i].hidden = false;
            }
            Fault::BlockDoor { max_angle_rad } => {
                let max = max_angle_rad.clamp(0.0, DOOR_MAX_ANGLE);
                self.door.blocked_at = Some(max);
                self.door.target = self.door.target.min(max);
                if let Some(joint) = self.physics.impulse_joints.get_mut(self.door.joint, true) {
                    joint.data.set_limits(JointAxis::AngX, [0.0, max]);
                }
            }
            Fault::UnblockDoor => {
                self.door.blocked_at = None;
                if let Some(joint) = self.physics.impulse_joints.get_mut(self.door.joint, true) {
                    joint.data.set_limits(JointAxis::AngX, [0.0, DOOR_MAX_ANGLE]);
                }
            }
            // The parser checks the ranges; a fault built in code is clamped the same way.
            Fault::Noise { sigma_m } => self.noise = if sigma_m.is_finite() { sigma_m.max(0.0) } else { 0.0 },
            Fault::EndNoise => self.noise = self.configured_noise,
            Fault::Dropout { probability } => {
                self.dropout = if probability.is_finite() { probability.clamp(0.0, 1.0) } else { 0.0 };
            }
            Fault::EndDropout => self.dropout = self.configured_dropout,
        }
        Ok(())
    }

    /// Schedules `faults` relative to now: an entry at tick `t` applies `t` ticks
    /// from the current tick (tick 0 = before the next step). Entries already
    /// scheduled stay. Fails, changing nothing, when an entry names an object the
    /// world does not have.
    pub fn schedule(&mut self, faults: &FaultSchedule) -> Result<(), WorldError> {
        check_fault_objects(faults, self.layout_name, |id| self.object_index(id.as_str()).is_some())?;
        let mut pending = FaultSchedule::new();
        for entry in &self.faults.entries()[self.next_fault..] {
            pending.push(entry.tick, entry.fault);
        }
        pending.merge(&faults.shifted(self.tick));
        self.faults = pending;
        self.next_fault = 0;
        Ok(())
    }

    /// Rebuilds the world from `config` (a person resetting the kitchen) while the
    /// clock runs on: the tick, and with it the frames' sequence numbers and time,
    /// continue from here, and `config.faults` count from now. What the old world
    /// had scheduled is dropped.
    pub fn reset(&mut self, config: WorldConfig) -> Result<(), WorldError> {
        let tick = self.tick;
        let faults = config.faults.shifted(tick);
        let mut world = World::new(WorldConfig { faults, ..config })?;
        world.tick = tick;
        *self = world;
        Ok(())
    }

    /// Detection noise σ (m) and dropout probability in force now.
    pub fn sensor_noise(&self) -> (f32, f32) {
        (self.noise, self.dropout)
    }

    /// A spot on `surface` for object `i`, away from the other objects.
    fn free_spot(&self, i: usize, surface: Surface) -> Option<Vector> {
        let [px, py, height] = surface.place_point();
        let size = self.objects[i].spec.size;
        let margin = size[0].max(size[1]) / 2.0 + 0.01;
        const OFFSETS: [[f32; 2]; 9] = [
            [0.0, 0.0],
            [0.15, 0.0],
            [-0.15, 0.0],
            [0.0, 0.12],
            [0.15, 0.12],
            [-0.15, 0.12],
            [0.3, 0.0],
            [-0.3, 0.0],
            [0.0, 0.24],
        ];
        OFFSETS.iter().find_map(|[ox, oy]| {
            let (x, y) = (px + ox, py + oy);
            if !surface.contains_xy(x, y, margin) {
                return None;
            }
            let clear = self.objects.iter().enumerate().all(|(j, other)| {
                if j == i || other.handed_over {
                    return true;
                }
                let p = self.physics.bodies[other.body].translation();
                ((p.x - x).powi(2) + (p.y - y).powi(2)).sqrt() > 0.1
            });
            clear.then(|| Vector::new(x, y, height + size[2] / 2.0 + 0.005))
        })
    }

    // ---------------------------------------------------------------- sensing

    /// Writes this tick's sensor frame into `frame` (replacing its lists).
    pub fn sense(&self, frame: &mut SensorFrame) {
        frame.clear_lists();
        frame.sequence = self.tick;
        frame.time_ns = self.time_ns();
        frame.base = BaseState { pose: self.base_pose, moving: self.base_moving };
        for h in 0..HAND_COUNT {
            let hand = &self.hands[h];
            frame.hands[h] = HandState {
                position: arr(self.hand_world(h)),
                grip: hand.grip,
                moving: hand.moving,
                wrist_force_n: hand.wrist_force_n,
            };
        }
        frame.head = self.head;
        frame.head_moving = self.head_moving;
        let angle = self.fridge_door_angle();
        // Cannot fail: a frame holds MAX_DOORS doors and this is the only one.
        let _ = frame.push_door(DoorState {
            name: Name::from_static("Fridge"),
            angle_rad: angle,
            handle: kitchen::handle_position(angle),
        });
        let mut rng = SplitMix64::stream(self.seed, self.tick);
        let camera = self.camera_position();
        let view = self.camera_direction();
        for object in &self.objects {
            // Draw for every object, visible or not, so that one object's
            // visibility does not shift another's noise.
            let noise = [rng.gaussian(self.noise), rng.gaussian(self.noise), rng.gaussian(self.noise)];
            let dropped = rng.chance(self.dropout);
            let confidence_noise = rng.symmetric(0.03);
            if object.hidden || object.handed_over || object.primary.is_some() || dropped {
                continue;
            }
            let centre = self.physics.bodies[object.body].translation();
            let Some(off_axis) = self.visible_from(camera, view, centre, object.body) else { continue };
            let ratio = off_axis / CAMERA_HALF_ANGLE;
            let confidence = (0.95 - 0.25 * ratio * ratio + confidence_noise).clamp(0.0, 1.0);
            let detection = Detection {
                id: object.spec.id,
                class: object.spec.class,
                colour: object.spec.colour,
                world_point: [centre.x + noise[0], centre.y + noise[1], centre.z + noise[2]],
                size: object.spec.size,
                confidence,
            };
            if frame.push_detection(detection).is_err() {
                break;
            }
        }
    }

    /// The off-axis angle at which `point` is seen, if it is in the cone and range
    /// and nothing but `body` itself is in the way.
    fn visible_from(&self, camera: Vector, view: Vector, point: Vector, body: RigidBodyHandle) -> Option<f32> {
        let to = point - camera;
        let distance = to.length();
        if !(0.05..=CAMERA_RANGE).contains(&distance) {
            return None;
        }
        let dir = to / distance;
        let off_axis = dir.dot(view).clamp(-1.0, 1.0).acos();
        if off_axis > CAMERA_HALF_ANGLE {
            return None;
        }
        let base = self.base_body;
        // Held objects do not hide others: the arms carry them clear of the
        // camera's view (after grasp-from(cup2) the camera must still see cup1).
        let held = self.held_bodies();
        let not_the_robot = move |_, collider: &rapier3d::geometry::Collider| {
            collider.parent().is_none_or(|parent| parent != base && !held.contains(&Some(parent)))
        };
        let filter = QueryFilter::default().exclude_rigid_body(body).predicate(&not_the_robot);
        let ray = Ray::new(camera, dir);
        match self.physics.cast_ray(&ray, distance, true, filter) {
            Some(_) => None,
            None => Some(off_axis),
        }
    }

    /// The bodies of the objects the hands hold.
    fn held_bodies(&self) -> [Option<RigidBodyHandle>; HAND_COUNT] {
        let mut held = [None; HAND_COUNT];
        for (slot, hand) in held.iter_mut().zip(&self.hands) {
            if let Holding::Object(i) = hand.holding {
                *slot = Some(self.objects[i].body);
            }
        }
        held
    }

    fn camera_position(&self) -> Vector {
        base_to_world(self.base_pose, v(CAMERA_OFFSET))
    }

    fn camera_direction(&self) -> Vector {
        let yaw = self.base_pose[2] + self.head[0];
        let pitch = self.head[1];
        Vector::new(pitch.cos() * yaw.cos(), pitch.cos() * yaw.sin(), -pitch.sin())
    }

    // ---------------------------------------------------------------- queries

    /// Ticks stepped so far.
    pub fn tick(&self) -> u64 {
        self.tick
    }

    /// Simulation time (ns) of the current tick.
    pub fn time_ns(&self) -> u64 {
        self.tick * 1_000_000_000 / u64::from(TICK_HZ)
    }

    /// The seed.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// The layout's name.
    pub fn layout_name(&self) -> &'static str {
        self.layout_name
    }

    /// Base pose x, y, heading.
    pub fn base_pose(&self) -> [f32; 3] {
        self.base_pose
    }

    /// The workspace the base actually stands at.
    pub fn robot_location(&self) -> Option<Workspace> {
        kitchen::workspace_at(self.base_pose)
    }

    /// Head pan and tilt (rad).
    pub fn head(&self) -> [f32; 2] {
        self.head
    }

    /// Hand `h`'s tool point (world).
    pub fn hand_position(&self, h: usize) -> [f32; 3] {
        arr(self.hand_world(h.min(HAND_COUNT - 1)))
    }

    fn hand_world(&self, h: usize) -> Vector {
        base_to_world(self.base_pose, self.hands[h].position)
    }

    /// Hand `h`'s fingers.
    pub fn grip(&self, h: usize) -> GripState {
        self.hands[h.min(HAND_COUNT - 1)].grip
    }

    /// The ids of the objects in the world, in layout order.
    pub fn object_ids(&self) -> impl Iterator<Item = &str> {
        self.objects.iter().map(|o| o.spec.id.as_str())
    }

    fn object_index(&self, id: &str) -> Option<usize> {
        self.objects.iter().position(|o| o.spec.id == id)
    }

    /// The object's true centre (world); `None` for an unknown id or an object
    /// handed over to the operator.
    pub fn object_position(&self, id: &str) -> Option<[f32; 3]> {
        let object = &self.objects[self.object_index(id)?];
        (!object.handed_over).then(|| arr(self.physics.bodies[object.body].translation()))
    }

    /// The object held by hand `h`, if any.
    pub fn held_by(&self, h: usize) -> Option<&str> {
        match self.hands.get(h)?.holding {
            Holding::Object(i) => Some(self.objects[i].spec.id.as_str()),
            _ => None,
        }
    }

    /// Whether hand `h` holds the fridge door's handle.
    pub fn holds_handle(&self, h: usize) -> bool {
        self.hands.get(h).is_some_and(|hand| hand.holding == Holding::Handle)
    }

    /// The hand the object follows, if held.
    pub fn holder_of(&self, id: &str) -> Option<usize> {
        self.objects[self.object_index(id)?].primary
    }

    /// Whether the operator took the object.
    pub fn handed_over(&self, id: &str) -> bool {
        self.object_index(id).is_some_and(|i| self.objects[i].handed_over)
    }

    /// Whether the camera is kept from seeing the object (a [`Fault::Hide`]).
    pub fn is_hidden(&self, id: &str) -> bool {
        self.object_index(id).is_some_and(|i| self.objects[i].hidden)
    }

    /// The object another one stands on, if any.
    pub fn object_on_top_of(&self, id: &str) -> Option<&str> {
        let i = self.object_index(id)?;
        self.support(i).and_then(|s| match s {
            Support::Object(j) => Some(self.objects[j].spec.id.as_str()),
            Support::Surface(_) => None,
        })
    }

    /// The surface the object stands on, directly or through a stack of objects
    /// (`None` while held, handed over or in the air).
    pub fn object_on(&self, id: &str) -> Option<Surface> {
        let mut i = self.object_index(id)?;
        for _ in 0..MAX_OBJECTS {
            match self.support(i)? {
                Support::Surface(s) => return Some(s),
                Support::Object(j) => i = j,
            }
        }
        None
    }

    /// The workspace the object actually is at (the workspace of its surface).
    pub fn object_workspace(&self, id: &str) -> Option<Workspace> {
        self.object_on(id)?.workspace()
    }

    fn support(&self, i: usize) -> Option<Support> {
        let object = &self.objects[i];
        if object.primary.is_some() || object.handed_over {
            return None;
        }
        let aabb = self.physics.colliders[object.collider].compute_aabb();
        let centre = self.physics.bodies[object.body].translation();
        let bottom = aabb.mins.z;
        const TOLERANCE: f32 = 0.02;
        for (j, other) in self.objects.iter().enumerate() {
            if j == i || other.handed_over {
                continue;
            }
            let below = self.physics.colliders[other.collider].compute_aabb();
            let inside = centre.x >= below.mins.x
                && centre.x <= below.maxs.x
                && centre.y >= below.mins.y
                && centre.y <= below.maxs.y;
            if inside && (bottom - below.maxs.z).abs() < TOLERANCE {
                return Some(Support::Object(j));
            }
        }
        for surface in Surface::ALL {
            if (bottom - surface.height()).abs() < TOLERANCE && surface.contains_xy(centre.x, centre.y, 0.0) {
                return Some(Support::Surface(surface));
            }
        }
        None
    }

    /// The fridge door's opening angle (rad, 0 = closed).
    pub fn fridge_door_angle(&self) -> f32 {
        let q = self.physics.bodies[self.door.body].rotation();
        wrap_angle(2.0 * q.z.atan2(q.w))
    }

    /// The opening angle of the door of appliance `name` (only `Fridge` has one).
    pub fn door_angle(&self, name: &str) -> Option<f32> {
        (name == "Fridge").then(|| self.fridge_door_angle())
    }

    /// The angle the door is blocked at, if a [`Fault::BlockDoor`] is active.
    pub fn door_blocked_at(&self) -> Option<f32> {
        self.door.blocked_at
    }

    /// Scheduled faults applied so far, and those that failed (e.g. no free spot).
    pub fn fault_counts(&self) -> (u64, u64) {
        (self.faults_applied, self.fault_errors)
    }

    /// A snapshot of the true state for end-to-end checks.
    pub fn truth(&self) -> GroundTruth {
        let objects = self
            .objects
            .iter()
            .map(|o| {
                let id = o.spec.id.as_str();
                ObjectTruth {
                    id: id.to_owned(),
                    position: self.object_position(id),
                    surface: self.object_on(id).map(|s| s.name().to_owned()),
                    workspace: self.object_workspace(id).map(|w| w.id().to_owned()),
                    on_top_of: self.object_on_top_of(id).map(str::to_owned),
                    held_by: o.primary.map(|h| ids::hand(h).to_owned()),
                    handed_over: o.handed_over,
                    hidden: o.hidden,
                }
            })
            .collect();
        let hands = (0..HAND_COUNT)
            .map(|h| HandTruth {
                id: ids::hand(h).to_owned(),
                position: self.hand_position(h),
                grip: keys::grip_symbol(self.hands[h].grip).to_owned(),
                holding: match self.hands[h].holding {
                    Holding::Nothing => None,
                    Holding::Handle => Some("Fridge.handle".to_owned()),
                    Holding::Object(i) => Some(self.objects[i].spec.id.as_str().to_owned()),
                },
            })
            .collect();
        GroundTruth {
            tick: self.tick,
            time_s: self.tick as f64 / f64::from(TICK_HZ),
            seed: self.seed,
            layout: self.layout_name.to_owned(),
            base_pose: self.base_pose,
            robot_location: self.robot_location().map(|w| w.id().to_owned()),
            fridge_door_angle: self.fridge_door_angle(),
            fridge_door_blocked: self.door.blocked_at.is_some(),
            hands,
            objects,
        }
    }
}

#[derive(Debug, Clone, Copy)]
enum Support {
    Surface(Surface),
    Object(usize),
}

/// Head pan and tilt that point the camera from a base at `base_pose` at `point`.
pub fn look_at(base_pose: [f32; 3], point: [f32; 3]) -> [f32; 2] {
    let camera = base_to_world(base_pose, v(CAMERA_OFFSET));
    let d = v(point) - camera;
    let pan = wrap_angle(d.y.atan2(d.x) - base_pose[2]);
    let tilt = (-d.z).atan2((d.x * d.x + d.y * d.y).sqrt());
    [pan.clamp(HEAD_PAN_LIMITS[0], HEAD_PAN_LIMITS[1]), tilt.clamp(HEAD_TILT_LIMITS[0], HEAD_TILT_LIMITS[1])]
}

fn pose_of(base_pose: [f32; 3]) -> Pose {
    Pose::from_parts(Vector::new(base_pose[0], base_pose[1], 0.0), Rotation::from_rotation_z(base_pose[2]))
}

fn clamp_reach(h: usize, target: Vector) -> Vector {
    let shoulder = v(SHOULDERS[h]);
    let mut t = target;
    t.z = t.z.clamp(0.3, 2.0);
    // Not through the torso.
    t.x = t.x.max(0.1);
    let d = t - shoulder;
    let length = d.length();
    if length > ARM_REACH { shoulder + d * (ARM_REACH / length) } else { t }
}

/// Every object a schedule names must exist.
fn check_fault_objects(
    faults: &FaultSchedule,
    layout: &'static str,
    exists: impl Fn(&Name) -> bool,
) -> Result<(), WorldError> {
    for entry in faults.entries() {
        let id = match entry.fault {
            Fault::MoveObject { object, .. } | Fault::Hide { object } | Fault::Show { object } => object,
            _ => continue,
        };
        if !exists(&id) {
            return Err(WorldError::UnknownFaultObject {
                tick: entry.tick,
                fault: entry.fault.to_string(),
                id,
                layout,
            });
        }
    }
    Ok(())
}

fn validate_layout(layout: &Layout) -> Result<(), WorldError> {
    if layout.objects.len() > MAX_OBJECTS {
        return Err(WorldError::TooManyObjects { layout: layout.name, count: layout.objects.len() });
    }
    let mut hands_used = [false; HAND_COUNT];
    for (i, object) in layout.objects.iter().enumerate() {
        if layout.objects[..i].iter().any(|o| o.id == object.id) {
            return Err(WorldError::DuplicateObject { layout: layout.name, id: object.id });
        }
        match object.placement {
            Placement::OnTopOf(index) if index >= i => {
                return Err(WorldError::BadPlacement { layout: layout.name, id: object.id, index });
            }
            Placement::InHand(hand) if hand >= HAND_COUNT || hands_used[hand] => {
                return Err(WorldError::BadHand { layout: layout.name, id: object.id, hand });
            }
            Placement::InHand(hand) => hands_used[hand] = true,
            _ => {}
        }
    }
    Ok(())
}

fn cuboid(physics: &mut PhysicsWorld, body: RigidBodyHandle, min: [f32; 3], max: [f32; 3]) {
    let half = [(max[0] - min[0]) / 2.0, (max[1] - min[1]) / 2.0, (max[2] - min[2]) / 2.0];
    let centre = Vector::new(min[0] + half[0], min[1] + half[1], min[2] + half[2]);
    physics.colliders.insert_with_parent(
        ColliderBuilder::cuboid(half[0], half[1], half[2]).translation(centre).friction(0.9),
        body,
        &mut physics.bodies,
    );
}

fn build_kitchen(physics: &mut PhysicsWorld, body: RigidBodyHandle) {
    // Floor.
    cuboid(physics, body, [-10.0, -10.0, -0.1], [10.0, 10.0, 0.0]);
    // Counters.
    for surface in [Surface::Sideboard, Surface::Stove] {
        let [x0, x1, y0, y1] = surface.footprint();
        cuboid(physics, body, [x0, y0, 0.0], [x1, y1, COUNTER_HEIGHT]);
    }
    // Fridge cabinet, open at the front (the door closes it).
    let (x0, x1, y0, y1, w) = (FRIDGE_X_MIN, FRIDGE_X_MAX, FRIDGE_FRONT_Y, FRIDGE_BACK_Y, FRIDGE_WALL);
    cuboid(physics, body, [x0, y0, 0.0], [x0 + w, y1, FRIDGE_HEIGHT]);
    cuboid(physics, body, [x1 - w, y0, 0.0], [x1, y1, FRIDGE_HEIGHT]);
    cuboid(physics, body, [x0, y1 - w, 0.0], [x1, y1, FRIDGE_HEIGHT]);
    cuboid(physics, body, [x0, y0, 0.0], [x1, y1, 0.05]);
    cuboid(physics, body, [x0, y0, FRIDGE_HEIGHT - w], [x1, y1, FRIDGE_HEIGHT]);
    cuboid(physics, body, [x0 + w, y0, FRIDGE_SHELF_HEIGHT - 0.02], [x1 - w, y1 - w, FRIDGE_SHELF_HEIGHT]);
    // The wall right of the fridge.
    cuboid(physics, body, [WALL_X, 0.5, 0.0], [WALL_X + 0.1, 3.0, 2.2]);
}

fn build_door(physics: &mut PhysicsWorld, kitchen_body: RigidBodyHandle) -> Door {
    let hinge = Vector::new(DOOR_HINGE[0], DOOR_HINGE[1], (DOOR_Z[0] + DOOR_Z[1]) / 2.0);
    let body = physics.bodies.insert(
        RigidBodyBuilder::dynamic().translation(hinge).angular_damping(2.0).linear_damping(1.0).can_sleep(false),
    );
    physics.colliders.insert_with_parent(
        ColliderBuilder::cuboid(DOOR_WIDTH / 2.0, DOOR_THICKNESS / 2.0, (DOOR_Z[1] - DOOR_Z[0]) / 2.0)
            .translation(Vector::new(-DOOR_WIDTH / 2.0, 0.0, 0.0))
            .mass(8.0),
        body,
        &mut physics.bodies,
    );
    let joint = RevoluteJointBuilder::new(Vector::Z)
        .local_anchor1(hinge)
        .local_anchor2(Vector::ZERO)
        .limits([0.0, DOOR_MAX_ANGLE])
        .motor_position(0.0, DOOR_MOTOR_STIFFNESS, DOOR_MOTOR_DAMPING)
        // The door never collides with the cabinet it is hinged to.
        .contacts_enabled(false);
    let joint = physics.impulse_joints.insert(kitchen_body, body, joint, true);
    Door { body, joint, target: 0.0, held_by: None, blocked_at: None }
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

    #[test]
    fn reach_is_clamped_to_the_arm_sphere() {
        let far = clamp_reach(RIGHT_HAND, Vector::new(3.0, 0.0, 1.3));
        assert!(((far - v(SHOULDERS[RIGHT_HAND])).length() - ARM_REACH).abs() < 1e-4);
        let near = Vector::new(0.4, -0.2, 1.0);
        assert_eq!(clamp_reach(RIGHT_HAND, near), near);
    }

    #[test]
    fn look_at_points_the_camera_at_the_point() {
        let pose = Workspace::Stove.standing_pose();
        let target = Surface::Stove.place_point();
        let [pan, tilt] = look_at(pose, target);
        assert!(pan.abs() < 0.01, "straight ahead: {pan}");
        assert!(tilt > 0.5 && tilt < 1.2, "looking down: {tilt}");
    }
}
