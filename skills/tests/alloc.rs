//! The skills allocate nothing in the loop: with a counting global allocator, every
//! `start`, `tick`, `pause`, `resume`, `abort` and `sub_oac_finished` of every skill
//! — the whole make-drink plan in the simulated kitchen, plus failures, the
//! hand-over, the receive and a sweep's closing glance — is measured on this thread, and the count must be zero.
//!
//! (The world, the perception chain and the LTM lookup run between the skill calls
//! and are not what this test audits.)

mod common;

use common::{Kitchen, failed};
use spoac_ipc_schema::alloc_audit::{self, CountingAllocator};
use spoac_ipc_schema::{FailureReason, Name, Value};
use spoac_sim::{Fault, Layout};
use spoac_skills::Skill;

#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator;

#[test]
fn ticking_every_skill_through_the_make_drink_plan_allocates_nothing() {
    assert!(alloc_audit::is_installed(), "the counting allocator must be the global allocator here");
    let mut k = Kitchen::preset("make-drink");
    // With the door perceptor, so that the sensing OAC check-door is audited too.
    k.chain.push(spoac_perception::PerceptionChain::builtin("DoorPerceptor").unwrap()).unwrap();
    let plan: [(&str, &[&str]); 13] = [
        ("move", &["Sideboard", "Fridge"]),
        ("check-door", &["Fridge"]),
        ("open-partial", &["Fridge", "rightHand"]),
        ("open-complete", &["Fridge", "leftHand"]),
        ("remove-from", &["applejuice", "Fridge", "rightHand"]),
        ("pass-object", &["applejuice", "rightHand", "leftHand"]),
        ("close", &["Fridge", "rightHand"]),
        ("move", &["Fridge", "Stove"]),
        ("look-around", &[]),
        ("grasp", &["cup1", "Stove", "rightHand"]),
        ("move", &["Stove", "Sideboard"]),
        ("put-down", &["applejuice", "Sideboard", "leftHand"]),
        ("put-down", &["cup1", "Sideboard", "rightHand"]),
    ];
    for (name, params) in plan {
        k.must(name, params);
    }
    assert!(k.skill_calls > 1000, "the plan ticks the skills many times ({} calls)", k.skill_calls);
    assert_eq!(k.skill_allocations, 0, "allocations inside {} skill calls", k.skill_calls);
}

#[test]
fn failing_pausing_aborting_handing_over_and_receiving_allocate_nothing() {
    let mut k = Kitchen::with(Layout::make_drink(), "block-door@0s");
    k.must("move", &["Sideboard", "Fridge"]);
    assert_eq!(k.run("open-partial", &["Fridge", "rightHand"], 1500), failed(FailureReason::DoorDidNotOpen));
    k.must("move", &["Fridge", "Stove"]);
    k.must("look-around", &[]);
    let mut grasp = k.start("grasp", &["cup1", "Stove", "rightHand"]).unwrap();
    for _ in 0..20 {
        k.tick(&mut grasp);
    }
    k.pause_and_resume(&mut grasp);
    k.abort(&mut grasp);
    k.world.inject(Fault::Hide { object: Name::new("cup1").unwrap() }).unwrap();
    assert_eq!(k.run("grasp", &["cup1", "Stove", "leftHand"], 600), failed(FailureReason::TargetNotSeen));

    let mut h = Kitchen::preset("holding-cup");
    let now = h.world.time_ns();
    h.stm.set("cup1", "isObject", Value::Bool(true), now).unwrap();
    h.stm.set("cup1", "inHand", Value::Ref(Name::new("rightHand").unwrap()), now).unwrap();
    h.stm.set("rightHand", "handEmpty", Value::Bool(false), now).unwrap();
    h.must("move", &["Sideboard", "DeliverNode"]);
    h.must("hand-over", &["cup1", "DeliverNode", "rightHand"]);

    // A cup that fell to the floor, taken back from the operator.
    let mut r = Kitchen::preset("holding-cup");
    r.world.inject(Fault::Slip { hand: Some(spoac_ipc_schema::RIGHT_HAND) }).unwrap();
    r.idle(60);
    let now = r.world.time_ns();
    r.stm.set("cup1", "isObject", Value::Bool(true), now).unwrap();
    r.stm.set("cup1", "onFloor", Value::Bool(true), now).unwrap();
    r.must("move", &["Sideboard", "DeliverNode"]);
    r.must("receive", &["cup1", "DeliverNode", "rightHand"]);
    assert!(r.skill_calls > 100, "receive was ticked ({} calls)", r.skill_calls);

    // A sweep whose end glances at a cup the centre did not see (a person took it).
    let mut g = Kitchen::preset("make-drink");
    g.must("move", &["Sideboard", "Stove"]);
    let mut look = g.start("look-around", &[]).unwrap();
    let past_two = |s: &Skill| matches!(s, Skill::LookAround(l) if l.index() >= 2);
    g.tick_until(&mut look, 600, past_two);
    let moved = Fault::MoveObject { object: Name::new("cup1").unwrap(), to: spoac_sim::Workspace::Sideboard };
    g.world.inject(moved).unwrap();
    g.tick_until(&mut look, 600, |s| matches!(s, Skill::LookAround(l) if l.confirming()));
    assert_eq!(g.stm.reference("cup1", "objLocation").map(|n| n.as_str().to_owned()).as_deref(), Some("Stove"));
    assert_eq!(g.finish(&mut look, 600), common::Outcome::Ended(spoac_skills::Status::Succeeded));
    assert_eq!(g.stm.value("cup1", "objLocation"), None, "the glance found it gone");
    assert_eq!(k.skill_allocations + h.skill_allocations + r.skill_allocations + g.skill_allocations, 0);
}
