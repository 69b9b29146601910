//! # spoac-perception
//!
//! The robot side of SPOAC's perception (thesis 3.2.3, 4.3, 5.1): the chain of
//! perception handlers that runs in the executive each tick on the newest
//! [`SensorFrame`](spoac_ipc_schema::SensorFrame) and fills STM with the keys of
//! `docs/stm-keys.md`, and the kitchen map the robot knows.
//!
//! * [`PerceptionChain`] of [`PerceptionHandler`]s: [`SelfPerceptor`],
//!   [`LocationPerceptor`], [`IVTPerceptor`], [`RelativePositionPerceptor`],
//!   [`PlannerExport`] (the thesis's), and [`DoorPerceptor`] (a looked-at
//!   door's state, for the sensing OAC `check-door`). Built from a scenario's handler names
//!   ([`PerceptionChain::from_names`], `Name:off`, `Name:every=N`); allocation-free
//!   per tick (proved in the sim crate's `tests/handlers_alloc.rs`, which feeds it
//!   simulated frames).
//! * [`kitchen`] — the map (below), shared by the perceptors and the simulator.
//!
//! Perception only senses: it writes STM and never commands the robot.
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
//! use spoac_ipc_schema::keys::{self, ids};
//! use spoac_ipc_schema::SensorFrame;
//! use spoac_memory::{DecayTable, Stm};
//! use spoac_perception::PerceptionChain;
//!
//! let mut stm = Stm::new(DecayTable::default());
//! let mut chain = PerceptionChain::thesis();
//! chain.start(&mut stm, 0)?;
//! chain.perceive(&SensorFrame::EMPTY, &mut stm, 0)?;
//! assert_eq!(stm.bool(ids::RIGHT_HAND, keys::HAND_EMPTY), Some(true));
//! assert_eq!(stm.bool(ids::STOVE, keys::IS_LOCATION), Some(true));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

#![warn(missing_docs)]

mod handlers;
pub mod kitchen;

pub use handlers::{
    ChainError, DoorPerceptor, ExportSink, HANDLER_NAMES, HandlerError, IVTPerceptor, LocationPerceptor, MAX_HANDLERS,
    MIN_CONFIDENCE, PLAN_NETWORK_ALIAS, PerceptionChain, PerceptionHandler, PlannerExport, RelativePositionPerceptor,
    STACK_TOLERANCE_M, SelfPerceptor,
};
pub use kitchen::{Surface, Workspace};
