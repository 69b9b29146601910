//! The soak's SVG plots: resident memory, descriptors, shared memory, wake-up
//! lateness and the task count over the run, fault injections marked. The charts
//! themselves are [`spoac_plot::time_series`].

use std::collections::BTreeMap;
use std::path::Path;

use super::mib;
use crate::record::{Records, StatsPoint, TaskOutcome};

/// Stats samples (one a second) per point of the lateness plot.
pub const LATENESS_PLOT_SAMPLES: usize = 10;

/// A line chart over time as SVG: `series` are (label, points); `markers`
/// vertical lines at x with a label.
pub fn line_chart(
    title: &str,
    y_label: &str,
    series: &[(String, Vec<(f64, f64)>)],
    markers: &[(f64, String)],
) -> String {
    spoac_plot::time_series(title, y_label, series, markers).render()
}

/// Writes the plots into `dir`; returns (file, title) pairs.
pub fn write_plots(dir: &Path, records: &Records) -> std::io::Result<Vec<(&'static str, &'static str)>> {
    let markers: Vec<(f64, String)> =
        records.faults.iter().filter_map(|f| f.injected_s.map(|t| (t, format!("{} {}", f.kind, f.detail)))).collect();
    type Series = Vec<(f64, f64)>;
    let mut by_process: BTreeMap<String, (Series, Series)> = BTreeMap::new();
    for p in &records.processes {
        let entry = by_process.entry(p.name.to_owned()).or_default();
        entry.0.push((p.t_s, mib(p.sample.rss_kib)));
        entry.1.push((p.t_s, f64::from(p.sample.fds)));
    }
    let rss: Vec<(String, Vec<(f64, f64)>)> = by_process.iter().map(|(n, (r, _))| (n.clone(), r.clone())).collect();
    let fds: Vec<(String, Vec<(f64, f64)>)> = by_process.iter().map(|(n, (_, f))| (n.clone(), f.clone())).collect();
    let shm = vec![
        ("group MiB".to_owned(), records.shm.iter().map(|s| (s.t_s, s.bytes as f64 / 1048576.0)).collect()),
        ("group files".to_owned(), records.shm.iter().map(|s| (s.t_s, f64::from(s.files))).collect()),
    ];
    // Per 10-s interval: the interval's own wake-ups (bucket upper bounds).
    let mut intervals: Vec<(f64, [f64; 4])> = Vec::new();
    for chunk in records.stats.chunks(LATENESS_PLOT_SAMPLES) {
        let samples: Vec<&StatsPoint> = chunk.iter().collect();
        if let Some(last) = chunk.last() {
            intervals.push((last.t_s, crate::record::window_lateness_us(&samples)));
        }
    }
    let ms = |i: usize| -> Vec<(f64, f64)> { intervals.iter().map(|(t, l)| (*t, l[i] / 1e3)).collect() };
    let lateness = vec![("p50".to_owned(), ms(0)), ("p99".to_owned(), ms(1)), ("max".to_owned(), ms(3))];
    let cumulative = |f: &dyn Fn(&crate::record::TaskRecord) -> bool| {
        // A step line: the count jumps when a task ends.
        let mut n = 0.0;
        let mut pts = vec![(0.0, 0.0)];
        for t in records.tasks.iter().filter(|t| f(t)) {
            pts.push((t.ended_s, n));
            n += 1.0;
            pts.push((t.ended_s, n));
        }
        pts
    };
    let achieved = cumulative(&|t| t.outcome == TaskOutcome::Achieved);
    let failed = cumulative(&|t| t.outcome == TaskOutcome::Failed);
    let mut missed = vec![(0.0, 0.0)];
    let mut n = 0.0;
    for s in records.stats.iter().filter(|s| s.missed > 0) {
        missed.push((s.t_s, n));
        n += s.missed as f64;
        missed.push((s.t_s, n));
    }
    if let Some(last) = records.stats.last() {
        missed.push((last.t_s, n));
    }
    let tasks = vec![
        ("tasks achieved".to_owned(), achieved),
        ("tasks failed".to_owned(), failed),
        ("missed deadlines".to_owned(), missed),
    ];
    let plots = [
        ("rss.svg", "Resident memory per process (MiB)", "RSS (MiB)", rss),
        ("fds.svg", "Open file descriptors per process", "fds", fds),
        ("shm.svg", "The group's shared memory in /dev/shm", "MiB / files", shm),
        ("lateness.svg", "Executive wake-up lateness per 10 s (ms, bucket upper bounds)", "ms", lateness),
        ("tasks.svg", "Tasks and missed deadlines (cumulative)", "count", tasks),
    ];
    let mut written = Vec::new();
    for (file, title, y, series) in plots {
        std::fs::write(dir.join(file), line_chart(title, y, &series, &markers))?;
        written.push((file, title));
    }
    Ok(written)
}
