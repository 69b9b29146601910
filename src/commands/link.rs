//! `spoac link`: runs the `spoac-link` binary built next to this one, with the
//! same arguments. The link is its own binary (crate `link`) so that Zenoh, most
//! of a clean build's time, is not linked into `spoac`; a workspace build
//! (`cargo build --release --workspace`, and the test suite) builds both.

use std::ffi::OsString;
use std::os::unix::process::CommandExt as _;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `spoac link`, passed on as they are (`spoac link --help` shows its own).
#[derive(Debug, clap::Args)]
#[command(disable_help_flag = true)]
pub struct LinkArgs {
    /// `--group G (--listen tcp/ADDR:PORT | --connect tcp/HOST:PORT) [--services …]`.
    #[arg(trailing_var_arg = true, allow_hyphen_values = true, value_name = "ARGS")]
    args: Vec<OsString>,
}

/// Where `spoac-link` is: beside this executable.
pub fn link_binary() -> anyhow::Result<PathBuf> {
    let exe = std::env::current_exe()?;
    let binary = exe.with_file_name("spoac-link");
    anyhow::ensure!(
        binary.is_file(),
        "spoac link needs the spoac-link binary next to {} (it is not at {}); build it with \
         `cargo build --release -p spoac-link` (or `cargo build` without --release for a debug spoac)",
        exe.display(),
        binary.display()
    );
    Ok(binary)
}

/// Replaces this process with `spoac-link ARGS`, so that the supervisor's
/// signals and the ready line are the link's own.
pub fn run(args: LinkArgs) -> anyhow::Result<ExitCode> {
    run_with(&[], args)
}

/// [`run`] with `first` before the arguments (`spoac bench link` → `spoac-link bench …`).
pub fn run_with(first: &[&str], args: LinkArgs) -> anyhow::Result<ExitCode> {
    let binary = link_binary()?;
    let error = std::process::Command::new(&binary).args(first).args(&args.args).exec();
    Err(anyhow::anyhow!("cannot run {}: {error}", binary.display()))
}
