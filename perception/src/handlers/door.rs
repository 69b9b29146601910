//! `DoorPerceptor`: a door's state as the camera sees it (`objOpen`,
//! `objPartialOpen`), for the sensing OAC `check-door`.
//!
//! The frame measures every door's opening each tick (`door.angle`, written by
//! [`LocationPerceptor`](super::LocationPerceptor)), but the robot only *knows*
//! a door's state once it has looked at it: this handler writes the door facts
//! when the camera, standing still, has the door's handle in its view cone and
//! range ([`kitchen::off_camera_axis`]). From the opening
//! ([`kitchen::DoorOpening`]): closed → both false; partially open →
//! `objPartialOpen`; completely open → `objOpen`; ajar (between closed and
//! partial) → nothing (neither state a plan knows). The door skills write the
//! same facts when they end, by the same angles, so the two agree.
//!
//! No occlusion test: nothing in the kitchen stands between the fridge's
//! standing pose and its handle.

use spoac_ipc_schema::keys;
use spoac_ipc_schema::{SensorFrame, Value};
use spoac_memory::{Stm, StmError};

use super::PerceptionHandler;
use crate::kitchen::{self, DoorOpening, Workspace};

/// Writes `objOpen` and `objPartialOpen` of each door whose handle the still
/// camera sees.
#[derive(Debug, Clone, Default)]
pub struct DoorPerceptor;

impl DoorPerceptor {
    /// The handler's name in scenarios.
    pub const NAME: &'static str = keys::HANDLERS[5];

    /// A new handler.
    pub fn new() -> DoorPerceptor {
        DoorPerceptor
    }
}

impl PerceptionHandler for DoorPerceptor {
    fn name(&self) -> &'static str {
        Self::NAME
    }

    fn perceive(&mut self, frame: &SensorFrame, stm: &mut Stm, now_ns: u64) -> Result<(), StmError> {
        if frame.head_moving {
            return Ok(());
        }
        for door in frame.doors() {
            let id = door.name.as_str();
            if Workspace::from_id(id).is_none()
                || kitchen::off_camera_axis(frame.base.pose, frame.head, door.handle).is_none()
            {
                continue;
            }
            let (open, partial) = match DoorOpening::of(door.angle_rad) {
                DoorOpening::Closed => (false, false),
                DoorOpening::Partial => (false, true),
                DoorOpening::Complete => (true, false),
                DoorOpening::Ajar => continue,
            };
            stm.set(id, keys::OBJ_OPEN, Value::Bool(open), now_ns)?;
            stm.set(id, keys::OBJ_PARTIAL_OPEN, Value::Bool(partial), now_ns)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use spoac_ipc_schema::keys::ids;
    use spoac_ipc_schema::{DoorState, Name};

    use super::*;

    /// A frame with the robot at the fridge's standing pose, the head at `head`
    /// and the fridge door open by `angle`.
    fn frame(angle: f32, head: [f32; 2], moving: bool) -> SensorFrame {
        let mut frame = SensorFrame::EMPTY;
        frame.base.pose = Workspace::Fridge.standing_pose();
        frame.head = head;
        frame.head_moving = moving;
        frame
            .push_door(DoorState {
                name: Name::from_static(ids::FRIDGE),
                angle_rad: angle,
                handle: kitchen::handle_position(angle),
            })
            .unwrap();
        frame
    }

    /// Head pan and tilt that look at the handle of a door open by `angle`.
    fn at_handle(angle: f32) -> [f32; 2] {
        let pose = Workspace::Fridge.standing_pose();
        let camera = kitchen::camera_position(pose);
        let h = kitchen::handle_position(angle);
        let d = [h[0] - camera[0], h[1] - camera[1], h[2] - camera[2]];
        [d[1].atan2(d[0]) - pose[2], (-d[2]).atan2((d[0] * d[0] + d[1] * d[1]).sqrt())]
    }

    fn seen(angle: f32, head: [f32; 2], moving: bool) -> (Option<Value>, Option<Value>) {
        let mut stm = Stm::new(spoac_memory::DecayTable::default());
        DoorPerceptor::new().perceive(&frame(angle, head, moving), &mut stm, 1).unwrap();
        (stm.value(ids::FRIDGE, keys::OBJ_OPEN), stm.value(ids::FRIDGE, keys::OBJ_PARTIAL_OPEN))
    }

    #[test]
    fn a_looked_at_door_is_closed_partially_or_completely_open_by_its_angle() {
        let f = |b| Some(Value::Bool(b));
        assert_eq!(seen(0.0, at_handle(0.0), false), (f(false), f(false)));
        assert_eq!(seen(0.6, at_handle(0.6), false), (f(false), f(true)));
        assert_eq!(seen(1.5, at_handle(1.5), false), (f(true), f(false)));
        assert_eq!(seen(0.2, at_handle(0.2), false), (None, None), "ajar says nothing");
    }

    #[test]
    fn a_door_the_camera_does_not_see_or_sees_while_turning_says_nothing() {
        // Looking away (the head turned far left) and looking while the head moves.
        assert_eq!(seen(0.0, [1.4, 0.0], false), (None, None));
        assert_eq!(seen(0.0, at_handle(0.0), true), (None, None));
        // From the Stove the handle is out of range whichever way the head turns.
        let mut far = frame(0.0, [0.0, 0.0], false);
        far.base.pose = Workspace::Stove.standing_pose();
        let mut stm = Stm::new(spoac_memory::DecayTable::default());
        for pan in [-1.5f32, -1.0, -0.5, 0.0, 0.5, 1.0, 1.5] {
            far.head = [pan, 0.3];
            DoorPerceptor::new().perceive(&far, &mut stm, 1).unwrap();
        }
        assert_eq!(stm.value(ids::FRIDGE, keys::OBJ_OPEN), None);
    }
}
