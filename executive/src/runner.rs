//! The executive's loop thread: [`Cea::tick`] from absolute deadlines, fed and
//! drained through a [`Handoff`], and what a finished run reports.
//!
//! The loop never touches IPC: whoever runs it (the `spoac executive` role, a
//! benchmark) owns an I/O thread on the other side of the handoff and hands the
//! loop that thread's handle, so the loop can wake it after each tick. Nothing in
//! [`run_loop`] allocates after its first tick (the allocation-audit tests count
//! it), blocks or loops without a bound.

use core::sync::atomic::{AtomicBool, Ordering};
use std::thread::Thread;

use spoac_ipc_schema::docs::ScenarioDefinition;
use spoac_ipc_schema::{
    CapacityError, CeaCommand, CeaCommandKind, ClockKind, LoopStats, SensorFrame, alloc_audit, keys,
};
use spoac_memory::{Stm, decay_table};
use spoac_perception::{ChainError, PerceptionChain};

use crate::cea::{Cea, CeaCounters, ConfigSource, TickInput, TooManyControllers};
use crate::controllers::{Controller, UnknownController};
use crate::handoff::{COMMAND_QUEUE, Handoff, HandoffConfigSource};
use crate::rt::{RealtimeSetup, monotonic_ns, sleep_until_ns, try_realtime};
use crate::stats::{LoopStatsRecorder, describe};

/// Nominal loop period: one tick of the shared contract (30 Hz).
pub const DEFAULT_PERIOD_NS: u64 = keys::TICK_NS;
/// SCHED_FIFO priority asked for the loop thread.
pub const LOOP_PRIORITY: i32 = 80;
/// Ticks between two published statistics (one second).
pub const STATS_EVERY_TICKS: u64 = 30;

/// The executive a scenario describes could not be built.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BuildError {
    /// The scenario's decay horizons do not fit the STM's table.
    #[error("scenario {scenario:?}: its decay horizons do not fit")]
    Decay {
        /// Scenario name.
        scenario: String,
        /// The capacity that was exceeded.
        #[source]
        source: CapacityError,
    },
    /// The scenario names a perception handler the executive does not have.
    #[error("scenario {scenario:?}: perception handlers")]
    Perception {
        /// Scenario name.
        scenario: String,
        /// What is wrong with the chain.
        #[source]
        source: ChainError,
    },
    /// The scenario names an activity controller the executive does not have.
    #[error("scenario {scenario:?}: activity controllers")]
    Controller {
        /// Scenario name.
        scenario: String,
        /// The unknown name.
        #[source]
        source: UnknownController,
    },
    /// The scenario enables more controllers than the executive has room for.
    #[error("scenario {scenario:?}: activity controllers")]
    TooManyControllers {
        /// Scenario name.
        scenario: String,
        /// The limit.
        #[source]
        source: TooManyControllers,
    },
}

/// Builds the executive for `scenario` with its STM, handlers and controllers.
pub fn build_cea<C: ConfigSource>(
    scenario: &ScenarioDefinition,
    config: C,
    now_ns: u64,
) -> Result<Cea<PerceptionChain, C>, BuildError> {
    let name = || scenario.name.clone();
    let stm = Stm::new(decay_table(scenario).map_err(|source| BuildError::Decay { scenario: name(), source })?);
    let chain = PerceptionChain::from_names(&scenario.perception_handlers)
        .map_err(|source| BuildError::Perception { scenario: name(), source })?;
    let controllers = scenario
        .activity_controllers
        .iter()
        .map(|controller| {
            Controller::by_name(controller).map_err(|source| BuildError::Controller { scenario: name(), source })
        })
        .collect::<Result<Vec<_>, _>>()?;
    Cea::new(stm, chain, config, controllers, now_ns)
        .map_err(|source| BuildError::TooManyControllers { scenario: name(), source })
}

/// How the loop runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LoopOptions {
    /// Loop period (ns).
    pub period_ns: u64,
    /// Ask for SCHED_FIFO and locked memory.
    pub realtime: bool,
    /// Stop after this many ticks; `None` = until stopped.
    pub max_ticks: Option<u64>,
    /// Wall: a tick per period from absolute deadlines. Virtual: a tick per
    /// [`ClockTick`](spoac_ipc_schema::ClockTick) the I/O thread hands over
    /// (`handoff.clock`), at its virtual time; the tick itself is the same code.
    pub clock: ClockKind,
    /// Test only (the allocation audit's positive control): allocate and free
    /// one small box in the loop at this tick. `None` in every real run.
    pub allocate_at_tick: Option<u64>,
}

impl Default for LoopOptions {
    fn default() -> Self {
        LoopOptions {
            period_ns: DEFAULT_PERIOD_NS,
            realtime: true,
            max_ticks: None,
            clock: ClockKind::Wall,
            allocate_at_tick: None,
        }
    }
}

/// How long the loop thread parks at most while it waits for a virtual tick
/// (it looks at the stop flags in between).
pub const VIRTUAL_TICK_WAIT: core::time::Duration = core::time::Duration::from_millis(20);

/// What the loop thread ran with and measured.
#[derive(Debug, Clone)]
pub struct LoopReport {
    /// The recorder: final loop statistics come from it.
    pub recorder: LoopStatsRecorder,
    /// The real-time setup, in words.
    pub realtime: String,
    /// The executive's own counters at the end.
    pub counters: CeaCounters,
}

/// The calling thread, set up to run the loop.
#[derive(Debug)]
pub struct LoopThread {
    recorder: LoopStatsRecorder,
    realtime: String,
}

impl LoopThread {
    /// Asks for SCHED_FIFO and locked memory for the calling thread (when
    /// `options.realtime`) and prepares the statistics.
    pub fn prepare(options: &LoopOptions) -> LoopThread {
        let realtime: Option<RealtimeSetup> = options.realtime.then(|| try_realtime(LOOP_PRIORITY));
        let text = realtime.map_or("real-time scheduling not requested".to_owned(), |r| r.describe());
        let mut recorder = LoopStatsRecorder::new(options.period_ns);
        recorder.extra.realtime_scheduling = realtime.is_some_and(|r| r.fifo.is_ok());
        recorder.extra.memory_locked = realtime.is_some_and(|r| r.memory_locked.is_ok());
        LoopThread { recorder, realtime: text }
    }

    /// The real-time setup, in words.
    pub fn realtime(&self) -> &str {
        &self.realtime
    }

    /// Runs [`run_loop`] on this thread and reports.
    pub fn run(
        mut self,
        cea: &mut Cea<PerceptionChain, HandoffConfigSource>,
        handoff: &Handoff,
        io: &Thread,
        options: &LoopOptions,
        stop: &AtomicBool,
    ) -> LoopReport {
        run_loop(cea, handoff, io, options, stop, &mut self.recorder);
        LoopReport { recorder: self.recorder, realtime: self.realtime, counters: cea.counters() }
    }
}

/// The loop: one [`Cea::tick`] per period from absolute deadlines (wall clock)
/// or per virtual tick the I/O thread hands over (virtual clock), until `stop`,
/// the handoff's stop flag or `options.max_ticks`. Unparks `io` after each tick.
pub fn run_loop(
    cea: &mut Cea<PerceptionChain, HandoffConfigSource>,
    handoff: &Handoff,
    io: &Thread,
    options: &LoopOptions,
    stop: &AtomicBool,
    recorder: &mut LoopStatsRecorder,
) {
    let period = options.period_ns;
    let mut commands = [CeaCommand::simple(0, CeaCommandKind::TaskComplete); COMMAND_QUEUE];
    let mut frame = SensorFrame::EMPTY;
    let mut snapshot_sequence = 0u64;
    let mut latest_stats = recorder.snapshot();
    let virtual_time = options.clock == ClockKind::Virtual;
    if virtual_time {
        let _ = handoff.loop_thread.set(std::thread::current());
    }
    let mut deadline = monotonic_ns() + period;
    // The heap audit's window is the whole loop body, from one tick's end
    // (after its statistics are recorded) to the next one's.
    let mut allocations_mark = alloc_audit::thread_allocations();
    let mut frees_mark = alloc_audit::thread_frees();
    loop {
        // Wall: sleep until the deadline, `now` is the wall clock. Virtual: wait
        // for the I/O thread's tick (the frame and commands of that tick are in
        // the queues before it), `now` is its virtual time.
        let mut virtual_tick = None;
        if virtual_time {
            while virtual_tick.is_none() && !(stop.load(Ordering::SeqCst) || handoff.stopping()) {
                virtual_tick = handoff.clock.pop();
                if virtual_tick.is_none() {
                    std::thread::park_timeout(VIRTUAL_TICK_WAIT);
                }
            }
        } else {
            sleep_until_ns(deadline);
        }
        let woke = monotonic_ns();
        if stop.load(Ordering::SeqCst) || handoff.stopping() {
            break;
        }
        let (now_ns, lateness) = match virtual_tick {
            Some(tick) => (tick.now_ns, 0),
            None => (woke, woke.saturating_sub(deadline)),
        };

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
        cea.tick(TickInput { commands: &commands[..count], sensors: fresh.then_some(&frame), now_ns });
        if options.allocate_at_tick == Some(cea.ticks()) {
            drop(std::hint::black_box(Box::new(cea.ticks())));
        }

        // Outputs.
        hand_outputs(cea, handoff, &mut snapshot_sequence, now_ns);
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
        if let Some(tick) = virtual_tick {
            let _ = handoff.ticked.force_push(tick.tick);
        }
        io.unpark();

        let done = monotonic_ns();
        // Next deadline: the next multiple of the period after now; skipped ones
        // are missed. Virtual time has no deadline to miss.
        deadline += period;
        let mut missed = 0;
        while !virtual_time && deadline <= done {
            deadline += period;
            missed += 1;
        }
        recorder.record(done - woke, lateness, missed);
        let (allocations, frees) = (alloc_audit::thread_allocations(), alloc_audit::thread_frees());
        recorder.count_heap(allocations - allocations_mark, frees - frees_mark);
        (allocations_mark, frees_mark) = (allocations, frees);
        if options.max_ticks.is_some_and(|max| cea.ticks() >= max) {
            break;
        }
    }
}

/// Hands one tick's events, plan commands, motor command and snapshot to the I/O thread.
fn hand_outputs(
    cea: &Cea<PerceptionChain, HandoffConfigSource>,
    handoff: &Handoff,
    snapshot_sequence: &mut u64,
    now_ns: u64,
) {
    for event in cea.events() {
        handoff.push_event(*event);
    }
    for command in cea.plan_commands() {
        if handoff.plan_commands.push(*command).is_err() {
            handoff.counters.plan_commands_dropped.fetch_add(1, Ordering::Relaxed);
        }
    }
    let _ = handoff.motor.force_push(*cea.motor());
    *snapshot_sequence += 1;
    handoff.publish_snapshot(cea.stm(), *snapshot_sequence, cea.ticks(), now_ns);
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
    /// Heap frees of the loop thread inside ticks.
    pub loop_frees: u64,
    /// What the loop and I/O thread refused, dropped or fetched ahead.
    pub counters: serde_json::Value,
}

impl RunSummary {
    /// The summary of a run whose loop reported `report`, with the I/O side's
    /// counters from `handoff`.
    pub fn collect(report: &LoopReport, handoff: &Handoff, loop_cpu_ns: u64) -> RunSummary {
        let io = &handoff.counters;
        let counts = &report.counters;
        let counters = serde_json::json!({
            "prefetch_hits": io.prefetch_hits.load(Ordering::Relaxed),
            "prefetch_misses": io.prefetch_misses.load(Ordering::Relaxed),
            "commands_dropped": io.commands_dropped.load(Ordering::Relaxed),
            "events_dropped": io.events_dropped.load(Ordering::Relaxed) + counts.events_dropped,
            "snapshots_skipped": io.snapshots_skipped.load(Ordering::Relaxed),
            "snapshots_in_place": io.snapshots_in_place.load(Ordering::Relaxed),
            "snapshots_copied": io.snapshots_copied.load(Ordering::Relaxed),
            "loop_cpu_ns": loop_cpu_ns,
            "io_cpu_ns": io.io_cpu_ns.load(Ordering::Relaxed),
            "plan_commands_dropped": io.plan_commands_dropped.load(Ordering::Relaxed),
            "io_errors": io.io_errors.load(Ordering::Relaxed),
            "queue_overflows": counts.queue_overflows,
            "instruction_overflows": counts.instruction_overflows,
            "stale_configs": counts.stale_configs,
            "config_backpressure": counts.config_backpressure,
            "ltm_waits": counts.ltm_waits,
        });
        RunSummary {
            stats: report.recorder.snapshot(),
            realtime: report.realtime.clone(),
            allocation_audit: alloc_audit::is_installed(),
            loop_frees: report.recorder.loop_frees(),
            counters,
        }
    }

    /// The statistics and counters as one JSON object (`spoac executive --json`).
    pub fn to_json(&self) -> String {
        let mut value: serde_json::Value =
            serde_json::from_str(&crate::stats::to_json(&self.stats, &self.realtime, self.allocation_audit))
                .unwrap_or_default();
        value["loop_frees"] = self.loop_frees.into();
        value["counters"] = self.counters.clone();
        value.to_string()
    }
}

/// The statistics line: `executive: 600 ticks at 30.0 Hz: …`.
impl core::fmt::Display for RunSummary {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "executive: {}", describe(&self.stats))
    }
}

/// The statistics line of `summary` (its [`Display`](core::fmt::Display)).
pub fn summary_line(summary: &RunSummary) -> String {
    summary.to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_period_is_one_tick_of_the_contract() {
        assert_eq!(DEFAULT_PERIOD_NS, 33_333_333);
        assert_eq!(LoopOptions::default().period_ns, DEFAULT_PERIOD_NS);
    }

    #[test]
    fn a_scenario_naming_an_unknown_controller_is_refused_with_its_name() {
        let scenario = ScenarioDefinition {
            name: "juggling".into(),
            activity_controllers: vec!["Juggler".into()],
            perception_handlers: vec![],
            predicates: vec![],
            functions: vec![],
            oacs: vec![],
            goals: vec![],
            update_rules: vec![],
            decay_horizons: vec![],
            background: vec![],
        };
        let config = HandoffConfigSource::new(std::sync::Arc::new(Handoff::new()));
        let error = build_cea(&scenario, config, 0).unwrap_err();
        assert!(matches!(&error, BuildError::Controller { scenario, .. } if scenario == "juggling"), "{error}");
        let chain = format!("{error}: {}", std::error::Error::source(&error).unwrap());
        assert!(chain.contains("Juggler"), "{chain}");
    }
}
