//! The one process-wide stop flag of every role: SIGINT and SIGTERM set it (the
//! launcher stops a group with SIGINT, then SIGTERM; a user presses Ctrl-C), and
//! SIGUSR1 asks a role for a report (the sim prints its ground truth).
//!
//! The handlers only store to atomics (async-signal-safe) and are installed
//! without `SA_RESTART`, so a sleeping wait returns at once. In-process callers
//! (tests, benchmarks) serve a role with a stop flag of their own instead.
//!
//! ```
//! use spoac_ipc_schema::shutdown;
//!
//! shutdown::install()?;
//! assert!(!shutdown::requested());
//! # Ok::<(), std::io::Error>(())
//! ```

use core::sync::atomic::{AtomicBool, Ordering};

static STOP: AtomicBool = AtomicBool::new(false);
static REPORT: AtomicBool = AtomicBool::new(false);

extern "C" fn on_signal(signal: libc::c_int) {
    if signal == libc::SIGUSR1 {
        REPORT.store(true, Ordering::SeqCst);
    } else {
        STOP.store(true, Ordering::SeqCst);
    }
}

/// Installs the SIGINT, SIGTERM (stop) and SIGUSR1 (report) handlers. Idempotent.
pub fn install() -> std::io::Result<()> {
    for signal in [libc::SIGINT, libc::SIGTERM, libc::SIGUSR1] {
        // SAFETY: a zeroed sigaction is "no flags, empty mask"; the handler only
        // stores to atomics, which is async-signal-safe.
        let result = unsafe {
            let mut action: libc::sigaction = core::mem::zeroed();
            action.sa_sigaction = on_signal as extern "C" fn(libc::c_int) as libc::sighandler_t;
            libc::sigemptyset(&mut action.sa_mask);
            libc::sigaction(signal, &action, core::ptr::null_mut())
        };
        if result != 0 {
            return Err(std::io::Error::last_os_error());
        }
    }
    Ok(())
}

/// Whether a stop was asked for (SIGINT or SIGTERM).
pub fn requested() -> bool {
    STOP.load(Ordering::SeqCst)
}

/// The stop flag itself, for loops that take a `&AtomicBool`.
pub fn flag() -> &'static AtomicBool {
    &STOP
}

/// Whether a report was asked for (SIGUSR1) since the last call; clears the request.
pub fn take_report_request() -> bool {
    REPORT.swap(false, Ordering::SeqCst)
}
