//! `spoac trim`: a recording cut down to what a decision replay reads, packed for
//! keeping — how a failure the soak recorded becomes a regression test in `tests/`.

use std::path::PathBuf;
use std::process::ExitCode;

use spoac_record::Recording;
use spoac_record::replay::decide::PLANNER_TOPICS;
use spoac_record::writer::{Packing, rewrite_packed};

/// Arguments of `spoac trim`.
#[derive(Debug, clap::Args)]
pub struct TrimArgs {
    /// The recording to trim.
    file: PathBuf,
    /// The trimmed file.
    #[arg(short, long)]
    output: PathBuf,
    /// Keep only the first SECONDS of the recording.
    #[arg(long)]
    first_s: Option<f64>,
}

/// Runs `spoac trim`.
pub fn run(args: TrimArgs) -> anyhow::Result<ExitCode> {
    let recording = Recording::open(&args.file)?;
    let start = recording.span().map_or(0, |(a, _)| a);
    let until = args.first_s.map_or(u64::MAX, |s| start.saturating_add((s * 1e9) as u64));
    rewrite_packed(&recording, &args.output, Packing::Archive, |m| {
        PLANNER_TOPICS.contains(&m.topic.as_str()) && m.log_ns <= until
    })?;
    let before = std::fs::metadata(&args.file)?.len();
    let after = std::fs::metadata(&args.output)?.len();
    eprintln!("{}: {before} bytes → {}: {after} bytes", args.file.display(), args.output.display());
    Ok(ExitCode::SUCCESS)
}
