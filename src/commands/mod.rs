//! One module per subcommand. Each exposes an `Args` struct and a `run` function.

pub mod bench;
pub mod digest;
pub mod down;
pub mod episodes;
pub mod executive;
pub mod goal;
pub mod handoff_latency;
pub mod inspect;
pub mod link;
pub mod logs;
pub mod ltm;
pub mod monitor;
pub mod plan;
pub mod planner;
pub mod record;
pub mod replay;
pub mod run;
pub mod sim;
pub mod soak;
pub mod status;
pub mod tell;
pub mod trim;
pub mod up;
pub mod validate;
pub mod view;
pub mod world_check;

use std::process::ExitCode;

use spoac_planner::monitor::{POLICIES, Policy};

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
        Command::Record(args) => record::run(args),
        Command::Inspect(args) => inspect::run(args),
        Command::Replay(args) => replay::run(args),
        Command::View(args) => view::run(args),
        Command::Trim(args) => trim::run(args),
        Command::Episodes(args) => episodes::run(args),
        Command::Link(args) => link::run(args),
    }
}

/// `--group` of every role and tool: the process group whose services to use.
#[derive(Debug, Clone, clap::Args)]
pub struct GroupArg {
    /// Process group (service prefix `spoac/<group>/`).
    #[arg(long, env = "SPOAC_GROUP", default_value = "default")]
    pub group: String,
}

/// `--clock` of every role and of the commands that start a group.
#[derive(Debug, Clone, clap::Args)]
pub struct ClockArg {
    /// Where time comes from: `wall` (real time, the default) or `virtual` (the
    /// sim's ticks, in lockstep with executive and planner: as fast as the CPUs
    /// allow, the same run every time). Every process of a group needs the same one.
    #[arg(long, default_value = "wall", value_name = "wall|virtual")]
    pub clock: spoac_ipc_schema::ClockKind,
}

/// `--format` of every command that can print JSON instead of text.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum Format {
    /// Progress and results for a person.
    #[default]
    Text,
    /// One JSON object on stdout.
    Json,
}

/// `--policy`: a plan execution monitor policy, by the planner's own names
/// ([`POLICIES`]), so the CLI cannot offer a policy the planner lacks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PolicyArg(pub Policy);

const POLICY_ARGS: [PolicyArg; POLICIES.len()] = {
    let mut args = [PolicyArg(Policy::Equal); POLICIES.len()];
    let mut i = 0;
    while i < POLICIES.len() {
        args[i] = PolicyArg(POLICIES[i].0);
        i += 1;
    }
    args
};

impl clap::ValueEnum for PolicyArg {
    fn value_variants<'a>() -> &'a [Self] {
        &POLICY_ARGS
    }

    fn to_possible_value(&self) -> Option<clap::builder::PossibleValue> {
        Some(clap::builder::PossibleValue::new(self.0.name()))
    }
}
