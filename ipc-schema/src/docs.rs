//! Cold-path documents that cross processes as postcard-encoded byte slices:
//! scenario and action definitions from long-term memory (`ltm/query`), symbol and
//! action definitions from the planner (`plan/definitions`). Variable-size by
//! nature, so they are serde types rather than shared-memory layouts; the loop
//! never touches them.

use serde::{Deserialize, Serialize};

/// Version of the byte-encoded documents; bump on any change of the types below.
pub const DOCS_VERSION: u32 = 3;

/// The planner's view of an OAC (thesis 4.6.6 getAction): name, parameters and
/// the PKS precondition and effect text. OACs without a planning definition
/// (`look-around`) have empty `precondition` and `effect` and `plannable == false`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ActionDefinition {
    /// OAC name (`grasp`).
    pub name: String,
    /// Parameter names without `?` (`["x", "l", "h"]`).
    pub params: Vec<String>,
    /// PKS precondition formula.
    pub precondition: String,
    /// PKS effect list.
    pub effect: String,
    /// Whether the planner may use the OAC.
    pub plannable: bool,
}

/// A goal the scenario predefines, with placeholders such as `$CUP`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct GoalTemplate {
    /// Goal name (`make-drink`).
    pub name: String,
    /// PKS goal formula with `$PLACEHOLDER`s.
    pub formula: String,
    /// The placeholders it uses, without `$` (`["CUP", "JUICE"]`).
    pub placeholders: Vec<String>,
}

/// A scenario (thesis 4.4, 5.3): how to set up the executive and what the planner sees.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ScenarioDefinition {
    /// Scenario name (`make-drink`).
    pub name: String,
    /// Activity controllers the executive enables.
    pub activity_controllers: Vec<String>,
    /// Perception handlers the executive chains, in order.
    pub perception_handlers: Vec<String>,
    /// STM properties exposed to the planner as predicates, with arity.
    pub predicates: Vec<SymbolArity>,
    /// STM properties exposed to the planner as functions, with arity.
    pub functions: Vec<SymbolArity>,
    /// OACs available in this scenario.
    pub oacs: Vec<String>,
    /// Predefined goals.
    pub goals: Vec<GoalTemplate>,
    /// Domain-specific update rules (PKS effect text), if any.
    pub update_rules: Vec<String>,
    /// Decay horizon per STM key for this scenario (keys not listed never decay).
    pub decay_horizons: Vec<DecayHorizon>,
    /// Background knowledge: ground PKS facts the planner assumes unless
    /// perception says otherwise (`objLocation(applejuice, Fridge)`).
    pub background: Vec<String>,
}

/// How long an STM property stays valid without being re-perceived.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct DecayHorizon {
    /// STM key (`ivt.seen`, `objLocation`).
    pub key: String,
    /// Horizon in ms; 0 = never decays.
    pub horizon_ms: u32,
}

/// A predicate or function name with its arity.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct SymbolArity {
    /// Name (`onTopOf`).
    pub name: String,
    /// Number of arguments.
    pub arity: u8,
}

/// Success counts and durations of one OAC × object class × hand, from the
/// episodic memory (a stopped episode is no attempt).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ReliabilityRow {
    /// OAC name.
    pub oac: String,
    /// Object class (`ivt.name`), if the OAC had an object.
    pub object_class: Option<String>,
    /// Hand id, if any.
    pub hand: Option<String>,
    /// Finished plus failed.
    pub attempts: u64,
    /// Finished.
    pub successes: u64,
    /// Sum of the ticks of the attempts that started.
    pub ticks: u64,
    /// How many attempts started (the divisor of `ticks`).
    pub timed: u64,
}

/// A request on `ltm/query`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub enum LtmRequest {
    /// getScenario(name).
    GetScenario(String),
    /// getAction(oac).
    GetAction(String),
    /// Every OAC's definition of a scenario, in scenario order.
    GetScenarioActions(String),
    /// Names of every scenario and OAC in the library.
    ListLibrary,
    /// The episodic memory's success counts per OAC × object class × hand
    /// (v3; an LTM without an episode file answers with nothing recorded).
    GetReliability,
    /// The library's digest ([`crate::library::library_digest`]; appended).
    GetDigest,
}

/// The answer on `ltm/query`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub enum LtmResponse {
    /// A scenario.
    Scenario(ScenarioDefinition),
    /// One action definition.
    Action(ActionDefinition),
    /// Several action definitions.
    Actions(Vec<ActionDefinition>),
    /// Library contents.
    Library {
        /// Scenario names.
        scenarios: Vec<String>,
        /// OAC names.
        oacs: Vec<String>,
    },
    /// Nothing of that name: says what was looked for.
    NotFound(String),
    /// The request could not be decoded or served.
    Error(String),
    /// Success counts of the episodic memory (v3; appended, so that the
    /// variants before it keep their postcard indices).
    Reliability {
        /// Whether this LTM records episodes (`spoac ltm --episodes FILE`).
        recording: bool,
        /// One row per OAC × object class × hand with attempts.
        rows: Vec<ReliabilityRow>,
    },
    /// What library this LTM serves (appended, as `Reliability`).
    Digest(crate::library::LtmAbout),
}

/// Symbols the planner currently uses (thesis 4.6.5 getSymbols).
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct SymbolDefinitions {
    /// Predicates with arity.
    pub predicates: Vec<SymbolArity>,
    /// Functions with arity.
    pub functions: Vec<SymbolArity>,
    /// Constants (STM object ids).
    pub constants: Vec<String>,
}

/// A request on `plan/definitions`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub enum PlannerDefinitionsRequest {
    /// getActionDefinitions.
    ActionDefinitions,
    /// getSymbols.
    Symbols,
    /// The episodic memory's counts the planner started from (v3): what a
    /// recording needs to replay decisions made with step costs.
    StepCosts,
}

/// The answer on `plan/definitions`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub enum PlannerDefinitionsResponse {
    /// Action definitions in use.
    ActionDefinitions(Vec<ActionDefinition>),
    /// Symbols in use.
    Symbols(SymbolDefinitions),
    /// Not configured yet, or undecodable request.
    Error(String),
    /// The counts the planner's step costs started from; `enabled: false` when
    /// every step costs the same (no episodic memory, or `--step-costs off`).
    StepCosts {
        /// Whether the planner costs steps by the episodic memory.
        enabled: bool,
        /// The rows the LTM served when the planner started.
        rows: Vec<ReliabilityRow>,
    },
}

/// A request on `sim/control`: how a test harness (the soak driver) resets and
/// disturbs the simulated kitchen between and during tasks. The robot's own
/// software never sends it; a real robot has no such service.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum SimRequest {
    /// Rebuild the kitchen in place (the clock runs on): `layout` is a preset name
    /// or a variant spec (`cups=2,stacked,seed=7`); `faults` is a fault spec whose
    /// times count from the reset; noise σ (m) and dropout become the configured ones.
    Reset {
        /// Preset or variant spec.
        layout: String,
        /// Seed of the sensor noise.
        seed: u64,
        /// Detection noise σ (m).
        noise_m: f32,
        /// Detection dropout probability.
        dropout: f32,
        /// Fault spec, times from the reset.
        faults: String,
    },
    /// Schedule the faults of a fault spec, times counted from now.
    Inject {
        /// Fault spec (`hide:cup1@0s-5s,noise:0.02@0s-10s`).
        faults: String,
    },
    /// The ground truth now.
    Truth,
    /// Virtual time started with `hold`: let the clock run from tick 0 (a
    /// harness sends its goal first, so the run does not depend on how fast it
    /// was). Elsewhere: nothing happens.
    StartClock,
}

/// The answer on `sim/control`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum SimResponse {
    /// Applied at this sim tick.
    Done {
        /// The sim's tick.
        tick: u64,
    },
    /// The ground truth (the perception crate's `GroundTruth`) as one line of JSON.
    Truth {
        /// The sim's tick.
        tick: u64,
        /// The JSON.
        json: String,
    },
    /// Refused; nothing changed. Says what and why.
    Error(String),
}

/// A postcard-encoded document failed to encode or decode.
#[derive(Debug, thiserror::Error)]
#[error("postcard {what} failed: {source}")]
pub struct CodecError {
    /// "encode" or "decode".
    pub what: &'static str,
    /// The underlying error.
    #[source]
    pub source: postcard::Error,
}

/// Encodes a document with postcard.
pub fn encode<T: Serialize>(value: &T) -> Result<Vec<u8>, CodecError> {
    postcard::to_allocvec(value).map_err(|source| CodecError { what: "encode", source })
}

/// Decodes a document with postcard.
pub fn decode<'a, T: Deserialize<'a>>(bytes: &'a [u8]) -> Result<T, CodecError> {
    postcard::from_bytes(bytes).map_err(|source| CodecError { what: "decode", source })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ltm_documents_round_trip_through_postcard() {
        let response = LtmResponse::Action(ActionDefinition {
            name: "move".into(),
            params: vec!["l1".into(), "l2".into()],
            precondition: "K(isLocation(?l1)) & K(isLocation(?l2))".into(),
            effect: "add(Kf, robotLocation = ?l2)".into(),
            plannable: true,
        });
        let bytes = encode(&response).unwrap();
        assert_eq!(decode::<LtmResponse>(&bytes).unwrap(), response);
    }

    #[test]
    fn sim_control_documents_round_trip_through_postcard() {
        let request = SimRequest::Reset {
            layout: "cups=2,stacked".into(),
            seed: 3,
            noise_m: 0.005,
            dropout: 0.0,
            faults: "hide:cup1@1s-2s".into(),
        };
        assert_eq!(decode::<SimRequest>(&encode(&request).unwrap()).unwrap(), request);
        let response = SimResponse::Truth { tick: 9, json: "{}".into() };
        assert_eq!(decode::<SimResponse>(&encode(&response).unwrap()).unwrap(), response);
    }

    #[test]
    fn truncated_bytes_fail_to_decode_with_a_message() {
        let bytes = encode(&LtmRequest::GetScenario("make-drink".into())).unwrap();
        let err = decode::<LtmRequest>(&bytes[..bytes.len() - 3]).unwrap_err();
        assert!(err.to_string().contains("decode"), "{err}");
    }
}
