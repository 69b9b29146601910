use std::path::Path;
use std::sync::atomic::{AtomicU32, Ordering};

use super::*;

/// A stand-in for the spoac binary: `fake <role> --group G [--exit-after S CODE]
/// [--ignore SIGNALS] [--quiet]` prints `<role> ready` (unless quiet), then exits
/// after S seconds with CODE, or sleeps (ignoring SIGNALS) until signalled.
const FAKE: &str = r#"#!/bin/sh
role="$1"; shift
exit_after=""; code=0; ignore=""; quiet=""
while [ $# -gt 0 ]; do
  case "$1" in
    --exit-after) exit_after="$2"; code="$3"; shift 3 ;;
    --ignore) ignore="$2"; shift 2 ;;
    --quiet) quiet=1; shift ;;
    *) shift ;;
  esac
done
[ -n "$ignore" ] && trap '' $ignore
[ -z "$quiet" ] && echo "$role ready"
if [ -n "$exit_after" ]; then sleep "$exit_after"; exit "$code"; fi
exec sleep 600
"#;

/// Removes a test's scratch directory.
struct Scratch(PathBuf);

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn setup(processes: &str) -> (LaunchSpec, SupervisorOptions, Scratch) {
    static COUNT: AtomicU32 = AtomicU32::new(0);
    let n = COUNT.fetch_add(1, Ordering::Relaxed);
    let group = format!("t-sup-{}-{n}", std::process::id());
    let root = std::env::temp_dir().join(format!("spoac-unit-{group}"));
    let _ = std::fs::remove_dir_all(&root);
    std::fs::create_dir_all(&root).unwrap();
    let exe = root.join("fake-spoac");
    std::fs::write(&exe, FAKE).unwrap();
    std::os::unix::fs::PermissionsExt::set_mode(&mut std::fs::metadata(&exe).unwrap().permissions(), 0o755);
    std::fs::set_permissions(&exe, std::os::unix::fs::PermissionsExt::from_mode(0o755)).unwrap();
    let source = format!(
        "[group]\nname = \"{group}\"\nscenario = \"s\"\nstop_grace_s = 0.3\nterm_grace_s = 0.3\n\
         [defaults]\nbackoff_s = 0.05\nbackoff_max_s = 0.2\nready_timeout_s = 5\n{processes}"
    );
    let spec = LaunchSpec::parse(&source, Path::new("unit.toml")).unwrap();
    let options =
        SupervisorOptions { exe, run_dir: RunDir { root: root.join("run") }, env: Vec::new(), launch_file: None };
    (spec, options, Scratch(root))
}

fn state_of(status: &GroupStatus, name: &str) -> ProcessState {
    status.process(name).unwrap().state
}

#[test]
fn on_failure_restarts_with_backoff_until_the_limit_then_gives_up() {
    let (spec, options, _scratch) = setup(
        "[[process]]\nname = \"crashy\"\nrole = \"sim\"\nargs = [\"--exit-after\", \"0.1\", \"3\"]\nmax_restarts = 2\n",
    );
    let supervisor = Supervisor::start(spec, options).unwrap();
    let status = supervisor
        .wait_until(Duration::from_secs(20), |s| state_of(s, "crashy") == ProcessState::GaveUp)
        .unwrap_or_else(|last| panic!("never gave up: {last:#?}"));
    let crashy = status.process("crashy").unwrap();
    assert_eq!(crashy.restarts, 2);
    assert_eq!(crashy.last_exit, Some(ExitInfo::Code(3)));
    let kinds: Vec<EventKind> = status.events.iter().map(|e| e.kind).collect();
    assert_eq!(kinds.iter().filter(|k| **k == EventKind::Restarting).count(), 2, "{:#?}", status.events);
    assert_eq!(kinds.last(), Some(&EventKind::GaveUp));
    let report = supervisor.stop();
    assert_eq!(report.processes[0].method, StopMethod::NotRunning);
}

#[test]
fn policies_decide_which_exits_are_restarted() {
    let (spec, options, _scratch) = setup(
        "[[process]]\nname = \"never\"\nrole = \"ltm\"\nrestart = \"never\"\nargs = [\"--exit-after\", \"0.2\", \"1\"]\n\
         [[process]]\nname = \"clean\"\nrole = \"sim\"\nargs = [\"--exit-after\", \"0.2\", \"0\"]\n\
         [[process]]\nname = \"always\"\nrole = \"planner\"\nrestart = \"always\"\nmax_restarts = 1\nargs = [\"--exit-after\", \"0.2\", \"0\"]\n",
    );
    let supervisor = Supervisor::start(spec, options).unwrap();
    let status = supervisor
        .wait_until(Duration::from_secs(20), |s| {
            state_of(s, "never") == ProcessState::Exited
                && state_of(s, "clean") == ProcessState::Exited
                && state_of(s, "always") == ProcessState::GaveUp
        })
        .unwrap_or_else(|last| panic!("{last:#?}"));
    assert_eq!(status.process("never").unwrap().restarts, 0, "never restarts a failure");
    assert_eq!(status.process("never").unwrap().last_exit, Some(ExitInfo::Code(1)));
    assert_eq!(status.process("clean").unwrap().restarts, 0, "on-failure does not restart a clean exit");
    assert_eq!(status.process("always").unwrap().restarts, 1, "always restarts a clean exit");
}

#[test]
fn injected_faults_kill_pause_and_resume_a_child() {
    let (spec, options, _scratch) =
        setup("[[process]]\nname = \"victim\"\nrole = \"executive\"\nready = \"executive ready\"\n");
    let run_dir = options.run_dir.clone();
    let supervisor = Supervisor::start(spec, options).unwrap();
    let first = supervisor.process("victim").unwrap().pid.unwrap();
    let on_disk = run_dir.read_state().unwrap().expect("state file");
    assert_eq!(on_disk.process("victim").unwrap().pid, Some(first));
    assert!(run_dir.supervisor_alive());

    assert_eq!(supervisor.inject("victim", Fault::Pause).unwrap(), first);
    assert_eq!(supervisor.process("victim").unwrap().state, ProcessState::Paused);
    supervisor.inject("victim", Fault::Resume).unwrap();
    assert_eq!(supervisor.process("victim").unwrap().state, ProcessState::Running);

    supervisor.inject("victim", Fault::Kill).unwrap();
    let status = supervisor
        .wait_until(Duration::from_secs(20), |s| {
            let p = s.process("victim").unwrap();
            p.restarts == 1 && p.state == ProcessState::Running
        })
        .unwrap_or_else(|last| panic!("not restarted: {last:#?}"));
    let victim = status.process("victim").unwrap();
    assert_ne!(victim.pid, Some(first));
    assert_eq!(victim.last_exit, Some(ExitInfo::Signal(libc::SIGKILL)));
    let log = std::fs::read_to_string(&victim.log).unwrap();
    assert_eq!(log.matches("executive ready").count(), 2, "both runs log to one file:\n{log}");

    let error = supervisor.inject("nobody", Fault::Kill).unwrap_err().to_string();
    assert!(error.contains("no process \"nobody\"") && error.contains("victim"), "{error}");
    let report = supervisor.stop();
    assert_eq!(report.processes[0].method, StopMethod::Request);
    assert_eq!(run_dir.read_state().unwrap(), None, "the state file goes with the supervisor");
    assert!(!run_dir.supervisor_alive());
}

#[test]
fn stopping_escalates_to_sigterm_and_sigkill_in_reverse_order() {
    let (spec, options, _scratch) = setup(
        "[[process]]\nname = \"polite\"\nrole = \"ltm\"\n\
         [[process]]\nname = \"deaf\"\nrole = \"sim\"\nargs = [\"--ignore\", \"INT\"]\n\
         [[process]]\nname = \"stubborn\"\nrole = \"planner\"\nargs = [\"--ignore\", \"INT TERM\"]\n",
    );
    let supervisor = Supervisor::start(spec, options).unwrap();
    // Give the shells time to install their traps before the signals come.
    std::thread::sleep(Duration::from_millis(300));
    let report = supervisor.stop();
    let order: Vec<(&str, StopMethod)> = report.processes.iter().map(|p| (p.name.as_str(), p.method)).collect();
    assert_eq!(
        order,
        [("stubborn", StopMethod::Kill), ("deaf", StopMethod::Terminate), ("polite", StopMethod::Request)]
    );
    assert_eq!(report.processes[0].exit, Some(ExitInfo::Signal(libc::SIGKILL)));
}

#[test]
fn a_process_that_fails_to_start_stops_the_launch() {
    let (spec, options, _scratch) = setup(
        "[[process]]\nname = \"first\"\nrole = \"ltm\"\nready = \"ltm ready\"\n\
         [[process]]\nname = \"broken\"\nrole = \"sim\"\nready = \"sim ready\"\nargs = [\"--quiet\", \"--exit-after\", \"0.1\", \"2\"]\n\
         [[process]]\nname = \"never-started\"\nrole = \"planner\"\n",
    );
    let run_dir = options.run_dir.clone();
    let error = Supervisor::start(spec, options).unwrap_err();
    let text = error.to_string();
    assert!(matches!(error, SupervisorError::Launch { ref process, .. } if process == "broken"), "{text}");
    assert!(text.contains("exited before it was ready (exit code 2)"), "{text}");
    assert!(text.contains("==> spoac supervisor: start #1 of broken"), "the log tail is quoted: {text}");
    assert_eq!(run_dir.read_state().unwrap(), None);
    let first_log = std::fs::read_to_string(run_dir.log_path("first")).unwrap();
    assert!(first_log.contains("ltm ready"));
    assert!(!run_dir.log_path("never-started").exists(), "nothing after the failed process was started");

    let (spec, options, _scratch) = setup(
        "[[process]]\nname = \"silent\"\nrole = \"sim\"\nready = \"sim ready\"\nready_timeout_s = 0.3\nargs = [\"--quiet\"]\n",
    );
    let text = Supervisor::start(spec, options).unwrap_err().to_string();
    assert!(text.contains("no \"sim ready\" line within 300ms"), "{text}");
}

#[test]
fn a_group_has_one_supervisor_at_a_time() {
    let (spec, options, _scratch) = setup("[[process]]\nname = \"one\"\nrole = \"ltm\"\n");
    let supervisor = Supervisor::start(spec.clone(), options.clone()).unwrap();
    let error = Supervisor::start(spec.clone(), options.clone()).unwrap_err().to_string();
    assert!(error.contains("is already up") && error.contains(&format!("pid {}", std::process::id())), "{error}");
    drop(supervisor);
    // A child another test of this binary is spawning holds a duplicate of every
    // descriptor between its fork and its exec (the lock's too, until exec closes
    // it): under load that can last a moment, so the lock is taken again for a while.
    let deadline = std::time::Instant::now() + Duration::from_secs(5);
    let again = loop {
        match Supervisor::start(spec.clone(), options.clone()) {
            Err(SupervisorError::AlreadyUp { .. }) if std::time::Instant::now() < deadline => {
                std::thread::sleep(Duration::from_millis(50));
            }
            other => break other,
        }
    };
    again.expect("the lock is released with the supervisor").stop();
}
