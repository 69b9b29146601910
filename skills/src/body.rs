//! What every skill shares: resolving parameters (hands, known objects), reading
//! the robot's own state (STM keys of stm-keys.md first, the raw
//! [`SensorFrame`](spoac_ipc_schema::SensorFrame) when the SelfPerceptor has not
//! written them), reading perceived geometry with its age, writing motor commands
//! and assumption effects.
//!
//! All of it is allocation-free and loop-free except over fixed small arrays.

use spoac_ipc_schema::keys::{self, ids};
use spoac_ipc_schema::{
    ArmMode, BaseMode, FailureReason, GripCommand, GripState, HandCommand, LEFT_HAND, Name, OacInstance, RIGHT_HAND,
    Value,
};
use spoac_memory::{Stm, StmError};

use crate::action::ActionContext;
use crate::geom::{self, Pose, Vec3};

/// STM id of the right hand.
pub const RIGHT_HAND_ID: &str = ids::RIGHT_HAND;
/// STM id of the left hand.
pub const LEFT_HAND_ID: &str = ids::LEFT_HAND;

pub use spoac_ipc_schema::keys::{TICK_HZ, TICK_NS};

/// Arm speed for transfers (m/s).
pub const ARM_SPEED_M_S: f32 = 0.25;
/// Arm speed for the last centimetres before contact (m/s).
pub const FINE_SPEED_M_S: f32 = 0.08;
/// A hand is at its target within this distance (m).
pub const REACH_TOLERANCE_M: f32 = 0.02;
/// Ticks a single arm motion may take before the skill gives up (8 s).
pub const REACH_TIMEOUT_TICKS: u32 = 8 * TICK_HZ;
/// Ticks the fingers may take to open or close (3 s).
pub const GRIP_TIMEOUT_TICKS: u32 = 3 * TICK_HZ;

/// The hand index of a hand parameter: `rightHand` → [`RIGHT_HAND`], `leftHand` →
/// [`LEFT_HAND`] (ASCII case ignored, since the thesis's plans write `lefthand`).
pub fn hand_index(param: &Name) -> Option<usize> {
    let s = param.as_str();
    if s.eq_ignore_ascii_case(RIGHT_HAND_ID) {
        Some(RIGHT_HAND)
    } else if s.eq_ignore_ascii_case(LEFT_HAND_ID) {
        Some(LEFT_HAND)
    } else {
        None
    }
}

/// The canonical STM id of a hand index.
pub fn hand_id(hand: usize) -> &'static str {
    ids::hand(hand)
}

/// The other hand.
pub fn other_hand(hand: usize) -> usize {
    if hand == LEFT_HAND { RIGHT_HAND } else { LEFT_HAND }
}

/// The OAC's parameters if there are exactly `N`.
pub fn params<const N: usize>(oac: &OacInstance) -> Result<[Name; N], FailureReason> {
    let p = oac.params();
    if p.len() != N {
        return Err(FailureReason::WrongArity);
    }
    let mut out = [Name::EMPTY; N];
    out.copy_from_slice(p);
    Ok(out)
}

/// A hand parameter as a hand index; an unknown hand is an unknown object.
pub fn require_hand(param: &Name) -> Result<usize, FailureReason> {
    hand_index(param).ok_or(FailureReason::UnknownObject)
}

/// Fails with `UnknownObject` when `id` is not in STM.
pub fn require_object(stm: &Stm, id: &Name) -> Result<(), FailureReason> {
    if stm.contains(id.as_str()) { Ok(()) } else { Err(FailureReason::UnknownObject) }
}

/// Fails with `WrongLocation` unless `self.robotLocation` is `location`.
pub fn require_robot_at(stm: &Stm, location: &Name) -> Result<(), FailureReason> {
    match stm.reference(ids::SELF, keys::ROBOT_LOCATION) {
        Some(at) if at.as_str() == location.as_str() => Ok(()),
        _ => Err(FailureReason::WrongLocation),
    }
}

/// Base pose (x, y, heading): `self.base.pose`, else the sensed pose.
pub fn base_pose(ctx: &ActionContext<'_>) -> Pose {
    ctx.stm.vec3(ids::SELF, keys::BASE_POSE).unwrap_or(ctx.sensors.base.pose)
}

/// Base position as a point on the floor.
pub fn base_point(ctx: &ActionContext<'_>) -> Vec3 {
    let p = base_pose(ctx);
    Vec3::new(p[0], p[1], 0.0)
}

/// Hand tool-centre point: `<hand>.hand.position`, else sensed.
pub fn hand_position(ctx: &ActionContext<'_>, hand: usize) -> Vec3 {
    Vec3::from(ctx.stm.vec3(hand_id(hand), keys::HAND_POSITION).unwrap_or(ctx.sensors.hands[hand].position))
}

/// Finger state: `<hand>.hand.grip`, else sensed.
pub fn hand_grip(ctx: &ActionContext<'_>, hand: usize) -> GripState {
    match ctx.stm.reference(hand_id(hand), keys::HAND_GRIP) {
        Some(symbol) => grip_from_symbol(symbol.as_str()).unwrap_or(ctx.sensors.hands[hand].grip),
        None => ctx.sensors.hands[hand].grip,
    }
}

/// Wrist force (N): `<hand>.hand.force`, else sensed.
pub fn hand_force(ctx: &ActionContext<'_>, hand: usize) -> f32 {
    ctx.stm.float(hand_id(hand), keys::HAND_FORCE).map_or(ctx.sensors.hands[hand].wrist_force_n, |f| f as f32)
}

/// The grip state of a `hand.grip` symbol ([`keys::grip`]): the inverse of
/// [`keys::grip_symbol`].
pub fn grip_from_symbol(symbol: &str) -> Option<GripState> {
    [GripState::Open, GripState::Moving, GripState::ClosedEmpty, GripState::ClosedOnObject]
        .into_iter()
        .find(|&state| keys::grip_symbol(state) == symbol)
}

/// Whether STM believes `hand` holds something: `handEmpty` = false, or the
/// fingers are closed on an object.
pub fn hand_busy(ctx: &ActionContext<'_>, hand: usize) -> bool {
    ctx.stm.bool(hand_id(hand), keys::HAND_EMPTY) == Some(false) || hand_grip(ctx, hand) == GripState::ClosedOnObject
}

/// A perceived `Vec3` key with the age of its last write (ns), if it is within its
/// STM decay horizon.
pub fn perceived_vec3(ctx: &ActionContext<'_>, id: &str, key: &str) -> Option<(Vec3, u64)> {
    let property = ctx.stm.object(id)?.get(key)?;
    if !property.is_fresh(ctx.now_ns) {
        return None;
    }
    match property.value {
        Value::Vec3(v) => Some((Vec3::from(v), ctx.now_ns.saturating_sub(property.stamp_ns))),
        _ => None,
    }
}

/// The point `key` of `id` if it was written less than `max_age_ns` ago.
pub fn fresh_vec3(ctx: &ActionContext<'_>, id: &str, key: &str, max_age_ns: u64) -> Option<Vec3> {
    perceived_vec3(ctx, id, key).and_then(|(v, age)| (age <= max_age_ns).then_some(v))
}

/// The unit horizontal direction from the base toward `target` (the base heading
/// when the target is straight above the base).
pub fn direction_from_base(ctx: &ActionContext<'_>, target: Vec3) -> Vec3 {
    let pose = base_pose(ctx);
    geom::unit_xy(target - Vec3::new(pose[0], pose[1], target.z)).unwrap_or_else(|| geom::heading_dir(pose[2]))
}

/// Command one arm to reach `target` at `speed` with `grip`.
pub fn reach(ctx: &mut ActionContext<'_>, hand: usize, target: Vec3, speed: f32, grip: GripCommand) {
    ctx.motor.hands[hand] = HandCommand { mode: ArmMode::Reach, grip, target: target.to_array(), max_speed: speed };
}

/// Command one arm to keep its pose (fingers as they are: a held object stays held).
pub fn hold_arm(ctx: &mut ActionContext<'_>, hand: usize) {
    let target = hand_position(ctx, hand).to_array();
    ctx.motor.hands[hand] = HandCommand { mode: ArmMode::Hold, grip: GripCommand::Keep, target, max_speed: 0.0 };
}

/// Command one arm to keep its pose while the fingers do `grip`.
pub fn hold_arm_grip(ctx: &mut ActionContext<'_>, hand: usize, grip: GripCommand) {
    hold_arm(ctx, hand);
    ctx.motor.hands[hand].grip = grip;
}

/// Command one arm to its rest pose beside the body (fingers as they are).
pub fn rest_arm(ctx: &mut ActionContext<'_>, hand: usize) {
    let target = hand_position(ctx, hand).to_array();
    ctx.motor.hands[hand] =
        HandCommand { mode: ArmMode::Rest, grip: GripCommand::Keep, target, max_speed: ARM_SPEED_M_S };
}

/// Tucked arm pose, in front of the body: forward of the base centre (m).
pub const TUCK_FORWARD_M: f32 = 0.12;
/// Tucked arm pose: toward the hand's own side (m).
pub const TUCK_SIDE_M: f32 = 0.10;
/// Tucked arm pose: height (m).
pub const TUCK_HEIGHT_M: f32 = 0.9;

/// The tucked pose of `hand`: close in front of the body, out of the way of a
/// door swinging toward the robot (and of the other arm's work), a held object
/// kept.
pub fn tuck_point(ctx: &ActionContext<'_>, hand: usize) -> Vec3 {
    let pose = base_pose(ctx);
    let forward = geom::heading_dir(pose[2]);
    let side = if hand == LEFT_HAND { -TUCK_SIDE_M } else { TUCK_SIDE_M };
    let front = Vec3::new(pose[0], pose[1], TUCK_HEIGHT_M) + forward * TUCK_FORWARD_M;
    front + geom::right_of(forward) * side
}

/// Command `hand` to its tucked pose (fingers as they are).
pub fn tuck_arm(ctx: &mut ActionContext<'_>, hand: usize) {
    let target = tuck_point(ctx, hand);
    reach(ctx, hand, target, ARM_SPEED_M_S, GripCommand::Keep);
}

/// Command the base to stand still where it is.
pub fn hold_base(ctx: &mut ActionContext<'_>) {
    let target = base_pose(ctx);
    ctx.motor.base.mode = BaseMode::Hold;
    ctx.motor.base.target = target;
    ctx.motor.base.max_speed = 0.0;
}

/// Command the head to stay where it is.
pub fn hold_head(ctx: &mut ActionContext<'_>) {
    ctx.motor.head = ctx.sensors.head;
}

/// The safe command: base stopped, both arms held, head still.
pub fn hold_all(ctx: &mut ActionContext<'_>) {
    hold_base(ctx);
    hold_arm(ctx, RIGHT_HAND);
    hold_arm(ctx, LEFT_HAND);
    hold_head(ctx);
}

/// Head camera: distance in front of the base centre (m; the camera model is
/// also perception's, `tests/kitchen.rs` checks that they agree).
pub const CAMERA_FORWARD_M: f32 = 0.05;
/// Head camera: height above the floor (m).
pub const CAMERA_HEIGHT_M: f32 = 1.55;

/// Head pan/tilt that points the camera at `target`: pan relative to the base
/// heading, positive = counter-clockwise (to the left); tilt positive = down
/// (ARMAR-III's head convention, as the simulator's).
pub fn gaze_at(ctx: &ActionContext<'_>, target: Vec3) -> [f32; 2] {
    let pose = base_pose(ctx);
    let camera = Vec3::new(pose[0], pose[1], CAMERA_HEIGHT_M) + geom::heading_dir(pose[2]) * CAMERA_FORWARD_M;
    let dx = target.x - camera.x;
    let dy = target.y - camera.y;
    let pan = geom::wrap_angle(dy.atan2(dx) - pose[2]);
    let tilt = (camera.z - target.z).atan2(dx.hypot(dy).max(0.05));
    [pan, tilt]
}

/// The head is within `tolerance` rad of `goal` (pan and tilt) and still.
pub fn head_at(ctx: &ActionContext<'_>, goal: [f32; 2], tolerance: f32) -> bool {
    let head = ctx.sensors.head;
    (head[0] - goal[0]).abs() <= tolerance && (head[1] - goal[1]).abs() <= tolerance && !ctx.sensors.head_moving
}

/// Point the head at `target`.
pub fn look_at(ctx: &mut ActionContext<'_>, target: Vec3) {
    ctx.motor.head = gaze_at(ctx, target);
}

/// A phase timer in ticks.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Ticks(pub u32);

impl Ticks {
    /// Counts one tick and returns the count.
    pub fn bump(&mut self) -> u32 {
        self.0 = self.0.saturating_add(1);
        self.0
    }
}

/// One assumption-effect write; folds STM errors into a failure reason.
///
/// A capacity error (the object already has all its properties) has no reason code
/// of its own; it reports `InvalidCommand` (see the crate docs).
pub fn write(stm: &mut Stm, id: &str, key: &str, value: Value, now_ns: u64) -> Result<(), FailureReason> {
    stm.set(id, key, value, now_ns).map_err(stm_error)
}

/// The failure reason of an STM error.
pub fn stm_error(error: StmError) -> FailureReason {
    match error {
        StmError::UnknownObject(_) => FailureReason::UnknownObject,
        _ => FailureReason::InvalidCommand,
    }
}

/// Private STM key (on a held object): where the hand holds it, as the hand's tool
/// point minus the object's centre (m), written by the grasping skills so that
/// Place and PassObject know where the object is while the camera cannot see it
/// in the hand.
pub const GRASP_OFFSET_KEY: &str = "grasp.offset";

/// The held object's centre: the hand's tool point minus its `grasp.offset`.
pub fn held_object_centre(ctx: &ActionContext<'_>, object: &str, hand: usize) -> Vec3 {
    let offset = ctx.stm.vec3(object, GRASP_OFFSET_KEY).map_or(Vec3::ZERO, Vec3::from);
    hand_position(ctx, hand) - offset
}

/// `Value::Ref` of a hand.
pub fn hand_ref(hand: usize) -> Value {
    Value::Ref(Name::from_static(hand_id(hand)))
}
