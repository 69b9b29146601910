//! The recorder's ask thread: on a node of its own (a request may wait for its
//! answer; the receive thread must not), it asks the simulator for its ground
//! truth every [`TRUTH_PERIOD`] and, whenever the planner names a scenario it has
//! not recorded yet, asks long-term memory for its definitions.

use core::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use crossbeam::channel::Sender;
use spoac_ipc_schema::docs::{self, PlannerDefinitionsRequest, PlannerDefinitionsResponse, SimRequest};
use spoac_ipc_schema::services;
use spoac_ipc_schema::{PlannerInfoQuery, PlannerInfoRequest, Transport};

use crate::channels::{RecordedScenario, RecordedStepCosts};
use crate::recorder::{AskReport, Item, TRUTH_PERIOD};
use crate::writer::unix_ns;

/// How long one answer may take.
pub const ANSWER_TIMEOUT: Duration = Duration::from_millis(500);

/// What the ask thread needs.
#[derive(Debug)]
pub struct AskOptions {
    /// The group.
    pub group: String,
    /// The write thread's queue.
    pub queue: Sender<Item>,
    /// Counts for the receive thread.
    pub reports: Sender<AskReport>,
    /// Set when the recorder stops.
    pub stop: Arc<AtomicBool>,
}

/// Runs until `options.stop`; every failure is logged and tried again next period.
pub fn ask_loop(options: AskOptions) {
    let transport = match Transport::open(&options.group, spoac_ipc_schema::Role::Recorder) {
        Ok(t) => t,
        Err(e) => {
            tracing::warn!("recorder: no ground truth or scenario will be recorded: {e}");
            return;
        }
    };
    let mut scenario: Option<(String, String)> = None;
    // Whether the planner has said what its step costs started from (asked
    // again each period until it answers).
    let mut step_costs_known = false;
    let mut next = Instant::now();
    while !options.stop.load(Ordering::SeqCst) {
        if Instant::now() < next {
            std::thread::sleep(Duration::from_millis(20));
            continue;
        }
        next += TRUTH_PERIOD;
        let queued = ask_truth(&transport)
            .is_some_and(|bytes| options.queue.try_send(Item::Truth { log_ns: unix_ns(), bytes }).is_ok());
        let report = if queued { AskReport::Truth } else { AskReport::TruthTimeout };
        let _ = options.reports.try_send(report);
        if let Some((name, policy)) = planner_scenario(&transport)
            && scenario.as_ref() != Some(&(name.clone(), policy.clone()))
            && let Some(bytes) = ask_scenario(&transport, &name, &policy)
            && options.queue.try_send(Item::Scenario { log_ns: unix_ns(), bytes }).is_ok()
        {
            scenario = Some((name, policy));
            step_costs_known = false;
        }
        // With the scenario, what the planner's step costs started from (if it has any).
        if scenario.is_some() && !step_costs_known {
            match ask_step_costs(&transport) {
                StepCostsAnswer::Costs(bytes) => {
                    step_costs_known = options.queue.try_send(Item::StepCosts { log_ns: unix_ns(), bytes }).is_ok();
                }
                StepCostsAnswer::EveryStepAlike => step_costs_known = true,
                StepCostsAnswer::NoAnswer => {}
            }
        }
    }
}

/// What the planner said about its step costs.
enum StepCostsAnswer {
    /// The counts they started from, as a postcard [`RecordedStepCosts`].
    Costs(Vec<u8>),
    /// It costs every step the same (or is too old to say): nothing to record.
    EveryStepAlike,
    /// No planner, or no answer in time: ask again.
    NoAnswer,
}

/// The simulator's answer to [`SimRequest::Truth`], as its bytes.
fn ask_truth(transport: &Transport) -> Option<Vec<u8>> {
    let client = transport.byte_client(&services::SIM_CONTROL).ok()?;
    let request = docs::encode(&SimRequest::Truth).ok()?;
    let pending = client.request_bytes(&request).ok()?;
    if pending.number_of_server_connections() == 0 {
        return None;
    }
    let answer = spoac_ipc_schema::wait_response_bytes(&pending, ANSWER_TIMEOUT).ok()??;
    Some(answer.payload().to_vec())
}

/// The scenario the planner has loaded and its policy, if a planner answers.
fn planner_scenario(transport: &Transport) -> Option<(String, String)> {
    let client = transport.client(&services::PLAN_INFO).ok()?;
    let pending = client.request(PlannerInfoRequest { query: PlannerInfoQuery::All, max: 0 }).ok()?;
    if pending.number_of_server_connections() == 0 {
        return None;
    }
    let answer = spoac_ipc_schema::wait_response(&pending, ANSWER_TIMEOUT).ok()??;
    let name = answer.scenario.as_str();
    (!name.is_empty()).then(|| (name.to_owned(), answer.policy.as_str().to_owned()))
}

/// Asks the planner what its step costs started from.
fn ask_step_costs(transport: &Transport) -> StepCostsAnswer {
    let asked = (|| {
        let client = transport.byte_client(&services::PLAN_DEFINITIONS).ok()?;
        let pending = client.request_bytes(&docs::encode(&PlannerDefinitionsRequest::StepCosts).ok()?).ok()?;
        if pending.number_of_server_connections() == 0 {
            return None;
        }
        let answer = spoac_ipc_schema::wait_response_bytes(&pending, ANSWER_TIMEOUT).ok()??;
        Some(docs::decode::<PlannerDefinitionsResponse>(answer.payload()))
    })();
    match asked {
        None => StepCostsAnswer::NoAnswer,
        Some(Ok(PlannerDefinitionsResponse::StepCosts { enabled: true, rows })) => {
            docs::encode(&RecordedStepCosts { rows }).map_or(StepCostsAnswer::EveryStepAlike, StepCostsAnswer::Costs)
        }
        Some(_) => StepCostsAnswer::EveryStepAlike,
    }
}

/// The scenario's definitions from long-term memory, as a postcard [`RecordedScenario`].
fn ask_scenario(transport: &Transport, name: &str, policy: &str) -> Option<Vec<u8>> {
    match spoac_roles::planner::fetch_scenario(transport, name, ANSWER_TIMEOUT) {
        Ok((scenario, actions)) => {
            docs::encode(&RecordedScenario { scenario, actions, policy: policy.to_owned() }).ok()
        }
        Err(e) => {
            tracing::warn!("recorder: scenario {name:?} not recorded: {e}");
            None
        }
    }
}
