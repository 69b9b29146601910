//! What the end-to-end tests share: `spoac run --format json` and reading its
//! summary.

#![allow(dead_code)] // each test binary uses its part

use std::process::Command;

use serde_json::Value;

/// Runs `spoac run --format json --timeout-s 420 args…`; its summary and exit code.
pub fn spoac_run(args: &[&str]) -> (Value, i32) {
    let output = Command::new(env!("CARGO_BIN_EXE_spoac"))
        .args(["run", "--format", "json", "--timeout-s", "420"])
        .args(args)
        .output()
        .expect("run spoac");
    let stdout = String::from_utf8_lossy(&output.stdout);
    let line = stdout.lines().rev().find(|l| l.starts_with('{')).unwrap_or_else(|| {
        panic!("no JSON summary; stdout:\n{stdout}\nstderr:\n{}", String::from_utf8_lossy(&output.stderr))
    });
    (serde_json::from_str(line).expect("summary is JSON"), output.status.code().unwrap_or(-1))
}

/// The surface the sim's ground truth puts `object` on (`none` if none).
pub fn object_surface<'a>(summary: &'a Value, object: &str) -> &'a str {
    summary["world"]["objects"]
        .as_array()
        .and_then(|objects| objects.iter().find(|o| o["id"] == object))
        .and_then(|o| o["surface"].as_str())
        .unwrap_or("none")
}

/// The OACs the run executed, without their instance ids.
pub fn executed(summary: &Value) -> Vec<String> {
    summary["actions_executed"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| a["action"].as_str().unwrap().split('#').next().unwrap().to_owned())
        .collect()
}

/// The goal held in the world, exit 0, and the loop allocated nothing.
pub fn assert_achieved(summary: &Value, code: i32) {
    assert_eq!(summary["goal_achieved"], true, "failure: {}\n{summary:#}", summary["failure"]);
    assert_eq!(code, 0);
    assert_eq!(summary["loop"]["loop_allocations"], 0, "the executive's loop allocated: {:#}", summary["loop"]);
    assert_eq!(summary["loop"]["loop_frees"], 0, "the executive's loop freed: {:#}", summary["loop"]);
    let world = &summary["world_check"];
    assert_eq!(world["problems"], serde_json::json!([]), "{world:#}");
    assert_eq!(world["unchecked"], serde_json::json!([]), "every goal conjunct is judged in the world: {world:#}");
    assert!(!world["held"].as_array().unwrap().is_empty(), "{world:#}");
}
