//! Action configuration checked against the registry (`keys::ACTION_CONFIG_KEYS`):
//! a symbol outside a key's values or a value of the wrong kind is reported where
//! it is written, naming the OAC and the key, and every other document still loads.

use spoac_ipc_schema::keys::{self, ValueKind};
use spoac_ipc_schema::{ConfigStatus, Value};

use super::tests::{configure, name, only_problem, problems_in, request, shipped, sym};
use super::*;

const MOVE: &str = r#"{"name": "move", "params": ["l1", "l2"], "action": "GoTo"}"#;

const GRASP_SIDEWAYS: &str = r#"{
  "name": "grab",
  "params": ["x", "l", "h"],
  "action": "Grasp",
  "config": {"approach": "sideways"}
}"#;

const DOOR_STANDOFF_STRING: &str = r#"{
  "name": "open-far",
  "params": ["l", "h"],
  "action": "OpenDoor",
  "config": {"mode": "partial", "handle_standoff": "far"}
}"#;

const RULE_BAD_APPROACH: &str = r#"{
  "name": "pick",
  "params": ["x", "l", "h"],
  "action": "Grasp",
  "config": {"approach": "top"},
  "match": [
    {"x": {"ivt.name": "burti"}, "action": "BoxGrasp"},
    {"x": {"ivt.name": "cup"}, "config": {"approach": "diagonal"}}
  ]
}"#;

const CLOSE_HINGE_UP: &str = r#"{
  "name": "shut",
  "params": ["l", "h"],
  "action": "CloseDoor",
  "config": {"hinge_side": "up", "handle_standoff": 0.1}
}"#;

const LOOK_PAN_STRING: &str =
    r#"{"name": "glance", "params": [], "action": "LookAround", "config": {"pan": "wide", "tilt": 0.4}}"#;

const DOOR_STANDOFF_INTEGER: &str = r#"{
  "name": "open-near",
  "params": ["l", "h"],
  "action": "OpenDoor",
  "config": {"mode": "complete", "hinge_side": "left", "handle_standoff": 1}
}"#;

fn library() -> Loaded {
    Library::from_texts(
        "lib",
        &[
            ("lib/oacs/move.json", MOVE),
            ("lib/oacs/grab.json", GRASP_SIDEWAYS),
            ("lib/oacs/open-far.json", DOOR_STANDOFF_STRING),
            ("lib/oacs/pick.json", RULE_BAD_APPROACH),
            ("lib/oacs/shut.json", CLOSE_HINGE_UP),
            ("lib/oacs/glance.json", LOOK_PAN_STRING),
            ("lib/oacs/open-near.json", DOOR_STANDOFF_INTEGER),
        ],
    )
}

/// The only problem of `file` is a `ConfigValue` at `needle`: returns (oac, context, key, expected).
fn config_problem<'a>(
    report: &'a Report,
    file: &str,
    text: &str,
    needle: &str,
) -> (&'a str, &'a str, &'a str, &'a str) {
    match only_problem(report, file, text, needle) {
        ProblemKind::ConfigValue { oac, context, key, expected, .. } => (oac, context, key, expected),
        other => panic!("{file}: expected a config value problem, got {other}"),
    }
}

#[test]
fn a_grasp_approach_outside_the_registry_is_reported_at_the_value_with_oac_and_key() {
    let report = library().report;
    let (oac, context, key, expected) = config_problem(&report, "lib/oacs/grab.json", GRASP_SIDEWAYS, "\"sideways\"");
    assert_eq!((oac, context, key, expected), ("grab", "the default", "approach", "one of front, horizontal, top"));
    let line = problems_in(&report, "lib/oacs/grab.json")[0].to_string();
    assert_eq!(
        line,
        "lib/oacs/grab.json:5:26: the default of OAC grab: config \"approach\" of action Grasp is \"sideways\"; \
         expected one of front, horizontal, top"
    );
}

#[test]
fn an_open_door_standoff_given_as_a_string_must_be_a_number() {
    let report = library().report;
    let (oac, _, key, expected) = config_problem(&report, "lib/oacs/open-far.json", DOOR_STANDOFF_STRING, "\"far\"");
    assert_eq!((oac, key, expected), ("open-far", "handle_standoff", "a number"));
    let line = problems_in(&report, "lib/oacs/open-far.json")[0].to_string();
    assert!(line.starts_with("lib/oacs/open-far.json:5:52: "), "{line}");
    assert!(
        line.contains("OAC open-far") && line.contains("\"handle_standoff\"") && line.contains("\"far\""),
        "{line}"
    );
}

#[test]
fn a_match_rule_config_is_checked_against_the_action_it_selects() {
    let report = library().report;
    // Rule 1 switches to BoxGrasp and inherits approach "top", which BoxGrasp accepts;
    // rule 2 keeps Grasp with an approach no skill has.
    let (oac, context, key, _) = config_problem(&report, "lib/oacs/pick.json", RULE_BAD_APPROACH, "\"diagonal\"");
    assert_eq!((oac, context, key), ("pick", "match rule 2", "approach"));
}

#[test]
fn a_close_door_hinge_side_and_a_look_around_pan_are_checked_too() {
    let report = library().report;
    let (oac, _, key, expected) = config_problem(&report, "lib/oacs/shut.json", CLOSE_HINGE_UP, "\"up\"");
    assert_eq!((oac, key, expected), ("shut", "hinge_side", "one of left, right"));
    let (oac, _, key, expected) = config_problem(&report, "lib/oacs/glance.json", LOOK_PAN_STRING, "\"wide\"");
    assert_eq!((oac, key, expected), ("glance", "pan", "a number"));
}

#[test]
fn documents_with_good_configuration_load_beside_bad_ones() {
    let Loaded { library, report } = library();
    assert_eq!(library.oac_names().collect::<Vec<_>>(), ["move", "open-near"]);
    assert_eq!(report.problems.len(), 5, "{report}");
}

#[test]
fn an_integer_for_a_number_key_reaches_the_action_as_a_float() {
    let library = library().library;
    let response = configure(&library, &request("open-near", &["Fridge", "rightHand"], &[]));
    assert_eq!(response.status, ConfigStatus::Default);
    assert_eq!(response.config_value(keys::config::HANDLE_STANDOFF), Some(Value::Float(1.0)));
    assert_eq!(response.config_value(keys::config::HINGE_SIDE), Some(sym("left")));
}

#[test]
fn every_registered_symbol_and_a_number_for_every_number_key_load() {
    let mut texts = Vec::new();
    for (index, spec) in ACTION_CONFIG_KEYS.iter().enumerate() {
        let values: Vec<String> = match spec.kind {
            ValueKind::Symbol => spec.values.iter().map(|v| format!("{v:?}")).collect(),
            ValueKind::Float => vec!["0.25".into(), "2".into()],
            other => panic!("{}.{}: no fixture for {other:?} keys", spec.action, spec.key),
        };
        for (v, value) in values.iter().enumerate() {
            // Required keys of the same action (OpenDoor's mode) are given their first value.
            let mut config: Vec<String> = ACTION_CONFIG_KEYS
                .iter()
                .filter(|r| r.action == spec.action && r.required && r.key != spec.key)
                .map(|r| format!("{:?}: {:?}", r.key, r.values[0]))
                .collect();
            config.push(format!("{:?}: {value}", spec.key));
            let text = format!(
                r#"{{"name": "o{index}-{v}", "params": [], "action": {:?}, "config": {{{}}}}}"#,
                spec.action,
                config.join(", ")
            );
            texts.push((format!("lib/oacs/o{index}-{v}.json"), text));
        }
    }
    let borrowed: Vec<(&str, &str)> = texts.iter().map(|(p, t)| (p.as_str(), t.as_str())).collect();
    let loaded = Library::from_texts("lib", &borrowed);
    assert!(loaded.report.is_clean(), "{}", loaded.report);
    assert_eq!(loaded.library.oac_names().count(), texts.len());
}

#[test]
fn the_loader_checks_names_against_the_shared_registry() {
    assert_eq!(KNOWN_ACTIONS, keys::ACTIONS.as_slice());
    assert_eq!(KNOWN_ACTIVITY_CONTROLLERS, keys::CONTROLLERS.as_slice());
    assert_eq!(KNOWN_PERCEPTION_HANDLERS, keys::HANDLERS.as_slice());
    assert!(KNOWN_ACTIONS.contains(&SUPER_OAC_ACTION));
    // The shipped library gives only values its actions accept.
    let library = shipped();
    let response = configure(&library, &request("open-partial", &["Fridge", "rightHand"], &[]));
    assert_eq!(response.config_value(keys::config::MODE), Some(Value::Symbol(name("partial"))));
}

const TWO_CUP_RULES: &str = r#"{
  "name": "pick",
  "params": ["x", "l", "h"],
  "action": "Grasp",
  "match": [
    {"x": {"ivt.name": "cup"}, "action": "BoxGrasp"},
    {"x": {"ivt.name": "cup"}, "action": "Grasp"}
  ]
}"#;

#[test]
fn where_several_rules_hold_the_best_scored_one_configures_and_equal_scores_keep_the_first() {
    let library = Library::from_texts("lib", &[("lib/oacs/pick.json", TWO_CUP_RULES)]).into_clean().unwrap();
    let cup = request("pick", &["cup1", "Stove", "rightHand"], &[("cup1", &[("ivt.name", sym("cup"))])]);
    let ranked = |score: &dyn Fn(&str, usize) -> f64| {
        let mut slot = core::mem::MaybeUninit::uninit();
        *library.action_config_ranked(&cup, &mut slot, score)
    };
    let first = configure(&library, &cup);
    assert_eq!((first.matched_rule, first.action.as_str()), (0, "BoxGrasp"));
    let equal = ranked(&|_, _| 0.5);
    assert_eq!((equal.matched_rule, equal.action.as_str()), (0, "BoxGrasp"));
    let second_works = ranked(&|oac, rule| if oac == "pick" && rule == 1 { 0.9 } else { 0.2 });
    assert_eq!(
        (second_works.status, second_works.matched_rule, second_works.action.as_str()),
        (ConfigStatus::Matched, 1, "Grasp")
    );
    // No rule holds for a bowl: the default, whatever the scores.
    let bowl = request("pick", &["bowl1", "Stove", "rightHand"], &[("bowl1", &[("ivt.name", sym("bowl"))])]);
    let mut slot = core::mem::MaybeUninit::uninit();
    let default = *library.action_config_ranked(&bowl, &mut slot, &|_, rule| rule as f64);
    assert_eq!((default.status, default.matched_rule), (ConfigStatus::Default, -1));
}
