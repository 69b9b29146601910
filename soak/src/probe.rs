//! A host-latency probe for the soak: one thread per CPU, pinned to it, under
//! SCHED_FIFO just below the executive's loop, that sleeps [`PROBE_PERIOD_NS`] at a
//! time on absolute deadlines and records every wake-up later than
//! [`PROBE_STALL_NS`]. Such a stall is the machine's — the hypervisor pausing the
//! VM, a long non-preemptible kernel section — not the executive's: the report
//! says which of the executive's missed deadlines coincide with one (the verdict
//! itself stays strict). The probe's own cost is a few microseconds per
//! millisecond per CPU.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;

use crossbeam::queue::ArrayQueue;
use spoac_executive::rt::{monotonic_ns, sleep_until_ns};

/// How long a probe thread sleeps between wake-ups (ns).
pub const PROBE_PERIOD_NS: u64 = 1_000_000;
/// A wake-up at least this late (ns) is recorded as a host stall.
pub const PROBE_STALL_NS: u64 = 10_000_000;
/// SCHED_FIFO priority of the probe threads (the executive's loop runs at 80).
pub const PROBE_PRIORITY: i32 = 70;
/// Stalls buffered between two drains (more are counted, not kept).
pub const PROBE_QUEUE: usize = 1024;
/// CPUs probed at most.
pub const MAX_PROBED_CPUS: usize = 64;

/// One late wake-up of a probe thread.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Stall {
    /// When the thread woke (`CLOCK_MONOTONIC`, ns).
    pub woke_ns: u64,
    /// The CPU it is pinned to.
    pub cpu: u32,
    /// How late it woke (ns).
    pub late_ns: u64,
}

/// The running probe threads.
#[derive(Debug)]
pub struct HostProbe {
    stalls: Arc<ArrayQueue<Stall>>,
    stop: Arc<AtomicBool>,
    threads: Vec<JoinHandle<()>>,
    /// Stalls that did not fit the queue.
    pub overflowed: Arc<std::sync::atomic::AtomicU64>,
    /// Threads that got SCHED_FIFO and their CPU pinning.
    pub realtime_threads: usize,
}

impl HostProbe {
    /// Starts one probe thread per CPU this process may run on.
    pub fn start() -> std::io::Result<HostProbe> {
        let stalls = Arc::new(ArrayQueue::new(PROBE_QUEUE));
        let stop = Arc::new(AtomicBool::new(false));
        let overflowed = Arc::new(std::sync::atomic::AtomicU64::new(0));
        let (ready_tx, ready_rx) = std::sync::mpsc::channel();
        let mut threads = Vec::new();
        for cpu in allowed_cpus() {
            let (stalls, stop, overflowed, ready) =
                (Arc::clone(&stalls), Arc::clone(&stop), Arc::clone(&overflowed), ready_tx.clone());
            threads.push(std::thread::Builder::new().name(format!("probe-cpu{cpu}")).spawn(move || {
                let _ = ready.send(pin_and_raise(cpu));
                drop(ready);
                probe_loop(cpu, &stalls, &stop, &overflowed);
            })?);
        }
        drop(ready_tx);
        let realtime_threads = ready_rx.iter().take(threads.len()).filter(|ok| *ok).count();
        Ok(HostProbe { stalls, stop, threads, overflowed, realtime_threads })
    }

    /// Number of probe threads.
    pub fn threads(&self) -> usize {
        self.threads.len()
    }

    /// Takes the stalls recorded since the last call.
    pub fn drain(&self, mut f: impl FnMut(Stall)) {
        while let Some(stall) = self.stalls.pop() {
            f(stall);
        }
    }

    /// Stops and joins the threads.
    pub fn stop(self) {
        self.stop.store(true, Ordering::Relaxed);
        for thread in self.threads {
            let _ = thread.join();
        }
    }
}

fn probe_loop(cpu: u32, stalls: &ArrayQueue<Stall>, stop: &AtomicBool, overflowed: &std::sync::atomic::AtomicU64) {
    let mut deadline = monotonic_ns() + PROBE_PERIOD_NS;
    while !stop.load(Ordering::Relaxed) {
        sleep_until_ns(deadline);
        let woke = monotonic_ns();
        let (stall, next) = after_wakeup(deadline, woke);
        if let Some(late_ns) = stall
            && stalls.push(Stall { woke_ns: woke, cpu, late_ns }).is_err()
        {
            overflowed.fetch_add(1, Ordering::Relaxed);
        }
        deadline = next;
    }
}

/// What a wake-up at `woke` for `deadline` means: the stall it was (if at least
/// [`PROBE_STALL_NS`] late) and the next deadline (periods slept through are
/// skipped: one record per stall, not one per period).
fn after_wakeup(deadline: u64, woke: u64) -> (Option<u64>, u64) {
    let late = woke.saturating_sub(deadline);
    let next = deadline + PROBE_PERIOD_NS;
    ((late >= PROBE_STALL_NS).then_some(late), if next <= woke { woke + PROBE_PERIOD_NS } else { next })
}

/// The CPUs in this process's affinity mask.
fn allowed_cpus() -> Vec<u32> {
    // SAFETY: a zeroed cpu_set_t is a valid empty set; the call fills it.
    let mut set: libc::cpu_set_t = unsafe { core::mem::zeroed() };
    // SAFETY: pid 0 = this thread; the size matches the set.
    let rc = unsafe { libc::sched_getaffinity(0, core::mem::size_of::<libc::cpu_set_t>(), &mut set) };
    if rc != 0 {
        return vec![0];
    }
    // SAFETY: CPU_ISSET reads the set filled above.
    (0..MAX_PROBED_CPUS as u32).filter(|cpu| unsafe { libc::CPU_ISSET(*cpu as usize, &set) }).collect()
}

/// Pins the calling thread to `cpu` and raises it to SCHED_FIFO; `false` when
/// either is refused (the thread probes all the same, with less authority).
fn pin_and_raise(cpu: u32) -> bool {
    // SAFETY: as in `allowed_cpus`.
    let mut set: libc::cpu_set_t = unsafe { core::mem::zeroed() };
    // SAFETY: CPU_SET writes into the set declared above.
    unsafe { libc::CPU_SET(cpu as usize, &mut set) };
    // SAFETY: pid 0 = this thread; the size matches the set.
    let pinned = unsafe { libc::sched_setaffinity(0, core::mem::size_of::<libc::cpu_set_t>(), &set) } == 0;
    let param = libc::sched_param { sched_priority: PROBE_PRIORITY };
    // SAFETY: this thread's handle and a valid parameter.
    let fifo = unsafe { libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_FIFO, &param) } == 0;
    pinned && fifo
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_probe_runs_one_thread_per_cpu_and_stops() {
        let probe = HostProbe::start().unwrap();
        assert_eq!(probe.threads(), allowed_cpus().len());
        assert!(probe.threads() >= 1);
        std::thread::sleep(std::time::Duration::from_millis(20));
        let mut seen = Vec::new();
        probe.drain(|s| seen.push(s));
        assert!(seen.iter().all(|s| s.late_ns >= PROBE_STALL_NS), "only stalls are recorded");
        probe.stop();
    }

    #[test]
    fn a_late_wake_up_is_a_stall_and_the_periods_slept_through_are_skipped() {
        let ms = 1_000_000;
        assert_eq!(after_wakeup(100 * ms, 100 * ms + 50_000), (None, 101 * ms), "on time");
        assert_eq!(after_wakeup(100 * ms, 109 * ms), (None, 110 * ms), "9 ms late is not a stall");
        assert_eq!(after_wakeup(100 * ms, 115 * ms), (Some(15 * ms), 116 * ms), "a stall; 15 periods skipped");
        assert_eq!(after_wakeup(100 * ms, 99 * ms), (None, 101 * ms), "early (clock noise) is on time");
    }
}
