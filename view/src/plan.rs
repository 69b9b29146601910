//! The current plan and the executive's OAC queue as text a person reads.
//!
//! [`PlanBoard`] follows `plan/events` and `cea/events` (it holds no port) and
//! renders a [`PlanText`]: the goal, the planner's state, the plan's steps with the
//! one being executed marked, the running OAC, the queue and the last replan's
//! cause, each as a field and all together in `text`. A board that joins a run late
//! knows the queue only from the events it saw.
//!
//! Foxglove has no well-known text schema, so [`PlanText`] is JSON with the JSON
//! Schema [`PLAN_TEXT_SCHEMA`] under the name [`PLAN_TEXT_SCHEMA_NAME`].

use std::fmt::Write as _;

use foxglove::bytes::BufMut;
use foxglove::{Encode, Schema};
use serde::{Deserialize, Serialize};
use spoac_ipc_schema::{CeaEvent, CeaEventKind, PlannerEvent, PlannerEventKind, PlannerState};

use crate::timestamp;

/// Queue entries a board keeps; further queued OACs are counted, not listed.
pub const QUEUE_CAPACITY: usize = 64;
/// Plan steps a board keeps from one `PlanFound`.
pub const PLAN_STEP_CAPACITY: usize = 64;

/// The schema name of [`PlanText`], versioned like SPOAC's other schemas.
pub const PLAN_TEXT_SCHEMA_NAME: &str = "spoac.v1.PlanText";

/// The JSON Schema of [`PlanText`].
pub const PLAN_TEXT_SCHEMA: &str = r#"{
  "$schema": "https://json-schema.org/draft/2020-12/schema",
  "title": "spoac.v1.PlanText",
  "description": "The planner's current plan and the executive's OAC queue",
  "type": "object",
  "properties": {
    "timestamp": {
      "type": "object",
      "properties": { "sec": { "type": "integer", "minimum": 0 }, "nsec": { "type": "integer", "minimum": 0 } },
      "required": ["sec", "nsec"]
    },
    "goal": { "type": "string" },
    "state": { "type": "string" },
    "plan": { "type": "array", "items": { "type": "string" } },
    "current_step": { "type": ["integer", "null"], "minimum": 0 },
    "running": { "type": ["string", "null"] },
    "queue": { "type": "array", "items": { "type": "string" } },
    "queue_not_listed": { "type": "integer", "minimum": 0 },
    "replans": { "type": "integer", "minimum": 0 },
    "last_replan_cause": { "type": "string" },
    "text": { "type": "string" }
  },
  "required": ["timestamp", "goal", "state", "plan", "current_step", "running", "queue",
               "queue_not_listed", "replans", "last_replan_cause", "text"]
}"#;

/// A Foxglove-style time in JSON.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct JsonTime {
    /// Seconds.
    pub sec: u32,
    /// Nanoseconds within the second.
    pub nsec: u32,
}

/// The plan and queue at one time, as fields and as `text`.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct PlanText {
    /// When.
    pub timestamp: JsonTime,
    /// The goal formula (empty before a goal is set).
    pub goal: String,
    /// The planner's state (`Planning`, `Executing`, `GoalReached`, …).
    pub state: String,
    /// The plan's steps.
    pub plan: Vec<String>,
    /// The step being executed (0-based), if one was sent.
    pub current_step: Option<u32>,
    /// The OAC the executive runs.
    pub running: Option<String>,
    /// The OACs queued behind it, next first.
    pub queue: Vec<String>,
    /// Queued OACs beyond [`QUEUE_CAPACITY`].
    pub queue_not_listed: u32,
    /// Replans since the goal was set.
    pub replans: u32,
    /// Why the planner last replanned (or why the goal is unreachable).
    pub last_replan_cause: String,
    /// All of the above as lines.
    pub text: String,
}

impl Encode for PlanText {
    type Error = serde_json::Error;

    fn get_schema() -> Option<Schema> {
        Some(Schema::new(PLAN_TEXT_SCHEMA_NAME, "jsonschema", PLAN_TEXT_SCHEMA.as_bytes()))
    }

    fn get_message_encoding() -> String {
        "json".to_owned()
    }

    fn encode(&self, buf: &mut impl BufMut) -> Result<(), Self::Error> {
        serde_json::to_writer(buf.writer(), self)
    }
}

/// Follows the planner's and the executive's events and renders the plan.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanBoard {
    goal: String,
    state: PlannerState,
    plan: Vec<String>,
    current_step: Option<u32>,
    running: Option<(u64, String)>,
    queue: Vec<(u64, String)>,
    queue_not_listed: u32,
    replans: u32,
    last_replan_cause: String,
}

impl Default for PlanBoard {
    fn default() -> Self {
        PlanBoard::new()
    }
}

impl PlanBoard {
    /// A board that has seen nothing.
    pub fn new() -> PlanBoard {
        PlanBoard {
            goal: String::new(),
            state: PlannerState::Unconfigured,
            plan: Vec::new(),
            current_step: None,
            running: None,
            queue: Vec::new(),
            queue_not_listed: 0,
            replans: 0,
            last_replan_cause: String::new(),
        }
    }

    /// Follows one planner event.
    pub fn apply_planner(&mut self, event: &PlannerEvent) {
        self.replans = event.replans;
        let text = event.text.as_str();
        match event.kind {
            PlannerEventKind::GoalSet => {
                self.goal = text.to_owned();
                self.state = PlannerState::Planning;
                self.plan.clear();
                self.current_step = None;
                self.last_replan_cause.clear();
            }
            PlannerEventKind::PlanFound => {
                // The planner joins the steps with "; " (roles' planner core).
                self.plan =
                    text.split("; ").filter(|s| !s.is_empty()).take(PLAN_STEP_CAPACITY).map(str::to_owned).collect();
                self.state = PlannerState::Executing;
                self.current_step = None;
            }
            PlannerEventKind::StepSent => self.current_step = Some(event.step_index),
            PlannerEventKind::Replanned => {
                self.last_replan_cause = text.to_owned();
                self.state = PlannerState::Planning;
            }
            PlannerEventKind::GoalReached => self.state = PlannerState::GoalReached,
            PlannerEventKind::GoalUnreachable => {
                self.state = PlannerState::GoalUnreachable;
                self.last_replan_cause = text.to_owned();
            }
            PlannerEventKind::PlanStopped => {
                self.state = PlannerState::Idle;
                self.current_step = None;
            }
        }
    }

    /// Follows one executive event.
    pub fn apply_cea(&mut self, event: &CeaEvent) {
        let id = event.action.instance_id;
        match event.kind {
            CeaEventKind::ActionQueued => {
                if self.queue.len() < QUEUE_CAPACITY {
                    self.queue.push((id, event.action.to_string()));
                } else {
                    self.queue_not_listed += 1;
                }
            }
            CeaEventKind::ActionStarting | CeaEventKind::ActionStarted => {
                self.queue.retain(|(queued, _)| *queued != id);
                self.running = Some((id, event.action.to_string()));
            }
            CeaEventKind::ActionFinished | CeaEventKind::ActionStopped => {
                self.queue.retain(|(queued, _)| *queued != id);
                if self.running.as_ref().is_some_and(|(running, _)| *running == id) {
                    self.running = None;
                }
            }
            CeaEventKind::Resetted => {
                self.queue.clear();
                self.queue_not_listed = 0;
                self.running = None;
            }
            CeaEventKind::QueueEmpty => {
                self.queue.clear();
                self.queue_not_listed = 0;
            }
            _ => {}
        }
    }

    /// The plan and queue at `at_ns`.
    pub fn plan_text(&self, at_ns: u64) -> PlanText {
        let time = timestamp(at_ns);
        let mut text = PlanText {
            timestamp: JsonTime { sec: time.sec(), nsec: time.nsec() },
            goal: self.goal.clone(),
            state: format!("{:?}", self.state),
            plan: self.plan.clone(),
            current_step: self.current_step,
            running: self.running.as_ref().map(|(_, call)| call.clone()),
            queue: self.queue.iter().map(|(_, call)| call.clone()).collect(),
            queue_not_listed: self.queue_not_listed,
            replans: self.replans,
            last_replan_cause: self.last_replan_cause.clone(),
            text: String::new(),
        };
        text.text = render(&text);
        text
    }
}

fn render(p: &PlanText) -> String {
    let mut out = String::new();
    let goal = if p.goal.is_empty() { "(none)" } else { p.goal.as_str() };
    // Writing to a String cannot fail.
    let _ = writeln!(out, "goal: {goal}");
    let _ = writeln!(out, "planner: {} ({} replans)", p.state, p.replans);
    let _ = writeln!(out, "plan ({} steps):", p.plan.len());
    for (i, step) in p.plan.iter().enumerate() {
        let mark = if p.current_step == Some(i as u32) { '>' } else { ' ' };
        let _ = writeln!(out, "{mark} {}. {step}", i + 1);
    }
    let _ = writeln!(out, "running: {}", p.running.as_deref().unwrap_or("nothing"));
    let _ = write!(out, "queue ({}):", p.queue.len() + p.queue_not_listed as usize);
    for call in &p.queue {
        let _ = write!(out, "\n  {call}");
    }
    if p.queue_not_listed > 0 {
        let _ = write!(out, "\n  … and {} more", p.queue_not_listed);
    }
    if !p.last_replan_cause.is_empty() {
        let _ = write!(out, "\nlast replan: {}", p.last_replan_cause);
    }
    out
}

#[cfg(test)]
mod tests {
    use spoac_ipc_schema::{ActionOutcome, FailureReason, Name, OacInstance, Text};

    use super::*;

    fn planner(kind: PlannerEventKind, step_index: u32, text: &str) -> PlannerEvent {
        PlannerEvent {
            sequence: 0,
            timestamp_ns: 0,
            kind,
            step_index,
            plan_length: 2,
            replans: 0,
            search_ns: 0,
            action: OacInstance::NONE,
            text: Text::new(text).unwrap(),
        }
    }

    fn cea(kind: CeaEventKind, id: u64, name: &str) -> CeaEvent {
        CeaEvent {
            sequence: 0,
            tick: 0,
            timestamp_ns: 0,
            kind,
            outcome: ActionOutcome::Succeeded,
            reason: FailureReason::None,
            queue_len: 0,
            action: OacInstance::new(id, name, &["cup1"]).unwrap(),
            detail: Name::EMPTY,
        }
    }

    #[test]
    fn the_board_marks_the_step_sent_and_follows_the_queue() {
        let mut board = PlanBoard::new();
        board.apply_planner(&planner(PlannerEventKind::GoalSet, 0, "objLocation(cup1, Sideboard)"));
        board.apply_planner(&planner(PlannerEventKind::PlanFound, 0, "goto(Stove); grasp(cup1)"));
        board.apply_planner(&planner(PlannerEventKind::StepSent, 1, ""));
        board.apply_cea(&cea(CeaEventKind::ActionQueued, 1, "goto"));
        board.apply_cea(&cea(CeaEventKind::ActionQueued, 2, "grasp"));
        board.apply_cea(&cea(CeaEventKind::ActionStarted, 1, "goto"));
        let text = board.plan_text(2_000_000_001);
        assert_eq!(text.timestamp, JsonTime { sec: 2, nsec: 1 });
        assert_eq!(text.state, "Executing");
        assert_eq!(text.plan, ["goto(Stove)", "grasp(cup1)"]);
        assert_eq!(text.running.as_deref(), Some("goto(cup1)#1"));
        assert_eq!(text.queue, ["grasp(cup1)#2"]);
        assert!(text.text.contains("> 2. grasp(cup1)") && text.text.contains("  1. goto(Stove)"), "{}", text.text);
        board.apply_cea(&cea(CeaEventKind::ActionFinished, 1, "goto"));
        assert_eq!(board.plan_text(0).running, None);
        board.apply_planner(&planner(PlannerEventKind::Replanned, 0, "cup1 moved"));
        let text = board.plan_text(0);
        assert_eq!((text.state.as_str(), text.last_replan_cause.as_str()), ("Planning", "cup1 moved"));
        assert!(text.text.ends_with("last replan: cup1 moved"), "{}", text.text);
    }

    #[test]
    fn a_full_queue_counts_what_it_does_not_list() {
        let mut board = PlanBoard::new();
        for id in 0..QUEUE_CAPACITY as u64 + 3 {
            board.apply_cea(&cea(CeaEventKind::ActionQueued, id, "goto"));
        }
        let text = board.plan_text(0);
        assert_eq!((text.queue.len(), text.queue_not_listed), (QUEUE_CAPACITY, 3));
        assert!(text.text.contains("… and 3 more"));
    }
}
