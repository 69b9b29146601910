//! Hand-written SVG line plots: percentile distributions (x = "nines", log
//! latency) and time series. No plotting crate, no fonts: the viewer renders the
//! text. Each plot is a self-contained `<svg>` document.

use std::fmt::Write as _;

/// Plot width in px.
pub const WIDTH: f64 = 860.0;
/// Plot height in px.
pub const HEIGHT: f64 = 480.0;
const LEFT: f64 = 80.0;
const RIGHT: f64 = 250.0;
const TOP: f64 = 40.0;
const BOTTOM: f64 = 60.0;

/// Line colours, one per series (cycled).
pub const PALETTE: [&str; 10] =
    ["#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"];

/// How an axis maps values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Scale {
    /// Linear between the bounds.
    Linear,
    /// Base-10 logarithmic (values must be > 0).
    Log,
}

/// One line.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend text.
    pub name: String,
    /// (x, y) points in data units.
    pub points: Vec<(f64, f64)>,
    /// Dashed line.
    pub dashed: bool,
}

/// A line plot.
#[derive(Debug, Clone)]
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
    /// The lines.
    pub series: Vec<Series>,
}

fn escape(text: &str) -> String {
    text.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

fn bounds(values: impl Iterator<Item = f64>, scale: Scale) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite() && (scale == Scale::Linear || *v > 0.0)) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    match scale {
        Scale::Log => (10f64.powf(lo.log10().floor()), 10f64.powf(hi.log10().ceil().max(lo.log10().floor() + 1.0))),
        Scale::Linear => {
            if hi <= lo {
                (lo - 1.0, hi + 1.0)
            } else {
                let lo = if lo >= 0.0 && lo < (hi - lo) { 0.0 } else { lo };
                (lo, hi + (hi - lo) * 0.05)
            }
        }
    }
}

fn automatic_ticks(lo: f64, hi: f64, scale: Scale) -> Vec<(f64, String)> {
    match scale {
        Scale::Log => {
            let mut ticks = Vec::new();
            let mut v = lo;
            while v <= hi * 1.0001 {
                ticks.push((v, number(v)));
                v *= 10.0;
            }
            ticks
        }
        Scale::Linear => {
            let span = hi - lo;
            let raw = span / 6.0;
            let magnitude = 10f64.powf(raw.log10().floor());
            let step = [1.0, 2.0, 5.0, 10.0].iter().map(|m| m * magnitude).find(|s| span / s <= 8.0).unwrap_or(raw);
            let mut ticks = Vec::new();
            let mut v = (lo / step).ceil() * step;
            while v <= hi + step * 1e-9 {
                ticks.push((v, number(v)));
                v += step;
            }
            ticks
        }
    }
}

fn number(v: f64) -> String {
    if v == 0.0 {
        "0".to_owned()
    } else if v.abs() >= 1000.0 || v.fract() == 0.0 {
        format!("{v:.0}")
    } else if v.abs() >= 1.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.3}").trim_end_matches('0').to_owned()
    }
}

struct Axis {
    lo: f64,
    hi: f64,
    scale: Scale,
    from: f64,
    to: f64,
}

impl Axis {
    fn map(&self, v: f64) -> f64 {
        let t = match self.scale {
            Scale::Linear => (v - self.lo) / (self.hi - self.lo),
            Scale::Log => (v.max(self.lo * 1e-3).log10() - self.lo.log10()) / (self.hi.log10() - self.lo.log10()),
        };
        self.from + t.clamp(-0.02, 1.02) * (self.to - self.from)
    }
}

impl Plot {
    /// Renders the plot as an SVG document.
    pub fn render(&self) -> String {
        let all = || self.series.iter().flat_map(|s| s.points.iter());
        let (x_lo, x_hi) = if self.x_ticks.is_empty() {
            bounds(all().map(|p| p.0), self.x_scale)
        } else {
            let lo = self.x_ticks.iter().map(|t| t.0).fold(f64::INFINITY, f64::min);
            let hi = self.x_ticks.iter().map(|t| t.0).fold(f64::NEG_INFINITY, f64::max);
            (lo.min(all().map(|p| p.0).fold(f64::INFINITY, f64::min)), hi.max(all().map(|p| p.0).fold(lo, f64::max)))
        };
        let (y_lo, y_hi) = bounds(all().map(|p| p.1), self.y_scale);
        let x = Axis { lo: x_lo, hi: x_hi, scale: self.x_scale, from: LEFT, to: WIDTH - RIGHT };
        let y = Axis { lo: y_lo, hi: y_hi, scale: self.y_scale, from: HEIGHT - BOTTOM, to: TOP };
        let mut svg = String::new();
        let _ = writeln!(
            svg,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{WIDTH}" height="{HEIGHT}" viewBox="0 0 {WIDTH} {HEIGHT}" font-family="sans-serif" font-size="12">"#
        );
        let _ = writeln!(svg, r#"<rect width="100%" height="100%" fill="white"/>"#);
        let _ = writeln!(
            svg,
            r#"<text x="{}" y="22" font-size="15" text-anchor="middle">{}</text>"#,
            (LEFT + WIDTH - RIGHT) / 2.0,
            escape(&self.title)
        );
        // Grid and ticks.
        let x_ticks =
            if self.x_ticks.is_empty() { automatic_ticks(x_lo, x_hi, self.x_scale) } else { self.x_ticks.clone() };
        for (value, label) in &x_ticks {
            let px = x.map(*value);
            let _ = writeln!(
                svg,
                r##"<line x1="{px:.1}" y1="{TOP}" x2="{px:.1}" y2="{}" stroke="#ddd"/><text x="{px:.1}" y="{}" text-anchor="middle">{}</text>"##,
                HEIGHT - BOTTOM,
                HEIGHT - BOTTOM + 16.0,
                escape(label)
            );
        }
        for (value, label) in automatic_ticks(y_lo, y_hi, self.y_scale) {
            let py = y.map(value);
            let _ = writeln!(
                svg,
                r##"<line x1="{LEFT}" y1="{py:.1}" x2="{}" y2="{py:.1}" stroke="#ddd"/><text x="{}" y="{:.1}" text-anchor="end">{}</text>"##,
                WIDTH - RIGHT,
                LEFT - 6.0,
                py + 4.0,
                escape(&label)
            );
        }
        let _ = writeln!(
            svg,
            r##"<rect x="{LEFT}" y="{TOP}" width="{}" height="{}" fill="none" stroke="#333"/>"##,
            WIDTH - RIGHT - LEFT,
            HEIGHT - BOTTOM - TOP
        );
        let _ = writeln!(
            svg,
            r#"<text x="{}" y="{}" text-anchor="middle">{}</text>"#,
            (LEFT + WIDTH - RIGHT) / 2.0,
            HEIGHT - 18.0,
            escape(&self.x_label)
        );
        let _ = writeln!(
            svg,
            r#"<text x="18" y="{0}" text-anchor="middle" transform="rotate(-90 18 {0})">{1}</text>"#,
            (TOP + HEIGHT - BOTTOM) / 2.0,
            escape(&self.y_label)
        );
        // Lines and legend.
        for (i, series) in self.series.iter().enumerate() {
            let colour = PALETTE[i % PALETTE.len()];
            let dash = if series.dashed { r#" stroke-dasharray="6 3""# } else { "" };
            let points: Vec<String> = series
                .points
                .iter()
                .filter(|(px, py)| px.is_finite() && py.is_finite())
                .map(|&(px, py)| format!("{:.1},{:.1}", x.map(px), y.map(py)))
                .collect();
            if !points.is_empty() {
                let _ = writeln!(
                    svg,
                    r#"<polyline fill="none" stroke="{colour}" stroke-width="1.6"{dash} points="{}"/>"#,
                    points.join(" ")
                );
            }
            let ly = TOP + 10.0 + i as f64 * 18.0;
            let lx = WIDTH - RIGHT + 12.0;
            let _ = writeln!(
                svg,
                r#"<line x1="{lx}" y1="{ly}" x2="{}" y2="{ly}" stroke="{colour}" stroke-width="2"{dash}/><text x="{}" y="{}">{}</text>"#,
                lx + 22.0,
                lx + 28.0,
                ly + 4.0,
                escape(&series.name)
            );
        }
        svg.push_str("</svg>\n");
        svg
    }
}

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
            x_ticks: Vec::new(),
            series: Vec::new(),
        };
        assert!(plot.render().contains("</svg>"));
    }

    #[test]
    fn nines_axis_maps_percentiles_to_decades() {
        assert!((nines(0.99) - 2.0).abs() < 1e-9);
        assert!((nines(0.999) - 3.0).abs() < 1e-9);
        assert_eq!(nines(0.0), 0.0);
    }
}
