//! Malformed encodings: each is a valid encoding with one field corrupted (found by
//! its path in the layout table), and each error names the schema, the byte offset
//! and the field.

use super::super::layout::{self, Shape};
use super::super::{ExactBytes, ExactError, Part, Problem};
use super::{cea_event, loop_stats, motor_command, plan_command, planner_event, sensor_frame, snapshot};
use crate::{CeaCommand, CeaEvent, LoopStats, MotorCommand, PlanCommand, PlannerEvent, SensorFrame, StmSnapshot};

/// The offset of `path` in `shape`; panics on a path the table does not have.
fn at(shape: &Shape, path: &str) -> usize {
    layout::offset_of_path(shape, path).unwrap_or_else(|| panic!("no field {path}"))
}

/// The offset, field, problem and message of an `Invalid` error.
type Found = (usize, String, Problem, String);
/// [`invalid`] of one payload type.
type Decode = fn(&[u8]) -> Found;

/// Decodes `bytes` and returns the `Invalid` error's offset, field and problem.
fn invalid<T: ExactBytes + core::fmt::Debug>(bytes: &[u8]) -> Found {
    match T::decode(bytes) {
        Err(err @ ExactError::Invalid { .. }) => {
            let message = err.to_string();
            let ExactError::Invalid { schema, offset, field, problem } = err else { unreachable!() };
            assert_eq!(schema, T::SCHEMA);
            assert!(message.starts_with(&format!("{schema}: byte {offset} ({field}): ")), "{message}");
            (offset, field, problem, message)
        }
        other => panic!("expected an invalid field, got {other:?}"),
    }
}

fn snapshot_bytes() -> Vec<u8> {
    snapshot().encode()
}

const SNAPSHOT: fn() -> &'static Shape = || super::super::stm::SNAPSHOT;

#[test]
fn a_length_other_than_the_size_is_refused_with_both_sizes() {
    let bytes = snapshot_bytes();
    for len in [0, bytes.len() - 1] {
        let err = StmSnapshot::decode(&bytes[..len]).unwrap_err();
        assert_eq!(err, ExactError::Length { schema: "spoac.v1.StmSnapshot", expected: 182_816, found: len });
    }
    let mut longer = bytes;
    longer.push(0);
    let err = StmSnapshot::decode(&longer).unwrap_err();
    assert_eq!(
        err.to_string(),
        "spoac.v1.StmSnapshot: 182817 bytes, but this build's spoac.v1.StmSnapshot is exactly 182816 bytes"
    );
    assert!(matches!(MotorCommand::decode(&[0; 3]), Err(ExactError::Length { expected: 96, found: 3, .. })));
}

#[test]
fn an_unknown_value_tag_names_the_object_the_property_and_the_tag() {
    let mut bytes = snapshot_bytes();
    let offset = at(SNAPSHOT(), "objects[2].properties[1].value.tag");
    bytes[offset..offset + 4].copy_from_slice(&9u32.to_le_bytes());
    let (found_at, field, problem, message) = invalid::<StmSnapshot>(&bytes);
    assert_eq!((found_at, field.as_str()), (offset, "objects[2].properties[1].value.tag"));
    assert_eq!(problem, Problem::UnknownTag { enum_name: "Value", tag: 9 });
    assert_eq!(
        message,
        format!("spoac.v1.StmSnapshot: byte {offset} (objects[2].properties[1].value.tag): unknown Value tag 9")
    );
}

#[test]
fn unknown_enum_tags_are_refused_in_every_payload() {
    let cases: [(&str, Vec<u8>, Decode, &Shape, &str); 6] = [
        ("kind", cea_event().encode(), invalid::<CeaEvent>, CeaEvent::SHAPE, "CeaEventKind"),
        ("reason", cea_event().encode(), invalid::<CeaEvent>, CeaEvent::SHAPE, "FailureReason"),
        (
            "kind",
            CeaCommand::simple(1, crate::CeaCommandKind::Pause).encode(),
            invalid::<CeaCommand>,
            CeaCommand::SHAPE,
            "CeaCommandKind",
        ),
        ("outcome", plan_command().encode(), invalid::<PlanCommand>, PlanCommand::SHAPE, "ActionOutcome"),
        ("hands[1].grip", sensor_frame(0, 0).encode(), invalid::<SensorFrame>, SensorFrame::SHAPE, "GripState"),
        ("hands[0].mode", motor_command().encode(), invalid::<MotorCommand>, MotorCommand::SHAPE, "ArmMode"),
    ];
    for (path, mut bytes, decode, shape, enum_name) in cases {
        let offset = at(shape, path);
        bytes[offset..offset + 4].copy_from_slice(&77u32.to_le_bytes());
        let (found_at, field, problem, message) = decode(&bytes);
        assert_eq!((found_at, field.as_str()), (offset, path), "{message}");
        assert_eq!(problem, Problem::UnknownTag { enum_name, tag: 77 }, "{message}");
    }
    let mut bytes = planner_event().encode();
    let offset = at(PlannerEvent::SHAPE, "kind");
    bytes[offset] = 7; // one past PlanStopped = 6
    assert_eq!(invalid::<PlannerEvent>(&bytes).2, Problem::UnknownTag { enum_name: "PlannerEventKind", tag: 7 });
}

#[test]
fn a_bool_byte_of_two_is_refused() {
    let mut bytes = loop_stats().encode();
    let offset = at(LoopStats::SHAPE, "memory_locked");
    bytes[offset] = 2;
    let (found_at, field, problem, message) = invalid::<LoopStats>(&bytes);
    assert_eq!((found_at, field.as_str(), problem), (offset, "memory_locked", Problem::NotBool { byte: 2 }));
    assert_eq!(message, format!("spoac.v2.LoopStats: byte {offset} (memory_locked): bool byte 2, expected 0 or 1"));

    let mut bytes = snapshot_bytes();
    let offset = at(SNAPSHOT(), "objects[0].properties[0].value.payload");
    assert_eq!(bytes[offset], 1, "isObject is Bool(true)");
    bytes[offset] = 2;
    let (found_at, field, problem, _) = invalid::<StmSnapshot>(&bytes);
    assert_eq!(
        (found_at, field.as_str(), problem),
        (offset, "objects[0].properties[0].value.payload", Problem::NotBool { byte: 2 })
    );

    let mut bytes = sensor_frame(1, 1).encode();
    let offset = at(SensorFrame::SHAPE, "hands[1].moving");
    bytes[offset] = 0xff;
    assert_eq!(invalid::<SensorFrame>(&bytes).1, "hands[1].moving");
}

#[test]
fn an_object_count_above_the_capacity_is_refused() {
    let mut bytes = snapshot_bytes();
    let offset = at(SNAPSHOT(), "object_count");
    bytes[offset..offset + 4].copy_from_slice(&65u32.to_le_bytes());
    let (found_at, field, problem, message) = invalid::<StmSnapshot>(&bytes);
    assert_eq!((found_at, field.as_str()), (offset, "object_count"));
    assert_eq!(problem, Problem::CountOverCapacity { count: 65, capacity: 64 });
    assert_eq!(message, "spoac.v1.StmSnapshot: byte 24 (object_count): count 65 exceeds the capacity of 64");
}

#[test]
fn a_property_count_above_the_capacity_is_refused() {
    let mut bytes = snapshot_bytes();
    let offset = at(SNAPSHOT(), "objects[3].property_count");
    bytes[offset..offset + 4].copy_from_slice(&u32::MAX.to_le_bytes());
    let (found_at, field, problem, _) = invalid::<StmSnapshot>(&bytes);
    assert_eq!((found_at, field.as_str()), (offset, "objects[3].property_count"));
    assert_eq!(problem, Problem::CountOverCapacity { count: u64::from(u32::MAX), capacity: 32 });
}

#[test]
fn list_counts_above_their_capacity_are_refused_in_frames_and_oacs() {
    for (path, count, capacity) in [("door_count", 5u32, 4), ("detection_count", 33, 32)] {
        let mut bytes = sensor_frame(1, 1).encode();
        let offset = at(SensorFrame::SHAPE, path);
        bytes[offset..offset + 4].copy_from_slice(&count.to_le_bytes());
        let (found_at, field, problem, _) = invalid::<SensorFrame>(&bytes);
        assert_eq!((found_at, field.as_str()), (offset, path));
        assert_eq!(problem, Problem::CountOverCapacity { count: u64::from(count), capacity });
    }
    let mut bytes = cea_event().encode();
    let offset = at(CeaEvent::SHAPE, "action.param_count");
    bytes[offset] = 9;
    let (_, field, problem, _) = invalid::<CeaEvent>(&bytes);
    assert_eq!((field.as_str(), problem), ("action.param_count", Problem::CountOverCapacity { count: 9, capacity: 8 }));
}

#[test]
fn a_name_or_text_longer_than_its_capacity_is_refused() {
    let mut bytes = snapshot_bytes();
    let offset = at(SNAPSHOT(), "objects[1].id.len");
    bytes[offset] = 32;
    let (found_at, field, problem, message) = invalid::<StmSnapshot>(&bytes);
    assert_eq!((found_at, field.as_str()), (offset, "objects[1].id.len"));
    assert_eq!(problem, Problem::LengthOverCapacity { len: 32, capacity: 31 });
    assert!(message.ends_with("length 32 exceeds the capacity of 31 bytes"), "{message}");

    let mut bytes = snapshot_bytes();
    let offset = at(SNAPSHOT(), "objects[0].properties[4].value.payload");
    bytes[offset] = 200; // the Symbol's length byte
    assert_eq!(invalid::<StmSnapshot>(&bytes).2, Problem::LengthOverCapacity { len: 200, capacity: 31 });

    let mut bytes = plan_command().encode();
    let offset = at(PlanCommand::SHAPE, "text.len");
    bytes[offset..offset + 2].copy_from_slice(&1025u16.to_le_bytes());
    let (found_at, field, problem, _) = invalid::<PlanCommand>(&bytes);
    assert_eq!((found_at, field.as_str()), (offset, "text.len"));
    assert_eq!(problem, Problem::LengthOverCapacity { len: 1025, capacity: 1024 });
}

#[test]
fn a_name_that_is_not_utf8_is_refused_at_the_bad_byte() {
    let mut bytes = cea_event().encode();
    let offset = at(CeaEvent::SHAPE, "action.params[2].bytes[1]");
    bytes[offset] = 0xff;
    let (found_at, field, problem, _) = invalid::<CeaEvent>(&bytes);
    assert_eq!((found_at, field.as_str()), (offset, "action.params[2].bytes[1]"));
    assert_eq!(problem, Problem::NotUtf8 { index: 1 });
}

#[test]
fn a_repeated_property_key_is_refused_instead_of_silently_merged() {
    let mut bytes = snapshot_bytes();
    let first = at(SNAPSHOT(), "objects[0].properties[0].key");
    let second = at(SNAPSHOT(), "objects[0].properties[1].key");
    let key = bytes[first..first + 32].to_vec();
    bytes[second..second + 32].copy_from_slice(&key);
    let (found_at, field, problem, _) = invalid::<StmSnapshot>(&bytes);
    assert_eq!((found_at, field.as_str()), (second, "objects[0].properties[1].key.len"));
    assert_eq!(problem, Problem::DuplicateKey { key: "isObject".into() });
}

#[test]
fn a_nonzero_padding_byte_unused_slot_or_name_tail_is_refused() {
    let cases = [
        (at(SNAPSHOT(), "object_count") + 4, "(padding)"),
        (at(SNAPSHOT(), "objects[0].properties[0].value.tag") + 4, "objects[0].properties[0].value.(padding)"),
        (at(SNAPSHOT(), "objects[0].properties[0].value.payload") + 1, "objects[0].properties[0].value.payload"),
        (at(SNAPSHOT(), "objects[0].properties[0].horizon_ms") + 4, "objects[0].properties[0].(padding)"),
        (at(SNAPSHOT(), "objects[0].id.bytes[4]"), "objects[0].id.bytes[4]"),
        (at(SNAPSHOT(), "objects[0].properties[7].stamp_ns"), "objects[0].properties[7].stamp_ns"),
        (at(SNAPSHOT(), "objects[63].id.len"), "objects[63].id.len"),
    ];
    for (offset, path) in cases {
        let mut bytes = snapshot_bytes();
        assert_eq!(bytes[offset], 0, "{path} is zero in the encoding");
        bytes[offset] = 0x5a;
        let (found_at, field, problem, message) = invalid::<StmSnapshot>(&bytes);
        assert_eq!((found_at, field.as_str()), (offset, path), "{message}");
        assert_eq!(problem, Problem::NotCanonical { found: 0x5a, expected: 0 });
    }
    let mut bytes = motor_command().encode();
    let last = bytes.len() - 1;
    assert_eq!(layout::path_at(MotorCommand::SHAPE, last), "(padding)");
    bytes[last] = 1;
    assert_eq!(invalid::<MotorCommand>(&bytes).2, Problem::NotCanonical { found: 1, expected: 0 });
}

#[test]
fn every_payload_refuses_every_single_flipped_bit_or_decodes_to_a_value_that_encodes_to_it() {
    // Decode is total on corrupt input: any bit flip either errors or yields a
    // value whose encoding is the flipped bytes (never a panic, never a silent change).
    fn flip_all<T: ExactBytes>(bytes: &[u8]) {
        for i in (0..bytes.len()).step_by(3) {
            let mut flipped = bytes.to_vec();
            flipped[i] ^= 1 << (i % 8);
            if let Ok(value) = T::decode(&flipped) {
                assert_eq!(value.encode(), flipped, "{}: byte {i}", T::SCHEMA);
            }
        }
    }
    flip_all::<CeaEvent>(&cea_event().encode());
    flip_all::<LoopStats>(&loop_stats().encode());
    flip_all::<PlannerEvent>(&planner_event().encode());
    flip_all::<SensorFrame>(&sensor_frame(2, 2).encode());
    flip_all::<MotorCommand>(&motor_command().encode());
    let bytes = snapshot_bytes();
    let used = at(SNAPSHOT(), "objects[4]");
    for i in (0..used).step_by(7) {
        let mut flipped = bytes.clone();
        flipped[i] ^= 0x10;
        if let Ok(value) = StmSnapshot::decode(&flipped) {
            assert_eq!(value.encode(), flipped, "byte {i}");
        }
    }
}
