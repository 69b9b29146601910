//! The Central Executive Agent's interfaces (thesis 4.6.1–4.6.3):
//! `CEAControllerTopic` = [`CeaCommand`], `CEAInfoTopic` = [`CeaEvent`],
//! `CEAInfo` = [`CeaInfoRequest`] → [`CeaInfoResponse`].

use iceoryx2::prelude::ZeroCopySend;

use crate::capacity::{CapacityError, OAC_QUEUE_CAPACITY};
use crate::name::{Name, Text};
use crate::oac::{ActionOutcome, FailureReason, OacInstance};

/// What a [`CeaCommand`] asks of the executive.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[repr(C)]
#[type_name("spoac.v1.CeaCommandKind")]
pub enum CeaCommandKind {
    /// Append the OAC to the queue.
    StartAction = 0,
    /// Put the OAC in front of the queue for immediate execution.
    InjectAction = 1,
    /// Abort the OAC with this instance id (running or queued).
    StopAction = 2,
    /// The task is complete; the executive tells its listeners.
    TaskComplete = 3,
    /// Pause the running OAC.
    Pause = 4,
    /// Continue after a pause.
    Unpause = 5,
    /// Abort, clear the queue and STM, broadcast `resetted`.
    Reset = 6,
    /// Tell STM a fact nothing sensed can say (which object a closed hand holds):
    /// the action slot carries it as `predicate(object[, object])`, the name
    /// starting with `!` for a negated one-object fact (see [`CeaCommand::assume`]).
    /// A fact STM cannot hold is refused with `commandRejected`.
    Assume = 7,
}

/// A command on `cea/commands` (CEAControllerTopic).
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("spoac.v1.CeaCommand")]
pub struct CeaCommand {
    /// The sender's own sequence number (for tracing duplicates and losses).
    pub sequence: u64,
    /// Which command.
    pub kind: CeaCommandKind,
    /// The OAC for start/inject/stop; [`OacInstance::NONE`] otherwise.
    pub action: OacInstance,
}

impl CeaCommand {
    /// A command without an OAC (pause, unpause, reset, taskComplete).
    pub const fn simple(sequence: u64, kind: CeaCommandKind) -> CeaCommand {
        CeaCommand { sequence, kind, action: OacInstance::NONE }
    }

    /// A command about an OAC (start, inject, stop).
    pub const fn with_action(sequence: u64, kind: CeaCommandKind, action: OacInstance) -> CeaCommand {
        CeaCommand { sequence, kind, action }
    }

    /// An `assume` command: `predicate(args…)` holds (or, with `holds` false, a
    /// one-object predicate does not).
    pub fn assume(sequence: u64, predicate: &str, args: &[&str], holds: bool) -> Result<CeaCommand, CapacityError> {
        let mut fact = OacInstance::NONE;
        fact.name = if holds { Name::new(predicate)? } else { Name::new(&format!("!{predicate}"))? };
        for arg in args {
            fact.push_param(Name::new(arg)?)?;
        }
        Ok(CeaCommand { sequence, kind: CeaCommandKind::Assume, action: fact })
    }
}

/// What a [`CeaEvent`] reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[repr(C)]
#[type_name("spoac.v1.CeaEventKind")]
pub enum CeaEventKind {
    /// The OAC was taken from the queue; controllers may still veto or replace it.
    ActionStarting = 0,
    /// The OAC's action began executing.
    ActionStarted = 1,
    /// The OAC ended by itself; see the outcome and reason.
    ActionFinished = 2,
    /// The OAC was stopped from outside.
    ActionStopped = 3,
    /// A taskComplete command was received.
    TaskCompleted = 4,
    /// Execution is paused.
    Paused = 5,
    /// Execution continues.
    Unpaused = 6,
    /// The executive was reset.
    Resetted = 7,
    /// A start/inject command was refused because the queue is full.
    QueueFull = 8,
    /// A command was refused (unknown instance, bad parameters); see the reason.
    CommandRejected = 9,
    /// The queue ran empty; controllers were asked for instructions.
    QueueEmpty = 10,
    /// An OAC was put on the queue (by a command or a controller).
    ActionQueued = 11,
}

/// An event on `cea/events` (CEAInfoTopic).
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("spoac.v1.CeaEvent")]
pub struct CeaEvent {
    /// Increments with every event the executive publishes (gaps = losses).
    pub sequence: u64,
    /// The executive tick.
    pub tick: u64,
    /// Monotonic time (ns).
    pub timestamp_ns: u64,
    /// What happened.
    pub kind: CeaEventKind,
    /// For `ActionFinished`/`ActionStopped`: how it ended.
    pub outcome: ActionOutcome,
    /// For failures and refusals: why.
    pub reason: FailureReason,
    /// Queue length after the event.
    pub queue_len: u32,
    /// The OAC the event is about ([`OacInstance::NONE`] for pause, reset, …).
    pub action: OacInstance,
    /// Free detail: the object not seen, the controller that vetoed, …
    pub detail: Name,
}

/// Buckets of [`LoopStats::lateness_buckets`]: bucket 0 counts wake-ups less than
/// 2 µs late, bucket `i` those `2^i` to `2^(i+1)` µs late, the last one (from
/// 2^23 µs ≈ 8.4 s) everything later.
pub const LATENESS_BUCKETS: usize = 24;

/// Statistics of the executive's loop (published once a second and in `CeaInfo`).
/// v2: cumulative lateness bucket counts, so that a reader can take the
/// difference of two samples and get the lateness distribution of any window.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("spoac.v2.LoopStats")]
pub struct LoopStats {
    /// Nominal period in ns (33 333 333 at 30 Hz).
    pub period_ns: u64,
    /// Ticks run since start.
    pub ticks: u64,
    /// Ticks whose compute took longer than the period.
    pub overruns: u64,
    /// Deadlines the loop woke up for more than one period late.
    pub missed_deadlines: u64,
    /// Heap allocations made by the loop thread inside ticks since start.
    pub loop_allocations: u64,
    /// Tick compute time percentiles (ns).
    pub tick_ns_p50: u64,
    /// 99th percentile of tick compute time (ns).
    pub tick_ns_p99: u64,
    /// 99.9th percentile of tick compute time (ns).
    pub tick_ns_p999: u64,
    /// Longest tick compute time (ns).
    pub tick_ns_max: u64,
    /// Wake-up lateness percentiles (ns after the absolute deadline).
    pub lateness_ns_p50: u64,
    /// 99th percentile of wake-up lateness (ns).
    pub lateness_ns_p99: u64,
    /// 99.9th percentile of wake-up lateness (ns).
    pub lateness_ns_p999: u64,
    /// Largest wake-up lateness (ns).
    pub lateness_ns_max: u64,
    /// Commands refused because the queue was full.
    pub queue_overflows: u64,
    /// The loop thread runs under SCHED_FIFO.
    pub realtime_scheduling: bool,
    /// The process memory is locked (mlockall).
    pub memory_locked: bool,
    /// Wake-ups since start per lateness bucket (see [`LATENESS_BUCKETS`]).
    pub lateness_buckets: [u64; LATENESS_BUCKETS],
}

impl LoopStats {
    /// The bucket a wake-up `lateness_ns` late is counted in.
    pub const fn lateness_bucket(lateness_ns: u64) -> usize {
        let us = lateness_ns / 1_000;
        if us < 2 {
            0
        } else {
            let log2 = (63 - us.leading_zeros()) as usize;
            if log2 < LATENESS_BUCKETS { log2 } else { LATENESS_BUCKETS - 1 }
        }
    }

    /// The upper bound of bucket `index` (ns): `2^(index+1)` µs.
    pub const fn lateness_bucket_upper_ns(index: usize) -> u64 {
        (2u64 << index) * 1_000
    }

    /// Bucket counts of the wake-ups between `earlier` and `self` (two samples
    /// of the same executive; a restarted one counts from zero again).
    pub fn lateness_buckets_since(&self, earlier: &LoopStats) -> [u64; LATENESS_BUCKETS] {
        let mut out = [0; LATENESS_BUCKETS];
        let restarted = self.ticks < earlier.ticks;
        for (i, slot) in out.iter_mut().enumerate() {
            *slot = if restarted {
                self.lateness_buckets[i]
            } else {
                self.lateness_buckets[i].saturating_sub(earlier.lateness_buckets[i])
            };
        }
        out
    }
}

/// The `q`-quantile (0–1) of bucket counts, as the upper bound of the bucket it
/// falls in (ns); 0 when there are no counts.
pub fn bucket_quantile_ns(counts: &[u64; LATENESS_BUCKETS], q: f64) -> u64 {
    let total: u64 = counts.iter().sum();
    if total == 0 {
        return 0;
    }
    let rank = ((q.clamp(0.0, 1.0) * total as f64).ceil() as u64).max(1);
    let mut seen = 0;
    for (i, count) in counts.iter().enumerate() {
        seen += count;
        if seen >= rank {
            return LoopStats::lateness_bucket_upper_ns(i);
        }
    }
    LoopStats::lateness_bucket_upper_ns(LATENESS_BUCKETS - 1)
}

/// Which part of the executive's state a [`CeaInfoRequest`] asks for. The
/// response always carries everything; the query is for the server's bookkeeping.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[repr(C)]
#[type_name("spoac.v1.CeaInfoQuery")]
pub enum CeaInfoQuery {
    /// getCurrentAction.
    CurrentAction = 0,
    /// isPaused.
    IsPaused = 1,
    /// The queue.
    Queue = 2,
    /// Loop statistics.
    Stats = 3,
    /// Everything.
    All = 4,
}

/// A query on `cea/info` (CEAInfo).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[repr(C)]
#[type_name("spoac.v1.CeaInfoRequest")]
pub struct CeaInfoRequest {
    /// What is asked.
    pub query: CeaInfoQuery,
}

/// The answer on `cea/info`.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("spoac.v4.CeaInfoResponse")]
pub struct CeaInfoResponse {
    /// The executive's tick when it answered.
    pub tick: u64,
    /// Sequence number of the last published event.
    pub last_event_sequence: u64,
    /// The running OAC, [`OacInstance::NONE`] when idle.
    pub current: OacInstance,
    /// isPaused.
    pub paused: bool,
    queue_len: u32,
    queue: [OacInstance; OAC_QUEUE_CAPACITY],
    /// Loop statistics.
    pub stats: LoopStats,
    /// The goal the planner last announced (`plan/events` GoalSet), kept by the
    /// executive so that a restarted planner can take the task up again.
    pub goal: Text,
    /// Whether that goal is still being worked on (not reached, stopped or reset).
    pub goal_active: bool,
    /// How long the planner has been silent (no heartbeat on `plan/alive`)
    /// while that goal is worked on, ns; 0 while it is heard or no goal is.
    /// v4.
    pub planner_silent_ns: u64,
}

impl CeaInfoResponse {
    /// An empty answer (idle, empty queue).
    pub const EMPTY: CeaInfoResponse = CeaInfoResponse {
        tick: 0,
        last_event_sequence: 0,
        current: OacInstance::NONE,
        paused: false,
        queue_len: 0,
        queue: [OacInstance::NONE; OAC_QUEUE_CAPACITY],
        stats: LoopStats {
            period_ns: 0,
            ticks: 0,
            overruns: 0,
            missed_deadlines: 0,
            loop_allocations: 0,
            tick_ns_p50: 0,
            tick_ns_p99: 0,
            tick_ns_p999: 0,
            tick_ns_max: 0,
            lateness_ns_p50: 0,
            lateness_ns_p99: 0,
            lateness_ns_p999: 0,
            lateness_ns_max: 0,
            queue_overflows: 0,
            realtime_scheduling: false,
            memory_locked: false,
            lateness_buckets: [0; LATENESS_BUCKETS],
        },
        goal: Text::EMPTY,
        goal_active: false,
        planner_silent_ns: 0,
    };

    /// The queued OACs, front first.
    pub fn queue(&self) -> &[OacInstance] {
        &self.queue[..(self.queue_len as usize).min(OAC_QUEUE_CAPACITY)]
    }

    /// Replaces the queue listing; fails with more than [`OAC_QUEUE_CAPACITY`].
    pub fn set_queue<'a>(&mut self, queue: impl IntoIterator<Item = &'a OacInstance>) -> Result<(), CapacityError> {
        let mut count = 0;
        for oac in queue {
            if count == OAC_QUEUE_CAPACITY {
                return Err(CapacityError::Full { what: "OAC queue", capacity: OAC_QUEUE_CAPACITY });
            }
            self.queue[count] = *oac;
            count += 1;
        }
        self.queue_len = count as u32;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lateness_buckets_are_powers_of_two_microseconds() {
        assert_eq!(LoopStats::lateness_bucket(0), 0);
        assert_eq!(LoopStats::lateness_bucket(1_999), 0);
        assert_eq!(LoopStats::lateness_bucket(2_000), 1);
        assert_eq!(LoopStats::lateness_bucket(3_999), 1);
        assert_eq!(LoopStats::lateness_bucket(4_000), 2);
        assert_eq!(LoopStats::lateness_bucket(1_000_000), 9, "1 ms is in [512, 1024) µs");
        assert_eq!(LoopStats::lateness_bucket(u64::MAX), LATENESS_BUCKETS - 1, "clamped");
        for i in 0..LATENESS_BUCKETS - 1 {
            let upper = LoopStats::lateness_bucket_upper_ns(i);
            assert_eq!(LoopStats::lateness_bucket(upper - 1_000), i);
            assert_eq!(LoopStats::lateness_bucket(upper), i + 1);
        }
    }

    #[test]
    fn quantiles_of_a_window_come_from_the_difference_of_two_samples() {
        let mut earlier = LoopStats { ticks: 100, ..LoopStats::default() };
        earlier.lateness_buckets[5] = 100; // 32–64 µs
        let mut later = LoopStats { ticks: 200, ..earlier };
        later.lateness_buckets[5] = 190;
        later.lateness_buckets[10] = 10; // 1–2 ms
        let window = later.lateness_buckets_since(&earlier);
        assert_eq!(window.iter().sum::<u64>(), 100);
        assert_eq!(bucket_quantile_ns(&window, 0.5), 64_000);
        assert_eq!(bucket_quantile_ns(&window, 0.9), 64_000);
        assert_eq!(bucket_quantile_ns(&window, 0.91), 2_048_000);
        assert_eq!(bucket_quantile_ns(&window, 1.0), 2_048_000);
        assert_eq!(bucket_quantile_ns(&[0; LATENESS_BUCKETS], 0.99), 0, "no wake-ups, no figure");
        // A restarted executive counts from zero: the later sample is the window.
        let restarted = LoopStats { ticks: 50, ..later };
        assert_eq!(restarted.lateness_buckets_since(&later), restarted.lateness_buckets);
    }
}
