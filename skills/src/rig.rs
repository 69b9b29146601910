//! A kinematic stand-in for the robot and the kitchen, for the unit tests of the
//! state machines: the base, arms and head move toward their commands at the
//! commanded speed, fingers take a few ticks and close on whatever is within reach,
//! held objects follow the hand, a hinged door follows a hand holding its handle or
//! pushing against it, and a mini perception mirrors all of it into STM with the
//! keys of stm-keys.md. Faults are switches on the rig.

use spoac_ipc_schema::keys::ids;
use spoac_ipc_schema::{
    ActionConfigResponse, ArmMode, BaseMode, ConfigStatus, DoorState, GripCommand, GripState, LEFT_HAND, MotorCommand,
    Name, OacInstance, RIGHT_HAND, SensorFrame, Value,
};
use spoac_memory::{DecayTable, Stm};

use crate::DoorArc;
use crate::action::{Action, ActionContext, Status};
use crate::body::{TICK_NS, hand_id};
use crate::geom::{self, Vec3};

/// A point of the rig's world, as the sensor frame and STM carry it.
type Point = [f32; 3];

pub const DT: f32 = 1.0 / 30.0;
/// Ticks the fingers take to open or close.
pub const FINGER_TICKS: u32 = 5;
/// The fingers close on an object whose centre is this near the hand (m).
pub const GRASP_RADIUS_M: f32 = 0.04;
/// Weight of every object (N).
pub const OBJECT_WEIGHT_N: f32 = 3.0;

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Held {
    Object(usize, Point),
    Handle,
}

#[derive(Debug, Clone)]
pub struct SimObject {
    pub id: &'static str,
    pub pos: Point,
    pub size: Point,
    pub visible: bool,
    pub taken: bool,
}

#[derive(Debug, Clone)]
pub struct SimDoor {
    pub arc: DoorArc,
    pub hinge: Point,
    pub angle: f32,
    pub max_angle: f32,
    /// Fault: the door does not move at all.
    pub stuck: bool,
    side: [f32; 2],
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Finger {
    Still(GripState),
    Closing(u32),
    Opening(u32),
}

pub struct Rig {
    pub stm: Stm,
    pub sensors: SensorFrame,
    pub motor: MotorCommand,
    pub now_ns: u64,
    pub tick: u64,
    pub objects: Vec<SimObject>,
    pub door: Option<SimDoor>,
    pub held: [Option<Held>; 2],
    fingers: [Finger; 2],
    /// Fault: a held object slips out at this tick.
    pub slip_at_tick: Option<u64>,
    /// The operator pulls a held, still hand after this many still ticks.
    pub operator_pulls_after: Option<u32>,
    /// The operator puts this object into an open, empty hand held out to them.
    pub operator_offers: Option<usize>,
    still_ticks: [u32; 2],
    /// Workspaces: id and base pose.
    pub workspaces: Vec<(&'static str, Point)>,
    /// Ticks of the base-GoTo fault: the base stops short by this much (m).
    pub base_blocked_at: Option<f32>,
    pub mirror_self: bool,
    /// Fault: the head does not move.
    pub head_frozen: bool,
}

pub const STOVE_PLACE: Point = [0.6, 0.0, 0.9];
pub const FRIDGE_HINGE: Point = [0.7, -0.3, 1.0];
pub const FRIDGE_HANDLE_CLOSED: Point = [0.7, 0.15, 1.0];

impl Rig {
    /// Robot at the origin facing +x, arms at rest, at the Stove (surface ahead).
    pub fn kitchen() -> Rig {
        let mut sensors = SensorFrame::EMPTY;
        sensors.hands[RIGHT_HAND].position = [0.1, -0.25, 0.9];
        sensors.hands[LEFT_HAND].position = [0.1, 0.25, 0.9];
        let mut rig = Rig {
            stm: Stm::new(DecayTable::new(0)),
            sensors,
            motor: MotorCommand::HOLD,
            now_ns: 1_000_000_000,
            tick: 0,
            objects: Vec::new(),
            door: None,
            held: [None; 2],
            fingers: [Finger::Still(GripState::Open); 2],
            slip_at_tick: None,
            operator_pulls_after: None,
            operator_offers: None,
            still_ticks: [0; 2],
            workspaces: vec![("Stove", [0.0, 0.0, 0.0]), ("Sideboard", [3.0, 1.0, 1.5707964])],
            base_blocked_at: None,
            mirror_self: true,
            head_frozen: false,
        };
        for (id, pose) in rig.workspaces.clone() {
            rig.stm.set(id, "isLocation", Value::Bool(true), 0).unwrap();
            rig.stm.set(id, "base.pose", Value::Vec3(pose), 0).unwrap();
        }
        rig.stm.set("Stove", "surface.place", Value::Vec3(STOVE_PLACE), 0).unwrap();
        rig.stm.set("Stove", "surface.height", Value::Float(0.9), 0).unwrap();
        for hand in [RIGHT_HAND, LEFT_HAND] {
            rig.stm.set(hand_id(hand), "isHand", Value::Bool(true), 0).unwrap();
            rig.stm.set(hand_id(hand), "handEmpty", Value::Bool(true), 0).unwrap();
        }
        rig.perceive();
        rig
    }

    /// The fridge as the workspace the robot stands at, door closed.
    pub fn with_fridge(mut self) -> Rig {
        self.workspaces = vec![("Fridge", [0.0, 0.0, 0.0])];
        self.stm.remove_object("Stove");
        self.stm.set("Fridge", "isLocation", Value::Bool(true), 0).unwrap();
        self.stm.set("Fridge", "base.pose", Value::Vec3([0.0; 3]), 0).unwrap();
        self.stm.set("Fridge", "door.hinge", Value::Vec3(FRIDGE_HINGE), 0).unwrap();
        let arc = DoorArc::new(FRIDGE_HINGE, FRIDGE_HANDLE_CLOSED, 0.0, 1.0).unwrap();
        self.door =
            Some(SimDoor { arc, hinge: FRIDGE_HINGE, angle: 0.0, max_angle: 1.7, stuck: false, side: [0.0; 2] });
        self.perceive();
        self
    }

    /// The robot stands at workspace `id` (instead of the Stove).
    pub fn standing_at(mut self, id: &'static str) -> Rig {
        self.workspaces[0].0 = id;
        self.stm.set(id, "isLocation", Value::Bool(true), 0).unwrap();
        self.stm.set(id, "base.pose", Value::Vec3([0.0; 3]), 0).unwrap();
        self.perceive();
        self
    }

    pub fn add_object(&mut self, id: &'static str, pos: Point, size: Point) -> usize {
        self.objects.push(SimObject { id, pos, size, visible: true, taken: false });
        self.stm.set(id, "isObject", Value::Bool(true), self.now_ns).unwrap();
        self.perceive();
        self.objects.len() - 1
    }

    /// Puts object `i` into `hand`, closed on it, and records the belief.
    pub fn give(&mut self, i: usize, hand: usize) {
        let at = self.sensors.hands[hand].position;
        self.objects[i].pos = at;
        self.held[hand] = Some(Held::Object(i, [0.0; 3]));
        self.fingers[hand] = Finger::Still(GripState::ClosedOnObject);
        self.sensors.hands[hand].grip = GripState::ClosedOnObject;
        self.sensors.hands[hand].wrist_force_n = OBJECT_WEIGHT_N;
        self.stm.set(self.objects[i].id, "inHand", Value::Ref(Name::new(hand_id(hand)).unwrap()), 0).unwrap();
        self.stm.set(hand_id(hand), "handEmpty", Value::Bool(false), 0).unwrap();
        self.perceive();
    }

    pub fn set_door(&mut self, angle: f32) {
        if let Some(d) = self.door.as_mut() {
            d.angle = angle;
        }
        self.perceive();
    }

    pub fn door_angle(&self) -> f32 {
        self.door.as_ref().map_or(0.0, |d| d.angle)
    }

    pub fn ctx(&mut self) -> ActionContext<'_> {
        ActionContext {
            stm: &mut self.stm,
            sensors: &self.sensors,
            motor: &mut self.motor,
            now_ns: self.now_ns,
            tick: self.tick,
        }
    }

    pub fn start<A: Action>(
        &mut self,
        action: &mut A,
        oac: &OacInstance,
        config: &ActionConfigResponse,
    ) -> Result<(), spoac_ipc_schema::FailureReason> {
        let mut ctx = self.ctx();
        action.start(oac, config, &mut ctx)
    }

    /// Ticks `action` and steps the rig until it stops running or `max_ticks` pass.
    pub fn run<A: Action>(&mut self, action: &mut A, max_ticks: u32) -> (Status, u32) {
        for n in 1..=max_ticks {
            let status = {
                let mut ctx = self.ctx();
                action.tick(&mut ctx)
            };
            self.step();
            if status != Status::Running {
                return (status, n);
            }
        }
        (Status::Running, max_ticks)
    }

    /// Applies the motor command for one tick, then perceives.
    pub fn step(&mut self) {
        self.tick += 1;
        self.now_ns += TICK_NS;
        self.step_base();
        self.step_head();
        for hand in [RIGHT_HAND, LEFT_HAND] {
            self.step_arm(hand);
            self.step_fingers(hand);
        }
        if self.slip_at_tick == Some(self.tick) {
            for hand in [RIGHT_HAND, LEFT_HAND] {
                if let Some(Held::Object(..)) = self.held[hand] {
                    self.held[hand] = None;
                    self.fingers[hand] = Finger::Still(GripState::ClosedEmpty);
                    self.sensors.hands[hand].grip = GripState::ClosedEmpty;
                }
            }
        }
        self.step_held_and_force();
        self.step_door();
        self.perceive();
    }

    fn step_base(&mut self) {
        let cmd = self.motor.base;
        let pose = self.sensors.base.pose;
        let mut next = pose;
        if cmd.mode == BaseMode::GoTo {
            let mut target = cmd.target;
            if let Some(stop) = self.base_blocked_at {
                // Something blocks the way: the base cannot get closer than `stop` (m).
                let d = geom::dist_xy(pose, target);
                if d <= stop {
                    target = pose;
                }
            }
            let p = geom::step_toward(
                Vec3::new(pose[0], pose[1], 0.0),
                Vec3::new(target[0], target[1], 0.0),
                cmd.max_speed * DT,
            );
            let dh = geom::wrap_angle(target[2] - pose[2]);
            next = [p[0], p[1], pose[2] + dh.clamp(-DT, DT)];
        }
        self.sensors.base.moving = geom::dist_xy(next, pose) > 1e-5 || (next[2] - pose[2]).abs() > 1e-5;
        self.sensors.base.pose = next;
    }

    fn step_head(&mut self) {
        if self.head_frozen {
            self.sensors.head_moving = false;
            return;
        }
        let mut moving = false;
        for i in 0..2 {
            let d = self.motor.head[i] - self.sensors.head[i];
            let step = d.clamp(-2.0 * DT, 2.0 * DT);
            moving |= step.abs() > 1e-5;
            self.sensors.head[i] += step;
        }
        self.sensors.head_moving = moving;
    }

    fn step_arm(&mut self, hand: usize) {
        let cmd = self.motor.hands[hand];
        let at = self.sensors.hands[hand].position;
        let pose = self.sensors.base.pose;
        let target = match cmd.mode {
            ArmMode::Hold => Vec3::from(at),
            ArmMode::Reach => Vec3::from(cmd.target),
            ArmMode::Rest => {
                let side = if hand == LEFT_HAND { 0.25 } else { -0.25 };
                let f = geom::heading_dir(pose[2]);
                let left = Vec3::new(-f.y, f.x, 0.0);
                Vec3::new(pose[0], pose[1], 0.9) + f * 0.1 + left * side
            }
        };
        let speed = if cmd.mode == ArmMode::Rest { 0.25 } else { cmd.max_speed };
        let next = geom::step_toward(Vec3::from(at), target, speed * DT);
        self.sensors.hands[hand].moving = geom::dist(next, at) > 1e-5;
        self.sensors.hands[hand].position = next.to_array();
        if self.sensors.hands[hand].moving {
            self.still_ticks[hand] = 0;
        } else {
            self.still_ticks[hand] += 1;
        }
    }

    fn step_fingers(&mut self, hand: usize) {
        let cmd = self.motor.hands[hand].grip;
        let finger = match (self.fingers[hand], cmd) {
            (Finger::Still(GripState::Open), GripCommand::Close) | (Finger::Opening(_), GripCommand::Close) => {
                Finger::Closing(0)
            }
            (Finger::Still(GripState::ClosedEmpty | GripState::ClosedOnObject), GripCommand::Open)
            | (Finger::Closing(_), GripCommand::Open) => {
                self.held[hand] = None;
                Finger::Opening(0)
            }
            (Finger::Closing(n), _) if n + 1 >= FINGER_TICKS => Finger::Still(self.close_on(hand)),
            (Finger::Closing(n), _) => Finger::Closing(n + 1),
            (Finger::Opening(n), _) if n + 1 >= FINGER_TICKS => Finger::Still(GripState::Open),
            (Finger::Opening(n), _) => Finger::Opening(n + 1),
            (still, _) => still,
        };
        self.fingers[hand] = finger;
        self.sensors.hands[hand].grip = match finger {
            Finger::Still(state) => state,
            Finger::Closing(_) | Finger::Opening(_) => GripState::Moving,
        };
    }

    fn close_on(&mut self, hand: usize) -> GripState {
        let at = self.sensors.hands[hand].position;
        let nearest = self
            .objects
            .iter()
            .enumerate()
            .filter(|(_, o)| !o.taken)
            .map(|(i, o)| (i, geom::dist(o.pos, at)))
            .min_by(|a, b| a.1.total_cmp(&b.1));
        if let Some((i, d)) = nearest
            && d <= GRASP_RADIUS_M
        {
            self.held[hand] = Some(Held::Object(i, (Vec3::from(self.objects[i].pos) - Vec3::from(at)).to_array()));
            return GripState::ClosedOnObject;
        }
        if let Some(d) = &self.door
            && geom::dist(d.arc.point(d.angle, d.arc.radius()), at) <= GRASP_RADIUS_M
        {
            self.held[hand] = Some(Held::Handle);
            return GripState::ClosedOnObject;
        }
        GripState::ClosedEmpty
    }

    fn step_held_and_force(&mut self) {
        for hand in [RIGHT_HAND, LEFT_HAND] {
            let at = self.sensors.hands[hand].position;
            let mut force = 0.0;
            if let Some(Held::Object(i, offset)) = self.held[hand] {
                // With two hands on it, the one that closed first carries it.
                let other = self.held[1 - hand];
                let carried_by_other = matches!(other, Some(Held::Object(j, _)) if j == i) && hand == LEFT_HAND;
                if !carried_by_other {
                    self.objects[i].pos = (Vec3::from(at) + Vec3::from(offset)).to_array();
                }
                force = OBJECT_WEIGHT_N;
                // The operator takes hold of an object held out to them, still.
                let held_out = geom::dist_xy(at, self.sensors.base.pose) >= 0.45;
                if held_out && self.operator_pulls_after.is_some_and(|n| self.still_ticks[hand] > n) {
                    force += 10.0;
                }
            }
            // The operator puts the object they offer into an open, empty hand
            // held out to them, still; it weighs on the wrist until the fingers close.
            if let Some(i) = self.operator_offers
                && self.held[hand].is_none()
                && self.fingers[hand] == Finger::Still(GripState::Open)
                && geom::dist_xy(at, self.sensors.base.pose) >= 0.45
                && self.still_ticks[hand] > 10
            {
                self.objects[i].pos = at;
                force = OBJECT_WEIGHT_N;
            }
            if matches!((self.operator_offers, self.held[hand]), (Some(i), Some(Held::Object(j, _))) if i == j) {
                self.operator_offers = None;
            }
            self.sensors.hands[hand].wrist_force_n = force;
            // An operator who pulls takes the object once the fingers open.
            if self.operator_pulls_after.is_some()
                && self.held[hand].is_none()
                && self.sensors.hands[hand].grip != GripState::ClosedOnObject
            {
                for o in &mut self.objects {
                    if geom::dist(o.pos, at) < 0.05 && !self.held.iter().any(|h| matches!(h, Some(Held::Object(..)))) {
                        o.taken = true;
                        o.visible = false;
                    }
                }
            }
        }
    }

    fn step_door(&mut self) {
        // One-sided contact as in the simulator: a hand within CONTACT of the slab
        // pushes it away from the side it came from.
        // Half the slab plus the hand's radius, as in the simulator.
        const CONTACT: f32 = 0.065;
        let Some(d) = self.door.as_mut() else { return };
        // The handle stands off the slab: the slab's radial line is this far behind
        // the handle's (rad).
        let handle_offset = crate::DOOR_HANDLE_STANDOFF_M.atan2(d.arc.radius());
        let mut angle = d.angle;
        for hand in [RIGHT_HAND, LEFT_HAND] {
            let at = self.sensors.hands[hand].position;
            let alpha = d.arc.angle_of(Vec3::from(at));
            let rho = geom::dist_xy(at, d.hinge);
            if self.held[hand] == Some(Held::Handle) {
                angle = alpha.clamp(0.0, d.max_angle);
                continue;
            }
            let s = rho * (angle - handle_offset - alpha).sin();
            if s.abs() >= CONTACT || rho > d.arc.radius() + 0.03 {
                d.side[hand] = s.signum();
                continue;
            }
            let delta = (CONTACT / rho.max(CONTACT)).min(1.0).asin();
            if d.side[hand] > 0.0 {
                angle = angle.max((alpha + delta + handle_offset).min(d.max_angle));
            } else if d.side[hand] < 0.0 {
                angle = angle.min((alpha - delta + handle_offset).max(0.0));
            }
        }
        if !d.stuck {
            d.angle = angle;
        }
        if let Some(held_hand) = [RIGHT_HAND, LEFT_HAND].into_iter().find(|&h| self.held[h] == Some(Held::Handle)) {
            // A blocked door does not follow: the handle slips out of the fingers.
            let handle = d.arc.point(d.angle, d.arc.radius());
            if geom::dist(handle, self.sensors.hands[held_hand].position) > 0.08 {
                self.held[held_hand] = None;
                self.fingers[held_hand] = Finger::Still(GripState::ClosedEmpty);
                self.sensors.hands[held_hand].grip = GripState::ClosedEmpty;
            }
        }
    }

    /// The mini perception: SelfPerceptor, LocationPerceptor and IVTPerceptor.
    pub fn perceive(&mut self) {
        let now = self.now_ns;
        let pose = self.sensors.base.pose;
        if self.mirror_self {
            self.stm.set(ids::SELF, "base.pose", Value::Vec3(pose), now).unwrap();
            let at = self.workspaces.iter().find(|(_, p)| geom::dist_xy(*p, pose) <= 0.3);
            match at {
                Some((id, _)) => {
                    self.stm.set(ids::SELF, "robotLocation", Value::Ref(Name::new(id).unwrap()), now).unwrap()
                }
                None => {
                    self.stm.unset(ids::SELF, "robotLocation");
                }
            }
            for hand in [RIGHT_HAND, LEFT_HAND] {
                let h = self.sensors.hands[hand];
                let id = hand_id(hand);
                self.stm.set(id, "hand.position", Value::Vec3(h.position), now).unwrap();
                let grip = match h.grip {
                    GripState::Open => "open",
                    GripState::Moving => "moving",
                    GripState::ClosedEmpty => "closed-empty",
                    GripState::ClosedOnObject => "closed-on-object",
                };
                self.stm.set(id, "hand.grip", Value::Symbol(Name::new(grip).unwrap()), now).unwrap();
                self.stm.set(id, "hand.force", Value::Float(f64::from(h.wrist_force_n)), now).unwrap();
            }
        }
        self.sensors.clear_lists();
        if let Some(d) = &self.door {
            let handle = d.arc.point(d.angle, d.arc.radius());
            self.sensors
                .push_door(DoorState {
                    name: Name::new("Fridge").unwrap(),
                    angle_rad: d.angle,
                    handle: handle.to_array(),
                })
                .unwrap();
            self.stm.set("Fridge", "door.angle", Value::Float(f64::from(d.angle)), now).unwrap();
            self.stm.set("Fridge", "door.handle", Value::Vec3(handle.to_array()), now).unwrap();
        }
        for o in &self.objects {
            if o.visible {
                self.stm.set(o.id, "ivt.world_point", Value::Vec3(o.pos), now).unwrap();
                self.stm.set(o.id, "ivt.size", Value::Vec3(o.size), now).unwrap();
                self.stm.set(o.id, "ivt.seen", Value::Bool(true), now).unwrap();
            }
        }
    }
}

pub fn oac(name: &str, params: &[&str]) -> OacInstance {
    OacInstance::new(7, name, params).unwrap()
}

pub fn config() -> ActionConfigResponse {
    ActionConfigResponse::empty(1, ConfigStatus::Default)
}

pub fn config_with(key: &str, value: Value) -> ActionConfigResponse {
    let mut c = config();
    c.push_config(Name::new(key).unwrap(), value).unwrap();
    c
}

pub fn sym(s: &str) -> Value {
    Value::Symbol(Name::new(s).unwrap())
}
