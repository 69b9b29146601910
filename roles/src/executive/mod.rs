//! The `spoac executive` role: the CEA's 30 Hz loop thread and its I/O thread.
//!
//! [`ExecutiveRole::open`] gets the scenario (from `spoac ltm`, or a library
//! directory), builds the executive, writes the told facts into its STM and
//! starts the I/O thread, which owns every iceoryx2 port (module `io`). The role is
//! ready once that thread's ports are open. [`ExecutiveRole::serve`] then runs
//! the loop on the calling thread ([`spoac_executive::runner`]: SCHED_FIFO with
//! locked memory when the system allows, absolute deadlines, no IPC and no
//! allocation); the two threads meet only in the [`Handoff`].

mod io;

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

use spoac_ipc_schema::docs::ScenarioDefinition;
use spoac_ipc_schema::ltm_client::{LtmQueryError, get_scenario};
use spoac_ipc_schema::{ClockKind, ClockMismatch, Transport, TransportError};
use spoac_memory::{Library, LibraryError, Report, StmError};
use spoac_perception::PerceptionChain;

use spoac_executive::Cea;
use spoac_executive::assume::Assumption;
use spoac_executive::handoff::{Handoff, HandoffConfigSource};
use spoac_executive::rt::monotonic_ns;
use spoac_executive::runner::{BuildError, LoopOptions, LoopThread};

pub use io::{HELD_COMMANDS, IO_POLL, LTM_RETRY, MAX_WARM_UPS, PREFETCH_POLL, PREFETCH_WAIT, WARM_UP_REQUEST_ID};
pub use spoac_executive::runner::{
    DEFAULT_PERIOD_NS, LOOP_PRIORITY, RunSummary, STATS_EVERY_TICKS, build_cea, summary_line,
};

use crate::role::Role;

/// How to run the executive.
#[derive(Debug, Clone)]
pub struct ExecutiveOptions {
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
    /// Wall clock (absolute deadlines) or the group's virtual time (a tick per
    /// clock sample, in lockstep with the sim and the planner).
    pub clock: ClockKind,
    /// Test only: the loop allocates once at this tick (see
    /// [`LoopOptions::allocate_at_tick`]).
    pub allocate_at_tick: Option<u64>,
    /// Write the snapshot into a pool box that the I/O thread copies into
    /// shared memory, instead of straight into a loaned sample: the copying
    /// baseline of `spoac bench loop --snapshot-paths`.
    pub snapshot_copy: bool,
}

impl Default for ExecutiveOptions {
    fn default() -> Self {
        ExecutiveOptions {
            scenario: "make-drink".to_owned(),
            library: None,
            period_ns: DEFAULT_PERIOD_NS,
            realtime: true,
            max_ticks: None,
            ltm_timeout: Duration::from_secs(10),
            prefetch_config: true,
            assumptions: Vec::new(),
            clock: ClockKind::Wall,
            allocate_at_tick: None,
            snapshot_copy: false,
        }
    }
}

/// The executive could not start.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ExecutiveError {
    /// The library directory could not be read.
    #[error("scenario {scenario:?}: cannot load the library {}", dir.display())]
    Library {
        /// Scenario name.
        scenario: String,
        /// The directory.
        dir: PathBuf,
        /// What went wrong.
        #[source]
        source: LibraryError,
    },
    /// The library directory has problems.
    #[error("scenario {scenario:?}: library {} has problems:\n{report}", report.dir.display())]
    LibraryProblems {
        /// Scenario name.
        scenario: String,
        /// Every problem found.
        report: Box<Report>,
    },
    /// The library directory has no such scenario.
    #[error("scenario {scenario:?}: not in the library {}", dir.display())]
    NotInLibrary {
        /// Scenario name.
        scenario: String,
        /// The directory.
        dir: PathBuf,
    },
    /// Long-term memory did not give the scenario.
    #[error("scenario {scenario:?}: asking long-term memory failed")]
    Ltm {
        /// Scenario name.
        scenario: String,
        /// What went wrong.
        #[source]
        source: LtmQueryError,
    },
    /// The scenario names something the executive does not have.
    #[error(transparent)]
    Build(#[from] BuildError),
    /// A fact told at start-up does not fit the STM.
    #[error("scenario {scenario:?}: assumption {told:?}")]
    Assumption {
        /// Scenario name.
        scenario: String,
        /// The fact.
        told: Box<Assumption>,
        /// Why STM refused it.
        #[source]
        source: StmError,
    },
    /// The I/O thread could not be started.
    #[error("cannot start the I/O thread")]
    SpawnIo(#[source] std::io::Error),
    /// The I/O thread could not open its ports.
    #[error("I/O thread")]
    IoPorts(#[source] TransportError),
    /// The I/O thread ended before it said whether its ports are open.
    #[error("the I/O thread ended before it was ready")]
    IoEnded,
    /// The I/O thread panicked.
    #[error("the I/O thread panicked")]
    IoPanicked,
    /// The group runs on another clock.
    #[error(transparent)]
    Clock(#[from] ClockMismatch),
}

/// Gets the scenario from `spoac ltm` on `transport` (retrying until the timeout)
/// or from the library directory `options` name.
pub fn load_scenario(options: &ExecutiveOptions, transport: &Transport) -> Result<ScenarioDefinition, ExecutiveError> {
    let scenario = || options.scenario.clone();
    if let Some(dir) = &options.library {
        let library = Library::load(dir)
            .map_err(|source| ExecutiveError::Library { scenario: scenario(), dir: dir.clone(), source })?
            .into_clean()
            .map_err(|report| ExecutiveError::LibraryProblems { scenario: scenario(), report: Box::new(report) })?;
        return library
            .scenario(&options.scenario)
            .cloned()
            .ok_or_else(|| ExecutiveError::NotInLibrary { scenario: scenario(), dir: dir.clone() });
    }
    get_scenario(transport, &options.scenario, options.ltm_timeout)
        .map_err(|source| ExecutiveError::Ltm { scenario: scenario(), source })
}

/// The `spoac executive` process: the executive built and its I/O thread running.
pub struct ExecutiveRole {
    cea: Cea<PerceptionChain, HandoffConfigSource>,
    handoff: Arc<Handoff>,
    io: JoinHandle<()>,
    loop_options: LoopOptions,
    group: String,
    scenario: String,
}

impl core::fmt::Debug for ExecutiveRole {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("ExecutiveRole")
            .field("group", &self.group)
            .field("scenario", &self.scenario)
            .field("loop", &self.loop_options)
            .finish_non_exhaustive()
    }
}

impl Role for ExecutiveRole {
    const NAME: &'static str = "executive";
    const TRANSPORT: spoac_ipc_schema::Role = spoac_ipc_schema::Role::Executive;
    type Options = ExecutiveOptions;
    type Summary = RunSummary;
    type Error = ExecutiveError;

    fn open(options: ExecutiveOptions, transport: &Transport) -> Result<ExecutiveRole, ExecutiveError> {
        crate::clock::check_group_clock(transport, "executive", options.clock)?;
        let scenario = load_scenario(&options, transport)?;
        let handoff = Arc::new(if options.snapshot_copy { Handoff::new() } else { Handoff::in_place() });
        // Virtual time counts from the sim's start; the first tick brings it.
        let now = match options.clock {
            ClockKind::Wall => monotonic_ns(),
            ClockKind::Virtual => 0,
        };
        let mut cea = build_cea(&scenario, HandoffConfigSource::new(Arc::clone(&handoff)), now)?;
        for told in &options.assumptions {
            told.tell(cea.stm_mut(), now).map_err(|source| ExecutiveError::Assumption {
                scenario: scenario.name.clone(),
                told: Box::new(*told),
                source,
            })?;
            tracing::info!(object = %told.object, key = %told.key, value = ?told.value, "told at start-up");
        }
        let io = io::IoThread::spawn(
            transport.group(),
            Arc::clone(&handoff),
            options.prefetch_config,
            options.clock,
            !options.snapshot_copy,
        )?;
        Ok(ExecutiveRole {
            cea,
            handoff,
            io,
            loop_options: LoopOptions {
                period_ns: options.period_ns,
                realtime: options.realtime,
                max_ticks: options.max_ticks,
                clock: options.clock,
                allocate_at_tick: options.allocate_at_tick,
            },
            group: transport.group().to_owned(),
            scenario: scenario.name,
        })
    }

    fn ready_detail(&self) -> String {
        format!("group {}, scenario {}", self.group, self.scenario)
    }

    /// Runs the loop on the calling thread until `stop` (or the tick limit), then
    /// stops the I/O thread and reports.
    fn serve(mut self, stop: &AtomicBool) -> Result<RunSummary, ExecutiveError> {
        let thread = LoopThread::prepare(&self.loop_options);
        tracing::info!("{}", thread.realtime());
        let report = thread.run(&mut self.cea, &self.handoff, self.io.thread(), &self.loop_options, stop);
        let loop_cpu_ns = spoac_executive::rt::thread_cpu_ns();
        self.handoff.stop.store(true, Ordering::Relaxed);
        self.io.thread().unpark();
        self.io.join().map_err(|_| ExecutiveError::IoPanicked)?;
        Ok(RunSummary::collect(&report, &self.handoff, loop_cpu_ns))
    }
}
