//! [`StmSnapshot`] and its parts: [`StmObject`], [`Property`], [`Value`].
//!
//! [`Value`] is a data-carrying `#[repr(C)]` enum, laid out as a `u32` tag followed
//! by a union of the variants' payloads (`ValueFields` mirrors that; a test compares
//! both offsets with the memory of each variant). A snapshot's encoding visits the
//! used objects and, of each, the used properties: never the capacity.

use super::common::NAME;
use super::layout::{EnumDesc, Prim, Shape, Ty, Variant, field, shape};
use super::{ExactBytes, ExactError, Fault, Part, Problem, Reader, Writer, decode_checked};
use crate::capacity::{STM_MAX_OBJECTS, STM_MAX_PROPERTIES};
use crate::name::Name;
use crate::stm::{Property, StmObject, StmSnapshot, Value};

/// The payload union of [`Value`]: one member per variant, as `#[repr(C)]` lays it out.
#[allow(dead_code)] // A layout mirror: only its offsets are used, it is never built.
#[derive(Clone, Copy)]
#[repr(C)]
union ValuePayload {
    boolean: bool,
    int: i64,
    float: f64,
    symbol: Name,
    reference: Name,
    vec3: [f32; 3],
}

/// [`Value`] as `#[repr(C)]` lays out a data-carrying enum: tag, then the union.
#[allow(dead_code)] // A layout mirror: only its offsets are used, it is never built.
#[repr(C)]
pub(crate) struct ValueFields {
    tag: u32,
    payload: ValuePayload,
}
const _: () =
    assert!(size_of::<ValueFields>() == size_of::<Value>() && align_of::<ValueFields>() == align_of::<Value>());
const _: () = assert!(size_of::<Value>() == 40 && align_of::<Value>() == 8);

/// [`StmObject`]'s fields (private there) in their order; `MaybeUninit<Property>`
/// has the layout of `Property`.
#[allow(dead_code)] // A layout mirror: only its offsets are used, it is never built.
#[repr(C)]
struct ObjectFields {
    id: Name,
    property_count: u32,
    properties: [Property; STM_MAX_PROPERTIES],
}
const _: () = assert!(
    size_of::<ObjectFields>() == size_of::<StmObject>() && align_of::<ObjectFields>() == align_of::<StmObject>()
);

/// [`StmSnapshot`]'s fields in their order (the public ones are taken from the
/// type itself).
#[allow(dead_code)] // A layout mirror: only its offsets are used, it is never built.
#[repr(C)]
struct SnapshotFields {
    sequence: u64,
    tick: u64,
    timestamp_ns: u64,
    object_count: u32,
    objects: [StmObject; STM_MAX_OBJECTS],
}
const _: () = assert!(
    size_of::<SnapshotFields>() == size_of::<StmSnapshot>()
        && align_of::<SnapshotFields>() == align_of::<StmSnapshot>()
);

pub(crate) const VALUE_TAG_AT: usize = core::mem::offset_of!(ValueFields, tag);
pub(crate) const VALUE_PAYLOAD_AT: usize = core::mem::offset_of!(ValueFields, payload);
const _: () = assert!(VALUE_TAG_AT == 0 && VALUE_PAYLOAD_AT == 8);

const TAG_BOOL: u32 = 0;
const TAG_INT: u32 = 1;
const TAG_FLOAT: u32 = 2;
const TAG_SYMBOL: u32 = 3;
const TAG_REF: u32 = 4;
const TAG_VEC3: u32 = 5;

/// The tags of [`Value`]: `#[repr(C)]` numbers the variants from 0 in order.
pub(crate) const VALUE_TAG: EnumDesc = EnumDesc {
    name: "Value",
    variants: &[
        ("Bool", TAG_BOOL),
        ("Int", TAG_INT),
        ("Float", TAG_FLOAT),
        ("Symbol", TAG_SYMBOL),
        ("Ref", TAG_REF),
        ("Vec3", TAG_VEC3),
    ],
};

const VALUE_SHAPE: Shape = shape!(
    Value,
    "Value",
    [
        field!(ValueFields, tag, Ty::Enum(&VALUE_TAG)),
        field!(
            ValueFields,
            payload,
            Ty::Union {
                tag: "tag",
                size: size_of::<ValuePayload>(),
                variants: &[
                    Variant { name: "Bool", ty: Ty::Prim(Prim::Bool) },
                    Variant { name: "Int", ty: Ty::Prim(Prim::I64) },
                    Variant { name: "Float", ty: Ty::Prim(Prim::F64) },
                    Variant { name: "Symbol", ty: NAME },
                    Variant { name: "Ref", ty: NAME },
                    Variant { name: "Vec3", ty: Ty::Array(3, &Ty::Prim(Prim::F32)) },
                ],
            }
        ),
    ]
);

const PROPERTY_SHAPE: Shape = shape!(
    Property,
    "Property",
    [
        field!(Property, key, NAME),
        field!(Property, value, Ty::Struct(&VALUE_SHAPE)),
        field!(Property, stamp_ns, Ty::Prim(Prim::U64)),
        field!(Property, horizon_ms, Ty::Prim(Prim::U32)),
    ]
);

const OBJECT_SHAPE: Shape = shape!(
    StmObject,
    "StmObject",
    [
        field!(ObjectFields, id, NAME),
        field!(
            ObjectFields,
            property_count,
            Ty::Count { prim: Prim::U32, capacity: STM_MAX_PROPERTIES, of: "properties" }
        ),
        field!(ObjectFields, properties, Ty::Array(STM_MAX_PROPERTIES, &Ty::Struct(&PROPERTY_SHAPE))),
    ]
);

const SNAPSHOT_SHAPE: Shape = shape!(
    StmSnapshot,
    "StmSnapshot",
    [
        field!(StmSnapshot, sequence, Ty::Prim(Prim::U64)),
        field!(StmSnapshot, tick, Ty::Prim(Prim::U64)),
        field!(StmSnapshot, timestamp_ns, Ty::Prim(Prim::U64)),
        field!(SnapshotFields, object_count, Ty::Count { prim: Prim::U32, capacity: STM_MAX_OBJECTS, of: "objects" }),
        field!(SnapshotFields, objects, Ty::Array(STM_MAX_OBJECTS, &Ty::Struct(&OBJECT_SHAPE))),
    ]
);

const OBJECT_ID: usize = core::mem::offset_of!(ObjectFields, id);
const OBJECT_PROPERTY_COUNT: usize = core::mem::offset_of!(ObjectFields, property_count);
const OBJECT_PROPERTIES: usize = core::mem::offset_of!(ObjectFields, properties);
const SNAPSHOT_OBJECT_COUNT: usize = core::mem::offset_of!(SnapshotFields, object_count);
const SNAPSHOT_OBJECTS: usize = core::mem::offset_of!(SnapshotFields, objects);

impl Part for Value {
    const SHAPE: &'static Shape = &VALUE_SHAPE;

    fn write(&self, w: &mut Writer<'_>, at: usize) {
        let tag_at = at + VALUE_TAG_AT;
        let payload_at = at + VALUE_PAYLOAD_AT;
        match self {
            Value::Bool(b) => {
                w.u32(tag_at, TAG_BOOL);
                w.bool(payload_at, *b);
            }
            Value::Int(i) => {
                w.u32(tag_at, TAG_INT);
                w.i64(payload_at, *i);
            }
            Value::Float(f) => {
                w.u32(tag_at, TAG_FLOAT);
                w.f64(payload_at, *f);
            }
            Value::Symbol(name) => {
                w.u32(tag_at, TAG_SYMBOL);
                name.write(w, payload_at);
            }
            Value::Ref(name) => {
                w.u32(tag_at, TAG_REF);
                name.write(w, payload_at);
            }
            Value::Vec3(v) => {
                w.u32(tag_at, TAG_VEC3);
                w.f32s(payload_at, v);
            }
        }
    }

    fn read(r: &Reader<'_>, at: usize) -> Result<Value, Fault> {
        let payload_at = at + VALUE_PAYLOAD_AT;
        let tag_at = at + VALUE_TAG_AT;
        Ok(match r.u32(tag_at) {
            TAG_BOOL => Value::Bool(r.bool(payload_at)?),
            TAG_INT => Value::Int(r.i64(payload_at)),
            TAG_FLOAT => Value::Float(r.f64(payload_at)),
            TAG_SYMBOL => Value::Symbol(Name::read(r, payload_at)?),
            TAG_REF => Value::Ref(Name::read(r, payload_at)?),
            TAG_VEC3 => Value::Vec3(r.f32s(payload_at)),
            tag => return Err(Fault::new(tag_at, Problem::UnknownTag { enum_name: VALUE_TAG.name, tag })),
        })
    }
}

impl Part for Property {
    const SHAPE: &'static Shape = &PROPERTY_SHAPE;

    fn write(&self, w: &mut Writer<'_>, at: usize) {
        self.key.write(w, at + core::mem::offset_of!(Property, key));
        self.value.write(w, at + core::mem::offset_of!(Property, value));
        w.u64(at + core::mem::offset_of!(Property, stamp_ns), self.stamp_ns);
        w.u32(at + core::mem::offset_of!(Property, horizon_ms), self.horizon_ms);
    }

    fn read(r: &Reader<'_>, at: usize) -> Result<Property, Fault> {
        Ok(Property {
            key: Name::read(r, at + core::mem::offset_of!(Property, key))?,
            value: Value::read(r, at + core::mem::offset_of!(Property, value))?,
            stamp_ns: r.u64(at + core::mem::offset_of!(Property, stamp_ns)),
            horizon_ms: r.u32(at + core::mem::offset_of!(Property, horizon_ms)),
        })
    }
}

fn write_object(object: &StmObject, w: &mut Writer<'_>, at: usize) {
    object.id().write(w, at + OBJECT_ID);
    let properties = object.properties();
    w.count(at + OBJECT_PROPERTY_COUNT, properties.len());
    for (j, property) in properties.iter().enumerate() {
        property.write(w, at + OBJECT_PROPERTIES + j * size_of::<Property>());
    }
}

/// Reads the object at `at` into a new object of `snapshot`, through
/// [`StmSnapshot::push_object`] and [`StmObject::set`].
fn read_object(r: &Reader<'_>, at: usize, snapshot: &mut StmSnapshot, count_at: usize) -> Result<(), Fault> {
    let id = Name::read(r, at + OBJECT_ID)?;
    let property_count_at = at + OBJECT_PROPERTY_COUNT;
    let property_count = r.count(property_count_at, STM_MAX_PROPERTIES)?;
    let object =
        snapshot.push_object(id).map_err(|_| Fault::over_capacity(count_at, STM_MAX_OBJECTS + 1, STM_MAX_OBJECTS))?;
    for j in 0..property_count {
        let property_at = at + OBJECT_PROPERTIES + j * size_of::<Property>();
        let p = Property::read(r, property_at)?;
        object
            .set(p.key, p.value, p.stamp_ns, p.horizon_ms)
            .map_err(|_| Fault::over_capacity(property_count_at, property_count, STM_MAX_PROPERTIES))?;
        // `set` replaces a key it already has: a repeated key would shrink the object.
        if object.properties().len() != j + 1 {
            let key_at = property_at + core::mem::offset_of!(Property, key);
            return Err(Fault::new(key_at, Problem::DuplicateKey { key: p.key.as_str().to_owned() }));
        }
    }
    Ok(())
}

impl StmSnapshot {
    /// Writes the snapshot through `w` (the body of [`ExactBytes::encode_into`]).
    pub(crate) fn write_exact(&self, w: &mut Writer<'_>) {
        w.u64(core::mem::offset_of!(StmSnapshot, sequence), self.sequence);
        w.u64(core::mem::offset_of!(StmSnapshot, tick), self.tick);
        w.u64(core::mem::offset_of!(StmSnapshot, timestamp_ns), self.timestamp_ns);
        let objects = self.objects();
        w.count(SNAPSHOT_OBJECT_COUNT, objects.len());
        for (i, object) in objects.iter().enumerate() {
            write_object(object, w, SNAPSHOT_OBJECTS + i * size_of::<StmObject>());
        }
    }

    fn read_exact(r: &Reader<'_>) -> Result<Box<StmSnapshot>, Fault> {
        let mut snapshot = StmSnapshot::new_boxed();
        snapshot.sequence = r.u64(core::mem::offset_of!(StmSnapshot, sequence));
        snapshot.tick = r.u64(core::mem::offset_of!(StmSnapshot, tick));
        snapshot.timestamp_ns = r.u64(core::mem::offset_of!(StmSnapshot, timestamp_ns));
        let count = r.count(SNAPSHOT_OBJECT_COUNT, STM_MAX_OBJECTS)?;
        for i in 0..count {
            read_object(r, SNAPSHOT_OBJECTS + i * size_of::<StmObject>(), &mut snapshot, SNAPSHOT_OBJECT_COUNT)?;
        }
        Ok(snapshot)
    }
}

pub(crate) const SNAPSHOT: &Shape = &SNAPSHOT_SHAPE;

impl ExactBytes for StmSnapshot {
    const SCHEMA: &'static str = "spoac.v1.StmSnapshot";

    fn layout() -> String {
        super::layout::render(Self::SCHEMA, SNAPSHOT)
    }

    /// Zero-fills [`ExactBytes::SIZE`] bytes once, then writes the header, and of
    /// each used object its id, count and used properties: the work grows with the
    /// objects and properties the snapshot holds, not with its capacity.
    fn encode_into(&self, out: &mut Vec<u8>) {
        Writer::append(out, Self::SIZE, |w| self.write_exact(w));
    }

    fn decode(bytes: &[u8]) -> Result<Box<Self>, ExactError> {
        decode_checked(bytes, SNAPSHOT, StmSnapshot::read_exact)
    }
}
