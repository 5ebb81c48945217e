//! Campaign trends: each calibration parameter over the mission as a constant plus a linear drift
//! per day, and the passes that disagree with it.
//!
//! # Model
//! `y(t) = value + drift t`, `t` in days since the campaign's reference (its first pass), fitted by
//! weighted least squares with weights `1 / sigma_i^2` from each pass's own 1-sigma. The covariance
//! `N^-1` is scaled by the reduced chi2 when that exceeds 1: the passes' sigmas know nothing of how
//! far the parameter is from a straight line (as the damping trend, [`crate::damping`]).
//!
//! # Flags
//! A pass is tested against the trend of the *other* passes (leave one out, so that a bad pass does
//! not widen the band it is judged by): `z = (y_i - y_others(t_i)) / sqrt(k sigma_i^2 +
//! var_others(t_i))` with `k` the others' reduced chi2 when above 1. Whether `|z|` flags the pass
//! for that parameter is the campaign's rule over all its tests ([`super::flags`]).

use nalgebra::{Matrix2, Vector2};
use serde::Serialize;

/// Fewest passes for a trend: a line through two passes fits them exactly and says nothing of its
/// sigma.
pub const MIN_PASSES: usize = 3;

/// One pass's value of a parameter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Point {
    /// Index of the pass in the campaign table.
    pub pass: usize,
    /// Days since the reference.
    pub days: f64,
    /// The value.
    pub value: f64,
    /// Its 1-sigma.
    pub sigma: f64,
}

/// A straight line fitted to points, with its covariance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Line {
    /// `[value at the reference, drift per day]`.
    pub beta: Vector2<f64>,
    /// Their covariance, scaled by the reduced chi2 when above 1.
    pub covariance: Matrix2<f64>,
    /// Weighted residual sum over the degrees of freedom.
    pub chi2_reduced: f64,
}

impl Line {
    /// The weighted fit of `points` (`None` with fewer than [`MIN_PASSES`] or all on one day).
    pub fn fit<'a>(points: impl Iterator<Item = &'a Point> + Clone) -> Option<Self> {
        let n = points.clone().count();
        if n < MIN_PASSES {
            return None;
        }
        let (mut normal, mut rhs) = (Matrix2::zeros(), Vector2::zeros());
        for p in points.clone() {
            let w = 1.0 / (p.sigma * p.sigma);
            let h = Vector2::new(1.0, p.days);
            normal += h * h.transpose() * w;
            rhs += h * (w * p.value);
        }
        let inverse = normal.try_inverse()?;
        let beta = inverse * rhs;
        let chi2: f64 = points
            .map(|p| ((p.value - beta[0] - beta[1] * p.days) / p.sigma).powi(2))
            .sum();
        let chi2_reduced = chi2 / (n - 2) as f64;
        let covariance = inverse * chi2_reduced.max(1.0);
        (beta.iter().chain(covariance.iter()).all(|v| v.is_finite())).then_some(Self {
            beta,
            covariance,
            chi2_reduced,
        })
    }

    /// The line at `days`, and its variance.
    pub fn at(&self, days: f64) -> (f64, f64) {
        let h = Vector2::new(1.0, days);
        (
            self.beta.dot(&h),
            (h.transpose() * self.covariance * h)[0].max(0.0),
        )
    }
}

/// A parameter's trend over the campaign (`trends[]` of `campaign.json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Trend {
    /// The parameter, e.g. `magnetometer.bias_x_nt`, `pd1.i0_counts`.
    pub parameter: String,
    /// Its unit.
    pub unit: &'static str,
    /// Passes with a value.
    pub passes_used: usize,
    /// Value at the reference (the first pass), in `unit`.
    pub value: f64,
    /// Its 1-sigma.
    pub value_sigma: f64,
    /// Drift, `unit` per day.
    pub drift_per_day: f64,
    /// Its 1-sigma.
    pub drift_sigma_per_day: f64,
    /// Covariance of `value` and `drift_per_day` (`unit`^2 per day): with both sigmas, the trend's
    /// variance at day `d` is `value_sigma^2 + 2 d cov + d^2 drift_sigma^2`.
    pub value_drift_covariance: f64,
    /// Weighted residual sum of the line over its degrees of freedom (about 1 when the passes'
    /// sigmas describe their scatter about a straight line).
    pub chi2_reduced: f64,
}

/// A pass further from the others' trend than the threshold (`flags[]`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Flag {
    /// The pass's name.
    pub pass: String,
    /// The parameter.
    pub parameter: String,
    /// The pass's value.
    pub value: f64,
    /// The other passes' trend at the pass.
    pub trend: f64,
    /// `(value - trend) / sigma` (module doc).
    pub sigmas: f64,
    /// The probability that a healthy campaign shows a deviation this large in one of its tests
    /// ([`super::flags`]).
    pub campaign_p_value: f64,
}

/// A point judged against the others' trend: its pass index, the others' trend at it and its
/// normalised deviation.
pub type Deviation = (usize, f64, f64);

/// The trend of one parameter and each point's deviation from the other points' trend.
pub fn fit(
    parameter: &str,
    unit: &'static str,
    points: &[Point],
) -> Option<(Trend, Vec<Deviation>)> {
    let line = Line::fit(points.iter())?;
    let sd = |i: usize| line.covariance[(i, i)].max(0.0).sqrt();
    let trend = Trend {
        parameter: parameter.to_owned(),
        unit,
        passes_used: points.len(),
        value: line.beta[0],
        value_sigma: sd(0),
        drift_per_day: line.beta[1],
        drift_sigma_per_day: sd(1),
        value_drift_covariance: line.covariance[(0, 1)],
        chi2_reduced: line.chi2_reduced,
    };
    let mut deviations = vec![];
    for (k, p) in points.iter().enumerate() {
        let others = points
            .iter()
            .enumerate()
            .filter(|&(j, _)| j != k)
            .map(|(_, q)| q);
        let Some(rest) = Line::fit(others) else {
            continue;
        };
        let (expected, variance) = rest.at(p.days);
        let spread = (rest.chi2_reduced.max(1.0) * p.sigma * p.sigma + variance).sqrt();
        deviations.push((p.pass, expected, (p.value - expected) / spread));
    }
    Some((trend, deviations))
}

#[cfg(test)]
mod tests {
    use super::*;

    const EXACT_TOL: f64 = 1e-9; // noiseless points: exact up to round-off

    fn points(values: &[(f64, f64)], sigma: f64) -> Vec<Point> {
        values
            .iter()
            .enumerate()
            .map(|(pass, &(days, value))| Point {
                pass,
                days,
                value,
                sigma,
            })
            .collect()
    }

    #[test]
    fn a_line_is_recovered_and_a_pass_off_it_is_flagged() {
        let line: Vec<(f64, f64)> = (0..12)
            .map(|k| (5.0 * f64::from(k), 100.0 + 2.5 * 5.0 * f64::from(k)))
            .collect();
        let beyond = |d: Vec<Deviation>| -> Vec<Deviation> {
            d.into_iter().filter(|x| x.2.abs() > 3.0).collect()
        };
        let (trend, deviations) = fit("x", "nT", &points(&line, 1.0)).unwrap();
        assert_eq!(deviations.len(), 12);
        let flagged = beyond(deviations);
        assert!((trend.value - 100.0).abs() < EXACT_TOL);
        assert!((trend.drift_per_day - 2.5).abs() < EXACT_TOL);
        assert!(flagged.is_empty());
        // the sigma of a drift from 12 equally weighted passes over 55 days
        let days: Vec<f64> = line.iter().map(|p| p.0).collect();
        let mean = days.iter().sum::<f64>() / 12.0;
        let sxx: f64 = days.iter().map(|d| (d - mean).powi(2)).sum();
        assert!((trend.drift_sigma_per_day - 1.0 / sxx.sqrt()).abs() < EXACT_TOL);
        let mut bad = line.clone();
        bad[7].1 += 8.0;
        let flagged = beyond(fit("x", "nT", &points(&bad, 1.0)).unwrap().1);
        assert_eq!(flagged.len(), 1);
        assert_eq!(flagged[0].0, 7);
        assert!((flagged[0].1 - line[7].1).abs() < EXACT_TOL);
    }

    #[test]
    fn two_passes_make_no_trend() {
        assert!(fit("x", "nT", &points(&[(0.0, 1.0), (1.0, 2.0)], 1.0)).is_none());
    }
}
