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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rig::{Rig, config, oac};
    use spoac_ipc_schema::ConfigStatus;

    fn open_complete_config() -> ActionConfigResponse {
        let mut c = ActionConfigResponse::empty(1, ConfigStatus::Matched);
        c.push_sub_oac(oac("open-complete-not-looking", &["Fridge", "leftHand"])).unwrap();
        c.push_sub_oac(oac("look-around", &[])).unwrap();
        c
    }

    #[test]
    fn super_oac_yields_its_sub_oacs_in_order_then_succeeds() {
        let mut rig = Rig::kitchen();
        let mut sup = SuperOac::new();
        rig.start(&mut sup, &oac("open-complete", &["Fridge", "leftHand"]), &open_complete_config()).unwrap();
        let first = match rig.run(&mut sup, 1).0 {
            Status::Yield(sub) => sub,
            other => panic!("{other:?}"),
        };
        assert_eq!(first.name, "open-complete-not-looking");
        assert_eq!(rig.run(&mut sup, 1).0, Status::Running, "waits while the sub-OAC runs");
        sup.sub_oac_finished(ActionOutcome::Succeeded, FailureReason::None);
        let second = match rig.run(&mut sup, 1).0 {
            Status::Yield(sub) => sub,
            other => panic!("{other:?}"),
        };
        assert_eq!(second.name, "look-around");
        sup.sub_oac_finished(ActionOutcome::Succeeded, FailureReason::None);
        assert_eq!(rig.run(&mut sup, 1).0, Status::Succeeded);
    }

    #[test]
    fn a_failed_sub_oac_fails_the_super_oac() {
        let mut rig = Rig::kitchen();
        let mut sup = SuperOac::new();
        rig.start(&mut sup, &oac("open-complete", &["Fridge", "leftHand"]), &open_complete_config()).unwrap();
        assert!(matches!(rig.run(&mut sup, 1).0, Status::Yield(_)));
        sup.sub_oac_finished(ActionOutcome::Failed, FailureReason::DoorDidNotOpen);
        assert_eq!(rig.run(&mut sup, 1).0, Status::Failed(FailureReason::SubOacFailed));
        assert_eq!(sup.sub_failure(), Some(FailureReason::DoorDidNotOpen));
        assert_eq!(sup.yielded(), 1, "look-around never ran");
    }

    #[test]
    fn a_super_oac_without_sub_oacs_succeeds_at_once() {
        let mut rig = Rig::kitchen();
        let mut sup = SuperOac::new();
        rig.start(&mut sup, &oac("nothing", &[]), &config()).unwrap();
        assert_eq!(rig.run(&mut sup, 1).0, Status::Succeeded);
    }
}
