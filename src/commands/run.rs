//! `spoac run`: the main job — the make-drink scenario end to end.
//!
//! Starts `spoac ltm`, `spoac sim`, `spoac executive` and `spoac planner` as
//! separate processes of a fresh process group, gives the make-drink goal, shows
//! the plan and each action as it runs, and ends when the planner reports the
//! goal reached — then checks the goal in the *simulated world* (the sim's ground
//! truth), not only in the planner's belief. Exit 0 when the world agrees, 1 when
//! the goal was not reached (with the reason), 2 on bad input or a process that
//! failed to start.
//!
//! With `--clock virtual` the group runs on the sim's virtual time: the sim holds
//! tick 0 until the goal is set, then every tick waits for the executive and the
//! planner and nothing sleeps, so the run takes as long as its computation and
//! repeats exactly for the same seed; the JSON summary's `digest` says so.

use std::process::ExitCode;
use std::time::{Duration, Instant};

use anyhow::Context;
use serde_json::{Value as Json, json};
use spoac_group::{ChildProcess, Launch, ReadyWhen};
use spoac_ipc_schema::docs::{SimRequest, SimResponse};
use spoac_ipc_schema::keys;
use spoac_ipc_schema::{
    ActionOutcome, CeaCommand, CeaEvent, CeaEventKind, ClockKind, ClockTick, LoopStats, PlannerEvent, PlannerEventKind,
    Role, TopicSubscriber, Transport, services,
};
use spoac_roles::sim::SimControl;
use spoac_sim::GroundTruth;

use super::world_check::WorldCheck;

use spoac_executive::rt::monotonic_ns;

use super::digest::Digest;
use super::goal::{GoalArgs, fetch_scenario, goal_formula, send_goal};
use super::handoff_latency::HandoffLatency;

/// Arguments of `spoac run`.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// Process group (default: a fresh one per run, so runs never interfere).
    #[arg(long, env = "SPOAC_GROUP")]
    pub group: Option<String>,
    /// Simulator seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Initial layout: make-drink, holding-cup, stacked or combined.
    #[arg(long, default_value = "make-drink")]
    pub layout: String,
    /// Faults injected by the simulator, e.g. `move:cup1:Sideboard@20s,slip@40s`.
    #[arg(long, default_value = "")]
    pub faults: String,
    /// Object for `$CUP` (default: cup1; with the stacked layouts use --bind).
    #[arg(long, default_value = "cup1")]
    pub cup: String,
    /// Object for `$JUICE`.
    #[arg(long, default_value = "applejuice")]
    pub juice: String,
    /// Goal template of the scenario (default: its first, make-drink).
    #[arg(long)]
    pub goal: Option<String>,
    /// Other placeholders as NAME=object (repeatable), e.g. `CUP2=cup2`.
    #[arg(long = "bind", value_name = "NAME=OBJECT")]
    pub bind: Vec<String>,
    /// Extra goal conjuncts in PKS, e.g. `K(objLocation(cup2, Sideboard))`.
    #[arg(long = "also")]
    pub also: Vec<String>,
    /// Monitor policy of the planner.
    #[arg(long, value_enum, default_value = "preconds-true")]
    pub policy: super::PolicyArg,
    /// Give up after this many seconds.
    #[arg(long, default_value_t = 400.0)]
    pub timeout_s: f64,
    /// Output: text (progress and summary) or json (one summary object on stdout).
    #[arg(long, value_enum, default_value_t)]
    pub format: super::Format,
    /// Do not ask for SCHED_FIFO in the executive.
    #[arg(long)]
    pub no_realtime: bool,
    /// A fact the operator tells the robot at start-up, e.g. `inHand(cup1, rightHand)`
    /// (repeatable). With `--layout holding-cup` and none given, the robot is told
    /// what its right hand holds (`inHand(cup1, rightHand)`, `!handEmpty(rightHand)`,
    /// `isObject(cup1)`): nothing it senses says which object that is.
    #[arg(long = "assume", value_name = "FACT")]
    pub assume: Vec<String>,
    /// A background fact of the scenario the robot may not assume (repeatable),
    /// e.g. `objOpen(Fridge)` with `--layout door=open`: the robot does not know
    /// whether the fridge was left open, looks (`check-door`) and follows the
    /// plan's branch for what it sees.
    #[arg(long = "unknown", value_name = "FACT")]
    pub unknown: Vec<String>,
    /// Baseline for the handoff figures: the executive does not fetch configurations ahead.
    #[arg(long)]
    pub no_prefetch: bool,
    /// Record every service of the group into this MCAP file (`spoac inspect`, Foxglove).
    #[arg(long, value_name = "FILE.mcap")]
    pub record: Option<std::path::PathBuf>,
    /// Keep every OAC that ends in this episode file (SQLite; `spoac episodes stats`),
    /// and let the planner prefer what has worked in the episodes it holds.
    #[arg(long, value_name = "FILE")]
    pub episodes: Option<std::path::PathBuf>,
    /// The planner's step costs with `--episodes`: `episodes` (learn from them) or `off`.
    #[arg(long, value_enum, default_value_t = super::planner::StepCostsArg::Episodes, requires = "episodes")]
    pub step_costs: super::planner::StepCostsArg,
    #[command(flatten)]
    pub clock: super::ClockArg,
}

/// What the operator tells the robot at the start of a layout when `--assume` is not given.
pub fn operator_assumptions(layout: &str) -> Vec<String> {
    match layout {
        "holding-cup" => {
            ["inHand(cup1, rightHand)", "!handEmpty(rightHand)", "isObject(cup1)"].map(str::to_owned).to_vec()
        }
        _ => Vec::new(),
    }
}

fn stats_json(stats: &LoopStats) -> Json {
    json!({
        "ticks": stats.ticks,
        "loop_allocations": stats.loop_allocations,
        "missed_deadlines": stats.missed_deadlines,
        "overruns": stats.overruns,
        "tick_us": { "p50": stats.tick_ns_p50 as f64 / 1e3, "p99": stats.tick_ns_p99 as f64 / 1e3, "max": stats.tick_ns_max as f64 / 1e3 },
        "lateness_us": {
            "p50": stats.lateness_ns_p50 as f64 / 1e3, "p99": stats.lateness_ns_p99 as f64 / 1e3,
            "p999": stats.lateness_ns_p999 as f64 / 1e3, "max": stats.lateness_ns_max as f64 / 1e3
        },
        "realtime_scheduling": stats.realtime_scheduling,
    })
}

/// Runs `spoac run`.
pub fn run(args: RunArgs) -> anyhow::Result<ExitCode> {
    let say = Say { text: args.format == super::Format::Text };
    let group = args.group.clone().unwrap_or_else(|| format!("run-{}", std::process::id()));
    spoac_ipc_schema::validate_group(&group)?;
    let assumptions = if args.assume.is_empty() { operator_assumptions(&args.layout) } else { args.assume.clone() };
    for fact in &assumptions {
        // Checked here so that a typo is reported before any process starts.
        spoac_executive::assume::parse_assumption(fact)?;
    }
    for fact in &args.unknown {
        // The syntax here; whether the scenario assumes it, in the planner.
        spoac_roles::planner::DefaultFact::parse(fact).map_err(spoac_roles::planner::UnknownFactError::Malformed)?;
    }
    let started = Instant::now();
    let mut group_processes = GroupProcesses::start(&args, &group, &assumptions)?;

    let transport = Transport::open(&group, Role::Cli)?;
    let clock = args.clock.clock;
    let mut watch = Watch::open(&transport, started, say, clock)?;
    let formula = task_goal(&transport, &args, &group)?;
    say.line(format!(
        "spoac run: group {group}, layout {}, seed {}, faults {:?}{}",
        args.layout,
        args.seed,
        args.faults,
        // The wall clock is the default and the line stays what it was.
        if clock == ClockKind::Virtual { ", virtual clock" } else { "" }
    ));
    say.line(format!("goal: {}", one_line(&formula)));
    watch.handoff.goal_sent(monotonic_ns());
    send_goal(&transport, &formula, true, Duration::from_secs(30))?;
    if clock == ClockKind::Virtual {
        // The goal is set: now let time run (it was held at tick 0 so far).
        match SimControl::open(&transport)?.ask(&SimRequest::StartClock, Duration::from_secs(10))? {
            SimResponse::Done { .. } => {}
            other => anyhow::bail!("the sim did not start its clock: {other:?}"),
        }
    }

    let deadline = started + Duration::from_secs_f64(args.timeout_s);
    let fail_reason = watch.until_done(&mut group_processes, deadline, args.timeout_s);
    // Let the last motor commands settle, then read the world's ground truth.
    std::thread::sleep(Duration::from_millis(300));
    let ended = group_processes.stop();
    let world = match &ended.truth {
        Some(truth) => super::world_check::check_goal(truth, &formula)
            .unwrap_or_else(|e| WorldCheck { unchecked: vec![format!("the goal ({e})")], ..WorldCheck::default() }),
        None => WorldCheck {
            problems: vec!["the simulator's ground truth was not available".to_owned()],
            ..WorldCheck::default()
        },
    };
    let failure = fail_reason.or_else(|| {
        (!world.problems.is_empty())
            .then(|| format!("the planner believes the goal holds, but {}", world.problems.join("; ")))
    });
    let summary =
        Summary { args: &args, group: &group, formula: &formula, watch: &watch, ended: &ended, world: &world, failure };
    if say.text {
        summary.print(started.elapsed().as_secs_f64());
    } else {
        println!("{}", summary.to_json(started.elapsed().as_secs_f64()));
    }
    Ok(if summary.failure.is_none() { ExitCode::SUCCESS } else { ExitCode::from(1) })
}

/// Progress lines, printed only in text mode.
#[derive(Debug, Clone, Copy)]
struct Say {
    text: bool,
}

impl Say {
    fn line(self, line: String) {
        if self.text {
            println!("{line}");
        }
    }
}

fn one_line(text: &str) -> String {
    text.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// The four role processes of the run's group, started in order, each once the
/// one before printed its ready line; stopped in reverse order (and on drop).
struct GroupProcesses {
    recorder: Option<ChildProcess>,
    ltm: ChildProcess,
    sim: ChildProcess,
    executive: ChildProcess,
    planner: ChildProcess,
}

/// What the processes said when they stopped.
struct Ended {
    truth: Option<GroundTruth>,
    loop_stats: Option<Json>,
}

impl GroupProcesses {
    fn start(args: &RunArgs, group: &str, assumptions: &[String]) -> anyhow::Result<GroupProcesses> {
        let g = vec!["--group".to_owned(), group.to_owned()];
        // The recorder first, so that it sees the group from its first message.
        let recorder = match &args.record {
            Some(path) => {
                let mut recorder_args = g.clone();
                recorder_args.extend(["--output".into(), path.display().to_string()]);
                recorder_args.extend(["--clock".into(), args.clock.clock.to_string()]);
                Some(start_role("record", &recorder_args)?)
            }
            None => None,
        };
        let mut ltm_args = g.clone();
        if let Some(path) = &args.episodes {
            ltm_args.extend(["--episodes".into(), path.display().to_string()]);
        }
        let ltm = start_role("ltm", &ltm_args)?;
        let mut sim_args = g.clone();
        sim_args.extend(["--seed".into(), args.seed.to_string(), "--layout".into(), args.layout.clone()]);
        if !args.faults.is_empty() {
            sim_args.extend(["--faults".into(), args.faults.clone()]);
        }
        let clock = vec!["--clock".to_owned(), args.clock.clock.to_string()];
        sim_args.extend(clock.iter().cloned());
        if args.clock.clock == ClockKind::Virtual {
            sim_args.push("--hold".into());
        }
        let sim = start_role("sim", &sim_args)?;
        let mut executive_args = g.clone();
        executive_args.extend(clock.iter().cloned());
        executive_args.push("--json".into());
        for fact in assumptions {
            executive_args.extend(["--assume".into(), fact.clone()]);
        }
        if args.no_prefetch {
            executive_args.push("--no-prefetch".into());
        }
        if args.no_realtime {
            executive_args.push("--no-realtime".into());
        }
        let executive = start_role("executive", &executive_args)?;
        let mut planner_args = g;
        planner_args.extend(clock);
        planner_args.extend(["--policy".into(), args.policy.0.name().into()]);
        if args.step_costs == super::planner::StepCostsArg::Off {
            planner_args.extend(["--step-costs".into(), "off".into()]);
        }
        for fact in &args.unknown {
            planner_args.extend(["--unknown".into(), fact.clone()]);
        }
        let planner = start_role("planner", &planner_args)?;
        Ok(GroupProcesses { recorder, ltm, sim, executive, planner })
    }

    /// The first process that exited, with its exit status.
    fn exited(&mut self) -> Option<String> {
        [&mut self.ltm, &mut self.sim, &mut self.executive, &mut self.planner]
            .into_iter()
            .chain(self.recorder.as_mut())
            .find_map(|child| child.try_exit().map(|exit| format!("{} exited during the run ({exit})", child.name())))
    }

    /// Stops the group in reverse order and reads the sim's ground truth and the
    /// executive's statistics from their last JSON lines.
    fn stop(mut self) -> Ended {
        self.planner.stop(STOP_GRACE);
        let executive_lines = self.executive.stop(STOP_GRACE).lines;
        let sim_lines = self.sim.stop(STOP_GRACE).lines;
        self.ltm.stop(STOP_GRACE);
        if let Some(recorder) = self.recorder.as_mut() {
            recorder.stop(RECORDER_STOP_GRACE);
        }
        let last_json = |lines: &[String]| lines.iter().rev().find(|l| l.starts_with('{')).cloned();
        Ended {
            truth: last_json(&sim_lines).and_then(|l| serde_json::from_str(&l).ok()),
            loop_stats: last_json(&executive_lines).and_then(|l| serde_json::from_str(&l).ok()),
        }
    }
}

/// How long a role may take to print its ready line.
const READY_TIMEOUT: Duration = Duration::from_secs(30);
/// How long a role may take to stop after the stop request, before SIGKILL.
const STOP_GRACE: Duration = Duration::from_secs(3);
/// The recorder writes its last chunk and the file's summary when it stops.
const RECORDER_STOP_GRACE: Duration = Duration::from_secs(15);

/// Starts `spoac <role> <args>` and waits for its ready line.
fn start_role(role: &str, args: &[String]) -> anyhow::Result<ChildProcess> {
    let mut child = Launch::role(role)?.args(args).spawn()?;
    child.wait_ready(&ReadyWhen::role(role), READY_TIMEOUT)?;
    Ok(child)
}

/// The goal formula of the run: the scenario's goal template bound to the
/// objects of the arguments, with any `--also` conjuncts; checked before it is sent.
fn task_goal(transport: &Transport, args: &RunArgs, group: &str) -> anyhow::Result<String> {
    let scenario = fetch_scenario(transport, "make-drink", Duration::from_secs(10))?;
    let goal_args = GoalArgs {
        group: super::GroupArg { group: group.to_owned() },
        scenario: scenario.name.clone(),
        goal: args.goal.clone(),
        cup: Some(args.cup.clone()),
        juice: Some(args.juice.clone()),
        bind: args.bind.clone(),
        text: None,
        formula: None,
        wait: false,
        timeout_s: 0.0,
        no_start: false,
    };
    let mut formula = goal_formula(&scenario, &goal_args)?;
    for extra in &args.also {
        formula = format!("{formula} & {extra}");
    }
    spoac_planner::pks::parse_formula(&formula).with_context(|| format!("goal {formula:?}"))?;
    Ok(formula)
}

/// What the run saw on the group's event streams.
struct Watch {
    plan_events: TopicSubscriber<PlannerEvent>,
    cea_events: TopicSubscriber<CeaEvent>,
    cea_commands: TopicSubscriber<CeaCommand>,
    cea_stats: TopicSubscriber<LoopStats>,
    /// Virtual time: the sim's clock, for the timeout and the speed.
    clock_ticks: Option<TopicSubscriber<ClockTick>>,
    /// Virtual time of the newest tick seen (ns).
    virtual_now_ns: u64,
    /// Virtual time the planner reported the goal reached at (ns).
    reached_ns: Option<u64>,
    /// The decision stream, for the digest.
    seen_events: Vec<CeaEvent>,
    seen_commands: Vec<CeaCommand>,
    seen_planner_events: Vec<PlannerEvent>,
    started: Instant,
    say: Say,
    handoff: HandoffLatency,
    plans: Vec<String>,
    replans: Vec<Json>,
    actions: Vec<Json>,
    unreachable: Option<String>,
    reached: bool,
    latest_stats: Option<LoopStats>,
}

impl Watch {
    fn open(transport: &Transport, started: Instant, say: Say, clock: ClockKind) -> anyhow::Result<Watch> {
        Ok(Watch {
            plan_events: transport.subscriber(&services::PLAN_EVENTS)?,
            cea_events: transport.subscriber(&services::CEA_EVENTS)?,
            cea_commands: transport.subscriber(&services::CEA_COMMANDS)?,
            cea_stats: transport.subscriber(&services::CEA_STATS)?,
            clock_ticks: match clock {
                ClockKind::Virtual => Some(transport.subscriber(&services::CLOCK_TICK)?),
                ClockKind::Wall => None,
            },
            virtual_now_ns: 0,
            reached_ns: None,
            seen_events: Vec::new(),
            seen_commands: Vec::new(),
            seen_planner_events: Vec::new(),
            started,
            say,
            handoff: HandoffLatency::new(keys::TICK_NS),
            plans: Vec::new(),
            replans: Vec::new(),
            actions: Vec::new(),
            unreachable: None,
            reached: false,
            latest_stats: None,
        })
    }

    /// Follows the streams until the planner reports the goal reached (`None`),
    /// or returns why the run failed: the timeout or a process that exited.
    /// On virtual time the timeout counts virtual seconds (and, so that a group
    /// that stopped ticking still ends, wall seconds too).
    fn until_done(&mut self, processes: &mut GroupProcesses, deadline: Instant, timeout_s: f64) -> Option<String> {
        let virtual_timeout_ns = (timeout_s * 1e9) as u64;
        loop {
            let virtual_out = self.clock_ticks.is_some() && self.virtual_now_ns >= virtual_timeout_ns;
            if Instant::now() >= deadline || virtual_out {
                let last = self.unreachable.as_ref().map(|u| format!("; the planner last said: {u}"));
                let clock = if virtual_out { " of virtual time" } else { "" };
                return Some(format!("timed out after {timeout_s:.0} s{clock}{}", last.unwrap_or_default()));
            }
            if let Some(exited) = processes.exited() {
                return Some(exited);
            }
            // Virtual time runs fast: look often, so that no buffer overflows.
            let wait = if self.clock_ticks.is_some() { Duration::from_millis(2) } else { Duration::from_millis(20) };
            let _ = self.plan_events.wait(wait);
            self.drain();
            if self.reached {
                // What the planner decided with the goal is in the buffers by now.
                self.drain();
                return None;
            }
        }
    }

    fn drain(&mut self) {
        while let Ok(Some(event)) = self.plan_events.receive() {
            self.seen_planner_events.push(*event);
            self.on_planner_event(&event);
        }
        while let Ok(Some(event)) = self.cea_events.receive() {
            self.seen_events.push(*event);
            self.on_cea_event(&event);
        }
        while let Ok(Some(command)) = self.cea_commands.receive() {
            self.seen_commands.push(*command);
        }
        while let Ok(Some(stats)) = self.cea_stats.receive() {
            self.latest_stats = Some(*stats);
        }
        if let Some(ticks) = &self.clock_ticks
            && let Ok(Some(tick)) = ticks.latest()
        {
            self.virtual_now_ns = self.virtual_now_ns.max(tick.now_ns);
        }
    }

    /// The digest of what was decided up to the goal: planner events up to
    /// `GoalReached`, the executive's events up to the virtual time of the
    /// snapshot it was judged on, and the commands sent until then.
    fn digest(&self) -> Digest {
        let mut digest = Digest::default();
        let mut planner_events = self.seen_planner_events.iter();
        for event in planner_events.by_ref() {
            digest.planner_event(event);
            if event.kind == PlannerEventKind::GoalReached {
                break;
            }
        }
        let cut = self.reached_ns.filter(|_| self.clock_ticks.is_some()).unwrap_or(u64::MAX);
        for event in self.seen_events.iter().filter(|e| e.timestamp_ns <= cut) {
            digest.cea_event(event);
        }
        for command in &self.seen_commands {
            digest.cea_command(command);
        }
        digest
    }

    /// Seconds into the run: wall seconds, or virtual seconds of a stamp.
    fn seconds(&self, stamp_ns: u64) -> f64 {
        if self.clock_ticks.is_some() { stamp_ns as f64 / 1e9 } else { self.started.elapsed().as_secs_f64() }
    }

    fn on_planner_event(&mut self, event: &PlannerEvent) {
        let say = self.say;
        let wall = self.clock_ticks.is_none();
        match event.kind {
            // The hand-over figures compare wall-clock stamps: not on virtual time.
            PlannerEventKind::GoalSet if wall => self.handoff.goal_received(event.timestamp_ns),
            PlannerEventKind::PlanFound => {
                if wall {
                    self.handoff.plan_found(event.timestamp_ns);
                }
                let steps: Vec<&str> = event.text.as_str().split("; ").collect();
                say.line(format!("plan ({} steps, found in {:.2} ms):", steps.len(), event.search_ns as f64 / 1e6));
                for (i, step) in steps.iter().enumerate() {
                    say.line(format!("  {:>2}. {step}", i + 1));
                }
                self.plans.push(event.text.as_str().to_owned());
                self.unreachable = None;
            }
            PlannerEventKind::Replanned => {
                say.line(format!("replan #{}: {}", event.replans, event.text));
                self.replans.push(json!({ "replan": event.replans, "cause": event.text.as_str() }));
            }
            PlannerEventKind::GoalUnreachable => {
                if self.unreachable.is_none() {
                    say.line(format!(
                        "planner: goal not reachable yet ({}); the robot explores or waits",
                        short(event.text.as_str())
                    ));
                }
                self.unreachable = Some(event.text.as_str().to_owned());
            }
            PlannerEventKind::GoalReached => {
                say.line(format!("planner: {}", one_line(event.text.as_str())));
                self.reached = true;
                self.reached_ns = Some(event.timestamp_ns);
            }
            _ => {}
        }
    }

    fn on_cea_event(&mut self, event: &CeaEvent) {
        if self.clock_ticks.is_none() {
            self.handoff.event(event);
        }
        let elapsed = self.seconds(event.timestamp_ns);
        match event.kind {
            CeaEventKind::ActionStarted => self.say.line(format!("[{elapsed:6.1} s] start  {}", event.action)),
            CeaEventKind::ActionFinished | CeaEventKind::ActionStopped => {
                let succeeded = event.outcome == ActionOutcome::Succeeded;
                let outcome = if succeeded {
                    "done".to_owned()
                } else {
                    format!("{:?} ({})", event.outcome, event.reason).to_lowercase()
                };
                self.say.line(format!(
                    "[{elapsed:6.1} s] {:<6} {}",
                    if succeeded { "done" } else { "ended" },
                    event.action
                ));
                self.actions
                    .push(json!({ "action": event.action.to_string(), "outcome": outcome, "tick": event.tick }));
            }
            _ => {}
        }
    }
}

/// The run's result, as text or as one JSON object.
struct Summary<'a> {
    args: &'a RunArgs,
    group: &'a str,
    formula: &'a str,
    watch: &'a Watch,
    ended: &'a Ended,
    /// Each goal conjunct against the sim's ground truth.
    world: &'a WorldCheck,
    failure: Option<String>,
}

impl Summary<'_> {
    fn to_json(&self, elapsed_s: f64) -> Json {
        let watch = self.watch;
        json!({
            "goal_achieved": self.failure.is_none(),
            "failure": self.failure,
            "group": self.group,
            "layout": self.args.layout,
            "seed": self.args.seed,
            "faults": self.args.faults,
            "goal": one_line(self.formula),
            "plan": watch.plans.last(),
            "plans": watch.plans,
            "actions_executed": watch.actions,
            "replans": watch.replans,
            "elapsed_s": elapsed_s,
            "clock": self.args.clock.clock.as_str(),
            "virtual_s": self.virtual_s(),
            "faster_than_real_time": self.virtual_s().map(|v| v / elapsed_s),
            "digest": watch.digest().to_json(),
            "handoff": (watch.clock_ticks.is_none()).then(|| watch.handoff.to_json()),
            "loop": self.ended.loop_stats.clone().or_else(|| watch.latest_stats.as_ref().map(stats_json)),
            "world": self.ended.truth,
            "world_check": self.world.to_json(),
            "recording": self.args.record,
        })
    }

    /// Virtual seconds to the goal (or to the end), on virtual time.
    fn virtual_s(&self) -> Option<f64> {
        let watch = self.watch;
        watch.clock_ticks.as_ref()?;
        Some(watch.reached_ns.unwrap_or(watch.virtual_now_ns) as f64 / 1e9)
    }

    fn print(&self, elapsed_s: f64) {
        let watch = self.watch;
        println!("--- summary ---");
        let took = match self.virtual_s() {
            Some(v) => format!("{v:.1} s of virtual time ({elapsed_s:.1} s wall, {:.1}x real time)", v / elapsed_s),
            None => format!("{elapsed_s:.1} s"),
        };
        let world = self.world;
        let conjuncts = world.held.len() + world.problems.len() + world.unchecked.len();
        match &self.failure {
            None if world.unchecked.is_empty() => {
                println!("goal achieved in the simulated world in {took} (each of its {conjuncts} conjuncts checked)")
            }
            None => {
                println!(
                    "goal achieved in {took}: {} of its {conjuncts} conjuncts checked in the simulated world",
                    world.held.len()
                );
                for unchecked in &world.unchecked {
                    println!("  not checked, on the planner's word: {unchecked}");
                }
            }
            Some(reason) => println!("goal NOT achieved: {reason}"),
        }
        println!("actions executed: {}, replans: {}", watch.actions.len(), watch.replans.len());
        for replan in &watch.replans {
            println!("  replan {}: {}", replan["replan"], replan["cause"].as_str().unwrap_or(""));
        }
        if watch.clock_ticks.is_none() {
            println!("{}", watch.handoff.line());
        } else {
            println!("decision digest: {}", watch.digest().hex());
        }
        let Some(stats) = &self.ended.loop_stats else { return };
        let counters = &stats["counters"];
        println!(
            "configurations fetched ahead: {} of {} OAC starts; LTM waits {}, dropped commands {}, dropped events {}",
            counters["prefetch_hits"],
            counters["prefetch_hits"].as_u64().unwrap_or(0) + counters["prefetch_misses"].as_u64().unwrap_or(0),
            counters["ltm_waits"],
            counters["commands_dropped"],
            counters["events_dropped"],
        );
        let us = |v: &Json| v.as_f64().unwrap_or(0.0) / 1e3;
        println!(
            "executive loop: {} ticks, {} loop allocations and {} frees, {} missed deadlines, tick p99 {:.0} us, wake-up lateness p50 {:.0} us / p99 {:.0} us / p99.9 {:.0} us",
            stats["ticks"],
            stats["loop_allocations"],
            stats["loop_frees"],
            stats["missed_deadlines"],
            us(&stats["tick_ns"]["p99"]),
            us(&stats["lateness_ns"]["p50"]),
            us(&stats["lateness_ns"]["p99"]),
            us(&stats["lateness_ns"]["p999"]),
        );
    }
}

fn short(text: &str) -> &str {
    match text.find(':') {
        Some(i) => &text[..i],
        None => text,
    }
}
