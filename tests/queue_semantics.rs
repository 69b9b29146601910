//! The CEA's OAC queue semantics (thesis 4.5, 4.6.1–4.6.2) with the simulated
//! kitchen, the real skills, the shipped LTM library and the perception chain,
//! all stepped together in this process: start, inject, stop, yield, pause,
//! reset, a full queue, an LTM that does not answer, lost sensors.

use spoac_executive::{Cea, Controller, LTM_TIMEOUT_TICKS, LocalLtm, TickInput};
use spoac_ipc_schema::keys::ids;
use spoac_ipc_schema::{
    ActionOutcome, BaseMode, CeaCommand, CeaCommandKind, CeaEvent, CeaEventKind, FailureReason, OAC_QUEUE_CAPACITY,
    OacInstance, SensorFrame,
};
use spoac_memory::{Library, Stm, decay_table, default_library_dir};
use spoac_perception::PerceptionChain;
use spoac_sim::{Layout, World, WorldConfig};

const TICK_NS: u64 = 33_333_333;

struct Rig {
    world: World,
    cea: Cea<PerceptionChain, LocalLtm>,
    frame: SensorFrame,
    now_ns: u64,
    events: Vec<CeaEvent>,
    next_id: u64,
    sensors_on: bool,
}

impl Rig {
    fn new(layout: &str, controllers: &[&str]) -> Rig {
        Rig::with_library(layout, controllers, Library::load(default_library_dir()).unwrap().into_clean().unwrap())
    }

    fn with_library(layout: &str, controllers: &[&str], library: Library) -> Rig {
        let scenario = Library::load(default_library_dir()).unwrap().into_clean().unwrap();
        let scenario = scenario.scenario("make-drink").unwrap().clone();
        let stm = Stm::new(decay_table(&scenario).unwrap());
        let chain = PerceptionChain::from_names(&scenario.perception_handlers).unwrap();
        let controllers = controllers.iter().map(|name| Controller::by_name(name).unwrap());
        let cea = Cea::new(stm, chain, LocalLtm::new(library), controllers, 0).unwrap();
        let world = World::new(WorldConfig::with_layout(Layout::preset(layout).unwrap())).unwrap();
        Rig { world, cea, frame: SensorFrame::EMPTY, now_ns: 0, events: Vec::new(), next_id: 1, sensors_on: true }
    }

    fn oac(&mut self, name: &str, params: &[&str]) -> OacInstance {
        self.next_id += 1;
        OacInstance::new(self.next_id, name, params).unwrap()
    }

    fn step(&mut self, commands: &[CeaCommand]) {
        self.now_ns += TICK_NS;
        let sensors = if self.sensors_on {
            self.world.sense(&mut self.frame);
            Some(&self.frame)
        } else {
            None
        };
        self.cea.tick(TickInput { commands, sensors, now_ns: self.now_ns });
        self.events.extend(self.cea.events().copied());
        self.world.step(self.cea.motor());
    }

    fn command(&mut self, kind: CeaCommandKind, action: OacInstance) {
        self.step(&[CeaCommand::with_action(0, kind, action)]);
    }

    /// Steps until STM has a location for `object` and returns it (or fails after `max_ticks`).
    fn located(&mut self, object: &str, max_ticks: u32) -> String {
        for _ in 0..max_ticks {
            if let Some(at) = self.cea.stm().reference(object, "objLocation") {
                return at.as_str().to_owned();
            }
            self.step(&[]);
        }
        panic!("{object} not found within {max_ticks} ticks; events: {:#?}", self.events);
    }

    /// Steps until an event matching `f` has appeared since the rig started (or
    /// fails after `max_ticks` more ticks).
    fn run_until(&mut self, max_ticks: u32, what: &str, f: impl Fn(&CeaEvent) -> bool) -> CeaEvent {
        for _ in 0..max_ticks {
            if let Some(event) = self.events.iter().find(|e| f(e)) {
                return *event;
            }
            self.step(&[]);
        }
        panic!("no {what} within {max_ticks} ticks; events: {:#?}", self.events);
    }

    fn finished(&mut self, oac: &OacInstance, max_ticks: u32) -> CeaEvent {
        let id = oac.instance_id;
        self.run_until(max_ticks, "end of the OAC", |e| {
            e.action.instance_id == id && matches!(e.kind, CeaEventKind::ActionFinished | CeaEventKind::ActionStopped)
        })
    }

    fn kinds_of(&self, id: u64) -> Vec<CeaEventKind> {
        self.events.iter().filter(|e| e.action.instance_id == id).map(|e| e.kind).collect()
    }

    fn started_order(&self) -> Vec<String> {
        self.events
            .iter()
            .filter(|e| e.kind == CeaEventKind::ActionStarted)
            .map(|e| e.action.name.as_str().to_owned())
            .collect()
    }
}

#[test]
fn start_action_runs_through_starting_started_finished() {
    let mut rig = Rig::new("make-drink", &[]);
    let look = rig.oac("look-around", &[]);
    rig.command(CeaCommandKind::StartAction, look);
    let end = rig.finished(&look, 600);
    assert_eq!((end.kind, end.outcome), (CeaEventKind::ActionFinished, ActionOutcome::Succeeded), "{end:?}");
    assert_eq!(
        rig.kinds_of(look.instance_id),
        [
            CeaEventKind::ActionQueued,
            CeaEventKind::ActionStarting,
            CeaEventKind::ActionStarted,
            CeaEventKind::ActionFinished
        ]
    );
    // Sequence numbers increase without gaps.
    let sequences: Vec<u64> = rig.events.iter().map(|e| e.sequence).collect();
    assert!(sequences.windows(2).all(|w| w[1] == w[0] + 1), "{sequences:?}");
}

#[test]
fn queue_empty_is_published_when_the_queue_becomes_empty_not_on_every_idle_tick() {
    let mut rig = Rig::new("make-drink", &[]);
    let empties = |rig: &Rig| rig.events.iter().filter(|e| e.kind == CeaEventKind::QueueEmpty).count();
    for _ in 0..30 {
        rig.step(&[]);
    }
    assert_eq!(empties(&rig), 1, "a second of idle ticks announces the empty queue once");
    let look = rig.oac("look-around", &[]);
    rig.command(CeaCommandKind::StartAction, look);
    rig.finished(&look, 600);
    for _ in 0..30 {
        rig.step(&[]);
    }
    assert_eq!(empties(&rig), 2, "once more when the OAC has ended and the queue is empty again");
    let last_work = rig.events.iter().rposition(|e| e.action.instance_id == look.instance_id).unwrap();
    let after: Vec<CeaEventKind> = rig.events[last_work + 1..].iter().map(|e| e.kind).collect();
    assert_eq!(after.first(), Some(&CeaEventKind::QueueEmpty), "{after:?}");
}

#[test]
fn inject_runs_before_what_was_queued() {
    let mut rig = Rig::new("make-drink", &[]);
    let go = rig.oac("move", &["Sideboard", "Stove"]);
    let queued_look = rig.oac("look-around", &[]);
    let injected_look = rig.oac("look-around", &[]);
    rig.step(&[
        CeaCommand::with_action(1, CeaCommandKind::StartAction, go),
        CeaCommand::with_action(2, CeaCommandKind::StartAction, queued_look),
    ]);
    rig.command(CeaCommandKind::InjectAction, injected_look);
    rig.finished(&queued_look, 1500);
    let started: Vec<u64> =
        rig.events.iter().filter(|e| e.kind == CeaEventKind::ActionStarted).map(|e| e.action.instance_id).collect();
    assert_eq!(started, [go.instance_id, injected_look.instance_id, queued_look.instance_id]);
}

#[test]
fn stop_action_aborts_the_running_oac_and_holds_the_base() {
    let mut rig = Rig::new("make-drink", &[]);
    let go = rig.oac("move", &["Sideboard", "Fridge"]);
    rig.command(CeaCommandKind::StartAction, go);
    rig.run_until(30, "move started", |e| {
        e.kind == CeaEventKind::ActionStarted && e.action.instance_id == go.instance_id
    });
    for _ in 0..15 {
        rig.step(&[]);
    }
    rig.command(CeaCommandKind::StopAction, go);
    let end = rig.finished(&go, 5);
    assert_eq!(
        (end.kind, end.outcome, end.reason),
        (CeaEventKind::ActionStopped, ActionOutcome::Stopped, FailureReason::Aborted)
    );
    assert_eq!(rig.cea.motor().base.mode, BaseMode::Hold, "an aborted GoTo leaves the base holding");
    assert!(rig.cea.running().is_none());
}

#[test]
fn stop_action_removes_a_queued_oac_and_unknown_ids_are_rejected() {
    let mut rig = Rig::new("make-drink", &[]);
    let go = rig.oac("move", &["Sideboard", "Stove"]);
    let look = rig.oac("look-around", &[]);
    rig.step(&[
        CeaCommand::with_action(1, CeaCommandKind::StartAction, go),
        CeaCommand::with_action(2, CeaCommandKind::StartAction, look),
    ]);
    rig.command(CeaCommandKind::StopAction, look);
    assert_eq!(rig.kinds_of(look.instance_id).last(), Some(&CeaEventKind::ActionStopped));
    assert!(!rig.cea.queue().contains(look.instance_id));
    let ghost = rig.oac("look-around", &[]);
    rig.command(CeaCommandKind::StopAction, ghost);
    let rejected = rig.events.last().unwrap();
    assert_eq!((rejected.kind, rejected.reason), (CeaEventKind::CommandRejected, FailureReason::InvalidCommand));
}

/// A library with a super-OAC of two look-arounds, to test yield without doors.
fn library_with_double_look() -> Library {
    let dir = default_library_dir();
    let mut files: Vec<(String, String)> = Vec::new();
    for sub in ["oacs", "scenarios"] {
        for entry in std::fs::read_dir(dir.join(sub)).unwrap() {
            let path = entry.unwrap().path();
            files.push((
                format!("{sub}/{}", path.file_name().unwrap().to_str().unwrap()),
                std::fs::read_to_string(&path).unwrap(),
            ));
        }
    }
    files.push((
        "oacs/double-look.json".into(),
        r#"{ "name": "double-look", "params": [], "action": "SuperOAC", "sequence": ["look-around()", "look-around()"] }"#
            .into(),
    ));
    let borrowed: Vec<(&str, &str)> = files.iter().map(|(p, t)| (p.as_str(), t.as_str())).collect();
    Library::from_texts(&dir, &borrowed).into_clean().unwrap()
}

#[test]
fn yield_runs_sub_oacs_in_front_and_resumes_the_parent() {
    let mut rig = Rig::with_library("make-drink", &[], library_with_double_look());
    let parent = rig.oac("double-look", &[]);
    let after = rig.oac("look-around", &[]);
    rig.step(&[
        CeaCommand::with_action(1, CeaCommandKind::StartAction, parent),
        CeaCommand::with_action(2, CeaCommandKind::StartAction, after),
    ]);
    let end = rig.finished(&parent, 1500);
    assert_eq!(end.outcome, ActionOutcome::Succeeded, "{end:?}");
    // The two sub-OACs ran between the parent's start and finish, before the queued OAC.
    let after_started = rig.run_until(5, "queued OAC started", |e| {
        e.kind == CeaEventKind::ActionStarted && e.action.instance_id == after.instance_id
    });
    assert!(after_started.sequence > end.sequence, "the queued OAC waits for the parent to finish");
    assert_eq!(rig.started_order(), ["double-look", "look-around", "look-around", "look-around"]);
    let subs: Vec<&CeaEvent> = rig
        .events
        .iter()
        .filter(|e| e.kind == CeaEventKind::ActionFinished && e.action.instance_id != parent.instance_id)
        .collect();
    assert_eq!(subs.len(), 2, "both sub-OACs finished before the parent");
    assert!(subs.iter().all(|e| e.sequence < end.sequence && e.outcome == ActionOutcome::Succeeded));
    // No idle tick inside the super-OAC (regression: the parent resumed a tick late):
    // the second sub-OAC starts on the tick the first ended, the parent ends with the last.
    let second_started = rig
        .events
        .iter()
        .filter(|e| e.kind == CeaEventKind::ActionStarted && e.action.name.as_str() == "look-around")
        .nth(1)
        .unwrap();
    assert_eq!(second_started.tick, subs[0].tick);
    assert_eq!(end.tick, subs[1].tick);
    assert_eq!(rig.finished(&after, 600).outcome, ActionOutcome::Succeeded);
}

#[test]
fn pause_holds_the_robot_and_unpause_continues() {
    let mut rig = Rig::new("make-drink", &[]);
    let go = rig.oac("move", &["Sideboard", "Stove"]);
    rig.command(CeaCommandKind::StartAction, go);
    rig.run_until(30, "move started", |e| {
        e.kind == CeaEventKind::ActionStarted && e.action.instance_id == go.instance_id
    });
    for _ in 0..20 {
        rig.step(&[]);
    }
    rig.command(CeaCommandKind::Pause, OacInstance::NONE);
    assert!(rig.cea.is_paused());
    assert!(rig.events.iter().any(|e| e.kind == CeaEventKind::Paused));
    for _ in 0..30 {
        rig.step(&[]);
    }
    let mut frame = SensorFrame::EMPTY;
    rig.world.sense(&mut frame);
    assert!(!frame.base.moving, "the base must stand still while paused");
    assert_eq!(rig.cea.running().map(|o| o.instance_id), Some(go.instance_id), "still the current action");
    rig.command(CeaCommandKind::Unpause, OacInstance::NONE);
    assert!(rig.events.iter().any(|e| e.kind == CeaEventKind::Unpaused));
    let end = rig.finished(&go, 900);
    assert_eq!(end.outcome, ActionOutcome::Succeeded, "{end:?}");
}

#[test]
fn reset_aborts_clears_queue_and_stm_and_broadcasts_resetted() {
    let mut rig = Rig::new("make-drink", &[]);
    let go = rig.oac("move", &["Sideboard", "Stove"]);
    let look = rig.oac("look-around", &[]);
    rig.step(&[
        CeaCommand::with_action(1, CeaCommandKind::StartAction, go),
        CeaCommand::with_action(2, CeaCommandKind::StartAction, look),
    ]);
    rig.run_until(30, "move started", |e| {
        e.kind == CeaEventKind::ActionStarted && e.action.instance_id == go.instance_id
    });
    rig.cea.stm_mut().set("cup9", "isObject", spoac_ipc_schema::Value::Bool(true), 0).unwrap();
    rig.command(CeaCommandKind::Reset, OacInstance::NONE);
    assert_eq!(rig.kinds_of(go.instance_id).last(), Some(&CeaEventKind::ActionStopped));
    assert!(rig.events.iter().any(|e| e.kind == CeaEventKind::Resetted));
    assert!(rig.cea.queue().is_empty() && rig.cea.running().is_none());
    assert!(!rig.cea.stm().contains("cup9"), "STM cleared");
    assert!(rig.cea.stm().contains(ids::SELF) && rig.cea.stm().contains("rightHand"), "start-up objects are back");
}

#[test]
fn a_full_queue_is_reported_as_an_event_and_keeps_what_it_has() {
    let mut rig = Rig::new("make-drink", &[]);
    let commands: Vec<CeaCommand> = (0..OAC_QUEUE_CAPACITY + 2)
        .map(|i| CeaCommand::with_action(i as u64, CeaCommandKind::StartAction, rig.oac("look-around", &[])))
        .collect();
    rig.step(&commands);
    let full: Vec<u64> =
        rig.events.iter().filter(|e| e.kind == CeaEventKind::QueueFull).map(|e| e.action.instance_id).collect();
    // Commands are applied before anything starts: 32 fit, the last two are refused.
    let refused: Vec<u64> = commands[OAC_QUEUE_CAPACITY..].iter().map(|c| c.action.instance_id).collect();
    assert_eq!(full, refused);
    assert_eq!(rig.cea.counters().queue_overflows, 2);
    // Then the front one starts; the 31 others are still queued, in order.
    assert_eq!(rig.cea.running().map(|o| o.instance_id), Some(commands[0].action.instance_id));
    let queued: Vec<u64> = rig.cea.queue().iter().map(|o| o.instance_id).collect();
    let expected: Vec<u64> = commands[1..OAC_QUEUE_CAPACITY].iter().map(|c| c.action.instance_id).collect();
    assert_eq!(queued, expected);
}

#[test]
fn an_ltm_that_does_not_answer_fails_the_oac_with_a_reason_and_the_loop_goes_on() {
    let mut rig = Rig::new("make-drink", &[]);
    rig.cea.config_source().silent = true;
    let look = rig.oac("look-around", &[]);
    rig.command(CeaCommandKind::StartAction, look);
    let end = rig.finished(&look, LTM_TIMEOUT_TICKS as u32 + 5);
    assert_eq!((end.outcome, end.reason), (ActionOutcome::Failed, FailureReason::LtmTimeout));
    rig.cea.config_source().silent = false;
    let again = rig.oac("look-around", &[]);
    rig.command(CeaCommandKind::StartAction, again);
    assert_eq!(rig.finished(&again, 600).outcome, ActionOutcome::Succeeded);
}

#[test]
fn while_the_ltm_is_gone_a_new_oac_waits_for_it_and_starts_when_it_is_back() {
    let mut rig = Rig::new("make-drink", &[]);
    rig.cea.config_source().gone = true;
    let look = rig.oac("look-around", &[]);
    rig.command(CeaCommandKind::StartAction, look);
    for _ in 0..(3 * LTM_TIMEOUT_TICKS) {
        rig.step(&[]);
    }
    assert!(
        !rig.events.iter().any(|e| e.action.instance_id == look.instance_id && e.kind == CeaEventKind::ActionFinished),
        "the OAC must wait for the LTM, not fail: {:#?}",
        rig.events
    );
    assert_eq!(rig.cea.running().map(|o| o.instance_id), Some(look.instance_id));
    assert!(rig.cea.counters().ltm_waits >= 2, "deadline extended: {:?}", rig.cea.counters());
    rig.cea.config_source().gone = false;
    let end = rig.finished(&look, LTM_TIMEOUT_TICKS as u32 + 600);
    assert_eq!(end.outcome, ActionOutcome::Succeeded);
}

#[test]
fn unknown_oacs_fail_with_unknown_oac() {
    let mut rig = Rig::new("make-drink", &[]);
    let dance = rig.oac("dance", &[]);
    rig.command(CeaCommandKind::StartAction, dance);
    let end = rig.finished(&dance, 5);
    assert_eq!((end.outcome, end.reason), (ActionOutcome::Failed, FailureReason::UnknownOac));
}

#[test]
fn lost_sensors_fail_the_running_action_and_hold_the_robot() {
    let mut rig = Rig::new("make-drink", &[]);
    let go = rig.oac("move", &["Sideboard", "Fridge"]);
    rig.command(CeaCommandKind::StartAction, go);
    rig.run_until(30, "move started", |e| {
        e.kind == CeaEventKind::ActionStarted && e.action.instance_id == go.instance_id
    });
    rig.sensors_on = false;
    let end = rig.finished(&go, 40);
    assert_eq!((end.outcome, end.reason), (ActionOutcome::Failed, FailureReason::SensorsLost));
    assert_eq!(*rig.cea.motor().hands.first().unwrap(), spoac_ipc_schema::MotorCommand::HOLD.hands[0]);
    assert_eq!(rig.cea.motor().base.mode, BaseMode::Hold);
}

#[test]
fn search_controller_explores_when_nothing_is_known_and_looks_around_on_arrival() {
    let mut rig = Rig::new("make-drink", &["SearchObjectsController"]);
    // Idle with nothing known: look here first, then go to the next workspace…
    let moved =
        rig.run_until(1500, "exploring move", |e| e.kind == CeaEventKind::ActionStarted && e.action.name == "move");
    assert_eq!(rig.started_order()[..2], ["look-around", "move"]);
    assert_eq!(moved.action.params()[0], "Sideboard");
    // …and look around on arrival.
    let arrived = rig.finished(&moved.action, 900);
    assert_eq!(arrived.outcome, ActionOutcome::Succeeded);
    let look = rig.run_until(3, "look-around on arrival", |e| {
        e.kind == CeaEventKind::ActionStarted && e.action.name == "look-around" && e.sequence > arrived.sequence
    });
    rig.finished(&look.action, 600);
    assert_eq!(rig.cea.stm().bool("cup1", "isObject"), Some(true), "exploration finds cup1 on the stove");
    // Once something graspable is known, the controller stops exploring.
    for _ in 0..300 {
        rig.step(&[]);
    }
    assert!(rig.cea.queue().is_empty() && rig.cea.running().is_none(), "{:?}", rig.cea.queue());
}

/// A move stopped half-way leaves the robot at no workspace, where no OAC's
/// precondition holds: the search drives the idle robot to the nearest
/// workspace after a moment, and not before. Without the controller (the
/// control) the robot stays where it stopped.
#[test]
fn a_robot_left_between_workspaces_is_driven_to_the_nearest_one() {
    for with_search in [true, false] {
        let controllers: &[&str] = if with_search { &["SearchObjectsController"] } else { &[] };
        let mut rig = Rig::new("make-drink", controllers);
        // Something is known, so the search has nothing to explore.
        rig.cea.stm_mut().set("cup1", "isObject", spoac_ipc_schema::Value::Bool(true), 0).unwrap();
        let sideboard = spoac_ipc_schema::Name::new("Sideboard").unwrap();
        rig.cea.stm_mut().set("cup1", "objLocation", spoac_ipc_schema::Value::Ref(sideboard), 0).unwrap();
        for _ in 0..5 {
            rig.step(&[]);
        }
        let go = rig.oac("move", &["Sideboard", "Fridge"]);
        rig.command(CeaCommandKind::StartAction, go);
        // Far enough to have left the sideboard, not to have reached the fridge.
        for _ in 0..100 {
            rig.step(&[]);
        }
        rig.command(CeaCommandKind::StopAction, go);
        rig.finished(&go, 5);
        let stopped_at = rig.events.len();
        assert_eq!(
            rig.cea.stm().reference("self", "robotLocation"),
            None,
            "the base stopped between workspaces: {:?} {:?}",
            rig.cea.stm().vec3("self", "base.pose"),
            rig.events.iter().map(|e| format!("{:?} {} {:?}", e.kind, e.action, e.reason)).collect::<Vec<_>>()
        );
        // Patience first: the planner may be sending its next step.
        for _ in 0..spoac_executive::controllers::NOWHERE_PATIENCE_TICKS - 2 {
            rig.step(&[]);
        }
        assert!(rig.events[stopped_at..].iter().all(|e| e.kind != CeaEventKind::ActionQueued), "not at once");
        for _ in 0..600 {
            rig.step(&[]);
        }
        let moves: Vec<String> = rig.events[stopped_at..]
            .iter()
            .filter(|e| e.kind == CeaEventKind::ActionFinished && e.action.name == "move")
            .map(|e| format!("{} {:?}", e.action, e.outcome))
            .collect();
        let at = rig.cea.stm().reference("self", "robotLocation").map(|n| n.as_str().to_owned());
        if with_search {
            let at = at.expect("driven to a workspace");
            assert_eq!(moves.len(), 1, "{moves:?}");
            assert!(moves[0].starts_with(&format!("move({at}, {at})")), "the nearest, {at}: {moves:?}");
            assert!(moves[0].ends_with("Succeeded"), "{moves:?}");
        } else {
            assert!(moves.is_empty() && at.is_none(), "without the search nothing moves: {moves:?} {at:?}");
        }
    }
}

#[test]
fn drop_recovery_instinct_notices_a_dropped_object_and_injects_a_search() {
    let mut rig = Rig::new("holding-cup", &["DropRecoveryController"]);
    // The robot holds cup1 in its right hand; an operator told it so (assumption keys).
    for _ in 0..5 {
        rig.step(&[]);
    }
    let hand = spoac_ipc_schema::Name::new("rightHand").unwrap();
    rig.cea.stm_mut().set("cup1", "inHand", spoac_ipc_schema::Value::Ref(hand), rig.now_ns).unwrap();
    rig.cea.stm_mut().set("rightHand", "handEmpty", spoac_ipc_schema::Value::Bool(false), rig.now_ns).unwrap();
    for _ in 0..5 {
        rig.step(&[]);
    }
    assert!(rig.events.iter().all(|e| e.action.name != "look-around"), "nothing happens while it is held");
    // The cup slips out of the hand.
    rig.world.inject(spoac_sim::Fault::Slip { hand: Some(spoac_ipc_schema::RIGHT_HAND) }).unwrap();
    let queued = rig.run_until(30, "an injected look-around", |e| {
        e.kind == CeaEventKind::ActionQueued && e.action.name == "look-around"
    });
    assert!(queued.action.instance_id >= spoac_executive::EXECUTIVE_INSTANCE_BASE, "the executive's own OAC");
    assert!(rig.cea.stm().value("cup1", "inHand").is_none(), "cup1 is no longer believed in the hand");
    assert_eq!(rig.cea.stm().bool("rightHand", "handEmpty"), Some(true));
    let recoveries = rig.cea.controllers().find_map(|c| match c {
        Controller::DropRecovery(d) => Some(d.recoveries),
        _ => None,
    });
    assert_eq!(recoveries, Some(1));
}

/// A cup that falls out of the hand on the way between workspaces lands on the
/// floor, where the head camera cannot see it from a workspace: the instinct
/// takes it to be on the floor (and the planner can have the operator hand it
/// back). One that falls with the hand above a counter is left to the sweep.
#[test]
fn a_cup_dropped_on_the_way_is_believed_on_the_floor_and_one_dropped_over_a_counter_is_not() {
    for (drive, expect_floor) in [(true, true), (false, false)] {
        let mut rig = Rig::new("holding-cup", &["DropRecoveryController"]);
        for _ in 0..5 {
            rig.step(&[]);
        }
        let hand = spoac_ipc_schema::Name::new("rightHand").unwrap();
        rig.cea.stm_mut().set("cup1", "inHand", spoac_ipc_schema::Value::Ref(hand), rig.now_ns).unwrap();
        rig.cea.stm_mut().set("rightHand", "handEmpty", spoac_ipc_schema::Value::Bool(false), rig.now_ns).unwrap();
        if drive {
            let go = rig.oac("move", &["Sideboard", "Stove"]);
            rig.command(CeaCommandKind::StartAction, go);
            for _ in 0..40 {
                rig.step(&[]);
            }
            assert_eq!(rig.cea.stm().reference("self", "robotLocation"), None, "on the way");
        } else {
            // At the sideboard, the hand held out above the counter top.
            let over = [0.0, 1.9, 1.1];
            assert!(spoac_perception::Surface::Sideboard.contains_xy(over[0], over[1], 0.0));
            let hand_at = rig.world.hand_position(spoac_ipc_schema::RIGHT_HAND);
            let mut command = *rig.cea.motor();
            command.hands[spoac_ipc_schema::RIGHT_HAND].mode = spoac_ipc_schema::ArmMode::Reach;
            command.hands[spoac_ipc_schema::RIGHT_HAND].target = over;
            for _ in 0..90 {
                rig.world.step(&command);
            }
            rig.step(&[]);
            assert_ne!(rig.world.hand_position(spoac_ipc_schema::RIGHT_HAND), hand_at);
        }
        rig.world.inject(spoac_sim::Fault::Slip { hand: Some(spoac_ipc_schema::RIGHT_HAND) }).unwrap();
        rig.run_until(30, "an injected look-around", |e| {
            e.kind == CeaEventKind::ActionQueued && e.action.name == "look-around"
        });
        assert!(rig.cea.stm().value("cup1", "inHand").is_none());
        let on_floor = rig.cea.stm().bool("cup1", "onFloor") == Some(true);
        assert_eq!(
            on_floor,
            expect_floor,
            "driving: {drive}, hand at {:?}",
            rig.cea.stm().value("rightHand", "hand.position")
        );
    }
}

#[test]
fn a_lost_object_is_searched_for_over_the_workspaces_until_it_is_seen() {
    let mut rig = Rig::new("make-drink", &["SearchObjectsController"]);
    rig.step(&[]);
    // Known but lost: no location, in no hand (no sweep has looked here yet).
    rig.cea.stm_mut().set("cup1", "isObject", spoac_ipc_schema::Value::Bool(true), rig.now_ns).unwrap();
    assert_eq!(rig.located("cup1", 3000), "Stove");
    assert_eq!(rig.started_order()[..2], ["look-around", "move"], "this workspace first");
    let moves: Vec<String> = rig
        .events
        .iter()
        .filter(|e| e.kind == CeaEventKind::ActionStarted && e.action.name.as_str() == "move")
        .map(|e| e.action.to_string())
        .collect();
    assert!(!moves.is_empty(), "the robot went looking");
    // Found: the search ends (no further exploration once the queue runs empty).
    let started = rig.events.len();
    for _ in 0..600 {
        rig.step(&[]);
    }
    let later_moves = rig.events[started..]
        .iter()
        .filter(|e| e.kind == CeaEventKind::ActionStarted && e.action.name.as_str() == "move")
        .count();
    assert_eq!(later_moves, 0, "no search once the cup is known: {:#?}", &rig.events[started..]);
}

#[test]
fn a_search_that_starts_right_after_a_sweep_of_this_workspace_moves_on_at_once() {
    use spoac_ipc_schema::{Name, Value};
    let mut rig = Rig::new("make-drink", &["SearchObjectsController"]);
    rig.cea.stm_mut().set("applejuice", "isObject", Value::Bool(true), rig.now_ns).unwrap();
    let fridge = Value::Ref(Name::new("Fridge").unwrap());
    rig.cea.stm_mut().set("applejuice", "objLocation", fridge, rig.now_ns).unwrap();
    let look = rig.oac("look-around", &[]);
    rig.command(CeaCommandKind::StartAction, look);
    let swept = rig.finished(&look, 900);
    assert_eq!(swept.outcome, ActionOutcome::Succeeded);
    // The sweep found cup1 missing here (it lost its location).
    rig.cea.stm_mut().set("cup1", "isObject", Value::Bool(true), rig.now_ns).unwrap();
    let next = rig.run_until(30, "the search's first OAC", |e| {
        e.kind == CeaEventKind::ActionStarted && e.sequence > swept.sequence
    });
    assert_eq!(next.action.name.as_str(), "move", "no second sweep of the Sideboard: {:#?}", rig.events);
}

#[test]
fn an_object_an_unreachable_goal_names_but_stm_does_not_know_is_searched_for() {
    use spoac_ipc_schema::{Name, Value};
    let mut rig = Rig::new("make-drink", &["SearchObjectsController"]);
    // The juice is known where it is: nothing is lost, so the robot stays put…
    rig.cea.stm_mut().set("applejuice", "isObject", Value::Bool(true), rig.now_ns).unwrap();
    let fridge = Value::Ref(Name::new("Fridge").unwrap());
    rig.cea.stm_mut().set("applejuice", "objLocation", fridge, rig.now_ns).unwrap();
    for _ in 0..300 {
        rig.step(&[]);
    }
    assert!(rig.events.iter().all(|e| e.kind != CeaEventKind::ActionStarted), "{:#?}", rig.events);
    // …until the planner says its goal is unreachable; the goal names cup1, which
    // STM has never seen (it stands on the stove, out of sight).
    let goal = "K(objLocation(cup1, Sideboard)) & K(objLocation(applejuice, Sideboard))";
    rig.cea.set_wanted(spoac_executive::controllers::goal_constants(goal));
    assert_eq!(rig.located("cup1", 3000), "Stove");
    assert!(rig.started_order().iter().any(|name| name == "move"), "the robot went looking");
}

#[test]
fn an_assume_command_tells_stm_a_fact_and_one_stm_cannot_hold_is_rejected() {
    let mut rig = Rig::new("holding-cup", &[]);
    rig.step(&[]);
    let told = |text: &str| spoac_executive::assume::parse_assumption(text).unwrap().command(0).unwrap();
    rig.step(&[told("inHand(cup1, rightHand)"), told("!handEmpty(rightHand)"), told("isObject(cup1)")]);
    assert_eq!(rig.cea.stm().reference("cup1", "inHand").unwrap().as_str(), "rightHand");
    assert_eq!(rig.cea.stm().bool("rightHand", "handEmpty"), Some(false));
    assert_eq!(rig.cea.stm().bool("cup1", "isObject"), Some(true));
    assert!(rig.events.iter().all(|e| e.kind != CeaEventKind::CommandRejected), "{:#?}", rig.events);
    // A negated fact about two objects has no STM encoding: refused, nothing changes.
    let bad = CeaCommand::assume(0, "inHand", &["cup1", "leftHand"], false).unwrap();
    rig.step(&[bad]);
    let rejected = rig.events.iter().find(|e| e.kind == CeaEventKind::CommandRejected).expect("rejected");
    assert_eq!(rejected.reason, FailureReason::InvalidCommand);
    assert_eq!(rig.cea.stm().reference("cup1", "inHand").unwrap().as_str(), "rightHand");
}

/// Regression: the look-around a controller injects on an arrival
/// started a tick late (the injection came after the tick's start phase).
#[test]
fn a_look_around_injected_on_arrival_starts_on_the_arrival_tick() {
    let mut rig = Rig::new("make-drink", &["SearchObjectsController"]);
    let go = rig.oac("move", &["Sideboard", "Stove"]);
    rig.command(CeaCommandKind::StartAction, go);
    let arrived = rig.finished(&go, 900);
    assert_eq!(arrived.outcome, ActionOutcome::Succeeded);
    let look = rig.run_until(5, "the injected look-around", |e| {
        e.kind == CeaEventKind::ActionStarted && e.action.name.as_str() == "look-around"
    });
    assert_eq!(look.tick, arrived.tick, "with the configuration at hand, no idle tick");
}
