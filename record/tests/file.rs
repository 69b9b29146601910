//! The file format end to end without processes: what the writer writes, the
//! reader reads back; a file cut short reads up to its last complete chunk; a file
//! that is not MCAP, or of another schema version, is refused with a clear error.

use std::path::PathBuf;

use spoac_ipc_schema::exact::ExactBytes;
use spoac_ipc_schema::{ActionOutcome, CeaEvent, CeaEventKind, FailureReason, Name, OacInstance, StmSnapshot, Value};
use spoac_record::channels::{RECORDED_TOPICS, topic_id};
use spoac_record::inspect::inspect;
use spoac_record::writer::{RecordingInfo, RecordingWriter};
use spoac_record::{End, ReadError, Recording};

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("spoac-record-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join("run.mcap")
}

fn snapshot(sequence: u64) -> Box<StmSnapshot> {
    let mut snapshot = StmSnapshot::new_boxed();
    snapshot.sequence = sequence;
    snapshot.tick = sequence;
    snapshot.timestamp_ns = 1_000 + sequence;
    let cup = snapshot.push_object(Name::new("cup1").unwrap()).unwrap();
    cup.set(Name::new("isObject").unwrap(), Value::Bool(true), 5, 0).unwrap();
    snapshot
}

fn event(sequence: u64) -> CeaEvent {
    CeaEvent {
        sequence,
        tick: sequence,
        timestamp_ns: 1_000 + sequence,
        kind: CeaEventKind::ActionStarted,
        outcome: ActionOutcome::None,
        reason: FailureReason::None,
        queue_len: 0,
        action: OacInstance::new(sequence, "grasp", &["cup1", "rightHand"]).unwrap(),
        detail: Name::EMPTY,
    }
}

/// Writes `n` snapshots and events, flushing a chunk every 10; returns the path.
fn write(name: &str, n: u64, finish: bool) -> PathBuf {
    let path = temp(name);
    let info = RecordingInfo { group: "g1".into(), monotonic_to_unix_ns: 0 };
    let mut writer = RecordingWriter::create(&path, &info).unwrap();
    let snapshots = writer.topic(topic_id(&spoac_ipc_schema::services::CEA_SNAPSHOT));
    let events = writer.topic(topic_id(&spoac_ipc_schema::services::CEA_EVENTS));
    for i in 1..=n {
        let mut bytes = Vec::new();
        snapshot(i).encode_into(&mut bytes);
        writer.write(snapshots, i * 33_000_000, i * 33_000_000 + 10, &bytes).unwrap();
        bytes.clear();
        event(i).encode_into(&mut bytes);
        writer.write(events, i * 33_000_000, i * 33_000_000 + 20, &bytes).unwrap();
        if i % 10 == 0 {
            writer.flush().unwrap();
        }
    }
    if finish {
        writer.finish().unwrap();
    } else {
        writer.flush().unwrap();
        drop(writer);
    }
    path
}

#[test]
fn what_is_written_reads_back_with_both_times() {
    let path = write("roundtrip", 30, true);
    let recording = Recording::open(&path).unwrap();
    assert_eq!(recording.end, End::Complete);
    assert_eq!(recording.group(), Some("g1"));
    let snapshots: Vec<_> = recording.topic("cea/snapshot").collect();
    assert_eq!(snapshots.len(), 30);
    let (index, message) = snapshots[4];
    assert_eq!((message.publish_ns, message.log_ns), (5 * 33_000_000, 5 * 33_000_000 + 10));
    let decoded = recording.decode::<StmSnapshot>(index).unwrap();
    assert_eq!(decoded.sequence, 5);
    assert_eq!(decoded.object("cup1").unwrap().value("isObject"), Some(Value::Bool(true)));
    let report = inspect(&recording).unwrap();
    assert!(report.complete);
    assert_eq!(report.sequence_holes["cea/events"], 0);
    assert_eq!(report.timeline.iter().filter(|e| e.what == "start").count(), 30);
}

#[test]
fn a_file_cut_short_reads_up_to_its_last_complete_chunk() {
    let path = write("cut", 35, true);
    let bytes = std::fs::read(&path).unwrap();
    // Inside the last chunk, as a recorder killed while writing it leaves the file.
    let summary = mcap::Summary::read(&bytes).unwrap().expect("a summary");
    let last = summary.chunk_indexes.iter().max_by_key(|c| c.chunk_start_offset).unwrap();
    let cut = (last.chunk_start_offset + last.chunk_length / 2) as usize;
    let recording = Recording::from_bytes(&path, &bytes[..cut]).unwrap();
    match &recording.end {
        End::Truncated { file_bytes, .. } => assert_eq!(*file_bytes, cut as u64),
        End::Complete => panic!("a file cut inside its last chunk reads as complete"),
    }
    let read = recording.topic("cea/snapshot").count();
    assert!(read > 0 && read < 35, "read {read} of 35 snapshots");
    // Every message read is whole.
    for (index, _) in recording.topic("cea/snapshot") {
        recording.decode::<StmSnapshot>(index).unwrap();
    }
    assert!(!inspect(&recording).unwrap().complete);
}

#[test]
fn a_recorder_that_never_finished_leaves_its_flushed_chunks() {
    let path = temp("unfinished");
    let info = RecordingInfo { group: "g1".into(), monotonic_to_unix_ns: 0 };
    let mut writer = RecordingWriter::create(&path, &info).unwrap();
    let events = writer.topic(topic_id(&spoac_ipc_schema::services::CEA_EVENTS));
    for i in 1..=20 {
        writer.write(events, i, i, &event(i).encode()).unwrap();
    }
    writer.flush().unwrap();
    // What a recorder killed here leaves on disk: no summary, no footer.
    let on_disk = std::fs::read(&path).unwrap();
    let recording = Recording::from_bytes(&path, &on_disk).unwrap();
    assert!(matches!(recording.end, End::Truncated { .. }), "{}", recording.end);
    assert_eq!(recording.topic("cea/events").count(), 20);
    writer.finish().unwrap();
}

#[test]
fn a_file_that_is_not_mcap_is_one_clear_error() {
    let path = temp("notmcap");
    std::fs::write(&path, b"{\"this\": \"is json\"}").unwrap();
    let err = Recording::open(&path).unwrap_err();
    assert!(matches!(err, ReadError::NotMcap { .. }));
    let text = err.to_string();
    assert!(text.contains("is not an MCAP recording") && text.contains("run.mcap"), "{text}");
}

#[test]
fn a_file_of_another_schema_version_is_refused_with_both_names() {
    // What an older build would have written: the same service under its old type name.
    let path = temp("schema");
    let mut writer = mcap::Writer::new(std::io::BufWriter::new(std::fs::File::create(&path).unwrap())).unwrap();
    let schema = writer.add_schema("spoac.v0.StmSnapshot", "spoac-exact-layout", b"older").unwrap();
    let channel = writer.add_channel(schema, "cea/snapshot", "spoac-exact-bytes", &Default::default()).unwrap();
    let header = mcap::records::MessageHeader { channel_id: channel, sequence: 1, log_time: 1, publish_time: 1 };
    writer.write_to_known_channel(&header, &[0; 64]).unwrap();
    writer.finish().unwrap();
    drop(writer);
    let err = Recording::open(&path).unwrap_err();
    let text = err.to_string();
    assert!(text.contains("spoac.v0.StmSnapshot") && text.contains("spoac.v1.StmSnapshot"), "{text}");
    assert!(text.contains("cea/snapshot"), "{text}");
}

#[test]
fn every_recorded_service_has_its_channel() {
    let path = write("channels", 1, true);
    let bytes = std::fs::read(&path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().expect("a summary");
    let topics: Vec<&str> = summary.channels.values().map(|c| c.topic.as_str()).collect();
    for topic in RECORDED_TOPICS {
        assert!(topics.contains(&topic), "{topic} missing from {topics:?}");
    }
}
