//! Hand-written SVG line plots for SPOAC's benchmark and soak reports. No plotting
//! crate, no fonts: the viewer renders the text, and each plot is one
//! self-contained `<svg>` document.
//!
//! * [`Plot`] — a line plot: title, axis labels, a [`Scale`] per axis, optional
//!   fixed x ticks, [`Series`] of (x, y) points, and vertical markers (events such
//!   as injected faults). [`Plot::render`] draws it.
//! * [`distribution_plot`] — latency percentiles on a "nines" axis ([`nines`]):
//!   p0, p90, p99, p99.9 … equally spaced, latency on a log scale.
//! * [`time_series`] — values over a long run (seconds on x, from zero on y) with
//!   labelled markers; very long series are thinned.
//! * [`axis`] — the one tick and label implementation both use ([`nice_ticks`],
//!   [`tick_label`]); [`escape`] makes text safe inside SVG.
//!
//! ```
//! use spoac_plot::time_series;
//!
//! let rss = vec![("sim".to_owned(), vec![(0.0, 40.0), (60.0, 41.0)])];
//! let svg = time_series("RSS <MiB>", "MiB", &rss, &[(30.0, "kill:sim".into())]).render();
//! assert!(svg.starts_with("<svg") && svg.contains("RSS &lt;MiB&gt;") && svg.contains("kill:sim"));
//! ```

#![warn(missing_docs)]

pub mod axis;
mod render;

pub use axis::{Scale, log_ticks, nice_ticks, tick_label};
pub use render::{HEIGHT, PALETTE, WIDTH, escape};

/// One line.
#[derive(Debug, Clone, Default)]
pub struct Series {
    /// Legend text.
    pub name: String,
    /// (x, y) points in data units.
    pub points: Vec<(f64, f64)>,
    /// Dashed line.
    pub dashed: bool,
}

/// A line plot.
#[derive(Debug, Clone, Default)]
pub struct Plot {
    /// Title.
    pub title: String,
    /// X axis label.
    pub x_label: String,
    /// Y axis label.
    pub y_label: String,
    /// X scale.
    pub x_scale: Scale,
    /// Y scale.
    pub y_scale: Scale,
    /// Custom x ticks (value, label); empty = automatic.
    pub x_ticks: Vec<(f64, String)>,
    /// A linear y axis includes zero, so that a flat series looks flat.
    pub y_from_zero: bool,
    /// The lines.
    pub series: Vec<Series>,
    /// Vertical dashed lines at x, labelled (shown when hovered).
    pub markers: Vec<(f64, String)>,
}

/// Most points of one [`time_series`] line: about two per pixel of the plot.
pub const MAX_TIME_SERIES_POINTS: usize = 1500;

/// The x value of quantile `q` on a "nines" axis: 0 = p0, 1 = p90, 2 = p99, 3 = p99.9.
pub fn nines(q: f64) -> f64 {
    -(1.0 - q).max(1e-9).log10()
}

/// Ticks for a "nines" axis up to `decades`.
pub fn nines_ticks(decades: usize) -> Vec<(f64, String)> {
    let labels = ["p0", "p90", "p99", "p99.9", "p99.99", "p99.999"];
    (0..=decades.min(5)).map(|d| (d as f64, labels[d].to_owned())).collect()
}

/// A named percentile curve, (quantile, ns) points, dashed or not.
pub type Curve = (String, Vec<(f64, u64)>, bool);

/// A percentile-distribution plot of latency curves (ns) drawn in µs.
pub fn distribution_plot(title: &str, curves: &[Curve]) -> Plot {
    let decades = curves.iter().flat_map(|c| c.1.iter()).map(|(q, _)| nines(*q)).fold(1.0, f64::max).ceil() as usize;
    Plot {
        title: title.to_owned(),
        x_label: "percentile".to_owned(),
        y_label: "latency (µs, log)".to_owned(),
        x_scale: Scale::Linear,
        y_scale: Scale::Log,
        x_ticks: nines_ticks(decades),
        series: curves
            .iter()
            .map(|(name, curve, dashed)| Series {
                name: name.clone(),
                points: curve.iter().map(|&(q, ns)| (nines(q), ns as f64 / 1e3)).collect(),
                dashed: *dashed,
            })
            .collect(),
        ..Plot::default()
    }
}

/// Values over time: `series` are (label, (seconds, value) points), `markers`
/// (seconds, label) events. The y axis starts at zero; each line keeps at most
/// [`MAX_TIME_SERIES_POINTS`] (every n-th point of a longer one).
pub fn time_series(
    title: &str,
    y_label: &str,
    series: &[(String, Vec<(f64, f64)>)],
    markers: &[(f64, String)],
) -> Plot {
    Plot {
        title: title.to_owned(),
        x_label: "time (s)".to_owned(),
        y_label: y_label.to_owned(),
        y_from_zero: true,
        series: series
            .iter()
            .map(|(name, points)| {
                let step = points.len().div_ceil(MAX_TIME_SERIES_POINTS).max(1);
                Series { name: name.clone(), points: points.iter().step_by(step).copied().collect(), dashed: false }
            })
            .collect(),
        markers: markers.to_vec(),
        ..Plot::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_plot_is_one_svg_document_with_a_line_per_series() {
        let plot = distribution_plot(
            "t <1>",
            &[
                ("a".to_owned(), vec![(0.0, 1_000), (0.9, 2_000), (0.99, 5_000)], false),
                ("b & c".to_owned(), vec![(0.0, 3_000), (0.99, 9_000)], true),
            ],
        );
        let svg = plot.render();
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
        assert_eq!(svg.matches("<polyline").count(), 2);
        assert!(svg.contains("t &lt;1&gt;") && svg.contains("b &amp; c"));
        assert!(svg.contains("p99"));
    }

    #[test]
    fn an_empty_plot_still_renders() {
        let plot = Plot {
            title: "empty".into(),
            x_label: "x".into(),
            y_label: "y".into(),
            x_scale: Scale::Linear,
            y_scale: Scale::Linear,
            ..Plot::default()
        };
        assert!(plot.render().contains("</svg>"));
        let log = Plot { y_scale: Scale::Log, x_scale: Scale::Log, ..plot };
        assert!(log.render().contains("</svg>"), "an empty log plot has decades to draw");
    }

    #[test]
    fn nines_axis_maps_percentiles_to_decades() {
        assert!((nines(0.99) - 2.0).abs() < 1e-9);
        assert!((nines(0.999) - 3.0).abs() < 1e-9);
        assert_eq!(nines(0.0), 0.0);
    }

    #[test]
    fn a_time_series_has_its_markers_and_thins_long_lines() {
        let long: Vec<(f64, f64)> = (0..10_000).map(|i| (f64::from(i), 1.0)).collect();
        let plot = time_series("t", "y", &[("a".into(), long)], &[(5.0, "kill<sim>".into())]);
        assert!(plot.series[0].points.len() <= MAX_TIME_SERIES_POINTS);
        assert!(plot.y_from_zero);
        let svg = plot.render();
        assert!(svg.contains("<title>kill&lt;sim&gt;</title>") && svg.trim_end().ends_with("</svg>"));
    }
}
