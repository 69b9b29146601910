//! `RelativePositionPerceptor`: which graspable objects stand on which (thesis 3.2.3,
//! 5.1 `onTopOf`, `onSurface`).

use spoac_ipc_schema::keys;
use spoac_ipc_schema::{Name, STM_MAX_OBJECTS, SensorFrame, Value};
use spoac_memory::{Stm, StmError};

use super::PerceptionHandler;
use crate::kitchen;

/// Largest gap (m) between one object's bottom and another's top for "on top of";
/// covers detection noise.
pub const STACK_TOLERANCE_M: f32 = 0.035;

#[derive(Debug, Clone, Copy)]
struct Candidate {
    id: Name,
    point: [f32; 3],
    size: [f32; 3],
    /// Seen this tick.
    fresh: bool,
}

const NO_CANDIDATE: Candidate = Candidate { id: Name::EMPTY, point: [0.0; 3], size: [0.0; 3], fresh: false };

/// From the IVT points and sizes of graspable objects (`isObject`, not `inHand`):
/// an object whose bottom rests on another's top, centred over it, is `onTopOf`
/// it; every other one is `onSurface` (sideboard, stove or fridge shelf: the thesis
/// does not tell surfaces apart) unless it lies below every surface (the floor),
/// where it is neither. An object hidden beneath a fresh one it holds up is
/// where that one is (`objLocation`), and stands as it was last seen.
/// Non-graspable objects never take part. Only objects seen this tick are
/// re-classified, so the relations decay with the sightings they come from.
#[derive(Debug, Clone, Default)]
pub struct RelativePositionPerceptor;

impl RelativePositionPerceptor {
    /// The handler's name in scenarios.
    pub const NAME: &'static str = keys::HANDLERS[3];

    /// A new handler.
    pub fn new() -> RelativePositionPerceptor {
        RelativePositionPerceptor
    }
}

fn vec3(stm_object: &spoac_ipc_schema::StmObject, key: &str) -> Option<([f32; 3], u64)> {
    let property = stm_object.get(key)?;
    match property.value {
        Value::Vec3(v) => Some((v, property.stamp_ns)),
        _ => None,
    }
}

impl PerceptionHandler for RelativePositionPerceptor {
    fn name(&self) -> &'static str {
        Self::NAME
    }

    fn perceive(&mut self, _frame: &SensorFrame, stm: &mut Stm, now_ns: u64) -> Result<(), StmError> {
        let mut candidates = [NO_CANDIDATE; STM_MAX_OBJECTS];
        let mut count = 0;
        for object in stm.objects() {
            if object.value(keys::IS_OBJECT) != Some(Value::Bool(true)) || object.get(keys::IN_HAND).is_some() {
                continue;
            }
            let (Some((point, stamp)), Some((size, _))) =
                (vec3(object, keys::IVT_WORLD_POINT), vec3(object, keys::IVT_SIZE))
            else {
                continue;
            };
            if count < STM_MAX_OBJECTS {
                candidates[count] = Candidate { id: *object.id(), point, size, fresh: stamp == now_ns };
                count += 1;
            }
        }
        let candidates = &candidates[..count];
        for top in candidates.iter().filter(|c| c.fresh) {
            let id = top.id.as_str();
            if kitchen::below_every_surface(top.point, top.size) {
                stm.unset(id, keys::ON_SURFACE);
                stm.unset(id, keys::ON_TOP_OF);
                continue;
            }
            match resting_on(candidates, top) {
                Some(b) => {
                    stm.set(id, keys::ON_TOP_OF, Value::Ref(b.id), now_ns)?;
                    stm.unset(id, keys::ON_SURFACE);
                    if !b.fresh {
                        hidden_beneath(stm, candidates, b, id, now_ns)?;
                    }
                }
                None => {
                    stm.set(id, keys::ON_SURFACE, Value::Bool(true), now_ns)?;
                    stm.unset(id, keys::ON_TOP_OF);
                }
            }
        }
        Ok(())
    }
}

/// The candidate `top` rests on: centred under it, its top at `top`'s bottom.
fn resting_on<'a>(candidates: &'a [Candidate], top: &Candidate) -> Option<&'a Candidate> {
    let bottom_z = top.point[2] - top.size[2] / 2.0;
    candidates.iter().find(|b| {
        if b.id == top.id {
            return false;
        }
        let reach = b.size[0].max(b.size[1]) / 2.0 + 0.02;
        let dx = top.point[0] - b.point[0];
        let dy = top.point[1] - b.point[1];
        let b_top = b.point[2] + b.size[2] / 2.0;
        (dx * dx + dy * dy).sqrt() <= reach && (bottom_z - b_top).abs() <= STACK_TOLERANCE_M
    })
}

/// `top` (seen now) rests on the top of where `b` was last seen, and `b` is not
/// seen: something holds `top` up there, and that is `b`, hidden beneath it. So
/// `b` is where `top` is (`objLocation`), and, with no relation of its own left
/// (a grasp of it that could not see it forgets them), it stands where it was
/// last seen standing: on what it rests on there, or on the surface.
fn hidden_beneath(
    stm: &mut Stm,
    candidates: &[Candidate],
    b: &Candidate,
    top: &str,
    now_ns: u64,
) -> Result<(), StmError> {
    let id = b.id.as_str();
    if let Some(location) = stm.value(top, keys::OBJ_LOCATION)
        && stm.value(id, keys::OBJ_LOCATION) != Some(location)
    {
        stm.set(id, keys::OBJ_LOCATION, location, now_ns)?;
    }
    let related = stm.value(id, keys::ON_SURFACE).is_some() || stm.value(id, keys::ON_TOP_OF).is_some();
    if !related && !kitchen::below_every_surface(b.point, b.size) {
        match resting_on(candidates, b) {
            Some(c) => stm.set(id, keys::ON_TOP_OF, Value::Ref(c.id), now_ns)?,
            None => stm.set(id, keys::ON_SURFACE, Value::Bool(true), now_ns)?,
        }
    }
    Ok(())
}
