//! Command-line interface (clap derive). One variant per subcommand; the argument
//! structs live next to their command in `commands/`.

use clap::{Parser, Subcommand};

use crate::commands;

/// SPOAC: symbolic task planning connected to a 30 Hz robot executive through
/// Object-Action Complexes.
#[derive(Debug, Parser)]
#[command(name = "spoac", version, about, long_about = None)]
pub struct Cli {
    /// More log output on stderr (-v info, -vv debug, -vvv trace). `SPOAC_LOG` overrides.
    #[arg(short, long, action = clap::ArgAction::Count, global = true)]
    pub verbose: u8,
    /// The subcommand to run.
    #[command(subcommand)]
    pub command: Command,
}

/// Every subcommand of `spoac`.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run the make-drink scenario end to end in the simulated kitchen.
    Run(commands::run::RunArgs),
    /// Plan a PDDL domain + problem (or a PKS scenario) offline and print the plan.
    Plan(commands::plan::PlanArgs),
    /// Validate a long-term-memory library directory (OACs and scenarios).
    Validate(commands::validate::ValidateArgs),
    /// Role: the long-term-memory process (serves OACs and scenarios).
    Ltm(commands::ltm::LtmArgs),
    /// Role: the simulated ARMAR-III kitchen (rapier3d).
    Sim(commands::sim::SimArgs),
    /// Role: the Central Executive Agent and its 30 Hz loop.
    Executive(commands::executive::ExecutiveArgs),
    /// Role: the planner and plan execution monitor.
    Planner(commands::planner::PlannerArgs),
    /// Latency benchmarks: transport, rpc, loop, planner, all (`spoac bench all --out DIR`).
    Bench(commands::bench::BenchArgs),
    /// Give a running group a goal (`--cup cup1 --juice applejuice`, or `--text "bring …"`).
    Goal(commands::goal::GoalArgs),
    /// Tell a running executive facts nothing sensed says (`'inHand(cup1, rightHand)'`).
    Tell(commands::tell::TellArgs),
    /// Start a process group from a launch file and supervise it (`--detach`: in the background).
    Up(commands::up::UpArgs),
    /// Stop a group started with `spoac up`, and check that it left nothing in shared memory.
    Down(commands::down::DownArgs),
    /// Each process of a running group, the executive's action and queue, the planner's plan.
    Status(commands::status::StatusArgs),
    /// Print (or follow with -f) the per-process logs of a group.
    Logs(commands::logs::LogsArgs),
    /// Terminal view of a running group (`--once`: one frame as text).
    Monitor(commands::monitor::MonitorArgs),
    /// Soak test: the whole group through randomised tasks and injected faults; report and verdicts.
    Soak(commands::soak::SoakArgs),
    /// Role: record every service of a group into an MCAP file (opens in Foxglove).
    Record(commands::record::RecordArgs),
    /// A recording's channels, counts, losses, where it ends, and the task timeline.
    Inspect(commands::inspect::InspectArgs),
    /// Publish a recording into a group, or re-run today's planner on it (`--decide planner`).
    Replay(commands::replay::ReplayArgs),
    /// Role: a running group live in Foxglove (a WebSocket server on localhost).
    View(commands::view::ViewArgs),
    /// Cut a recording down to what `replay --decide planner` reads, packed small (a test fixture).
    Trim(commands::trim::TrimArgs),
    /// The episodic memory: every OAC that ended, its success rates and problematic transitions.
    Episodes(commands::episodes::EpisodesArgs),
    /// Role: carry a group's services to its other host (the planner off the robot), over Zenoh.
    Link(commands::link::LinkArgs),
}
