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

/// SCHED_FIFO for the calling thread while the guard lives (the kernel's RT
/// throttling still leaves other tasks 5 % of each CPU); then SCHED_OTHER again.
#[derive(Debug)]
pub struct FifoGuard {
    /// Whether SCHED_FIFO was granted.
    pub granted: bool,
}

impl FifoGuard {
    /// Asks for SCHED_FIFO at `priority` when `wanted`.
    pub fn new(wanted: bool, priority: i32) -> FifoGuard {
        if !wanted {
            return FifoGuard { granted: false };
        }
        let param = libc::sched_param { sched_priority: priority };
        // SAFETY: valid thread handle (self) and parameter.
        let rc = unsafe { libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_FIFO, &param) };
        FifoGuard { granted: rc == 0 }
    }
}

impl Drop for FifoGuard {
    fn drop(&mut self) {
        if self.granted {
            let param = libc::sched_param { sched_priority: 0 };
            // SAFETY: as in `new`.
            unsafe { libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_OTHER, &param) };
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
    /// Busy share of all CPUs during the run, % (from `/proc/stat`).
    pub cpu_busy_percent: f64,
    /// Of that, this benchmark and its children, % of all CPUs.
    pub own_cpu_percent: f64,
    /// CPU time the hypervisor gave to others (steal), % of all CPUs.
    pub steal_percent: f64,
    /// `release` or `debug` (debug builds time unoptimised SPOAC code).
    pub build: &'static str,
    /// The command line that produced the figures.
    pub command: String,
    #[serde(skip)]
    start: Option<(CpuTimes, f64)>,
}

/// Jiffies from the first line of `/proc/stat`: (busy, steal, total).
#[derive(Debug, Clone, Copy)]
struct CpuTimes {
    busy: u64,
    steal: u64,
    total: u64,
}

fn cpu_times() -> Option<CpuTimes> {
    let stat = std::fs::read_to_string("/proc/stat").ok()?;
    let fields: Vec<u64> = stat.lines().next()?.split_whitespace().skip(1).filter_map(|f| f.parse().ok()).collect();
    // user nice system idle iowait irq softirq steal (guest time is inside user)
    if fields.len() < 8 {
        return None;
    }
    let idle = fields[3] + fields[4];
    let total: u64 = fields[..8].iter().sum();
    Some(CpuTimes { busy: total - idle, steal: fields[7], total })
}

/// CPU seconds used by this process and its reaped children.
fn own_cpu_seconds() -> f64 {
    let seconds = |who| {
        // SAFETY: `usage` is a valid out-pointer.
        let mut usage: libc::rusage = unsafe { core::mem::zeroed() };
        // SAFETY: as above.
        unsafe { libc::getrusage(who, &mut usage) };
        let t = |tv: libc::timeval| tv.tv_sec as f64 + tv.tv_usec as f64 / 1e6;
        t(usage.ru_utime) + t(usage.ru_stime)
    };
    seconds(libc::RUSAGE_SELF) + seconds(libc::RUSAGE_CHILDREN)
}

/// Jiffies per second of `/proc/stat` (USER_HZ).
fn user_hz() -> f64 {
    // SAFETY: plain libc query.
    let hz = unsafe { libc::sysconf(libc::_SC_CLK_TCK) };
    if hz > 0 { hz as f64 } else { 100.0 }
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
            cpu_busy_percent: f64::NAN,
            own_cpu_percent: f64::NAN,
            steal_percent: f64::NAN,
            build: if cfg!(debug_assertions) { "debug" } else { "release" },
            command: std::env::args().collect::<Vec<_>>().join(" "),
            start: cpu_times().map(|t| (t, own_cpu_seconds())),
        }
    }

    /// Records the load at the end of the run.
    pub fn finish(&mut self) {
        self.loadavg_end = std::fs::read_to_string("/proc/loadavg").unwrap_or_default().trim().to_owned();
        self.compilers_end = compiler_processes();
        if let (Some((start, own_start)), Some(end)) = (self.start, cpu_times()) {
            let total = end.total.saturating_sub(start.total).max(1) as f64;
            let percent = |jiffies: u64| 100.0 * jiffies as f64 / total;
            self.cpu_busy_percent = percent(end.busy.saturating_sub(start.busy));
            self.steal_percent = percent(end.steal.saturating_sub(start.steal));
            self.own_cpu_percent = 100.0 * (own_cpu_seconds() - own_start) * user_hz() / total;
        }
    }

    /// CPU use by everything else during the run, % of all CPUs.
    pub fn others_cpu_percent(&self) -> f64 {
        (self.cpu_busy_percent - self.own_cpu_percent).max(0.0)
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
            "* CPU use during the run: {:.0} % of both CPUs busy, of which this benchmark {:.0} % and \
             other processes {:.0} %; hypervisor steal {:.1} %\n",
            self.cpu_busy_percent,
            self.own_cpu_percent,
            self.others_cpu_percent(),
            self.steal_percent
        ));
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
pub fn clock_overhead(samples: usize) -> crate::stats::Latency {
    let mut latency = crate::stats::Latency::new();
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
        let _ = clock_overhead(1_000_000); // some CPU time of our own
        machine.finish();
        assert!(machine.nproc >= 1);
        assert!(machine.cpu_busy_percent.is_finite() && machine.own_cpu_percent > 0.0, "{machine:?}");
        assert!(!machine.kernel.is_empty());
        assert!(machine.markdown().contains("nproc"));
    }
}
