//! The episodic memory changes what the robot does: in a kitchen where the left
//! hand loses cups most of the time (`weak-grip:left:cup:0.8`), a robot that
//! keeps episodes (`spoac run --episodes FILE`, one file across tasks) soon
//! grasps cups with the right hand first and reaches its goals; the same tasks
//! with the step costs switched off (`--step-costs off`) keep trying the left
//! hand first, and get to the right hand only within each task, after the left
//! one failed twice.
//!
//! Every task runs on virtual time, so both arms see the same slips at the same
//! ticks until their choices differ.

mod run_support;

use std::path::{Path, PathBuf};

use run_support::{executed, spoac_run};
use spoac_episodes::{EpisodeStore, Filter, Outcome};

const FAULT: &str = "weak-grip:left:cup:0.8@0s";
const TASKS: usize = 4;

struct Task {
    first_cup_grasp: String,
    /// Left-hand grasps of the cup the task executed.
    left_cup_grasps: usize,
    achieved: bool,
}

fn temp_file(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("spoac-episodic-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir.join("episodes.sqlite")
}

fn run_tasks(episodes: &Path, step_costs: &str) -> Vec<Task> {
    (0..TASKS)
        .map(|task| {
            let (summary, _) = spoac_run(&[
                "--clock",
                "virtual",
                "--faults",
                FAULT,
                "--episodes",
                episodes.to_str().unwrap(),
                "--step-costs",
                step_costs,
            ]);
            let first_cup_grasp = executed(&summary)
                .into_iter()
                .find(|a| a.starts_with("grasp(cup1"))
                .unwrap_or_else(|| panic!("task {task} grasped no cup: {summary:#}"));
            let achieved = summary["goal_achieved"] == true;
            let left_cup_grasps =
                executed(&summary).iter().filter(|a| a.starts_with("grasp(cup1") && a.ends_with("leftHand)")).count();
            eprintln!(
                "step costs {step_costs}, task {task}: first {first_cup_grasp}, {left_cup_grasps} left-hand cup grasps, achieved {achieved}"
            );
            Task { first_cup_grasp, left_cup_grasps, achieved }
        })
        .collect()
}

#[test]
fn the_robot_learns_to_grasp_cups_with_the_right_hand_and_only_because_of_the_statistics() {
    let learning = temp_file("learning");
    let with = run_tasks(&learning, "episodes");
    let control = temp_file("control");
    let without = run_tasks(&control, "off");

    // Without statistics every task plans the left hand, as the first one did.
    assert!(without.iter().all(|t| t.first_cup_grasp.ends_with("leftHand)")), "control arm switched hands");
    // With them the robot switches, and stays switched.
    let switched = with
        .iter()
        .position(|t| t.first_cup_grasp.ends_with("rightHand)"))
        .expect("the robot never planned a right-hand grasp of a cup");
    assert!(with[switched..].iter().all(|t| t.first_cup_grasp.ends_with("rightHand)") && t.achieved));
    // Without them each task tries the weak hand first (the planner gets to
    // the other hand within the task, once the left one failed twice).
    let left = |tasks: &[Task]| tasks.iter().map(|t| t.left_cup_grasps).sum::<usize>();
    assert!(left(&with) < left(&without), "{} vs {} left-hand cup grasps", left(&with), left(&without));
    assert!(without.iter().all(|t| t.left_cup_grasps >= 1));

    // The file says why: left-hand cup grasps slipped.
    let store = EpisodeStore::open_read_only(&learning).unwrap();
    let mut left = (0, 0);
    store
        .for_each(&Filter { oac: Some("grasp".into()), ..Filter::default() }, None, |e| {
            if e.hand.as_deref() == Some("leftHand") && e.object_class.as_deref() == Some("cup") {
                left.0 += 1;
                if e.outcome == Outcome::Failed {
                    assert_eq!(e.reason.as_deref(), Some("object-slipped"));
                    left.1 += 1;
                }
            }
        })
        .unwrap();
    assert!(left.1 > 0, "no left-hand slip was recorded: {left:?}");
}

/// The `sqlite3 episodes.sqlite '…'` lines of the README and docs/episodes.md.
fn documented_queries() -> Vec<(String, String)> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut queries = Vec::new();
    for doc in ["README.md", "docs/episodes.md"] {
        let text = std::fs::read_to_string(root.join(doc)).unwrap();
        for line in text.lines() {
            if let Some(rest) = line.strip_prefix("sqlite3 episodes.sqlite '") {
                let query = rest.strip_suffix('\'').unwrap_or_else(|| panic!("{doc}: a query ends with ': {line}"));
                queries.push((doc.to_owned(), query.to_owned()));
            }
        }
    }
    queries
}

#[test]
fn the_documented_sqlite3_queries_work_on_an_episode_file() {
    let queries = documented_queries();
    assert!(queries.len() >= 2, "the README and docs/episodes.md each show a query: {queries:?}");
    let sqlite3 = std::process::Command::new("sqlite3").arg("--version").output();
    if sqlite3.is_err() {
        eprintln!("skipped: no sqlite3 on this machine (.ci/run installs Debian's package sqlite3)");
        return;
    }
    let path = temp_file("sqlite3");
    let mut store = EpisodeStore::open(&path).unwrap();
    let mut episodes = Vec::new();
    for (id, (hand, outcome)) in
        [("leftHand", Outcome::Failed), ("leftHand", Outcome::Failed), ("rightHand", Outcome::Finished)]
            .into_iter()
            .enumerate()
    {
        let mut e = spoac_episodes::Episode::new("doc", id as u64, "grasp", &["cup1", "Stove", hand], 10, outcome);
        e.hand = Some(hand.into());
        episodes.push(e);
    }
    store.insert(&episodes).unwrap();
    drop(store);
    for (doc, query) in queries {
        let output = std::process::Command::new("sqlite3")
            .arg("episodes.sqlite")
            .arg(&query)
            .current_dir(path.parent().unwrap())
            .output()
            .unwrap();
        let stdout = String::from_utf8_lossy(&output.stdout);
        assert!(output.status.success(), "{doc}: {query}: {}", String::from_utf8_lossy(&output.stderr));
        assert!(stdout.contains("grasp|leftHand|failed|2"), "{doc}: {query} printed:\n{stdout}");
        assert!(stdout.contains("grasp|rightHand|finished|1"), "{doc}: {query} printed:\n{stdout}");
    }
}

fn spoac_episodes(args: &[&str]) -> (i32, String, String) {
    let output = std::process::Command::new(env!("CARGO_BIN_EXE_spoac")).arg("episodes").args(args).output().unwrap();
    let text = |b: &[u8]| String::from_utf8_lossy(b).into_owned();
    (output.status.code().unwrap_or(-1), text(&output.stdout), text(&output.stderr))
}

#[test]
fn spoac_episodes_lists_exports_and_refuses_what_it_cannot_read() {
    let path = temp_file("cli");
    let db = path.to_str().unwrap();
    let (code, _, stderr) = spoac_episodes(&["--db", db, "stats"]);
    assert_eq!(code, 2);
    assert!(stderr.contains("no episode file at") && stderr.contains("--episodes"), "{stderr}");

    let mut store = EpisodeStore::open(&path).unwrap();
    let mut slipped =
        spoac_episodes::Episode::new("cli", 7, "grasp", &["cup1", "Stove", "leftHand"], 90, Outcome::Failed);
    slipped.start_tick = Some(40);
    slipped.reason = Some("object-slipped".into());
    slipped.task = Some(2);
    store
        .insert(&[slipped, spoac_episodes::Episode::new("cli", 8, "move", &["Stove", "Fridge"], 99, Outcome::Finished)])
        .unwrap();
    drop(store);
    let (code, stdout, _) = spoac_episodes(&["--db", db, "list", "--limit", "1"]);
    assert_eq!(code, 0);
    assert_eq!(stdout.trim(), "cli #8 ticks –99: move(Stove, Fridge) finished");
    let (_, stdout, _) = spoac_episodes(&["--db", db, "list", "--oac", "grasp"]);
    assert_eq!(stdout.trim(), "cli #7 task 2 ticks 40–90: grasp(cup1, Stove, leftHand) failed (object-slipped)");
    let (code, stdout, _) = spoac_episodes(&["--db", db, "export"]);
    assert_eq!(code, 0);
    let rows: Vec<serde_json::Value> = stdout.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!((rows.len(), rows[0]["reason"].as_str()), (2, Some("object-slipped")));
    let (code, stdout, _) = spoac_episodes(&["--db", db, "stats", "--format", "json"]);
    assert_eq!(code, 0);
    let stats: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(stats["episodes"], 2);

    // A file of a newer schema, and one that is no database, are refused by name.
    rusqlite::Connection::open(&path).unwrap().execute_batch("PRAGMA user_version = 99").unwrap();
    let (code, _, stderr) = spoac_episodes(&["--db", db, "stats"]);
    assert_eq!(code, 2);
    assert!(stderr.contains("schema version 99") && stderr.contains(db), "{stderr}");
    let junk = path.with_file_name("junk.sqlite");
    std::fs::write(&junk, "not a database, but long enough to look like a header to SQLite, really").unwrap();
    let (code, _, stderr) = spoac_episodes(&["--db", junk.to_str().unwrap(), "list"]);
    assert_eq!(code, 2);
    assert!(stderr.contains("is not a database or is damaged"), "{stderr}");
}

/// Twenty left-hand cup grasps that slipped and twenty right-hand ones that held.
fn learned_file(name: &str) -> PathBuf {
    let path = temp_file(name);
    let mut store = EpisodeStore::open(&path).unwrap();
    let episodes: Vec<spoac_episodes::Episode> = (0..40u64)
        .map(|id| {
            let (hand, outcome) =
                if id % 2 == 0 { ("leftHand", Outcome::Failed) } else { ("rightHand", Outcome::Finished) };
            let mut e = spoac_episodes::Episode::new("earlier", id, "grasp", &["cup1", "Stove", hand], 100, outcome);
            e.start_tick = Some(40);
            e.hand = Some(hand.into());
            e.object_class = Some("cup".into());
            e
        })
        .collect();
    store.insert(&episodes).unwrap();
    path
}

#[test]
fn a_recording_of_a_run_with_step_costs_replays_its_decisions() {
    let episodes = learned_file("replay");
    let recording = episodes.with_file_name("run.mcap");
    let (summary, code) = spoac_run(&[
        "--clock",
        "virtual",
        "--episodes",
        episodes.to_str().unwrap(),
        "--record",
        recording.to_str().unwrap(),
    ]);
    run_support::assert_achieved(&summary, code);
    let grasp = executed(&summary).into_iter().find(|a| a.starts_with("grasp(cup1")).unwrap();
    assert!(grasp.ends_with("rightHand)"), "the learned file did not steer the grasp: {grasp}");

    let file = spoac_record::Recording::open(&recording).unwrap();
    let report = spoac_record::replay::decide::decide(&file, None, spoac_planner::SearchConfig::default()).unwrap();
    assert_eq!(report.step_costs, Some(40), "{report}");
    assert!(report.comparison.agrees(), "{report}");

    // Positive control: the same recording without the step costs' channel
    // replays a planner that grasps with the left hand.
    let without = episodes.with_file_name("without.mcap");
    spoac_record::writer::rewrite_packed(&file, &without, spoac_record::writer::Packing::Live, |m| {
        m.topic != spoac_record::channels::STEP_COSTS_TOPIC
    })
    .unwrap();
    let file = spoac_record::Recording::open(&without).unwrap();
    let report = spoac_record::replay::decide::decide(&file, None, spoac_planner::SearchConfig::default()).unwrap();
    assert_eq!(report.step_costs, None);
    assert!(!report.comparison.agrees(), "the step costs changed no decision: {report}");
}

fn spoac_any(args: &[&str]) -> (i32, String) {
    let output = std::process::Command::new(env!("CARGO_BIN_EXE_spoac")).args(args).output().unwrap();
    (output.status.code().unwrap_or(-1), String::from_utf8_lossy(&output.stderr).into_owned())
}

#[test]
fn the_episode_options_refuse_what_makes_no_sense_and_say_why() {
    let (code, stderr) = spoac_any(&["ltm", "--group", "t-episodes-bad", "--run", "monday"]);
    assert_eq!(code, 2);
    assert!(stderr.contains("--episodes"), "{stderr}");
    let (code, stderr) = spoac_any(&["run", "--step-costs", "off"]);
    assert_eq!(code, 2);
    assert!(stderr.contains("--episodes"), "{stderr}");
    let (code, stderr) = spoac_any(&["run", "--episodes", "e.sqlite", "--step-costs", "sometimes"]);
    assert_eq!(code, 2);
    assert!(stderr.contains("episodes") && stderr.contains("off"), "the possible values are named: {stderr}");
    let (code, stderr) = spoac_any(&["soak", "--duration", "1s", "--world-faults", "weak-grip:left:cup@0s"]);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("--world-faults") && stderr.contains("column"), "{stderr}");

    let path = temp_file("bad-files");
    let dir = path.parent().unwrap();
    let (code, stderr) = spoac_any(&["episodes", "--db", dir.to_str().unwrap(), "stats"]);
    assert_eq!(code, 2);
    assert!(stderr.contains(dir.to_str().unwrap()), "{stderr}");
    let notes = dir.join("notes.sqlite");
    rusqlite::Connection::open(&notes).unwrap().execute_batch("CREATE TABLE notes (text TEXT)").unwrap();
    let (code, stderr) = spoac_any(&["episodes", "--db", notes.to_str().unwrap(), "list"]);
    assert_eq!(code, 2);
    assert!(stderr.contains("not a SPOAC episode file"), "{stderr}");
    EpisodeStore::open(&path).unwrap();
    let (code, stdout) = {
        let output = std::process::Command::new(env!("CARGO_BIN_EXE_spoac"))
            .args(["episodes", "--db", path.to_str().unwrap(), "list", "--limit", "0"])
            .output()
            .unwrap();
        (output.status.code(), String::from_utf8_lossy(&output.stdout).into_owned())
    };
    assert_eq!((code, stdout.as_str()), (Some(0), ""));
    let _ = std::fs::remove_dir_all(dir);
}
