//! Latency benchmarks across real processes, behind `spoac bench`.
//!
//! Every benchmark measures SPOAC beside a baseline in the same run and reports
//! HDR-histogram percentiles (p50, p90, p99, p99.9, max) and their ratio to the
//! baseline, never a mean alone:
//!
//! | module | measures | baseline |
//! |---|---|---|
//! | [`transport`] | one-way latency, 64 B … full `StmSnapshot`, busy and event-driven | Unix socket + postcard; crossbeam between threads |
//! | [`rpc`] | getActionConfig (`spoac ltm`) and PlannerInfo (`spoac planner`) round trips | Unix-socket request/response, same payloads |
//! | [`executive_loop`] | the executive's tick time and wake-up lateness with the make-drink group running | a bare thread sleeping to the same deadlines |
//! | [`planner`] | the make-drink tasks and IPC instances, repeated | satisficing search; Fast Downward (opt-in) |
//!
//! [`report`] turns results into text, JSON and a Markdown report with SVG plots
//! ([`svg`]). [`payload`] holds the benchmark payload types; [`machine`] the CPU
//! pinning and machine description; [`process`] the child-process handling.
//!
//! Busy-polling happens only here, only while a benchmark cell runs.

pub mod executive_loop;
pub mod machine;
pub mod payload;
pub mod planner;
pub mod process;
pub mod report;
pub mod rpc;
pub mod stats;

pub mod transport;

/// A benchmark could not run. Cold path.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BenchError {
    /// Opening the iceoryx2 transport failed.
    #[error(transparent)]
    Transport(#[from] spoac_ipc_schema::TransportError),
    /// An I/O operation failed.
    #[error("{what}: {source}")]
    Io {
        /// What was being done.
        what: String,
        /// The error.
        source: std::io::Error,
    },
    /// A step failed (a peer, a port, a protocol check).
    #[error("{what}: {message}")]
    Failed {
        /// What failed.
        what: String,
        /// Why.
        message: String,
    },
}
