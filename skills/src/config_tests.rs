//! The skills and the registry of action-configuration keys
//! (`keys::ACTION_CONFIG_KEYS`, which the LTM loader checks OACs against) agree:
//! a skill reads no key that is not registered for its action, every registered
//! key changes what the skill does, and every registered symbol is accepted, each
//! meaning something different.

use spoac_ipc_schema::keys::{self, ValueKind};
use spoac_ipc_schema::{ActionConfigResponse, FailureReason, OacInstance, RIGHT_HAND, Value};

use crate::rig::{Rig, config, config_with, oac, sym};
use crate::{ACTION_NAMES, Skill};

/// Every key of `keys::config`, whether registered or not.
const CONFIG_KEYS: [&str; 6] = [
    keys::config::MODE,
    keys::config::HINGE_SIDE,
    keys::config::HANDLE_STANDOFF,
    keys::config::APPROACH,
    keys::config::PAN,
    keys::config::TILT,
];

/// A rig in which `action` starts with no configuration, and the OAC it runs.
fn fixture(action: &str) -> (Rig, OacInstance) {
    let with_cup = |mut rig: Rig, in_hand: bool| {
        let cup = rig.add_object("cup1", [0.55, -0.15, 0.95], [0.08, 0.08, 0.10]);
        if in_hand {
            rig.give(cup, RIGHT_HAND);
        }
        rig
    };
    match action {
        "GoTo" => (Rig::kitchen(), oac("move", &["Stove", "Sideboard"])),
        "Grasp" | "BoxGrasp" => (with_cup(Rig::kitchen(), false), oac("grasp", &["cup1", "Stove", "rightHand"])),
        "Place" => (with_cup(Rig::kitchen(), true), oac("put-down", &["cup1", "Stove", "rightHand"])),
        "OpenDoor" => {
            // Partly open, so that both modes can start.
            let mut rig = Rig::kitchen().with_fridge();
            rig.set_door(0.55);
            (rig, oac("open-partial", &["Fridge", "rightHand"]))
        }
        "CloseDoor" => {
            let mut rig = Rig::kitchen().with_fridge();
            rig.set_door(1.45);
            (rig, oac("close", &["Fridge", "rightHand"]))
        }
        "PassObject" => (with_cup(Rig::kitchen(), true), oac("pass-object", &["cup1", "rightHand", "leftHand"])),
        "HandOverObject" => (
            with_cup(Rig::kitchen().standing_at("DeliverNode"), true),
            oac("hand-over", &["cup1", "DeliverNode", "rightHand"]),
        ),
        "ReceiveObject" => (
            with_cup(Rig::kitchen().standing_at("DeliverNode"), false),
            oac("receive", &["cup1", "DeliverNode", "rightHand"]),
        ),
        "LookAround" => (Rig::kitchen(), oac("look-around", &[])),
        "CheckDoor" => (Rig::kitchen().with_fridge(), oac("check-door", &["Fridge"])),
        "SuperOAC" => (Rig::kitchen().with_fridge(), oac("open-complete", &["Fridge", "rightHand"])),
        other => panic!("no fixture for action {other}"),
    }
}

/// What starting `action` with `config` does: the result and the started state.
fn start(action: &str, config: &ActionConfigResponse) -> (Result<(), FailureReason>, String) {
    let (mut rig, oac) = fixture(action);
    let mut skill = Skill::for_action(action).unwrap();
    let result = rig.start(&mut skill, &oac, config);
    (result, format!("{skill:?}"))
}

/// Values to try for `key`: every symbol registered for it (for any action), one
/// no skill knows, and numbers.
fn probes(key: &str) -> Vec<Value> {
    let mut values: Vec<Value> = keys::ACTION_CONFIG_KEYS
        .iter()
        .filter(|spec| spec.key == key)
        .flat_map(|spec| spec.values.iter().map(|v| sym(v)))
        .collect();
    values.extend([sym("no-such-symbol"), Value::Float(0.3), Value::Int(2)]);
    values
}

fn registered(action: &str, key: &str) -> Option<&'static keys::ConfigKeySpec> {
    keys::ACTION_CONFIG_KEYS.iter().find(|spec| spec.action == action && spec.key == key)
}

#[test]
fn every_fixture_starts_without_configuration() {
    for action in ACTION_NAMES.iter().filter(|a| **a != keys::SUPER_OAC_ACTION) {
        assert_eq!(start(action, &config()).0, Ok(()), "{action}");
    }
}

#[test]
fn a_skill_reads_only_keys_registered_for_its_action() {
    let mut keys_to_probe: Vec<&str> = CONFIG_KEYS.to_vec();
    keys_to_probe.extend(keys::ACTION_CONFIG_KEYS.iter().map(|spec| spec.key).filter(|k| !CONFIG_KEYS.contains(k)));
    for action in ACTION_NAMES {
        let baseline = start(action, &config());
        for key in &keys_to_probe {
            for value in probes(key) {
                let probed = start(action, &config_with(key, value));
                assert!(
                    probed == baseline || registered(action, key).is_some(),
                    "{action} reads config {key:?} ({value:?} changes its start), which keys::ACTION_CONFIG_KEYS \
                     does not register for it"
                );
            }
        }
    }
}

#[test]
fn every_registered_key_changes_what_its_skill_does() {
    for spec in keys::ACTION_CONFIG_KEYS {
        let baseline = start(spec.action, &config());
        let used =
            probes(spec.key).into_iter().any(|value| start(spec.action, &config_with(spec.key, value)) != baseline);
        assert!(used, "{} ignores its registered config {:?}", spec.action, spec.key);
    }
}

#[test]
fn every_registered_symbol_is_accepted_and_each_means_something_else() {
    for spec in keys::ACTION_CONFIG_KEYS.iter().filter(|spec| spec.kind == ValueKind::Symbol) {
        let started: Vec<String> = spec
            .values
            .iter()
            .map(|value| match start(spec.action, &config_with(spec.key, sym(value))) {
                (Ok(()), state) => state,
                (Err(reason), _) => panic!("{} refuses {} = {value:?}: {reason:?}", spec.action, spec.key),
            })
            .collect();
        for (i, state) in started.iter().enumerate() {
            assert!(
                !started[i + 1..].contains(state),
                "{}: {} = {:?} starts like another value",
                spec.action,
                spec.key,
                spec.values[i]
            );
        }
    }
}

#[test]
fn every_registered_number_key_takes_a_float() {
    for spec in keys::ACTION_CONFIG_KEYS.iter().filter(|spec| spec.kind == ValueKind::Float) {
        let (result, state) = start(spec.action, &config_with(spec.key, Value::Float(0.3)));
        assert_eq!(result, Ok(()), "{} refuses {} = 0.3", spec.action, spec.key);
        assert_ne!(state, start(spec.action, &config()).1, "{} ignores {} = 0.3", spec.action, spec.key);
    }
}
