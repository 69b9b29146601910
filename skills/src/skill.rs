//! [`Skill`]: every action of the ARMAR-III library (thesis 5.2) in one enum, so
//! the executive can hold the running action in place — enum dispatch, no `Box`,
//! no allocation when an OAC starts.

use spoac_ipc_schema::{ActionConfigResponse, ActionOutcome, FailureReason, OacInstance, keys};

use crate::action::{Action, ActionContext, Status};
use crate::{
    BoxGrasp, CheckDoor, CloseDoor, GoTo, Grasp, HandOverObject, LookAround, OpenDoor, PassObject, Place,
    ReceiveObject, SuperOac,
};

/// The LTM action names the skills implement, in [`Skill`] order: the shared
/// registry's [`keys::ACTIONS`], which the LTM loader checks OACs against.
pub const ACTION_NAMES: [&str; 12] = keys::ACTIONS;

/// One of the twelve skills, ready to start.
#[derive(Debug, Clone, Copy)]
#[allow(clippy::large_enum_variant)] // held in place by the executive, never moved per tick
pub enum Skill {
    /// `move(l1, l2)`.
    GoTo(GoTo),
    /// `grasp`, `grasp-from`, `remove-from`.
    Grasp(Grasp),
    /// `grasp` of boxes.
    BoxGrasp(BoxGrasp),
    /// `put-down(x, l, h)`.
    Place(Place),
    /// `open-partial(l, h)`, `open-complete-not-looking(l, h)`.
    OpenDoor(OpenDoor),
    /// `close(l, h)`.
    CloseDoor(CloseDoor),
    /// `pass-object(x, h1, h2)`.
    PassObject(PassObject),
    /// `hand-over(x, l, h)`.
    HandOverObject(HandOverObject),
    /// `receive(x, l, h)`.
    ReceiveObject(ReceiveObject),
    /// `look-around()`.
    LookAround(LookAround),
    /// `check-door(l)`.
    CheckDoor(CheckDoor),
    /// `open-complete(l, h)` and any other super-OAC.
    SuperOac(SuperOac),
}

/// Every skill unstarted, at the index of its name in [`ACTION_NAMES`] (a static:
/// one copy, copied out when an OAC starts).
static UNSTARTED: [Skill; ACTION_NAMES.len()] = [
    Skill::GoTo(GoTo::new()),
    Skill::Grasp(Grasp::new()),
    Skill::BoxGrasp(BoxGrasp::new()),
    Skill::Place(Place::new()),
    Skill::OpenDoor(OpenDoor::new()),
    Skill::CloseDoor(CloseDoor::new()),
    Skill::PassObject(PassObject::new()),
    Skill::HandOverObject(HandOverObject::new()),
    Skill::ReceiveObject(ReceiveObject::new()),
    Skill::LookAround(LookAround::new()),
    Skill::CheckDoor(CheckDoor::new()),
    Skill::SuperOac(SuperOac::new()),
];

impl Skill {
    /// The unstarted skill for an LTM action name (`"GoTo"`, `"BoxGrasp"`,
    /// `"SuperOAC"`, …); `None` for a name no skill implements.
    pub fn for_action(name: &str) -> Option<Skill> {
        ACTION_NAMES.iter().position(|action| *action == name).map(|index| UNSTARTED[index])
    }

    /// The LTM action name of this skill.
    pub fn action_name(&self) -> &'static str {
        ACTION_NAMES[self.index()]
    }

    /// The index of this skill's variant in [`ACTION_NAMES`] and `UNSTARTED`.
    fn index(&self) -> usize {
        match self {
            Skill::GoTo(_) => 0,
            Skill::Grasp(_) => 1,
            Skill::BoxGrasp(_) => 2,
            Skill::Place(_) => 3,
            Skill::OpenDoor(_) => 4,
            Skill::CloseDoor(_) => 5,
            Skill::PassObject(_) => 6,
            Skill::HandOverObject(_) => 7,
            Skill::ReceiveObject(_) => 8,
            Skill::LookAround(_) => 9,
            Skill::CheckDoor(_) => 10,
            Skill::SuperOac(_) => 11,
        }
    }
}

macro_rules! delegate {
    ($self:ident, $skill:ident => $call:expr) => {
        match $self {
            Skill::GoTo($skill) => $call,
            Skill::Grasp($skill) => $call,
            Skill::BoxGrasp($skill) => $call,
            Skill::Place($skill) => $call,
            Skill::OpenDoor($skill) => $call,
            Skill::CloseDoor($skill) => $call,
            Skill::PassObject($skill) => $call,
            Skill::HandOverObject($skill) => $call,
            Skill::ReceiveObject($skill) => $call,
            Skill::LookAround($skill) => $call,
            Skill::CheckDoor($skill) => $call,
            Skill::SuperOac($skill) => $call,
        }
    };
}

impl Action for Skill {
    fn start(
        &mut self,
        oac: &OacInstance,
        config: &ActionConfigResponse,
        ctx: &mut ActionContext<'_>,
    ) -> Result<(), FailureReason> {
        delegate!(self, s => s.start(oac, config, ctx))
    }

    fn tick(&mut self, ctx: &mut ActionContext<'_>) -> Status {
        delegate!(self, s => s.tick(ctx))
    }

    fn pause(&mut self, ctx: &mut ActionContext<'_>) {
        delegate!(self, s => s.pause(ctx))
    }

    fn resume(&mut self, ctx: &mut ActionContext<'_>) {
        delegate!(self, s => s.resume(ctx))
    }

    fn abort(&mut self, ctx: &mut ActionContext<'_>) {
        delegate!(self, s => s.abort(ctx))
    }

    fn sub_oac_finished(&mut self, outcome: ActionOutcome, reason: FailureReason) {
        delegate!(self, s => s.sub_oac_finished(outcome, reason))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_action_name_has_a_skill_that_reports_the_same_name() {
        for name in ACTION_NAMES {
            let skill = Skill::for_action(name).unwrap_or_else(|| panic!("no skill for {name}"));
            assert_eq!(skill.action_name(), name);
        }
        assert!(Skill::for_action("Teleport").is_none());
        assert!(Skill::for_action("goto").is_none(), "LTM action names are case-sensitive");
    }

    #[test]
    fn each_registered_action_has_exactly_one_skill_variant() {
        assert_eq!(ACTION_NAMES, keys::ACTIONS);
        let variants: Vec<core::mem::Discriminant<Skill>> = keys::ACTIONS
            .iter()
            .map(|name| {
                core::mem::discriminant(&Skill::for_action(name).unwrap_or_else(|| panic!("no skill for {name}")))
            })
            .collect();
        for (i, variant) in variants.iter().enumerate() {
            assert!(!variants[i + 1..].contains(variant), "{} shares a skill with another action", keys::ACTIONS[i]);
        }
        for (index, skill) in UNSTARTED.iter().enumerate() {
            assert_eq!(skill.index(), index, "UNSTARTED[{index}] is {skill:?}");
            assert_eq!(skill.action_name(), keys::ACTIONS[index]);
        }
        assert_eq!(Skill::for_action(keys::SUPER_OAC_ACTION).map(|s| s.action_name()), Some(keys::SUPER_OAC_ACTION));
    }
}

#[cfg(test)]
mod delegation_tests {
    use super::*;
    use crate::rig::{Rig, config, oac};

    #[test]
    fn skill_delegates_the_whole_lifecycle_to_its_variant() {
        let mut rig = Rig::kitchen();
        let mut skill = Skill::for_action("GoTo").unwrap();
        rig.start(&mut skill, &oac("move", &["Stove", "Sideboard"]), &config()).unwrap();
        assert_eq!(rig.run(&mut skill, 10).0, Status::Running);
        skill.pause(&mut rig.ctx());
        assert_eq!(rig.motor.base.mode, spoac_ipc_schema::BaseMode::Hold);
        skill.resume(&mut rig.ctx());
        assert_eq!(rig.run(&mut skill, 3000).0, Status::Succeeded);
        let mut bad = Skill::for_action("Grasp").unwrap();
        assert_eq!(rig.start(&mut bad, &oac("grasp", &["cup1"]), &config()), Err(FailureReason::WrongArity));
        assert!(core::mem::size_of::<Skill>() < 4096, "held in place, small enough to copy at start");
    }
}
