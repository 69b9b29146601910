//! Every message the view makes encodes with its schema and decodes back: the
//! protobuf ones with the generated types and against the descriptor set the
//! schema carries, the plan text as JSON against its JSON Schema.

use foxglove::messages::{FrameTransforms, Log, SceneUpdate};
use prost::Message as _;
use prost_types::FileDescriptorSet;
use spoac_ipc_schema::{ActionOutcome, CeaEvent, CeaEventKind, FailureReason, Name, OacInstance, StmSnapshot};
use spoac_sim::{Layout, World, WorldConfig};
use spoac_view::{EncodedMessage, PlanBoard, PlanText, cea_event_log, encode_message, frames, scene};

/// The descriptor set names `schema_name` (`foxglove.SceneUpdate`) as a message.
fn descriptor_defines(encoded: &EncodedMessage) -> bool {
    let set = FileDescriptorSet::decode(&encoded.schema_data[..]).expect("schema data is a FileDescriptorSet");
    let (package, message) = encoded.schema_name.rsplit_once('.').unwrap();
    set.file.iter().any(|f| f.package() == package && f.message_type.iter().any(|m| m.name() == message))
}

fn protobuf(encoded: &EncodedMessage, schema_name: &str) {
    assert_eq!(encoded.schema_name, schema_name);
    assert_eq!((encoded.schema_encoding.as_str(), encoded.message_encoding.as_str()), ("protobuf", "protobuf"));
    assert!(descriptor_defines(encoded), "{schema_name} not in its own descriptor set");
}

#[test]
fn scene_frames_and_logs_round_trip_through_their_protobuf_schemas() {
    let truth = World::new(WorldConfig::with_layout(Layout::make_drink())).unwrap().truth();
    let snapshot = StmSnapshot::new_boxed();
    let update = scene(&truth, Some(&snapshot), 1);
    let encoded = encode_message(&update).unwrap();
    protobuf(&encoded, "foxglove.SceneUpdate");
    assert_eq!(SceneUpdate::decode(&encoded.bytes[..]).unwrap(), update);

    let tf = frames(&truth, 1);
    let encoded = encode_message(&tf).unwrap();
    protobuf(&encoded, "foxglove.FrameTransforms");
    assert_eq!(FrameTransforms::decode(&encoded.bytes[..]).unwrap(), tf);

    let event = CeaEvent {
        sequence: 1,
        tick: 2,
        timestamp_ns: 3,
        kind: CeaEventKind::ActionFinished,
        outcome: ActionOutcome::Failed,
        reason: FailureReason::Timeout,
        queue_len: 0,
        action: OacInstance::new(1, "grasp", &["cup1"]).unwrap(),
        detail: Name::EMPTY,
    };
    let log = cea_event_log(&event);
    let encoded = encode_message(&log).unwrap();
    protobuf(&encoded, "foxglove.Log");
    assert_eq!(Log::decode(&encoded.bytes[..]).unwrap(), log);
}

#[test]
fn a_truncated_scene_does_not_decode() {
    let truth = World::new(WorldConfig::with_layout(Layout::make_drink())).unwrap().truth();
    let bytes = encode_message(&scene(&truth, None, 1)).unwrap().bytes;
    assert!(SceneUpdate::decode(&bytes[..bytes.len() - 3]).is_err());
}

#[test]
fn the_plan_text_round_trips_and_has_every_field_its_schema_requires() {
    let text = PlanBoard::new().plan_text(5);
    let encoded = encode_message(&text).unwrap();
    assert_eq!(encoded.schema_name, "spoac.v1.PlanText");
    assert_eq!((encoded.schema_encoding.as_str(), encoded.message_encoding.as_str()), ("jsonschema", "json"));
    let back: PlanText = serde_json::from_slice(&encoded.bytes).unwrap();
    assert_eq!(back, text);

    let schema: serde_json::Value = serde_json::from_slice(&encoded.schema_data).unwrap();
    let message: serde_json::Value = serde_json::from_slice(&encoded.bytes).unwrap();
    let properties = schema["properties"].as_object().unwrap();
    let required: Vec<&str> = schema["required"].as_array().unwrap().iter().map(|r| r.as_str().unwrap()).collect();
    let fields = message.as_object().unwrap();
    // Schema and message name the same fields, each of the type the schema says.
    let mut field_names: Vec<&str> = fields.keys().map(String::as_str).collect();
    let mut schema_names: Vec<&str> = properties.keys().map(String::as_str).collect();
    field_names.sort_unstable();
    schema_names.sort_unstable();
    assert_eq!(field_names, schema_names);
    assert_eq!(required.len(), schema_names.len());
    for (key, value) in fields {
        let kinds: Vec<&str> = match &properties[key]["type"] {
            serde_json::Value::String(s) => vec![s.as_str()],
            serde_json::Value::Array(a) => a.iter().map(|t| t.as_str().unwrap()).collect(),
            other => panic!("{key}: type {other}"),
        };
        let kind = match value {
            serde_json::Value::Null => "null",
            serde_json::Value::Bool(_) => "boolean",
            serde_json::Value::Number(_) => "integer",
            serde_json::Value::String(_) => "string",
            serde_json::Value::Array(_) => "array",
            serde_json::Value::Object(_) => "object",
        };
        assert!(kinds.contains(&kind), "{key} is {kind}, schema says {kinds:?}");
    }
}

#[test]
fn malformed_plan_text_is_refused() {
    assert!(serde_json::from_slice::<PlanText>(b"{\"goal\": 3}").is_err());
    assert!(serde_json::from_slice::<PlanText>(b"{").is_err());
}
