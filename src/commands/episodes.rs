//! `spoac episodes [--db FILE] stats|list|export`: what the episodic memory
//! holds ([`spoac_episodes`]). Reads the file without writing it, so it can run
//! beside the LTM that records into it.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;
use spoac_episodes::{Episode, EpisodeStore, Filter, Stats};

use super::Format;

/// Arguments of `spoac episodes`.
#[derive(Debug, clap::Args)]
pub struct EpisodesArgs {
    /// The episode file (what `spoac ltm --episodes` writes).
    #[arg(long, env = "SPOAC_EPISODES", default_value = "episodes.sqlite", value_name = "FILE", global = true)]
    db: PathBuf,
    /// Only this run (`spoac episodes list` prints the run of each episode).
    #[arg(long, global = true)]
    run: Option<String>,
    /// Only this OAC.
    #[arg(long, global = true)]
    oac: Option<String>,
    /// Text for a person, or one JSON document.
    #[arg(long, value_enum, default_value_t = Format::Text, global = true)]
    format: Format,
    /// What to show.
    #[command(subcommand)]
    what: What,
}

/// The subcommands of `spoac episodes`.
#[derive(Debug, clap::Subcommand)]
enum What {
    /// Success rates with 95 % intervals, durations, failure reasons, problematic transitions.
    Stats,
    /// The newest episodes, oldest first.
    List {
        /// How many.
        #[arg(long, default_value_t = 20)]
        limit: u64,
    },
    /// Every episode as JSON lines (one object per line), for other tools.
    Export,
}

/// Runs `spoac episodes`.
pub fn run(args: EpisodesArgs) -> anyhow::Result<ExitCode> {
    let store = open(&args.db)?;
    let filter = Filter { run: args.run.clone(), oac: args.oac.clone() };
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    let written = match args.what {
        What::Stats => {
            let stats = spoac_episodes::stats(&store, &filter)?;
            match args.format {
                Format::Json => writeln!(out, "{}", serde_json::to_string_pretty(&stats)?),
                Format::Text => write_stats(&mut out, &args.db, &stats),
            }
        }
        What::List { limit } => {
            let mut episodes = Vec::new();
            store.for_each(&filter, Some(limit), |e| episodes.push(e))?;
            match args.format {
                Format::Json => writeln!(out, "{}", serde_json::to_string_pretty(&episodes)?),
                Format::Text => episodes.iter().try_for_each(|e| write_episode(&mut out, e)),
            }
        }
        What::Export => {
            let mut result = Ok(());
            store.for_each(&filter, None, |e| {
                if result.is_ok() {
                    result = serde_json::to_string(&e)
                        .map_err(std::io::Error::other)
                        .and_then(|line| writeln!(out, "{line}"));
                }
            })?;
            result
        }
    };
    match written.and_then(|()| out.flush()) {
        Ok(()) => Ok(ExitCode::SUCCESS),
        // `spoac episodes export | head` closes the pipe early: not an error.
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(ExitCode::SUCCESS),
        Err(e) => Err(e.into()),
    }
}

fn open(path: &Path) -> anyhow::Result<EpisodeStore> {
    anyhow::ensure!(
        path.exists(),
        "no episode file at {} (start the LTM with --episodes {0}, or give --db FILE)",
        path.display()
    );
    EpisodeStore::open_read_only(path).with_context(|| format!("cannot read episodes from {}", path.display()))
}

fn write_stats(out: &mut impl Write, path: &Path, stats: &Stats) -> std::io::Result<()> {
    writeln!(out, "{} episodes in {}", stats.episodes, path.display())?;
    writeln!(
        out,
        "{:<48} {:>5} {:>6} {:>19} {:>6} {:>5}  failures",
        "OAC [rule, class, hand]", "tries", "rate", "95 % interval", "mean", "p90"
    )?;
    for g in &stats.groups {
        let reasons: Vec<String> = g.failure_reasons.iter().map(|(r, n)| format!("{r} ×{n}")).collect();
        let stopped = if g.stopped > 0 { format!(" (+{} stopped)", g.stopped) } else { String::new() };
        writeln!(
            out,
            "{:<48} {:>5} {:>5.1}% {:>8.1}% – {:>5.1}% {:>6.1} {:>5}  {}{stopped}",
            g.key.to_string(),
            g.attempts,
            100.0 * g.success_rate,
            100.0 * g.success_interval.0,
            100.0 * g.success_interval.1,
            g.mean_ticks,
            g.p90_ticks,
            reasons.join(", ")
        )?;
    }
    if stats.problematic_transitions.is_empty() {
        writeln!(out, "no problematic transitions")?;
    } else {
        writeln!(out, "problematic transitions (B fails more often right after A than A or B alone):")?;
        for t in &stats.problematic_transitions {
            writeln!(
                out,
                "  {} → {}: {} of {} failed ({:.0} %, 95 % from {:.0} %); alone {:.0} % and {:.0} %",
                t.before,
                t.after,
                t.failures,
                t.attempts,
                100.0 * t.failure_rate,
                100.0 * t.failure_interval.0,
                100.0 * t.before_failure_rate,
                100.0 * t.after_failure_rate
            )?;
        }
    }
    Ok(())
}

fn write_episode(out: &mut impl Write, e: &Episode) -> std::io::Result<()> {
    let ticks = e.start_tick.map_or_else(|| format!("–{}", e.end_tick), |s| format!("{s}–{}", e.end_tick));
    let reason = e.reason.as_deref().map(|r| format!(" ({r})")).unwrap_or_default();
    let task = e.task.map(|t| format!(" task {t}")).unwrap_or_default();
    writeln!(out, "{} #{}{task} ticks {ticks}: {} {}{reason}", e.run, e.instance_id, e.call(), e.outcome)
}
