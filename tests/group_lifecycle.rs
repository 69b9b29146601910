//! A group's life with real processes: `spoac up --detach`, inspection (`status`,
//! `logs`, `monitor --once`, `goal`), `spoac down`, and Ctrl-C on a foreground
//! `spoac up` — each stop graceful, in reverse launch order, and leaving nothing of
//! the group in `/dev/shm` or `/tmp/iceoryx2`.

mod group_support;

use std::io::{BufRead as _, BufReader, Write as _};
use std::process::Stdio;
use std::time::{Duration, Instant};

use group_support::{
    GroupGuard, alive, ipc_files_of_group, process, processes_of_group, run, run_base, spoac, status_json,
    unique_group, wait_or_kill, wait_status,
};

const ROLES: [&str; 4] = ["ltm", "sim", "executive", "planner"];

/// The lines a child prints, through a channel (so that reads can time out).
fn lines_of(stdout: std::process::ChildStdout) -> std::sync::mpsc::Receiver<String> {
    let (lines_tx, lines) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines().map_while(Result::ok) {
            if lines_tx.send(line).is_err() {
                break;
            }
        }
    });
    lines
}

#[test]
fn a_detached_group_is_inspected_given_a_goal_and_brought_down_cleanly() {
    let group = unique_group("life");
    let _guard = GroupGuard(group.clone());
    let up = run(&["up", "--group", &group, "--detach"], Duration::from_secs(120));
    assert!(up.status.success(), "spoac up --detach failed:\n{}\n{}", up.stdout, up.stderr);
    assert!(up.stdout.contains(&format!("group {group} up in the background")), "{}", up.stdout);

    // status: every process running with a living pid; the executive and the planner answer.
    let status = wait_status(&group, Duration::from_secs(30), "executive and planner answering", |s| {
        !s["executive"].is_null() && !s["planner"].is_null()
    });
    let mut pids = Vec::new();
    for name in ROLES {
        let p = process(&status, name);
        assert_eq!(p["state"], "running", "{status:#}");
        assert_eq!(p["restarts"], 0, "{status:#}");
        let pid = p["pid"].as_u64().unwrap() as u32;
        assert!(alive(pid), "{name} pid {pid} is not alive");
        pids.push(pid);
    }
    assert_eq!(status["planner"]["scenario"], "make-drink");
    assert_eq!(status["planner"]["policy"], "preconds-true");
    assert!(status["executive"]["loop"]["period_us"].as_f64().is_some(), "{status:#}");

    // A second supervisor for the same group is refused.
    let again = run(&["up", "--group", &group, "--detach"], Duration::from_secs(30));
    assert!(!again.status.success());
    assert!(again.stderr.contains(&format!("group {group} is already up")), "{}", again.stderr);

    // spoac goal works on the group; the planner takes it.
    let goal = run(&["goal", "--group", &group, "--cup", "cup1", "--juice", "applejuice"], Duration::from_secs(60));
    assert!(goal.status.success(), "{}\n{}", goal.stdout, goal.stderr);
    let status = wait_status(&group, Duration::from_secs(60), "the planner has the goal", |s| {
        s["planner"]["goal"].as_str().is_some_and(|g| g.contains("objLocation(cup1, Sideboard)"))
    });
    assert_ne!(status["planner"]["state"], "idle", "{status:#}");

    // spoac tell: a fact reaches the running executive's STM; a malformed one, or one
    // STM cannot hold, is refused with its column before anything is sent.
    let told = run(&["tell", "--group", &group, "isObject(mug7)", "!handEmpty(leftHand)"], Duration::from_secs(30));
    assert!(told.status.success(), "{}\n{}", told.stdout, told.stderr);
    assert!(told.stdout.contains("told group"), "{}", told.stdout);
    let malformed = run(&["tell", "--group", &group, "isObject(mug7", "isObject(mug8)"], Duration::from_secs(30));
    assert!(!malformed.status.success());
    assert!(
        malformed.stderr.contains("column 14") && malformed.stderr.contains("nothing was sent"),
        "{}",
        malformed.stderr
    );
    let refused =
        run(&["tell", "--group", &group, "--timeout", "3s", "!inHand(mug7, leftHand)"], Duration::from_secs(30));
    assert!(!refused.status.success());
    assert!(refused.stderr.contains("negated fact with two objects"), "{}", refused.stderr);

    // logs: each process's own output, one process or all of them.
    let logs = run(&["logs", "--group", &group, "ltm"], Duration::from_secs(30));
    assert!(logs.status.success() && logs.stdout.contains(&format!("ltm ready: group {group}")), "{}", logs.stdout);
    let all = run(&["logs", "--group", &group, "-n", "5"], Duration::from_secs(30));
    for name in ROLES {
        assert!(
            all.stdout.lines().any(|l| l.starts_with(name) && l.contains(" | ")),
            "{name} missing:\n{}",
            all.stdout
        );
    }
    // logs -f prints what is written after it started.
    let mut follow = spoac(&["logs", "--group", &group, "-f", "ltm"]).stdout(Stdio::piped()).spawn().unwrap();
    let followed = lines_of(follow.stdout.take().unwrap());
    let next_with = |text: &str| loop {
        match followed.recv_timeout(Duration::from_secs(20)) {
            Ok(line) if line.contains(text) => break,
            Ok(_) => {}
            Err(_) => panic!("spoac logs -f did not print {text:?}"),
        }
    };
    next_with("ltm ready");
    let marker = format!("marker written by the test {}", std::process::id());
    let log = run_base().join(&group).join("logs/ltm.log");
    std::fs::OpenOptions::new().append(true).open(&log).unwrap().write_all(format!("{marker}\n").as_bytes()).unwrap();
    next_with(&marker);
    // SAFETY: kill(2) on our own child.
    unsafe { libc::kill(follow.id() as libc::pid_t, libc::SIGINT) };
    assert!(wait_or_kill(&mut follow, Duration::from_secs(10), "spoac logs -f after SIGINT").success());

    let unknown = run(&["logs", "--group", &group, "arm"], Duration::from_secs(30));
    assert!(!unknown.status.success() && unknown.stderr.contains("no log for process \"arm\""), "{}", unknown.stderr);

    // monitor --once joins late and draws what the group is doing.
    let monitor = run(&["monitor", "--group", &group, "--once", "--settle-s", "1"], Duration::from_secs(60));
    assert!(monitor.status.success(), "{}", monitor.stderr);
    for expected in
        ["spoac monitor", &format!("group {group}"), "processes", "executive loop", "plan", "OAC queue", "STM at tick"]
    {
        assert!(monitor.stdout.contains(expected), "{expected:?} not in the monitor frame:\n{}", monitor.stdout);
    }
    for name in ROLES {
        assert!(monitor.stdout.contains(name), "{name} not in the monitor frame:\n{}", monitor.stdout);
    }

    // While the group lives, its resources are on the host (so the check below can fail).
    let resources = ipc_files_of_group(&group);
    assert!(
        resources.iter().any(|p| p.starts_with("/dev/shm")),
        "no /dev/shm entries found for {group}: {resources:#?}"
    );

    let down = run(&["down", "--group", &group], Duration::from_secs(90));
    assert!(down.status.success(), "spoac down failed:\n{}\n{}", down.stdout, down.stderr);
    let order: Vec<&str> =
        down.stdout.lines().filter_map(|l| l.split_whitespace().next()).filter(|w| ROLES.contains(w)).collect();
    assert_eq!(order, ["planner", "executive", "sim", "ltm"], "stop order:\n{}", down.stdout);
    for name in ROLES {
        assert!(
            down.stdout
                .lines()
                .any(|l| l.trim_start().starts_with(name) && l.contains("request") && l.contains("exit code 0")),
            "{name} did not stop on the stop request with exit code 0:\n{}",
            down.stdout
        );
    }
    assert!(down.stdout.contains("nothing of it is left in /dev/shm"), "{}", down.stdout);

    for pid in pids {
        assert!(!alive(pid), "pid {pid} still runs after spoac down");
    }
    assert_eq!(processes_of_group(&group), Vec::<u32>::new());
    let left: Vec<_> = resources.iter().filter(|p| p.exists()).collect();
    assert!(left.is_empty(), "stale after down: {left:#?}");
    assert_eq!(ipc_files_of_group(&group), Vec::<std::path::PathBuf>::new());
    let after = run(&["status", "--group", &group], Duration::from_secs(30));
    assert_eq!(after.status.code(), Some(1), "{}", after.stdout);
    assert!(after.stdout.contains("no supervisor"), "{}", after.stdout);
    let _ = std::fs::remove_dir_all(run_base().join(&group));
}

#[test]
fn ctrl_c_stops_a_foreground_group_in_reverse_order() {
    let group = unique_group("ctrlc");
    let _guard = GroupGuard(group.clone());
    let mut up = spoac(&["up", "--group", &group]).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
    let lines = lines_of(up.stdout.take().unwrap());
    let deadline = Instant::now() + Duration::from_secs(120);
    let mut seen = Vec::new();
    while !seen.iter().any(|l: &String| l.starts_with("ready:")) {
        let left = deadline.saturating_duration_since(Instant::now());
        match lines.recv_timeout(left) {
            Ok(line) => seen.push(line),
            Err(_) => panic!("spoac up did not report the group ready:\n{}", seen.join("\n")),
        }
    }
    let status = status_json(&group);
    let pids: Vec<u32> = ROLES.iter().map(|n| process(&status, n)["pid"].as_u64().unwrap() as u32).collect();
    let resources = ipc_files_of_group(&group);
    assert!(!resources.is_empty());

    // What a terminal's Ctrl-C does: SIGINT to the supervisor (the children are in
    // their own process group and hear only from the supervisor).
    // SAFETY: kill(2) on our own child.
    assert_eq!(unsafe { libc::kill(up.id() as libc::pid_t, libc::SIGINT) }, 0);
    let exit = wait_or_kill(&mut up, Duration::from_secs(90), "spoac up after SIGINT");
    while let Ok(line) = lines.recv_timeout(Duration::from_secs(5)) {
        seen.push(line);
    }
    let text = seen.join("\n");
    assert!(exit.success(), "spoac up exited with {exit}:\n{text}");
    let stopped: Vec<&str> =
        seen.iter().filter(|l| l.contains("stopped on request")).filter_map(|l| l.split_whitespace().next()).collect();
    assert_eq!(stopped, ["planner", "executive", "sim", "ltm"], "{text}");
    assert!(text.contains("no iceoryx2 resources of the group left"), "{text}");
    for pid in pids {
        assert!(!alive(pid), "pid {pid} survived the Ctrl-C");
    }
    let left: Vec<_> = resources.iter().filter(|p| p.exists()).collect();
    assert!(left.is_empty(), "stale after Ctrl-C: {left:#?}");
    let _ = std::fs::remove_dir_all(run_base().join(&group));
}
