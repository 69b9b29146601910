//! `spoac replay FILE --group G`: a recording's messages come out on the group's
//! services, in order, each once; a topic list names only recorded services.

use core::sync::atomic::AtomicBool;

use spoac_ipc_schema::exact::ExactBytes;
use spoac_ipc_schema::{CeaEvent, Name, OacInstance, Role, StmSnapshot, Transport, services};
use spoac_record::Recording;
use spoac_record::channels::topic_id;
use spoac_record::replay::{PublishError, Rate, parse_topics, publish};
use spoac_record::writer::{RecordingInfo, RecordingWriter};

/// A recording of `n` snapshots and `n` events, in a file of its own (tests run in parallel).
fn recording(name: &str, n: u64) -> Recording {
    let dir = std::env::temp_dir().join(format!("spoac-publish-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("{name}.mcap"));
    let mut writer =
        RecordingWriter::create(&path, &RecordingInfo { group: "g".into(), monotonic_to_unix_ns: 0 }).unwrap();
    let snapshots = writer.topic(topic_id(&services::CEA_SNAPSHOT));
    let events = writer.topic(topic_id(&services::CEA_EVENTS));
    let event = *CeaEvent::decode(&[0; <CeaEvent as ExactBytes>::SIZE]).unwrap();
    for i in 1..=n {
        let mut snapshot = StmSnapshot::new_boxed();
        snapshot.sequence = i;
        snapshot.push_object(Name::new("cup1").unwrap()).unwrap();
        writer.write(snapshots, i * 1_000_000, i * 1_000_000, &snapshot.encode()).unwrap();
        let e = CeaEvent { sequence: i, action: OacInstance::new(i, "grasp", &[]).unwrap(), ..event };
        writer.write(events, i * 1_000_000 + 1, i * 1_000_000 + 1, &e.encode()).unwrap();
    }
    writer.finish().unwrap();
    Recording::open(&path).unwrap()
}

#[test]
fn a_recording_is_published_into_a_group_in_order() {
    let recording = recording("in-order", 20);
    let group = format!("t-publish-{}", std::process::id());
    // A live member of the group reads while the replay publishes (a sample a
    // subscriber has not taken goes with its publisher when the replay ends).
    let (ready_tx, ready) = std::sync::mpsc::channel();
    let reader = std::thread::spawn({
        let group = group.clone();
        move || {
            let transport = Transport::open(&group, Role::Cli).unwrap();
            let events = transport.subscriber(&services::CEA_EVENTS).unwrap();
            ready_tx.send(()).unwrap();
            let deadline = std::time::Instant::now() + std::time::Duration::from_secs(20);
            let mut sequences = Vec::new();
            while sequences.len() < 20 && std::time::Instant::now() < deadline {
                match events.receive().unwrap() {
                    Some(sample) => sequences.push(sample.sequence),
                    None => std::thread::sleep(std::time::Duration::from_millis(1)),
                }
            }
            sequences
        }
    });
    ready.recv().unwrap();
    let transport = Transport::open(&group, Role::Replay).unwrap();
    let topics = parse_topics(&["cea/events".to_owned(), "cea/snapshot".to_owned()]).unwrap();
    let published = publish(&recording, &transport, &topics, Rate::Times(50.0), &AtomicBool::new(false)).unwrap();
    assert_eq!(published.sent[topic_id(&services::CEA_EVENTS)], 20);
    assert_eq!(published.sent[topic_id(&services::CEA_SNAPSHOT)], 20);
    assert!(!published.interrupted);
    assert_eq!(reader.join().unwrap(), (1..=20).collect::<Vec<_>>());
}

#[test]
fn a_stop_ends_the_replay_early() {
    let recording = recording("stop", 5);
    let group = format!("t-publish-stop-{}", std::process::id());
    let transport = Transport::open(&group, Role::Replay).unwrap();
    let topics = parse_topics(&[]).unwrap();
    let published = publish(&recording, &transport, &topics, Rate::Times(1.0), &AtomicBool::new(true)).unwrap();
    assert!(published.interrupted);
    assert_eq!(published.sent.iter().sum::<u64>(), 0);
}

#[test]
fn an_unknown_topic_is_refused_with_the_recorded_ones() {
    let err = parse_topics(&["cea/snapshots".to_owned()]).unwrap_err();
    assert!(matches!(err, PublishError::UnknownTopic { .. }));
    let text = err.to_string();
    assert!(text.contains("\"cea/snapshots\"") && text.contains("cea/snapshot,"), "{text}");
}
