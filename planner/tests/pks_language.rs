//! PKS notation: parsing, printing (round trip) and malformed input.

use spoac_planner::pks::{
    Formula, Lit, parse_domain, parse_effects, parse_formula, parse_task, substitute_placeholders,
};
use spoac_planner::{PlanStep, parse_plan};

fn fixture(name: &str) -> String {
    std::fs::read_to_string(format!("{}/fixtures/{name}", env!("CARGO_MANIFEST_DIR"))).unwrap()
}

#[test]
fn every_armar3_precondition_and_effect_round_trips() {
    let d = parse_domain(&fixture("armar3/domain.pks")).unwrap();
    assert_eq!(d.actions.len(), 10);
    for a in &d.actions {
        let printed = a.precondition.to_string();
        assert_eq!(parse_formula(&printed).unwrap(), a.precondition, "{}: {printed}", a.name);
        let effs: Vec<String> = a.effects.iter().map(|e| e.to_string()).collect();
        let printed = effs.join(", ");
        assert_eq!(parse_effects(&printed).unwrap(), a.effects, "{}: {printed}", a.name);
        // Printing is a fixpoint after one round.
        assert_eq!(parse_formula(&a.precondition.to_string()).unwrap().to_string(), a.precondition.to_string());
    }
}

#[test]
fn thesis_strings_parse_to_the_expected_structure() {
    let f = parse_formula("K(isObject(?x)) & (K(?l = Sideboard) | K(?l = Stove)) & (forallK(?y) !K(onTopOf(?y, ?x)))")
        .unwrap();
    let Formula::And(items) = f else { panic!("conjunction expected") };
    assert_eq!(items.len(), 3);
    assert!(matches!(&items[1], Formula::Or(v) if v.len() == 2));
    assert!(
        matches!(&items[2], Formula::ForallK(v, b) if v == &["y".to_string()] && matches!(**b, Formula::NotK(Lit::Pos(_))))
    );
    let e = parse_effects("add(Kf, inHand(?x, ?h)), del(Kf, handEmpty(?h)), (forallK(?y) (K(onTopOf(?x, ?y)) => del(Kf, onTopOf(?x, ?y))))").unwrap();
    assert_eq!(e.len(), 3);
    assert_eq!(e[2].to_string(), "(forallK(?y) (K(onTopOf(?x, ?y)) => del(Kf, onTopOf(?x, ?y))))");
    assert_eq!(parse_effects("add(Kf, robotLocation = ?l2)").unwrap()[0].to_string(), "add(Kf, robotLocation = ?l2)");
}

#[test]
fn other_constructs_round_trip() {
    for src in [
        "Kw(wet(?x)) & !Kw(dry(?x)) & Kv(colour(?x)) & !Kv(temp)",
        "K(f(?x, a) = b) & K(?x != ?y) & K(!open(door))",
        "(existsK(?y, ?z) (K(p(?y)) | K(q(?z)))) & true",
        "((K(a) & K(b))) | K(c)",
        "K(zeroAry)",
    ] {
        let f = parse_formula(src).unwrap_or_else(|e| panic!("{src}: {e}"));
        assert_eq!(parse_formula(&f.to_string()).unwrap(), f, "{src} -> {f}");
    }
    for src in [
        "add(Kw, wet(?x)), del(Kw, wet(?x)), add(Kv, colour(?x)), del(Kv, temp)",
        "add(Kf, !open(?d)), del(Kf, !open(?d)), add(Kx, at(a) | at(b) | at(c))",
        "(K(dropped(?x)) & K(broken(?x)) => add(Kf, fragile(?x)), del(Kf, whole(?x)))",
        "forallK(?y) (K(on(?y)) => del(Kf, on(?y)))",
    ] {
        let e = parse_effects(src).unwrap_or_else(|err| panic!("{src}: {err}"));
        let printed: Vec<String> = e.iter().map(|x| x.to_string()).collect();
        assert_eq!(parse_effects(&printed.join(", ")).unwrap(), e, "{src}");
    }
}

#[test]
fn malformed_inputs_report_position_and_expectation() {
    let cases = fixture("malformed/cases.txt");
    let mut n = 0;
    for line in cases.lines().filter(|l| !l.starts_with('#') && !l.trim().is_empty()) {
        let parts: Vec<&str> = line.splitn(4, "@@").collect();
        let (kind, src, pos, msg) = (parts[0], parts[1].replace("\\n", "\n"), parts[2], parts[3]);
        let shown = match kind {
            "formula" | "effects" => {
                let err = if kind == "formula" { parse_formula(&src).err() } else { parse_effects(&src).err() }
                    .unwrap_or_else(|| panic!("{src:?} should not parse"));
                assert_eq!(format!("{}:{}", err.line, err.column), pos, "{src:?}: {err}");
                assert!(err.message.contains(msg), "{src:?}: got '{err}', want '{msg}'");
                Some(err.to_string())
            }
            "domain" => parse_domain(&src).err().map(|e| e.to_string()),
            "task" => parse_task(&src).err().map(|e| e.to_string()),
            "plan" => parse_plan(&src).err().map(|e| e.to_string()),
            other => panic!("unknown case kind '{other}'"),
        }
        .unwrap_or_else(|| panic!("{kind} {src:?} should not parse"));
        assert!(shown.starts_with(&format!("{pos}: ")), "{kind} {src:?}: got '{shown}', want position {pos}");
        assert!(shown.contains(msg), "{kind} {src:?}: got '{shown}', want '{msg}'");
        n += 1;
    }
    assert!(n >= 15);
}

#[test]
fn placeholders_are_substituted() {
    let goal = "K(objLocation($CUP, Sideboard)) & K(objLocation($JUICE, Sideboard))";
    let s = substitute_placeholders(goal, &[("CUP", "cup1"), ("JUICE", "applejuice")]).unwrap();
    assert_eq!(s, "K(objLocation(cup1, Sideboard)) & K(objLocation(applejuice, Sideboard))");
    let e = substitute_placeholders(goal, &[("CUP", "cup1")]).unwrap_err();
    assert_eq!((e.line, e.column), (1, 49));
    assert!(e.message.contains("$JUICE"));
}

#[test]
fn domain_file_errors_are_file_relative() {
    let src = "domain d\naction a(?x)\npre:\n    K(p(?x)) &\n    K(q(?x)\neff: add(Kf, r(?x))\n";
    let e = parse_domain(src).unwrap_err();
    assert_eq!(e.to_string(), "5:12: expected ')' to close 'K(', found end of input");
    let e = parse_domain("domain d\naction a(?x)\neff: add(Kf, r(?x)) del(Kf, s)\n").unwrap_err();
    assert_eq!(e.to_string(), "3:21: expected ',' or end of effect list, found 'del'");
    let e = parse_domain("domian d\n").unwrap_err();
    assert!(e.to_string().starts_with("1:1: expected a section keyword"), "{e}");
}

#[test]
fn action_headers_and_plan_steps_read_every_form_they_are_written_in() {
    let d =
        parse_domain("action go(a, ?b)\neff: add(Kf, at(?b))\naction wait()\nrule tidy # why\neff: add(Kf, tidy)\n")
            .unwrap();
    assert_eq!(d.actions[0].params, ["a", "b"]);
    assert!(d.actions[1].params.is_empty());
    assert_eq!(d.rules[0].name, "tidy");
    // `Display` prints a step without arguments as `wait()`; it must read back.
    let steps = vec![PlanStep::new("open", &["fridge"]), PlanStep::new("wait", &[])];
    let printed: String = steps.iter().map(|s| format!("  {s}  # comment\n")).collect();
    assert_eq!(parse_plan(&printed).unwrap(), steps);
    assert_eq!(parse_plan("wait\n\n(open fridge) ; PDDL form\n").unwrap(), [steps[1].clone(), steps[0].clone()]);
}
