//! `spoac bench record`: does the recorder keep up with a full group's traffic?
//!
//! One thread of this process publishes on the recorded topics at their real
//! rates, to absolute 30 Hz deadlines: a full [`StmSnapshot`] (every one of
//! [`STM_MAX_OBJECTS`] objects with [`STM_MAX_PROPERTIES`] properties, values
//! changing every tick, written in place in shared memory) on `cea/snapshot`, a
//! [`SensorFrame`] and a [`MotorCommand`] every tick, a [`CeaEvent`] every
//! [`EVENT_EVERY`] ticks and [`LoopStats`] every [`STATS_EVERY`]. First a baseline
//! phase with nobody listening, then the same with a `spoac record` child on the
//! group. Reported: messages published per topic in the recorded phase, what the
//! recorder received, missed and dropped (expected 0, reported, not asserted),
//! the file's bytes and bytes per minute (compressed: the file; uncompressed: the
//! messages' sizes), and the publisher's send times in both phases.

use core::mem::MaybeUninit;
use std::path::PathBuf;
use std::time::Duration;

use serde_json::json;
use spoac_ipc_schema::services::{self, Topic};
use spoac_ipc_schema::{
    ActionOutcome, CeaEvent, CeaEventKind, FailureReason, InPlace, LoopStats, MotorCommand, Name, OacInstance, Role,
    STM_MAX_OBJECTS, STM_MAX_PROPERTIES, SensorFrame, StmSnapshot, TopicPublisher, Transport, Value,
};

use super::{Phase, RecorderCounts, start_recorder, stop_recorder};
use crate::BenchError;
use crate::executive_loop::PERIOD_NS;
use crate::machine::{monotonic_ns, sleep_until_ns};
use crate::report::{Section, summary_json};
use crate::stats::{Latency, Summary, micros};

/// A `CeaEvent` every this many ticks (3 Hz).
pub const EVENT_EVERY: u64 = 10;
/// `LoopStats` every this many ticks (1 Hz).
pub const STATS_EVERY: u64 = 30;
/// Time the recorder gets after the last message before it is stopped.
pub const SETTLE: Duration = Duration::from_millis(300);

/// The topics published, in [`Published`] order.
pub const PUBLISHED_TOPICS: [&str; 5] = [
    services::CEA_SNAPSHOT.path,
    services::ROBOT_SENSORS.path,
    services::ROBOT_COMMANDS.path,
    services::CEA_EVENTS.path,
    services::CEA_STATS.path,
];

/// Messages published per topic, in [`PUBLISHED_TOPICS`] order.
pub type Published = [u64; 5];

/// Which topics are due at `tick` (1-based), in [`PUBLISHED_TOPICS`] order.
pub fn due(tick: u64) -> [bool; 5] {
    [true, true, true, tick.is_multiple_of(EVENT_EVERY), tick.is_multiple_of(STATS_EVERY)]
}

/// What to run.
#[derive(Debug, Clone)]
pub struct RecordLoadConfig {
    /// The `spoac` binary.
    pub exe: PathBuf,
    /// The recorded phase.
    pub duration: Duration,
    /// The baseline phase before it, without a recorder.
    pub baseline: Duration,
    /// The MCAP file the recorder writes.
    pub output: PathBuf,
}

/// Fills full-size snapshots in place: every object and property slot, values
/// depending on the tick (names made once).
#[derive(Debug, Clone)]
pub struct SnapshotFiller {
    ids: Vec<Name>,
    keys: Vec<Name>,
}

impl Default for SnapshotFiller {
    fn default() -> Self {
        SnapshotFiller::new()
    }
}

impl SnapshotFiller {
    /// Names for [`STM_MAX_OBJECTS`] objects and [`STM_MAX_PROPERTIES`] keys.
    pub fn new() -> SnapshotFiller {
        let name = |s: String| Name::new(&s).expect("short benchmark names");
        SnapshotFiller {
            ids: (0..STM_MAX_OBJECTS).map(|o| name(format!("object{o:02}"))).collect(),
            keys: (0..STM_MAX_PROPERTIES).map(|p| name(format!("property.{p:02}"))).collect(),
        }
    }

    /// Initialises `slot` as the snapshot of `tick`: every object with every property.
    pub fn fill<'a>(&self, slot: &'a mut MaybeUninit<StmSnapshot>, tick: u64, now_ns: u64) -> &'a mut StmSnapshot {
        let snapshot = StmSnapshot::init(slot);
        snapshot.sequence = tick;
        snapshot.tick = tick;
        snapshot.timestamp_ns = now_ns;
        for (o, id) in self.ids.iter().enumerate() {
            let object = snapshot.push_object(*id).expect("within capacity");
            for (p, key) in self.keys.iter().enumerate() {
                let t = tick as f32 / 30.0;
                let value = match p % 6 {
                    0 => Value::Bool((tick + p as u64).is_multiple_of(2)),
                    1 => Value::Int((tick * 1000 + (o * STM_MAX_PROPERTIES + p) as u64) as i64),
                    2 => Value::Float(t as f64 + o as f64 / 100.0),
                    3 => Value::Symbol(self.keys[(p + tick as usize) % STM_MAX_PROPERTIES]),
                    4 => Value::Ref(self.ids[(o + p + tick as usize) % STM_MAX_OBJECTS]),
                    _ => Value::Vec3([o as f32 + t.sin(), p as f32 + t.cos(), 0.75]),
                };
                object.set(*key, value, now_ns, 500).expect("within capacity");
            }
        }
        snapshot
    }
}

/// What one phase's publisher did.
#[derive(Debug, Clone)]
pub struct PublisherStats {
    /// Messages published per topic.
    pub published: Published,
    /// Sending a filled snapshot (loan excluded, fill excluded: send + notify).
    pub snapshot_send: Latency,
    /// Sending the small messages of a tick, together.
    pub small_send: Latency,
    /// Deadlines skipped because a tick ended past the next one.
    pub missed_deadlines: u64,
}

struct Ports {
    snapshot: TopicPublisher<StmSnapshot>,
    sensors: TopicPublisher<SensorFrame>,
    commands: TopicPublisher<MotorCommand>,
    events: TopicPublisher<CeaEvent>,
    stats: TopicPublisher<LoopStats>,
    filler: SnapshotFiller,
    /// Ticks published so far (the sequence numbers go on across phases).
    tick: u64,
    events_sent: u64,
}

fn port_failed<T: ?Sized>(topic: &Topic<T>, e: impl core::fmt::Debug) -> BenchError {
    BenchError::Failed { what: format!("publishing on {}", topic.path), message: format!("{e:?}") }
}

impl Ports {
    fn open(transport: &Transport) -> Result<Ports, BenchError> {
        Ok(Ports {
            snapshot: transport.publisher(&services::CEA_SNAPSHOT)?,
            sensors: transport.publisher(&services::ROBOT_SENSORS)?,
            commands: transport.publisher(&services::ROBOT_COMMANDS)?,
            events: transport.publisher(&services::CEA_EVENTS)?,
            stats: transport.publisher(&services::CEA_STATS)?,
            filler: SnapshotFiller::new(),
            tick: 0,
            events_sent: 0,
        })
    }

    /// Publishes what is due at the next tick; returns (snapshot send ns, small sends ns).
    fn tick(&mut self, published: &mut Published) -> Result<(u64, u64), BenchError> {
        self.tick += 1;
        let tick = self.tick;
        let mut written_ns = 0;
        self.snapshot
            .publish_in_place(|slot| {
                self.filler.fill(slot, tick, monotonic_ns());
                written_ns = monotonic_ns();
                // SAFETY: `fill` initialised the snapshot (`StmSnapshot::init`, `push_object`, `set`).
                unsafe { InPlace::written() }
            })
            .map_err(|e| port_failed(&services::CEA_SNAPSHOT, e))?;
        let snapshot_ns = monotonic_ns().saturating_sub(written_ns);
        let start = monotonic_ns();
        let now = start;
        let due = due(tick);
        let mut frame = SensorFrame::EMPTY;
        (frame.sequence, frame.time_ns) = (tick, now);
        self.sensors.publish(frame).map_err(|e| port_failed(&services::ROBOT_SENSORS, e))?;
        let command = MotorCommand { sequence: tick, tick, head: [tick as f32 * 1e-3, 0.0], ..MotorCommand::HOLD };
        self.commands.publish(command).map_err(|e| port_failed(&services::ROBOT_COMMANDS, e))?;
        if due[3] {
            self.events_sent += 1;
            let event = CeaEvent {
                sequence: self.events_sent,
                tick,
                timestamp_ns: now,
                kind: CeaEventKind::ActionStarted,
                outcome: ActionOutcome::None,
                reason: FailureReason::None,
                queue_len: 0,
                action: OacInstance::NONE,
                detail: Name::EMPTY,
            };
            self.events.publish(event).map_err(|e| port_failed(&services::CEA_EVENTS, e))?;
        }
        if due[4] {
            let stats = LoopStats { period_ns: PERIOD_NS, ticks: tick, ..LoopStats::default() };
            self.stats.publish(stats).map_err(|e| port_failed(&services::CEA_STATS, e))?;
        }
        for (count, sent) in published.iter_mut().zip(due) {
            *count += u64::from(sent);
        }
        Ok((snapshot_ns, monotonic_ns().saturating_sub(start)))
    }

    /// `ticks` ticks to absolute 30 Hz deadlines.
    fn phase(&mut self, ticks: u64) -> Result<PublisherStats, BenchError> {
        let mut stats = PublisherStats {
            published: [0; 5],
            snapshot_send: Latency::new(),
            small_send: Latency::new(),
            missed_deadlines: 0,
        };
        let mut deadline = monotonic_ns() + PERIOD_NS;
        for _ in 0..ticks {
            sleep_until_ns(deadline);
            let (snapshot, small) = self.tick(&mut stats.published)?;
            stats.snapshot_send.record(snapshot);
            stats.small_send.record(small);
            deadline += PERIOD_NS;
            while deadline <= monotonic_ns() {
                deadline += PERIOD_NS;
                stats.missed_deadlines += 1;
            }
        }
        Ok(stats)
    }
}

/// A run: the baseline phase, the recorded phase and the file.
#[derive(Debug, Clone)]
pub struct RecordLoadResults {
    /// The configuration.
    pub config: RecordLoadConfig,
    /// Without a recorder.
    pub baseline: PublisherStats,
    /// With the recorder attached.
    pub recorded: PublisherStats,
    /// What the recorder wrote.
    pub counts: RecorderCounts,
}

fn ticks_of(duration: Duration) -> u64 {
    (duration.as_nanos() / u128::from(PERIOD_NS)) as u64
}

/// Runs the baseline phase, then the recorded one, and reads the file.
pub fn run(config: &RecordLoadConfig) -> Result<RecordLoadResults, BenchError> {
    let group = format!("rl{}", std::process::id());
    let transport = Transport::open(&group, Role::Bench)?;
    let mut ports = Ports::open(&transport)?;
    let baseline = ports.phase(ticks_of(config.baseline))?;
    let recorder = start_recorder(&config.exe, &group, &config.output, false)?;
    let recorded = ports.phase(ticks_of(config.duration))?;
    std::thread::sleep(SETTLE);
    let counts = stop_recorder(recorder, &config.output)?;
    Ok(RecordLoadResults { config: config.clone(), baseline, recorded, counts })
}

impl RecordLoadResults {
    /// Bytes per minute of the recorded phase: (file, sum of message sizes).
    pub fn bytes_per_minute(&self) -> (f64, f64) {
        let minutes = self.config.duration.as_secs_f64() / 60.0;
        if minutes <= 0.0 {
            return (0.0, 0.0);
        }
        (self.counts.file_bytes as f64 / minutes, self.counts.message_bytes as f64 / minutes)
    }

    /// Per published topic: (topic, published in the recorded phase, received by
    /// the recorder). A topic with a history (`cea/snapshot`, the robot topics,
    /// `cea/stats`) hands the recorder the baseline phase's last sample when it
    /// connects: one more received than published.
    pub fn per_topic(&self) -> Vec<(&'static str, u64, u64)> {
        PUBLISHED_TOPICS
            .iter()
            .zip(self.recorded.published)
            .map(|(topic, published)| (*topic, published, self.counts.topic(topic).map_or(0, |t| t.received)))
            .collect()
    }
}

fn send_row(label: &str, s: &Summary) -> String {
    format!("{label:<28} {:>9} {:>9} {:>9} {:>9}\n", micros(s.p50), micros(s.p99), micros(s.p999), micros(s.max))
}

/// The section of a run.
pub fn section(results: &RecordLoadResults) -> Section {
    let c = &results.counts;
    let (file_per_min, raw_per_min) = results.bytes_per_minute();
    let mut text = format!(
        "Recorder under full load for {:.0} s (baseline {:.0} s without it)\n{:<16} {:>10} {:>10}\n",
        results.config.duration.as_secs_f64(),
        results.config.baseline.as_secs_f64(),
        "topic",
        "published",
        "received"
    );
    for (topic, published, received) in results.per_topic() {
        text.push_str(&format!("{topic:<16} {published:>10} {received:>10}\n"));
    }
    text.push_str(&format!(
        "lost: {} ({} missed, {} dropped); file {} B, complete: {}\nper minute: {:.1} MiB compressed (file), \
         {:.1} MiB uncompressed (messages)\n",
        c.lost(),
        c.missed,
        c.dropped,
        c.file_bytes,
        c.complete,
        file_per_min / 1048576.0,
        raw_per_min / 1048576.0
    ));
    text.push_str(&format!("{:<28} {:>9} {:>9} {:>9} {:>9}\n", "send time", "p50 µs", "p99 µs", "p99.9 µs", "max µs"));
    let phases = [(Phase::Unrecorded, &results.baseline), (Phase::Recorded, &results.recorded)];
    let mut send_json = serde_json::Map::new();
    for (phase, stats) in phases {
        let (snapshot, small) = (stats.snapshot_send.summary(), stats.small_send.summary());
        text.push_str(&send_row(&format!("snapshot, {}", phase.as_str()), &snapshot));
        text.push_str(&send_row(&format!("small messages, {}", phase.as_str()), &small));
        send_json.insert(
            phase.as_str().into(),
            json!({
                "snapshot_ns": summary_json(&snapshot),
                "small_ns": summary_json(&small),
                "missed_deadlines": stats.missed_deadlines,
            }),
        );
    }
    let topics: Vec<_> = results
        .per_topic()
        .into_iter()
        .map(|(topic, published, received)| json!({ "topic": topic, "published": published, "received": received }))
        .collect();
    Section {
        title: "Recorder under full load".into(),
        markdown: format!("```\n{text}```\n"),
        json: json!({
            "bench": "record",
            "duration_s": results.config.duration.as_secs_f64(),
            "baseline_s": results.config.baseline.as_secs_f64(),
            "topics": topics,
            "lost": c.lost(),
            "recorder": c,
            "file_bytes_per_minute": file_per_min,
            "message_bytes_per_minute": raw_per_min,
            "send": send_json,
        }),
        text,
        plots: Vec::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_filler_fills_every_slot_with_values_that_change() {
        let filler = SnapshotFiller::new();
        let mut a = Box::<StmSnapshot>::new_uninit();
        let mut b = Box::<StmSnapshot>::new_uninit();
        let first = filler.fill(&mut a, 1, 100);
        let second = filler.fill(&mut b, 2, 200);
        assert_eq!(first.objects().len(), STM_MAX_OBJECTS);
        assert!(first.objects().iter().all(|o| o.properties().len() == STM_MAX_PROPERTIES));
        assert_eq!((second.sequence, second.tick, second.timestamp_ns), (2, 2, 200));
        for (x, y) in first.objects().iter().zip(second.objects()) {
            for (p, q) in x.properties().iter().zip(y.properties()) {
                assert_eq!(p.key, q.key);
                assert_ne!(p.value, q.value, "{} {} does not change", x.id(), p.key);
            }
        }
    }

    #[test]
    fn topics_are_due_at_their_rates() {
        let mut counts = [0u64; 5];
        for tick in 1..=90 {
            for (c, d) in counts.iter_mut().zip(due(tick)) {
                *c += u64::from(d);
            }
        }
        assert_eq!(counts, [90, 90, 90, 9, 3]);
        assert_eq!(ticks_of(Duration::from_secs(2)), 60);
    }

    /// A short real run: the recorder child records everything published.
    #[test]
    fn a_short_run_records_every_message() {
        let Some(exe) = spoac_exe() else { return };
        let output = std::env::temp_dir().join(format!("spoac-bench-record-{}.mcap", std::process::id()));
        let config =
            RecordLoadConfig { exe, duration: Duration::from_secs(3), baseline: Duration::from_secs(1), output };
        let results = run(&config).unwrap();
        let _ = std::fs::remove_file(&config.output);
        assert_eq!(results.counts.lost(), 0, "{:?}", results.counts);
        assert!(results.counts.file_bytes > 0 && results.counts.message_bytes > 0);
        let topics = results.per_topic();
        assert_eq!(topics[0].1, 90);
        // Topics with a history hand a late subscriber the baseline phase's last sample too.
        assert!(topics.iter().all(|(_, p, r)| r >= p && *r <= p + 1), "{topics:?}");
        let json = section(&results).json;
        assert_eq!(json["lost"], 0);
    }

    /// The workspace's `spoac` binary, when it was built (it records in a child).
    fn spoac_exe() -> Option<PathBuf> {
        let target = std::env::current_exe().ok()?.parent()?.parent()?.to_path_buf();
        let exe = target.join("spoac");
        if exe.exists() {
            Some(exe)
        } else {
            eprintln!("skipped: {} is not built", exe.display());
            None
        }
    }
}
