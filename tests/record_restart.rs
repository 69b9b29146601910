//! A recorder in a launch file is one more supervised process: killed with
//! SIGKILL it leaves a file readable up to its last complete chunk, the supervisor
//! restarts it into the next free file name, the rest of the group never notices,
//! and `spoac inspect` of both files shows the gap.

mod group_support;

use std::time::Duration;

use group_support::{GroupGuard, process, run, unique_group, wait_status};
use spoac_record::{End, Recording};

#[test]
fn a_killed_recorder_is_restarted_and_the_group_goes_on() {
    let group = unique_group("record-restart");
    let dir = std::env::temp_dir().join(format!("spoac-record-restart-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("rec.mcap");
    let shipped = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/launch/recorded.toml")).unwrap();
    let launch = dir.join("recorded.toml");
    std::fs::write(&launch, shipped.replace("\"recorded.mcap\"", &format!("{:?}", file.display().to_string())))
        .unwrap();

    let up = run(&["up", launch.to_str().unwrap(), "--group", &group, "--detach"], Duration::from_secs(120));
    let _guard = GroupGuard(group.clone());
    assert!(up.status.success(), "spoac up failed:\n{}\n{}", up.stdout, up.stderr);
    let running = |s: &serde_json::Value, name: &str| process(s, name)["state"] == "running";
    let first = wait_status(&group, Duration::from_secs(60), "the group running", |s| {
        ["record", "ltm", "sim", "executive", "planner"].iter().all(|n| running(s, n))
    });
    // Long enough for the recorder to close a chunk or two.
    std::thread::sleep(Duration::from_secs(3));
    let recorder_pid = process(&first, "record")["pid"].as_u64().unwrap();
    let executive_pid = process(&first, "executive")["pid"].as_u64().unwrap();
    // SAFETY: kill(2) with a pid the supervisor reported for a process of this test's group.
    assert_eq!(unsafe { libc::kill(recorder_pid as i32, libc::SIGKILL) }, 0);
    let after = wait_status(&group, Duration::from_secs(60), "the recorder restarted", |s| {
        running(s, "record") && process(s, "record")["pid"].as_u64() != Some(recorder_pid)
    });
    assert_eq!(process(&after, "executive")["pid"].as_u64(), Some(executive_pid), "the executive was disturbed");
    assert!(running(&after, "executive"));
    std::thread::sleep(Duration::from_secs(3));
    let down = run(&["down", "--group", &group], Duration::from_secs(90));
    assert!(down.status.success(), "spoac down:\n{}\n{}", down.stdout, down.stderr);

    let killed = Recording::open(&file).expect("the killed recorder's file reads");
    assert!(matches!(killed.end, End::Truncated { .. }), "{}", killed.end);
    assert!(killed.topic("cea/snapshot").count() > 0, "nothing readable in the killed recorder's file");
    let second = dir.join("rec.1.mcap");
    let restarted = Recording::open(&second).expect("the restarted recorder wrote the next file");
    assert_eq!(restarted.end, End::Complete);

    let inspect = run(
        &["inspect", file.to_str().unwrap(), second.to_str().unwrap(), "--format", "json"],
        Duration::from_secs(60),
    );
    assert_eq!(inspect.status.code(), Some(1), "a file cut short is exit 1:\n{}", inspect.stderr);
    let report: serde_json::Value = serde_json::from_str(&inspect.stdout).unwrap();
    let gap = report["gaps_between"][0]["seconds"].as_f64().unwrap();
    assert!(gap > 0.0, "no gap between the files: {report:#}");
    assert_eq!(report["files"][0]["complete"], false);
    let _ = std::fs::remove_dir_all(&dir);
}
