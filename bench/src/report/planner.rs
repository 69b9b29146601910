//! The planner benchmark's section: make-drink optimal against satisficing, the
//! IPC instances, and the Fast Downward comparison when it ran.

use serde_json::{Value, json};
use spoac_plot::distribution_plot;

use super::{Section, curve, ratio_json, summary_json, table_header, table_row};
use crate::planner::{PlannerResults, TaskTiming};
use crate::stats::times;

fn mode_name(mode: spoac_planner::SearchMode) -> &'static str {
    match mode {
        spoac_planner::SearchMode::Optimal => "optimal",
        spoac_planner::SearchMode::Satisficing => "satisficing",
        spoac_planner::SearchMode::Anytime => "anytime",
    }
}

fn timing_json(t: &TaskTiming) -> Value {
    json!({ "task": t.task, "mode": mode_name(t.mode), "plan_length": t.plan_length, "time_ns": summary_json(&t.latency.summary()) })
}

/// The planner benchmark's section.
pub fn planner_section(results: &PlannerResults) -> Section {
    let mut text = format!(
        "spoac bench planner: {} runs per make-drink task and mode (compile + ground + search, parse excluded)\n\n",
        results.runs
    );
    text.push_str(&format!(
        "{:<28} {:<11} {:>4} {:>6} | {:>9} {:>9} {:>9} {:>9} {:>9} (µs) | {:>11}\n",
        "task", "mode", "len", "n", "p50", "p90", "p99", "p99.9", "max", "÷ satisf."
    ));
    let mut markdown = String::from(
        "Make-drink tasks (thesis 5.4, `planner/fixtures/armar3/`), optimal A* against greedy best-first \
         (satisficing) on the same task in the same run. Times include compiling, grounding and search; \
         parsing is excluded.\n\n",
    );
    markdown.push_str(&table_header(&["task", "mode", "plan length"], &["÷ satisficing p50"]));
    let mut curves = Vec::new();
    let mut make_drink = Vec::new();
    for (optimal, satisficing) in &results.make_drink {
        let ratio = optimal.latency.summary().ratio_to(&satisficing.latency.summary());
        for (t, r) in [(optimal, times(ratio.p50)), (satisficing, "1.00×".to_owned())] {
            let s = t.latency.summary();
            text.push_str(&format!(
                "{:<28} {:<11} {:>4} {:>6} | {} (µs) | {:>11}\n",
                t.task,
                mode_name(t.mode),
                t.plan_length,
                s.count,
                s.micros_row(),
                r
            ));
            markdown.push_str(&table_row(
                &[t.task.clone(), mode_name(t.mode).into(), t.plan_length.to_string()],
                &s,
                &[r],
            ));
        }
        curves.push(curve(format!("{} optimal", optimal.task), &optimal.latency, false));
        make_drink.push(json!({
            "optimal": timing_json(optimal),
            "satisficing": timing_json(satisficing),
            "ratio_optimal_vs_satisficing": ratio_json(Some(ratio)),
        }));
    }
    if !results.ipc.is_empty() {
        text.push_str("\nIPC instances (in process):\n");
        markdown.push_str("\nIPC instances, in process:\n\n");
        markdown.push_str(&table_header(&["instance", "mode", "plan length"], &[]));
    }
    for t in &results.ipc {
        let s = t.latency.summary();
        text.push_str(&format!(
            "{:<28} {:<11} {:>4} {:>6} | {} (µs)\n",
            t.task,
            mode_name(t.mode),
            t.plan_length,
            s.count,
            s.micros_row()
        ));
        markdown.push_str(&table_row(&[t.task.clone(), mode_name(t.mode).into(), t.plan_length.to_string()], &s, &[]));
    }
    if let Some(note) = &results.ipc_note {
        text.push_str(&format!("note: {note}\n"));
        markdown.push_str(&format!("\nNote: {note}\n"));
    }
    match &results.fd {
        Some(fd) => {
            text.push_str(&format!("\nFast Downward comparison ({}):\n{}\n", fd.command, fd.summary));
            markdown.push_str(&format!(
                "\nFast Downward comparison (`{}`{}):\n\n```text\n{}\n```\n",
                fd.command,
                if fd.success { "" } else { ", FAILED" },
                fd.summary
            ));
        }
        None => markdown.push_str(
            "\nThe Fast Downward comparison on the whole IPC set is opt-in: `spoac bench planner --fd` \
             (runs `scripts/planner-vs-fd.py`, which needs a venv and a release build).\n",
        ),
    }
    let plot = distribution_plot("make-drink planning time (optimal)", &curves);
    Section {
        title: "Planner".into(),
        text,
        markdown,
        json: json!({
            "bench": "planner",
            "runs": results.runs,
            "make_drink": make_drink,
            "ipc": results.ipc.iter().map(timing_json).collect::<Vec<_>>(),
            "ipc_note": results.ipc_note,
            "fast_downward": results.fd.as_ref().map(|fd| json!({ "command": fd.command, "success": fd.success, "summary": fd.summary })),
        }),
        plots: vec![("planner.svg".to_owned(), plot.render())],
    }
}
