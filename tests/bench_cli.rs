//! `spoac bench`: every benchmark runs across real processes with tiny sample
//! counts and reports full percentiles and ratios in JSON; `--out` writes the
//! Markdown report, report.json and SVG plots; bad arguments are refused with a
//! message naming the option and the value. No test asserts a time.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;

/// Guard against a hung benchmark: fail loudly instead of blocking CI.
const HANG_GUARD: Duration = Duration::from_secs(240);

struct Run {
    code: i32,
    stdout: String,
    stderr: String,
}

fn spoac(args: &[&str]) -> Run {
    let mut child = Command::new(env!("CARGO_BIN_EXE_spoac"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spoac runs");
    let (mut stdout, mut stderr) = (child.stdout.take().unwrap(), child.stderr.take().unwrap());
    let out = std::thread::spawn(move || {
        let mut s = String::new();
        std::io::Read::read_to_string(&mut stdout, &mut s).ok();
        s
    });
    let err = std::thread::spawn(move || {
        let mut s = String::new();
        std::io::Read::read_to_string(&mut stderr, &mut s).ok();
        s
    });
    let start = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if start.elapsed() > HANG_GUARD {
            let _ = child.kill();
            let _ = child.wait();
            panic!("spoac {} hung for {HANG_GUARD:?}", args.join(" "));
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    Run { code: status.code().unwrap_or(-1), stdout: out.join().unwrap(), stderr: err.join().unwrap() }
}

fn json_of(run: &Run, args: &str) -> Value {
    assert_eq!(run.code, 0, "spoac {args} failed:\n{}\n{}", run.stdout, run.stderr);
    serde_json::from_str(run.stdout.trim()).unwrap_or_else(|e| panic!("not JSON ({e}):\n{}", run.stdout))
}

fn out_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("spoac-bench-test-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// p50 ≤ p90 ≤ p99 ≤ p99.9 ≤ max, min > 0, and `count` samples.
fn assert_percentiles(figures: &Value, count: u64, what: &str) {
    let f = |key: &str| figures[key].as_u64().unwrap_or_else(|| panic!("{what}: no {key} in {figures}"));
    assert_eq!(f("count"), count, "{what}: {figures}");
    assert!(f("min") > 0, "{what}: {figures}");
    let ordered = [f("min"), f("p50"), f("p90"), f("p99"), f("p999"), f("max")];
    assert!(ordered.windows(2).all(|w| w[0] <= w[1]), "{what}: percentiles out of order: {figures}");
}

fn assert_svg(path: &Path) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(text.starts_with("<svg") && text.trim_end().ends_with("</svg>"), "{} is not an SVG", path.display());
    assert!(text.contains("<polyline"), "{} has no lines", path.display());
}

#[test]
fn transport_reports_every_cell_with_ordered_percentiles_ratios_and_targets() {
    let dir = out_dir("transport");
    let dir_arg = dir.to_string_lossy().into_owned();
    let args = [
        "bench",
        "transport",
        "--sizes",
        "64,snapshot,empty-snapshot",
        "--samples",
        "60",
        "--event-samples",
        "20",
        "--warmup",
        "5",
        "--event-gap-us",
        "50",
        "--format",
        "json",
        "--out",
        &dir_arg,
    ];
    let report = json_of(&spoac(&args), &args.join(" "));
    let transport = &report["transport"];
    let cells = transport["cells"].as_array().expect("cells");
    // 4 paths busy + 3 event (the raw service has no event) for each of 3 sizes.
    assert_eq!(cells.len(), 21, "{transport}");
    for cell in cells {
        let what = format!("{} {} {}", cell["path"], cell["mode"], cell["size"]);
        let samples = if cell["mode"] == "busy" { 60 } else { 20 };
        assert_percentiles(&cell["latency_ns"], samples, &what);
        assert!(cell["wire_bytes"].as_u64().unwrap() > 0, "{what}");
        if cell["path"] == "iceoryx2" {
            assert!(cell["ratio_vs_uds"]["p50"].as_f64().unwrap() > 0.0, "{what}: {cell}");
            assert!(cell["ratio_vs_crossbeam"]["p50"].as_f64().unwrap() > 0.0, "{what}: {cell}");
        }
        if cell["path"] == "uds" {
            assert!(cell["ratio_vs_uds"].is_null(), "a baseline has no ratio to itself: {cell}");
        }
    }
    let snapshot = cells.iter().find(|c| c["path"] == "iceoryx2" && c["size"] == "snapshot").unwrap();
    assert_eq!(snapshot["payload_bytes"].as_u64().unwrap() as usize, size_of::<spoac_ipc_schema::StmSnapshot>());
    let targets = transport["targets"].as_array().expect("targets");
    assert_eq!(targets.len(), 5, "{transport}");
    assert!(
        targets.iter().all(|t| t["met"].is_boolean() && t["value"].as_f64().is_some_and(|v| v > 0.0)),
        "{targets:?}"
    );
    assert!(report["machine"]["nproc"].as_u64().unwrap() >= 1);
    assert!(!report["machine"]["kernel"].as_str().unwrap().is_empty());

    let markdown = std::fs::read_to_string(dir.join("report.md")).expect("report.md");
    assert!(markdown.contains("Transport: one-way latency") && markdown.contains("p99.9"), "{markdown}");
    assert!(markdown.contains("transport-snapshot.svg") && markdown.contains("nproc"), "{markdown}");
    let written: Value = serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap()).unwrap();
    assert_eq!(written["transport"]["cells"].as_array().unwrap().len(), 21);
    assert!(markdown.contains("size check"), "{markdown}");
    for plot in ["transport-64.svg", "transport-snapshot.svg", "transport-size.svg"] {
        assert_svg(&dir.join(plot));
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn transport_text_output_prints_the_target_table() {
    let run = spoac(&[
        "bench",
        "transport",
        "--paths",
        "iceoryx2,crossbeam",
        "--modes",
        "busy",
        "--sizes",
        "64",
        "--samples",
        "30",
        "--warmup",
        "3",
    ]);
    assert_eq!(run.code, 0, "{}\n{}", run.stdout, run.stderr);
    assert!(run.stdout.contains("p99.9") && run.stdout.contains("targets"), "{}", run.stdout);
    // The targets about the snapshot cannot be judged without the snapshot cells.
    assert!(run.stdout.contains("not measured"), "{}", run.stdout);
}

/// Regression: with --realtime the crossbeam sender thread inherited the spinning
/// receiver's CPU and SCHED_FIFO priority and never ran (10 s timeout). Where
/// SCHED_FIFO is not granted this is an ordinary run.
#[test]
fn realtime_transport_run_finishes_with_an_in_process_sender() {
    let args = [
        "bench",
        "transport",
        "--paths",
        "crossbeam,iceoryx2",
        "--modes",
        "busy",
        "--sizes",
        "64",
        "--samples",
        "30",
        "--warmup",
        "3",
        "--realtime",
        "--format",
        "json",
    ];
    let report = json_of(&spoac(&args), &args.join(" "));
    for cell in report["transport"]["cells"].as_array().unwrap() {
        assert_percentiles(&cell["latency_ns"], 30, &cell["path"].to_string());
    }
}

#[test]
fn rpc_round_trips_reach_real_ltm_and_planner_processes() {
    let args =
        ["bench", "rpc", "--requests", "30", "--planner-requests", "30", "--rpc-warmup", "3", "--format", "json"];
    let report = json_of(&spoac(&args), &args.join(" "));
    let services = report["rpc"]["services"].as_array().expect("services");
    let names: Vec<&str> = services.iter().map(|s| s["service"].as_str().unwrap()).collect();
    assert_eq!(names, ["getActionConfig", "PlannerInfo"]);
    for service in services {
        let paths = service["paths"].as_array().unwrap();
        assert_eq!(paths.len(), 2, "{service}");
        for path in paths {
            assert_percentiles(&path["round_trip_ns"], 30, &format!("{} {}", service["service"], path["transport"]));
        }
        assert!(paths[0]["ratio_vs_uds"]["p50"].as_f64().unwrap() > 0.0, "{service}");
    }
    let waits = report["rpc"]["timed_waits"].as_array().expect("timed_waits");
    assert_eq!(waits.len(), 4, "{waits:?}");
    for wait in waits {
        // A timed wait with nothing to wake it never returns before its timeout.
        let timeout = wait["timeout_ns"].as_u64().unwrap();
        assert!(wait["slept_ns"]["min"].as_u64().unwrap() >= timeout, "{wait}");
    }
}

#[test]
fn loop_bench_reports_the_executive_beside_the_baseline_and_plots_lateness() {
    let dir = out_dir("loop");
    let dir_arg = dir.to_string_lossy().into_owned();
    let args = ["bench", "loop", "--ticks", "45", "--no-plan", "--format", "json", "--out", &dir_arg];
    let report = json_of(&spoac(&args), &args.join(" "));
    let phase = &report["loop"]["phases"][0];
    assert_eq!(phase["phase"], "idle", "{phase}");
    assert_eq!(phase["executive"]["ticks"].as_u64(), Some(45), "{phase}");
    assert_percentiles(&phase["baseline_timer_lateness_ns"], 45, "baseline");
    assert!(phase["snapshots_observed"].as_u64().unwrap() > 0, "the snapshot reader saw nothing: {phase}");
    assert!(phase["lateness_ratio_vs_baseline"]["p50"].is_number(), "{phase}");
    assert_svg(&dir.join("loop-idle-lateness.svg"));
    assert_svg(&dir.join("loop-idle-distribution.svg"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn snapshot_paths_bench_compares_the_copy_with_the_snapshot_written_in_place() {
    let args = ["bench", "loop", "--snapshot-paths", "--rounds", "1", "--ticks", "45", "--no-plan", "--format", "json"];
    let report = json_of(&spoac(&args), &args.join(" "));
    let section = &report["loop-snapshot-paths"];
    let phases = section["phases"].as_array().unwrap_or_else(|| panic!("no phases: {report}"));
    assert_eq!(phases.iter().map(|p| p["path"].as_str().unwrap()).collect::<Vec<_>>(), ["copy", "in-place"]);
    assert_eq!(section["copy"]["snapshots"]["copied"], 45, "{section}");
    assert_eq!(section["copy"]["snapshots"]["in_place"], 0, "{section}");
    assert_eq!(section["in_place"]["snapshots"]["in_place"], 45, "{section}");
    assert_eq!(section["in_place"]["snapshots"]["copied"], 0, "{section}");
    assert_eq!(section["in_place"]["loop_allocations"], 0, "{section}");
    for key in ["tick_p50", "tick_p99", "delivery_p50", "io_cpu_per_tick"] {
        assert!(section["ratio_in_place_to_copy"][key].as_f64().is_some_and(|r| r > 0.0), "{key}: {section}");
    }
}

#[test]
fn planner_bench_times_every_make_drink_task_in_both_modes() {
    let args = ["bench", "planner", "--runs", "3", "--ipc-runs", "1", "--format", "json"];
    let report = json_of(&spoac(&args), &args.join(" "));
    let tasks = report["planner"]["make_drink"].as_array().expect("make_drink");
    let lengths: Vec<u64> = tasks.iter().map(|t| t["optimal"]["plan_length"].as_u64().unwrap()).collect();
    assert_eq!(lengths, [11, 9, 6, 14]);
    for task in tasks {
        assert_percentiles(&task["optimal"]["time_ns"], 3, "optimal");
        assert_percentiles(&task["satisficing"]["time_ns"], 3, "satisficing");
        assert!(task["ratio_optimal_vs_satisficing"]["p50"].as_f64().unwrap() > 0.0);
    }
}

#[test]
fn malformed_arguments_name_the_option_and_the_value() {
    for (args, expected) in [
        (vec!["bench", "transport", "--sizes", "64,100"], ["--sizes", "\"100\""]),
        (vec!["bench", "transport", "--paths", "iceoryx2,zmq"], ["--paths", "\"zmq\""]),
        (vec!["bench", "transport", "--modes", "spin"], ["--modes", "\"spin\""]),
        (vec!["bench", "transport", "--sizes", ","], ["--sizes", "empty"]),
        (vec!["bench", "transport", "--samples", "0"], ["--samples", "at least 1"]),
        (vec!["bench", "transport", "--format", "xml"], ["--format", "xml"]),
        (vec!["bench", "loop", "--ticks", "0"], ["--ticks", "at least 1"]),
        (vec!["bench", "loop", "--snapshot-paths", "--rounds", "0"], ["--rounds", "at least 1"]),
        (vec!["bench", "loop", "--snapshot-paths", "--record"], ["--snapshot-paths", "--record"]),
    ] {
        let run = spoac(&args);
        assert_ne!(run.code, 0, "{args:?} was accepted");
        for needle in expected {
            assert!(run.stderr.contains(needle), "{args:?}: {needle:?} not in {}", run.stderr);
        }
    }
}
