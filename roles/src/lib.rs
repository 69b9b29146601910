//! # spoac-roles
//!
//! The processes of a SPOAC group, one module per role: [`ltm`] (serves the OAC
//! and scenario library), [`sim`] (the simulated kitchen in place of the robot),
//! [`executive`] (the CEA's 30 Hz loop and its I/O thread) and [`planner`] (the
//! PKS planner and plan execution monitor).
//!
//! This is the only crate besides `spoac-ipc-schema` that opens iceoryx2 ports:
//! the libraries it composes (`spoac-planner`, `spoac-memory`, `spoac-sim`,
//! `spoac-executive`, …) stay free of IPC, so they can be tested and benchmarked
//! in-process.

#![warn(missing_docs)]

pub mod executive;
pub mod ltm;
pub mod planner;
pub mod sim;
