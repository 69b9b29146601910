//! The handoff between the loop thread and the I/O thread.
//!
//! iceoryx2 0.10 allocates on every loan (see the README's finding), and opening
//! connections to new peers allocates too; so the loop thread never calls
//! iceoryx2's ports. It exchanges fixed-size values with the I/O thread through
//! bounded, lock-free queues ([`ArrayQueue`]).
//!
//! The snapshot, the one large output of every tick, is written once, straight
//! into shared memory: the I/O thread loans samples ahead ([`Loan`], of
//! iceoryx2's thread-safe variant, so they may change threads) and hands them
//! to the loop in [`Handoff::snapshot_loans`]; the loop writes the STM into one
//! and hands it back written ([`Handoff::snapshots_written`]); the I/O thread
//! sends it. Writing a loan computes the payload's address and nothing else.
//! Without loans (in-process tests, and the copying baseline of
//! `spoac bench loop --snapshot-paths`) the loop writes into a pool of
//! preallocated boxes instead, which the I/O thread copies into a sample.
//! The other payloads (info, configuration requests) use such pools: they are
//! small or rare. Every capacity is a named constant; a full queue is counted,
//! never waited on.

use core::mem::MaybeUninit;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, OnceLock};
use std::thread::Thread;

use crossbeam::queue::ArrayQueue;
use spoac_ipc_schema::{
    ActionConfigRequest, ActionConfigResponse, CeaCommand, CeaEvent, CeaInfoResponse, ClockTick, InPlace, Loan,
    LoopStats, MotorCommand, OacInstance, PlanCommand, SensorFrame, StmSnapshot, Written,
};
use spoac_memory::Stm;

use crate::cea::ConfigSource;
use crate::config::fill_request;
use crate::controllers::WantedObjects;

/// Commands buffered from the I/O thread to the loop.
pub const COMMAND_QUEUE: usize = 64;
/// Sensor frames buffered (the loop uses the newest).
pub const SENSOR_QUEUE: usize = 2;
/// Events buffered from the loop to the I/O thread.
pub const EVENT_QUEUE: usize = 512;
/// Plan commands buffered from the loop to the I/O thread.
pub const PLAN_COMMAND_QUEUE: usize = 64;
/// Motor commands buffered (the I/O thread sends the newest).
pub const MOTOR_QUEUE: usize = 2;
/// Snapshot buffers in the pool (one being written, one in flight, one spare),
/// when the snapshot is copied (no loans).
pub const SNAPSHOT_POOL: usize = 3;
/// Snapshot samples the I/O thread keeps loaned ahead for the loop.
pub const SNAPSHOT_LOANS_AHEAD: usize = 2;
/// Snapshot samples loaned at most at a time: those ahead and the one the loop writes.
pub const SNAPSHOT_MAX_LOANS: usize = SNAPSHOT_LOANS_AHEAD + 1;
/// Info buffers in the pool.
pub const INFO_POOL: usize = 3;
/// Configuration requests in flight.
pub const CONFIG_POOL: usize = 4;
/// Configurations the I/O thread fetched ahead for commanded OACs, buffered.
pub const PREFETCH_QUEUE: usize = 8;
/// Prefetched configurations the loop keeps until their OAC starts.
pub const PREFETCH_SLOTS: usize = 8;
/// Virtual ticks the I/O thread may hand the loop ahead (it hands one, then
/// waits for the loop to be done with it).
pub const CLOCK_QUEUE: usize = 2;
/// A prefetched configuration older than this is not used (the objects' STM data
/// it was computed from may have changed); the loop asks again (100 ms = 3 ticks).
pub const PREFETCH_MAX_AGE_NS: u64 = 100_000_000;

/// Counters of what did not fit (reported in the statistics).
#[derive(Debug, Default)]
pub struct HandoffCounters {
    /// Commands the loop could not take in time (dropped by the I/O thread).
    pub commands_dropped: AtomicU64,
    /// Events that did not fit the event queue.
    pub events_dropped: AtomicU64,
    /// Snapshots skipped because no buffer was free.
    pub snapshots_skipped: AtomicU64,
    /// Snapshots the loop wrote straight into a loaned shared-memory sample.
    pub snapshots_in_place: AtomicU64,
    /// Snapshots the loop wrote into a pool box (the I/O thread copies them).
    pub snapshots_copied: AtomicU64,
    /// CPU time the I/O thread used (ns), stored when it ends.
    pub io_cpu_ns: AtomicU64,
    /// Plan commands that did not fit.
    pub plan_commands_dropped: AtomicU64,
    /// Publishing or answering failed in the I/O thread.
    pub io_errors: AtomicU64,
    /// OACs started with a configuration the I/O thread fetched ahead.
    pub prefetch_hits: AtomicU64,
    /// OACs for which the loop had to ask long-term memory itself.
    pub prefetch_misses: AtomicU64,
}

/// A configuration fetched by the I/O thread when the start command arrived,
/// before the loop took the command (so the OAC can start on that tick).
#[derive(Debug, Clone, Copy)]
pub struct Prefetched {
    /// The OAC instance the configuration is for.
    pub instance_id: u64,
    /// Monotonic time the answer arrived (ns).
    pub received_ns: u64,
    /// The answer (its `request_id` is rewritten when the loop uses it).
    pub response: ActionConfigResponse,
}

/// Everything the two threads share.
pub struct Handoff {
    /// I/O → loop.
    pub commands: ArrayQueue<CeaCommand>,
    /// I/O → loop (newest wins).
    pub sensors: ArrayQueue<SensorFrame>,
    /// I/O → loop.
    pub config_responses: ArrayQueue<ActionConfigResponse>,
    /// I/O → loop: configurations fetched ahead, pushed before their command.
    pub prefetched: ArrayQueue<Prefetched>,
    /// Loop → I/O.
    pub events: ArrayQueue<CeaEvent>,
    /// Loop → I/O.
    pub plan_commands: ArrayQueue<PlanCommand>,
    /// Loop → I/O (newest wins).
    pub motor: ArrayQueue<MotorCommand>,
    /// Loop → I/O (newest wins).
    pub stats: ArrayQueue<LoopStats>,
    /// I/O → loop (newest wins): what the planner's unreachable goal names.
    pub wanted: ArrayQueue<WantedObjects>,
    /// Shared-memory samples loaned ahead for the snapshot, I/O → loop.
    pub snapshot_loans: ArrayQueue<Loan<StmSnapshot>>,
    /// Snapshots written into their samples, loop → I/O.
    pub snapshots_written: ArrayQueue<Written<StmSnapshot>>,
    /// Filled snapshots, loop → I/O.
    pub snapshots_full: ArrayQueue<Box<StmSnapshot>>,
    /// Free snapshot buffers, I/O → loop.
    pub snapshots_free: ArrayQueue<Box<StmSnapshot>>,
    /// Filled info answers, loop → I/O.
    pub info_full: ArrayQueue<Box<CeaInfoResponse>>,
    /// Free info buffers, I/O → loop.
    pub info_free: ArrayQueue<Box<CeaInfoResponse>>,
    /// Configuration requests, loop → I/O.
    pub config_full: ArrayQueue<Box<ActionConfigRequest>>,
    /// Free request buffers, I/O → loop.
    pub config_free: ArrayQueue<Box<ActionConfigRequest>>,
    /// I/O → loop, virtual time only: run the tick of this clock sample now.
    pub clock: ArrayQueue<ClockTick>,
    /// Loop → I/O, virtual time only: the sim tick the loop is done with (its
    /// outputs are in the queues above).
    pub ticked: ArrayQueue<u64>,
    /// The loop thread, for the I/O thread to wake it (virtual time).
    pub loop_thread: OnceLock<Thread>,
    /// Set by the I/O thread when its last configuration request reached no
    /// long-term memory process (cleared when one reaches it again).
    pub ltm_absent: AtomicBool,
    /// Set to stop both threads.
    pub stop: AtomicBool,
    /// Overflow counters.
    pub counters: HandoffCounters,
}

impl Default for Handoff {
    fn default() -> Self {
        Handoff::new()
    }
}

impl Handoff {
    /// Allocates every queue and buffer; the snapshot goes through the box
    /// pool until the I/O thread loans samples.
    pub fn new() -> Handoff {
        let handoff = Handoff::in_place();
        for _ in 0..SNAPSHOT_POOL {
            let _ = handoff.snapshots_free.push(StmSnapshot::new_boxed());
        }
        handoff
    }

    /// Every queue and buffer but the snapshot boxes: the snapshot is written
    /// only into samples the I/O thread loans (none free: skipped, counted).
    pub fn in_place() -> Handoff {
        let handoff = Handoff {
            commands: ArrayQueue::new(COMMAND_QUEUE),
            sensors: ArrayQueue::new(SENSOR_QUEUE),
            config_responses: ArrayQueue::new(CONFIG_POOL * 2),
            prefetched: ArrayQueue::new(PREFETCH_QUEUE),
            events: ArrayQueue::new(EVENT_QUEUE),
            plan_commands: ArrayQueue::new(PLAN_COMMAND_QUEUE),
            motor: ArrayQueue::new(MOTOR_QUEUE),
            stats: ArrayQueue::new(2),
            wanted: ArrayQueue::new(2),
            snapshot_loans: ArrayQueue::new(SNAPSHOT_MAX_LOANS),
            snapshots_written: ArrayQueue::new(SNAPSHOT_MAX_LOANS),
            snapshots_full: ArrayQueue::new(SNAPSHOT_POOL),
            snapshots_free: ArrayQueue::new(SNAPSHOT_POOL),
            info_full: ArrayQueue::new(INFO_POOL),
            info_free: ArrayQueue::new(INFO_POOL),
            config_full: ArrayQueue::new(CONFIG_POOL),
            config_free: ArrayQueue::new(CONFIG_POOL),
            clock: ArrayQueue::new(CLOCK_QUEUE),
            ticked: ArrayQueue::new(CLOCK_QUEUE),
            loop_thread: OnceLock::new(),
            ltm_absent: AtomicBool::new(false),
            stop: AtomicBool::new(false),
            counters: HandoffCounters::default(),
        };
        for _ in 0..INFO_POOL {
            let _ = handoff.info_free.push(Box::new(CeaInfoResponse::EMPTY));
        }
        for _ in 0..CONFIG_POOL {
            let _ = handoff.config_free.push(ActionConfigRequest::new_boxed(0, OacInstance::NONE));
        }
        handoff
    }

    /// Whether the threads should stop.
    pub fn stopping(&self) -> bool {
        self.stop.load(Ordering::Relaxed)
    }

    /// Loop side: writes the STM into a loaned sample (or, without loans, a
    /// free snapshot buffer) and hands it over.
    pub fn publish_snapshot(&self, stm: &Stm, sequence: u64, tick: u64, now_ns: u64) {
        if let Some(loan) = self.snapshot_loans.pop() {
            let written = loan.write(|slot| {
                stm.write_snapshot(slot, sequence, tick, now_ns);
                // SAFETY: `write_snapshot` starts with `StmSnapshot::init`.
                unsafe { InPlace::written() }
            });
            // Cannot fail: at most SNAPSHOT_MAX_LOANS samples are loaned.
            let _ = self.snapshots_written.push(written);
            self.counters.snapshots_in_place.fetch_add(1, Ordering::Relaxed);
            return;
        }
        let Some(mut buffer) = self.snapshots_free.pop() else {
            self.counters.snapshots_skipped.fetch_add(1, Ordering::Relaxed);
            return;
        };
        stm.write_snapshot(as_uninit(&mut buffer), sequence, tick, now_ns);
        self.counters.snapshots_copied.fetch_add(1, Ordering::Relaxed);
        if let Err(buffer) = self.snapshots_full.push(buffer) {
            let _ = self.snapshots_free.push(buffer); // cannot happen: pools are equal-sized
        }
    }

    /// Counts a failed push.
    pub fn push_event(&self, event: CeaEvent) {
        if self.events.push(event).is_err() {
            self.counters.events_dropped.fetch_add(1, Ordering::Relaxed);
        }
    }
}

/// Views an initialised value as uninitialised storage to be rewritten in place.
pub fn as_uninit<T>(value: &mut Box<T>) -> &mut MaybeUninit<T> {
    // SAFETY: `MaybeUninit<T>` has the layout of `T`; every writer through it
    // (the payloads' `init` functions) re-initialises the non-MaybeUninit fields
    // before the value is read again as `T`.
    unsafe { &mut *(value.as_mut() as *mut T).cast::<MaybeUninit<T>>() }
}

/// Copies a snapshot's used part into fresh storage (a loaned sample).
pub fn copy_snapshot(source: &StmSnapshot, slot: &mut MaybeUninit<StmSnapshot>) {
    let target = StmSnapshot::init(slot);
    target.sequence = source.sequence;
    target.tick = source.tick;
    target.timestamp_ns = source.timestamp_ns;
    for object in source.objects() {
        if let Ok(copy) = target.push_object(*object.id()) {
            *copy = *object;
        }
    }
}

/// Copies a configuration request's used part into fresh storage.
pub fn copy_config_request(source: &ActionConfigRequest, slot: &mut MaybeUninit<ActionConfigRequest>) {
    let target = ActionConfigRequest::init(slot, source.request_id, source.oac);
    for object in source.objects() {
        if let Ok(copy) = target.push_object(*object.id()) {
            *copy = *object;
        }
    }
}

/// The loop's configuration source: requests go to the I/O thread, which sends
/// them to `spoac ltm`; answers come back through the handoff. A configuration
/// the I/O thread fetched ahead for the same OAC instance (see [`Prefetched`])
/// answers at once, so a commanded OAC starts on the tick its command arrives.
pub struct HandoffConfigSource {
    handoff: Arc<Handoff>,
    slots: [Option<Prefetched>; PREFETCH_SLOTS],
}

impl HandoffConfigSource {
    /// Over `handoff`.
    pub fn new(handoff: Arc<Handoff>) -> Self {
        HandoffConfigSource { handoff, slots: [None; PREFETCH_SLOTS] }
    }

    /// Moves newly prefetched answers into the slots (the oldest gives way).
    fn take_prefetched(&mut self) {
        while let Some(fresh) = self.handoff.prefetched.pop() {
            let slot = match self.slots.iter().position(Option::is_none) {
                Some(free) => free,
                None => {
                    let oldest = self.slots.iter().enumerate().min_by_key(|(_, s)| s.map_or(0, |p| p.received_ns));
                    oldest.map_or(0, |(index, _)| index)
                }
            };
            self.slots[slot] = Some(fresh);
        }
    }

    /// The prefetched answer for `instance_id`, if there is a fresh one.
    fn prefetched_for(&mut self, instance_id: u64, now_ns: u64) -> Option<ActionConfigResponse> {
        self.take_prefetched();
        let slot = self.slots.iter_mut().find(|s| s.is_some_and(|p| p.instance_id == instance_id))?;
        let prefetched = slot.take()?;
        (now_ns.saturating_sub(prefetched.received_ns) <= PREFETCH_MAX_AGE_NS).then_some(prefetched.response)
    }
}

impl ConfigSource for HandoffConfigSource {
    fn request(&mut self, request_id: u64, oac: &OacInstance, stm: &Stm, now_ns: u64) -> bool {
        // The age of a prefetch is measured on the loop's clock, the one the I/O
        // thread stamped it with (virtual time stamps it with the tick's time).
        if let Some(mut response) = self.prefetched_for(oac.instance_id, now_ns) {
            response.request_id = request_id;
            if self.handoff.config_responses.push(response).is_ok() {
                self.handoff.counters.prefetch_hits.fetch_add(1, Ordering::Relaxed);
                return true;
            }
        }
        self.handoff.counters.prefetch_misses.fetch_add(1, Ordering::Relaxed);
        let Some(mut buffer) = self.handoff.config_free.pop() else {
            return false;
        };
        let request = ActionConfigRequest::init(as_uninit(&mut buffer), request_id, *oac);
        fill_request(request, oac, stm);
        match self.handoff.config_full.push(buffer) {
            Ok(()) => true,
            Err(buffer) => {
                let _ = self.handoff.config_free.push(buffer);
                false
            }
        }
    }

    fn poll(&mut self) -> Option<ActionConfigResponse> {
        self.handoff.config_responses.pop()
    }

    fn absent(&self) -> bool {
        self.handoff.ltm_absent.load(Ordering::Relaxed)
    }
}

#[cfg(test)]
mod tests {
    use spoac_ipc_schema::ConfigStatus;
    use spoac_memory::DecayTable;

    use super::*;
    use crate::rt::monotonic_ns;

    fn grasp(instance_id: u64) -> OacInstance {
        let mut oac = OacInstance::new(0, "grasp", &["cup1", "Sideboard", "leftHand"]).unwrap();
        oac.instance_id = instance_id;
        oac
    }

    fn prefetched(instance_id: u64, received_ns: u64) -> Prefetched {
        let mut response = ActionConfigResponse::empty(instance_id, ConfigStatus::Matched);
        response.action = spoac_ipc_schema::Name::new("Grasp").unwrap();
        Prefetched { instance_id, received_ns, response }
    }

    #[test]
    fn a_fresh_prefetched_configuration_answers_the_loop_at_once() {
        let handoff = Arc::new(Handoff::new());
        let mut source = HandoffConfigSource::new(Arc::clone(&handoff));
        let stm = Stm::new(DecayTable::default());
        handoff.prefetched.push(prefetched(41, monotonic_ns())).unwrap();
        assert!(source.request(7, &grasp(41), &stm, monotonic_ns()));
        let answer = source.poll().expect("answered on the same tick");
        assert_eq!(answer.request_id, 7, "the loop's request id replaces the instance id");
        assert_eq!(answer.action.as_str(), "Grasp");
        assert!(handoff.config_full.is_empty(), "no request went to long-term memory");
        assert_eq!(handoff.counters.prefetch_hits.load(Ordering::Relaxed), 1);
    }

    #[test]
    fn on_virtual_time_a_prefetch_is_as_old_as_the_ticks_between() {
        let handoff = Arc::new(Handoff::new());
        let mut source = HandoffConfigSource::new(Arc::clone(&handoff));
        let stm = Stm::new(DecayTable::default());
        // Stamped at tick 30's virtual time (1 s), asked for on the next tick.
        handoff.prefetched.push(prefetched(41, 1_000_000_000)).unwrap();
        assert!(source.request(7, &grasp(41), &stm, 1_033_333_333));
        assert_eq!(source.poll().map(|a| a.request_id), Some(7), "a fresh prefetch answers on virtual time");
        handoff.prefetched.push(prefetched(42, 1_000_000_000)).unwrap();
        assert!(source.request(8, &grasp(42), &stm, 1_000_000_000 + PREFETCH_MAX_AGE_NS + 1));
        assert!(source.poll().is_none(), "an old one does not");
    }

    #[test]
    fn a_stale_or_foreign_prefetch_is_not_used_and_the_loop_asks_itself() {
        let handoff = Arc::new(Handoff::new());
        let mut source = HandoffConfigSource::new(Arc::clone(&handoff));
        let stm = Stm::new(DecayTable::default());
        let long_ago = monotonic_ns().saturating_sub(PREFETCH_MAX_AGE_NS + 1_000_000);
        handoff.prefetched.push(prefetched(41, long_ago)).unwrap();
        handoff.prefetched.push(prefetched(42, monotonic_ns())).unwrap();
        assert!(source.request(8, &grasp(41), &stm, monotonic_ns()));
        assert!(source.poll().is_none(), "a stale configuration must not answer");
        let sent = handoff.config_full.pop().expect("the loop asked long-term memory");
        assert_eq!((sent.request_id, sent.oac.instance_id), (8, 41));
        assert_eq!(handoff.counters.prefetch_misses.load(Ordering::Relaxed), 1);
        // 42's configuration is still kept for its own start.
        assert!(source.request(9, &grasp(42), &stm, monotonic_ns()));
        assert_eq!(source.poll().map(|a| a.request_id), Some(9));
    }

    #[test]
    fn more_prefetches_than_slots_evict_the_oldest() {
        let handoff = Arc::new(Handoff::new());
        let mut source = HandoffConfigSource::new(Arc::clone(&handoff));
        let stm = Stm::new(DecayTable::default());
        let now = monotonic_ns();
        for id in 0..(PREFETCH_SLOTS as u64 + 2) {
            if handoff.prefetched.push(prefetched(100 + id, now + id)).is_err() {
                source.take_prefetched();
                handoff.prefetched.push(prefetched(100 + id, now + id)).unwrap();
            }
        }
        source.take_prefetched();
        assert!(source.request(1, &grasp(100), &stm, monotonic_ns()));
        assert!(source.poll().is_none(), "the oldest prefetch gave way");
        let newest = 100 + PREFETCH_SLOTS as u64 + 1;
        assert!(source.request(2, &grasp(newest), &stm, monotonic_ns()));
        assert_eq!(source.poll().map(|a| a.request_id), Some(2));
    }
}
