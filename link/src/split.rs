//! A group split over the two hosts of [`crate::netns`], as a user runs it:
//! `spoac up` of a shipped launch file on each host, the group renamed and the
//! robot's address put in ([`launch_file`]). Used by `spoac bench link --goals`
//! and the two-host tests.

use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};
use std::process::{Child, Output, Stdio};
use std::sync::mpsc::{Receiver, RecvTimeoutError, channel};
use std::time::{Duration, Instant};

use crate::netns::{self, Host, Hosts};

/// The robot's address the shipped `offboard.toml` connects to, replaced by
/// [`netns::ROBOT_ADDRESS`].
pub const SHIPPED_ROBOT_ADDRESS: &str = "192.168.1.20";
/// The group every shipped launch file names, replaced by the caller's.
pub const SHIPPED_GROUP: &str = "armar";

/// The shipped launch file `name` from `shipped` (the repository's `launch/`)
/// for group `group`, with the robot at [`netns::ROBOT_ADDRESS`] and `extra`
/// (more `[[process]]` tables) appended, written into `dir`.
pub fn launch_file(shipped: &Path, dir: &Path, name: &str, group: &str, extra: &str) -> Result<PathBuf, String> {
    let path = shipped.join(name);
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut renamed = None;
    for old in [SHIPPED_GROUP, "default"] {
        let named = format!("name = \"{old}\"");
        if text.contains(&named) {
            renamed = Some(text.replacen(&named, &format!("name = \"{group}\""), 1));
            break;
        }
    }
    let mut text =
        renamed.ok_or_else(|| format!("{}: names no group {SHIPPED_GROUP:?} or \"default\"", path.display()))?;
    if text.contains(SHIPPED_ROBOT_ADDRESS) {
        text = text.replace(SHIPPED_ROBOT_ADDRESS, netns::ROBOT_ADDRESS);
    }
    text.push_str(extra);
    let written = dir.join(name);
    std::fs::write(&written, text).map_err(|e| format!("{}: {e}", written.display()))?;
    Ok(written)
}

/// Every line `child` writes on the outputs it was given pipes for, as they come.
pub fn lines(child: &mut Child) -> Receiver<String> {
    let (sender, lines) = channel();
    let stdout = child.stdout.take().map(|p| Box::new(p) as Box<dyn Read + Send>);
    let stderr = child.stderr.take().map(|p| Box::new(p) as Box<dyn Read + Send>);
    for pipe in [stdout, stderr].into_iter().flatten() {
        let sender = sender.clone();
        std::thread::spawn(move || {
            for line in BufReader::new(pipe).lines().map_while(Result::ok) {
                if sender.send(line).is_err() {
                    break;
                }
            }
        });
    }
    lines
}

/// One host's supervisor (`spoac up FILE`, in the foreground) and its output
/// lines. The supervisor goes with the hosts (or [`Hosts::crash`]).
#[derive(Debug)]
pub struct HostGroup {
    _supervisor: Child,
    lines: Receiver<String>,
    seen: Vec<String>,
    /// Which host it runs on.
    pub host: Host,
    /// Its `SPOAC_RUN_DIR`.
    pub run_dir: PathBuf,
}

impl HostGroup {
    /// `spoac up launch` on `host`, once it says the group is up (within `guard`).
    pub fn up(
        hosts: &Hosts,
        host: Host,
        spoac: &Path,
        launch: &Path,
        run_dir: &Path,
        guard: Duration,
    ) -> Result<HostGroup, String> {
        let mut child = hosts
            .command(host, spoac)
            .arg("up")
            .arg(launch)
            .env("SPOAC_RUN_DIR", run_dir)
            .env_remove("SPOAC_LIBRARY")
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| format!("spawn `nsenter … spoac up`: {e}"))?;
        let lines = lines(&mut child);
        let mut group = HostGroup { _supervisor: child, lines, seen: Vec::new(), host, run_dir: run_dir.to_owned() };
        group.wait_for("ready: `spoac goal", guard)?;
        Ok(group)
    }

    /// Waits until the supervisor prints a line with `needle`.
    pub fn wait_for(&mut self, needle: &str, guard: Duration) -> Result<(), String> {
        let deadline = Instant::now() + guard;
        while Instant::now() < deadline {
            match self.lines.recv_timeout(Duration::from_millis(200)) {
                Ok(line) => {
                    let found = line.contains(needle);
                    self.seen.push(line);
                    if found {
                        return Ok(());
                    }
                }
                Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => break,
            }
        }
        Err(format!(
            "{:?}: no line with {needle:?} within {guard:?}; its supervisor said:\n{}",
            self.host,
            self.seen.join("\n")
        ))
    }

    /// `spoac ARGS` on this group's host, with its run directory.
    pub fn spoac(&self, hosts: &Hosts, spoac: &Path, args: &[&str]) -> Result<Output, String> {
        let mut command = hosts.command(self.host, spoac);
        command.args(args).env("SPOAC_RUN_DIR", &self.run_dir);
        command.output().map_err(|e| format!("{command:?}: {e}"))
    }

    /// `spoac down --group group`.
    pub fn down(&self, hosts: &Hosts, spoac: &Path, group: &str) -> Result<(), String> {
        let output = self.spoac(hosts, spoac, &["down", "--group", group])?;
        if output.status.success() { Ok(()) } else { Err(format!("spoac down on {:?}: {}", self.host, text(&output))) }
    }
}

/// A child's stdout and stderr, as text.
pub fn text(output: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&output.stdout), String::from_utf8_lossy(&output.stderr))
}
