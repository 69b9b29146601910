//! Latency statistics: HDR histograms (3 significant digits, 1 ns … 100 s) and the
//! figures every benchmark reports — p50, p90, p99, p99.9 and max, never a mean
//! alone — plus ratios against a baseline measured in the same run.

use hdrhistogram::Histogram;
use serde::Serialize;

/// Largest latency a histogram holds (ns); larger values are clamped to it.
pub const LATENCY_MAX_NS: u64 = 100_000_000_000;
/// Significant decimal digits of every histogram (0.1 % resolution).
pub const SIGNIFICANT_DIGITS: u8 = 3;

/// A latency distribution in nanoseconds.
#[derive(Debug, Clone)]
pub struct Latency {
    histogram: Histogram<u64>,
    negative: u64,
}

impl Default for Latency {
    fn default() -> Self {
        Latency::new()
    }
}

impl Latency {
    /// An empty distribution.
    pub fn new() -> Latency {
        let histogram = Histogram::new_with_bounds(1, LATENCY_MAX_NS, SIGNIFICANT_DIGITS)
            .expect("constant histogram bounds are valid");
        Latency { histogram, negative: 0 }
    }

    /// Records one latency; 0 is recorded as 1 ns (the histogram's lowest bucket).
    pub fn record(&mut self, ns: u64) {
        self.histogram.saturating_record(ns.max(1));
    }

    /// Records `end - start` of two clock readings. A negative difference (the
    /// receiver's clock behind the sender's) is counted, recorded as 1 ns, and
    /// reported in [`Summary::negative`].
    pub fn record_interval(&mut self, start_ns: u64, end_ns: u64) {
        if end_ns < start_ns {
            self.negative += 1;
        }
        self.record(end_ns.saturating_sub(start_ns));
    }

    /// Samples recorded.
    pub fn count(&self) -> u64 {
        self.histogram.len()
    }

    /// The underlying histogram.
    pub fn histogram(&self) -> &Histogram<u64> {
        &self.histogram
    }

    /// The latency at `quantile` (0 … 1).
    pub fn at(&self, quantile: f64) -> u64 {
        self.histogram.value_at_quantile(quantile)
    }

    /// The reported figures.
    pub fn summary(&self) -> Summary {
        let h = &self.histogram;
        if h.is_empty() {
            return Summary::default();
        }
        Summary {
            count: h.len(),
            min: h.min(),
            p50: h.value_at_quantile(0.50),
            p90: h.value_at_quantile(0.90),
            p99: h.value_at_quantile(0.99),
            p999: h.value_at_quantile(0.999),
            max: h.max(),
            mean: h.mean(),
            negative: self.negative,
        }
    }

    /// Points of the percentile distribution for plots: (quantile, ns), from the
    /// minimum through p99.99 (when the sample count supports it) to the maximum.
    pub fn curve(&self) -> Vec<(f64, u64)> {
        let h = &self.histogram;
        if h.is_empty() {
            return Vec::new();
        }
        // Quantiles 1 - 10^(-k/20): 20 points per decade of "nines".
        let decades = (h.len() as f64).log10().floor().clamp(1.0, 5.0);
        let steps = (decades * 20.0) as i32;
        let mut points: Vec<(f64, u64)> = (0..=steps)
            .map(|k| {
                let q = 1.0 - 10f64.powf(-f64::from(k) / 20.0);
                (q, h.value_at_quantile(q))
            })
            .collect();
        points[0].1 = h.min();
        points.push((1.0 - 10f64.powf(-decades - 0.3), h.max()));
        points
    }
}

/// The figures of one distribution, in nanoseconds.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Summary {
    /// Samples.
    pub count: u64,
    /// Smallest.
    pub min: u64,
    /// Median.
    pub p50: u64,
    /// 90th percentile.
    pub p90: u64,
    /// 99th percentile.
    pub p99: u64,
    /// 99.9th percentile.
    pub p999: u64,
    /// Largest.
    pub max: u64,
    /// Arithmetic mean (for completeness; read the percentiles).
    pub mean: f64,
    /// Samples whose end was read before their start (clock skew between cores).
    pub negative: u64,
}

impl Summary {
    /// `self / baseline`, figure by figure.
    pub fn ratio_to(&self, baseline: &Summary) -> Ratio {
        let r = |a: u64, b: u64| if b == 0 { f64::NAN } else { a as f64 / b as f64 };
        Ratio {
            p50: r(self.p50, baseline.p50),
            p90: r(self.p90, baseline.p90),
            p99: r(self.p99, baseline.p99),
            p999: r(self.p999, baseline.p999),
            max: r(self.max, baseline.max),
        }
    }

    /// One text row in microseconds: `p50 p90 p99 p99.9 max`.
    pub fn micros_row(&self) -> String {
        format!(
            "{:>9} {:>9} {:>9} {:>9} {:>9}",
            micros(self.p50),
            micros(self.p90),
            micros(self.p99),
            micros(self.p999),
            micros(self.max)
        )
    }
}

/// A distribution divided by its baseline, figure by figure (NaN when the
/// baseline figure is zero).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Ratio {
    /// p50 / baseline p50.
    pub p50: f64,
    /// p90 / baseline p90.
    pub p90: f64,
    /// p99 / baseline p99.
    pub p99: f64,
    /// p99.9 / baseline p99.9.
    pub p999: f64,
    /// max / baseline max.
    pub max: f64,
}

/// Nanoseconds as microseconds with a precision that suits the magnitude.
pub fn micros(ns: u64) -> String {
    let us = ns as f64 / 1e3;
    if us < 10.0 {
        format!("{us:.2}")
    } else if us < 1000.0 {
        format!("{us:.1}")
    } else {
        format!("{us:.0}")
    }
}

/// A ratio for tables with three significant digits (`327×`, `3.21×`,
/// `0.00459×`), or `—` when undefined.
pub fn times(ratio: f64) -> String {
    if !ratio.is_finite() {
        return "—".to_owned();
    }
    if ratio >= 100.0 {
        format!("{ratio:.0}×")
    } else if ratio >= 0.1 || ratio == 0.0 {
        format!("{ratio:.2}×")
    } else {
        let decimals = (2.0 - ratio.log10().floor()) as usize;
        format!("{ratio:.decimals$}×")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_are_ordered_and_within_precision() {
        let mut latency = Latency::new();
        for ns in 1..=10_000u64 {
            latency.record(ns * 10);
        }
        let s = latency.summary();
        assert_eq!(s.count, 10_000);
        assert!(s.min <= s.p50 && s.p50 <= s.p90 && s.p90 <= s.p99 && s.p99 <= s.p999 && s.p999 <= s.max);
        assert!((s.p50 as f64 - 50_000.0).abs() / 50_000.0 < 0.002, "{s:?}");
        assert!((s.max as f64 - 100_000.0).abs() / 100_000.0 < 0.002, "{s:?}");
    }

    #[test]
    fn negative_intervals_are_counted_not_hidden() {
        let mut latency = Latency::new();
        latency.record_interval(100, 50);
        latency.record_interval(100, 150);
        let s = latency.summary();
        assert_eq!((s.count, s.negative, s.min), (2, 1, 1));
    }

    #[test]
    fn ratio_against_an_empty_baseline_is_nan_not_infinite() {
        let mut a = Latency::new();
        a.record(10);
        let r = a.summary().ratio_to(&Summary::default());
        assert!(r.p50.is_nan());
        assert_eq!(times(r.p50), "—");
    }

    #[test]
    fn small_ratios_keep_three_significant_digits() {
        assert_eq!(times(326.68), "327×");
        assert_eq!(times(3.214), "3.21×");
        assert_eq!(times(0.004594), "0.00459×");
        assert_eq!(times(0.05), "0.0500×");
    }

    #[test]
    fn curve_starts_at_min_and_ends_at_max() {
        let mut latency = Latency::new();
        for ns in [5, 6, 7, 8, 1_000] {
            latency.record(ns);
        }
        let curve = latency.curve();
        assert_eq!(curve.first().unwrap().1, 5);
        assert_eq!(curve.last().unwrap().1, latency.summary().max);
        assert!(curve.windows(2).all(|w| w[0].0 < w[1].0 && w[0].1 <= w[1].1));
    }
}
