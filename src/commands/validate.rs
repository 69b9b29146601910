//! `spoac validate [DIR]`: checks a long-term-memory library and reports every problem.

use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `spoac validate`.
#[derive(Debug, clap::Args)]
pub struct ValidateArgs {
    /// Library directory (default: the shipped library).
    pub dir: Option<PathBuf>,
}

/// Runs `spoac validate`.
pub fn run(_args: ValidateArgs) -> anyhow::Result<ExitCode> {
    anyhow::bail!("`spoac validate` is not implemented yet (issue 4)")
}
