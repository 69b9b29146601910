//! The planner's topics: [`PlanCommand`] (`plan/commands`) and [`PlannerEvent`]
//! (`plan/events`).

use core::mem::offset_of;

use super::common::{ACTION_OUTCOME, FAILURE_REASON, OAC, TEXT, action_outcome, failure_reason};
use super::layout::{Prim, Shape, Ty, field, shape, tags};
use super::{Fault, Part, Reader, Writer, exact_bytes_by_value};
use crate::name::Text;
use crate::oac::OacInstance;
use crate::plan::{PlanCommand, PlanCommandKind, PlannerEvent, PlannerEventKind};

tags!(
    PLAN_COMMAND_KIND,
    plan_command_kind,
    PlanCommandKind { SetGoal, UpdateState, ActionFinished, StartPlan, StopPlan, ResetState, LoadScenario, SetPolicy }
);

tags!(
    PLANNER_EVENT_KIND,
    planner_event_kind,
    PlannerEventKind { GoalSet, PlanFound, StepSent, Replanned, GoalReached, GoalUnreachable, PlanStopped }
);

const COMMAND_SHAPE: Shape = shape!(
    PlanCommand,
    "PlanCommand",
    [
        field!(PlanCommand, sequence, Ty::Prim(Prim::U64)),
        field!(PlanCommand, kind, Ty::Enum(&PLAN_COMMAND_KIND)),
        field!(PlanCommand, outcome, Ty::Enum(&ACTION_OUTCOME)),
        field!(PlanCommand, reason, Ty::Enum(&FAILURE_REASON)),
        field!(PlanCommand, action, OAC),
        field!(PlanCommand, text, TEXT),
    ]
);

const EVENT_SHAPE: Shape = shape!(
    PlannerEvent,
    "PlannerEvent",
    [
        field!(PlannerEvent, sequence, Ty::Prim(Prim::U64)),
        field!(PlannerEvent, timestamp_ns, Ty::Prim(Prim::U64)),
        field!(PlannerEvent, kind, Ty::Enum(&PLANNER_EVENT_KIND)),
        field!(PlannerEvent, step_index, Ty::Prim(Prim::U32)),
        field!(PlannerEvent, plan_length, Ty::Prim(Prim::U32)),
        field!(PlannerEvent, replans, Ty::Prim(Prim::U32)),
        field!(PlannerEvent, search_ns, Ty::Prim(Prim::U64)),
        field!(PlannerEvent, action, OAC),
        field!(PlannerEvent, text, TEXT),
    ]
);

impl Part for PlanCommand {
    const SHAPE: &'static Shape = &COMMAND_SHAPE;

    fn write(&self, w: &mut Writer<'_>, at: usize) {
        w.u64(at + offset_of!(PlanCommand, sequence), self.sequence);
        w.u32(at + offset_of!(PlanCommand, kind), self.kind as u32);
        w.u32(at + offset_of!(PlanCommand, outcome), self.outcome as u32);
        w.u32(at + offset_of!(PlanCommand, reason), self.reason as u32);
        self.action.write(w, at + offset_of!(PlanCommand, action));
        self.text.write(w, at + offset_of!(PlanCommand, text));
    }

    fn read(r: &Reader<'_>, at: usize) -> Result<PlanCommand, Fault> {
        Ok(PlanCommand {
            sequence: r.u64(at + offset_of!(PlanCommand, sequence)),
            kind: r.tag(at + offset_of!(PlanCommand, kind), &PLAN_COMMAND_KIND, plan_command_kind)?,
            outcome: r.tag(at + offset_of!(PlanCommand, outcome), &ACTION_OUTCOME, action_outcome)?,
            reason: r.tag(at + offset_of!(PlanCommand, reason), &FAILURE_REASON, failure_reason)?,
            action: OacInstance::read(r, at + offset_of!(PlanCommand, action))?,
            text: Text::read(r, at + offset_of!(PlanCommand, text))?,
        })
    }
}
exact_bytes_by_value!(PlanCommand, "spoac.v1.PlanCommand");

impl Part for PlannerEvent {
    const SHAPE: &'static Shape = &EVENT_SHAPE;

    fn write(&self, w: &mut Writer<'_>, at: usize) {
        w.u64(at + offset_of!(PlannerEvent, sequence), self.sequence);
        w.u64(at + offset_of!(PlannerEvent, timestamp_ns), self.timestamp_ns);
        w.u32(at + offset_of!(PlannerEvent, kind), self.kind as u32);
        w.u32(at + offset_of!(PlannerEvent, step_index), self.step_index);
        w.u32(at + offset_of!(PlannerEvent, plan_length), self.plan_length);
        w.u32(at + offset_of!(PlannerEvent, replans), self.replans);
        w.u64(at + offset_of!(PlannerEvent, search_ns), self.search_ns);
        self.action.write(w, at + offset_of!(PlannerEvent, action));
        self.text.write(w, at + offset_of!(PlannerEvent, text));
    }

    fn read(r: &Reader<'_>, at: usize) -> Result<PlannerEvent, Fault> {
        Ok(PlannerEvent {
            sequence: r.u64(at + offset_of!(PlannerEvent, sequence)),
            timestamp_ns: r.u64(at + offset_of!(PlannerEvent, timestamp_ns)),
            kind: r.tag(at + offset_of!(PlannerEvent, kind), &PLANNER_EVENT_KIND, planner_event_kind)?,
            step_index: r.u32(at + offset_of!(PlannerEvent, step_index)),
            plan_length: r.u32(at + offset_of!(PlannerEvent, plan_length)),
            replans: r.u32(at + offset_of!(PlannerEvent, replans)),
            search_ns: r.u64(at + offset_of!(PlannerEvent, search_ns)),
            action: OacInstance::read(r, at + offset_of!(PlannerEvent, action))?,
            text: Text::read(r, at + offset_of!(PlannerEvent, text))?,
        })
    }
}
exact_bytes_by_value!(PlannerEvent, "spoac.v2.PlannerEvent");
