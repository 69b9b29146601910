//! # spoac-ipc-schema
//!
//! The contracts between the processes of a SPOAC group: every message type, its
//! capacity constants, every service (name, pattern, QoS), and a thin iceoryx2
//! transport that opens ports by role.
//!
//! * Shared-memory payloads ([`StmSnapshot`], [`CeaCommand`], [`CeaEvent`],
//!   [`SensorFrame`], [`MotorCommand`], [`ActionConfigRequest`], …) are
//!   `#[repr(C)]` [`ZeroCopySend`](iceoryx2::prelude::ZeroCopySend) types of fixed
//!   size, with compile-time layout assertions and a schema version in their type
//!   name (`spoac.v1.StmSnapshot`). Their containers return [`CapacityError`]
//!   instead of growing.
//! * Cold-path documents ([`docs`]) are serde types sent as postcard bytes.
//! * [`services`] defines each service once; [`Transport`] opens them.
//!
//! ```
//! use spoac_ipc_schema::{Name, StmSnapshot, Value};
//!
//! let mut snapshot = StmSnapshot::new_boxed();
//! let cup = snapshot.push_object(Name::new("cup1")?)?;
//! cup.set(Name::new("isObject")?, Value::Bool(true), 0, 0)?;
//! assert_eq!(snapshot.object("cup1").unwrap().value("isObject"), Some(Value::Bool(true)));
//! # Ok::<(), spoac_ipc_schema::CapacityError>(())
//! ```

#![warn(missing_docs)]

pub mod alloc_audit;
pub mod call;
mod capacity;
mod cea;
pub mod clock;
mod config;
pub mod docs;
pub mod exact;
pub mod keys;
pub mod library;
pub mod link;
pub mod ltm_client;
mod name;
mod oac;
mod plan;
pub mod ready;
mod robot;
pub mod services;
pub mod shutdown;
mod stm;
mod transport;

pub use capacity::*;
pub use cea::{
    CeaCommand, CeaCommandKind, CeaEvent, CeaEventKind, CeaInfoQuery, CeaInfoRequest, CeaInfoResponse,
    LATENESS_BUCKETS, LoopStats, bucket_quantile_ns,
};
pub use clock::{ClockAck, ClockHold, ClockKind, ClockMismatch, ClockPhase, ClockTick, UnknownClock};
pub use config::{ActionConfigRequest, ActionConfigResponse, ConfigEntry, ConfigStatus};
pub use exact::{ExactBytes, ExactError, check_schema, schema_of};
pub use library::LtmAbout;
pub use link::{LINK_MAX_SERVICES, LinkService, LinkStatus};
pub use name::{Name, Text};
pub use oac::{ActionOutcome, FailureReason, OacInstance};
pub use plan::{
    PLANNER_ALIVE_PERIOD_NS, PlanCommand, PlanCommandKind, PlannerAlive, PlannerEvent, PlannerEventKind,
    PlannerInfoQuery, PlannerInfoRequest, PlannerInfoResponse, PlannerState,
};
pub use robot::{
    ArmMode, BaseCommand, BaseMode, BaseState, Detection, DoorState, GripCommand, GripState, HandCommand, HandState,
    LEFT_HAND, MotorCommand, RIGHT_HAND, SensorFrame,
};
pub use stm::{Property, StmObject, StmSnapshot, Value};
pub use transport::{
    ByteRequest, CleanupReport, GROUP_NAME_CAPACITY, Held, InPlace, Ipc, IpcThreadsafe, Loan, LoaningPublisher,
    PayloadType, Pending, PortError, Request, Role, RpcClient, RpcServer, TopicPublisher, TopicSubscriber, Transport,
    TransportError, Written, cleanup_dead_nodes, respond_bytes, respond_in_place, validate_group, wait_response,
    wait_response_bytes,
};

/// The schema version every payload type name carries (`spoac.v1.*`).
pub const SCHEMA_VERSION: u32 = 1;

/// Nanoseconds of `CLOCK_MONOTONIC`: the clock of every timestamp in the payloads
/// (one host, one clock, so processes can compare them).
pub fn monotonic_ns() -> u64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: `ts` is a valid out-pointer; CLOCK_MONOTONIC always exists on Linux.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// Re-exported so that dependants derive and name the same iceoryx2 traits.
pub use iceoryx2;
