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

#[test]
fn sensing_gives_a_branching_plan_that_validates_on_both_branches() {
    let d = parse_domain(
        "action look(?c)\npre: K(isCup(?c)) & !Kw(full(?c))\neff: add(Kw, full(?c))\n\
         action drink(?c)\npre: K(full(?c))\neff: add(Kf, satisfied)\n\
         action fill(?c)\npre: K(isCup(?c)) & K(!full(?c))\neff: add(Kf, full(?c))\n",
    )
    .unwrap();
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
