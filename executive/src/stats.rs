//! Loop statistics: tick compute time and wake-up lateness as HDR histograms,
//! overruns, missed deadlines and the loop thread's heap allocations. Recording is
//! allocation-free (the histograms are sized at construction); percentiles are
//! computed once a second.

use hdrhistogram::Histogram;
use spoac_ipc_schema::{LATENESS_BUCKETS, LoopStats};

/// Largest value the histograms resolve (10 s); larger values are clamped.
pub const HISTOGRAM_MAX_NS: u64 = 10_000_000_000;
/// Significant figures of the histograms.
pub const HISTOGRAM_SIGFIG: u8 = 3;

/// Accumulates the loop's statistics.
#[derive(Debug, Clone)]
pub struct LoopStatsRecorder {
    period_ns: u64,
    tick_ns: Histogram<u64>,
    lateness_ns: Histogram<u64>,
    ticks: u64,
    overruns: u64,
    missed_deadlines: u64,
    loop_allocations: u64,
    loop_frees: u64,
    lateness_buckets: [u64; LATENESS_BUCKETS],
    /// Filled in by the process: queue overflows and real-time flags.
    pub extra: LoopStats,
}

impl LoopStatsRecorder {
    /// A recorder for a loop of `period_ns`.
    pub fn new(period_ns: u64) -> LoopStatsRecorder {
        let histogram = || Histogram::new_with_bounds(1, HISTOGRAM_MAX_NS, HISTOGRAM_SIGFIG).expect("valid bounds");
        LoopStatsRecorder {
            period_ns,
            tick_ns: histogram(),
            lateness_ns: histogram(),
            ticks: 0,
            overruns: 0,
            missed_deadlines: 0,
            loop_allocations: 0,
            loop_frees: 0,
            lateness_buckets: [0; LATENESS_BUCKETS],
            extra: LoopStats::default(),
        }
    }

    /// Records one tick: its compute time, how late it woke and how many
    /// periods it skipped ([`LoopStatsRecorder::count_heap`] adds its heap use).
    pub fn record(&mut self, tick_ns: u64, lateness_ns: u64, missed_periods: u64) {
        self.ticks += 1;
        self.tick_ns.saturating_record(tick_ns.max(1));
        self.lateness_ns.saturating_record(lateness_ns.max(1));
        self.lateness_buckets[LoopStats::lateness_bucket(lateness_ns)] += 1;
        if tick_ns > self.period_ns {
            self.overruns += 1;
        }
        self.missed_deadlines += missed_periods;
    }

    /// Adds the heap allocations and frees of one tick (read after
    /// [`LoopStatsRecorder::record`], so that recording is inside the window).
    pub fn count_heap(&mut self, allocations: u64, frees: u64) {
        self.loop_allocations += allocations;
        self.loop_frees += frees;
    }

    /// Heap frees of the loop so far (not part of [`LoopStats`], whose layout
    /// is shared: reported in the final summary).
    pub fn loop_frees(&self) -> u64 {
        self.loop_frees
    }

    /// Heap allocations of the loop so far.
    pub fn loop_allocations(&self) -> u64 {
        self.loop_allocations
    }

    /// The statistics now (percentiles included).
    pub fn snapshot(&self) -> LoopStats {
        let q = |h: &Histogram<u64>, q: f64| if h.is_empty() { 0 } else { h.value_at_quantile(q) };
        LoopStats {
            period_ns: self.period_ns,
            ticks: self.ticks,
            overruns: self.overruns,
            missed_deadlines: self.missed_deadlines,
            loop_allocations: self.loop_allocations,
            tick_ns_p50: q(&self.tick_ns, 0.5),
            tick_ns_p99: q(&self.tick_ns, 0.99),
            tick_ns_p999: q(&self.tick_ns, 0.999),
            tick_ns_max: self.tick_ns.max(),
            lateness_ns_p50: q(&self.lateness_ns, 0.5),
            lateness_ns_p99: q(&self.lateness_ns, 0.99),
            lateness_ns_p999: q(&self.lateness_ns, 0.999),
            lateness_ns_max: self.lateness_ns.max(),
            lateness_buckets: self.lateness_buckets,
            ..self.extra
        }
    }
}

/// One human-readable line of loop statistics.
pub fn describe(stats: &LoopStats) -> String {
    let us = |ns: u64| ns as f64 / 1000.0;
    format!(
        "{} ticks at {:.1} Hz: tick p50 {:.1} us, p99 {:.1} us, p99.9 {:.1} us, max {:.1} us; \
         wake-up lateness p50 {:.1} us, p99 {:.1} us, p99.9 {:.1} us, max {:.1} us; \
         {} overruns, {} missed deadlines, {} loop allocations, {} queue overflows; {}{}",
        stats.ticks,
        if stats.period_ns > 0 { 1e9 / stats.period_ns as f64 } else { 0.0 },
        us(stats.tick_ns_p50),
        us(stats.tick_ns_p99),
        us(stats.tick_ns_p999),
        us(stats.tick_ns_max),
        us(stats.lateness_ns_p50),
        us(stats.lateness_ns_p99),
        us(stats.lateness_ns_p999),
        us(stats.lateness_ns_max),
        stats.overruns,
        stats.missed_deadlines,
        stats.loop_allocations,
        stats.queue_overflows,
        if stats.realtime_scheduling { "SCHED_FIFO" } else { "default scheduler" },
        if stats.memory_locked { ", memory locked" } else { "" },
    )
}

/// The statistics as one JSON object (for `--json` and reports).
pub fn to_json(stats: &LoopStats, realtime: &str, allocation_audit: bool) -> String {
    serde_json::json!({
        "period_ns": stats.period_ns,
        "ticks": stats.ticks,
        "overruns": stats.overruns,
        "missed_deadlines": stats.missed_deadlines,
        "loop_allocations": stats.loop_allocations,
        "queue_overflows": stats.queue_overflows,
        "tick_ns": { "p50": stats.tick_ns_p50, "p99": stats.tick_ns_p99, "p999": stats.tick_ns_p999, "max": stats.tick_ns_max },
        "lateness_ns": {
            "p50": stats.lateness_ns_p50, "p99": stats.lateness_ns_p99,
            "p999": stats.lateness_ns_p999, "max": stats.lateness_ns_max
        },
        "realtime_scheduling": stats.realtime_scheduling,
        "memory_locked": stats.memory_locked,
        "realtime": realtime,
        "allocation_audit": allocation_audit,
    })
    .to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_overruns_and_missed_deadlines() {
        let mut recorder = LoopStatsRecorder::new(33_333_333);
        for i in 1..=1000u64 {
            recorder.record(i * 1000, 50_000, 0);
        }
        recorder.record(40_000_000, 70_000_000, 2);
        recorder.count_heap(3, 2);
        let stats = recorder.snapshot();
        assert_eq!(stats.ticks, 1001);
        assert_eq!(stats.overruns, 1);
        assert_eq!(stats.missed_deadlines, 2);
        assert_eq!(stats.loop_allocations, 3);
        assert_eq!(recorder.loop_frees(), 2);
        assert!((498_000..=502_000).contains(&stats.tick_ns_p50), "{}", stats.tick_ns_p50); // 3 significant figures
        assert!(stats.tick_ns_max >= 39_990_000);
        assert!(describe(&stats).contains("1001 ticks"));
        // 50 µs falls in [32, 64) µs, 70 ms in [65.5, 131) ms.
        assert_eq!(stats.lateness_buckets[5], 1000);
        assert_eq!(stats.lateness_buckets[16], 1);
        assert_eq!(stats.lateness_buckets.iter().sum::<u64>(), stats.ticks);
    }
}
