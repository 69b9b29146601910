//! `spoac sim`: the simulated kitchen role.

use std::process::ExitCode;

/// Arguments of `spoac sim`.
#[derive(Debug, clap::Args)]
pub struct SimArgs {
    #[command(flatten)]
    group: super::GroupArg,
}

/// Runs `spoac sim`.
pub fn run(args: SimArgs) -> anyhow::Result<ExitCode> {
    let _ = args.group;
    anyhow::bail!("`spoac sim` is not implemented yet (issue 5)")
}
