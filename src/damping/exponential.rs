//! Exponential damping: |w|(t) = w_launch exp(-t / tau) (a damping torque proportional to the
//! rate), started from the straight line through ln |w| and refined by weighted Gauss-Newton on
//! |w| itself.

use nalgebra::{Matrix2, Vector2};
use serde::Serialize;

use super::{RatePoint, scaled_covariance, weighted_aicc};

/// Gauss-Newton iterations of the exponential fit (it converges in a handful from the log-linear
/// start).
const EXPONENTIAL_ITERATIONS: usize = 50;

/// The exponential model's fit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ExponentialFit {
    /// |w| at launch, deg/s.
    pub rate_at_launch_deg_s: f64,
    /// Its 1-sigma, deg/s.
    pub rate_at_launch_sigma_deg_s: f64,
    /// Decay time tau, days.
    pub decay_time_days: f64,
    /// Its 1-sigma, days.
    pub decay_time_sigma_days: f64,
    /// Residual RMS, deg/s.
    pub residual_rms_deg_s: f64,
    /// Corrected AIC.
    pub aic: f64,
}

/// The exponential model by weighted Gauss-Newton on |w| from the line through ln |w|, with its
/// residuals and the covariance of (w_launch, 1/tau); `None` when a rate is not positive or the
/// normal matrix is singular.
pub(super) fn exponential_fit(
    passes: &[RatePoint],
    weight: &dyn Fn(&RatePoint) -> f64,
    all_sigma: bool,
) -> Option<(ExponentialFit, Vec<f64>, Matrix2<f64>)> {
    if passes
        .iter()
        .any(|p| p.rate_deg_s.is_nan() || p.rate_deg_s <= 0.0)
    {
        return None;
    }
    // Start: ln |w| = ln w0 - k t, unweighted.
    let (mut n, mut rhs) = (Matrix2::zeros(), Vector2::zeros());
    for p in passes {
        let x = Vector2::new(1.0, -p.days_since_launch);
        n += x * x.transpose();
        rhs += x * p.rate_deg_s.ln();
    }
    let start = n.try_inverse()? * rhs;
    let (mut w0, mut k) = (start[0].exp(), start[1]);
    let model = |w0: f64, k: f64, t: f64| w0 * (-k * t).exp();
    let cost = |w0: f64, k: f64| -> f64 {
        passes
            .iter()
            .map(|p| weight(p) * (p.rate_deg_s - model(w0, k, p.days_since_launch)).powi(2))
            .sum()
    };
    let mut normal = Matrix2::zeros();
    for _ in 0..EXPONENTIAL_ITERATIONS {
        let (mut jtj, mut jtr) = (Matrix2::zeros(), Vector2::zeros());
        for p in passes {
            let e = (-k * p.days_since_launch).exp();
            let j = Vector2::new(e, -w0 * p.days_since_launch * e);
            let r = p.rate_deg_s - w0 * e;
            jtj += j * j.transpose() * weight(p);
            jtr += j * (weight(p) * r);
        }
        normal = jtj;
        let step = jtj.try_inverse()? * jtr;
        // Halve the step until the cost does not grow.
        let (before, mut scale) = (cost(w0, k), 1.0);
        while scale > 1e-6 && cost(w0 + scale * step[0], k + scale * step[1]) > before {
            scale *= 0.5;
        }
        let (dw, dk) = (scale * step[0], scale * step[1]);
        w0 += dw;
        k += dk;
        if dw.abs() <= 1e-12 * w0.abs() && dk.abs() <= 1e-12 * k.abs().max(1e-9) {
            break;
        }
    }
    let residuals: Vec<f64> = passes
        .iter()
        .map(|p| p.rate_deg_s - model(w0, k, p.days_since_launch))
        .collect();
    let cov = scaled_covariance(
        &normal.try_inverse()?,
        passes,
        &residuals,
        weight,
        all_sigma,
    );
    let rms = (residuals.iter().map(|r| r * r).sum::<f64>() / passes.len() as f64).sqrt();
    // tau = 1/k: sigma_tau = sigma_k / k^2
    let fit = ExponentialFit {
        rate_at_launch_deg_s: w0,
        rate_at_launch_sigma_deg_s: cov[(0, 0)].max(0.0).sqrt(),
        decay_time_days: 1.0 / k,
        decay_time_sigma_days: cov[(1, 1)].max(0.0).sqrt() / (k * k),
        residual_rms_deg_s: rms,
        aic: weighted_aicc(passes, weight, &residuals, 2),
    };
    (w0.is_finite() && k.is_finite()).then_some((fit, residuals, cov))
}

/// Days since launch when the exponential reaches `threshold`, with its sigma from the covariance
/// of (w0, k): t = ln(w0 / thr) / k; none when it does not decay or starts below the threshold.
pub(super) fn exponential_crossing(
    e: &ExponentialFit,
    cov: &Matrix2<f64>,
    threshold: f64,
) -> Option<(f64, f64)> {
    let (w0, k) = (e.rate_at_launch_deg_s, 1.0 / e.decay_time_days);
    if !(k > 0.0 && w0 > threshold) {
        return None;
    }
    let t = (w0 / threshold).ln() / k;
    // dt/dw0 = 1 / (w0 k), dt/dk = -t / k
    let g = Vector2::new(1.0 / (w0 * k), -t / k);
    Some((t, (g.transpose() * cov * g)[0].max(0.0).sqrt()))
}
