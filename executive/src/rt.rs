//! Real-time helpers for the loop thread: the monotonic clock, sleeping until an
//! absolute deadline (a relative sleep drifts), SCHED_FIFO and locked memory.

pub use spoac_ipc_schema::monotonic_ns;

/// Sleeps until `deadline_ns` of `CLOCK_MONOTONIC` (absolute), resuming after
/// signals. Returns at once when the deadline has passed.
pub fn sleep_until_ns(deadline_ns: u64) {
    let ts = libc::timespec {
        tv_sec: (deadline_ns / 1_000_000_000) as libc::time_t,
        tv_nsec: (deadline_ns % 1_000_000_000) as libc::c_long,
    };
    loop {
        // SAFETY: valid timespec; a null remainder is allowed with TIMER_ABSTIME.
        let rc =
            unsafe { libc::clock_nanosleep(libc::CLOCK_MONOTONIC, libc::TIMER_ABSTIME, &ts, core::ptr::null_mut()) };
        if rc != libc::EINTR {
            return;
        }
    }
}

/// What the process got of real-time support.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RealtimeSetup {
    /// SCHED_FIFO on the calling thread: `Ok` or the errno.
    pub fifo: Result<i32, i32>,
    /// mlockall(MCL_CURRENT | MCL_FUTURE): `Ok` or the errno.
    pub memory_locked: Result<(), i32>,
}

impl RealtimeSetup {
    /// One line for the log: what was granted and what was not, and why.
    pub fn describe(&self) -> String {
        let fifo = match self.fifo {
            Ok(priority) => format!("SCHED_FIFO priority {priority}"),
            Err(errno) => format!("no SCHED_FIFO ({}): running under the default scheduler", errno_name(errno)),
        };
        let lock = match self.memory_locked {
            Ok(()) => "memory locked".to_owned(),
            Err(errno) => format!("memory not locked ({})", errno_name(errno)),
        };
        format!("{fifo}; {lock}")
    }
}

fn errno_name(errno: i32) -> String {
    match errno {
        libc::EPERM => "EPERM: not permitted; needs CAP_SYS_NICE / CAP_IPC_LOCK or rlimits".to_owned(),
        libc::ENOMEM => "ENOMEM: RLIMIT_MEMLOCK too small".to_owned(),
        libc::EINVAL => "EINVAL".to_owned(),
        other => format!("errno {other}"),
    }
}

/// CPU time the calling thread has used (ns). Cold path: read once at the end
/// of a run.
pub fn thread_cpu_ns() -> u64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: `ts` is a valid out-pointer; CLOCK_THREAD_CPUTIME_ID exists on Linux.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// Asks for SCHED_FIFO at `priority` for the calling thread and locks all memory.
pub fn try_realtime(priority: i32) -> RealtimeSetup {
    let param = libc::sched_param { sched_priority: priority };
    // SAFETY: valid thread handle (self) and parameter.
    let rc = unsafe { libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_FIFO, &param) };
    let fifo = if rc == 0 { Ok(priority) } else { Err(rc) };
    // SAFETY: plain syscall.
    let rc = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) };
    let memory_locked = if rc == 0 { Ok(()) } else { Err(std::io::Error::last_os_error().raw_os_error().unwrap_or(0)) };
    RealtimeSetup { fifo, memory_locked }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn absolute_sleep_returns_at_or_after_the_deadline() {
        let deadline = monotonic_ns() + 2_000_000;
        sleep_until_ns(deadline);
        assert!(monotonic_ns() >= deadline);
        // A deadline in the past returns at once (no negative sleep, no panic).
        sleep_until_ns(deadline - 1_000_000);
    }
}
