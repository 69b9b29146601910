//! Turns what the LTM sees — the executive's configuration requests and its
//! `cea/events`, the planner's `plan/events` — into [`Episode`]s.
//!
//! A configuration request carries the OAC instance and the short-term memory
//! of its parameter objects at the time the executive asked (when it was
//! commanded); the answer says which rule matched. The events then say when it
//! started and how it ended. An instance whose configuration the builder never
//! saw (the LTM restarted in between) still becomes an episode, from the
//! event's instance alone.
//!
//! Bounded: at most [`MAX_OPEN`] instances are open at once; beyond that the
//! oldest is forgotten and counted in [`EpisodeBuilder::forgotten`]. The
//! events' sequence numbers tell a gap ([`EpisodeBuilder::events_missed`]) from
//! a restarted executive, whose open instances are forgotten.

use std::collections::{HashMap, VecDeque};

use spoac_ipc_schema::keys::{self, ids};
use spoac_ipc_schema::{
    ActionConfigRequest, ActionConfigResponse, ActionOutcome, CeaEvent, CeaEventKind, ConfigStatus, FailureReason,
    OacInstance, PlannerEvent, PlannerEventKind, StmObject, Value,
};

use crate::episode::{Episode, Outcome};

/// Most OAC instances tracked between their configuration and their end.
pub const MAX_OPEN: usize = 256;

#[derive(Debug, Clone, Default)]
struct Open {
    oac: String,
    params: Vec<String>,
    action: Option<String>,
    rule: Option<u16>,
    hand: Option<String>,
    object: Option<String>,
    object_class: Option<String>,
    object_size: Option<[f32; 3]>,
    object_location: Option<String>,
    start_tick: Option<u64>,
}

impl Open {
    fn from_instance(oac: &OacInstance) -> Open {
        let params: Vec<String> = oac.params().iter().map(|p| p.as_str().to_owned()).collect();
        let hand = params.iter().find(|p| ids::hand_index(p).is_some()).cloned();
        Open { oac: oac.name.as_str().to_owned(), params, hand, ..Open::default() }
    }
}

/// Pairs starts with ends; one per LTM process.
#[derive(Debug)]
pub struct EpisodeBuilder {
    run: String,
    open: HashMap<u64, Open>,
    order: VecDeque<u64>,
    task: Option<u32>,
    goal: Option<String>,
    previous: Option<(String, Outcome)>,
    forgotten: u64,
    /// The sequence number the executive's next event should carry.
    next_sequence: Option<u64>,
    events_missed: u64,
}

impl EpisodeBuilder {
    /// A builder for run `run` (see [`Episode::run`]).
    pub fn new(run: &str) -> EpisodeBuilder {
        EpisodeBuilder {
            run: run.to_owned(),
            open: HashMap::with_capacity(MAX_OPEN),
            order: VecDeque::with_capacity(2 * MAX_OPEN),
            task: None,
            goal: None,
            previous: None,
            forgotten: 0,
            next_sequence: None,
            events_missed: 0,
        }
    }

    /// The run's name.
    pub fn run(&self) -> &str {
        &self.run
    }

    /// Instances forgotten because more than [`MAX_OPEN`] were open.
    pub fn forgotten(&self) -> u64 {
        self.forgotten
    }

    /// Executive events never seen (gaps in their sequence numbers).
    pub fn events_missed(&self) -> u64 {
        self.events_missed
    }

    /// Instances open now.
    pub fn open_count(&self) -> usize {
        self.open.len()
    }

    fn entry(&mut self, oac: &OacInstance) -> &mut Open {
        let id = oac.instance_id;
        if !self.open.contains_key(&id) {
            if self.open.len() >= MAX_OPEN {
                while let Some(old) = self.order.pop_front() {
                    if self.open.remove(&old).is_some() {
                        self.forgotten += 1;
                        break;
                    }
                }
            }
            if self.order.len() >= 2 * MAX_OPEN {
                // Ended instances leave their id behind in `order`.
                let open = &self.open;
                self.order.retain(|id| open.contains_key(id));
            }
            self.order.push_back(id);
            self.open.insert(id, Open::from_instance(oac));
        }
        self.open.get_mut(&id).expect("inserted above")
    }

    /// Forgets every open instance and the chain (a reset, or an executive
    /// that restarted: its instance ids start over). Returns how many were open.
    pub fn forget_open(&mut self) -> usize {
        let open = self.open.len();
        self.open.clear();
        self.order.clear();
        self.previous = None;
        open
    }

    /// The executive asked for `request.oac`'s configuration and got `response`.
    pub fn on_config(&mut self, request: &ActionConfigRequest, response: &ActionConfigResponse) {
        let oac = request.oac;
        if oac.instance_id == 0 {
            return;
        }
        let objects: Vec<StmObject> = request.objects().to_vec();
        let open = self.entry(&oac);
        open.action = (!response.action.as_str().is_empty()).then(|| response.action.as_str().to_owned());
        open.rule = match response.status {
            ConfigStatus::Matched => u16::try_from(response.matched_rule).ok(),
            _ => None,
        };
        let object = open
            .params
            .iter()
            .find_map(|p| objects.iter().find(|o| o.id().as_str() == p && o.value(keys::IVT_NAME).is_some()));
        if let Some(object) = object {
            open.object = Some(object.id().as_str().to_owned());
            open.object_class = symbol(object.value(keys::IVT_NAME));
            open.object_size = match object.value(keys::IVT_SIZE) {
                Some(Value::Vec3(v)) => Some(v),
                _ => None,
            };
            open.object_location = symbol(object.value(keys::OBJ_LOCATION));
            if open.hand.is_none() {
                open.hand = symbol(object.value(keys::IN_HAND));
            }
        }
    }

    /// A planner event: a new goal starts a new task.
    pub fn on_planner_event(&mut self, event: &PlannerEvent) {
        if event.kind == PlannerEventKind::GoalSet {
            self.task = Some(self.task.map_or(1, |t| t.saturating_add(1)));
            self.goal = Some(event.text.as_str().to_owned());
        }
    }

    /// An executive event; returns the episode it ends, if it ends one.
    pub fn on_event(&mut self, event: &CeaEvent) -> Option<Episode> {
        match self.next_sequence {
            Some(expected) if event.sequence > expected => self.events_missed += event.sequence - expected,
            // A restarted executive counts from 1 again, and numbers its own
            // instances anew: what the old one had open never ends.
            Some(expected) if event.sequence < expected => {
                self.forget_open();
            }
            _ => {}
        }
        self.next_sequence = Some(event.sequence + 1);
        match event.kind {
            CeaEventKind::ActionQueued | CeaEventKind::ActionStarting => {
                if event.action.instance_id != 0 {
                    self.entry(&event.action);
                }
                None
            }
            CeaEventKind::ActionStarted => {
                if event.action.instance_id != 0 {
                    let open = self.entry(&event.action);
                    open.start_tick.get_or_insert(event.tick);
                }
                None
            }
            CeaEventKind::ActionFinished | CeaEventKind::ActionStopped => {
                if event.action.instance_id == 0 {
                    return None;
                }
                let open =
                    self.open.remove(&event.action.instance_id).unwrap_or_else(|| Open::from_instance(&event.action));
                let outcome = match (event.kind, event.outcome) {
                    (CeaEventKind::ActionStopped, _) | (_, ActionOutcome::Stopped) => Outcome::Stopped,
                    (_, ActionOutcome::Failed) => Outcome::Failed,
                    _ => Outcome::Finished,
                };
                let reason = (event.reason != FailureReason::None).then(|| event.reason.as_str().to_owned());
                let (previous_oac, previous_outcome) = match self.previous.take() {
                    Some((oac, outcome)) => (Some(oac), Some(outcome)),
                    None => (None, None),
                };
                // Only what ran is a predecessor: an OAC taken off the queue
                // before it started makes no transition.
                if open.start_tick.is_some() {
                    self.previous = Some((open.oac.clone(), outcome));
                } else {
                    self.previous = previous_oac.clone().zip(previous_outcome);
                }
                Some(Episode {
                    run: self.run.clone(),
                    task: self.task,
                    goal: self.goal.clone(),
                    instance_id: event.action.instance_id,
                    oac: open.oac,
                    params: open.params,
                    action: open.action,
                    rule: open.rule,
                    hand: open.hand,
                    object: open.object,
                    object_class: open.object_class,
                    object_size: open.object_size,
                    object_location: open.object_location,
                    start_tick: open.start_tick,
                    end_tick: event.tick,
                    outcome,
                    reason,
                    previous_oac,
                    previous_outcome,
                })
            }
            CeaEventKind::Resetted => {
                // A reset stops what ran (with events, first) and clears the
                // queue without any; nothing open can end any more.
                self.forget_open();
                None
            }
            _ => None,
        }
    }
}

fn symbol(value: Option<Value>) -> Option<String> {
    match value {
        Some(Value::Symbol(name) | Value::Ref(name)) => Some(name.as_str().to_owned()),
        _ => None,
    }
}
