//! The soak driver: runs a supervised process group through task after task while
//! the fault plan strikes, and records everything [`super::report`] judges.
//!
//! One thread, one loop ([`Driver::pump`], every 20 ms): drain `cea/events`,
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

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use spoac_ipc_schema::docs::{ScenarioDefinition, SimRequest, SimResponse};
use spoac_ipc_schema::{
    ActionOutcome, CeaCommand, CeaCommandKind, CeaEvent, CeaEventKind, LoopStats, PlanCommand, PlanCommandKind,
    PlannerEvent, PlannerEventKind, Role, TopicPublisher, TopicSubscriber, Transport, services,
};
use spoac_roles::sim::SimControl;
use spoac_sim::{GroundTruth, Variant};

use super::ledger::Ledger;
use super::metrics;
use super::plan::{FaultKind, FaultParams, PlannedFault, Target};
use super::probe::HostProbe;
use super::record::{
    FaultRecord, HostStall, ProcPoint, Records, ReplanRecord, ShmPoint, StatsPoint, TaskOutcome, TaskRecord,
};
use spoac_group::{Fault as Signal, LaunchSpec, ProcessState, Supervisor, SupervisorOptions, group_resources};

/// The loop's sleep between looks at its inputs.
pub const PUMP_INTERVAL: Duration = Duration::from_millis(20);
/// How often processes and shared memory are sampled.
pub const SAMPLE_INTERVAL: Duration = Duration::from_secs(1);
/// A goal unreachable for this long (no plan found since) fails the task.
pub const UNREACHABLE_GRACE: Duration = Duration::from_secs(120);
/// A restarted planner that has not taken up the goal by itself after this long gets it again.
pub const PLANNER_RESUME_GRACE: Duration = Duration::from_secs(30);
/// How long a killed process may take to be running again before the kill counts as not recovered.
pub const RECOVERY_TIMEOUT: Duration = Duration::from_secs(90);
/// Margin after a stop or stall in which missed deadlines are still excused.
pub const STALL_GRACE: Duration = Duration::from_secs(2);
/// How long one reset step may take (resent every [`RESEND_INTERVAL`]).
pub const RESET_TIMEOUT: Duration = Duration::from_secs(60);
/// Resend interval of unacknowledged commands.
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
}

/// A process fault in progress.
#[derive(Debug)]
enum Active {
    /// SIGSTOPped; resume at.
    Stopped { record: usize, target: Target, resume_at: Instant },
    /// Killed; waiting for the supervisor to have it running with a new pid.
    Killed { record: usize, target: Target, old_pid: u32, at: Instant },
    /// Busy threads until `until`.
    Stall { record: usize, until: Instant, threads: Vec<std::thread::JoinHandle<()>> },
}

/// The task in progress.
#[derive(Debug)]
struct Task {
    index: usize,
    variant: Variant,
    formula: String,
    started: Instant,
    timeout: Duration,
    reached: bool,
    unreachable_since: Option<Instant>,
    unreachable_text: String,
    replans: u32,
    oac_failures: Vec<String>,
    faults: Vec<String>,
    reported: bool,
    sim_killed: bool,
    /// Set when the planner restarted: resend the goal if it has not resumed by then.
    resume_check: Option<Instant>,
    /// When the planner last announced this task's goal (`GoalSet`).
    goal_set_at: Option<Instant>,
}

/// What a soak run leaves for the report.
pub struct Outcome {
    /// Everything recorded.
    pub records: Records,
    /// The OAC ledger.
    pub ledger: Ledger,
    /// The executive's last statistics.
    pub last_stats: Option<LoopStats>,
    /// Run length (s).
    pub elapsed_s: f64,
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
    started: Instant,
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
    planner_killed_at: Vec<Instant>,
}

fn secs(d: Duration) -> f64 {
    d.as_secs_f64()
}

/// The goal of `variant` from the scenario's templates.
pub fn goal_of(scenario: &ScenarioDefinition, variant: &Variant) -> anyhow::Result<String> {
    let task = variant.task();
    let template = scenario
        .goals
        .iter()
        .find(|g| g.name == task.goal)
        .with_context(|| format!("scenario {} has no goal {}", scenario.name, task.goal))?;
    let formula = spoac_planner::pks::substitute_placeholders(&template.formula, &task.bindings)?;
    spoac_planner::pks::parse_formula(&formula).with_context(|| format!("goal {formula:?}"))?;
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

impl Driver {
    fn now_s(&self) -> f64 {
        secs(self.started.elapsed())
    }

    fn say(&self, line: impl AsRef<str>) {
        if self.options.verbose {
            println!("[{:7.1} s] {}", self.now_s(), line.as_ref());
        }
    }

    fn next_sequence(&mut self) -> u64 {
        self.sequence += 1;
        self.sequence
    }

    // ------------------------------------------------------------------ the loop

    /// One look at everything; `faults`: whether a due fault may be injected now.
    fn pump(&mut self, faults: bool) {
        let _ = self.io.plan_events.wait(PUMP_INTERVAL);
        let now = Instant::now();
        let now_s = self.now_s();
        while let Ok(Some(command)) = self.io.cea_commands_seen.receive() {
            self.ledger.command(&command, now);
        }
        while let Ok(Some(event)) = self.io.cea_events.receive() {
            let event = *event;
            self.on_cea_event(&event, now_s);
        }
        while let Ok(Some(event)) = self.io.plan_events.receive() {
            let event = *event;
            self.on_plan_event(&event, now, now_s);
        }
        if let Some(probe) = &self.probe {
            let now_ns = spoac_executive::rt::monotonic_ns();
            let stalls = &mut self.records.host_stalls;
            self.records.host_stalls_dropped = probe.overflowed.load(std::sync::atomic::Ordering::Relaxed);
            probe.drain(|stall| {
                if stalls.len() < super::record::MAX_SAMPLES {
                    let ago_s = now_ns.saturating_sub(stall.woke_ns) as f64 / 1e9;
                    stalls.push(HostStall { t_s: now_s - ago_s, cpu: stall.cpu, late_ms: stall.late_ns as f64 / 1e6 });
                }
            });
        }
        while let Ok(Some(stats)) = self.io.cea_stats.receive() {
            let stats = *stats;
            self.on_stats(&stats, now_s);
        }
        let kills = self.planner_killed_at.clone();
        self.ledger.expire_commands(now, |sent| {
            kills.iter().any(|k| *k >= sent && k.duration_since(sent) < Duration::from_secs(2))
        });
        self.follow_supervisor(now_s);
        if self.last_sample.is_none_or(|t| now.duration_since(t) >= SAMPLE_INTERVAL) {
            self.last_sample = Some(now);
            self.sample(now_s);
        }
        self.advance_active(now);
        if faults {
            self.maybe_inject(now);
        }
        if self.started.elapsed() >= self.next_window {
            self.print_window();
            self.next_window += self.options.window;
        }
    }

    fn pump_for(&mut self, duration: Duration, faults: bool) {
        let end = Instant::now() + duration;
        while Instant::now() < end {
            self.pump(faults);
        }
    }

    fn on_cea_event(&mut self, event: &CeaEvent, now_s: f64) {
        self.ledger.event(event);
        match event.kind {
            CeaEventKind::Resetted => self.resetted += 1,
            CeaEventKind::ActionStarted => {
                self.records.oac_started_s.push(now_s);
                if self.records.oac_started_s.len() > super::record::MAX_SAMPLES {
                    self.records.oac_started_s.remove(0);
                }
            }
            CeaEventKind::ActionFinished if event.outcome == ActionOutcome::Failed => {
                if let Some(task) = &mut self.task {
                    task.reported = true;
                    let text = format!("{}: {}", event.action, event.reason);
                    if task.oac_failures.len() < 64 {
                        task.oac_failures.push(text);
                    }
                }
            }
            _ => {}
        }
    }

    fn on_plan_event(&mut self, event: &PlannerEvent, now: Instant, now_s: f64) {
        let text = event.text.as_str().to_owned();
        match event.kind {
            PlannerEventKind::GoalSet => {
                let normalised = text.split_whitespace().collect::<Vec<_>>().join(" ");
                if let Some(task) = &mut self.task
                    && normalised == task.formula
                {
                    task.resume_check = None;
                    task.goal_set_at = Some(now);
                }
                self.goal_acked = Some(normalised);
            }
            PlannerEventKind::Replanned => {
                let index = self.task.as_ref().map_or(usize::MAX, |t| t.index);
                if let Some(task) = &mut self.task {
                    task.replans += 1;
                    task.reported = true;
                }
                self.say(format!("replan: {text}"));
                if self.records.replans.len() < super::record::MAX_SAMPLES {
                    self.records.replans.push(ReplanRecord { t_s: now_s, task: index, cause: text });
                }
            }
            PlannerEventKind::PlanFound => {
                if let Some(task) = &mut self.task {
                    task.unreachable_since = None;
                }
            }
            PlannerEventKind::GoalUnreachable => {
                if let Some(task) = &mut self.task {
                    task.reported = true;
                    task.unreachable_since.get_or_insert(now);
                    task.unreachable_text = text;
                }
            }
            PlannerEventKind::GoalReached => {
                if let Some(task) = &mut self.task {
                    task.reached = true;
                }
            }
            _ => {}
        }
    }

    fn on_stats(&mut self, stats: &LoopStats, now_s: f64) {
        let (prev_s, prev) = self.last_stats.unwrap_or((now_s - 1.0, LoopStats::default()));
        // A restarted executive starts its counters over.
        let restarted = stats.ticks < prev.ticks;
        let base = if restarted { LoopStats::default() } else { prev };
        let missed = stats.missed_deadlines.saturating_sub(base.missed_deadlines);
        let excused = missed > 0 && self.records.in_stall_window(prev_s - 0.1, now_s);
        if self.records.stats.len() < super::record::MAX_SAMPLES {
            self.records.stats.push(StatsPoint {
                t_s: now_s,
                ticks: stats.ticks,
                missed,
                excused,
                allocations: stats.loop_allocations.saturating_sub(base.loop_allocations),
                overruns: stats.overruns.saturating_sub(base.overruns),
                lateness_ns: StatsPoint::lateness(stats),
                tick_ns_p99: stats.tick_ns_p99,
                lateness_buckets: stats.lateness_buckets_since(&base),
            });
        }
        if missed > 0 {
            self.say(format!(
                "executive: {missed} missed deadline(s){}",
                if excused { " (in an injected window)" } else { "" }
            ));
        }
        self.last_stats = Some((now_s, *stats));
    }

    fn follow_supervisor(&mut self, now_s: f64) {
        let status = self.supervisor.status();
        for process in &status.processes {
            let before = self.known.insert(process.name.clone(), (process.restarts, process.state));
            let Some((old_restarts, old_state)) = before else { continue };
            let expected = self.expecting_restart.is_some_and(|n| n == process.name);
            let mut what = None;
            if process.restarts > old_restarts && !expected {
                what = Some(format!(
                    "restarted without an injected kill (restart {}; last exit: {})",
                    process.restarts,
                    process.last_exit.map_or("unknown".into(), |e| e.to_string())
                ));
                if process.name == "planner" {
                    self.ledger.planner_restarted();
                }
            } else if matches!(process.state, ProcessState::Exited | ProcessState::GaveUp) && old_state != process.state
            {
                what = Some(format!(
                    "{} (last exit: {})",
                    process.state,
                    process.last_exit.map_or("unknown".into(), |e| e.to_string())
                ));
            }
            if let Some(what) = what {
                self.say(format!("UNEXPECTED: {} {what}", process.name));
                self.records.unexpected_exits.push((now_s, process.name.clone(), what));
            }
        }
    }

    fn sample(&mut self, now_s: f64) {
        let status = self.supervisor.status();
        for process in &status.processes {
            let Some(pid) = process.pid else { continue };
            let name: &'static str = match process.name.as_str() {
                "ltm" => "ltm",
                "sim" => "sim",
                "executive" => "executive",
                "planner" => "planner",
                _ => "other",
            };
            if let Ok(sample) = metrics::sample_process(pid)
                && self.records.processes.len() < super::record::MAX_SAMPLES
            {
                self.records.processes.push(ProcPoint { t_s: now_s, name, sample });
            }
        }
        // The soak itself: its own growth would distort nothing it judges, but shows.
        if let Ok(sample) = metrics::sample_process(std::process::id())
            && self.records.processes.len() < super::record::MAX_SAMPLES
        {
            self.records.processes.push(ProcPoint { t_s: now_s, name: "soak", sample });
        }
        // The soak's own publishers drop their connections to a killed process's
        // ports only when they send or update: without this, the soak itself would
        // hold stale segments in /dev/shm until its next command.
        let _ = self.io.plan_out.update_connections();
        let _ = self.io.cea_out.update_connections();
        let resources = group_resources(&self.options.group);
        let shm = resources.iter().filter(|r| r.kind == "shared memory").map(|r| r.path.as_path());
        let (files, bytes) = metrics::files_usage(shm);
        let fs_used_bytes = metrics::filesystem_used_bytes(std::path::Path::new("/dev/shm")).unwrap_or(0);
        if self.records.shm.len() < super::record::MAX_SAMPLES {
            self.records.shm.push(ShmPoint { t_s: now_s, files, bytes, fs_used_bytes });
        }
        if let Some(load) = std::fs::read_to_string("/proc/loadavg")
            .ok()
            .and_then(|l| l.split_whitespace().next().and_then(|v| v.parse::<f64>().ok()))
            && self.records.load.len() < super::record::MAX_SAMPLES
        {
            self.records.load.push((now_s, load));
        }
    }

    fn print_window(&self) {
        if !self.options.verbose || self.started.elapsed() < self.options.window {
            return;
        }
        let end = self.now_s();
        let w = self.records.window(end - secs(self.options.window), end);
        let rss: Vec<String> = w
            .processes
            .iter()
            .map(|(n, (_, rss, fds, _))| format!("{n} {:.1} MiB/{fds} fd", *rss as f64 / 1024.0))
            .collect();
        println!(
            "[{end:7.1} s] window: tasks {}/{}/{} (started/achieved/failed), replans {}, OACs {}, faults {}, missed {} ({} outside), \
             allocs {}, lateness p99 {:.1} ms; {}; shm {} files {:.1} MiB",
            w.tasks_started,
            w.achieved,
            w.failed,
            w.replans,
            w.oacs_started,
            w.faults.len(),
            w.missed_deadlines,
            w.unexcused_missed_deadlines,
            w.loop_allocations,
            w.lateness_us[1] / 1e3,
            rss.join(", "),
            w.shm.0,
            w.shm.1 as f64 / 1048576.0
        );
    }

    // ------------------------------------------------------------------ faults

    fn process_state(&self, name: &str) -> Option<ProcessState> {
        self.supervisor.process(name).map(|p| p.state)
    }

    fn advance_active(&mut self, now: Instant) {
        let Some(active) = self.active.take() else { return };
        self.active = match active {
            Active::Stopped { record, target, resume_at } if now >= resume_at => {
                match self.supervisor.inject(target.name(), Signal::Resume) {
                    Ok(_) => self.say(format!("SIGCONT {}", target.name())),
                    Err(e) => self.say(format!("SIGCONT {} failed: {e}", target.name())),
                }
                let end = self.now_s() + secs(STALL_GRACE);
                if let Some(r) = self.records.faults.get_mut(record) {
                    r.window_s = r.window_s.map(|(a, _)| (a, end));
                    r.recovered_s = Some(end - secs(STALL_GRACE));
                }
                None
            }
            Active::Killed { record, target, old_pid, at } => {
                let back = self
                    .supervisor
                    .process(target.name())
                    .is_some_and(|p| p.state == ProcessState::Running && p.pid.is_some_and(|pid| pid != old_pid));
                if back {
                    let t = self.now_s();
                    if let Some(r) = self.records.faults.get_mut(record) {
                        r.recovered_s = Some(t);
                    }
                    self.expecting_restart = None;
                    self.say(format!("{} is back after {:.1} s", target.name(), now.duration_since(at).as_secs_f64()));
                    if target == Target::Planner {
                        self.ledger.planner_restarted();
                        // The restarted planner may have taken the goal up before the
                        // supervisor saw its ready line.
                        if let Some(task) = &mut self.task
                            && task.goal_set_at.is_none_or(|t| t < at)
                        {
                            task.resume_check = Some(now + PLANNER_RESUME_GRACE);
                        }
                    }
                    None
                } else if now.duration_since(at) > RECOVERY_TIMEOUT {
                    self.say(format!("{} did not come back within {RECOVERY_TIMEOUT:?}", target.name()));
                    self.expecting_restart = None;
                    None
                } else {
                    Some(Active::Killed { record, target, old_pid, at })
                }
            }
            Active::Stall { record, until, threads } if now >= until => {
                for thread in threads {
                    let _ = thread.join();
                }
                let end = self.now_s() + secs(STALL_GRACE);
                if let Some(r) = self.records.faults.get_mut(record) {
                    r.window_s = r.window_s.map(|(a, _)| (a, end));
                }
                None
            }
            other => Some(other),
        };
    }

    fn maybe_inject(&mut self, now: Instant) {
        let Some(planned) = self.options.faults.get(self.next_fault).copied() else { return };
        if self.started.elapsed() < planned.at || self.active.is_some() {
            return;
        }
        let Some(task) = &self.task else { return };
        if task.reached || task.sim_killed {
            return;
        }
        let sim_up = self.process_state("sim") == Some(ProcessState::Running);
        if planned.kind.in_world() && !sim_up {
            return;
        }
        if let Some(target) = planned.kind.target()
            && self.process_state(target.name()) != Some(ProcessState::Running)
        {
            return;
        }
        self.next_fault += 1;
        let planned_s = secs(planned.at);
        let mut params = FaultParams::new(self.options.seed, planned.index);
        let t = self.now_s();
        let mut record = FaultRecord {
            index: planned.index,
            kind: planned.kind.to_string(),
            planned_s,
            injected_s: None,
            detail: String::new(),
            window_s: None,
            recovered_s: None,
        };
        let record_index = self.records.faults.len();
        match planned.kind {
            kind if kind.in_world() => match self.world_fault(kind, &mut params) {
                Ok(spec) => match self.io.sim.ask(&SimRequest::Inject { faults: spec.clone() }, Duration::from_secs(5))
                {
                    Ok(SimResponse::Done { .. }) => {
                        record.injected_s = Some(t);
                        record.detail = spec;
                    }
                    Ok(other) => record.detail = format!("refused by the sim: {other:?} ({spec})"),
                    Err(e) => record.detail = format!("not applied: {e} ({spec})"),
                },
                Err(why) => record.detail = format!("skipped: {why}"),
            },
            FaultKind::Kill(target) => match self.supervisor.inject(target.name(), Signal::Kill) {
                Ok(pid) => {
                    record.injected_s = Some(t);
                    record.detail = format!("SIGKILL pid {pid}");
                    self.expecting_restart = Some(target.name());
                    self.active = Some(Active::Killed { record: record_index, target, old_pid: pid, at: now });
                    if target == Target::Planner {
                        self.planner_killed_at.push(now);
                    }
                    if target == Target::Sim
                        && let Some(task) = &mut self.task
                    {
                        task.sim_killed = true;
                    }
                }
                Err(e) => record.detail = format!("not applied: {e}"),
            },
            FaultKind::Stop(target) => {
                let hold = params.seconds(2.0, 8.0);
                match self.supervisor.inject(target.name(), Signal::Pause) {
                    Ok(pid) => {
                        record.injected_s = Some(t);
                        record.detail = format!("SIGSTOP pid {pid} for {:.1} s", hold.as_secs_f64());
                        record.window_s = Some((t, t + secs(hold) + secs(STALL_GRACE)));
                        self.active = Some(Active::Stopped { record: record_index, target, resume_at: now + hold });
                    }
                    Err(e) => record.detail = format!("not applied: {e}"),
                }
            }
            FaultKind::Stall => {
                let hold = params.seconds(2.0, 4.0);
                let until = now + hold;
                let cores = std::thread::available_parallelism().map_or(2, |n| n.get());
                let threads = (0..cores)
                    .map(|_| {
                        std::thread::spawn(move || {
                            // An injected CPU stall: busy on purpose, bounded by `until`.
                            while Instant::now() < until {
                                std::hint::spin_loop();
                            }
                        })
                    })
                    .collect();
                record.injected_s = Some(t);
                record.detail = format!("{cores} busy threads for {:.1} s", hold.as_secs_f64());
                record.window_s = Some((t, t + secs(hold) + secs(STALL_GRACE)));
                self.active = Some(Active::Stall { record: record_index, until, threads });
            }
            _ => unreachable!("every kind is handled above"),
        }
        if record.injected_s.is_some() {
            self.say(format!("fault {}: {}", record.kind, record.detail));
            if let Some(task) = &mut self.task {
                task.faults.push(format!("{} ({})", record.kind, record.detail));
                task.reported = true;
            }
        } else {
            self.say(format!("fault {} not injected: {}", record.kind, record.detail));
        }
        self.records.faults.push(record);
    }

    fn truth(&self) -> anyhow::Result<GroundTruth> {
        match self.io.sim.ask(&SimRequest::Truth, Duration::from_secs(5))? {
            SimResponse::Truth { json, .. } => Ok(serde_json::from_str(&json)?),
            other => bail!("the sim answered {other:?} to a truth request"),
        }
    }

    /// The concrete world fault for `kind` in the kitchen as it is now.
    fn world_fault(&self, kind: FaultKind, params: &mut FaultParams) -> Result<String, String> {
        let truth = self.truth().map_err(|e| format!("no ground truth: {e}"))?;
        let present: Vec<&str> =
            truth.objects.iter().filter(|o| !o.handed_over && o.position.is_some()).map(|o| o.id.as_str()).collect();
        Ok(match kind {
            FaultKind::Noise => {
                let sigma = params.between(0.01, 0.04);
                format!("noise:{sigma:.3}@0s-{:.1}s", params.between(5.0, 20.0))
            }
            FaultKind::Dropout => {
                let p = params.between(0.3, 0.8);
                format!("dropout:{p:.2}@0s-{:.1}s", params.between(3.0, 10.0))
            }
            FaultKind::Hide => {
                let object = params.pick(&present).ok_or("no object to hide")?;
                format!("hide:{object}@0s-{:.1}s", params.between(3.0, 15.0))
            }
            FaultKind::Move => {
                let object = *params.pick(&present).ok_or("no object to move")?;
                let now_at = truth.object(object).and_then(|o| o.workspace.clone());
                let places: Vec<&str> =
                    ["Sideboard", "Stove"].into_iter().filter(|w| now_at.as_deref() != Some(*w)).collect();
                let to = params.pick(&places).ok_or("nowhere to move it")?;
                format!("move:{object}:{to}@0s")
            }
            FaultKind::Slip => {
                match truth.hands.iter().find(|h| h.holding.as_deref().is_some_and(|o| o != "Fridge.handle")) {
                    Some(hand) => format!("slip:{}@0s", if hand.id == "rightHand" { "right" } else { "left" }),
                    None => format!("slip:after={}@0s-60s", params.between(5.0, 20.0) as u32),
                }
            }
            _ => return Err(format!("{kind} is not a world fault")),
        })
    }

    // ------------------------------------------------------------------ tasks

    fn reset_executive(&mut self) -> anyhow::Result<()> {
        let wanted = self.resetted + 1;
        let deadline = Instant::now() + RESET_TIMEOUT;
        while self.resetted < wanted {
            if Instant::now() >= deadline {
                bail!("the executive did not report `resetted` within {RESET_TIMEOUT:?}");
            }
            let sequence = self.next_sequence();
            self.io.cea_out.publish(CeaCommand::simple(sequence, CeaCommandKind::Reset))?;
            let resend = Instant::now() + RESEND_INTERVAL;
            while self.resetted < wanted && Instant::now() < resend {
                self.pump(false);
            }
        }
        Ok(())
    }

    fn send_goal(&mut self, formula: &str) -> anyhow::Result<()> {
        let sequence = self.next_sequence();
        self.io.plan_out.publish(PlanCommand::with_text(sequence, PlanCommandKind::SetGoal, formula)?)?;
        let sequence = self.next_sequence();
        self.io.plan_out.publish(PlanCommand::simple(sequence, PlanCommandKind::StartPlan))?;
        Ok(())
    }

    fn begin_task(&mut self, index: usize, variant: Variant) -> anyhow::Result<()> {
        // A kill from the task before must be over (the planner and the sim must be up).
        let deadline = Instant::now() + RECOVERY_TIMEOUT;
        while self.active.is_some()
            || ["ltm", "sim", "executive", "planner"]
                .iter()
                .any(|n| self.process_state(n) != Some(ProcessState::Running))
        {
            if Instant::now() >= deadline {
                bail!("the group is not running before task {index}: {:?}", self.supervisor.status().processes);
            }
            self.pump(false);
        }
        let formula = goal_of(&self.scenario, &variant)?;
        let sequence = self.next_sequence();
        self.io.plan_out.publish(PlanCommand::simple(sequence, PlanCommandKind::ResetState))?;
        self.pump_for(Duration::from_millis(200), false);
        self.reset_executive()?;
        let reset = SimRequest::Reset {
            layout: variant.to_string(),
            seed: self.options.seed.wrapping_add(index as u64),
            noise_m: self.options.noise_m,
            dropout: 0.0,
            faults: String::new(),
        };
        let deadline = Instant::now() + RESET_TIMEOUT;
        loop {
            match self.io.sim.ask(&reset, Duration::from_secs(5)) {
                Ok(SimResponse::Done { .. }) => break,
                Ok(other) => bail!("the sim refused the reset to {variant}: {other:?}"),
                Err(e) if Instant::now() >= deadline => bail!("the sim did not reset to {variant}: {e}"),
                Err(_) => self.pump(false),
            }
        }
        // Let a frame of the new kitchen reach the executive, then forget the old one.
        self.pump_for(Duration::from_millis(300), false);
        self.reset_executive()?;
        // Nothing sensed says which object a closed hand holds: tell the executive,
        // as the operator would (the `assume` command, in order after the reset).
        if let Some((cup, hand)) = variant.hold {
            let hand = spoac_ipc_schema::keys::ids::hand(hand);
            let cup = cup.id();
            for fact in [format!("inHand({cup}, {hand})"), format!("!handEmpty({hand})"), format!("isObject({cup})")] {
                let told = spoac_executive::assume::parse_assumption(&fact)?;
                let sequence = self.next_sequence();
                self.io.cea_out.publish(told.command(sequence)?)?;
            }
        }
        self.goal_acked = None;
        let deadline = Instant::now() + RESET_TIMEOUT;
        while self.goal_acked.as_deref() != Some(formula.as_str()) {
            if Instant::now() >= deadline {
                bail!("the planner did not acknowledge the goal {formula} within {RESET_TIMEOUT:?}");
            }
            self.send_goal(&formula)?;
            let resend = Instant::now() + RESEND_INTERVAL;
            while self.goal_acked.as_deref() != Some(formula.as_str()) && Instant::now() < resend {
                self.pump(false);
            }
        }
        let timeout = self.options.task_timeout.unwrap_or(if variant.cups == 2 {
            Duration::from_secs(420)
        } else {
            Duration::from_secs(300)
        });
        self.say(format!("task {index}: {variant} → {}", variant.task().goal));
        self.task = Some(Task {
            index,
            variant,
            formula,
            started: Instant::now(),
            timeout,
            reached: false,
            unreachable_since: None,
            unreachable_text: String::new(),
            replans: 0,
            oac_failures: Vec::new(),
            faults: Vec::new(),
            reported: false,
            sim_killed: false,
            resume_check: None,
            goal_set_at: Some(Instant::now()),
        });
        Ok(())
    }

    /// Runs the current task to its end and records it.
    fn finish_task(&mut self) {
        let (outcome, reason) = loop {
            self.pump(true);
            let now = Instant::now();
            let Some(task) = &mut self.task else { return };
            if spoac_ipc_schema::shutdown::requested() {
                task.reported = true;
                break (TaskOutcome::Failed, Some("interrupted by the operator (SIGINT/SIGTERM)".to_owned()));
            }
            if task.sim_killed {
                break (TaskOutcome::Failed, Some("the simulator was killed: the kitchen is gone with it".to_owned()));
            }
            if let Some(check) = task.resume_check
                && now >= check
            {
                task.resume_check = None;
                let formula = task.formula.clone();
                self.say("the restarted planner did not take the goal up by itself: sending it again");
                if let Err(e) = self.send_goal(&formula) {
                    self.say(format!("sending the goal failed: {e}"));
                }
                continue;
            }
            let task = self.task.as_ref().expect("checked above");
            if task.reached {
                break self.verify();
            }
            if let Some(since) = task.unreachable_since
                && now.duration_since(since) >= UNREACHABLE_GRACE
            {
                break (
                    TaskOutcome::Failed,
                    Some(format!("goal unreachable for {} s: {}", UNREACHABLE_GRACE.as_secs(), task.unreachable_text)),
                );
            }
            if now.duration_since(task.started) >= task.timeout {
                let mut reason = format!("timed out after {:.0} s", task.timeout.as_secs_f64());
                if let Some(last) = task.oac_failures.last() {
                    reason.push_str(&format!("; last OAC failure: {last}"));
                }
                if !task.unreachable_text.is_empty() {
                    reason.push_str(&format!("; the planner last said: {}", task.unreachable_text));
                }
                break (TaskOutcome::Failed, Some(reason));
            }
        };
        let Some(task) = self.task.take() else { return };
        let ended_s = self.now_s();
        let started_s = secs(task.started.duration_since(self.started));
        self.say(format!(
            "task {} {} in {:.0} s{}",
            task.index,
            if outcome == TaskOutcome::Achieved { "ACHIEVED" } else { "FAILED" },
            ended_s - started_s,
            reason.as_ref().map(|r| format!(": {r}")).unwrap_or_default()
        ));
        if self.records.tasks.len() < super::record::MAX_SAMPLES {
            self.records.tasks.push(TaskRecord {
                index: task.index,
                variant: task.variant.to_string(),
                goal: task.variant.task().goal.to_owned(),
                formula: task.formula,
                started_s,
                ended_s,
                outcome,
                reason,
                reason_reported: task.reported,
                replans: task.replans,
                oac_failures: task.oac_failures,
                faults: task.faults,
            });
        }
    }

    /// The planner reported the goal: does the world agree?
    fn verify(&mut self) -> (TaskOutcome, Option<String>) {
        self.pump_for(SETTLE, false);
        let deadline = Instant::now() + Duration::from_secs(30);
        let truth = loop {
            match self.truth() {
                Ok(truth) => break Ok(truth),
                // A stopped or restarting sim answers later.
                Err(e) if Instant::now() >= deadline => break Err(e),
                Err(_) => self.pump(false),
            }
        };
        let Some(task) = &self.task else { return (TaskOutcome::Failed, Some("no task".into())) };
        match truth {
            Ok(truth) => {
                let problems = world_problems(&truth, &task.variant);
                if problems.is_empty() {
                    (TaskOutcome::Achieved, None)
                } else {
                    // The planner's belief and the world disagree: reported by the world check itself.
                    if let Some(task) = &mut self.task {
                        task.reported = true;
                    }
                    (
                        TaskOutcome::Failed,
                        Some(format!("the planner believes the goal holds, but {}", problems.join("; "))),
                    )
                }
            }
            Err(e) => (
                TaskOutcome::Failed,
                Some(format!("the planner reported the goal; the world could not be checked: {e}")),
            ),
        }
    }
}

/// Starts the group, runs the soak, stops the group.
pub fn run(options: SoakOptions) -> anyhow::Result<Outcome> {
    if options.duration > MAX_DURATION {
        bail!("--duration {:?} is longer than the longest soak run ({MAX_DURATION:?})", options.duration);
    }
    let spec = match &options.launch {
        Some(path) => LaunchSpec::load(path).map_err(|e| anyhow::anyhow!("{e}"))?,
        None => LaunchSpec::shipped_default(),
    }
    .with_group(&options.group)?;
    for name in ["ltm", "sim", "executive", "planner"] {
        if spec.process(name).is_none() {
            bail!(
                "the launch file {} has no process named {name}; the soak needs ltm, sim, executive and planner",
                spec.origin.display()
            );
        }
    }
    let mut supervisor_options = SupervisorOptions::for_group(&options.group)?;
    supervisor_options.launch_file = options.launch.clone();
    let supervisor = Supervisor::start(spec, supervisor_options)?;
    let transport = Transport::open(&options.group, Role::Cli)?;
    let scenario = spoac_ipc_schema::ltm_client::get_scenario(&transport, "make-drink", Duration::from_secs(30))?;
    let io = Io {
        plan_events: transport.subscriber(&services::PLAN_EVENTS)?,
        cea_events: transport.subscriber(&services::CEA_EVENTS)?,
        cea_commands_seen: transport.subscriber(&services::CEA_COMMANDS)?,
        cea_stats: transport.subscriber(&services::CEA_STATS)?,
        cea_out: transport.publisher(&services::CEA_COMMANDS)?,
        plan_out: transport.publisher(&services::PLAN_COMMANDS)?,
        sim: SimControl::open(&transport)?,
        _transport: transport,
    };
    let probe = match HostProbe::start() {
        Ok(probe) => Some(probe),
        Err(e) => {
            tracing::warn!("the host probe did not start: {e}");
            None
        }
    };
    let records = Records {
        probe_threads: probe.as_ref().map_or((0, 0), |p| (p.threads(), p.realtime_threads)),
        ..Records::default()
    };
    let mut driver = Driver {
        probe,
        started: Instant::now(),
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
        supervisor,
        options,
    };
    driver.say(format!(
        "soak: group {}, {} s, seed {}, {} faults planned",
        driver.options.group,
        driver.options.duration.as_secs(),
        driver.options.seed,
        driver.options.faults.len()
    ));
    let result = (|| -> anyhow::Result<()> {
        let mut index = 0;
        while driver.started.elapsed() < driver.options.duration && !spoac_ipc_schema::shutdown::requested() {
            let variant = task_variant(driver.options.seed, index, driver.options.hold_variants);
            driver.begin_task(index, variant)?;
            driver.finish_task();
            index += 1;
        }
        Ok(())
    })();
    // Faults the run ended before: on the record as not injected.
    for planned in driver.options.faults[driver.next_fault..].iter().copied() {
        driver.records.faults.push(FaultRecord {
            index: planned.index,
            kind: planned.kind.to_string(),
            planned_s: secs(planned.at),
            injected_s: None,
            detail: "not injected: the run ended first".into(),
            window_s: None,
            recovered_s: None,
        });
    }
    // Whatever happened: let a stopped process go, close the books, stop the group.
    if let Some(Active::Stopped { target, .. }) = &driver.active {
        let _ = driver.supervisor.inject(target.name(), Signal::Resume);
    }
    let closing = (|| -> anyhow::Result<()> {
        let sequence = driver.next_sequence();
        driver.io.plan_out.publish(PlanCommand::simple(sequence, PlanCommandKind::ResetState))?;
        driver.pump_for(Duration::from_millis(300), false);
        // The last reset closes the books: what the controllers start after it runs
        // on while the group is stopped and is not judged.
        driver.ledger.close_at_next_reset();
        driver.reset_executive()?;
        anyhow::ensure!(driver.ledger.closed(), "the OAC ledger did not close at the executive's last reset");
        Ok(())
    })();
    driver.ledger.close_all("the end of the run");
    let elapsed_s = driver.now_s();
    let last_stats = driver.last_stats.map(|(_, s)| s);
    let Driver { supervisor, records, ledger, io, active, probe, .. } = driver;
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
    result?;
    closing.context("closing the run (resetting planner and executive)")?;
    Ok(Outcome { records, ledger, last_stats, elapsed_s, stale })
}

#[cfg(test)]
mod tests {
    use spoac_sim::{GroundTruth, ObjectTruth};

    use super::*;

    fn object(id: &str, surface: &str) -> ObjectTruth {
        ObjectTruth {
            id: id.into(),
            position: Some([0.0, 1.85, 0.95]),
            surface: Some(surface.into()),
            workspace: Some(surface.into()),
            on_top_of: None,
            held_by: None,
            handed_over: false,
            hidden: false,
        }
    }

    fn truth(objects: Vec<ObjectTruth>, door: f32) -> GroundTruth {
        GroundTruth {
            tick: 1,
            time_s: 0.1,
            seed: 0,
            layout: "variant".into(),
            base_pose: [0.0, 1.3, 1.57],
            robot_location: Some("Sideboard".into()),
            fridge_door_angle: door,
            fridge_door_blocked: false,
            hands: Vec::new(),
            objects,
        }
    }

    #[test]
    fn the_world_check_follows_the_variants_task() {
        let one = Variant::default();
        let done = truth(vec![object("cup1", "Sideboard"), object("applejuice", "Sideboard")], 0.0);
        assert!(world_problems(&done, &one).is_empty());
        let open = truth(vec![object("cup1", "Sideboard"), object("applejuice", "Sideboard")], 0.8);
        assert!(world_problems(&open, &one)[0].contains("fridge door"));
        let two = Variant::parse("cups=2,stacked,juice=no").unwrap();
        // No juice in this kitchen: the door does not matter, cup2 does.
        let half = truth(vec![object("cup1", "Sideboard"), object("cup2", "Stove")], 0.8);
        let problems = world_problems(&half, &two);
        assert_eq!(problems.len(), 1, "{problems:?}");
        assert!(problems[0].contains("cup2 is on Stove"));
    }

    #[test]
    fn task_variants_are_seeded_and_leave_the_hands_empty_unless_asked() {
        assert_eq!(task_variant(3, 1, false), task_variant(3, 1, false));
        assert!((0..200).all(|i| task_variant(5, i, false).hold.is_none()));
        assert!((0..200).any(|i| task_variant(5, i, true).hold.is_some()));
    }
}
