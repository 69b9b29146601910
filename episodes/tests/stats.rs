//! Statistics: intervals, durations, reasons, transitions, reliability.

use spoac_episodes::{Episode, Outcome, Reliability, StatsBuilder, TOP_REASONS, wilson_interval};

fn grasp(hand: &str, outcome: Outcome, ticks: u64, reason: Option<&str>, previous: Option<&str>) -> Episode {
    let mut e = Episode::new("r", 1, "grasp", &["cup", "Sideboard", hand], 100 + ticks, outcome);
    e.hand = Some(hand.into());
    e.object_class = Some("cup".into());
    e.start_tick = Some(100);
    e.reason = reason.map(str::to_owned);
    e.previous_oac = previous.map(str::to_owned);
    e
}

#[test]
fn wilson_matches_published_values() {
    // Wilson (1927) / Newcombe (1998) example values, 95 %: 81 of 263 → 0.2553–0.3662.
    let (lo, hi) = wilson_interval(81, 263);
    assert!((lo - 0.2553).abs() < 5e-4 && (hi - 0.3662).abs() < 5e-4, "{lo} {hi}");
    assert_eq!(wilson_interval(0, 0), (0.0, 1.0));
    let (lo, hi) = wilson_interval(10, 10);
    assert!(lo > 0.69 && lo < 0.73 && (hi - 1.0).abs() < 1e-9, "{lo} {hi}");
    let (lo, _) = wilson_interval(0, 10);
    assert!(lo.abs() < 1e-9);
}

#[test]
fn groups_count_attempts_durations_and_reasons() {
    let mut b = StatsBuilder::default();
    for i in 0..10u64 {
        b.add(&grasp("rightHand", Outcome::Finished, 50 + i, None, None));
    }
    for (i, reason) in
        ["object-slipped", "object-slipped", "object-slipped", "grasp-missed", "timeout", "target-not-seen"]
            .iter()
            .enumerate()
    {
        b.add(&grasp("leftHand", Outcome::Failed, 10 * (i as u64 + 1), Some(reason), None));
    }
    b.add(&grasp("leftHand", Outcome::Finished, 40, None, None));
    b.add(&grasp("leftHand", Outcome::Stopped, 5, Some("aborted"), None));
    let stats = b.finish();
    assert_eq!(stats.episodes, 18);
    let left = stats.groups.iter().find(|g| g.key.hand.as_deref() == Some("leftHand")).unwrap();
    let right = stats.groups.iter().find(|g| g.key.hand.as_deref() == Some("rightHand")).unwrap();
    assert_eq!((left.episodes, left.attempts, left.successes, left.stopped), (8, 7, 1, 1));
    assert_eq!((right.attempts, right.successes), (10, 10));
    assert!((left.success_rate - 1.0 / 7.0).abs() < 1e-12);
    assert!(left.success_interval.1 < right.success_interval.0, "{left:?} {right:?}");
    // 10, 20, …, 60 and 40: mean 250/7, p90 the 7th of 7 = 60.
    assert!((left.mean_ticks - 250.0 / 7.0).abs() < 1e-9);
    assert_eq!(left.p90_ticks, 60);
    assert_eq!(right.p90_ticks, 58, "nearest rank: the 9th of 50..=59");
    assert_eq!(left.failure_reasons.len(), TOP_REASONS);
    assert_eq!(left.failure_reasons[0], ("object-slipped".to_owned(), 3));
}

#[test]
fn a_transition_is_problematic_only_when_the_pair_fails_more_than_either_alone() {
    let mut b = StatsBuilder::default();
    // grasp fails 1 in 10 after a move, 9 in 10 after open-complete.
    for i in 0..10 {
        let outcome = if i == 0 { Outcome::Failed } else { Outcome::Finished };
        b.add(&grasp("rightHand", outcome, 30, Some("grasp-missed"), Some("move")));
        let outcome = if i == 0 { Outcome::Finished } else { Outcome::Failed };
        b.add(&grasp("rightHand", outcome, 30, Some("grasp-missed"), Some("open-complete")));
    }
    for _ in 0..20 {
        let mut open = Episode::new("r", 2, "open-complete", &["Fridge", "rightHand"], 10, Outcome::Finished);
        open.start_tick = Some(0);
        b.add(&open);
        let mut mv = Episode::new("r", 3, "move", &["Stove", "Fridge"], 10, Outcome::Finished);
        mv.start_tick = Some(0);
        b.add(&mv);
    }
    let stats = b.finish();
    let pairs: Vec<(&str, &str)> =
        stats.problematic_transitions.iter().map(|t| (t.before.as_str(), t.after.as_str())).collect();
    assert_eq!(pairs, vec![("open-complete", "grasp")], "{:?}", stats.problematic_transitions);
    let t = &stats.problematic_transitions[0];
    assert_eq!((t.attempts, t.failures), (10, 9));
    assert!((t.after_failure_rate - 0.5).abs() < 1e-12 && t.before_failure_rate == 0.0);
}

#[test]
fn few_attempts_never_make_a_problematic_transition() {
    let mut b = StatsBuilder::default();
    for _ in 0..4 {
        b.add(&grasp("rightHand", Outcome::Failed, 30, Some("grasp-missed"), Some("open-complete")));
        let mut open = Episode::new("r", 2, "open-complete", &["Fridge", "rightHand"], 10, Outcome::Finished);
        open.start_tick = Some(0);
        b.add(&open);
    }
    for _ in 0..20 {
        b.add(&grasp("rightHand", Outcome::Finished, 30, None, None));
    }
    assert!(b.finish().problematic_transitions.is_empty());
}

#[test]
fn reliability_shrinks_towards_the_oacs_average_and_tells_hands_apart() {
    let mut table = Reliability::default();
    assert!(table.estimate("grasp", Some("cup"), Some("leftHand")).is_none(), "nothing known: no estimate");
    for i in 0..20 {
        table.add(&grasp("leftHand", if i % 5 == 0 { Outcome::Finished } else { Outcome::Failed }, 60, None, None));
        table.add(&grasp("rightHand", Outcome::Finished, 60, None, None));
    }
    table.add(&grasp("rightHand", Outcome::Stopped, 600, None, None));
    let left = table.estimate("grasp", Some("cup"), Some("leftHand")).unwrap();
    let right = table.estimate("grasp", Some("cup"), Some("rightHand")).unwrap();
    assert_eq!((left.attempts, right.attempts), (20, 20), "stopped episodes are not attempts");
    assert!(left.success < 0.35 && right.success > 0.9, "{left:?} {right:?}");
    assert!((right.ticks - 60.0).abs() < 1e-9, "a stopped episode's ticks do not count");
    assert!(left.expected_ticks_to_success() > 2.5 * right.expected_ticks_to_success());
    // A class never seen with this OAC gets the OAC's average.
    let bowl = table.estimate("grasp", Some("bowl"), Some("leftHand")).unwrap();
    assert_eq!(bowl.attempts, 0);
    assert!((bowl.success - 25.0 / 42.0).abs() < 1e-9, "{bowl:?}");
    // One lucky attempt does not outweigh the prior.
    let mut few = Reliability::default();
    few.add(&grasp("leftHand", Outcome::Failed, 60, None, None));
    few.add(&grasp("leftHand", Outcome::Failed, 60, None, None));
    few.add(&grasp("rightHand", Outcome::Finished, 60, None, None));
    let right = few.estimate("grasp", Some("cup"), Some("rightHand")).unwrap();
    assert!(right.success < 0.75, "{right:?}");
    // Rows round-trip through what the LTM sends.
    let again = Reliability::from_rows(table.rows());
    assert_eq!(again, table);
}

#[test]
fn rules_score_by_their_successes_from_an_even_start() {
    let mut rules = spoac_episodes::RuleRecord::default();
    assert_eq!(rules.score("grasp", 0), 0.5, "a rule never tried");
    let mut by_rule = |rule: Option<u16>, outcome: Outcome, reason: Option<&str>| {
        let mut e = grasp("rightHand", outcome, 30, reason, None);
        e.rule = rule;
        rules.add(&e)
    };
    assert!(by_rule(Some(1), Outcome::Finished, None));
    assert!(by_rule(Some(1), Outcome::Failed, Some("grasp-missed")));
    assert!(!by_rule(Some(1), Outcome::Failed, Some("ltm-timeout")), "not the rule's fault");
    assert!(!by_rule(Some(1), Outcome::Stopped, Some("aborted")));
    assert!(!by_rule(None, Outcome::Failed, Some("grasp-missed")), "the default is no rule");
    assert!(!by_rule(Some(spoac_episodes::MAX_RULE_INDEX + 1), Outcome::Finished, None));
    assert!((rules.score("grasp", 1) - 0.5).abs() < 1e-12, "one of two: (1 + 1) / (2 + 2)");
    assert_eq!(rules.score("grasp", 0), 0.5);
    assert_eq!(rules.score("put-down", 1), 0.5);
}
