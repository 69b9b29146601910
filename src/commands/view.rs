//! `spoac view`: a running group live in the Foxglove app — the recorder's
//! channels (scene, frames, logs, plan) served by a Foxglove WebSocket server
//! ([`spoac_record::Viewer`]) while `spoac monitor` shows the terminal view.

use std::net::SocketAddr;
use std::process::ExitCode;

use spoac_record::{ViewOptions, Viewer};

/// Arguments of `spoac view`.
#[derive(Debug, clap::Args)]
pub struct ViewArgs {
    #[command(flatten)]
    group: super::GroupArg,
    /// Address of the Foxglove WebSocket server (open `ws://ADDR` in Foxglove or Lichtblick).
    #[arg(long, default_value_t = spoac_view::DEFAULT_ADDR)]
    addr: SocketAddr,
    /// Do not ask the simulator for its ground truth (a real robot has none).
    #[arg(long)]
    no_truth: bool,
}

/// Runs `spoac view` until SIGINT/SIGTERM.
pub fn run(args: ViewArgs) -> anyhow::Result<ExitCode> {
    let options = ViewOptions { addr: args.addr, truth: !args.no_truth };
    spoac_roles::run::<Viewer>(&args.group.group, options)?;
    Ok(ExitCode::SUCCESS)
}
