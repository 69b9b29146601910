//! Where a group's time comes from: the wall clock, or virtual time that the
//! simulator owns and advances in lockstep with every participant.
//!
//! In a virtual-time group the sim publishes [`ClockTick`]s on
//! [`CLOCK_TICK`](crate::services::CLOCK_TICK) and waits, phase by phase, for the
//! participants' [`ClockAck`]s before it steps the world:
//!
//! 1. [`ClockPhase::Act`] (tick N, after frame N is on `robot/sensors`): the
//!    executive runs tick N on frame N, publishes its snapshot, events and motor
//!    command, has every configuration request of the tick answered, and acks on
//!    [`CLOCK_EXECUTIVE`](crate::services::CLOCK_EXECUTIVE);
//! 2. [`ClockPhase::Think`] (tick N): the planner reads everything the executive
//!    published, plans (which takes no virtual time), publishes its commands and
//!    acks on [`CLOCK_PLANNER`](crate::services::CLOCK_PLANNER);
//! 3. [`ClockPhase::Record`] (tick N): a recorder, if the group has one, takes
//!    everything of the tick (frame N, the executive's and the planner's
//!    outputs) and acks on [`CLOCK_RECORDER`](crate::services::CLOCK_RECORDER),
//!    so that a recording on virtual time misses nothing;
//! 4. the sim steps 1/30 s and publishes frame N+1.
//!
//! A participant is in the barrier while its ack publisher exists: one that dies
//! leaves it (once its node is found dead) and rejoins by opening the publisher
//! again. Nobody sleeps for time: the group runs as fast as the CPUs allow.
//!
//! The supervisor of a virtual-time group (`spoac up`, `spoac soak`) keeps a
//! restart's backoff on this clock and holds the clock while the restarted
//! process starts: it publishes a [`ClockHold`] on
//! [`CLOCK_HOLD`](crate::services::CLOCK_HOLD), and the sim runs no tick at or
//! after the hold's time until a newer sample lifts it (or the supervisor is
//! gone). A process killed at robot time T is so away for its backoff of robot
//! time, as on a robot, and not for however many ticks a fast machine runs
//! while it restarts.

use core::fmt;
use core::str::FromStr;

use iceoryx2::prelude::ZeroCopySend;

/// The clock a role takes its time from.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub enum ClockKind {
    /// `CLOCK_MONOTONIC` and real sleeps: a robot, `spoac up`, the default.
    #[default]
    Wall,
    /// The sim's ticks, in lockstep with every participant.
    Virtual,
}

impl ClockKind {
    /// Every clock, by name.
    pub const ALL: [ClockKind; 2] = [ClockKind::Wall, ClockKind::Virtual];

    /// The name (`wall`, `virtual`).
    pub const fn as_str(self) -> &'static str {
        match self {
            ClockKind::Wall => "wall",
            ClockKind::Virtual => "virtual",
        }
    }
}

impl fmt::Display for ClockKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A clock name that is not one of [`ClockKind::ALL`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown clock {given:?}: the clocks are \"wall\" and \"virtual\"")]
pub struct UnknownClock {
    /// What was given.
    pub given: String,
}

impl FromStr for ClockKind {
    type Err = UnknownClock;

    fn from_str(given: &str) -> Result<ClockKind, UnknownClock> {
        ClockKind::ALL.into_iter().find(|k| k.as_str() == given).ok_or_else(|| UnknownClock { given: given.to_owned() })
    }
}

/// A role's clock disagrees with its group's.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "{role} was started with --clock {started} but group {group:?} runs on the {group_clock} clock \
     ({evidence}): start every process of a group with the same --clock"
)]
pub struct ClockMismatch {
    /// The role that found it.
    pub role: &'static str,
    /// The group.
    pub group: String,
    /// The role's clock.
    pub started: ClockKind,
    /// The group's clock.
    pub group_clock: ClockKind,
    /// What shows the group's clock.
    pub evidence: &'static str,
}

/// The phase of a virtual tick (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[repr(C)]
#[type_name("spoac.v1.ClockPhase")]
pub enum ClockPhase {
    /// The executive runs the tick on its frame.
    Act,
    /// The planner reads what the tick produced.
    Think,
    /// A recorder takes what the tick produced.
    Record,
}

/// One phase of one virtual tick, published by the sim on `clock/tick`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[repr(C)]
#[type_name("spoac.v1.ClockTick")]
pub struct ClockTick {
    /// The sim's tick: the sequence number of the frame on `robot/sensors`.
    pub tick: u64,
    /// Virtual time of the tick (ns since the sim started): the `now` of everyone.
    pub now_ns: u64,
    /// Which participant this phase is for.
    pub phase: ClockPhase,
}

/// The supervisor's hold on virtual time, published on `clock/hold` (history 1:
/// a restarted sim sees the newest).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[repr(C)]
#[type_name("spoac.v1.ClockHold")]
pub struct ClockHold {
    /// Increments with every sample.
    pub sequence: u64,
    /// The sim runs no tick whose time is at or after this (ns of virtual
    /// time); [`ClockHold::NONE`] lifts the hold.
    pub from_ns: u64,
    /// The process the hold is for (the first, if several).
    pub process: crate::Name,
}

impl ClockHold {
    /// `from_ns` of a sample that holds nothing.
    pub const NONE: u64 = u64::MAX;

    /// Whether a tick at `now_ns` must wait.
    pub const fn holds(&self, now_ns: u64) -> bool {
        now_ns >= self.from_ns
    }
}

/// A participant is done with one phase of one tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[repr(C)]
#[type_name("spoac.v1.ClockAck")]
pub struct ClockAck {
    /// The tick of the [`ClockTick`] answered.
    pub tick: u64,
    /// Its phase.
    pub phase: ClockPhase,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clock_names_round_trip_and_an_unknown_one_is_named() {
        for kind in ClockKind::ALL {
            assert_eq!(kind.as_str().parse::<ClockKind>(), Ok(kind));
        }
        let err = "simulated".parse::<ClockKind>().unwrap_err();
        assert_eq!(err.to_string(), "unknown clock \"simulated\": the clocks are \"wall\" and \"virtual\"");
        assert_eq!(ClockKind::default(), ClockKind::Wall);
    }
}
