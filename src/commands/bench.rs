//! `spoac bench`: latency benchmarks across real processes.
//!
//! `spoac bench loop` runs the executive at 30 Hz with `spoac ltm` and
//! `spoac sim` (and, with `--plan`, `spoac planner` working on the make-drink
//! goal) for `--ticks` ticks, optionally under CPU load from other processes, and
//! prints the executive's tick-time and wake-up-lateness percentiles beside a
//! baseline measured in the same run: a bare thread that only sleeps to the same
//! absolute 30 Hz deadlines (what the kernel gives any periodic thread here).

use std::process::{Child, Command, ExitCode, Stdio};
use std::time::Duration;

use anyhow::{Context, bail};
use hdrhistogram::Histogram;
use serde_json::json;
use spoac::bench::machine::Machine;
use spoac::bench::report::{self, Report, Section};
use spoac::bench::stats::micros;
use spoac::bench::transport::{self, Mode, PathKind, PeerSpec, Size, TransportConfig, parse_list, run_peer};
use spoac_executive::rt::{monotonic_ns, sleep_until_ns, try_realtime};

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
    /// The executive's 30 Hz loop with the process group running.
    Loop(LoopArgs),
    /// One-way latency through iceoryx2 between two processes vs a Unix socket and crossbeam.
    Transport(TransportArgs),
    /// A sender peer of `spoac bench transport` (internal).
    #[command(hide = true)]
    Peer(PeerArgs),
}

/// `--format` and `--out` of every benchmark.
#[derive(Debug, Clone, clap::Args)]
pub struct OutputArgs {
    /// Output on stdout: text or json (every figure and ratio).
    #[arg(long, default_value = "text", value_parser = ["text", "json"])]
    pub format: String,
    /// Also write a Markdown report, report.json and SVG plots into this directory.
    #[arg(long)]
    pub out: Option<std::path::PathBuf>,
}

/// Arguments of `spoac bench transport`.
#[derive(Debug, clap::Args)]
pub struct TransportArgs {
    /// Paths to measure (comma-separated): iceoryx2, iceoryx2-raw, uds, crossbeam.
    #[arg(long, default_value = "iceoryx2,iceoryx2-raw,uds,crossbeam")]
    pub paths: String,
    /// Receiver modes (comma-separated): busy, event.
    #[arg(long, default_value = "busy,event")]
    pub modes: String,
    /// Payload sizes (comma-separated): 64, 1KiB, 16KiB, 64KiB, snapshot.
    #[arg(long, default_value = "64,1KiB,16KiB,64KiB,snapshot")]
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
    #[command(flatten)]
    pub output: OutputArgs,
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
}

/// Arguments of `spoac bench loop`.
#[derive(Debug, clap::Args)]
pub struct LoopArgs {
    /// Ticks to run (10 000 ticks = 5.6 minutes at 30 Hz).
    #[arg(long, default_value_t = 10_000)]
    pub ticks: u64,
    /// CPU-burning processes to run beside the group (0 = idle machine).
    #[arg(long, default_value_t = 0)]
    pub load: u32,
    /// Also run the planner on the make-drink goal, so the robot works.
    #[arg(long)]
    pub plan: bool,
    /// Output: text or json.
    #[arg(long, default_value = "text", value_parser = ["text", "json"])]
    pub format: String,
}

struct Killed(Child);

impl Drop for Killed {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn spawn(exe: &std::path::Path, args: &[&str]) -> anyhow::Result<Killed> {
    let child = Command::new(exe).args(args).stdout(Stdio::null()).stderr(Stdio::null()).spawn()?;
    Ok(Killed(child))
}

/// Runs `spoac bench`.
pub fn run(args: BenchArgs) -> anyhow::Result<ExitCode> {
    match args.what {
        BenchWhat::Loop(args) => bench_loop(args),
        BenchWhat::Transport(args) => {
            let machine = Machine::describe();
            let section = transport_section(&args)?;
            emit(machine, vec![section], &args.output)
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
            };
            run_peer(&spec)?;
            Ok(ExitCode::SUCCESS)
        }
    }
}

fn transport_section(args: &TransportArgs) -> anyhow::Result<Section> {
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
    let quiet = args.output.format == "json";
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

/// Prints the sections (text or JSON) and writes the report directory.
fn emit(mut machine: Machine, sections: Vec<Section>, output: &OutputArgs) -> anyhow::Result<ExitCode> {
    machine.finish();
    let report = Report { machine, sections };
    if output.format == "json" {
        println!("{}", report.json());
    } else {
        for section in &report.sections {
            println!("{}", section.text);
        }
        println!(
            "machine: {} CPUs, {}, kernel {}, load {} → {}, compilers running {} → {}, {} build",
            report.machine.nproc,
            report.machine.cpu_model,
            report.machine.kernel,
            report.machine.loadavg_start,
            report.machine.loadavg_end,
            report.machine.compilers_start,
            report.machine.compilers_end,
            report.machine.build
        );
    }
    if let Some(dir) = &output.out {
        let written = report.write(dir).with_context(|| format!("writing the report to {}", dir.display()))?;
        if output.format != "json" {
            println!("wrote {} files to {}", written.len(), dir.display());
        }
    }
    Ok(ExitCode::SUCCESS)
}

fn bench_loop(args: LoopArgs) -> anyhow::Result<ExitCode> {
    let exe = std::env::current_exe()?;
    let group = format!("bench-{}", std::process::id());
    let _ltm = spawn(&exe, &["ltm", "--group", &group])?;
    let _sim = spawn(&exe, &["sim", "--group", &group])?;
    std::thread::sleep(Duration::from_millis(500));
    let _planner = if args.plan { Some(spawn(&exe, &["planner", "--group", &group])?) } else { None };
    let _burners: Vec<Killed> = (0..args.load)
        .map(|_| spawn(std::path::Path::new("sh"), &["-c", "while :; do :; done"]))
        .collect::<Result<_, _>>()?;
    if args.plan {
        std::thread::sleep(Duration::from_secs(1));
        let status = Command::new(&exe)
            .args(["goal", "--group", &group, "--cup", "cup1", "--juice", "applejuice"])
            .stdout(Stdio::null())
            .status()?;
        if !status.success() {
            bail!("could not give the goal ({status})");
        }
    }
    // The baseline: a bare periodic thread with the same priority and deadlines.
    let ticks = args.ticks;
    let baseline = std::thread::spawn(move || {
        let realtime = try_realtime(79);
        let mut lateness = Histogram::<u64>::new_with_bounds(1, 10_000_000_000, 3).expect("bounds");
        let period = 33_333_333;
        let mut deadline = monotonic_ns() + period;
        let mut missed = 0u64;
        for _ in 0..ticks {
            sleep_until_ns(deadline);
            let late = monotonic_ns().saturating_sub(deadline);
            lateness.saturating_record(late.max(1));
            deadline += period;
            while deadline <= monotonic_ns() {
                deadline += period;
                missed += 1;
            }
        }
        (lateness, missed, realtime.fifo.is_ok())
    });
    let output = Command::new(&exe)
        .args(["executive", "--group", &group, "--ticks", &ticks.to_string(), "--json"])
        .stderr(Stdio::null())
        .output()
        .context("run the executive")?;
    let (base, base_missed, base_fifo) = baseline.join().map_err(|_| anyhow::anyhow!("baseline thread panicked"))?;
    let stdout = String::from_utf8_lossy(&output.stdout);
    let line = stdout.lines().rev().find(|l| l.starts_with('{')).context("executive printed no statistics")?;
    let ours: serde_json::Value = serde_json::from_str(line)?;
    let q = |h: &Histogram<u64>, q: f64| h.value_at_quantile(q);
    let us = |ns: f64| ns / 1e3;
    let base_json = json!({
        "p50": q(&base, 0.5), "p99": q(&base, 0.99), "p999": q(&base, 0.999), "max": base.max(),
        "missed_deadlines": base_missed, "realtime_scheduling": base_fifo,
    });
    let ratio = |key: &str| {
        let b = base_json[key].as_f64().unwrap_or(0.0).max(1.0);
        ours["lateness_ns"][key].as_f64().unwrap_or(0.0) / b
    };
    let report = json!({
        "ticks": ticks,
        "load_processes": args.load,
        "planner_working": args.plan,
        "executive": ours,
        "baseline_timer_lateness_ns": base_json,
        "lateness_ratio_vs_baseline": { "p50": ratio("p50"), "p99": ratio("p99"), "p999": ratio("p999"), "max": ratio("max") },
    });
    if args.format == "json" {
        println!("{report}");
    } else {
        let t = &ours["tick_ns"];
        let l = &ours["lateness_ns"];
        let f = |v: &serde_json::Value| us(v.as_f64().unwrap_or(0.0));
        println!(
            "spoac bench loop: {ticks} ticks at 30 Hz, {} CPU burners, planner {}",
            args.load,
            if args.plan { "working" } else { "off" }
        );
        println!(
            "  executive tick time      p50 {:8.1} us  p99 {:8.1} us  p99.9 {:8.1} us  max {:8.1} us",
            f(&t["p50"]),
            f(&t["p99"]),
            f(&t["p999"]),
            f(&t["max"])
        );
        println!(
            "  executive wake lateness  p50 {:8.1} us  p99 {:8.1} us  p99.9 {:8.1} us  max {:8.1} us",
            f(&l["p50"]),
            f(&l["p99"]),
            f(&l["p999"]),
            f(&l["max"])
        );
        println!(
            "  baseline timer lateness  p50 {:8.1} us  p99 {:8.1} us  p99.9 {:8.1} us  max {:8.1} us",
            us(q(&base, 0.5) as f64),
            us(q(&base, 0.99) as f64),
            us(q(&base, 0.999) as f64),
            us(base.max() as f64)
        );
        println!(
            "  lateness ratio executive/baseline: p50 {:.2}, p99 {:.2}, p99.9 {:.2}, max {:.2}",
            ratio("p50"),
            ratio("p99"),
            ratio("p999"),
            ratio("max")
        );
        println!(
            "  missed deadlines: executive {}, baseline {}; overruns {}; loop allocations {}; {}",
            ours["missed_deadlines"],
            base_missed,
            ours["overruns"],
            ours["loop_allocations"],
            ours["realtime"].as_str().unwrap_or("")
        );
    }
    Ok(ExitCode::SUCCESS)
}
