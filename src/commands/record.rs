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
    #[command(flatten)]
    clock: super::ClockArg,
    /// The MCAP file to write (replaced if it exists).
    #[arg(short, long, default_value = "spoac.mcap")]
    output: PathBuf,
    /// Do not ask the simulator for its ground truth (a real robot has none).
    #[arg(long)]
    no_truth: bool,
    /// Write only the raw channels, not Foxglove's scene, frames, logs and plan.
    #[arg(long)]
    no_foxglove: bool,
    /// If the file exists, write `NAME.1.mcap` (or the next free number) instead of
    /// replacing it: a recorder the supervisor restarts keeps what it recorded before.
    #[arg(long)]
    no_clobber: bool,
}

/// `path` if it does not exist, else `stem.N.ext` with the smallest free N.
fn next_free(path: &std::path::Path) -> PathBuf {
    if !path.exists() {
        return path.to_owned();
    }
    let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let ext = path.extension().map(|e| format!(".{}", e.to_string_lossy())).unwrap_or_default();
    (1..)
        .map(|n| path.with_file_name(format!("{stem}.{n}{ext}")))
        .find(|candidate| !candidate.exists())
        .expect("some number is free")
}

/// Runs `spoac record`.
pub fn run(args: RecordArgs) -> anyhow::Result<ExitCode> {
    let output = if args.no_clobber { next_free(&args.output) } else { args.output };
    let options = RecorderOptions {
        output: Destination::File(output),
        truth: !args.no_truth,
        foxglove: !args.no_foxglove,
        clock: args.clock.clock,
    };
    let summary = spoac_roles::run::<Recorder>(&args.group.group, options)?;
    eprintln!("recorded {summary}");
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_taken_name_gets_the_next_free_number() {
        let dir = std::env::temp_dir().join(format!("spoac-next-free-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("run.mcap");
        assert_eq!(next_free(&file), file);
        std::fs::write(&file, b"x").unwrap();
        assert_eq!(next_free(&file), dir.join("run.1.mcap"));
        std::fs::write(dir.join("run.1.mcap"), b"x").unwrap();
        assert_eq!(next_free(&file), dir.join("run.2.mcap"));
        let _ = std::fs::remove_dir_all(&dir);
    }
}
