//! Every service of a SPOAC process group, defined once: its name under the group
//! prefix, its messaging pattern (by the type of the constant), its payload types
//! and its QoS. Processes open ports only through these constants, so two ends of
//! a service can never disagree on anything but the build they come from — and
//! that is caught by the payload type names, which carry the schema version.
//!
//! | constant | name under `spoac/<group>/` | pattern |
//! |---|---|---|
//! | [`CEA_SNAPSHOT`] | `cea/snapshot` | pub/sub, history 1 |
//! | [`CEA_EVENTS`] | `cea/events` | pub/sub, buffered |
//! | [`CEA_COMMANDS`] | `cea/commands` | pub/sub |
//! | [`CEA_STATS`] | `cea/stats` | pub/sub, history 1 |
//! | [`CEA_INFO`] | `cea/info` | request/response |
//! | [`PLAN_COMMANDS`] | `plan/commands` | pub/sub |
//! | [`PLAN_EVENTS`] | `plan/events` | pub/sub, buffered |
//! | [`PLAN_INFO`] | `plan/info` | request/response |
//! | [`PLAN_DEFINITIONS`] | `plan/definitions` | request/response, bytes |
//! | [`LTM_QUERY`] | `ltm/query` | request/response, bytes |
//! | [`LTM_ACTION_CONFIG`] | `ltm/action-config` | request/response |
//! | [`ROBOT_SENSORS`] | `robot/sensors` | pub/sub, history 1 |
//! | [`ROBOT_COMMANDS`] | `robot/commands` | pub/sub, history 1 |
//! | [`SIM_CONTROL`] | `sim/control` | request/response, bytes (test harnesses only) |
//! | [`CLOCK_TICK`] | `clock/tick` | pub/sub, history 1 (virtual time only) |
//! | [`CLOCK_EXECUTIVE`] | `clock/executive` | pub/sub (virtual time only) |
//! | [`CLOCK_PLANNER`] | `clock/planner` | pub/sub (virtual time only) |
//! | [`CLOCK_RECORDER`] | `clock/recorder` | pub/sub (virtual time, with a recorder) |
//! | [`CLOCK_HOLD`] | `clock/hold` | pub/sub, history 1 (virtual time, under a supervisor) |
//! | [`LTM_ABOUT`] | `ltm/about` | pub/sub, history 1 |
//! | [`LINK_STATUS`] | `link/status` | pub/sub, history 1 (a host's link, about itself) |
//! | [`PLAN_ALIVE`] | `plan/alive` | pub/sub, history 1 (the planner's heartbeat) |
//! | [`CEA_STATE`] | `cea/state` | pub/sub, history 1 (`cea/info`'s answer, for another host) |
//!
//! [`CROSS_HOST_PATHS`] are the services a link (`spoac link`) carries between
//! a robot's host and an offboard planner's: all publish-subscribe. Each has two
//! publishers on either host, its own one and the link's mirror of the other
//! host's.
//!
//! Each service has a wake-up event service of the same name: publishers and
//! clients notify it after sending, so readers that are not the 30 Hz loop can
//! sleep on it instead of polling.

use core::marker::PhantomData;

use crate::cea::{CeaCommand, CeaEvent, CeaInfoRequest, CeaInfoResponse, LoopStats};
use crate::clock::{ClockAck, ClockHold, ClockTick};
use crate::config::{ActionConfigRequest, ActionConfigResponse};
use crate::library::LtmAbout;
use crate::link::LinkStatus;
use crate::plan::{PlanCommand, PlannerAlive, PlannerEvent, PlannerInfoRequest, PlannerInfoResponse};
use crate::robot::{MotorCommand, SensorFrame};
use crate::stm::StmSnapshot;

/// Nodes (processes and tools) that may open one service.
pub const MAX_NODES_PER_SERVICE: usize = 32;

/// A publish/subscribe service carrying `T`.
#[derive(Debug)]
pub struct Topic<T: ?Sized> {
    /// Name under the group prefix (`cea/snapshot`).
    pub path: &'static str,
    /// Samples a late subscriber receives on connect.
    pub history: usize,
    /// Samples each subscriber buffers; with safe overflow the oldest is replaced.
    pub subscriber_buffer: usize,
    /// Publishers allowed.
    pub max_publishers: usize,
    /// Subscribers allowed.
    pub max_subscribers: usize,
    /// A full subscriber buffer drops its oldest sample instead of refusing the new
    /// one (the publisher never blocks; receivers see gaps in sequence numbers).
    pub safe_overflow: bool,
    _payload: PhantomData<fn() -> T>,
}

/// A request/response service.
#[derive(Debug)]
pub struct Rpc<Req: ?Sized, Resp: ?Sized> {
    /// Name under the group prefix (`cea/info`).
    pub path: &'static str,
    /// Clients allowed.
    pub max_clients: usize,
    /// Servers allowed.
    pub max_servers: usize,
    /// Requests one client may have in flight.
    pub max_active_requests_per_client: usize,
    /// Responses buffered per request.
    pub max_response_buffer: usize,
    _payload: PhantomData<PayloadMarker<Req, Resp>>,
}

/// Ties an [`Rpc`] to its payload types without owning one (`fn` keeps it `Send`,
/// `Sync` and covariant; `Box` admits the unsized `[u8]`).
type PayloadMarker<Req, Resp> = fn() -> (Box<Req>, Box<Resp>);

impl<T: ?Sized> Topic<T> {
    const fn new(
        path: &'static str,
        history: usize,
        subscriber_buffer: usize,
        max_publishers: usize,
        max_subscribers: usize,
    ) -> Self {
        Topic {
            path,
            history,
            subscriber_buffer,
            max_publishers,
            max_subscribers,
            safe_overflow: true,
            _payload: PhantomData,
        }
    }
}

impl<T: ?Sized> Topic<T> {
    /// The same service (path and QoS) seen with another payload type: how a build
    /// of another schema version would open it. For tools and tests that probe
    /// compatibility.
    pub const fn retyped<U: ?Sized>(&self) -> Topic<U> {
        Topic {
            path: self.path,
            history: self.history,
            subscriber_buffer: self.subscriber_buffer,
            max_publishers: self.max_publishers,
            max_subscribers: self.max_subscribers,
            safe_overflow: self.safe_overflow,
            _payload: PhantomData,
        }
    }
}

impl<Req: ?Sized, Resp: ?Sized> Rpc<Req, Resp> {
    const fn new(path: &'static str, max_clients: usize, max_active_requests_per_client: usize) -> Self {
        Rpc {
            path,
            max_clients,
            max_servers: 1,
            max_active_requests_per_client,
            max_response_buffer: 2,
            _payload: PhantomData,
        }
    }
}

/// STM snapshot, every tick: executive → planner, monitor, LTM. Two publishers:
/// the executive and a link's (every [`CROSS_HOST_PATHS`] service has one).
pub const CEA_SNAPSHOT: Topic<StmSnapshot> = Topic::new("cea/snapshot", 1, 2, 2, 16);
/// CEAInfoTopic: executive → planner, monitor, LTM. Deep buffer so that a
/// reader that sleeps between snapshots loses nothing in a burst.
pub const CEA_EVENTS: Topic<CeaEvent> = Topic::new("cea/events", 0, 256, 2, 16);
/// CEAControllerTopic: planner, CLI, controllers → executive.
pub const CEA_COMMANDS: Topic<CeaCommand> = Topic::new("cea/commands", 0, 64, 16, 8);
/// Loop statistics, once a second.
pub const CEA_STATS: Topic<LoopStats> = Topic::new("cea/stats", 1, 4, 2, 16);
/// CEAInfo.
pub const CEA_INFO: Rpc<CeaInfoRequest, CeaInfoResponse> = Rpc::new("cea/info", 16, 2);
/// The executive's state as `cea/info` answers it (the goal it keeps for its
/// planner, the running OAC, the queue), published when it changes and once a
/// [`CEA_STATE_PERIOD_NS`]: executive → a planner that starts or restarts on
/// another host, where no `cea/info` answers, takes the goal up from it.
/// History 1: a planner that comes later reads the newest.
pub const CEA_STATE: Topic<CeaInfoResponse> = Topic::new("cea/state", 1, 2, 2, 16);
/// How often the executive says its state on [`CEA_STATE`] when nothing
/// changed (a mirror hands its history to a new reader only when it sends).
pub const CEA_STATE_PERIOD_NS: u64 = 1_000_000_000;
/// PlanControllerTopic: CLI, executive bridge → planner.
pub const PLAN_COMMANDS: Topic<PlanCommand> = Topic::new("plan/commands", 0, 64, 16, 4);
/// PlannerInfoTopic: planner → CLI, monitor (plans, steps, replans, goal reached).
pub const PLAN_EVENTS: Topic<PlannerEvent> = Topic::new("plan/events", 0, 256, 2, 16);
/// The planner's heartbeat ([`PlannerAlive`]), once a second: planner → the
/// executive (which reports a planner gone silent while its goal is active),
/// `spoac status`. History 1: a reader that comes later sees the newest.
pub const PLAN_ALIVE: Topic<PlannerAlive> = Topic::new("plan/alive", 1, 2, 2, 16);
/// PlannerInfo (fixed-size part).
pub const PLAN_INFO: Rpc<PlannerInfoRequest, PlannerInfoResponse> = Rpc::new("plan/info", 16, 2);
/// PlannerInfo getActionDefinitions / getSymbols, postcard bytes.
pub const PLAN_DEFINITIONS: Rpc<[u8], [u8]> = Rpc::new("plan/definitions", 16, 2);
/// LTM getScenario / getAction, postcard bytes.
pub const LTM_QUERY: Rpc<[u8], [u8]> = Rpc::new("ltm/query", 16, 4);
/// LTM getActionConfig, fixed size (asked from the executive's loop).
pub const LTM_ACTION_CONFIG: Rpc<ActionConfigRequest, ActionConfigResponse> = Rpc::new("ltm/action-config", 8, 4);
/// What library the group's LTM serves ([`LtmAbout`]): the LTM → the planner,
/// which checks that an LTM replica on its own host serves the same. History 1:
/// a planner that starts later reads the newest. A replica does not publish it.
pub const LTM_ABOUT: Topic<LtmAbout> = Topic::new("ltm/about", 1, 2, 2, 16);
/// A host's link about itself ([`LinkStatus`]), once a second: → `spoac status`.
/// Stays on its host.
pub const LINK_STATUS: Topic<LinkStatus> = Topic::new("link/status", 1, 2, 1, 8);
/// Robot sensors: sim (or robot) → executive.
pub const ROBOT_SENSORS: Topic<SensorFrame> = Topic::new("robot/sensors", 1, 2, 1, 8);
/// Robot commands: executive → sim (or robot). History 1: a restarted simulator
/// gets the last command.
pub const ROBOT_COMMANDS: Topic<MotorCommand> = Topic::new("robot/commands", 1, 2, 1, 8);

/// Reset and disturb the simulated kitchen (`SimRequest` / `SimResponse`, postcard
/// bytes): soak tests and harnesses → sim. Not part of the robot's interface.
pub const SIM_CONTROL: Rpc<[u8], [u8]> = Rpc::new("sim/control", 4, 2);

/// Virtual time ([`crate::clock`]): sim → executive, planner and observers, one
/// sample per phase of a tick. History 1: a participant that joins late starts
/// from the newest.
pub const CLOCK_TICK: Topic<ClockTick> = Topic::new("clock/tick", 1, 8, 1, 16);
/// Virtual time: the executive is done with a tick's [`crate::ClockPhase::Act`].
/// Two publishers: a restarted executive while its dead predecessor is not yet
/// cleaned up.
pub const CLOCK_EXECUTIVE: Topic<ClockAck> = Topic::new("clock/executive", 0, 4, 2, 2);
/// Virtual time: the planner is done with a tick's [`crate::ClockPhase::Think`].
pub const CLOCK_PLANNER: Topic<ClockAck> = Topic::new("clock/planner", 0, 4, 2, 2);
/// Virtual time: a recorder is done with a tick's [`crate::ClockPhase::Record`].
pub const CLOCK_RECORDER: Topic<ClockAck> = Topic::new("clock/recorder", 0, 4, 2, 2);

/// Virtual time: the supervisor holds the clock while a process it restarts is
/// away ([`crate::ClockHold`]): supervisor → sim. History 1: a restarted sim
/// sees the newest hold.
pub const CLOCK_HOLD: Topic<ClockHold> = Topic::new("clock/hold", 1, 4, 1, 4);

/// Every service path, for tools that list or clean a group.
pub const ALL_PATHS: [&str; 23] = [
    CEA_SNAPSHOT.path,
    CEA_EVENTS.path,
    CEA_COMMANDS.path,
    CEA_STATS.path,
    CEA_INFO.path,
    PLAN_COMMANDS.path,
    PLAN_EVENTS.path,
    PLAN_INFO.path,
    PLAN_DEFINITIONS.path,
    LTM_QUERY.path,
    LTM_ACTION_CONFIG.path,
    ROBOT_SENSORS.path,
    ROBOT_COMMANDS.path,
    SIM_CONTROL.path,
    CLOCK_TICK.path,
    CLOCK_EXECUTIVE.path,
    CLOCK_PLANNER.path,
    CLOCK_RECORDER.path,
    CLOCK_HOLD.path,
    LTM_ABOUT.path,
    LINK_STATUS.path,
    PLAN_ALIVE.path,
    CEA_STATE.path,
];

/// The services a link carries between two hosts of one group (`spoac link`'s
/// default allowlist): what the planner and the executive say to each other, the
/// loop's statistics, the executive's state (for a planner that restarts
/// there), the planner's heartbeat and what library the robot's LTM serves. All are
/// publish-subscribe, the one pattern iceoryx2's tunnel carries; the planner's
/// request-response services stay on its own host (an LTM replica answers there).
pub const CROSS_HOST_PATHS: [&str; 9] = [
    CEA_SNAPSHOT.path,
    CEA_EVENTS.path,
    CEA_COMMANDS.path,
    CEA_STATS.path,
    CEA_STATE.path,
    PLAN_COMMANDS.path,
    PLAN_EVENTS.path,
    PLAN_ALIVE.path,
    LTM_ABOUT.path,
];

/// The full iceoryx2 service name of `path` in `group`: `spoac/<group>/<path>`.
pub fn service_name(group: &str, path: &str) -> String {
    format!("spoac/{group}/{path}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn service_paths_are_unique() {
        let mut paths = ALL_PATHS.to_vec();
        paths.sort_unstable();
        paths.dedup();
        assert_eq!(paths.len(), ALL_PATHS.len());
    }

    #[test]
    fn cross_host_services_are_services_of_the_group() {
        for path in CROSS_HOST_PATHS {
            assert!(ALL_PATHS.contains(&path), "{path}");
        }
    }

    #[test]
    fn names_carry_the_group_prefix() {
        assert_eq!(service_name("default", CEA_SNAPSHOT.path), "spoac/default/cea/snapshot");
    }
}
