//! # spoac-executive
//!
//! The Central Executive Agent (CEA) of SPOAC and its hard 30 Hz loop.
//!
//! * [`Cea`] — the executive itself, without IPC: OAC queue ([`OacQueue`]),
//!   activity controllers ([`Controller`]), perception ([`Perception`]) into STM,
//!   skills from `spoac-skills`, configurations from long-term memory
//!   ([`ConfigSource`]). One [`Cea::tick`] is one period.
//!
//! Nothing in a tick allocates, blocks or loops without a bound.

#![warn(missing_docs)]

pub mod assume;
mod cea;
mod config;
pub mod controllers;
mod fixed;
pub mod handoff;
mod queue;
pub mod rt;
pub mod stats;

pub use cea::{
    Cea, CeaCounters, ConfigSource, EXECUTIVE_INSTANCE_BASE, LTM_TIMEOUT_TICKS, MAX_EVENTS_PER_TICK, MAX_YIELD_DEPTH,
    Perception, SENSOR_TIMEOUT_TICKS, TickInput, TooManyControllers,
};
pub use config::{LOCAL_LTM_PENDING, LocalLtm, fill_request, fill_request_from_snapshot};
pub use controllers::{Controller, Instructions, Placement, Verdict, View};
pub use fixed::FixedVec;
pub use queue::{OacQueue, QueueFull};
