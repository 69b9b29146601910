//! What the recorder costs and whether it keeps up.
//!
//! * [`loop_phases`] — `spoac bench loop --record`: the executive's loop with the
//!   make-drink group, in alternating phases without and with a `spoac record`
//!   child on the group ([`alternate`]: A B A B, so that a drift of the machine
//!   does not bias one side), and the p99 ratio recorded ÷ unrecorded;
//! * [`load`] — `spoac bench record`: every recorded topic published at its real
//!   rate (a full [`spoac_ipc_schema::StmSnapshot`] at 30 Hz among them) while a
//!   `spoac record` child records; what was published, received, lost, the file's
//!   size per minute, and the publisher's send time with and without the recorder.
//!
//! The recorder runs as a separate process, as in `spoac run --record`: started
//! here with [`start_recorder`], stopped (SIGINT) with [`stop_recorder`], which
//! reads the file back and returns its [`RecorderCounts`].

use std::path::Path;
use std::time::Duration;

use serde::Serialize;
use spoac_group::{ChildProcess, ReadyWhen};
use spoac_record::Recording;
use spoac_record::channels::RECORDED_TOPICS;
use spoac_record::inspect::{Inspection, inspect};

use crate::BenchError;
use crate::process::{self, READY_TIMEOUT};

pub mod load;
pub mod loop_phases;

/// The recorder role's name: its subcommand and ready line.
pub const RECORDER_ROLE: &str = "record";
/// How long the recorder may take to drain its queue and close the file.
pub const RECORDER_STOP_GRACE: Duration = Duration::from_secs(10);

/// One phase of an alternating run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Phase {
    /// No recorder on the group.
    Unrecorded,
    /// A `spoac record` child on the group.
    Recorded,
}

impl Phase {
    /// `unrecorded` or `recorded`.
    pub fn as_str(self) -> &'static str {
        match self {
            Phase::Unrecorded => "unrecorded",
            Phase::Recorded => "recorded",
        }
    }
}

/// `rounds` pairs of phases, unrecorded first: A B A B ….
pub fn alternate(rounds: usize) -> Vec<Phase> {
    (0..rounds).flat_map(|_| [Phase::Unrecorded, Phase::Recorded]).collect()
}

/// What the recorder wrote into one file, from the file itself.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct RecorderCounts {
    /// Messages written on recorded services (the recorder's own count).
    pub messages: u64,
    /// Messages the group sent that the recorder never received.
    pub missed: u64,
    /// Messages received but not written (its write queue was full).
    pub dropped: u64,
    /// Bytes of the file (compressed chunks, indexes, Foxglove channels).
    pub file_bytes: u64,
    /// Sum of the recorded services' message sizes (uncompressed).
    pub message_bytes: u64,
    /// The file ends with a complete footer.
    pub complete: bool,
    /// Per recorded service.
    pub topics: Vec<TopicCounts>,
}

/// One recorded service in a file.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct TopicCounts {
    /// Service path (`cea/snapshot`).
    pub topic: String,
    /// Messages written (the recorder's count).
    pub received: u64,
    /// Missed (gaps in sequence numbers).
    pub missed: u64,
    /// Dropped (write queue full).
    pub dropped: u64,
    /// Messages in the file.
    pub in_file: u64,
    /// Their bytes.
    pub bytes: u64,
}

impl RecorderCounts {
    /// The counts of `inspection`, a file of `file_bytes` bytes.
    pub fn of(inspection: &Inspection, file_bytes: u64) -> RecorderCounts {
        let stats = inspection.recorder.clone().unwrap_or_default();
        let at = |v: &[u64], i: usize| v.get(i).copied().unwrap_or(0);
        let topics: Vec<TopicCounts> = RECORDED_TOPICS
            .iter()
            .enumerate()
            .map(|(i, topic)| {
                let channel = inspection.channels.iter().find(|c| c.topic == *topic);
                TopicCounts {
                    topic: (*topic).to_owned(),
                    received: at(&stats.received, i),
                    missed: at(&stats.missed, i),
                    dropped: at(&stats.dropped, i),
                    in_file: channel.map_or(0, |c| c.messages),
                    bytes: channel.map_or(0, |c| c.bytes),
                }
            })
            .collect();
        RecorderCounts {
            messages: topics.iter().map(|t| t.received).sum(),
            missed: topics.iter().map(|t| t.missed).sum(),
            dropped: topics.iter().map(|t| t.dropped).sum(),
            file_bytes,
            message_bytes: topics.iter().map(|t| t.bytes).sum(),
            complete: inspection.complete,
            topics,
        }
    }

    /// Missed + dropped.
    pub fn lost(&self) -> u64 {
        self.missed + self.dropped
    }

    /// The counts of `topic`.
    pub fn topic(&self, topic: &str) -> Option<&TopicCounts> {
        self.topics.iter().find(|t| t.topic == topic)
    }
}

/// `spoac record --group <group> --output <path>` (without asking for the ground
/// truth unless `truth`), once it printed its ready line.
pub fn start_recorder(exe: &Path, group: &str, path: &Path, truth: bool) -> Result<ChildProcess, BenchError> {
    let mut args: Vec<String> = [RECORDER_ROLE, "--group", group, "--output"].map(str::to_owned).to_vec();
    args.push(path.display().to_string());
    if !truth {
        args.push("--no-truth".into());
    }
    let mut child = process::spawn("spoac record", exe, &args, None)?;
    child.wait_ready(&ReadyWhen::role(RECORDER_ROLE), READY_TIMEOUT)?;
    Ok(child)
}

/// Stops the recorder (SIGINT: it drains its queue and closes the file) and
/// reads what it wrote.
pub fn stop_recorder(mut child: ChildProcess, path: &Path) -> Result<RecorderCounts, BenchError> {
    let stopped = child.stop(RECORDER_STOP_GRACE);
    if !stopped.exit.is_some_and(|exit| exit.success()) {
        return Err(child.failure(format!("did not stop cleanly ({:?})", stopped.method)).into());
    }
    read_counts(path)
}

/// The [`RecorderCounts`] of the file at `path`.
pub fn read_counts(path: &Path) -> Result<RecorderCounts, BenchError> {
    let failed = |message: String| BenchError::Failed { what: format!("reading {}", path.display()), message };
    let recording = Recording::open(path).map_err(|e| failed(e.to_string()))?;
    let inspection = inspect(&recording).map_err(|e| failed(e.to_string()))?;
    let file_bytes = std::fs::metadata(path)
        .map_err(|source| BenchError::Io { what: format!("reading {}", path.display()), source })?
        .len();
    Ok(RecorderCounts::of(&inspection, file_bytes))
}

#[cfg(test)]
mod tests {
    use super::*;
    use spoac_record::channels::RecorderStats;
    use spoac_record::inspect::ChannelSummary;

    #[test]
    fn phases_alternate_starting_unrecorded() {
        use Phase::*;
        assert_eq!(alternate(2), [Unrecorded, Recorded, Unrecorded, Recorded]);
        assert!(alternate(0).is_empty());
        assert_eq!(serde_json::to_value(Recorded).unwrap(), "recorded");
    }

    #[test]
    fn counts_come_from_the_recorder_stats_and_the_channels() {
        let mut stats = RecorderStats::new();
        stats.received[0] = 30;
        stats.received[6] = 29;
        stats.missed[6] = 1;
        stats.dropped[0] = 2;
        let inspection = Inspection {
            file: "f.mcap".into(),
            group: None,
            end: "complete".into(),
            complete: true,
            duration_s: 1.0,
            channels: vec![ChannelSummary {
                topic: RECORDED_TOPICS[0].into(),
                schema: String::new(),
                encoding: String::new(),
                messages: 28,
                bytes: 28_000,
            }],
            recorder: Some(stats),
            lost: 3,
            gaps: Vec::new(),
            sequence_holes: Default::default(),
            timeline: Vec::new(),
        };
        let counts = RecorderCounts::of(&inspection, 5_000);
        assert_eq!((counts.messages, counts.missed, counts.dropped, counts.lost()), (59, 1, 2, 3));
        assert_eq!((counts.message_bytes, counts.file_bytes), (28_000, 5_000));
        let snapshot = counts.topic(RECORDED_TOPICS[0]).unwrap();
        assert_eq!((snapshot.in_file, snapshot.bytes, snapshot.dropped), (28, 28_000, 2));
        assert_eq!(counts.topic(RECORDED_TOPICS[6]).unwrap().missed, 1);
    }

    #[test]
    fn a_file_that_is_no_recording_is_a_clear_error() {
        let path = std::env::temp_dir().join(format!("spoac-bench-not-mcap-{}.mcap", std::process::id()));
        std::fs::write(&path, b"not an mcap file").unwrap();
        let error = read_counts(&path).unwrap_err().to_string();
        std::fs::remove_file(&path).unwrap();
        assert!(error.contains("spoac-bench-not-mcap"), "{error}");
    }
}
