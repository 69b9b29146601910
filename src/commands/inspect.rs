//! `spoac inspect`: a recording's channels, counts, duration, losses, where it
//! ends, and the task timeline ([`spoac_record::inspect`]). Given the files of a
//! recorder that was restarted (`run.mcap run.1.mcap …`), it also says how long
//! nothing was recorded between one file and the next.

use std::path::PathBuf;
use std::process::ExitCode;

use spoac_record::Recording;
use spoac_record::inspect::{Inspection, inspect};

use super::Format;

/// Arguments of `spoac inspect`.
#[derive(Debug, clap::Args)]
pub struct InspectArgs {
    /// The MCAP recording(s), in the order they were written.
    #[arg(required = true)]
    files: Vec<PathBuf>,
    /// Text for a person, or JSON (one object per file; several files: an object
    /// with `files` and `gaps_between`).
    #[arg(long, value_enum, default_value_t)]
    format: Format,
}

/// A stretch between two files in which no recorder ran.
#[derive(Debug)]
struct FileGap {
    after: String,
    before: String,
    seconds: f64,
}

/// Runs `spoac inspect`: exit 0 when every file is complete, 1 when one is cut short.
pub fn run(args: InspectArgs) -> anyhow::Result<ExitCode> {
    let mut reports: Vec<Inspection> = Vec::new();
    let mut spans = Vec::new();
    for file in &args.files {
        let recording = Recording::open(file)?;
        spans.push(recording.span());
        reports.push(inspect(&recording)?);
    }
    let gaps: Vec<FileGap> = spans
        .windows(2)
        .zip(args.files.windows(2))
        .filter_map(|(s, f)| {
            let (Some((_, end)), Some((start, _))) = (s[0], s[1]) else { return None };
            Some(FileGap {
                after: f[0].display().to_string(),
                before: f[1].display().to_string(),
                seconds: start.saturating_sub(end) as f64 / 1e9,
            })
        })
        .collect();
    let text = match args.format {
        Format::Text => {
            let mut text: String = reports.iter().map(ToString::to_string).collect();
            for gap in &gaps {
                text.push_str(&format!(
                    "gap: nothing recorded for {:.1} s between {} and {}\n",
                    gap.seconds, gap.after, gap.before
                ));
            }
            text
        }
        Format::Json if reports.len() == 1 => serde_json::to_string_pretty(&reports[0])? + "\n",
        Format::Json => {
            let gaps: Vec<_> = gaps
                .iter()
                .map(|g| serde_json::json!({ "after": g.after, "before": g.before, "seconds": g.seconds }))
                .collect();
            serde_json::to_string_pretty(&serde_json::json!({ "files": reports, "gaps_between": gaps }))? + "\n"
        }
    };
    // A reader that stops early (`| head`) is not an error.
    let _ = std::io::Write::write_all(&mut std::io::stdout().lock(), text.as_bytes());
    Ok(if reports.iter().all(|r| r.complete) { ExitCode::SUCCESS } else { ExitCode::FAILURE })
}
