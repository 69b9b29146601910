//! A virtual-time group's supervisor keeps restarts on the group's clock.
//!
//! On the wall clock a restart's backoff and the restarted process's start-up
//! cost the robot that much time. On virtual time the sim runs as fast as the
//! CPUs allow, so the same wall-clock restart would cost minutes of robot time
//! (90× real time in a release build). So the supervisor of a virtual group
//! follows the group's time (`clock/tick`), waits out a backoff in robot time,
//! and holds the clock (`clock/hold`, see [`spoac_ipc_schema::ClockHold`]) from
//! the end of the backoff until the restarted process is ready: the process is
//! away for its backoff of robot time, as it would be on a robot, plus the
//! time the supervisor takes to see the death (at most a [`POLL_INTERVAL`] of
//! wall time).
//!
//! The sim owns the clock, so a restart of the sim itself stays on the wall
//! clock and holds nothing; so does every restart while no sim ticks
//! ([`CLOCK_STALL`]).
//!
//! [`POLL_INTERVAL`]: super::POLL_INTERVAL

use std::time::{Duration, Instant};

use spoac_ipc_schema::services::{CLOCK_HOLD, CLOCK_TICK};
use spoac_ipc_schema::{ClockHold, ClockTick, Name, Role, TopicPublisher, TopicSubscriber, Transport, TransportError};

/// A clock whose ticks have not advanced for this long (wall time) is taken as
/// stopped: restarts fall back to the wall clock.
pub const CLOCK_STALL: Duration = Duration::from_secs(2);
/// A backoff in robot time is over once the group's newest tick is this close
/// to its end: the clock holds at the end itself, so the tick at or after it
/// never comes until the hold is lifted (more than a tick period of 33 ms).
pub const DUE_SLACK_NS: u64 = 100_000_000;

/// The supervisor's end of `clock/tick` and `clock/hold`.
pub(super) struct ClockHolder {
    ticks: TopicSubscriber<ClockTick>,
    hold: TopicPublisher<ClockHold>,
    /// The newest group time seen, and when (wall) it last advanced.
    now: Option<(u64, Instant)>,
    /// What was published last (`from_ns`, process).
    published: Option<(u64, String)>,
    sequence: u64,
    _transport: Transport,
}

impl ClockHolder {
    /// Opens the ports as `spoac/<group>/supervisor`.
    pub(super) fn open(group: &str) -> Result<ClockHolder, TransportError> {
        let transport = Transport::open(group, Role::Supervisor)?;
        Ok(ClockHolder {
            ticks: transport.subscriber(&CLOCK_TICK)?,
            hold: transport.publisher(&CLOCK_HOLD)?,
            now: None,
            published: None,
            sequence: 0,
            _transport: transport,
        })
    }

    /// The group's virtual time now, while its sim ticks (`None`: no clock,
    /// or one that stood still for [`CLOCK_STALL`] without a hold of ours).
    pub(super) fn group_time(&mut self, wall: Instant) -> Option<u64> {
        loop {
            match self.ticks.receive() {
                Ok(Some(tick)) => {
                    if self.now.is_none_or(|(ns, _)| tick.now_ns > ns) {
                        self.now = Some((tick.now_ns, wall));
                    }
                }
                Ok(None) => break,
                Err(e) => {
                    tracing::warn!("supervisor: reading clock/tick: {e}");
                    break;
                }
            }
        }
        let _ = self.ticks.clear_wakeups();
        let (ns, advanced) = self.now?;
        let holding = self.published.as_ref().is_some_and(|(from, _)| *from != ClockHold::NONE);
        (holding || wall.duration_since(advanced) < CLOCK_STALL).then_some(ns)
    }

    /// Whether a backoff that ends at `at_ns` of robot time is over at group time `now_ns`.
    pub(super) fn due(at_ns: u64, now_ns: u64) -> bool {
        now_ns.saturating_add(DUE_SLACK_NS) >= at_ns
    }

    /// Holds the clock from `from_ns` for `process`, or lifts the hold (`None`).
    /// Publishes only a change.
    pub(super) fn set(&mut self, hold: Option<(u64, &str)>) {
        let (from_ns, process) = hold.unwrap_or((ClockHold::NONE, ""));
        if self.published.as_ref().is_some_and(|(f, p)| *f == from_ns && p == process) {
            return;
        }
        self.sequence += 1;
        let sample = ClockHold { sequence: self.sequence, from_ns, process: Name::new(process).unwrap_or(Name::EMPTY) };
        match self.hold.publish(sample) {
            Ok(_) => {
                if from_ns == ClockHold::NONE {
                    tracing::info!("supervisor: the clock's hold is lifted");
                } else {
                    tracing::info!(process, from_ns, "supervisor: the clock holds at {:.3} s", from_ns as f64 / 1e9);
                }
                self.published = Some((from_ns, process.to_owned()));
            }
            Err(e) => tracing::warn!("supervisor: publishing clock/hold: {e}"),
        }
    }
}
