//! `spoac run`: the main job — the make-drink scenario end to end.

use std::process::ExitCode;

/// Arguments of `spoac run`.
#[derive(Debug, clap::Args)]
pub struct RunArgs {}

/// Runs `spoac run`.
pub fn run(_args: RunArgs) -> anyhow::Result<ExitCode> {
    eprintln!(
        "spoac run: not yet. The end-to-end make-drink run needs the planner process and \
         execution monitor (issue 7), which have not landed; see README.md for what works today."
    );
    Ok(ExitCode::from(3))
}
