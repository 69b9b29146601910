//! `spoac bench link` (`spoac-link bench`): what it measures and prints, and
//! the options it refuses. The measurement needs root (network namespaces): CI
//! runs as root; elsewhere that test says it skipped and why. Nothing here
//! asserts how fast anything is.

mod common;

use std::process::Command;

fn bench(args: &[&str]) -> (bool, String) {
    let (link, _) = common::binaries();
    let output = Command::new(&link).arg("bench").args(args).output().expect("run spoac-link bench");
    let said = format!("{}{}", String::from_utf8_lossy(&output.stdout), String::from_utf8_lossy(&output.stderr));
    (output.status.success(), said)
}

/// The numbers of the line that starts with `path`: p50, p99, p99.9, max, lost.
fn row(said: &str, path: &str) -> Vec<f64> {
    let line = said.lines().find(|l| l.starts_with(path)).unwrap_or_else(|| panic!("no {path:?} row:\n{said}"));
    let numbers: Vec<f64> = line[path.len()..].split_whitespace().map(|f| f.parse().unwrap()).collect();
    assert_eq!(numbers.len(), 5, "{line}");
    numbers
}

#[test]
fn the_link_bench_measures_three_paths_and_their_ratios() {
    if common::hosts("bt", "the link bench test").is_none() {
        return;
    }
    let samples = 60;
    let (ok, said) = bench(&["--samples", &samples.to_string()]);
    assert!(ok, "{said}");
    assert!(said.contains(&format!("{samples} snapshots of")), "{said}");
    for path in ["same host (shared memory)", "across the link (two hosts)", "plain TCP, same bytes (two hosts)"] {
        let [p50, p99, p999, max, lost] = row(&said, path)[..] else { unreachable!() };
        assert!(p50 > 0.0 && p50 <= p99 && p99 <= p999 && p999 <= max, "{path}: {said}");
        assert!(lost < samples as f64, "{path}: most snapshots arrive: {said}");
    }
    let ratios = said.lines().find(|l| l.starts_with("link ÷ same host: p50 ")).expect("the ratios");
    assert!(ratios.contains("link ÷ plain TCP: p50 "), "{ratios}");
    let wire = said.lines().find(|l| l.starts_with("on the wire (robot → other host): link ")).expect("bytes/s");
    assert!(wire.contains("MB/s of snapshots"), "{wire}");
}

#[test]
fn the_link_bench_refuses_what_it_cannot_measure() {
    let (ok, said) = bench(&["--samples", "0"]);
    assert!(!ok && said.contains("--samples 0"), "{said}");
    let (ok, said) = bench(&["--rate", "5000"]);
    assert!(!ok && said.contains("--rate 5000"), "{said}");
    let (ok, said) = bench(&["--goals", "1", "--launch-dir", "/nonexistent/launch"]);
    assert!(!ok && said.contains("--launch-dir /nonexistent/launch: no robot.toml there"), "{said}");
    let (ok, said) = bench(&["--goals", "many"]);
    assert!(!ok && said.contains("--goals"), "{said}");
}
