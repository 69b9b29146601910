//! Step costs from the episodic memory: the planner's view of the thesis's *M*.
//!
//! The LTM serves the success counts of every OAC × object class × hand it has
//! episodes of (`getReliability`); the planner starts from them and counts on
//! from the executive's events it reads anyway, so an OAC that has just failed
//! costs more in the very next plan. A ground step's penalty is its expected
//! ticks until success in units of [`spoac_episodes::PENALTY_TICKS`]
//! ([`spoac_episodes::step_penalty`]); the search keeps plans shortest first and
//! takes the cheapest among the shortest ([`spoac_planner::pks::plan_with_penalties`]).

use std::collections::HashMap;

use spoac_episodes::{EpisodeBuilder, Reliability, ReliabilityRow};
use spoac_ipc_schema::keys::{self, ids};
use spoac_ipc_schema::{CeaEvent, StmSnapshot, Value};

/// What the planner knows of past episodes, and the classes of the objects it sees.
#[derive(Debug)]
pub struct StepCosts {
    served_rows: Vec<ReliabilityRow>,
    reliability: Reliability,
    builder: EpisodeBuilder,
    classes: HashMap<String, String>,
    served: u64,
    counted: u64,
}

impl StepCosts {
    /// Costs from the rows the LTM served.
    pub fn from_rows(rows: Vec<ReliabilityRow>) -> StepCosts {
        let served = rows.iter().map(|r| r.attempts).sum();
        StepCosts {
            reliability: Reliability::from_rows(rows.clone()),
            served_rows: rows,
            builder: EpisodeBuilder::new("planner"),
            classes: HashMap::new(),
            served,
            counted: 0,
        }
    }

    /// The rows the LTM served at start (what a recording keeps to replay with).
    pub fn served_rows(&self) -> &[ReliabilityRow] {
        &self.served_rows
    }

    /// Attempts the LTM served at start.
    pub fn served(&self) -> u64 {
        self.served
    }

    /// Attempts counted from the executive's events since.
    pub fn counted(&self) -> u64 {
        self.counted
    }

    /// Remembers the class (`ivt.name`) of every object the snapshot has one for.
    pub fn snapshot(&mut self, snapshot: &StmSnapshot) {
        for object in snapshot.objects() {
            if let Some(Value::Symbol(class)) = object.value(keys::IVT_NAME)
                && self.classes.get(object.id().as_str()).is_none_or(|c| c != class.as_str())
            {
                self.classes.insert(object.id().as_str().to_owned(), class.as_str().to_owned());
            }
        }
    }

    /// Counts an OAC that ended, as the LTM counts it.
    pub fn cea_event(&mut self, event: &CeaEvent) {
        if let Some(mut episode) = self.builder.on_event(event) {
            episode.object_class = episode.params.iter().find_map(|p| self.classes.get(p)).cloned();
            episode.object = episode
                .object_class
                .as_ref()
                .and_then(|_| episode.params.iter().find(|p| self.classes.contains_key(*p)).cloned());
            self.counted += u64::from(self.reliability.add(&episode));
        }
    }

    /// The penalty of `action(args…)`: 0 when nothing is known of the OAC.
    pub fn penalty(&self, action: &str, args: &[&str]) -> u32 {
        let hand = args.iter().copied().find(|a| ids::hand_index(a).is_some());
        let class = args.iter().find_map(|a| self.classes.get(*a)).map(String::as_str);
        self.reliability.estimate(action, class, hand).map_or(0, |e| spoac_episodes::step_penalty(&e))
    }

    /// Whether there is anything to cost steps by.
    pub fn is_empty(&self) -> bool {
        self.reliability.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use spoac_ipc_schema::{ActionOutcome, CeaEventKind, FailureReason, Name, OacInstance};

    fn row(hand: &str, attempts: u64, successes: u64) -> ReliabilityRow {
        ReliabilityRow {
            oac: "grasp".into(),
            object_class: Some("cup".into()),
            hand: Some(hand.into()),
            attempts,
            successes,
            ticks: 60 * attempts,
            timed: attempts,
        }
    }

    fn cup_snapshot() -> Box<StmSnapshot> {
        let mut snapshot = StmSnapshot::new_boxed();
        let cup = snapshot.push_object(Name::new("cup1").unwrap()).unwrap();
        cup.set(Name::new(keys::IVT_NAME).unwrap(), Value::Symbol(Name::new("cup").unwrap()), 0, 0).unwrap();
        snapshot
    }

    #[test]
    fn a_hand_that_has_failed_costs_more_and_nothing_known_costs_nothing() {
        let mut costs = StepCosts::from_rows(vec![row("leftHand", 10, 2), row("rightHand", 10, 10)]);
        costs.snapshot(&cup_snapshot());
        let left = costs.penalty("grasp", &["cup1", "Stove", "leftHand"]);
        let right = costs.penalty("grasp", &["cup1", "Stove", "rightHand"]);
        assert!(left > 2 * right && right > 0, "{left} {right}");
        assert_eq!(costs.penalty("move", &["Stove", "Fridge"]), 0);
        assert_eq!(costs.served(), 20);
    }

    #[test]
    fn a_failure_the_planner_reads_counts_at_once() {
        let mut costs = StepCosts::from_rows(vec![row("leftHand", 1, 1), row("rightHand", 1, 1)]);
        costs.snapshot(&cup_snapshot());
        let before = costs.penalty("grasp", &["cup1", "Stove", "leftHand"]);
        let oac = OacInstance::new(9, "grasp", &["cup1", "Stove", "leftHand"]).unwrap();
        for (tick, kind, outcome, reason) in [
            (100, CeaEventKind::ActionStarted, ActionOutcome::None, FailureReason::None),
            (160, CeaEventKind::ActionFinished, ActionOutcome::Failed, FailureReason::ObjectSlipped),
        ] {
            costs.cea_event(&CeaEvent {
                sequence: tick,
                tick,
                timestamp_ns: 0,
                kind,
                outcome,
                reason,
                queue_len: 0,
                action: oac,
                detail: Name::EMPTY,
            });
        }
        assert_eq!(costs.counted(), 1);
        assert!(costs.penalty("grasp", &["cup1", "Stove", "leftHand"]) > before);
        // A starved LTM says nothing about the grasp.
        let other = OacInstance::new(10, "grasp", &["cup1", "Stove", "rightHand"]).unwrap();
        costs.cea_event(&CeaEvent {
            sequence: 300,
            tick: 300,
            timestamp_ns: 0,
            kind: CeaEventKind::ActionFinished,
            outcome: ActionOutcome::Failed,
            reason: FailureReason::LtmTimeout,
            queue_len: 0,
            action: other,
            detail: Name::EMPTY,
        });
        assert_eq!(costs.counted(), 1);
    }
}
