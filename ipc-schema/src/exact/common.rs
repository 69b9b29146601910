//! The parts several payloads share: [`Name`], [`Text`], [`OacInstance`] and the
//! outcome enums of an OAC.

use super::layout::{Prim, Shape, Ty, field, shape, tags};
use super::{Fault, Part, Problem, Reader, Writer};
use crate::capacity::{NAME_CAPACITY, OAC_MAX_PARAMS, TEXT_CAPACITY};
use crate::name::{Name, Text};
use crate::oac::{ActionOutcome, FailureReason, OacInstance};

/// [`Name`]'s fields (private there) in their order: the same `#[repr(C)]` layout.
#[allow(dead_code)] // A layout mirror: only its offsets are used, it is never built.
#[repr(C)]
struct NameFields {
    len: u8,
    bytes: [u8; NAME_CAPACITY],
}
const _: () = assert!(size_of::<NameFields>() == size_of::<Name>() && align_of::<NameFields>() == align_of::<Name>());

/// [`Text`]'s fields in their order.
#[allow(dead_code)] // A layout mirror: only its offsets are used, it is never built.
#[repr(C)]
struct TextFields {
    len: u16,
    bytes: [u8; TEXT_CAPACITY],
}
const _: () = assert!(size_of::<TextFields>() == size_of::<Text>() && align_of::<TextFields>() == align_of::<Text>());

/// [`OacInstance`]'s fields in their order.
#[allow(dead_code)] // A layout mirror: only its offsets are used, it is never built.
#[repr(C)]
struct OacFields {
    instance_id: u64,
    name: Name,
    param_count: u8,
    params: [Name; OAC_MAX_PARAMS],
}
const _: () =
    assert!(size_of::<OacFields>() == size_of::<OacInstance>() && align_of::<OacFields>() == align_of::<OacInstance>());

const NAME_LEN: usize = core::mem::offset_of!(NameFields, len);
const NAME_BYTES: usize = core::mem::offset_of!(NameFields, bytes);
const TEXT_LEN: usize = core::mem::offset_of!(TextFields, len);
const TEXT_BYTES: usize = core::mem::offset_of!(TextFields, bytes);
const OAC_ID: usize = core::mem::offset_of!(OacFields, instance_id);
const OAC_NAME: usize = core::mem::offset_of!(OacFields, name);
const OAC_PARAM_COUNT: usize = core::mem::offset_of!(OacFields, param_count);
const OAC_PARAMS: usize = core::mem::offset_of!(OacFields, params);

pub(crate) const NAME: Ty = Ty::Struct(&NAME_SHAPE);
const NAME_SHAPE: Shape = shape!(
    Name,
    "Name",
    [
        field!(NameFields, len, Ty::Count { prim: Prim::U8, capacity: NAME_CAPACITY, of: "bytes" }),
        field!(NameFields, bytes, Ty::Array(NAME_CAPACITY, &Ty::Prim(Prim::U8))),
    ]
);

pub(crate) const TEXT: Ty = Ty::Struct(&TEXT_SHAPE);
const TEXT_SHAPE: Shape = shape!(
    Text,
    "Text",
    [
        field!(TextFields, len, Ty::Count { prim: Prim::U16, capacity: TEXT_CAPACITY, of: "bytes" }),
        field!(TextFields, bytes, Ty::Array(TEXT_CAPACITY, &Ty::Prim(Prim::U8))),
    ]
);

pub(crate) const OAC: Ty = Ty::Struct(&OAC_SHAPE);
const OAC_SHAPE: Shape = shape!(
    OacInstance,
    "OacInstance",
    [
        field!(OacFields, instance_id, Ty::Prim(Prim::U64)),
        field!(OacFields, name, NAME),
        field!(OacFields, param_count, Ty::Count { prim: Prim::U8, capacity: OAC_MAX_PARAMS, of: "params" }),
        field!(OacFields, params, Ty::Array(OAC_MAX_PARAMS, &NAME)),
    ]
);

tags!(ACTION_OUTCOME, action_outcome, ActionOutcome { None, Succeeded, Failed, Stopped });
tags!(
    FAILURE_REASON,
    failure_reason,
    FailureReason {
        None,
        TargetNotSeen,
        GraspMissed,
        ObjectSlipped,
        DoorDidNotOpen,
        DoorDidNotClose,
        BaseNotArrived,
        WrongLocation,
        HandNotEmpty,
        NotHolding,
        Timeout,
        LtmTimeout,
        UnknownOac,
        UnknownObject,
        WrongArity,
        UnknownAction,
        Vetoed,
        Aborted,
        SensorsLost,
        QueueFull,
        GoalUnreachable,
        NotTakenOver,
        SubOacFailed,
        InvalidCommand,
    }
);

impl Part for Name {
    const SHAPE: &'static Shape = &NAME_SHAPE;

    /// A name is UTF-8 by construction; one a corrupt peer filled with other bytes
    /// is written as the text the safe accessor reads (`"\u{fffd}"`).
    fn write(&self, w: &mut Writer<'_>, at: usize) {
        let bytes = self.as_str().as_bytes();
        w.u8(at + NAME_LEN, bytes.len() as u8);
        w.bytes(at + NAME_BYTES, bytes);
    }

    fn read(r: &Reader<'_>, at: usize) -> Result<Name, Fault> {
        let len = usize::from(r.u8(at + NAME_LEN));
        let text = r.utf8(at + NAME_LEN, len, at + NAME_BYTES, NAME_CAPACITY)?;
        Name::new(text)
            .map_err(|_| Fault::new(at + NAME_LEN, Problem::LengthOverCapacity { len, capacity: NAME_CAPACITY }))
    }
}

impl Part for Text {
    const SHAPE: &'static Shape = &TEXT_SHAPE;

    fn write(&self, w: &mut Writer<'_>, at: usize) {
        let bytes = self.as_str().as_bytes();
        w.u16(at + TEXT_LEN, bytes.len() as u16);
        w.bytes(at + TEXT_BYTES, bytes);
    }

    fn read(r: &Reader<'_>, at: usize) -> Result<Text, Fault> {
        let len = usize::from(r.u16(at + TEXT_LEN));
        let text = r.utf8(at + TEXT_LEN, len, at + TEXT_BYTES, TEXT_CAPACITY)?;
        Text::new(text)
            .map_err(|_| Fault::new(at + TEXT_LEN, Problem::LengthOverCapacity { len, capacity: TEXT_CAPACITY }))
    }
}

impl Part for OacInstance {
    const SHAPE: &'static Shape = &OAC_SHAPE;

    fn write(&self, w: &mut Writer<'_>, at: usize) {
        w.u64(at + OAC_ID, self.instance_id);
        self.name.write(w, at + OAC_NAME);
        let params = self.params();
        w.u8(at + OAC_PARAM_COUNT, params.len() as u8);
        for (i, param) in params.iter().enumerate() {
            param.write(w, at + OAC_PARAMS + i * size_of::<Name>());
        }
    }

    fn read(r: &Reader<'_>, at: usize) -> Result<OacInstance, Fault> {
        let mut oac = OacInstance::NONE;
        oac.instance_id = r.u64(at + OAC_ID);
        oac.name = Name::read(r, at + OAC_NAME)?;
        let count_at = at + OAC_PARAM_COUNT;
        let count = r.count_u8(count_at, OAC_MAX_PARAMS)?;
        for i in 0..count {
            let param = Name::read(r, at + OAC_PARAMS + i * size_of::<Name>())?;
            oac.push_param(param).map_err(|_| Fault::over_capacity(count_at, count, OAC_MAX_PARAMS))?;
        }
        Ok(oac)
    }
}
