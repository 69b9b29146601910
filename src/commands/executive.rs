//! `spoac executive`: the Central Executive Agent role ([`spoac_roles::executive`]).
//! Prints `executive ready: …` once its I/O thread serves, and the final
//! statistics (a line, or one JSON object with `--json`) when it stops.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use spoac_roles::executive::{DEFAULT_PERIOD_NS, ExecutiveOptions, ExecutiveRole};

/// Arguments of `spoac executive`.
#[derive(Debug, clap::Args)]
pub struct ExecutiveArgs {
    #[command(flatten)]
    group: super::GroupArg,
    #[command(flatten)]
    clock: super::ClockArg,
    /// Scenario to run.
    #[arg(long, default_value = "make-drink")]
    scenario: String,
    /// Read the scenario from this library directory instead of asking `spoac ltm`.
    #[arg(long)]
    library: Option<PathBuf>,
    /// Loop rate in Hz.
    #[arg(long, default_value_t = 30.0)]
    rate_hz: f64,
    /// Do not ask for SCHED_FIFO and locked memory.
    #[arg(long)]
    no_realtime: bool,
    /// Stop after this many ticks (benchmarks).
    #[arg(long)]
    ticks: Option<u64>,
    /// Seconds to wait for `spoac ltm` at start.
    #[arg(long, default_value_t = 10.0)]
    ltm_timeout_s: f64,
    /// Print the final statistics as one JSON object on stdout.
    #[arg(long)]
    json: bool,
    /// Do not fetch a commanded OAC's configuration ahead in the I/O thread (the
    /// loop then asks long-term memory itself; the OAC starts a tick later).
    #[arg(long)]
    no_prefetch: bool,
    /// A fact told at start-up, e.g. `inHand(cup1, rightHand)` or `!handEmpty(rightHand)` (repeatable).
    #[arg(long = "assume", value_name = "FACT")]
    assume: Vec<String>,
    /// Test only, the allocation audit's positive control: the loop allocates
    /// and frees one box at this tick.
    #[arg(long, hide = true, value_name = "TICK")]
    test_allocate_at_tick: Option<u64>,
    /// Benchmark baseline: the loop writes the snapshot into a buffer that the
    /// I/O thread copies into shared memory (by default it writes into a
    /// loaned shared-memory sample directly).
    #[arg(long, hide = true)]
    snapshot_copy: bool,
}

/// Runs `spoac executive`.
pub fn run(args: ExecutiveArgs) -> anyhow::Result<ExitCode> {
    anyhow::ensure!(
        args.rate_hz > 0.0 && args.rate_hz <= 1000.0,
        "--rate-hz must be in (0, 1000], got {}",
        args.rate_hz
    );
    let assumptions = args
        .assume
        .iter()
        .map(|text| spoac_executive::assume::parse_assumption(text))
        .collect::<Result<Vec<_>, _>>()?;
    let options = ExecutiveOptions {
        scenario: args.scenario,
        library: args.library,
        period_ns: if (args.rate_hz - 30.0).abs() < f64::EPSILON {
            DEFAULT_PERIOD_NS
        } else {
            (1e9 / args.rate_hz) as u64
        },
        realtime: !args.no_realtime,
        max_ticks: args.ticks,
        ltm_timeout: Duration::from_secs_f64(args.ltm_timeout_s),
        prefetch_config: !args.no_prefetch,
        assumptions,
        clock: args.clock.clock,
        allocate_at_tick: args.test_allocate_at_tick,
        snapshot_copy: args.snapshot_copy,
    };
    let summary = spoac_roles::run::<ExecutiveRole>(&args.group.group, options)?;
    if args.json {
        println!("{}", summary.to_json());
    } else {
        println!("{summary}");
    }
    Ok(ExitCode::SUCCESS)
}
