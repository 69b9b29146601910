//! `spoac sim`: the simulated kitchen role ([`spoac_roles::sim`]).
//!
//! Publishes `SensorFrame`s on `robot/sensors`, reads `MotorCommand`s from
//! `robot/commands`, and prints the world's ground truth as one line of JSON on
//! stdout when it stops and on SIGUSR1 (after a `sim ready: …` line).

use std::process::ExitCode;

use spoac_ipc_schema::ClockKind;
use spoac_roles::sim::{Pacing, SimOptions, SimRole};

/// Arguments of `spoac sim`.
#[derive(Debug, clap::Args)]
pub struct SimArgs {
    #[command(flatten)]
    group: super::GroupArg,
    #[command(flatten)]
    clock: super::ClockArg,
    /// With --clock virtual: hold tick 0 until a harness starts the clock
    /// (`sim/control` StartClock), so that its goal is set before time runs.
    #[arg(long)]
    hold: bool,
    /// Seed of the sensor noise and layout jitter: the same seed and commands give the same run.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Initial layout: make-drink, holding-cup, stacked, combined, or a variant spec such as
    /// `cups=2,stacked,juice=no,at=Stove,jitter=0.05,seed=7` (see spoac_sim::Variant).
    #[arg(long, default_value = "make-drink")]
    layout: String,
    /// Move the layout's objects by up to this many metres on their surfaces (seeded).
    #[arg(long, default_value_t = 0.0)]
    jitter: f32,
    /// Faults, e.g. `slip@20s,move:cup1:Sideboard@40s,hide:applejuice@10s-15s,block-door@0s`, or
    /// `weak-grip:left:cup:0.8@0s` (left-hand grasps of cups slip 8 times in 10).
    #[arg(long, default_value = "")]
    faults: String,
    /// Standard deviation of the detection noise (m).
    #[arg(long, default_value_t = 0.005)]
    noise: f32,
    /// Probability that a visible object is not detected in a frame.
    #[arg(long, default_value_t = 0.0)]
    dropout: f32,
    /// Probability that a detection names another object of its class (cup2 for cup1).
    #[arg(long, default_value_t = 0.0)]
    confusion: f32,
    /// Step at 30 Hz of wall-clock time (the default).
    #[arg(long, overrides_with = "no_realtime")]
    realtime: bool,
    /// Step once per received MotorCommand instead of on the wall clock.
    #[arg(long = "no-realtime", visible_alias = "lockstep", overrides_with = "realtime")]
    no_realtime: bool,
    /// Stop after this many ticks.
    #[arg(long)]
    max_ticks: Option<u64>,
}

/// Runs `spoac sim`.
pub fn run(args: SimArgs) -> anyhow::Result<ExitCode> {
    anyhow::ensure!(
        !(args.hold && args.clock.clock == ClockKind::Wall),
        "--hold holds a virtual clock: it needs --clock virtual"
    );
    let options = SimOptions {
        seed: args.seed,
        layout: args.layout,
        jitter_m: args.jitter,
        faults: args.faults,
        noise: args.noise,
        dropout: args.dropout,
        confusion: args.confusion,
        pacing: match args.clock.clock {
            ClockKind::Virtual => Pacing::Virtual { hold: args.hold },
            ClockKind::Wall if args.no_realtime && !args.realtime => Pacing::Lockstep,
            ClockKind::Wall => Pacing::Realtime,
        },
        max_ticks: args.max_ticks,
    };
    spoac_roles::run::<SimRole>(&args.group.group, options)?;
    Ok(ExitCode::SUCCESS)
}
