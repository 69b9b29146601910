//! A link whose other host is not there: it is ready at once (a supervisor
//! starting the group never waits on it), keeps trying, and says on
//! `link/status` that the other host is not connected. No namespaces needed:
//! nothing listens on the port it connects to.

mod common;

use std::process::{Command, Stdio};
use std::sync::mpsc::RecvTimeoutError;
use std::time::{Duration, Instant};

use serde_json::Value as Json;

/// How long anything here may take before the test fails.
const GUARD: Duration = Duration::from_secs(60);

#[test]
fn an_unreachable_peer_is_reported_without_blocking_the_group() {
    let (link, spoac) = common::binaries();
    let group = format!("unreach{}", std::process::id());
    // Port 9 (discard) on this host's loopback: nothing listens there.
    let mut child = Command::new(&link)
        .args(["--group", &group, "--connect", "tcp/127.0.0.1:9"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn spoac-link");
    let lines = spoac_link::split::lines(&mut child);
    let deadline = Instant::now() + GUARD;
    let mut said = Vec::new();
    loop {
        match lines.recv_timeout(Duration::from_millis(200)) {
            Ok(line) => {
                let ready = line.starts_with("link ready");
                said.push(line);
                if ready {
                    break;
                }
            }
            Err(RecvTimeoutError::Timeout) if Instant::now() < deadline => {}
            Err(_) => panic!("the link was not ready with its peer away:\n{}", said.join("\n")),
        }
    }

    let status = loop {
        let output = Command::new(&spoac)
            .args(["status", "--group", &group, "--format", "json", "--timeout-s", "0.2"])
            .output()
            .expect("spoac status");
        let status: Json = serde_json::from_slice(&output.stdout).unwrap_or(Json::Null);
        if !status["link"].is_null() {
            break status;
        }
        assert!(Instant::now() < deadline, "no link/status:\n{}", String::from_utf8_lossy(&output.stdout));
        std::thread::sleep(Duration::from_millis(300));
    };
    assert_eq!(status["link"]["peers"], 0, "{status:#}");
    assert!(child.try_wait().unwrap().is_none(), "the link keeps trying: {}", said.join("\n"));
    let text = Command::new(&spoac).args(["status", "--group", &group, "--timeout-s", "0.2"]).output().unwrap();
    let text = String::from_utf8_lossy(&text.stdout);
    assert!(text.contains("link: the other host is NOT connected"), "{text}");
    // Stopped as a supervisor stops it, so that it cleans up its services.
    let _ = Command::new("kill").args(["-INT", &child.id().to_string()]).status();
    let stop_by = Instant::now() + Duration::from_secs(10);
    while child.try_wait().unwrap().is_none() && Instant::now() < stop_by {
        std::thread::sleep(Duration::from_millis(50));
    }
    let _ = child.kill();
    let _ = child.wait();
}
