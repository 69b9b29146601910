//! The soak driver: runs a supervised process group through task after task while
//! the fault plan strikes, and records everything [`super::report`] judges.
//!
//! One thread, one loop (`pump`, every 20 ms): drain `cea/events`,
//! `cea/commands`, `plan/events` and `cea/stats` into the ledger and the records;
//! follow the supervisor's view (restarts, pids); sample `/proc` and `/dev/shm`
//! once a second; move injected faults along (resume a stopped process, notice a
//! killed one is back); inject the next planned fault when it is due and allowed.
//! The task sequence is written as straight-line code on top of `pump`.
//!
//! A task: stop the planner's plan (`resetState`), reset the executive (`reset`:
//! aborts what runs, clears queue and STM), reset the sim's kitchen to the task's
//! variant over `sim/control`, reset the executive again (so that STM holds
//! nothing of the old kitchen), give the goal and start. It ends achieved when the
//! planner reports the goal **and** the sim's ground truth agrees; failed when the
//! truth disagrees, when the goal stays unreachable for [`UNREACHABLE_GRACE`], at
//! the task timeout, or when the simulator is killed (the kitchen is gone with it:
//! the next task starts in the restarted one). A killed planner takes its task up
//! again by itself (it asks the executive for the goal); the driver only re-sends
//! the goal when it has not within [`PLANNER_RESUME_GRACE`].
//!
//! On virtual time (`--clock virtual`, or a launch file on it) the soak keeps its
//! time from the sim's clock (`driver/clock.rs`): timeouts, the fault plan and the report
//! are in virtual time, and a day of tasks runs in a fraction of a day.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use spoac_group::{GroupRole, LaunchSpec, ProcessState, Supervisor, SupervisorOptions};
use spoac_ipc_schema::ClockKind;
use spoac_ipc_schema::docs::ScenarioDefinition;
use spoac_ipc_schema::{
    CeaCommand, CeaEvent, LoopStats, PlanCommand, PlanCommandKind, PlannerEvent, Role, TopicPublisher, TopicSubscriber,
    Transport, services,
};
use spoac_roles::sim::SimControl;
use spoac_sim::{GroundTruth, Variant};

use crate::ledger::Ledger;
use crate::plan::{PlannedFault, Target};
use crate::probe::HostProbe;
use crate::record::{FaultRecord, Records};

mod clock;
mod error;
mod faults;
mod pump;
mod tasks;

pub use clock::CLOCK_STILL_TIMEOUT;
use clock::SoakClock;
pub use error::{SoakError, WorldFaultError};

/// The scenario every soak task comes from.
pub const SCENARIO: &str = "make-drink";
/// The processes the soak drives, by their launch-file names (their roles).
pub const PROCESSES: [GroupRole; 4] = GroupRole::ROBOT;

/// The loop's sleep between looks at its inputs (wall time).
pub const PUMP_INTERVAL: Duration = Duration::from_millis(20);
/// How often processes and shared memory are sampled (wall time: they are the host's).
pub const SAMPLE_INTERVAL: Duration = Duration::from_secs(1);
/// The longest wall time a pause in the soak's time (`Driver::pump_for`) may
/// take on virtual time, where a stopped participant holds the clock.
pub const PAUSE_WALL_BOUND: Duration = Duration::from_secs(60);
/// A goal unreachable for this long (no plan found since) fails the task.
pub const UNREACHABLE_GRACE: Duration = Duration::from_secs(120);
/// A restarted planner that has not taken up the goal by itself after this long gets it again.
pub const PLANNER_RESUME_GRACE: Duration = Duration::from_secs(30);
/// How long (wall) a killed process may take to be running again before the kill counts as not recovered.
pub const RECOVERY_TIMEOUT: Duration = Duration::from_secs(90);
/// Margin after a stop or stall in which missed deadlines are still excused.
pub const STALL_GRACE: Duration = Duration::from_secs(2);
/// How long (wall) one reset step may take (resent every [`RESEND_INTERVAL`]).
pub const RESET_TIMEOUT: Duration = Duration::from_secs(60);
/// Resend interval (wall) of unacknowledged commands.
pub const RESEND_INTERVAL: Duration = Duration::from_secs(3);
/// After the planner reports the goal, the world settles this long before the truth is read.
pub const SETTLE: Duration = Duration::from_millis(600);
/// Longest run a soak accepts.
pub const MAX_DURATION: Duration = Duration::from_secs(48 * 3600);

/// What the driver is asked to do.
#[derive(Debug, Clone)]
pub struct SoakOptions {
    /// Process group.
    pub group: String,
    /// Run length; the task running at the end is finished.
    pub duration: Duration,
    /// Seed of variants and faults.
    pub seed: u64,
    /// The faults, laid out.
    pub faults: Vec<PlannedFault>,
    /// Per-task timeout (`None`: 300 s for one cup, 420 s for two).
    pub task_timeout: Option<Duration>,
    /// Detection noise σ (m) of the sim between faults.
    pub noise_m: f32,
    /// Launch file (`None`: the shipped default).
    pub launch: Option<PathBuf>,
    /// Print a line per task, fault and window.
    pub verbose: bool,
    /// Window length (for the live lines).
    pub window: Duration,
    /// Keep the variants in which the robot starts with a cup in a hand (after the
    /// reset the soak tells the executive what it holds with `assume` commands).
    pub hold_variants: bool,
    /// Record each task into its own MCAP file (`None`: no recording).
    pub record: Option<RecordTasks>,
    /// The clock (`None`: the launch file's).
    pub clock: Option<ClockKind>,
    /// Episode file the LTM records into (`None`: no episodic memory).
    pub episodes: Option<PathBuf>,
    /// Whether the planner costs steps by the episodes (only with `episodes`).
    pub step_costs: bool,
    /// Sim faults in force in every task's kitchen from its reset on (the sim's
    /// `--faults` grammar, e.g. `weak-grip:left:cup:0.8@0s`), besides the plan's.
    pub world_faults: String,
}

/// Which tasks' recordings to keep (`spoac soak --record failed|all`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum KeepRecordings {
    /// Only the failed tasks' files: what a person will want to look at.
    Failed,
    /// Every task's file.
    All,
}

/// Recording the soak's tasks: one file per task (`task-0007.mcap`) in `dir`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RecordTasks {
    /// Which files to keep.
    pub keep: KeepRecordings,
    /// Where.
    pub dir: PathBuf,
}

/// A process fault in progress. `Instant`s are wall time (a hold, a restart, a
/// stall last that long whatever the clock); `Duration`s the soak's time.
#[derive(Debug)]
enum Active {
    /// SIGSTOPped; resume at.
    Stopped { record: usize, target: Target, resume_at: Instant },
    /// Killed at (wall, soak time); waiting for the supervisor to have it running with a new pid.
    Killed { record: usize, target: Target, old_pid: u32, at: Instant, at_soak: Duration },
    /// Busy threads until `until`.
    Stall { record: usize, until: Instant, threads: Vec<std::thread::JoinHandle<()>> },
}

/// The task in progress (its times are the soak's).
#[derive(Debug)]
struct Task {
    index: usize,
    variant: Variant,
    formula: String,
    started: Duration,
    timeout: Duration,
    reached: bool,
    unreachable_since: Option<Duration>,
    unreachable_text: String,
    replans: u32,
    oac_failures: Vec<String>,
    faults: Vec<String>,
    reported: bool,
    sim_killed: bool,
    /// Set when the planner restarted: resend the goal if it has not resumed by then.
    resume_check: Option<Duration>,
    /// When the planner last announced this task's goal (`GoalSet`).
    goal_set_at: Option<Duration>,
}

/// What a soak run leaves for the report.
pub struct Outcome {
    /// Everything recorded.
    pub records: Records,
    /// The OAC ledger.
    pub ledger: Ledger,
    /// The executive's last statistics.
    pub last_stats: Option<LoopStats>,
    /// Run length (s, the soak's clock).
    pub elapsed_s: f64,
    /// Run length (s, wall), the same as `elapsed_s` on the wall clock.
    pub wall_s: f64,
    /// The clock the group ran on.
    pub clock: ClockKind,
    /// Why the run ended before its duration, if it did (the group stopped
    /// running, a reset went unanswered): what was recorded up to then is kept.
    pub ended_early: Option<String>,
    /// Resources of the group left after the stop.
    pub stale: Vec<String>,
}

/// The soak's own ports (dropped before the group is stopped, so that nothing of
/// the soak's node is left for the clean-stop check).
struct Io {
    plan_events: TopicSubscriber<PlannerEvent>,
    cea_events: TopicSubscriber<CeaEvent>,
    cea_commands_seen: TopicSubscriber<CeaCommand>,
    cea_stats: TopicSubscriber<LoopStats>,
    cea_out: TopicPublisher<CeaCommand>,
    plan_out: TopicPublisher<PlanCommand>,
    sim: SimControl,
    // Last: the node outlives its ports.
    _transport: Transport,
}

struct Driver {
    options: SoakOptions,
    probe: Option<HostProbe>,
    clock: SoakClock,
    supervisor: Supervisor,
    io: Io,
    scenario: ScenarioDefinition,
    ledger: Ledger,
    records: Records,
    next_fault: usize,
    active: Option<Active>,
    known: BTreeMap<String, (u32, ProcessState)>,
    expecting_restart: Option<&'static str>,
    last_stats: Option<(f64, LoopStats)>,
    last_sample: Option<Instant>,
    task: Option<Task>,
    resetted: u64,
    goal_acked: Option<String>,
    sequence: u64,
    next_window: Duration,
    planner_killed_at: Vec<Duration>,
    /// The task's recorder and its file, while a task is recorded.
    recording: Option<(spoac_record::Background, PathBuf)>,
}

fn secs(d: Duration) -> f64 {
    d.as_secs_f64()
}

/// The goal of `variant` from the scenario's templates.
pub fn goal_of(scenario: &ScenarioDefinition, variant: &Variant) -> Result<String, SoakError> {
    let task = variant.task();
    let template = scenario
        .goals
        .iter()
        .find(|g| g.name == task.goal)
        .ok_or_else(|| SoakError::NoGoal { scenario: scenario.name.clone(), goal: task.goal.to_owned() })?;
    let goal_error = |formula: &str| {
        let formula = formula.to_owned();
        move |source| SoakError::Goal { formula, source }
    };
    let formula = spoac_planner::pks::substitute_placeholders(&template.formula, &task.bindings)
        .map_err(goal_error(&template.formula))?;
    spoac_planner::pks::parse_formula(&formula).map_err(goal_error(&formula))?;
    Ok(formula.split_whitespace().collect::<Vec<_>>().join(" "))
}

/// The variant of task `index` of a run with `seed`.
pub fn task_variant(seed: u64, index: usize, hold_variants: bool) -> Variant {
    let mut variant = Variant::random(seed.wrapping_mul(0x9E37_79B9).wrapping_add(index as u64));
    if !hold_variants {
        variant.hold = None;
    }
    variant
}

/// What the world says about `variant`'s task: empty when it holds.
pub fn world_problems(truth: &GroundTruth, variant: &Variant) -> Vec<String> {
    let task = variant.task();
    truth.delivery_problems(&task.on_sideboard, task.fridge_closed)
}
/// Starts the group, runs the soak, stops the group. A group that does not
/// start is an error; one that stops working later ends the run early, and the
/// outcome keeps everything recorded until then ([`Outcome::ended_early`]).
pub fn run(options: SoakOptions) -> Result<Outcome, SoakError> {
    let mut driver = Driver::start(options)?;
    driver.say(format!(
        "soak: group {}, {} s, seed {}, {} faults planned",
        driver.options.group,
        driver.options.duration.as_secs(),
        driver.options.seed,
        driver.options.faults.len()
    ));
    let result = driver.run_tasks();
    driver.record_faults_not_injected();
    // Whatever happened: let a stopped process go, close the books, stop the group.
    if let Some(Active::Stopped { target, .. }) = &driver.active {
        let _ = driver.supervisor.inject(target.name(), spoac_group::Fault::Resume);
    }
    let closing = driver.close_books();
    driver.ledger.close_all("the end of the run");
    let elapsed_s = driver.now_s();
    let wall_s = secs(driver.clock.wall_elapsed());
    let clock = driver.clock.kind();
    let last_stats = driver.last_stats.map(|(_, s)| s);
    let Driver { supervisor, records, ledger, io, active, probe, clock: soak_clock, .. } = driver;
    // The soak's ports before the stop: nothing of its node may be left for the clean-stop check.
    drop(soak_clock);
    drop(io);
    if let Some(probe) = probe {
        probe.stop();
    }
    if let Some(Active::Stall { threads, .. }) = active {
        for thread in threads {
            let _ = thread.join();
        }
    }
    let report = supervisor.stop();
    let stale = report.stale.iter().map(|r| format!("{} {}", r.kind, r.path.display())).collect();
    let ended_early = match (result, closing) {
        (Err(e), _) => Some(e.to_string()),
        (Ok(()), Err(e)) => Some(SoakError::Closing(Box::new(e)).to_string()),
        (Ok(()), Ok(())) => None,
    };
    Ok(Outcome { records, ledger, last_stats, elapsed_s, wall_s, clock, stale, ended_early })
}

/// The launch spec of the run, checked for the processes the soak drives.
fn launch_spec(options: &SoakOptions) -> Result<LaunchSpec, SoakError> {
    if options.duration > MAX_DURATION {
        return Err(SoakError::TooLong { asked: options.duration, max: MAX_DURATION });
    }
    let mut spec = match &options.launch {
        Some(path) => LaunchSpec::load(path)?,
        None => LaunchSpec::shipped_default(),
    }
    .with_group(&options.group)?;
    match (options.clock, &options.launch) {
        (Some(asked), Some(_)) if asked != spec.clock => {
            return Err(SoakError::ClockMismatch { asked, file: spec.origin.clone(), group_clock: spec.clock });
        }
        (Some(asked), _) => spec.clock = asked,
        (None, _) => {}
    }
    for role in PROCESSES {
        if spec.process(role.as_str()).is_none() {
            return Err(SoakError::MissingProcess { file: spec.origin.clone(), name: role.as_str() });
        }
    }
    if let Some(path) = &options.episodes {
        for process in spec.processes.iter_mut() {
            match process.role {
                // The soak's file wins over one the launch file names.
                GroupRole::Ltm => match process.args.iter().position(|a| a == "--episodes") {
                    Some(at) if at + 1 < process.args.len() => process.args[at + 1] = path.display().to_string(),
                    _ => process.args.extend(["--episodes".to_owned(), path.display().to_string()]),
                },
                GroupRole::Planner if !options.step_costs => {
                    process.args.extend(["--step-costs".to_owned(), "off".to_owned()]);
                }
                _ => {}
            }
        }
    }
    Ok(spec)
}

impl Io {
    fn open(transport: Transport) -> Result<Io, SoakError> {
        Ok(Io {
            plan_events: transport.subscriber(&services::PLAN_EVENTS)?,
            cea_events: transport.subscriber(&services::CEA_EVENTS)?,
            cea_commands_seen: transport.subscriber(&services::CEA_COMMANDS)?,
            cea_stats: transport.subscriber(&services::CEA_STATS)?,
            cea_out: transport.publisher(&services::CEA_COMMANDS)?,
            plan_out: transport.publisher(&services::PLAN_COMMANDS)?,
            sim: SimControl::open(&transport)?,
            _transport: transport,
        })
    }
}

impl Driver {
    /// Starts the group under the supervisor and opens the soak's ports.
    fn start(options: SoakOptions) -> Result<Driver, SoakError> {
        let spec = launch_spec(&options)?;
        let spec_clock = spec.clock;
        let mut supervisor_options = SupervisorOptions::for_group(&options.group)?;
        supervisor_options.launch_file = options.launch.clone();
        let supervisor = Supervisor::start(spec, supervisor_options)?;
        let transport = Transport::open(&options.group, Role::Cli)?;
        let scenario = spoac_ipc_schema::ltm_client::get_scenario(&transport, SCENARIO, Duration::from_secs(30))?;
        let clock = match spec_clock {
            ClockKind::Wall => SoakClock::wall(),
            ClockKind::Virtual => SoakClock::virtual_time(transport.subscriber(&services::CLOCK_TICK)?),
        };
        let io = Io::open(transport)?;
        // The host probe finds the machine's stalls behind missed deadlines: on
        // virtual time there are no deadlines to miss, and its real-time threads
        // would only slow the group down.
        let probe = match spec_clock {
            ClockKind::Virtual => None,
            ClockKind::Wall => match HostProbe::start() {
                Ok(probe) => Some(probe),
                Err(e) => {
                    tracing::warn!("the host probe did not start: {e}");
                    None
                }
            },
        };
        let records = Records {
            probe_threads: probe.as_ref().map_or((0, 0), |p| (p.threads(), p.realtime_threads)),
            ..Records::default()
        };
        Ok(Driver {
            probe,
            clock,
            io,
            scenario,
            ledger: Ledger::new(),
            records,
            next_fault: 0,
            active: None,
            known: BTreeMap::new(),
            expecting_restart: None,
            last_stats: None,
            last_sample: None,
            task: None,
            resetted: 0,
            goal_acked: None,
            sequence: 0,
            next_window: options.window,
            planner_killed_at: Vec::new(),
            recording: None,
            supervisor,
            options,
        })
    }

    /// Task after task until the duration is over or a stop is asked for.
    fn run_tasks(&mut self) -> Result<(), SoakError> {
        let mut index = 0;
        while self.now() < self.options.duration && !spoac_ipc_schema::shutdown::requested() {
            let variant = task_variant(self.options.seed, index, self.options.hold_variants);
            self.begin_task(index, variant)?;
            self.finish_task();
            index += 1;
        }
        Ok(())
    }

    /// Faults the run ended before: on the record as not injected.
    fn record_faults_not_injected(&mut self) {
        for planned in self.options.faults[self.next_fault..].iter().copied() {
            self.records.faults.push(FaultRecord {
                index: planned.index,
                kind: planned.kind.to_string(),
                planned_s: secs(planned.at),
                injected_s: None,
                detail: "not injected: the run ended first".into(),
                window_s: None,
                recovered_s: None,
            });
        }
    }

    /// Stops the plan and resets the executive once more: that reset closes the
    /// ledger (what the controllers start after it runs on while the group is
    /// stopped and is not judged).
    fn close_books(&mut self) -> Result<(), SoakError> {
        let sequence = self.next_sequence();
        self.io.plan_out.publish(PlanCommand::simple(sequence, PlanCommandKind::ResetState))?;
        self.pump_for(Duration::from_millis(300), false);
        self.ledger.close_at_next_reset();
        self.reset_executive()?;
        if !self.ledger.closed() {
            return Err(SoakError::LedgerOpen);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests;
