//! `spoac`: one binary for every SPOAC role and command.
//!
//! `main` stays thin: parse arguments, set up tracing, dispatch to a command in
//! [`commands`]. Each role process (`spoac executive`, `spoac planner`, …) is a thin
//! call of its crate's `run`.

mod cli;
mod commands;

use std::process::ExitCode;

use clap::Parser;
use spoac_ipc_schema::alloc_audit::CountingAllocator;

/// Counts heap allocations per thread, so the executive can prove (and report)
/// that its loop allocates nothing.
#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator;

fn main() -> ExitCode {
    let cli = cli::Cli::parse();
    init_tracing(cli.verbose);
    match commands::dispatch(cli.command) {
        Ok(code) => code,
        Err(error) => {
            eprintln!("spoac: error: {error:#}");
            ExitCode::from(2)
        }
    }
}

fn init_tracing(verbose: u8) {
    use tracing_subscriber::EnvFilter;
    let default = match verbose {
        0 => "warn",
        1 => "info",
        2 => "debug",
        _ => "trace",
    };
    let filter = EnvFilter::try_from_env("SPOAC_LOG").unwrap_or_else(|_| EnvFilter::new(default));
    let _ = tracing_subscriber::fmt().with_env_filter(filter).with_writer(std::io::stderr).try_init();
}
