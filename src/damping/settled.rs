//! Linear damping to a settled rate: |w|(t) = w_launch + slope min(t, t_o), t in days since launch.
//!
//! Hysteresis rods take a nearly constant energy per cycle of the field in the body, so the rate
//! of a tumbling spacecraft falls nearly linearly (the paper: about 36 days from 79 deg/s); once
//! the magnet holds the body along the field the damping ends and the rate settles at the
//! libration and the field's own turn. The knee t_o is the day of magnetic orientation, a
//! parameter of the model rather than a threshold crossing, and its sigma comes straight from the
//! fit's covariance.
//!
//! The fit: for a fixed knee the model is linear in (w_launch, slope), so the weighted residual
//! sum is scanned over knees between the second pass day and the last, and the best refined by
//! Gauss-Newton on all three (d|w|/dt_o = slope after the knee, 0 before). It needs five passes
//! on four days at least (so that the corrected AIC is finite), two days up to the knee and two
//! passes after it, and a falling rate; else there is no such fit.

use nalgebra::{Matrix3, Vector2, Vector3};
use serde::Serialize;

use super::{RatePoint, covariance_scale, line_normal_equations, weighted_aicc};

/// A settled rate up to this many times the threshold is magnetic orientation ([`SettledFit::oriented`]).
pub const ORIENTED_THRESHOLDS: f64 = 2.0;
/// Knees tried in each interval between two pass days.
const KNEES_PER_INTERVAL: usize = 16;
/// Gauss-Newton iterations of the refinement.
const ITERATIONS: usize = 50;
/// Unknowns: w_launch, slope, knee.
const PARAMETERS: usize = 3;
/// Fewest passes after the knee: the settled level of one pass is fitted exactly, and a scanned
/// knee then wins the AIC over a straight line by chance (2-5 % of noisy linear campaigns of 6-12
/// passes, in a re-creation of the scan).
const MIN_PASSES_AFTER: usize = 2;

/// The fit of the linear damping to a settled rate.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SettledFit {
    /// |w| at launch, deg/s.
    pub rate_at_launch_deg_s: f64,
    /// Its 1-sigma, deg/s.
    pub rate_at_launch_sigma_deg_s: f64,
    /// The damping slope before the knee, deg/s per day.
    pub slope_deg_s_per_day: f64,
    /// Its 1-sigma.
    pub slope_sigma_deg_s_per_day: f64,
    /// The knee: the day since launch the damping ends (magnetic orientation).
    pub orientation_day: f64,
    /// Its 1-sigma, days.
    pub orientation_day_sigma: f64,
    /// |w| after the knee, deg/s.
    pub settled_rate_deg_s: f64,
    /// Its 1-sigma, deg/s.
    pub settled_rate_sigma_deg_s: f64,
    /// Residual RMS, deg/s.
    pub residual_rms_deg_s: f64,
    /// Corrected AIC.
    pub aic: f64,
}

impl SettledFit {
    /// Whether the settled rate is one of magnetic orientation: within 2 sigma of at most
    /// [`ORIENTED_THRESHOLDS`] times the threshold rate `threshold_deg_s` (the paper calls its
    /// 1.2 deg/s residual spin about Z oriented). A higher level is damping that ended short of it.
    pub fn oriented(&self, threshold_deg_s: f64) -> bool {
        self.settled_rate_deg_s - 2.0 * self.settled_rate_sigma_deg_s
            <= ORIENTED_THRESHOLDS * threshold_deg_s
    }

    /// Why a settled rate above [`Self::oriented`]'s limit is no orientation, in words.
    pub fn short_of_orientation(&self, threshold_deg_s: f64) -> String {
        format!(
            "the rate settled at {:.2} +- {:.2} deg/s on day {:.1}, more than {ORIENTED_THRESHOLDS} times the threshold of {threshold_deg_s} deg/s: the damping ended short of magnetic orientation",
            self.settled_rate_deg_s, self.settled_rate_sigma_deg_s, self.orientation_day
        )
    }

    /// |w| at `day` since launch, deg/s.
    pub fn rate_deg_s(&self, day: f64) -> f64 {
        self.rate_at_launch_deg_s + self.slope_deg_s_per_day * day.min(self.orientation_day)
    }
}

/// The fit of `passes` weighted by `weight` (sigmas from the weights when `all_sigma`, else from
/// the residuals) with its residuals; `None` when the passes do not determine a knee.
pub(super) fn fit(
    passes: &[RatePoint],
    weight: &dyn Fn(&RatePoint) -> f64,
    all_sigma: bool,
) -> Option<(SettledFit, Vec<f64>)> {
    let days = super::distinct_days(passes);
    if days.len() < PARAMETERS + 1
        || passes.len() < PARAMETERS + 2
        || passes.iter().any(|p| !p.rate_deg_s.is_finite())
    {
        return None;
    }
    let (lowest, highest) = (days[1], days[days.len() - 1]);
    let start = best_knee(passes, weight, &days)?;
    let (x, normal) = refine(passes, weight, start, (lowest, highest));
    let (rate0, slope, knee) = (x[0], x[1], x[2]);
    // A knee on the last pass day is the straight line, not a settled rate.
    let margin = 1e-6 * (highest - days[0]);
    let after = passes
        .iter()
        .filter(|p| p.days_since_launch > knee + margin)
        .count();
    let before_days = days.iter().filter(|&&d| d <= knee).count();
    if slope.is_nan() || slope >= 0.0 || after < MIN_PASSES_AFTER || before_days < 2 {
        return None;
    }
    let r = residuals(passes, &x);
    let cov = normal.try_inverse()? * covariance_scale(passes, &r, weight, all_sigma, PARAMETERS);
    let settled_gradient = Vector3::new(1.0, knee, slope);
    let rms = (r.iter().map(|v| v * v).sum::<f64>() / passes.len() as f64).sqrt();
    let fit = SettledFit {
        rate_at_launch_deg_s: rate0,
        rate_at_launch_sigma_deg_s: cov[(0, 0)].max(0.0).sqrt(),
        slope_deg_s_per_day: slope,
        slope_sigma_deg_s_per_day: cov[(1, 1)].max(0.0).sqrt(),
        orientation_day: knee,
        orientation_day_sigma: cov[(2, 2)].max(0.0).sqrt(),
        settled_rate_deg_s: rate0 + slope * knee,
        settled_rate_sigma_deg_s: (settled_gradient.transpose() * cov * settled_gradient)[0]
            .max(0.0)
            .sqrt(),
        residual_rms_deg_s: rms,
        aic: weighted_aicc(passes, weight, &r, PARAMETERS),
    };
    x.iter().all(|v| v.is_finite()).then_some((fit, r))
}

/// The weighted residual sum of the model `x` (w_launch, slope, knee).
fn cost(passes: &[RatePoint], weight: &dyn Fn(&RatePoint) -> f64, x: &Vector3<f64>) -> f64 {
    residuals(passes, x)
        .iter()
        .zip(passes)
        .map(|(r, p)| weight(p) * r * r)
        .sum()
}

/// The best of the knees scanned between the second of the sorted distinct `days` and the last,
/// with its line.
fn best_knee(
    passes: &[RatePoint],
    weight: &dyn Fn(&RatePoint) -> f64,
    days: &[f64],
) -> Option<Vector3<f64>> {
    let mut best: Option<(f64, Vector3<f64>)> = None;
    for pair in days[1..].windows(2) {
        for k in 0..KNEES_PER_INTERVAL {
            let knee = pair[0] + (pair[1] - pair[0]) * k as f64 / KNEES_PER_INTERVAL as f64;
            let Some(line) = line_with_knee(passes, weight, knee) else {
                continue;
            };
            let x = Vector3::new(line[0], line[1], knee);
            let c = cost(passes, weight, &x);
            if best.as_ref().is_none_or(|(b, _)| c < *b) {
                best = Some((c, x));
            }
        }
    }
    best.map(|(_, x)| x)
}

/// Gauss-Newton from `x` with the knee kept in `[lowest, highest)` and the step halved until the
/// cost does not grow: the solution and its J^T W J.
fn refine(
    passes: &[RatePoint],
    weight: &dyn Fn(&RatePoint) -> f64,
    mut x: Vector3<f64>,
    (lowest, highest): (f64, f64),
) -> (Vector3<f64>, Matrix3<f64>) {
    let mut normal = Matrix3::zeros();
    for _ in 0..ITERATIONS {
        let (jtj, jtr) = normal_equations(passes, weight, &x);
        normal = jtj;
        let Some(step) = jtj.try_inverse().map(|n| n * jtr) else {
            break;
        };
        let before = cost(passes, weight, &x);
        let mut scale = 1.0;
        let mut next = x + step;
        while scale > 1e-6
            && !(next[2] >= lowest && next[2] < highest && cost(passes, weight, &next) <= before)
        {
            scale *= 0.5;
            next = x + step * scale;
        }
        if scale <= 1e-6 {
            break;
        }
        let converged = (next - x)
            .iter()
            .zip(x.iter())
            .all(|(d, v)| d.abs() <= 1e-12 * v.abs().max(1.0));
        x = next;
        if converged {
            break;
        }
    }
    // the covariance at the solution itself (the loop's matrix is the one before the last step)
    if normal != Matrix3::zeros() {
        normal = normal_equations(passes, weight, &x).0;
    }
    (x, normal)
}

/// |w| minus the model (w_launch, slope, knee) `x` at each pass, deg/s.
fn residuals(passes: &[RatePoint], x: &Vector3<f64>) -> Vec<f64> {
    passes
        .iter()
        .map(|p| p.rate_deg_s - x[0] - x[1] * p.days_since_launch.min(x[2]))
        .collect()
}

/// The weighted line (w_launch, slope) in min(t, `knee`): `None` when singular.
fn line_with_knee(
    passes: &[RatePoint],
    weight: &dyn Fn(&RatePoint) -> f64,
    knee: f64,
) -> Option<Vector2<f64>> {
    let (n, rhs) = line_normal_equations(passes, weight, &|p| p.days_since_launch.min(knee));
    n.try_inverse().map(|n| n * rhs)
}

/// J^T W J and J^T W r of the model at `x`.
fn normal_equations(
    passes: &[RatePoint],
    weight: &dyn Fn(&RatePoint) -> f64,
    x: &Vector3<f64>,
) -> (Matrix3<f64>, Vector3<f64>) {
    let (mut jtj, mut jtr) = (Matrix3::zeros(), Vector3::zeros());
    for (p, r) in passes.iter().zip(residuals(passes, x)) {
        let t = p.days_since_launch;
        let j = Vector3::new(1.0, t.min(x[2]), if t > x[2] { x[1] } else { 0.0 });
        jtj += j * j.transpose() * weight(p);
        jtr += j * (weight(p) * r);
    }
    (jtj, jtr)
}
