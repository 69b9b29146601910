//! The driver's loop: one look at every input ([`Driver::pump`]) — events,
//! commands and statistics into the ledger and the records, the supervisor's
//! view, `/proc` and `/dev/shm` samples, the faults in progress — and the live
//! window lines.

use std::time::{Duration, Instant};

use spoac_group::{GroupRole, ProcessState, group_resources};
use spoac_ipc_schema::{ActionOutcome, CeaEvent, CeaEventKind, ClockKind, LoopStats, PlannerEvent, PlannerEventKind};

use super::{Driver, PAUSE_WALL_BOUND, PUMP_INTERVAL, SAMPLE_INTERVAL, secs};
use crate::metrics;
use crate::plan::Target;
use crate::record::{HostStall, ProcPoint, ReplanRecord, ShmPoint, StatsPoint};

impl Driver {
    /// The soak's time since it started (virtual time on a virtual clock).
    pub(super) fn now(&self) -> Duration {
        self.clock.now()
    }

    pub(super) fn now_s(&self) -> f64 {
        secs(self.now())
    }

    pub(super) fn say(&self, line: impl AsRef<str>) {
        if self.options.verbose {
            match self.clock.kind() {
                ClockKind::Wall => println!("[{:7.1} s] {}", self.now_s(), line.as_ref()),
                ClockKind::Virtual => println!(
                    "[{:7.1} s, wall {:6.1} s] {}",
                    self.now_s(),
                    secs(self.clock.wall_elapsed()),
                    line.as_ref()
                ),
            }
        }
    }

    pub(super) fn next_sequence(&mut self) -> u64 {
        self.sequence += 1;
        self.sequence
    }

    /// One look at everything; `faults`: whether a due fault may be injected now.
    pub(super) fn pump(&mut self, faults: bool) {
        let _ = self.io.plan_events.wait(PUMP_INTERVAL);
        let wall = Instant::now();
        let now = self.now();
        let now_s = secs(now);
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
                if stalls.len() < crate::record::MAX_SAMPLES {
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
        self.ledger.expire_commands(now, |sent| kills.iter().any(|k| *k >= sent && *k - sent < Duration::from_secs(2)));
        self.follow_supervisor(now_s);
        if self.last_sample.is_none_or(|t| wall.duration_since(t) >= SAMPLE_INTERVAL) {
            self.last_sample = Some(wall);
            self.sample(now_s);
        }
        self.advance_active(wall, now);
        if faults {
            self.maybe_inject(wall, now);
        }
        if self.now() >= self.next_window {
            self.print_window();
            self.next_window += self.options.window;
        }
    }

    /// Pumps while `duration` of the soak's time passes. On virtual time a
    /// stopped participant holds the clock: the pause ends after
    /// [`PAUSE_WALL_BOUND`] of wall time whatever the clock says.
    pub(super) fn pump_for(&mut self, duration: Duration, faults: bool) {
        let end = self.now() + duration;
        let bound = Instant::now() + duration.max(PAUSE_WALL_BOUND);
        while self.now() < end && Instant::now() < bound {
            self.pump(faults);
        }
    }

    fn on_cea_event(&mut self, event: &CeaEvent, now_s: f64) {
        self.ledger.event(event);
        match event.kind {
            CeaEventKind::Resetted => self.resetted += 1,
            CeaEventKind::ActionStarted => {
                self.records.oac_started_s.push(now_s);
                if self.records.oac_started_s.len() > crate::record::MAX_SAMPLES {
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

    fn on_plan_event(&mut self, event: &PlannerEvent, now: Duration, now_s: f64) {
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
                if self.records.replans.len() < crate::record::MAX_SAMPLES {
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
        if self.records.stats.len() < crate::record::MAX_SAMPLES {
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
                if process.name == Target::Planner.name() {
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
            let name = GroupRole::parse(&process.name).map_or("other", GroupRole::as_str);
            if let Ok(sample) = metrics::sample_process(pid)
                && self.records.processes.len() < crate::record::MAX_SAMPLES
            {
                self.records.processes.push(ProcPoint { t_s: now_s, name, sample });
            }
        }
        // The soak itself: its own growth would distort nothing it judges, but shows.
        if let Ok(sample) = metrics::sample_process(std::process::id())
            && self.records.processes.len() < crate::record::MAX_SAMPLES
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
        if self.records.shm.len() < crate::record::MAX_SAMPLES {
            self.records.shm.push(ShmPoint { t_s: now_s, files, bytes, fs_used_bytes });
        }
        if let Some(load) = std::fs::read_to_string("/proc/loadavg")
            .ok()
            .and_then(|l| l.split_whitespace().next().and_then(|v| v.parse::<f64>().ok()))
            && self.records.load.len() < crate::record::MAX_SAMPLES
        {
            self.records.load.push((now_s, load));
        }
    }

    fn print_window(&self) {
        if !self.options.verbose || self.now() < self.options.window {
            return;
        }
        let end = self.now_s();
        let w = self.records.window(end - secs(self.options.window), end);
        let rss: Vec<String> = w
            .processes
            .iter()
            .map(|(n, (_, rss, fds, _))| format!("{n} {:.1} MiB/{fds} fd", *rss as f64 / 1024.0))
            .collect();
        let rss = if rss.is_empty() { vec!["no process sample in the window".to_owned()] } else { rss };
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
}
