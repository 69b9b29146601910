//! From configuration requests and executive events to episodes.

use spoac_episodes::{EpisodeBuilder, MAX_OPEN, Outcome};
use spoac_ipc_schema::{
    ActionConfigRequest, ActionConfigResponse, ActionOutcome, CeaEvent, CeaEventKind, ConfigStatus, FailureReason,
    Name, OacInstance, PlannerEvent, PlannerEventKind, Text, Value, keys,
};

fn event(
    tick: u64,
    kind: CeaEventKind,
    action: OacInstance,
    outcome: ActionOutcome,
    reason: FailureReason,
) -> CeaEvent {
    // As the executive numbers them: one after the other (a drop would be a
    // restarted executive).
    static SEQUENCE: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);
    CeaEvent {
        sequence: SEQUENCE.fetch_add(1, std::sync::atomic::Ordering::Relaxed),
        tick,
        timestamp_ns: tick * 33_333_333,
        kind,
        outcome,
        reason,
        queue_len: 0,
        action,
        detail: Name::EMPTY,
    }
}

fn goal(text: &str) -> PlannerEvent {
    PlannerEvent {
        sequence: 1,
        timestamp_ns: 0,
        kind: PlannerEventKind::GoalSet,
        step_index: 0,
        plan_length: 0,
        replans: 0,
        search_ns: 0,
        action: OacInstance::NONE,
        text: Text::new(text).unwrap(),
    }
}

fn configure(builder: &mut EpisodeBuilder, oac: OacInstance, rule: Option<i16>, cup_in_hand: Option<&str>) {
    let mut request = ActionConfigRequest::new_boxed(1, oac);
    let cup = request.push_object(Name::new("cup").unwrap()).unwrap();
    cup.set(Name::new(keys::IVT_NAME).unwrap(), Value::Symbol(Name::new("cup").unwrap()), 0, 0).unwrap();
    cup.set(Name::new(keys::IVT_SIZE).unwrap(), Value::Vec3([0.08, 0.08, 0.12]), 0, 0).unwrap();
    cup.set(Name::new(keys::OBJ_LOCATION).unwrap(), Value::Ref(Name::new("Sideboard").unwrap()), 0, 0).unwrap();
    if let Some(hand) = cup_in_hand {
        cup.set(Name::new(keys::IN_HAND).unwrap(), Value::Ref(Name::new(hand).unwrap()), 0, 0).unwrap();
    }
    request.push_object(Name::new("Sideboard").unwrap()).unwrap();
    let status = if rule.is_some() { ConfigStatus::Matched } else { ConfigStatus::Default };
    let mut response = ActionConfigResponse::empty(1, status);
    response.matched_rule = rule.unwrap_or(-1);
    response.action = Name::new("Grasp").unwrap();
    builder.on_config(&request, &response);
}

#[test]
fn a_configured_oac_that_fails_becomes_an_episode_with_what_was_known() {
    let mut builder = EpisodeBuilder::new("kitchen@1");
    builder.on_planner_event(&goal("K(objLocation(cup, Sideboard))"));
    let grasp = OacInstance::new(41, "grasp", &["cup", "Sideboard", "leftHand"]).unwrap();
    configure(&mut builder, grasp, Some(1), None);
    assert!(
        builder
            .on_event(&event(10, CeaEventKind::ActionQueued, grasp, ActionOutcome::None, FailureReason::None))
            .is_none()
    );
    assert!(
        builder
            .on_event(&event(11, CeaEventKind::ActionStarted, grasp, ActionOutcome::None, FailureReason::None))
            .is_none()
    );
    let episode = builder
        .on_event(&event(70, CeaEventKind::ActionFinished, grasp, ActionOutcome::Failed, FailureReason::ObjectSlipped))
        .expect("an end makes an episode");
    assert_eq!(episode.call(), "grasp(cup, Sideboard, leftHand)");
    assert_eq!((episode.task, episode.goal.as_deref()), (Some(1), Some("K(objLocation(cup, Sideboard))")));
    assert_eq!((episode.start_tick, episode.end_tick, episode.duration_ticks()), (Some(11), 70, 59));
    assert_eq!((episode.outcome, episode.reason.as_deref()), (Outcome::Failed, Some("object-slipped")));
    assert_eq!((episode.action.as_deref(), episode.rule), (Some("Grasp"), Some(1)));
    assert_eq!(episode.hand.as_deref(), Some("leftHand"));
    assert_eq!(episode.object.as_deref(), Some("cup"));
    assert_eq!(episode.object_class.as_deref(), Some("cup"));
    assert_eq!(episode.object_size, Some([0.08, 0.08, 0.12]));
    assert_eq!(episode.object_location.as_deref(), Some("Sideboard"));
    assert_eq!(episode.previous_oac, None);
    assert_eq!(builder.open_count(), 0);
}

#[test]
fn the_hand_of_an_oac_without_a_hand_parameter_is_the_one_holding_its_object() {
    let mut builder = EpisodeBuilder::new("kitchen@1");
    let put = OacInstance::new(5, "put-down", &["cup", "Sideboard"]).unwrap();
    configure(&mut builder, put, None, Some("rightHand"));
    builder.on_event(&event(1, CeaEventKind::ActionStarted, put, ActionOutcome::None, FailureReason::None));
    let episode = builder
        .on_event(&event(30, CeaEventKind::ActionFinished, put, ActionOutcome::Succeeded, FailureReason::None))
        .unwrap();
    assert_eq!((episode.hand.as_deref(), episode.rule, episode.outcome), (Some("rightHand"), None, Outcome::Finished));
    assert_eq!(episode.reason, None);
}

#[test]
fn episodes_chain_to_their_predecessor_and_tasks_count_up() {
    let mut builder = EpisodeBuilder::new("r");
    builder.on_planner_event(&goal("first"));
    let a = OacInstance::new(1, "move", &["Stove", "Sideboard"]).unwrap();
    let b = OacInstance::new(2, "grasp", &["cup", "Sideboard", "rightHand"]).unwrap();
    builder.on_event(&event(1, CeaEventKind::ActionStarted, a, ActionOutcome::None, FailureReason::None));
    let first = builder
        .on_event(&event(5, CeaEventKind::ActionFinished, a, ActionOutcome::Succeeded, FailureReason::None))
        .unwrap();
    // Taken off the queue before it started: no predecessor of what follows.
    let unstarted = OacInstance::new(3, "put-down", &["cup", "Sideboard", "rightHand"]).unwrap();
    let skipped = builder
        .on_event(&event(6, CeaEventKind::ActionStopped, unstarted, ActionOutcome::Stopped, FailureReason::Aborted))
        .unwrap();
    assert_eq!(skipped.previous_oac.as_deref(), Some("move"));
    builder.on_planner_event(&goal("second"));
    let second = builder
        .on_event(&event(9, CeaEventKind::ActionStopped, b, ActionOutcome::Stopped, FailureReason::Aborted))
        .unwrap();
    assert_eq!((first.task, first.previous_oac), (Some(1), None));
    assert_eq!((second.task, second.goal.as_deref()), (Some(2), Some("second")));
    assert_eq!((second.previous_oac.as_deref(), second.previous_outcome), (Some("move"), Some(Outcome::Finished)));
    assert_eq!(
        (second.outcome, second.start_tick, second.reason.as_deref()),
        (Outcome::Stopped, None, Some("aborted"))
    );
    // Not configured: the event's instance alone; the hand is its parameter.
    assert_eq!((second.action, second.object_class, second.hand.as_deref()), (None, None, Some("rightHand")));
}

#[test]
fn a_reset_forgets_what_was_open_and_the_chain() {
    let mut builder = EpisodeBuilder::new("r");
    let a = OacInstance::new(1, "move", &["Stove", "Sideboard"]).unwrap();
    builder.on_event(&event(1, CeaEventKind::ActionFinished, a, ActionOutcome::Succeeded, FailureReason::None));
    let b = OacInstance::new(2, "grasp", &["cup", "Sideboard", "rightHand"]).unwrap();
    configure(&mut builder, b, None, None);
    builder.on_event(&event(2, CeaEventKind::Resetted, OacInstance::NONE, ActionOutcome::None, FailureReason::None));
    assert_eq!(builder.open_count(), 0);
    let after = builder
        .on_event(&event(3, CeaEventKind::ActionFinished, b, ActionOutcome::Succeeded, FailureReason::None))
        .unwrap();
    assert_eq!((after.previous_oac, after.object_class), (None, None));
}

#[test]
fn a_restarted_executive_reusing_ids_gets_fresh_episodes() {
    let mut builder = EpisodeBuilder::new("r");
    let old = OacInstance::new(1 << 62, "look-around", &[]).unwrap();
    builder.on_event(&event(5, CeaEventKind::ActionStarted, old, ActionOutcome::None, FailureReason::None));
    assert_eq!(builder.forget_open(), 1);
    let reused = OacInstance::new(1 << 62, "move", &["Stove", "Fridge"]).unwrap();
    let episode = builder
        .on_event(&event(9, CeaEventKind::ActionFinished, reused, ActionOutcome::Succeeded, FailureReason::None))
        .unwrap();
    assert_eq!((episode.oac.as_str(), episode.start_tick), ("move", None));
}

#[test]
fn events_without_an_instance_make_no_episode() {
    let mut builder = EpisodeBuilder::new("r");
    for kind in
        [CeaEventKind::ActionFinished, CeaEventKind::QueueEmpty, CeaEventKind::Paused, CeaEventKind::TaskCompleted]
    {
        assert!(
            builder.on_event(&event(1, kind, OacInstance::NONE, ActionOutcome::None, FailureReason::None)).is_none()
        );
    }
}

#[test]
fn open_instances_are_bounded_and_the_oldest_is_forgotten() {
    let mut builder = EpisodeBuilder::new("r");
    for id in 1..=(MAX_OPEN as u64 + 10) {
        let oac = OacInstance::new(id, "grasp", &["cup", "Sideboard", "rightHand"]).unwrap();
        configure(&mut builder, oac, Some(0), None);
    }
    assert_eq!(builder.open_count(), MAX_OPEN);
    assert_eq!(builder.forgotten(), 10);
    // The newest still carries its configuration; the oldest ends without one.
    let newest = OacInstance::new(MAX_OPEN as u64 + 10, "grasp", &["cup", "Sideboard", "rightHand"]).unwrap();
    let oldest = OacInstance::new(1, "grasp", &["cup", "Sideboard", "rightHand"]).unwrap();
    let end = |b: &mut EpisodeBuilder, oac| {
        b.on_event(&event(9, CeaEventKind::ActionFinished, oac, ActionOutcome::Succeeded, FailureReason::None)).unwrap()
    };
    assert_eq!(end(&mut builder, newest).rule, Some(0));
    assert_eq!(end(&mut builder, oldest).rule, None);
    // Many short lives do not grow the builder.
    for id in 10_000..20_000u64 {
        let oac = OacInstance::new(id, "move", &["Stove", "Sideboard"]).unwrap();
        builder.on_event(&event(id, CeaEventKind::ActionQueued, oac, ActionOutcome::None, FailureReason::None));
        builder.on_event(&event(id, CeaEventKind::ActionFinished, oac, ActionOutcome::Succeeded, FailureReason::None));
    }
    assert!(builder.open_count() <= MAX_OPEN);
}
