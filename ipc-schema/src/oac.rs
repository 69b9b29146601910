//! OAC instances and the outcome of running one.

use core::fmt;

use iceoryx2::prelude::ZeroCopySend;

use crate::capacity::{CapacityError, OAC_MAX_PARAMS};
use crate::name::Name;

/// An OAC instance: a unique id, the OAC's name and its parameter objects (STM ids),
/// e.g. `grasp(cup1, Stove, rightHand)`.
#[derive(Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[repr(C)]
#[type_name("spoac.v1.OacInstance")]
pub struct OacInstance {
    /// Unique per process group (the sender chooses it; 0 = not yet assigned).
    pub instance_id: u64,
    /// The OAC's name in long-term memory (`grasp`).
    pub name: Name,
    param_count: u8,
    params: [Name; OAC_MAX_PARAMS],
}

const _: () = assert!(core::mem::size_of::<OacInstance>() == 8 + 32 + 1 + OAC_MAX_PARAMS * 32 + 7);

impl OacInstance {
    /// No OAC (an empty name, no parameters).
    pub const NONE: OacInstance =
        OacInstance { instance_id: 0, name: Name::EMPTY, param_count: 0, params: [Name::EMPTY; OAC_MAX_PARAMS] };

    /// Builds an instance; fails on a name over the name capacity or a 9th parameter.
    pub fn new(instance_id: u64, name: &str, params: &[&str]) -> Result<OacInstance, CapacityError> {
        let mut oac = OacInstance { instance_id, name: Name::new(name)?, ..OacInstance::NONE };
        for param in params {
            oac.push_param(Name::new(param)?)?;
        }
        Ok(oac)
    }

    /// Appends a parameter; fails on the 9th.
    pub fn push_param(&mut self, param: Name) -> Result<(), CapacityError> {
        let count = self.params().len();
        if count == OAC_MAX_PARAMS {
            return Err(CapacityError::Full { what: "OAC parameters", capacity: OAC_MAX_PARAMS });
        }
        self.params[count] = param;
        self.param_count = count as u8 + 1;
        Ok(())
    }

    /// The parameter objects.
    pub fn params(&self) -> &[Name] {
        &self.params[..(self.param_count as usize).min(OAC_MAX_PARAMS)]
    }

    /// True for [`OacInstance::NONE`].
    pub fn is_none(&self) -> bool {
        self.name.is_empty()
    }
}

impl Default for OacInstance {
    fn default() -> Self {
        OacInstance::NONE
    }
}

/// Prints `grasp(cup1, Stove, rightHand)#7`.
impl fmt::Display for OacInstance {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}(", self.name)?;
        for (i, param) in self.params().iter().enumerate() {
            if i > 0 {
                f.write_str(", ")?;
            }
            write!(f, "{param}")?;
        }
        write!(f, ")#{}", self.instance_id)
    }
}

impl fmt::Debug for OacInstance {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Display::fmt(self, f)
    }
}

/// How an OAC ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[repr(C)]
#[type_name("spoac.v1.ActionOutcome")]
pub enum ActionOutcome {
    /// Not finished (events that are not about an ending).
    None = 0,
    /// The action reached its goal as far as the robot can tell.
    Succeeded = 1,
    /// The action detected that it cannot reach its goal; see [`FailureReason`].
    Failed = 2,
    /// Stopped from outside (stopAction, reset, a controller's veto).
    Stopped = 3,
}

/// Why an action failed or was refused. Codes are stable across schema versions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, ZeroCopySend)]
#[repr(C)]
#[type_name("spoac.v1.FailureReason")]
#[non_exhaustive]
pub enum FailureReason {
    /// No failure.
    None = 0,
    /// The target object is not (or no longer) perceived.
    TargetNotSeen = 1,
    /// The hand closed without an object in it.
    GraspMissed = 2,
    /// A held object slipped out of the hand.
    ObjectSlipped = 3,
    /// The door did not reach the commanded opening.
    DoorDidNotOpen = 4,
    /// The door did not close.
    DoorDidNotClose = 5,
    /// The base did not reach its goal.
    BaseNotArrived = 6,
    /// The robot is not where the action needs it.
    WrongLocation = 7,
    /// The hand the action needs is holding something.
    HandNotEmpty = 8,
    /// The hand the action needs is not holding the object.
    NotHolding = 9,
    /// The action ran out of its time budget.
    Timeout = 10,
    /// Long-term memory did not answer the configuration request in time.
    LtmTimeout = 11,
    /// Long-term memory does not know the OAC.
    UnknownOac = 12,
    /// A parameter object is not in short-term memory.
    UnknownObject = 13,
    /// Wrong number of parameters for the OAC.
    WrongArity = 14,
    /// The OAC names an action the executive has no skill for.
    UnknownAction = 15,
    /// An activity controller vetoed the OAC at actionStarting.
    Vetoed = 16,
    /// Aborted by stopAction or reset.
    Aborted = 17,
    /// No sensor frame arrived within the sensor timeout (simulator or robot lost).
    SensorsLost = 18,
    /// The OAC queue was full; the command was not accepted.
    QueueFull = 19,
    /// No plan reaches the goal from what is known.
    GoalUnreachable = 20,
    /// The operator did not take the object.
    NotTakenOver = 21,
    /// A sub-OAC of a super-OAC failed.
    SubOacFailed = 22,
    /// The command was malformed (e.g. stopAction of an unknown instance).
    InvalidCommand = 23,
}

impl FailureReason {
    /// A stable kebab-case name (`grasp-missed`), for logs and JSON.
    pub const fn as_str(self) -> &'static str {
        match self {
            FailureReason::None => "none",
            FailureReason::TargetNotSeen => "target-not-seen",
            FailureReason::GraspMissed => "grasp-missed",
            FailureReason::ObjectSlipped => "object-slipped",
            FailureReason::DoorDidNotOpen => "door-did-not-open",
            FailureReason::DoorDidNotClose => "door-did-not-close",
            FailureReason::BaseNotArrived => "base-not-arrived",
            FailureReason::WrongLocation => "wrong-location",
            FailureReason::HandNotEmpty => "hand-not-empty",
            FailureReason::NotHolding => "not-holding",
            FailureReason::Timeout => "timeout",
            FailureReason::LtmTimeout => "ltm-timeout",
            FailureReason::UnknownOac => "unknown-oac",
            FailureReason::UnknownObject => "unknown-object",
            FailureReason::WrongArity => "wrong-arity",
            FailureReason::UnknownAction => "unknown-action",
            FailureReason::Vetoed => "vetoed",
            FailureReason::Aborted => "aborted",
            FailureReason::SensorsLost => "sensors-lost",
            FailureReason::QueueFull => "queue-full",
            FailureReason::GoalUnreachable => "goal-unreachable",
            FailureReason::NotTakenOver => "not-taken-over",
            FailureReason::SubOacFailed => "sub-oac-failed",
            FailureReason::InvalidCommand => "invalid-command",
        }
    }
}

impl fmt::Display for FailureReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ninth_parameter_is_rejected() {
        let eight = ["a", "b", "c", "d", "e", "f", "g", "h"];
        let mut oac = OacInstance::new(1, "big", &eight).unwrap();
        assert_eq!(oac.params().len(), 8);
        assert_eq!(
            oac.push_param(Name::new("i").unwrap()),
            Err(CapacityError::Full { what: "OAC parameters", capacity: 8 })
        );
        let nine = ["a", "b", "c", "d", "e", "f", "g", "h", "i"];
        assert!(OacInstance::new(1, "big", &nine).is_err());
    }

    #[test]
    fn displays_like_the_thesis() {
        let oac = OacInstance::new(7, "grasp", &["cup1", "Stove", "rightHand"]).unwrap();
        assert_eq!(oac.to_string(), "grasp(cup1, Stove, rightHand)#7");
    }
}
