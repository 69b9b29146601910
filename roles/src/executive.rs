//! The `spoac executive` process: the CEA's 30 Hz loop thread and its I/O thread.
//!
//! The loop thread runs [`Cea::tick`] from absolute deadlines (no drift), under
//! SCHED_FIFO with locked memory when the system allows (and says so when it does
//! not). It never calls iceoryx2: commands and sensor frames come in, events,
//! snapshots, motor commands, plan commands and configuration requests go out
//! through the [`Handoff`]. The I/O thread owns every iceoryx2 port, wakes when
//! the loop unparks it after a tick (or every [`IO_POLL`]), and answers `cea/info`.

use std::collections::VecDeque;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use spoac_ipc_schema::alloc_audit;
use spoac_ipc_schema::docs::ScenarioDefinition;
use spoac_ipc_schema::iceoryx2::pending_response::PendingResponse;
use spoac_ipc_schema::iceoryx2::service::ipc::Service as Ipc;
use spoac_ipc_schema::ltm_client::get_scenario;
use spoac_ipc_schema::services;
use spoac_ipc_schema::{
    ActionConfigRequest, ActionConfigResponse, CeaCommand, CeaCommandKind, CeaInfoResponse, InPlace, LoopStats,
    MotorCommand, OacInstance, PlannerEvent, PlannerEventKind, Role, SensorFrame, StmSnapshot, Text, Transport,
    TransportError, respond_in_place,
};
use spoac_memory::{Library, Stm, decay_table};
use spoac_perception::PerceptionChain;

use spoac_executive::assume::Assumption;
use spoac_executive::controllers::{Controller, WantedObjects, goal_constants};
use spoac_executive::fill_request_from_snapshot;
use spoac_executive::handoff::{
    COMMAND_QUEUE, CONFIG_POOL, Handoff, HandoffConfigSource, Prefetched, as_uninit, copy_config_request, copy_snapshot,
};
use spoac_executive::rt::{monotonic_ns, sleep_until_ns, try_realtime};
use spoac_executive::stats::{LoopStatsRecorder, describe};
use spoac_executive::{Cea, TickInput};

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
/// Nominal loop period (30 Hz).
pub const DEFAULT_PERIOD_NS: u64 = 33_333_333;
/// SCHED_FIFO priority asked for the loop thread.
pub const LOOP_PRIORITY: i32 = 80;
/// Ticks between two published statistics (one second).
pub const STATS_EVERY_TICKS: u64 = 30;

/// How to run the executive.
#[derive(Debug, Clone)]
pub struct ExecutiveOptions {
    /// Process group.
    pub group: String,
    /// Scenario to run (from long-term memory).
    pub scenario: String,
    /// Read the scenario from this library directory instead of asking `spoac ltm`.
    pub library: Option<PathBuf>,
    /// Loop period (ns).
    pub period_ns: u64,
    /// Ask for SCHED_FIFO and locked memory.
    pub realtime: bool,
    /// Stop after this many ticks (benchmarks); `None` = until signalled.
    pub max_ticks: Option<u64>,
    /// How long to wait for `spoac ltm` to answer getScenario at start.
    pub ltm_timeout: Duration,
    /// Let the I/O thread fetch a commanded OAC's configuration before handing the
    /// command to the loop, so the OAC starts on the tick the command arrives
    /// (off: the loop asks long-term memory itself and starts the OAC a tick later).
    pub prefetch_config: bool,
    /// Facts told at start-up, written into STM after the handlers' start (see [`spoac_executive::assume`]).
    pub assumptions: Vec<Assumption>,
}

/// The executive could not start.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ExecutiveError {
    /// iceoryx2 refused a node or port.
    #[error(transparent)]
    Transport(#[from] TransportError),
    /// The scenario could not be obtained.
    #[error("scenario {scenario:?}: {message}")]
    Scenario {
        /// Scenario name.
        scenario: String,
        /// What went wrong.
        message: String,
    },
    /// The scenario names something the executive does not have.
    #[error("scenario {scenario:?}: {message}")]
    Setup {
        /// Scenario name.
        scenario: String,
        /// What is wrong.
        message: String,
    },
    /// The I/O thread failed.
    #[error("I/O thread: {0}")]
    Io(String),
}

/// Gets the scenario from `spoac ltm` (retrying until the timeout) or a library directory.
pub fn load_scenario(options: &ExecutiveOptions) -> Result<ScenarioDefinition, ExecutiveError> {
    let scenario_error = |message: String| ExecutiveError::Scenario { scenario: options.scenario.clone(), message };
    if let Some(dir) = &options.library {
        let library = Library::load(dir)
            .map_err(|e| scenario_error(e.to_string()))?
            .into_clean()
            .map_err(|report| scenario_error(format!("library {} has problems:\n{report}", dir.display())))?;
        return library.scenario(&options.scenario).cloned().ok_or_else(|| scenario_error("not in the library".into()));
    }
    let transport = Transport::open(&options.group, Role::Executive)?;
    get_scenario(&transport, &options.scenario, options.ltm_timeout).map_err(|e| scenario_error(e.to_string()))
}

/// Builds the executive for `scenario` with its STM, handlers and controllers.
pub fn build_cea<C: spoac_executive::ConfigSource>(
    scenario: &ScenarioDefinition,
    config: C,
    now_ns: u64,
) -> Result<Cea<PerceptionChain, C>, ExecutiveError> {
    let setup_error = |message: String| ExecutiveError::Setup { scenario: scenario.name.clone(), message };
    let stm = Stm::new(decay_table(scenario).map_err(|e| setup_error(e.to_string()))?);
    let chain = PerceptionChain::from_names(&scenario.perception_handlers).map_err(|e| setup_error(e.to_string()))?;
    let controllers = scenario
        .activity_controllers
        .iter()
        .map(|name| Controller::by_name(name).map_err(|e| setup_error(e.to_string())))
        .collect::<Result<Vec<_>, _>>()?;
    Cea::new(stm, chain, config, controllers, now_ns).map_err(|e| setup_error(e.to_string()))
}

/// What a finished run reports.
#[derive(Debug, Clone)]
pub struct RunSummary {
    /// Final loop statistics.
    pub stats: LoopStats,
    /// The real-time setup, in words.
    pub realtime: String,
    /// Whether the counting allocator is installed (otherwise the allocation
    /// count proves nothing).
    pub allocation_audit: bool,
    /// What the loop and I/O thread refused, dropped or fetched ahead.
    pub counters: serde_json::Value,
}

impl RunSummary {
    /// The statistics and counters as one JSON object (`spoac executive --json`).
    pub fn to_json(&self) -> String {
        let mut value: serde_json::Value =
            serde_json::from_str(&spoac_executive::stats::to_json(&self.stats, &self.realtime, self.allocation_audit))
                .unwrap_or_default();
        value["counters"] = self.counters.clone();
        value.to_string()
    }
}

/// Runs the executive until SIGINT/SIGTERM (or `max_ticks`).
pub fn run(options: ExecutiveOptions) -> Result<RunSummary, ExecutiveError> {
    spoac_ipc_schema::shutdown::install()
        .map_err(|e| ExecutiveError::Io(format!("cannot install the stop signals: {e}")))?;
    let scenario = load_scenario(&options)?;
    let handoff = Arc::new(Handoff::new());
    let mut cea = build_cea(&scenario, HandoffConfigSource::new(Arc::clone(&handoff)), monotonic_ns())?;
    let now = monotonic_ns();
    for told in &options.assumptions {
        cea.stm_mut().set(told.object.as_str(), told.key.as_str(), told.value, now).map_err(|e| {
            ExecutiveError::Setup { scenario: scenario.name.clone(), message: format!("assumption {told:?}: {e}") }
        })?;
        tracing::info!(object = %told.object, key = %told.key, value = ?told.value, "told at start-up");
    }
    tracing::info!(scenario = %scenario.name, group = %options.group, "executive ready");

    let (ready_tx, ready_rx) = std::sync::mpsc::channel();
    let io = {
        let handoff = Arc::clone(&handoff);
        let group = options.group.clone();
        let prefetch = options.prefetch_config;
        std::thread::Builder::new()
            .name("executive-io".into())
            .spawn(move || io_thread(&group, &handoff, prefetch, ready_tx))
            .map_err(|e| ExecutiveError::Io(e.to_string()))?
    };
    match ready_rx.recv() {
        Ok(Ok(())) => {}
        Ok(Err(message)) => return Err(ExecutiveError::Io(message)),
        Err(_) => return Err(ExecutiveError::Io("the I/O thread ended before it was ready".into())),
    }
    let realtime = if options.realtime { Some(try_realtime(LOOP_PRIORITY)) } else { None };
    let realtime_text = realtime.map_or("real-time scheduling not requested".to_owned(), |r| r.describe());
    tracing::info!("{realtime_text}");
    let mut recorder = LoopStatsRecorder::new(options.period_ns);
    recorder.extra.realtime_scheduling = realtime.is_some_and(|r| r.fifo.is_ok());
    recorder.extra.memory_locked = realtime.is_some_and(|r| r.memory_locked.is_ok());

    run_loop(&mut cea, &handoff, &io, &options, &mut recorder);
    let loop_counters = cea.counters();

    handoff.stop.store(true, Ordering::Relaxed);
    io.thread().unpark();
    let io_result = io.join().map_err(|_| ExecutiveError::Io("the I/O thread panicked".into()))?;
    let stats = recorder.snapshot();
    io_result.map_err(ExecutiveError::Io)?;
    let io = &handoff.counters;
    let counters = serde_json::json!({
        "prefetch_hits": io.prefetch_hits.load(Ordering::Relaxed),
        "prefetch_misses": io.prefetch_misses.load(Ordering::Relaxed),
        "commands_dropped": io.commands_dropped.load(Ordering::Relaxed),
        "events_dropped": io.events_dropped.load(Ordering::Relaxed) + loop_counters.events_dropped,
        "snapshots_skipped": io.snapshots_skipped.load(Ordering::Relaxed),
        "plan_commands_dropped": io.plan_commands_dropped.load(Ordering::Relaxed),
        "io_errors": io.io_errors.load(Ordering::Relaxed),
        "queue_overflows": loop_counters.queue_overflows,
        "instruction_overflows": loop_counters.instruction_overflows,
        "stale_configs": loop_counters.stale_configs,
        "config_backpressure": loop_counters.config_backpressure,
        "ltm_waits": loop_counters.ltm_waits,
    });
    Ok(RunSummary { stats, realtime: realtime_text, allocation_audit: alloc_audit::is_installed(), counters })
}

fn run_loop(
    cea: &mut Cea<PerceptionChain, HandoffConfigSource>,
    handoff: &Handoff,
    io: &JoinHandle<Result<(), String>>,
    options: &ExecutiveOptions,
    recorder: &mut LoopStatsRecorder,
) {
    let period = options.period_ns;
    let mut commands = [CeaCommand::simple(0, spoac_ipc_schema::CeaCommandKind::TaskComplete); COMMAND_QUEUE];
    let mut frame = SensorFrame::EMPTY;
    let mut snapshot_sequence = 0u64;
    let mut latest_stats = recorder.snapshot();
    let mut deadline = monotonic_ns() + period;
    loop {
        sleep_until_ns(deadline);
        let woke = monotonic_ns();
        if spoac_ipc_schema::shutdown::requested() || handoff.stopping() {
            break;
        }
        let allocations_before = alloc_audit::thread_allocations();
        let lateness = woke.saturating_sub(deadline);

        // Inputs.
        let mut count = 0;
        while count < COMMAND_QUEUE {
            let Some(command) = handoff.commands.pop() else { break };
            commands[count] = command;
            count += 1;
        }
        let mut fresh = false;
        while let Some(newest) = handoff.sensors.pop() {
            frame = newest;
            fresh = true;
        }
        if let Some(wanted) = handoff.wanted.pop() {
            cea.set_wanted(wanted);
        }
        cea.tick(TickInput { commands: &commands[..count], sensors: fresh.then_some(&frame), now_ns: woke });

        // Outputs.
        for event in cea.events() {
            handoff.push_event(*event);
        }
        for command in cea.plan_commands() {
            if handoff.plan_commands.push(*command).is_err() {
                handoff.counters.plan_commands_dropped.fetch_add(1, Ordering::Relaxed);
            }
        }
        let _ = handoff.motor.force_push(*cea.motor());
        snapshot_sequence += 1;
        handoff.publish_snapshot(cea.stm(), snapshot_sequence, cea.ticks(), woke);
        if cea.ticks().is_multiple_of(STATS_EVERY_TICKS) {
            recorder.extra.queue_overflows = cea.counters().queue_overflows;
            latest_stats = recorder.snapshot();
            let _ = handoff.stats.force_push(latest_stats);
        }
        if let Some(mut info) = handoff.info_free.pop() {
            cea.write_info(&mut info);
            info.stats = latest_stats;
            if let Err(info) = handoff.info_full.push(info) {
                let _ = handoff.info_free.push(info);
            }
        }
        io.thread().unpark();

        let done = monotonic_ns();
        let allocations = alloc_audit::thread_allocations() - allocations_before;
        // Next deadline: the next multiple of the period after now; skipped ones are missed.
        deadline += period;
        let mut missed = 0;
        while deadline <= done {
            deadline += period;
            missed += 1;
        }
        recorder.record(done - woke, lateness, missed, allocations);
        if options.max_ticks.is_some_and(|max| cea.ticks() >= max) {
            break;
        }
    }
}

/// A command the I/O thread holds back until the configuration it fetches ahead
/// has arrived (commands behind it wait too, so their order is kept).
struct HeldCommand {
    command: CeaCommand,
    prefetch: Option<(PendingResponse<Ipc, ActionConfigRequest, (), ActionConfigResponse, ()>, Instant)>,
}

/// How long the I/O thread holds a command for its configuration before it gives
/// up and lets the loop ask long-term memory itself.
pub const PREFETCH_WAIT: Duration = Duration::from_millis(5);
/// Commands held at most while configurations are fetched ahead.
pub const HELD_COMMANDS: usize = 16;

fn io_thread(
    group: &str,
    handoff: &Handoff,
    prefetch: bool,
    ready: std::sync::mpsc::Sender<Result<(), String>>,
) -> Result<(), String> {
    let setup = || -> Result<_, TransportError> {
        let transport = Transport::open(group, Role::Executive)?;
        let snapshot = transport.publisher(&services::CEA_SNAPSHOT)?;
        let events = transport.publisher(&services::CEA_EVENTS)?;
        let stats = transport.publisher(&services::CEA_STATS)?;
        let motor = transport.publisher(&services::ROBOT_COMMANDS)?;
        let plan = transport.publisher(&services::PLAN_COMMANDS)?;
        let commands = transport.subscriber(&services::CEA_COMMANDS)?;
        let sensors = transport.subscriber(&services::ROBOT_SENSORS)?;
        let info = transport.server(&services::CEA_INFO)?;
        let config = transport.client(&services::LTM_ACTION_CONFIG)?;
        let planner_events = transport.subscriber(&services::PLAN_EVENTS)?;
        Ok((transport, snapshot, events, stats, motor, plan, commands, sensors, info, config, planner_events))
    };
    let (transport, snapshot, events, stats, motor, plan, commands, sensors, info, config, planner_events) =
        match setup() {
            Ok(ports) => {
                let _ = ready.send(Ok(()));
                ports
            }
            Err(e) => {
                let message = e.to_string();
                let _ = ready.send(Err(message.clone()));
                return Err(message);
            }
        };
    let error = |what: &str, e: &dyn std::fmt::Display| {
        handoff.counters.io_errors.fetch_add(1, Ordering::Relaxed);
        tracing::warn!("executive I/O: {what}: {e}");
    };
    let mut current_info = Box::new(CeaInfoResponse::EMPTY);
    // The planner's goal as it announced it, for a planner that restarts.
    let mut goal = GoalRecord::default();
    let mut pending = Vec::with_capacity(CONFIG_POOL);
    let mut held: VecDeque<HeldCommand> = VecDeque::with_capacity(HELD_COMMANDS);
    let mut unsent: VecDeque<(Box<ActionConfigRequest>, Instant)> = VecDeque::with_capacity(CONFIG_POOL);
    let mut latest_snapshot = StmSnapshot::new_boxed();
    let mut prefetch_request = ActionConfigRequest::new_boxed(0, OacInstance::NONE);
    let mut last_cleanup = Instant::now();
    // The first request to a long-term memory process takes milliseconds (its
    // side of the connection is set up then): one warm-up request, repeated each
    // second until answered, so that the first commanded OAC's configuration
    // arrives within PREFETCH_WAIT.
    let mut warm_up: Option<(PendingResponse<Ipc, ActionConfigRequest, (), ActionConfigResponse, ()>, Instant)> = None;
    let mut warmed_up = !prefetch;
    let mut warm_ups = 0;
    let warm_up_oac = OacInstance::new(0, "look-around", &[]).unwrap_or(OacInstance::NONE);
    loop {
        if !warmed_up {
            match &warm_up {
                Some((request, sent)) if matches!(request.receive(), Ok(Some(_))) => {
                    let took = sent.elapsed();
                    tracing::debug!(after = ?took, "long-term memory answered a warm-up request");
                    warm_ups += 1;
                    // Until an answer comes as fast as a fetch ahead needs it.
                    warmed_up = took < PREFETCH_WAIT / 2 || warm_ups >= MAX_WARM_UPS;
                    warm_up = None;
                }
                Some((_, sent)) if sent.elapsed() < Duration::from_secs(1) => {}
                _ => {
                    warm_up = config
                        .request_in_place(|slot| {
                            ActionConfigRequest::init(slot, WARM_UP_REQUEST_ID, warm_up_oac);
                            // SAFETY: `init` writes the whole request.
                            unsafe { InPlace::written() }
                        })
                        .ok()
                        .map(|request| (request, Instant::now()));
                }
            }
        }
        // While configurations are being fetched ahead, look again soon.
        std::thread::park_timeout(if held.is_empty() { IO_POLL } else { PREFETCH_POLL });
        let stopping = handoff.stopping();
        // Loop → world.
        while let Some(event) = handoff.events.pop() {
            if let Err(e) = events.publish(event) {
                error("publishing an event", &e);
            }
        }
        while let Some(command) = handoff.plan_commands.pop() {
            if let Err(e) = plan.publish(command) {
                error("publishing a plan command", &e);
            }
        }
        let mut newest_motor: Option<MotorCommand> = None;
        while let Some(command) = handoff.motor.pop() {
            newest_motor = Some(command);
        }
        if let Some(command) = newest_motor
            && let Err(e) = motor.publish(command)
        {
            error("publishing a motor command", &e);
        }
        while let Some(buffer) = handoff.snapshots_full.pop() {
            let result = snapshot.publish_in_place(|slot| {
                copy_snapshot(&buffer, slot);
                // SAFETY: `copy_snapshot` starts with `StmSnapshot::init`.
                unsafe { InPlace::written() }
            });
            if let Err(e) = result {
                error("publishing a snapshot", &e);
            }
            if prefetch {
                copy_snapshot(&buffer, as_uninit(&mut latest_snapshot));
            }
            let _ = handoff.snapshots_free.push(buffer);
        }
        while let Some(latest) = handoff.stats.pop() {
            if let Err(e) = stats.publish(latest) {
                error("publishing statistics", &e);
            }
        }
        while let Some(newer) = handoff.info_full.pop() {
            let older = std::mem::replace(&mut current_info, newer);
            let _ = handoff.info_free.push(older);
        }
        // Configuration requests to long-term memory, and their answers. A request
        // that reached no long-term memory process is kept and sent again every
        // LTM_RETRY until one is there (the loop's OAC waits meanwhile).
        while let Some(buffer) = handoff.config_full.pop() {
            if unsent.len() == CONFIG_POOL - 1
                && let Some((oldest, _)) = unsent.pop_front()
            {
                let _ = handoff.config_free.push(oldest);
            }
            unsent.push_back((buffer, Instant::now().checked_sub(LTM_RETRY).unwrap_or_else(Instant::now)));
        }
        let mut index = 0;
        while index < unsent.len() {
            if unsent[index].1.elapsed() < LTM_RETRY {
                index += 1;
                continue;
            }
            let sent = config.request_in_place(|slot| {
                copy_config_request(&unsent[index].0, slot);
                // SAFETY: `copy_config_request` starts with `ActionConfigRequest::init`.
                unsafe { InPlace::written() }
            });
            match sent {
                Ok(request) if request.number_of_server_connections() > 0 => {
                    handoff.ltm_absent.store(false, Ordering::Relaxed);
                    pending.push(request);
                    if let Some((buffer, _)) = unsent.remove(index) {
                        let _ = handoff.config_free.push(buffer);
                    }
                }
                Ok(_) => {
                    handoff.ltm_absent.store(true, Ordering::Relaxed);
                    unsent[index].1 = Instant::now();
                    index += 1;
                }
                Err(e) => {
                    error("sending a configuration request", &e);
                    unsent[index].1 = Instant::now();
                    index += 1;
                }
            }
        }
        pending.retain(|request| match request.receive() {
            Ok(Some(response)) => {
                let _ = handoff.config_responses.push(*response);
                false
            }
            Ok(None) => request.is_connected(),
            Err(e) => {
                error("receiving a configuration", &e);
                false
            }
        });
        // World → loop. A start or inject command waits here until its
        // configuration, fetched from long-term memory now, has arrived.
        loop {
            match commands.receive() {
                Ok(Some(command)) => {
                    let command = *command;
                    if command.kind == CeaCommandKind::Reset {
                        goal.active = false;
                    }
                    let starts = matches!(command.kind, CeaCommandKind::StartAction | CeaCommandKind::InjectAction);
                    let fetch = if prefetch && starts && held.len() < HELD_COMMANDS && command.action.instance_id != 0 {
                        let request = ActionConfigRequest::init(
                            as_uninit(&mut prefetch_request),
                            command.action.instance_id,
                            command.action,
                        );
                        fill_request_from_snapshot(request, &command.action, &latest_snapshot);
                        match config.request_in_place(|slot| {
                            copy_config_request(&prefetch_request, slot);
                            // SAFETY: `copy_config_request` starts with `ActionConfigRequest::init`.
                            unsafe { InPlace::written() }
                        }) {
                            Ok(pending) => Some((pending, Instant::now())),
                            Err(e) => {
                                error("fetching a configuration ahead", &e);
                                None
                            }
                        }
                    } else {
                        None
                    };
                    if fetch.is_none() && held.is_empty() {
                        hand_command(handoff, command);
                    } else {
                        held.push_back(HeldCommand { command, prefetch: fetch });
                    }
                }
                Ok(None) => break,
                Err(e) => {
                    error("receiving a command", &e);
                    break;
                }
            }
        }
        while let Some(front) = held.front_mut() {
            if let Some((request, sent)) = &front.prefetch {
                match request.receive() {
                    Ok(Some(response)) => {
                        let prefetched = Prefetched {
                            instance_id: front.command.action.instance_id,
                            received_ns: monotonic_ns(),
                            response: *response,
                        };
                        let _ = handoff.prefetched.push(prefetched);
                        tracing::debug!(oac = %front.command.action, after = ?sent.elapsed(), "configuration fetched ahead");
                    }
                    Ok(None) if sent.elapsed() < PREFETCH_WAIT && request.is_connected() => break,
                    Ok(None) => tracing::debug!(
                        oac = %front.command.action,
                        after = ?sent.elapsed(),
                        connected = request.is_connected(),
                        servers = request.number_of_server_connections(),
                        "no configuration ahead"
                    ),
                    Err(e) => error("receiving a configuration fetched ahead", &e),
                }
            }
            if let Some(done) = held.pop_front() {
                hand_command(handoff, done.command);
            }
        }
        match sensors.latest() {
            Ok(Some(frame)) => {
                let _ = handoff.sensors.force_push(*frame);
            }
            Ok(None) => {}
            Err(e) => error("receiving sensors", &e),
        }
        let _ = commands.clear_wakeups();
        let _ = sensors.clear_wakeups();
        loop {
            match planner_events.receive() {
                Ok(Some(event)) => {
                    if let Some(wanted) = goal.planner_event(&event) {
                        let _ = handoff.wanted.force_push(wanted);
                    }
                }
                Ok(None) => break,
                Err(e) => {
                    error("receiving a planner event", &e);
                    break;
                }
            }
        }
        let _ = planner_events.clear_wakeups();
        // CEAInfo.
        loop {
            match info.receive() {
                Ok(Some(request)) => {
                    let mut answer = *current_info;
                    answer.goal = goal.text;
                    answer.goal_active = goal.active;
                    if let Err(e) = respond_in_place(&request, |slot| {
                        slot.write(answer);
                        // SAFETY: the whole value was written.
                        unsafe { InPlace::written() }
                    }) {
                        error("answering cea/info", &e);
                    }
                }
                Ok(None) => break,
                Err(e) => {
                    error("receiving a cea/info request", &e);
                    break;
                }
            }
        }
        let _ = info.clear_wakeups();
        if last_cleanup.elapsed() >= Duration::from_secs(1) {
            let report = transport.cleanup_dead_nodes();
            if report.cleaned > 0 {
                tracing::info!("removed the resources of {} dead node(s)", report.cleaned);
            }
            last_cleanup = Instant::now();
        }
        if stopping {
            return Ok(());
        }
    }
}

/// The planner's goal, followed on `plan/events` (the executive outlives planners).
#[derive(Debug, Default)]
struct GoalRecord {
    text: Text,
    active: bool,
    /// The planner last said the goal is unreachable.
    unreachable: bool,
}

impl GoalRecord {
    /// Follows one event; returns what the loop's search should look for when that
    /// changes: the goal's constants while the planner says it cannot reach the
    /// goal, nothing once it has a plan again or the goal is gone.
    fn planner_event(&mut self, event: &PlannerEvent) -> Option<WantedObjects> {
        match event.kind {
            PlannerEventKind::GoalSet => {
                self.text = event.text;
                self.active = true;
                self.stop_searching()
            }
            PlannerEventKind::GoalReached | PlannerEventKind::PlanStopped => {
                self.active = false;
                self.stop_searching()
            }
            PlannerEventKind::PlanFound => self.stop_searching(),
            PlannerEventKind::GoalUnreachable if self.active && !self.unreachable => {
                self.unreachable = true;
                Some(goal_constants(self.text.as_str()))
            }
            _ => None,
        }
    }

    /// An empty list for the loop when the search was on, else nothing to send.
    fn stop_searching(&mut self) -> Option<WantedObjects> {
        std::mem::take(&mut self.unreachable).then(WantedObjects::default)
    }
}

fn hand_command(handoff: &Handoff, command: CeaCommand) {
    if handoff.commands.push(command).is_err() {
        handoff.counters.commands_dropped.fetch_add(1, Ordering::Relaxed);
    }
}

/// Prints the statistics line.
pub fn summary_line(summary: &RunSummary) -> String {
    format!("executive: {}", describe(&summary.stats))
}

#[cfg(test)]
mod tests {
    use spoac_ipc_schema::{OacInstance, PlannerEvent, PlannerEventKind, Text};

    use super::GoalRecord;

    fn event(kind: PlannerEventKind, text: &str) -> PlannerEvent {
        PlannerEvent {
            sequence: 0,
            timestamp_ns: 0,
            kind,
            step_index: 0,
            plan_length: 0,
            replans: 0,
            search_ns: 0,
            action: OacInstance::NONE,
            text: Text::new(text).unwrap(),
        }
    }

    fn wanted(record: &mut GoalRecord, kind: PlannerEventKind) -> Option<Vec<String>> {
        record.planner_event(&event(kind, "")).map(|w| w.iter().map(|n| n.as_str().to_owned()).collect())
    }

    #[test]
    fn the_search_is_told_what_an_unreachable_goal_names_and_told_to_stop_once_there_is_a_plan() {
        let mut record = GoalRecord::default();
        assert_eq!(wanted(&mut record, PlannerEventKind::GoalUnreachable), None, "no goal known yet");
        assert!(record.planner_event(&event(PlannerEventKind::GoalSet, "K(objLocation(cup2, Sideboard))")).is_none());
        assert!(record.active);
        let names = wanted(&mut record, PlannerEventKind::GoalUnreachable).expect("the goal's constants");
        assert_eq!(names, ["cup2", "Sideboard"]);
        assert_eq!(wanted(&mut record, PlannerEventKind::GoalUnreachable), None, "told once");
        assert_eq!(wanted(&mut record, PlannerEventKind::PlanFound), Some(vec![]), "a plan: stop searching");
        assert_eq!(wanted(&mut record, PlannerEventKind::StepSent), None);
        assert!(wanted(&mut record, PlannerEventKind::GoalUnreachable).is_some());
        assert_eq!(wanted(&mut record, PlannerEventKind::GoalReached), Some(vec![]));
        assert!(!record.active);
        assert_eq!(wanted(&mut record, PlannerEventKind::GoalUnreachable), None, "the goal is gone");
    }
}
