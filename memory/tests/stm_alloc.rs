//! The short-term memory allocates nothing after [`Stm::new`]: the executive's
//! loop writes and reads it every tick (DESIGN 4, 6). Proven with the counting
//! global allocator of `spoac_ipc_schema::alloc_audit`.

use spoac_ipc_schema::alloc_audit::{self, CountingAllocator};
use spoac_ipc_schema::keys::ids;
use spoac_ipc_schema::{Name, StmSnapshot, Value};
use spoac_memory::{DecayTable, Stm};

#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator;

fn populated() -> Stm {
    let mut decay = DecayTable::new(0);
    decay.set("ivt.seen", 1_000).unwrap();
    let mut stm = Stm::new(decay);
    let stove = Name::new("Stove").unwrap();
    for i in 0..40 {
        let id = format!("cup{i}");
        stm.set(&id, "isObject", Value::Bool(true), 1).unwrap();
        stm.set(&id, "objLocation", Value::Ref(stove), 1).unwrap();
        stm.set(&id, "ivt.world_point", Value::Vec3([0.1, 0.2, 0.9]), 1).unwrap();
        stm.set(&id, "ivt.seen", Value::Bool(true), 1).unwrap();
    }
    stm.set(ids::SELF, "robotLocation", Value::Ref(stove), 1).unwrap();
    stm.set("Fridge", "door.angle", Value::Float(0.0), 1).unwrap();
    stm
}

#[test]
fn snapshot_write_and_load_and_updates_of_existing_keys_allocate_nothing() {
    assert!(alloc_audit::is_installed(), "the counting allocator must be the global allocator");
    let mut stm = populated();
    let mut copy = Stm::new(DecayTable::default());
    let mut slot = Box::<StmSnapshot>::new_uninit();
    let ids: Vec<String> = (0..40).map(|i| format!("cup{i}")).collect();
    let sideboard = Name::new("Sideboard").unwrap();
    let mut seen = 0u64;

    let before = alloc_audit::thread_allocations();
    for tick in 0..200u64 {
        let now_ns = 1_000_000 * tick;
        for id in &ids {
            stm.set(id, "ivt.seen", Value::Bool(tick % 2 == 0), now_ns).unwrap();
            stm.set(id, "ivt.world_point", Value::Vec3([tick as f32, 0.0, 0.9]), now_ns).unwrap();
            seen += u64::from(stm.fresh_value(id, "ivt.seen", now_ns).is_some());
            seen += u64::from(stm.bool(id, "isObject") == Some(true));
            seen += u64::from(stm.vec3(id, "ivt.world_point").is_some());
            seen += u64::from(stm.reference(id, "objLocation").is_some());
        }
        stm.set(ids::SELF, "robotLocation", Value::Ref(sideboard), now_ns).unwrap();
        stm.set("Fridge", "door.angle", Value::Float(tick as f64 * 0.01), now_ns).unwrap();
        seen += u64::from(stm.float("Fridge", "door.angle").is_some());
        stm.ensure_object("Fridge").unwrap();
        stm.write_snapshot(&mut slot, tick, tick, now_ns);
        // SAFETY: `write_snapshot` initialised the snapshot in place.
        let snapshot = unsafe { slot.assume_init_ref() };
        copy.load_snapshot(snapshot);
        seen += copy.objects().len() as u64;
    }
    let allocations = alloc_audit::thread_allocations() - before;

    assert_eq!(allocations, 0, "STM operations on existing keys allocated {allocations} times in 200 ticks");
    assert_eq!(copy.objects(), stm.objects(), "the loaded copy equals the original");
    assert_eq!(copy.reference(ids::SELF, "robotLocation"), Some(sideboard));
    assert!(seen > 0);
}

#[test]
fn adding_and_removing_keys_and_objects_within_capacity_allocates_nothing() {
    let mut stm = populated();
    let before = alloc_audit::thread_allocations();
    for tick in 0..100u64 {
        stm.set("cup3", "onTopOf", Value::Ref(Name::new("cup4").unwrap()), tick).unwrap();
        assert!(stm.unset("cup3", "onTopOf"));
        stm.set("visitor", "isObject", Value::Bool(true), tick).unwrap();
        assert!(stm.remove_object("visitor"));
    }
    let allocations = alloc_audit::thread_allocations() - before;
    assert_eq!(allocations, 0, "allocated {allocations} times");
}

#[test]
fn capacity_errors_do_not_allocate_either() {
    let mut stm = Stm::new(DecayTable::default());
    for i in 0..spoac_ipc_schema::STM_MAX_OBJECTS {
        stm.set(&format!("o{i}"), "k", Value::Int(0), 0).unwrap();
    }
    let before = alloc_audit::thread_allocations();
    let full = stm.set("one-more", "k", Value::Int(0), 0);
    let too_long = stm.set("o1", "a-key-that-is-longer-than-31-bytes", Value::Int(0), 0);
    let allocations = alloc_audit::thread_allocations() - before;
    assert!(full.is_err() && too_long.is_err());
    assert_eq!(allocations, 0, "an STM capacity error allocated {allocations} times");
}
