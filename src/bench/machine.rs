//! The machine a benchmark runs on, and the knobs it turns: CPU pinning, the
//! monotonic clock, and a description (cores, kernel, CPU model, load, whether
//! compilers were running) that goes into every report, because a latency figure
//! without its machine and load means nothing.

use std::process::Command;

use serde::Serialize;

pub use spoac_executive::rt::{monotonic_ns, sleep_until_ns};

/// The CPUs online (not the calling thread's mask, which pinning narrows).
pub fn cpu_count() -> usize {
    // SAFETY: plain libc query.
    let online = unsafe { libc::sysconf(libc::_SC_NPROCESSORS_ONLN) };
    if online > 0 { online as usize } else { std::thread::available_parallelism().map_or(1, |n| n.get()) }
}

/// Pins the calling thread to `cpu`. Returns the errno when the kernel refuses.
pub fn pin_current_thread(cpu: usize) -> Result<(), i32> {
    set_affinity(0, &[cpu])
}

/// Sets the CPU mask of thread/process `pid` (0 = the calling thread).
fn set_affinity(pid: libc::pid_t, cpus: &[usize]) -> Result<(), i32> {
    // SAFETY: `cpu_set_t` is plain data; CPU_ZERO/CPU_SET write inside it.
    let rc = unsafe {
        let mut set: libc::cpu_set_t = core::mem::zeroed();
        libc::CPU_ZERO(&mut set);
        for &cpu in cpus {
            libc::CPU_SET(cpu, &mut set);
        }
        libc::sched_setaffinity(pid, core::mem::size_of::<libc::cpu_set_t>(), &set)
    };
    if rc == 0 { Ok(()) } else { Err(std::io::Error::last_os_error().raw_os_error().unwrap_or(0)) }
}

/// The calling thread's current CPU mask.
fn affinity() -> Vec<usize> {
    // SAFETY: as in `set_affinity`; the kernel fills `set`.
    unsafe {
        let mut set: libc::cpu_set_t = core::mem::zeroed();
        if libc::sched_getaffinity(0, core::mem::size_of::<libc::cpu_set_t>(), &mut set) != 0 {
            return Vec::new();
        }
        (0..libc::CPU_SETSIZE as usize).filter(|&cpu| libc::CPU_ISSET(cpu, &set)).collect()
    }
}

/// Pins the calling thread for the lifetime of the guard, then restores its mask.
#[derive(Debug)]
pub struct PinGuard {
    previous: Vec<usize>,
    /// Whether the pinning was granted.
    pub pinned: bool,
}

impl PinGuard {
    /// Pins the calling thread to `cpu` (when the machine has it).
    pub fn pin(cpu: usize) -> PinGuard {
        let previous = affinity();
        let pinned = cpu < cpu_count() && pin_current_thread(cpu).is_ok();
        PinGuard { previous, pinned }
    }
}

impl Drop for PinGuard {
    fn drop(&mut self) {
        if self.pinned && !self.previous.is_empty() {
            let _ = set_affinity(0, &self.previous);
        }
    }
}

/// Makes a child process start pinned to `cpu` (inherited by its threads).
pub fn pin_child(command: &mut Command, cpu: usize) {
    use std::os::unix::process::CommandExt as _;
    if cpu >= cpu_count() {
        return;
    }
    // SAFETY: the closure only calls sched_setaffinity, which is async-signal-safe.
    unsafe {
        command.pre_exec(move || {
            let _ = set_affinity(0, &[cpu]);
            Ok(())
        });
    }
}

/// Where and under what conditions a benchmark ran.
#[derive(Debug, Clone, Serialize)]
pub struct Machine {
    /// CPUs available (`nproc`).
    pub nproc: usize,
    /// Kernel release (`uname -r`).
    pub kernel: String,
    /// `/proc/version` (shows the preemption model on most kernels).
    pub kernel_version: String,
    /// CPU model from `/proc/cpuinfo`.
    pub cpu_model: String,
    /// The clock source behind CLOCK_MONOTONIC.
    pub clocksource: String,
    /// `/proc/loadavg` when the benchmark started.
    pub loadavg_start: String,
    /// `/proc/loadavg` when it ended (filled by [`Machine::finish`]).
    pub loadavg_end: String,
    /// Compiler processes (rustc, cc1, ld) running when it started.
    pub compilers_start: usize,
    /// Compiler processes running when it ended.
    pub compilers_end: usize,
    /// `release` or `debug` (debug builds time unoptimised SPOAC code).
    pub build: &'static str,
    /// The command line that produced the figures.
    pub command: String,
}

impl Machine {
    /// Describes the machine now.
    pub fn describe() -> Machine {
        let read = |path: &str| std::fs::read_to_string(path).unwrap_or_default().trim().to_owned();
        let cpu_model = read("/proc/cpuinfo")
            .lines()
            .find_map(|l| l.strip_prefix("model name").map(|r| r.trim_start_matches([' ', '\t', ':']).to_owned()))
            .unwrap_or_else(|| "unknown".to_owned());
        Machine {
            nproc: cpu_count(),
            kernel: read("/proc/sys/kernel/osrelease"),
            kernel_version: read("/proc/version"),
            cpu_model,
            clocksource: read("/sys/devices/system/clocksource/clocksource0/current_clocksource"),
            loadavg_start: read("/proc/loadavg"),
            loadavg_end: String::new(),
            compilers_start: compiler_processes(),
            compilers_end: 0,
            build: if cfg!(debug_assertions) { "debug" } else { "release" },
            command: std::env::args().collect::<Vec<_>>().join(" "),
        }
    }

    /// Records the load at the end of the run.
    pub fn finish(&mut self) {
        self.loadavg_end = std::fs::read_to_string("/proc/loadavg").unwrap_or_default().trim().to_owned();
        self.compilers_end = compiler_processes();
    }

    /// Markdown lines for a report.
    pub fn markdown(&self) -> String {
        let mut out = String::new();
        out.push_str(&format!("* command: `{}`\n", self.command));
        out.push_str(&format!("* build: {}\n", self.build));
        out.push_str(&format!("* `nproc`: {}; CPU: {}\n", self.nproc, self.cpu_model));
        out.push_str(&format!("* kernel: {} (`{}`)\n", self.kernel, self.kernel_version));
        out.push_str(&format!("* clock source: {}\n", self.clocksource));
        out.push_str(&format!("* load average at start: {}; at end: {}\n", self.loadavg_start, self.loadavg_end));
        out.push_str(&format!(
            "* compiler processes running (rustc, cc1, ld): {} at start, {} at end{}\n",
            self.compilers_start,
            self.compilers_end,
            if self.compilers_start + self.compilers_end > 0 {
                " — others were compiling: tails are inflated"
            } else {
                ""
            }
        ));
        out
    }
}

/// Counts running compiler processes (by `/proc/<pid>/comm`).
pub fn compiler_processes() -> usize {
    let Ok(entries) = std::fs::read_dir("/proc") else { return 0 };
    entries
        .filter_map(Result::ok)
        .filter(|e| e.file_name().to_str().is_some_and(|n| n.bytes().all(|b| b.is_ascii_digit())))
        .filter_map(|e| std::fs::read_to_string(e.path().join("comm")).ok())
        .filter(|comm| matches!(comm.trim(), "rustc" | "cc1" | "cc1plus" | "ld" | "ld.lld" | "clang"))
        .count()
}

/// The cost of reading the clock twice back to back: the floor of every
/// timestamp-based figure here.
pub fn clock_overhead(samples: usize) -> crate::bench::stats::Latency {
    let mut latency = crate::bench::stats::Latency::new();
    for _ in 0..samples {
        let a = monotonic_ns();
        let b = monotonic_ns();
        latency.record_interval(a, b);
    }
    latency
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pin_guard_restores_the_previous_mask() {
        let before = affinity();
        {
            let guard = PinGuard::pin(0);
            assert!(guard.pinned, "pinning to CPU 0 was refused");
            assert_eq!(affinity(), vec![0]);
            // Regression: the CPU count came from the (now narrowed) thread mask, so
            // peers spawned while pinned were never pinned to the other CPU.
            assert!(cpu_count() >= before.len(), "{} CPUs seen while pinned", cpu_count());
        }
        assert_eq!(affinity(), before);
    }

    #[test]
    fn a_child_spawned_while_pinned_runs_on_the_cpu_asked_for() {
        let last = cpu_count() - 1;
        let _guard = PinGuard::pin(0);
        let mut command = Command::new("sh");
        command.args(["-c", "grep Cpus_allowed_list /proc/self/status"]);
        pin_child(&mut command, last);
        let output = command.output().unwrap();
        let text = String::from_utf8_lossy(&output.stdout);
        assert_eq!(text.split_whitespace().last(), Some(last.to_string().as_str()), "{text}");
    }

    #[test]
    fn machine_description_names_cores_and_kernel() {
        let mut machine = Machine::describe();
        machine.finish();
        assert!(machine.nproc >= 1);
        assert!(!machine.kernel.is_empty());
        assert!(machine.markdown().contains("nproc"));
    }
}
