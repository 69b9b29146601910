//! The soak's time: on the wall clock, the wall time since the soak started; on
//! virtual time, the group's virtual time since the soak's first look at the
//! sim's clock (`clock/tick`), which the soak reads without joining the barrier.
//!
//! Everything the soak judges the group by — task timeouts, the fault plan, the
//! grace periods, the windows, the report's time axis — is on this clock. What
//! waits for processes and messages (a reset's answer, a restart, a truth
//! request, a SIGSTOP's hold, a CPU stall) stays on the wall clock: a stopped or
//! restarting participant holds virtual time, and such a wait must still end.

use std::cell::Cell;
use std::time::{Duration, Instant};

use spoac_ipc_schema::{ClockKind, ClockTick, TopicSubscriber};

/// On virtual time: a clock that has not moved for this long (wall) while no
/// fault holds it fails the task (the sim, or whoever holds the barrier, hangs).
pub const CLOCK_STILL_TIMEOUT: Duration = Duration::from_secs(60);

/// The soak's clock (see the module documentation).
pub(super) struct SoakClock {
    started: Instant,
    kind: ClockKind,
    /// Virtual time: the sim's ticks.
    ticks: Option<TopicSubscriber<ClockTick>>,
    /// Virtual time (ns) of the newest tick seen.
    last_ns: Cell<Option<u64>>,
    /// Virtual time since the first tick seen: the sum of every forward step,
    /// so that a sim that starts time over cannot turn the soak's clock back.
    elapsed_ns: Cell<u64>,
    /// When (wall) the virtual clock last moved.
    moved: Cell<Instant>,
}

impl SoakClock {
    /// The wall clock, from now.
    pub(super) fn wall() -> SoakClock {
        let now = Instant::now();
        SoakClock {
            started: now,
            kind: ClockKind::Wall,
            ticks: None,
            last_ns: Cell::new(None),
            elapsed_ns: Cell::new(0),
            moved: Cell::new(now),
        }
    }

    /// Virtual time, read from `ticks` (a subscriber of `clock/tick`).
    pub(super) fn virtual_time(ticks: TopicSubscriber<ClockTick>) -> SoakClock {
        SoakClock { kind: ClockKind::Virtual, ticks: Some(ticks), ..SoakClock::wall() }
    }

    /// Which clock.
    pub(super) fn kind(&self) -> ClockKind {
        self.kind
    }

    /// The soak's time since it started.
    pub(super) fn now(&self) -> Duration {
        if self.kind == ClockKind::Wall {
            return self.started.elapsed();
        }
        if let Some(ticks) = &self.ticks {
            while let Ok(Some(tick)) = ticks.receive() {
                self.observe(tick.now_ns);
            }
        }
        Duration::from_nanos(self.elapsed_ns.get())
    }

    fn observe(&self, now_ns: u64) {
        if let Some(last) = self.last_ns.get()
            && now_ns > last
        {
            self.elapsed_ns.set(self.elapsed_ns.get() + (now_ns - last));
            self.moved.set(Instant::now());
        }
        self.last_ns.set(Some(now_ns));
    }

    /// Wall time since the soak started.
    pub(super) fn wall_elapsed(&self) -> Duration {
        self.started.elapsed()
    }

    /// On virtual time: how long (wall) the clock has not moved. Always zero on the wall clock.
    pub(super) fn still_for(&self) -> Duration {
        match self.kind {
            ClockKind::Virtual => self.moved.get().elapsed(),
            ClockKind::Wall => Duration::ZERO,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn detached() -> SoakClock {
        SoakClock { kind: ClockKind::Virtual, ..SoakClock::wall() }
    }

    #[test]
    fn virtual_time_only_goes_forward_even_when_the_sim_starts_it_over() {
        let clock = detached();
        for ns in [5_000, 6_000, 9_000, 1_000, 1_500, 1_500, 2_000] {
            clock.observe(ns);
        }
        // 5 000 → 9 000, then the sim restarts at 1 000 → 2 000.
        assert_eq!(clock.elapsed_ns.get(), 4_000 + 1_000);
        assert_eq!(clock.now(), Duration::from_nanos(5_000), "a virtual clock without ticks stands still");
    }
}
