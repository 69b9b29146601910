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
    /// Plan a PDDL domain + problem (or a PKS scenario) offline and print the plan.
    Plan(commands::plan::PlanArgs),
}
