//! The codec against the real types: schema names against iceoryx2's type names,
//! the layout tables against the compiler's layout, every write against the value's
//! own memory, and round trips of every payload. Malformed inputs are in
//! [`malformed`].

mod malformed;

use iceoryx2::prelude::ZeroCopySend;

use super::layout::{self, Shape, Ty};
use super::{ExactBytes, ExactError, Part, Writer, check_schema, schema_of};
use crate::capacity::{MAX_DETECTIONS, MAX_DOORS, NAME_CAPACITY, STM_MAX_OBJECTS, STM_MAX_PROPERTIES, TEXT_CAPACITY};
use crate::{
    ActionOutcome, ArmMode, BaseCommand, BaseMode, BaseState, CeaCommand, CeaCommandKind, CeaEvent, CeaEventKind,
    Detection, DoorState, FailureReason, GripCommand, GripState, HandCommand, HandState, LoopStats, MotorCommand, Name,
    OacInstance, PlanCommand, PlanCommandKind, PlannerEvent, PlannerEventKind, SensorFrame, StmSnapshot, Text, Value,
};

pub(super) fn name(s: &str) -> Name {
    Name::new(s).unwrap()
}

/// A name of exactly [`NAME_CAPACITY`] bytes, with a two-byte character in it.
pub(super) fn longest_name(prefix: char) -> Name {
    let mut s = format!("{prefix}ü");
    while s.len() < NAME_CAPACITY {
        s.push('x');
    }
    Name::new(&s).unwrap()
}

pub(super) fn oac() -> OacInstance {
    OacInstance::new(42, "grasp", &["cup1", "Stove", "rightHand"]).unwrap()
}

/// Eight parameters, every name as long as a name can be.
fn full_oac() -> OacInstance {
    let mut oac = OacInstance::NONE;
    oac.instance_id = u64::MAX - 3;
    oac.name = longest_name('g');
    for i in 0..crate::capacity::OAC_MAX_PARAMS {
        oac.push_param(longest_name(char::from(b'a' + i as u8))).unwrap();
    }
    oac
}

/// Several objects, every [`Value`] variant, names of the longest length.
pub(super) fn snapshot() -> Box<StmSnapshot> {
    let mut snapshot = StmSnapshot::new_boxed();
    snapshot.sequence = 0x0102_0304_0506_0708;
    snapshot.tick = 1234;
    snapshot.timestamp_ns = 9_876_543_210;
    let cup = snapshot.push_object(name("cup1")).unwrap();
    cup.set(name("isObject"), Value::Bool(true), 1, 0).unwrap();
    cup.set(name("isOpen"), Value::Bool(false), 2, 500).unwrap();
    cup.set(name("count"), Value::Int(-7), 3, 0).unwrap();
    cup.set(name("temperature"), Value::Float(-0.0), 4, 0).unwrap();
    cup.set(name("ivt.color"), Value::Symbol(name("blue")), 5, 0).unwrap();
    cup.set(name("objLocation"), Value::Ref(name("Stove")), 6, 1000).unwrap();
    cup.set(name("ivt.world_point"), Value::Vec3([0.5, -1.25, 3.0e-3]), 7, 250).unwrap();
    snapshot.push_object(name("empty")).unwrap();
    let long = snapshot.push_object(longest_name('L')).unwrap();
    long.set(longest_name('k'), Value::Symbol(longest_name('s')), u64::MAX, u32::MAX).unwrap();
    long.set(name("big"), Value::Int(i64::MIN), 0, 0).unwrap();
    let fridge = snapshot.push_object(name("Fridge")).unwrap();
    fridge.set(name("objOpen"), Value::Bool(true), 8, 0).unwrap();
    snapshot
}

/// Every object slot and property slot used, every name of the longest length.
fn full_snapshot() -> Box<StmSnapshot> {
    let mut snapshot = StmSnapshot::new_boxed();
    snapshot.tick = 77;
    for i in 0..STM_MAX_OBJECTS {
        let object = snapshot.push_object(Name::new(&format!("{i:0>31}")).unwrap()).unwrap();
        for j in 0..STM_MAX_PROPERTIES {
            let key = Name::new(&format!("{j:x>31}")).unwrap();
            object.set(key, Value::Int((i * 100 + j) as i64), j as u64, i as u32).unwrap();
        }
    }
    snapshot
}

pub(super) fn loop_stats() -> LoopStats {
    let mut stats = LoopStats {
        period_ns: 33_333_333,
        ticks: 2,
        overruns: 3,
        missed_deadlines: 4,
        loop_allocations: 5,
        tick_ns_p50: 6,
        tick_ns_p99: 7,
        tick_ns_p999: 8,
        tick_ns_max: 9,
        lateness_ns_p50: 10,
        lateness_ns_p99: 11,
        lateness_ns_p999: 12,
        lateness_ns_max: 13,
        queue_overflows: 14,
        realtime_scheduling: true,
        memory_locked: false,
        ..LoopStats::default()
    };
    for (i, bucket) in stats.lateness_buckets.iter_mut().enumerate() {
        *bucket = 1000 + i as u64;
    }
    stats
}

pub(super) fn cea_event() -> CeaEvent {
    CeaEvent {
        sequence: 11,
        tick: 22,
        timestamp_ns: 33,
        kind: CeaEventKind::ActionFinished,
        outcome: ActionOutcome::Failed,
        reason: FailureReason::InvalidCommand,
        queue_len: 5,
        action: full_oac(),
        detail: longest_name('d'),
    }
}

pub(super) fn plan_command() -> PlanCommand {
    PlanCommand {
        sequence: 3,
        kind: PlanCommandKind::ActionFinished,
        outcome: ActionOutcome::Stopped,
        reason: FailureReason::Aborted,
        action: oac(),
        text: Text::new(&"K(objOpen(Fridge)) & ".repeat(49)[..TEXT_CAPACITY]).unwrap(),
    }
}

pub(super) fn planner_event() -> PlannerEvent {
    PlannerEvent {
        sequence: 8,
        timestamp_ns: 9,
        kind: PlannerEventKind::GoalUnreachable,
        step_index: 2,
        plan_length: 6,
        replans: 1,
        search_ns: 12_345,
        action: oac(),
        text: Text::new("no plan: objOpen(Fridge) is unknown").unwrap(),
    }
}

fn detection(i: usize) -> Detection {
    Detection {
        id: name(&format!("cup{i}")),
        class: name("cup"),
        colour: longest_name('c'),
        world_point: [i as f32, 0.25, -1.5],
        size: [0.08, 0.08, 0.11],
        confidence: 0.875,
    }
}

pub(super) fn sensor_frame(doors: usize, detections: usize) -> SensorFrame {
    let mut frame = SensorFrame::EMPTY;
    frame.sequence = 5;
    frame.time_ns = 6;
    frame.base = BaseState { pose: [1.0, 2.0, 0.5], moving: true };
    frame.hands = [
        HandState { position: [0.1, 0.2, 0.3], grip: GripState::ClosedOnObject, moving: false, wrist_force_n: 2.5 },
        HandState { position: [0.4, 0.5, 0.6], grip: GripState::Moving, moving: true, wrist_force_n: -1.0 },
    ];
    frame.head = [0.25, -0.5];
    frame.head_moving = true;
    for i in 0..doors {
        frame
            .push_door(DoorState { name: name(&format!("door{i}")), angle_rad: 1.5, handle: [i as f32, 1.0, 0.9] })
            .unwrap();
    }
    for i in 0..detections {
        frame.push_detection(detection(i)).unwrap();
    }
    frame
}

pub(super) fn motor_command() -> MotorCommand {
    MotorCommand {
        sequence: 1,
        tick: 2,
        base: BaseCommand { mode: BaseMode::GoTo, target: [1.0, -2.0, 3.0], max_speed: 0.4 },
        hands: [
            HandCommand { mode: ArmMode::Reach, grip: GripCommand::Close, target: [0.1, 0.2, 0.3], max_speed: 0.2 },
            HandCommand { mode: ArmMode::Rest, grip: GripCommand::Open, target: [0.0; 3], max_speed: 0.3 },
        ],
        head: [0.75, 0.125],
    }
}

/// The exact-bytes top types with their layout tables.
fn top_shapes() -> [(&'static str, usize, &'static Shape); 8] {
    [
        (StmSnapshot::SCHEMA, StmSnapshot::SIZE, super::stm::SNAPSHOT),
        (CeaEvent::SCHEMA, CeaEvent::SIZE, CeaEvent::SHAPE),
        (CeaCommand::SCHEMA, CeaCommand::SIZE, CeaCommand::SHAPE),
        (LoopStats::SCHEMA, LoopStats::SIZE, LoopStats::SHAPE),
        (PlanCommand::SCHEMA, PlanCommand::SIZE, PlanCommand::SHAPE),
        (PlannerEvent::SCHEMA, PlannerEvent::SIZE, PlannerEvent::SHAPE),
        (SensorFrame::SCHEMA, SensorFrame::SIZE, SensorFrame::SHAPE),
        (MotorCommand::SCHEMA, MotorCommand::SIZE, MotorCommand::SHAPE),
    ]
}

// --- schema names --------------------------------------------------------------

/// The name iceoryx2 compares when two processes open a service (the transport
/// reads the same `ZeroCopySend::type_name`).
fn schema_matches_type_name<T: ExactBytes + ZeroCopySend>() -> Result<(), String> {
    // SAFETY: `type_name` is unsafe only because implementors promise its uniqueness.
    let type_name = unsafe { <T as ZeroCopySend>::type_name() };
    if T::SCHEMA == type_name { Ok(()) } else { Err(format!("SCHEMA {} but type name {type_name}", T::SCHEMA)) }
}

#[test]
fn every_schema_is_the_iceoryx2_type_name_of_its_type() {
    schema_matches_type_name::<StmSnapshot>().unwrap();
    schema_matches_type_name::<CeaEvent>().unwrap();
    schema_matches_type_name::<CeaCommand>().unwrap();
    schema_matches_type_name::<LoopStats>().unwrap();
    schema_matches_type_name::<PlanCommand>().unwrap();
    schema_matches_type_name::<PlannerEvent>().unwrap();
    schema_matches_type_name::<SensorFrame>().unwrap();
    schema_matches_type_name::<MotorCommand>().unwrap();
}

/// Positive control: a type whose SCHEMA drifted from its type name.
#[derive(ZeroCopySend)]
#[repr(C)]
#[type_name("spoac.v2.Drifted")]
struct Drifted(u64);

impl ExactBytes for Drifted {
    const SCHEMA: &'static str = "spoac.v1.Drifted";
    fn layout() -> String {
        String::new()
    }
    fn encode_into(&self, out: &mut Vec<u8>) {
        out.extend(self.0.to_le_bytes());
    }
    fn decode(_: &[u8]) -> Result<Box<Self>, ExactError> {
        Ok(Box::new(Drifted(0)))
    }
}

#[test]
fn a_schema_that_drifted_from_the_type_name_is_caught() {
    let err = schema_matches_type_name::<Drifted>().unwrap_err();
    assert_eq!(err, "SCHEMA spoac.v1.Drifted but type name spoac.v2.Drifted");
}

#[test]
fn check_schema_names_both_versions() {
    check_schema::<StmSnapshot>("spoac.v1.StmSnapshot").unwrap();
    let err = check_schema::<StmSnapshot>("spoac.v0.StmSnapshot").unwrap_err();
    assert_eq!(
        err,
        ExactError::SchemaMismatch { found: "spoac.v0.StmSnapshot".into(), expected: "spoac.v1.StmSnapshot" }
    );
    assert_eq!(err.to_string(), "recording has spoac.v0.StmSnapshot, this build reads spoac.v1.StmSnapshot");
}

// --- layout tables ---------------------------------------------------------------

#[test]
fn layout_tables_are_ordered_disjoint_and_sized_like_the_types() {
    for (schema, size, top) in top_shapes() {
        assert_eq!(top.size, size, "{schema}");
        for shape in layout::reachable(top) {
            let mut end = 0;
            for field in shape.fields {
                let what = format!("{schema}: {}.{}", shape.name, field.name);
                assert!(field.offset >= end, "{what} overlaps the field before it");
                assert_eq!(field.ty.size(), field.size, "{what}: the table's type has another size than the field");
                if let Ty::Struct(inner) = &field.ty {
                    assert_eq!(field.offset % inner.align, 0, "{what} is misaligned");
                }
                end = field.offset + field.size;
            }
            assert!(end <= shape.size, "{schema}: {} fields run past its size", shape.name);
        }
    }
}

#[test]
fn paths_and_offsets_are_inverse() {
    let shape = super::stm::SNAPSHOT;
    for path in ["tick", "object_count", "objects[3].properties[2].value.tag", "objects[63].id.bytes[30]"] {
        let offset = layout::offset_of_path(shape, path).unwrap();
        assert_eq!(layout::path_at(shape, offset), path);
    }
    let object = size_of::<crate::StmObject>();
    assert_eq!(layout::offset_of_path(shape, "objects[1].id.len"), Some(32 + object));
    assert_eq!(layout::path_at(shape, 28), "(padding)", "between object_count and objects");
    assert_eq!(layout::path_at(shape, 32 + 36), "objects[0].(padding)", "between property_count and properties");
    assert_eq!(layout::offset_of_path(shape, "objects[64].id"), None, "past the capacity");
}

#[test]
fn the_schema_text_lists_fields_offsets_tags_capacities_and_conventions() {
    let (schema, text) = schema_of::<StmSnapshot>();
    assert_eq!(schema, "spoac.v1.StmSnapshot");
    assert!(text.starts_with("spoac.v1.StmSnapshot: the exact bytes of struct StmSnapshot, 182816 bytes, align 8\n"));
    for needle in [
        "little-endian",
        "Padding, array slots past their used length",
        "struct StmSnapshot (size 182816, align 8)",
        "      24       4  object_count          u32: used length of `objects`, at most 64",
        "      28       4  (padding)             zero",
        "struct StmObject (size 2856, align 8)",
        "struct Property (size 88, align 8)",
        "struct Value (size 40, align 8)",
        "       0       4  tag                   enum Value (u32 tag)",
        "       8      32  payload               union chosen by `tag`",
        "struct Name (size 32, align 1)",
        "enum Value (u32 tag): Bool = 0, Int = 1, Float = 2, Symbol = 3, Ref = 4, Vec3 = 5",
    ] {
        assert!(text.contains(needle), "missing {needle:?} in\n{text}");
    }
    let event = CeaEvent::layout();
    assert!(event.contains("enum CeaEventKind (u32 tag): ActionStarting = 0, ActionStarted = 1,"), "{event}");
    assert!(event.contains("InvalidCommand = 23"), "{event}");
    assert!(event.contains("struct OacInstance (size 304, align 8)"), "{event}");
    let frame = SensorFrame::layout();
    assert!(frame.contains("enum GripState (u32 tag): Open = 0, Moving = 1, ClosedEmpty = 2, ClosedOnObject = 3"));
    assert!(frame.contains("used length of `detections`, at most 32"), "{frame}");
}

/// The tag of a fieldless enum, for the generic check below.
macro_rules! as_u32 {
    ($($ty:ty),+) => {$(impl From<$ty> for u32 { fn from(v: $ty) -> u32 { v as u32 } })+};
}
as_u32!(CeaCommandKind, CeaEventKind, ActionOutcome, FailureReason, PlanCommandKind, PlannerEventKind);
as_u32!(GripState, BaseMode, ArmMode, GripCommand);

/// Every enum list decodes each of its tags to the variant with that tag, and
/// nothing past them.
#[test]
fn every_enum_tag_decodes_to_its_variant_and_the_next_tag_is_unknown() {
    fn check<E: Copy + Into<u32>>(desc: &layout::EnumDesc, known: fn(u32) -> Option<E>) {
        for (variant, tag) in desc.variants {
            assert_eq!(known(*tag).map(Into::into), Some(*tag), "{}::{variant}", desc.name);
        }
        assert!(known(desc.variants.len() as u32).is_none(), "{}", desc.name);
        assert!(known(u32::MAX).is_none(), "{}", desc.name);
    }
    use super::{cea, common, plan, robot};
    check(&cea::CEA_COMMAND_KIND, cea::cea_command_kind);
    check(&cea::CEA_EVENT_KIND, cea::cea_event_kind);
    check(&common::ACTION_OUTCOME, common::action_outcome);
    check(&common::FAILURE_REASON, common::failure_reason);
    check(&plan::PLAN_COMMAND_KIND, plan::plan_command_kind);
    check(&plan::PLANNER_EVENT_KIND, plan::planner_event_kind);
    check(&robot::GRIP_STATE, robot::grip_state);
    check(&robot::BASE_MODE, robot::base_mode);
    check(&robot::ARM_MODE, robot::arm_mode);
    check(&robot::GRIP_COMMAND, robot::grip_command);
}

// --- the encoding against the value's memory ---------------------------------------

/// `len` bytes of `value`'s memory at `at`.
fn memory<T>(value: &T, at: usize, len: usize) -> Vec<u8> {
    assert!(at + len <= size_of::<T>());
    let base = (value as *const T).cast::<u8>();
    // SAFETY: in range (asserted), and only called on spans the encoder wrote from
    // the value's fields, which are initialised bytes (never padding or an unused
    // `MaybeUninit` slot, which the encoder never visits).
    (0..len).map(|i| unsafe { base.add(at + i).read() }).collect()
}

/// Encodes through a tracing writer and checks that every write lies on a field of
/// the table and holds the very bytes that the value has in memory there.
fn assert_writes_match_memory<T: ExactBytes>(value: &T, shape: &Shape, write: impl FnOnce(&mut Writer<'_>)) {
    let mut bytes = vec![0; T::SIZE];
    let mut spans = Vec::new();
    write(&mut Writer::traced(&mut bytes, &mut spans));
    assert_eq!(bytes, value.encode(), "{}: the traced and the public encoding differ", T::SCHEMA);
    assert!(!spans.is_empty());
    spans.sort_unstable();
    let mut end = 0;
    for (at, len) in spans {
        if len == 0 {
            continue; // the bytes of an empty name
        }
        let field = layout::path_at(shape, at);
        assert!(at >= end, "{}: writes overlap at byte {at} ({field})", T::SCHEMA);
        assert!(!field.contains("(padding)"), "{}: write into padding at byte {at}", T::SCHEMA);
        assert!(!layout::path_at(shape, at + len - 1).contains("(padding)"), "{}: write runs into padding", T::SCHEMA);
        assert_eq!(bytes[at..at + len], memory(value, at, len)[..], "{}: byte {at} ({field})", T::SCHEMA);
        end = at + len;
    }
}

fn assert_part_matches_memory<T: ExactBytes + Part>(value: &T) {
    assert_writes_match_memory(value, T::SHAPE, |w| value.write(w, 0));
}

#[test]
fn every_write_holds_the_bytes_the_value_has_in_memory_at_that_offset() {
    let snapshot = snapshot();
    assert_writes_match_memory(&*snapshot, super::stm::SNAPSHOT, |w| snapshot.write_exact(w));
    let full = full_snapshot();
    assert_writes_match_memory(&*full, super::stm::SNAPSHOT, |w| full.write_exact(w));
    assert_part_matches_memory(&cea_event());
    assert_part_matches_memory(&CeaCommand::assume(4, "inHand", &["cup1", "rightHand"], true).unwrap());
    assert_part_matches_memory(&loop_stats());
    assert_part_matches_memory(&plan_command());
    assert_part_matches_memory(&planner_event());
    assert_part_matches_memory(&sensor_frame(2, 3));
    assert_part_matches_memory(&sensor_frame(MAX_DOORS, MAX_DETECTIONS));
    assert_part_matches_memory(&motor_command());
}

/// `Value` is a data-carrying `#[repr(C)]` enum: a u32 tag at 0 and the payload
/// union at 8. Each variant's tag and payload are compared with its memory.
#[test]
fn value_tag_and_payload_offsets_are_those_of_the_real_enum() {
    use super::stm::{VALUE_PAYLOAD_AT, VALUE_TAG, VALUE_TAG_AT};
    let values = [
        Value::Bool(true),
        Value::Int(-0x0102_0304_0506_0708),
        Value::Float(core::f64::consts::PI),
        Value::Symbol(longest_name('s')),
        Value::Ref(name("Stove")),
        Value::Vec3([1.5, -2.0, 1e-7]),
    ];
    for (value, (variant, tag)) in values.iter().zip(VALUE_TAG.variants) {
        let mut bytes = vec![0; size_of::<Value>()];
        let mut spans = Vec::new();
        value.write(&mut Writer::traced(&mut bytes, &mut spans), 0);
        assert_eq!(memory(value, VALUE_TAG_AT, 4), tag.to_le_bytes(), "{variant}: tag");
        assert_eq!(spans[0], (VALUE_TAG_AT, 4), "{variant}");
        let payload_len: usize = spans[1..].iter().map(|(_, len)| len).sum();
        assert!(spans[1..].iter().all(|(at, _)| *at >= VALUE_PAYLOAD_AT), "{variant}");
        assert_eq!(
            bytes[VALUE_PAYLOAD_AT..VALUE_PAYLOAD_AT + payload_len],
            memory(value, VALUE_PAYLOAD_AT, payload_len)[..],
            "{variant}: payload"
        );
        assert!(bytes[VALUE_PAYLOAD_AT + payload_len..].iter().all(|b| *b == 0), "{variant}: rest of the union");
    }
}

#[test]
fn encoding_touches_only_the_used_objects_and_properties() {
    let trace = |snapshot: &StmSnapshot| {
        let mut bytes = vec![0; StmSnapshot::SIZE];
        let mut spans = Vec::new();
        snapshot.write_exact(&mut Writer::traced(&mut bytes, &mut spans));
        spans
    };
    let mut snapshot = StmSnapshot::new_boxed();
    assert_eq!(trace(&snapshot).len(), 4, "an empty snapshot is its header and count");
    snapshot.push_object(name("cup1")).unwrap().set(name("isObject"), Value::Bool(true), 0, 0).unwrap();
    let spans = trace(&snapshot);
    // id (len, bytes), property_count, and key (len, bytes), tag, payload, stamp, horizon.
    assert_eq!(spans.len(), 4 + 3 + 6);
    let end_of_first_object = layout::offset_of_path(super::stm::SNAPSHOT, "objects[1]").unwrap();
    assert!(spans.iter().all(|(at, len)| at + len <= end_of_first_object));
}

// --- round trips -----------------------------------------------------------------

fn round_trip<T: ExactBytes + PartialEq + core::fmt::Debug>(value: &T) {
    let bytes = value.encode();
    assert_eq!(bytes.len(), T::SIZE, "{}", T::SCHEMA);
    let back = T::decode(&bytes).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(&*back, value, "{}", T::SCHEMA);
    assert_eq!(back.encode(), bytes, "{}: re-encoding differs", T::SCHEMA);
}

#[test]
fn every_payload_comes_back_equal() {
    round_trip(&*snapshot());
    round_trip(&*full_snapshot());
    round_trip(&*StmSnapshot::new_boxed());
    round_trip(&cea_event());
    round_trip(&CeaEvent { action: OacInstance::NONE, detail: Name::EMPTY, ..cea_event() });
    round_trip(&CeaCommand::simple(1, CeaCommandKind::Reset));
    round_trip(&CeaCommand::with_action(2, CeaCommandKind::InjectAction, full_oac()));
    round_trip(&CeaCommand::assume(3, "inHand", &["cup1"], false).unwrap());
    round_trip(&loop_stats());
    round_trip(&LoopStats::default());
    round_trip(&plan_command());
    round_trip(&PlanCommand::simple(0, PlanCommandKind::StartPlan));
    round_trip(&planner_event());
    round_trip(&sensor_frame(2, 3));
    round_trip(&sensor_frame(MAX_DOORS, MAX_DETECTIONS));
    round_trip(&SensorFrame::EMPTY);
    round_trip(&motor_command());
    round_trip(&MotorCommand::HOLD);
}

/// `SensorFrame` has no `PartialEq`: compare through its accessors.
impl PartialEq for SensorFrame {
    fn eq(&self, other: &Self) -> bool {
        self.sequence == other.sequence
            && self.time_ns == other.time_ns
            && self.base == other.base
            && self.hands == other.hands
            && self.head == other.head
            && self.head_moving == other.head_moving
            && self.doors() == other.doors()
            && self.detections() == other.detections()
    }
}

#[test]
fn every_value_variant_and_the_longest_names_come_back_bit_exact() {
    let mut snapshot = snapshot();
    let nan = Value::Float(f64::from_bits(0x7ff8_0000_dead_beef));
    snapshot.object_mut(longest_name('L').as_str()).unwrap().set(name("nan"), nan, 0, 0).unwrap();
    let back = StmSnapshot::decode(&snapshot.encode()).unwrap();
    let long = back.object(longest_name('L').as_str()).unwrap();
    assert_eq!(long.id().len(), NAME_CAPACITY);
    assert_eq!(long.value(longest_name('k').as_str()), Some(Value::Symbol(longest_name('s'))));
    let Some(Value::Float(nan)) = long.value("nan") else { panic!("nan") };
    assert_eq!(nan.to_bits(), 0x7ff8_0000_dead_beef, "a NaN keeps its payload");
    let Some(Value::Float(zero)) = back.object("cup1").unwrap().value("temperature") else { panic!("-0.0") };
    assert!(zero.is_sign_negative());
    let names: Vec<&str> = back.objects().iter().map(|o| o.id().as_str()).collect();
    assert_eq!(names, ["cup1", "empty", longest_name('L').as_str(), "Fridge"], "order is kept");
}

#[test]
fn encode_into_appends_to_what_the_buffer_holds() {
    let mut out = vec![0xaa; 3];
    motor_command().encode_into(&mut out);
    motor_command().encode_into(&mut out);
    assert_eq!(out.len(), 3 + 2 * MotorCommand::SIZE);
    assert_eq!(out[..3], [0xaa; 3]);
    assert_eq!(out[3..3 + MotorCommand::SIZE], out[3 + MotorCommand::SIZE..]);
}
