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
//! | [`clock`] | `spoac run --clock virtual`, whole runs repeated: wall time, faster than real time, one digest | the same run on the wall clock |
//! | [`snapshot_paths`] | the loop writing its snapshot straight into shared memory: tick time, delivery, CPU | the loop writing a buffer the I/O thread copies, alternating |
//! | [`recording`] | the loop with a `spoac record` child; the recorder under full traffic | the same without a recorder, alternating / a first phase |
//!
//! [`report`] turns results into text, JSON and a Markdown report with SVG plots
//! (drawn by `spoac_plot`). [`payload`] holds the benchmark payload types;
//! [`machine`] the CPU pinning and machine description; [`process`] the child
//! processes (started with `spoac_group::Launch`); [`stats`] the HDR histograms.
//!
//! Busy-polling happens only here, only while a benchmark cell runs.
//!
//! ```
//! use spoac_bench::stats::Latency;
//! use spoac_bench::transport::{Mode, PathKind, parse_list};
//!
//! let modes = parse_list("--modes", "busy,event", Mode::parse)?;
//! assert_eq!(modes, [Mode::Busy, Mode::Event]);
//! assert!(PathKind::parse("zmq").unwrap_err().to_string().contains("\"zmq\""));
//! let mut latency = Latency::new();
//! latency.record(1_500);
//! assert_eq!(latency.summary().count, 1);
//! # Ok::<(), spoac_bench::ArgError>(())
//! ```

#![warn(missing_docs)]

pub mod clock;
pub mod executive_loop;
pub mod machine;
pub mod payload;
pub mod planner;
pub mod process;
pub mod recording;
pub mod report;
pub mod rpc;
pub mod snapshot_paths;
pub mod stats;

pub mod transport;

/// A command-line value of a benchmark that does not parse.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum ArgError {
    /// Not one of the names.
    #[error("unknown {what} {text:?}: expected {expected}")]
    Unknown {
        /// What was given (`mode`, `payload size`).
        what: &'static str,
        /// The text.
        text: String,
        /// What it may be.
        expected: &'static str,
    },
    /// A list option with no item.
    #[error("{option}: empty list")]
    EmptyList {
        /// The option (`--paths`).
        option: String,
    },
    /// An item of a list option.
    #[error("{option}: {source}")]
    InList {
        /// The option (`--paths`).
        option: String,
        /// Why the item does not parse.
        source: Box<ArgError>,
    },
}

/// A benchmark could not run. Cold path.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BenchError {
    /// A child process did not start, get ready or answer.
    #[error(transparent)]
    Child(#[from] spoac_group::ChildError),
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
