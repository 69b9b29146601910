//! `IVTPerceptor`: camera detections → graspable objects (thesis 5.1 `isObject`,
//! `objLocation`; listing 1).

use spoac_ipc_schema::keys::{self, ids};
use spoac_ipc_schema::{Name, SensorFrame, Value};
use spoac_memory::{Stm, StmError};

use super::PerceptionHandler;
use crate::kitchen;

/// Detections below this confidence are ignored.
pub const MIN_CONFIDENCE: f32 = 0.5;

/// For each detection: `isObject`, `ivt.name`, `ivt.color`, `ivt.world_point`,
/// `ivt.size`, `ivt.seen`, and `objLocation` = the workspace the robot stands at
/// when it sees the object (thesis 5.1: not where the object is, but where it can
/// be manipulated from). An object STM believes to be in a hand (`inHand`) is not
/// re-located: IVT cannot recognise held objects, and a stray sighting must not
/// undo the grasp's assumption. An object seen below every surface (on the
/// floor: it fell) is at no workspace: it loses `objLocation`, `onSurface` and
/// `onTopOf` at once, so no goal is believed of it, and is `onFloor` until it is
/// seen above a surface again (`kitchen::below_every_surface`).
#[derive(Debug, Clone, Default)]
pub struct IVTPerceptor;

impl IVTPerceptor {
    /// The handler's name in scenarios.
    pub const NAME: &'static str = keys::HANDLERS[2];

    /// A new handler.
    pub fn new() -> IVTPerceptor {
        IVTPerceptor
    }
}

impl PerceptionHandler for IVTPerceptor {
    fn name(&self) -> &'static str {
        Self::NAME
    }

    fn perceive(&mut self, frame: &SensorFrame, stm: &mut Stm, now_ns: u64) -> Result<(), StmError> {
        let location = kitchen::workspace_at(frame.base.pose);
        for detection in frame.detections() {
            if detection.confidence < MIN_CONFIDENCE || detection.id.is_empty() {
                continue;
            }
            let id = detection.id.as_str();
            // Not a graspable object: a detection named like the robot or a workspace.
            if id == ids::SELF || kitchen::Workspace::from_id(id).is_some() {
                continue;
            }
            if stm.value(id, keys::IN_HAND).is_some() {
                continue;
            }
            stm.set(id, keys::IS_OBJECT, Value::Bool(true), now_ns)?;
            stm.set(id, keys::IVT_NAME, Value::Symbol(detection.class), now_ns)?;
            stm.set(id, keys::IVT_COLOR, Value::Symbol(detection.colour), now_ns)?;
            stm.set(id, keys::IVT_WORLD_POINT, Value::Vec3(detection.world_point), now_ns)?;
            stm.set(id, keys::IVT_SIZE, Value::Vec3(detection.size), now_ns)?;
            stm.set(id, keys::IVT_SEEN, Value::Bool(true), now_ns)?;
            if kitchen::below_every_surface(detection.world_point, detection.size) {
                stm.unset(id, keys::OBJ_LOCATION);
                stm.unset(id, keys::ON_SURFACE);
                stm.unset(id, keys::ON_TOP_OF);
                stm.set(id, keys::ON_FLOOR, Value::Bool(true), now_ns)?;
            } else {
                stm.unset(id, keys::ON_FLOOR);
                if let Some(workspace) = location {
                    stm.set(id, keys::OBJ_LOCATION, Value::Ref(Name::from_static(workspace.id())), now_ns)?;
                }
            }
        }
        Ok(())
    }
}
