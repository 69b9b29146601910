//! Faults: injecting the next planned one when it is due and allowed (a kill, a
//! SIGSTOP, a CPU stall, or a world fault the sim applies), and following the
//! one in progress until it is over.

use std::time::{Duration, Instant};

use spoac_group::{Fault as Signal, ProcessState};
use spoac_ipc_schema::docs::{SimRequest, SimResponse};
use spoac_ipc_schema::keys::ids;
use spoac_sim::GroundTruth;

use super::{Active, Driver, PLANNER_RESUME_GRACE, RECOVERY_TIMEOUT, STALL_GRACE, SoakError, WorldFaultError, secs};
use crate::plan::{FaultKind, FaultParams, Target};
use crate::record::FaultRecord;

impl Driver {
    pub(super) fn process_state(&self, name: &str) -> Option<ProcessState> {
        self.supervisor.process(name).map(|p| p.state)
    }

    /// Moves the fault in progress along: `wall` is the wall time of this look,
    /// `now` the soak's time.
    pub(super) fn advance_active(&mut self, wall: Instant, now: Duration) {
        let Some(active) = self.active.take() else { return };
        self.active = match active {
            Active::Stopped { record, target, resume_at } if wall >= resume_at => {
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
            Active::Killed { record, target, old_pid, at, at_soak } => {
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
                    self.say(format!(
                        "{} is back after {:.1} s{}",
                        target.name(),
                        wall.duration_since(at).as_secs_f64(),
                        if self.clock.kind() == spoac_ipc_schema::ClockKind::Virtual { " (wall)" } else { "" }
                    ));
                    if target == Target::Planner {
                        self.ledger.planner_restarted();
                        // The restarted planner may have taken the goal up before the
                        // supervisor saw its ready line.
                        if let Some(task) = &mut self.task
                            && task.goal_set_at.is_none_or(|t| t < at_soak)
                        {
                            task.resume_check = Some(now + PLANNER_RESUME_GRACE);
                        }
                    }
                    None
                } else if wall.duration_since(at) > RECOVERY_TIMEOUT {
                    self.say(format!("{} did not come back within {RECOVERY_TIMEOUT:?}", target.name()));
                    self.expecting_restart = None;
                    None
                } else {
                    Some(Active::Killed { record, target, old_pid, at, at_soak })
                }
            }
            Active::Stall { record, until, threads } if wall >= until => {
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

    /// Injects the next planned fault if it is due (on the soak's time `now`) and
    /// allowed; `wall` is the wall time of this look.
    pub(super) fn maybe_inject(&mut self, wall: Instant, now: Duration) {
        let Some(planned) = self.options.faults.get(self.next_fault).copied() else { return };
        if now < planned.at || self.active.is_some() {
            return;
        }
        let Some(task) = &self.task else { return };
        if task.reached || task.sim_killed {
            return;
        }
        let sim_up = self.process_state(Target::Sim.name()) == Some(ProcessState::Running);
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
        let t = secs(now);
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
                    self.active =
                        Some(Active::Killed { record: record_index, target, old_pid: pid, at: wall, at_soak: now });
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
                        // Wall time: on virtual time the stopped process holds the clock.
                        self.active = Some(Active::Stopped { record: record_index, target, resume_at: wall + hold });
                    }
                    Err(e) => record.detail = format!("not applied: {e}"),
                }
            }
            FaultKind::Stall => {
                let hold = params.seconds(2.0, 4.0);
                let until = wall + hold;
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

    pub(super) fn truth(&self) -> Result<GroundTruth, SoakError> {
        match self.io.sim.ask(&SimRequest::Truth, Duration::from_secs(5))? {
            SimResponse::Truth { json, .. } => Ok(serde_json::from_str(&json)?),
            other => Err(SoakError::SimRefused { what: "a truth request".into(), answer: format!("{other:?}") }),
        }
    }

    /// The concrete world fault for `kind` in the kitchen as it is now.
    fn world_fault(&self, kind: FaultKind, params: &mut FaultParams) -> Result<String, WorldFaultError> {
        let truth = self.truth().map_err(|e| WorldFaultError::NoTruth(Box::new(e)))?;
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
                let object = params.pick(&present).ok_or(WorldFaultError::Nothing("no object to hide"))?;
                format!("hide:{object}@0s-{:.1}s", params.between(3.0, 15.0))
            }
            FaultKind::Move => {
                let object = *params.pick(&present).ok_or(WorldFaultError::Nothing("no object to move"))?;
                let now_at = truth.object(object).and_then(|o| o.workspace.clone());
                let places: Vec<&str> =
                    [ids::SIDEBOARD, ids::STOVE].into_iter().filter(|w| now_at.as_deref() != Some(*w)).collect();
                let to = params.pick(&places).ok_or(WorldFaultError::Nothing("nowhere to move it"))?;
                format!("move:{object}:{to}@0s")
            }
            FaultKind::Slip => {
                // A hand on the fridge's handle holds no object of the kitchen.
                match truth.hands.iter().find(|h| h.holding.as_deref().is_some_and(|o| truth.object(o).is_some())) {
                    Some(hand) => format!("slip:{}@0s", if hand.id == ids::RIGHT_HAND { "right" } else { "left" }),
                    None => format!("slip:after={}@0s-60s", params.between(5.0, 20.0) as u32),
                }
            }
            _ => return Err(WorldFaultError::NotInWorld(kind.to_string())),
        })
    }
}
