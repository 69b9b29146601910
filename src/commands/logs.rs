//! `spoac logs [PROCESS] [-f] [-n N] [--group G]`: the per-process logs a
//! supervisor writes (`<run dir>/logs/<name>.log`, stdout and stderr across
//! restarts). Without PROCESS every log is shown, each line prefixed with its
//! process; `-f` follows them (also across rotation) until Ctrl-C.

use std::fs::File;
use std::io::{Read as _, Seek as _, SeekFrom, Write as _};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use anyhow::{Context as _, bail};

use spoac_group::RunDir;

/// How often `-f` looks for new output.
pub const FOLLOW_POLL: Duration = Duration::from_millis(200);
/// Most bytes printed from one log per look while following.
const FOLLOW_CHUNK_BYTES: u64 = 1 << 20;

/// Arguments of `spoac logs`.
#[derive(Debug, clap::Args)]
pub struct LogsArgs {
    /// The process (its launch-file name); default: every process of the group.
    pub process: Option<String>,
    #[command(flatten)]
    group: super::GroupArg,
    /// Keep printing what the processes write, until Ctrl-C.
    #[arg(short, long)]
    follow: bool,
    /// Only the last N lines of each log.
    #[arg(short = 'n', long, value_name = "N")]
    lines: Option<usize>,
}

struct Followed {
    name: String,
    path: PathBuf,
    offset: u64,
    partial: String,
}

/// Runs `spoac logs`.
pub fn run(args: LogsArgs) -> anyhow::Result<ExitCode> {
    let group = args.group.group;
    spoac_ipc_schema::validate_group(&group)?;
    let run_dir = RunDir::for_group(&group);
    let mut available: Vec<String> = std::fs::read_dir(run_dir.log_dir())
        .map(|dir| {
            dir.filter_map(|e| e.ok())
                .filter_map(|e| e.file_name().to_str().and_then(|n| n.strip_suffix(".log")).map(str::to_owned))
                .collect()
        })
        .unwrap_or_default();
    // Launch order when a state file knows it, else by name.
    let order: Vec<String> = run_dir
        .read_state()
        .ok()
        .flatten()
        .map(|s| s.processes.into_iter().map(|p| p.name).collect())
        .unwrap_or_default();
    available.sort_by_key(|name| (order.iter().position(|o| o == name).unwrap_or(usize::MAX), name.clone()));
    if available.is_empty() {
        bail!("group {group} has no logs in {} (was it started with `spoac up`?)", run_dir.log_dir().display());
    }
    let names: Vec<String> = match &args.process {
        Some(name) if available.contains(name) => vec![name.clone()],
        Some(name) => bail!("group {group} has no log for process {name:?}; it has {}", available.join(", ")),
        None => available,
    };
    let prefix = names.len() > 1;
    let width = names.iter().map(|n| n.len()).max().unwrap_or(0);
    let mut out = std::io::stdout().lock();
    let mut followed = Vec::new();
    for name in &names {
        let path = run_dir.log_path(name);
        // Following continues from exactly what was read (a line written while the
        // first part prints is neither lost nor printed twice). Rotation bounds a
        // log to LOG_MAX_BYTES.
        let bytes = std::fs::read(&path).with_context(|| format!("read {}", path.display()))?;
        let text = String::from_utf8_lossy(&bytes);
        let lines: Vec<&str> = text.lines().collect();
        let first = args.lines.map_or(0, |n| lines.len().saturating_sub(n));
        for line in &lines[first..] {
            print_line(&mut out, prefix.then_some((name.as_str(), width)), line)?;
        }
        followed.push(Followed { name: name.clone(), path, offset: bytes.len() as u64, partial: String::new() });
    }
    out.flush()?;
    if !args.follow {
        return Ok(ExitCode::SUCCESS);
    }
    spoac_ipc_schema::shutdown::install().context("installing the SIGINT/SIGTERM handlers")?;
    while !spoac_ipc_schema::shutdown::requested() {
        std::thread::sleep(FOLLOW_POLL);
        for log in &mut followed {
            let Ok(mut file) = File::open(&log.path) else { continue };
            let len = file.metadata().map(|m| m.len()).unwrap_or(0);
            if len < log.offset {
                log.offset = 0; // rotated or truncated
            }
            if len == log.offset || file.seek(SeekFrom::Start(log.offset)).is_err() {
                continue;
            }
            let mut fresh = Vec::new();
            let read = (&mut file).take(FOLLOW_CHUNK_BYTES).read_to_end(&mut fresh).unwrap_or(0);
            log.offset += read as u64;
            log.partial.push_str(&String::from_utf8_lossy(&fresh));
            while let Some(end) = log.partial.find('\n') {
                let line: String = log.partial.drain(..=end).collect();
                print_line(&mut out, prefix.then_some((log.name.as_str(), width)), line.trim_end_matches('\n'))?;
            }
        }
        out.flush()?;
    }
    Ok(ExitCode::SUCCESS)
}

fn print_line(out: &mut impl std::io::Write, prefix: Option<(&str, usize)>, line: &str) -> std::io::Result<()> {
    match prefix {
        Some((name, width)) => writeln!(out, "{name:<width$} | {line}"),
        None => writeln!(out, "{line}"),
    }
}
