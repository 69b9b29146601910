//! Foxglove's well-known channels derived from a group's messages: the 3D scene
//! (ground truth and belief), the robot's frames, CEA and planner events as logs,
//! and the plan and queue as text. One [`Derive`] serves the recorder (which
//! writes what it derives into the file) and `spoac view` (which publishes it live).

use spoac_ipc_schema::docs::{self, SimResponse};
use spoac_ipc_schema::exact::ExactBytes;
use spoac_ipc_schema::services;
use spoac_ipc_schema::{CeaEvent, PlannerEvent, StmSnapshot};
use spoac_sim::GroundTruth;
use spoac_view::foxglove::messages::{FrameTransforms, Log, SceneUpdate};
use spoac_view::{EncodedMessage, PlanBoard, PlanText, ViewError, encode_message, topics};

use crate::channels::{RECORDED_TOPICS, TopicId};

/// Belief is redrawn at most this often (the snapshot topic runs at 30 Hz).
pub const SCENE_PERIOD_NS: u64 = 100_000_000;

/// One derived message.
#[derive(Debug, Clone)]
pub enum Derived {
    /// `/scene`.
    Scene(SceneUpdate),
    /// `/tf`.
    Frames(FrameTransforms),
    /// `/log`.
    Log(Log),
    /// `/plan`.
    Plan(PlanText),
}

/// A derived message and when (Unix ns).
#[derive(Debug, Clone)]
pub struct Out {
    /// When it was derived: the receive time of what it came from.
    pub at_ns: u64,
    /// The message.
    pub message: Derived,
}

impl Out {
    /// Its Foxglove topic.
    pub fn topic(&self) -> &'static str {
        match self.message {
            Derived::Scene(_) => topics::SCENE,
            Derived::Frames(_) => topics::FRAMES,
            Derived::Log(_) => topics::LOG,
            Derived::Plan(_) => topics::PLAN,
        }
    }

    /// Schema and bytes for a file.
    pub fn encode(&self) -> Result<EncodedMessage, ViewError> {
        match &self.message {
            Derived::Scene(m) => encode_message(m),
            Derived::Frames(m) => encode_message(m),
            Derived::Log(m) => encode_message(m),
            Derived::Plan(m) => encode_message(m),
        }
    }
}

/// The state the derived channels are drawn from.
#[derive(Debug, Default)]
pub struct Derive {
    truth: Option<GroundTruth>,
    snapshot: Option<Box<StmSnapshot>>,
    last_scene_ns: u64,
    board: PlanBoard,
}

impl Derive {
    /// Nothing seen yet.
    pub fn new() -> Derive {
        Derive::default()
    }

    /// What a message of recorded service `topic` (exact bytes) adds; a message
    /// that does not decode adds nothing (the raw channel keeps it).
    pub fn message(&mut self, topic: TopicId, bytes: &[u8], at_ns: u64) -> Vec<Out> {
        let path = RECORDED_TOPICS[topic];
        let mut out = Vec::new();
        if path == services::CEA_EVENTS.path {
            if let Ok(event) = CeaEvent::decode(bytes) {
                self.board.apply_cea(&event);
                out.push(Out { at_ns, message: Derived::Log(spoac_view::cea_event_log(&event)) });
                out.push(Out { at_ns, message: Derived::Plan(self.board.plan_text(at_ns)) });
            }
        } else if path == services::PLAN_EVENTS.path {
            if let Ok(event) = PlannerEvent::decode(bytes) {
                self.board.apply_planner(&event);
                out.push(Out { at_ns, message: Derived::Log(spoac_view::planner_event_log(&event)) });
                out.push(Out { at_ns, message: Derived::Plan(self.board.plan_text(at_ns)) });
            }
        } else if path == services::CEA_SNAPSHOT.path
            && at_ns.saturating_sub(self.last_scene_ns) >= SCENE_PERIOD_NS
            && let Ok(snapshot) = StmSnapshot::decode(bytes)
        {
            self.snapshot = Some(snapshot);
            out.extend(self.scene(at_ns));
        }
        out
    }

    /// What a `sim/control` truth answer (postcard [`SimResponse`]) adds: the scene
    /// with the new truth, and the frames.
    pub fn truth(&mut self, bytes: &[u8], at_ns: u64) -> Vec<Out> {
        let Ok(SimResponse::Truth { json, .. }) = docs::decode::<SimResponse>(bytes) else { return Vec::new() };
        let Ok(truth) = serde_json::from_str::<GroundTruth>(&json) else { return Vec::new() };
        let frames = spoac_view::frames(&truth, at_ns);
        self.truth = Some(truth);
        let mut out = vec![Out { at_ns, message: Derived::Frames(frames) }];
        out.extend(self.scene(at_ns));
        out
    }

    fn scene(&mut self, at_ns: u64) -> Option<Out> {
        let truth = self.truth.as_ref()?;
        self.last_scene_ns = at_ns;
        Some(Out { at_ns, message: Derived::Scene(spoac_view::scene(truth, self.snapshot.as_deref(), at_ns)) })
    }
}
