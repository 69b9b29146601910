//! `SelfPerceptor`: the robot itself (thesis 5.1 `isHand`, `robotLocation`).

use spoac_ipc_schema::{HAND_COUNT, Name, SensorFrame, Value};
use spoac_memory::{Stm, StmError};

use super::PerceptionHandler;
use crate::kitchen;
use spoac_ipc_schema::keys::{self, grip_symbol, ids};

/// Writes `self` (`base.pose`, `robotLocation`) and the hands (`isHand`,
/// `hand.position`, `hand.grip`, `hand.force`); sets `handEmpty` true at start-up
/// only — afterwards the skills keep it (an assumption, thesis 5.1).
#[derive(Debug, Clone, Default)]
pub struct SelfPerceptor;

impl SelfPerceptor {
    /// The handler's name in scenarios.
    pub const NAME: &'static str = keys::HANDLERS[0];

    /// A new handler.
    pub fn new() -> SelfPerceptor {
        SelfPerceptor
    }
}

impl PerceptionHandler for SelfPerceptor {
    fn name(&self) -> &'static str {
        Self::NAME
    }

    fn start(&mut self, stm: &mut Stm, now_ns: u64) -> Result<(), StmError> {
        stm.ensure_object(ids::SELF)?;
        for h in 0..HAND_COUNT {
            stm.set(ids::hand(h), keys::IS_HAND, Value::Bool(true), now_ns)?;
            stm.set(ids::hand(h), keys::HAND_EMPTY, Value::Bool(true), now_ns)?;
        }
        Ok(())
    }

    fn perceive(&mut self, frame: &SensorFrame, stm: &mut Stm, now_ns: u64) -> Result<(), StmError> {
        let pose = frame.base.pose;
        stm.set(ids::SELF, keys::BASE_POSE, Value::Vec3(pose), now_ns)?;
        match kitchen::workspace_at(pose) {
            Some(workspace) => {
                stm.set(ids::SELF, keys::ROBOT_LOCATION, Value::Ref(Name::from_static(workspace.id())), now_ns)?;
            }
            // Between workspaces the robot is at none of them.
            None => {
                stm.unset(ids::SELF, keys::ROBOT_LOCATION);
            }
        }
        for (h, hand) in frame.hands.iter().enumerate() {
            let id = ids::hand(h);
            stm.set(id, keys::IS_HAND, Value::Bool(true), now_ns)?;
            stm.set(id, keys::HAND_POSITION, Value::Vec3(hand.position), now_ns)?;
            stm.set(id, keys::HAND_GRIP, Value::Symbol(Name::from_static(grip_symbol(hand.grip))), now_ns)?;
            stm.set(id, keys::HAND_FORCE, Value::Float(f64::from(hand.wrist_force_n)), now_ns)?;
        }
        Ok(())
    }
}
