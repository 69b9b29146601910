//! `spoac replay`: a recording published into a group with its recorded spacing
//! ([`spoac_record::replay::publish()`]), or re-decided by today's planner
//! (`--decide planner`, [`spoac_record::replay::decide()`]).

use std::path::PathBuf;
use std::process::ExitCode;

use spoac_ipc_schema::{Role, Transport, shutdown};
use spoac_record::Recording;
use spoac_record::replay::{Rate, decide, parse_topics, publish};

use super::{Format, PolicyArg};

/// Which role's decisions to re-run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum DecideRole {
    /// The planner and its plan execution monitor.
    Planner,
}

/// Arguments of `spoac replay`.
#[derive(Debug, clap::Args)]
pub struct ReplayArgs {
    /// The MCAP recording.
    file: PathBuf,
    /// Publish into this group (start the roles that should listen in it first).
    #[arg(long, env = "SPOAC_GROUP", required_unless_present = "decide")]
    group: Option<String>,
    /// Speed: 1 = the recorded spacing, 10 = ten times faster, `max` = no waiting.
    #[arg(long, default_value = "1")]
    rate: String,
    /// Only these services (comma-separated, e.g. `cea/snapshot,cea/events`); default: all recorded.
    #[arg(long, value_delimiter = ',')]
    topics: Vec<String>,
    /// Re-run this role on the recorded inputs instead, and compare its decisions
    /// with the recorded ones (exit 0 only when they agree).
    #[arg(long, value_enum)]
    decide: Option<DecideRole>,
    /// With --decide planner: this monitor policy instead of the recorded one.
    #[arg(long, value_enum)]
    policy: Option<PolicyArg>,
    /// Text for a person, or one JSON object (with --decide).
    #[arg(long, value_enum, default_value_t)]
    format: Format,
}

fn parse_rate(text: &str) -> anyhow::Result<Rate> {
    if text == "max" {
        return Ok(Rate::AsFastAsPossible);
    }
    match text.parse::<f64>() {
        Ok(x) if x > 0.0 && x.is_finite() => Ok(Rate::Times(x)),
        _ => anyhow::bail!("--rate {text:?}: give a positive factor (1 = as recorded) or `max`"),
    }
}

/// Runs `spoac replay`.
pub fn run(args: ReplayArgs) -> anyhow::Result<ExitCode> {
    let rate = parse_rate(&args.rate)?;
    let topics = parse_topics(&args.topics)?;
    let recording = Recording::open(&args.file)?;
    if let spoac_record::End::Truncated { .. } = recording.end {
        eprintln!("spoac replay: {}: {}", args.file.display(), recording.end);
    }
    if let Some(DecideRole::Planner) = args.decide {
        let report = decide(&recording, args.policy.map(|p| p.0), Default::default())?;
        match args.format {
            Format::Text => println!("{report}"),
            Format::Json => println!(
                "{}",
                serde_json::json!({
                    "agree": report.comparison.agrees(),
                    "recorded": report.recorded,
                    "replayed": report.replayed,
                    "inputs": report.inputs,
                    "policy": report.policy.name(),
                    "difference": report.comparison.difference().map(|d| d.to_string()),
                })
            ),
        }
        return Ok(if report.comparison.agrees() { ExitCode::SUCCESS } else { ExitCode::FAILURE });
    }
    let group = args.group.unwrap_or_default();
    shutdown::install()?;
    let transport = Transport::open(&group, Role::Replay)?;
    let published = publish(&recording, &transport, &topics, rate, shutdown::flag())?;
    let sent: u64 = published.sent.iter().sum();
    eprintln!(
        "replayed {sent} messages into group {group}{}",
        if published.interrupted { " (interrupted)" } else { "" }
    );
    Ok(ExitCode::SUCCESS)
}
