//! `spoac record`: the recorder role ([`spoac_record::Recorder`]) — every service
//! of a group into an MCAP file, until SIGINT/SIGTERM.

use std::path::PathBuf;
use std::process::ExitCode;

use spoac_record::{Destination, Recorder, RecorderOptions};

/// Arguments of `spoac record`.
#[derive(Debug, clap::Args)]
pub struct RecordArgs {
    #[command(flatten)]
    group: super::GroupArg,
    /// The MCAP file to write (replaced if it exists).
    #[arg(short, long, default_value = "spoac.mcap")]
    output: PathBuf,
    /// Do not ask the simulator for its ground truth (a real robot has none).
    #[arg(long)]
    no_truth: bool,
    /// Write only the raw channels, not Foxglove's scene, frames, logs and plan.
    #[arg(long)]
    no_foxglove: bool,
}

/// Runs `spoac record`.
pub fn run(args: RecordArgs) -> anyhow::Result<ExitCode> {
    let options =
        RecorderOptions { output: Destination::File(args.output), truth: !args.no_truth, foxglove: !args.no_foxglove };
    let summary = spoac_roles::run::<Recorder>(&args.group.group, options)?;
    eprintln!("recorded {summary}");
    Ok(ExitCode::SUCCESS)
}
