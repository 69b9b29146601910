//! A short soak with real processes on virtual time: `spoac soak --clock virtual`
//! runs the supervised group through make-drink tasks while every fault kind
//! strikes once — noise and dropout bursts, a hidden object, a slipped grasp, an
//! object moved by a person, SIGSTOP and kill -9 of the planner, the LTM and the
//! sim — and the invariants must hold.
//!
//! Fixed seed 28: its first tasks are one-cup make-drink variants (about two
//! minutes of robot time each). The faults fall in the first 130 s of virtual
//! time; the kill of the sim at 130 s ends whatever task runs then (the kitchen
//! goes with the process), so the task after it runs without faults and must be
//! achieved. The restarted sim takes virtual time up where it was. About four
//! minutes of robot time; the three SIGSTOPs hold the clock for 2–8 s of wall
//! time each, so it takes about half a minute.
//!
//! Asserted: every task achieved or failed with a reason, every OAC once, no event
//! lost, no loop allocation, every kill recovered, nothing left in shared memory,
//! at least one task achieved, every fault kind injected, and the exit code agrees
//! with the verdicts. Not asserted: missed deadlines (timing, which a loaded CI
//! machine decides; the soak reports them) and growth (a run this short is
//! inconclusive by definition — the verdict says so).
//!
//! Every task is recorded (`--record all`): each task's file must be there, read
//! back, and hold the task's goal.

use std::process::{Command, Output};

use serde_json::Value;

const PLAN: &str = "noise@5s,dropout@15s,hide@25s,slip@35s,move@45s,stop:planner@55s,kill:planner@70s,\
                    stop:ltm@85s,kill:ltm@100s,stop:sim@110s,kill:sim@130s";

/// The JSON summary `spoac soak --format json` ends its output with.
fn json_summary(output: &Output) -> Value {
    let stdout = String::from_utf8_lossy(&output.stdout);
    let stderr = String::from_utf8_lossy(&output.stderr);
    let line = stdout.lines().rev().find(|l| l.starts_with('{')).unwrap_or_else(|| {
        panic!("no JSON summary (exit {:?}); stdout:\n{stdout}\nstderr:\n{stderr}", output.status.code())
    });
    serde_json::from_str(line).expect("summary is JSON")
}

#[test]
fn a_short_soak_with_every_fault_kind_keeps_every_invariant() {
    let group = format!("t-soak-{}", std::process::id());
    let out = std::env::temp_dir().join(&group);
    let output = Command::new(env!("CARGO_BIN_EXE_spoac"))
        .args([
            "soak",
            "--clock",
            "virtual",
            "--duration",
            "140s",
            "--seed",
            "28",
            "--window",
            "30s",
            "--format",
            "json",
        ])
        .args(["--faults", PLAN, "--group", &group, "--record", "all"])
        .arg("--out")
        .arg(&out)
        .arg("--episodes")
        .arg(out.join("episodes.sqlite"))
        .output()
        .expect("run spoac soak");
    let summary = json_summary(&output);
    let context = || format!("{summary:#}\n--- report in {} ---", out.display());

    let verdict = |name: &str| -> String {
        summary["invariants"]
            .as_array()
            .unwrap()
            .iter()
            .find(|i| i["name"] == name)
            .unwrap_or_else(|| panic!("no verdict {name}: {}", context()))["verdict"]
            .as_str()
            .unwrap()
            .to_owned()
    };
    for name in ["task-reasons", "oac-once", "event-stream", "loop-allocations", "recovery", "clean-stop"] {
        assert_eq!(verdict(name), "pass", "{name}: {}", context());
    }
    for name in ["deadlines", "rss-flat", "fds-flat", "shm-flat"] {
        assert!(["pass", "fail", "inconclusive"].contains(&verdict(name).as_str()), "{name}: {}", context());
    }
    assert_eq!(verdict("rss-flat"), "inconclusive", "a 4-minute run cannot judge growth: {}", context());
    assert_eq!(summary["run"]["clock"], "virtual", "{}", context());
    assert!(summary["totals"]["elapsed_s"].as_f64().unwrap() >= 140.0, "{}", context());

    let totals = &summary["totals"];
    assert!(totals["achieved"].as_u64().unwrap() >= 1, "no task achieved: {}", context());
    assert!(totals["oacs"]["started"].as_u64().unwrap() > 10, "{}", context());
    let kinds = &totals["faults_by_kind"];
    for kind in PLAN.split(',').map(|e| e.split('@').next().unwrap()) {
        assert_eq!(kinds[kind], 1, "fault {kind} not injected once: {}", context());
    }
    assert_eq!(totals["faults_skipped"], 0, "{}", context());

    let any_fail = summary["invariants"].as_array().unwrap().iter().any(|i| i["verdict"] == "fail");
    assert_eq!(summary["ok"], !any_fail);
    assert_eq!(output.status.code(), Some(if any_fail { 1 } else { 0 }), "{}", context());
    for file in ["report.md", "summary.json", "records.json", "rss.svg", "lateness.svg"] {
        assert!(out.join(file).is_file(), "{file} missing in {}", out.display());
    }
    // The LTM kept the episodes through its own kill: two lives, and each OAC
    // instance ended once (the executive is not killed, so its ids are unique).
    let store = spoac_episodes::EpisodeStore::open_read_only(&out.join("episodes.sqlite")).unwrap();
    let mut runs = std::collections::BTreeSet::new();
    let mut instances = std::collections::BTreeSet::new();
    let mut episodes = 0;
    store
        .for_each(&spoac_episodes::Filter::default(), None, |e| {
            assert!(instances.insert(e.instance_id), "instance {} ended twice: {}", e.instance_id, e.call());
            runs.insert(e.run);
            episodes += 1;
        })
        .unwrap();
    assert!(episodes > 10, "{episodes} episodes: {}", context());
    assert_eq!(runs.len(), 2, "the LTM was killed once: {runs:?}");

    let records: Value = serde_json::from_str(&std::fs::read_to_string(out.join("records.json")).unwrap()).unwrap();
    let tasks = records["tasks"].as_array().unwrap();
    assert!(!tasks.is_empty());
    for task in tasks {
        let path = task["recording"].as_str().unwrap_or_else(|| panic!("task not recorded: {task:#}"));
        let recording = spoac_record::Recording::open(path.as_ref()).unwrap_or_else(|e| panic!("{path}: {e}"));
        let goals =
            spoac_record::inspect::inspect(&recording).unwrap().timeline.into_iter().filter(|e| e.what == "goal");
        assert!(goals.count() >= 1, "{path} holds no goal of its task");
    }
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn a_clock_that_contradicts_the_launch_file_is_refused_before_anything_runs() {
    let launch = concat!(env!("CARGO_MANIFEST_DIR"), "/launch/virtual.toml");
    let group = format!("t-soakclock-{}", std::process::id());
    let out = std::env::temp_dir().join(&group);
    let output = Command::new(env!("CARGO_BIN_EXE_spoac"))
        .args(["soak", "--clock", "wall", "--launch", launch, "--duration", "10s", "--group", &group])
        .arg("--out")
        .arg(&out)
        .output()
        .expect("run spoac soak");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("soak --clock wall") && stderr.contains("virtual.toml"), "{stderr}");
    assert!(stderr.contains("on the virtual clock"), "{stderr}");
    let _ = std::fs::remove_dir_all(&out);
    let unknown = Command::new(env!("CARGO_BIN_EXE_spoac"))
        .args(["soak", "--clock", "simulated", "--duration", "10s"])
        .output()
        .expect("run spoac soak");
    let stderr = String::from_utf8_lossy(&unknown.stderr);
    assert_eq!(unknown.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("unknown clock \"simulated\""), "{stderr}");
}

#[test]
fn a_group_that_stops_working_ends_the_run_early_with_its_report_kept() {
    // The shipped virtual group, but the supervisor gives the LTM one restart only:
    // the second kill leaves the group without long-term memory for good.
    let shipped = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/launch/virtual.toml")).unwrap();
    let one_restart = shipped.replacen("max_restarts = 5", "max_restarts = 1", 1);
    assert_ne!(one_restart, shipped, "the shipped launch file sets max_restarts = 5");
    let group = format!("t-soakgaveup-{}", std::process::id());
    let launch = std::env::temp_dir().join(format!("{group}.toml"));
    std::fs::write(&launch, one_restart).unwrap();
    let out = std::env::temp_dir().join(&group);
    let output = Command::new(env!("CARGO_BIN_EXE_spoac"))
        .args(["soak", "--duration", "1h", "--seed", "28", "--task-timeout", "60s", "--format", "json"])
        .args(["--faults", "kill:ltm@5s,kill:ltm@10s", "--group", &group])
        .arg("--launch")
        .arg(&launch)
        .arg("--out")
        .arg(&out)
        .output()
        .expect("run spoac soak");
    let summary = json_summary(&output);
    let run_complete = summary["invariants"].as_array().unwrap().iter().find(|i| i["name"] == "run-complete").cloned();
    let run_complete = run_complete.unwrap_or_else(|| panic!("no run-complete verdict: {summary:#}"));
    assert_eq!(run_complete["verdict"], "fail", "{summary:#}");
    let detail = run_complete["detail"].as_str().unwrap();
    assert!(detail.contains("gave up on ltm"), "{detail}");
    assert_eq!(output.status.code(), Some(1), "an invariant broke: {}", String::from_utf8_lossy(&output.stderr));
    assert!(summary["totals"]["tasks"].as_u64().unwrap() >= 1, "{summary:#}");
    for file in ["report.md", "summary.json", "records.json"] {
        assert!(out.join(file).is_file(), "{file} missing in {}", out.display());
    }
    let _ = std::fs::remove_dir_all(&out);
    let _ = std::fs::remove_file(&launch);
}
