//! The executive's I/O thread: it owns every iceoryx2 port of the executive and
//! moves values between them and the loop's [`Handoff`].
//!
//! One pass, after the loop unparks it (or every [`IO_POLL`]): warm the
//! connection to long-term memory up, publish what the loop produced, send the
//! loop's configuration requests and take their answers, forward commands (a
//! start command waits here, briefly, for its configuration fetched ahead),
//! forward the newest sensor frame, follow the planner's events, answer
//! `cea/info`, and now and then remove what dead peers left behind.
//!
//! On virtual time the thread paces the loop instead ([`IoThread::run_virtual`]):
//! for each tick of the clock's act phase it hands the loop every command and
//! the configurations they need, the tick's frame and the tick itself, waits
//! for the loop to be done, publishes what it produced, has every configuration
//! request of the tick answered, and acks — so what the loop sees on a tick
//! never depends on how fast a process was.

use std::collections::VecDeque;
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use spoac_executive::controllers::LOOK_AROUND;
use spoac_executive::fill_request_from_snapshot;
use spoac_executive::goal::GoalRecord;
use spoac_executive::handoff::{
    CONFIG_POOL, Handoff, Prefetched, SNAPSHOT_LOANS_AHEAD, SNAPSHOT_MAX_LOANS, as_uninit, copy_config_request,
    copy_snapshot,
};
use spoac_executive::planner_watch::{PlannerChange, PlannerWatch};
use spoac_executive::rt::monotonic_ns;
use spoac_ipc_schema::services;
use spoac_ipc_schema::{
    ActionConfigRequest, ActionConfigResponse, CeaCommand, CeaCommandKind, CeaEvent, CeaInfoRequest, CeaInfoResponse,
    InPlace, LoaningPublisher, LoopStats, MotorCommand, OacInstance, Pending, PlanCommand, PlannerAlive, PlannerEvent,
    RpcClient, RpcServer, SensorFrame, StmSnapshot, TopicPublisher, TopicSubscriber, Transport, TransportError,
    respond_in_place,
};

use spoac_ipc_schema::{ClockKind, ClockPhase, ClockTick};

use super::ExecutiveError;
use crate::clock::ClockFollower;

/// The I/O thread's longest sleep between looks at its inputs.
pub const IO_POLL: Duration = Duration::from_millis(2);
/// Request id of the I/O thread's warm-up request to long-term memory.
pub const WARM_UP_REQUEST_ID: u64 = u64::MAX;
/// Warm-up round trips at most.
pub const MAX_WARM_UPS: u32 = 8;
/// How often a configuration request that reached no long-term memory process is sent again.
pub const LTM_RETRY: Duration = Duration::from_millis(100);
/// The I/O thread's sleep while it waits for configurations fetched ahead.
pub const PREFETCH_POLL: Duration = Duration::from_micros(100);
/// How long the I/O thread holds a command for its configuration before it gives
/// up and lets the loop ask long-term memory itself.
pub const PREFETCH_WAIT: Duration = Duration::from_millis(5);
/// Commands held at most while configurations are fetched ahead.
pub const HELD_COMMANDS: usize = 16;
/// How often the I/O thread removes the resources of dead peers.
const CLEANUP_EVERY: Duration = Duration::from_secs(1);
/// How long a warm-up request may go unanswered before it is sent again.
const WARM_UP_RESEND: Duration = Duration::from_secs(1);
/// Virtual time: the longest wait for a clock tick before the thread answers
/// `cea/info` and looks at its stop flag again.
const CLOCK_WAIT: Duration = Duration::from_millis(10);
/// Virtual time: how long the loop's run of a tick is waited for at most.
const TICK_ANSWER_WAIT: Duration = Duration::from_secs(2);
/// Virtual time: how long the answer to a configuration request of the tick is
/// waited for at most while its long-term memory is alive (connected). A
/// request whose memory died stops being connected and is given up at once, so
/// this bound only ends the wait for a memory that is alive and stuck.
const TICK_LTM_WAIT: Duration = Duration::from_secs(30);
/// Virtual time: the sleep between looks at answers that owe no wake-up event.
const ANSWER_POLL: Duration = Duration::from_micros(20);

/// An answer long-term memory still owes.
type PendingConfig = Pending<ActionConfigRequest, ActionConfigResponse>;
/// A request sent at a time.
type SentConfig = (PendingConfig, Instant);

/// A command the I/O thread holds back until the configuration it fetches ahead
/// has arrived (commands behind it wait too, so their order is kept).
struct HeldCommand {
    command: CeaCommand,
    prefetch: Option<SentConfig>,
}

/// How the loop's snapshot reaches `cea/snapshot`.
enum SnapshotOut {
    /// Written by the loop into samples this thread loaned ahead: one copy.
    /// With fetching ahead on, this thread copies the used objects of each into
    /// `latest_snapshot` before it sends it.
    InPlace(LoaningPublisher<StmSnapshot>),
    /// Written by the loop into a pool box, copied here into a sample (and
    /// into `latest_snapshot` for fetching ahead): the baseline of
    /// `spoac bench loop --snapshot-paths`.
    Copied(TopicPublisher<StmSnapshot>),
}

impl SnapshotOut {
    fn update_connections(&self) {
        let _ = match self {
            SnapshotOut::InPlace(publisher) => publisher.update_connections(),
            SnapshotOut::Copied(publisher) => publisher.update_connections(),
        };
    }
}

/// Every port of the executive.
struct Ports {
    transport: Transport,
    snapshot: SnapshotOut,
    events: TopicPublisher<CeaEvent>,
    stats: TopicPublisher<LoopStats>,
    motor: TopicPublisher<MotorCommand>,
    plan: TopicPublisher<PlanCommand>,
    commands: TopicSubscriber<CeaCommand>,
    sensors: TopicSubscriber<SensorFrame>,
    info: RpcServer<CeaInfoRequest, CeaInfoResponse>,
    config: RpcClient<ActionConfigRequest, ActionConfigResponse>,
    planner_events: TopicSubscriber<PlannerEvent>,
    planner_alive: TopicSubscriber<PlannerAlive>,
    state: TopicPublisher<CeaInfoResponse>,
}

impl Ports {
    /// The ports, and on virtual time the clock's act phase — joined first, so
    /// that nobody sees this executive publish without being on the clock.
    fn open(
        group: &str,
        clock: ClockKind,
        snapshot_in_place: bool,
    ) -> Result<(Ports, Option<ClockFollower>), TransportError> {
        let transport = Transport::open(group, spoac_ipc_schema::Role::Executive)?;
        let follower = match clock {
            ClockKind::Virtual => Some(ClockFollower::open(&transport, ClockPhase::Act)?),
            ClockKind::Wall => None,
        };
        let snapshot = if snapshot_in_place {
            SnapshotOut::InPlace(transport.loaning_publisher(&services::CEA_SNAPSHOT, SNAPSHOT_MAX_LOANS)?)
        } else {
            SnapshotOut::Copied(transport.publisher(&services::CEA_SNAPSHOT)?)
        };
        let ports = Ports {
            snapshot,
            events: transport.publisher(&services::CEA_EVENTS)?,
            stats: transport.publisher(&services::CEA_STATS)?,
            motor: transport.publisher(&services::ROBOT_COMMANDS)?,
            plan: transport.publisher(&services::PLAN_COMMANDS)?,
            commands: transport.subscriber(&services::CEA_COMMANDS)?,
            sensors: transport.subscriber(&services::ROBOT_SENSORS)?,
            info: transport.server(&services::CEA_INFO)?,
            config: transport.client(&services::LTM_ACTION_CONFIG)?,
            planner_events: transport.subscriber(&services::PLAN_EVENTS)?,
            planner_alive: transport.subscriber(&services::PLAN_ALIVE)?,
            state: transport.publisher(&services::CEA_STATE)?,
            transport,
        };
        Ok((ports, follower))
    }
}

/// The first request to a long-term memory process takes milliseconds (its side
/// of the connection is set up then): one warm-up request, repeated each second
/// until answered, so that the first commanded OAC's configuration arrives
/// within [`PREFETCH_WAIT`].
struct WarmUp {
    sent: Option<SentConfig>,
    done: bool,
    answers: u32,
    oac: OacInstance,
}

/// The I/O thread's ports and what it keeps between passes.
pub(super) struct IoThread {
    ports: Ports,
    handoff: Arc<Handoff>,
    prefetch: bool,
    current_info: Box<CeaInfoResponse>,
    /// The planner's goal as it announced it, for a planner that restarts.
    goal: GoalRecord,
    /// The planner's heartbeat: whether it is still there.
    planner: PlannerWatch,
    /// What `cea/state` said last, and when (the thread's now).
    state_said: Box<CeaInfoResponse>,
    state_said_ns: Option<u64>,
    pending: Vec<PendingConfig>,
    held: VecDeque<HeldCommand>,
    unsent: VecDeque<(Box<ActionConfigRequest>, Instant)>,
    /// The newest snapshot, for fetching ahead.
    latest_snapshot: Box<StmSnapshot>,
    prefetch_request: Box<ActionConfigRequest>,
    last_cleanup: Instant,
    warm_up: WarmUp,
    /// Virtual time: the clock's act phase.
    clock: Option<ClockFollower>,
    /// On virtual time.
    virtual_time: bool,
    /// Virtual time: the time of the tick being run (the `now` of what the thread stamps).
    virtual_now_ns: u64,
}

impl IoThread {
    /// Starts the I/O thread of group `group`; returns once its ports are open.
    pub(super) fn spawn(
        group: &str,
        handoff: Arc<Handoff>,
        prefetch: bool,
        clock: ClockKind,
        snapshot_in_place: bool,
    ) -> Result<JoinHandle<()>, ExecutiveError> {
        let (ready_tx, ready_rx) = std::sync::mpsc::channel();
        let group = group.to_owned();
        let thread = std::thread::Builder::new()
            .name("executive-io".into())
            .spawn(move || match IoThread::open(&group, handoff, prefetch, clock, snapshot_in_place) {
                Ok(io) => {
                    let _ = ready_tx.send(Ok(()));
                    let handoff = Arc::clone(&io.handoff);
                    if clock == ClockKind::Virtual {
                        io.run_virtual()
                    } else {
                        io.run()
                    }
                    handoff.counters.io_cpu_ns.store(spoac_executive::rt::thread_cpu_ns(), Ordering::Relaxed);
                }
                Err(e) => {
                    let _ = ready_tx.send(Err(e));
                }
            })
            .map_err(ExecutiveError::SpawnIo)?;
        match ready_rx.recv() {
            Ok(Ok(())) => Ok(thread),
            Ok(Err(source)) => Err(ExecutiveError::IoPorts(source)),
            Err(_) => Err(ExecutiveError::IoEnded),
        }
    }

    fn open(
        group: &str,
        handoff: Arc<Handoff>,
        prefetch: bool,
        clock: ClockKind,
        snapshot_in_place: bool,
    ) -> Result<IoThread, TransportError> {
        let clock_is_virtual = clock == ClockKind::Virtual;
        let (ports, clock) = Ports::open(group, clock, snapshot_in_place)?;
        Ok(IoThread {
            clock,
            virtual_time: clock_is_virtual,
            virtual_now_ns: 0,
            ports,
            handoff,
            prefetch,
            current_info: Box::new(CeaInfoResponse::EMPTY),
            goal: GoalRecord::default(),
            planner: PlannerWatch::default(),
            state_said: Box::new(CeaInfoResponse::EMPTY),
            state_said_ns: None,
            pending: Vec::with_capacity(CONFIG_POOL),
            held: VecDeque::with_capacity(HELD_COMMANDS),
            unsent: VecDeque::with_capacity(CONFIG_POOL),
            latest_snapshot: StmSnapshot::new_boxed(),
            prefetch_request: ActionConfigRequest::new_boxed(0, OacInstance::NONE),
            last_cleanup: Instant::now(),
            warm_up: WarmUp {
                sent: None,
                // Virtual time waits for every answer: nothing to warm up for.
                done: !prefetch || clock_is_virtual,
                answers: 0,
                oac: OacInstance::new(0, LOOK_AROUND, &[]).unwrap_or(OacInstance::NONE),
            },
        })
    }

    /// The thread's now: the tick being run on virtual time, else `CLOCK_MONOTONIC`.
    fn now_ns(&self) -> u64 {
        if self.virtual_time { self.virtual_now_ns } else { monotonic_ns() }
    }

    /// Passes until the loop asks the I/O thread to stop (after one last pass).
    fn run(mut self) {
        self.loan_snapshots();
        loop {
            self.warm_up();
            // While configurations are being fetched ahead, look again soon.
            std::thread::park_timeout(if self.held.is_empty() { IO_POLL } else { PREFETCH_POLL });
            let stopping = self.handoff.stopping();
            self.publish_outputs();
            self.send_config_requests();
            self.receive_configs();
            self.take_commands();
            self.release_held();
            self.forward_sensors();
            self.follow_planner();
            self.answer_info();
            self.say_state();
            self.clean_up_dead_peers();
            if stopping {
                return;
            }
        }
    }

    /// Virtual time: one loop tick per tick of the clock's act phase, until the
    /// loop asks the thread to stop.
    fn run_virtual(mut self) {
        let Some(clock) = self.clock.take() else { return self.run() };
        self.loan_snapshots();
        while !self.handoff.stopping() {
            let tick = match clock.next(CLOCK_WAIT) {
                Ok(tick) => tick,
                Err(e) => {
                    error(&self.handoff, "waiting for the clock", &e);
                    None
                }
            };
            if let Some(tick) = tick {
                self.virtual_now_ns = tick.now_ns;
                self.run_tick(&tick);
                if let Err(e) = clock.ack(&tick) {
                    error(&self.handoff, "acknowledging a clock tick", &e);
                }
            } else {
                // No tick: the sim may be gone. A restarted one reads the newest
                // snapshot to take the group's time up where it was; the
                // publisher hands its history to a new subscriber only here.
                self.ports.snapshot.update_connections();
            }
            self.answer_info();
            self.say_state();
            self.clean_up_dead_peers();
        }
        // What the last tick produced.
        self.publish_outputs();
    }

    /// Virtual time: the inputs of `tick`, the loop's tick, its outputs, and
    /// the answers to the configuration requests it made.
    fn run_tick(&mut self, tick: &ClockTick) {
        // Every command published before this tick: the planner acked the tick before.
        self.take_commands();
        let waiting = Instant::now();
        while !self.held.is_empty() && !self.handoff.stopping() {
            self.release_held_until(|sent| sent.elapsed() < TICK_ANSWER_WAIT);
            if !self.held.is_empty() {
                std::thread::sleep(ANSWER_POLL);
            }
            if waiting.elapsed() >= TICK_ANSWER_WAIT * 2 {
                break;
            }
        }
        self.release_held();
        self.forward_sensors();
        self.follow_planner();
        // The loop's tick.
        while self.handoff.ticked.pop().is_some() {}
        let _ = self.handoff.clock.force_push(*tick);
        if let Some(thread) = self.handoff.loop_thread.get() {
            thread.unpark();
        }
        let started = Instant::now();
        while self.handoff.ticked.pop() != Some(tick.tick) {
            if self.handoff.stopping() {
                return;
            }
            if started.elapsed() >= TICK_ANSWER_WAIT {
                tracing::warn!(tick = tick.tick, "executive I/O: the loop did not run the virtual tick");
                return;
            }
            std::thread::park_timeout(CLOCK_WAIT);
        }
        self.publish_outputs();
        // Every configuration request of the tick answered before the tick ends.
        let started = Instant::now();
        loop {
            self.send_config_requests();
            self.receive_configs();
            let owed = !self.pending.is_empty()
                || (!self.unsent.is_empty() && !self.handoff.ltm_absent.load(Ordering::Relaxed));
            if !owed || started.elapsed() >= TICK_LTM_WAIT || self.handoff.stopping() {
                if owed {
                    tracing::warn!(tick = tick.tick, "executive I/O: long-term memory did not answer within the tick");
                }
                break;
            }
            std::thread::sleep(ANSWER_POLL);
        }
    }

    fn warm_up(&mut self) {
        if self.warm_up.done {
            return;
        }
        match &self.warm_up.sent {
            Some((request, sent)) if matches!(request.receive(), Ok(Some(_))) => {
                let took = sent.elapsed();
                tracing::debug!(after = ?took, "long-term memory answered a warm-up request");
                self.warm_up.answers += 1;
                // Until an answer comes as fast as a fetch ahead needs it.
                self.warm_up.done = took < PREFETCH_WAIT / 2 || self.warm_up.answers >= MAX_WARM_UPS;
                self.warm_up.sent = None;
            }
            Some((_, sent)) if sent.elapsed() < WARM_UP_RESEND => {}
            _ => {
                let oac = self.warm_up.oac;
                self.warm_up.sent = self
                    .ports
                    .config
                    .request_in_place(|slot| {
                        ActionConfigRequest::init(slot, WARM_UP_REQUEST_ID, oac);
                        // SAFETY: `init` writes the whole request.
                        unsafe { InPlace::written() }
                    })
                    .ok()
                    .map(|request| (request, Instant::now()));
            }
        }
    }

    /// Loop → world: events, plan commands, the newest motor command, snapshots,
    /// statistics, and the newest `cea/info` answer kept for requests.
    fn publish_outputs(&mut self) {
        let handoff = &*self.handoff;
        while let Some(event) = handoff.events.pop() {
            if let Err(e) = self.ports.events.publish(event) {
                error(handoff, "publishing an event", &e);
            }
        }
        while let Some(command) = handoff.plan_commands.pop() {
            if let Err(e) = self.ports.plan.publish(command) {
                error(handoff, "publishing a plan command", &e);
            }
        }
        let mut newest_motor: Option<MotorCommand> = None;
        while let Some(command) = handoff.motor.pop() {
            newest_motor = Some(command);
        }
        if let Some(command) = newest_motor
            && let Err(e) = self.ports.motor.publish(command)
        {
            error(handoff, "publishing a motor command", &e);
        }
        match &self.ports.snapshot {
            SnapshotOut::InPlace(publisher) => {
                while let Some(written) = handoff.snapshots_written.pop() {
                    if self.prefetch {
                        copy_snapshot(written.payload(), as_uninit(&mut self.latest_snapshot));
                    }
                    if let Err(e) = publisher.send(written) {
                        error(handoff, "publishing a snapshot", &e);
                    }
                }
            }
            SnapshotOut::Copied(publisher) => {
                while let Some(buffer) = handoff.snapshots_full.pop() {
                    let result = publisher.publish_in_place(|slot| {
                        copy_snapshot(&buffer, slot);
                        // SAFETY: `copy_snapshot` starts with `StmSnapshot::init`.
                        unsafe { InPlace::written() }
                    });
                    if let Err(e) = result {
                        error(handoff, "publishing a snapshot", &e);
                    }
                    if self.prefetch {
                        copy_snapshot(&buffer, as_uninit(&mut self.latest_snapshot));
                    }
                    let _ = handoff.snapshots_free.push(buffer);
                }
            }
        }
        self.loan_snapshots();
        while let Some(latest) = handoff.stats.pop() {
            if let Err(e) = self.ports.stats.publish(latest) {
                error(handoff, "publishing statistics", &e);
            }
        }
        while let Some(newer) = handoff.info_full.pop() {
            let older = std::mem::replace(&mut self.current_info, newer);
            let _ = handoff.info_free.push(older);
        }
    }

    /// Tops the loop's loaned snapshot samples up to [`SNAPSHOT_LOANS_AHEAD`]
    /// (a loan that fails is retried on the next pass; the loop counts the
    /// snapshots it had no sample for).
    fn loan_snapshots(&self) {
        let SnapshotOut::InPlace(publisher) = &self.ports.snapshot else { return };
        let handoff = &*self.handoff;
        while handoff.snapshot_loans.len() < SNAPSHOT_LOANS_AHEAD {
            match publisher.loan() {
                Ok(loan) => {
                    if handoff.snapshot_loans.push(loan).is_err() {
                        break;
                    }
                }
                Err(e) => {
                    error(handoff, "loaning a snapshot sample", &e);
                    break;
                }
            }
        }
    }

    /// Configuration requests of the loop to long-term memory. A request that
    /// reached no long-term memory process is kept and sent again every
    /// [`LTM_RETRY`] until one is there (the loop's OAC waits meanwhile).
    fn send_config_requests(&mut self) {
        let handoff = &*self.handoff;
        while let Some(buffer) = handoff.config_full.pop() {
            if self.unsent.len() == CONFIG_POOL - 1
                && let Some((oldest, _)) = self.unsent.pop_front()
            {
                let _ = handoff.config_free.push(oldest);
            }
            self.unsent.push_back((buffer, Instant::now().checked_sub(LTM_RETRY).unwrap_or_else(Instant::now)));
        }
        let mut index = 0;
        while index < self.unsent.len() {
            if self.unsent[index].1.elapsed() < LTM_RETRY {
                index += 1;
                continue;
            }
            let sent = self.ports.config.request_in_place(|slot| {
                copy_config_request(&self.unsent[index].0, slot);
                // SAFETY: `copy_config_request` starts with `ActionConfigRequest::init`.
                unsafe { InPlace::written() }
            });
            match sent {
                Ok(request) if request.number_of_server_connections() > 0 => {
                    handoff.ltm_absent.store(false, Ordering::Relaxed);
                    self.pending.push(request);
                    if let Some((buffer, _)) = self.unsent.remove(index) {
                        let _ = handoff.config_free.push(buffer);
                    }
                }
                // Virtual time: a request that reached no server while the
                // service has one was refused for now (its buffer full), not
                // sent to an absent memory: the tick waits and sends it again,
                // so its answer comes in the same tick, as it does on every run.
                Ok(_) if self.virtual_time && self.ports.config.servers() > 0 => {
                    self.unsent[index].1 = Instant::now();
                    index += 1;
                }
                Ok(_) => {
                    handoff.ltm_absent.store(true, Ordering::Relaxed);
                    self.unsent[index].1 = Instant::now();
                    index += 1;
                }
                Err(e) => {
                    error(handoff, "sending a configuration request", &e);
                    self.unsent[index].1 = Instant::now();
                    index += 1;
                }
            }
        }
    }

    /// Answers to the loop's configuration requests, handed to the loop.
    fn receive_configs(&mut self) {
        let handoff = &*self.handoff;
        self.pending.retain(|request| {
            // Connected is read before receiving: the server sends its answer and
            // then lets the request go, so one it let go has its answer in the
            // buffer already. Read after an empty receive, an answer sent in
            // between would be thrown away with the request.
            let connected = request.is_connected();
            match request.receive() {
                Ok(Some(response)) => {
                    let _ = handoff.config_responses.push(*response);
                    false
                }
                Ok(None) => connected,
                Err(e) => {
                    error(handoff, "receiving a configuration", &e);
                    false
                }
            }
        });
    }

    /// World → loop. A start or inject command waits here until its
    /// configuration, fetched from long-term memory now, has arrived.
    fn take_commands(&mut self) {
        loop {
            match self.ports.commands.receive() {
                Ok(Some(command)) => {
                    let command = *command;
                    if command.kind == CeaCommandKind::Reset {
                        self.goal.reset();
                    }
                    let fetch = self.fetch_ahead(&command);
                    if fetch.is_none() && self.held.is_empty() {
                        hand_command(&self.handoff, command);
                    } else {
                        self.held.push_back(HeldCommand { command, prefetch: fetch });
                    }
                }
                Ok(None) => break,
                Err(e) => {
                    error(&self.handoff, "receiving a command", &e);
                    break;
                }
            }
        }
    }

    /// Asks long-term memory now for the configuration of the OAC `command`
    /// starts, when fetching ahead is on and there is room to hold the command.
    fn fetch_ahead(&mut self, command: &CeaCommand) -> Option<SentConfig> {
        let starts = matches!(command.kind, CeaCommandKind::StartAction | CeaCommandKind::InjectAction);
        if !(self.prefetch && starts && self.held.len() < HELD_COMMANDS && command.action.instance_id != 0) {
            return None;
        }
        let snapshot: &StmSnapshot = &self.latest_snapshot;
        let request = ActionConfigRequest::init(
            as_uninit(&mut self.prefetch_request),
            command.action.instance_id,
            command.action,
        );
        fill_request_from_snapshot(request, &command.action, snapshot);
        let prefetch_request = &self.prefetch_request;
        match self.ports.config.request_in_place(|slot| {
            copy_config_request(prefetch_request, slot);
            // SAFETY: `copy_config_request` starts with `ActionConfigRequest::init`.
            unsafe { InPlace::written() }
        }) {
            Ok(pending) => Some((pending, Instant::now())),
            Err(e) => {
                error(&self.handoff, "fetching a configuration ahead", &e);
                None
            }
        }
    }

    /// Hands held commands to the loop in order, each once its configuration
    /// fetched ahead has arrived or [`PREFETCH_WAIT`] has passed.
    fn release_held(&mut self) {
        self.release_held_until(|sent| sent.elapsed() < PREFETCH_WAIT);
    }

    /// [`Self::release_held`], holding a command while `wait(sent)` is true and
    /// its answer may still come.
    fn release_held_until(&mut self, wait: impl Fn(&Instant) -> bool) {
        let now_ns = self.now_ns();
        while let Some(front) = self.held.front_mut() {
            if let Some((request, sent)) = &front.prefetch {
                // Before receiving, as in `receive_configs`.
                let connected = request.is_connected();
                match request.receive() {
                    Ok(Some(response)) => {
                        let prefetched = Prefetched {
                            instance_id: front.command.action.instance_id,
                            received_ns: now_ns,
                            response: *response,
                        };
                        let _ = self.handoff.prefetched.push(prefetched);
                        tracing::debug!(oac = %front.command.action, after = ?sent.elapsed(), "configuration fetched ahead");
                    }
                    Ok(None) if wait(sent) && connected => break,
                    Ok(None) => tracing::debug!(
                        oac = %front.command.action,
                        after = ?sent.elapsed(),
                        connected,
                        servers = request.number_of_server_connections(),
                        "no configuration ahead"
                    ),
                    Err(e) => error(&self.handoff, "receiving a configuration fetched ahead", &e),
                }
            }
            if let Some(done) = self.held.pop_front() {
                hand_command(&self.handoff, done.command);
            }
        }
    }

    /// The newest sensor frame, for the loop's next tick.
    fn forward_sensors(&mut self) {
        match self.ports.sensors.latest() {
            Ok(Some(frame)) => {
                let _ = self.handoff.sensors.force_push(*frame);
            }
            Ok(None) => {}
            Err(e) => error(&self.handoff, "receiving sensors", &e),
        }
        let _ = self.ports.commands.clear_wakeups();
        let _ = self.ports.sensors.clear_wakeups();
    }

    /// The planner's events: its goal, and what the search should look for.
    fn follow_planner(&mut self) {
        loop {
            match self.ports.planner_events.receive() {
                Ok(Some(event)) => {
                    if let Some(wanted) = self.goal.planner_event(&event) {
                        let _ = self.handoff.wanted.force_push(wanted);
                    }
                }
                Ok(None) => break,
                Err(e) => {
                    error(&self.handoff, "receiving a planner event", &e);
                    break;
                }
            }
        }
        let _ = self.ports.planner_events.clear_wakeups();
        self.watch_planner();
    }

    /// The planner's heartbeat: says when the planner goes silent while its
    /// goal is worked on, and when it is heard again.
    fn watch_planner(&mut self) {
        let now = self.now_ns();
        loop {
            match self.ports.planner_alive.receive() {
                Ok(Some(_)) => {
                    if let Some(change) = self.planner.heard(now) {
                        // A warning too: it ends the one that said the planner went silent.
                        tracing::warn!("executive: {change}");
                    }
                }
                Ok(None) => break,
                Err(e) => {
                    error(&self.handoff, "receiving the planner's heartbeat", &e);
                    break;
                }
            }
        }
        let _ = self.ports.planner_alive.clear_wakeups();
        if let Some(change @ PlannerChange::Silent { .. }) = self.planner.check(now, self.goal.is_active()) {
            tracing::warn!("executive: {change}");
        }
    }

    /// `cea/info`: the loop's newest answer with the goal the I/O thread follows.
    fn answer_info(&mut self) {
        loop {
            match self.ports.info.receive() {
                Ok(Some(request)) => {
                    let answer = self.info_answer(self.now_ns());
                    if let Err(e) = respond_in_place(&request, |slot| {
                        slot.write(answer);
                        // SAFETY: the whole value was written.
                        unsafe { InPlace::written() }
                    }) {
                        error(&self.handoff, "answering cea/info", &e);
                    }
                }
                Ok(None) => break,
                Err(e) => {
                    error(&self.handoff, "receiving a cea/info request", &e);
                    break;
                }
            }
        }
        let _ = self.ports.info.clear_wakeups();
    }

    /// What `cea/info` answers: the loop's newest answer with the goal and the
    /// planner's silence the I/O thread follows.
    fn info_answer(&self, now_ns: u64) -> CeaInfoResponse {
        let mut answer = *self.current_info;
        answer.goal = self.goal.text();
        answer.goal_active = self.goal.is_active();
        answer.planner_silent_ns = self.planner.silent_ns(now_ns);
        answer
    }

    /// `cea/state`, for a planner on another host (`cea/info` does not cross):
    /// the answer `cea/info` would give, when the goal, the running OAC, the
    /// queue or the pause change, and once a [`CEA_STATE_PERIOD_NS`](services::CEA_STATE_PERIOD_NS) besides.
    fn say_state(&mut self) {
        let now = self.now_ns();
        let answer = self.info_answer(now);
        let due = self.state_said_ns.is_none_or(|said| now.saturating_sub(said) >= services::CEA_STATE_PERIOD_NS);
        if !due && same_state(&answer, &self.state_said) {
            return;
        }
        match self.ports.state.publish(answer) {
            Ok(_) => {
                *self.state_said = answer;
                self.state_said_ns = Some(now);
            }
            Err(e) => error(&self.handoff, "publishing cea/state", &e),
        }
    }

    fn clean_up_dead_peers(&mut self) {
        if self.last_cleanup.elapsed() >= CLEANUP_EVERY {
            let report = self.ports.transport.cleanup_dead_nodes();
            if report.cleaned > 0 {
                tracing::info!("removed the resources of {} dead node(s)", report.cleaned);
            }
            self.last_cleanup = Instant::now();
        }
    }
}

/// Whether two answers say the same about the goal and the OACs (a planner
/// taking the goal up needs nothing else; the tick and statistics always move).
fn same_state(a: &CeaInfoResponse, b: &CeaInfoResponse) -> bool {
    a.goal == b.goal
        && a.goal_active == b.goal_active
        && a.paused == b.paused
        && a.current.instance_id == b.current.instance_id
        && a.queue().iter().map(|o| o.instance_id).eq(b.queue().iter().map(|o| o.instance_id))
}

/// Counts and logs a failed port operation (the thread goes on).
fn error(handoff: &Handoff, what: &str, e: &dyn std::fmt::Display) {
    handoff.counters.io_errors.fetch_add(1, Ordering::Relaxed);
    tracing::warn!("executive I/O: {what}: {e}");
}

fn hand_command(handoff: &Handoff, command: CeaCommand) {
    if handoff.commands.push(command).is_err() {
        handoff.counters.commands_dropped.fetch_add(1, Ordering::Relaxed);
    }
}
