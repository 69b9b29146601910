//! CEA and planner events as `foxglove.Log` lines. The logger name is the service
//! the event came from (`cea/events`, `plan/events`), so the Log panel can filter
//! by it. Levels: what went wrong but is recovered from by replanning (a failed
//! action, a replan) is a warning; a refusal or an unreachable goal is an error;
//! the idle queue-empty ping is debug; everything else is info.

use foxglove::messages::Log;
use foxglove::messages::log::Level;
use spoac_ipc_schema::services::{CEA_EVENTS, PLAN_EVENTS};
use spoac_ipc_schema::{ActionOutcome, CeaEvent, CeaEventKind, FailureReason, PlannerEvent, PlannerEventKind};

use crate::timestamp;

/// One CEA event as a log line: what happened, the OAC call, the outcome and
/// reason, the detail, and the tick and queue length.
pub fn cea_event_log(event: &CeaEvent) -> Log {
    let action = event.action;
    let (level, what) = match event.kind {
        CeaEventKind::ActionStarting => (Level::Info, format!("starting {action}")),
        CeaEventKind::ActionStarted => (Level::Info, format!("started {action}")),
        CeaEventKind::ActionFinished | CeaEventKind::ActionStopped => {
            let verb = if event.kind == CeaEventKind::ActionStopped { "stopped" } else { "finished" };
            let level = if event.outcome == ActionOutcome::Failed { Level::Warning } else { Level::Info };
            (level, format!("{verb} {action}: {}", outcome_word(event.outcome)))
        }
        CeaEventKind::TaskCompleted => (Level::Info, "task completed".to_owned()),
        CeaEventKind::Paused => (Level::Info, "paused".to_owned()),
        CeaEventKind::Unpaused => (Level::Info, "unpaused".to_owned()),
        CeaEventKind::Resetted => (Level::Info, "reset".to_owned()),
        CeaEventKind::QueueFull => (Level::Error, format!("queue full, refused {action}")),
        CeaEventKind::CommandRejected => (Level::Error, format!("rejected {action}")),
        CeaEventKind::QueueEmpty => (Level::Debug, "queue empty".to_owned()),
        CeaEventKind::ActionQueued => (Level::Info, format!("queued {action}")),
    };
    let mut message = what;
    if event.reason != FailureReason::None {
        message.push_str(&format!(" ({})", event.reason.as_str()));
    }
    if !event.detail.is_empty() {
        message.push_str(&format!(" [{}]", event.detail));
    }
    message.push_str(&format!(" · tick {} · queue {}", event.tick, event.queue_len));
    log(level, message, CEA_EVENTS.path, event.timestamp_ns)
}

/// One planner event as a log line: the goal, the plan, the step sent, or the
/// replan with its cause.
pub fn planner_event_log(event: &PlannerEvent) -> Log {
    let text = event.text.as_str();
    let (level, message) = match event.kind {
        PlannerEventKind::GoalSet => (Level::Info, format!("goal set: {text}")),
        PlannerEventKind::PlanFound => (
            Level::Info,
            format!("plan found: {} steps in {:.1} ms: {text}", event.plan_length, event.search_ns as f64 / 1e6),
        ),
        PlannerEventKind::StepSent => {
            (Level::Info, format!("step {}/{} sent: {}", event.step_index + 1, event.plan_length, event.action))
        }
        PlannerEventKind::Replanned => (Level::Warning, format!("replan #{}: {text}", event.replans)),
        PlannerEventKind::GoalReached => (Level::Info, format!("goal reached after {} replans", event.replans)),
        PlannerEventKind::GoalUnreachable => (Level::Error, format!("goal unreachable: {text}")),
        PlannerEventKind::PlanStopped => (Level::Info, "plan stopped".to_owned()),
    };
    log(level, message, PLAN_EVENTS.path, event.timestamp_ns)
}

fn outcome_word(outcome: ActionOutcome) -> &'static str {
    match outcome {
        ActionOutcome::None => "no outcome",
        ActionOutcome::Succeeded => "succeeded",
        ActionOutcome::Failed => "failed",
        ActionOutcome::Stopped => "stopped",
    }
}

fn log(level: Level, message: String, name: &str, at_ns: u64) -> Log {
    Log {
        timestamp: Some(timestamp(at_ns)),
        level: level as i32,
        message,
        name: name.to_owned(),
        file: String::new(),
        line: 0,
    }
}

#[cfg(test)]
mod tests {
    use spoac_ipc_schema::{Name, OacInstance, Text};

    use super::*;

    fn cea(kind: CeaEventKind, outcome: ActionOutcome, reason: FailureReason) -> CeaEvent {
        CeaEvent {
            sequence: 4,
            tick: 120,
            timestamp_ns: 4_000_000_000,
            kind,
            outcome,
            reason,
            queue_len: 2,
            action: OacInstance::new(7, "grasp", &["cup1", "Stove", "rightHand"]).unwrap(),
            detail: Name::new("cup1").unwrap(),
        }
    }

    fn planner(kind: PlannerEventKind, text: &str) -> PlannerEvent {
        PlannerEvent {
            sequence: 1,
            timestamp_ns: 5_000_000_000,
            kind,
            step_index: 1,
            plan_length: 4,
            replans: 2,
            search_ns: 1_500_000,
            action: OacInstance::new(9, "goto", &["Stove"]).unwrap(),
            text: Text::new(text).unwrap(),
        }
    }

    #[test]
    fn a_failed_action_is_a_warning_with_the_call_outcome_and_reason() {
        let log = cea_event_log(&cea(CeaEventKind::ActionFinished, ActionOutcome::Failed, FailureReason::GraspMissed));
        assert_eq!(log.level, Level::Warning as i32);
        assert_eq!(log.name, "cea/events");
        assert_eq!(
            log.message,
            "finished grasp(cup1, Stove, rightHand)#7: failed (grasp-missed) [cup1] · tick 120 · queue 2"
        );
        assert_eq!(log.timestamp.unwrap().sec(), 4);
        let ok = cea_event_log(&cea(CeaEventKind::ActionFinished, ActionOutcome::Succeeded, FailureReason::None));
        assert_eq!(ok.level, Level::Info as i32);
        assert!(ok.message.starts_with("finished grasp(cup1, Stove, rightHand)#7: succeeded [cup1]"), "{}", ok.message);
    }

    #[test]
    fn refusals_are_errors_and_the_idle_ping_is_debug() {
        let rejected = cea(CeaEventKind::CommandRejected, ActionOutcome::None, FailureReason::UnknownOac);
        assert_eq!(cea_event_log(&rejected).level, Level::Error as i32);
        assert!(cea_event_log(&rejected).message.contains("unknown-oac"));
        let full = cea(CeaEventKind::QueueFull, ActionOutcome::None, FailureReason::QueueFull);
        assert_eq!(cea_event_log(&full).level, Level::Error as i32);
        let empty = cea(CeaEventKind::QueueEmpty, ActionOutcome::None, FailureReason::None);
        assert_eq!(cea_event_log(&empty).level, Level::Debug as i32);
    }

    #[test]
    fn a_replan_is_a_warning_with_its_cause_and_an_unreachable_goal_an_error() {
        let replan =
            planner_event_log(&planner(PlannerEventKind::Replanned, "preconds-true: objLocation(cup1) differs"));
        assert_eq!(replan.level, Level::Warning as i32);
        assert_eq!(replan.name, "plan/events");
        assert_eq!(replan.message, "replan #2: preconds-true: objLocation(cup1) differs");
        let unreachable = planner_event_log(&planner(PlannerEventKind::GoalUnreachable, "no cup known"));
        assert_eq!(unreachable.level, Level::Error as i32);
        let step = planner_event_log(&planner(PlannerEventKind::StepSent, ""));
        assert_eq!(step.message, "step 2/4 sent: goto(Stove)#9");
        let found = planner_event_log(&planner(PlannerEventKind::PlanFound, "goto(Stove); grasp(cup1)"));
        assert_eq!(found.message, "plan found: 4 steps in 1.5 ms: goto(Stove); grasp(cup1)");
    }
}
