//! `spoac status [--group G] [--format json]`: what a running group is doing.
//!
//! Each process's pid, state and restarts come from the supervisor's state file;
//! the executive's current action, queue and loop statistics from `cea/info`; the
//! planner's state, goal, plan and replans from `plan/info`; its heartbeat
//! (`plan/alive`, which crosses a link) says whether the executive's snapshots
//! reach it; a link's `link/status` what it carries. A service that does
//! not answer within the timeout is reported as such (the rest is still shown).
//! Exit 0 when a supervisor or a service answered, 1 when nothing of the group did.

use std::process::ExitCode;
use std::time::Duration;

use serde_json::{Value as Json, json};
use spoac_ipc_schema::{
    CeaInfoQuery, CeaInfoRequest, CeaInfoResponse, LinkStatus, LoopStats, OacInstance, PlannerAlive, PlannerInfoQuery,
    PlannerInfoRequest, PlannerInfoResponse, PlannerState, Role, Transport, TransportError, services, wait_response,
};

use spoac_group::{GroupStatus, RunDir, unix_ms};

/// Arguments of `spoac status`.
#[derive(Debug, clap::Args)]
pub struct StatusArgs {
    #[command(flatten)]
    group: super::GroupArg,
    /// Output: text, or one JSON object on stdout.
    #[arg(long, value_enum, default_value_t)]
    format: super::Format,
    /// How long to wait for each service's answer, seconds.
    #[arg(long, default_value_t = 2.0)]
    timeout_s: f64,
}

/// The `*Info` answers of a group.
#[derive(Debug, Clone)]
pub struct InfoAnswers {
    /// `cea/info`, if the executive answered.
    pub cea: Option<CeaInfoResponse>,
    /// `plan/info`, if the planner answered.
    pub planner: Option<PlannerInfoResponse>,
    /// `link/status`, if a link runs on this host (asked by `spoac status`, not
    /// the monitor, which asks every frame).
    pub link: Option<LinkStatus>,
    /// The planner's newest heartbeat (`plan/alive`), from either host (asked
    /// by `spoac status`).
    pub heartbeat: Option<PlannerAlive>,
}

/// How long `spoac status` waits for a running link's `link/status` or a
/// planner's `plan/alive` (each comes once a second; a new subscriber gets the
/// newest at once on its own host, the next one from the other host).
const ONCE_A_SECOND_WAIT: Duration = Duration::from_millis(1500);

/// The newest sample of a once-a-second `topic`, if anything publishes it.
fn newest<T: core::fmt::Debug + Copy + spoac_ipc_schema::iceoryx2::prelude::ZeroCopySend + 'static>(
    transport: &Transport,
    topic: &services::Topic<T>,
) -> Result<Option<T>, TransportError> {
    let subscriber = transport.subscriber(topic)?;
    if subscriber.publishers() == 0 {
        return Ok(None);
    }
    let deadline = std::time::Instant::now() + ONCE_A_SECOND_WAIT;
    loop {
        if let Ok(Some(sample)) = subscriber.latest() {
            return Ok(Some(*sample.payload()));
        }
        if std::time::Instant::now() >= deadline {
            return Ok(None);
        }
        let _ = subscriber.wait(Duration::from_millis(50));
    }
}

/// Seconds since `ns` (this host's monotonic clock).
fn age_s(ns: u64) -> f64 {
    spoac_ipc_schema::monotonic_ns().saturating_sub(ns) as f64 / 1e9
}

/// A link's state as JSON.
fn link_json(status: &LinkStatus) -> Json {
    json!({
        "peers": status.peers,
        "status_age_s": age_s(status.timestamp_ns),
        "services": status.services().iter().map(|s| json!({
            "service": s.path.as_str(),
            "bridged": s.bridged != 0,
            "disputed": s.disputed != 0,
            "local_samples": s.local_samples,
            "remote_samples": s.remote_samples,
            "newest_remote_age_s": (s.newest_remote_ns != 0).then(|| age_s(s.newest_remote_ns)),
        })).collect::<Vec<_>>(),
    })
}

fn print_link(status: &LinkStatus) {
    println!(
        "link: {}; per service, samples from this host / from the other",
        if status.peers > 0 { "the other host is connected" } else { "the other host is NOT connected" }
    );
    for s in status.services() {
        let newest = match s.newest_remote_ns {
            0 => String::new(),
            ns => format!(", newest from the other host {:.1} s ago", age_s(ns)),
        };
        let state = match (s.disputed != 0, s.bridged != 0) {
            (true, _) => "DISPUTED",
            (false, true) => "bridged",
            (false, false) => "not bridged",
        };
        println!("  {:<14} {state:<11} {} / {}{newest}", s.path.as_str(), s.local_samples, s.remote_samples);
        if s.disputed != 0 {
            println!(
                "    the other host offers it with another payload type (another schema version): nothing crosses"
            );
        }
    }
}

fn print_heartbeat(h: &PlannerAlive) {
    let snapshots = match (h.snapshot_tick, h.snapshots_stale) {
        (0, _) => "no snapshot from the executive yet".to_owned(),
        (tick, true) => format!(
            "the executive's snapshots are STALE: the newest (tick {tick}) came {:.1} s ago",
            h.snapshot_age_ns as f64 / 1e9
        ),
        (tick, false) => format!("snapshots fresh (tick {tick}, {:.2} s old)", h.snapshot_age_ns as f64 / 1e9),
    };
    println!(
        "planner heartbeat (plan/alive): {}, {snapshots}; stale {} time(s) so far",
        if h.goal_active { "working on a goal" } else { "no goal" },
        h.stale_spells
    );
}

/// Asks `cea/info` and `plan/info` once each (both in flight together).
pub fn ask_infos(transport: &Transport, timeout: Duration) -> Result<InfoAnswers, TransportError> {
    let cea_client = transport.client(&services::CEA_INFO)?;
    let plan_client = transport.client(&services::PLAN_INFO)?;
    let cea_pending = cea_client.request(CeaInfoRequest { query: CeaInfoQuery::All }).ok();
    let plan_pending = plan_client.request(PlannerInfoRequest { query: PlannerInfoQuery::All, max: 32 }).ok();
    let cea = cea_pending.and_then(|p| wait_response(&p, timeout).ok().flatten().map(|r| *r));
    let planner = plan_pending.and_then(|p| wait_response(&p, timeout).ok().flatten().map(|r| *r));
    Ok(InfoAnswers { cea, planner, link: None, heartbeat: None })
}

/// Lower-case planner state.
pub fn planner_state_word(state: PlannerState) -> &'static str {
    match state {
        PlannerState::Unconfigured => "unconfigured",
        PlannerState::Idle => "idle",
        PlannerState::Planning => "planning",
        PlannerState::Executing => "executing",
        PlannerState::GoalReached => "goal-reached",
        PlannerState::GoalUnreachable => "goal-unreachable",
    }
}

fn oac_text(oac: &OacInstance) -> Option<String> {
    (!oac.is_none()).then(|| oac.to_string())
}

/// Loop statistics as JSON (µs).
pub fn loop_stats_json(stats: &LoopStats) -> Json {
    let us = |ns: u64| ns as f64 / 1e3;
    json!({
        "period_us": us(stats.period_ns),
        "ticks": stats.ticks,
        "overruns": stats.overruns,
        "missed_deadlines": stats.missed_deadlines,
        "loop_allocations": stats.loop_allocations,
        "queue_overflows": stats.queue_overflows,
        "tick_us": { "p50": us(stats.tick_ns_p50), "p99": us(stats.tick_ns_p99), "p999": us(stats.tick_ns_p999), "max": us(stats.tick_ns_max) },
        "lateness_us": {
            "p50": us(stats.lateness_ns_p50), "p99": us(stats.lateness_ns_p99),
            "p999": us(stats.lateness_ns_p999), "max": us(stats.lateness_ns_max)
        },
        "realtime_scheduling": stats.realtime_scheduling,
        "memory_locked": stats.memory_locked,
    })
}

/// Everything `spoac status --format json` prints.
pub fn status_json(group: &str, supervisor: Option<&GroupStatus>, infos: &InfoAnswers) -> Json {
    let executive = infos.cea.as_ref().map(|info| {
        json!({
            "tick": info.tick,
            "current_action": oac_text(&info.current),
            "paused": info.paused,
            "queue": info.queue().iter().map(|o| o.to_string()).collect::<Vec<_>>(),
            "last_event_sequence": info.last_event_sequence,
            "planner_silent_s": (info.planner_silent_ns != 0).then(|| info.planner_silent_ns as f64 / 1e9),
            "loop": loop_stats_json(&info.stats),
        })
    });
    let planner = infos.planner.as_ref().map(|info| {
        json!({
            "state": planner_state_word(info.state),
            "scenario": info.scenario.as_str(),
            "policy": info.policy.as_str(),
            "goal": info.goal.as_str(),
            "current_action": oac_text(&info.current),
            "plan": info.next_actions().iter().map(|o| o.to_string()).collect::<Vec<_>>(),
            "replans": info.replans,
            "last_replan_cause": info.last_replan_cause.as_str(),
        })
    });
    json!({
        "group": group,
        "supervisor": supervisor.map(|s| json!({
            "pid": s.supervisor_pid,
            "phase": s.phase,
            "launch_file": s.launch_file,
            "scenario": s.scenario,
            "up_s": unix_ms().saturating_sub(s.started_unix_ms) as f64 / 1e3,
        })),
        "processes": supervisor.map(|s| serde_json::to_value(&s.processes).unwrap_or(Json::Null)),
        "executive": executive,
        "planner": planner,
        "link": infos.link.as_ref().map(link_json),
        "planner_heartbeat": infos.heartbeat.as_ref().map(|h| json!({
            "sequence": h.sequence,
            "goal_active": h.goal_active,
            "snapshots_stale": h.snapshots_stale,
            "snapshot_tick": h.snapshot_tick,
            "snapshot_age_s": (h.snapshot_age_ns != 0).then(|| h.snapshot_age_ns as f64 / 1e9),
            "stale_spells": h.stale_spells,
        })),
    })
}

/// Runs `spoac status`.
pub fn run(args: StatusArgs) -> anyhow::Result<ExitCode> {
    let group = args.group.group;
    spoac_ipc_schema::validate_group(&group)?;
    let run_dir = RunDir::for_group(&group);
    let supervisor = if run_dir.supervisor_alive() { run_dir.read_state()? } else { None };
    let transport = Transport::open(&group, Role::Cli)?;
    let mut infos = ask_infos(&transport, Duration::from_secs_f64(args.timeout_s))?;
    infos.link = newest(&transport, &services::LINK_STATUS)?;
    infos.heartbeat = newest(&transport, &services::PLAN_ALIVE)?;
    drop(transport);
    let found = supervisor.is_some() || infos.cea.is_some() || infos.planner.is_some();
    if args.format == super::Format::Json {
        println!("{}", status_json(&group, supervisor.as_ref(), &infos));
    } else {
        print_text(&group, &run_dir, supervisor.as_ref(), &infos);
    }
    Ok(if found { ExitCode::SUCCESS } else { ExitCode::from(1) })
}

fn print_text(group: &str, run_dir: &RunDir, supervisor: Option<&GroupStatus>, infos: &InfoAnswers) {
    match supervisor {
        Some(s) => {
            let up = unix_ms().saturating_sub(s.started_unix_ms) / 1000;
            println!(
                "group {group}: {} (supervisor pid {}, up {}m {:02}s, launch file {})",
                s.phase.as_str(),
                s.supervisor_pid,
                up / 60,
                up % 60,
                s.launch_file.as_ref().map_or("<shipped default>".to_owned(), |f| f.display().to_string())
            );
            super::up::print_processes(s);
        }
        None => println!("group {group}: no supervisor (no `spoac up` holds {})", run_dir.lock_path().display()),
    }
    match &infos.cea {
        Some(info) => {
            let queue: Vec<String> = info.queue().iter().map(|o| o.to_string()).collect();
            println!(
                "executive: tick {}, {}, current action {}",
                info.tick,
                if info.paused { "paused" } else { "running" },
                oac_text(&info.current).unwrap_or_else(|| "none".into())
            );
            println!(
                "  queue ({}): {}",
                queue.len(),
                if queue.is_empty() { "empty".to_owned() } else { queue.join(", ") }
            );
            let s = &info.stats;
            println!(
                "  loop: {} ticks, {} missed deadlines, {} overruns, {} loop allocations, lateness p50 {:.0} / p99 {:.0} / p99.9 {:.0} / max {:.0} us, tick p99 {:.0} us{}",
                s.ticks,
                s.missed_deadlines,
                s.overruns,
                s.loop_allocations,
                s.lateness_ns_p50 as f64 / 1e3,
                s.lateness_ns_p99 as f64 / 1e3,
                s.lateness_ns_p999 as f64 / 1e3,
                s.lateness_ns_max as f64 / 1e3,
                s.tick_ns_p99 as f64 / 1e3,
                if s.realtime_scheduling { ", SCHED_FIFO" } else { "" }
            );
            if info.planner_silent_ns != 0 {
                println!(
                    "  the planner is SILENT: no heartbeat for {:.1} s while its goal is worked on (its host or the \
                     link may be gone); nothing new starts until it is heard",
                    info.planner_silent_ns as f64 / 1e9
                );
            }
        }
        None => println!("executive: no answer on cea/info"),
    }
    match &infos.planner {
        Some(info) => {
            println!(
                "planner: {}, scenario {}, policy {}, {} replan(s)",
                planner_state_word(info.state),
                info.scenario,
                info.policy,
                info.replans
            );
            if !info.goal.as_str().is_empty() {
                println!("  goal: {}", info.goal.as_str().split_whitespace().collect::<Vec<_>>().join(" "));
            }
            for (i, step) in info.next_actions().iter().enumerate() {
                let marker = if i == 0 && !info.current.is_none() { "  <- executing" } else { "" };
                println!("  {:>2}. {step}{marker}", i + 1);
            }
            if !info.last_replan_cause.as_str().is_empty() {
                println!("  last replan cause: {}", info.last_replan_cause.as_str());
            }
        }
        None => println!("planner: no answer on plan/info"),
    }
    if let Some(h) = &infos.heartbeat {
        print_heartbeat(h);
    }
    if let Some(link) = &infos.link {
        print_link(link);
    }
}
