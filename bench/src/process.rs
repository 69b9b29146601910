//! Child processes of a benchmark: started with [`spoac_group::Launch`] (pinned
//! to a CPU, stdin a pipe, the end of stderr kept for error messages), waited for
//! until they print their ready line, paced through their stdin, and stopped on
//! drop so that a failed run never leaves a peer behind.

use std::path::Path;
use std::time::Duration;

use spoac_group::{ChildProcess, Launch, ReadyWhen, Stderr};
use spoac_ipc_schema::Role;

use crate::BenchError;
use crate::machine::pin_child;

/// How long a child may take to print its ready line.
pub const READY_TIMEOUT: Duration = spoac_group::DEFAULT_READY_TIMEOUT;
/// The byte that lets a paced sender send its next message.
pub const GO: u8 = b'n';
/// The byte that tells a paced sender to stop.
pub const QUIT: u8 = b'q';

/// `exe args…` called `name`, pinned to `cpu` when given, stdin a pipe, stderr kept.
pub fn launch<S: AsRef<std::ffi::OsStr>>(name: &str, exe: &Path, args: &[S], cpu: Option<usize>) -> Launch {
    let mut launch =
        Launch::new(name, exe).args(args.iter().map(|a| a.as_ref().to_owned())).piped_stdin().stderr(Stderr::Keep);
    if let Some(cpu) = cpu {
        launch = launch.configure(move |command| pin_child(command, cpu));
    }
    launch
}

/// Spawns [`launch`]`(name, exe, args, cpu)`.
pub fn spawn<S: AsRef<std::ffi::OsStr>>(
    name: &str,
    exe: &Path,
    args: &[S],
    cpu: Option<usize>,
) -> Result<ChildProcess, BenchError> {
    Ok(launch(name, exe, args, cpu).spawn()?)
}

/// `exe <role> --group <group> extra…` (pinned to `cpu` when given), once it
/// printed its ready line.
pub fn spawn_role(
    exe: &Path,
    role: Role,
    group: &str,
    extra: &[&str],
    cpu: Option<usize>,
) -> Result<ChildProcess, BenchError> {
    let name = format!("spoac {role}");
    let args: Vec<&str> = [role.as_str(), "--group", group].into_iter().chain(extra.iter().copied()).collect();
    let mut child = spawn(&name, exe, &args, cpu)?;
    child.wait_ready(&ReadyWhen::role(role.as_str()), READY_TIMEOUT)?;
    Ok(child)
}

/// Lets a paced sender send its next message.
pub fn go(child: &mut ChildProcess) -> Result<(), BenchError> {
    if child.send(&[GO]).is_err() {
        return Err(child.failure("cannot be paced (stdin closed)").into());
    }
    Ok(())
}

/// Tells a paced sender to stop and waits up to `timeout` for it to exit cleanly.
pub fn finish(mut child: ChildProcess, timeout: Duration) -> Result<(), BenchError> {
    let _ = child.send(&[QUIT]);
    child.close_stdin();
    match child.wait_exit(timeout) {
        Ok(exit) if exit.success() => Ok(()),
        Ok(_) => Err(child.failure("failed").into()),
        Err(_) => Err(child.failure(format!("did not exit within {timeout:?}")).into()),
    }
}
