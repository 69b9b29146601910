//! # spoac (library part)
//!
//! The `spoac` binary's reusable pieces that benchmarks and tests link against.
//! Today that is [`bench`]: the latency benchmarks behind `spoac bench` (transport,
//! request/response, the executive loop, the planner), their statistics, report and
//! plots. The criterion benchmarks in `benches/` use the same payloads and
//! baselines, so a figure printed by `cargo bench` and one printed by `spoac bench`
//! measure the same thing.
//!
//! ```
//! use spoac::bench::stats::Latency;
//!
//! let mut latency = Latency::new();
//! for ns in [800, 900, 1_000, 1_100, 50_000] {
//!     latency.record(ns);
//! }
//! let summary = latency.summary();
//! assert!(summary.p50 <= summary.p99 && summary.p99 <= summary.max);
//! ```

pub mod bench;
