//! Whether the planner is still there, from its heartbeat on `plan/alive`.
//!
//! The executive never waits for a planner: without one it finishes the OAC
//! it runs, and nothing new starts because nothing new is commanded. That is
//! safe, but silent — with the planner on another host, a link or a host that
//! is gone looks to the robot exactly like a planner that has nothing to say.
//! The planner sends a heartbeat every second
//! ([`PLANNER_ALIVE_PERIOD_NS`]); while the goal it announced is being worked
//! on, the executive calls it silent after [`PLANNER_SILENT_AFTER_NS`]
//! without one, says so (its log, `cea/info`, `spoac status`), and says again
//! when it is heard. Followed by the I/O thread, not in the loop; time is
//! passed in (wall or virtual).

use spoac_ipc_schema::PLANNER_ALIVE_PERIOD_NS;

/// Three heartbeats missed.
pub const PLANNER_SILENT_AFTER_NS: u64 = 3 * PLANNER_ALIVE_PERIOD_NS;

/// What changed about the planner.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlannerChange {
    /// No heartbeat for `for_ns` while its goal is worked on.
    Silent {
        /// How long none came (since the last one, or since the goal was
        /// seen active when none ever came).
        for_ns: u64,
        /// Whether any heartbeat ever came.
        ever_heard: bool,
    },
    /// Heard again after `after_ns` of silence.
    Heard {
        /// How long it was silent.
        after_ns: u64,
    },
}

impl core::fmt::Display for PlannerChange {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let s = |ns: u64| ns as f64 / 1e9;
        match *self {
            PlannerChange::Silent { for_ns, ever_heard } => write!(
                f,
                "no heartbeat from the planner for {:.1} s{} while its goal is worked on: the planner, its host \
                 or the link to it is gone; the running OAC ends by itself and nothing new starts until a \
                 planner is heard",
                s(for_ns),
                if ever_heard { "" } else { " (none ever came)" }
            ),
            PlannerChange::Heard { after_ns } => {
                write!(f, "the planner is heard again after {:.1} s of silence", s(after_ns))
            }
        }
    }
}

/// The planner's heartbeat as the executive follows it.
#[derive(Debug, Default, Clone)]
pub struct PlannerWatch {
    last_heard_ns: Option<u64>,
    /// Since when a goal is seen worked on without a heartbeat ever heard.
    active_since_ns: Option<u64>,
    silent_since_ns: Option<u64>,
}

impl PlannerWatch {
    /// A heartbeat came at `now_ns`.
    pub fn heard(&mut self, now_ns: u64) -> Option<PlannerChange> {
        let before = self.last_heard_ns.replace(now_ns).or(self.active_since_ns);
        self.silent_since_ns
            .take()
            .map(|_| PlannerChange::Heard { after_ns: now_ns.saturating_sub(before.unwrap_or(now_ns)) })
    }

    /// Looks at `now_ns`, the goal worked on or not. Without a goal the
    /// planner owes nothing: silence is not reported (and a silence that was
    /// reported ends without a word when the goal does).
    pub fn check(&mut self, now_ns: u64, goal_active: bool) -> Option<PlannerChange> {
        if !goal_active {
            self.active_since_ns = None;
            self.silent_since_ns = None;
            return None;
        }
        let since = match self.last_heard_ns {
            Some(at) => at,
            None => *self.active_since_ns.get_or_insert(now_ns),
        };
        let for_ns = now_ns.saturating_sub(since);
        if self.silent_since_ns.is_some() || for_ns <= PLANNER_SILENT_AFTER_NS {
            return None;
        }
        self.silent_since_ns = Some(since);
        Some(PlannerChange::Silent { for_ns, ever_heard: self.last_heard_ns.is_some() })
    }

    /// How long the planner has been silent at `now_ns`, when it is (as
    /// [`check`](Self::check) last found); 0 otherwise.
    pub fn silent_ns(&self, now_ns: u64) -> u64 {
        self.silent_since_ns.map_or(0, |since| now_ns.saturating_sub(since).max(1))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const S: u64 = 1_000_000_000;

    #[test]
    fn a_silent_planner_is_reported_once_and_its_return_is_told() {
        let mut watch = PlannerWatch::default();
        for t in 0..5 {
            assert_eq!(watch.heard(t * S), None);
            assert_eq!(watch.check(t * S, true), None);
        }
        assert_eq!(watch.check(4 * S + PLANNER_SILENT_AFTER_NS, true), None, "exactly the limit is not silent");
        let silent = watch.check(4 * S + PLANNER_SILENT_AFTER_NS + 1, true);
        assert_eq!(silent, Some(PlannerChange::Silent { for_ns: PLANNER_SILENT_AFTER_NS + 1, ever_heard: true }));
        assert_eq!(watch.check(20 * S, true), None, "reported once");
        assert_eq!(watch.silent_ns(20 * S), 16 * S);
        assert_eq!(watch.heard(21 * S), Some(PlannerChange::Heard { after_ns: 17 * S }));
        assert_eq!(watch.silent_ns(21 * S), 0);
        assert!(watch.heard(22 * S).is_none());
        assert!(silent.unwrap().to_string().contains("for 3.0 s while its goal"));
    }

    #[test]
    fn a_planner_that_never_comes_back_stays_reported_and_one_without_a_goal_is_not() {
        let mut watch = PlannerWatch::default();
        assert_eq!(watch.check(100 * S, false), None, "no goal: the planner owes nothing");
        assert_eq!(watch.check(100 * S, true), None, "the goal is seen active now");
        let silent = watch.check(104 * S, true).expect("no heartbeat ever came");
        assert_eq!(silent, PlannerChange::Silent { for_ns: 4 * S, ever_heard: false });
        assert!(silent.to_string().contains("(none ever came)"));
        for t in 105..200 {
            assert_eq!(watch.check(t * S, true), None);
            assert_eq!(watch.silent_ns(t * S), (t - 100) * S, "it stays reported");
        }
        assert_eq!(watch.check(200 * S, false), None, "the goal ended (a reset)");
        assert_eq!(watch.silent_ns(200 * S), 0);
    }
}
