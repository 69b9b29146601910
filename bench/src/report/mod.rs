//! Benchmark output: a [`Section`] per benchmark (text for the terminal, a JSON
//! object with every figure and ratio, Markdown, SVG plots), gathered into a
//! [`Report`] that prints or writes `report.md`, `report.json` and the plots to a
//! directory.

use std::path::{Path, PathBuf};

use serde_json::{Value, json};

use spoac_plot::Curve;

use crate::machine::Machine;
use crate::stats::{Latency, Ratio, Summary, micros};

mod executive_loop;
mod planner;
mod rpc;
mod transport;

pub use executive_loop::loop_section;
pub use planner::planner_section;
pub use rpc::rpc_section;
pub use transport::transport_section;

/// The output of one benchmark.
#[derive(Debug, Clone)]
pub struct Section {
    /// Heading (`Transport: one-way latency`).
    pub title: String,
    /// Terminal text.
    pub text: String,
    /// Markdown body (without the heading).
    pub markdown: String,
    /// Every figure and ratio.
    pub json: Value,
    /// (file name, SVG document).
    pub plots: Vec<(String, String)>,
}

/// Several sections with the machine they ran on.
#[derive(Debug, Clone)]
pub struct Report {
    /// Where and under what load.
    pub machine: Machine,
    /// The benchmarks, in run order.
    pub sections: Vec<Section>,
}

impl Report {
    /// Every figure as one JSON object: `{"machine": …, "<key>": …}`.
    pub fn json(&self) -> Value {
        let mut object = serde_json::Map::new();
        object.insert("machine".into(), serde_json::to_value(&self.machine).unwrap_or(Value::Null));
        for section in &self.sections {
            let key = section.json.get("bench").and_then(Value::as_str).unwrap_or("section").to_owned();
            object.insert(key, section.json.clone());
        }
        Value::Object(object)
    }

    /// The Markdown report.
    pub fn markdown(&self) -> String {
        let mut out = String::from("# SPOAC latency benchmarks\n\n## Machine\n\n");
        out.push_str(&self.machine.markdown());
        for section in &self.sections {
            out.push_str(&format!("\n## {}\n\n{}\n", section.title, section.markdown.trim_end()));
            for (file, _) in &section.plots {
                out.push_str(&format!("\n![{file}]({file})\n"));
            }
        }
        out
    }

    /// Writes `report.md`, `report.json` and every plot into `dir` (created if
    /// missing); returns the files written.
    pub fn write(&self, dir: &Path) -> std::io::Result<Vec<PathBuf>> {
        std::fs::create_dir_all(dir)?;
        let mut written = Vec::new();
        let mut put = |name: &str, contents: &str| -> std::io::Result<()> {
            let path = dir.join(name);
            std::fs::write(&path, contents)?;
            written.push(path);
            Ok(())
        };
        put("report.md", &self.markdown())?;
        put("report.json", &(serde_json::to_string_pretty(&self.json()).unwrap_or_default() + "\n"))?;
        for section in &self.sections {
            for (file, svg) in &section.plots {
                put(file, svg)?;
            }
        }
        Ok(written)
    }
}

/// A summary as JSON (ns).
pub fn summary_json(summary: &Summary) -> Value {
    serde_json::to_value(summary).unwrap_or(Value::Null)
}

/// A ratio as JSON (NaN becomes null).
pub fn ratio_json(ratio: Option<Ratio>) -> Value {
    match ratio {
        Some(r) => {
            let f = |v: f64| if v.is_finite() { json!(v) } else { Value::Null };
            json!({ "p50": f(r.p50), "p90": f(r.p90), "p99": f(r.p99), "p999": f(r.p999), "max": f(r.max) })
        }
        None => Value::Null,
    }
}

/// The Markdown header of a percentile table with `extra` columns.
pub fn table_header(first: &[&str], extra: &[&str]) -> String {
    let columns: Vec<&str> = first
        .iter()
        .copied()
        .chain(["n", "p50 µs", "p90 µs", "p99 µs", "p99.9 µs", "max µs"])
        .chain(extra.iter().copied())
        .collect();
    format!("| {} |\n|{}|\n", columns.join(" | "), columns.iter().map(|_| "---").collect::<Vec<_>>().join("|"))
}

/// A Markdown table row of percentiles after `first` cells and before `extra`.
pub fn table_row(first: &[String], summary: &Summary, extra: &[String]) -> String {
    table_row_with(first, summary, extra, true)
}

/// [`table_row`], with the p90 cell shown as `—` when the source has none.
pub fn table_row_with(first: &[String], summary: &Summary, extra: &[String], has_p90: bool) -> String {
    let mut figures = [summary.p50, summary.p90, summary.p99, summary.p999, summary.max].map(micros);
    if !has_p90 {
        figures[1] = "—".to_owned();
    }
    let cells: Vec<String> = first
        .iter()
        .cloned()
        .chain(std::iter::once(summary.count.to_string()))
        .chain(figures)
        .chain(extra.iter().cloned())
        .collect();
    format!("| {} |\n", cells.join(" | "))
}

/// A distribution curve for [`distribution_plot`](spoac_plot::distribution_plot).
pub fn curve(name: String, latency: &Latency, dashed: bool) -> Curve {
    (name, latency.curve(), dashed)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_rows_have_as_many_cells_as_the_header() {
        let header = table_header(&["a", "b"], &["x"]);
        let mut latency = Latency::new();
        latency.record(1234);
        let row = table_row(&["1".into(), "2".into()], &latency.summary(), &["y".into()]);
        let count = |line: &str| line.matches('|').count();
        assert_eq!(count(header.lines().next().unwrap()), count(row.trim_end()));
    }

    #[test]
    fn ratios_that_are_undefined_become_null() {
        let r = Ratio { p50: 2.0, p90: f64::NAN, p99: 1.0, p999: 1.0, max: f64::INFINITY };
        let v = ratio_json(Some(r));
        assert_eq!(v["p50"], json!(2.0));
        assert!(v["p90"].is_null() && v["max"].is_null());
        assert!(ratio_json(None).is_null());
    }
}
