//! Shared by the `group_*` tests: run `spoac` commands with a private run
//! directory, read the supervisor's state, and find a group's iceoryx2 resources on
//! the host independently of the code under test.

#![allow(dead_code)]

use std::collections::HashSet;
use std::io::Read as _;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value as Json;

/// A unique group name for this test process.
pub fn unique_group(tag: &str) -> String {
    format!("t-{tag}-{}", std::process::id())
}

/// Where the tests' supervisors keep their run directories.
pub fn run_base() -> PathBuf {
    std::env::temp_dir().join(format!("spoac-tests-{}", std::process::id()))
}

/// `spoac ARGS` with the tests' run directory.
pub fn spoac(args: &[&str]) -> Command {
    let mut command = Command::new(env!("CARGO_BIN_EXE_spoac"));
    command.args(args).env("SPOAC_RUN_DIR", run_base()).env_remove("SPOAC_GROUP").stdin(Stdio::null());
    command
}

/// What a finished command printed.
pub struct Finished {
    pub status: ExitStatus,
    pub stdout: String,
    pub stderr: String,
}

/// Runs `spoac ARGS` to completion; fails the test if it takes longer than `timeout`.
pub fn run(args: &[&str], timeout: Duration) -> Finished {
    let mut child = spoac(args).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().expect("spawn spoac");
    let status = wait_or_kill(&mut child, timeout, &format!("spoac {}", args.join(" ")));
    let mut stdout = String::new();
    let mut stderr = String::new();
    child.stdout.take().unwrap().read_to_string(&mut stdout).unwrap();
    child.stderr.take().unwrap().read_to_string(&mut stderr).unwrap();
    Finished { status, stdout, stderr }
}

/// Waits for `child`; kills it and panics after `timeout`.
pub fn wait_or_kill(child: &mut Child, timeout: Duration, what: &str) -> ExitStatus {
    let deadline = Instant::now() + timeout;
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            return status;
        }
        if Instant::now() >= deadline {
            let _ = child.kill();
            let _ = child.wait();
            panic!("{what} did not finish within {timeout:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// `spoac status --group G --format json`.
pub fn status_json(group: &str) -> Json {
    let out = run(&["status", "--group", group, "--format", "json"], Duration::from_secs(30));
    serde_json::from_str(out.stdout.trim()).unwrap_or_else(|e| panic!("status JSON: {e}\n{}", out.stdout))
}

/// The supervisor's view of one process in a status JSON.
pub fn process<'a>(status: &'a Json, name: &str) -> &'a Json {
    status["processes"]
        .as_array()
        .and_then(|ps| ps.iter().find(|p| p["name"] == name))
        .unwrap_or_else(|| panic!("no process {name} in {status:#}"))
}

/// Polls `spoac status` until `done` holds; panics with the last status after `timeout`.
pub fn wait_status(group: &str, timeout: Duration, what: &str, mut done: impl FnMut(&Json) -> bool) -> Json {
    let deadline = Instant::now() + timeout;
    loop {
        let status = status_json(group);
        if done(&status) {
            return status;
        }
        if Instant::now() >= deadline {
            panic!("{what}: not within {timeout:?}; last status:\n{status:#}");
        }
        std::thread::sleep(Duration::from_millis(250));
    }
}

/// Whether a pid is a living (not zombie) process.
pub fn alive(pid: u32) -> bool {
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        Ok(stat) => !stat.rsplit(')').next().unwrap_or("").trim_start().starts_with('Z'),
        Err(_) => false,
    }
}

/// Processes on the host whose command line names `--group G`.
pub fn processes_of_group(group: &str) -> Vec<u32> {
    let mut pids = Vec::new();
    for entry in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(pid) = entry.file_name().to_string_lossy().parse::<u32>() else { continue };
        let Ok(cmdline) = std::fs::read(entry.path().join("cmdline")) else { continue };
        let args: Vec<&[u8]> = cmdline.split(|b| *b == 0).collect();
        if args.windows(2).any(|w| w[0] == b"--group" && w[1] == group.as_bytes()) && alive(pid) {
            pids.push(pid);
        }
    }
    pids
}

/// Every iceoryx2 file of `group` on the host: static service configs naming
/// `spoac/<group>/…`, node directories whose details name it, and the shared memory
/// and event sockets named by those services' ids and those nodes' port ids.
/// (Written from iceoryx2 0.10's layout, independently of `spoac`'s own scan.)
pub fn ipc_files_of_group(group: &str) -> Vec<PathBuf> {
    let prefix = format!("spoac/{group}/");
    let root = Path::new("/tmp/iceoryx2");
    let mut files = Vec::new();
    let mut ids: HashSet<String> = HashSet::new();
    for path in list(&root.join("services")) {
        let text = std::fs::read_to_string(&path).unwrap_or_default();
        if !text.contains(&format!("service_name = \"{prefix}")) {
            continue;
        }
        let number = |key: &str| {
            text.lines()
                .find_map(|l| l.trim().strip_prefix(key).and_then(|r| r.trim().strip_prefix('=')))
                .and_then(|v| v.trim().parse::<u64>().ok())
        };
        if let (Some(high), Some(low)) = (number("unique_value"), number("payload_value")) {
            ids.insert(((u128::from(high) << 64) | u128::from(low)).to_string());
        }
        files.push(path);
    }
    for dir in list(&root.join("nodes")) {
        let details = std::fs::read_to_string(dir.join("iox2_node.details")).unwrap_or_default();
        if !details.contains(&format!("name = \"{prefix}")) {
            continue;
        }
        for tag in list(&dir) {
            let name = tag.file_name().unwrap().to_string_lossy().into_owned();
            if let Some(id) = name.strip_prefix("iox2_").and_then(|n| n.strip_suffix(".port_tag")) {
                ids.insert(id.to_owned());
            }
        }
        files.push(dir);
    }
    for dir in [Path::new("/dev/shm"), root] {
        for path in list(dir) {
            let name = path.file_name().unwrap().to_string_lossy().into_owned();
            if name.starts_with("iox2_") && name.split(['_', '.']).any(|token| ids.contains(token)) {
                files.push(path);
            }
        }
    }
    files
}

fn list(dir: &Path) -> Vec<PathBuf> {
    std::fs::read_dir(dir).map(|d| d.flatten().map(|e| e.path()).collect()).unwrap_or_default()
}

/// Stops the group when dropped (a failing test must not leave it running).
pub struct GroupGuard(pub String);

impl Drop for GroupGuard {
    fn drop(&mut self) {
        if std::thread::panicking() {
            for name in ["supervisor.log", "logs/ltm.log", "logs/sim.log", "logs/executive.log", "logs/planner.log"] {
                let path = run_base().join(&self.0).join(name);
                if let Ok(text) = std::fs::read_to_string(&path) {
                    let tail: Vec<&str> = text.lines().rev().take(15).collect();
                    eprintln!("--- {} (last lines) ---", path.display());
                    for line in tail.iter().rev() {
                        eprintln!("{line}");
                    }
                }
            }
        }
        let _ = run(&["down", "--group", &self.0], Duration::from_secs(90));
        // Only succeeds once every test of this process has removed its group's directory.
        let _ = std::fs::remove_dir(run_base());
    }
}
