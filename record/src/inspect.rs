//! `spoac inspect`: what a recording holds — its channels and counts, how long it
//! runs, what the recorder missed, where the file ends — and the task's timeline
//! (goals, plans, every OAC start and end with its result, replans), as text or JSON.

use std::collections::BTreeMap;

use serde::Serialize;
use spoac_ipc_schema::services;
use spoac_ipc_schema::{CeaEvent, CeaEventKind, PlanCommand, PlanCommandKind, PlannerEvent, PlannerEventKind};

use crate::channels::{RECORDED_TOPICS, RecorderStats, STATS_TOPIC};
use crate::reader::{End, ReadError, Recording};

/// A pause in a 30 Hz channel longer than this is reported as a gap.
pub const GAP_NS: u64 = 1_000_000_000;

/// One channel of the file.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct ChannelSummary {
    /// Topic.
    pub topic: String,
    /// Schema name.
    pub schema: String,
    /// Message encoding.
    pub encoding: String,
    /// Messages.
    pub messages: u64,
    /// Bytes of their data.
    pub bytes: u64,
}

/// A stretch without snapshots: the executive or the recorder was not running.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Gap {
    /// Seconds from the start of the recording.
    pub from_s: f64,
    /// Length (s).
    pub length_s: f64,
}

/// One line of the task timeline.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TimelineEntry {
    /// Seconds from the start of the recording.
    pub at_s: f64,
    /// Who said it: `planner`, `executive`, `command`.
    pub source: &'static str,
    /// What happened (`goal`, `plan`, `start`, `end`, `replan`, `goal-reached`, …).
    pub what: &'static str,
    /// The OAC call or text.
    pub detail: String,
}

/// Everything `spoac inspect` reports.
#[derive(Debug, Clone, Serialize)]
pub struct Inspection {
    /// The file.
    pub file: String,
    /// The group recorded.
    pub group: Option<String>,
    /// `complete`, or where and why the file stops.
    pub end: String,
    /// The file is complete.
    pub complete: bool,
    /// First to last message (s).
    pub duration_s: f64,
    /// Every channel.
    pub channels: Vec<ChannelSummary>,
    /// The recorder's last statistics, if it wrote any.
    pub recorder: Option<RecorderStats>,
    /// Messages the recorder missed or dropped (from its statistics).
    pub lost: u64,
    /// Gaps in `cea/snapshot`.
    pub gaps: Vec<Gap>,
    /// Per recorded service, sequence numbers missing between the first and last
    /// message in the file (single-publisher services only).
    pub sequence_holes: BTreeMap<String, u64>,
    /// The task timeline.
    pub timeline: Vec<TimelineEntry>,
}

/// Reads and summarises `recording`.
pub fn inspect(recording: &Recording) -> Result<Inspection, ReadError> {
    let start = recording.span().map_or(0, |(first, _)| first);
    let at = |ns: u64| ns.saturating_sub(start) as f64 / 1e9;
    let mut channels: BTreeMap<&str, ChannelSummary> = BTreeMap::new();
    for m in &recording.messages {
        let entry = channels.entry(m.topic.as_str()).or_insert_with(|| ChannelSummary {
            topic: m.topic.clone(),
            schema: m.schema.clone().unwrap_or_default(),
            encoding: m.encoding.clone(),
            messages: 0,
            bytes: 0,
        });
        entry.messages += 1;
        entry.bytes += m.data.len() as u64;
    }
    let recorder =
        recording.topic(STATS_TOPIC).last().and_then(|(_, m)| serde_json::from_slice::<RecorderStats>(&m.data).ok());
    let lost = recorder.as_ref().map_or(0, RecorderStats::lost);
    Ok(Inspection {
        file: recording.path.display().to_string(),
        group: recording.group().map(str::to_owned),
        end: recording.end.to_string(),
        complete: recording.end == End::Complete,
        duration_s: recording.span().map_or(0.0, |(a, b)| (b - a) as f64 / 1e9),
        channels: channels.into_values().collect(),
        recorder,
        lost,
        gaps: gaps(recording, &at),
        sequence_holes: sequence_holes(recording)?,
        timeline: timeline(recording, &at)?,
    })
}

fn gaps(recording: &Recording, at: &dyn Fn(u64) -> f64) -> Vec<Gap> {
    let times: Vec<u64> = recording.topic(services::CEA_SNAPSHOT.path).map(|(_, m)| m.log_ns).collect();
    times
        .windows(2)
        .filter(|w| w[1].saturating_sub(w[0]) > GAP_NS)
        .map(|w| Gap { from_s: at(w[0]), length_s: (w[1] - w[0]) as f64 / 1e9 })
        .collect()
}

/// Sequence numbers missing in the file itself, whatever the recorder said.
fn sequence_holes(recording: &Recording) -> Result<BTreeMap<String, u64>, ReadError> {
    let mut holes = BTreeMap::new();
    let events = services::CEA_EVENTS.path;
    let plan = services::PLAN_EVENTS.path;
    for path in [events, plan] {
        let mut last: Option<u64> = None;
        let mut missing = 0;
        for (index, _) in recording.topic(path) {
            let sequence = if path == events {
                recording.decode::<CeaEvent>(index)?.sequence
            } else {
                recording.decode::<PlannerEvent>(index)?.sequence
            };
            if let Some(l) = last
                && sequence > l
            {
                missing += sequence - l - 1;
            }
            last = Some(sequence);
        }
        holes.insert(path.to_owned(), missing);
    }
    debug_assert!(RECORDED_TOPICS.contains(&events));
    Ok(holes)
}

fn timeline(recording: &Recording, at: &dyn Fn(u64) -> f64) -> Result<Vec<TimelineEntry>, ReadError> {
    let mut entries = Vec::new();
    for (index, m) in recording.messages.iter().enumerate() {
        let entry = if m.topic == services::CEA_EVENTS.path {
            cea_entry(&*recording.decode::<CeaEvent>(index)?)
        } else if m.topic == services::PLAN_EVENTS.path {
            planner_entry(&*recording.decode::<PlannerEvent>(index)?)
        } else if m.topic == services::PLAN_COMMANDS.path {
            command_entry(&*recording.decode::<PlanCommand>(index)?)
        } else {
            None
        };
        if let Some((source, what, detail)) = entry {
            let detail = detail.split_whitespace().collect::<Vec<_>>().join(" ");
            entries.push(TimelineEntry { at_s: at(m.log_ns), source, what, detail });
        }
    }
    Ok(entries)
}

type Entry = Option<(&'static str, &'static str, String)>;

fn cea_entry(event: &CeaEvent) -> Entry {
    let what = match event.kind {
        CeaEventKind::ActionStarted => "start",
        CeaEventKind::ActionFinished => "end",
        CeaEventKind::ActionStopped => "stopped",
        CeaEventKind::QueueFull => "queue-full",
        CeaEventKind::CommandRejected => "rejected",
        CeaEventKind::Resetted => "reset",
        CeaEventKind::TaskCompleted => "task-complete",
        _ => return None,
    };
    let detail = match event.kind {
        CeaEventKind::ActionFinished | CeaEventKind::ActionStopped => {
            format!("{}: {:?}, {}", event.action, event.outcome, event.reason)
        }
        _ => event.action.to_string(),
    };
    Some(("executive", what, detail))
}

fn planner_entry(event: &PlannerEvent) -> Entry {
    let (what, detail) = match event.kind {
        PlannerEventKind::GoalSet => ("goal", event.text.as_str().to_owned()),
        PlannerEventKind::PlanFound => ("plan", format!("{} steps: {}", event.plan_length, event.text.as_str())),
        PlannerEventKind::Replanned => ("replan", format!("#{}: {}", event.replans, event.text.as_str())),
        PlannerEventKind::GoalReached => ("goal-reached", event.text.as_str().to_owned()),
        PlannerEventKind::GoalUnreachable => ("unreachable", event.text.as_str().to_owned()),
        PlannerEventKind::PlanStopped => ("stopped", event.text.as_str().to_owned()),
        PlannerEventKind::StepSent => return None,
    };
    Some(("planner", what, detail))
}

fn command_entry(command: &PlanCommand) -> Entry {
    let what = match command.kind {
        PlanCommandKind::SetGoal => "set-goal",
        PlanCommandKind::StartPlan => "start-plan",
        PlanCommandKind::StopPlan => "stop-plan",
        PlanCommandKind::ResetState => "reset-state",
        PlanCommandKind::LoadScenario => "load-scenario",
        PlanCommandKind::SetPolicy => "set-policy",
        PlanCommandKind::ActionFinished | PlanCommandKind::UpdateState => return None,
    };
    Some(("command", what, command.text.as_str().to_owned()))
}

impl core::fmt::Display for Inspection {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        writeln!(f, "recording {}", self.file)?;
        writeln!(f, "  group     {}", self.group.as_deref().unwrap_or("?"))?;
        writeln!(f, "  duration  {:.1} s", self.duration_s)?;
        writeln!(f, "  file      {}", self.end)?;
        match &self.recorder {
            Some(stats) => writeln!(
                f,
                "  recorder  {} missed, {} dropped, {} publisher restarts, {} ground truths ({} not answered)",
                stats.missed.iter().sum::<u64>(),
                stats.dropped.iter().sum::<u64>(),
                stats.restarts.iter().sum::<u64>(),
                stats.truths,
                stats.truth_timeouts
            )?,
            None => writeln!(f, "  recorder  wrote no statistics")?,
        }
        for gap in &self.gaps {
            writeln!(f, "  gap       no snapshots for {:.1} s from {:.1} s", gap.length_s, gap.from_s)?;
        }
        for (topic, holes) in self.sequence_holes.iter().filter(|(_, h)| **h > 0) {
            writeln!(f, "  holes     {topic}: {holes} sequence numbers missing")?;
        }
        writeln!(f, "channels")?;
        for c in &self.channels {
            writeln!(f, "  {:<16} {:<32} {:>8} messages {:>12} bytes", c.topic, c.schema, c.messages, c.bytes)?;
        }
        writeln!(f, "timeline")?;
        for e in &self.timeline {
            writeln!(f, "  {:>8.3} s  {:<9} {:<13} {}", e.at_s, e.source, e.what, e.detail)?;
        }
        Ok(())
    }
}
