//! The planner process's state machine (`PlannerCore`) on constructed STM
//! snapshots, with the shipped LTM library: it plans from observed knowledge,
//! sends one OAC at a time, replans on a failure with the cause, and stops
//! replanning a step that keeps failing from unchanged knowledge (the robot then
//! waits instead of looping), until new observations arrive.

use std::mem::MaybeUninit;

use spoac_ipc_schema::keys::ids;
use spoac_ipc_schema::{
    ActionOutcome, CeaCommandKind, CeaEvent, CeaEventKind, FailureReason, Name, OacInstance, PlanCommand,
    PlanCommandKind, PlannerEventKind, PlannerState, StmSnapshot, Value,
};
use spoac_memory::{DecayTable, Library, Stm, default_library_dir};
use spoac_planner::SearchConfig;
use spoac_planner::monitor::Policy;
use spoac_roles::planner::{PlannerCore, forget_defaults};

fn name(s: &str) -> Name {
    Name::new(s).unwrap()
}

/// The kitchen's workspaces and empty hands, the robot at `robot_at`; `more` adds
/// to STM before the snapshot of `tick` is taken.
fn snapshot(tick: u64, robot_at: &str, more: impl FnOnce(&mut Stm, u64)) -> Box<StmSnapshot> {
    let mut stm = Stm::new(DecayTable::default());
    let now = tick * 33_333_333;
    for location in ["Sideboard", "Stove", "Fridge", "DeliverNode"] {
        stm.set(location, "isLocation", Value::Bool(true), now).unwrap();
    }
    for hand in ["rightHand", "leftHand"] {
        stm.set(hand, "isHand", Value::Bool(true), now).unwrap();
        stm.set(hand, "handEmpty", Value::Bool(true), now).unwrap();
    }
    stm.set(ids::SELF, "robotLocation", Value::Ref(name(robot_at)), now).unwrap();
    more(&mut stm, now);
    let mut slot = Box::<StmSnapshot>::new_uninit();
    stm.write_snapshot(&mut slot, tick, tick, now);
    // SAFETY: write_snapshot initialises the snapshot.
    unsafe { slot.assume_init() }
}

/// The robot at the Stove with cup1 on `cup_at`, hands empty, the juice known in the fridge.
fn kitchen(cup_at: &str, tick: u64) -> Box<StmSnapshot> {
    snapshot(tick, "Stove", |stm, now| {
        stm.set("cup1", "isObject", Value::Bool(true), now).unwrap();
        stm.set("cup1", "objLocation", Value::Ref(name(cup_at)), now).unwrap();
        stm.set("cup1", "onSurface", Value::Bool(true), now).unwrap();
    })
}

fn core() -> PlannerCore {
    let library = Library::load(default_library_dir()).unwrap().into_clean().unwrap();
    let scenario = library.scenario("make-drink").unwrap().clone();
    let actions = library.scenario_actions("make-drink").unwrap();
    PlannerCore::new(scenario, actions, Policy::PrecondsTrue, SearchConfig::default()).unwrap()
}

const GOAL: &str = "K(objLocation(cup1, Sideboard)) & K(objLocation(applejuice, Sideboard)) & \
                    !K(objOpen(Fridge)) & !K(objPartialOpen(Fridge))";

#[test]
fn plans_from_observed_knowledge_and_sends_one_oac_at_a_time() {
    let mut core = core();
    core.set_goal(GOAL).unwrap();
    core.start_plan();
    core.snapshot(&kitchen("Stove", 1));
    assert_eq!(core.state(), PlannerState::Executing);
    assert_eq!(core.plan().len(), 11, "{:?}", core.plan());
    assert!(core.events.iter().any(|e| e.kind == PlannerEventKind::PlanFound));
    let sent: Vec<_> = core.commands.iter().filter(|c| c.kind == CeaCommandKind::StartAction).collect();
    assert_eq!(sent.len(), 1, "one OAC at a time");
    assert_eq!(sent[0].action.to_string().split('#').next().unwrap(), core.plan()[0].to_string());
    // The info answer lists the remaining plan with the running step first.
    let info = core.info();
    assert_eq!(info.next_actions().len(), 11);
    assert_eq!(info.current.instance_id, sent[0].action.instance_id);
}

#[test]
fn a_goal_its_sender_sends_again_is_taken_once() {
    let mut core = core();
    let set_goal = PlanCommand::with_text(7, PlanCommandKind::SetGoal, GOAL).unwrap();
    let start_plan = PlanCommand::simple(8, PlanCommandKind::StartPlan);
    let count = |core: &spoac_roles::planner::PlannerCore, kind: PlannerEventKind| {
        core.events.iter().filter(|e| e.kind == kind).count()
    };
    core.plan_command(&set_goal).unwrap();
    core.plan_command(&start_plan).unwrap();
    core.snapshot(&kitchen("Stove", 1));
    assert_eq!(core.state(), PlannerState::Executing);
    let first = core.commands.drain(..).map(|c| c.kind).collect::<Vec<_>>();
    assert_eq!(first, [CeaCommandKind::StartAction]);

    // `spoac goal` heard no acknowledgement and sends both again: nothing changes.
    core.plan_command(&set_goal).unwrap();
    core.plan_command(&start_plan).unwrap();
    core.snapshot(&kitchen("Stove", 2));
    assert_eq!(count(&core, PlannerEventKind::GoalSet), 1, "acknowledged once");
    assert_eq!(count(&core, PlannerEventKind::PlanFound), 1, "planned once");
    assert!(core.commands.is_empty(), "the running OAC is neither stopped nor sent again: {:?}", core.commands);
    assert_eq!(core.state(), PlannerState::Executing);

    // The same goal from another sender (another number) is a new goal: the
    // planner starts over, stopping what runs.
    core.plan_command(&PlanCommand::with_text(9, PlanCommandKind::SetGoal, GOAL).unwrap()).unwrap();
    assert_eq!(count(&core, PlannerEventKind::GoalSet), 2);
    assert!(core.commands.iter().any(|c| c.kind == CeaCommandKind::StopAction), "{:?}", core.commands);
}

#[test]
fn a_failed_step_is_replanned_a_repeated_failure_is_planned_around_and_then_waits_for_new_knowledge() {
    let mut core = core();
    core.set_goal(GOAL).unwrap();
    core.start_plan();
    core.snapshot(&kitchen("Stove", 1));
    let first = core.commands.drain(..).next().unwrap().action;
    core.events.clear();

    // The grasp fails: the planner replans (same knowledge, so the same step) and says why.
    core.action_ended(first.instance_id, 10, ActionOutcome::Failed, FailureReason::TargetNotSeen);
    core.snapshot(&kitchen("Stove", 9)); // taken before the failure: not judged yet
    assert!(core.commands.is_empty(), "a boundary is judged on a snapshot taken after it");
    core.snapshot(&kitchen("Stove", 11));
    let replan = core.events.iter().find(|e| e.kind == PlannerEventKind::Replanned).expect("replanned");
    let first_text = first.to_string();
    let first_step = first_text.split('#').next().unwrap();
    assert!(replan.text.as_str().contains(first_step), "{} names {first_step}", replan.text);
    assert!(replan.text.as_str().contains("target-not-seen"), "{}", replan.text);
    let second = core.commands.drain(..).next().expect("a new plan is sent").action;
    assert_eq!(second.name, first.name, "same knowledge, same first step");
    assert_ne!(second.instance_id, first.instance_id);
    core.events.clear();

    // The same failure from the same knowledge: not a third time; the planner
    // plans without that step (another way, another hand).
    let step_of = |oac: &spoac_ipc_schema::OacInstance| oac.to_string().split('#').next().unwrap().to_owned();
    core.action_ended(second.instance_id, 20, ActionOutcome::Failed, FailureReason::TargetNotSeen);
    core.snapshot(&kitchen("Stove", 21));
    let replan = core.events.iter().rev().find(|e| e.kind == PlannerEventKind::Replanned).expect("replanned");
    assert!(replan.text.as_str().contains(&format!("planning without {first_step}")), "{}", replan.text);
    let mut running = core.commands.drain(..).next().expect("a plan without the failing step is sent").action;
    let mut left_out = vec![first_step.to_owned()];

    // Each way that keeps failing is left out in turn, until no plan is left
    // without them; then, once from this knowledge, a plan does something else
    // first and tries them again later (from other knowledge); when that fails
    // too, the robot waits.
    let mut tick = 30;
    let mut deferring_plans = 0;
    while core.state() == PlannerState::Executing {
        let step = step_of(&running);
        assert!(!left_out.contains(&step), "{step} was left out, and sent again");
        assert!(!left_out.contains(&core.plan()[0].to_string()), "{:?}", core.plan());
        let deferring = core.plan().iter().any(|s| left_out.contains(&s.to_string()));
        if deferring {
            deferring_plans += 1;
            let cause = core.info().last_replan_cause;
            assert!(cause.as_str().contains("first, the rest with every step"), "{cause}: {:?}", core.plan());
        }
        assert!(deferring_plans <= 1, "put off more than once from the same knowledge: {:?}", core.plan());
        core.action_ended(running.instance_id, tick, ActionOutcome::Failed, FailureReason::Timeout);
        core.snapshot(&kitchen("Stove", tick + 1));
        if deferring {
            // Its first step failed from the same knowledge: nothing is left to try.
            assert!(core.commands.iter().all(|c| c.kind != CeaCommandKind::StartAction), "{:?}", core.plan());
            break;
        }
        let again = core.commands.drain(..).next().expect("replanned once").action;
        assert_eq!(step_of(&again), step, "the same knowledge, the same step once more");
        core.action_ended(again.instance_id, tick + 10, ActionOutcome::Failed, FailureReason::Timeout);
        core.snapshot(&kitchen("Stove", tick + 11));
        left_out.push(step);
        assert!(left_out.len() <= 8, "left out {left_out:?} and still planning");
        if core.state() == PlannerState::Executing {
            running = core.commands.drain(..).next().expect("the next way is sent").action;
        }
        tick += 20;
    }
    assert!(left_out.len() >= 3, "a move and both hands' grasps: {left_out:?}");
    assert_eq!(deferring_plans, 1, "the left-out steps were put off once before waiting");
    assert_eq!(core.state(), PlannerState::GoalUnreachable, "{left_out:?}");
    assert!(core.commands.is_empty(), "nothing is sent while waiting");
    let waiting = core.events.iter().rev().find(|e| e.kind == PlannerEventKind::GoalUnreachable).expect("unreachable");
    assert!(waiting.text.as_str().contains("waiting for new observations"), "{}", waiting.text);
    core.snapshot(&kitchen("Stove", tick + 1));
    assert!(core.commands.is_empty(), "unchanged knowledge does not restart planning");

    // New observations (the cup is seen on the sideboard): planning resumes,
    // with every step again.
    core.snapshot(&kitchen("Sideboard", tick + 10));
    assert_eq!(core.state(), PlannerState::Executing);
    assert!(core.commands.drain(..).next().is_some(), "a plan from the new knowledge is sent");
    assert!(
        core.plan().iter().all(|step| !step.args.iter().any(|a| a == "cup1")),
        "cup1 is where it belongs now, only the juice is left: {:?}",
        core.plan()
    );
}

#[test]
fn stop_plan_stops_the_running_oac() {
    let mut core = core();
    core.set_goal(GOAL).unwrap();
    core.start_plan();
    core.snapshot(&kitchen("Stove", 1));
    let running = core.commands.drain(..).next().unwrap().action;
    core.stop_plan();
    let stop = core.commands.drain(..).next().expect("a stopAction");
    assert_eq!(stop.kind, CeaCommandKind::StopAction);
    assert_eq!(stop.action.instance_id, running.instance_id);
    assert_eq!(core.state(), PlannerState::Idle);
}

#[test]
fn an_unknown_policy_and_a_malformed_goal_are_refused_with_a_message() {
    let mut core = core();
    assert!(core.set_policy("sometimes").unwrap_err().to_string().contains("sometimes"));
    let err = core.set_goal("K(objLocation(cup1, Sideboard) &").unwrap_err().to_string();
    assert!(err.contains("goal"), "{err}");
    let _ = MaybeUninit::<u8>::uninit();
}

#[test]
fn a_restarted_planner_takes_the_goal_up_after_the_running_oac_and_stops_the_old_queue() {
    let mut core = core();
    let running = 1u64 << 40 | 7;
    let mut queued = spoac_ipc_schema::OacInstance::new(0, "move", &["Stove", "Sideboard"]).unwrap();
    queued.instance_id = (1u64 << 40) | 8;
    core.resume(GOAL, Some(running), &[queued]).unwrap();
    let stop = core.commands.drain(..).next().expect("the old plan's queued OAC is stopped");
    assert_eq!((stop.kind, stop.action.instance_id), (CeaCommandKind::StopAction, queued.instance_id));
    assert!(core.events.iter().any(|e| e.kind == PlannerEventKind::GoalSet));
    // While the old OAC runs, nothing is planned or sent.
    core.snapshot(&kitchen("Stove", 5));
    assert_eq!(core.state(), PlannerState::Planning);
    assert!(core.commands.is_empty(), "no plan while the old OAC still runs");
    // It ends at tick 9; the first snapshot after it is planned from.
    core.action_ended(running, 9, ActionOutcome::Succeeded, FailureReason::None);
    core.snapshot(&kitchen("Stove", 8));
    assert!(core.commands.is_empty(), "a snapshot from before the end is not planned from");
    core.snapshot(&kitchen("Stove", 10));
    assert_eq!(core.state(), PlannerState::Executing);
    let sent = core.commands.drain(..).next().expect("the new plan's first OAC").action;
    assert!(sent.instance_id > queued.instance_id, "new ids never repeat the old planner's");
}

#[test]
fn a_goal_that_comes_to_hold_mid_action_stops_the_running_oac() {
    let mut core = core();
    // Only the cup matters; a person puts it on the sideboard while the robot walks to the stove.
    core.set_goal("K(objLocation(cup1, Sideboard))").unwrap();
    core.start_plan();
    core.snapshot(&kitchen("Stove", 1));
    let running = core.commands.drain(..).next().expect("the first step").action;
    core.snapshot(&kitchen("Stove", 2));
    assert!(core.commands.is_empty(), "nothing changed: the step keeps running");
    core.snapshot(&kitchen("Sideboard", 3));
    let stop = core.commands.drain(..).next().expect("the running OAC is stopped");
    assert_eq!((stop.kind, stop.action.instance_id), (CeaCommandKind::StopAction, running.instance_id));
    assert!(core.commands.iter().all(|c| c.kind != CeaCommandKind::StartAction));
    assert_eq!(core.state(), PlannerState::GoalReached);
    assert!(core.events.iter().any(|e| e.kind == PlannerEventKind::GoalReached));
    assert!(core.info().next_actions().is_empty(), "plan/info lists nothing left to do");
}

/// The robot at the open fridge, hands empty; perception has said nothing about the
/// apple juice (the scenario's background puts it in the fridge).
fn at_open_fridge(tick: u64, juice_seen_at: Option<&str>) -> Box<StmSnapshot> {
    snapshot(tick, "Fridge", |stm, now| {
        stm.set("Fridge", "objOpen", Value::Bool(true), now).unwrap();
        if let Some(at) = juice_seen_at {
            stm.set("applejuice", "isObject", Value::Bool(true), now).unwrap();
            stm.set("applejuice", "objLocation", Value::Ref(name(at)), now).unwrap();
            stm.set("applejuice", "onSurface", Value::Bool(true), now).unwrap();
        }
    })
}

fn started(core: &mut PlannerCore) -> Vec<spoac_ipc_schema::OacInstance> {
    core.commands.drain(..).filter(|c| c.kind == CeaCommandKind::StartAction).map(|c| c.action).collect()
}

#[test]
fn a_default_the_robot_did_not_find_true_is_retracted_until_the_next_goal() {
    let mut core = core();
    let goal = "K(inHand(applejuice, rightHand))";
    core.set_goal(goal).unwrap();
    core.start_plan();
    core.snapshot(&at_open_fridge(1, None));
    let first = started(&mut core);
    assert_eq!(first.len(), 1);
    assert_eq!(first[0].to_string().split('#').next().unwrap(), "remove-from(applejuice, Fridge, rightHand)");

    // Someone took the juice: the grasp does not find it. The background fact it was
    // planned from is retracted, so the same grasp is not tried again.
    core.action_ended(first[0].instance_id, 10, ActionOutcome::Failed, FailureReason::TargetNotSeen);
    core.snapshot(&at_open_fridge(11, None));
    assert!(started(&mut core).is_empty(), "no plan relies on the retracted default");
    assert_eq!(core.state(), PlannerState::GoalUnreachable);
    let why = core.events.iter().rev().find(|e| e.kind == PlannerEventKind::GoalUnreachable).unwrap();
    assert!(!why.text.as_str().contains("objLocation(applejuice, Fridge)"), "{}", why.text);
    assert!(why.text.as_str().contains("isObject(applejuice)"), "only the location is retracted: {}", why.text);
    core.snapshot(&at_open_fridge(12, None));
    assert!(started(&mut core).is_empty(), "still nothing new is known");

    // A new goal trusts the background again (planned from the next snapshot).
    core.set_goal(goal).unwrap();
    core.start_plan();
    assert!(started(&mut core).is_empty(), "knowledge is derived again first");
    core.snapshot(&at_open_fridge(13, None));
    let again = started(&mut core);
    assert_eq!(again.len(), 1);
    assert_eq!(again[0].to_string().split('#').next().unwrap(), "remove-from(applejuice, Fridge, rightHand)");

    // It fails again; then the juice is seen on the sideboard: planning resumes from there.
    core.action_ended(again[0].instance_id, 20, ActionOutcome::Failed, FailureReason::TargetNotSeen);
    core.snapshot(&at_open_fridge(21, None));
    assert_eq!(core.state(), PlannerState::GoalUnreachable);
    core.snapshot(&at_open_fridge(30, Some("Sideboard")));
    assert_eq!(core.state(), PlannerState::Executing);
    assert!(core.plan().iter().all(|s| s.action != "remove-from"), "{:?}", core.plan());
    assert!(!started(&mut core).is_empty());
}

#[test]
fn a_transient_failure_is_retried_after_a_delay_and_only_a_bounded_number_of_times() {
    use spoac_roles::planner::{TRANSIENT_RETRIES, TRANSIENT_RETRY_DELAY_NS};
    let ticks_per_delay = TRANSIENT_RETRY_DELAY_NS.div_ceil(33_333_333);
    let mut core = core();
    core.set_goal(GOAL).unwrap();
    core.start_plan();
    let mut tick = 1;
    core.snapshot(&kitchen("Stove", tick));
    let mut running = started(&mut core).pop().expect("the first step");
    let step = running.to_string().split('#').next().unwrap().to_owned();
    for attempt in 1..=TRANSIENT_RETRIES {
        // The long-term memory was stopped: the configuration did not come in time.
        tick += 10;
        core.action_ended(running.instance_id, tick, ActionOutcome::Failed, FailureReason::LtmTimeout);
        core.snapshot(&kitchen("Stove", tick + 1));
        assert_eq!(core.state(), PlannerState::Planning, "attempt {attempt}: waiting to try again");
        assert!(started(&mut core).is_empty(), "attempt {attempt}: not at once");
        let replan = core.events.iter().rev().find(|e| e.kind == PlannerEventKind::Replanned).unwrap();
        assert!(replan.text.as_str().contains("ltm-timeout") && replan.text.as_str().contains("transient"));
        core.snapshot(&kitchen("Stove", tick + ticks_per_delay - 1));
        assert!(started(&mut core).is_empty(), "attempt {attempt}: not before the delay");
        tick += ticks_per_delay + 1;
        core.snapshot(&kitchen("Stove", tick));
        running = started(&mut core).pop().unwrap_or_else(|| panic!("attempt {attempt}: tried again"));
        assert_eq!(running.to_string().split('#').next().unwrap(), step);
    }
    // Past the bound a transient failure counts like any other: replanned once,
    // then the same failure from the same knowledge is planned around.
    for n in [1, 2] {
        tick += 10;
        core.action_ended(running.instance_id, tick, ActionOutcome::Failed, FailureReason::LtmTimeout);
        tick += 1;
        core.snapshot(&kitchen("Stove", tick));
        assert_eq!(core.state(), PlannerState::Executing, "failure {n} past the bound");
        running = started(&mut core).pop().expect("replanned at once");
        let sent = running.to_string().split('#').next().unwrap().to_owned();
        if n == 1 {
            assert_eq!(sent, step, "the same knowledge, the same step once more");
        } else {
            assert_ne!(sent, step, "failed twice past the bound: planned without it");
        }
    }
}

/// The first OAC a core sends, on the first snapshot at `tick`.
fn first_sent(mut core: PlannerCore, tick: u64) -> u64 {
    core.set_goal(GOAL).unwrap();
    core.start_plan();
    core.snapshot(&kitchen("Stove", tick));
    core.commands.iter().find(|c| c.kind == CeaCommandKind::StartAction).expect("an OAC is sent").action.instance_id
}

#[test]
fn on_virtual_time_oacs_are_numbered_from_the_snapshot_time_not_the_process_start() {
    use spoac_roles::planner::instance_base_at;
    // Two planners made at different wall-clock times number alike on virtual time...
    let mut a = core();
    a.follow_virtual_time();
    std::thread::sleep(std::time::Duration::from_millis(3));
    let mut b = core();
    b.follow_virtual_time();
    let (first_a, first_b) = (first_sent(a, 0), first_sent(b, 0));
    assert_eq!(first_a, first_b);
    assert_eq!(first_a, instance_base_at(0) + 1);
    // ...one that starts later in the run numbers above them...
    let mut later = core();
    later.follow_virtual_time();
    assert_eq!(first_sent(later, 600), instance_base_at(600 * 33_333_333) + 1);
    assert!(instance_base_at(600 * 33_333_333) > first_a + 1000);
    // ...and on the wall clock, from the process's start (the positive control:
    // two wall-clock planners made milliseconds apart differ).
    let wall_a = core();
    std::thread::sleep(std::time::Duration::from_millis(3));
    let wall_b = core();
    assert_ne!(first_sent(wall_a, 0), first_sent(wall_b, 0));
}

#[test]
fn a_core_that_replaces_another_keeps_its_clock_and_never_reuses_an_id() {
    let mut old = core();
    old.follow_virtual_time();
    old.set_goal(GOAL).unwrap();
    old.start_plan();
    old.snapshot(&kitchen("Stove", 300));
    let used = old.instance_id();
    let mut new = core();
    new.take_over_from(&old);
    // The replacement numbers on from the old one, even at an earlier snapshot time.
    assert_eq!(first_sent(new, 0), used + 1);
}

/// The executive's arrival sweep ended at `tick`.
fn sweep_ended(tick: u64) -> CeaEvent {
    CeaEvent {
        sequence: tick,
        tick,
        timestamp_ns: tick * 33_333_333,
        kind: CeaEventKind::ActionFinished,
        outcome: ActionOutcome::Succeeded,
        reason: FailureReason::None,
        queue_len: 0,
        action: OacInstance::new(tick, "look-around", &[]).unwrap(),
        detail: Name::EMPTY,
    }
}

/// After the last step at the fridge: cup1 and the juice on the sideboard, last
/// seen at `seen_tick` (`None`: the sweep found the cup gone), the fridge closed.
fn served(tick: u64, robot_at: &str, seen_tick: u64, cup_there: bool) -> Box<StmSnapshot> {
    snapshot(tick, robot_at, |stm, _| {
        let seen = seen_tick * 33_333_333;
        for object in ["cup1", "applejuice"] {
            stm.set(object, "isObject", Value::Bool(true), seen).unwrap();
            stm.set(object, "ivt.seen", Value::Bool(true), seen).unwrap();
            if object == "applejuice" || cup_there {
                stm.set(object, "objLocation", Value::Ref(name("Sideboard")), seen).unwrap();
                stm.set(object, "onSurface", Value::Bool(true), seen).unwrap();
            }
        }
    })
}

#[test]
fn a_goal_seen_too_long_ago_is_looked_at_again_before_it_is_reported() {
    let ticks = |s: u64| s * 30;
    let mut core = core();
    core.set_goal(GOAL).unwrap();
    core.start_plan();
    // The goal holds in STM, but the robot last saw the sideboard 20 s ago.
    core.snapshot(&served(ticks(100), "Fridge", ticks(80), true));
    assert_ne!(core.state(), PlannerState::GoalReached);
    assert!(core.events.iter().all(|e| e.kind != PlannerEventKind::GoalReached));
    let sent = started(&mut core);
    assert_eq!(sent.len(), 1, "{sent:?}");
    assert_eq!(sent[0].to_string().split('#').next().unwrap(), "move(Fridge, Sideboard)");
    let why = core.events.iter().rev().find(|e| e.kind == PlannerEventKind::Replanned).unwrap();
    assert!(why.text.as_str().contains("cup1 was last seen 20.0 s ago"), "{}", why.text.as_str());
    // Arrived: the executive's sweep has not seen them yet; the planner waits.
    core.action_ended(sent[0].instance_id, ticks(110), ActionOutcome::Succeeded, FailureReason::None);
    core.snapshot(&served(ticks(110), "Sideboard", ticks(80), true));
    assert_eq!(core.state(), PlannerState::Executing);
    assert!(started(&mut core).is_empty() && core.commands.is_empty(), "waits for the sweep");
    // The sweep saw both where the goal wants them; the planner waits for its
    // end (it speaks for its end: a person may take the cup meanwhile)...
    core.snapshot(&served(ticks(113), "Sideboard", ticks(113), true));
    assert_eq!(core.state(), PlannerState::Executing, "the sweep has not ended");
    // ...which left both where the goal wants them: now the goal is reached.
    core.cea_event(&sweep_ended(ticks(118)));
    assert_eq!(core.state(), PlannerState::Executing, "judged on the first snapshot after the sweep's end");
    core.snapshot(&served(ticks(118), "Sideboard", ticks(118), true));
    assert_eq!(core.state(), PlannerState::GoalReached);
    assert!(core.events.iter().any(|e| e.kind == PlannerEventKind::GoalReached));

    // The sweep saw both early, then a person carried the cup off while the
    // head looked elsewhere: the sweep's end forgot it (soak: the goal reported
    // while the cup was on the stove). Not reached: replanned.
    let mut core = self::core();
    core.set_goal(GOAL).unwrap();
    core.start_plan();
    core.snapshot(&served(ticks(100), "Fridge", ticks(80), true));
    let sent = started(&mut core);
    core.action_ended(sent[0].instance_id, ticks(110), ActionOutcome::Succeeded, FailureReason::None);
    core.snapshot(&served(ticks(110), "Sideboard", ticks(80), true));
    core.snapshot(&served(ticks(112), "Sideboard", ticks(112), true));
    assert_eq!(core.state(), PlannerState::Executing);
    core.cea_event(&sweep_ended(ticks(118)));
    core.snapshot(&served(ticks(118), "Sideboard", ticks(112), false));
    assert_ne!(core.state(), PlannerState::GoalReached);
    assert!(core.events.iter().all(|e| e.kind != PlannerEventKind::GoalReached));
    let why = core.events.iter().rev().find(|e| e.kind == PlannerEventKind::Replanned).unwrap();
    assert!(why.text.as_str().contains("not where the goal wants it"), "{}", why.text.as_str());

    // The same, but a person had taken the cup away: the sweep removes its
    // location, the goal no longer holds, and the planner replans instead.
    let mut core = self::core();
    core.set_goal(GOAL).unwrap();
    core.start_plan();
    core.snapshot(&served(ticks(100), "Fridge", ticks(80), true));
    let sent = started(&mut core);
    core.action_ended(sent[0].instance_id, ticks(110), ActionOutcome::Succeeded, FailureReason::None);
    core.snapshot(&served(ticks(110), "Sideboard", ticks(80), true));
    core.snapshot(&served(ticks(113), "Sideboard", ticks(113), false));
    assert_ne!(core.state(), PlannerState::GoalReached);
    assert!(core.events.iter().all(|e| e.kind != PlannerEventKind::GoalReached));
    let why = core.events.iter().rev().find(|e| e.kind == PlannerEventKind::Replanned).unwrap();
    assert!(why.text.as_str().contains("not where the goal wants it"), "{}", why.text.as_str());

    // The approach saw both on arrival; a person took the cup before the
    // arrival sweep ended (soak: the goal reported 2 s before the juice was
    // carried to the stove). The planner waits for the sweep's end all the same.
    let mut core = self::core();
    core.set_goal(GOAL).unwrap();
    core.start_plan();
    core.snapshot(&served(ticks(100), "Fridge", ticks(80), true));
    let sent = started(&mut core);
    core.action_ended(sent[0].instance_id, ticks(110), ActionOutcome::Succeeded, FailureReason::None);
    core.snapshot(&served(ticks(110), "Sideboard", ticks(110), true));
    assert_eq!(core.state(), PlannerState::Executing, "seen on arrival, but the sweep is to come");
    assert!(started(&mut core).is_empty() && core.commands.is_empty());
    core.cea_event(&sweep_ended(ticks(118)));
    core.snapshot(&served(ticks(118), "Sideboard", ticks(110), false));
    assert!(core.events.iter().all(|e| e.kind != PlannerEventKind::GoalReached));
    let why = core.events.iter().rev().find(|e| e.kind == PlannerEventKind::Replanned).unwrap();
    assert!(why.text.as_str().contains("not where the goal wants it"), "{}", why.text.as_str());

    // Already at the sideboard (a person took the cup while the robot put the
    // other one down, looking at its hand): no sweep comes, so the robot looks
    // itself; what it sees decides.
    let mut core = self::core();
    core.set_goal(GOAL).unwrap();
    core.start_plan();
    core.snapshot(&served(ticks(100), "Sideboard", ticks(80), true));
    let sent = started(&mut core);
    assert_eq!(sent.len(), 1, "{sent:?}");
    assert_eq!(sent[0].to_string().split('#').next().unwrap(), "look-around()");
    core.action_ended(sent[0].instance_id, ticks(108), ActionOutcome::Succeeded, FailureReason::None);
    core.snapshot(&served(ticks(108), "Sideboard", ticks(106), false));
    assert_ne!(core.state(), PlannerState::GoalReached, "the sweep did not find the cup");
    assert_eq!(core.state(), PlannerState::GoalUnreachable, "where cup1 is, is not known now: it is searched for");
    // And after a move to look, a sweep that never comes: the robot looks itself.
    let mut core = self::core();
    core.set_goal(GOAL).unwrap();
    core.start_plan();
    core.snapshot(&served(ticks(100), "Fridge", ticks(80), true));
    let sent = started(&mut core);
    core.action_ended(sent[0].instance_id, ticks(110), ActionOutcome::Succeeded, FailureReason::None);
    core.snapshot(&served(ticks(110), "Sideboard", ticks(80), true));
    assert!(started(&mut core).is_empty());
    core.snapshot(&served(ticks(131), "Sideboard", ticks(80), true));
    let sent = started(&mut core);
    assert_eq!(
        sent.iter().map(|a| a.to_string().split('#').next().unwrap().to_owned()).collect::<Vec<_>>(),
        ["look-around()"]
    );

    // Control: seen 5 s ago, within the horizon: reported at once, nothing sent.
    let mut core = self::core();
    core.set_goal(GOAL).unwrap();
    core.start_plan();
    core.snapshot(&served(ticks(100), "Fridge", ticks(95), true));
    assert_eq!(core.state(), PlannerState::GoalReached);
    assert!(started(&mut core).is_empty());
}

/// The shipped kitchen with the library's sensing OAC `check-door(l)`
/// (`add(Kw, objOpen(?l))`), told it may not assume the fridge shut (`spoac run
/// --unknown 'objOpen(Fridge)'`): opening needs the door known shut, so the
/// plan looks first.
fn door_sensing_core() -> PlannerCore {
    door_core(&["objOpen(Fridge)"])
}

/// The shipped make-drink scenario without the background facts `unknown`.
fn door_core(unknown: &[&str]) -> PlannerCore {
    let library = Library::load(default_library_dir()).unwrap().into_clean().unwrap();
    let scenario = library.scenario("make-drink").unwrap().clone();
    let unknown: Vec<String> = unknown.iter().map(|f| (*f).to_owned()).collect();
    let scenario = forget_defaults(scenario, &unknown).unwrap();
    let actions = library.scenario_actions("make-drink").unwrap();
    assert!(actions.iter().any(|a| a.name == "check-door"), "make-drink can look at the door");
    PlannerCore::new(scenario, actions, Policy::PrecondsTrue, SearchConfig::default()).unwrap()
}

#[test]
fn assuming_the_fridge_shut_the_plan_does_not_look_and_told_otherwise_it_does() {
    let goal = "K(objLocation(applejuice, Sideboard)) & !K(objOpen(Fridge)) & !K(objPartialOpen(Fridge))";
    let step = |oac: &OacInstance| oac.to_string().split('#').next().unwrap().to_owned();
    let mut assumes = door_core(&[]);
    assumes.set_goal(goal).unwrap();
    assumes.start_plan();
    assumes.snapshot(&at_fridge(1, None));
    assert_eq!(started(&mut assumes).iter().map(step).collect::<Vec<_>>(), ["open-partial(Fridge, rightHand)"]);
    assert!(assumes.plan().iter().all(|s| s.action != "check-door"), "{:?}", assumes.plan());
    // Control: without the default the door is unknown and the plan looks.
    let mut told = door_sensing_core();
    told.set_goal(goal).unwrap();
    told.start_plan();
    told.snapshot(&at_fridge(1, None));
    assert_eq!(started(&mut told).iter().map(step).collect::<Vec<_>>(), ["check-door(Fridge)"]);
}

/// The robot at the fridge, hands empty, cup1 on the sideboard, the juice in
/// the fridge (the scenario's default); the door as `door` says (`None`: STM
/// says nothing of it).
fn at_fridge(tick: u64, door: Option<bool>) -> Box<StmSnapshot> {
    at_with_door(tick, "Fridge", door)
}

#[test]
fn a_contingent_plan_goes_on_with_the_branch_for_what_the_sensing_oac_found() {
    let goal = "K(objLocation(applejuice, Sideboard)) & !K(objOpen(Fridge)) & !K(objPartialOpen(Fridge))";
    let step = |oac: &OacInstance| oac.to_string().split('#').next().unwrap().to_owned();
    // The shortest plan once the door is known, planned from there (optimal A*).
    let shortest_from = |open: bool| {
        let mut core = door_sensing_core();
        core.set_goal(goal).unwrap();
        core.start_plan();
        core.snapshot(&at_fridge(1, Some(open)));
        core.plan().to_vec()
    };
    for open in [true, false] {
        let mut core = door_sensing_core();
        core.set_goal(goal).unwrap();
        core.start_plan();
        core.snapshot(&at_fridge(1, None));
        let first = started(&mut core);
        assert_eq!(first.iter().map(step).collect::<Vec<_>>(), ["check-door(Fridge)"], "the door is looked at first");
        let found = core.events.iter().rev().find(|e| e.kind == PlannerEventKind::PlanFound).unwrap();
        assert!(found.text.as_str().ends_with("then on what it senses of objOpen(Fridge)"), "{}", found.text);

        // The look ends; the next snapshot says what the door is.
        core.events.clear();
        core.action_ended(first[0].instance_id, 10, ActionOutcome::Succeeded, FailureReason::None);
        core.snapshot(&at_fridge(11, Some(open)));
        assert!(
            !core.events.iter().any(|e| e.kind == PlannerEventKind::Replanned),
            "door open = {open}: the plan goes on, no replan: {:?}",
            core.events.iter().map(|e| e.text.to_string()).collect::<Vec<_>>()
        );
        let branch = core.plan().to_vec();
        let shortest = shortest_from(open);
        assert_eq!(
            branch.len(),
            shortest.len(),
            "door open = {open}: the branch is as short as a plan from there: {branch:?} vs {shortest:?}"
        );
        let next = started(&mut core);
        assert_eq!(next.iter().map(step).collect::<Vec<_>>(), [branch[0].to_string()], "door open = {open}");
        let expected =
            if open { "remove-from(applejuice, Fridge, rightHand)" } else { "open-partial(Fridge, rightHand)" };
        assert_eq!(branch[0].to_string(), expected);
        assert_eq!(
            core.info().last_replan_cause.as_str(),
            format!("sensed objOpen(Fridge) {open}: following its branch")
        );
    }

    // A look that leaves the door unknown is a replan, and the new plan looks again.
    let mut core = door_sensing_core();
    core.set_goal(goal).unwrap();
    core.start_plan();
    core.snapshot(&at_fridge(1, None));
    let first = started(&mut core);
    core.action_ended(first[0].instance_id, 10, ActionOutcome::Succeeded, FailureReason::None);
    core.snapshot(&at_fridge(11, None));
    let why = core.events.iter().rev().find(|e| e.kind == PlannerEventKind::Replanned).expect("a replan");
    assert_eq!(why.text.as_str(), "check-door(Fridge) ended but objOpen(Fridge) is still not known");
    assert_eq!(started(&mut core).iter().map(step).collect::<Vec<_>>(), ["check-door(Fridge)"]);
}

/// The robot at `at`, hands empty, cup1 on the sideboard; the door as `door`
/// says (`None`: STM says nothing of it).
fn at_with_door(tick: u64, at: &str, door: Option<bool>) -> Box<StmSnapshot> {
    snapshot(tick, at, |stm, now| {
        stm.set("cup1", "isObject", Value::Bool(true), now).unwrap();
        stm.set("cup1", "objLocation", Value::Ref(name("Sideboard")), now).unwrap();
        stm.set("cup1", "onSurface", Value::Bool(true), now).unwrap();
        if let Some(open) = door {
            stm.set("Fridge", "objOpen", Value::Bool(open), now).unwrap();
        }
    })
}

#[test]
fn a_door_seen_before_the_look_takes_its_branch_without_looking() {
    let goal = "K(objLocation(applejuice, Sideboard)) & !K(objOpen(Fridge)) & !K(objPartialOpen(Fridge))";
    let step = |oac: &OacInstance| oac.to_string().split('#').next().unwrap().to_owned();
    for open in [true, false] {
        let mut core = door_sensing_core();
        core.set_goal(goal).unwrap();
        core.start_plan();
        core.snapshot(&at_with_door(1, "Sideboard", None));
        let first = started(&mut core);
        assert_eq!(first.iter().map(step).collect::<Vec<_>>(), ["move(Sideboard, Fridge)"]);
        assert_eq!(core.plan().last().map(ToString::to_string).as_deref(), Some("check-door(Fridge)"));
        // On the way the camera saw the door: the look is left out.
        core.events.clear();
        core.action_ended(first[0].instance_id, 10, ActionOutcome::Succeeded, FailureReason::None);
        core.snapshot(&at_with_door(11, "Fridge", Some(open)));
        let texts: Vec<String> = core.events.iter().map(|e| e.text.to_string()).collect();
        assert!(!core.events.iter().any(|e| e.kind == PlannerEventKind::Replanned), "door open = {open}: {texts:?}");
        let expected =
            if open { "remove-from(applejuice, Fridge, rightHand)" } else { "open-partial(Fridge, rightHand)" };
        assert_eq!(started(&mut core).iter().map(step).collect::<Vec<_>>(), [expected], "door open = {open}");
        assert_eq!(
            core.info().last_replan_cause.as_str(),
            format!("objOpen(Fridge) {open} already known before check-door(Fridge): following its branch")
        );
    }
}
