//! The channels of a SPOAC recording: one per recorded service, named by its service
//! path (`cea/snapshot`), plus the documents the recorder asks for and its own
//! statistics. Foxglove's well-known channels (`/scene`, `/tf`, `/log`, `/plan`) are
//! named in `spoac_view`.
//!
//! | topic | schema name | schema encoding | message encoding |
//! |---|---|---|---|
//! | a service path (`cea/events`) | the payload's type name (`spoac.v1.CeaEvent`) | [`LAYOUT_ENCODING`]: a text description of the layout | [`EXACT_ENCODING`]: the payload's exact `repr(C)` bytes |
//! | [`TRUTH_TOPIC`] | [`TRUTH_SCHEMA`] | none | [`POSTCARD_ENCODING`]: the sim's `SimResponse::Truth` as received |
//! | [`SCENARIO_TOPIC`] | [`SCENARIO_SCHEMA`] | none | postcard [`RecordedScenario`] |
//! | [`STEP_COSTS_TOPIC`] | [`STEP_COSTS_SCHEMA`] | none | postcard [`RecordedStepCosts`] (only when the planner costs steps by episodes) |
//! | [`STATS_TOPIC`] | [`STATS_SCHEMA`] | `jsonschema` | `json` [`RecorderStats`] |

use serde::{Deserialize, Serialize};
use spoac_ipc_schema::docs::{ActionDefinition, ReliabilityRow, ScenarioDefinition};
use spoac_ipc_schema::exact::ExactBytes;
use spoac_ipc_schema::services::{self, Topic};

/// Message encoding of a hot-path payload: its exact in-memory bytes.
pub const EXACT_ENCODING: &str = spoac_ipc_schema::exact::MESSAGE_ENCODING;
/// Schema encoding of a hot-path payload's schema: its layout as text.
pub const LAYOUT_ENCODING: &str = spoac_ipc_schema::exact::SCHEMA_ENCODING;
/// Message encoding of a cold-path document.
pub const POSTCARD_ENCODING: &str = "postcard";

/// The simulator's ground truth, asked once a second on `sim/control`.
pub const TRUTH_TOPIC: &str = "sim/truth";
/// Schema name of [`TRUTH_TOPIC`]: the `sim/control` answer document.
pub const TRUTH_SCHEMA: &str = "spoac.docs.SimResponse";
/// The scenario and OAC definitions the planner works with, asked of LTM.
pub const SCENARIO_TOPIC: &str = "ltm/scenario";
/// Schema name of [`SCENARIO_TOPIC`].
pub const SCENARIO_SCHEMA: &str = "spoac.record.v1.Scenario";
/// The episodic memory's counts the planner's step costs started from, asked of the planner.
pub const STEP_COSTS_TOPIC: &str = "plan/step-costs";
/// Schema name of [`STEP_COSTS_TOPIC`].
pub const STEP_COSTS_SCHEMA: &str = "spoac.record.v1.StepCosts";
/// The recorder's own counts, once a second and at the end.
pub const STATS_TOPIC: &str = "record/stats";
/// Schema name of [`STATS_TOPIC`].
pub const STATS_SCHEMA: &str = "spoac.record.v1.RecorderStats";

/// Metadata record of every recording.
pub const METADATA_NAME: &str = "spoac";
/// MCAP profile of a SPOAC recording.
pub const PROFILE: &str = "spoac";

/// Every recorded pub/sub service, in a fixed order (its index is its [`TopicId`]).
pub const RECORDED_TOPICS: [&str; 8] = [
    services::CEA_SNAPSHOT.path,
    services::CEA_EVENTS.path,
    services::CEA_COMMANDS.path,
    services::CEA_STATS.path,
    services::PLAN_COMMANDS.path,
    services::PLAN_EVENTS.path,
    services::ROBOT_SENSORS.path,
    services::ROBOT_COMMANDS.path,
];

/// Index of a recorded service in [`RECORDED_TOPICS`].
pub type TopicId = usize;

/// The id of `topic` in [`RECORDED_TOPICS`].
pub fn topic_id<T: ?Sized>(topic: &Topic<T>) -> TopicId {
    RECORDED_TOPICS.iter().position(|p| *p == topic.path).unwrap_or_else(|| panic!("{} is not recorded", topic.path))
}

/// Schema name and layout text of every recorded service, in [`RECORDED_TOPICS`] order.
pub fn recorded_schemas() -> [(&'static str, String); 8] {
    use spoac_ipc_schema::{
        CeaCommand, CeaEvent, LoopStats, MotorCommand, PlanCommand, PlannerEvent, SensorFrame, StmSnapshot,
    };
    [
        (StmSnapshot::SCHEMA, StmSnapshot::layout()),
        (CeaEvent::SCHEMA, CeaEvent::layout()),
        (CeaCommand::SCHEMA, CeaCommand::layout()),
        (LoopStats::SCHEMA, LoopStats::layout()),
        (PlanCommand::SCHEMA, PlanCommand::layout()),
        (PlannerEvent::SCHEMA, PlannerEvent::layout()),
        (SensorFrame::SCHEMA, SensorFrame::layout()),
        (MotorCommand::SCHEMA, MotorCommand::layout()),
    ]
}

/// What the planner planned with: recorded so that a decision replay can rebuild it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RecordedScenario {
    /// The scenario (objects, background, goal defaults).
    pub scenario: ScenarioDefinition,
    /// Its OAC definitions.
    pub actions: Vec<ActionDefinition>,
    /// The monitor policy the planner ran with (its name, `preconds-true`).
    pub policy: String,
}

/// What the planner's step costs started from: recorded so that a decision
/// replay costs steps as the live planner did.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct RecordedStepCosts {
    /// The rows the LTM served the planner at its start.
    pub rows: Vec<ReliabilityRow>,
}

/// What the recorder saw and missed, per recorded service.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct RecorderStats {
    /// Messages written, per service in [`RECORDED_TOPICS`] order.
    pub received: Vec<u64>,
    /// Messages the group sent that the recorder never received (gaps in the
    /// sequence numbers of single-publisher services), per service.
    pub missed: Vec<u64>,
    /// Messages received but not written because the write queue was full, per service.
    pub dropped: Vec<u64>,
    /// Times a publisher's sequence went back (it restarted), per service.
    pub restarts: Vec<u64>,
    /// Ground-truth answers recorded.
    pub truths: u64,
    /// Ground-truth requests the simulator did not answer in time.
    pub truth_timeouts: u64,
}

impl RecorderStats {
    /// Zero counts for every recorded service.
    pub fn new() -> RecorderStats {
        let zeros = vec![0; RECORDED_TOPICS.len()];
        RecorderStats {
            received: zeros.clone(),
            missed: zeros.clone(),
            dropped: zeros.clone(),
            restarts: zeros,
            truths: 0,
            truth_timeouts: 0,
        }
    }

    /// Messages missed or dropped, all services.
    pub fn lost(&self) -> u64 {
        self.missed.iter().sum::<u64>() + self.dropped.iter().sum::<u64>()
    }
}

/// JSON Schema of [`RecorderStats`] (the schema record of [`STATS_TOPIC`]).
pub const STATS_JSON_SCHEMA: &str = r#"{"type":"object","properties":{"received":{"type":"array","items":{"type":"integer"}},"missed":{"type":"array","items":{"type":"integer"}},"dropped":{"type":"array","items":{"type":"integer"}},"restarts":{"type":"array","items":{"type":"integer"}},"truths":{"type":"integer"},"truth_timeouts":{"type":"integer"}}}"#;

/// Which services have one publisher, so that a gap in sequence numbers is a miss.
/// (`cea/commands` and `plan/commands` have many: the planner, tools, tests.)
pub fn single_publisher(id: TopicId) -> bool {
    let path = RECORDED_TOPICS[id];
    path != services::CEA_COMMANDS.path && path != services::PLAN_COMMANDS.path
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_recorded_topic_is_a_service_of_the_group() {
        for path in RECORDED_TOPICS {
            assert!(services::ALL_PATHS.contains(&path), "{path}");
        }
        assert_eq!(topic_id(&services::ROBOT_COMMANDS), 7);
    }

    #[test]
    fn schema_names_carry_a_version() {
        for (name, layout) in recorded_schemas() {
            assert!(name.starts_with("spoac.v"), "{name}");
            assert!(!layout.is_empty());
        }
    }

    #[test]
    fn stats_schema_is_json() {
        let schema: serde_json::Value = serde_json::from_str(STATS_JSON_SCHEMA).unwrap();
        let stats = serde_json::to_value(RecorderStats::new()).unwrap();
        for key in stats.as_object().unwrap().keys() {
            assert!(schema["properties"].get(key).is_some(), "{key} missing from the JSON schema");
        }
    }
}
