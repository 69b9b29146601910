//! # spoac-sim
//!
//! The simulated ARMAR-III kitchen that stands in for the robot (DESIGN.md
//! section 7): rapier3d physics stepped at 30 Hz, the robot's sensors and motors,
//! the layouts and variants of the soak tests, injected faults, and the ground
//! truth every end-to-end check compares against.
//!
//! * [`World`] — the kitchen: `World::new(config)`, [`World::step`]`(&MotorCommand)`
//!   (one tick, 1/30 s), [`World::sense`]`(&mut SensorFrame)` (writes the tick's
//!   frame in place), [`World::inject`]`(Fault)`, and ground-truth queries
//!   ([`World::object_position`], [`World::object_on`], [`World::object_workspace`],
//!   [`World::object_on_top_of`], [`World::door_angle`], [`World::held_by`],
//!   [`World::truth`]).
//! * [`Layout`] — initial layouts: the presets `make-drink`, `holding-cup`,
//!   `stacked`, `combined` (thesis 5.4), and [`Layout::jittered`].
//! * [`Variant`] — randomised make-drink variants for soak tests (one or two cups,
//!   stacked or not, a cup in hand or not, where things stand), drawn from a seed
//!   and written as a spec (`cups=2,stacked,seed=7`) that [`Layout::from_spec`] reads.
//! * [`Fault`] / [`FaultSchedule`] — slips, objects moved by a person, hidden
//!   detections, a blocked door, bursts of detection noise and dropout, identity
//!   confusion, weak grips (one hand's grasps of one class slip); parsed from
//!   `spoac sim --faults` specs. [`World::reset`] rebuilds the kitchen in place
//!   and [`World::schedule`] adds faults relative to now (the sim's control service).
//! * [`GroundTruth`] — where everything really is, as the sim reports it.
//!
//! The crate makes no IPC calls: the `spoac sim` process that puts the world on
//! `robot/sensors` and `robot/commands` is a role of `spoac-roles`.
//!
//! The map it builds is [`spoac_perception::kitchen`], the one the robot's
//! perceptors know.
//!
//! ## Example
//!
//! ```
//! use spoac_ipc_schema::keys::{self, ids};
//! use spoac_ipc_schema::{BaseMode, MotorCommand, SensorFrame};
//! use spoac_sim::{Layout, Surface, World, WorldConfig, Workspace};
//!
//! let mut world = World::new(WorldConfig::with_layout(Layout::preset("make-drink")?))?;
//! assert_eq!(world.object_on("cup1"), Some(Surface::Stove));
//!
//! // Drive toward the stove for one second.
//! let mut command = MotorCommand::HOLD;
//! command.base.mode = BaseMode::GoTo;
//! command.base.target = Workspace::Stove.standing_pose();
//! for _ in 0..30 {
//!     world.step(&command);
//! }
//! let mut frame = SensorFrame::EMPTY;
//! world.sense(&mut frame);
//! assert!(frame.base.moving && frame.base.pose[0] > 0.3);
//!
//! // The executive's side: the chain turns the frame into STM facts.
//! let mut stm = spoac_memory::Stm::new(spoac_memory::DecayTable::default());
//! let mut chain = spoac_perception::PerceptionChain::thesis();
//! chain.start(&mut stm, 0)?;
//! chain.perceive(&frame, &mut stm, frame.time_ns)?;
//! assert_eq!(stm.bool(ids::RIGHT_HAND, keys::HAND_EMPTY), Some(true));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

#![warn(missing_docs)]

mod fault;
mod layout;
mod rng;
mod truth;
mod variant;
mod world;

pub use fault::{
    DEFAULT_BLOCKED_DOOR_ANGLE, Fault, FaultSchedule, FaultSpecError, FaultSpecErrorKind, MAX_WEAK_GRIPS,
    ScheduledFault,
};
pub use layout::{
    Layout, LayoutError, MAX_OBJECTS, ObjectSpec, PRESET_NAMES, Placement, Shape, applejuice, cup1, cup2,
};
pub use rng::SplitMix64;
pub use spoac_perception::kitchen::{self, Surface, Workspace};
pub use truth::{DOOR_CLOSED_RAD, DOOR_OPEN_RAD, FRIDGE_HANDLE_ID, GroundTruth, HandTruth, ObjectTruth, WorldFact};
pub use variant::{
    Cup, DoorStart, MAX_VARIANT_JITTER_M, RANDOM_JITTER_M, SECOND_CUP_OFFSET_M, SIDEBOARD_CUP_OFFSET_M, Variant,
    VariantSpecError, VariantSpecErrorKind, VariantTask,
};
pub use world::*;
