//! The `spoac sim` role: the [`World`] as the robot of a process group.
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
//! is asked for a report (SIGUSR1, [`shutdown::take_report_request`]). Every other
//! line it prints starts with `sim ` (the `sim ready: …` line once it publishes
//! its first frame), so a reader takes the lines starting with `{`. Nothing here
//! is on the executive's hot path.
//!
//! Test harnesses (the soak driver) use `sim/control` ([`SimRequest`]): reset the
//! kitchen to another layout or variant without restarting the process (the clock
//! and the frames' sequence numbers run on), schedule faults relative to now, and
//! read the ground truth. Requests are served between ticks; a rejected request
//! changes nothing and says why.

use core::sync::atomic::{AtomicBool, Ordering};
use core::time::Duration;
use std::io::Write;
use std::time::Instant;

use spoac_ipc_schema::docs::{self, SimRequest, SimResponse};
use spoac_ipc_schema::keys;
use spoac_ipc_schema::services::{ROBOT_COMMANDS, ROBOT_SENSORS, SIM_CONTROL};
use spoac_ipc_schema::{
    ClockKind, ClockMismatch, InPlace, MotorCommand, PortError, RpcServer, SensorFrame, TopicPublisher,
    TopicSubscriber, Transport, TransportError, respond_bytes, shutdown,
};

use spoac_sim::GroundTruth;
use spoac_sim::{FaultSchedule, FaultSpecError};
use spoac_sim::{Layout, LayoutError};
use spoac_sim::{TICK_HZ, World, WorldConfig, WorldError};

use crate::clock::{Conductor, ConductorStats, check_sim_clock, group_time_ns};
use crate::role::Role;

/// How the simulator paces its ticks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pacing {
    /// 30 Hz of wall-clock time.
    Realtime,
    /// One tick per received command.
    Lockstep,
    /// Virtual time, in lockstep with the executive and the planner.
    Virtual {
        /// Tick 0 waits for a [`SimRequest::StartClock`].
        hold: bool,
    },
}

impl Pacing {
    /// The clock this pacing gives the group.
    pub const fn clock(self) -> ClockKind {
        match self {
            Pacing::Realtime | Pacing::Lockstep => ClockKind::Wall,
            Pacing::Virtual { .. } => ClockKind::Virtual,
        }
    }
}

/// What `spoac sim` was asked to do.
#[derive(Debug, Clone)]
pub struct SimOptions {
    /// Seed.
    pub seed: u64,
    /// Layout preset name or variant spec ([`Layout::from_spec`]).
    pub layout: String,
    /// Seeded jitter (m) of the layout's objects on their surfaces; 0 = the preset as is.
    pub jitter_m: f32,
    /// Fault spec (see [`FaultSchedule::parse`]).
    pub faults: String,
    /// Detection noise σ (m).
    pub noise: f32,
    /// Detection dropout probability.
    pub dropout: f32,
    /// Identity-confusion probability (a detection names another object of its class).
    pub confusion: f32,
    /// Pacing.
    pub pacing: Pacing,
    /// Stop after this many ticks.
    pub max_ticks: Option<u64>,
}

impl Default for SimOptions {
    fn default() -> Self {
        SimOptions {
            seed: 0,
            layout: "make-drink".to_owned(),
            jitter_m: 0.0,
            faults: String::new(),
            noise: 0.005,
            dropout: 0.0,
            confusion: 0.0,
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
    /// Writing the ground truth.
    #[error("cannot write the ground truth")]
    Output(#[source] std::io::Error),
    /// The group runs on another clock.
    #[error(transparent)]
    Clock(#[from] ClockMismatch),
}

/// What the simulator did.
#[derive(Debug, Clone)]
pub struct SimReport {
    /// Ticks stepped.
    pub ticks: u64,
    /// Realtime ticks whose deadline had already passed when the tick was done.
    pub overruns: u64,
    /// Commands received.
    pub commands: u64,
    /// Virtual time: what the conductor saw of its participants.
    pub clock: Option<ConductorStats>,
    /// The final ground truth (also printed).
    pub truth: GroundTruth,
}

impl core::fmt::Display for SimReport {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "{} ticks, {} overruns, {} commands", self.ticks, self.overruns, self.commands)?;
        if let Some(clock) = self.clock {
            write!(
                f,
                ", virtual time: {} acks, {} phases without a participant, {} left, held {} times ({} ms)",
                clock.acks, clock.absent, clock.left, clock.holds, clock.held_ms
            )?;
        }
        Ok(())
    }
}

/// The world configuration `options` describe (no IPC).
pub fn world_config(options: &SimOptions) -> Result<WorldConfig, SimError> {
    let mut layout = Layout::from_spec(&options.layout)?;
    if options.jitter_m > 0.0 {
        layout = layout.jittered(options.seed, options.jitter_m);
    }
    Ok(WorldConfig {
        seed: options.seed,
        noise: options.noise,
        dropout: options.dropout,
        confusion: options.confusion,
        layout,
        faults: FaultSchedule::parse(&options.faults)?,
    })
}

/// Builds the world `options` describe (no IPC).
pub fn build_world(options: &SimOptions) -> Result<World, SimError> {
    Ok(World::new(world_config(options)?)?)
}

/// Serves one `sim/control` request on `world`; `command` is the motor command the
/// sim applies until the next one arrives (a reset holds the robot still);
/// `held` is whether a virtual clock still waits to start.
fn control(world: &mut World, command: &mut MotorCommand, held: &mut bool, request: &SimRequest) -> SimResponse {
    match request {
        SimRequest::StartClock => {
            *held = false;
            SimResponse::Done { tick: world.tick() }
        }
        SimRequest::Reset { layout, seed, noise_m, dropout, faults } => {
            let options = SimOptions {
                seed: *seed,
                layout: layout.clone(),
                faults: faults.clone(),
                noise: *noise_m,
                dropout: *dropout,
                ..SimOptions::default()
            };
            let result = world_config(&options).and_then(|config| Ok(world.reset(config)?));
            match result {
                Ok(()) => {
                    *command = MotorCommand::HOLD;
                    command.head = world.head();
                    tracing::info!(layout = %layout, seed, tick = world.tick(), "sim reset");
                    SimResponse::Done { tick: world.tick() }
                }
                Err(e) => SimResponse::Error(format!("reset refused: {}", crate::error_chain(&e))),
            }
        }
        SimRequest::Inject { faults } => {
            let result = FaultSchedule::parse(faults)
                .map_err(SimError::from)
                .and_then(|schedule| Ok(world.schedule(&schedule)?));
            match result {
                Ok(()) => SimResponse::Done { tick: world.tick() },
                Err(e) => SimResponse::Error(format!("faults {faults:?} refused: {}", crate::error_chain(&e))),
            }
        }
        SimRequest::Truth => SimResponse::Truth { tick: world.tick(), json: world.truth().to_json() },
    }
}

/// Asking the sim over `sim/control` failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimControlError {
    /// The client could not be opened.
    #[error(transparent)]
    Transport(#[from] TransportError),
    /// Sending or receiving failed.
    #[error(transparent)]
    Port(#[from] PortError),
    /// The request or the answer could not be (de)coded.
    #[error(transparent)]
    Codec(#[from] docs::CodecError),
    /// Nobody answered.
    #[error("no answer from `spoac sim` in group {group:?} within {timeout:?} (is it running?)")]
    NoAnswer {
        /// The group asked.
        group: String,
        /// How long it waited.
        timeout: Duration,
    },
}

/// A client of a group's `sim/control` (soak driver, tests). Cold path.
pub struct SimControl {
    client: spoac_ipc_schema::RpcClient<[u8], [u8]>,
    group: String,
}

impl core::fmt::Debug for SimControl {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("SimControl").field("group", &self.group).finish_non_exhaustive()
    }
}

impl SimControl {
    /// Opens the client (no sim needs to run yet).
    pub fn open(transport: &Transport) -> Result<SimControl, SimControlError> {
        Ok(SimControl { client: transport.byte_client(&SIM_CONTROL)?, group: transport.group().to_owned() })
    }

    /// Sims that answer (0: no sim runs on this host).
    pub fn servers(&self) -> usize {
        self.client.servers()
    }

    /// Sends `request` and waits for the answer at most `timeout`. Not resent: a
    /// reset must not happen twice because an answer was slow.
    pub fn ask(&self, request: &SimRequest, timeout: Duration) -> Result<SimResponse, SimControlError> {
        let bytes = docs::encode(request)?;
        let pending = self.client.request_bytes(&bytes)?;
        match spoac_ipc_schema::wait_response_bytes(&pending, timeout)? {
            Some(response) => Ok(docs::decode(response.payload())?),
            None => Err(SimControlError::NoAnswer { group: self.group.clone(), timeout }),
        }
    }

    /// Sends raw bytes (for tests of undecodable requests).
    pub fn ask_raw(&self, bytes: &[u8], timeout: Duration) -> Result<SimResponse, SimControlError> {
        let pending = self.client.request_bytes(bytes)?;
        match spoac_ipc_schema::wait_response_bytes(&pending, timeout)? {
            Some(response) => Ok(docs::decode(response.payload())?),
            None => Err(SimControlError::NoAnswer { group: self.group.clone(), timeout }),
        }
    }
}

/// Answers every waiting `sim/control` request; returns whether the world was reset.
fn serve_control(
    server: &RpcServer<[u8], [u8]>,
    world: &mut World,
    command: &mut MotorCommand,
    held: &mut bool,
) -> Result<bool, PortError> {
    let mut reset = false;
    while let Some(request) = server.receive_bytes()? {
        let response = match docs::decode::<SimRequest>(request.payload()) {
            Ok(asked) => {
                reset |= matches!(asked, SimRequest::Reset { .. });
                control(world, command, held, &asked)
            }
            Err(e) => SimResponse::Error(format!("undecodable sim/control request: {e}")),
        };
        match docs::encode(&response) {
            Ok(bytes) => respond_bytes(&request, &bytes)?,
            Err(e) => tracing::warn!("sim/control: cannot encode the answer: {e}"),
        }
    }
    server.clear_wakeups()?;
    Ok(reset)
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

/// The `spoac sim` process: the world and its three ports.
pub struct SimRole {
    world: World,
    sensors: TopicPublisher<SensorFrame>,
    commands: TopicSubscriber<MotorCommand>,
    control: RpcServer<[u8], [u8]>,
    /// The motor command applied until the next one arrives.
    command: MotorCommand,
    group: String,
    seed: u64,
    pacing: Pacing,
    max_ticks: Option<u64>,
    /// Virtual time: the clock's ports.
    conductor: Option<Conductor>,
    /// Virtual time: tick 0 still waits for a start.
    held: bool,
}

impl core::fmt::Debug for SimRole {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("SimRole")
            .field("group", &self.group)
            .field("tick", &self.world.tick())
            .field("pacing", &self.pacing)
            .finish_non_exhaustive()
    }
}

impl Role for SimRole {
    const NAME: &'static str = "sim";
    const TRANSPORT: spoac_ipc_schema::Role = spoac_ipc_schema::Role::Sim;
    type Options = SimOptions;
    type Summary = SimReport;
    type Error = SimError;

    /// Builds the world (bad options are refused here), opens the ports and
    /// publishes the first frame.
    fn open(options: SimOptions, transport: &Transport) -> Result<SimRole, SimError> {
        let mut world = build_world(&options)?;
        check_sim_clock(transport, options.pacing.clock())?;
        // The clock before the frames: whoever sees frames sees the clock too.
        let conductor = match options.pacing {
            Pacing::Virtual { .. } => Some(Conductor::open(transport)?),
            _ => None,
        };
        let mut held = matches!(options.pacing, Pacing::Virtual { hold: true });
        if conductor.is_some()
            && let Some(time_ns) = group_time_ns(transport)?
        {
            // A restart in a running group: its time goes on from the executive's
            // newest tick, and nobody is there to start a held clock again.
            world.continue_from(World::tick_at(time_ns) + 1);
            held = false;
            tracing::info!(tick = world.tick(), "sim: taking up the group's virtual time");
        }
        let sensors = transport.publisher(&ROBOT_SENSORS)?;
        let commands = transport.subscriber(&ROBOT_COMMANDS)?;
        let control = transport.byte_server(&SIM_CONTROL)?;
        // Until the executive speaks: hold everything, the head where it is.
        let mut command = MotorCommand::HOLD;
        command.head = world.head();
        publish(&sensors, &world)?;
        tracing::info!(group = %transport.group(), layout = world.layout_name(), seed = options.seed, "sim running");
        Ok(SimRole {
            world,
            sensors,
            commands,
            control,
            command,
            group: transport.group().to_owned(),
            seed: options.seed,
            pacing: options.pacing,
            max_ticks: options.max_ticks,
            conductor,
            held,
        })
    }

    fn ready_detail(&self) -> String {
        let pacing = match self.pacing {
            Pacing::Realtime => format!("realtime {TICK_HZ} Hz"),
            Pacing::Lockstep => "lockstep".to_owned(),
            Pacing::Virtual { hold: false } => "virtual time".to_owned(),
            Pacing::Virtual { hold: true } => "virtual time, held until started".to_owned(),
        };
        format!("group {}, layout {}, seed {}, {pacing}", self.group, self.world.layout_name(), self.seed)
    }

    /// Serves, printing ground-truth lines on standard output.
    fn serve(self, stop: &AtomicBool) -> Result<SimReport, SimError> {
        self.serve_to(stop, &mut std::io::stdout())
    }
}

impl SimRole {
    /// Runs the simulator until `stop`, or `max_ticks`; writes the ground-truth
    /// lines to `out` (on a report request and at the end).
    pub fn serve_to(mut self, stop: &AtomicBool, out: &mut dyn Write) -> Result<SimReport, SimError> {
        let mut received = 0u64;
        let mut overruns = 0u64;
        let period = Duration::from_nanos(keys::TICK_NS);
        let start = Instant::now();
        let mut deadline_index = 0u32;
        while !self.done(stop) {
            if shutdown::take_report_request() {
                write_truth(out, &self.world)?;
            }
            match self.pacing {
                Pacing::Realtime => {
                    received += self.realtime_tick()?;
                    deadline_index = deadline_index.saturating_add(1);
                    let deadline = start + period * deadline_index;
                    let now = Instant::now();
                    if deadline > now {
                        std::thread::sleep(deadline - now);
                    } else {
                        overruns += 1;
                    }
                }
                Pacing::Lockstep => received += self.lockstep_ticks(stop)?,
                Pacing::Virtual { .. } => received += self.virtual_tick(stop)?,
            }
        }
        let truth = write_truth(out, &self.world)?;
        let ticks = self.world.tick();
        let clock = self.conductor.as_ref().map(Conductor::stats);
        tracing::info!(ticks, overruns, commands = received, "sim stopped");
        Ok(SimReport { ticks, overruns, commands: received, clock, truth })
    }

    fn done(&self, stop: &AtomicBool) -> bool {
        stop.load(Ordering::SeqCst) || self.max_ticks.is_some_and(|m| self.world.tick() >= m)
    }

    /// One wall-clock tick: the newest command, `sim/control`, a step, a frame.
    /// Returns how many commands arrived (0 or 1).
    fn realtime_tick(&mut self) -> Result<u64, SimError> {
        let mut received = 0;
        if let Some(sample) = self.commands.latest()? {
            self.command = *sample;
            received = 1;
        }
        serve_control(&self.control, &mut self.world, &mut self.command, &mut self.held)?;
        self.world.step(&self.command);
        publish(&self.sensors, &self.world)?;
        Ok(received)
    }

    /// One virtual tick: the executive's and the planner's phase of the current
    /// frame, then the newest command, `sim/control`, a step, the next frame.
    /// Held (before the start): only `sim/control`, and the current frame again
    /// for late subscribers. Returns how many commands arrived (0 or 1).
    fn virtual_tick(&mut self, stop: &AtomicBool) -> Result<u64, SimError> {
        let Some(conductor) = self.conductor.as_mut() else { return Ok(0) };
        if self.held {
            serve_control(&self.control, &mut self.world, &mut self.command, &mut self.held)?;
            if self.held {
                match self.control.wait(Duration::from_millis(20)) {
                    Ok(_) | Err(PortError::Wait(_)) => {}
                    Err(e) => return Err(e.into()),
                }
                self.sensors.update_connections()?;
            }
            return Ok(0);
        }
        if !conductor.run_tick(self.world.tick(), self.world.time_ns(), stop)? {
            return Ok(0);
        }
        let mut received = 0;
        if let Some(sample) = self.commands.latest()? {
            self.command = *sample;
            received = 1;
        }
        serve_control(&self.control, &mut self.world, &mut self.command, &mut self.held)?;
        self.world.step(&self.command);
        publish(&self.sensors, &self.world)?;
        Ok(received)
    }

    /// Waits for commands and steps once for each; returns how many arrived.
    fn lockstep_ticks(&mut self, stop: &AtomicBool) -> Result<u64, SimError> {
        // A signal interrupts the wait: look at the flags again.
        let woken = match self.commands.wait(Duration::from_millis(100)) {
            Ok(woken) => woken,
            Err(PortError::Wait(_)) => true,
            Err(e) => return Err(e.into()),
        };
        if serve_control(&self.control, &mut self.world, &mut self.command, &mut self.held)? || !woken {
            // Idle or reset: send the current frame (again: same sequence) so
            // that a subscriber that connected after the last send gets it; the
            // publisher only hands its history to new subscribers when it sends.
            publish(&self.sensors, &self.world)?;
        }
        let mut received = 0;
        while let Some(sample) = self.commands.receive()? {
            self.command = *sample;
            received += 1;
            self.world.step(&self.command);
            publish(&self.sensors, &self.world)?;
            if self.done(stop) {
                break;
            }
        }
        Ok(received)
    }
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
