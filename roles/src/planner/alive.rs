//! The planner's side of liveness: whether the executive's snapshots still
//! come, and the heartbeat it sends on `plan/alive`.
//!
//! With the planner on another host the snapshots come over a link that can
//! fail. A planner that does not notice goes on judging an old picture of the
//! robot; this one says when the newest snapshot is older than
//! [`SNAPSHOTS_STALE_AFTER_NS`] and when snapshots come again (and after how
//! long), and its heartbeat carries both so that either host can see it. It
//! needs no special mode afterwards: the monitor judges the next boundary on
//! the first snapshot after it, which shows what the robot did meanwhile.
//!
//! Time is the planner's clock, passed in (wall time, or a virtual clock's):
//! nothing here reads a clock itself.

use spoac_ipc_schema::{PLANNER_ALIVE_PERIOD_NS, PlannerAlive};

/// How old the newest snapshot may be before the planner calls the snapshots
/// stale: 30 executive ticks at 30 Hz.
pub const SNAPSHOTS_STALE_AFTER_NS: u64 = 1_000_000_000;

/// What changed about the snapshots.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SnapshotChange {
    /// None came for `silent_ns`; the newest was of executive tick `tick`.
    Stale {
        /// How long none came.
        silent_ns: u64,
        /// The newest snapshot's tick.
        tick: u64,
    },
    /// One came again, after `after_ns` without (of executive tick `tick`).
    Resumed {
        /// How long none had come.
        after_ns: u64,
        /// Its tick.
        tick: u64,
        /// Ticks the executive ran meanwhile.
        ticks_missed: u64,
    },
}

impl core::fmt::Display for SnapshotChange {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let s = |ns: u64| ns as f64 / 1e9;
        match *self {
            SnapshotChange::Stale { silent_ns, tick } => write!(
                f,
                "no snapshot from the executive for {:.1} s (the newest is of tick {tick}): the robot, or the link \
                 to it, is gone; nothing new to judge, no step sent until snapshots come again",
                s(silent_ns)
            ),
            SnapshotChange::Resumed { after_ns, tick, ticks_missed: 0 } => write!(
                f,
                "snapshots again after {:.1} s, from tick {tick}: none was missed (the link held them); going \
                 on from what the robot did meanwhile",
                s(after_ns)
            ),
            SnapshotChange::Resumed { after_ns, tick, ticks_missed } => write!(
                f,
                "snapshots again after {:.1} s, from tick {tick}: {ticks_missed} ticks' snapshots never came; \
                 going on from what the robot did meanwhile",
                s(after_ns)
            ),
        }
    }
}

/// The snapshots' freshness and the heartbeat's schedule.
#[derive(Debug, Default)]
pub struct Liveness {
    /// When the newest snapshot arrived, and its tick.
    newest: Option<(u64, u64)>,
    stale: bool,
    spells: u32,
    sequence: u64,
    next_heartbeat_ns: Option<u64>,
}

impl Liveness {
    /// Nothing seen yet: the first heartbeat is due at once.
    pub fn new() -> Liveness {
        Liveness::default()
    }

    /// A snapshot of executive tick `tick` arrived at `now_ns`.
    pub fn snapshot(&mut self, tick: u64, now_ns: u64) -> Option<SnapshotChange> {
        let previous = self.newest.replace((now_ns, tick));
        if !self.stale {
            return None;
        }
        self.stale = false;
        let (at, before) = previous.unwrap_or((now_ns, tick));
        Some(SnapshotChange::Resumed {
            after_ns: now_ns.saturating_sub(at),
            tick,
            ticks_missed: tick.saturating_sub(before).saturating_sub(1),
        })
    }

    /// Whether the snapshots went stale by `now_ns`. Before the first snapshot
    /// they are not stale: the executive may not have started.
    pub fn check(&mut self, now_ns: u64) -> Option<SnapshotChange> {
        let (at, tick) = self.newest?;
        let silent_ns = now_ns.saturating_sub(at);
        if self.stale || silent_ns <= SNAPSHOTS_STALE_AFTER_NS {
            return None;
        }
        self.stale = true;
        self.spells += 1;
        Some(SnapshotChange::Stale { silent_ns, tick })
    }

    /// Times the snapshots went stale.
    pub fn stale_spells(&self) -> u32 {
        self.spells
    }

    /// Whether the snapshots are stale now.
    pub fn is_stale(&self) -> bool {
        self.stale
    }

    /// The heartbeat, when one is due at `now_ns` (every
    /// [`PLANNER_ALIVE_PERIOD_NS`]).
    pub fn heartbeat(&mut self, now_ns: u64, goal_active: bool) -> Option<PlannerAlive> {
        if self.next_heartbeat_ns.is_some_and(|due| now_ns < due) {
            return None;
        }
        self.next_heartbeat_ns = Some(now_ns + PLANNER_ALIVE_PERIOD_NS);
        self.sequence += 1;
        let mut alive = PlannerAlive::new(self.sequence, now_ns);
        if let Some((at, tick)) = self.newest {
            alive.snapshot_tick = tick;
            alive.snapshot_age_ns = now_ns.saturating_sub(at).max(1);
        }
        alive.stale_spells = self.spells;
        alive.goal_active = goal_active;
        alive.snapshots_stale = self.stale;
        Some(alive)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    #[test]
    fn snapshots_go_stale_once_and_resume_with_what_was_missed() {
        let mut live = Liveness::new();
        assert_eq!(live.check(10_000 * MS), None, "no snapshot yet: not stale");
        let mut now = 0;
        for tick in 1..=30 {
            now = tick * 33 * MS;
            assert_eq!(live.snapshot(tick, now), None);
            assert_eq!(live.check(now), None);
        }
        assert_eq!(live.check(now + SNAPSHOTS_STALE_AFTER_NS), None, "exactly the limit is not stale");
        let stale = live.check(now + SNAPSHOTS_STALE_AFTER_NS + MS);
        assert_eq!(stale, Some(SnapshotChange::Stale { silent_ns: SNAPSHOTS_STALE_AFTER_NS + MS, tick: 30 }));
        assert!(live.is_stale());
        assert_eq!(live.check(now + 4000 * MS), None, "said once per spell");
        let resumed = live.snapshot(181, now + 5000 * MS);
        assert_eq!(resumed, Some(SnapshotChange::Resumed { after_ns: 5000 * MS, tick: 181, ticks_missed: 150 }));
        assert!(!live.is_stale());
        assert_eq!(live.snapshot(182, now + 5033 * MS), None);
        assert!(resumed.unwrap().to_string().contains("after 5.0 s, from tick 181: 150 ticks' snapshots never came"));
        assert!(stale.unwrap().to_string().contains("for 1.0 s (the newest is of tick 30)"));
    }

    #[test]
    fn the_heartbeat_comes_once_a_period_and_says_how_fresh_the_snapshots_are() {
        let mut live = Liveness::new();
        let first = live.heartbeat(5 * MS, false).expect("the first is due at once");
        assert_eq!((first.sequence, first.snapshot_tick, first.snapshot_age_ns), (1, 0, 0));
        assert_eq!(live.heartbeat(5 * MS + PLANNER_ALIVE_PERIOD_NS - 1, true), None);
        live.snapshot(7, 100 * MS);
        let second = live.heartbeat(5 * MS + PLANNER_ALIVE_PERIOD_NS, true).unwrap();
        assert_eq!((second.sequence, second.snapshot_tick, second.goal_active), (2, 7, true));
        assert_eq!(second.snapshot_age_ns, 905 * MS);
        assert!(!second.snapshots_stale);
        live.check(3000 * MS);
        let third = live.heartbeat(3000 * MS, true).unwrap();
        assert!(third.snapshots_stale && third.stale_spells == 1, "{third:?}");
    }
}
