//! # spoac-view
//!
//! What a person can look at while SPOAC runs or after: SPOAC's state turned into
//! Foxglove's well-known messages, and the live Foxglove WebSocket server that
//! `spoac view` runs. The same messages go into a recording's Foxglove channels, so
//! a file and a live group look the same in the Foxglove app or Lichtblick.
//!
//! Two layers:
//!
//! * **Pure conversion** (no ports, no threads):
//!   [`scene`]`(truth, belief, at_ns)` → `foxglove.SceneUpdate` (the kitchen, the
//!   fridge door at its angle, the robot base and hands, each object where the
//!   simulator says it is — `truth/<id>` — and where STM believes it is —
//!   `belief/<id>`, faded when the belief is stale); [`frames`] →
//!   `foxglove.FrameTransforms` (`world` → `base` → each hand, `world` →
//!   `fridge_door`); [`cea_event_log`] and [`planner_event_log`] → `foxglove.Log`;
//!   [`PlanBoard`] follows the events and renders the plan and the OAC queue as a
//!   [`PlanText`]. [`encode_message`] gives any of them as schema + bytes for an
//!   MCAP writer, and [`timestamp`] turns nanoseconds into a Foxglove time.
//! * **Live server**: [`LiveView`] runs Foxglove's WebSocket server in its own
//!   `foxglove::Context` and tokio runtime, with one typed channel per topic in
//!   [`topics`].
//!
//! Why the plan is JSON: Foxglove has no well-known text schema, and a `Log` line
//! per plan would scatter one plan over many rows. [`PlanText`] is a small message
//! with a hand-written JSON Schema (`spoac.v1.PlanText`, `json` encoding) whose
//! `text` field is the whole plan as lines; it shows in the Raw Messages panel and
//! needs no extra SDK feature.
//!
//! Times are whatever clock the caller passes (SPOAC stamps are `CLOCK_MONOTONIC`
//! nanoseconds); [`timestamp`] does not convert between clocks.
//!
//! ## Example
//!
//! ```
//! use spoac_view::{encode_message, timestamp, topics};
//! use foxglove::messages::Log;
//!
//! let log = Log { timestamp: Some(timestamp(1_500_000_000)), message: "hello".into(), ..Log::default() };
//! let encoded = encode_message(&log)?;
//! assert_eq!(encoded.schema_name, "foxglove.Log");
//! assert_eq!((encoded.schema_encoding.as_str(), encoded.message_encoding.as_str()), ("protobuf", "protobuf"));
//! assert_eq!(topics::ALL, ["/scene", "/tf", "/log", "/plan"]);
//! # Ok::<(), spoac_view::ViewError>(())
//! ```

#![warn(missing_docs)]

mod encode;
mod error;
mod frames;
mod live;
mod logs;
mod plan;
mod scene;
pub mod topics;

pub use encode::{EncodedMessage, encode_message, timestamp};
pub use error::ViewError;
/// Re-exported so that dependants name the same Foxglove message types.
pub use foxglove;
pub use frames::{BASE_FRAME, DOOR_FRAME, WORLD_FRAME, frames};
pub use live::{DEFAULT_ADDR, LIVE_VIEW_THREADS, LiveView};
pub use logs::{cea_event_log, planner_event_log};
pub use plan::{
    JsonTime, PLAN_STEP_CAPACITY, PLAN_TEXT_SCHEMA, PLAN_TEXT_SCHEMA_NAME, PlanBoard, PlanText, QUEUE_CAPACITY,
};
pub use scene::{
    BELIEF_COLOUR, BELIEF_PREFIX, KITCHEN_PREFIX, ROBOT_PREFIX, STALE_BELIEF_COLOUR, TRUTH_COLOUR, TRUTH_PREFIX, scene,
};
