//! The `spoac executive` process: the CEA's 30 Hz loop thread and its I/O thread.
//!
//! The loop thread runs [`Cea::tick`] from absolute deadlines (no drift), under
//! SCHED_FIFO with locked memory when the system allows (and says so when it does
//! not). It never calls iceoryx2: commands and sensor frames come in, events,
//! snapshots, motor commands, plan commands and configuration requests go out
//! through the [`Handoff`]. The I/O thread owns every iceoryx2 port, wakes when
//! the loop unparks it after a tick (or every [`IO_POLL`]), and answers `cea/info`.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use spoac_ipc_schema::alloc_audit;
use spoac_ipc_schema::docs::ScenarioDefinition;
use spoac_ipc_schema::ltm_client::get_scenario;
use spoac_ipc_schema::services;
use spoac_ipc_schema::{
    CeaCommand, CeaInfoResponse, InPlace, LoopStats, MotorCommand, Role, SensorFrame, Transport, TransportError,
    respond_in_place,
};
use spoac_memory::{Library, Stm, decay_table};
use spoac_perception::PerceptionChain;

use crate::cea::{Cea, TickInput};
use crate::controllers::Controller;
use crate::handoff::{COMMAND_QUEUE, CONFIG_POOL, Handoff, HandoffConfigSource, copy_config_request, copy_snapshot};
use crate::rt::{monotonic_ns, sleep_until_ns, try_realtime};
use crate::stats::{LoopStatsRecorder, describe};

/// The I/O thread's longest sleep between looks at its inputs.
pub const IO_POLL: Duration = Duration::from_millis(2);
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
pub fn build_cea<C: crate::cea::ConfigSource>(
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
}

/// Runs the executive until SIGINT/SIGTERM (or `max_ticks`).
pub fn run(options: ExecutiveOptions) -> Result<RunSummary, ExecutiveError> {
    spoac_ipc_schema::shutdown::install();
    let scenario = load_scenario(&options)?;
    let handoff = Arc::new(Handoff::new());
    let mut cea = build_cea(&scenario, HandoffConfigSource::new(Arc::clone(&handoff)), monotonic_ns())?;
    tracing::info!(scenario = %scenario.name, group = %options.group, "executive ready");

    let (ready_tx, ready_rx) = std::sync::mpsc::channel();
    let io = {
        let handoff = Arc::clone(&handoff);
        let group = options.group.clone();
        std::thread::Builder::new()
            .name("executive-io".into())
            .spawn(move || io_thread(&group, &handoff, ready_tx))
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

    handoff.stop.store(true, Ordering::Relaxed);
    io.thread().unpark();
    let io_result = io.join().map_err(|_| ExecutiveError::Io("the I/O thread panicked".into()))?;
    let stats = recorder.snapshot();
    io_result.map_err(ExecutiveError::Io)?;
    Ok(RunSummary { stats, realtime: realtime_text, allocation_audit: alloc_audit::is_installed() })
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

fn io_thread(group: &str, handoff: &Handoff, ready: std::sync::mpsc::Sender<Result<(), String>>) -> Result<(), String> {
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
        Ok((transport, snapshot, events, stats, motor, plan, commands, sensors, info, config))
    };
    let (transport, snapshot, events, stats, motor, plan, commands, sensors, info, config) = match setup() {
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
    let mut pending = Vec::with_capacity(CONFIG_POOL);
    let mut last_cleanup = Instant::now();
    loop {
        std::thread::park_timeout(IO_POLL);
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
        if let Some(command) = newest_motor {
            if let Err(e) = motor.publish(command) {
                error("publishing a motor command", &e);
            }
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
        // Configuration requests to long-term memory, and their answers.
        while let Some(buffer) = handoff.config_full.pop() {
            match config.request_in_place(|slot| {
                copy_config_request(&buffer, slot);
                // SAFETY: `copy_config_request` starts with `ActionConfigRequest::init`.
                unsafe { InPlace::written() }
            }) {
                Ok(request) => pending.push(request),
                Err(e) => error("sending a configuration request", &e),
            }
            let _ = handoff.config_free.push(buffer);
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
        // World → loop.
        loop {
            match commands.receive() {
                Ok(Some(command)) => {
                    if handoff.commands.push(*command).is_err() {
                        handoff.counters.commands_dropped.fetch_add(1, Ordering::Relaxed);
                    }
                }
                Ok(None) => break,
                Err(e) => {
                    error("receiving a command", &e);
                    break;
                }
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
        // CEAInfo.
        loop {
            match info.receive() {
                Ok(Some(request)) => {
                    let answer = *current_info;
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

/// Prints the statistics line.
pub fn summary_line(summary: &RunSummary) -> String {
    format!("executive: {}", describe(&summary.stats))
}
