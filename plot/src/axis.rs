//! Axes: how data values map to pixels, which values get a tick, and how a tick
//! is labelled. One implementation for every chart, so that a benchmark plot and
//! a soak plot read the same way.

/// How an axis maps values.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Scale {
    /// Linear between the bounds.
    #[default]
    Linear,
    /// Base-10 logarithmic (values must be > 0).
    Log,
}

/// Round tick values (steps of 1, 2 or 5 × 10^k) covering `[lo, hi]`, about five of them.
pub fn nice_ticks(lo: f64, hi: f64) -> Vec<f64> {
    let span = hi - lo;
    if !(span.is_finite() && span > 0.0) {
        return vec![lo];
    }
    let raw = span / 5.0;
    let magnitude = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0].into_iter().map(|m| m * magnitude).find(|s| *s >= raw).unwrap_or(raw);
    let first = (lo / step).ceil() * step;
    (0..=12).map(|i| first + step * f64::from(i)).take_while(|v| *v <= hi + step * 1e-9).collect()
}

/// The powers of ten from `lo` to `hi` (bounds of a log axis, themselves powers of ten).
pub fn log_ticks(lo: f64, hi: f64) -> Vec<f64> {
    let mut ticks = Vec::new();
    let mut v = lo;
    while v > 0.0 && v <= hi * 1.0001 && ticks.len() < 64 {
        ticks.push(v);
        v *= 10.0;
    }
    ticks
}

/// A tick label: whole numbers without decimals, one decimal from 1 to 100,
/// up to three significant decimals below 1.
pub fn tick_label(v: f64) -> String {
    if v == 0.0 {
        "0".to_owned()
    } else if v.abs() >= 100.0 || v.fract() == 0.0 {
        format!("{v:.0}")
    } else if v.abs() >= 1.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.3}").trim_end_matches('0').to_owned()
    }
}

/// The value range drawn for `values` on `scale`: whole decades on a log axis; on
/// a linear one 5 % headroom above, and zero below when `from_zero` is set or the
/// values start close to it.
pub(crate) fn bounds(values: impl Iterator<Item = f64>, scale: Scale, from_zero: bool) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite() && (scale == Scale::Linear || *v > 0.0)) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (if scale == Scale::Log { 1.0 } else { 0.0 }, if scale == Scale::Log { 10.0 } else { 1.0 });
    }
    match scale {
        Scale::Log => (10f64.powf(lo.log10().floor()), 10f64.powf(hi.log10().ceil().max(lo.log10().floor() + 1.0))),
        Scale::Linear => {
            let lo = if from_zero || (lo >= 0.0 && lo < (hi - lo)) { lo.min(0.0) } else { lo };
            if hi <= lo { (lo - 1.0, hi + 1.0) } else { (lo, hi + (hi - lo) * 0.05) }
        }
    }
}

/// The ticks of an axis from `lo` to `hi`.
pub(crate) fn ticks(lo: f64, hi: f64, scale: Scale) -> Vec<(f64, String)> {
    let values = match scale {
        Scale::Linear => nice_ticks(lo, hi),
        Scale::Log => log_ticks(lo, hi),
    };
    values.into_iter().map(|v| (v, tick_label(v))).collect()
}

/// One axis: data range `lo..hi` on `scale`, drawn from pixel `from` to pixel `to`.
pub(crate) struct Axis {
    pub(crate) lo: f64,
    pub(crate) hi: f64,
    pub(crate) scale: Scale,
    pub(crate) from: f64,
    pub(crate) to: f64,
}

impl Axis {
    /// The pixel of value `v` (a little outside the range is drawn at the edge).
    pub(crate) fn map(&self, v: f64) -> f64 {
        let t = match self.scale {
            Scale::Linear => (v - self.lo) / (self.hi - self.lo),
            Scale::Log => (v.max(self.lo * 1e-3).log10() - self.lo.log10()) / (self.hi.log10() - self.lo.log10()),
        };
        self.from + t.clamp(-0.02, 1.02) * (self.to - self.from)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_round_numbers_covering_the_range() {
        assert_eq!(nice_ticks(0.0, 1884.0), vec![0.0, 500.0, 1000.0, 1500.0]);
        assert_eq!(nice_ticks(0.0, 11.6), vec![0.0, 5.0, 10.0]);
        assert_eq!(nice_ticks(0.02, 0.9), vec![0.2, 0.4, 0.6000000000000001, 0.8]);
        assert_eq!(nice_ticks(3.0, 3.0), vec![3.0]);
    }

    #[test]
    fn log_ticks_are_the_decades_and_labels_are_short() {
        assert_eq!(log_ticks(1.0, 1000.0), vec![1.0, 10.0, 100.0, 1000.0]);
        assert_eq!(tick_label(0.0), "0");
        assert_eq!(tick_label(1500.0), "1500");
        assert_eq!(tick_label(2.5), "2.5");
        assert_eq!(tick_label(0.25), "0.25");
    }

    #[test]
    fn a_linear_axis_may_be_held_at_zero() {
        assert_eq!(bounds([40_000.0, 40_002.0].into_iter(), Scale::Linear, true).0, 0.0);
        assert_eq!(bounds([40_000.0, 40_002.0].into_iter(), Scale::Linear, false).0, 40_000.0);
        assert_eq!(bounds(std::iter::empty(), Scale::Log, false), (1.0, 10.0));
    }
}
