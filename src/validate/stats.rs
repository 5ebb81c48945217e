//! Residual statistics as quantiles, and verdicts against thresholds.

use serde::Serialize;

/// Quantiles of a set of residuals (absolute values are the caller's choice).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Quantiles {
    /// Number of finite values.
    pub n: usize,
    /// Median.
    pub q50: f64,
    /// 95th percentile.
    pub q95: f64,
    /// Largest value.
    pub max: f64,
    /// Root mean square.
    pub rms: f64,
}

impl Quantiles {
    /// Quantiles of the finite values (linear interpolation between order statistics); `None` when
    /// there are none.
    pub fn of(values: impl IntoIterator<Item = f64>) -> Option<Self> {
        let mut v: Vec<f64> = values.into_iter().filter(|x| x.is_finite()).collect();
        if v.is_empty() {
            return None;
        }
        v.sort_by(f64::total_cmp);
        let q = |p: f64| {
            let pos = p * (v.len() - 1) as f64;
            let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
            v[lo] + (pos - lo as f64) * (v[hi] - v[lo])
        };
        let rms = (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt();
        Some(Self {
            n: v.len(),
            q50: q(0.5),
            q95: q(0.95),
            max: v[v.len() - 1],
            rms,
        })
    }
}

/// The outcome of one check.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// Within its threshold.
    Pass,
    /// Beyond its threshold.
    Fail,
    /// No data to judge (nothing to compare: e.g. a photodiode that never saw the Sun), or a figure
    /// reported but not judged.
    NotAvailable,
    /// The spacecraft has the sensor but the pass has too few valid samples of it to judge it (a
    /// missing column, a dead or stuck sensor): a failure of the pass, named.
    InsufficientData,
}

impl Verdict {
    /// Pass when the 95th percentile is within the threshold.
    pub fn from_q95(stats: Option<&Quantiles>, threshold: f64) -> Self {
        match stats {
            Some(s) if s.q95 <= threshold => Verdict::Pass,
            Some(_) => Verdict::Fail,
            None => Verdict::NotAvailable,
        }
    }

    /// The verdict in words, the same on the console and in the report: `pass`, `fail`, `not
    /// judged`, `insufficient data` (the JSON keeps its snake_case names: `not_available`, ...).
    pub fn words(self) -> &'static str {
        match self {
            Verdict::Pass => "pass",
            Verdict::Fail => "fail",
            Verdict::NotAvailable => "not judged",
            Verdict::InsufficientData => "insufficient data",
        }
    }
}

/// A value with its unit as a person reads it: `81.600 counts`, and no unit for a dimensionless
/// value (unit `1` or empty); `-` for a value that is not finite.
pub fn with_unit(value: f64, decimals: usize, unit: &str) -> String {
    if !value.is_finite() {
        return "-".into();
    }
    match unit {
        "" | "1" => format!("{value:.decimals$}"),
        unit => format!("{value:.decimals$} {unit}"),
    }
}

/// The statistics of a check in words: `q95 0.970 deg` (with `q50` and `max` when `full`), the
/// value alone for a single number, `no samples to judge` without any (a sensor with data that never
/// saw the Sun has none).
pub fn stats_words(stats: Option<&Quantiles>, unit: &str, full: bool) -> String {
    match stats {
        None => "no samples to judge".into(),
        Some(q) if q.n == 1 => with_unit(q.q50, 3, unit),
        Some(q) if full => format!(
            "q50 {} q95 {} max {}",
            with_unit(q.q50, 3, ""),
            with_unit(q.q95, 3, ""),
            with_unit(q.max, 3, unit)
        ),
        Some(q) => format!("q95 {}", with_unit(q.q95, 3, unit)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn quantiles_of_known_sets() {
        let q = Quantiles::of((1..=101).map(f64::from)).unwrap();
        assert_eq!(q.n, 101);
        assert!(
            (q.q50 - 51.0).abs() < 1e-12
                && (q.q95 - 96.0).abs() < 1e-12
                && (q.max - 101.0).abs() < 1e-12
        );
        assert!(Quantiles::of([f64::NAN]).is_none());
        assert_eq!(Verdict::from_q95(None, 1.0), Verdict::NotAvailable);
    }

    #[test]
    fn verdicts_and_thresholds_read_as_words() {
        let words: Vec<&str> = [
            Verdict::Pass,
            Verdict::Fail,
            Verdict::NotAvailable,
            Verdict::InsufficientData,
        ]
        .iter()
        .map(|v| v.words())
        .collect();
        assert_eq!(words, ["pass", "fail", "not judged", "insufficient data"]);
        // The JSON names are a contract and stay snake_case.
        let json = serde_json::to_string(&Verdict::NotAvailable).unwrap();
        assert_eq!(json, "\"not_available\"");
        let one = Quantiles::of([0.97]);
        assert_eq!(stats_words(one.as_ref(), "1", true), "0.970");
        let many = Quantiles::of((1..=101).map(f64::from));
        assert_eq!(stats_words(many.as_ref(), "deg", false), "q95 96.000 deg");
        assert_eq!(stats_words(None, "deg", false), "no samples to judge");
    }

    proptest! {
        #[test]
        fn quantiles_are_ordered(values in proptest::collection::vec(-1e6f64..1e6, 1..200)) {
            let q = Quantiles::of(values.iter().copied()).unwrap();
            prop_assert!(q.q50 <= q.q95 && q.q95 <= q.max);
            prop_assert!(values.iter().all(|v| *v <= q.max));
        }
    }
}
