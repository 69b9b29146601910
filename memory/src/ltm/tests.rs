//! Loading, checking and querying libraries: the shipped one and malformed ones.

use core::mem::MaybeUninit;

use spoac_ipc_schema::docs::{LtmRequest, LtmResponse, decode, encode};
use spoac_ipc_schema::{ActionConfigRequest, ActionConfigResponse, ConfigStatus, Name, OacInstance, Value};

use super::*;

pub(super) fn shipped() -> Library {
    match Library::load(BUILTIN_LIBRARY_DIR).unwrap().into_clean() {
        Ok(library) => library,
        Err(report) => panic!("{report}"),
    }
}

pub(super) fn name(s: &str) -> Name {
    Name::new(s).unwrap()
}

/// A request for `oac(params)` carrying objects with (key, value) properties.
pub(super) fn request(oac: &str, params: &[&str], objects: &[(&str, &[(&str, Value)])]) -> Box<ActionConfigRequest> {
    let mut request = ActionConfigRequest::new_boxed(42, OacInstance::new(9, oac, params).unwrap());
    for (id, props) in objects {
        let object = request.push_object(name(id)).unwrap();
        for (key, value) in *props {
            object.set(name(key), *value, 0, 0).unwrap();
        }
    }
    request
}

pub(super) fn configure(library: &Library, request: &ActionConfigRequest) -> ActionConfigResponse {
    let mut slot = MaybeUninit::uninit();
    *library.action_config(request, &mut slot)
}

pub(super) fn sym(s: &str) -> Value {
    Value::Symbol(name(s))
}

/// 1-based line and column (characters) of the unique occurrence of `needle`.
pub(super) fn pos_of(text: &str, needle: &str) -> (u32, u32) {
    assert_eq!(text.matches(needle).count(), 1, "{needle:?} must occur once");
    let offset = text.find(needle).unwrap();
    let before = &text[..offset];
    let line = before.matches('\n').count() as u32 + 1;
    let column = before.rsplit('\n').next().unwrap().chars().count() as u32 + 1;
    (line, column)
}

pub(super) fn problems_in<'a>(report: &'a Report, file: &str) -> Vec<&'a Problem> {
    report.problems.iter().filter(|p| p.file == Path::new(file)).collect()
}

/// The only problem of `file`, at the position of `needle` in `text`.
pub(super) fn only_problem<'a>(report: &'a Report, file: &str, text: &str, needle: &str) -> &'a ProblemKind {
    let problems = problems_in(report, file);
    assert_eq!(problems.len(), 1, "{file}: expected one problem, got {problems:#?}");
    let (line, column) = pos_of(text, needle);
    assert_eq!((problems[0].line, problems[0].column), (line, column), "{}", problems[0]);
    &problems[0].kind
}

// ---------------------------------------------------------------------------
// The shipped ARMAR-III library (thesis 5.1–5.3)

/// The OACs of thesis section 5.2, and `receive` (an object that fell to the
/// floor, taken back from the operator: not in the thesis).
#[test]
fn shipped_library_has_every_oac_of_section_5_2_with_its_action() {
    let library = shipped();
    // Section 5.2's OACs, and check-door (the sensing OAC a contingent plan
    // branches on; not in the thesis).
    let expected = [
        ("check-door", &["l"][..], "CheckDoor", true),
        ("close", &["l", "h"], "CloseDoor", true),
        ("grasp", &["x", "l", "h"], "Grasp", true),
        ("grasp-from", &["x", "l", "h"], "Grasp", true),
        ("hand-over", &["x", "l", "h"], "HandOverObject", true),
        ("look-around", &[], "LookAround", false),
        ("move", &["l1", "l2"], "GoTo", true),
        ("open-complete", &["l", "h"], "SuperOAC", true),
        ("open-complete-not-looking", &["l", "h"], "OpenDoor", false),
        ("open-partial", &["l", "h"], "OpenDoor", true),
        ("pass-object", &["x", "h1", "h2"], "PassObject", true),
        ("put-down", &["x", "l", "h"], "Place", true),
        ("receive", &["x", "l", "h"], "ReceiveObject", true),
        ("remove-from", &["x", "l", "h"], "Grasp", true),
    ];
    let names: Vec<&str> = library.oac_names().collect();
    assert_eq!(names, expected.iter().map(|e| e.0).collect::<Vec<_>>());
    for (oac, params, action, plannable) in expected {
        let definition = library.action(oac).unwrap();
        assert_eq!(definition.params, params, "{oac}");
        assert_eq!(definition.plannable, plannable, "{oac}");
        assert_eq!(definition.precondition.is_empty(), !plannable, "{oac}");
        assert_eq!(library.oacs[library.oac_index[oac]].compiled.default.action, action, "{oac}");
    }
}

#[test]
fn shipped_pks_text_is_the_thesis_text_with_the_lost_disjunction_restored() {
    let library = shipped();
    let grasp = library.action("grasp").unwrap();
    assert_eq!(
        grasp.precondition,
        "K(isObject(?x)) &\nK(isLocation(?l)) &\n(K(?l = Sideboard) | K(?l = Stove)) &\nK(isHand(?h)) &\n\
         K(robotLocation = ?l) &\nK(objLocation(?x, ?l)) &\nK(handEmpty(?h)) &\nK(onSurface(?x)) &\n\
         (forallK(?y) !K(onTopOf(?y, ?x)))"
    );
    assert_eq!(
        grasp.effect,
        "add(Kf, inHand(?x, ?h)),\ndel(Kf, handEmpty(?h)),\ndel(Kf, objLocation(?x, ?l)),\ndel(Kf, onSurface(?x))"
    );
    let close = library.action("close").unwrap();
    assert!(close.precondition.contains("(K(objOpen(?l)) | K(objPartialOpen(?l)))"), "{}", close.precondition);
    let put_down = library.action("put-down").unwrap();
    assert!(put_down.precondition.contains("(K(?l = Sideboard) | K(?l = Stove))"));
    assert_eq!(library.action("move").unwrap().effect, "add(Kf, robotLocation = ?l2)");
    // Every plannable text parses with the planner's parser.
    for oac in library.oac_names() {
        let definition = library.action(oac).unwrap();
        if definition.plannable {
            spoac_planner::pks::parse_formula(&definition.precondition).unwrap();
            spoac_planner::pks::parse_effects(&definition.effect).unwrap();
        }
    }
}

#[test]
fn make_drink_scenario_is_section_5_3() {
    let library = shipped();
    let scenario = library.scenario("make-drink").unwrap();
    assert_eq!(scenario.activity_controllers, ["PlannerBridge", "SearchObjectsController", "DropRecoveryController"]);
    // The thesis's chain, and the DoorPerceptor for the sensing OAC check-door
    // (not the thesis's) before the export.
    assert_eq!(
        scenario.perception_handlers,
        [
            "SelfPerceptor",
            "LocationPerceptor",
            "IVTPerceptor",
            "RelativePositionPerceptor",
            "DoorPerceptor",
            "PlannerExport"
        ]
    );
    let arity = |name: &str| scenario.predicates.iter().find(|p| p.name == name).map(|p| p.arity);
    for (predicate, expected) in [
        ("isObject", 1),
        ("isHand", 1),
        ("inHand", 2),
        ("handEmpty", 1),
        ("isLocation", 1),
        ("objLocation", 2),
        ("onTopOf", 2),
        ("onSurface", 1),
        ("onFloor", 1),
        ("handedOver", 1),
        ("objOpen", 1),
        ("objPartialOpen", 1),
    ] {
        assert_eq!(arity(predicate), Some(expected), "{predicate}");
    }
    assert_eq!(scenario.predicates.len(), 12);
    assert_eq!(scenario.functions.len(), 1);
    assert_eq!((scenario.functions[0].name.as_str(), scenario.functions[0].arity), ("robotLocation", 0));
    // Beyond the thesis: the fridge is assumed shut until perception says otherwise.
    assert_eq!(scenario.background, ["isObject(applejuice)", "objLocation(applejuice, Fridge)", "!objOpen(Fridge)"]);
    let goal = &scenario.goals[0];
    assert_eq!(goal.name, "make-drink");
    assert_eq!(goal.placeholders, ["CUP", "JUICE"]);
    assert_eq!(
        goal.formula,
        "K(objLocation($CUP, Sideboard)) &\nK(objLocation($JUICE, Sideboard)) &\n!K(objOpen(Fridge)) &\n\
         !K(objPartialOpen(Fridge))"
    );
    let bound = spoac_planner::pks::substitute_placeholders(&goal.formula, &[("CUP", "cup1"), ("JUICE", "applejuice")])
        .unwrap();
    spoac_planner::pks::parse_formula(&bound).unwrap();
    for oac in &scenario.oacs {
        assert!(library.action(oac).is_some(), "{oac}");
    }
    let actions = library.scenario_actions("make-drink").unwrap();
    assert_eq!(actions.len(), scenario.oacs.len());
    assert_eq!(actions[0].name, scenario.oacs[0]);
}

#[test]
fn scenario_decay_horizons_become_an_stm_decay_table() {
    let library = shipped();
    let table = decay_table(library.scenario("make-drink").unwrap()).unwrap();
    assert_eq!(table.horizon_ms(&name("ivt.seen")), 1000);
    assert_eq!(table.horizon_ms(&name("inHand")), 0, "assumptions never decay");
}

// ---------------------------------------------------------------------------
// getActionConfig

#[test]
fn grasp_of_burti_or_sprueflasche_is_a_box_grasp_and_of_a_cup_a_visual_grasp() {
    let library = shipped();
    let params = ["burti1", "Stove", "rightHand"];
    let burti = request("grasp", &params, &[("burti1", &[("ivt.name", sym("burti"))])]);
    let response = configure(&library, &burti);
    assert_eq!(
        (response.status, response.matched_rule, response.action.as_str()),
        (ConfigStatus::Matched, 1, "BoxGrasp")
    );
    assert_eq!(response.request_id, 42);

    let bottle = request("grasp", &["b", "Stove", "rightHand"], &[("b", &[("ivt.name", sym("sprueflasche"))])]);
    let response = configure(&library, &bottle);
    assert_eq!(
        (response.status, response.matched_rule, response.action.as_str()),
        (ConfigStatus::Matched, 0, "BoxGrasp")
    );

    let cup = request("grasp", &["cup1", "Stove", "rightHand"], &[("cup1", &[("ivt.name", sym("cup"))])]);
    let response = configure(&library, &cup);
    assert_eq!(
        (response.status, response.matched_rule, response.action.as_str()),
        (ConfigStatus::Default, -1, "Grasp")
    );
    assert!(response.config().is_empty() && response.sub_oacs().is_empty());
}

#[test]
fn a_parameter_object_missing_from_the_request_matches_no_rule() {
    let library = shipped();
    // The burti object is in the request under another id than the parameter.
    let response = configure(
        &library,
        &request("grasp", &["burti1", "Stove", "rightHand"], &[("burti2", &[("ivt.name", sym("burti"))])]),
    );
    assert_eq!((response.status, response.action.as_str()), (ConfigStatus::Default, "Grasp"));
}

#[test]
fn open_partial_and_open_complete_not_looking_carry_their_door_mode() {
    let library = shipped();
    let response = configure(&library, &request("open-partial", &["Fridge", "rightHand"], &[]));
    assert_eq!((response.status, response.action.as_str()), (ConfigStatus::Default, "OpenDoor"));
    assert_eq!(response.config_value("mode"), Some(sym("partial")));
    let response = configure(&library, &request("open-complete-not-looking", &["Fridge", "leftHand"], &[]));
    assert_eq!(response.config_value("mode"), Some(sym("complete")));
}

#[test]
fn open_complete_is_a_super_oac_over_the_parents_objects() {
    let library = shipped();
    let response = configure(&library, &request("open-complete", &["Fridge", "leftHand"], &[]));
    assert_eq!(response.action.as_str(), "SuperOAC");
    let subs: Vec<String> = response.sub_oacs().iter().map(|s| s.to_string()).collect();
    assert_eq!(subs, ["open-complete-not-looking(Fridge, leftHand)#0", "look-around()#0"]);
}

#[test]
fn unknown_oac_and_wrong_arity_say_so() {
    let library = shipped();
    let response = configure(&library, &request("fly", &["Fridge"], &[]));
    assert_eq!((response.status, response.request_id), (ConfigStatus::UnknownOac, 42));
    assert!(response.action.is_empty());
    let response = configure(&library, &request("grasp", &["cup1", "Stove"], &[]));
    assert_eq!(response.status, ConfigStatus::WrongArity);
}

const WALK_OAC: &str = r#"{
  "name": "walk",
  "params": ["destination"],
  "match": [
    {"self": {"battery": {"cmp": "<", "val": 10}}, "config": {"speed": "slow"}},
    {"self": {"battery": {"cmp": ">=", "val": 90}}, "destination": {"isLocation": true}, "config": {"speed": 1.5}},
    {"destination": {"kind": {"cmp": "!=", "val": "kitchen"}}, "action": "LookAround"}
  ],
  "action": "GoTo",
  "config": {"speed": "normal", "tolerance": [0.1, 0.1, 0.05]}
}"#;

#[test]
fn listing_3_rules_on_self_with_cmp_and_on_several_subjects() {
    let loaded = Library::from_texts("lib", &[("lib/oacs/walk.json", WALK_OAC)]);
    let library = loaded.into_clean().unwrap();
    let battery = |level: i64| -> (&'static str, Value) { ("battery", Value::Int(level)) };
    let kitchen: &[(&str, Value)] = &[("isLocation", Value::Bool(true)), ("kind", sym("kitchen"))];

    let low = [battery(5)];
    let response = configure(&library, &request("walk", &["Stove"], &[("self", &low), ("Stove", kitchen)]));
    assert_eq!((response.matched_rule, response.action.as_str()), (0, "GoTo"));
    assert_eq!(response.config_value("speed"), Some(sym("slow")));
    assert_eq!(
        response.config_value("tolerance"),
        Some(Value::Vec3([0.1, 0.1, 0.05])),
        "the default's other keys stay"
    );

    let full = [battery(95)];
    let response = configure(&library, &request("walk", &["Stove"], &[("self", &full), ("Stove", kitchen)]));
    assert_eq!(response.matched_rule, 1);
    assert_eq!(response.config_value("speed"), Some(Value::Float(1.5)));

    let half = [battery(50)];
    let response = configure(&library, &request("walk", &["Stove"], &[("self", &half), ("Stove", kitchen)]));
    assert_eq!((response.status, response.config_value("speed")), (ConfigStatus::Default, Some(sym("normal"))));

    let garden: &[(&str, Value)] = &[("kind", sym("garden"))];
    let response = configure(&library, &request("walk", &["Lawn"], &[("self", &full), ("Lawn", garden)]));
    assert_eq!((response.matched_rule, response.action.as_str()), (2, "LookAround"), "rule 1 needs isLocation");
}

// ---------------------------------------------------------------------------
// ltm/query

#[test]
fn ltm_queries_answer_scenarios_actions_and_not_found() {
    let library = shipped();
    let ask = |request: &LtmRequest| decode::<LtmResponse>(&library.answer_bytes(&encode(request).unwrap())).unwrap();
    assert!(
        matches!(ask(&LtmRequest::GetScenario("make-drink".into())), LtmResponse::Scenario(s) if s.name == "make-drink")
    );
    assert!(
        matches!(ask(&LtmRequest::GetAction("grasp".into())), LtmResponse::Action(a) if a.params == ["x", "l", "h"])
    );
    assert!(matches!(ask(&LtmRequest::GetAction("fly".into())), LtmResponse::NotFound(what) if what.contains("fly")));
    assert!(
        matches!(ask(&LtmRequest::ListLibrary), LtmResponse::Library { oacs, scenarios } if oacs.len() == 14 && scenarios == ["make-drink"])
    );
    match decode::<LtmResponse>(&library.answer_bytes(&[0xff, 0xff, 0xff])).unwrap() {
        LtmResponse::Error(message) => assert!(message.contains("not a postcard LtmRequest"), "{message}"),
        other => panic!("{other:?}"),
    }
}

// ---------------------------------------------------------------------------
// Malformed documents: every problem at once, with its position; good ones load

const GOOD_MOVE: &str = r#"{
  "name": "move",
  "params": ["l1", "l2"],
  "action": "GoTo",
  "precondition": "K(isLocation(?l1)) & K(robotLocation = ?l1)",
  "effect": "add(Kf, robotLocation = ?l2)"
}"#;

const BAD_JSON: &str = "{\n  \"name\": \"broken\",\n  \"params\": [\"x\",],\n  \"action\": \"Grasp\"\n}";

const UNKNOWN_KEY: &str = r#"{
  "name": "typo",
  "params": [],
  "acton": "GoTo",
  "action": "GoTo"
}"#;

const PKS_IN_LINES: &str = r#"{
  "name": "bad-lines",
  "params": ["x"],
  "action": "Grasp",
  "precondition": [
    "K(isObject(?x)) &",
    "K(isHand(?x) &",
    "K(onSurface(?x))"
  ],
  "effect": "add(Kf, inHand(?x, rightHand))"
}"#;

const PKS_WITH_ESCAPES: &str = r#"{
  "name": "bad-escapes",
  "params": ["x", "h"],
  "action": "Place",
  "precondition": "K(isObject(?x))",
  "effect": "add(Kf, inHand\u0028?x, ?h)),\ndel(Kf handEmpty(?h))"
}"#;

const UNKNOWN_ACTION: &str = r#"{"name": "fly", "params": [], "action": "Fly"}"#;

const DUPLICATE: &str = r#"{"name": "move", "params": ["a", "b"], "action": "GoTo"}"#;

const SUPER_UNKNOWN_SUB: &str = r#"{
  "name": "open-and-dance",
  "params": ["l", "h"],
  "action": "SuperOAC",
  "sequence": ["open-door(l, h)", "dance()"]
}"#;

const OPEN_DOOR: &str =
    r#"{"name": "open-door", "params": ["l", "h"], "action": "OpenDoor", "config": {"mode": "complete"}}"#;

const SUPER_WRONG_ARITY: &str = r#"{
  "name": "open-twice",
  "params": ["l", "h"],
  "action": "SuperOAC",
  "sequence": ["open-door(l, h)", "open-door(l)"]
}"#;

const SUPER_UNKNOWN_ARG: &str = r#"{
  "name": "open-other",
  "params": ["l", "h"],
  "action": "SuperOAC",
  "sequence": ["open-door(l, hand)"]
}"#;

const RULE_UNKNOWN_PARAM: &str = r#"{
  "name": "pick",
  "params": ["x", "l", "h"],
  "match": [{"y": {"ivt.name": "burti"}, "action": "BoxGrasp"}],
  "action": "Grasp"
}"#;

const UNBOUND_VARIABLE: &str = r#"{
  "name": "drop",
  "params": ["x"],
  "action": "Place",
  "precondition": "K(inHand(?x, ?hand))",
  "effect": "del(Kf, inHand(?x, rightHand))"
}"#;

const DOOR_WITHOUT_MODE: &str = r#"{"name": "open-somehow", "params": ["l"], "action": "OpenDoor"}"#;

const BAD_CMP: &str = r#"{
  "name": "careful",
  "params": ["d"],
  "match": [{"self": {"battery": {"cmp": "<<", "val": 10}}, "action": "LookAround"}],
  "action": "GoTo"
}"#;

const USES_BROKEN: &str =
    r#"{"name": "retry-lines", "params": ["x"], "action": "SuperOAC", "sequence": ["bad-lines(x)"]}"#;

const CYCLE_A: &str = r#"{"name": "ping", "params": [], "action": "SuperOAC", "sequence": ["pong()"]}"#;
const CYCLE_B: &str = r#"{"name": "pong", "params": [], "action": "SuperOAC", "sequence": ["ping()"]}"#;

const SCENARIO_UNKNOWN_OAC: &str = r#"{
  "name": "tidy-up",
  "activity_controllers": ["PlannerBridge"],
  "perception_handlers": ["SelfPerceptor"],
  "predicates": {"isLocation": 1},
  "functions": {},
  "oacs": ["move", "vacuum"],
  "goals": []
}"#;

const SCENARIO_BAD_GOAL: &str = r#"{
  "name": "broken-goal",
  "activity_controllers": ["PlanNetwork"],
  "perception_handlers": ["SelfPerceptor"],
  "predicates": {},
  "functions": {},
  "oacs": ["move"],
  "goals": [{"name": "g", "formula": "K(objLocation($CUP, Sideboard)) & & K(x)"}]
}"#;

const SCENARIO_UNEXPOSED: &str = r#"{
  "name": "half-exposed",
  "activity_controllers": [],
  "perception_handlers": [],
  "predicates": {"isLocation": 2},
  "functions": {},
  "oacs": ["move"],
  "goals": []
}"#;

const SCENARIO_GOAL_ARITY: &str = r#"{
  "name": "goal-arity",
  "activity_controllers": [],
  "perception_handlers": [],
  "predicates": {"isLocation": 1, "objLocation": 2},
  "functions": {},
  "oacs": ["move"],
  "goals": [{"name": "g", "formula": ["K(isLocation(Stove)) &", "K(objLocation($CUP))"]}]
}"#;

const GOOD_SCENARIO: &str = r#"{
  "name": "just-move",
  "activity_controllers": ["PlannerBridge"],
  "perception_handlers": ["SelfPerceptor", "LocationPerceptor"],
  "predicates": {"isLocation": 1},
  "functions": {"robotLocation": 0},
  "oacs": ["move"],
  "goals": [{"name": "at", "formula": "K(robotLocation = $PLACE)"}],
  "decay_ms": {"ivt.seen": 500}
}"#;

fn malformed_library() -> Loaded {
    Library::from_texts(
        "lib",
        &[
            ("lib/oacs/a-move.json", GOOD_MOVE),
            ("lib/oacs/bad-json.json", BAD_JSON),
            ("lib/oacs/unknown-key.json", UNKNOWN_KEY),
            ("lib/oacs/bad-lines.json", PKS_IN_LINES),
            ("lib/oacs/bad-escapes.json", PKS_WITH_ESCAPES),
            ("lib/oacs/fly.json", UNKNOWN_ACTION),
            ("lib/oacs/z-move.json", DUPLICATE),
            ("lib/oacs/open-and-dance.json", SUPER_UNKNOWN_SUB),
            ("lib/oacs/open-door.json", OPEN_DOOR),
            ("lib/oacs/open-twice.json", SUPER_WRONG_ARITY),
            ("lib/oacs/open-other.json", SUPER_UNKNOWN_ARG),
            ("lib/oacs/pick.json", RULE_UNKNOWN_PARAM),
            ("lib/oacs/drop.json", UNBOUND_VARIABLE),
            ("lib/oacs/open-somehow.json", DOOR_WITHOUT_MODE),
            ("lib/oacs/careful.json", BAD_CMP),
            ("lib/oacs/retry-lines.json", USES_BROKEN),
            ("lib/oacs/ping.json", CYCLE_A),
            ("lib/oacs/pong.json", CYCLE_B),
            ("lib/scenarios/tidy-up.json", SCENARIO_UNKNOWN_OAC),
            ("lib/scenarios/broken-goal.json", SCENARIO_BAD_GOAL),
            ("lib/scenarios/just-move.json", GOOD_SCENARIO),
            ("lib/scenarios/half-exposed.json", SCENARIO_UNEXPOSED),
            ("lib/scenarios/goal-arity.json", SCENARIO_GOAL_ARITY),
        ],
    )
}

#[test]
fn good_documents_load_beside_bad_ones() {
    let Loaded { library, report } = malformed_library();
    let oacs: Vec<&str> = library.oac_names().collect();
    assert_eq!(oacs, ["move", "open-door"]);
    assert_eq!(library.oac_file("move"), Some(Path::new("lib/oacs/a-move.json")), "the first file keeps the name");
    let scenarios: Vec<&str> = library.scenario_names().collect();
    assert_eq!(scenarios, ["just-move"]);
    assert_eq!(library.scenario("just-move").unwrap().goals[0].placeholders, ["PLACE"]);
    assert_eq!((report.oacs_loaded, report.scenarios_loaded), (2, 1));
    assert!(report.summary().starts_with("library lib: 2 OACs, 1 scenario, "), "{}", report.summary());
}

#[test]
fn bad_json_is_reported_at_the_offending_character() {
    let report = malformed_library().report;
    let kind = only_problem(&report, "lib/oacs/bad-json.json", BAD_JSON, "]");
    assert!(matches!(kind, ProblemKind::BadJson { message } if message.contains("trailing comma")), "{kind}");
}

#[test]
fn an_unknown_key_is_reported_at_the_key() {
    let report = malformed_library().report;
    let kind = only_problem(&report, "lib/oacs/unknown-key.json", UNKNOWN_KEY, "\"acton\"");
    assert!(matches!(kind, ProblemKind::UnknownKey { key, .. } if key == "acton"), "{kind}");
    assert!(kind.to_string().contains("expected one of: name, description, params, action"), "{kind}");
}

#[test]
fn pks_errors_in_an_array_of_lines_point_into_the_right_line() {
    let report = malformed_library().report;
    // The parser stops at the '&' that should have been a ')'.
    let kind = only_problem(&report, "lib/oacs/bad-lines.json", PKS_IN_LINES, "&\",\n    \"K(onSurface");
    assert!(matches!(kind, ProblemKind::PksSyntax { field, .. } if field == "precondition"), "{kind}");
    let problem = problems_in(&report, "lib/oacs/bad-lines.json")[0];
    assert_eq!((problem.line, problem.column), (7, 19));
}

#[test]
fn pks_errors_after_escapes_point_at_the_source_character() {
    let report = malformed_library().report;
    // Decoded line 2 is `del(Kf handEmpty(?h))`; the parser wants ',' before `handEmpty`,
    // which in the file sits after a six-character `\u0028` and a two-character `\n`.
    let kind = only_problem(&report, "lib/oacs/bad-escapes.json", PKS_WITH_ESCAPES, "handEmpty");
    assert!(matches!(kind, ProblemKind::PksSyntax { field, .. } if field == "effect"), "{kind}");
}

#[test]
fn unknown_actions_name_the_known_skills() {
    let report = malformed_library().report;
    let kind = only_problem(&report, "lib/oacs/fly.json", UNKNOWN_ACTION, "\"Fly\"");
    assert!(matches!(kind, ProblemKind::UnknownAction { action, .. } if action == "Fly"));
    assert!(kind.to_string().contains("GoTo, Grasp, BoxGrasp"), "{kind}");
}

#[test]
fn a_duplicate_name_points_at_the_first_definition() {
    let report = malformed_library().report;
    let kind = only_problem(&report, "lib/oacs/z-move.json", DUPLICATE, "\"move\"");
    assert!(
        matches!(kind, ProblemKind::DuplicateName { kind: DocKind::Oac, name, first } if name == "move" && first == "lib/oacs/a-move.json:2:11"),
        "{kind}"
    );
}

#[test]
fn a_super_oac_naming_an_unknown_oac_is_rejected() {
    let report = malformed_library().report;
    let kind = only_problem(&report, "lib/oacs/open-and-dance.json", SUPER_UNKNOWN_SUB, "dance()");
    assert!(
        matches!(kind, ProblemKind::UnknownOac { oac, reason, .. } if oac == "dance" && reason.contains("not in the library")),
        "{kind}"
    );
}

#[test]
fn wrong_arity_in_a_sequence_is_reported_at_the_entry() {
    let report = malformed_library().report;
    let kind = only_problem(&report, "lib/oacs/open-twice.json", SUPER_WRONG_ARITY, "open-door(l)");
    assert_eq!(kind, &ProblemKind::WrongArity { oac: "open-door".into(), expected: 2, found: 1 });
}

#[test]
fn a_sequence_argument_must_be_a_parameter() {
    let report = malformed_library().report;
    let kind = only_problem(&report, "lib/oacs/open-other.json", SUPER_UNKNOWN_ARG, "hand)");
    assert!(matches!(kind, ProblemKind::UnknownParameter { name, .. } if name == "hand"), "{kind}");
}

#[test]
fn a_match_rule_naming_no_parameter_is_rejected() {
    let report = malformed_library().report;
    let kind = only_problem(&report, "lib/oacs/pick.json", RULE_UNKNOWN_PARAM, "\"y\"");
    assert!(
        matches!(kind, ProblemKind::UnknownParameter { name, oac, params, .. } if name == "y" && oac == "pick" && params == "x, l, h"),
        "{kind}"
    );
}

#[test]
fn a_free_pks_variable_is_reported_where_it_is_used() {
    let report = malformed_library().report;
    let kind = only_problem(&report, "lib/oacs/drop.json", UNBOUND_VARIABLE, "?hand");
    assert!(matches!(kind, ProblemKind::UnboundVariable { variable, .. } if variable == "hand"), "{kind}");
}

#[test]
fn open_door_needs_its_mode() {
    let report = malformed_library().report;
    let kind = only_problem(&report, "lib/oacs/open-somehow.json", DOOR_WITHOUT_MODE, "\"OpenDoor\"");
    assert!(kind.to_string().contains("needs config \"mode\": one of partial, complete"), "{kind}");
}

#[test]
fn an_unknown_comparison_operator_is_rejected() {
    let report = malformed_library().report;
    let kind = only_problem(&report, "lib/oacs/careful.json", BAD_CMP, "\"<<\"");
    assert!(kind.to_string().contains("expected one of <, <=, >, >=, ==, !="), "{kind}");
}

#[test]
fn a_super_oac_over_a_rejected_oac_is_rejected_too() {
    let report = malformed_library().report;
    let kind = only_problem(&report, "lib/oacs/retry-lines.json", USES_BROKEN, "bad-lines(x)");
    assert!(matches!(kind, ProblemKind::UnknownOac { reason, .. } if reason.contains("its own problems")), "{kind}");
}

#[test]
fn a_super_oac_cycle_is_rejected() {
    let report = malformed_library().report;
    let kind = only_problem(&report, "lib/oacs/ping.json", CYCLE_A, "pong()");
    assert_eq!(kind, &ProblemKind::SuperOacCycle { cycle: "ping -> pong -> ping".into() });
    // pong is on the same cycle: left out, but the cycle is reported once.
    assert!(problems_in(&report, "lib/oacs/pong.json").is_empty());
}

#[test]
fn a_scenario_naming_an_unknown_oac_is_rejected() {
    let report = malformed_library().report;
    let kind = only_problem(&report, "lib/scenarios/tidy-up.json", SCENARIO_UNKNOWN_OAC, "\"vacuum\"");
    assert!(matches!(kind, ProblemKind::UnknownOac { oac, .. } if oac == "vacuum"), "{kind}");
}

#[test]
fn a_scenario_must_expose_every_predicate_its_oacs_use_with_their_arity() {
    let report = malformed_library().report;
    let kind = only_problem(&report, "lib/scenarios/half-exposed.json", SCENARIO_UNEXPOSED, "\"move\"");
    assert_eq!(kind.to_string(), "OAC move uses predicate isLocation/1, which the scenario exposes with arity 2");
}

#[test]
fn a_goal_predicate_with_the_wrong_arity_is_reported_where_it_is_used() {
    let report = malformed_library().report;
    let kind = only_problem(&report, "lib/scenarios/goal-arity.json", SCENARIO_GOAL_ARITY, "objLocation($CUP)");
    assert!(
        matches!(kind, ProblemKind::UnexposedPredicate { predicate, arity: 1, exposed: Some(2), .. } if predicate == "objLocation"),
        "{kind}"
    );
}

#[test]
fn a_scenario_reports_every_problem_it_has() {
    let report = malformed_library().report;
    let problems = problems_in(&report, "lib/scenarios/broken-goal.json");
    assert_eq!(problems.len(), 2, "{problems:#?}");
    let (line, column) = pos_of(SCENARIO_BAD_GOAL, "\"PlanNetwork\"");
    assert_eq!((problems[0].line, problems[0].column), (line, column));
    assert!(matches!(&problems[0].kind, ProblemKind::UnknownComponent { name, .. } if name == "PlanNetwork"));
    // The second '&' of "… & & K(x)": the placeholder did not shift the position.
    let (line, column) = pos_of(SCENARIO_BAD_GOAL, "& K(x)");
    assert_eq!((problems[1].line, problems[1].column), (line, column));
    assert!(matches!(&problems[1].kind, ProblemKind::PksSyntax { field, .. } if field == "goal \"g\""));
}

#[test]
fn the_report_prints_one_line_per_problem_then_the_summary() {
    let report = malformed_library().report;
    let text = report.to_string();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), report.problems.len() + 1);
    assert!(lines[0].starts_with("lib/oacs/bad-escapes.json:6:"), "{}", lines[0]);
    assert!(lines.iter().any(|l| l.starts_with("lib/oacs/bad-lines.json:7:19: PKS syntax error in precondition:")));
    assert_eq!(*lines.last().unwrap(), report.summary());
}

#[test]
fn structural_mistakes_are_reported_all_at_once() {
    let text = r#"{
  "name": "9lives",
  "params": ["x", "x", "self"],
  "params": [],
  "action": 3,
  "config": {"mode": {"deep": 1}},
  "match": [{"action": "Grasp"}],
  "precondition": "K(p(?x))"
}"#;
    let report = Library::from_texts("lib", &[("lib/oacs/cat.json", text)]).report;
    let messages: Vec<String> =
        report.problems.iter().map(|p| format!("{}:{}: {}", p.line, p.column, p.kind)).collect();
    let expect = [
        "2:11: OAC name \"9lives\": must start with a letter or '_'",
        "3:19: parameter \"x\": appears twice",
        "3:24: parameter \"self\": is reserved",
        "4:3: duplicate key \"params\" (first at line 3)",
        "5:13: action must be a string, found a number",
        "6:22: config value \"mode\" must be",
        "7:13: match rule 1: has no condition",
        "8:3: missing key \"effect\" in an OAC with a precondition",
    ];
    assert_eq!(messages.len(), expect.len(), "{messages:#?}");
    for (message, expected) in messages.iter().zip(expect) {
        assert!(message.starts_with(expected), "{message:?} should start with {expected:?}");
    }
}

#[test]
fn a_missing_directory_is_an_error_not_a_report() {
    let err = Library::load("/nonexistent/spoac-library").unwrap_err();
    assert!(matches!(err, LibraryError::Io { .. }), "{err}");
    let err = Library::load(env!("CARGO_MANIFEST_DIR")).unwrap_err();
    assert!(matches!(err, LibraryError::NotALibrary { .. }), "{err}");
}

#[test]
fn background_facts_must_be_ground_pks_atoms() {
    let dir = crate::default_library_dir();
    let mut files: Vec<(String, String)> = Vec::new();
    for entry in std::fs::read_dir(dir.join("oacs")).unwrap() {
        let path = entry.unwrap().path();
        files.push((
            format!("oacs/{}", path.file_name().unwrap().to_str().unwrap()),
            std::fs::read_to_string(&path).unwrap(),
        ));
    }
    let scenario = std::fs::read_to_string(dir.join("scenarios/make-drink.json")).unwrap();
    let bad = scenario.replace(
        r#""background": ["isObject(applejuice)", "objLocation(applejuice, Fridge)", "!objOpen(Fridge)"]"#,
        r#""background": ["isObject(applejuice)", "objLocation(?x, Fridge)", "K(x) &", "!objOpen(Fridge)", "!!x(a)"]"#,
    );
    assert_ne!(bad, scenario, "the fixture must contain the background line");
    files.push(("scenarios/make-drink.json".into(), bad));
    let borrowed: Vec<(&str, &str)> = files.iter().map(|(p, t)| (p.as_str(), t.as_str())).collect();
    let report = crate::Library::from_texts(&dir, &borrowed).into_clean().unwrap_err().to_string();
    assert!(report.contains("background fact 2"), "{report}");
    assert!(report.contains("background fact 3"), "{report}");
    assert!(!report.contains("background fact 1"), "the good fact is accepted: {report}");
    assert!(!report.contains("background fact 4"), "a fact assumed false is accepted: {report}");
    assert!(report.contains("background fact 5"), "{report}");
}

#[test]
fn a_malformed_sequence_entry_is_reported_at_its_column() {
    // Each entry is parsed by the one `name(a, b)` parser of the contracts; the
    // problem points into the entry's string, and the other documents still load.
    let cases: [(&str, &str, &str); 4] = [
        ("open-door(l,)", ")\"]", "an argument"),
        ("open-door l, h", "l, h\"", "`(` after the name"),
        ("open-door(l, h) x", "x\"]", "nothing after `)`"),
        ("(l, h)", "(l, h)", "a name"),
    ];
    for (entry, needle, expected) in cases {
        let text = format!(
            r#"{{
  "name": "open-broken",
  "params": ["l", "h"],
  "action": "SuperOAC",
  "sequence": ["{entry}"]
}}"#
        );
        let loaded = Library::from_texts(
            "lib",
            &[("lib/oacs/open-door.json", OPEN_DOOR), ("lib/oacs/open-broken.json", text.as_str())],
        );
        let kind = only_problem(&loaded.report, "lib/oacs/open-broken.json", &text, needle);
        assert!(kind.to_string().contains(expected), "{entry:?}: {kind}");
        assert!(loaded.library.action("open-door").is_some(), "{entry:?}: the good document still loads");
    }
}

#[test]
fn the_digest_covers_what_a_library_serves_and_not_how_its_files_are_laid_out() {
    let digest = |text: &str| {
        let library = Library::from_texts("lib", &[("lib/oacs/walk.json", text)]).into_clean().unwrap();
        library.about()
    };
    let laid_out = digest(WALK_OAC);
    let compact: String = WALK_OAC.lines().map(str::trim).collect();
    assert_eq!(digest(&compact), laid_out, "one line instead of nine");
    assert_eq!((laid_out.oacs, laid_out.scenarios), (1, 0));
    let renamed =
        WALK_OAC.replace(r#"["destination"]"#, r#"["target"]"#).replace("\"destination\": {", "\"target\": {");
    assert_ne!(digest(&renamed).digest, laid_out.digest, "a parameter renamed");
}
