//! Normalising two decision streams and finding their first difference (the
//! rules are in the [module docs](super)).

use core::fmt;
use spoac_ipc_schema::{CeaCommandKind, OacInstance, PlannerEventKind};

use super::{Decision, Timed, UnsupportedInput, is_planner_decision};
use crate::planner::{PLANNER_INSTANCE_BASE, PLANNER_INSTANCE_LIMIT, WAKE_TIMEOUT};

/// The outcome of comparing recorded and replayed decisions.
#[derive(Debug, Clone, PartialEq)]
pub enum Comparison {
    /// Every decision agrees (`count` recorded decisions of the planner).
    Agree {
        /// How many decisions were compared.
        count: usize,
    },
    /// The first difference.
    Differ(Box<Difference>),
}

impl Comparison {
    /// True when every decision agrees.
    pub fn agrees(&self) -> bool {
        matches!(self, Comparison::Agree { .. })
    }

    /// The difference, if any.
    pub fn difference(&self) -> Option<&Difference> {
        match self {
            Comparison::Agree { .. } => None,
            Comparison::Differ(d) => Some(d),
        }
    }
}

impl fmt::Display for Comparison {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Comparison::Agree { count } => write!(f, "the replayed planner agrees on all {count} decisions"),
            Comparison::Differ(difference) => difference.fmt(f),
        }
    }
}

/// How a decision differs.
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub enum DifferenceKind {
    /// Both decided something here, and some fields differ.
    Changed,
    /// The recording has a decision the replay did not take.
    Missing,
    /// The replay took a decision the recording does not have.
    Extra,
    /// An input the replay cannot carry out (from here on the two cannot agree).
    Unsupported(UnsupportedInput),
}

/// One field of a decision that differs, as printed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FieldDifference {
    /// The field (`kind`, `action`, `instance`, `text`, `step`, `plan length`, `replans`).
    pub field: &'static str,
    /// Its recorded value.
    pub recorded: String,
    /// Its replayed value.
    pub replayed: String,
}

/// The first place where the replayed planner decided otherwise.
#[derive(Debug, Clone, PartialEq)]
pub struct Difference {
    /// Index of the decision in the recorded slice (for [`DifferenceKind::Extra`],
    /// in the replayed one).
    pub index: usize,
    /// When (ns): the recorded decision's time, the replayed one's for an extra
    /// decision, the input's for an unsupported one.
    pub at_ns: u64,
    /// The time printed times are counted from (ns).
    pub origin_ns: u64,
    /// How it differs.
    pub kind: DifferenceKind,
    /// The recorded decision, `None` when it is missing there.
    pub recorded: Option<Timed<Decision>>,
    /// The replayed decision, `None` when the replay did not take one.
    pub replayed: Option<Timed<Decision>>,
    /// The fields that differ (for [`DifferenceKind::Changed`]).
    pub fields: Vec<FieldDifference>,
    /// What the replayed planner knew then: the literals it observed in the last
    /// snapshot fed (filled by [`Replay::compare`](super::Replay::compare)).
    pub knew: Vec<String>,
}

impl Difference {
    pub(super) fn unsupported(index: usize, input: &Timed<UnsupportedInput>) -> Difference {
        Difference {
            index,
            at_ns: input.at_ns,
            origin_ns: input.at_ns,
            kind: DifferenceKind::Unsupported(input.value.clone()),
            recorded: None,
            replayed: None,
            fields: Vec::new(),
            knew: Vec::new(),
        }
    }
}

impl fmt::Display for Difference {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let seconds = self.at_ns.saturating_sub(self.origin_ns) as f64 / 1e9;
        write!(f, "first difference at {seconds:.3} s (decision {}): ", self.index)?;
        let side = |d: &Option<Timed<Decision>>| d.as_ref().map_or("nothing".to_owned(), |d| d.value.to_string());
        match &self.kind {
            DifferenceKind::Unsupported(input) => write!(f, "{input}")?,
            kind => {
                write!(f, "recorded {}, replayed {}", side(&self.recorded), side(&self.replayed))?;
                match kind {
                    DifferenceKind::Missing => f.write_str(" (missing from the replay)")?,
                    DifferenceKind::Extra => f.write_str(" (extra in the replay)")?,
                    _ => {}
                }
            }
        }
        if !self.fields.is_empty() {
            f.write_str("\nfields: ")?;
            for (i, field) in self.fields.iter().enumerate() {
                let sep = if i > 0 { "; " } else { "" };
                write!(f, "{sep}{} (recorded {:?}, replayed {:?})", field.field, field.recorded, field.replayed)?;
            }
        }
        write!(f, "\nplanner knew: {}", if self.knew.is_empty() { "nothing".to_owned() } else { self.knew.join(", ") })
    }
}

/// Prints `start grasp(cup1, Stove, rightHand) #1099511627781`, `plan-found [3]: …`.
impl fmt::Display for Decision {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Decision::Command(c) => {
                write!(f, "{}", command_word(c.kind))?;
                if !c.action.is_none() {
                    write!(f, " {} #{}", call(&c.action), c.action.instance_id)?;
                }
                Ok(())
            }
            Decision::Event(e) => {
                write!(f, "{} [step {}/{}, replans {}]", event_word(e.kind), e.step_index, e.plan_length, e.replans)?;
                if !e.action.is_none() {
                    write!(f, " {} #{}", call(&e.action), e.action.instance_id)?;
                }
                if !e.text.as_str().is_empty() {
                    write!(f, ": {}", e.text)?;
                }
                Ok(())
            }
        }
    }
}

fn command_word(kind: CeaCommandKind) -> &'static str {
    match kind {
        CeaCommandKind::StartAction => "start",
        CeaCommandKind::InjectAction => "inject",
        CeaCommandKind::StopAction => "stop",
        CeaCommandKind::TaskComplete => "task-complete",
        CeaCommandKind::Pause => "pause",
        CeaCommandKind::Unpause => "unpause",
        CeaCommandKind::Reset => "reset",
        CeaCommandKind::Assume => "assume",
    }
}

fn event_word(kind: PlannerEventKind) -> &'static str {
    match kind {
        PlannerEventKind::GoalSet => "goal-set",
        PlannerEventKind::PlanFound => "plan-found",
        PlannerEventKind::StepSent => "step-sent",
        PlannerEventKind::Replanned => "replanned",
        PlannerEventKind::GoalReached => "goal-reached",
        PlannerEventKind::GoalUnreachable => "goal-unreachable",
        PlannerEventKind::PlanStopped => "plan-stopped",
    }
}

/// `grasp(cup1, Stove, rightHand)`, without the instance id.
fn call(oac: &OacInstance) -> String {
    let params: Vec<&str> = oac.params().iter().map(|p| p.as_str()).collect();
    format!("{}({})", oac.name, params.join(", "))
}

/// A decision as the fields that are compared.
type Fields = Vec<(&'static str, String)>;

/// One stream, normalised: per topic, the index of each decision and its fields.
struct Normalised<'a> {
    commands: Vec<(usize, &'a Timed<Decision>, Fields)>,
    events: Vec<(usize, &'a Timed<Decision>, Fields)>,
}

/// Instance ids as offsets from the lowest planner id of the stream: a planner
/// numbers from its start time, one more for each OAC it sends.
struct Ids {
    base: u64,
}

impl Ids {
    fn of(stream: &[Timed<Decision>]) -> Ids {
        let planner = |oac: &OacInstance| (PLANNER_INSTANCE_BASE..PLANNER_INSTANCE_LIMIT).contains(&oac.instance_id);
        let lowest = stream
            .iter()
            .map(|d| match &d.value {
                Decision::Command(c) => c.action,
                Decision::Event(e) => e.action,
            })
            .filter(planner)
            .map(|oac| oac.instance_id)
            .min();
        Ids { base: lowest.map_or(0, |id| id - 1) }
    }

    fn of_oac(&self, oac: &OacInstance) -> String {
        if oac.instance_id == 0 {
            return "none".to_owned();
        }
        match oac.instance_id.checked_sub(self.base) {
            Some(offset) if self.base > 0 => format!("id {offset} of the run"),
            _ => format!("#{}", oac.instance_id),
        }
    }
}

impl<'a> Normalised<'a> {
    fn of(stream: &'a [Timed<Decision>]) -> Normalised<'a> {
        let ids = Ids::of(stream);
        let mut commands = Vec::new();
        for (index, decision) in stream.iter().enumerate() {
            if let Decision::Command(c) = &decision.value
                && is_planner_decision(c)
            {
                let fields = vec![
                    ("kind", command_word(c.kind).to_owned()),
                    ("action", call(&c.action)),
                    ("instance", ids.of_oac(&c.action)),
                ];
                commands.push((index, decision, fields));
            }
        }
        let mut events = Vec::new();
        for (index, decision) in stream.iter().enumerate() {
            if let Decision::Event(e) = &decision.value {
                let fields = vec![
                    ("kind", event_word(e.kind).to_owned()),
                    ("step", e.step_index.to_string()),
                    ("plan length", e.plan_length.to_string()),
                    ("replans", e.replans.to_string()),
                    ("action", call(&e.action)),
                    ("instance", ids.of_oac(&e.action)),
                    ("text", e.text.as_str().to_owned()),
                ];
                events.push((index, decision, fields));
            }
        }
        Normalised { commands, events }
    }
}

fn differing(recorded: &Fields, replayed: &Fields) -> Vec<FieldDifference> {
    recorded
        .iter()
        .zip(replayed)
        .filter(|(a, b)| a.1 != b.1)
        .map(|(a, b)| FieldDifference { field: a.0, recorded: a.1.clone(), replayed: b.1.clone() })
        .collect()
}

/// The first difference on one topic.
fn first_on(
    recorded: &[(usize, &Timed<Decision>, Fields)],
    replayed: &[(usize, &Timed<Decision>, Fields)],
) -> Option<Difference> {
    let same = |a: Option<&(usize, &Timed<Decision>, Fields)>, b: Option<&(usize, &Timed<Decision>, Fields)>| matches!((a, b), (Some(a), Some(b)) if a.2 == b.2);
    let difference = |kind, index, at_ns, rec: Option<&Timed<Decision>>, rep: Option<&Timed<Decision>>, fields| {
        Some(Difference {
            index,
            at_ns,
            origin_ns: 0,
            kind,
            recorded: rec.cloned(),
            replayed: rep.cloned(),
            fields,
            knew: Vec::new(),
        })
    };
    for i in 0..recorded.len().max(replayed.len()) {
        match (recorded.get(i), replayed.get(i)) {
            (Some(a), Some(b)) if a.2 == b.2 => continue,
            (Some(a), Some(b)) => {
                // One decision more on one side, and the streams go on alike.
                if same(Some(a), replayed.get(i + 1)) {
                    return difference(DifferenceKind::Extra, b.0, b.1.at_ns, None, Some(b.1), Vec::new());
                }
                if same(recorded.get(i + 1), Some(b)) {
                    return difference(DifferenceKind::Missing, a.0, a.1.at_ns, Some(a.1), None, Vec::new());
                }
                return difference(
                    DifferenceKind::Changed,
                    a.0,
                    a.1.at_ns,
                    Some(a.1),
                    Some(b.1),
                    differing(&a.2, &b.2),
                );
            }
            (Some(a), None) => return difference(DifferenceKind::Missing, a.0, a.1.at_ns, Some(a.1), None, Vec::new()),
            (None, Some(b)) => return difference(DifferenceKind::Extra, b.0, b.1.at_ns, None, Some(b.1), Vec::new()),
            (None, None) => break,
        }
    }
    None
}

/// Compares recorded and replayed decisions after normalising both (see the
/// [module docs](super)): each topic in its own order, the earliest difference
/// of the two reported. Commands that are not the planner's
/// ([`is_planner_decision`]) are left out on both sides.
pub fn compare(recorded: &[Timed<Decision>], replayed: &[Timed<Decision>]) -> Comparison {
    let rec = Normalised::of(recorded);
    let rep = Normalised::of(replayed);
    let commands = first_on(&rec.commands, &rep.commands);
    let events = first_on(&rec.events, &rep.events);
    // One wake-up's commands and events are sent together: an event that differs
    // within a wake-up of a differing command is the same difference, and the
    // event says more (the plan, the cause).
    let same_wake_ns = WAKE_TIMEOUT.as_nanos() as u64;
    let first = match (commands, events) {
        (Some(c), Some(e)) => Some(if e.at_ns <= c.at_ns.saturating_add(same_wake_ns) { e } else { c }),
        (c, e) => c.or(e),
    };
    match first {
        None => Comparison::Agree { count: rec.commands.len() + rec.events.len() },
        Some(mut difference) => {
            let first_ns = recorded.iter().chain(replayed).map(|d| d.at_ns).min().unwrap_or(0);
            difference.origin_ns = first_ns.min(difference.at_ns);
            Comparison::Differ(Box::new(difference))
        }
    }
}
