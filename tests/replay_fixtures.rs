//! The recordings in `tests/recordings/` re-decided by today's planner: each is a
//! real run (see the README there), and the planner must take the decisions the
//! recorded one took — the same plans, OAC commands, monitor verdicts and replan
//! causes. The same file with the cup hidden from every snapshot must not agree,
//! so the check can fail.

use std::path::PathBuf;

use spoac_ipc_schema::exact::ExactBytes;
use spoac_ipc_schema::{PlannerEvent, PlannerEventKind, StmSnapshot};
use spoac_record::Recording;
use spoac_record::replay::decide;
use spoac_record::replay::decide::recorded_decisions;
use spoac_roles::planner::replay::Decision;

fn fixture(name: &str) -> Recording {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/recordings").join(name);
    Recording::open(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn replans(recording: &Recording) -> Vec<PlannerEvent> {
    recorded_decisions(recording)
        .unwrap()
        .into_iter()
        .filter_map(|d| match d.value {
            Decision::Event(e) if e.kind == PlannerEventKind::Replanned => Some(e),
            _ => None,
        })
        .collect()
}

#[test]
fn todays_planner_decides_as_the_recorded_one_when_the_cup_was_moved() {
    let recording = fixture("cup-moved-replan.mcap");
    // The file exercises the monitor: the grasp failed and the planner replanned.
    let replans = replans(&recording);
    assert!(
        replans.iter().any(|e| e.text.as_str().contains("target-not-seen")),
        "the fixture has no replan on target-not-seen: {replans:?}"
    );
    let report = decide(&recording, None, Default::default()).unwrap();
    assert!(report.comparison.agrees(), "{report}");
    assert!(report.recorded >= 10, "{report}");
}

#[test]
fn the_same_run_with_the_cup_hidden_is_decided_differently() {
    let mut recording = fixture("cup-moved-replan.mcap");
    for message in recording.messages.iter_mut().filter(|m| m.topic == "cea/snapshot") {
        let mut snapshot: Box<StmSnapshot> = StmSnapshot::decode(&message.data).unwrap();
        snapshot.remove_object("cup1");
        message.data = snapshot.encode();
    }
    let report = decide(&recording, None, Default::default()).unwrap();
    let difference =
        report.comparison.difference().unwrap_or_else(|| panic!("hiding the cup changed nothing: {report}"));
    let text = difference.to_string();
    assert!(text.contains("first difference at"), "{text}");
}
