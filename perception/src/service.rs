//! The `spoac sim` process: the [`World`] as the robot of a process group.
//!
//! Publishes one [`SensorFrame`] per tick on `robot/sensors` and reads the newest
//! [`MotorCommand`] from `robot/commands`. Two pacings:
//! * [`Pacing::Realtime`] (default) — steps at 30 Hz of wall-clock time from
//!   absolute deadlines (`start + k · period`, so lateness never accumulates) and
//!   sleeps until the next one; a tick without a new command reuses the last one;
//! * [`Pacing::Lockstep`] — steps once for each command received, sleeping on the
//!   command topic's wake-up event in between (tests that must not depend on the
//!   wall clock); after 100 ms without a command it re-sends the current frame
//!   (same sequence number) so that a late subscriber is not left without one.
//!
//! Ground truth for end-to-end tests: one line of JSON ([`GroundTruth`]) on the
//! output when the process stops (SIGINT, SIGTERM, `max_ticks`) and whenever it
//! receives SIGUSR1. Every other line it prints starts with `sim ` (the
//! `sim ready: …` line once it publishes), so a reader takes the lines starting
//! with `{`. Nothing here is on the executive's hot path.

use core::sync::atomic::{AtomicBool, Ordering};
use core::time::Duration;
use std::io::Write;
use std::time::Instant;

use spoac_ipc_schema::services::{ROBOT_COMMANDS, ROBOT_SENSORS};
use spoac_ipc_schema::{
    InPlace, MotorCommand, PortError, Role, SensorFrame, TopicPublisher, Transport, TransportError,
};

use crate::fault::{FaultSchedule, FaultSpecError};
use crate::layout::{Layout, LayoutError};
use crate::truth::GroundTruth;
use crate::world::{TICK_HZ, World, WorldConfig, WorldError};

/// How the simulator paces its ticks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pacing {
    /// 30 Hz of wall-clock time.
    Realtime,
    /// One tick per received command.
    Lockstep,
}

/// What `spoac sim` was asked to do.
#[derive(Debug, Clone)]
pub struct SimOptions {
    /// Process group.
    pub group: String,
    /// Seed.
    pub seed: u64,
    /// Layout preset name.
    pub layout: String,
    /// Seeded jitter (m) of the layout's objects on their surfaces; 0 = the preset as is.
    pub jitter_m: f32,
    /// Fault spec (see [`FaultSchedule::parse`]).
    pub faults: String,
    /// Detection noise σ (m).
    pub noise: f32,
    /// Detection dropout probability.
    pub dropout: f32,
    /// Pacing.
    pub pacing: Pacing,
    /// Stop after this many ticks.
    pub max_ticks: Option<u64>,
}

impl Default for SimOptions {
    fn default() -> Self {
        SimOptions {
            group: "default".to_owned(),
            seed: 0,
            layout: "make-drink".to_owned(),
            jitter_m: 0.0,
            faults: String::new(),
            noise: 0.005,
            dropout: 0.0,
            pacing: Pacing::Realtime,
            max_ticks: None,
        }
    }
}

/// `spoac sim` failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// Unknown layout.
    #[error(transparent)]
    Layout(#[from] LayoutError),
    /// Bad `--faults`.
    #[error("bad --faults")]
    Faults(#[from] FaultSpecError),
    /// The world rejected the configuration.
    #[error(transparent)]
    World(#[from] WorldError),
    /// Opening the transport or a port.
    #[error(transparent)]
    Transport(#[from] TransportError),
    /// Sending or receiving.
    #[error("sending or receiving on a robot topic failed")]
    Port(#[from] PortError),
    /// Installing the signal handlers.
    #[error("cannot install signal handlers: {0}")]
    Signals(std::io::Error),
    /// Writing the ground truth.
    #[error("cannot write the ground truth: {0}")]
    Output(std::io::Error),
}

/// Why the simulator stopped, and what it did.
#[derive(Debug, Clone)]
pub struct SimReport {
    /// Ticks stepped.
    pub ticks: u64,
    /// Realtime ticks whose deadline had already passed when the tick was done.
    pub overruns: u64,
    /// Commands received.
    pub commands: u64,
    /// The final ground truth (also printed).
    pub truth: GroundTruth,
}

static STOP: AtomicBool = AtomicBool::new(false);
static DUMP: AtomicBool = AtomicBool::new(false);

extern "C" fn on_signal(signal: libc::c_int) {
    // Only atomic stores: async-signal-safe.
    if signal == libc::SIGUSR1 {
        DUMP.store(true, Ordering::SeqCst);
    } else {
        STOP.store(true, Ordering::SeqCst);
    }
}

/// Installs SIGINT/SIGTERM (stop) and SIGUSR1 (print the ground truth) handlers.
pub fn install_signals() -> Result<(), SimError> {
    for signal in [libc::SIGINT, libc::SIGTERM, libc::SIGUSR1] {
        // SAFETY: a zeroed sigaction is "no flags, empty mask"; the handler only
        // stores to atomics.
        let result = unsafe {
            let mut action: libc::sigaction = core::mem::zeroed();
            action.sa_sigaction = on_signal as extern "C" fn(libc::c_int) as libc::sighandler_t;
            libc::sigemptyset(&mut action.sa_mask);
            libc::sigaction(signal, &action, core::ptr::null_mut())
        };
        if result != 0 {
            return Err(SimError::Signals(std::io::Error::last_os_error()));
        }
    }
    Ok(())
}

/// Asks a running [`run`] in this process to stop (as SIGTERM does).
pub fn request_stop() {
    STOP.store(true, Ordering::SeqCst);
}

/// Builds the world `options` describe (no IPC).
pub fn build_world(options: &SimOptions) -> Result<World, SimError> {
    let mut layout = Layout::preset(&options.layout)?;
    if options.jitter_m > 0.0 {
        layout = layout.jittered(options.seed, options.jitter_m);
    }
    let config = WorldConfig {
        seed: options.seed,
        noise: options.noise,
        dropout: options.dropout,
        layout,
        faults: FaultSchedule::parse(&options.faults)?,
    };
    Ok(World::new(config)?)
}

fn publish(publisher: &TopicPublisher<SensorFrame>, world: &World) -> Result<(), PortError> {
    publisher.publish_in_place(|slot| {
        let frame = slot.write(SensorFrame::EMPTY);
        world.sense(frame);
        // SAFETY: the whole frame was written by `slot.write`.
        unsafe { InPlace::written() }
    })?;
    Ok(())
}

fn write_truth(out: &mut dyn Write, world: &World) -> Result<GroundTruth, SimError> {
    let truth = world.truth();
    writeln!(out, "{}", truth.to_json()).and_then(|()| out.flush()).map_err(SimError::Output)?;
    Ok(truth)
}

/// Runs the simulator until SIGINT/SIGTERM, [`request_stop`] or `max_ticks`;
/// writes the `sim ready` line and ground-truth lines to `out`. Install the signal
/// handlers first ([`install_signals`]) when running as a process.
pub fn run(options: &SimOptions, out: &mut dyn Write) -> Result<SimReport, SimError> {
    let mut world = build_world(options)?;
    let transport = Transport::open(&options.group, Role::Sim)?;
    let sensors = transport.publisher(&ROBOT_SENSORS)?;
    let commands = transport.subscriber(&ROBOT_COMMANDS)?;
    // Until the executive speaks: hold everything, the head where it is.
    let mut command = MotorCommand::HOLD;
    command.head = world.head();
    let mut received = 0u64;
    let mut overruns = 0u64;
    publish(&sensors, &world)?;
    writeln!(
        out,
        "sim ready: group {}, layout {}, seed {}, {}",
        options.group,
        world.layout_name(),
        options.seed,
        match options.pacing {
            Pacing::Realtime => "realtime 30 Hz",
            Pacing::Lockstep => "lockstep",
        }
    )
    .and_then(|()| out.flush())
    .map_err(SimError::Output)?;
    tracing::info!(group = %options.group, layout = world.layout_name(), seed = options.seed, "sim running");

    let period = Duration::from_nanos(1_000_000_000 / u64::from(TICK_HZ));
    let start = Instant::now();
    let mut deadline_index = 0u32;
    let done = |world: &World| STOP.load(Ordering::SeqCst) || options.max_ticks.is_some_and(|m| world.tick() >= m);
    while !done(&world) {
        if DUMP.swap(false, Ordering::SeqCst) {
            write_truth(out, &world)?;
        }
        match options.pacing {
            Pacing::Realtime => {
                if let Some(sample) = commands.latest()? {
                    command = *sample;
                    received += 1;
                }
                world.step(&command);
                publish(&sensors, &world)?;
                deadline_index = deadline_index.saturating_add(1);
                let deadline = start + period * deadline_index;
                let now = Instant::now();
                if deadline > now {
                    std::thread::sleep(deadline - now);
                } else {
                    overruns += 1;
                }
            }
            Pacing::Lockstep => {
                // A signal interrupts the wait: look at the flags again.
                let woken = match commands.wait(Duration::from_millis(100)) {
                    Ok(woken) => woken,
                    Err(PortError::Wait(_)) => true,
                    Err(e) => return Err(e.into()),
                };
                if !woken {
                    // Idle: send the current frame again (same sequence) so that a
                    // subscriber that connected after the last send gets it; the
                    // publisher only hands its history to new subscribers when it sends.
                    publish(&sensors, &world)?;
                }
                while let Some(sample) = commands.receive()? {
                    command = *sample;
                    received += 1;
                    world.step(&command);
                    publish(&sensors, &world)?;
                    if done(&world) {
                        break;
                    }
                }
            }
        }
    }
    let truth = write_truth(out, &world)?;
    tracing::info!(ticks = world.tick(), overruns, commands = received, "sim stopped");
    Ok(SimReport { ticks: world.tick(), overruns, commands: received, truth })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_options_are_reported_before_any_ipc() {
        let options = SimOptions { layout: "breakfast".into(), ..SimOptions::default() };
        assert!(matches!(build_world(&options), Err(SimError::Layout(_))));
        let options = SimOptions { faults: "slip@soon".into(), ..SimOptions::default() };
        let err = build_world(&options).unwrap_err();
        assert!(matches!(&err, SimError::Faults(e) if e.column == 6), "{err}");
        let options = SimOptions { dropout: 2.0, ..SimOptions::default() };
        assert!(matches!(build_world(&options), Err(SimError::World(_))));
    }

    #[test]
    fn jitter_moves_the_objects_deterministically() {
        let plain = build_world(&SimOptions::default()).unwrap();
        let options = SimOptions { jitter_m: 0.05, seed: 9, ..SimOptions::default() };
        let a = build_world(&options).unwrap();
        let b = build_world(&options).unwrap();
        assert_eq!(a.object_position("cup1"), b.object_position("cup1"));
        assert_ne!(a.object_position("cup1"), plain.object_position("cup1"));
    }
}
