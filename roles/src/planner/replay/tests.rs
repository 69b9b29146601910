//! A live-style run of the make-drink planner on synthetic snapshots is the
//! "recording"; replays of its inputs must agree, and edited ones must not.

use spoac_ipc_schema::keys::ids;
use spoac_ipc_schema::{
    ActionOutcome, CeaCommand, CeaCommandKind, CeaEvent, CeaEventKind, FailureReason, Name, OacInstance, PlanCommand,
    PlanCommandKind, PlannerEventKind, StmSnapshot, Value,
};
use spoac_memory::{DecayTable, Library, Stm, default_library_dir};
use spoac_planner::SearchConfig;
use spoac_planner::monitor::Policy;

use super::*;
use crate::planner::PlannerCore;

const TICK_NS: u64 = 33_333_333;
const MS: u64 = 1_000_000;
/// Snapshots per wake-up of the live-style planner (it keeps the two newest).
const PER_WAKE: u64 = 3;
/// The cup is put on the sideboard by someone at this tick: the goal holds.
const CUP_MOVED_AT: u64 = 61;
const LAST_TICK: u64 = 72;
const GOAL: &str = "K(objLocation(cup1, Sideboard))";

fn name(s: &str) -> Name {
    Name::new(s).unwrap()
}

fn definitions() -> (spoac_ipc_schema::docs::ScenarioDefinition, Vec<spoac_ipc_schema::docs::ActionDefinition>) {
    let library = Library::load(default_library_dir()).unwrap().into_clean().unwrap();
    (library.scenario("make-drink").unwrap().clone(), library.scenario_actions("make-drink").unwrap())
}

/// The kitchen at `tick`: robot at the stove, hands empty, cup1 on the stove
/// (on the sideboard from [`CUP_MOVED_AT`]) unless `hide_cup`.
fn kitchen(tick: u64, hide_cup: bool) -> Box<StmSnapshot> {
    let mut stm = Stm::new(DecayTable::default());
    let now = tick * TICK_NS;
    for location in ["Sideboard", "Stove", "Fridge", "DeliverNode"] {
        stm.set(location, "isLocation", Value::Bool(true), now).unwrap();
    }
    for hand in ["rightHand", "leftHand"] {
        stm.set(hand, "isHand", Value::Bool(true), now).unwrap();
        stm.set(hand, "handEmpty", Value::Bool(true), now).unwrap();
    }
    stm.set(ids::SELF, "robotLocation", Value::Ref(name("Stove")), now).unwrap();
    if !hide_cup {
        let at = if tick >= CUP_MOVED_AT { "Sideboard" } else { "Stove" };
        stm.set("cup1", "isObject", Value::Bool(true), now).unwrap();
        stm.set("cup1", "objLocation", Value::Ref(name(at)), now).unwrap();
        stm.set("cup1", "onSurface", Value::Bool(true), now).unwrap();
    }
    let mut slot = Box::<StmSnapshot>::new_uninit();
    stm.write_snapshot(&mut slot, tick, tick, now);
    // SAFETY: write_snapshot initialises the snapshot.
    unsafe { slot.assume_init() }
}

fn ended(tick: u64, action: OacInstance, outcome: ActionOutcome, reason: FailureReason) -> CeaEvent {
    let kind =
        if outcome == ActionOutcome::Stopped { CeaEventKind::ActionStopped } else { CeaEventKind::ActionFinished };
    CeaEvent {
        sequence: tick,
        tick,
        timestamp_ns: tick * TICK_NS,
        kind,
        outcome,
        reason,
        queue_len: 0,
        action,
        detail: Name::EMPTY,
    }
}

/// What a recorder saw of one run.
struct Run {
    inputs: Vec<Timed<Input>>,
    recorded: Vec<Timed<Decision>>,
}

/// A run as the planner process does it: a [`PlannerCore`] numbered from its
/// start time, woken every [`PER_WAKE`] snapshots, reading plan commands, then the
/// two snapshots its subscriber keeps merged by tick with the executive's events.
/// Each OAC it starts ends three ticks later (the second one fails: the grasp did
/// not find its target). The recorder is slow: it reads the events of a wake-up
/// before its snapshots, so their receive times come before snapshots of earlier ticks.
fn live_run() -> Run {
    let (scenario, actions) = definitions();
    let mut core = PlannerCore::new(scenario, actions, Policy::PrecondsTrue, SearchConfig::default()).unwrap();
    let mut inputs = Vec::new();
    let mut recorded = Vec::new();
    let mut ends: Vec<CeaEvent> = Vec::new();
    let mut started = 0;
    let goal = PlanCommand::with_text(1, PlanCommandKind::SetGoal, GOAL).unwrap();
    let start = PlanCommand::simple(2, PlanCommandKind::StartPlan);
    for wake in 0..LAST_TICK / PER_WAKE {
        let ticks = wake * PER_WAKE + 1..=wake * PER_WAKE + PER_WAKE;
        let wake_ns = *ticks.end() * TICK_NS + MS;
        if wake == 1 {
            inputs.push(Timed { at_ns: TICK_NS * 3 + MS / 2, value: Input::Plan(goal) });
            inputs.push(Timed { at_ns: TICK_NS * 3 + MS * 3 / 4, value: Input::Plan(start) });
            core.plan_command(&goal).unwrap();
            core.plan_command(&start).unwrap();
        }
        let due: Vec<CeaEvent> = ends.iter().filter(|e| ticks.contains(&e.tick)).copied().collect();
        ends.retain(|e| !ticks.contains(&e.tick));
        for event in &due {
            inputs.push(Timed { at_ns: *ticks.start() * TICK_NS - MS, value: Input::Cea(*event) });
        }
        for tick in ticks.clone() {
            inputs.push(Timed { at_ns: tick * TICK_NS, value: Input::Snapshot(kitchen(tick, false)) });
        }
        let mut next = 0;
        for tick in ticks.end() - 1..=*ticks.end() {
            while let Some(event) = due.get(next).filter(|e| e.tick <= tick) {
                core.cea_event(event);
                next += 1;
            }
            core.snapshot(&kitchen(tick, false));
        }
        for event in &due[next..] {
            core.cea_event(event);
        }
        for command in core.commands.drain(..) {
            if command.kind == CeaCommandKind::StartAction {
                started += 1;
                let (outcome, reason) = if started == 2 {
                    (ActionOutcome::Failed, FailureReason::TargetNotSeen)
                } else {
                    (ActionOutcome::Succeeded, FailureReason::None)
                };
                ends.push(ended(ticks.end() + 3, command.action, outcome, reason));
            }
            recorded.push(Timed { at_ns: wake_ns, value: Decision::Command(command) });
        }
        for event in core.events.drain(..) {
            recorded.push(Timed { at_ns: wake_ns + MS / 10, value: Decision::Event(event) });
        }
    }
    inputs.sort_by_key(|i| i.at_ns);
    Run { inputs, recorded }
}

/// The replay of a recording, its inputs put into executive order first.
fn replay(inputs: &[Timed<Input>], recorded: &[Timed<Decision>]) -> Replay {
    let mut inputs = inputs.to_vec();
    executive_order(&mut inputs);
    replay_as_received(&inputs, recorded)
}

fn replay_as_received(inputs: &[Timed<Input>], recorded: &[Timed<Decision>]) -> Replay {
    let (scenario, actions) = definitions();
    let mut replay = Replay::new(scenario, actions, Policy::PrecondsTrue, SearchConfig::default()).unwrap();
    if let Some(base) = instance_base_of(recorded) {
        replay = replay.with_instance_base(base);
    }
    for input in inputs {
        replay.feed(input.clone());
    }
    replay
}

fn kinds(decisions: &[Timed<Decision>]) -> Vec<String> {
    decisions.iter().map(|d| d.value.to_string()).collect()
}

#[test]
fn the_live_style_run_decides_something_worth_replaying() {
    let run = live_run();
    let events: Vec<PlannerEventKind> = run
        .recorded
        .iter()
        .filter_map(|d| match d.value {
            Decision::Event(e) => Some(e.kind),
            _ => None,
        })
        .collect();
    for kind in [PlannerEventKind::PlanFound, PlannerEventKind::StepSent, PlannerEventKind::Replanned] {
        assert!(events.contains(&kind), "{kind:?} in {:#?}", kinds(&run.recorded));
    }
    assert!(events.contains(&PlannerEventKind::GoalReached), "{:#?}", kinds(&run.recorded));
    let starts = run
        .recorded
        .iter()
        .filter(|d| matches!(d.value, Decision::Command(c) if c.kind == CeaCommandKind::StartAction));
    assert!(starts.count() >= 3, "{:#?}", kinds(&run.recorded));
}

#[test]
fn replaying_every_snapshot_agrees_with_a_planner_that_missed_some() {
    let run = live_run();
    let replay = replay(&run.inputs, &run.recorded);
    let comparison = replay.compare(&run.recorded);
    assert_eq!(comparison, Comparison::Agree { count: run.recorded.len() }, "{comparison}");
    assert!(replay.unsupported().is_empty() && replay.refused().is_empty());
    // The ids are the recorded ones too, since the replay numbered from the recorded base.
    let first = |d: &[Timed<Decision>]| {
        d.iter().find_map(|d| match d.value {
            Decision::Command(c) if c.kind == CeaCommandKind::StartAction => Some(c.action.instance_id),
            _ => None,
        })
    };
    assert_eq!(first(replay.decisions()), first(&run.recorded));
}

#[test]
fn inputs_in_a_slow_recorders_receive_order_differ_until_put_into_executive_order() {
    let run = live_run();
    // The end of the last grasp was received before the snapshots that show the
    // cup on the sideboard: fed so, the replay judges the end before the cup
    // appears, where the planner saw the cup while the grasp still ran and stopped it.
    let comparison = replay_as_received(&run.inputs, &run.recorded).compare(&run.recorded);
    let difference = comparison.difference().unwrap_or_else(|| panic!("{comparison}"));
    assert!(difference.to_string().contains("stop grasp(cup1"), "{comparison}");

    let mut ordered = run.inputs.clone();
    executive_order(&mut ordered);
    assert!(ordered.windows(2).all(|w| w[0].at_ns <= w[1].at_ns), "times never run backwards");
    let position = |inputs: &[Timed<Input>], tick: u64, is_event: bool| {
        inputs
            .iter()
            .position(|i| match &i.value {
                Input::Cea(e) => is_event && e.tick == tick,
                Input::Snapshot(s) => !is_event && s.tick == tick,
                Input::Plan(_) => false,
            })
            .unwrap()
    };
    let end = match run.inputs.iter().rev().find_map(|i| match &i.value {
        Input::Cea(e) => Some(e.tick),
        _ => None,
    }) {
        Some(tick) => tick,
        None => panic!("the run has executive events"),
    };
    assert!(position(&run.inputs, end, true) < position(&run.inputs, end - 1, false), "received early");
    assert_eq!(position(&ordered, end, true) + 1, position(&ordered, end, false), "just before its tick's snapshot");
}

#[test]
fn hiding_the_cup_in_the_snapshots_is_reported_with_what_the_planner_knew() {
    let run = live_run();
    let edited: Vec<Timed<Input>> = run
        .inputs
        .iter()
        .map(|input| match &input.value {
            Input::Snapshot(s) => Timed { at_ns: input.at_ns, value: Input::Snapshot(kitchen(s.tick, true)) },
            _ => input.clone(),
        })
        .collect();
    let comparison = replay(&edited, &run.recorded).compare(&run.recorded);
    let Comparison::Differ(difference) = &comparison else { panic!("hiding the cup changed nothing: {comparison}") };
    assert_eq!(difference.kind, DifferenceKind::Changed, "{comparison}");
    assert!(difference.fields.iter().any(|f| f.recorded.contains("cup1")), "{comparison}");
    assert!(!difference.knew.is_empty(), "{comparison}");
    assert!(difference.knew.iter().all(|fact| !fact.contains("cup1")), "{comparison}");
    let text = comparison.to_string();
    assert!(text.starts_with("first difference at "), "{text}");
    assert!(text.contains("fields: ") && text.contains("planner knew: ") && text.contains("cup1"), "{text}");
    assert_eq!(text.lines().count(), 3, "{text}");
}

#[test]
fn a_decision_missing_from_the_replay_or_extra_in_it_is_named_so() {
    let run = live_run();
    let replay = replay(&run.inputs, &run.recorded);
    // The recording has one step-sent event twice: the replay misses one.
    let step = run
        .recorded
        .iter()
        .position(|d| matches!(d.value, Decision::Event(e) if e.kind == PlannerEventKind::StepSent))
        .unwrap();
    let mut doubled = run.recorded.clone();
    doubled.insert(step + 1, run.recorded[step].clone());
    let comparison = replay.compare(&doubled);
    let difference = comparison.difference().unwrap_or_else(|| panic!("{comparison}"));
    assert_eq!((difference.kind.clone(), difference.index), (DifferenceKind::Missing, step + 1), "{comparison}");
    assert!(difference.replayed.is_none() && difference.recorded.is_some());
    assert!(comparison.to_string().contains("replayed nothing"), "{comparison}");

    // The recording lost a start command: the replay has one more.
    let start = run
        .recorded
        .iter()
        .position(|d| matches!(d.value, Decision::Command(c) if c.kind == CeaCommandKind::StartAction))
        .unwrap();
    let mut lost = run.recorded.clone();
    lost.remove(start);
    let comparison = replay.compare(&lost);
    let difference = comparison.difference().unwrap_or_else(|| panic!("{comparison}"));
    assert_eq!(difference.kind, DifferenceKind::Extra, "{comparison}");
    assert!(difference.recorded.is_none() && difference.replayed.is_some());

    // The recording stops early: the replay's last decision is extra.
    let cut = &run.recorded[..run.recorded.len() - 1];
    assert_eq!(replay.compare(cut).difference().map(|d| d.kind.clone()), Some(DifferenceKind::Extra));
}

#[test]
fn wall_clock_stamps_sequence_numbers_and_the_instance_base_are_not_decisions() {
    let run = live_run();
    let replay = replay(&run.inputs, &run.recorded);
    let shift = 1u64 << 30;
    let restamped: Vec<Timed<Decision>> = run
        .recorded
        .iter()
        .map(|d| {
            let value = match d.value {
                Decision::Command(mut c) => {
                    c.sequence += 1000;
                    if c.action.instance_id != 0 {
                        c.action.instance_id += shift;
                    }
                    Decision::Command(c)
                }
                Decision::Event(mut e) => {
                    e.sequence += 1000;
                    e.timestamp_ns += 12_345_678;
                    e.search_ns = e.search_ns * 3 + 7;
                    if e.action.instance_id != 0 {
                        e.action.instance_id += shift;
                    }
                    Decision::Event(e)
                }
            };
            Timed { at_ns: d.at_ns + 5 * MS, value }
        })
        .collect();
    let comparison = replay.compare(&restamped);
    assert!(comparison.agrees(), "{comparison}");

    // Positive control: a changed replan cause is a difference, named by its field.
    let mut changed = restamped.clone();
    let replanned = changed
        .iter_mut()
        .find_map(|d| match &mut d.value {
            Decision::Event(e) if e.kind == PlannerEventKind::Replanned => Some(e),
            _ => None,
        })
        .unwrap();
    replanned.text.set_truncated("someone else's cause");
    let comparison = replay.compare(&changed);
    let fields: Vec<&str> =
        comparison.difference().map(|d| d.fields.iter().map(|f| f.field).collect()).unwrap_or_default();
    assert_eq!(fields, ["text"], "{comparison}");

    // And ids in another order are a difference too: the first two starts swapped.
    let mut swapped = restamped.clone();
    let starts: Vec<usize> = swapped
        .iter()
        .enumerate()
        .filter(|(_, d)| matches!(d.value, Decision::Command(c) if c.kind == CeaCommandKind::StartAction))
        .map(|(i, _)| i)
        .take(2)
        .collect();
    let ids: Vec<u64> = starts
        .iter()
        .map(|&i| match swapped[i].value {
            Decision::Command(c) => c.action.instance_id,
            _ => 0,
        })
        .collect();
    for (&i, id) in starts.iter().zip(ids.iter().rev()) {
        if let Decision::Command(c) = &mut swapped[i].value {
            c.action.instance_id = *id;
        }
    }
    let comparison = replay.compare(&swapped);
    assert!(comparison.difference().is_some_and(|d| d.fields.iter().any(|f| f.field == "instance")), "{comparison}");
}

#[test]
fn load_scenario_and_inputs_out_of_order_are_reported_as_unsupported() {
    let run = live_run();
    let mut inputs = run.inputs.clone();
    let at = inputs[inputs.len() / 2].at_ns;
    let load = PlanCommand::with_text(9, PlanCommandKind::LoadScenario, "serve-drink").unwrap();
    inputs.insert(inputs.len() / 2, Timed { at_ns: at, value: Input::Plan(load) });
    let comparison = replay_as_received(&inputs, &run.recorded).compare(&run.recorded);
    let difference = comparison.difference().unwrap_or_else(|| panic!("{comparison}"));
    let expected = UnsupportedInput::LoadScenario { scenario: "serve-drink".into() };
    assert_eq!(difference.kind, DifferenceKind::Unsupported(expected), "{comparison}");
    assert_eq!(difference.at_ns, at);
    assert!(comparison.to_string().contains("loadScenario(serve-drink)"), "{comparison}");

    let mut shuffled = run.inputs.clone();
    shuffled.swap(4, 5);
    let replay = replay_as_received(&shuffled, &run.recorded);
    assert!(matches!(replay.unsupported().first().map(|u| &u.value), Some(UnsupportedInput::OutOfOrder { .. })));
    assert!(!replay.compare(&run.recorded).agrees());
}

#[test]
fn a_refused_plan_command_is_kept_with_its_reason_and_decides_nothing() {
    let (scenario, actions) = definitions();
    let mut replay = Replay::new(scenario, actions, Policy::PrecondsTrue, SearchConfig::default()).unwrap();
    let bad = PlanCommand::with_text(1, PlanCommandKind::SetGoal, "K(objLocation(cup1, Sideboard) &").unwrap();
    replay.feed(Timed { at_ns: 7, value: Input::Plan(bad) });
    let policy = PlanCommand::with_text(2, PlanCommandKind::SetPolicy, "sometimes").unwrap();
    replay.feed(Timed { at_ns: 8, value: Input::Plan(policy) });
    assert!(replay.decisions().is_empty());
    let reasons: Vec<&str> = replay.refused().iter().map(|r| r.value.as_str()).collect();
    assert_eq!(reasons.len(), 2);
    assert!(reasons[0].contains("setGoal") && reasons[1].contains("sometimes"), "{reasons:?}");
}

#[test]
fn only_the_planners_commands_count_as_its_decisions() {
    let base = crate::planner::PLANNER_INSTANCE_BASE;
    let oac = |id| OacInstance::new(id, "move", &["Stove", "Sideboard"]).unwrap();
    assert!(is_planner_decision(&CeaCommand::with_action(1, CeaCommandKind::StartAction, oac(base + 1))));
    assert!(is_planner_decision(&CeaCommand::with_action(1, CeaCommandKind::StopAction, oac(base + 1))));
    assert!(is_planner_decision(&CeaCommand::simple(1, CeaCommandKind::TaskComplete)));
    assert!(!is_planner_decision(&CeaCommand::with_action(1, CeaCommandKind::StartAction, oac(7))), "a CLI's OAC");
    assert!(!is_planner_decision(&CeaCommand::with_action(1, CeaCommandKind::StartAction, oac(1 << 62))));
    assert!(!is_planner_decision(&CeaCommand::simple(1, CeaCommandKind::Reset)));
    assert!(!is_planner_decision(&CeaCommand::assume(1, "inHand", &["cup1", "rightHand"], true).unwrap()));
    // A CLI command in the recording is left out of the comparison.
    let recorded = [Timed { at_ns: 1, value: Decision::Command(CeaCommand::simple(1, CeaCommandKind::Reset)) }];
    assert_eq!(compare(&recorded, &[]), Comparison::Agree { count: 0 });
    assert_eq!(instance_base_of(&[]), None);
}

#[test]
fn an_oac_end_read_after_a_later_snapshot_is_judged_on_it_at_once() {
    let (scenario, actions) = definitions();
    let mut core = PlannerCore::new(scenario, actions, Policy::PrecondsTrue, SearchConfig::default()).unwrap();
    core.set_goal(GOAL).unwrap();
    core.start_plan();
    core.snapshot(&kitchen(1, false));
    let first = core.commands.drain(..).find(|c| c.kind == CeaCommandKind::StartAction).unwrap().action;
    core.events.clear();
    // The snapshot of tick 10 is read before the event of the end at tick 9.
    core.snapshot(&kitchen(10, false));
    assert!(core.commands.is_empty());
    core.cea_event(&ended(9, first, ActionOutcome::Succeeded, FailureReason::None));
    let next = core.commands.drain(..).find(|c| c.kind == CeaCommandKind::StartAction);
    assert!(
        next.is_some_and(|c| c.action.instance_id != first.instance_id),
        "judged without waiting for another snapshot"
    );
}
