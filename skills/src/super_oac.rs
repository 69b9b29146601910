//! `SuperOac` (action `SuperOAC`, thesis 4.5): an OAC that delegates its work to the
//! sequence of sub-OACs its LTM configuration names (`open-complete` =
//! `[open-complete-not-looking(l, h), look-around()]`), already resolved with the
//! parent's objects in `config.sub_oacs()`.
//!
//! State machine: for each sub-OAC in order, `Yield` it and wait (answering
//! `Running` if ticked meanwhile) until [`Action::sub_oac_finished`]; a sub-OAC
//! that did not succeed → `SubOacFailed`; all succeeded → success. The
//! assumption effects are the sub-OACs' own.

use spoac_ipc_schema::{ActionConfigResponse, ActionOutcome, FailureReason, OacInstance, SUB_OAC_CAPACITY};

use crate::action::{Action, ActionContext, Status};
use crate::body;

/// Runs configured sub-OACs in order.
#[derive(Debug, Clone, Copy)]
pub struct SuperOac {
    subs: [OacInstance; SUB_OAC_CAPACITY],
    count: usize,
    next: usize,
    waiting: bool,
    failed: Option<FailureReason>,
    started: bool,
}

impl Default for SuperOac {
    fn default() -> Self {
        SuperOac::new()
    }
}

impl SuperOac {
    /// An unstarted SuperOac.
    pub const fn new() -> SuperOac {
        SuperOac {
            subs: [OacInstance::NONE; SUB_OAC_CAPACITY],
            count: 0,
            next: 0,
            waiting: false,
            failed: None,
            started: false,
        }
    }

    /// The sub-OACs it runs.
    pub fn sub_oacs(&self) -> &[OacInstance] {
        &self.subs[..self.count]
    }

    /// How many sub-OACs have been yielded.
    pub fn yielded(&self) -> usize {
        self.next
    }

    /// The reason the failed sub-OAC gave, if one failed.
    pub fn sub_failure(&self) -> Option<FailureReason> {
        self.failed
    }
}

impl Action for SuperOac {
    fn start(
        &mut self,
        _oac: &OacInstance,
        config: &ActionConfigResponse,
        _ctx: &mut ActionContext<'_>,
    ) -> Result<(), FailureReason> {
        let subs = config.sub_oacs();
        *self = SuperOac::new();
        self.subs[..subs.len()].copy_from_slice(subs);
        self.count = subs.len();
        self.started = true;
        Ok(())
    }

    fn tick(&mut self, ctx: &mut ActionContext<'_>) -> Status {
        if !self.started {
            body::hold_all(ctx);
            return Status::Failed(FailureReason::InvalidCommand);
        }
        if self.failed.is_some() {
            body::hold_all(ctx);
            return Status::Failed(FailureReason::SubOacFailed);
        }
        if self.waiting {
            // Ticked while the sub-OAC runs (an executive that does not suspend us):
            // the sub-OAC owns the motor command, so leave it alone.
            return Status::Running;
        }
        if self.next < self.count {
            let sub = self.subs[self.next];
            self.next += 1;
            self.waiting = true;
            return Status::Yield(sub);
        }
        body::hold_all(ctx);
        Status::Succeeded
    }

    fn pause(&mut self, ctx: &mut ActionContext<'_>) {
        body::hold_all(ctx);
    }

    fn abort(&mut self, ctx: &mut ActionContext<'_>) {
        body::hold_all(ctx);
    }

    fn sub_oac_finished(&mut self, outcome: ActionOutcome, reason: FailureReason) {
        if !self.waiting {
            return;
        }
        self.waiting = false;
        if outcome != ActionOutcome::Succeeded {
            self.failed = Some(if reason == FailureReason::None { FailureReason::Aborted } else { reason });
        }
    }
}
