//! The soak run (`spoac soak`): the whole process group left running through many
//! randomised make-drink tasks and injected faults, with proof that nothing
//! degrades. This module holds the parts that are not the driver loop:
//!
//! * [`plan`] — the fault plan (`--faults`): which faults when, from the seed;
//! * [`ledger`] — the OAC ledger: every instance started once and ended once;
//! * [`metrics`] — `/proc` and `/dev/shm` sampling, and the growth verdict;
//! * [`record`] — what a run records, and its per-window view;
//! * [`report`] — the invariants' verdicts, the Markdown report, SVG plots, JSON;
//! * [`probe`] — a host-latency probe (a real-time thread per CPU) that tells the
//!   machine's stalls from the executive's.
//!
//! * [`driver`] — the loop that runs the group through tasks and faults.
//!
//! The command is `commands/soak.rs`; the world variants and the sim's reset
//! service are in `spoac_perception` (`Variant`, `service::SimControl`).

pub mod driver;
pub mod ledger;
pub mod metrics;
pub mod plan;
pub mod probe;
pub mod record;
pub mod report;
