//! Launch files with errors: `spoac up` names every problem (file:line:col, key)
//! and starts nothing; `spoac validate` checks launch files the same way.

mod group_support;

use std::time::Duration;

use group_support::{ipc_files_of_group, processes_of_group, run, run_base, unique_group};

fn write(name: &str, text: &str) -> std::path::PathBuf {
    let dir = run_base();
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn a_launch_file_with_errors_starts_nothing_and_names_every_problem() {
    let group = unique_group("badlaunch");
    let file = write(
        "bad.toml",
        &format!(
            "[group]\nname = \"{group}\"\nscenario = \"make-drink\"\ncolour = \"red\"\n\n\
             [[process]]\nname = \"ltm\"\nrole = \"ltm\"\nready = \"ltm ready\"\n\n\
             [[process]]\nname = \"arm\"\nrole = \"robot-arm\"\n\n\
             [[process]]\nname = \"ltm\"\nrole = \"planner\"\nrestart = \"sometimes\"\n"
        ),
    );
    let f = file.display().to_string();
    let out = run(&["up", &f], Duration::from_secs(30));
    assert_eq!(out.status.code(), Some(2), "stdout:\n{}\nstderr:\n{}", out.stdout, out.stderr);
    for expected in [
        format!("{f}:4:1: group.colour: unknown key `colour`"),
        format!(
            "{f}:13:8: process[2].role: unknown role \"robot-arm\"; expected one of record, ltm, sim, executive, planner"
        ),
        format!("{f}:16:8: process[3].name: duplicate process name \"ltm\" (first used at line 7)"),
        format!(
            "{f}:18:11: process[3].restart: unknown restart policy \"sometimes\"; expected never, on-failure or always"
        ),
        "nothing started: the launch file has 4 problem(s)".to_owned(),
    ] {
        assert!(out.stderr.contains(&expected), "missing {expected:?} in:\n{}", out.stderr);
    }
    // Nothing was started: no process, no run directory, nothing in shared memory.
    assert_eq!(processes_of_group(&group), Vec::<u32>::new());
    assert!(!run_base().join(&group).exists(), "a run directory was created for a bad launch file");
    assert_eq!(ipc_files_of_group(&group), Vec::<std::path::PathBuf>::new());
    let _ = std::fs::remove_file(file);
    let _ = std::fs::remove_dir(run_base()); // the last test to finish removes it
}

#[test]
fn role_arguments_and_the_scenario_are_checked_before_anything_starts() {
    let group = unique_group("badargs");
    let file = write(
        "badargs.toml",
        &format!(
            "[group]\nname = \"{group}\"\nscenario = \"make-lunch\"\n\n\
             [[process]]\nname = \"ltm\"\nrole = \"ltm\"\n\n\
             [[process]]\nname = \"planner\"\nrole = \"planner\"\nargs = [\"--polcy\", \"equal\"]\n"
        ),
    );
    let f = file.display().to_string();
    let out = run(&["up", &f], Duration::from_secs(30));
    assert_eq!(out.status.code(), Some(2), "{}", out.stderr);
    assert!(
        out.stderr.contains(&format!("{f}:12:8: process[2].args: spoac planner does not accept these arguments"))
            && out.stderr.contains("--polcy"),
        "{}",
        out.stderr
    );
    assert!(
        out.stderr.contains(&format!("{f}:3:12: group.scenario: scenario \"make-lunch\" is not in the library")),
        "{}",
        out.stderr
    );
    assert_eq!(processes_of_group(&group), Vec::<u32>::new());
    let _ = std::fs::remove_file(file);
    let _ = std::fs::remove_dir(run_base());
}

#[test]
fn validate_checks_the_shipped_and_a_broken_launch_file() {
    let shipped = concat!(env!("CARGO_MANIFEST_DIR"), "/launch/default.toml");
    let out = run(&["validate", shipped], Duration::from_secs(30));
    assert!(out.status.success(), "{}\n{}", out.stdout, out.stderr);
    assert!(out.stdout.contains("launch file OK: group default, scenario make-drink, 4 processes"), "{}", out.stdout);
    let shipped = concat!(env!("CARGO_MANIFEST_DIR"), "/launch/virtual.toml");
    let out = run(&["validate", shipped], Duration::from_secs(30));
    assert!(out.status.success(), "{}\n{}", out.stdout, out.stderr);
    assert!(out.stdout.contains("launch file OK: group virtual, scenario make-drink, 4 processes"), "{}", out.stdout);

    let file = write("syntax.toml", "[group]\nname = \"g\nscenario = \"make-drink\"\n");
    let f = file.display().to_string();
    let out = run(&["validate", &f], Duration::from_secs(30));
    assert_eq!(out.status.code(), Some(1));
    assert!(out.stdout.starts_with(&format!("{f}:2:")) && out.stdout.contains("TOML syntax"), "{}", out.stdout);

    let out = run(&["up", "/nonexistent/launch.toml"], Duration::from_secs(30));
    assert_eq!(out.status.code(), Some(2));
    assert!(out.stderr.contains("/nonexistent/launch.toml:1:1: cannot read the launch file"), "{}", out.stderr);
    let _ = std::fs::remove_file(file);
    let _ = std::fs::remove_dir(run_base()); // the last test to finish removes it
}
