//! How fast work is handed from one action to the next, read off the executive's
//! event stream (the handoff targets): from the goal to the first `actionStarted`
//! (≤ 2 ticks), and from an `actionFinished` to the next `actionStarted`
//! (≤ 1 tick, "the robot never idles more than a tick between actions").
//!
//! Ticks come from the events themselves; the goal's time is the CLI's
//! `CLOCK_MONOTONIC` when it sent the goal, compared with the event timestamps
//! (same host, same clock).

use serde_json::{Value as Json, json};
use spoac_executive::EXECUTIVE_INSTANCE_BASE;
use spoac_ipc_schema::{CeaEvent, CeaEventKind};

/// Collects the handoff gaps of one run.
#[derive(Debug, Default)]
pub struct HandoffLatency {
    period_ns: u64,
    goal_sent_ns: Option<u64>,
    goal_received_ns: Option<u64>,
    plan_found_ns: Option<u64>,
    first_start: Option<(u64, String)>,
    first_queued_ns: Option<u64>,
    first_queued_tick: Option<u64>,
    first_start_tick: Option<u64>,
    last_finished: Option<(u64, String)>,
    /// (ticks from finished to started, finished action, started action)
    gaps: Vec<(u64, String, String)>,
}

impl HandoffLatency {
    /// For a loop with `period_ns`.
    pub fn new(period_ns: u64) -> HandoffLatency {
        HandoffLatency { period_ns, ..HandoffLatency::default() }
    }

    /// The goal was sent at `now_ns` (monotonic).
    pub fn goal_sent(&mut self, now_ns: u64) {
        self.goal_sent_ns = Some(now_ns);
    }

    /// The planner found its first plan (PlanFound) at `timestamp_ns`.
    pub fn plan_found(&mut self, timestamp_ns: u64) {
        if self.plan_found_ns.is_none() {
            self.plan_found_ns = Some(timestamp_ns);
        }
    }

    /// The planner announced the goal (its GoalSet event) at `timestamp_ns`.
    pub fn goal_received(&mut self, timestamp_ns: u64) {
        if self.goal_received_ns.is_none() {
            self.goal_received_ns = Some(timestamp_ns);
        }
    }

    /// One executive event.
    pub fn event(&mut self, event: &CeaEvent) {
        match event.kind {
            CeaEventKind::ActionQueued
                if self.first_queued_ns.is_none()
                    && self.goal_sent_ns.is_some()
                    && event.action.instance_id < EXECUTIVE_INSTANCE_BASE =>
            {
                self.first_queued_ns = Some(event.timestamp_ns);
                self.first_queued_tick = Some(event.tick);
            }
            // The first OAC of the planner's (ids below the executive's own): what
            // the goal set in motion; the controllers' exploration runs regardless.
            CeaEventKind::ActionStarted => {
                let planners = event.action.instance_id < EXECUTIVE_INSTANCE_BASE;
                if self.first_start.is_none() && self.goal_sent_ns.is_some() && planners {
                    self.first_start = Some((event.timestamp_ns, event.action.to_string()));
                    self.first_start_tick = Some(event.tick);
                }
                if let Some((finished_tick, finished)) = self.last_finished.take() {
                    let gap = event.tick.saturating_sub(finished_tick);
                    self.gaps.push((gap, finished, event.action.to_string()));
                }
            }
            CeaEventKind::ActionFinished | CeaEventKind::ActionStopped => {
                self.last_finished = Some((event.tick, event.action.to_string()));
            }
            _ => {}
        }
    }

    /// Milliseconds from the goal to the first started action.
    pub fn goal_to_first_start_ms(&self) -> Option<f64> {
        let sent = self.goal_sent_ns?;
        let (started, _) = self.first_start.as_ref()?;
        Some(started.saturating_sub(sent) as f64 / 1e6)
    }

    /// The gaps in ticks, in order.
    pub fn gap_ticks(&self) -> Vec<u64> {
        self.gaps.iter().map(|(gap, _, _)| *gap).collect()
    }

    /// The summary object of `spoac run --format json`.
    pub fn to_json(&self) -> Json {
        let mut sorted = self.gap_ticks();
        sorted.sort_unstable();
        let percentile = |p: f64| -> Option<u64> {
            if sorted.is_empty() {
                return None;
            }
            let rank = ((p / 100.0) * sorted.len() as f64).ceil() as usize;
            Some(sorted[rank.clamp(1, sorted.len()) - 1])
        };
        let goal_ms = self.goal_to_first_start_ms();
        let period_ms = self.period_ns as f64 / 1e6;
        let slow: Vec<Json> = self
            .gaps
            .iter()
            .filter(|(gap, _, _)| *gap > 1)
            .map(|(gap, finished, started)| json!({ "ticks": gap, "finished": finished, "started": started }))
            .collect();
        let queued_ms = self.goal_sent_ns.zip(self.first_queued_ns).map(|(g, q)| q.saturating_sub(g) as f64 / 1e6);
        let received_ms = self
            .goal_received_ns
            .zip(self.first_start.as_ref())
            .map(|(g, (started, _))| started.saturating_sub(g) as f64 / 1e6);
        let plan_ms = self
            .plan_found_ns
            .zip(self.first_start.as_ref())
            .map(|(p, (started, _))| started.saturating_sub(p) as f64 / 1e6);
        json!({
            "plan_found_to_first_start_ms": plan_ms,
            "plan_found_to_first_start_ticks": plan_ms.map(|ms| ms / period_ms),
            "planner_goal_to_first_start_ms": received_ms,
            "planner_goal_to_first_start_ticks": received_ms.map(|ms| ms / period_ms),
            "goal_to_first_queued_ms": queued_ms,
            "first_queued_to_started_ticks": self.first_queued_tick.zip(self.first_start_tick).map(|(q, s)| s.saturating_sub(q)),
            "goal_to_first_start_ms": goal_ms,
            "goal_to_first_start_ticks": goal_ms.map(|ms| ms / period_ms),
            "first_action": self.first_start.as_ref().map(|(_, action)| action),
            "gaps": sorted.len(),
            "gap_ticks": { "p50": percentile(50.0), "p90": percentile(90.0), "p99": percentile(99.0), "max": sorted.last() },
            "gaps_over_one_tick": slow,
        })
    }

    /// One line for the text summary.
    pub fn line(&self) -> String {
        let gaps = self.gap_ticks();
        let within = gaps.iter().filter(|g| **g <= 1).count();
        let ticks = |ms: f64| ms * 1e6 / self.period_ns as f64;
        let received = self.goal_received_ns.zip(self.first_start.as_ref()).map(|(g, (s, _))| s.saturating_sub(g));
        let plan = self.plan_found_ns.zip(self.first_start.as_ref()).map_or(String::new(), |(p, (s, _))| {
            let plan_ms = s.saturating_sub(p) as f64 / 1e6;
            format!(", {plan_ms:.1} ms from its first plan ({:.2} ticks)", ticks(plan_ms))
        });
        let goal = match (self.goal_to_first_start_ms(), received) {
            (Some(ms), Some(ns)) => {
                let planner_ms = ns as f64 / 1e6;
                format!(
                    "{ms:.1} ms from sending ({:.2} ticks), {planner_ms:.1} ms from the planner's goalSet ({:.2} ticks){plan}",
                    ticks(ms),
                    ticks(planner_ms)
                )
            }
            (Some(ms), None) => format!("{ms:.1} ms ({:.2} ticks){plan}", ticks(ms)),
            _ => "no action started".to_owned(),
        };
        format!(
            "handoff: goal -> the planner's first actionStarted {goal}; actionFinished -> next actionStarted within 1 tick {within}/{} (max {} ticks)",
            gaps.len(),
            gaps.iter().max().copied().unwrap_or(0)
        )
    }
}

#[cfg(test)]
mod tests {
    use spoac_ipc_schema::{ActionOutcome, FailureReason, Name, OacInstance};

    use super::*;

    fn event(kind: CeaEventKind, tick: u64, timestamp_ns: u64, name: &str) -> CeaEvent {
        CeaEvent {
            sequence: tick,
            tick,
            timestamp_ns,
            kind,
            outcome: ActionOutcome::None,
            reason: FailureReason::None,
            queue_len: 0,
            action: OacInstance::new(tick, name, &[]).unwrap(),
            detail: Name::EMPTY,
        }
    }

    #[test]
    fn gaps_are_counted_from_each_finish_to_the_next_start() {
        let mut latency = HandoffLatency::new(33_333_333);
        latency.goal_sent(1_000_000_000);
        // The executive's own exploration is not what the goal set in motion.
        let mut explore = event(CeaEventKind::ActionStarted, 5, 1_010_000_000, "look-around");
        explore.action.instance_id = EXECUTIVE_INSTANCE_BASE;
        latency.event(&explore);
        latency.plan_found(1_020_000_000);
        latency.event(&event(CeaEventKind::ActionStarted, 10, 1_040_000_000, "move"));
        latency.event(&event(CeaEventKind::ActionFinished, 50, 0, "move"));
        latency.event(&event(CeaEventKind::ActionStarted, 51, 0, "grasp"));
        latency.event(&event(CeaEventKind::ActionFinished, 70, 0, "grasp"));
        latency.event(&event(CeaEventKind::ActionStarted, 73, 0, "look-around"));
        assert_eq!(latency.gap_ticks(), vec![1, 3]);
        assert_eq!(latency.goal_to_first_start_ms(), Some(40.0));
        assert_eq!(latency.to_json()["first_action"].as_str().map(|a| a.starts_with("move")), Some(true));
        let summary = latency.to_json();
        assert_eq!(summary["gap_ticks"]["max"], 3);
        assert_eq!(
            summary["gaps_over_one_tick"][0]["started"].as_str().unwrap().split('#').next(),
            Some("look-around()")
        );
        assert!(latency.line().contains("within 1 tick 1/2 (max 3 ticks)"), "{}", latency.line());
        assert!(latency.line().contains("20.0 ms from its first plan"), "{}", latency.line());
    }
}
