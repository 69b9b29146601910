//! One module per subcommand. Each exposes an `Args` struct and a `run` function.

pub mod bench;
pub mod down;
pub mod executive;
pub mod goal;
pub mod handoff_latency;
pub mod logs;
pub mod ltm;
pub mod monitor;
pub mod plan;
pub mod planner;
pub mod run;
pub mod sim;
pub mod soak;
pub mod status;
pub mod tell;
pub mod up;
pub mod validate;

use std::process::ExitCode;

use crate::cli::Command;

/// Runs the chosen subcommand and returns the process exit code.
pub fn dispatch(command: Command) -> anyhow::Result<ExitCode> {
    match command {
        Command::Run(args) => run::run(args),
        Command::Plan(args) => plan::run(args),
        Command::Validate(args) => validate::run(args),
        Command::Ltm(args) => ltm::run(args),
        Command::Sim(args) => sim::run(args),
        Command::Executive(args) => executive::run(args),
        Command::Planner(args) => planner::run(args),
        Command::Goal(args) => goal::run(args),
        Command::Tell(args) => tell::run(args),
        Command::Bench(args) => bench::run(args),
        Command::Up(args) => up::run(args),
        Command::Down(args) => down::run(args),
        Command::Status(args) => status::run(args),
        Command::Logs(args) => logs::run(args),
        Command::Monitor(args) => monitor::run(args),
        Command::Soak(args) => soak::run(args),
    }
}

/// `--group` of every role and tool: the process group whose services to use.
#[derive(Debug, Clone, clap::Args)]
pub struct GroupArg {
    /// Process group (service prefix `spoac/<group>/`).
    #[arg(long, env = "SPOAC_GROUP", default_value = "default")]
    pub group: String,
}
