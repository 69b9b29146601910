//! The planner's goal as the executive follows it on `plan/events`: the executive
//! outlives planners, so it keeps the goal a planner announced (a restarted
//! planner asks `cea/info` for it) and tells the loop's search what an
//! unreachable goal names. Followed by the I/O thread, not in the loop.

use spoac_ipc_schema::{PlannerEvent, PlannerEventKind, Text};

use crate::controllers::{WantedObjects, goal_constants};

/// The planner's goal, followed on `plan/events`.
#[derive(Debug, Default, Clone)]
pub struct GoalRecord {
    text: Text,
    active: bool,
    /// The planner last said the goal is unreachable.
    unreachable: bool,
}

impl GoalRecord {
    /// The goal's formula as the planner announced it.
    pub fn text(&self) -> Text {
        self.text
    }

    /// Whether the goal is being worked on (set, not yet reached or stopped).
    pub fn is_active(&self) -> bool {
        self.active
    }

    /// The executive was reset: the goal is no longer worked on.
    pub fn reset(&mut self) {
        self.active = false;
    }

    /// Follows one event; returns what the loop's search should look for when that
    /// changes: the goal's constants while the planner says it cannot reach the
    /// goal, nothing once it has a plan again or the goal is gone.
    pub fn planner_event(&mut self, event: &PlannerEvent) -> Option<WantedObjects> {
        match event.kind {
            PlannerEventKind::GoalSet => {
                self.text = event.text;
                self.active = true;
                self.stop_searching()
            }
            PlannerEventKind::GoalReached | PlannerEventKind::PlanStopped => {
                self.active = false;
                self.stop_searching()
            }
            PlannerEventKind::PlanFound => self.stop_searching(),
            PlannerEventKind::GoalUnreachable if self.active && !self.unreachable => {
                self.unreachable = true;
                Some(goal_constants(self.text.as_str()))
            }
            _ => None,
        }
    }

    /// An empty list for the loop when the search was on, else nothing to send.
    fn stop_searching(&mut self) -> Option<WantedObjects> {
        std::mem::take(&mut self.unreachable).then(WantedObjects::default)
    }
}

#[cfg(test)]
mod tests {
    use spoac_ipc_schema::{OacInstance, PlannerEvent, PlannerEventKind, Text};

    use super::GoalRecord;

    fn event(kind: PlannerEventKind, text: &str) -> PlannerEvent {
        PlannerEvent {
            sequence: 0,
            timestamp_ns: 0,
            kind,
            step_index: 0,
            plan_length: 0,
            replans: 0,
            search_ns: 0,
            action: OacInstance::NONE,
            text: Text::new(text).unwrap(),
        }
    }

    fn wanted(record: &mut GoalRecord, kind: PlannerEventKind) -> Option<Vec<String>> {
        record.planner_event(&event(kind, "")).map(|w| w.iter().map(|n| n.as_str().to_owned()).collect())
    }

    #[test]
    fn the_search_is_told_what_an_unreachable_goal_names_and_told_to_stop_once_there_is_a_plan() {
        let mut record = GoalRecord::default();
        assert_eq!(wanted(&mut record, PlannerEventKind::GoalUnreachable), None, "no goal known yet");
        assert!(record.planner_event(&event(PlannerEventKind::GoalSet, "K(objLocation(cup2, Sideboard))")).is_none());
        assert!(record.is_active());
        let names = wanted(&mut record, PlannerEventKind::GoalUnreachable).expect("the goal's constants");
        assert_eq!(names, ["cup2", "Sideboard"]);
        assert_eq!(wanted(&mut record, PlannerEventKind::GoalUnreachable), None, "told once");
        assert_eq!(wanted(&mut record, PlannerEventKind::PlanFound), Some(vec![]), "a plan: stop searching");
        assert_eq!(wanted(&mut record, PlannerEventKind::StepSent), None);
        assert!(wanted(&mut record, PlannerEventKind::GoalUnreachable).is_some());
        assert_eq!(wanted(&mut record, PlannerEventKind::GoalReached), Some(vec![]));
        assert!(!record.is_active());
        assert_eq!(wanted(&mut record, PlannerEventKind::GoalUnreachable), None, "the goal is gone");
    }
}
