//! `spoac plan`: plan output in PDDL form, statistics as comments, and exit
//! codes that tell solved, unsolvable, limit reached and bad input apart.

use std::process::Command;

/// The IPC instances these tests need: `$SPOAC_BENCHMARKS` when set, else the
/// copies in `planner/fixtures/ipc`; missing fails the test.
fn bench() -> String {
    let dir = std::env::var("SPOAC_BENCHMARKS")
        .unwrap_or_else(|_| concat!(env!("CARGO_MANIFEST_DIR"), "/planner/fixtures/ipc").to_owned());
    assert!(std::path::Path::new(&dir).is_dir(), "IPC instances not found in {dir}");
    dir
}

fn spoac(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_spoac")).arg("plan").args(args).output().expect("spoac runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn fixture(name: &str) -> String {
    format!("{}/planner/fixtures/armar3/{name}", env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn pks_make_drink_plan_is_optimal_and_valid() {
    let (code, out, err) =
        spoac(&["--pks", &fixture("domain.pks"), &fixture("task-cup1-applejuice.pks"), "--optimal", "--validate"]);
    assert_eq!(code, 0, "{out}{err}");
    let steps: Vec<&str> = out.lines().filter(|l| !l.starts_with(';')).collect();
    assert_eq!(steps.len(), 11, "{out}");
    assert_eq!(steps[0], "move(Sideboard, Fridge)");
    assert!(out.contains("; cost = 11") && out.contains("; validation: valid"), "{out}");
}

#[test]
fn pddl_plan_prints_pddl_steps_and_validates() {
    let bench = bench();
    let d = format!("{bench}/gripper/domain.pddl");
    let p = format!("{bench}/gripper/prob01.pddl");
    let (code, out, err) = spoac(&[&d, &p, "--optimal", "--validate"]);
    assert_eq!(code, 0, "{out}{err}");
    let steps: Vec<&str> = out.lines().filter(|l| l.starts_with('(')).collect();
    assert_eq!(steps.len(), 11, "{out}");
    assert!(out.lines().all(|l| l.starts_with('(') || l.starts_with(';')), "{out}");
    assert!(out.contains("; validation: valid, cost 11"), "{out}");
}

#[test]
fn exit_codes_distinguish_unsolvable_limit_and_bad_input() {
    let bench = bench();
    let m = |f: &str| format!("{bench}/mystery/{f}");
    let (code, out, _) = spoac(&[&m("domain.pddl"), &m("prob07.pddl")]);
    assert_eq!(code, 3, "{out}");
    assert!(out.contains("; unsolvable"));
    let b = |f: &str| format!("{bench}/barman-sat11-strips/{f}");
    let (code, out, _) = spoac(&[&b("domain.pddl"), &b("pfile10-040.pddl"), "--node-limit", "10"]);
    assert_eq!(code, 4, "{out}");
    assert!(out.contains("node limit reached"), "{out}");
    let (code, _, err) = spoac(&[&m("domain.pddl"), &format!("{bench}/blocks/probBLOCKS-4-0.pddl")]);
    assert_eq!(code, 2);
    assert!(err.contains("probBLOCKS-4-0.pddl:"), "{err}");
    let (code, _, err) = spoac(&["--pks", &fixture("domain.pks"), &fixture("missing.pks")]);
    assert_eq!(code, 2);
    assert!(err.contains("cannot read"), "{err}");
}

#[test]
fn a_reader_that_has_gone_ends_spoac_plan_quietly_with_its_usual_code() {
    // `spoac plan … | head -1` where head is gone before the plan is printed:
    // the read end of stdout is closed before the planner writes.
    let mut child = Command::new(env!("CARGO_BIN_EXE_spoac"))
        .arg("plan")
        .args(["--pks", &fixture("domain.pks"), &fixture("task-cup1-applejuice.pks"), "--optimal"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("spoac runs");
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_eq!(out.status.code(), Some(0), "{stderr}");
}

#[test]
fn a_contingent_plan_is_counted_per_branch() {
    let dir = std::env::temp_dir().join(format!("spoac-plan-branches-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let domain = dir.join("cups.pks");
    let task = dir.join("thirsty.pks");
    std::fs::write(
        &domain,
        "action look(?c)\npre: K(isCup(?c)) & !Kw(full(?c))\neff: add(Kw, full(?c))\n\
         action drink(?c)\npre: K(full(?c))\neff: add(Kf, satisfied)\n\
         action fill(?c)\npre: K(isCup(?c)) & K(!full(?c))\neff: add(Kf, full(?c))\n",
    )
    .unwrap();
    std::fs::write(&task, "init: K(isCup(c1))\ngoal: K(satisfied)\n").unwrap();
    let (code, out, err) = spoac(&["--pks", domain.to_str().unwrap(), task.to_str().unwrap(), "--optimal"]);
    assert_eq!(code, 0, "{out}{err}");
    assert!(out.contains("; branches = 1, leaves = 2, longest = 3, shortest = 2, steps = 4"), "{out}");
    let (_, linear, _) = spoac(&["--pks", &fixture("domain.pks"), &fixture("task-cup1-applejuice.pks"), "--optimal"]);
    assert!(linear.contains("; branches = 0, leaves = 1, longest = 11, shortest = 11, steps = 11"), "{linear}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn anytime_prints_the_improved_plan_and_its_costs_and_refuses_optimal() {
    let dir = format!("{}/driverlog", bench());
    let (domain, problem) = (format!("{dir}/domain.pddl"), format!("{dir}/p02.pddl"));
    let (code, out, err) = spoac(&[&domain, &problem, "--anytime", "--validate"]);
    assert_eq!(code, 0, "{out}{err}");
    assert!(out.contains("; anytime: plans of cost 24, 21, 20, 19 (the last proved optimal)"), "{out}");
    assert!(out.contains("; cost = 19") && out.contains("; validation: valid, cost 19"), "{out}");
    assert_eq!(out.lines().filter(|l| l.starts_with('(')).count(), 19, "{out}");
    // Control: without --anytime the greedy plan stands, and says nothing of restarts.
    let (_, greedy, _) = spoac(&[&domain, &problem]);
    assert!(greedy.contains("; cost = 24") && !greedy.contains("anytime"), "{greedy}");
    // An optimal search has nothing to improve: both together are bad input, named.
    let (code, out, err) = spoac(&[&domain, &problem, "--anytime", "--optimal"]);
    assert_eq!(code, 2, "{out}{err}");
    assert!(err.contains("--anytime") && err.contains("--optimal"), "{err}");
}
