//! The planner's process: its iceoryx2 ports around a [`PlannerCore`].

use core::sync::atomic::{AtomicBool, Ordering};
use std::rc::Rc;
use std::time::{Duration, Instant};

use spoac_ipc_schema::docs::{
    self, ActionDefinition, LtmRequest, LtmResponse, PlannerDefinitionsRequest, PlannerDefinitionsResponse,
    ScenarioDefinition,
};
use spoac_ipc_schema::ltm_client::{LtmQueryError, ask_ltm, get_scenario};
use spoac_ipc_schema::services;
use spoac_ipc_schema::{
    CeaCommand, CeaEvent, CeaInfoQuery, CeaInfoRequest, CeaInfoResponse, ClockKind, ClockMismatch, ClockPhase, InPlace,
    LtmAbout, PlanCommand, PlannerAlive, PlannerEvent, PlannerInfoRequest, PlannerInfoResponse, PlannerState,
    PortError, RpcServer, StmSnapshot, TopicPublisher, TopicSubscriber, Transport, TransportError, monotonic_ns,
    respond_bytes, respond_in_place,
};
use spoac_planner::SearchConfig;
use spoac_planner::monitor::Policy;

use spoac_ipc_schema::Ipc;
use spoac_ipc_schema::iceoryx2::prelude::{CallbackProgression, SignalHandlingMode, WaitSetBuilder};
use spoac_ipc_schema::iceoryx2::waitset::{WaitSetAttachmentError, WaitSetCreateError, WaitSetRunError};

use super::WAKE_TIMEOUT;
use super::alive::Liveness;
use super::core::{DomainError, PlanCommandFollowUp, PlannerCore};
use super::costs::StepCosts;
use super::observe::{UnknownFactError, forget_defaults};
use crate::clock::ClockFollower;
use crate::role::Role;

/// How long a starting planner waits for the executive's `cea/info` answer.
pub const EXECUTIVE_INFO_TIMEOUT: Duration = Duration::from_millis(500);

/// How to run the planner.
#[derive(Debug, Clone)]
pub struct PlannerOptions {
    /// Scenario to load at start.
    pub scenario: String,
    /// Monitor policy.
    pub policy: Policy,
    /// Search settings for every (re)planning run.
    pub search: SearchConfig,
    /// How long to wait for `spoac ltm` at start.
    pub ltm_timeout: Duration,
    /// Wall clock, or the group's virtual time: then the planner reads the
    /// executive's output of a tick in the tick's think phase and acks it, so a
    /// plan never takes virtual time.
    pub clock: ClockKind,
    /// Cost steps by the episodic memory, if the LTM keeps one.
    pub step_costs: bool,
    /// The LTM on this host is a replica (`spoac ltm --replica`, an offboard
    /// planner): wait for the robot's `ltm/about` and refuse to start unless the
    /// replica serves the same library. Without it the planner still compares
    /// the two when an `ltm/about` is already there.
    pub ltm_replica: bool,
    /// Background facts of the scenario the robot may not assume
    /// (`objOpen(Fridge)`), for this scenario and any it loads later.
    pub unknown: Vec<String>,
}

/// How long a replica's planner looks for the robot's `ltm/about` before it says
/// it is ready and waits for it in its serve loop (a link that has just
/// connected brings it within this).
pub const ROBOT_LIBRARY_GRACE: Duration = Duration::from_secs(1);

/// Where the check of the planner's LTM against the robot's stands.
pub enum LibraryCheck {
    /// Both serve the same library, or there is nothing to check against (no
    /// replica here, and no robot LTM said what it serves).
    Confirmed,
    /// A replica's planner whose robot has not said yet what library it serves
    /// (the robot's group is not up, or the link is not): goals wait, and
    /// nothing else is refused.
    Waiting {
        /// `ltm/about`, looked at on every pass (boxed: the port is large).
        about: Box<TopicSubscriber<LtmAbout>>,
        /// What the LTM on this host serves.
        local: LtmAbout,
        /// Since when it waits.
        since: Instant,
    },
}

impl core::fmt::Debug for LibraryCheck {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            LibraryCheck::Confirmed => f.write_str("Confirmed"),
            LibraryCheck::Waiting { local, since, .. } => {
                f.debug_struct("Waiting").field("local", local).field("since", since).finish_non_exhaustive()
            }
        }
    }
}

/// The library the planner's LTM serves against the one `ltm/about` names:
/// refused when they differ. A replica's planner that sees no robot LTM within
/// [`ROBOT_LIBRARY_GRACE`] is [`LibraryCheck::Waiting`]; without `replica` the
/// planner compares the two only when an `ltm/about` is already there.
pub fn check_library(transport: &Transport, replica: bool, timeout: Duration) -> Result<LibraryCheck, PlannerError> {
    let local = match ask_ltm(transport, &LtmRequest::GetDigest, timeout) {
        Ok(LtmResponse::Digest(about)) => about,
        Ok(other) => return Err(PlannerError::Library(LibraryMismatch::NoDigest(format!("{other:?}")))),
        Err(e) => return Err(PlannerError::Library(LibraryMismatch::NoDigest(crate::error_chain(&e)))),
    };
    let about = transport.subscriber(&services::LTM_ABOUT)?;
    let since = Instant::now();
    let deadline = since + if replica { ROBOT_LIBRARY_GRACE.min(timeout) } else { Duration::ZERO };
    let robot = loop {
        match about.latest() {
            Ok(Some(sample)) => break Some(*sample.payload()),
            Ok(None) | Err(_) if Instant::now() < deadline => std::thread::sleep(LTM_ABOUT_POLL),
            Ok(None) | Err(_) => break None,
        }
    };
    match robot {
        Some(robot) => same_library(local, robot, about.service()).map(|()| LibraryCheck::Confirmed),
        None if replica => {
            tracing::warn!(
                "planner: no robot LTM has said yet what library it serves on {} (is the robot's group up, and the link?); goals wait until it has",
                about.service()
            );
            Ok(LibraryCheck::Waiting { about: Box::new(about), local, since })
        }
        None => Ok(LibraryCheck::Confirmed),
    }
}

impl LibraryCheck {
    /// Looks for the robot's `ltm/about` once: `Err` when it names another library.
    pub fn poll(&mut self) -> Result<(), PlannerError> {
        let LibraryCheck::Waiting { about, local, since } = self else { return Ok(()) };
        let Ok(Some(sample)) = about.latest() else { return Ok(()) };
        same_library(*local, *sample.payload(), about.service())?;
        tracing::warn!(
            "planner: the robot's LTM said on {} after {:.1} s that it serves the same library ({:016x}): goals are taken now",
            about.service(),
            since.elapsed().as_secs_f64(),
            local.digest
        );
        *self = LibraryCheck::Confirmed;
        Ok(())
    }

    /// Whether the planner may take goals.
    pub fn confirmed(&self) -> bool {
        matches!(self, LibraryCheck::Confirmed)
    }
}

fn same_library(local: LtmAbout, robot: LtmAbout, service: &str) -> Result<(), PlannerError> {
    if robot.digest == local.digest {
        return Ok(());
    }
    Err(PlannerError::Library(LibraryMismatch::Differs { local, robot, service: service.to_owned() }))
}

/// How often a replica's planner looks for the robot's `ltm/about` at start.
const LTM_ABOUT_POLL: Duration = Duration::from_millis(20);

/// Why the planner refused its LTM's library.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LibraryMismatch {
    /// The LTM did not say what library it serves.
    #[error("the LTM on this host did not give its library digest: {0}")]
    NoDigest(String),
    /// The replica serves another library than the robot's LTM.
    #[error(
        "the LTM on this host serves library {:016x} ({} OACs, {} scenarios), the robot's LTM {:016x} ({} OACs, {} scenarios) ({service}): start the replica on the same library",
        local.digest, local.oacs, local.scenarios, robot.digest, robot.oacs, robot.scenarios
    )]
    Differs {
        /// What the LTM on this host serves.
        local: LtmAbout,
        /// What the robot's LTM serves.
        robot: LtmAbout,
        /// `ltm/about`.
        service: String,
    },
}

/// Asks the LTM for its episode counts: `Some` when it records episodes.
pub fn fetch_step_costs(transport: &Transport, timeout: Duration) -> Option<StepCosts> {
    match ask_ltm(transport, &LtmRequest::GetReliability, timeout) {
        Ok(LtmResponse::Reliability { recording: true, rows }) => Some(StepCosts::from_rows(rows)),
        Ok(LtmResponse::Reliability { recording: false, .. }) => None,
        Ok(other) => {
            tracing::warn!("planner: getReliability answered {other:?}; every step costs the same");
            None
        }
        Err(e) => {
            report("asking long-term memory for its episode counts (every step costs the same)", &e);
            None
        }
    }
}

/// The planner could not start, or could not load a scenario.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PlannerError {
    /// iceoryx2 refused a node or port.
    #[error(transparent)]
    Transport(#[from] TransportError),
    /// Long-term memory did not give the scenario or its OACs.
    #[error("scenario {scenario:?}: asking long-term memory failed")]
    Scenario {
        /// Scenario name.
        scenario: String,
        /// What went wrong.
        #[source]
        source: LtmQueryError,
    },
    /// The scenario's OACs do not make a planning domain.
    #[error(transparent)]
    Domain(#[from] DomainError),
    /// A fact given as unknown is not one the scenario assumes.
    #[error(transparent)]
    Unknown(#[from] UnknownFactError),
    /// The group runs on another clock.
    #[error(transparent)]
    Clock(#[from] ClockMismatch),
    /// The LTM on the planner's host serves another library than the robot's.
    #[error(transparent)]
    Library(LibraryMismatch),
    /// The waitset over the planner's listeners could not be created.
    #[error("cannot create the planner's waitset")]
    WaitSetCreate(#[source] WaitSetCreateError),
    /// A port's wake-up listener could not be attached to the waitset.
    #[error("cannot attach {service} to the planner's waitset")]
    WaitSetAttach {
        /// The service.
        service: String,
        /// What iceoryx2 said.
        #[source]
        source: WaitSetAttachmentError,
    },
    /// Waiting on the waitset failed.
    #[error("waiting on the planner's waitset failed")]
    WaitSetRun(#[source] WaitSetRunError),
}

/// Asking the executive for its state failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum AskExecutiveError {
    /// The `cea/info` client could not be opened.
    #[error(transparent)]
    Transport(#[from] TransportError),
    /// Sending the request or receiving the answer failed.
    #[error(transparent)]
    Port(#[from] PortError),
}

/// What a planner run did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct PlannerSummary {
    /// Commands sent to the executive.
    pub commands_sent: u64,
    /// Events published on `plan/events`.
    pub events_published: u64,
    /// Snapshots judged.
    pub snapshots: u64,
    /// Replans since the last goal was set.
    pub replans: u32,
    /// Times the executive's snapshots went stale.
    pub stale_spells: u32,
}

impl core::fmt::Display for PlannerSummary {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(
            f,
            "{} commands sent, {} events, {} snapshots, {} replans for the last goal, snapshots stale {} time(s)",
            self.commands_sent, self.events_published, self.snapshots, self.replans, self.stale_spells
        )
    }
}

/// Asks `spoac ltm` for the scenario and its OAC definitions, retrying until `timeout`.
pub fn fetch_scenario(
    transport: &Transport,
    scenario: &str,
    timeout: Duration,
) -> Result<(ScenarioDefinition, Vec<ActionDefinition>), PlannerError> {
    let error = |source: LtmQueryError| PlannerError::Scenario { scenario: scenario.to_owned(), source };
    let definition = get_scenario(transport, scenario, timeout).map_err(error)?;
    let actions = match ask_ltm(transport, &LtmRequest::GetScenarioActions(scenario.to_owned()), timeout) {
        Ok(LtmResponse::Actions(actions)) => actions,
        Ok(other) => return Err(error(LtmQueryError::Unexpected(Box::new(other)))),
        Err(e) => return Err(error(e)),
    };
    Ok((definition, actions))
}

/// The executive's state, if an executive answers (`None` when there is none yet).
fn ask_executive(transport: &Transport) -> Result<Option<CeaInfoResponse>, AskExecutiveError> {
    let client = transport.client(&services::CEA_INFO)?;
    let pending = client.request(CeaInfoRequest { query: CeaInfoQuery::All })?;
    if pending.number_of_server_connections() == 0 {
        return Ok(None);
    }
    let answer = spoac_ipc_schema::wait_response(&pending, EXECUTIVE_INFO_TIMEOUT)?;
    Ok(answer.map(|a| *a))
}

/// Takes up the goal `info` says the executive keeps, if it is still worked on
/// (this planner was restarted, or started after the executive), from `service`.
fn take_up_goal(core: &mut PlannerCore, info: &CeaInfoResponse, service: &str) {
    if !info.goal_active {
        return;
    }
    let running = (info.current.instance_id != 0).then_some(info.current.instance_id);
    match core.resume(info.goal.as_str(), running, info.queue()) {
        // A warning: a planner restarted mid-task is worth a line in the log.
        Ok(()) => tracing::warn!(
            "planner: took up the goal the executive keeps ({service}, tick {}): {}{}",
            info.tick,
            info.goal.as_str().split_whitespace().collect::<Vec<_>>().join(" "),
            running.map(|id| format!("; OAC #{id} is running")).unwrap_or_default()
        ),
        Err(e) => report("resuming the executive's goal", &e),
    }
}

/// Logs what failed with its causes; the planner goes on.
fn report(what: &str, error: &dyn std::error::Error) {
    tracing::warn!("planner: {what}: {}", crate::error_chain(error));
}

/// Every port of the planner.
struct Ports {
    snapshots: TopicSubscriber<StmSnapshot>,
    cea_events: TopicSubscriber<CeaEvent>,
    plan_commands: TopicSubscriber<PlanCommand>,
    cea_state: TopicSubscriber<CeaInfoResponse>,
    cea_commands: TopicPublisher<CeaCommand>,
    plan_events: TopicPublisher<PlannerEvent>,
    alive: TopicPublisher<PlannerAlive>,
    info: RpcServer<PlannerInfoRequest, PlannerInfoResponse>,
    definitions: RpcServer<[u8], [u8]>,
}

impl Ports {
    fn open(transport: &Transport) -> Result<Ports, TransportError> {
        Ok(Ports {
            snapshots: transport.subscriber(&services::CEA_SNAPSHOT)?,
            cea_events: transport.subscriber(&services::CEA_EVENTS)?,
            plan_commands: transport.subscriber(&services::PLAN_COMMANDS)?,
            cea_state: transport.subscriber(&services::CEA_STATE)?,
            cea_commands: transport.publisher(&services::CEA_COMMANDS)?,
            plan_events: transport.publisher(&services::PLAN_EVENTS)?,
            alive: transport.publisher(&services::PLAN_ALIVE)?,
            info: transport.server(&services::PLAN_INFO)?,
            definitions: transport.byte_server(&services::PLAN_DEFINITIONS)?,
        })
    }
}

/// The `spoac planner` process: the state machine and its ports.
pub struct PlannerRole {
    core: PlannerCore,
    /// Shared with the serve loop's waitset, which borrows their listeners.
    ports: Rc<Ports>,
    group: String,
    scenario: String,
    search: SearchConfig,
    ltm_timeout: Duration,
    /// [`PlannerOptions::unknown`].
    unknown: Vec<String>,
    summary: PlannerSummary,
    /// The executive's events of one wake-up (kept to reuse its allocation).
    events: Vec<CeaEvent>,
    /// Virtual time: the clock's think phase.
    clock: Option<ClockFollower>,
    /// Whether the snapshots still come; the heartbeat's schedule.
    liveness: Liveness,
    /// Whether the robot's LTM serves this planner's library: goals wait until it does.
    library: LibraryCheck,
    /// No `cea/info` answered at start (the executive is on another host, or
    /// not up yet): the first `cea/state` says whether there is a goal to take up.
    take_up: bool,
}

impl core::fmt::Debug for PlannerRole {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("PlannerRole")
            .field("group", &self.group)
            .field("scenario", &self.scenario)
            .field("state", &self.core.state())
            .finish_non_exhaustive()
    }
}

impl Role for PlannerRole {
    const NAME: &'static str = "planner";
    const TRANSPORT: spoac_ipc_schema::Role = spoac_ipc_schema::Role::Planner;
    type Options = PlannerOptions;
    type Summary = PlannerSummary;
    type Error = PlannerError;

    /// Loads the scenario, opens the ports, and takes up the goal an executive is
    /// already working on (this planner was restarted).
    fn open(options: PlannerOptions, transport: &Transport) -> Result<PlannerRole, PlannerError> {
        crate::clock::check_group_clock(transport, "planner", options.clock)?;
        let (scenario, actions) = fetch_scenario(transport, &options.scenario, options.ltm_timeout)?;
        let scenario = forget_defaults(scenario, &options.unknown)?;
        let library = check_library(transport, options.ltm_replica, options.ltm_timeout)?;
        let mut core = PlannerCore::new(scenario, actions, options.policy, options.search.clone())?;
        if options.step_costs
            && let Some(costs) = fetch_step_costs(transport, options.ltm_timeout)
        {
            tracing::info!("planner: step costs from {} attempts of the episodic memory", costs.served());
            core.use_step_costs(costs);
        }
        // On the clock before any port: nobody sees this planner outside the barrier.
        let clock = match options.clock {
            ClockKind::Virtual => Some(ClockFollower::open(transport, ClockPhase::Think)?),
            ClockKind::Wall => None,
        };
        let ports = Rc::new(Ports::open(transport)?);
        // The executive kept the goal of the planner before this one: asked on
        // `cea/info` here, else taken from `cea/state` when it comes.
        let take_up = match ask_executive(transport) {
            Ok(Some(info)) if library.confirmed() => {
                take_up_goal(&mut core, &info, services::CEA_INFO.path);
                false
            }
            Ok(_) => true,
            Err(e) => {
                report("asking the executive for its goal (it is taken from cea/state when that comes)", &e);
                true
            }
        };
        Ok(PlannerRole {
            core,
            ports,
            group: transport.group().to_owned(),
            scenario: options.scenario,
            search: options.search,
            ltm_timeout: options.ltm_timeout,
            unknown: options.unknown,
            summary: PlannerSummary::default(),
            events: Vec::new(),
            clock,
            liveness: Liveness::new(),
            library,
            take_up,
        })
    }

    fn ready_detail(&self) -> String {
        let clock = if self.clock.is_some() { ", virtual time" } else { "" };
        let costs = match self.core.step_costs() {
            Some(costs) => format!(", step costs from {} episodes", costs.served()),
            None => String::new(),
        };
        format!("group {}, scenario {}, policy {}{clock}{costs}", self.group, self.scenario, self.core.policy())
    }

    fn serve(mut self, stop: &AtomicBool) -> Result<PlannerSummary, PlannerError> {
        if let Some(clock) = self.clock.take() {
            return self.serve_virtual(&clock, stop);
        }
        // One waitset over every listener the planner has: a snapshot, an event,
        // a plan command, a plan/info or definitions request each wakes it at
        // once (epoll), instead of the next snapshot or a timed wait's jiffies.
        let waitset = WaitSetBuilder::new()
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<Ipc>()
            .map_err(PlannerError::WaitSetCreate)?;
        let attach = |listener, service: &str| {
            waitset
                .attach_notification(listener)
                .map_err(|source| PlannerError::WaitSetAttach { service: service.to_owned(), source })
        };
        let ports = Rc::clone(&self.ports);
        let _guards = [
            attach(ports.snapshots.listener(), ports.snapshots.service())?,
            attach(ports.cea_events.listener(), ports.cea_events.service())?,
            attach(ports.plan_commands.listener(), ports.plan_commands.service())?,
            attach(ports.info.listener(), ports.info.service())?,
            attach(ports.definitions.listener(), ports.definitions.service())?,
        ];
        while !stop.load(Ordering::SeqCst) {
            // Wake-ups are dropped before the work, so one that arrives during it
            // ends the next wait at once.
            let _ = self.ports.snapshots.clear_wakeups();
            self.clear_wakeups();
            // Commands first, then the executive's events and snapshots in tick
            // order: a boundary is judged on a snapshot taken after the event.
            self.take_goals()?;
            let now = monotonic_ns();
            self.follow_executive(now);
            self.send_outputs();
            self.keep_alive(now);
            self.answer_info();
            self.answer_definitions();
            // Returns on a wake-up, after WAKE_TIMEOUT, or when a signal interrupts it.
            waitset
                .wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, WAKE_TIMEOUT)
                .map_err(PlannerError::WaitSetRun)?;
        }
        self.summary.replans = self.core.replans();
        self.summary.stale_spells = self.liveness.stale_spells();
        Ok(self.summary)
    }
}

impl PlannerRole {
    /// Virtual time: everything the executive published in a tick is read in
    /// the tick's think phase, and the phase is acked once the commands it
    /// causes are sent. Before the first tick (the clock is held while a
    /// harness sets the goal) commands are taken at once.
    fn serve_virtual(mut self, clock: &ClockFollower, stop: &AtomicBool) -> Result<PlannerSummary, PlannerError> {
        self.core.follow_virtual_time();
        let mut ticking = false;
        let mut now = 0;
        while !stop.load(Ordering::SeqCst) {
            let tick = match clock.next(WAKE_TIMEOUT) {
                Ok(tick) => tick,
                Err(e) => {
                    report("waiting for the clock", &e);
                    None
                }
            };
            if let Some(tick) = &tick {
                now = tick.now_ns;
            }
            if tick.is_some() || !ticking {
                ticking |= tick.is_some();
                self.take_goals()?;
                self.follow_executive(now);
                self.send_outputs();
            }
            if tick.is_some() {
                self.keep_alive(now);
            }
            if let Some(tick) = tick
                && let Err(e) = clock.ack(&tick)
            {
                report("acknowledging a clock tick", &e);
            }
            self.answer_info();
            self.answer_definitions();
            let _ = self.ports.snapshots.clear_wakeups();
            self.clear_wakeups();
        }
        self.summary.replans = self.core.replans();
        self.summary.stale_spells = self.liveness.stale_spells();
        Ok(self.summary)
    }

    /// Forgets the wake-ups of the ports other than snapshots (their messages were just read).
    fn clear_wakeups(&self) {
        let _ = self.ports.cea_events.clear_wakeups();
        let _ = self.ports.plan_commands.clear_wakeups();
        let _ = self.ports.info.clear_wakeups();
        let _ = self.ports.definitions.clear_wakeups();
    }

    /// Once the robot's LTM is known to serve this planner's library: the goal
    /// the executive keeps (once, after a start without `cea/info`), then the
    /// plan commands. Until then commands wait in their buffer. `Err` when the
    /// robot's LTM serves another library: the planner stops.
    fn take_goals(&mut self) -> Result<(), PlannerError> {
        self.library.poll()?;
        if !self.library.confirmed() {
            return Ok(());
        }
        if self.take_up
            && let Ok(Some(state)) = self.ports.cea_state.latest()
        {
            self.take_up = false;
            take_up_goal(&mut self.core, state.payload(), self.ports.cea_state.service());
        }
        self.take_plan_commands();
        Ok(())
    }

    fn take_plan_commands(&mut self) {
        while let Ok(Some(command)) = self.ports.plan_commands.receive() {
            // A command comes after whatever goal the executive kept.
            self.take_up = false;
            match self.core.plan_command(&command) {
                Ok(PlanCommandFollowUp::Done) => {}
                Ok(PlanCommandFollowUp::LoadScenario(scenario)) => match self.load_scenario(&scenario) {
                    Ok(mut core) => {
                        core.take_over_from(&self.core);
                        core.take_step_costs_from(&mut self.core);
                        self.core = core;
                    }
                    Err(e) => report("loadScenario", &e),
                },
                Err(e) => report("a plan command", &e),
            }
        }
    }

    /// A planner for another scenario, asked of long-term memory on a node of its
    /// own (loading a scenario is rare; the process keeps no idle node for it).
    fn load_scenario(&self, scenario: &str) -> Result<PlannerCore, PlannerError> {
        let transport = Transport::open(&self.group, spoac_ipc_schema::Role::Planner)?;
        let (definition, actions) = fetch_scenario(&transport, scenario, self.ltm_timeout)?;
        let definition = forget_defaults(definition, &self.unknown)?;
        Ok(PlannerCore::new(definition, actions, self.core.policy(), self.search.clone())?)
    }

    /// Every buffered snapshot, each after the executive's events of the ticks up
    /// to its own, then the events of later ticks: the order the executive
    /// published them in, which the decision replay repeats
    /// ([`executive_order`](super::replay::executive_order)), so that the two decide
    /// alike whichever of the two topics was read first.
    fn follow_executive(&mut self, now_ns: u64) {
        self.events.clear();
        while let Ok(Some(event)) = self.ports.cea_events.receive() {
            self.events.push(*event);
        }
        let mut next = 0;
        while let Ok(Some(snapshot)) = self.ports.snapshots.receive() {
            while let Some(event) = self.events.get(next).filter(|e| e.tick <= snapshot.tick) {
                self.core.cea_event(event);
                next += 1;
            }
            if let Some(change) = self.liveness.snapshot(snapshot.tick, now_ns) {
                // A warning too: it ends the one that said they went stale.
                tracing::warn!("planner: {change}");
            }
            self.core.snapshot(&snapshot);
            self.summary.snapshots += 1;
        }
        for event in &self.events[next..] {
            self.core.cea_event(event);
        }
    }

    /// Says when the snapshots went stale, and sends the heartbeat when it is due.
    fn keep_alive(&mut self, now_ns: u64) {
        if let Some(change) = self.liveness.check(now_ns) {
            tracing::warn!("planner: {change}");
        }
        let goal_active = matches!(
            self.core.state(),
            PlannerState::Planning | PlannerState::Executing | PlannerState::GoalUnreachable
        );
        if let Some(alive) = self.liveness.heartbeat(now_ns, goal_active)
            && let Err(e) = self.ports.alive.publish(alive)
        {
            report("sending the heartbeat", &e);
        }
    }

    fn send_outputs(&mut self) {
        for command in self.core.commands.drain(..) {
            match self.ports.cea_commands.publish(command) {
                Ok(_) => self.summary.commands_sent += 1,
                Err(e) => report("sending a command", &e),
            }
        }
        for event in self.core.events.drain(..) {
            match self.ports.plan_events.publish(event) {
                Ok(_) => self.summary.events_published += 1,
                Err(e) => report("publishing an event", &e),
            }
        }
    }

    fn answer_info(&self) {
        while let Ok(Some(request)) = self.ports.info.receive() {
            let answer = self.core.info();
            let _ = respond_in_place(&request, |slot| {
                slot.write(answer);
                // SAFETY: the whole value was written.
                unsafe { InPlace::written() }
            });
        }
    }

    fn answer_definitions(&self) {
        while let Ok(Some(request)) = self.ports.definitions.receive_bytes() {
            let answer = match docs::decode::<PlannerDefinitionsRequest>(request.payload()) {
                Ok(asked) => self.core.definitions(&asked),
                Err(e) => PlannerDefinitionsResponse::Error(e.to_string()),
            };
            if let Ok(bytes) = docs::encode(&answer) {
                let _ = respond_bytes(&request, &bytes);
            }
        }
    }
}
