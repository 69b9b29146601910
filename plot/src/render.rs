//! Drawing a [`Plot`] as SVG text.

use std::fmt::Write as _;

use crate::Plot;
use crate::axis::{self, Axis};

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

/// `text` made safe inside SVG text and attribute values.
pub fn escape(text: &str) -> String {
    text.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

impl Plot {
    /// Renders the plot as an SVG document.
    pub fn render(&self) -> String {
        let (x, y) = self.axes();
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
        self.grid(&mut svg, &x, &y);
        self.frame(&mut svg);
        self.draw_markers(&mut svg, &x);
        self.lines(&mut svg, &x, &y);
        svg.push_str("</svg>\n");
        svg
    }

    fn axes(&self) -> (Axis, Axis) {
        let all = || self.series.iter().flat_map(|s| s.points.iter());
        let (x_lo, x_hi) = if self.x_ticks.is_empty() {
            axis::bounds(all().map(|p| p.0).chain(self.markers.iter().map(|m| m.0)), self.x_scale, false)
        } else {
            let lo = self.x_ticks.iter().map(|t| t.0).fold(f64::INFINITY, f64::min);
            let hi = self.x_ticks.iter().map(|t| t.0).fold(f64::NEG_INFINITY, f64::max);
            (lo.min(all().map(|p| p.0).fold(f64::INFINITY, f64::min)), hi.max(all().map(|p| p.0).fold(lo, f64::max)))
        };
        let (y_lo, y_hi) = axis::bounds(all().map(|p| p.1), self.y_scale, self.y_from_zero);
        (
            Axis { lo: x_lo, hi: x_hi, scale: self.x_scale, from: LEFT, to: WIDTH - RIGHT },
            Axis { lo: y_lo, hi: y_hi, scale: self.y_scale, from: HEIGHT - BOTTOM, to: TOP },
        )
    }

    fn grid(&self, svg: &mut String, x: &Axis, y: &Axis) {
        let x_ticks = if self.x_ticks.is_empty() { axis::ticks(x.lo, x.hi, x.scale) } else { self.x_ticks.clone() };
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
        for (value, label) in axis::ticks(y.lo, y.hi, y.scale) {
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
    }

    fn frame(&self, svg: &mut String) {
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
    }

    fn draw_markers(&self, svg: &mut String, x: &Axis) {
        for (at, label) in &self.markers {
            let _ = writeln!(
                svg,
                r##"<line x1="{px:.1}" x2="{px:.1}" y1="{TOP}" y2="{}" stroke="#bbb" stroke-dasharray="3,3"><title>{}</title></line>"##,
                HEIGHT - BOTTOM,
                escape(label),
                px = x.map(*at)
            );
        }
    }

    fn lines(&self, svg: &mut String, x: &Axis, y: &Axis) {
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
    }
}
