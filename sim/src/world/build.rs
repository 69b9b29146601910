//! Building the world: the fixed kitchen, the fridge door on its hinge, the
//! base, and the layout's objects; and building it again on [`World::reset`].

use core::f32::consts::FRAC_PI_2;

use rapier3d::dynamics::{RevoluteJointBuilder, RigidBodyBuilder, RigidBodyHandle};
use rapier3d::geometry::ColliderBuilder;
use rapier3d::math::{Pose, Rotation, Vector};
use rapier3d::pipeline::PhysicsWorld;
use spoac_ipc_schema::{GripState, HAND_COUNT, Name};

use super::faults::WeakGrips;
use super::geometry::v;
use super::{
    BASE_RADIUS, DOOR_MOTOR_DAMPING, DOOR_MOTOR_STIFFNESS, Door, Hand, Holding, OBJECT_ANGULAR_DAMPING, Operator,
    PHYSICS_SUBSTEPS, REST_POSES, SimObject, TICK_HZ, World, WorldConfig, WorldError,
};
use crate::fault::{Fault, FaultSchedule};
use crate::layout::{Layout, MAX_OBJECTS, ObjectSpec, Placement, Shape};
use spoac_perception::kitchen::{
    COUNTER_HEIGHT, DOOR_HINGE, DOOR_MAX_ANGLE, DOOR_THICKNESS, DOOR_WIDTH, DOOR_Z, FRIDGE_BACK_Y, FRIDGE_FRONT_Y,
    FRIDGE_HEIGHT, FRIDGE_SHELF_HEIGHT, FRIDGE_WALL, FRIDGE_X_MAX, FRIDGE_X_MIN, Surface, WALL_X,
};

impl World {
    /// Builds the kitchen, places the layout's objects and lets them settle.
    pub fn new(config: WorldConfig) -> Result<World, WorldError> {
        let WorldConfig { seed, noise, dropout, confusion, layout, faults } = config;
        if !(noise.is_finite() && noise >= 0.0) {
            return Err(WorldError::BadSensorConfig { what: "noise", value: noise, expected: "at least 0 m" });
        }
        if !(0.0..=1.0).contains(&dropout) {
            return Err(WorldError::BadSensorConfig { what: "dropout", value: dropout, expected: "0 to 1" });
        }
        if !(0.0..=1.0).contains(&confusion) {
            return Err(WorldError::BadSensorConfig { what: "confusion", value: confusion, expected: "0 to 1" });
        }
        validate_layout(&layout)?;
        check_fault_objects(
            &faults,
            layout.name,
            |id| layout.objects.iter().any(|o| o.id == *id),
            |class| layout.objects.iter().any(|o| o.class == *class),
        )?;
        WeakGrips::default().check_schedule(faults.entries())?;

        let mut physics = PhysicsWorld::new();
        physics.gravity = Vector::new(0.0, 0.0, -9.81);
        physics.integration_parameters.dt = 1.0 / (TICK_HZ as f32 * PHYSICS_SUBSTEPS as f32);

        let kitchen_body = physics.bodies.insert(RigidBodyBuilder::fixed());
        build_kitchen(&mut physics, kitchen_body);

        let door = build_door(&mut physics, kitchen_body, layout.door_rad.clamp(0.0, DOOR_MAX_ANGLE));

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
            confusion,
            configured_noise: noise,
            configured_dropout: dropout,
            configured_confusion: confusion,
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
            weak_grips: WeakGrips::default(),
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

    /// Moves a world that has not run yet to `tick`: a sim restarted in a
    /// virtual-time group takes the group's time up where it was instead of
    /// starting it over, so that virtual time never goes back. The fault
    /// schedule counts from `tick`, as after [`World::reset`].
    ///
    /// # Panics
    /// If the world has already stepped (its clock is its own by then).
    pub fn continue_from(&mut self, tick: u64) {
        assert!(self.tick == 0 && self.next_fault == 0, "continue_from on a world that has already run");
        self.faults = self.faults.shifted(tick);
        self.tick = tick;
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
        let body = self
            .physics
            .bodies
            .insert(builder.translation(centre).ccd_enabled(true).angular_damping(OBJECT_ANGULAR_DAMPING));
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
}

/// Every object a schedule names must exist, and an object of every class it names.
pub(super) fn check_fault_objects(
    faults: &FaultSchedule,
    layout: &'static str,
    exists: impl Fn(&Name) -> bool,
    class_exists: impl Fn(&Name) -> bool,
) -> Result<(), WorldError> {
    for entry in faults.entries() {
        if let Fault::WeakGrip { class, .. } = entry.fault
            && !class_exists(&class)
        {
            return Err(WorldError::UnknownFaultClass {
                tick: entry.tick,
                fault: entry.fault.to_string(),
                class,
                layout,
            });
        }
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

/// What one fixed box of the kitchen is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum KitchenPart {
    /// The floor slab.
    Floor,
    /// A counter under its top surface (sideboard, stove).
    Counter(Surface),
    /// A wall, the floor or the roof of the fridge cabinet.
    FridgeCabinet,
    /// The shelf board inside the fridge.
    FridgeShelf,
    /// The wall right of the fridge.
    Wall,
}

/// One fixed box of the kitchen: what it is and its corners (world, m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KitchenBox {
    /// What it is.
    pub part: KitchenPart,
    /// Lowest corner.
    pub min: [f32; 3],
    /// Highest corner.
    pub max: [f32; 3],
}

/// Every fixed box the world builds a collider for (the fridge door is not one: it
/// swings). Read-only, so a viewer draws the kitchen the physics uses.
pub fn kitchen_boxes() -> [KitchenBox; 10] {
    let b = |part, min, max| KitchenBox { part, min, max };
    let [sx0, sx1, sy0, sy1] = Surface::Sideboard.footprint();
    let [tx0, tx1, ty0, ty1] = Surface::Stove.footprint();
    // The fridge cabinet is open at the front (the door closes it).
    let (x0, x1, y0, y1, w) = (FRIDGE_X_MIN, FRIDGE_X_MAX, FRIDGE_FRONT_Y, FRIDGE_BACK_Y, FRIDGE_WALL);
    let cabinet = KitchenPart::FridgeCabinet;
    [
        b(KitchenPart::Floor, [-10.0, -10.0, -0.1], [10.0, 10.0, 0.0]),
        b(KitchenPart::Counter(Surface::Sideboard), [sx0, sy0, 0.0], [sx1, sy1, COUNTER_HEIGHT]),
        b(KitchenPart::Counter(Surface::Stove), [tx0, ty0, 0.0], [tx1, ty1, COUNTER_HEIGHT]),
        b(cabinet, [x0, y0, 0.0], [x0 + w, y1, FRIDGE_HEIGHT]),
        b(cabinet, [x1 - w, y0, 0.0], [x1, y1, FRIDGE_HEIGHT]),
        b(cabinet, [x0, y1 - w, 0.0], [x1, y1, FRIDGE_HEIGHT]),
        b(cabinet, [x0, y0, 0.0], [x1, y1, 0.05]),
        b(cabinet, [x0, y0, FRIDGE_HEIGHT - w], [x1, y1, FRIDGE_HEIGHT]),
        b(KitchenPart::FridgeShelf, [x0 + w, y0, FRIDGE_SHELF_HEIGHT - 0.02], [x1 - w, y1 - w, FRIDGE_SHELF_HEIGHT]),
        b(KitchenPart::Wall, [WALL_X, 0.5, 0.0], [WALL_X + 0.1, 3.0, 2.2]),
    ]
}

fn build_kitchen(physics: &mut PhysicsWorld, body: RigidBodyHandle) {
    for part in kitchen_boxes() {
        cuboid(physics, body, part.min, part.max);
    }
}

/// The fridge door on its hinge, standing open by `angle` rad (its motor holds it there).
fn build_door(physics: &mut PhysicsWorld, kitchen_body: RigidBodyHandle, angle: f32) -> Door {
    let hinge = Vector::new(DOOR_HINGE[0], DOOR_HINGE[1], (DOOR_Z[0] + DOOR_Z[1]) / 2.0);
    let body = physics.bodies.insert(
        RigidBodyBuilder::dynamic()
            .pose(Pose::from_parts(hinge, Rotation::from_rotation_z(angle)))
            .angular_damping(2.0)
            .linear_damping(1.0)
            .can_sleep(false),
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
        .motor_position(angle, DOOR_MOTOR_STIFFNESS, DOOR_MOTOR_DAMPING)
        // The door never collides with the cabinet it is hinged to.
        .contacts_enabled(false);
    let joint = physics.impulse_joints.insert(kitchen_body, body, joint, true);
    Door { body, joint, target: angle, held_by: None, blocked_at: None }
}
