//! One module per subcommand. Each exposes an `Args` struct and a `run` function.

pub mod plan;

use std::process::ExitCode;

use crate::cli::Command;

/// Runs the chosen subcommand and returns the process exit code.
pub fn dispatch(command: Command) -> anyhow::Result<ExitCode> {
    match command {
        Command::Plan(args) => plan::run(args),
    }
}
