//! `spoac down [--group G]`: stops a group that `spoac up` supervises (detached or
//! in another terminal): SIGTERM to its supervisor, which stops the processes in
//! reverse launch order (stop request, SIGTERM, SIGKILL) and cleans up. Then checks
//! on its own that nothing of the group is left in `/dev/shm` or `/tmp/iceoryx2`.
//!
//! Exit 0 when the group is down and clean, 1 when something of it remains, 2 when
//! the supervisor did not stop in time.

use std::process::ExitCode;
use std::time::{Duration, Instant};

use anyhow::Context as _;
use spoac_ipc_schema::{Role, Transport};

use super::up::LAST_STOP_FILE;
use spoac_group::{RunDir, group_resources};

/// Arguments of `spoac down`.
#[derive(Debug, clap::Args)]
pub struct DownArgs {
    #[command(flatten)]
    group: super::GroupArg,
    /// How long to wait for the supervisor to stop every process.
    #[arg(long, default_value_t = 60.0)]
    timeout_s: f64,
}

/// Runs `spoac down`.
pub fn run(args: DownArgs) -> anyhow::Result<ExitCode> {
    let group = args.group.group;
    spoac_ipc_schema::validate_group(&group)?;
    let run_dir = RunDir::for_group(&group);
    if run_dir.supervisor_alive() {
        let state =
            run_dir.read_state().with_context(|| format!("read {}", run_dir.state_path().display()))?.with_context(
                || format!("group {group} has a supervisor but no state file in {}", run_dir.root.display()),
            )?;
        let pid = state.supervisor_pid;
        println!("stopping group {group} (supervisor pid {pid}) …");
        // SAFETY: kill(2) with a pid read from the state file of a supervisor that
        // holds the group's lock right now, so it is that supervisor.
        if unsafe { libc::kill(pid as libc::pid_t, libc::SIGTERM) } != 0 {
            anyhow::bail!("cannot signal the supervisor (pid {pid}): {}", std::io::Error::last_os_error());
        }
        let deadline = Instant::now() + Duration::from_secs_f64(args.timeout_s);
        while run_dir.supervisor_alive() {
            if Instant::now() >= deadline {
                eprintln!("spoac down: the supervisor of group {group} did not stop within {} s", args.timeout_s);
                return Ok(ExitCode::from(2));
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        match std::fs::read_to_string(run_dir.root.join(LAST_STOP_FILE))
            .ok()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        {
            Some(report) => {
                for p in report["processes"].as_array().into_iter().flatten() {
                    println!(
                        "  {:<12} {}{}",
                        p["name"].as_str().unwrap_or("?"),
                        p["method"].as_str().unwrap_or("?"),
                        p["exit"].as_str().map(|e| format!(", {e}")).unwrap_or_default()
                    );
                }
            }
            None => println!("  (the supervisor left no stop report in {})", run_dir.root.display()),
        }
    } else {
        println!("group {group} is not up (no supervisor holds {})", run_dir.lock_path().display());
    }
    // Our own check, also after a supervisor that died without cleaning up.
    let mut stale = group_resources(&group);
    if !stale.is_empty() {
        if let Ok(transport) = Transport::open(&group, Role::Cli) {
            let cleaned = transport.cleanup_dead_nodes().cleaned + transport.cleanup_report().cleaned;
            drop(transport);
            println!("removed the resources of {cleaned} dead node(s) of the group");
        }
        stale = group_resources(&group);
    }
    if stale.is_empty() {
        println!("group {group} is down; nothing of it is left in /dev/shm or /tmp/iceoryx2");
        Ok(ExitCode::SUCCESS)
    } else {
        println!("group {group}: {} iceoryx2 resource(s) remain (a process of the group may still run):", stale.len());
        for resource in &stale {
            println!("  {} ({})", resource.path.display(), resource.kind);
        }
        Ok(ExitCode::from(1))
    }
}
