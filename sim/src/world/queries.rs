//! Ground-truth queries: where the base, the hands, the objects and the door
//! really are, and the [`GroundTruth`] snapshot of it all. For tests and
//! end-to-end checks, never for the robot's own perception.

use rapier3d::math::Vector;
use spoac_ipc_schema::keys::{self, ids};
use spoac_ipc_schema::{GripState, HAND_COUNT};

use super::geometry::{arr, base_to_world, wrap_angle};
use super::{Holding, TICK_HZ, World};
use crate::layout::MAX_OBJECTS;
use crate::truth::{FRIDGE_HANDLE_ID, GroundTruth, HandTruth, ObjectTruth};
use spoac_perception::kitchen::{self, Surface, Workspace};

impl World {
    /// Ticks stepped so far.
    pub fn tick(&self) -> u64 {
        self.tick
    }

    /// Simulation time (ns) of the current tick.
    pub fn time_ns(&self) -> u64 {
        // From the tick itself, not `tick * TICK_NS`: TICK_NS is rounded down, and the
        // product would fall 10 ns behind every simulated second.
        self.tick * 1_000_000_000 / u64::from(TICK_HZ)
    }

    /// The first tick whose [`World::time_ns`] is at least `time_ns` (the
    /// inverse of `time_ns` on the times it gives).
    pub const fn tick_at(time_ns: u64) -> u64 {
        let hz = TICK_HZ as u64;
        (time_ns * hz).div_ceil(1_000_000_000)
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

    pub(super) fn hand_world(&self, h: usize) -> Vector {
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

    pub(super) fn object_index(&self, id: &str) -> Option<usize> {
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

    /// Whether the camera is kept from seeing the object (a [`Fault::Hide`](crate::Fault::Hide)).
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
        (name == ids::FRIDGE).then(|| self.fridge_door_angle())
    }

    /// The angle the door is blocked at, if a [`Fault::BlockDoor`](crate::Fault::BlockDoor) is active.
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
                    Holding::Handle => Some(FRIDGE_HANDLE_ID.to_owned()),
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
