//! # spoac-perception
//!
//! The robot side of SPOAC's perception (thesis 3.2.3, 4.3, 5.1) and the simulated
//! ARMAR-III kitchen that stands in for the robot (DESIGN.md section 7).
//!
//! * [`World`] — the kitchen in rapier3d, stepped at 30 Hz: `World::new(config)`,
//!   [`World::step`]`(&MotorCommand)` (one tick, 1/30 s), [`World::sense`]`(&mut
//!   SensorFrame)` (writes the tick's frame in place), [`World::inject`]`(Fault)`,
//!   and ground-truth queries for tests and goal checks ([`World::object_position`],
//!   [`World::object_on`], [`World::object_workspace`], [`World::object_on_top_of`],
//!   [`World::door_angle`], [`World::held_by`], [`World::truth`]).
//! * [`Layout`] — initial layouts: the presets `make-drink`, `holding-cup`,
//!   `stacked`, `combined` (thesis 5.4), and [`Layout::jittered`].
//! * [`Variant`] — randomised make-drink variants for soak tests (one or two cups,
//!   stacked or not, a cup in hand or not, where things stand), drawn from a seed
//!   and written as a spec (`cups=2,stacked,seed=7`) that [`Layout::from_spec`] reads.
//! * [`Fault`] / [`FaultSchedule`] — slips, objects moved by a person, hidden
//!   detections, a blocked door, bursts of detection noise and dropout; parsed from
//!   `spoac sim --faults` specs. [`World::reset`] rebuilds the kitchen in place
//!   and [`World::schedule`] adds faults relative to now (the sim's control service).
//! * [`kitchen`] — the map (below), shared by the world and the perceptors.
//! * [`PerceptionChain`] of [`PerceptionHandler`]s — runs in the executive each
//!   tick on the newest frame and fills STM with the keys of `docs/stm-keys.md`:
//!   [`SelfPerceptor`], [`LocationPerceptor`], [`IVTPerceptor`],
//!   [`RelativePositionPerceptor`], [`PlannerExport`]. Built from a scenario's
//!   handler names ([`PerceptionChain::from_names`], `Name:off`, `Name:every=N`);
//!   allocation-free per tick (proved in `tests/handlers_alloc.rs`).
//! * [`service`] — the `spoac sim` process: the world on `robot/sensors` and
//!   `robot/commands`, ground truth as JSON on stdout.
//!
//! ## The kitchen map
//!
//! x right, y forward (from the operator toward the counters), z up; metres,
//! radians, headings counter-clockwise from +x.
//!
//! | workspace | surface | standing pose (x, y, heading) |
//! |---|---|---|
//! | `Sideboard` | counter x −0.6..0.6, y 1.7..2.3, top 0.90; place point (0, 1.85) | (0, 1.3, π/2) |
//! | `Stove` | counter x 1.5..2.5, y 1.7..2.3, top 0.90; place point (2, 1.85) | (2, 1.3, π/2) |
//! | `Fridge` | cabinet x 3.7..4.3, y 2.0..2.6, 1.8 high; shelf top 1.00, shelf point (3.95, 2.08) | (3.7, 1.3, π/2) |
//! | `DeliverNode` | none; the operator stands at (2, −1) | (2, −0.4, −π/2) |
//!
//! The fridge door is hinged on the cabinet's right front edge at (4.3, 1.975),
//! 0.6 m wide, and opens toward the right and the robot (0 = closed, up to 1.65
//! rad). A wall at x = 4.45 keeps the robot from stepping right, so the right arm
//! only pulls the door to 0.65 rad; the left hand pushes it fully open. The
//! handle is 0.55 m from the hinge at height 1.05.
//!
//! ## Example
//!
//! ```
//! use spoac_ipc_schema::{ArmMode, BaseMode, MotorCommand, SensorFrame};
//! use spoac_perception::{Layout, Surface, World, WorldConfig, Workspace};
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
//! assert_eq!(stm.bool("rightHand", "handEmpty"), Some(true));
//! assert_eq!(stm.bool("Stove", "isLocation"), Some(true));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

#![warn(missing_docs)]

mod fault;
mod handlers;
pub mod kitchen;
mod layout;
mod rng;
pub mod service;
mod truth;
mod variant;
mod world;

pub use fault::{DEFAULT_BLOCKED_DOOR_ANGLE, Fault, FaultSchedule, FaultSpecError, FaultSpecErrorKind, ScheduledFault};
pub use handlers::{
    ChainError, ExportSink, HANDLER_NAMES, HandlerError, IVTPerceptor, LocationPerceptor, MAX_HANDLERS, MIN_CONFIDENCE,
    PLAN_NETWORK_ALIAS, PerceptionChain, PerceptionHandler, PlannerExport, RelativePositionPerceptor,
    STACK_TOLERANCE_M, SelfPerceptor,
};
pub use kitchen::{Surface, Workspace};
pub use layout::{
    Layout, LayoutError, MAX_OBJECTS, ObjectSpec, PRESET_NAMES, Placement, Shape, applejuice, cup1, cup2,
};
pub use rng::SplitMix64;
pub use truth::{GroundTruth, HandTruth, ObjectTruth};
pub use variant::{
    Cup, MAX_VARIANT_JITTER_M, RANDOM_JITTER_M, SECOND_CUP_OFFSET_M, SIDEBOARD_CUP_OFFSET_M, Variant, VariantSpecError,
    VariantSpecErrorKind, VariantTask,
};
pub use world::*;
