//! # spoac-roles
//!
//! The processes of a SPOAC group, one module per role, all of one shape
//! ([`Role`]: `Options → open(&Transport) → ready → serve(stop) → Summary`):
//!
//! * [`ltm`] — [`LtmRole`](ltm::LtmRole) serves the OAC and scenario library;
//! * [`sim`] — [`SimRole`](sim::SimRole), the simulated kitchen in place of the robot;
//! * [`executive`] — [`ExecutiveRole`](executive::ExecutiveRole), the CEA's 30 Hz
//!   loop (from `spoac-executive`) and the I/O thread that owns its ports;
//! * [`planner`] — [`PlannerRole`](planner::PlannerRole), the PKS planner and
//!   plan execution monitor around [`PlannerCore`](planner::PlannerCore).
//!
//! [`run`] runs one as this process's role: it installs the stop signals, opens
//! the node, prints the one ready line (`sim ready: group g1, …`) and serves until
//! SIGINT/SIGTERM.
//!
//! This is the only crate besides `spoac-ipc-schema` that opens iceoryx2 ports:
//! the libraries it composes (`spoac-planner`, `spoac-memory`, `spoac-sim`,
//! `spoac-executive`, …) stay free of IPC, so they can be tested and benchmarked
//! in-process.
//!
//! ```
//! use spoac_roles::Role;
//! use spoac_roles::sim::{SimOptions, SimRole, build_world};
//!
//! assert_eq!(SimRole::NAME, "sim");
//! // Options are checked without any IPC.
//! assert!(build_world(&SimOptions { layout: "breakfast".into(), ..SimOptions::default() }).is_err());
//! ```

#![warn(missing_docs)]

pub mod clock;
pub mod executive;
pub mod ltm;
pub mod planner;
pub mod role;
pub mod sim;

pub use role::{Role, RunError, run};

/// An error and its causes on one line (`a: b: c`), for logs and answers.
pub fn error_chain(error: &dyn std::error::Error) -> String {
    let mut text = error.to_string();
    let mut source = error.source();
    while let Some(cause) = source {
        text.push_str(": ");
        text.push_str(&cause.to_string());
        source = cause.source();
    }
    text
}
