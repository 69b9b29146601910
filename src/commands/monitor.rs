//! `spoac monitor [--group G] [--once]`: a terminal view of a running group.
//!
//! Processes (from the supervisor's state file), the executive's current action and
//! OAC queue, the plan with the step being executed, recent events and replans with
//! their causes, the STM objects and how fresh their properties are, and the loop's
//! timing. It joins late: it asks `cea/info` and `plan/info` first, then follows
//! `cea/events`, `plan/events`, `cea/snapshot` and `cea/stats`.
//!
//! The screen is a pure function of a [`MonitorModel`] ([`render`]), so tests check
//! it on a ratatui `TestBackend` buffer. `--once` renders one frame as plain text on
//! stdout and exits (for scripts, tests and terminals without a TTY).

use std::collections::VecDeque;
use std::io::IsTerminal as _;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use ratatui::Terminal;
use ratatui::backend::TestBackend;
use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Modifier, Style, Stylize as _};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Bar, BarChart, Block, Paragraph, Row, Table, Widget, Wrap};
use spoac_ipc_schema::{
    ActionOutcome, CeaEvent, CeaEventKind, CeaInfoResponse, LoopStats, PlannerEvent, PlannerEventKind,
    PlannerInfoResponse, Role, StmSnapshot, Transport, Value, services,
};

use super::status::{ask_infos, planner_state_word};
use spoac_group::{ProcessStatus, RunDir};

/// Recent events kept (and the newest shown).
pub const EVENT_CAPACITY: usize = 200;
/// Replans kept.
pub const REPLAN_CAPACITY: usize = 32;
/// Plan steps kept from a `PlanFound` event.
pub const PLAN_STEP_CAPACITY: usize = 64;
/// How often the interactive view redraws and re-reads the state file.
pub const REFRESH: Duration = Duration::from_millis(200);

/// Arguments of `spoac monitor`.
#[derive(Debug, clap::Args)]
pub struct MonitorArgs {
    #[command(flatten)]
    group: super::GroupArg,
    /// Render one frame as text on stdout and exit.
    #[arg(long)]
    once: bool,
    /// With --once: follow the topics this long before rendering, seconds.
    #[arg(long, default_value_t = 1.5)]
    settle_s: f64,
    /// With --once: frame width.
    #[arg(long, default_value_t = 140)]
    width: u16,
    /// With --once: frame height.
    #[arg(long, default_value_t = 48)]
    height: u16,
}

/// One STM property as shown.
#[derive(Debug, Clone, PartialEq)]
pub struct StmProperty {
    /// Key.
    pub key: String,
    /// Value in words.
    pub value: String,
    /// Age at the snapshot's time, ms.
    pub age_ms: u64,
    /// Within its decay horizon.
    pub fresh: bool,
}

/// One STM object as shown.
#[derive(Debug, Clone, PartialEq)]
pub struct StmRow {
    /// Object id.
    pub id: String,
    /// Its properties.
    pub properties: Vec<StmProperty>,
}

/// Everything the screen shows.
#[derive(Debug, Clone, Default)]
pub struct MonitorModel {
    /// Group.
    pub group: String,
    /// From the supervisor's state file; `None` without a supervisor.
    pub processes: Option<Vec<ProcessStatus>>,
    /// The latest `cea/info` answer.
    pub cea: Option<CeaInfoResponse>,
    /// The latest `plan/info` answer.
    pub planner: Option<PlannerInfoResponse>,
    /// The plan from the latest `PlanFound` (all steps), if seen.
    pub plan: Vec<String>,
    /// Index of the step sent last (`StepSent`).
    pub current_step: Option<usize>,
    /// Recent events, oldest first.
    pub events: VecDeque<String>,
    /// Replans: number and cause.
    pub replans: VecDeque<(u32, String)>,
    /// Objects of the latest snapshot.
    pub stm: Vec<StmRow>,
    /// Tick of the latest snapshot.
    pub snapshot_tick: Option<u64>,
    /// Latest loop statistics (`cea/stats` or `cea/info`).
    pub stats: Option<LoopStats>,
    /// Events lost to gaps in sequence numbers.
    pub lost_events: u64,
    last_cea_sequence: Option<u64>,
}

impl MonitorModel {
    /// An empty model for `group`.
    pub fn new(group: &str) -> MonitorModel {
        MonitorModel { group: group.to_owned(), ..MonitorModel::default() }
    }

    fn push_event(&mut self, text: String) {
        if self.events.len() == EVENT_CAPACITY {
            self.events.pop_front();
        }
        self.events.push_back(text);
    }

    /// Takes a `cea/info` answer (current action, queue, loop statistics).
    pub fn apply_cea_info(&mut self, info: &CeaInfoResponse) {
        if info.stats.ticks > 0 || self.stats.is_none() {
            self.stats = Some(info.stats);
        }
        self.cea = Some(*info);
    }

    /// Takes a `plan/info` answer; without a seen plan, its next actions stand in.
    pub fn apply_planner_info(&mut self, info: &PlannerInfoResponse) {
        self.planner = Some(*info);
        if self.plan.is_empty() && !info.next_actions().is_empty() {
            self.plan = info.next_actions().iter().map(|o| o.to_string()).collect();
            self.current_step = (!info.current.is_none()).then_some(0);
        }
    }

    /// Follows one executive event.
    pub fn apply_cea_event(&mut self, event: &CeaEvent) {
        if let Some(last) = self.last_cea_sequence {
            self.lost_events += event.sequence.saturating_sub(last + 1);
        }
        self.last_cea_sequence = Some(event.sequence);
        let action = event.action.to_string();
        let text = match event.kind {
            CeaEventKind::ActionStarted => format!("start {action}"),
            CeaEventKind::ActionStarting => return, // followed at once by started (or a veto)
            CeaEventKind::ActionFinished | CeaEventKind::ActionStopped => match event.outcome {
                ActionOutcome::Succeeded => format!("done  {action}"),
                outcome => format!("{} {action}: {}", format!("{outcome:?}").to_lowercase(), event.reason),
            },
            CeaEventKind::ActionQueued => format!("queued {action} (queue {})", event.queue_len),
            CeaEventKind::QueueFull => format!("queue full, refused {action}"),
            CeaEventKind::CommandRejected => format!("rejected {action}: {}", event.reason),
            CeaEventKind::QueueEmpty => return, // the queue line already shows it empty
            other => format!("{other:?}").to_lowercase(),
        };
        if let Some(cea) = &mut self.cea {
            if matches!(event.kind, CeaEventKind::ActionStarted) {
                cea.current = event.action;
            }
            if matches!(event.kind, CeaEventKind::ActionFinished | CeaEventKind::ActionStopped)
                && cea.current.instance_id == event.action.instance_id
            {
                cea.current = spoac_ipc_schema::OacInstance::NONE;
            }
        }
        self.push_event(format!("[cea {:>6}] {text}", event.tick));
    }

    /// Follows one planner event.
    pub fn apply_planner_event(&mut self, event: &PlannerEvent) {
        let text = match event.kind {
            PlannerEventKind::GoalSet => format!("goal set: {}", one_line(event.text.as_str())),
            PlannerEventKind::PlanFound => {
                self.plan = event
                    .text
                    .as_str()
                    .split("; ")
                    .filter(|s| !s.is_empty())
                    .take(PLAN_STEP_CAPACITY)
                    .map(str::to_owned)
                    .collect();
                self.current_step = None;
                format!("plan found: {} steps in {:.1} ms", event.plan_length, event.search_ns as f64 / 1e6)
            }
            PlannerEventKind::StepSent => {
                self.current_step = Some(event.step_index as usize);
                format!("step {} sent: {}", event.step_index + 1, event.action)
            }
            PlannerEventKind::Replanned => {
                if self.replans.len() == REPLAN_CAPACITY {
                    self.replans.pop_front();
                }
                self.replans.push_back((event.replans, one_line(event.text.as_str())));
                format!("replan #{}: {}", event.replans, one_line(event.text.as_str()))
            }
            PlannerEventKind::GoalReached => "goal reached".to_owned(),
            PlannerEventKind::GoalUnreachable => format!("goal unreachable: {}", one_line(event.text.as_str())),
            PlannerEventKind::PlanStopped => "plan stopped".to_owned(),
        };
        self.push_event(format!("[planner] {text}"));
    }

    /// Takes the newest STM snapshot.
    pub fn apply_snapshot(&mut self, snapshot: &StmSnapshot) {
        self.snapshot_tick = Some(snapshot.tick);
        self.stm = snapshot
            .objects()
            .iter()
            .map(|object| StmRow {
                id: object.id().to_string(),
                properties: object
                    .properties()
                    .iter()
                    .map(|p| StmProperty {
                        key: p.key.to_string(),
                        value: value_text(&p.value),
                        age_ms: snapshot.timestamp_ns.saturating_sub(p.stamp_ns) / 1_000_000,
                        fresh: p.is_fresh(snapshot.timestamp_ns),
                    })
                    .collect(),
            })
            .collect();
    }
}

fn one_line(text: &str) -> String {
    text.split_whitespace().collect::<Vec<_>>().join(" ")
}

fn value_text(value: &Value) -> String {
    match value {
        Value::Bool(b) => b.to_string(),
        Value::Int(i) => i.to_string(),
        Value::Float(f) => format!("{f:.3}"),
        Value::Symbol(s) | Value::Ref(s) => s.to_string(),
        Value::Vec3([x, y, z]) => format!("({x:.2}, {y:.2}, {z:.2})"),
    }
}

fn titled(title: &str) -> Block<'_> {
    Block::bordered().title(Span::styled(format!(" {title} "), Style::new().add_modifier(Modifier::BOLD)))
}

/// Draws the whole screen for `model` into `buf` over `area`.
pub fn render(model: &MonitorModel, area: Rect, buf: &mut Buffer) {
    let process_rows = model.processes.as_ref().map_or(1, |p| p.len().max(1)) as u16;
    let [header, top, middle, bottom, footer] = Layout::vertical([
        Constraint::Length(1),
        Constraint::Length((process_rows + 3).max(8)),
        Constraint::Min(8),
        Constraint::Min(8),
        Constraint::Length(1),
    ])
    .areas(area);

    let planner_word = model.planner.as_ref().map_or("no answer", |p| planner_state_word(p.state));
    let tick = model.cea.as_ref().map_or("-".to_owned(), |c| c.tick.to_string());
    Paragraph::new(Line::from(vec![
        Span::styled(" spoac monitor ", Style::new().add_modifier(Modifier::REVERSED)),
        Span::raw(format!("  group {}   executive tick {tick}   planner {planner_word}", model.group)),
    ]))
    .render(header, buf);

    let [processes_area, timing_area] =
        Layout::horizontal([Constraint::Percentage(55), Constraint::Percentage(45)]).areas(top);
    render_processes(model, processes_area, buf);
    render_timing(model, timing_area, buf);

    let [plan_area, queue_area] =
        Layout::horizontal([Constraint::Percentage(55), Constraint::Percentage(45)]).areas(middle);
    render_plan(model, plan_area, buf);
    render_queue(model, queue_area, buf);

    let [stm_area, events_area] =
        Layout::horizontal([Constraint::Percentage(45), Constraint::Percentage(55)]).areas(bottom);
    render_stm(model, stm_area, buf);
    render_events(model, events_area, buf);

    let lost =
        if model.lost_events > 0 { format!("   {} executive event(s) lost", model.lost_events) } else { String::new() };
    Paragraph::new(format!(" q quits{lost}")).dim().render(footer, buf);
}

fn render_processes(model: &MonitorModel, area: Rect, buf: &mut Buffer) {
    let block = titled("processes");
    let Some(processes) = &model.processes else {
        Paragraph::new("no supervisor (start the group with `spoac up`)").block(block).render(area, buf);
        return;
    };
    let rows = processes.iter().map(|p| {
        let state_style = match p.state.as_str() {
            "running" => Style::new().green(),
            "starting" | "backoff" | "paused" | "stopping" => Style::new().yellow(),
            _ => Style::new().red(),
        };
        Row::new(vec![
            Span::raw(p.name.clone()),
            Span::raw(p.pid.map_or("-".to_owned(), |pid| pid.to_string())),
            Span::styled(p.state.as_str(), state_style),
            Span::raw(p.restarts.to_string()),
            Span::raw(p.last_exit.map_or("-".to_owned(), |e| e.to_string())),
        ])
    });
    Table::new(
        rows,
        [
            Constraint::Length(11),
            Constraint::Length(8),
            Constraint::Length(9),
            Constraint::Length(8),
            Constraint::Min(10),
        ],
    )
    .header(Row::new(["process", "pid", "state", "restarts", "last exit"]).bold())
    .block(block)
    .render(area, buf);
}

fn render_timing(model: &MonitorModel, area: Rect, buf: &mut Buffer) {
    let block = titled("executive loop");
    let Some(stats) = &model.stats else {
        Paragraph::new("no loop statistics yet").block(block).render(area, buf);
        return;
    };
    let inner = block.inner(area);
    block.render(area, buf);
    let [text_area, chart_area] = Layout::vertical([Constraint::Length(3), Constraint::Min(1)]).areas(inner);
    let us = |ns: u64| ns / 1_000;
    Paragraph::new(vec![
        Line::from(format!(
            "{} ticks  missed {}  overruns {}  allocations {}",
            stats.ticks, stats.missed_deadlines, stats.overruns, stats.loop_allocations
        )),
        Line::from(format!(
            "tick p99 {:.0} us  max {:.0} us  {}",
            stats.tick_ns_p99 as f64 / 1e3,
            stats.tick_ns_max as f64 / 1e3,
            if stats.realtime_scheduling { "SCHED_FIFO" } else { "no SCHED_FIFO" }
        )),
        Line::from(format!(
            "late p50 {} us  p99 {} us  p99.9 {} us  max {} us",
            us(stats.lateness_ns_p50),
            us(stats.lateness_ns_p99),
            us(stats.lateness_ns_p999),
            us(stats.lateness_ns_max)
        )),
    ])
    .render(text_area, buf);
    // The lateness histogram since start: one bar per power-of-two bucket, from the
    // first to the last one that has wake-ups, labelled with its lower bound.
    let counts = &stats.lateness_buckets;
    let used = counts.iter().position(|c| *c > 0).zip(counts.iter().rposition(|c| *c > 0));
    let Some((first, last)) = used else { return };
    let bars: Vec<Bar> = (first..=last)
        .map(|i| {
            let lower_us = if i == 0 { 0 } else { 1u64 << i };
            let label = match lower_us {
                0 => "0".to_owned(),
                n if n < 1_000 => format!("{n}u"),
                n if n < 1_000_000 => format!("{}m", n / 1_000),
                n => format!("{}s", n / 1_000_000),
            };
            // Bars scale with the logarithm of the count, so that rare late wake-ups show.
            let height = if counts[i] == 0 { 0 } else { 64 - counts[i].leading_zeros() as u64 };
            Bar::with_label(label, height).text_value(String::new())
        })
        .collect();
    // Four columns fit a label like "128u"; narrower when many buckets are in use.
    let width = if (last - first + 1) as u16 * 5 <= chart_area.width { 4 } else { 3 };
    BarChart::vertical(bars).bar_width(width).bar_gap(1).render(chart_area, buf);
}

fn render_plan(model: &MonitorModel, area: Rect, buf: &mut Buffer) {
    let mut lines = Vec::new();
    if let Some(info) = &model.planner {
        lines.push(Line::from(format!(
            "{} · policy {} · {} replan(s)",
            planner_state_word(info.state),
            info.policy,
            info.replans
        )));
        if !info.goal.as_str().is_empty() {
            lines.push(Line::from(format!("goal: {}", one_line(info.goal.as_str()))).dim());
        }
    } else {
        lines.push(Line::from("the planner does not answer on plan/info"));
    }
    for (i, step) in model.plan.iter().enumerate() {
        let current = model.current_step == Some(i);
        let done = model.current_step.is_some_and(|c| i < c);
        let marker = if current {
            "▶"
        } else if done {
            "✓"
        } else {
            " "
        };
        let line = Line::from(format!("{marker} {:>2}. {step}", i + 1));
        lines.push(if current {
            line.bold().yellow()
        } else if done {
            line.dim()
        } else {
            line
        });
    }
    Paragraph::new(lines).wrap(Wrap { trim: false }).block(titled("plan")).render(area, buf);
}

fn render_queue(model: &MonitorModel, area: Rect, buf: &mut Buffer) {
    let lines = match &model.cea {
        None => vec![Line::from("the executive does not answer on cea/info")],
        Some(info) => {
            let mut lines = vec![
                Line::from(vec![
                    Span::raw("current: "),
                    Span::styled(
                        if info.current.is_none() { "none".to_owned() } else { info.current.to_string() },
                        Style::new().bold(),
                    ),
                    Span::raw(if info.paused { "  (paused)" } else { "" }),
                ]),
                Line::from(format!("queue ({}):", info.queue().len())),
            ];
            lines.extend(info.queue().iter().enumerate().map(|(i, oac)| Line::from(format!("  {}. {oac}", i + 1))));
            lines
        }
    };
    Paragraph::new(lines).block(titled("OAC queue")).render(area, buf);
}

fn render_stm(model: &MonitorModel, area: Rect, buf: &mut Buffer) {
    let title = match model.snapshot_tick {
        Some(tick) => format!("STM at tick {tick}"),
        None => "STM".to_owned(),
    };
    let mut lines = Vec::new();
    if model.stm.is_empty() {
        lines.push(Line::from("no snapshot yet"));
    }
    for object in &model.stm {
        lines.push(Line::from(object.id.clone()).bold());
        for p in &object.properties {
            let age =
                if p.age_ms >= 1000 { format!("{:.1} s", p.age_ms as f64 / 1e3) } else { format!("{} ms", p.age_ms) };
            let line =
                Line::from(format!("  {} = {}  ({age}{})", p.key, p.value, if p.fresh { "" } else { ", stale" }));
            lines.push(if p.fresh { line } else { line.red() });
        }
    }
    Paragraph::new(lines).block(titled(&title)).render(area, buf);
}

fn render_events(model: &MonitorModel, area: Rect, buf: &mut Buffer) {
    let block = titled("events and replans");
    let inner = block.inner(area);
    block.render(area, buf);
    let replan_rows = (model.replans.len() as u16).min(4);
    let [replans_area, events_area] =
        Layout::vertical([Constraint::Length(replan_rows + 1), Constraint::Min(1)]).areas(inner);
    let mut replans = vec![Line::from(format!("replans: {}", model.replans.back().map_or(0, |r| r.0))).bold()];
    replans.extend(model.replans.iter().rev().take(4).map(|(n, cause)| Line::from(format!("  #{n}: {cause}"))));
    Paragraph::new(replans).render(replans_area, buf);
    let visible = events_area.height as usize;
    let lines: Vec<Line> =
        model.events.iter().skip(model.events.len().saturating_sub(visible)).map(|e| Line::from(e.as_str())).collect();
    Paragraph::new(lines).render(events_area, buf);
}

/// The buffer's characters as text, one line per row, trailing blanks trimmed.
pub fn buffer_text(buf: &Buffer) -> String {
    let area = buf.area;
    let mut out = String::new();
    for y in area.top()..area.bottom() {
        let mut line = String::new();
        for x in area.left()..area.right() {
            line.push_str(buf.cell((x, y)).map_or(" ", |c| c.symbol()));
        }
        out.push_str(line.trim_end());
        out.push('\n');
    }
    out
}

/// Renders `model` into a fresh `width`×`height` buffer (the `--once` frame and tests).
pub fn render_to_buffer(model: &MonitorModel, width: u16, height: u16) -> Buffer {
    let mut terminal = Terminal::new(TestBackend::new(width, height)).expect("a test backend cannot fail");
    terminal.draw(|frame| render(model, frame.area(), frame.buffer_mut())).expect("a test backend cannot fail");
    terminal.backend().buffer().clone()
}

struct Feeds {
    transport: Transport,
    cea_events: spoac_ipc_schema::TopicSubscriber<CeaEvent>,
    plan_events: spoac_ipc_schema::TopicSubscriber<PlannerEvent>,
    snapshots: spoac_ipc_schema::TopicSubscriber<StmSnapshot>,
    stats: spoac_ipc_schema::TopicSubscriber<LoopStats>,
    run_dir: RunDir,
}

impl Feeds {
    fn open(group: &str) -> anyhow::Result<Feeds> {
        let transport = Transport::open(group, Role::Monitor)?;
        Ok(Feeds {
            cea_events: transport.subscriber(&services::CEA_EVENTS)?,
            plan_events: transport.subscriber(&services::PLAN_EVENTS)?,
            snapshots: transport.subscriber(&services::CEA_SNAPSHOT)?,
            stats: transport.subscriber(&services::CEA_STATS)?,
            run_dir: RunDir::for_group(group),
            transport,
        })
    }

    /// Late join: the `*Info` answers and the state file.
    fn join(&self, model: &mut MonitorModel) -> anyhow::Result<()> {
        let infos = ask_infos(&self.transport, Duration::from_secs(1))?;
        if let Some(info) = &infos.cea {
            model.apply_cea_info(info);
        }
        if let Some(info) = &infos.planner {
            model.apply_planner_info(info);
        }
        self.refresh_processes(model);
        Ok(())
    }

    fn refresh_processes(&self, model: &mut MonitorModel) {
        model.processes = if self.run_dir.supervisor_alive() {
            self.run_dir.read_state().ok().flatten().map(|s| s.processes)
        } else {
            None
        };
    }

    /// Everything that arrived since the last look.
    fn drain(&self, model: &mut MonitorModel) {
        while let Ok(Some(event)) = self.cea_events.receive() {
            model.apply_cea_event(&event);
        }
        while let Ok(Some(event)) = self.plan_events.receive() {
            model.apply_planner_event(&event);
        }
        if let Ok(Some(snapshot)) = self.snapshots.latest() {
            model.apply_snapshot(&snapshot);
        }
        if let Ok(Some(stats)) = self.stats.latest() {
            model.stats = Some(*stats);
        }
    }
}

/// Runs `spoac monitor`.
pub fn run(args: MonitorArgs) -> anyhow::Result<ExitCode> {
    let group = args.group.group;
    spoac_ipc_schema::validate_group(&group)?;
    let feeds = Feeds::open(&group)?;
    let mut model = MonitorModel::new(&group);
    feeds.join(&mut model)?;
    if args.once || !std::io::stdout().is_terminal() {
        let settle = Instant::now() + Duration::from_secs_f64(args.settle_s);
        while Instant::now() < settle {
            feeds.drain(&mut model);
            let _ = feeds.snapshots.wait(Duration::from_millis(50));
        }
        feeds.drain(&mut model);
        print!("{}", buffer_text(&render_to_buffer(&model, args.width, args.height)));
        return Ok(ExitCode::SUCCESS);
    }
    interactive(&feeds, &mut model)?;
    Ok(ExitCode::SUCCESS)
}

fn interactive(feeds: &Feeds, model: &mut MonitorModel) -> anyhow::Result<()> {
    use ratatui::crossterm::event::{self, Event, KeyCode, KeyModifiers};
    let mut terminal = ratatui::try_init()?;
    let result = (|| -> anyhow::Result<()> {
        let mut last_info = Instant::now();
        loop {
            feeds.drain(model);
            if last_info.elapsed() >= Duration::from_secs(1) {
                // The current action and queue change between events too (controllers).
                feeds.join(model)?;
                last_info = Instant::now();
            }
            terminal.draw(|frame| render(model, frame.area(), frame.buffer_mut()))?;
            if event::poll(REFRESH)?
                && let Event::Key(key) = event::read()?
            {
                let ctrl_c = key.code == KeyCode::Char('c') && key.modifiers.contains(KeyModifiers::CONTROL);
                if matches!(key.code, KeyCode::Char('q') | KeyCode::Esc) || ctrl_c {
                    return Ok(());
                }
            }
        }
    })();
    ratatui::restore();
    result
}

#[cfg(test)]
mod tests {
    use spoac_ipc_schema::{FailureReason, Name, OacInstance, PlannerState, Text};

    use super::*;
    use spoac_group::{GroupRole, ProcessState, RestartPolicy};

    fn model() -> MonitorModel {
        let mut model = MonitorModel::new("kitchen");
        model.processes = Some(
            [
                ("ltm", GroupRole::Ltm, ProcessState::Running, 0),
                ("planner", GroupRole::Planner, ProcessState::Backoff, 2),
            ]
            .map(|(name, role, state, restarts)| ProcessStatus {
                name: name.into(),
                role,
                pid: (state == ProcessState::Running).then_some(4242),
                state,
                restarts,
                last_exit: None,
                started_unix_ms: None,
                policy: RestartPolicy::OnFailure,
                log: "x.log".into(),
            })
            .to_vec(),
        );
        let mut cea = CeaInfoResponse::EMPTY;
        cea.tick = 900;
        cea.current = OacInstance::new(7, "grasp", &["cup1", "Stove", "rightHand"]).unwrap();
        cea.set_queue(&[OacInstance::new(8, "move", &["Stove", "Sideboard"]).unwrap()]).unwrap();
        cea.stats.ticks = 900;
        cea.stats.lateness_ns_p50 = 57_000;
        cea.stats.lateness_ns_max = 1_234_000;
        cea.stats.lateness_buckets[5] = 880; // 32–64 µs
        cea.stats.lateness_buckets[10] = 20; // 1–2 ms
        model.apply_cea_info(&cea);
        let mut planner = PlannerInfoResponse::EMPTY;
        planner.state = PlannerState::Executing;
        planner.policy = Name::new("preconds-true").unwrap();
        planner.goal = Text::new("K(objLocation(cup1, Sideboard))").unwrap();
        model.apply_planner_info(&planner);
        model
    }

    fn planner_event(kind: PlannerEventKind, text: &str, step_index: u32, replans: u32) -> PlannerEvent {
        PlannerEvent {
            sequence: 1,
            timestamp_ns: 0,
            kind,
            step_index,
            plan_length: 3,
            replans,
            search_ns: 2_000_000,
            action: OacInstance::NONE,
            text: Text::new(text).unwrap(),
        }
    }

    #[test]
    fn the_screen_shows_processes_action_queue_plan_step_replans_stm_and_timing() {
        let mut model = model();
        model.apply_planner_event(&planner_event(
            PlannerEventKind::PlanFound,
            "move(Sideboard, Stove); grasp(cup1, Stove, rightHand); move(Stove, Sideboard)",
            0,
            0,
        ));
        model.apply_planner_event(&planner_event(PlannerEventKind::StepSent, "", 1, 0));
        model.apply_planner_event(&planner_event(
            PlannerEventKind::Replanned,
            "preconds-true: K(objLocation(cup1, Stove)) differs",
            0,
            1,
        ));
        let mut snapshot = StmSnapshot::new_boxed();
        snapshot.timestamp_ns = 10_000_000_000;
        let cup = snapshot.push_object(Name::new("cup1").unwrap()).unwrap();
        cup.set(Name::new("isObject").unwrap(), Value::Bool(true), 10_000_000_000, 0).unwrap();
        cup.set(Name::new("objLocation").unwrap(), Value::Ref(Name::new("Stove").unwrap()), 7_000_000_000, 1000)
            .unwrap();
        model.apply_snapshot(&snapshot);

        let text = buffer_text(&render_to_buffer(&model, 140, 44));
        for expected in [
            "group kitchen",
            "planner executing",
            "ltm",
            "4242",
            "backoff",
            "current: grasp(cup1, Stove, rightHand)#7",
            "1. move(Stove, Sideboard)#8",
            "✓  1. move(Sideboard, Stove)",
            "▶  2. grasp(cup1, Stove, rightHand)",
            "goal: K(objLocation(cup1, Sideboard))",
            "#1: preconds-true: K(objLocation(cup1, Stove)) differs",
            "isObject = true  (0 ms)",
            "objLocation = Stove  (3.0 s, stale)",
            "late p50 57 us",
            "max 1234 us",
            "32u",
            "1m",
        ] {
            assert!(text.contains(expected), "{expected:?} is not on the screen:\n{text}");
        }
    }

    #[test]
    fn a_late_joiner_shows_the_plan_from_plan_info_until_it_sees_one() {
        let mut model = MonitorModel::new("g");
        let mut planner = PlannerInfoResponse::EMPTY;
        planner.state = PlannerState::Executing;
        planner.current = OacInstance::new(3, "open", &["Fridge", "rightHand"]).unwrap();
        planner.push_next(planner.current).unwrap();
        planner.push_next(OacInstance::new(0, "grasp", &["applejuice", "Fridge", "rightHand"]).unwrap()).unwrap();
        model.apply_planner_info(&planner);
        let text = buffer_text(&render_to_buffer(&model, 120, 40));
        assert!(text.contains("▶  1. open(Fridge, rightHand)#3"), "{text}");
        assert!(text.contains("2. grasp(applejuice, Fridge, rightHand)"), "{text}");
        assert!(text.contains("no supervisor"), "{text}");
        assert!(text.contains("the executive does not answer"), "{text}");
    }

    #[test]
    fn executive_events_update_the_current_action_and_count_losses() {
        let mut model = model();
        let grasp = model.cea.unwrap().current;
        let event = |sequence, kind, outcome, reason| CeaEvent {
            sequence,
            tick: 950,
            timestamp_ns: 0,
            kind,
            outcome,
            reason,
            queue_len: 0,
            action: grasp,
            detail: Name::EMPTY,
        };
        model.apply_cea_event(&event(
            10,
            CeaEventKind::ActionFinished,
            ActionOutcome::Failed,
            FailureReason::SensorsLost,
        ));
        model.apply_cea_event(&event(13, CeaEventKind::Paused, ActionOutcome::None, FailureReason::None));
        assert!(model.cea.unwrap().current.is_none());
        assert_eq!(model.lost_events, 2);
        let last_two: Vec<&String> = model.events.iter().rev().take(2).collect();
        assert!(last_two[1].contains("failed grasp(cup1, Stove, rightHand)#7"), "{last_two:?}");
        assert!(last_two[0].contains("paused"), "{last_two:?}");
        let text = buffer_text(&render_to_buffer(&model, 140, 44));
        assert!(text.contains("2 executive event(s) lost"), "{text}");
    }

    #[test]
    fn the_event_list_is_bounded() {
        let mut model = MonitorModel::new("g");
        for _ in 0..EVENT_CAPACITY + 50 {
            model.apply_planner_event(&planner_event(PlannerEventKind::PlanStopped, "", 0, 0));
        }
        assert_eq!(model.events.len(), EVENT_CAPACITY);
    }
}
