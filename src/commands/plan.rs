//! `spoac plan`: offline planning with the `spoac-planner` library.

use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `spoac plan`.
#[derive(Debug, clap::Args)]
pub struct PlanArgs {
    /// PDDL domain file.
    pub domain: PathBuf,
    /// PDDL problem file.
    pub problem: PathBuf,
}

/// Runs `spoac plan`.
pub fn run(_args: PlanArgs) -> anyhow::Result<ExitCode> {
    anyhow::bail!("`spoac plan` is not implemented yet (issue 3)")
}
