//! `spoac bench`: latency benchmarks across real processes (the work is done in
//! [`spoac_bench`]; this file parses arguments and prints).
//!
//! * `spoac bench transport` — one-way latency through SPOAC's iceoryx2 services
//!   between two processes, 64 B … full `StmSnapshot`, busy-polling and
//!   event-driven, against a Unix socket with postcard and crossbeam;
//! * `spoac bench rpc` — getActionConfig and PlannerInfo round trips to real
//!   `spoac ltm` / `spoac planner` processes against a Unix-socket server;
//! * `spoac bench loop` — the executive's 30 Hz tick time and wake-up lateness
//!   with the make-drink group running, idle or `--load N`, beside a bare timer
//!   thread with the same deadlines;
//!   (`--record`: alternating phases without and with a `spoac record` child,
//!   and the p99 ratio recorded ÷ unrecorded);
//! * `spoac bench planner` — the make-drink tasks and IPC instances, repeated;
//! * `spoac bench record --duration D` — a recorder under every topic's real
//!   traffic (a full snapshot at 30 Hz): received, lost, bytes per minute, and the
//!   publisher's send time with and without it;
//! * `spoac bench all --out DIR` — everything, one report.
//!
//! Every benchmark prints p50/p90/p99/p99.9/max and ratios against its baseline;
//! `--format json` prints every figure, `--out DIR` writes `report.md`,
//! `report.json` and SVG plots.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context as _;
use spoac_bench::clock::{self, ClockBenchConfig};
use spoac_bench::executive_loop::{self, LoopConfig};
use spoac_bench::machine::Machine;
use spoac_bench::planner::{self, FdConfig, PlannerConfig};
use spoac_bench::recording::load::{self, RecordLoadConfig};
use spoac_bench::recording::loop_phases::{self, RecordedLoopConfig};
use spoac_bench::report::{self, Report, Section};
use spoac_bench::rpc;
use spoac_bench::snapshot_paths;
use spoac_bench::stats::micros;
use spoac_bench::transport::{self, Mode, PathKind, PeerSpec, Size, TransportConfig, parse_list, run_peer};

/// Arguments of `spoac bench`.
#[derive(Debug, clap::Args)]
pub struct BenchArgs {
    /// What to measure.
    #[command(subcommand)]
    pub what: BenchWhat,
}

/// The benchmarks.
#[derive(Debug, clap::Subcommand)]
pub enum BenchWhat {
    /// One-way latency through iceoryx2 between two processes vs a Unix socket and crossbeam.
    Transport(WithOutput<TransportArgs>),
    /// getActionConfig (spoac ltm) and PlannerInfo (spoac planner) round trips vs a Unix socket.
    Rpc(WithOutput<RpcArgs>),
    /// The executive's 30 Hz loop with the make-drink group running, idle or under CPU load.
    Loop(WithOutput<LoopArgs>),
    /// The make-drink tasks and IPC instances, repeated for percentiles.
    Planner(WithOutput<PlannerArgs>),
    /// A recorder (`spoac record`) under every topic's real traffic, a full snapshot at 30 Hz.
    Record(WithOutput<RecordArgs>),
    /// `spoac run` on virtual time, repeated, beside the same run on the wall clock.
    Clock(WithOutput<ClockArgs>),
    /// Everything above but `clock`; one report.
    All(AllArgs),
    /// The snapshot across `spoac link` between two network namespaces vs shared
    /// memory and plain TCP (root; runs `spoac-link bench`, see `spoac bench link --help`).
    Link(super::link::LinkArgs),
    /// A sender peer of `spoac bench transport` (internal).
    #[command(hide = true)]
    Peer(PeerArgs),
    /// A Unix-socket server of `spoac bench rpc` (internal).
    #[command(hide = true)]
    RpcServer(RpcServerArgs),
}

/// `--format` and `--out` of every benchmark.
#[derive(Debug, Clone, clap::Args)]
pub struct OutputArgs {
    /// Output on stdout: text or json (every figure and ratio).
    #[arg(long, value_enum, default_value_t)]
    pub format: super::Format,
    /// Also write report.md, report.json and SVG plots into this directory.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Arguments of `spoac bench transport`.
#[derive(Debug, Clone, clap::Args)]
pub struct TransportArgs {
    /// Paths to measure (comma-separated): iceoryx2, iceoryx2-raw, uds, crossbeam.
    #[arg(long, default_value = "iceoryx2,iceoryx2-raw,uds,crossbeam")]
    pub paths: String,
    /// Receiver modes (comma-separated): busy, event.
    #[arg(long, default_value = "busy,event")]
    pub modes: String,
    /// Payload sizes (comma-separated): 64, 1KiB, 16KiB, 64KiB, snapshot, empty-snapshot
    /// (the snapshot type with only its header written).
    #[arg(long, default_value = "64,1KiB,16KiB,64KiB,snapshot,empty-snapshot")]
    pub sizes: String,
    /// Samples per busy-polling cell.
    #[arg(long, default_value_t = 20_000)]
    pub samples: usize,
    /// Samples per event-driven cell.
    #[arg(long, default_value_t = 5_000)]
    pub event_samples: usize,
    /// Messages sent before the samples (not recorded).
    #[arg(long, default_value_t = 1_000)]
    pub warmup: usize,
    /// Sender pause before each event-driven send, µs (so that the receiver sleeps).
    #[arg(long, default_value_t = 200)]
    pub event_gap_us: u64,
    /// Sender pause (spinning) before each busy-polled send, µs (so that the
    /// receiver is back in its receive loop).
    #[arg(long, default_value_t = 20)]
    pub busy_gap_us: u64,
    /// Receiver and sender under SCHED_FIFO (a spinning real-time receiver takes
    /// its CPU from every other process: use on a machine of your own).
    #[arg(long)]
    pub realtime: bool,
}

/// Arguments of `spoac bench rpc`.
#[derive(Debug, Clone, clap::Args)]
pub struct RpcArgs {
    /// Recorded round trips per path.
    #[arg(long, default_value_t = 20_000)]
    pub requests: usize,
    /// Recorded PlannerInfo round trips (each waits for the planner's wake-up, ~12 ms).
    #[arg(long, default_value_t = 500)]
    pub planner_requests: usize,
    /// Round trips before them (not recorded).
    #[arg(long, default_value_t = 1_000)]
    pub rpc_warmup: usize,
    /// LTM library served by both LTM servers (default: the shipped library).
    #[arg(long)]
    pub library: Option<PathBuf>,
}

/// Arguments of `spoac bench loop`.
#[derive(Debug, Clone, clap::Args)]
pub struct LoopArgs {
    /// Ticks to run (10 000 ticks = 5.6 minutes at 30 Hz).
    #[arg(long, default_value_t = 10_000)]
    pub ticks: u64,
    /// CPU-burning processes to run beside the group (0 = idle machine).
    #[arg(long, default_value_t = 0)]
    pub load: u32,
    /// Leave the planner out (by default it works on the make-drink goal).
    #[arg(long)]
    pub no_plan: bool,
    /// The planner works on make-drink (the default; kept for old command lines).
    #[arg(long, hide = true)]
    pub plan: bool,
    /// Alternate phases without and with a `spoac record` child on the group
    /// (each phase --ticks ticks) and report the p99 ratio recorded ÷ unrecorded.
    #[arg(long)]
    pub record: bool,
    /// Alternate phases in which the snapshot is copied by the I/O thread (the
    /// baseline) and written in place by the loop (each phase --ticks ticks),
    /// and report the ratios in place ÷ copy.
    #[arg(long, conflicts_with = "record")]
    pub snapshot_paths: bool,
    /// Pairs of phases (unrecorded, recorded) for --record, (copy, in place) for --snapshot-paths.
    #[arg(long, default_value_t = 2)]
    pub rounds: usize,
}

/// Arguments of `spoac bench record`.
#[derive(Debug, Clone, clap::Args)]
pub struct RecordArgs {
    /// The recorded phase (`60s`, `10m`).
    #[arg(long, default_value = "60s", value_parser = super::soak::parse_duration)]
    pub duration: std::time::Duration,
    /// The phase before it without a recorder (the publisher's baseline).
    #[arg(long, default_value = "10s", value_parser = super::soak::parse_duration)]
    pub baseline: std::time::Duration,
    /// Keep the recording here (default: a temporary file, removed).
    #[arg(long)]
    pub keep: Option<PathBuf>,
}

/// Arguments of `spoac bench clock`.
#[derive(Debug, Clone, clap::Args)]
pub struct ClockArgs {
    /// Runs on virtual time.
    #[arg(long, default_value_t = 5)]
    pub runs: usize,
    /// Runs on the wall clock, the baseline (each takes the task's robot time).
    #[arg(long, default_value_t = 1)]
    pub wall_runs: usize,
    /// Arguments of `spoac run` for every run, after `--` (default: make-drink, seed 1).
    #[arg(last = true)]
    pub run_args: Vec<String>,
}

/// Arguments of `spoac bench planner`.
#[derive(Debug, Clone, clap::Args)]
pub struct PlannerArgs {
    /// Runs per make-drink task and mode.
    #[arg(long, default_value_t = 200)]
    pub runs: usize,
    /// Runs per IPC instance.
    #[arg(long, default_value_t = 20)]
    pub ipc_runs: usize,
    /// Folder with domain.pks and the make-drink tasks.
    #[arg(long)]
    pub fixtures: Option<PathBuf>,
    /// The IPC set (default: shared/benchmarks/pddl beside the repository).
    #[arg(long)]
    pub ipc_dir: Option<PathBuf>,
    /// Also run scripts/planner-vs-fd.py (Fast Downward; needs a venv and a release build).
    #[arg(long)]
    pub fd: bool,
    /// Seconds per instance for --fd.
    #[arg(long, default_value_t = 10.0)]
    pub fd_time_limit_s: f64,
    /// Domains for --fd (comma-separated folder names; empty = all).
    #[arg(long, default_value = "")]
    pub fd_domains: String,
}

/// A benchmark's arguments with `--format` and `--out`.
#[derive(Debug, clap::Args)]
pub struct WithOutput<T: clap::Args> {
    #[command(flatten)]
    args: T,
    #[command(flatten)]
    output: OutputArgs,
}

/// Arguments of `spoac bench all`.
#[derive(Debug, clap::Args)]
pub struct AllArgs {
    #[command(flatten)]
    transport: TransportArgs,
    #[command(flatten)]
    rpc: RpcArgs,
    /// Ticks of each loop phase (idle, then under load).
    #[arg(long, default_value_t = 1_800)]
    loop_ticks: u64,
    /// CPU-burning processes in the loaded loop phase.
    #[arg(long, default_value_t = 2)]
    load: u32,
    #[command(flatten)]
    planner: PlannerArgs,
    #[command(flatten)]
    output: OutputArgs,
}

/// Arguments of the hidden `spoac bench peer`.
#[derive(Debug, clap::Args)]
pub struct PeerArgs {
    #[arg(long)]
    path: String,
    #[arg(long)]
    mode: String,
    #[arg(long)]
    size: String,
    #[arg(long)]
    group: String,
    #[arg(long, default_value = "-")]
    socket: String,
    #[arg(long)]
    count: u64,
    #[arg(long, default_value_t = 0)]
    gap_ns: u64,
    #[arg(long, default_value_t = false, action = clap::ArgAction::Set)]
    realtime: bool,
}

/// Arguments of the hidden `spoac bench rpc-server`.
#[derive(Debug, clap::Args)]
pub struct RpcServerArgs {
    #[arg(long)]
    serve: String,
    #[arg(long)]
    socket: PathBuf,
    #[arg(long)]
    library: PathBuf,
}

/// Runs `spoac bench`.
pub fn run(args: BenchArgs) -> anyhow::Result<ExitCode> {
    match args.what {
        BenchWhat::Transport(command) => {
            let machine = Machine::describe();
            let sections = vec![transport_section(&command.args, &command.output)?];
            emit(machine, sections, &command.output)
        }
        BenchWhat::Rpc(command) => {
            let machine = Machine::describe();
            let sections = vec![rpc_section(&command.args)?];
            emit(machine, sections, &command.output)
        }
        BenchWhat::Loop(command) if command.args.record => {
            let machine = Machine::describe();
            let args = &command.args;
            let config =
                RecordedLoopConfig { base: alternating_base(args)?, rounds: args.rounds, dir: std::env::temp_dir() };
            let quiet = command.output.format == super::Format::Json;
            let run = loop_phases::run(&config, |index, phase| {
                if !quiet {
                    eprintln!("spoac bench loop --record: phase {index}, {}, {} ticks", phase.as_str(), args.ticks);
                }
            })?;
            emit(machine, vec![loop_phases::section(&run)], &command.output)
        }
        BenchWhat::Loop(command) if command.args.snapshot_paths => {
            let machine = Machine::describe();
            let args = &command.args;
            let base = alternating_base(args)?;
            let quiet = command.output.format == super::Format::Json;
            let run = snapshot_paths::run(&base, args.rounds, |index, path| {
                if !quiet {
                    eprintln!(
                        "spoac bench loop --snapshot-paths: phase {index}, {}, {} ticks",
                        path.as_str(),
                        args.ticks
                    );
                }
            })?;
            emit(machine, vec![snapshot_paths::section(&run)], &command.output)
        }
        BenchWhat::Loop(command) => {
            let machine = Machine::describe();
            let phase = loop_phase(command.args.ticks, command.args.load, !command.args.no_plan)?;
            emit(machine, vec![report::loop_section(&[phase])], &command.output)
        }
        BenchWhat::Planner(command) => {
            let machine = Machine::describe();
            let sections = vec![planner_section(&command.args)?];
            emit(machine, sections, &command.output)
        }
        BenchWhat::Record(command) => {
            let machine = Machine::describe();
            let args = &command.args;
            anyhow::ensure!(!args.duration.is_zero(), "--duration must be more than 0");
            let output = args.keep.clone().unwrap_or_else(|| {
                std::env::temp_dir().join(format!("spoac-bench-record-{}.mcap", std::process::id()))
            });
            let config = RecordLoadConfig {
                exe: std::env::current_exe()?,
                duration: args.duration,
                baseline: args.baseline,
                output: output.clone(),
            };
            let results = load::run(&config);
            if args.keep.is_none() {
                let _ = std::fs::remove_file(&output);
            }
            emit(machine, vec![load::section(&results?)], &command.output)
        }
        BenchWhat::Clock(command) => {
            let machine = Machine::describe();
            let args = &command.args;
            anyhow::ensure!(args.runs > 0 && args.wall_runs > 0, "--runs and --wall-runs must be at least 1");
            let run_args =
                if args.run_args.is_empty() { vec!["--seed".into(), "1".into()] } else { args.run_args.clone() };
            let config = ClockBenchConfig {
                exe: std::env::current_exe()?,
                runs: args.runs,
                wall_runs: args.wall_runs,
                run_args,
            };
            let quiet = command.output.format == super::Format::Json;
            let results = clock::run(&config, |clock, index| {
                if !quiet {
                    eprintln!("spoac bench clock: run {} on the {clock} clock", index + 1);
                }
            })?;
            emit(machine, vec![clock::section(&results)], &command.output)
        }
        BenchWhat::Link(args) => super::link::run_with(&["bench"], args),
        BenchWhat::All(args) => {
            let machine = Machine::describe();
            let progress = |what: &str| {
                if args.output.format != super::Format::Json {
                    eprintln!("spoac bench all: {what}");
                }
            };
            progress("transport");
            let transport = transport_section(&args.transport, &args.output)?;
            progress("rpc");
            let rpc = rpc_section(&args.rpc)?;
            progress(&format!("loop, idle, {} ticks", args.loop_ticks));
            let idle = loop_phase(args.loop_ticks, 0, true)?;
            progress(&format!("loop, {} CPU burners, {} ticks", args.load, args.loop_ticks));
            let loaded = loop_phase(args.loop_ticks, args.load, true)?;
            progress("planner");
            let planner = planner_section(&args.planner)?;
            emit(machine, vec![transport, rpc, report::loop_section(&[idle, loaded]), planner], &args.output)
        }
        BenchWhat::Peer(args) => {
            let spec = PeerSpec {
                path: PathKind::parse(&args.path).map_err(anyhow::Error::msg)?,
                mode: Mode::parse(&args.mode).map_err(anyhow::Error::msg)?,
                size: Size::parse(&args.size).map_err(anyhow::Error::msg)?,
                group: args.group,
                socket: args.socket,
                count: args.count,
                gap_ns: args.gap_ns,
                realtime: args.realtime,
            };
            run_peer(&spec)?;
            Ok(ExitCode::SUCCESS)
        }
        BenchWhat::RpcServer(args) => {
            let serve = rpc::Serve::parse(&args.serve).map_err(anyhow::Error::msg)?;
            rpc::run_rpc_server(serve, &args.socket, &args.library)?;
            Ok(ExitCode::SUCCESS)
        }
    }
}

fn transport_section(args: &TransportArgs, output: &OutputArgs) -> anyhow::Result<Section> {
    let mut config = TransportConfig::new(std::env::current_exe()?);
    config.paths = parse_list("--paths", &args.paths, PathKind::parse).map_err(anyhow::Error::msg)?;
    config.modes = parse_list("--modes", &args.modes, Mode::parse).map_err(anyhow::Error::msg)?;
    config.sizes = parse_list("--sizes", &args.sizes, Size::parse).map_err(anyhow::Error::msg)?;
    anyhow::ensure!(args.samples > 0, "--samples must be at least 1");
    anyhow::ensure!(args.event_samples > 0, "--event-samples must be at least 1");
    config.busy_samples = args.samples;
    config.event_samples = args.event_samples;
    config.warmup = args.warmup;
    config.event_gap_us = args.event_gap_us;
    config.busy_gap_us = args.busy_gap_us;
    config.realtime = args.realtime;
    let quiet = output.format == super::Format::Json;
    let results = transport::run(&config, |cell| {
        if !quiet {
            let s = cell.latency.summary();
            eprintln!(
                "  measured {:<9} {:<13} {:<6} p50 {} µs  p99.9 {} µs",
                cell.size.label(),
                cell.path.as_str(),
                cell.mode.as_str(),
                micros(s.p50),
                micros(s.p999)
            );
        }
    })?;
    Ok(report::transport_section(&results))
}

fn rpc_section(args: &RpcArgs) -> anyhow::Result<Section> {
    anyhow::ensure!(args.requests > 0, "--requests must be at least 1");
    anyhow::ensure!(args.planner_requests > 0, "--planner-requests must be at least 1");
    let config = rpc::RpcConfig {
        exe: std::env::current_exe()?,
        library: args.library.clone().unwrap_or_else(spoac_memory::default_library_dir),
        requests: args.requests,
        planner_requests: args.planner_requests,
        warmup: args.rpc_warmup,
    };
    let services = rpc::run(&config)?;
    let waits = rpc::timed_waits()?;
    Ok(report::rpc_section(&services, &waits, config.requests, config.warmup))
}

/// The loop of every phase of an alternating `spoac bench loop` run (`--record`,
/// `--snapshot-paths`), after checking `--ticks` and `--rounds`.
fn alternating_base(args: &LoopArgs) -> anyhow::Result<LoopConfig> {
    anyhow::ensure!(args.ticks > 0 && args.rounds > 0, "--ticks and --rounds must be at least 1");
    Ok(LoopConfig {
        exe: std::env::current_exe()?,
        ticks: args.ticks,
        load: args.load,
        plan: !args.no_plan,
        record: None,
        snapshot_copy: false,
    })
}

fn loop_phase(ticks: u64, load: u32, plan: bool) -> anyhow::Result<executive_loop::LoopResults> {
    anyhow::ensure!(ticks > 0, "--ticks must be at least 1");
    let config = LoopConfig { exe: std::env::current_exe()?, ticks, load, plan, record: None, snapshot_copy: false };
    Ok(executive_loop::run(&config)?)
}

fn planner_section(args: &PlannerArgs) -> anyhow::Result<Section> {
    anyhow::ensure!(args.runs > 0 && args.ipc_runs > 0, "--runs and --ipc-runs must be at least 1");
    let config = PlannerConfig {
        fixtures: args.fixtures.clone().unwrap_or_else(planner::default_fixtures),
        ipc_dir: args.ipc_dir.clone().or_else(planner::default_ipc_dir),
        runs: args.runs,
        ipc_runs: args.ipc_runs,
        fd: args.fd.then(|| FdConfig {
            script: std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/planner-vs-fd.py"),
            time_limit_s: args.fd_time_limit_s,
            domains: args.fd_domains.clone(),
        }),
    };
    Ok(report::planner_section(&planner::run(&config)?))
}

/// Prints the sections (text or JSON) and writes the report directory.
fn emit(mut machine: Machine, sections: Vec<Section>, output: &OutputArgs) -> anyhow::Result<ExitCode> {
    machine.finish();
    let report = Report { machine, sections };
    if output.format == super::Format::Json {
        println!("{}", report.json());
    } else {
        for section in &report.sections {
            println!("{}", section.text);
        }
        let m = &report.machine;
        println!(
            "machine: {} CPUs, {}, kernel {}, load {} → {}, compiler processes {} → {}, {} build",
            m.nproc, m.cpu_model, m.kernel, m.loadavg_start, m.loadavg_end, m.compilers_start, m.compilers_end, m.build
        );
        println!(
            "CPU use during the run: {:.0} % busy, this benchmark {:.0} %, other processes {:.0} %, steal {:.1} %",
            m.cpu_busy_percent,
            m.own_cpu_percent,
            m.others_cpu_percent(),
            m.steal_percent
        );
    }
    if let Some(dir) = &output.out {
        let written = report.write(dir).with_context(|| format!("writing the report to {}", dir.display()))?;
        if output.format != super::Format::Json {
            println!("wrote {} files to {}", written.len(), dir.display());
        }
    }
    Ok(ExitCode::SUCCESS)
}
