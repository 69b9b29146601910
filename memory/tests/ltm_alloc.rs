//! getActionConfig allocates nothing once the library is loaded: the LTM answers
//! it for the executive's loop, and its `match` rules are compiled at load time
//! (thesis 4.4). Proven with the counting global allocator.

use core::mem::MaybeUninit;

use spoac_ipc_schema::alloc_audit::{self, CountingAllocator};
use spoac_ipc_schema::{ActionConfigRequest, ActionConfigResponse, ConfigStatus, Name, OacInstance, Value};
use spoac_memory::{BUILTIN_LIBRARY_DIR, Library};

#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator;

fn request(oac: &str, params: &[&str], objects: &[(&str, &[(&str, Value)])]) -> Box<ActionConfigRequest> {
    let mut request = ActionConfigRequest::new_boxed(1, OacInstance::new(1, oac, params).unwrap());
    for (id, props) in objects {
        let object = request.push_object(Name::new(id).unwrap()).unwrap();
        for (key, value) in *props {
            object.set(Name::new(key).unwrap(), *value, 0, 0).unwrap();
        }
    }
    request
}

#[test]
fn get_action_config_allocates_nothing_per_query() {
    assert!(alloc_audit::is_installed(), "the counting allocator must be the global allocator");
    let library = Library::load(BUILTIN_LIBRARY_DIR).unwrap().into_clean().unwrap();
    let walk = r#"{"name": "walk", "params": ["to"], "action": "GoTo",
        "match": [{"self": {"battery": {"cmp": "<", "val": 10}}, "to": {"isLocation": true},
                   "config": {"speed": "slow"}}]}"#;
    let walking = Library::from_texts("lib", &[("lib/oacs/walk.json", walk)]).into_clean().unwrap();
    let burti = Value::Symbol(Name::new("burti").unwrap());
    let cup = Value::Symbol(Name::new("cup").unwrap());
    let cases: Vec<(&Library, Box<ActionConfigRequest>, ConfigStatus, &str)> = vec![
        (
            &library,
            request("grasp", &["b", "Stove", "rightHand"], &[("b", &[("ivt.name", burti)])]),
            ConfigStatus::Matched,
            "BoxGrasp",
        ),
        (
            &library,
            request("grasp", &["c", "Stove", "rightHand"], &[("c", &[("ivt.name", cup)])]),
            ConfigStatus::Default,
            "Grasp",
        ),
        (&library, request("open-partial", &["Fridge", "rightHand"], &[]), ConfigStatus::Default, "OpenDoor"),
        (&library, request("open-complete", &["Fridge", "leftHand"], &[]), ConfigStatus::Default, "SuperOAC"),
        (&library, request("teleport", &[], &[]), ConfigStatus::UnknownOac, ""),
        (&library, request("move", &["Stove"], &[]), ConfigStatus::WrongArity, ""),
        (
            &walking,
            request(
                "walk",
                &["Stove"],
                &[("self", &[("battery", Value::Int(5))]), ("Stove", &[("isLocation", Value::Bool(true))])],
            ),
            ConfigStatus::Matched,
            "GoTo",
        ),
    ];
    let mut slot = Box::<ActionConfigResponse>::new_uninit();
    let mut checked = 0;

    let before = alloc_audit::thread_allocations();
    for _ in 0..500 {
        for (library, request, status, action) in &cases {
            let response = library.action_config(request, &mut slot);
            checked += usize::from(response.status == *status && response.action == *action);
        }
    }
    let allocations = alloc_audit::thread_allocations() - before;

    assert_eq!(checked, 500 * cases.len(), "every query answered as expected");
    assert_eq!(allocations, 0, "getActionConfig allocated {allocations} times in {} queries", 500 * cases.len());
    let mut fresh = MaybeUninit::uninit();
    assert_eq!(library.action_config(&cases[3].1, &mut fresh).sub_oacs().len(), 2);
}
