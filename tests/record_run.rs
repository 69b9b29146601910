//! A real `spoac run --clock virtual --record` (four role processes and the
//! recorder, all in the clock's barrier), its file
//! read back with the `mcap` crate's own reader — not SPOAC's — and checked as a
//! person opening it would need it: every CEA event there, OAC starts and ends in
//! pairs, Foxglove's channels decodable against their schemas, both objects in the
//! scene as the simulator sees them and as STM believes them. Then the same file
//! through `spoac inspect` and `spoac replay --decide planner`, as recorded and
//! with the cup hidden from every snapshot.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::Command;

use spoac_ipc_schema::exact::ExactBytes;
use spoac_ipc_schema::{CeaEvent, CeaEventKind, StmSnapshot};
use spoac_view::foxglove::messages::SceneUpdate;

fn spoac(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_spoac")).args(args).output().expect("run spoac")
}

fn text(output: &std::process::Output) -> String {
    format!(
        "stdout:\n{}\nstderr:\n{}",
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    )
}

/// Every message of the file, by topic: (schema name, schema encoding, schema data, bytes).
type Channels = BTreeMap<String, Vec<(String, String, Vec<u8>, Vec<u8>)>>;

fn read_independently(path: &Path) -> Channels {
    let bytes = std::fs::read(path).unwrap();
    let mut channels = Channels::new();
    for message in mcap::MessageStream::new(&bytes).expect("an MCAP file") {
        let message = message.expect("every message of a complete file reads");
        let schema = message.channel.schema.as_ref().expect("every channel has a schema");
        channels.entry(message.channel.topic.clone()).or_default().push((
            schema.name.clone(),
            schema.encoding.clone(),
            schema.data.to_vec(),
            message.data.to_vec(),
        ));
    }
    channels
}

fn check_events(channels: &Channels) {
    let events: Vec<CeaEvent> =
        channels["cea/events"].iter().map(|(_, _, _, bytes)| *CeaEvent::decode(bytes).unwrap()).collect();
    let sequences: Vec<u64> = events.iter().map(|e| e.sequence).collect();
    let (first, last) = (sequences[0], *sequences.last().unwrap());
    assert_eq!(sequences, (first..=last).collect::<Vec<_>>(), "cea/events has gaps or repeats");
    let mut open = BTreeSet::new();
    let mut paired = 0;
    for event in &events {
        match event.kind {
            CeaEventKind::ActionStarted => assert!(open.insert(event.action.instance_id), "started twice: {event:?}"),
            // A stop may also end an OAC that was queued and never started.
            CeaEventKind::ActionFinished | CeaEventKind::ActionStopped if open.remove(&event.action.instance_id) => {
                paired += 1
            }
            _ => {}
        }
    }
    assert!(open.is_empty(), "OACs started and never ended: {open:?}");
    assert!(paired >= 5, "only {paired} OACs ran");
}

fn check_scene(channels: &Channels) {
    let scenes = &channels[spoac_view::topics::SCENE];
    let (name, encoding, descriptor, _) = &scenes[0];
    assert_eq!((name.as_str(), encoding.as_str()), ("foxglove.SceneUpdate", "protobuf"));
    // The schema is a protobuf FileDescriptorSet that names the message.
    assert!(descriptor.windows(b"SceneUpdate".len()).any(|w| w == b"SceneUpdate"));
    let mut entities = BTreeSet::new();
    for (_, _, _, bytes) in scenes {
        let update = <SceneUpdate as prost::Message>::decode(bytes.as_slice()).expect("a SceneUpdate");
        entities.extend(update.entities.into_iter().map(|e| e.id));
    }
    for id in ["truth/cup1", "belief/cup1", "truth/applejuice", "belief/applejuice"] {
        assert!(entities.contains(id), "{id} never in the scene: {entities:?}");
    }
    for topic in spoac_view::topics::ALL {
        assert!(channels.contains_key(topic), "no {topic} channel");
    }
}

/// The recording with cup1 removed from every snapshot, as a new file.
fn hide_cup(path: &Path) -> PathBuf {
    let mut recording = spoac_record::Recording::open(path).unwrap();
    let mut hidden = 0;
    for message in recording.messages.iter_mut().filter(|m| m.topic == "cea/snapshot") {
        let mut snapshot: Box<StmSnapshot> = StmSnapshot::decode(&message.data).unwrap();
        if snapshot.remove_object("cup1") {
            hidden += 1;
        }
        message.data.clear();
        snapshot.encode_into(&mut message.data);
    }
    assert!(hidden > 0);
    let edited = path.with_file_name("hidden-cup.mcap");
    spoac_record::writer::rewrite(&recording, &edited).unwrap();
    edited
}

#[test]
fn a_recorded_make_drink_reads_back_inspects_and_replays_its_decisions() {
    let dir = std::env::temp_dir().join(format!("spoac-record-run-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("make-drink.mcap");
    // On virtual time: the recorder is in the clock's barrier, so it must miss nothing.
    let run = spoac(&[
        "run",
        "--clock",
        "virtual",
        "--format",
        "json",
        "--timeout-s",
        "420",
        "--record",
        file.to_str().unwrap(),
    ]);
    assert!(run.status.success(), "spoac run failed\n{}", text(&run));

    let channels = read_independently(&file);
    check_events(&channels);
    check_scene(&channels);
    assert!(channels.contains_key("sim/truth") && channels.contains_key("ltm/scenario"), "{:?}", channels.keys());

    let inspect = spoac(&["inspect", file.to_str().unwrap(), "--format", "json"]);
    assert!(inspect.status.success(), "{}", text(&inspect));
    let report: serde_json::Value = serde_json::from_slice(&inspect.stdout).unwrap();
    assert_eq!(report["complete"], true);
    assert_eq!(report["lost"], 0, "the recorder lost messages: {:#}", report["recorder"]);
    let whats: BTreeSet<&str> =
        report["timeline"].as_array().unwrap().iter().filter_map(|e| e["what"].as_str()).collect();
    for what in ["goal", "plan", "start", "end", "goal-reached"] {
        assert!(whats.contains(what), "timeline has no {what}: {whats:?}");
    }

    let agree = spoac(&["replay", file.to_str().unwrap(), "--decide", "planner"]);
    assert!(agree.status.success(), "today's planner decided differently on its own recording\n{}", text(&agree));

    let edited = hide_cup(&file);
    let differ = spoac(&["replay", edited.to_str().unwrap(), "--decide", "planner"]);
    assert_eq!(differ.status.code(), Some(1), "hiding the cup changed no decision\n{}", text(&differ));
    let said = String::from_utf8_lossy(&differ.stdout);
    assert!(said.contains("first difference at"), "{said}");
    let _ = std::fs::remove_dir_all(&dir);
}
