//! Virtual time between processes ([`spoac_ipc_schema::clock`]): the sim's side
//! ([`Conductor`]: publishes each phase of a tick and waits for the participants
//! in it) and a participant's side ([`ClockFollower`]: the executive's I/O
//! thread, the planner).
//!
//! Waiting here is waiting for another process to finish its part of a tick,
//! never sleeping for time: the wake-up events of the clock services end each
//! wait, and the bounded waits only let a waiter look at its stop flag, deliver
//! the clock's history to a participant that joined late and notice one that
//! died.

use core::sync::atomic::{AtomicBool, Ordering};
use core::time::Duration;
use std::time::Instant;

use spoac_ipc_schema::services::{
    CEA_SNAPSHOT, CLOCK_EXECUTIVE, CLOCK_HOLD, CLOCK_PLANNER, CLOCK_RECORDER, CLOCK_TICK, ROBOT_SENSORS,
};
use spoac_ipc_schema::{
    ClockAck, ClockHold, ClockKind, ClockMismatch, ClockPhase, ClockTick, Name, PortError, TopicPublisher,
    TopicSubscriber, Transport, TransportError, cleanup_dead_nodes,
};

/// How long one wait for an ack lasts before the conductor looks again at the
/// stop flag and at who is still there.
pub const ACK_WAIT: Duration = Duration::from_millis(20);
/// A participant that has not answered a phase for this long is checked for
/// being alive (its node dead → it leaves the barrier).
pub const LIVENESS_AFTER: Duration = Duration::from_millis(200);

/// Who answers a phase.
const fn participant(phase: ClockPhase) -> &'static str {
    match phase {
        ClockPhase::Act => "executive",
        ClockPhase::Think => "planner",
        ClockPhase::Record => "recorder",
    }
}

/// What the conductor saw of its participants.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ConductorStats {
    /// Phases a participant answered.
    pub acks: u64,
    /// Phases run with nobody to wait for.
    pub absent: u64,
    /// Times a participant left the barrier because its process died.
    pub left: u64,
    /// Times the supervisor held the clock (while a process it restarted was away).
    pub holds: u64,
    /// Wall time the clock stood held, in all (ms).
    pub held_ms: u64,
}

/// No hold: what the conductor starts from.
const NO_HOLD: ClockHold = ClockHold { sequence: 0, from_ns: ClockHold::NONE, process: Name::EMPTY };

/// The sim's end of virtual time.
pub struct Conductor {
    ticks: TopicPublisher<ClockTick>,
    executive: TopicSubscriber<ClockAck>,
    planner: TopicSubscriber<ClockAck>,
    recorder: TopicSubscriber<ClockAck>,
    /// The supervisor's holds.
    holds: TopicSubscriber<ClockHold>,
    /// The newest hold.
    hold: ClockHold,
    /// Whether each participant was in the barrier at its last phase (to log joins and leaves once).
    present: [bool; 3],
    stats: ConductorStats,
}

impl core::fmt::Debug for Conductor {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Conductor").field("present", &self.present).field("stats", &self.stats).finish()
    }
}

impl Conductor {
    /// Opens the clock's ports. Call before `robot/sensors` is opened, so that a
    /// participant that sees the sim's frames also sees its clock.
    pub fn open(transport: &Transport) -> Result<Conductor, TransportError> {
        Ok(Conductor {
            ticks: transport.publisher(&CLOCK_TICK)?,
            executive: transport.subscriber(&CLOCK_EXECUTIVE)?,
            planner: transport.subscriber(&CLOCK_PLANNER)?,
            recorder: transport.subscriber(&CLOCK_RECORDER)?,
            holds: transport.subscriber(&CLOCK_HOLD)?,
            hold: NO_HOLD,
            present: [false; 3],
            stats: ConductorStats::default(),
        })
    }

    /// What it saw so far.
    pub fn stats(&self) -> ConductorStats {
        self.stats
    }

    /// Runs the phases of tick `tick` (virtual time `now_ns`): returns once the
    /// executive, then the planner, then a recorder are done with it, each that
    /// is in the barrier, or when `stop` is set (`false`). A supervisor's hold
    /// on `now_ns` is waited out first.
    pub fn run_tick(&mut self, tick: u64, now_ns: u64, stop: &AtomicBool) -> Result<bool, PortError> {
        if !self.wait_out_hold(tick, now_ns, stop)? {
            return Ok(false);
        }
        for phase in [ClockPhase::Act, ClockPhase::Think, ClockPhase::Record] {
            if !self.phase(ClockTick { tick, now_ns, phase }, stop)? {
                return Ok(false);
            }
        }
        Ok(true)
    }

    /// Takes the newest hold the supervisor published.
    fn read_hold(&mut self) -> Result<(), PortError> {
        while let Some(hold) = self.holds.receive()? {
            self.hold = *hold;
        }
        Ok(())
    }

    /// Returns once no hold covers `now_ns` (a newer sample lifted it, or the
    /// supervisor is gone), or `false` when `stop` is set.
    fn wait_out_hold(&mut self, tick: u64, now_ns: u64, stop: &AtomicBool) -> Result<bool, PortError> {
        self.read_hold()?;
        if !self.hold.holds(now_ns) {
            return Ok(true);
        }
        let held = Instant::now();
        self.stats.holds += 1;
        tracing::info!(
            tick,
            process = self.hold.process.as_str(),
            "clock: held while the supervisor restarts a process"
        );
        let mut since = Instant::now();
        let lifted = loop {
            if self.holds.publishers() == 0 {
                tracing::info!(tick, "clock: the supervisor is gone; its hold is lifted");
                self.hold = NO_HOLD;
                break true;
            }
            self.read_hold()?;
            if !self.hold.holds(now_ns) {
                break true;
            }
            if stop.load(Ordering::SeqCst) {
                break false;
            }
            match self.holds.wait(ACK_WAIT) {
                Ok(_) | Err(PortError::Wait(_)) => {}
                Err(e) => return Err(e),
            }
            if since.elapsed() >= LIVENESS_AFTER {
                cleanup_dead_nodes();
                since = Instant::now();
            }
        };
        let took = held.elapsed();
        self.stats.held_ms += took.as_millis() as u64;
        tracing::info!(tick, wall_ms = took.as_millis() as u64, "clock: the hold is lifted");
        Ok(lifted)
    }

    fn phase(&mut self, sample: ClockTick, stop: &AtomicBool) -> Result<bool, PortError> {
        let index = sample.phase as usize;
        let acks = match sample.phase {
            ClockPhase::Act => &self.executive,
            ClockPhase::Think => &self.planner,
            ClockPhase::Record => &self.recorder,
        };
        // Answers to earlier phases (a participant that rejoined) mean nothing now.
        while acks.receive()?.is_some() {}
        self.ticks.publish(sample)?;
        let mut since = Instant::now();
        loop {
            if acks.publishers() == 0 {
                if self.present[index] {
                    tracing::info!(
                        tick = sample.tick,
                        "clock: the {} left; time goes on without it",
                        participant(sample.phase)
                    );
                }
                self.present[index] = false;
                self.stats.absent += 1;
                return Ok(true);
            }
            if !self.present[index] {
                tracing::info!(tick = sample.tick, "clock: the {} joined", participant(sample.phase));
                self.present[index] = true;
            }
            while let Some(ack) = acks.receive()? {
                if ack.tick == sample.tick && ack.phase == sample.phase {
                    self.stats.acks += 1;
                    return Ok(true);
                }
            }
            if stop.load(Ordering::SeqCst) {
                return Ok(false);
            }
            match acks.wait(ACK_WAIT) {
                Ok(true) => continue,
                // A signal: look at the stop flag again.
                Ok(false) | Err(PortError::Wait(_)) => {}
                Err(e) => return Err(e),
            }
            // A participant that subscribed after the publish gets the sample
            // (its history) only when the publisher connects it.
            self.ticks.update_connections()?;
            if since.elapsed() >= LIVENESS_AFTER {
                let cleaned = cleanup_dead_nodes();
                if cleaned.cleaned > 0 && acks.publishers() == 0 {
                    self.stats.left += 1;
                }
                since = Instant::now();
            }
        }
    }
}

/// How long a sim that starts in a group with an executive waits for the
/// executive's newest snapshot (its time) before it starts time at 0.
pub const TAKE_UP_WAIT: Duration = Duration::from_millis(500);

/// The virtual time (ns) of the newest tick the group's executive ran, if the
/// group has an executive that shows it within [`TAKE_UP_WAIT`]: a sim restarted
/// in a running virtual-time group continues from there, so that time never goes
/// back for the processes that outlived the old sim. `None` in a group without
/// an executive (a first start).
pub fn group_time_ns(transport: &Transport) -> Result<Option<u64>, TransportError> {
    if transport.publishers(&CEA_SNAPSHOT) == 0 {
        return Ok(None);
    }
    let snapshots = transport.subscriber(&CEA_SNAPSHOT)?;
    let since = Instant::now();
    // The executive's I/O thread connects a new subscriber (and hands it the
    // newest snapshot) each time it waits for a tick that does not come.
    while since.elapsed() < TAKE_UP_WAIT {
        match snapshots.receive() {
            Ok(Some(snapshot)) => return Ok(Some(snapshot.timestamp_ns)),
            Ok(None) => {}
            Err(e) => {
                tracing::warn!("sim: reading the executive's time failed ({e}); time starts at 0");
                return Ok(None);
            }
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    Ok(None)
}

/// A participant's end of virtual time: the clock's ticks of its phase, and its acks.
pub struct ClockFollower {
    acks: TopicPublisher<ClockAck>,
    ticks: TopicSubscriber<ClockTick>,
    phase: ClockPhase,
}

impl core::fmt::Debug for ClockFollower {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("ClockFollower").field("phase", &self.phase).finish_non_exhaustive()
    }
}

impl ClockFollower {
    /// Joins the barrier for `phase` (the executive acts, the planner thinks, a
    /// recorder records).
    pub fn open(transport: &Transport, phase: ClockPhase) -> Result<ClockFollower, TransportError> {
        let acks = match phase {
            ClockPhase::Act => transport.publisher(&CLOCK_EXECUTIVE)?,
            ClockPhase::Think => transport.publisher(&CLOCK_PLANNER)?,
            ClockPhase::Record => transport.publisher(&CLOCK_RECORDER)?,
        };
        Ok(ClockFollower { acks, ticks: transport.subscriber(&CLOCK_TICK)?, phase })
    }

    /// The next tick of this participant's phase, if one comes within `timeout`.
    pub fn next(&self, timeout: Duration) -> Result<Option<ClockTick>, PortError> {
        for attempt in 0..2 {
            while let Some(sample) = self.ticks.receive()? {
                if sample.phase == self.phase {
                    return Ok(Some(*sample));
                }
            }
            if attempt == 0 {
                match self.ticks.wait(timeout) {
                    Ok(_) | Err(PortError::Wait(_)) => {}
                    Err(e) => return Err(e),
                }
            }
        }
        Ok(None)
    }

    /// Done with `tick`.
    pub fn ack(&self, tick: &ClockTick) -> Result<(), PortError> {
        self.acks.publish(ClockAck { tick: tick.tick, phase: tick.phase })?;
        Ok(())
    }
}

/// Checks that a role started with `clock` is in a group on the same clock, as
/// far as the group shows it now: a sim on virtual time publishes `clock/tick`;
/// one on the wall clock publishes frames without it. Nothing running yet says
/// nothing (the role's own clock decides).
pub fn check_group_clock(transport: &Transport, role: &'static str, clock: ClockKind) -> Result<(), ClockMismatch> {
    let clock_publishers = transport.publishers(&CLOCK_TICK);
    let frames = transport.publishers(&ROBOT_SENSORS);
    let mismatch = |group_clock, evidence| ClockMismatch {
        role,
        group: transport.group().to_owned(),
        started: clock,
        group_clock,
        evidence,
    };
    match clock {
        ClockKind::Wall if clock_publishers > 0 => Err(mismatch(ClockKind::Virtual, "its sim publishes clock/tick")),
        ClockKind::Virtual if clock_publishers == 0 && frames > 0 => {
            Err(mismatch(ClockKind::Wall, "its sim publishes robot/sensors without clock/tick"))
        }
        _ => Ok(()),
    }
}

/// The sim's check: a wall-clock sim refuses a group whose executive or planner
/// waits for virtual time, a virtual one refuses an executive that publishes
/// without being in the barrier.
pub fn check_sim_clock(transport: &Transport, clock: ClockKind) -> Result<(), ClockMismatch> {
    let waiting = transport.publishers(&CLOCK_EXECUTIVE)
        + transport.publishers(&CLOCK_PLANNER)
        + transport.publishers(&CLOCK_RECORDER);
    let executive = transport.publishers(&CEA_SNAPSHOT);
    let mismatch = |group_clock, evidence| ClockMismatch {
        role: "sim",
        group: transport.group().to_owned(),
        started: clock,
        group_clock,
        evidence,
    };
    match clock {
        ClockKind::Wall if waiting > 0 => {
            Err(mismatch(ClockKind::Virtual, "its executive, planner or recorder waits on clock/tick"))
        }
        ClockKind::Virtual if executive > 0 && waiting == 0 => {
            Err(mismatch(ClockKind::Wall, "its executive publishes cea/snapshot without joining the clock"))
        }
        _ => Ok(()),
    }
}
