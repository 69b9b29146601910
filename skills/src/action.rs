//! The lifecycle every skill implements: [`Action`], driven by the executive with an
//! [`ActionContext`] each tick, answering a [`Status`].
//!
//! Nothing in here may allocate, block or loop without a bound: `start` and every
//! hook run inside the executive's 30 Hz loop.

use spoac_ipc_schema::{ActionConfigResponse, ActionOutcome, FailureReason, MotorCommand, OacInstance, SensorFrame};
use spoac_memory::Stm;

/// What a skill sees and writes during one call: short-term memory (read perceived
/// state, write assumption effects), the newest sensor frame, and the motor command
/// that the executive publishes after the call.
///
/// The skill writes every part of `motor` it is responsible for on every call
/// (base, both arms, head), so the command does not depend on what was there before;
/// it never touches `motor.sequence` or `motor.tick` (the executive's).
pub struct ActionContext<'a> {
    /// Short-term memory, already updated by the perception handler chain this tick.
    pub stm: &'a mut Stm,
    /// The sensor frame of this tick.
    pub sensors: &'a SensorFrame,
    /// The command to publish after this tick.
    pub motor: &'a mut MotorCommand,
    /// Monotonic time of this tick (ns), the clock of the STM stamps.
    pub now_ns: u64,
    /// The executive tick number.
    pub tick: u64,
}

/// The answer of [`Action::tick`].
#[derive(Debug, Clone, Copy, PartialEq)]
// `Yield` carries the sub-OAC by value (304 bytes) so that yielding never allocates;
// a Status lives on the stack for one tick.
#[allow(clippy::large_enum_variant)]
pub enum Status {
    /// Still working; tick again.
    Running,
    /// The goal is reached as far as the robot can tell; the assumption effects are
    /// written to STM.
    Succeeded,
    /// The skill detected that it cannot reach its goal.
    Failed(FailureReason),
    /// Run this sub-OAC first (it goes to the front of the OAC queue, thesis 4.5),
    /// then report it with [`Action::sub_oac_finished`] and tick me again.
    Yield(OacInstance),
}

/// An executable action (thesis 3.2.2): parameterised by STM objects (the OAC's
/// parameters) and LTM configuration, run as a state machine with bounded work per
/// tick.
///
/// Lifecycle: `start` once, then `tick` every executive tick until it answers
/// anything but [`Status::Running`]; `pause`/`resume` in between; `abort` instead of
/// further ticks when the OAC is stopped. A `Yield` suspends the action until
/// `sub_oac_finished` is called.
pub trait Action {
    /// Binds the OAC's parameter objects and configuration and checks what can be
    /// checked before moving (arity, objects known, hand state, robot location).
    /// An `Err` means the action never ran; the motor command is left safe.
    fn start(
        &mut self,
        oac: &OacInstance,
        config: &ActionConfigResponse,
        ctx: &mut ActionContext<'_>,
    ) -> Result<(), FailureReason>;

    /// One step: read perceived state, write the motor command, answer.
    fn tick(&mut self, ctx: &mut ActionContext<'_>) -> Status;

    /// Hold still until `resume` (the executive stops calling `tick`).
    fn pause(&mut self, _ctx: &mut ActionContext<'_>) {}

    /// Continue after `pause`.
    fn resume(&mut self, _ctx: &mut ActionContext<'_>) {}

    /// Stop for good and leave the robot safe: base stopped, arms held, a held
    /// object not dropped.
    fn abort(&mut self, _ctx: &mut ActionContext<'_>) {}

    /// The sub-OAC of the last [`Status::Yield`] ended.
    fn sub_oac_finished(&mut self, _outcome: ActionOutcome, _reason: FailureReason) {}
}
