//! # spoac-skills
//!
//! The actions of ARMAR-III (thesis 5.2) as bounded per-tick state machines that
//! the executive (the CEA, thesis 4.5) drives from its 30 Hz loop.
//!
//! * [`Action`] is the lifecycle: `start` with the OAC's parameter objects and the
//!   LTM configuration ([`ActionConfigResponse`](spoac_ipc_schema::ActionConfigResponse)),
//!   then `tick` until it answers [`Status::Succeeded`], [`Status::Failed`] with a
//!   [`FailureReason`](spoac_ipc_schema::FailureReason), or [`Status::Yield`] with a
//!   sub-OAC to run first; `pause`/`resume`/`abort` and `sub_oac_finished` are hooks
//!   with no-op defaults. Every call gets an [`ActionContext`]: the STM (already
//!   refreshed by the perception handlers this tick), the sensor frame, and the
//!   [`MotorCommand`](spoac_ipc_schema::MotorCommand) the skill writes in place.
//! * [`Skill`] holds any of the eleven skills by value; [`Skill::for_action`] picks one
//!   by the LTM action name ([`ACTION_NAMES`], the shared registry's
//!   `keys::ACTIONS`). A skill reads its configuration only under the keys
//!   registered for its action in `keys::ACTION_CONFIG_KEYS` (`keys::config::*`),
//!   the same registry the LTM loader checks OACs against.
//! * The skills: [`GoTo`], [`Grasp`] / [`BoxGrasp`] (visual servoing on
//!   `ivt.world_point`), [`Place`], [`OpenDoor`] (partial / complete) and
//!   [`CloseDoor`] (along the door's arc around `door.hinge`, checked on
//!   `door.angle`), [`PassObject`], [`HandOverObject`] and [`ReceiveObject`] (wrist
//!   force), [`LookAround`], [`CheckDoor`] (the head on a door's handle until
//!   perception's `DoorPerceptor` says whether it is open: a sensing OAC)
//!   and [`SuperOac`] (yields its sub-OACs in order).
//!
//! Skills read perceived state and write the thesis's assumption-only effects
//! (`inHand`, `handEmpty`, `handedOver`, `objOpen`, `objPartialOpen`, section 5.1)
//! with the keys of `docs/stm-keys.md` (the constants of `spoac_ipc_schema::keys`),
//! and only on success; a failure says what the skill detected. Inside `start` and
//! the hooks nothing allocates, blocks, logs or loops without a bound (tested with
//! a counting allocator). Time limits and tolerances are named constants in each
//! skill's module, in ticks at [`TICK_HZ`](body::TICK_HZ) and SI units.
//!
//! An STM write that fails for capacity (an object already holding all its
//! properties) has no reason code of its own in `FailureReason`; the skills report it
//! as `InvalidCommand`.
//!
//! ```
//! use spoac_ipc_schema::{ActionConfigResponse, ConfigStatus, MotorCommand, OacInstance, SensorFrame};
//! use spoac_memory::{DecayTable, Stm};
//! use spoac_skills::{Action, ActionContext, Skill, Status};
//!
//! let mut stm = Stm::new(DecayTable::default());
//! let mut sensors = SensorFrame::EMPTY;
//! let mut motor = MotorCommand::HOLD;
//! let oac = OacInstance::new(1, "look-around", &[]).unwrap();
//! let config = ActionConfigResponse::empty(1, ConfigStatus::Default);
//! let mut skill = Skill::for_action("LookAround").unwrap();
//! let mut ctx = ActionContext { stm: &mut stm, sensors: &sensors, motor: &mut motor, now_ns: 0, tick: 0 };
//! skill.start(&oac, &config, &mut ctx).unwrap();
//! assert_eq!(skill.tick(&mut ctx), Status::Running);
//! // The head is commanded to the first waypoint of the sweep.
//! assert!(motor.head[1] > 0.0, "looking down at the workspace");
//! # sensors.head = motor.head;
//! ```

#![warn(missing_docs)]

mod action;
pub mod body;
mod check;
mod door;
pub mod geom;
mod goto;
mod grasp;
mod handover;
mod look;
mod pass;
mod place;
mod receive;
mod skill;
mod super_oac;

#[cfg(test)]
mod rig;

#[cfg(test)]
mod config_tests;

pub use action::{Action, ActionContext, Status};
pub use check::{CHECK_DWELL_TICKS, CheckDoor};
pub use door::{
    CLOSED_RAD, COMPLETE_MIN_START_RAD, COMPLETE_OPEN_RAD, CloseDoor, DOOR_BACK_OFF_M, DOOR_HANDLE_STANDOFF_M,
    DOOR_LEAD_RAD, DOOR_MOVE_TIMEOUT_TICKS, DOOR_OVERSHOOT_RAD, DOOR_PRE_CONTACT_M, DOOR_PROGRESS_RAD,
    DOOR_PUSH_AHEAD_M, DOOR_RIGHT_HINGED, DOOR_STALL_TICKS, DoorArc, DoorMode, DoorMotion, DoorPhase, GAP_BACK_OFF_RAD,
    GAP_ENTRY_FRACTION, GAP_ENTRY_MARGIN_M, OpenDoor, PARTIAL_OPEN_RAD, PUSH_RADIUS_FRACTION, door_angle, door_handle,
};
pub use goto::{
    BASE_HEADING_TOLERANCE_RAD, BASE_POSITION_TOLERANCE_M, BASE_SPEED_M_S, GOTO_BASE_TIMEOUT_TICKS, GOTO_HEAD,
    GOTO_SETTLE_TICKS, GOTO_TIMEOUT_SLACK, GoTo,
};
pub use grasp::{
    Approach, BOX_GRIP_ABOVE_CENTRE_MAX_M, BOX_GRIP_DEPTH_M, BOX_PREGRASP_HEIGHT_M, BoxGrasp, FRIDGE_LIFT_M,
    FRIDGE_PREGRASP_DISTANCE_M, FRIDGE_RETRACT_M, GRASP_TOLERANCE_M, Grasp, GraspCore, GraspPhase, LIFT_M,
    PREGRASP_DISTANCE_M, PREGRASP_LIFT_M, RETRACT_M, TARGET_FRESH_NS, TARGET_LOST_TICKS, TARGET_SMOOTHING,
};
pub use handover::{
    HANDOVER_BASELINE_TICKS, HANDOVER_HEIGHT_M, HANDOVER_PULL_N, HANDOVER_PULL_TICKS, HANDOVER_REACH_M,
    HANDOVER_SIDE_M, HANDOVER_WAIT_TICKS, HANDOVER_WITHDRAW_M, HandOverObject, HandOverPhase,
};
pub use look::{
    DEFAULT_PAN_RAD, DEFAULT_TILT_RAD, DWELL_TICKS, HEAD_TOLERANCE_RAD, HEAD_TURN_TIMEOUT_TICKS, LookAround,
    SWEEP_POINTS,
};
pub use pass::{
    PASS_GRIP_SIDE_M, PASS_HEIGHT_M, PASS_REACH_M, PASS_WAIT_SIDE_M, PASS_WITHDRAW_M, PassObject, PassPhase,
};
pub use place::{
    PLACE_ABOVE_M, PLACE_CLEARANCE_M, PLACE_LATERAL_OFFSET_M, PLACE_LOWER_TOLERANCE_M, PLACE_RETRACT_BACK_M,
    PLACE_RETRACT_UP_M, Place, PlacePhase,
};
pub use receive::{RECEIVE_WEIGHT_N, ReceiveObject, ReceivePhase};
pub use skill::{ACTION_NAMES, Skill};
pub use super_oac::SuperOac;
