//! `spoac replay FILE --decide planner`: today's planner re-run on a recording's
//! inputs, its decisions compared with the recorded ones
//! ([`spoac_roles::planner::replay`] does the re-running and the comparing; this
//! module takes them out of the file).

use spoac_ipc_schema::services;
use spoac_ipc_schema::{CeaCommand, CeaEvent, PlanCommand, PlannerEvent, StmSnapshot};
use spoac_planner::SearchConfig;
use spoac_planner::monitor::{Policy, UnknownPolicy};
use spoac_roles::planner::replay::{
    Comparison, Decision, Input, Replay, Timed, executive_order, instance_base_of, is_planner_decision,
};
use spoac_roles::planner::{DomainError, StepCosts};

use crate::channels::{RecordedScenario, RecordedStepCosts, SCENARIO_TOPIC, STEP_COSTS_TOPIC};
use crate::reader::{ReadError, Recording};

/// The decision replay could not run.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DecideError {
    /// The recording does not say what the planner planned with.
    #[error(
        "{path}: no {SCENARIO_TOPIC} channel: the recorder never got the planner's scenario \
         (record with the planner and long-term memory running)"
    )]
    NoScenario {
        /// The file.
        path: String,
    },
    /// A message does not decode.
    #[error(transparent)]
    Read(#[from] ReadError),
    /// The recorded policy is not one this build knows.
    #[error("the recorded planner's policy")]
    Policy(#[from] UnknownPolicy),
    /// The recorded OACs do not make a planning domain for today's planner.
    #[error(transparent)]
    Domain(#[from] DomainError),
}

/// What a decision replay found.
#[derive(Debug)]
pub struct DecideReport {
    /// The comparison of recorded and replayed decisions.
    pub comparison: Comparison,
    /// Decisions in the recording.
    pub recorded: usize,
    /// Decisions the replay took.
    pub replayed: usize,
    /// Inputs fed.
    pub inputs: usize,
    /// The policy the replay ran with.
    pub policy: Policy,
    /// Plan commands the planner refused, with why.
    pub refused: Vec<String>,
    /// Attempts of the episodic memory the recorded planner's step costs started from
    /// (`None`: it costed every step the same).
    pub step_costs: Option<u64>,
}

impl core::fmt::Display for DecideReport {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        writeln!(
            f,
            "decision replay (planner, policy {}): {} inputs, {} recorded decisions, {} replayed",
            self.policy.name(),
            self.inputs,
            self.recorded,
            self.replayed
        )?;
        if let Some(attempts) = self.step_costs {
            writeln!(
                f,
                "  step costs from {attempts} recorded attempts of the episodic memory, counted on from the events"
            )?;
        }
        for refusal in &self.refused {
            writeln!(f, "  refused: {refusal}")?;
        }
        write!(f, "{}", self.comparison)
    }
}

/// The planner's inputs in the recording, in the order the planner reads them.
pub fn planner_inputs(recording: &Recording) -> Result<Vec<Timed<Input>>, ReadError> {
    let mut inputs = Vec::new();
    for (index, m) in recording.messages.iter().enumerate() {
        let value = if m.topic == services::PLAN_COMMANDS.path {
            Input::Plan(*recording.decode::<PlanCommand>(index)?)
        } else if m.topic == services::CEA_EVENTS.path {
            Input::Cea(*recording.decode::<CeaEvent>(index)?)
        } else if m.topic == services::CEA_SNAPSHOT.path {
            Input::Snapshot(recording.decode::<StmSnapshot>(index)?)
        } else {
            continue;
        };
        inputs.push(Timed { at_ns: m.log_ns, value });
    }
    executive_order(&mut inputs);
    Ok(inputs)
}

/// The planner's decisions in the recording: its commands to the executive and its events.
pub fn recorded_decisions(recording: &Recording) -> Result<Vec<Timed<Decision>>, ReadError> {
    let mut decisions = Vec::new();
    for (index, m) in recording.messages.iter().enumerate() {
        let value = if m.topic == services::CEA_COMMANDS.path {
            let command = *recording.decode::<CeaCommand>(index)?;
            if !is_planner_decision(&command) {
                continue;
            }
            Decision::Command(command)
        } else if m.topic == services::PLAN_EVENTS.path {
            Decision::Event(*recording.decode::<PlannerEvent>(index)?)
        } else {
            continue;
        };
        decisions.push(Timed { at_ns: m.log_ns, value });
    }
    Ok(decisions)
}

/// The first document on `topic`, decoded (`None`: the recording has none).
fn first_document<T: serde::de::DeserializeOwned>(
    recording: &Recording,
    topic: &str,
) -> Result<Option<T>, DecideError> {
    let Some((index, message)) = recording.topic(topic).next() else { return Ok(None) };
    message.document::<T>().map(Some).map_err(|source| {
        DecideError::Read(ReadError::Decode {
            path: recording.path.clone(),
            topic: topic.to_owned(),
            index,
            log_ns: message.log_ns,
            source: Box::new(source),
        })
    })
}

/// The scenario document the recorder wrote (the first one).
pub fn recorded_scenario(recording: &Recording) -> Result<RecordedScenario, DecideError> {
    first_document(recording, SCENARIO_TOPIC)?
        .ok_or_else(|| DecideError::NoScenario { path: recording.path.display().to_string() })
}

/// What the recorded planner's step costs started from, if it costed steps.
pub fn recorded_step_costs(recording: &Recording) -> Result<Option<RecordedStepCosts>, DecideError> {
    first_document(recording, STEP_COSTS_TOPIC)
}

/// Re-runs today's planner on `recording` (with the recorded policy unless
/// `policy` says otherwise) and compares its decisions with the recorded ones.
pub fn decide(
    recording: &Recording,
    policy: Option<Policy>,
    search: SearchConfig,
) -> Result<DecideReport, DecideError> {
    let scenario = recorded_scenario(recording)?;
    let policy = match policy {
        Some(p) => p,
        None => Policy::parse(&scenario.policy)?,
    };
    let recorded = recorded_decisions(recording)?;
    let inputs = planner_inputs(recording)?;
    let mut replay = Replay::new(scenario.scenario, scenario.actions, policy, search)?;
    if let Some(base) = instance_base_of(&recorded) {
        replay = replay.with_instance_base(base);
    }
    let step_costs = recorded_step_costs(recording)?.map(|recorded| StepCosts::from_rows(recorded.rows));
    let served = step_costs.as_ref().map(StepCosts::served);
    if let Some(costs) = step_costs {
        replay = replay.with_step_costs(costs);
    }
    let fed = inputs.len();
    for input in inputs {
        replay.feed(input);
    }
    Ok(DecideReport {
        comparison: replay.compare(&recorded),
        recorded: recorded.len(),
        replayed: replay.decisions().len(),
        inputs: fed,
        policy,
        refused: replay.refused().iter().map(|r| r.value.clone()).collect(),
        step_costs: served,
    })
}

/// The channels a decision replay of the planner reads: its inputs, its
/// decisions, the scenario and the step costs' counts. A recording trimmed to them
/// ([`crate::writer::rewrite_packed`]) is small enough to keep as a test fixture.
pub const PLANNER_TOPICS: [&str; 7] = [
    services::PLAN_COMMANDS.path,
    services::CEA_EVENTS.path,
    services::CEA_SNAPSHOT.path,
    services::CEA_COMMANDS.path,
    services::PLAN_EVENTS.path,
    SCENARIO_TOPIC,
    STEP_COSTS_TOPIC,
];
