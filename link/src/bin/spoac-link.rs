//! `spoac-link`: the link role's own binary, so that `spoac` itself does not
//! link Zenoh. `spoac link …` runs it (it sits next to `spoac`), and so does a
//! launch file's `role = "link"` process.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{ArgGroup, Parser, Subcommand};
use spoac_link::{DEFAULT_POLL, Endpoint, LinkOptions, LinkRole, Locator, allowed_services};

/// One group's services across two hosts, over iceoryx2's tunnel and its
/// Zenoh carrier: run one on each host, one listening and one connecting.
#[derive(Debug, Parser)]
#[command(name = "spoac link", version)]
#[command(group(ArgGroup::new("endpoint").required(true).args(["listen", "connect"])))]
#[command(subcommand_negates_reqs = true, args_conflicts_with_subcommands = true)]
struct Args {
    /// A benchmark instead of a link.
    #[command(subcommand)]
    tool: Option<Tool>,
    /// Process group whose services to carry (the same name on both hosts).
    #[arg(long, default_value = "default", env = "SPOAC_GROUP")]
    group: String,
    /// Wait for the other host on this address (`tcp/0.0.0.0:7447`).
    #[arg(long, value_name = "tcp/ADDR:PORT")]
    listen: Option<Locator>,
    /// Connect to the other host's link (`tcp/10.0.0.1:7447`); retried in the
    /// background while it is not reachable, and the group does not wait for it.
    #[arg(long, value_name = "tcp/HOST:PORT")]
    connect: Option<Locator>,
    /// The services to carry, comma-separated (default: every one that crosses
    /// hosts: cea/snapshot, cea/events, cea/commands, cea/stats, plan/commands,
    /// plan/events, ltm/about).
    #[arg(long, value_delimiter = ',')]
    services: Vec<String>,
    /// How often to look for services that came or went, in milliseconds.
    #[arg(long, default_value_t = DEFAULT_POLL.as_millis() as u64)]
    poll_ms: u64,
    /// A Zenoh configuration file to start from (the endpoint, the peer mode and
    /// no multicast scouting are set over it).
    #[arg(long, value_name = "FILE")]
    zenoh_config: Option<PathBuf>,
    /// More log output on stderr (-v info, -vv debug). `SPOAC_LOG` overrides.
    #[arg(short, long, action = clap::ArgAction::Count)]
    verbose: u8,
}

#[derive(Debug, Subcommand)]
enum Tool {
    /// The snapshot's one-way latency across the link between two network
    /// namespaces, against shared memory on one host and plain TCP (needs root).
    Bench {
        /// Snapshots measured on each path.
        #[arg(long, default_value_t = 600)]
        samples: u64,
        /// Their rate, Hz (the executive's is 30).
        #[arg(long, default_value_t = 30.0)]
        rate: f64,
        /// Then goal → the plan's first OAC started, with the planner on the
        /// other host and with the whole group on one: this many goals each
        /// (each a short task in the simulated kitchen; 0: not measured).
        #[arg(long, default_value_t = 0)]
        goals: u32,
        /// The launch files for `--goals` (robot.toml, offboard.toml, default.toml).
        #[arg(long, default_value = "launch")]
        launch_dir: PathBuf,
    },
    /// One end of `bench` (internal).
    #[command(hide = true)]
    BenchPeer {
        /// publish, receive, tcp-send or tcp-receive.
        mode: String,
        #[arg(long, default_value = "bench")]
        group: String,
        /// tcp-send: where to.
        #[arg(long)]
        to: Option<String>,
        /// tcp-receive: where to listen.
        #[arg(long)]
        at: Option<String>,
        #[arg(long)]
        warmup: u64,
        #[arg(long)]
        samples: u64,
        #[arg(long)]
        rate: f64,
    },
}

fn bench(tool: Tool) -> Result<(), String> {
    match tool {
        Tool::Bench { samples, rate, goals, launch_dir } => {
            if samples == 0 || !(rate > 0.0 && rate <= 1000.0) {
                return Err(format!("--samples {samples} --rate {rate}: need at least one sample at 0 to 1000 Hz"));
            }
            let exe = std::env::current_exe().map_err(|e| e.to_string())?;
            let spoac = exe.with_file_name("spoac");
            if goals > 0 {
                for file in ["robot.toml", "offboard.toml", "default.toml"] {
                    let path = launch_dir.join(file);
                    if !path.is_file() {
                        return Err(format!("--launch-dir {}: no {file} there", launch_dir.display()));
                    }
                }
                if !spoac.is_file() {
                    return Err(format!("--goals needs the spoac binary next to this one ({})", spoac.display()));
                }
            }
            println!("{}", spoac_link::bench::run(&exe, samples, rate)?);
            if goals > 0 {
                println!("{}", spoac_link::first_oac::run(&spoac, &launch_dir, goals)?);
            }
            Ok(())
        }
        Tool::BenchPeer { mode, group, to, at, warmup, samples, rate } => {
            use spoac_link::bench;
            let missing = |flag: &str| format!("bench-peer {mode}: {flag} is required");
            match mode.as_str() {
                "publish" => bench::publish(&group, warmup, samples, rate),
                "receive" => bench::receive(&group, warmup, samples, rate).map(|line| println!("{line}")),
                "tcp-send" => bench::tcp_send(&to.ok_or_else(|| missing("--to"))?, warmup, samples, rate),
                "tcp-receive" => bench::tcp_receive(&at.ok_or_else(|| missing("--at"))?, warmup, samples)
                    .map(|line| println!("{line}")),
                other => Err(format!("bench-peer: unknown mode {other:?}")),
            }
        }
    }
}

fn main() -> ExitCode {
    let args = Args::parse();
    if let Some(tool) = args.tool {
        iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Error);
        return match bench(tool) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("spoac link bench: error: {e}");
                ExitCode::from(2)
            }
        };
    }
    init_tracing(args.verbose);
    // iceoryx2's (and its link's) own log: warnings, or `IOX2_LOG_LEVEL`.
    iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Warn);
    let endpoint = match (args.listen, args.connect) {
        (Some(locator), None) => Endpoint::Listen(locator),
        (None, Some(locator)) => Endpoint::Connect(locator),
        _ => unreachable!("clap requires exactly one of --listen and --connect"),
    };
    let options = match allowed_services(&args.services) {
        Ok(services) => LinkOptions {
            endpoint,
            services,
            poll: std::time::Duration::from_millis(args.poll_ms.max(1)),
            zenoh_config: args.zenoh_config,
        },
        Err(e) => {
            eprintln!("spoac link: error: {e}");
            return ExitCode::from(2);
        }
    };
    match spoac_roles::run::<LinkRole>(&args.group, options) {
        Ok(_) => ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("spoac link: error: {}", spoac_roles::error_chain(&error));
            ExitCode::from(2)
        }
    }
}

fn init_tracing(verbose: u8) {
    use tracing_subscriber::EnvFilter;
    let default = match verbose {
        0 => "warn,spoac_link=info",
        1 => "info",
        _ => "debug",
    };
    let filter = EnvFilter::try_from_env("SPOAC_LOG").unwrap_or_else(|_| EnvFilter::new(default));
    let _ = tracing_subscriber::fmt().with_env_filter(filter).with_writer(std::io::stderr).try_init();
}
