//! Knowledge-state semantics (open world, Kx, LCW, Kw, Kv) and the planning
//! features that rest on them: sensing branches, update rules, exclusive sets.

use spoac_planner::pks::{self, ActionDef, Domain, Ground, KnowledgeState, parse_domain, parse_formula, parse_task};
use spoac_planner::{PlanOutcome, PlanStep, SearchConfig, SearchMode};

fn holds(s: &KnowledgeState, f: &str) -> bool {
    s.holds(&parse_formula(f).unwrap()).unwrap()
}

#[test]
fn unknown_is_neither_true_nor_false() {
    let mut s = KnowledgeState::new();
    s.add_constant("door");
    assert!(!holds(&s, "K(open(door))"));
    assert!(!holds(&s, "K(!open(door))"));
    assert!(holds(&s, "!K(open(door))") && holds(&s, "!K(!open(door))"));
    assert!(!holds(&s, "Kw(open(door))"));
    s.set_fact("open", &["door"], false);
    assert!(holds(&s, "K(!open(door))") && holds(&s, "Kw(open(door))") && holds(&s, "!K(open(door))"));
    s.add_kw("locked", &["door"]);
    assert!(holds(&s, "Kw(locked(door))") && !holds(&s, "K(locked(door))"));
}

#[test]
fn functions_equalities_and_kv() {
    let mut s = KnowledgeState::new();
    s.set_function("robotLocation", &[], "Sideboard");
    s.add_constant("Fridge");
    assert!(holds(&s, "K(robotLocation = Sideboard) & K(robotLocation != Fridge) & Kv(robotLocation)"));
    assert!(!holds(&s, "K(robotLocation = Fridge)"));
    s.declare_function("colour");
    assert!(!holds(&s, "Kv(colour)") && !holds(&s, "K(colour != red)"));
    s.add_kv("colour", &[]);
    assert!(holds(&s, "Kv(colour)"));
    assert!(holds(&s, "K(Fridge != Sideboard) & (existsK(?l) K(robotLocation = ?l))"));
    assert!(holds(&s, "forallK(?l) (K(robotLocation = ?l) | !K(robotLocation = ?l))"));
}

#[test]
fn exclusive_sets_make_the_other_members_known_false() {
    let mut s = KnowledgeState::new();
    s.add_exclusive(vec![Ground::new("at", &["a"]), Ground::new("at", &["b"]), Ground::new("at", &["c"])]);
    assert!(!holds(&s, "K(!at(b))"));
    s.set_fact("at", &["a"], true);
    assert!(holds(&s, "K(at(a)) & K(!at(b)) & K(!at(c))"));
}

#[test]
fn local_closed_world_turns_unknown_into_false() {
    let mut s = KnowledgeState::new();
    s.set_fact("inFridge", &["milk"], true);
    s.add_constant("orangeJuice");
    assert!(!holds(&s, "K(!inFridge(orangeJuice))"));
    s.set_closed_world("inFridge");
    assert!(holds(&s, "K(!inFridge(orangeJuice)) & K(inFridge(milk)) & Kw(inFridge(orangeJuice))"));
}

/// A cup that may be full: `look` senses it, `fill` fills a cup known empty,
/// `drink` needs it full.
fn look_drink_fill() -> Domain {
    parse_domain(
        "action look(?c)\npre: K(isCup(?c)) & !Kw(full(?c))\neff: add(Kw, full(?c))\n\
         action drink(?c)\npre: K(full(?c))\neff: add(Kf, satisfied)\n\
         action fill(?c)\npre: K(isCup(?c)) & K(!full(?c))\neff: add(Kf, full(?c))\n",
    )
    .unwrap()
}

#[test]
fn sensing_gives_a_branching_plan_that_validates_on_both_branches() {
    let d = look_drink_fill();
    let t = parse_task("init: K(isCup(c1))\ngoal: K(satisfied)").unwrap();
    for mode in [SearchMode::Optimal, SearchMode::Satisficing] {
        let outcome = pks::plan(&d, &t.state, &t.goal, &SearchConfig { mode, ..Default::default() }).unwrap();
        let PlanOutcome::Solved { plan, cost, .. } = outcome else { panic!("{outcome:?}") };
        assert_eq!(plan.steps, vec![PlanStep::new("look", &["c1"])], "{plan}");
        let b = plan.branch.as_ref().expect("branch on full(c1)");
        assert_eq!(b.sensed.to_string(), "full(c1)");
        assert_eq!(b.if_true.steps, vec![PlanStep::new("drink", &["c1"])]);
        assert_eq!(b.if_false.steps, vec![PlanStep::new("fill", &["c1"]), PlanStep::new("drink", &["c1"])]);
        assert_eq!(cost, 3);
        assert_eq!(plan.depth(), 3);
        assert_eq!((plan.branches(), plan.leaves(), plan.shortest(), plan.total_steps()), (1, 2, 2, 4));
        pks::replay(&d, &t.state, &t.goal, &plan).expect("both branches reach the goal");
    }
}

#[test]
fn sensing_is_skipped_when_the_fact_is_already_known() {
    let d = parse_domain(
        "action look(?c)\npre: K(isCup(?c)) & !Kw(full(?c))\neff: add(Kw, full(?c))\n\
         action drink(?c)\npre: K(full(?c))\neff: add(Kf, satisfied)\n",
    )
    .unwrap();
    let t = parse_task("init: K(isCup(c1)) & K(full(c1))\ngoal: K(satisfied)").unwrap();
    let outcome = pks::plan(&d, &t.state, &t.goal, &SearchConfig::default()).unwrap();
    let plan = outcome.plan().unwrap();
    assert!(plan.is_linear());
    assert_eq!(plan.steps, vec![PlanStep::new("drink", &["c1"])]);
}

#[test]
fn update_rules_fire_after_actions() {
    let d = parse_domain(
        "action drop(?x)\npre: K(holding(?x))\neff: add(Kf, dropped(?x)), add(Kf, broken(?x)), del(Kf, holding(?x))\n\
         rule fragile\neff: (K(dropped(?x)) & K(broken(?x)) => add(Kf, fragile(?x)))\n",
    )
    .unwrap();
    let t = parse_task("init: K(holding(vase))\ngoal: K(fragile(vase))").unwrap();
    let outcome = pks::plan(&d, &t.state, &t.goal, &SearchConfig::default()).unwrap();
    let plan = outcome.plan().expect("the rule makes the goal reachable");
    assert_eq!(plan.steps, vec![PlanStep::new("drop", &["vase"])]);
    let states = pks::replay(&d, &t.state, &t.goal, plan).unwrap();
    assert_eq!(states[1].fact("fragile", &["vase"]), Some(true));
}

#[test]
fn exclusive_sets_drive_planning() {
    let d = parse_domain("action goto(?l)\npre: K(isLoc(?l))\neff: add(Kf, at(?l))\n").unwrap();
    let mut t = parse_task("init: K(isLoc(a)) & K(isLoc(b)) & K(at(a))\ngoal: K(!at(a)) & K(at(b))").unwrap();
    // Without Kx nothing makes at(a) known false.
    let o = pks::plan(&d, &t.state, &t.goal, &SearchConfig::default()).unwrap();
    assert!(matches!(o, PlanOutcome::Unsolvable { .. }), "{o:?}");
    t.state.add_exclusive(vec![Ground::new("at", &["a"]), Ground::new("at", &["b"])]);
    let o = pks::plan(&d, &t.state, &t.goal, &SearchConfig::default()).unwrap();
    assert_eq!(o.plan().unwrap().steps, vec![PlanStep::new("goto", &["b"])]);
}

#[test]
fn closed_world_negative_preconditions_plan() {
    let mut d = Domain::new("fridge");
    d.add_action(
        ActionDef::parse("stock", &["x"], "K(isItem(?x)) & K(!inFridge(?x))", "add(Kf, inFridge(?x))").unwrap(),
    );
    let mut s = KnowledgeState::new();
    s.set_fact("isItem", &["juice"], true);
    let goal = parse_formula("K(inFridge(juice))").unwrap();
    assert!(matches!(pks::plan(&d, &s, &goal, &SearchConfig::default()).unwrap(), PlanOutcome::Unsolvable { .. }));
    s.set_closed_world("inFridge");
    let o = pks::plan(&d, &s, &goal, &SearchConfig::default()).unwrap();
    assert_eq!(o.plan().unwrap().steps, vec![PlanStep::new("stock", &["juice"])]);
}

#[test]
fn monitor_api_checks_preconditions_and_predicts_states() {
    let d = parse_domain(
        &std::fs::read_to_string(format!("{}/fixtures/armar3/domain.pks", env!("CARGO_MANIFEST_DIR"))).unwrap(),
    )
    .unwrap();
    let t = parse_task(
        &std::fs::read_to_string(format!("{}/fixtures/armar3/task-cup1-applejuice.pks", env!("CARGO_MANIFEST_DIR")))
            .unwrap(),
    )
    .unwrap();
    let grasp = PlanStep::new("grasp", &["cup1", "Stove", "rightHand"]);
    let err = pks::check_preconditions(&d, &t.state, &grasp).unwrap_err();
    assert!(err.to_string().contains("K(robotLocation = Stove)"), "{err}");
    let moved = pks::apply_step_to(&d, &t.state, &PlanStep::new("move", &["Sideboard", "Stove"])).unwrap();
    assert_eq!(moved.function("robotLocation", &[]), Some("Stove"));
    pks::check_preconditions(&d, &moved, &grasp).unwrap();
    let after = pks::apply_step_to(&d, &moved, &grasp).unwrap();
    assert_eq!(after.fact("inHand", &["cup1", "rightHand"]), Some(true));
    assert_eq!(after.fact("handEmpty", &["rightHand"]), None, "del(Kf, …) makes the fact unknown");
    assert_eq!(after.fact("objLocation", &["cup1", "Stove"]), None);
}

#[test]
fn search_limits_stop_the_search() {
    let d = parse_domain(
        &std::fs::read_to_string(format!("{}/fixtures/armar3/domain.pks", env!("CARGO_MANIFEST_DIR"))).unwrap(),
    )
    .unwrap();
    let t = parse_task(
        &std::fs::read_to_string(format!("{}/fixtures/armar3/task-combined.pks", env!("CARGO_MANIFEST_DIR"))).unwrap(),
    )
    .unwrap();
    let config = SearchConfig { node_limit: Some(5), ..SearchConfig::default() };
    let o = pks::plan(&d, &t.state, &t.goal, &config).unwrap();
    assert!(matches!(o, PlanOutcome::LimitReached { limit: spoac_planner::Limit::Nodes, .. }), "{o:?}");
    let config = SearchConfig { memory_limit_bytes: Some(1), ..SearchConfig::default() };
    let o = pks::plan(&d, &t.state, &t.goal, &config).unwrap();
    assert!(matches!(o, PlanOutcome::LimitReached { limit: spoac_planner::Limit::Memory, .. }), "{o:?}");
}

/// The thesis kitchen with a door the robot may have left open: `check-door`
/// senses `objOpen(Fridge)`, and opening needs the door known shut (in the
/// thesis domain `!K(objOpen(?l))` lets an unknown door be opened, so sensing
/// would never pay).
fn door_sensing_kitchen() -> (Domain, pks::PksTask) {
    let fixtures = format!("{}/fixtures/armar3", env!("CARGO_MANIFEST_DIR"));
    let thesis = std::fs::read_to_string(format!("{fixtures}/domain.pks")).unwrap();
    let unknown_door = "K(robotLocation = ?l) & !K(objOpen(?l)) & !K(objPartialOpen(?l)) & K(handEmpty(?h))";
    assert_eq!(thesis.matches(unknown_door).count(), 1, "open-partial's precondition in domain.pks");
    let domain = thesis
        .replace(unknown_door, "K(robotLocation = ?l) & K(!objOpen(?l)) & K(!objPartialOpen(?l)) & K(handEmpty(?h))")
        + "\naction check-door(?l)\npre:\n    K(isLocation(?l)) & K(?l = Fridge) & K(robotLocation = ?l) & !Kw(objOpen(?l))\n\
         eff:\n    add(Kw, objOpen(?l))\n";
    let thesis_task = std::fs::read_to_string(format!("{fixtures}/task-cup1-applejuice.pks")).unwrap();
    let known_shut = "K(!objOpen(Fridge)) & K(!objPartialOpen(Fridge))";
    assert_eq!(thesis_task.matches(known_shut).count(), 1, "the door in task-cup1-applejuice.pks");
    let task = thesis_task.replace(known_shut, "K(!objPartialOpen(Fridge))");
    (parse_domain(&domain).unwrap(), parse_task(&task).unwrap())
}

/// Brute force, independent of the planner's search: the least depth (longest
/// branch, in steps) of any plan from `s` that reaches `goal` whatever the
/// sensing action `sensor` (which senses `sensed` of its first argument)
/// finds, by iterative deepening over knowledge states with every applicable
/// step tried and no heuristic.
fn brute_force_depth(
    d: &Domain,
    s: &KnowledgeState,
    goal: &spoac_planner::pks::Formula,
    sensor: &str,
    sensed: &str,
) -> usize {
    use std::collections::HashMap;
    struct Bf<'a> {
        d: &'a Domain,
        goal: &'a spoac_planner::pks::Formula,
        sensor: &'a str,
        sensed: &'a str,
        successors: HashMap<String, Vec<Vec<KnowledgeState>>>,
        failed: HashMap<String, usize>,
    }
    impl Bf<'_> {
        fn solvable(&mut self, s: &KnowledgeState, bound: usize) -> bool {
            if s.holds(self.goal).unwrap() {
                return true;
            }
            let key = s.to_string();
            if bound == 0 || self.failed.get(&key).is_some_and(|&b| b >= bound) {
                return false;
            }
            if !self.successors.contains_key(&key) {
                let mut all = Vec::new();
                for step in pks::applicable_steps(self.d, s).unwrap() {
                    let next = pks::apply_step_to(self.d, s, &step).unwrap();
                    all.push(if step.action == self.sensor {
                        [true, false]
                            .map(|v| {
                                let mut o = next.clone();
                                o.set_fact(self.sensed, &[step.args[0].as_str()], v);
                                o
                            })
                            .to_vec()
                    } else {
                        vec![next]
                    });
                }
                self.successors.insert(key.clone(), all);
            }
            let outcomes = self.successors[&key].clone();
            if outcomes.iter().any(|os| os.iter().all(|o| self.solvable(o, bound - 1))) {
                return true;
            }
            self.failed.insert(key, bound);
            false
        }
    }
    let mut bf = Bf { d, goal, sensor, sensed, successors: HashMap::new(), failed: HashMap::new() };
    (0..=30).find(|&b| bf.solvable(s, b)).expect("a plan of at most 30 steps")
}

#[test]
fn a_door_sensing_kitchen_plan_is_optimal_on_each_branch() {
    let (d, t) = door_sensing_kitchen();
    for mode in [SearchMode::Optimal, SearchMode::Satisficing] {
        let outcome = pks::plan(&d, &t.state, &t.goal, &SearchConfig { mode, ..Default::default() }).unwrap();
        let plan = outcome.plan().expect("a plan");
        pks::replay(&d, &t.state, &t.goal, plan).expect("both branches reach the goal");
        let sensing = plan.steps.last().expect("steps before the branch");
        assert_eq!(sensing.to_string(), "check-door(Fridge)", "{plan}");
        let b = plan.branch.as_ref().expect("a branch on the door");
        assert_eq!(b.sensed.to_string(), "objOpen(Fridge)");
        assert!(b.if_true.is_linear() && b.if_false.is_linear(), "{plan}");
        // Each branch is the shortest plan from what is known once the door is seen.
        let mut at_branch = t.state.clone();
        for step in &plan.steps {
            at_branch = pks::apply_step_to(&d, &at_branch, step).unwrap();
        }
        for (open, branch) in [(true, &b.if_true), (false, &b.if_false)] {
            let mut known = at_branch.clone();
            known.set_fact("objOpen", &["Fridge"], open);
            let optimum = brute_force_depth(&d, &known, &t.goal, "check-door", "objOpen");
            assert_eq!(branch.steps.len(), optimum, "door open = {open}: {plan}");
        }
        // And the whole plan's longest branch is the least any plan can have.
        let optimum = brute_force_depth(&d, &t.state, &t.goal, "check-door", "objOpen");
        assert_eq!(plan.depth(), optimum, "{plan}");
        assert!(plan.shortest() < plan.depth(), "an open door saves the opening: {plan}");
    }
}

#[test]
fn a_fact_known_whether_at_the_start_is_branched_on_when_the_plan_depends_on_it() {
    let d = parse_domain(
        "action drink(?c)\npre: K(full(?c))\neff: add(Kf, satisfied)\n\
         action fill(?c)\npre: K(isCup(?c)) & K(!full(?c))\neff: add(Kf, full(?c))\n",
    )
    .unwrap();
    // Kw(red(c1)): known whether, but nothing asks about it.
    let t = parse_task("init: K(isCup(c1)) & Kw(full(c1)) & Kw(red(c1))\ngoal: K(satisfied)").unwrap();
    for mode in [SearchMode::Optimal, SearchMode::Satisficing] {
        let outcome = pks::plan(&d, &t.state, &t.goal, &SearchConfig { mode, ..Default::default() }).unwrap();
        let plan = outcome.plan().unwrap_or_else(|| panic!("{outcome:?}"));
        assert!(plan.steps.is_empty(), "the branch comes first: {plan}");
        let b = plan.branch.as_ref().expect("a branch on full(c1)");
        assert_eq!(b.sensed.to_string(), "full(c1)");
        assert_eq!(b.if_true.steps, vec![PlanStep::new("drink", &["c1"])]);
        assert_eq!(b.if_false.steps, vec![PlanStep::new("fill", &["c1"]), PlanStep::new("drink", &["c1"])]);
        assert!(b.if_true.is_linear() && b.if_false.is_linear(), "no branch on red(c1): {plan}");
        assert_eq!((plan.branches(), plan.leaves(), plan.shortest(), plan.depth()), (1, 2, 1, 2));
        pks::replay(&d, &t.state, &t.goal, plan).expect("both branches reach the goal");
    }
    // Unknown rather than known whether: nothing to branch on and no plan.
    let t = parse_task("init: K(isCup(c1))\ngoal: K(satisfied)").unwrap();
    let outcome = pks::plan(&d, &t.state, &t.goal, &SearchConfig::default()).unwrap();
    assert!(matches!(outcome, PlanOutcome::Unsolvable { .. }), "{outcome:?}");
}

#[test]
fn a_fact_known_whether_that_the_plan_does_not_depend_on_gives_no_branch() {
    let d = parse_domain(
        "action drink(?c)\npre: K(full(?c))\neff: add(Kf, satisfied)\n\
         action fill(?c)\npre: K(isCup(?c))\neff: add(Kf, full(?c))\n",
    )
    .unwrap();
    // full(c1) is asked about, but filling works whatever it is.
    let t = parse_task("init: K(isCup(c1)) & Kw(full(c1))\ngoal: K(satisfied) & K(full(c1))").unwrap();
    let outcome = pks::plan(&d, &t.state, &t.goal, &SearchConfig::default()).unwrap();
    let plan = outcome.plan().unwrap_or_else(|| panic!("{outcome:?}"));
    assert!(plan.branch.is_some(), "a full cup is drunk at once: {plan}");
    // spill asks about full(c1), but the plan drinks whatever it is: both
    // outcomes take the same plan, which is no branch.
    let d = parse_domain(
        "action drink(?c)\npre: K(isCup(?c))\neff: add(Kf, satisfied)\n\
         action spill(?c)\npre: K(full(?c))\neff: add(Kf, wet)\n",
    )
    .unwrap();
    let t = parse_task("init: K(isCup(c1)) & Kw(full(c1))\ngoal: K(satisfied)").unwrap();
    let outcome = pks::plan(&d, &t.state, &t.goal, &SearchConfig::default()).unwrap();
    let plan = outcome.plan().unwrap_or_else(|| panic!("{outcome:?}"));
    assert_eq!(plan.steps, vec![PlanStep::new("drink", &["c1"])]);
    assert!(plan.is_linear(), "{plan}");
}

#[test]
fn a_plan_may_branch_only_on_a_fact_just_sensed_or_known_whether() {
    use spoac_planner::{Plan, PlanBranch, SensedFact, ValidationError};
    let d = look_drink_fill();
    let branch = |steps: Vec<PlanStep>| Plan {
        steps,
        branch: Some(Box::new(PlanBranch {
            sensed: SensedFact::fact("full", &["c1"]),
            if_true: Plan::linear(vec![PlanStep::new("drink", &["c1"])]),
            if_false: Plan::linear(vec![PlanStep::new("fill", &["c1"]), PlanStep::new("drink", &["c1"])]),
        })),
    };
    let unknown = parse_task("init: K(isCup(c1))\ngoal: K(satisfied)").unwrap();
    // Sensed by the step before: valid.
    pks::replay(&d, &unknown.state, &unknown.goal, &branch(vec![PlanStep::new("look", &["c1"])])).unwrap();
    // Nothing sensed it: the plan cannot know which way to go.
    let err = pks::replay(&d, &unknown.state, &unknown.goal, &branch(vec![])).unwrap_err();
    assert!(
        matches!(&err, pks::ReplayError::Invalid(ValidationError::UnsensedBranch { step: 0, fact }) if fact == "full(c1)"),
        "{err}"
    );
    // Known whether from the start: valid without sensing.
    let known_whether = parse_task("init: K(isCup(c1)) & Kw(full(c1))\ngoal: K(satisfied)").unwrap();
    pks::replay(&d, &known_whether.state, &known_whether.goal, &branch(vec![])).unwrap();
    // A step in between does not keep the sensed fact open.
    let late = branch(vec![PlanStep::new("look", &["c1"]), PlanStep::new("look", &["c1"])]);
    assert!(pks::replay(&d, &unknown.state, &unknown.goal, &late).is_err());
}

#[test]
fn sensing_a_value_branches_on_every_value_the_task_gives_the_function() {
    let d = parse_domain(
        "functions colour\n\
         action ask(?c)\npre: K(isCup(?c)) & !Kv(colour(?c))\neff: add(Kv, colour(?c))\n\
         action serve(?c)\npre: K(colour(?c) = red)\neff: add(Kf, served)\n\
         action paint(?c)\npre: K(colour(?c) = blue)\neff: add(Kf, colour(?c) = red)\n\
         action wash(?c)\npre: K(colour(?c) = green)\neff: add(Kf, colour(?c) = blue)\n",
    )
    .unwrap();
    let t = parse_task("init: K(isCup(c1))\ngoal: K(served)").unwrap();
    for mode in [SearchMode::Optimal, SearchMode::Satisficing] {
        let outcome = pks::plan(&d, &t.state, &t.goal, &SearchConfig { mode, ..Default::default() }).unwrap();
        let plan = outcome.plan().unwrap_or_else(|| panic!("{outcome:?}"));
        pks::replay(&d, &t.state, &t.goal, plan).expect("every value's branch reaches the goal");
        assert_eq!(plan.steps, vec![PlanStep::new("ask", &["c1"])], "{plan}");
        // One leaf per colour (red, blue, green: the values the domain gives
        // colour), each as short as that colour allows.
        let mut leaves = Vec::new();
        let mut p = plan;
        let mut seen = Vec::new();
        while let Some(b) = &p.branch {
            assert_eq!((b.sensed.pred.as_str(), b.sensed.args.as_slice()), ("colour", &["c1".to_string()][..]));
            let colour = b.sensed.value.clone().expect("a value branch");
            assert_eq!(b.sensed.to_string(), format!("colour(c1) = {colour}"));
            seen.push(colour.clone());
            leaves.push((colour, b.if_true.steps.len()));
            p = &b.if_false;
        }
        assert_eq!(seen.len(), 2, "the last colour needs no branch: {plan}");
        let last = ["red", "blue", "green"].into_iter().find(|c| !seen.iter().any(|s| s == c)).unwrap();
        leaves.push((last.to_string(), p.steps.len()));
        leaves.sort();
        assert_eq!(leaves, [("blue".into(), 2), ("green".into(), 3), ("red".into(), 1)], "{plan}");
        assert_eq!((plan.branches(), plan.leaves(), plan.shortest(), plan.depth()), (2, 3, 2, 4));
    }
    // A plan that leaves a colour out does not validate.
    let plan = pks::plan(&d, &t.state, &t.goal, &SearchConfig::default()).unwrap().plan().unwrap().clone();
    let mut cut = plan.clone();
    cut.branch.as_mut().unwrap().if_false = spoac_planner::Plan::linear(vec![PlanStep::new("serve", &["c1"])]);
    assert!(pks::replay(&d, &t.state, &t.goal, &cut).is_err(), "{cut}");
}

#[test]
fn a_value_nobody_asks_about_gives_no_branch() {
    let d = parse_domain(
        "functions colour\n\
         action ask(?c)\npre: K(isCup(?c))\neff: add(Kv, colour(?c)), add(Kf, asked(?c))\n\
         action paint(?c)\npre: K(isCup(?c))\neff: add(Kf, colour(?c) = red)\n",
    )
    .unwrap();
    let t = parse_task("init: K(isCup(c1)) & K(colour(c1) = blue)\ngoal: K(asked(c1))").unwrap();
    let plan = pks::plan(&d, &t.state, &t.goal, &SearchConfig::default()).unwrap().plan().unwrap().clone();
    // colour(c1) is known already: asking senses nothing new.
    assert!(plan.is_linear(), "{plan}");
    let t = parse_task("init: K(isCup(c1))\ngoal: K(asked(c1))").unwrap();
    let plan = pks::plan(&d, &t.state, &t.goal, &SearchConfig::default()).unwrap().plan().unwrap().clone();
    // Unknown, but both values (red, blue) take the same plan.
    assert_eq!(plan.steps, vec![PlanStep::new("ask", &["c1"])], "{plan}");
    assert!(plan.is_linear(), "{plan}");
    pks::replay(&d, &t.state, &t.goal, &plan).expect("valid without a branch");
}

/// A domain that has a sensing action plans a task that never needs it as a
/// linear task: when every effect on the sensed fact keeps it known (closing
/// the door adds `K(!objOpen)` instead of deleting `K(objOpen)`) and it is
/// known at the start, the search is the linear one, step for step.
#[test]
fn a_sensing_action_for_a_fact_that_is_never_unknown_leaves_the_search_linear() {
    let fixtures = format!("{}/fixtures/armar3", env!("CARGO_MANIFEST_DIR"));
    let thesis = std::fs::read_to_string(format!("{fixtures}/domain.pks")).unwrap();
    let forgets = "    del(Kf, objOpen(?l)),\n    del(Kf, objPartialOpen(?l))";
    assert_eq!(thesis.matches(forgets).count(), 1, "close's effects in domain.pks");
    let keeps = thesis.replace(forgets, "    add(Kf, !objOpen(?l)),\n    add(Kf, !objPartialOpen(?l))");
    let check_door = "\naction check-door(?l)\npre:\n    K(isLocation(?l)) & K(?l = Fridge) & K(robotLocation = ?l) & !Kw(objOpen(?l))\n\
                      eff:\n    add(Kw, objOpen(?l))\n";
    let task = parse_task(&std::fs::read_to_string(format!("{fixtures}/task-combined.pks")).unwrap()).unwrap();
    let plan = |domain: &str| {
        let d = parse_domain(domain).unwrap();
        let outcome = pks::plan(&d, &task.state, &task.goal, &SearchConfig::default()).unwrap();
        pks::replay(&d, &task.state, &task.goal, outcome.plan().unwrap()).expect("valid");
        outcome
    };
    let linear = plan(&keeps);
    let with_sensing = plan(&(keeps.clone() + check_door));
    let (a, b) = (linear.plan().unwrap(), with_sensing.plan().unwrap());
    assert!(b.is_linear() && b.steps.len() == 14, "{b}");
    assert_eq!(a, b);
    let stats = |o: &PlanOutcome| (o.stats().expanded, o.stats().evaluated);
    assert_eq!(stats(&with_sensing), stats(&linear), "the same A* search, not an AND-OR one");
    // Control: where closing forgets the door (the thesis's del(Kf, …)), the
    // door may be unknown after it, so the sensing action counts: the plan is
    // as long, but an AND-OR search found it.
    let forgetting = plan(&(thesis.clone() + check_door));
    assert_eq!(forgetting.plan().unwrap().steps.len(), 14);
    assert_ne!(stats(&forgetting), stats(&plan(&thesis)), "AND-OR search where the door can be unknown");
}
