//! `spoac run`: the main job — the make-drink scenario end to end.
//!
//! Starts `spoac ltm`, `spoac sim`, `spoac executive` and `spoac planner` as
//! separate processes of a fresh process group, gives the make-drink goal, shows
//! the plan and each action as it runs, and ends when the planner reports the
//! goal reached — then checks the goal in the *simulated world* (the sim's ground
//! truth), not only in the planner's belief. Exit 0 when the world agrees, 1 when
//! the goal was not reached (with the reason), 2 on bad input or a process that
//! failed to start.

use std::io::{BufRead, BufReader};
use std::process::{Child, ChildStdout, Command, ExitCode, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use serde_json::{Value as Json, json};
use spoac_ipc_schema::call::find_calls;
use spoac_ipc_schema::keys::{self, ids};
use spoac_ipc_schema::{ActionOutcome, CeaEventKind, LoopStats, PlannerEventKind, Role, Transport, services};
use spoac_sim::GroundTruth;

use spoac_executive::rt::monotonic_ns;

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
    /// Baseline for the handoff figures: the executive does not fetch configurations ahead.
    #[arg(long)]
    pub no_prefetch: bool,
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

/// A child process of the group; killed on drop.
struct Role_ {
    name: &'static str,
    child: Child,
    lines: mpsc::Receiver<String>,
}

impl Role_ {
    fn spawn(name: &'static str, args: &[String]) -> anyhow::Result<Role_> {
        let exe = std::env::current_exe().context("locate the spoac binary")?;
        let mut child = Command::new(exe)
            .arg(name)
            .args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .with_context(|| format!("start spoac {name}"))?;
        let stdout = child.stdout.take().context("child stdout")?;
        let (tx, rx) = mpsc::channel();
        std::thread::spawn(move || forward_lines(stdout, tx));
        Ok(Role_ { name, child, lines: rx })
    }

    /// Waits for a stdout line containing `marker`.
    fn wait_for(&mut self, marker: &str, timeout: Duration) -> anyhow::Result<String> {
        let deadline = Instant::now() + timeout;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.lines.recv_timeout(left) {
                Ok(line) if line.contains(marker) => return Ok(line),
                Ok(_) => {}
                Err(mpsc::RecvTimeoutError::Timeout) => {
                    bail!("spoac {} did not say {marker:?} within {timeout:?}", self.name)
                }
                Err(mpsc::RecvTimeoutError::Disconnected) => {
                    let status = self.child.wait().ok();
                    bail!("spoac {} exited before it was ready ({status:?})", self.name)
                }
            }
        }
    }

    fn terminate(&mut self) {
        if self.child.try_wait().ok().flatten().is_none() {
            // SAFETY: plain syscall on our own child's pid.
            unsafe { libc::kill(self.child.id() as libc::pid_t, libc::SIGTERM) };
        }
    }

    /// SIGTERM, then wait up to `grace` (then SIGKILL); returns the stdout lines after `marker`.
    fn stop(&mut self, grace: Duration) -> Vec<String> {
        self.terminate();
        let deadline = Instant::now() + grace;
        while self.child.try_wait().ok().flatten().is_none() {
            if Instant::now() >= deadline {
                let _ = self.child.kill();
                let _ = self.child.wait();
                break;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let mut lines = Vec::new();
        while let Ok(line) = self.lines.recv_timeout(Duration::from_millis(200)) {
            lines.push(line);
        }
        lines
    }
}

impl Drop for Role_ {
    fn drop(&mut self) {
        if self.child.try_wait().ok().flatten().is_none() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

fn forward_lines(stdout: ChildStdout, tx: mpsc::Sender<String>) {
    for line in BufReader::new(stdout).lines() {
        let Ok(line) = line else { break };
        if tx.send(line).is_err() {
            break;
        }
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
    let text = args.format == super::Format::Text;
    let group = args.group.clone().unwrap_or_else(|| format!("run-{}", std::process::id()));
    spoac_ipc_schema::validate_group(&group)?;
    let say = |line: String| {
        if text {
            println!("{line}");
        }
    };
    let assumptions = if args.assume.is_empty() { operator_assumptions(&args.layout) } else { args.assume.clone() };
    for fact in &assumptions {
        // Checked here so that a typo is reported before any process starts.
        spoac_executive::assume::parse_assumption(fact)?;
    }
    let started = Instant::now();
    let g = vec!["--group".to_owned(), group.clone()];
    let mut ltm = Role_::spawn("ltm", &g)?;
    ltm.wait_for("ltm ready", Duration::from_secs(30))?;
    let mut sim_args = g.clone();
    sim_args.extend(["--seed".into(), args.seed.to_string(), "--layout".into(), args.layout.clone()]);
    if !args.faults.is_empty() {
        sim_args.extend(["--faults".into(), args.faults.clone()]);
    }
    let mut sim = Role_::spawn("sim", &sim_args)?;
    sim.wait_for("sim ready", Duration::from_secs(30))?;
    let mut executive_args = g.clone();
    executive_args.push("--json".into());
    for fact in &assumptions {
        executive_args.extend(["--assume".into(), fact.clone()]);
    }
    if args.no_prefetch {
        executive_args.push("--no-prefetch".into());
    }
    if args.no_realtime {
        executive_args.push("--no-realtime".into());
    }
    let mut executive = Role_::spawn("executive", &executive_args)?;
    let mut planner_args = g.clone();
    planner_args.extend(["--policy".into(), args.policy.0.name().into()]);
    let mut planner = Role_::spawn("planner", &planner_args)?;
    planner.wait_for("planner ready", Duration::from_secs(30))?;

    let transport = Transport::open(&group, Role::Cli)?;
    let plan_events = transport.subscriber(&services::PLAN_EVENTS)?;
    let cea_events = transport.subscriber(&services::CEA_EVENTS)?;
    let cea_stats = transport.subscriber(&services::CEA_STATS)?;
    let scenario = fetch_scenario(&transport, "make-drink", Duration::from_secs(10))?;
    let goal_args = GoalArgs {
        group: super::GroupArg { group: group.clone() },
        scenario: scenario.name.clone(),
        goal: args.goal.clone(),
        cup: Some(args.cup.clone()),
        juice: Some(args.juice.clone()),
        bind: args.bind.clone(),
        text: None,
        no_start: false,
    };
    let mut formula = goal_formula(&scenario, &goal_args)?;
    for extra in &args.also {
        formula = format!("{formula} & {extra}");
    }
    spoac_planner::pks::parse_formula(&formula).with_context(|| format!("goal {formula:?}"))?;
    say(format!("spoac run: group {group}, layout {}, seed {}, faults {:?}", args.layout, args.seed, args.faults));
    say(format!("goal: {}", formula.split_whitespace().collect::<Vec<_>>().join(" ")));
    let mut handoff = HandoffLatency::new(spoac_roles::executive::DEFAULT_PERIOD_NS);
    handoff.goal_sent(monotonic_ns());
    send_goal(&transport, &formula, true, Duration::from_secs(30))?;

    let mut plans: Vec<String> = Vec::new();
    let mut replans: Vec<Json> = Vec::new();
    let mut actions: Vec<Json> = Vec::new();
    let mut unreachable: Option<String> = None;
    let mut reached = false;
    let mut latest_stats: Option<LoopStats> = None;
    let deadline = started + Duration::from_secs_f64(args.timeout_s);
    let fail_reason = loop {
        if Instant::now() >= deadline {
            break Some(format!(
                "timed out after {:.0} s{}",
                args.timeout_s,
                unreachable.as_ref().map(|u| format!("; the planner last said: {u}")).unwrap_or_default()
            ));
        }
        if let Some(status) = [&mut ltm, &mut sim, &mut executive, &mut planner]
            .into_iter()
            .find_map(|r| r.child.try_wait().ok().flatten().map(|s| (r.name, s)))
        {
            break Some(format!("spoac {} exited during the run ({})", status.0, status.1));
        }
        let _ = plan_events.wait(Duration::from_millis(20));
        while let Ok(Some(event)) = plan_events.receive() {
            match event.kind {
                PlannerEventKind::GoalSet => handoff.goal_received(event.timestamp_ns),
                PlannerEventKind::PlanFound => {
                    handoff.plan_found(event.timestamp_ns);
                    let steps: Vec<&str> = event.text.as_str().split("; ").collect();
                    say(format!("plan ({} steps, found in {:.2} ms):", steps.len(), event.search_ns as f64 / 1e6));
                    for (i, step) in steps.iter().enumerate() {
                        say(format!("  {:>2}. {step}", i + 1));
                    }
                    plans.push(event.text.as_str().to_owned());
                    unreachable = None;
                }
                PlannerEventKind::Replanned => {
                    say(format!("replan #{}: {}", event.replans, event.text));
                    replans.push(json!({ "replan": event.replans, "cause": event.text.as_str() }));
                }
                PlannerEventKind::GoalUnreachable => {
                    if unreachable.is_none() {
                        say(format!(
                            "planner: goal not reachable yet ({}); the robot explores or waits",
                            short(event.text.as_str())
                        ));
                    }
                    unreachable = Some(event.text.as_str().to_owned());
                }
                PlannerEventKind::GoalReached => {
                    say(format!("planner: {}", event.text.as_str().split_whitespace().collect::<Vec<_>>().join(" ")));
                    reached = true;
                }
                _ => {}
            }
        }
        while let Ok(Some(event)) = cea_events.receive() {
            handoff.event(&event);
            let elapsed = started.elapsed().as_secs_f64();
            match event.kind {
                CeaEventKind::ActionStarted => say(format!("[{elapsed:6.1} s] start  {}", event.action)),
                CeaEventKind::ActionFinished | CeaEventKind::ActionStopped => {
                    let outcome = match event.outcome {
                        ActionOutcome::Succeeded => "done".to_owned(),
                        other => format!("{other:?} ({})", event.reason).to_lowercase(),
                    };
                    say(format!(
                        "[{elapsed:6.1} s] {:<6} {}",
                        if event.outcome == ActionOutcome::Succeeded { "done" } else { "ended" },
                        event.action
                    ));
                    actions.push(json!({
                        "action": event.action.to_string(),
                        "outcome": outcome,
                        "tick": event.tick,
                    }));
                }
                _ => {}
            }
        }
        while let Ok(Some(stats)) = cea_stats.receive() {
            latest_stats = Some(*stats);
        }
        if reached {
            break None;
        }
    };
    // Let the last motor commands settle, then read the world's ground truth.
    std::thread::sleep(Duration::from_millis(300));
    planner.stop(Duration::from_secs(3));
    let executive_lines = executive.stop(Duration::from_secs(3));
    let sim_lines = sim.stop(Duration::from_secs(3));
    let _ = ltm.stop(Duration::from_secs(3));
    let truth: Option<GroundTruth> =
        sim_lines.iter().rev().find(|l| l.starts_with('{')).and_then(|l| serde_json::from_str(l).ok());
    let loop_stats: Option<Json> =
        executive_lines.iter().rev().find(|l| l.starts_with('{')).and_then(|l| serde_json::from_str(l).ok());
    // Every object the goal wants on the sideboard is checked in the world.
    let mut objects: Vec<&str> = Vec::new();
    for atom in find_calls(&formula) {
        if let [object, location] = atom.args.as_slice()
            && atom.name == keys::OBJ_LOCATION
            && location.text == ids::SIDEBOARD
            && !objects.contains(&object.text)
        {
            objects.push(object.text);
        }
    }
    let world_problems = match &truth {
        Some(truth) => truth.delivery_problems(&objects, true),
        None => vec!["the simulator's ground truth was not available".to_owned()],
    };
    let failure = fail_reason.or_else(|| {
        (!world_problems.is_empty())
            .then(|| format!("the planner believes the goal holds, but {}", world_problems.join("; ")))
    });
    let elapsed = started.elapsed().as_secs_f64();
    let summary = json!({
        "goal_achieved": failure.is_none(),
        "failure": failure,
        "group": group,
        "layout": args.layout,
        "seed": args.seed,
        "faults": args.faults,
        "goal": formula.split_whitespace().collect::<Vec<_>>().join(" "),
        "plan": plans.last(),
        "plans": plans,
        "actions_executed": actions,
        "replans": replans,
        "elapsed_s": elapsed,
        "handoff": handoff.to_json(),
        "loop": loop_stats.clone().or_else(|| latest_stats.as_ref().map(stats_json)),
        "world": truth,
    });
    if text {
        println!("--- summary ---");
        match &failure {
            None => println!("goal achieved in the simulated world in {elapsed:.1} s"),
            Some(reason) => println!("goal NOT achieved: {reason}"),
        }
        println!("actions executed: {}, replans: {}", actions.len(), replans.len());
        for replan in &replans {
            println!("  replan {}: {}", replan["replan"], replan["cause"].as_str().unwrap_or(""));
        }
        println!("{}", handoff.line());
        if let Some(counters) = loop_stats.as_ref().map(|s| &s["counters"]) {
            println!(
                "configurations fetched ahead: {} of {} OAC starts; LTM waits {}, dropped commands {}, dropped events {}",
                counters["prefetch_hits"],
                counters["prefetch_hits"].as_u64().unwrap_or(0) + counters["prefetch_misses"].as_u64().unwrap_or(0),
                counters["ltm_waits"],
                counters["commands_dropped"],
                counters["events_dropped"],
            );
        }
        if let Some(stats) = &loop_stats {
            println!(
                "executive loop: {} ticks, {} loop allocations, {} missed deadlines, tick p99 {:.0} us, wake-up lateness p50 {:.0} us / p99 {:.0} us / p99.9 {:.0} us",
                stats["ticks"],
                stats["loop_allocations"],
                stats["missed_deadlines"],
                stats["tick_ns"]["p99"].as_f64().unwrap_or(0.0) / 1e3,
                stats["lateness_ns"]["p50"].as_f64().unwrap_or(0.0) / 1e3,
                stats["lateness_ns"]["p99"].as_f64().unwrap_or(0.0) / 1e3,
                stats["lateness_ns"]["p999"].as_f64().unwrap_or(0.0) / 1e3,
            );
        }
    } else {
        println!("{summary}");
    }
    Ok(if failure.is_none() { ExitCode::SUCCESS } else { ExitCode::from(1) })
}

fn short(text: &str) -> &str {
    match text.find(':') {
        Some(i) => &text[..i],
        None => text,
    }
}
