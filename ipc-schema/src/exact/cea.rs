//! The executive's topics: [`CeaCommand`] (`cea/commands`), [`CeaEvent`]
//! (`cea/events`) and [`LoopStats`] (`cea/stats`).

use core::mem::offset_of;

use super::common::{ACTION_OUTCOME, FAILURE_REASON, NAME, OAC, action_outcome, failure_reason};
use super::layout::{Prim, Shape, Ty, field, shape, tags};
use super::{Fault, Part, Reader, Writer, exact_bytes_by_value};
use crate::cea::{CeaCommand, CeaCommandKind, CeaEvent, CeaEventKind, LATENESS_BUCKETS, LoopStats};
use crate::name::Name;
use crate::oac::OacInstance;

tags!(
    CEA_COMMAND_KIND,
    cea_command_kind,
    CeaCommandKind { StartAction, InjectAction, StopAction, TaskComplete, Pause, Unpause, Reset, Assume }
);

tags!(
    CEA_EVENT_KIND,
    cea_event_kind,
    CeaEventKind {
        ActionStarting,
        ActionStarted,
        ActionFinished,
        ActionStopped,
        TaskCompleted,
        Paused,
        Unpaused,
        Resetted,
        QueueFull,
        CommandRejected,
        QueueEmpty,
        ActionQueued,
    }
);

const COMMAND_SHAPE: Shape = shape!(
    CeaCommand,
    "CeaCommand",
    [
        field!(CeaCommand, sequence, Ty::Prim(Prim::U64)),
        field!(CeaCommand, kind, Ty::Enum(&CEA_COMMAND_KIND)),
        field!(CeaCommand, action, OAC),
    ]
);

const EVENT_SHAPE: Shape = shape!(
    CeaEvent,
    "CeaEvent",
    [
        field!(CeaEvent, sequence, Ty::Prim(Prim::U64)),
        field!(CeaEvent, tick, Ty::Prim(Prim::U64)),
        field!(CeaEvent, timestamp_ns, Ty::Prim(Prim::U64)),
        field!(CeaEvent, kind, Ty::Enum(&CEA_EVENT_KIND)),
        field!(CeaEvent, outcome, Ty::Enum(&ACTION_OUTCOME)),
        field!(CeaEvent, reason, Ty::Enum(&FAILURE_REASON)),
        field!(CeaEvent, queue_len, Ty::Prim(Prim::U32)),
        field!(CeaEvent, action, OAC),
        field!(CeaEvent, detail, NAME),
    ]
);

const U64: Ty = Ty::Prim(Prim::U64);

const STATS_SHAPE: Shape = shape!(
    LoopStats,
    "LoopStats",
    [
        field!(LoopStats, period_ns, U64),
        field!(LoopStats, ticks, U64),
        field!(LoopStats, overruns, U64),
        field!(LoopStats, missed_deadlines, U64),
        field!(LoopStats, loop_allocations, U64),
        field!(LoopStats, tick_ns_p50, U64),
        field!(LoopStats, tick_ns_p99, U64),
        field!(LoopStats, tick_ns_p999, U64),
        field!(LoopStats, tick_ns_max, U64),
        field!(LoopStats, lateness_ns_p50, U64),
        field!(LoopStats, lateness_ns_p99, U64),
        field!(LoopStats, lateness_ns_p999, U64),
        field!(LoopStats, lateness_ns_max, U64),
        field!(LoopStats, queue_overflows, U64),
        field!(LoopStats, realtime_scheduling, Ty::Prim(Prim::Bool)),
        field!(LoopStats, memory_locked, Ty::Prim(Prim::Bool)),
        field!(LoopStats, lateness_buckets, Ty::Array(LATENESS_BUCKETS, &U64)),
    ]
);

impl Part for CeaCommand {
    const SHAPE: &'static Shape = &COMMAND_SHAPE;

    fn write(&self, w: &mut Writer<'_>, at: usize) {
        w.u64(at + offset_of!(CeaCommand, sequence), self.sequence);
        w.u32(at + offset_of!(CeaCommand, kind), self.kind as u32);
        self.action.write(w, at + offset_of!(CeaCommand, action));
    }

    fn read(r: &Reader<'_>, at: usize) -> Result<CeaCommand, Fault> {
        Ok(CeaCommand {
            sequence: r.u64(at + offset_of!(CeaCommand, sequence)),
            kind: r.tag(at + offset_of!(CeaCommand, kind), &CEA_COMMAND_KIND, cea_command_kind)?,
            action: OacInstance::read(r, at + offset_of!(CeaCommand, action))?,
        })
    }
}
exact_bytes_by_value!(CeaCommand, "spoac.v1.CeaCommand");

impl Part for CeaEvent {
    const SHAPE: &'static Shape = &EVENT_SHAPE;

    fn write(&self, w: &mut Writer<'_>, at: usize) {
        w.u64(at + offset_of!(CeaEvent, sequence), self.sequence);
        w.u64(at + offset_of!(CeaEvent, tick), self.tick);
        w.u64(at + offset_of!(CeaEvent, timestamp_ns), self.timestamp_ns);
        w.u32(at + offset_of!(CeaEvent, kind), self.kind as u32);
        w.u32(at + offset_of!(CeaEvent, outcome), self.outcome as u32);
        w.u32(at + offset_of!(CeaEvent, reason), self.reason as u32);
        w.u32(at + offset_of!(CeaEvent, queue_len), self.queue_len);
        self.action.write(w, at + offset_of!(CeaEvent, action));
        self.detail.write(w, at + offset_of!(CeaEvent, detail));
    }

    fn read(r: &Reader<'_>, at: usize) -> Result<CeaEvent, Fault> {
        Ok(CeaEvent {
            sequence: r.u64(at + offset_of!(CeaEvent, sequence)),
            tick: r.u64(at + offset_of!(CeaEvent, tick)),
            timestamp_ns: r.u64(at + offset_of!(CeaEvent, timestamp_ns)),
            kind: r.tag(at + offset_of!(CeaEvent, kind), &CEA_EVENT_KIND, cea_event_kind)?,
            outcome: r.tag(at + offset_of!(CeaEvent, outcome), &ACTION_OUTCOME, action_outcome)?,
            reason: r.tag(at + offset_of!(CeaEvent, reason), &FAILURE_REASON, failure_reason)?,
            queue_len: r.u32(at + offset_of!(CeaEvent, queue_len)),
            action: OacInstance::read(r, at + offset_of!(CeaEvent, action))?,
            detail: Name::read(r, at + offset_of!(CeaEvent, detail))?,
        })
    }
}
exact_bytes_by_value!(CeaEvent, "spoac.v1.CeaEvent");

impl Part for LoopStats {
    const SHAPE: &'static Shape = &STATS_SHAPE;

    fn write(&self, w: &mut Writer<'_>, at: usize) {
        w.u64(at + offset_of!(LoopStats, period_ns), self.period_ns);
        w.u64(at + offset_of!(LoopStats, ticks), self.ticks);
        w.u64(at + offset_of!(LoopStats, overruns), self.overruns);
        w.u64(at + offset_of!(LoopStats, missed_deadlines), self.missed_deadlines);
        w.u64(at + offset_of!(LoopStats, loop_allocations), self.loop_allocations);
        w.u64(at + offset_of!(LoopStats, tick_ns_p50), self.tick_ns_p50);
        w.u64(at + offset_of!(LoopStats, tick_ns_p99), self.tick_ns_p99);
        w.u64(at + offset_of!(LoopStats, tick_ns_p999), self.tick_ns_p999);
        w.u64(at + offset_of!(LoopStats, tick_ns_max), self.tick_ns_max);
        w.u64(at + offset_of!(LoopStats, lateness_ns_p50), self.lateness_ns_p50);
        w.u64(at + offset_of!(LoopStats, lateness_ns_p99), self.lateness_ns_p99);
        w.u64(at + offset_of!(LoopStats, lateness_ns_p999), self.lateness_ns_p999);
        w.u64(at + offset_of!(LoopStats, lateness_ns_max), self.lateness_ns_max);
        w.u64(at + offset_of!(LoopStats, queue_overflows), self.queue_overflows);
        w.bool(at + offset_of!(LoopStats, realtime_scheduling), self.realtime_scheduling);
        w.bool(at + offset_of!(LoopStats, memory_locked), self.memory_locked);
        let buckets_at = at + offset_of!(LoopStats, lateness_buckets);
        for (i, count) in self.lateness_buckets.iter().enumerate() {
            w.u64(buckets_at + 8 * i, *count);
        }
    }

    fn read(r: &Reader<'_>, at: usize) -> Result<LoopStats, Fault> {
        let buckets_at = at + offset_of!(LoopStats, lateness_buckets);
        Ok(LoopStats {
            period_ns: r.u64(at + offset_of!(LoopStats, period_ns)),
            ticks: r.u64(at + offset_of!(LoopStats, ticks)),
            overruns: r.u64(at + offset_of!(LoopStats, overruns)),
            missed_deadlines: r.u64(at + offset_of!(LoopStats, missed_deadlines)),
            loop_allocations: r.u64(at + offset_of!(LoopStats, loop_allocations)),
            tick_ns_p50: r.u64(at + offset_of!(LoopStats, tick_ns_p50)),
            tick_ns_p99: r.u64(at + offset_of!(LoopStats, tick_ns_p99)),
            tick_ns_p999: r.u64(at + offset_of!(LoopStats, tick_ns_p999)),
            tick_ns_max: r.u64(at + offset_of!(LoopStats, tick_ns_max)),
            lateness_ns_p50: r.u64(at + offset_of!(LoopStats, lateness_ns_p50)),
            lateness_ns_p99: r.u64(at + offset_of!(LoopStats, lateness_ns_p99)),
            lateness_ns_p999: r.u64(at + offset_of!(LoopStats, lateness_ns_p999)),
            lateness_ns_max: r.u64(at + offset_of!(LoopStats, lateness_ns_max)),
            queue_overflows: r.u64(at + offset_of!(LoopStats, queue_overflows)),
            realtime_scheduling: r.bool(at + offset_of!(LoopStats, realtime_scheduling))?,
            memory_locked: r.bool(at + offset_of!(LoopStats, memory_locked))?,
            lateness_buckets: core::array::from_fn(|i| r.u64(buckets_at + 8 * i)),
        })
    }
}
exact_bytes_by_value!(LoopStats, "spoac.v2.LoopStats");
