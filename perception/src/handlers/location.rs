//! `LocationPerceptor`: the workspaces from the kitchen map and the fridge door
//! from the sensors (thesis 5.1 `isLocation`).

use spoac_ipc_schema::keys;
use spoac_ipc_schema::{SensorFrame, Value};
use spoac_memory::{Stm, StmError};

use super::PerceptionHandler;
use crate::kitchen::{self, Workspace};

/// Writes every workspace (`isLocation`, `base.pose`; `surface.height` and
/// `surface.place` on Sideboard and Stove; `shelf.point` and `door.hinge` on the
/// Fridge) and, each tick, the door's `door.angle` and `door.handle` from the
/// frame. The map facts are re-stamped every tick so that a scenario's default
/// decay horizon never makes the kitchen disappear.
#[derive(Debug, Clone, Default)]
pub struct LocationPerceptor;

impl LocationPerceptor {
    /// The handler's name in scenarios.
    pub const NAME: &'static str = keys::HANDLERS[1];

    /// A new handler.
    pub fn new() -> LocationPerceptor {
        LocationPerceptor
    }

    fn write_map(stm: &mut Stm, now_ns: u64) -> Result<(), StmError> {
        for workspace in Workspace::ALL {
            let id = workspace.id();
            stm.set(id, keys::IS_LOCATION, Value::Bool(true), now_ns)?;
            stm.set(id, keys::BASE_POSE, Value::Vec3(workspace.standing_pose()), now_ns)?;
            match workspace {
                Workspace::Sideboard | Workspace::Stove => {
                    let surface = workspace.surface().expect("counters have surfaces");
                    stm.set(id, keys::SURFACE_HEIGHT, Value::Float(f64::from(surface.height())), now_ns)?;
                    stm.set(id, keys::SURFACE_PLACE, Value::Vec3(surface.place_point()), now_ns)?;
                }
                Workspace::Fridge => {
                    let shelf = kitchen::Surface::FridgeShelf.place_point();
                    stm.set(id, keys::SHELF_POINT, Value::Vec3(shelf), now_ns)?;
                    let hinge = [kitchen::DOOR_HINGE[0], kitchen::DOOR_HINGE[1], kitchen::HANDLE_Z];
                    stm.set(id, keys::DOOR_HINGE, Value::Vec3(hinge), now_ns)?;
                }
                Workspace::DeliverNode => {}
            }
        }
        Ok(())
    }
}

impl PerceptionHandler for LocationPerceptor {
    fn name(&self) -> &'static str {
        Self::NAME
    }

    fn start(&mut self, stm: &mut Stm, now_ns: u64) -> Result<(), StmError> {
        LocationPerceptor::write_map(stm, now_ns)
    }

    fn perceive(&mut self, frame: &SensorFrame, stm: &mut Stm, now_ns: u64) -> Result<(), StmError> {
        LocationPerceptor::write_map(stm, now_ns)?;
        for door in frame.doors() {
            let id = door.name.as_str();
            // Only doors of known workspaces: a stray name must not create objects.
            if Workspace::from_id(id).is_none() {
                continue;
            }
            stm.set(id, keys::DOOR_ANGLE, Value::Float(f64::from(door.angle_rad)), now_ns)?;
            stm.set(id, keys::DOOR_HANDLE, Value::Vec3(door.handle), now_ns)?;
        }
        Ok(())
    }
}
