//! # spoac-executive
//!
//! The Central Executive Agent (CEA) of SPOAC and its hard 30 Hz loop, without
//! IPC: the `spoac executive` role (in `spoac-roles`) owns the iceoryx2 ports on
//! an I/O thread and feeds this crate through a [`handoff::Handoff`].
//!
//! * [`Cea`] — the executive itself: OAC queue ([`OacQueue`]), activity
//!   controllers ([`Controller`]), perception ([`Perception`]) into STM, skills
//!   from `spoac-skills`, configurations from long-term memory
//!   ([`ConfigSource`]). One [`Cea::tick`] is one period.
//! * [`runner`] — the loop thread: [`runner::build_cea`] for a scenario,
//!   [`runner::run_loop`] from absolute deadlines, [`runner::RunSummary`].
//! * [`handoff`] — bounded queues and buffer pools between the loop and the I/O thread.
//! * [`goal`] — the planner's goal as the I/O thread follows it on `plan/events`.
//! * [`planner_watch`] — whether the planner is still there, from its heartbeat on `plan/alive`.
//! * [`assume`] — facts the operator tells (`--assume inHand(cup1, rightHand)`).
//!
//! Nothing in a tick allocates, blocks or loops without a bound.
//!
//! ```
//! use spoac_executive::assume::parse_assumption;
//! use spoac_executive::runner::DEFAULT_PERIOD_NS;
//!
//! let told = parse_assumption("inHand(cup1, rightHand)")?;
//! assert_eq!((told.object.as_str(), told.key.as_str()), ("cup1", "inHand"));
//! assert_eq!(parse_assumption("inHand(cup1,)").unwrap_err().column, 13);
//! assert_eq!(DEFAULT_PERIOD_NS, spoac_ipc_schema::keys::TICK_NS);
//! # Ok::<(), spoac_executive::assume::AssumptionError>(())
//! ```

#![warn(missing_docs)]

pub mod assume;
mod cea;
mod config;
pub mod controllers;
mod fixed;
pub mod goal;
pub mod handoff;
pub mod planner_watch;
mod queue;
pub mod rt;
pub mod runner;
pub mod stats;

pub use cea::{
    Cea, CeaCounters, ConfigSource, EXECUTIVE_INSTANCE_BASE, LTM_TIMEOUT_TICKS, MAX_EVENTS_PER_TICK, MAX_YIELD_DEPTH,
    Perception, SENSOR_TIMEOUT_TICKS, TickInput, TooManyControllers,
};
pub use config::{LOCAL_LTM_PENDING, LocalLtm, fill_request, fill_request_from_snapshot};
pub use controllers::{Controller, Instructions, Placement, Verdict, View};
pub use fixed::FixedVec;
pub use queue::{OacQueue, QueueFull};
