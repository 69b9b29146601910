//! `spoac ltm`: the long-term-memory role.

use std::process::ExitCode;

/// Arguments of `spoac ltm`.
#[derive(Debug, clap::Args)]
pub struct LtmArgs {
    #[command(flatten)]
    group: super::GroupArg,
}

/// Runs `spoac ltm`.
pub fn run(args: LtmArgs) -> anyhow::Result<ExitCode> {
    let _ = args.group;
    anyhow::bail!("`spoac ltm` is not implemented yet (issue 4)")
}
