//! The hands' fingers: closing on an object or the door handle, holding (the
//! object follows the hand), letting go (to the other hand, the operator or the
//! floor), and slipping (now, armed for the next grasp, or drawn by a weak grip).

use rapier3d::dynamics::RigidBodyType;
use rapier3d::math::{Rotation, Vector};
use spoac_ipc_schema::{GripCommand, GripState, HAND_COUNT};

use super::geometry::{v, world_to_base};
use super::{
    GRASP_TOLERANCE, GRIP_CLOSE_TICKS, GRIP_OPEN_TICKS, Holding, OPERATOR_REACH_TICKS, WEAK_GRIP_SLIP_TICKS, World,
};
use spoac_perception::kitchen;

impl World {
    pub(super) fn step_grip(&mut self, h: usize, cmd: GripCommand) {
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
        // A weak grip decides now, as the fingers close, whether this grasp slips.
        let weak = match best {
            Some((Holding::Object(i), _)) => self.weak_grip_slips(h, self.objects[i].spec.class.as_str()),
            _ => false,
        };
        let hand = &mut self.hands[h];
        match best {
            Some((Holding::Object(i), _)) => {
                hand.grip = GripState::ClosedOnObject;
                hand.holding = Holding::Object(i);
                hand.slip_countdown = hand.slip_armed.take();
                if weak {
                    // Whichever slip comes first.
                    let ticks = hand.slip_countdown.map_or(WEAK_GRIP_SLIP_TICKS, |n| n.min(WEAK_GRIP_SLIP_TICKS));
                    hand.slip_countdown = Some(ticks);
                }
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
    pub(super) fn attach(&mut self, i: usize, h: usize) {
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

    pub(super) fn drop_object(&mut self, i: usize) {
        let object = &mut self.objects[i];
        object.primary = None;
        object.holders = [false; HAND_COUNT];
        let body = &mut self.physics.bodies[object.body];
        body.set_body_type(RigidBodyType::Dynamic, true);
        body.set_linvel(Vector::ZERO, true);
        body.set_angvel(Vector::ZERO, true);
    }

    /// The object in hand `h` falls out; the fingers close on nothing.
    pub(super) fn slip(&mut self, h: usize) {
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

    pub(super) fn step_slips(&mut self) {
        for h in 0..HAND_COUNT {
            match self.hands[h].slip_countdown {
                Some(0) => self.slip(h),
                Some(n) => self.hands[h].slip_countdown = Some(n - 1),
                None => {}
            }
        }
    }
}
