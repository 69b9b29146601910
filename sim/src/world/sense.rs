//! Sensing: the tick's [`SensorFrame`] — proprioception exactly, the door, and
//! camera detections with seeded noise and dropout. A pure function of the
//! world state, the seed and the tick: it never changes the world.
//!
//! The noise perturbs only each detection's position. Identity, class, colour
//! and size are exact unless identity confusion is on (`confusion`, the
//! `confuse:p` fault): then a detection names, with that probability, another
//! object of the same class (its class, colour and size with it) at the true
//! object's position. Confusion draws from a stream of its own, so turning it on
//! leaves every other draw of a seed as it was.

use rapier3d::dynamics::RigidBodyHandle;
use rapier3d::geometry::Ray;
use rapier3d::math::Vector;
use rapier3d::pipeline::QueryFilter;
use spoac_ipc_schema::keys::ids;
use spoac_ipc_schema::{BaseState, Detection, DoorState, HAND_COUNT, HandState, Name, SensorFrame};

use super::geometry::{arr, base_to_world, v, wrap_angle};
use super::{CAMERA_HALF_ANGLE, CAMERA_OFFSET, CAMERA_RANGE, HEAD_PAN_LIMITS, HEAD_TILT_LIMITS, Holding, World};
use crate::layout::ObjectSpec;
use crate::rng::SplitMix64;

/// Mixed into the seed for the identity-confusion draws (a stream apart from the noise's).
const CONFUSION_STREAM: u64 = 0x6964_656e_7469_7479;
use spoac_perception::kitchen;

impl World {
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
            name: Name::from_static(ids::FRIDGE),
            angle_rad: angle,
            handle: kitchen::handle_position(angle),
        });
        let mut rng = SplitMix64::stream(self.seed, self.tick);
        let mut confusion_rng = SplitMix64::stream(self.seed ^ CONFUSION_STREAM, self.tick);
        let camera = self.camera_position();
        let view = self.camera_direction();
        for object in &self.objects {
            // Draw for every object, visible or not, so that one object's
            // visibility does not shift another's noise.
            let noise = [rng.gaussian(self.noise), rng.gaussian(self.noise), rng.gaussian(self.noise)];
            let dropped = rng.chance(self.dropout);
            let confidence_noise = rng.symmetric(0.03);
            let confused = confusion_rng.chance(self.confusion);
            let pick = (confusion_rng.next_u64() % self.objects.len() as u64) as usize;
            if object.hidden || object.handed_over || object.primary.is_some() || dropped {
                continue;
            }
            let centre = self.physics.bodies[object.body].translation();
            let Some(off_axis) = self.visible_from(camera, view, centre, object.body) else { continue };
            let ratio = off_axis / CAMERA_HALF_ANGLE;
            let confidence = (0.95 - 0.25 * ratio * ratio + confidence_noise).clamp(0.0, 1.0);
            let seen_as = if confused { self.look_alike(object.spec.id, object.spec.class, pick) } else { None };
            let spec = seen_as.unwrap_or(&object.spec);
            let detection = Detection {
                id: spec.id,
                class: spec.class,
                colour: spec.colour,
                world_point: [centre.x + noise[0], centre.y + noise[1], centre.z + noise[2]],
                size: spec.size,
                confidence,
            };
            if frame.push_detection(detection).is_err() {
                break;
            }
        }
    }

    /// Another object of `class` than `id`, the `pick`-th one cyclically from
    /// the start of the object list (`None` when it is the only one of its class).
    fn look_alike(&self, id: Name, class: Name, pick: usize) -> Option<&ObjectSpec> {
        let n = self.objects.len();
        (0..n).map(|k| &self.objects[(pick + k) % n].spec).find(|s| s.class == class && s.id != id)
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
}

/// Head pan and tilt that point the camera from a base at `base_pose` at `point`.
pub fn look_at(base_pose: [f32; 3], point: [f32; 3]) -> [f32; 2] {
    let camera = base_to_world(base_pose, v(CAMERA_OFFSET));
    let d = v(point) - camera;
    let pan = wrap_angle(d.y.atan2(d.x) - base_pose[2]);
    let tilt = (-d.z).atan2((d.x * d.x + d.y * d.y).sqrt());
    [pan.clamp(HEAD_PAN_LIMITS[0], HEAD_PAN_LIMITS[1]), tilt.clamp(HEAD_TILT_LIMITS[0], HEAD_TILT_LIMITS[1])]
}

#[cfg(test)]
mod tests {
    use super::*;
    use spoac_perception::kitchen::{Surface, Workspace};

    #[test]
    fn look_at_points_the_camera_at_the_point() {
        let pose = Workspace::Stove.standing_pose();
        let target = Surface::Stove.place_point();
        let [pan, tilt] = look_at(pose, target);
        assert!(pan.abs() < 0.01, "straight ahead: {pan}");
        assert!(tilt > 0.5 && tilt < 1.2, "looking down: {tilt}");
    }
}
