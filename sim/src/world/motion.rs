//! One tick of the robot's motors and of the physics: the base, the head, the
//! arms, the fridge door, the operator's pull, then rapier's substeps.

use rapier3d::dynamics::JointAxis;
use rapier3d::dynamics::RigidBodyType;
use rapier3d::math::{Pose, Rotation, Vector};
use spoac_ipc_schema::{ArmMode, BaseMode, GripState, HAND_COUNT, HandCommand, MotorCommand, RIGHT_HAND};

use super::geometry::{base_to_world, finite3, pose_of, v, world_to_base, wrap_angle};
use super::{
    ARM_REACH, BASE_DEFAULT_SPEED, BASE_MAX_SPEED, BASE_TURN_RATE, DOOR_MOTOR_DAMPING, DOOR_MOTOR_STIFFNESS,
    HAND_DEFAULT_SPEED, HAND_MAX_SPEED, HAND_RADIUS, HEAD_PAN_LIMITS, HEAD_RATE, HEAD_TILT_LIMITS, Holding,
    OPERATOR_OFFER_N, OPERATOR_PULL_N, OPERATOR_REACH_TICKS, PHYSICS_SUBSTEPS, REST_POSES, SHOULDERS, TICK_HZ, World,
};
use crate::layout::MAX_OBJECTS;
use spoac_perception::kitchen::{
    self, DOOR_MAX_ANGLE, DOOR_THICKNESS, DOOR_WIDTH, DOOR_Z, FRIDGE_FRONT_Y, HANDLE_RADIUS, LEFT_ARM_DOOR_LIMIT,
    RIGHT_ARM_DOOR_LIMIT, Workspace,
};

impl World {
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
            Some(h) => (self.operator.hand, self.operator.reach_ticks) = (Some(h), 1),
            None => (self.operator.hand, self.operator.reach_ticks) = (None, 0),
        }
        if let Some(h) = self.operator.hand
            && self.operator.reach_ticks >= OPERATOR_REACH_TICKS
        {
            self.hands[h].wrist_force_n = OPERATOR_PULL_N;
        }
        self.step_offer();
    }

    /// The operator hands an object that lies on the floor to an open, empty hand
    /// held out to them, and holds it in the palm until the fingers close on it.
    fn step_offer(&mut self) {
        let at_node = self.robot_location() == Some(Workspace::DeliverNode);
        let open_out = (0..HAND_COUNT).find(|&h| {
            let hand = &self.hands[h];
            at_node
                && hand.holding == Holding::Nothing
                && !hand.closed
                && hand.grip == GripState::Open
                && hand.position.x >= 0.45
                && hand.position.z >= 0.8
        });
        if let Some((h, i)) = self.operator.offering {
            if self.objects[i].holders[h] {
                // The fingers closed on it: the robot has it.
                self.operator.offering = None;
            } else if open_out == Some(h) || self.hands[h].closed {
                self.hands[h].wrist_force_n = OPERATOR_OFFER_N;
            } else {
                // Drawn back before closing: the operator puts it down.
                self.operator.offering = None;
                self.drop_object(i);
            }
            return;
        }
        match open_out {
            Some(h) if self.operator.open_hand == Some(h) => self.operator.open_ticks += 1,
            Some(h) => (self.operator.open_hand, self.operator.open_ticks) = (Some(h), 1),
            None => (self.operator.open_hand, self.operator.open_ticks) = (None, 0),
        }
        let Some(h) = self.operator.open_hand.filter(|_| self.operator.open_ticks >= OPERATOR_REACH_TICKS) else {
            return;
        };
        let Some(i) = self.objects.iter().position(|o| {
            let centre = self.physics.bodies[o.body].translation();
            o.primary.is_none()
                && !o.hidden
                && !o.handed_over
                && centre.z - o.spec.size[2] / 2.0 < kitchen::OFF_SURFACE_BELOW_M
        }) else {
            return;
        };
        // Upright, its centre at the tool point.
        let centre = self.hand_world(h);
        let object = &mut self.objects[i];
        object.primary = Some(h);
        object.grasp_offset = Vector::ZERO;
        object.grasp_rotation = Rotation::IDENTITY;
        let body = &mut self.physics.bodies[object.body];
        body.set_body_type(RigidBodyType::KinematicPositionBased, true);
        body.set_position(Pose::from_parts(centre, Rotation::from_rotation_z(self.base_pose[2])), true);
        self.operator.offering = Some((h, i));
        self.operator.open_hand = None;
        self.operator.open_ticks = 0;
        self.hands[h].wrist_force_n = OPERATOR_OFFER_N;
    }

    /// Moves the kinematic bodies from where they are to where this tick put them,
    /// in substeps, and steps rapier.
    pub(super) fn step_physics(&mut self, old_pose: [f32; 3]) {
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
}

fn speed_limit(requested: f32, default: f32, max: f32) -> f32 {
    if requested.is_finite() && requested > 0.0 { requested.min(max) } else { default }
}

/// The door's angle offset between the handle's polar angle and the door's.
fn handle_angle_offset() -> f32 {
    let h = kitchen::handle_position(0.0);
    kitchen::around_hinge(h[0], h[1]).1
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reach_is_clamped_to_the_arm_sphere() {
        let far = clamp_reach(RIGHT_HAND, Vector::new(3.0, 0.0, 1.3));
        assert!(((far - v(SHOULDERS[RIGHT_HAND])).length() - ARM_REACH).abs() < 1e-4);
        let near = Vector::new(0.4, -0.2, 1.0);
        assert_eq!(clamp_reach(RIGHT_HAND, near), near);
    }
}
