use super::*;

fn sh(script: &str) -> Launch {
    Launch::new("test child", "/bin/sh").args(["-c", script])
}

#[test]
fn ready_lines_follow_the_contract_or_the_launch_files_text() {
    let ltm = ReadyWhen::launch_text("ltm", "ltm ready");
    assert_eq!(ltm, ReadyWhen::role("ltm"));
    assert!(ltm.matches("ltm ready: group g1, library x"));
    assert!(!ltm.matches("ltm readying") && !ltm.matches("note: ltm ready"));
    let custom = ReadyWhen::launch_text("sim", "listening");
    assert!(custom.matches("sim: listening on sim/control"));
    assert_eq!(custom.text(), "listening");
    assert_eq!(ltm.to_string(), "ltm ready");
}

#[test]
fn the_ready_line_is_found_and_the_later_lines_come_back_at_the_stop() {
    let mut child = sh("echo starting; echo 'ltm ready: group g'; echo after; exec sleep 30").spawn().unwrap();
    let line = child.wait_ready(&ReadyWhen::role("ltm"), Duration::from_secs(10)).unwrap();
    assert_eq!(line, "ltm ready: group g");
    std::thread::sleep(Duration::from_millis(100));
    let stopped = child.stop(Duration::from_secs(5));
    assert_eq!(stopped.method, StopMethod::Request);
    assert_eq!(stopped.exit, Some(ExitInfo::Signal(libc::SIGINT)));
    assert_eq!(stopped.lines, ["after"]);
}

#[test]
fn a_child_that_exits_or_stays_silent_is_named_with_its_stderr() {
    let mut quitter = sh("echo oops >&2; exit 3").stderr(Stderr::Keep).spawn().unwrap();
    let error = quitter.wait_ready(&ReadyWhen::role("sim"), Duration::from_secs(10)).unwrap_err();
    let text = error.to_string();
    assert!(matches!(error, ChildError::ExitedEarly { exit: Some(ExitInfo::Code(3)), .. }), "{text}");
    assert!(text.contains("test child") && text.contains("exited before it was ready (exit code 3)"), "{text}");
    assert!(text.contains("oops"), "{text}");

    let mut silent = sh("exec sleep 30").spawn().unwrap();
    let text = silent.wait_ready(&ReadyWhen::role("sim"), Duration::from_millis(200)).unwrap_err().to_string();
    assert!(text.contains("no \"sim ready\" line within 200ms"), "{text}");
}

#[test]
fn a_child_that_ignores_the_stop_request_is_killed() {
    let mut deaf = sh("trap '' INT; echo up; while :; do sleep 0.05; done").spawn().unwrap();
    assert_eq!(deaf.next_line(Duration::from_secs(10)).as_deref(), Some("up"));
    let stopped = deaf.stop(Duration::from_millis(300));
    assert_eq!(stopped.method, StopMethod::Kill);
    assert_eq!(stopped.exit, Some(ExitInfo::Signal(libc::SIGKILL)));
}

#[test]
fn stdin_paces_a_child_and_its_exit_is_reported() {
    let mut echo = sh("read a; echo \"got $a\"; exit 0").piped_stdin().spawn().unwrap();
    echo.send(b"x\n").unwrap();
    assert_eq!(echo.next_line(Duration::from_secs(10)).as_deref(), Some("got x"));
    assert_eq!(echo.wait_exit(Duration::from_secs(10)).unwrap(), ExitInfo::Code(0));
    let stopped = echo.stop(Duration::from_secs(1));
    assert_eq!(stopped.method, StopMethod::NotRunning);
}

#[test]
fn a_missing_executable_is_a_spawn_error_naming_the_command() {
    let error = Launch::new("ghost", "/nonexistent/spoac").arg("ltm").spawn().unwrap_err();
    let text = error.to_string();
    assert!(matches!(error, ChildError::Spawn { .. }) && text.contains("/nonexistent/spoac ltm"), "{text}");
}

#[test]
fn long_lines_are_cut_and_the_queue_is_bounded() {
    let mut reader = io::Cursor::new(b"abcdef\nxy".to_vec());
    let mut line = Vec::new();
    assert!(read_bounded_line(&mut reader, &mut line, 3).unwrap());
    assert_eq!(line, b"abc");
    assert!(read_bounded_line(&mut reader, &mut line, 3).unwrap());
    assert_eq!(line, b"xy");
    assert!(!read_bounded_line(&mut reader, &mut line, 3).unwrap());

    let lines = Lines::default();
    let many: String = (0..LINE_CAPACITY + 5).map(|i| format!("{i}\n")).collect();
    lines.fill_from(io::Cursor::new(many.into_bytes()));
    let queue = lines.queue.lock().unwrap();
    assert_eq!((queue.lines.len(), queue.dropped, queue.closed), (LINE_CAPACITY, 5, true));
    assert_eq!(queue.lines.front().map(String::as_str), Some("5"));
}
