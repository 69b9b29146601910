//! `spoac validate [PATH]`: checks what PATH is and reports every problem in it.
//!
//! PATH is a long-term-memory library directory (`oacs/`, `scenarios/`) — the
//! default is the shipped library (`SPOAC_LIBRARY` overrides it) — or a launch file
//! (`*.toml`, see `spoac up`), checked exactly as `spoac up` checks it before it
//! starts anything.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context as _;

/// Arguments of `spoac validate`.
#[derive(Debug, clap::Args)]
pub struct ValidateArgs {
    /// Library directory or launch file (default: the shipped library, or `$SPOAC_LIBRARY`).
    pub dir: Option<PathBuf>,
}

/// What a path to validate is.
#[derive(Debug)]
enum Target {
    /// An LTM library directory.
    Library(PathBuf),
    /// A launch file.
    LaunchFile(PathBuf),
}

fn classify(path: &Path) -> anyhow::Result<Target> {
    if path.is_dir() {
        return Ok(Target::Library(path.to_owned()));
    }
    if path.exists() {
        if path.extension().is_some_and(|e| e == "toml") {
            return Ok(Target::LaunchFile(path.to_owned()));
        }
        anyhow::bail!(
            "{}: don't know how to validate this file; `spoac validate` takes an LTM library directory \
             (with oacs/ and scenarios/) or a launch file (*.toml)",
            path.display()
        );
    }
    anyhow::bail!("{}: no such file or directory", path.display())
}

/// Runs `spoac validate`: exit 0 and a one-line summary when clean, exit 1 and one
/// `file:line:col: message` line per problem otherwise.
pub fn run(args: ValidateArgs) -> anyhow::Result<ExitCode> {
    let path = args.dir.unwrap_or_else(spoac_memory::default_library_dir);
    match classify(&path)? {
        Target::Library(dir) => validate_library(&dir),
        Target::LaunchFile(file) => validate_launch_file(&file),
    }
}

fn validate_launch_file(file: &Path) -> anyhow::Result<ExitCode> {
    match super::up::prepare(Some(file), None) {
        Ok(spec) => {
            let names: Vec<String> = spec.processes.iter().map(|p| format!("{} ({})", p.name, p.role)).collect();
            println!(
                "{}: launch file OK: group {}, scenario {}, {} processes: {}",
                file.display(),
                spec.group,
                spec.scenario,
                spec.processes.len(),
                names.join(", ")
            );
            Ok(ExitCode::SUCCESS)
        }
        Err(errors) => {
            println!("{errors}");
            eprintln!("{}: {} problem(s)", file.display(), errors.0.len());
            Ok(ExitCode::from(1))
        }
    }
}

fn validate_library(dir: &Path) -> anyhow::Result<ExitCode> {
    let loaded = spoac_memory::Library::load(dir).with_context(|| format!("validating {}", dir.display()))?;
    let report = loaded.report;
    for problem in &report.problems {
        println!("{problem}");
    }
    if report.is_clean() {
        println!("{}", report.summary());
        Ok(ExitCode::SUCCESS)
    } else {
        eprintln!("{}", report.summary());
        Ok(ExitCode::from(1))
    }
}
