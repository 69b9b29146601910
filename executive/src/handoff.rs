//! The handoff between the loop thread and the I/O thread.
//!
//! iceoryx2 0.10 allocates on every loan (see the README's finding), and opening
//! connections to new peers allocates too; so the loop thread never calls
//! iceoryx2. It exchanges fixed-size values with the I/O thread through bounded,
//! lock-free queues ([`ArrayQueue`]) and pools of preallocated boxes for the large
//! payloads (snapshot, info, configuration requests). Every capacity is a named
//! constant; a full queue is counted, never waited on.

use core::mem::MaybeUninit;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

use crossbeam::queue::ArrayQueue;
use spoac_ipc_schema::{
    ActionConfigRequest, ActionConfigResponse, CeaCommand, CeaEvent, CeaInfoResponse, LoopStats, MotorCommand,
    OacInstance, PlanCommand, SensorFrame, StmSnapshot,
};
use spoac_memory::Stm;

use crate::cea::ConfigSource;
use crate::config::fill_request;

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
/// Snapshot buffers in the pool (one being written, one in flight, one spare).
pub const SNAPSHOT_POOL: usize = 3;
/// Info buffers in the pool.
pub const INFO_POOL: usize = 3;
/// Configuration requests in flight.
pub const CONFIG_POOL: usize = 4;

/// Counters of what did not fit (reported in the statistics).
#[derive(Debug, Default)]
pub struct HandoffCounters {
    /// Commands the loop could not take in time (dropped by the I/O thread).
    pub commands_dropped: AtomicU64,
    /// Events that did not fit the event queue.
    pub events_dropped: AtomicU64,
    /// Snapshots skipped because no buffer was free.
    pub snapshots_skipped: AtomicU64,
    /// Plan commands that did not fit.
    pub plan_commands_dropped: AtomicU64,
    /// Publishing or answering failed in the I/O thread.
    pub io_errors: AtomicU64,
}

/// Everything the two threads share.
pub struct Handoff {
    /// I/O → loop.
    pub commands: ArrayQueue<CeaCommand>,
    /// I/O → loop (newest wins).
    pub sensors: ArrayQueue<SensorFrame>,
    /// I/O → loop.
    pub config_responses: ArrayQueue<ActionConfigResponse>,
    /// Loop → I/O.
    pub events: ArrayQueue<CeaEvent>,
    /// Loop → I/O.
    pub plan_commands: ArrayQueue<PlanCommand>,
    /// Loop → I/O (newest wins).
    pub motor: ArrayQueue<MotorCommand>,
    /// Loop → I/O (newest wins).
    pub stats: ArrayQueue<LoopStats>,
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
    /// Allocates every queue and buffer.
    pub fn new() -> Handoff {
        let handoff = Handoff {
            commands: ArrayQueue::new(COMMAND_QUEUE),
            sensors: ArrayQueue::new(SENSOR_QUEUE),
            config_responses: ArrayQueue::new(CONFIG_POOL * 2),
            events: ArrayQueue::new(EVENT_QUEUE),
            plan_commands: ArrayQueue::new(PLAN_COMMAND_QUEUE),
            motor: ArrayQueue::new(MOTOR_QUEUE),
            stats: ArrayQueue::new(2),
            snapshots_full: ArrayQueue::new(SNAPSHOT_POOL),
            snapshots_free: ArrayQueue::new(SNAPSHOT_POOL),
            info_full: ArrayQueue::new(INFO_POOL),
            info_free: ArrayQueue::new(INFO_POOL),
            config_full: ArrayQueue::new(CONFIG_POOL),
            config_free: ArrayQueue::new(CONFIG_POOL),
            stop: AtomicBool::new(false),
            counters: HandoffCounters::default(),
        };
        for _ in 0..SNAPSHOT_POOL {
            let _ = handoff.snapshots_free.push(StmSnapshot::new_boxed());
        }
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

    /// Loop side: writes the STM into a free snapshot buffer and hands it over.
    pub fn publish_snapshot(&self, stm: &Stm, sequence: u64, tick: u64, now_ns: u64) {
        let Some(mut buffer) = self.snapshots_free.pop() else {
            self.counters.snapshots_skipped.fetch_add(1, Ordering::Relaxed);
            return;
        };
        stm.write_snapshot(as_uninit(&mut buffer), sequence, tick, now_ns);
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
/// them to `spoac ltm`; answers come back through the handoff.
pub struct HandoffConfigSource {
    handoff: Arc<Handoff>,
}

impl HandoffConfigSource {
    /// Over `handoff`.
    pub fn new(handoff: Arc<Handoff>) -> Self {
        HandoffConfigSource { handoff }
    }
}

impl ConfigSource for HandoffConfigSource {
    fn request(&mut self, request_id: u64, oac: &OacInstance, stm: &Stm) -> bool {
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
}
