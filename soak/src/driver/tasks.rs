//! Tasks: resetting planner, executive and kitchen to the next variant, giving
//! the goal, running the task to its end and checking the world.

use std::time::{Duration, Instant};

use spoac_group::ProcessState;
use spoac_ipc_schema::docs::{SimRequest, SimResponse};
use spoac_ipc_schema::keys::{self, ids};
use spoac_ipc_schema::{CeaCommand, CeaCommandKind, PlanCommand, PlanCommandKind};
use spoac_sim::Variant;

use super::{
    CLOCK_STILL_TIMEOUT, Driver, PROCESSES, RECOVERY_TIMEOUT, RESEND_INTERVAL, RESET_TIMEOUT, SETTLE, SoakError, Task,
    UNREACHABLE_GRACE, goal_of, secs, world_problems,
};
use crate::record::{TaskOutcome, TaskRecord};

impl Driver {
    pub(super) fn reset_executive(&mut self) -> Result<(), SoakError> {
        let wanted = self.resetted + 1;
        let deadline = Instant::now() + RESET_TIMEOUT;
        while self.resetted < wanted {
            if Instant::now() >= deadline {
                return Err(SoakError::NoAnswer {
                    what: "the executive did not report `resetted`".into(),
                    timeout: RESET_TIMEOUT,
                });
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

    pub(super) fn send_goal(&mut self, formula: &str) -> Result<(), SoakError> {
        let sequence = self.next_sequence();
        self.io.plan_out.publish(PlanCommand::with_text(sequence, PlanCommandKind::SetGoal, formula)?)?;
        let sequence = self.next_sequence();
        self.io.plan_out.publish(PlanCommand::simple(sequence, PlanCommandKind::StartPlan))?;
        Ok(())
    }

    /// Resets planner, executive and kitchen to task `index`'s variant, gives the
    /// goal and waits until the planner has it.
    pub(super) fn begin_task(&mut self, index: usize, variant: Variant) -> Result<(), SoakError> {
        self.wait_group_running(index)?;
        self.start_recording(index);
        let formula = goal_of(&self.scenario, &variant)?;
        let sequence = self.next_sequence();
        self.io.plan_out.publish(PlanCommand::simple(sequence, PlanCommandKind::ResetState))?;
        self.pump_for(Duration::from_millis(200), false);
        self.reset_executive()?;
        self.reset_kitchen(index, &variant)?;
        // Let a frame of the new kitchen reach the executive, then forget the old one.
        self.pump_for(Duration::from_millis(300), false);
        self.reset_executive()?;
        self.tell_what_is_held(&variant)?;
        self.wait_goal_acknowledged(&formula)?;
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
            started: self.now(),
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
            goal_set_at: Some(self.now()),
        });
        Ok(())
    }

    /// A kill from the task before must be over (the planner and the sim must be up).
    fn wait_group_running(&mut self, index: usize) -> Result<(), SoakError> {
        let deadline = Instant::now() + RECOVERY_TIMEOUT;
        while self.active.is_some()
            || PROCESSES.iter().any(|role| self.process_state(role.as_str()) != Some(ProcessState::Running))
        {
            // A process the supervisor gave up on does not come back: say so now.
            if let Some(process) = PROCESSES
                .iter()
                .filter_map(|role| self.supervisor.process(role.as_str()))
                .find(|p| p.state == ProcessState::GaveUp)
            {
                return Err(SoakError::GaveUp {
                    task: index,
                    name: process.name.clone(),
                    restarts: process.restarts,
                    last_exit: process.last_exit.map_or("unknown".into(), |e| e.to_string()),
                });
            }
            if Instant::now() >= deadline {
                return Err(SoakError::NotRunning {
                    task: index,
                    processes: format!("{:?}", self.supervisor.status().processes),
                });
            }
            self.pump(false);
        }
        Ok(())
    }

    /// Asks the sim (again while it does not answer) for the task's kitchen.
    fn reset_kitchen(&mut self, index: usize, variant: &Variant) -> Result<(), SoakError> {
        let reset = SimRequest::Reset {
            layout: variant.to_string(),
            seed: self.options.seed.wrapping_add(index as u64),
            noise_m: self.options.noise_m,
            dropout: 0.0,
            faults: self.options.world_faults.clone(),
        };
        let deadline = Instant::now() + RESET_TIMEOUT;
        loop {
            match self.io.sim.ask(&reset, Duration::from_secs(5)) {
                Ok(SimResponse::Done { .. }) => return Ok(()),
                Ok(other) => {
                    return Err(SoakError::SimRefused {
                        what: format!("the reset to {variant}"),
                        answer: format!("{other:?}"),
                    });
                }
                Err(source) if Instant::now() >= deadline => {
                    return Err(SoakError::SimReset { variant: variant.to_string(), source });
                }
                Err(_) => self.pump(false),
            }
        }
    }

    /// Nothing sensed says which object a closed hand holds: tell the executive,
    /// as the operator would (the `assume` command, in order after the reset).
    fn tell_what_is_held(&mut self, variant: &Variant) -> Result<(), SoakError> {
        let Some((cup, hand)) = variant.hold else { return Ok(()) };
        let hand = ids::hand(hand);
        let cup = cup.id();
        let facts = [
            format!("{}({cup}, {hand})", keys::IN_HAND),
            format!("!{}({hand})", keys::HAND_EMPTY),
            format!("{}({cup})", keys::IS_OBJECT),
        ];
        for fact in facts {
            let told = spoac_executive::assume::parse_assumption(&fact)?;
            let sequence = self.next_sequence();
            self.io.cea_out.publish(told.command(sequence)?)?;
        }
        Ok(())
    }

    /// Gives the goal until the planner announces it.
    fn wait_goal_acknowledged(&mut self, formula: &str) -> Result<(), SoakError> {
        self.goal_acked = None;
        let deadline = Instant::now() + RESET_TIMEOUT;
        while self.goal_acked.as_deref() != Some(formula) {
            if Instant::now() >= deadline {
                return Err(SoakError::NoAnswer {
                    what: format!("the planner did not acknowledge the goal {formula}"),
                    timeout: RESET_TIMEOUT,
                });
            }
            self.send_goal(formula)?;
            let resend = Instant::now() + RESEND_INTERVAL;
            while self.goal_acked.as_deref() != Some(formula) && Instant::now() < resend {
                self.pump(false);
            }
        }
        Ok(())
    }

    /// Runs the current task to its end and records it.
    pub(super) fn finish_task(&mut self) {
        let (outcome, reason) = loop {
            self.pump(true);
            let now = self.now();
            let clock_still = self.clock.still_for();
            let holding = matches!(self.active, Some(super::Active::Stopped { .. } | super::Active::Killed { .. }));
            let Some(task) = &mut self.task else { return };
            if spoac_ipc_schema::shutdown::requested() {
                task.reported = true;
                break (TaskOutcome::Failed, Some("interrupted by the operator (SIGINT/SIGTERM)".to_owned()));
            }
            if task.sim_killed {
                break (TaskOutcome::Failed, Some("the simulator was killed: the kitchen is gone with it".to_owned()));
            }
            // Virtual time that stands still with no fault holding it: whoever
            // holds the barrier hangs, and the task could never time out.
            if !holding && clock_still >= CLOCK_STILL_TIMEOUT {
                task.reported = true;
                break (
                    TaskOutcome::Failed,
                    Some(format!(
                        "virtual time stood still for {} s (wall) with no fault holding it",
                        CLOCK_STILL_TIMEOUT.as_secs()
                    )),
                );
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
                && now.saturating_sub(since) >= UNREACHABLE_GRACE
            {
                break (
                    TaskOutcome::Failed,
                    Some(format!("goal unreachable for {} s: {}", UNREACHABLE_GRACE.as_secs(), task.unreachable_text)),
                );
            }
            if now.saturating_sub(task.started) >= task.timeout {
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
        let recording = self.stop_recording(outcome);
        let Some(task) = self.task.take() else { return };
        let ended_s = self.now_s();
        let started_s = secs(task.started);
        self.say(format!(
            "task {} {} in {:.0} s{}",
            task.index,
            if outcome == TaskOutcome::Achieved { "ACHIEVED" } else { "FAILED" },
            ended_s - started_s,
            reason.as_ref().map(|r| format!(": {r}")).unwrap_or_default()
        ));
        if self.records.tasks.len() < crate::record::MAX_SAMPLES {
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
                recording,
            });
        }
    }

    /// Starts recording task `index` into its own file; a recorder that does not
    /// start is said and the task runs unrecorded.
    fn start_recording(&mut self, index: usize) {
        let Some(record) = &self.options.record else { return };
        let path = record.dir.join(format!("task-{index:04}.mcap"));
        let mut options = spoac_record::RecorderOptions::new(&path);
        // On virtual time the recorder joins the clock's barrier and misses nothing.
        options.clock = self.clock.kind();
        match spoac_record::Background::start(&self.options.group, options) {
            Ok(recorder) => self.recording = Some((recorder, path)),
            Err(e) => self.say(format!("task {index} is not recorded: {e}")),
        }
    }

    /// Finishes the task's file; keeps it if the options say so. Returns the kept file.
    fn stop_recording(&mut self, outcome: TaskOutcome) -> Option<String> {
        let (recorder, path) = self.recording.take()?;
        let keep = self.options.record.as_ref().map(|r| r.keep);
        match recorder.stop() {
            Ok(summary) if summary.stats.lost() > 0 => {
                self.say(format!("the recorder lost {} messages of this task", summary.stats.lost()));
            }
            Ok(_) => {}
            Err(e) => self.say(format!("the task's recording did not finish cleanly: {e}")),
        }
        if outcome == TaskOutcome::Achieved && keep == Some(super::KeepRecordings::Failed) {
            let _ = std::fs::remove_file(&path);
            return None;
        }
        Some(path.display().to_string())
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
