//! The exact-bytes codec of the hot-path payloads: how a recording stores a
//! `#[repr(C)]` shared-memory payload as the bytes of its in-memory layout, and how
//! a reader gets a validated value back from them.
//!
//! Every payload that travels on a [`services`](crate::services) topic
//! ([`StmSnapshot`], [`CeaEvent`], [`CeaCommand`], [`LoopStats`], [`PlanCommand`],
//! [`PlannerEvent`], [`SensorFrame`], [`MotorCommand`]) implements [`ExactBytes`]:
//!
//! * [`ExactBytes::SCHEMA`] is the type's iceoryx2 type name with its version
//!   (`spoac.v1.StmSnapshot`), the name two processes compare to detect a schema
//!   mismatch; a recording names its channels' schemas with it and a reader checks
//!   it with [`check_schema`].
//! * [`ExactBytes::layout`] is the text of the schema record: every field's offset,
//!   size and type, the enum tags with their values, the capacities.
//! * [`ExactBytes::encode_into`] writes each field at its offset (little-endian, the
//!   `#[repr(C)]` layout of this build) and leaves padding, unused capacity slots and
//!   the bytes of a name past its length zero. It never reads the value's memory as
//!   bytes (padding and `MaybeUninit` slots are not readable), and it visits only
//!   the used objects and properties of a snapshot: beyond one zero fill of
//!   [`ExactBytes::SIZE`] bytes, encoding costs what the value holds, not its capacity.
//! * [`ExactBytes::decode`] validates everything (length, enum tags, bools, counts,
//!   name lengths, UTF-8, and that every byte the encoder leaves zero is zero) and
//!   rebuilds the value through the type's own safe constructors. Its errors name
//!   the schema, the byte offset and the field path.
//!
//! Nothing here uses `unsafe`: values are taken apart through their public fields and
//! accessors, and offsets come from `offset_of!` (of the type itself, or of a private
//! mirror of its fields whose size and alignment are asserted equal at compile time
//! and whose offsets a test compares with the real type's memory).
//!
//! ```
//! use spoac_ipc_schema::exact::{ExactBytes, check_schema};
//! use spoac_ipc_schema::{Name, StmSnapshot, Value};
//!
//! let mut snapshot = StmSnapshot::new_boxed();
//! snapshot.tick = 7;
//! snapshot.push_object(Name::new("cup1")?)?.set(Name::new("isObject")?, Value::Bool(true), 0, 0)?;
//! let bytes = snapshot.encode();
//! assert_eq!(bytes.len(), StmSnapshot::SIZE);
//!
//! check_schema::<StmSnapshot>("spoac.v1.StmSnapshot")?;
//! let back = StmSnapshot::decode(&bytes)?;
//! assert_eq!(back, snapshot);
//! assert!(StmSnapshot::layout().contains("property_count"));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod cea;
mod common;
mod layout;
mod plan;
mod robot;
mod stm;
#[cfg(test)]
mod tests;

use layout::Shape;

#[cfg(doc)]
use crate::{CeaCommand, CeaEvent, LoopStats, MotorCommand, PlanCommand, PlannerEvent, SensorFrame, StmSnapshot};

/// The message encoding a recording names for channels of exact bytes.
pub const MESSAGE_ENCODING: &str = "spoac-exact-bytes";
/// The schema encoding a recording names for the text of [`ExactBytes::layout`].
pub const SCHEMA_ENCODING: &str = "spoac-exact-layout";

/// A fixed-size payload stored as the exact bytes of its `#[repr(C)]` layout.
pub trait ExactBytes: Sized {
    /// The schema name: the type's iceoryx2 type name, e.g. `"spoac.v1.StmSnapshot"`.
    const SCHEMA: &'static str;
    /// `size_of::<Self>()`: every encoding is exactly this long.
    const SIZE: usize = core::mem::size_of::<Self>();

    /// A plain-text description of the layout for the schema record: every field
    /// with offset, size and type, enum tags with their values, capacities,
    /// endianness, and that padding and unused slots are zero.
    fn layout() -> String;

    /// Appends exactly [`ExactBytes::SIZE`] bytes: each field at its offset, padding
    /// and unused capacity slots zero. Visits only the used part of the value.
    fn encode_into(&self, out: &mut Vec<u8>);

    /// Decodes and validates `bytes` and rebuilds the value through its safe
    /// constructors.
    fn decode(bytes: &[u8]) -> Result<Box<Self>, ExactError>;

    /// The encoding in a new buffer of [`ExactBytes::SIZE`] bytes.
    fn encode(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(Self::SIZE);
        self.encode_into(&mut out);
        out
    }
}

/// The schema name and schema text of `T`, as a recording's schema record holds them.
pub fn schema_of<T: ExactBytes>() -> (&'static str, String) {
    (T::SCHEMA, T::layout())
}

/// Checks that a recording's schema name is the one this build reads for `T`.
pub fn check_schema<T: ExactBytes>(found: &str) -> Result<(), ExactError> {
    if found == T::SCHEMA {
        Ok(())
    } else {
        Err(ExactError::SchemaMismatch { found: found.to_owned(), expected: T::SCHEMA })
    }
}

/// Why bytes do not decode into a payload.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum ExactError {
    /// The bytes are not exactly the payload's size.
    #[error("{schema}: {found} bytes, but this build's {schema} is exactly {expected} bytes")]
    Length {
        /// The schema that was decoded.
        schema: &'static str,
        /// [`ExactBytes::SIZE`].
        expected: usize,
        /// The length of the bytes.
        found: usize,
    },
    /// A field holds something the type cannot hold.
    #[error("{schema}: byte {offset} ({field}): {problem}")]
    Invalid {
        /// The schema that was decoded.
        schema: &'static str,
        /// Offset of the offending byte (the first byte of the field, or the exact
        /// byte for a non-zero padding byte).
        offset: usize,
        /// Path of the field that holds it (`objects[3].properties[2].value.tag`).
        field: String,
        /// What is wrong.
        problem: Problem,
    },
    /// A recording's schema is not the one this build reads.
    #[error("recording has {found}, this build reads {expected}")]
    SchemaMismatch {
        /// The schema name in the recording.
        found: String,
        /// The schema name of this build ([`ExactBytes::SCHEMA`]).
        expected: &'static str,
    },
}

/// What is wrong with one field of an encoding.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum Problem {
    /// An enum tag that the enum does not have.
    #[error("unknown {enum_name} tag {tag}")]
    UnknownTag {
        /// The enum (`CeaEventKind`, `Value`).
        enum_name: &'static str,
        /// The tag found.
        tag: u32,
    },
    /// A bool byte that is neither 0 nor 1.
    #[error("bool byte {byte}, expected 0 or 1")]
    NotBool {
        /// The byte found.
        byte: u8,
    },
    /// A count of used slots above the array's capacity.
    #[error("count {count} exceeds the capacity of {capacity}")]
    CountOverCapacity {
        /// The count found.
        count: u64,
        /// The capacity of the array.
        capacity: usize,
    },
    /// A name or text length above its capacity.
    #[error("length {len} exceeds the capacity of {capacity} bytes")]
    LengthOverCapacity {
        /// The length found.
        len: usize,
        /// The capacity in bytes.
        capacity: usize,
    },
    /// The used bytes of a name or text are not UTF-8.
    #[error("the text is not UTF-8 (invalid byte at index {index})")]
    NotUtf8 {
        /// Index of the first invalid byte within the text.
        index: usize,
    },
    /// Two properties of one object have the same key (an object holds a key once).
    #[error("key {key:?} is already a property of this object")]
    DuplicateKey {
        /// The repeated key.
        key: String,
    },
    /// A byte this build writes as zero (padding, an unused slot, the tail of a
    /// name) is not zero: the bytes come from another layout or are corrupt.
    #[error(
        "byte 0x{found:02x} where this build writes 0x{expected:02x} (padding, unused slots and name tails are zero)"
    )]
    NotCanonical {
        /// The byte found.
        found: u8,
        /// The byte this build's encoder writes there.
        expected: u8,
    },
}

/// A problem at an offset, before the schema and field path are attached.
#[derive(Debug)]
pub(crate) struct Fault {
    offset: usize,
    problem: Problem,
}

impl Fault {
    pub(crate) fn new(offset: usize, problem: Problem) -> Fault {
        Fault { offset, problem }
    }

    /// A count at `offset` that a container refused: more than its capacity.
    pub(crate) fn over_capacity(offset: usize, count: usize, capacity: usize) -> Fault {
        Fault::new(offset, Problem::CountOverCapacity { count: count as u64, capacity })
    }

    fn into_error(self, schema: &'static str, shape: &Shape) -> ExactError {
        ExactError::Invalid {
            schema,
            offset: self.offset,
            field: layout::path_at(shape, self.offset),
            problem: self.problem,
        }
    }
}

/// Writes fields at offsets into a zeroed buffer of one payload's size.
pub(crate) struct Writer<'a> {
    buf: &'a mut [u8],
    /// The (offset, length) of every write, when a test asks for them.
    spans: Option<&'a mut Vec<(usize, usize)>>,
}

impl<'a> Writer<'a> {
    /// Appends `size` zero bytes to `out` and lets `write` fill in the fields.
    pub(crate) fn append(out: &mut Vec<u8>, size: usize, write: impl FnOnce(&mut Writer<'_>)) {
        let start = out.len();
        // One zero fill gives every padding byte and unused slot its zero; the
        // writer then touches only the fields that are in use.
        out.resize(start + size, 0);
        write(&mut Writer { buf: &mut out[start..], spans: None });
    }

    #[cfg(test)]
    pub(crate) fn traced(buf: &'a mut [u8], spans: &'a mut Vec<(usize, usize)>) -> Writer<'a> {
        Writer { buf, spans: Some(spans) }
    }

    pub(crate) fn bytes(&mut self, at: usize, bytes: &[u8]) {
        self.buf[at..at + bytes.len()].copy_from_slice(bytes);
        if let Some(spans) = &mut self.spans {
            spans.push((at, bytes.len()));
        }
    }

    pub(crate) fn u8(&mut self, at: usize, value: u8) {
        self.bytes(at, &[value]);
    }

    pub(crate) fn u16(&mut self, at: usize, value: u16) {
        self.bytes(at, &value.to_le_bytes());
    }

    pub(crate) fn u32(&mut self, at: usize, value: u32) {
        self.bytes(at, &value.to_le_bytes());
    }

    pub(crate) fn u64(&mut self, at: usize, value: u64) {
        self.bytes(at, &value.to_le_bytes());
    }

    pub(crate) fn i64(&mut self, at: usize, value: i64) {
        self.bytes(at, &value.to_le_bytes());
    }

    pub(crate) fn f32(&mut self, at: usize, value: f32) {
        self.bytes(at, &value.to_bits().to_le_bytes());
    }

    pub(crate) fn f64(&mut self, at: usize, value: f64) {
        self.bytes(at, &value.to_bits().to_le_bytes());
    }

    pub(crate) fn f32s(&mut self, at: usize, values: &[f32]) {
        for (i, value) in values.iter().enumerate() {
            self.f32(at + 4 * i, *value);
        }
    }

    pub(crate) fn bool(&mut self, at: usize, value: bool) {
        self.u8(at, u8::from(value));
    }

    /// A count of used slots, written as the `u32` the types keep.
    pub(crate) fn count(&mut self, at: usize, count: usize) {
        self.u32(at, count as u32);
    }
}

/// Reads fields at offsets from bytes of exactly one payload's size.
pub(crate) struct Reader<'a> {
    bytes: &'a [u8],
}

impl Reader<'_> {
    pub(crate) fn array<const N: usize>(&self, at: usize) -> [u8; N] {
        let mut out = [0; N];
        out.copy_from_slice(&self.bytes[at..at + N]);
        out
    }

    pub(crate) fn slice(&self, at: usize, len: usize) -> &[u8] {
        &self.bytes[at..at + len]
    }

    pub(crate) fn u8(&self, at: usize) -> u8 {
        self.bytes[at]
    }

    pub(crate) fn u16(&self, at: usize) -> u16 {
        u16::from_le_bytes(self.array(at))
    }

    pub(crate) fn u32(&self, at: usize) -> u32 {
        u32::from_le_bytes(self.array(at))
    }

    pub(crate) fn u64(&self, at: usize) -> u64 {
        u64::from_le_bytes(self.array(at))
    }

    pub(crate) fn i64(&self, at: usize) -> i64 {
        i64::from_le_bytes(self.array(at))
    }

    pub(crate) fn f32(&self, at: usize) -> f32 {
        f32::from_bits(self.u32(at))
    }

    pub(crate) fn f64(&self, at: usize) -> f64 {
        f64::from_bits(self.u64(at))
    }

    pub(crate) fn f32s<const N: usize>(&self, at: usize) -> [f32; N] {
        core::array::from_fn(|i| self.f32(at + 4 * i))
    }

    pub(crate) fn bool(&self, at: usize) -> Result<bool, Fault> {
        match self.u8(at) {
            0 => Ok(false),
            1 => Ok(true),
            byte => Err(Fault::new(at, Problem::NotBool { byte })),
        }
    }

    /// A `u32` count of used slots, at most `capacity`.
    pub(crate) fn count(&self, at: usize, capacity: usize) -> Result<usize, Fault> {
        let count = self.u32(at);
        if count as usize > capacity {
            return Err(Fault::new(at, Problem::CountOverCapacity { count: u64::from(count), capacity }));
        }
        Ok(count as usize)
    }

    /// A `u8` count of used slots, at most `capacity`.
    pub(crate) fn count_u8(&self, at: usize, capacity: usize) -> Result<usize, Fault> {
        let count = usize::from(self.u8(at));
        if count > capacity {
            return Err(Fault::over_capacity(at, count, capacity));
        }
        Ok(count)
    }

    /// An enum tag (`u32`) through the enum's table of known tags.
    pub(crate) fn tag<E>(&self, at: usize, desc: &layout::EnumDesc, known: fn(u32) -> Option<E>) -> Result<E, Fault> {
        let tag = self.u32(at);
        known(tag).ok_or(Fault::new(at, Problem::UnknownTag { enum_name: desc.name, tag }))
    }

    /// `len` bytes at `at` as UTF-8 of at most `capacity` bytes.
    pub(crate) fn utf8(&self, len_at: usize, len: usize, at: usize, capacity: usize) -> Result<&str, Fault> {
        if len > capacity {
            return Err(Fault::new(len_at, Problem::LengthOverCapacity { len, capacity }));
        }
        core::str::from_utf8(self.slice(at, len))
            .map_err(|e| Fault::new(at + e.valid_up_to(), Problem::NotUtf8 { index: e.valid_up_to() }))
    }
}

/// How a type (top-level or nested) is written and read at an offset.
pub(crate) trait Part: Sized {
    /// Its layout table.
    const SHAPE: &'static Shape;
    /// Writes every used field at `at + offset`.
    fn write(&self, w: &mut Writer<'_>, at: usize);
    /// Reads and validates every field at `at + offset`.
    fn read(r: &Reader<'_>, at: usize) -> Result<Self, Fault>;
}

/// The common part of every [`ExactBytes::decode`]: the length check, `read`, the
/// conversion of a fault into an error with its field path, and the check that the
/// bytes are exactly what this build writes for the value (so that every padding
/// byte, unused slot and name tail is zero, and nothing was silently dropped).
pub(crate) fn decode_checked<T: ExactBytes>(
    bytes: &[u8],
    shape: &Shape,
    read: impl FnOnce(&Reader<'_>) -> Result<Box<T>, Fault>,
) -> Result<Box<T>, ExactError> {
    if bytes.len() != T::SIZE {
        return Err(ExactError::Length { schema: T::SCHEMA, expected: T::SIZE, found: bytes.len() });
    }
    let value = read(&Reader { bytes }).map_err(|fault| fault.into_error(T::SCHEMA, shape))?;
    let again = value.encode();
    if let Some(offset) = again.iter().zip(bytes).position(|(a, b)| a != b) {
        let problem = Problem::NotCanonical { found: bytes[offset], expected: again[offset] };
        return Err(Fault::new(offset, problem).into_error(T::SCHEMA, shape));
    }
    Ok(value)
}

/// Implements [`ExactBytes`] for a payload whose [`Part`] reads it by value.
macro_rules! exact_bytes_by_value {
    ($ty:ty, $schema:literal) => {
        impl $crate::exact::ExactBytes for $ty {
            const SCHEMA: &'static str = $schema;

            fn layout() -> String {
                $crate::exact::layout::render(Self::SCHEMA, <$ty as $crate::exact::Part>::SHAPE)
            }

            fn encode_into(&self, out: &mut Vec<u8>) {
                $crate::exact::Writer::append(out, Self::SIZE, |w| $crate::exact::Part::write(self, w, 0));
            }

            fn decode(bytes: &[u8]) -> Result<Box<Self>, $crate::exact::ExactError> {
                $crate::exact::decode_checked(bytes, <$ty as $crate::exact::Part>::SHAPE, |r| {
                    <$ty as $crate::exact::Part>::read(r, 0).map(Box::new)
                })
            }
        }
    };
}
pub(crate) use exact_bytes_by_value;
