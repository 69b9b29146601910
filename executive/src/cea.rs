//! The Central Executive Agent (thesis 3.2.3, 4.5): one [`Cea::tick`] is one
//! period of the 30 Hz loop (DESIGN.md section 4), without any IPC — the process
//! adapter (`service`) feeds it commands and sensor frames and takes its events,
//! motor command and snapshot; a test steps it together with the simulated world.
//!
//! Phases of a tick: (1) apply the commands that arrived; (2) perception handlers
//! turn the newest sensor frame into STM; controllers observe; (3) tick the running
//! action — finished or failed → event, a yield puts the sub-OAC in front of the
//! queue and suspends the parent until the sub-OAC ends; (4) with nothing running:
//! take the queue front, `actionStarting` to the controllers (veto, replace,
//! inject), ask long-term memory for the configuration (the answer is polled,
//! never waited for; no answer within [`LTM_TIMEOUT_TICKS`] fails the OAC), then
//! instantiate the skill → `actionStarted`; with an empty queue the controllers are
//! asked for instructions.
//!
//! Never allocates after [`Cea::new`], never blocks, every loop is bounded.

use spoac_ipc_schema::{
    ActionConfigResponse, ActionOutcome, CeaCommand, CeaCommandKind, CeaEvent, CeaEventKind, CeaInfoResponse,
    ConfigStatus, FailureReason, MotorCommand, Name, OacInstance, PlanCommand, SensorFrame,
};
use spoac_memory::Stm;
use spoac_skills::{Action, ActionContext, Skill, Status};

use crate::assume::Assumption;
use crate::controllers::{
    ActivityController, Controller, Instructions, MAX_CONTROLLERS, Placement, Verdict, View, WantedObjects,
};
use crate::fixed::FixedVec;
use crate::queue::OacQueue;

/// Nesting of OACs through yields (a super-OAC and its sub-OACs).
pub const MAX_YIELD_DEPTH: usize = 4;
/// Ticks the executive waits for long-term memory's configuration (1 s at 30 Hz).
pub const LTM_TIMEOUT_TICKS: u64 = 30;
/// Ticks without a sensor frame after which running actions are failed and the
/// robot is held (0.5 s at 30 Hz).
pub const SENSOR_TIMEOUT_TICKS: u64 = 15;
/// Events one tick can emit.
pub const MAX_EVENTS_PER_TICK: usize = 64;
/// Instance ids the executive assigns (yields, controllers) start here, far from
/// the planner's.
pub const EXECUTIVE_INSTANCE_BASE: u64 = 1 << 62;

/// The robot's perception, run in the loop (the perception handler chain).
pub trait Perception {
    /// Start-up and reset: create the objects that exist from the start (self, hands, workspaces).
    fn start(&mut self, stm: &mut Stm, now_ns: u64);
    /// One frame of sensor data into STM.
    fn perceive(&mut self, frame: &SensorFrame, stm: &mut Stm, now_ns: u64);
}

/// Where OAC configurations come from (long-term memory): asked from the loop,
/// answered later.
pub trait ConfigSource {
    /// Starts a getActionConfig for `oac` with the parameter objects' (and `self`'s)
    /// data from `stm`, at the loop's `now_ns` (its clock: wall or virtual);
    /// `false` when no request can be taken now (retried next tick).
    fn request(&mut self, request_id: u64, oac: &OacInstance, stm: &Stm, now_ns: u64) -> bool;
    /// An answer, if one arrived.
    fn poll(&mut self) -> Option<ActionConfigResponse>;
    /// Whether the source is known to be gone (no long-term memory process is
    /// serving): an OAC waiting for its configuration then keeps waiting instead
    /// of failing with `LtmTimeout`; the source sends the request again when it is back.
    fn absent(&self) -> bool {
        false
    }
}

/// Counters of what the executive refused or dropped.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct CeaCounters {
    /// Start/inject/yield refused because the queue was full.
    pub queue_overflows: u64,
    /// Events that did not fit the per-tick buffer (their sequence numbers are skipped).
    pub events_dropped: u64,
    /// Controller instructions that did not fit.
    pub instruction_overflows: u64,
    /// Configuration answers for no waiting OAC (late, after a timeout or stop).
    pub stale_configs: u64,
    /// Ticks on which no configuration request could be sent.
    pub config_backpressure: u64,
    /// Configuration deadlines extended because long-term memory was gone.
    pub ltm_waits: u64,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Phase {
    Configuring { request_id: u64, deadline_tick: u64 },
    Running,
    WaitingForSub { sub_instance: u64 },
}

#[derive(Debug)]
struct Frame {
    oac: OacInstance,
    skill: Option<Skill>,
    phase: Phase,
}

/// What one tick gets from outside.
#[derive(Debug, Clone, Copy)]
pub struct TickInput<'a> {
    /// Commands received since the last tick, oldest first.
    pub commands: &'a [CeaCommand],
    /// The newest sensor frame, if a new one arrived.
    pub sensors: Option<&'a SensorFrame>,
    /// Monotonic time of the tick (ns).
    pub now_ns: u64,
}

/// The executive.
pub struct Cea<P: Perception, C: ConfigSource> {
    stm: Stm,
    perception: P,
    config: C,
    controllers: [Option<Controller>; MAX_CONTROLLERS],
    queue: OacQueue,
    stack: [Option<Frame>; MAX_YIELD_DEPTH],
    depth: usize,
    paused: bool,
    /// `QueueEmpty` was published since the executive last had work: it goes
    /// out when the queue becomes empty, not on every idle tick.
    idle_announced: bool,
    tick: u64,
    now_ns: u64,
    event_sequence: u64,
    next_instance: u64,
    next_request: u64,
    events: FixedVec<CeaEvent, MAX_EVENTS_PER_TICK>,
    dispatched: usize,
    instructions: Instructions,
    plan_commands: FixedVec<PlanCommand, { crate::controllers::MAX_PLAN_COMMANDS_PER_TICK }>,
    sensors: SensorFrame,
    last_sensor_tick: Option<u64>,
    motor: MotorCommand,
    counters: CeaCounters,
    /// Set when a sub-OAC's end resumed its parent during this tick.
    parent_resumed: bool,
    /// What the planner's unreachable goal names (shown to the controllers).
    wanted: WantedObjects,
}

impl<P: Perception, C: ConfigSource> core::fmt::Debug for Cea<P, C> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Cea").field("tick", &self.tick).field("queue", &self.queue).field("depth", &self.depth).finish()
    }
}

impl<P: Perception, C: ConfigSource> Cea<P, C> {
    /// An executive with the given STM, perception, configuration source and
    /// controllers (at most [`MAX_CONTROLLERS`]; extra ones are refused).
    pub fn new(
        mut stm: Stm,
        mut perception: P,
        config: C,
        controllers: impl IntoIterator<Item = Controller>,
        now_ns: u64,
    ) -> Result<Self, TooManyControllers> {
        let mut slots: [Option<Controller>; MAX_CONTROLLERS] = [const { None }; MAX_CONTROLLERS];
        for (i, controller) in controllers.into_iter().enumerate() {
            *slots.get_mut(i).ok_or(TooManyControllers)? = Some(controller);
        }
        perception.start(&mut stm, now_ns);
        Ok(Cea {
            stm,
            perception,
            config,
            controllers: slots,
            queue: OacQueue::default(),
            stack: [const { None }; MAX_YIELD_DEPTH],
            depth: 0,
            paused: false,
            idle_announced: false,
            tick: 0,
            now_ns,
            event_sequence: 0,
            next_instance: EXECUTIVE_INSTANCE_BASE,
            next_request: 1,
            events: FixedVec::default(),
            dispatched: 0,
            instructions: Instructions::default(),
            plan_commands: FixedVec::default(),
            sensors: SensorFrame::EMPTY,
            last_sensor_tick: None,
            motor: MotorCommand::HOLD,
            counters: CeaCounters::default(),
            parent_resumed: false,
            wanted: WantedObjects::default(),
        })
    }

    /// The objects the planner's goal names while the planner reports it
    /// unreachable, empty otherwise (the I/O thread follows `plan/events`).
    pub fn set_wanted(&mut self, wanted: WantedObjects) {
        self.wanted = wanted;
    }

    /// See [`Cea::set_wanted`].
    pub fn wanted(&self) -> &WantedObjects {
        &self.wanted
    }

    /// One period of the loop.
    pub fn tick(&mut self, input: TickInput<'_>) {
        self.tick += 1;
        self.now_ns = input.now_ns;
        self.events.clear();
        self.dispatched = 0;
        self.plan_commands.clear();
        self.motor.tick = self.tick;
        // One command per tick; a receiver (the recorder) counts gaps in it.
        self.motor.sequence += 1;

        // (1) commands
        for command in input.commands {
            self.apply_command(command);
        }
        // (2) perception, then instincts
        if let Some(frame) = input.sensors {
            self.sensors = *frame;
            self.last_sensor_tick = Some(self.tick);
            self.perception.perceive(frame, &mut self.stm, self.now_ns);
        }
        let running = self.running().copied();
        for controller in self.controllers.iter_mut().flatten() {
            controller.observe(&mut self.stm, running.as_ref(), self.now_ns, &mut self.instructions);
        }
        self.dispatch_and_apply();
        // (3) the running action
        if !self.paused {
            if self.sensors_fresh() {
                self.parent_resumed = false;
                self.tick_top();
                if self.parent_resumed {
                    // A sub-OAC ended and its parent took over again: let the parent
                    // act (yield its next sub-OAC) on this tick, not the next.
                    self.parent_resumed = false;
                    self.tick_top();
                }
            } else {
                self.fail_running_for_lost_sensors();
            }
        }
        // (4) the next action
        if !self.paused {
            self.poll_config();
            if self.can_start_next() {
                self.start_next();
                self.poll_config();
            }
        }
        self.dispatch_and_apply();
        // What the controllers put on the queue in answer to this tick's events (a
        // look-around after an arrival) starts now, not a tick later.
        if !self.paused && self.can_start_next() {
            self.start_next();
            self.poll_config();
            self.dispatch_and_apply();
        }
        if self.depth != 0 || !self.queue.is_empty() {
            self.idle_announced = false;
        }
        if self.depth == 0 && self.queue.is_empty() && !self.paused {
            self.ask_for_instructions();
            // An answer (an exploration move) starts now, too.
            if self.can_start_next() {
                self.start_next();
                self.poll_config();
                self.dispatch_and_apply();
            }
        }
        if !self.sensors_fresh() {
            self.hold_motors();
        }
    }

    fn sensors_fresh(&self) -> bool {
        self.last_sensor_tick.is_some_and(|t| self.tick - t <= SENSOR_TIMEOUT_TICKS)
    }

    fn hold_motors(&mut self) {
        let (sequence, tick) = (self.motor.sequence, self.motor.tick);
        self.motor = MotorCommand::HOLD;
        self.motor.sequence = sequence;
        self.motor.tick = tick;
    }

    // --- commands --------------------------------------------------------

    fn assign_id(&mut self, mut oac: OacInstance) -> OacInstance {
        if oac.instance_id == 0 {
            oac.instance_id = self.next_instance;
            self.next_instance += 1;
        }
        oac
    }

    fn enqueue(&mut self, placement: Placement, oac: OacInstance) -> bool {
        let oac = self.assign_id(oac);
        let result = match placement {
            Placement::Inject => self.queue.push_front(oac),
            Placement::Enqueue => self.queue.push_back(oac),
        };
        match result {
            Ok(()) => {
                self.idle_announced = false;
                self.emit(CeaEventKind::ActionQueued, oac, ActionOutcome::None, FailureReason::None);
                true
            }
            Err(_) => {
                self.counters.queue_overflows += 1;
                self.emit(CeaEventKind::QueueFull, oac, ActionOutcome::None, FailureReason::QueueFull);
                false
            }
        }
    }

    fn apply_command(&mut self, command: &CeaCommand) {
        match command.kind {
            CeaCommandKind::StartAction | CeaCommandKind::InjectAction if command.action.is_none() => {
                self.emit(
                    CeaEventKind::CommandRejected,
                    command.action,
                    ActionOutcome::None,
                    FailureReason::InvalidCommand,
                );
            }
            CeaCommandKind::StartAction => {
                self.enqueue(Placement::Enqueue, command.action);
            }
            CeaCommandKind::InjectAction => {
                self.enqueue(Placement::Inject, command.action);
            }
            CeaCommandKind::StopAction => self.stop(command.action),
            CeaCommandKind::TaskComplete => {
                self.emit(CeaEventKind::TaskCompleted, OacInstance::NONE, ActionOutcome::None, FailureReason::None);
            }
            CeaCommandKind::Pause => {
                if !self.paused {
                    self.paused = true;
                    self.with_top_skill(|skill, ctx| skill.pause(ctx));
                    self.emit(CeaEventKind::Paused, OacInstance::NONE, ActionOutcome::None, FailureReason::None);
                }
            }
            CeaCommandKind::Unpause => {
                if self.paused {
                    self.paused = false;
                    self.with_top_skill(|skill, ctx| skill.resume(ctx));
                    self.emit(CeaEventKind::Unpaused, OacInstance::NONE, ActionOutcome::None, FailureReason::None);
                }
            }
            CeaCommandKind::Reset => self.reset(),
            CeaCommandKind::Assume => {
                let told = Assumption::of_command(&command.action);
                let written =
                    told.is_some_and(|a| self.stm.set(a.object.as_str(), a.key.as_str(), a.value, self.now_ns).is_ok());
                if !written {
                    self.emit(
                        CeaEventKind::CommandRejected,
                        command.action,
                        ActionOutcome::None,
                        FailureReason::InvalidCommand,
                    );
                }
            }
        }
    }

    fn stop(&mut self, target: OacInstance) {
        let id = target.instance_id;
        let position =
            self.stack[..self.depth].iter().position(|f| f.as_ref().is_some_and(|f| f.oac.instance_id == id));
        if let Some(position) = position {
            while self.depth > position {
                self.abort_top(FailureReason::Aborted);
            }
            self.notify_parent(id, ActionOutcome::Stopped, FailureReason::Aborted);
        } else if let Some(removed) = self.queue.remove(id) {
            self.emit(CeaEventKind::ActionStopped, removed, ActionOutcome::Stopped, FailureReason::Aborted);
        } else {
            self.emit(CeaEventKind::CommandRejected, target, ActionOutcome::None, FailureReason::InvalidCommand);
        }
    }

    fn reset(&mut self) {
        while self.depth > 0 {
            self.abort_top(FailureReason::Aborted);
        }
        self.queue.clear();
        self.stm.clear();
        self.perception.start(&mut self.stm, self.now_ns);
        for controller in self.controllers.iter_mut().flatten() {
            controller.reset();
        }
        self.paused = false;
        self.hold_motors();
        self.emit(CeaEventKind::Resetted, OacInstance::NONE, ActionOutcome::None, FailureReason::None);
    }

    // --- the running action ------------------------------------------------

    fn top(&mut self) -> Option<&mut Frame> {
        self.depth.checked_sub(1).and_then(|i| self.stack[i].as_mut())
    }

    /// The innermost OAC that has started (running, configuring or waiting for its sub-OAC).
    pub fn running(&self) -> Option<&OacInstance> {
        self.depth.checked_sub(1).and_then(|i| self.stack[i].as_ref()).map(|f| &f.oac)
    }

    fn with_top_skill(&mut self, f: impl FnOnce(&mut Skill, &mut ActionContext<'_>)) {
        let Some(index) = self.depth.checked_sub(1) else { return };
        let Some(frame) = self.stack[index].as_mut() else { return };
        let Some(skill) = frame.skill.as_mut() else { return };
        let mut ctx = ActionContext {
            stm: &mut self.stm,
            sensors: &self.sensors,
            motor: &mut self.motor,
            now_ns: self.now_ns,
            tick: self.tick,
        };
        f(skill, &mut ctx);
    }

    fn tick_top(&mut self) {
        let Some(frame) = self.top() else { return };
        match frame.phase {
            Phase::Configuring { request_id, deadline_tick } => {
                if self.tick > deadline_tick {
                    // An answer that came in with the deadline still counts.
                    self.poll_config();
                    if self.top().is_some_and(|f| f.phase_request() == Some(request_id)) {
                        if self.config.absent() {
                            // Long-term memory is gone: the source asks again when it
                            // is back; the OAC waits (running ones are not affected).
                            self.counters.ltm_waits += 1;
                            let deadline_tick = self.tick + LTM_TIMEOUT_TICKS;
                            if let Some(frame) = self.top() {
                                frame.phase = Phase::Configuring { request_id, deadline_tick };
                            }
                        } else {
                            self.finish_top(ActionOutcome::Failed, FailureReason::LtmTimeout);
                        }
                    }
                }
            }
            Phase::WaitingForSub { sub_instance } => {
                // The sub-OAC was taken out of the queue (stopped) before it started.
                if !self.queue.contains(sub_instance) {
                    self.notify_parent(sub_instance, ActionOutcome::Stopped, FailureReason::Aborted);
                }
            }
            Phase::Running => {
                let mut status = Status::Running;
                self.with_top_skill(|skill, ctx| status = skill.tick(ctx));
                match status {
                    Status::Running => {}
                    Status::Succeeded => self.finish_top(ActionOutcome::Succeeded, FailureReason::None),
                    Status::Failed(reason) => self.finish_top(ActionOutcome::Failed, reason),
                    Status::Yield(sub) => self.yield_to(sub),
                }
            }
        }
    }

    fn yield_to(&mut self, sub: OacInstance) {
        let sub = self.assign_id(sub);
        if self.depth == MAX_YIELD_DEPTH {
            self.with_top_skill(|skill, _| {
                skill.sub_oac_finished(ActionOutcome::Failed, FailureReason::InvalidCommand)
            });
            return;
        }
        if self.enqueue(Placement::Inject, sub) {
            if let Some(frame) = self.top() {
                frame.phase = Phase::WaitingForSub { sub_instance: sub.instance_id };
            }
        } else {
            self.with_top_skill(|skill, _| skill.sub_oac_finished(ActionOutcome::Failed, FailureReason::QueueFull));
        }
    }

    /// Ends the innermost OAC by itself (finished or failed) and resumes its parent.
    fn finish_top(&mut self, outcome: ActionOutcome, reason: FailureReason) {
        let Some(frame) = self.pop_frame() else { return };
        self.emit(CeaEventKind::ActionFinished, frame.oac, outcome, reason);
        self.notify_parent(frame.oac.instance_id, outcome, reason);
    }

    fn abort_top(&mut self, reason: FailureReason) {
        self.with_top_skill(|skill, ctx| skill.abort(ctx));
        if let Some(frame) = self.pop_frame() {
            self.emit(CeaEventKind::ActionStopped, frame.oac, ActionOutcome::Stopped, reason);
        }
    }

    fn pop_frame(&mut self) -> Option<Frame> {
        let index = self.depth.checked_sub(1)?;
        self.depth = index;
        self.stack[index].take()
    }

    fn notify_parent(&mut self, sub_instance: u64, outcome: ActionOutcome, reason: FailureReason) {
        let waiting = self.top().is_some_and(|f| f.phase == Phase::WaitingForSub { sub_instance });
        if waiting {
            if let Some(frame) = self.top() {
                frame.phase = Phase::Running;
            }
            self.parent_resumed = true;
            self.with_top_skill(|skill, _| skill.sub_oac_finished(outcome, reason));
        }
    }

    fn fail_running_for_lost_sensors(&mut self) {
        if self.top().is_some_and(|f| f.phase == Phase::Running) {
            self.with_top_skill(|skill, ctx| skill.abort(ctx));
            self.finish_top(ActionOutcome::Failed, FailureReason::SensorsLost);
        }
    }

    // --- starting the next action ------------------------------------------

    fn can_start_next(&mut self) -> bool {
        let top_idle = match self.top() {
            None => true,
            Some(frame) => matches!(frame.phase, Phase::WaitingForSub { .. }),
        };
        top_idle && !self.queue.is_empty() && self.sensors_fresh()
    }

    fn start_next(&mut self) {
        if self.depth == MAX_YIELD_DEPTH {
            return;
        }
        let Some(mut oac) = self.queue.pop_front() else { return };
        self.emit(CeaEventKind::ActionStarting, oac, ActionOutcome::None, FailureReason::None);
        let injected_before = self.instructions.oacs.len();
        let mut verdict = Verdict::Proceed;
        {
            let view = View {
                stm: &self.stm,
                now_ns: self.now_ns,
                tick: self.tick,
                running: None,
                queue: &self.queue,
                wanted: &self.wanted,
            };
            for controller in self.controllers.iter_mut().flatten() {
                match controller.action_starting(&oac, &view, &mut self.instructions) {
                    Verdict::Proceed => {}
                    other => {
                        verdict = other;
                        break;
                    }
                }
            }
        }
        match verdict {
            Verdict::Veto => {
                self.emit(CeaEventKind::ActionStopped, oac, ActionOutcome::Stopped, FailureReason::Vetoed);
                return;
            }
            Verdict::Replace(replacement) => {
                self.emit(CeaEventKind::ActionStopped, oac, ActionOutcome::Stopped, FailureReason::Vetoed);
                oac = self.assign_id(replacement);
                self.emit(CeaEventKind::ActionStarting, oac, ActionOutcome::None, FailureReason::None);
            }
            Verdict::Proceed => {}
        }
        if self.instructions.oacs.len() > injected_before {
            // A controller wants something else first: back to the front, behind it.
            if self.queue.push_front(oac).is_err() {
                self.counters.queue_overflows += 1;
                self.emit(CeaEventKind::QueueFull, oac, ActionOutcome::None, FailureReason::QueueFull);
            }
            return;
        }
        let request_id = self.next_request;
        if !self.config.request(request_id, &oac, &self.stm, self.now_ns) {
            self.counters.config_backpressure += 1;
            let _ = self.queue.push_front(oac); // it was just taken from there: room is guaranteed
            return;
        }
        self.next_request += 1;
        let deadline_tick = self.tick + LTM_TIMEOUT_TICKS;
        self.stack[self.depth] =
            Some(Frame { oac, skill: None, phase: Phase::Configuring { request_id, deadline_tick } });
        self.depth += 1;
    }

    fn poll_config(&mut self) {
        while let Some(response) = self.config.poll() {
            let waiting = self.top().is_some_and(|f| f.phase_request() == Some(response.request_id));
            if waiting {
                self.instantiate(&response);
            } else {
                self.counters.stale_configs += 1;
            }
        }
    }

    fn instantiate(&mut self, response: &ActionConfigResponse) {
        let failure = match response.status {
            ConfigStatus::UnknownOac => Some(FailureReason::UnknownOac),
            ConfigStatus::WrongArity => Some(FailureReason::WrongArity),
            ConfigStatus::TooLarge => Some(FailureReason::InvalidCommand),
            ConfigStatus::Matched | ConfigStatus::Default => None,
        };
        if let Some(reason) = failure {
            self.finish_top(ActionOutcome::Failed, reason);
            return;
        }
        let Some(skill) = Skill::for_action(response.action.as_str()) else {
            self.finish_top(ActionOutcome::Failed, FailureReason::UnknownAction);
            return;
        };
        let Some(index) = self.depth.checked_sub(1) else { return };
        let Some(frame) = self.stack[index].as_mut() else { return };
        frame.skill = Some(skill);
        frame.phase = Phase::Running;
        let oac = frame.oac;
        let mut started = Ok(());
        self.with_top_skill(|skill, ctx| started = skill.start(&oac, response, ctx));
        match started {
            Ok(()) => self.emit(CeaEventKind::ActionStarted, oac, ActionOutcome::None, FailureReason::None),
            Err(reason) => {
                self.emit(CeaEventKind::ActionStarted, oac, ActionOutcome::None, FailureReason::None);
                self.finish_top(ActionOutcome::Failed, reason);
            }
        }
    }

    // --- controllers ----------------------------------------------------------

    fn dispatch_and_apply(&mut self) {
        // Two rounds: events caused by applying instructions are dispatched once
        // more; what those cause waits for the next tick (bounded work).
        for _ in 0..2 {
            self.dispatch_events();
            self.apply_instructions();
        }
        self.dispatch_events();
    }

    fn dispatch_events(&mut self) {
        let running = self.running().copied();
        while self.dispatched < self.events.len() {
            let Some(event) = self.events.get(self.dispatched).copied() else { break };
            self.dispatched += 1;
            let view = View {
                stm: &self.stm,
                now_ns: self.now_ns,
                tick: self.tick,
                running: running.as_ref(),
                queue: &self.queue,
                wanted: &self.wanted,
            };
            for controller in self.controllers.iter_mut().flatten() {
                controller.on_event(&event, &view, &mut self.instructions);
            }
        }
    }

    fn apply_instructions(&mut self) {
        let instructions = core::mem::take(&mut self.instructions);
        self.counters.instruction_overflows += u64::from(instructions.overflows);
        // Injections go in front in reverse, so that the first asked for runs first.
        let oacs: FixedVec<(Placement, OacInstance), { crate::controllers::MAX_INSTRUCTIONS_PER_TICK }> =
            instructions.oacs;
        let mut injected: FixedVec<OacInstance, { crate::controllers::MAX_INSTRUCTIONS_PER_TICK }> =
            FixedVec::default();
        for (placement, oac) in oacs.iter() {
            match placement {
                Placement::Enqueue => {
                    self.enqueue(Placement::Enqueue, *oac);
                }
                Placement::Inject => {
                    let _ = injected.push(*oac);
                }
            }
        }
        let injected_count = injected.len();
        for i in (0..injected_count).rev() {
            if let Some(oac) = injected.get(i).copied() {
                self.enqueue(Placement::Inject, oac);
            }
        }
        for command in instructions.plan_commands.iter() {
            if self.plan_commands.push(*command).is_err() {
                self.counters.instruction_overflows += 1;
            }
        }
    }

    fn ask_for_instructions(&mut self) {
        if !self.idle_announced {
            self.emit(CeaEventKind::QueueEmpty, OacInstance::NONE, ActionOutcome::None, FailureReason::None);
            self.idle_announced = true;
        }
        // Not dispatched as an event to avoid a chatty loop: QueueEmpty goes out
        // to listeners once each time the queue becomes empty, and controllers get
        // the direct call on every idle tick.
        self.dispatched = self.events.len();
        {
            let view = View {
                stm: &self.stm,
                now_ns: self.now_ns,
                tick: self.tick,
                running: None,
                queue: &self.queue,
                wanted: &self.wanted,
            };
            for controller in self.controllers.iter_mut().flatten() {
                controller.need_instructions(&view, &mut self.instructions);
            }
        }
        self.apply_instructions();
        self.dispatch_events();
    }

    fn emit(&mut self, kind: CeaEventKind, action: OacInstance, outcome: ActionOutcome, reason: FailureReason) {
        self.event_sequence += 1;
        let event = CeaEvent {
            sequence: self.event_sequence,
            tick: self.tick,
            timestamp_ns: self.now_ns,
            kind,
            outcome,
            reason,
            queue_len: self.queue.len() as u32,
            action,
            detail: Name::EMPTY,
        };
        if self.events.push(event).is_err() {
            self.counters.events_dropped += 1;
        }
    }

    // --- outputs ----------------------------------------------------------------

    /// The events of the last tick, in order.
    pub fn events(&self) -> impl Iterator<Item = &CeaEvent> + '_ {
        self.events.iter()
    }

    /// Commands for the planner produced in the last tick (planner bridge).
    pub fn plan_commands(&self) -> impl Iterator<Item = &PlanCommand> + '_ {
        self.plan_commands.iter()
    }

    /// The motor command of the last tick.
    pub fn motor(&self) -> &MotorCommand {
        &self.motor
    }

    /// Short-term memory.
    pub fn stm(&self) -> &Stm {
        &self.stm
    }

    /// Short-term memory, mutable (tests and recovery).
    pub fn stm_mut(&mut self) -> &mut Stm {
        &mut self.stm
    }

    /// The OAC queue.
    pub fn queue(&self) -> &OacQueue {
        &self.queue
    }

    /// Whether execution is paused.
    pub fn is_paused(&self) -> bool {
        self.paused
    }

    /// Ticks run.
    pub fn ticks(&self) -> u64 {
        self.tick
    }

    /// Sequence number of the last event.
    pub fn last_event_sequence(&self) -> u64 {
        self.event_sequence
    }

    /// Refusal counters.
    pub fn counters(&self) -> CeaCounters {
        self.counters
    }

    /// The configuration source (tests).
    pub fn config_source(&mut self) -> &mut C {
        &mut self.config
    }

    /// The controllers.
    pub fn controllers(&self) -> impl Iterator<Item = &Controller> + '_ {
        self.controllers.iter().flatten()
    }

    /// Fills the fixed part of a `CeaInfo` answer (statistics are the caller's).
    pub fn write_info(&self, info: &mut CeaInfoResponse) {
        info.tick = self.tick;
        info.last_event_sequence = self.event_sequence;
        info.current = self.running().copied().unwrap_or(OacInstance::NONE);
        info.paused = self.paused;
        // Cannot fail: the queue has the listing's capacity.
        let _ = info.set_queue(self.queue.iter());
    }
}

impl Frame {
    fn phase_request(&self) -> Option<u64> {
        match self.phase {
            Phase::Configuring { request_id, .. } => Some(request_id),
            _ => None,
        }
    }
}

/// More controllers than [`MAX_CONTROLLERS`] were given.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("a scenario may enable at most {MAX_CONTROLLERS} activity controllers")]
pub struct TooManyControllers;
