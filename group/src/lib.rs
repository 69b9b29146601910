//! Process groups: launch files, the supervisor, and what a group leaves on the host.
//!
//! A group is the set of role processes (`spoac ltm|sim|executive|planner --group G`)
//! that share the service prefix `spoac/G/`. This module starts, watches and stops
//! them; `spoac up/down/status/logs` and `spoac soak` are built on it.
//!
//! * [`LaunchSpec`] — a launch file ([`launch`] documents the keys), parsed and
//!   checked whole: every problem comes back at once as [`LaunchErrors`], each
//!   naming `file:line:col`, the key and what was expected, and nothing is started
//!   from a file that has one. [`LaunchSpec::shipped_default`] is
//!   `launch/default.toml`.
//! * [`Supervisor::start`] takes the group's [`RunDir`] lock, spawns the processes
//!   in launch order (each once the previous printed its `ready` line), sends each
//!   child's stdout and stderr to `logs/<name>.log`, and from a background thread
//!   restarts exits by [`RestartPolicy`] (`never` / `on-failure` / `always`, at most
//!   `max_restarts` within `restart_window_s`, backoff doubling from `backoff_s` to
//!   `backoff_max_s`). It rewrites `state.json` on every change, which is what
//!   `spoac status` and `spoac down` read from other processes.
//! * [`Supervisor::status`] / [`Supervisor::process`] give each child's pid,
//!   [`ProcessState`], restarts and last exit; [`Supervisor::wait_until`] blocks
//!   until a predicate over the view holds (a test or soak run waits for "planner
//!   restarted and running" this way).
//! * [`Supervisor::inject`] kills (SIGKILL), pauses (SIGSTOP), resumes (SIGCONT) or
//!   signals a named child: fault injection for recovery tests and soak runs. A
//!   kill counts as a failure, so the restart policy applies.
//! * [`Supervisor::stop`] (also on drop) stops in reverse launch order: the stop
//!   request (SIGINT, which every role handles like Ctrl-C), SIGTERM after
//!   `stop_grace_s`, SIGKILL after `term_grace_s`; then runs iceoryx2's dead-node
//!   cleanup and reports in [`StopReport::stale`] whatever of the group is still in
//!   `/dev/shm` or `/tmp/iceoryx2` ([`group_resources`]).
//!
//! * [`Launch`] / [`ChildProcess`] — the one way every launcher starts a child
//!   and waits for its ready line ([`ReadyWhen`]): `spoac run`, the benchmarks'
//!   peers and servers; the supervisor builds its children's commands with it.
//!   A child that does not get ready is a [`ChildError`] naming it and what it
//!   waited for.
//!
//! Children run in their own process group (a terminal's Ctrl-C reaches only the
//! supervisor, which stops them in order) and get SIGTERM if the supervisor dies
//! (`PR_SET_PDEATHSIG`), so a crashed supervisor leaves no orphans.
//!
//! ```no_run
//! use std::time::Duration;
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! use spoac_group::{Fault, LaunchSpec, ProcessState, Supervisor, SupervisorOptions};
//!
//! let spec = LaunchSpec::shipped_default().with_group("soak-1")?;
//! let supervisor = Supervisor::start(spec, SupervisorOptions::for_group("soak-1")?)?;
//! supervisor.inject("planner", Fault::Kill)?;
//! supervisor
//!     .wait_until(Duration::from_secs(30), |s| {
//!         let planner = s.process("planner").unwrap();
//!         planner.restarts == 1 && planner.state == ProcessState::Running
//!     })
//!     .map_err(|last| format!("planner not restarted: {last:?}"))?;
//! let report = supervisor.stop();
//! assert!(report.stale.is_empty());
//! # Ok(()) }
//! ```

#![warn(missing_docs)]

pub mod child;
pub mod launch;
pub mod rundir;
pub mod shm;
pub mod supervisor;

pub use child::{
    ChildError, ChildProcess, DEFAULT_READY_TIMEOUT, ExitInfo, Launch, ReadyWhen, Stderr, StopMethod, StopStep,
    Stopped, stop_escalating,
};
pub use launch::{
    GroupRole, LaunchError, LaunchErrors, LaunchSpec, ProcessSpec, RestartPolicy, RestartSpec, SourcePos,
};
pub use rundir::{RunDir, RunLock};
pub use shm::{IpcResource, group_resources};
pub use supervisor::{
    EventKind, Fault, GroupPhase, GroupStatus, ProcessState, ProcessStatus, StopReport, StoppedProcess, Supervisor,
    SupervisorError, SupervisorEvent, SupervisorOptions, log_tail, unix_ms,
};
