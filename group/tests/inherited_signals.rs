//! A supervisor started with SIGINT ignored (a background job of a shell without
//! job control: `nohup spoac up &` in a script) still stops its children with
//! the stop request. An ignored signal stays ignored across fork and exec, so
//! without the reset in `Launch::command` the child would sit out SIGINT and be
//! terminated instead.
//!
//! Its own test binary: it changes the disposition of SIGINT for the whole
//! process.

use std::time::Duration;

use spoac_group::child::{ExitInfo, Launch, StopMethod};

#[test]
fn a_child_stops_on_the_request_even_when_the_supervisor_ignores_sigint() {
    // SAFETY: setting a signal's disposition; this binary has no other test.
    let previous = unsafe { libc::signal(libc::SIGINT, libc::SIG_IGN) };
    assert_ne!(previous, libc::SIG_ERR);
    let mut child = Launch::new("sleeper", "/bin/sh").args(["-c", "echo up; exec sleep 30"]).spawn().unwrap();
    assert_eq!(child.next_line(Duration::from_secs(10)).as_deref(), Some("up"));
    let stopped = child.stop(Duration::from_secs(5));
    assert_eq!(stopped.method, StopMethod::Request, "the child ignored the stop request: {stopped:?}");
    assert_eq!(stopped.exit, Some(ExitInfo::Signal(libc::SIGINT)));
}
