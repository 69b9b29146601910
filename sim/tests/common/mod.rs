//! Scripted motions for the world and perception tests: bounded loops that fail
//! loudly instead of hanging.

#![allow(dead_code)]

use spoac_ipc_schema::{ArmMode, BaseMode, GripCommand, MotorCommand, SensorFrame};
use spoac_sim::{Workspace, World, kitchen, look_at};

/// A command that holds everything where it is (head included).
pub fn hold(world: &World) -> MotorCommand {
    let mut cmd = MotorCommand::HOLD;
    cmd.head = world.head();
    cmd
}

/// Steps `cmd` until `done` holds, at most `max_ticks`; returns the ticks taken.
pub fn run_until(
    world: &mut World,
    cmd: &MotorCommand,
    max_ticks: u64,
    what: &str,
    mut done: impl FnMut(&World) -> bool,
) -> u64 {
    for tick in 0..max_ticks {
        if done(world) {
            return tick;
        }
        world.step(cmd);
    }
    assert!(
        done(world),
        "{what}: not done after {max_ticks} ticks; world: {world:?} truth: {}",
        world.truth().to_json()
    );
    max_ticks
}

/// Steps `cmd` `ticks` times.
pub fn run(world: &mut World, cmd: &MotorCommand, ticks: u64) {
    for _ in 0..ticks {
        world.step(cmd);
    }
}

/// Drives the base to `workspace`'s standing pose.
pub fn go_to(world: &mut World, workspace: Workspace) -> u64 {
    let mut cmd = hold(world);
    cmd.base.mode = BaseMode::GoTo;
    cmd.base.target = workspace.standing_pose();
    cmd.base.max_speed = 0.4;
    let [x, y, h] = workspace.standing_pose();
    let ticks = run_until(world, &cmd, 1200, "go to", |w| {
        let p = w.base_pose();
        (p[0] - x).abs() < 0.005 && (p[1] - y).abs() < 0.005 && (p[2] - h).abs() < 0.005
    });
    idle(world, 1);
    ticks
}

/// Moves hand `h` to `target` (world) and waits until it is there (or as close as
/// the arm reaches and it stops moving).
pub fn reach(world: &mut World, h: usize, target: [f32; 3]) -> u64 {
    let mut cmd = hold(world);
    cmd.hands[h].mode = ArmMode::Reach;
    cmd.hands[h].target = target;
    cmd.hands[h].max_speed = 0.4;
    let mut last = world.hand_position(h);
    let mut still = 0;
    run_until(world, &cmd, 300, "reach", |w| {
        let p = w.hand_position(h);
        let moved = dist(p, last);
        last = p;
        still = if moved < 1e-5 { still + 1 } else { 0 };
        dist(p, target) < 0.002 || still > 3
    })
}

/// Closes (or opens) hand `h`'s fingers and waits for them to stop.
pub fn grip(world: &mut World, h: usize, close: bool) {
    let mut cmd = hold(world);
    cmd.hands[h].grip = if close { GripCommand::Close } else { GripCommand::Open };
    world.step(&cmd);
    run_until(world, &hold(world), 30, "grip", |w| w.grip(h) != spoac_ipc_schema::GripState::Moving);
}

/// Points the head at `point` and waits until it is there.
pub fn look(world: &mut World, point: [f32; 3]) {
    let mut cmd = hold(world);
    cmd.head = look_at(world.base_pose(), point);
    run_until(world, &cmd, 120, "look", |w| {
        let h = w.head();
        (h[0] - cmd.head[0]).abs() < 1e-3 && (h[1] - cmd.head[1]).abs() < 1e-3
    });
}

/// The current frame.
pub fn sense(world: &World) -> SensorFrame {
    let mut frame = SensorFrame::EMPTY;
    world.sense(&mut frame);
    frame
}

/// Distance between points.
pub fn dist(a: [f32; 3], b: [f32; 3]) -> f32 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// A point at `radius` from the door hinge at door-angle `angle`, height `z`.
pub fn around_hinge(radius: f32, angle: f32, z: f32) -> [f32; 3] {
    let [dx, dy] = kitchen::door_direction(angle);
    [kitchen::DOOR_HINGE[0] + radius * dx, kitchen::DOOR_HINGE[1] + radius * dy, z]
}

/// Opens the fridge as the thesis does: right hand pulls the handle (partly),
/// left hand pushes (fully). Returns the angle after each phase.
pub fn open_fridge(world: &mut World) -> (f32, f32) {
    use spoac_ipc_schema::{LEFT_HAND, RIGHT_HAND};
    let handle = kitchen::handle_position(world.fridge_door_angle());
    reach(world, RIGHT_HAND, handle);
    grip(world, RIGHT_HAND, true);
    assert!(world.holds_handle(RIGHT_HAND), "right hand on the handle");
    // Pull along the arc toward 1.2 rad: the right arm stops at its limit.
    let mut cmd = hold(world);
    cmd.hands[RIGHT_HAND].mode = ArmMode::Reach;
    cmd.hands[RIGHT_HAND].target = kitchen::handle_position(1.2);
    cmd.hands[RIGHT_HAND].max_speed = 0.3;
    run(world, &cmd, 90);
    let partial = world.fridge_door_angle();
    grip(world, RIGHT_HAND, false);
    let mut cmd = hold(world);
    cmd.hands[RIGHT_HAND].mode = ArmMode::Rest;
    run(world, &cmd, 45);
    // Left hand into the gap behind the door, then sweep it open.
    reach(world, LEFT_HAND, around_hinge(0.35, (partial - 0.35).max(0.1), 1.2));
    reach(world, LEFT_HAND, around_hinge(0.45, 1.62, 1.2));
    idle(world, 45);
    let full = world.fridge_door_angle();
    let mut cmd = hold(world);
    cmd.hands[LEFT_HAND].mode = ArmMode::Rest;
    run(world, &cmd, 60);
    (partial, full)
}

/// Holds still for `ticks`.
pub fn idle(world: &mut World, ticks: u64) {
    let cmd = hold(world);
    run(world, &cmd, ticks);
}
