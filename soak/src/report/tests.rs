use super::*;
use crate::ledger::LedgerCounts;
use crate::metrics::ProcSample;
use crate::record::{FaultRecord, HostStall, ProcPoint, Records, ShmPoint, StatsPoint, TaskOutcome, TaskRecord};

fn records() -> Records {
    let mut r = Records::default();
    for t in 0..1200 {
        let t_s = f64::from(t);
        r.processes.push(ProcPoint {
            t_s,
            name: "sim",
            sample: ProcSample {
                pid: 7,
                rss_kib: 40_000 + (t as u64 % 3),
                rss_anon_kib: 9_000,
                fds: 20,
                threads: 4,
                cpu_s: 0.0,
                stopped: false,
            },
        });
        // A leak: 10 MiB over 20 minutes.
        r.processes.push(ProcPoint {
            t_s,
            name: "planner",
            sample: ProcSample {
                pid: 8,
                rss_kib: 20_000 + t as u64 * 8,
                rss_anon_kib: 5_000 + t as u64 * 8,
                fds: 12,
                threads: 2,
                cpu_s: 0.0,
                stopped: false,
            },
        });
        r.shm.push(ShmPoint { t_s, files: 30, bytes: 8 << 20, fs_used_bytes: 9 << 20 });
        r.stats.push(StatsPoint {
            t_s,
            ticks: t as u64 * 30,
            missed: u64::from(t == 500),
            excused: false,
            allocations: 0,
            overruns: 0,
            lateness_ns: [50_000, 900_000, 5_000_000, 20_000_000],
            tick_ns_p99: 1_000_000,
            lateness_buckets: {
                let mut b = [0; spoac_ipc_schema::LATENESS_BUCKETS];
                b[5] = 29;
                b[10] = 1;
                b
            },
        });
    }
    r.tasks.push(TaskRecord {
        index: 0,
        variant: "cups=1".into(),
        goal: "make-drink".into(),
        formula: "K(x)".into(),
        started_s: 5.0,
        ended_s: 130.0,
        outcome: TaskOutcome::Achieved,
        reason: None,
        reason_reported: false,
        replans: 0,
        oac_failures: vec![],
        faults: vec![],
        recording: None,
    });
    r.tasks.push(TaskRecord {
        index: 1,
        variant: "cups=2,stacked".into(),
        goal: "bring-two-cups".into(),
        formula: "K(y)".into(),
        started_s: 135.0,
        ended_s: 600.0,
        outcome: TaskOutcome::Failed,
        reason: Some("timed out".into()),
        reason_reported: false,
        replans: 0,
        oac_failures: vec![],
        faults: vec![],
        recording: None,
    });
    r.faults.push(FaultRecord {
        index: 0,
        kind: "stop:sim".into(),
        planned_s: 499.0,
        injected_s: Some(499.5),
        detail: "SIGSTOP for 2 s".into(),
        window_s: Some((499.5, 503.5)),
        recovered_s: None,
    });
    r
}

#[test]
fn verdicts_find_the_leak_the_unreasoned_failure_and_the_missed_deadline() {
    let mut r = records();
    let growth = growth_series(&r, 120.0);
    let t = totals(&r, LedgerCounts::default(), 1200.0, [1, 2, 3, 4]);
    let inv = invariants(&r, &t, &[], &growth);
    let verdict = |name: &str| inv.iter().find(|i| i.name == name).unwrap().verdict;
    assert_eq!(verdict("rss-flat"), Verdict::Fail, "{inv:#?}");
    // The soak's own process may grow: it keeps the records.
    r.processes.retain(|p| p.name != "planner");
    for p in r.processes.clone().iter().filter(|p| p.name == "sim") {
        let mut soak = *p;
        soak.name = "soak";
        soak.sample.rss_kib = 20_000 + soak.t_s as u64 * 8;
        r.processes.push(soak);
    }
    let soak_growth = growth_series(&r, 120.0);
    let t2 = totals(&r, LedgerCounts::default(), 1200.0, [1, 2, 3, 4]);
    let inv2 = invariants(&r, &t2, &[], &soak_growth);
    assert_eq!(inv2.iter().find(|i| i.name == "rss-flat").unwrap().verdict, Verdict::Pass, "{inv2:#?}");
    let mut r = records();
    assert!(inv.iter().find(|i| i.name == "rss-flat").unwrap().detail.contains("planner"));
    assert_eq!(verdict("fds-flat"), Verdict::Pass);
    assert_eq!(verdict("shm-flat"), Verdict::Pass);
    assert_eq!(verdict("task-reasons"), Verdict::Fail);
    assert_eq!(verdict("deadlines"), Verdict::Fail, "the stats were not marked excused");
    assert_eq!(verdict("oac-once"), Verdict::Pass);
    assert_eq!(verdict("loop-allocations"), Verdict::Pass);
    assert!(r.in_stall_window(499.0, 500.0) && !r.in_stall_window(504.0, 505.0));
    // Marked as excused (as the driver does when the interval overlaps the window), it passes.
    r.stats[500].excused = true;
    let t = totals(&r, LedgerCounts::default(), 1200.0, [1, 2, 3, 4]);
    assert_eq!(t.unexcused_missed_deadlines, 0);
}

#[test]
fn a_short_run_is_inconclusive_on_growth() {
    let mut r = records();
    r.processes.retain(|p| p.t_s < 200.0);
    r.shm.retain(|p| p.t_s < 200.0);
    let growth = growth_series(&r, 120.0);
    assert!(growth.iter().all(|g| g.growth.verdict == Verdict::Inconclusive));
    let t = totals(&r, LedgerCounts::default(), 200.0, [0; 4]);
    let inv = invariants(&r, &t, &[], &growth);
    assert_eq!(inv.iter().find(|i| i.name == "rss-flat").unwrap().verdict, Verdict::Inconclusive);
}

#[test]
fn the_report_and_plots_render() {
    let mut r = records();
    // The machine stalled just before the missed deadline at 500 s, and once at 900 s.
    r.probe_threads = (2, 2);
    r.host_stalls.push(HostStall { t_s: 499.4, cpu: 1, late_ms: 41.0 });
    r.host_stalls.push(HostStall { t_s: 900.0, cpu: 0, late_ms: 12.5 });
    let growth = growth_series(&r, 120.0);
    let t = totals(&r, LedgerCounts::default(), 1200.0, [1, 2, 3, 4]);
    assert_eq!((t.host_stalls, t.host_stall_max_ms, t.unexcused_misses_in_host_stalls), (2, 41.0, 1));
    let inv = invariants(&r, &t, &[], &growth);
    let windows = r.windows(300.0, 1200.0);
    assert_eq!(windows.len(), 4);
    assert_eq!(windows[0].achieved, 1);
    assert_eq!(windows[1].missed_deadlines + windows[2].missed_deadlines, 1);
    // Each sample: 29 wake-ups under 64 µs late, one under 2.048 ms: 1 in 30 is over the p99.
    assert_eq!(windows[0].window_lateness_us, [64.0, 2048.0, 2048.0, 2048.0]);
    assert_eq!(windows[0].lateness_us, [50.0, 900.0, 5000.0, 20000.0], "since start, as published");
    let info = RunInfo {
        command: "spoac soak --duration 20m".into(),
        group: "g".into(),
        seed: 1,
        duration_s: 1200.0,
        window_s: 300.0,
        warmup_s: 120.0,
        faults: "every=60s".into(),
        host: "2 cores".into(),
        realtime: Some(false),
        started_unix_ms: 0,
        clock: "wall".into(),
        wall_s: 0.0,
    };
    let md = markdown(&info, &r, &t, &inv, &growth, &windows, &[("rss.svg", "RSS")]);
    assert!(md.contains("| rss-flat | **FAIL** |"), "{md}");
    assert!(md.contains("![RSS](rss.svg)"));
    assert!(md.contains("| 499.4 | 1 | 41.0 | yes (1) |"), "{md}");
    assert!(md.contains("| 900.0 | 0 | 12.5 | no |"), "{md}");
    assert!(md.contains("1 of the 1 missed deadlines outside injected windows fell in a second with one"), "{md}");
    assert!(md.contains("| 0–300 | 2 / 1 / 0 |"), "{md}");
    let svg = line_chart("t", "y", &[("a".into(), vec![(0.0, 1.0), (10.0, 2.0)])], &[(5.0, "kill<sim>".into())]);
    assert!(svg.starts_with("<svg") && svg.contains("kill&lt;sim&gt;") && svg.trim_end().ends_with("</svg>"));
    let empty = line_chart("t", "y", &[], &[]);
    assert!(empty.contains("</svg>"));
    let json = summary_json(&info, &t, &inv, &growth);
    assert_eq!(json["ok"], false);
    assert!(json["invariants"].as_array().unwrap().iter().any(|i| i["name"] == "oac-once" && i["verdict"] == "pass"));
}
