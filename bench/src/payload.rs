//! The benchmark payloads: fixed-size `#[repr(C)]` shared-memory types of 64 B,
//! 1 KiB, 16 KiB and 64 KiB (`spoac.bench.v1.*`), plus the real [`StmSnapshot`]
//! filled to capacity, and for each the same content as a postcard document for
//! the Unix-socket baseline.
//!
//! Every payload carries a [`BenchHeader`]: a sequence number and the sender's
//! `CLOCK_MONOTONIC` reading, written last, immediately before the send. The
//! receiver reads the clock as soon as it holds the message (a sample reference,
//! a decoded document, a boxed value), so the figure is transport latency: it
//! excludes producing the content (the sender writes it before stamping) and
//! consuming it (the receiver checks it after reading the clock).

use core::fmt::{self, Debug};
use core::mem::{MaybeUninit, size_of};

use serde::{Deserialize, Deserializer, Serialize, Serializer};
use spoac_ipc_schema::iceoryx2::prelude::ZeroCopySend;
use spoac_ipc_schema::{Name, STM_MAX_OBJECTS, STM_MAX_PROPERTIES, StmSnapshot, Value};

/// Sequence number and send time of one benchmark message.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[repr(C)]
#[type_name("spoac.bench.v1.BenchHeader")]
pub struct BenchHeader {
    /// Message index within the run (warm-up included).
    pub sequence: u64,
    /// The sender's CLOCK_MONOTONIC (ns) just before the send.
    pub sent_ns: u64,
}

/// Bytes of [`BenchHeader`].
pub const HEADER_BYTES: usize = size_of::<BenchHeader>();

/// A payload the transport benchmark can carry over every path.
pub trait BenchPayload: ZeroCopySend + Debug + Send + Sync + Sized + 'static {
    /// Label in tables (`64 B`, `snapshot`).
    const LABEL: &'static str;
    /// The postcard document with the same content, for the socket baseline;
    /// decoding borrows strings and byte strings from the receive buffer.
    type Doc<'a>: Serialize + Deserialize<'a>
    where
        Self: 'a;

    /// The content the sender publishes (built once, on the heap).
    fn template() -> Box<Self>;
    /// Initialises `slot` with the template's content and `sequence`; the send
    /// time stays 0 until [`BenchPayload::stamp`].
    fn write(slot: &mut MaybeUninit<Self>, template: &Self, sequence: u64);
    /// Writes the send time (the last write before sending).
    fn stamp(&mut self, sent_ns: u64);
    /// Sequence and send time.
    fn header(&self) -> BenchHeader;
    /// Whether the content is that of message `sequence` (checked after timing).
    fn verify(&self, template: &Self, sequence: u64) -> bool;
    /// The template as a document.
    fn doc(template: &Self) -> Self::Doc<'_>;
    /// Sets a document's sequence and send time.
    fn set_doc_header(doc: &mut Self::Doc<'_>, header: BenchHeader);
    /// A decoded document's sequence and send time.
    fn doc_header(doc: &Self::Doc<'_>) -> BenchHeader;
}

/// A byte string that postcard writes and reads in one piece (serde's `[u8]`
/// would go element by element), borrowed from the buffer when decoding.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ByteSlice<'a>(pub &'a [u8]);

impl Serialize for ByteSlice<'_> {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_bytes(self.0)
    }
}

impl<'de: 'a, 'a> Deserialize<'de> for ByteSlice<'a> {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        <&'de [u8]>::deserialize(deserializer).map(ByteSlice)
    }
}

/// The socket baseline's document for the byte payloads.
#[derive(Debug, Serialize, Deserialize)]
pub struct BytesDoc<'a> {
    /// As [`BenchHeader::sequence`].
    pub sequence: u64,
    /// As [`BenchHeader::sent_ns`].
    pub sent_ns: u64,
    /// The payload bytes after the header.
    #[serde(borrow)]
    pub data: ByteSlice<'a>,
}

macro_rules! byte_payload {
    ($(#[$doc:meta])* $name:ident, $size:expr, $label:expr, $type_name:tt) => {
        $(#[$doc])*
        #[derive(Clone, Copy, ZeroCopySend)]
        #[repr(C)]
        #[type_name($type_name)]
        pub struct $name {
            /// Sequence and send time.
            pub header: BenchHeader,
            /// Content: the template's bytes, the last one the sequence's low byte.
            pub data: [u8; $size - HEADER_BYTES],
        }

        const _: () = assert!(size_of::<$name>() == $size);

        impl Debug for $name {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.debug_struct(stringify!($name)).field("header", &self.header).finish_non_exhaustive()
            }
        }

        impl BenchPayload for $name {
            const LABEL: &'static str = $label;
            type Doc<'a> = BytesDoc<'a>;

            fn template() -> Box<Self> {
                let mut data = [0u8; $size - HEADER_BYTES];
                for (i, byte) in data.iter_mut().enumerate() {
                    *byte = (i * 31 % 251) as u8;
                }
                Box::new($name { header: BenchHeader { sequence: 0, sent_ns: 0 }, data })
            }

            fn write(slot: &mut MaybeUninit<Self>, template: &Self, sequence: u64) {
                let ptr = slot.as_mut_ptr();
                // SAFETY: both fields are written through raw pointers into `slot`;
                // the data is copied from a valid template of the same type.
                unsafe {
                    core::ptr::addr_of_mut!((*ptr).header).write(BenchHeader { sequence, sent_ns: 0 });
                    let data = core::ptr::addr_of_mut!((*ptr).data);
                    core::ptr::copy_nonoverlapping(&template.data, data, 1);
                    (*data)[$size - HEADER_BYTES - 1] = sequence as u8;
                }
            }

            fn stamp(&mut self, sent_ns: u64) {
                self.header.sent_ns = sent_ns;
            }

            fn header(&self) -> BenchHeader {
                self.header
            }

            fn verify(&self, template: &Self, sequence: u64) -> bool {
                let last = self.data.len() - 1;
                self.header.sequence == sequence
                    && self.data[last] == sequence as u8
                    && self.data[..last] == template.data[..last]
            }

            fn doc(template: &Self) -> BytesDoc<'_> {
                BytesDoc { sequence: 0, sent_ns: 0, data: ByteSlice(&template.data) }
            }

            fn set_doc_header(doc: &mut BytesDoc<'_>, header: BenchHeader) {
                doc.sequence = header.sequence;
                doc.sent_ns = header.sent_ns;
            }

            fn doc_header(doc: &BytesDoc<'_>) -> BenchHeader {
                BenchHeader { sequence: doc.sequence, sent_ns: doc.sent_ns }
            }
        }
    };
}

byte_payload!(
    /// 64 bytes: a command or an event.
    Payload64, 64, "64 B", "spoac.bench.v1.Payload64"
);
byte_payload!(
    /// 1 KiB: a sensor frame.
    Payload1K, 1024, "1 KiB", "spoac.bench.v1.Payload1K"
);
byte_payload!(
    /// 16 KiB.
    Payload16K, 16 * 1024, "16 KiB", "spoac.bench.v1.Payload16K"
);
byte_payload!(
    /// 64 KiB.
    Payload64K, 64 * 1024, "64 KiB", "spoac.bench.v1.Payload64K"
);

/// The socket baseline's document for a snapshot: the same objects, keys and
/// values, as a postcard document (names borrowed from the buffer on decode).
#[derive(Debug, Serialize, Deserialize)]
pub struct SnapshotDoc<'a> {
    /// As [`StmSnapshot::sequence`].
    pub sequence: u64,
    /// As [`StmSnapshot::tick`].
    pub tick: u64,
    /// As [`StmSnapshot::timestamp_ns`] (the send time here).
    pub timestamp_ns: u64,
    /// The objects.
    #[serde(borrow)]
    pub objects: Vec<ObjectDoc<'a>>,
}

/// One STM object as a document.
#[derive(Debug, Serialize, Deserialize)]
pub struct ObjectDoc<'a> {
    /// Object id.
    pub id: &'a str,
    /// Its properties.
    #[serde(borrow)]
    pub properties: Vec<PropertyDoc<'a>>,
}

/// One property as a document.
#[derive(Debug, Serialize, Deserialize)]
pub struct PropertyDoc<'a> {
    /// Key.
    pub key: &'a str,
    /// Value.
    #[serde(borrow)]
    pub value: ValueDoc<'a>,
    /// Perception time.
    pub stamp_ns: u64,
    /// Decay horizon.
    pub horizon_ms: u32,
}

/// A [`Value`] as a document.
#[derive(Debug, Serialize, Deserialize)]
pub enum ValueDoc<'a> {
    /// See [`Value::Bool`].
    Bool(bool),
    /// See [`Value::Int`].
    Int(i64),
    /// See [`Value::Float`].
    Float(f64),
    /// See [`Value::Symbol`].
    Symbol(&'a str),
    /// See [`Value::Ref`].
    Ref(&'a str),
    /// See [`Value::Vec3`].
    Vec3([f32; 3]),
}

impl<'a> From<&'a Value> for ValueDoc<'a> {
    fn from(value: &'a Value) -> Self {
        match value {
            Value::Bool(b) => ValueDoc::Bool(*b),
            Value::Int(i) => ValueDoc::Int(*i),
            Value::Float(f) => ValueDoc::Float(*f),
            Value::Symbol(s) => ValueDoc::Symbol(s.as_str()),
            Value::Ref(r) => ValueDoc::Ref(r.as_str()),
            Value::Vec3(v) => ValueDoc::Vec3(*v),
        }
    }
}

/// Fills a snapshot to capacity: [`STM_MAX_OBJECTS`] objects of
/// [`STM_MAX_PROPERTIES`] properties each, every value kind represented.
pub fn full_snapshot() -> Box<StmSnapshot> {
    let name = |s: String| Name::new(&s).expect("short benchmark names");
    let mut snapshot = StmSnapshot::new_boxed();
    for o in 0..STM_MAX_OBJECTS {
        let object = snapshot.push_object(name(format!("object{o:02}"))).expect("within capacity");
        for p in 0..STM_MAX_PROPERTIES {
            let value = match p % 6 {
                0 => Value::Bool(p % 4 == 0),
                1 => Value::Int((o * 1000 + p) as i64),
                2 => Value::Float(o as f64 + p as f64 / 100.0),
                3 => Value::Symbol(name(format!("symbol{p}"))),
                4 => Value::Ref(name(format!("object{:02}", (o + p) % STM_MAX_OBJECTS))),
                _ => Value::Vec3([o as f32, p as f32, 0.75]),
            };
            let stamp = 1_000_000_000 + (o * STM_MAX_PROPERTIES + p) as u64;
            object.set(name(format!("property.{p:02}")), value, stamp, 500).expect("within capacity");
        }
    }
    snapshot
}

impl BenchPayload for StmSnapshot {
    const LABEL: &'static str = "snapshot";
    type Doc<'a> = SnapshotDoc<'a>;

    fn template() -> Box<Self> {
        full_snapshot()
    }

    fn write(slot: &mut MaybeUninit<Self>, template: &Self, sequence: u64) {
        // The whole snapshot, as the executive's I/O thread copies a full STM.
        // SAFETY: an untyped copy of a valid snapshot of the same type into
        // storage of its size; the header fields are then overwritten in place.
        unsafe {
            core::ptr::copy_nonoverlapping(template, slot.as_mut_ptr(), 1);
            let snapshot = slot.assume_init_mut();
            snapshot.sequence = sequence;
            snapshot.tick = sequence;
            snapshot.timestamp_ns = 0;
        }
    }

    fn stamp(&mut self, sent_ns: u64) {
        self.timestamp_ns = sent_ns;
    }

    fn header(&self) -> BenchHeader {
        BenchHeader { sequence: self.sequence, sent_ns: self.timestamp_ns }
    }

    fn verify(&self, template: &Self, sequence: u64) -> bool {
        self.sequence == sequence
            && self.tick == sequence
            && self.objects().len() == STM_MAX_OBJECTS
            && self.objects().last().map(|o| o.properties()) == template.objects().last().map(|o| o.properties())
    }

    fn doc(template: &Self) -> SnapshotDoc<'_> {
        SnapshotDoc {
            sequence: 0,
            tick: 0,
            timestamp_ns: 0,
            objects: template
                .objects()
                .iter()
                .map(|o| ObjectDoc {
                    id: o.id().as_str(),
                    properties: o
                        .properties()
                        .iter()
                        .map(|p| PropertyDoc {
                            key: p.key.as_str(),
                            value: ValueDoc::from(&p.value),
                            stamp_ns: p.stamp_ns,
                            horizon_ms: p.horizon_ms,
                        })
                        .collect(),
                })
                .collect(),
        }
    }

    fn set_doc_header(doc: &mut SnapshotDoc<'_>, header: BenchHeader) {
        doc.sequence = header.sequence;
        doc.tick = header.sequence;
        doc.timestamp_ns = header.sent_ns;
    }

    fn doc_header(doc: &SnapshotDoc<'_>) -> BenchHeader {
        BenchHeader { sequence: doc.sequence, sent_ns: doc.timestamp_ns }
    }
}

/// A full-size snapshot sample of which only the header is written (an empty
/// STM): the same 178.5 KiB shared-memory type as [`StmSnapshot`], without the
/// 178.5 KiB content write before the send. Beside the full snapshot it shows how
/// much of a size difference comes from the sender having just written the
/// content (its caches full of payload) rather than from the transport.
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[repr(C)]
#[type_name("spoac.bench.v1.EmptySnapshot")]
pub struct EmptySnapshot {
    /// The snapshot, header only.
    pub snapshot: StmSnapshot,
}

const _: () = assert!(size_of::<EmptySnapshot>() == size_of::<StmSnapshot>());

impl EmptySnapshot {
    fn init(slot: &mut MaybeUninit<EmptySnapshot>, sequence: u64) {
        // SAFETY: `EmptySnapshot` is a repr(C) wrapper of one `StmSnapshot`, so
        // the slot is a slot for that snapshot; `init` writes its header.
        let inner = unsafe { &mut *slot.as_mut_ptr().cast::<MaybeUninit<StmSnapshot>>() };
        let snapshot = StmSnapshot::init(inner);
        snapshot.sequence = sequence;
        snapshot.tick = sequence;
    }
}

impl BenchPayload for EmptySnapshot {
    const LABEL: &'static str = "empty snapshot";
    type Doc<'a> = SnapshotDoc<'a>;

    fn template() -> Box<Self> {
        let mut boxed = Box::<EmptySnapshot>::new_uninit();
        EmptySnapshot::init(&mut boxed, 0);
        // SAFETY: `init` wrote every field that is not MaybeUninit.
        unsafe { boxed.assume_init() }
    }

    fn write(slot: &mut MaybeUninit<Self>, _template: &Self, sequence: u64) {
        EmptySnapshot::init(slot, sequence);
    }

    fn stamp(&mut self, sent_ns: u64) {
        self.snapshot.timestamp_ns = sent_ns;
    }

    fn header(&self) -> BenchHeader {
        self.snapshot.header()
    }

    fn verify(&self, _template: &Self, sequence: u64) -> bool {
        self.snapshot.sequence == sequence && self.snapshot.tick == sequence && self.snapshot.objects().is_empty()
    }

    fn doc(template: &Self) -> SnapshotDoc<'_> {
        StmSnapshot::doc(&template.snapshot)
    }

    fn set_doc_header(doc: &mut SnapshotDoc<'_>, header: BenchHeader) {
        StmSnapshot::set_doc_header(doc, header);
    }

    fn doc_header(doc: &SnapshotDoc<'_>) -> BenchHeader {
        StmSnapshot::doc_header(doc)
    }
}

/// Encodes `doc` into `buffer` after a 4-byte little-endian length; returns the
/// frame length. The buffer is sized once by the caller ([`frame_capacity`]).
pub fn encode_frame<T: Serialize>(doc: &T, buffer: &mut [u8]) -> Result<usize, postcard::Error> {
    let (prefix, body) = buffer.split_at_mut(4);
    let len = postcard::to_slice(doc, body)?.len();
    prefix.copy_from_slice(&(len as u32).to_le_bytes());
    Ok(4 + len)
}

/// A frame buffer large enough for `P`'s document (postcard's worst case is
/// well below twice the in-memory size for these types).
pub fn frame_capacity<P: BenchPayload>() -> usize {
    4 + 2 * size_of::<P>() + 1024
}

#[cfg(test)]
mod tests {
    use super::*;

    fn round_trip<P: BenchPayload>() {
        let template = P::template();
        let mut slot = Box::<P>::new_uninit();
        P::write(&mut slot, &template, 7);
        // SAFETY: `write` initialises the whole payload.
        let mut message = unsafe { slot.assume_init() };
        message.stamp(42);
        assert_eq!(message.header(), BenchHeader { sequence: 7, sent_ns: 42 });
        assert!(message.verify(&template, 7));
        assert!(!message.verify(&template, 8));

        let mut doc = P::doc(&template);
        P::set_doc_header(&mut doc, message.header());
        let mut buffer = vec![0u8; frame_capacity::<P>()];
        let len = encode_frame(&doc, &mut buffer).unwrap();
        let body_len = u32::from_le_bytes(buffer[..4].try_into().unwrap()) as usize;
        assert_eq!(body_len + 4, len);
        let decoded: P::Doc<'_> = postcard::from_bytes(&buffer[4..len]).unwrap();
        assert_eq!(P::doc_header(&decoded), BenchHeader { sequence: 7, sent_ns: 42 });
    }

    #[test]
    fn every_payload_round_trips_through_shared_memory_layout_and_postcard() {
        round_trip::<Payload64>();
        round_trip::<Payload1K>();
        round_trip::<Payload16K>();
        round_trip::<Payload64K>();
        round_trip::<StmSnapshot>();
        round_trip::<EmptySnapshot>();
    }

    #[test]
    fn the_snapshot_document_carries_every_property() {
        let template = full_snapshot();
        let doc = StmSnapshot::doc(&template);
        assert_eq!(doc.objects.len(), STM_MAX_OBJECTS);
        assert!(doc.objects.iter().all(|o| o.properties.len() == STM_MAX_PROPERTIES));
        let bytes = postcard::to_allocvec(&doc).unwrap();
        let back: SnapshotDoc<'_> = postcard::from_bytes(&bytes).unwrap();
        assert_eq!(back.objects[63].properties[31].key, "property.31");
    }

    #[test]
    fn a_byte_document_is_about_the_size_of_the_payload() {
        let template = Payload64K::template();
        let bytes = postcard::to_allocvec(&Payload64K::doc(&template)).unwrap();
        assert!(bytes.len() >= 64 * 1024 - HEADER_BYTES && bytes.len() < 64 * 1024 + 16, "{}", bytes.len());
    }
}
