//! `spoac inspect`: a recording's channels, counts, duration, losses, where it
//! ends, and the task timeline ([`spoac_record::inspect`]).

use std::path::PathBuf;
use std::process::ExitCode;

use spoac_record::Recording;
use spoac_record::inspect::inspect;

use super::Format;

/// Arguments of `spoac inspect`.
#[derive(Debug, clap::Args)]
pub struct InspectArgs {
    /// The MCAP recording.
    file: PathBuf,
    /// Text for a person, or one JSON object.
    #[arg(long, value_enum, default_value_t)]
    format: Format,
}

/// Runs `spoac inspect`: exit 0 for a complete file, 1 for one cut short.
pub fn run(args: InspectArgs) -> anyhow::Result<ExitCode> {
    let recording = Recording::open(&args.file)?;
    let report = inspect(&recording)?;
    let text = match args.format {
        Format::Text => report.to_string(),
        Format::Json => serde_json::to_string_pretty(&report)? + "\n",
    };
    // A reader that stops early (`| head`) is not an error.
    let _ = std::io::Write::write_all(&mut std::io::stdout().lock(), text.as_bytes());
    Ok(if report.complete { ExitCode::SUCCESS } else { ExitCode::FAILURE })
}
