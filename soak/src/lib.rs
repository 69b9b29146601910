//! The soak run (`spoac soak`): the whole process group left running through many
//! randomised make-drink tasks and injected faults, with proof that nothing
//! degrades.
//!
//! * [`driver`] — the loop that runs the supervised group through tasks and
//!   faults ([`driver::run`] → [`driver::Outcome`]; errors are [`driver::SoakError`]);
//! * [`plan`] — the fault plan (`--faults`): which faults when, from the seed;
//! * [`ledger`] — the OAC ledger: every instance started once and ended once;
//! * [`metrics`] — `/proc` and `/dev/shm` sampling, and the growth verdict;
//! * [`record`] — what a run records, and its per-window view;
//! * [`report`] — the invariants' verdicts, the Markdown report, SVG plots
//!   (drawn by `spoac_plot`), JSON;
//! * [`probe`] — a host-latency probe (a real-time thread per CPU) that tells the
//!   machine's stalls from the executive's.
//!
//! The command is `src/commands/soak.rs`; the world variants are
//! `spoac_sim::Variant` and the sim's reset service `spoac_roles::sim::SimControl`.
//!
//! ```
//! use spoac_soak::metrics::parse_stat;
//!
//! // State and CPU ticks of a `/proc/<pid>/stat` line; a malformed one says why.
//! assert_eq!(parse_stat("7 (spoac) S 1 1 1 0 -1 0 0 0 0 0 100 200").unwrap(), ('S', 300));
//! assert!(parse_stat("7 spoac S").unwrap_err().to_string().contains("no `)`"));
//! ```

#![warn(missing_docs)]

pub mod driver;
pub mod ledger;
pub mod metrics;
pub mod plan;
pub mod probe;
pub mod record;
pub mod report;
