//! The perception chain allocates nothing per tick (DESIGN.md section 4): a
//! counting global allocator over thousands of ticks after warm-up.

mod common;

use common::*;
use spoac_ipc_schema::SensorFrame;
use spoac_ipc_schema::alloc_audit::{CountingAllocator, is_installed, thread_allocations};
use spoac_memory::{DecayTable, Stm};
use spoac_perception::PerceptionChain;
use spoac_perception::PlannerExport;
use spoac_sim::{Layout, Workspace, World, WorldConfig};

#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator;

/// Frames of a short visit: the stacked cups seen from the stove, the fridge
/// opened and the juice seen, while driving between them.
fn frames() -> Vec<SensorFrame> {
    let mut config = WorldConfig::with_layout(Layout::preset("combined").unwrap());
    config.dropout = 0.1;
    let mut world = World::new(config).unwrap();
    let mut frames = vec![sense(&world)];
    go_to(&mut world, Workspace::Stove);
    let cup = world.object_position("cup1").unwrap();
    look(&mut world, cup);
    for _ in 0..30 {
        world.step(&hold(&world));
        frames.push(sense(&world));
    }
    go_to(&mut world, Workspace::Fridge);
    frames.push(sense(&world));
    open_fridge(&mut world);
    let juice = world.object_position("applejuice").unwrap();
    look(&mut world, juice);
    for _ in 0..30 {
        world.step(&hold(&world));
        frames.push(sense(&world));
    }
    frames
}

#[test]
fn the_thesis_chain_allocates_nothing_per_tick() {
    assert!(is_installed(), "the counting allocator must be the global allocator");
    let frames = frames();
    assert!(frames.iter().any(|f| f.detections().len() >= 2), "frames with detections");
    let mut chain = PerceptionChain::thesis();
    // The handler only the sensing scenario chains, audited with the thesis's.
    chain.push(PerceptionChain::builtin("DoorPerceptor").unwrap()).unwrap();
    let exported = std::sync::Arc::new(std::sync::atomic::AtomicU64::new(0));
    let counter = exported.clone();
    chain.handler_mut::<PlannerExport>().unwrap().set_sink(Box::new(move |_, _| {
        counter.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    }));
    chain.set_period("RelativePositionPerceptor", 2).unwrap();
    let mut decay = DecayTable::new(5_000);
    decay.set("handEmpty", 0).unwrap();
    let mut stm = Stm::new(decay);
    chain.start(&mut stm, 0).unwrap();
    let tick_ns = 33_333_333u64;
    let mut now = 0;
    // Warm-up: every object enters STM.
    for frame in &frames {
        now += tick_ns;
        chain.perceive(frame, &mut stm, now).unwrap();
    }
    assert!(stm.contains("cup2") && stm.contains("applejuice"));
    let before = thread_allocations();
    let ticks = 5_000;
    for i in 0..ticks {
        now += tick_ns;
        chain.perceive(&frames[i % frames.len()], &mut stm, now).unwrap();
        let _ = chain.take_export_request();
    }
    let allocations = thread_allocations() - before;
    assert_eq!(allocations, 0, "{allocations} allocations in {ticks} ticks");
    assert!(exported.load(std::sync::atomic::Ordering::Relaxed) >= ticks as u64);
}
