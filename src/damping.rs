//! Multi-pass damping trend: the body rate against days since launch, fitted by a straight line
//! (the paper finds hysteresis damping close to linear: about 36 days from 79 deg/s to magnetic
//! orientation) and by an exponential decay, the better of the two chosen by Akaike's information
//! criterion, with its uncertainty, its goodness of fit and the predicted date of magnetic
//! orientation.
//!
//! # Models
//! - linear: |w|(t) = w_launch + slope t;
//! - exponential: |w|(t) = w_launch exp(-t / tau) (a damping torque proportional to the rate),
//!   started from the straight line through ln |w| and refined by Gauss-Newton on |w| itself;
//!
//! t in days since launch, both by weighted least squares on |w| (weights 1/sigma^2 when every pass
//! gives a sigma, else equal weights with sigma estimated from the residuals). With weights, the
//! covariance is scaled by the reduced chi2 when that exceeds 1 (the per-pass sigmas, from each
//! fit's covariance, know nothing of how far the damping is from the model). The predicted date is
//! where the chosen model reaches the threshold rate; its sigma comes from the fit's covariance by
//! first-order propagation.
//!
//! # Choice and goodness of fit
//! Both models have two parameters, so the corrected AIC (`n ln(RSS_w / n) + 2k + 2k(k+1)/(n-k-1)`,
//! RSS_w the weighted residual sum) picks the one with the smaller weighted residuals; the AIC of
//! each is reported. The chosen model's R^2 (the share of the variance of |w| it explains) is its
//! goodness of fit. No date is predicted from two passes (any two-parameter model fits them
//! exactly: nothing says which holds) or from a fit with R^2 below [`MIN_R_SQUARED`]; the result
//! says why.

use nalgebra::{Matrix2, Vector2};
use serde::Serialize;

use crate::calibrate::history::CalibrationDocument;
use crate::report::{Figure, Series};
use crate::time::Epoch;

/// The body rate taken as magnetic orientation by default, deg/s.
pub const DEFAULT_THRESHOLD_DEG_S: f64 = 1.0;

/// Smallest R^2 of the chosen model for a predicted date: below, the model explains less than 90 %
/// of the variance of the rates, and an extrapolation from it is not backed.
pub const MIN_R_SQUARED: f64 = 0.9;

/// Gauss-Newton iterations of the exponential fit (it converges in a handful from the log-linear
/// start).
const EXPONENTIAL_ITERATIONS: usize = 50;

/// One pass: when, and how fast the body turned.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RatePoint {
    /// Pass name or folder.
    pub pass: String,
    /// Days since launch at the pass start.
    pub days_since_launch: f64,
    /// Mean |w| over the pass, deg/s.
    pub rate_deg_s: f64,
    /// 1-sigma of that mean, deg/s (when known).
    pub rate_sigma_deg_s: Option<f64>,
}

/// The damping model a trend is judged by.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum DampingModel {
    /// |w| = w_launch + slope t.
    #[serde(rename = "linear")]
    Linear,
    /// |w| = w_launch exp(-t / tau).
    #[serde(rename = "exponential")]
    Exponential,
}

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

/// The fitted trend.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DampingFit {
    /// Passes used.
    pub passes: Vec<RatePoint>,
    /// |w| at launch from the line, deg/s.
    pub rate_at_launch_deg_s: f64,
    /// Its 1-sigma, deg/s.
    pub rate_at_launch_sigma_deg_s: f64,
    /// Slope, deg/s per day (negative when damping).
    pub slope_deg_s_per_day: f64,
    /// Its 1-sigma.
    pub slope_sigma_deg_s_per_day: f64,
    /// Residual RMS of the line, deg/s.
    pub residual_rms_deg_s: f64,
    /// Corrected AIC of the line.
    pub linear_aic: f64,
    /// The exponential model (none when a rate is not positive).
    pub exponential: Option<ExponentialFit>,
    /// The model chosen (the smaller AIC).
    pub model: DampingModel,
    /// R^2 of the chosen model on |w|.
    pub r_squared: f64,
    /// Rate taken as magnetic orientation, deg/s.
    pub threshold_deg_s: f64,
    /// Days since launch when the chosen model reaches the threshold (none when it does not
    /// decrease, or when the prediction is withheld).
    pub orientation_day: Option<f64>,
    /// Its 1-sigma, days.
    pub orientation_day_sigma: Option<f64>,
    /// Why no date is predicted from a decreasing model: two passes only, or a poor fit.
    pub prediction_withheld: Option<String>,
    /// The launch time the days count from (ISO 8601 UTC).
    pub launch: String,
    /// The predicted date of magnetic orientation (ISO 8601 UTC).
    pub orientation_date: Option<String>,
}

/// Errors of the damping fit.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum DampingError {
    /// Fewer than two passes, or all at the same day.
    #[error("a damping trend needs passes on at least two different days, found {found}")]
    TooFewPasses {
        /// Distinct days found.
        found: usize,
    },
}

/// The passes of a calibration history (documents in [`crate::calibrate::history::read_folder`]
/// order) of spacecraft `spacecraft` whose attitude fit converged: one point per pass start, the
/// last document of a pass calibrated more than once, days counted from `launch`.
pub fn points_from_history(
    docs: &[(std::path::PathBuf, CalibrationDocument)],
    spacecraft: &str,
    launch: &Epoch,
) -> Vec<RatePoint> {
    let mut by_start: std::collections::BTreeMap<Epoch, RatePoint> = Default::default();
    for (_, doc) in docs {
        let Some(a) = &doc.attitude else { continue };
        let start = doc.pass.start;
        if doc.pass.spacecraft != spacecraft || a.status != "converged" {
            continue;
        }
        by_start.insert(
            start,
            RatePoint {
                pass: doc.pass.start.to_iso8601_ms(),
                days_since_launch: start.seconds_since(launch) / 86_400.0,
                rate_deg_s: a.rate_norm_mean_deg_s,
                rate_sigma_deg_s: a.rate_norm_sigma_deg_s,
            },
        );
    }
    by_start.into_values().collect()
}

/// Fits the trend.
pub fn fit(
    passes: Vec<RatePoint>,
    threshold_deg_s: f64,
    launch: &Epoch,
) -> Result<DampingFit, DampingError> {
    let mut days: Vec<f64> = passes.iter().map(|p| p.days_since_launch).collect();
    days.sort_by(f64::total_cmp);
    days.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
    if days.len() < 2 {
        return Err(DampingError::TooFewPasses { found: days.len() });
    }
    let all_sigma = passes
        .iter()
        .all(|p| p.rate_sigma_deg_s.is_some_and(|s| s > 0.0));
    let weight = |p: &RatePoint| {
        if all_sigma {
            p.rate_sigma_deg_s.map_or(1.0, |s| 1.0 / (s * s))
        } else {
            1.0
        }
    };
    let (n, rhs) = line_normal_equations(&passes, &weight);
    let n_inv = n
        .try_inverse()
        .ok_or(DampingError::TooFewPasses { found: days.len() })?;
    let beta = n_inv * rhs;
    let residuals: Vec<f64> = passes
        .iter()
        .map(|p| p.rate_deg_s - beta[0] - beta[1] * p.days_since_launch)
        .collect();
    let rss: f64 = residuals.iter().map(|r| r * r).sum();
    let cov = scaled_covariance(&n_inv, &passes, &residuals, &weight, all_sigma);
    let line_crossing = line_crossing(&beta, &cov, threshold_deg_s);
    let linear_aic = weighted_aicc(&passes, &weight, &residuals);
    let exponential = exponential_fit(&passes, &weight, all_sigma);
    let exp_aic = exponential.as_ref().map(|(e, _, _)| e.aic);
    let model = match exp_aic {
        Some(a) if a < linear_aic => DampingModel::Exponential,
        _ => DampingModel::Linear,
    };
    let (chosen_residuals, crossing) = match (&exponential, model) {
        (Some((e, r, cov_e)), DampingModel::Exponential) => {
            (r.clone(), exponential_crossing(e, cov_e, threshold_deg_s))
        }
        _ => (residuals.clone(), line_crossing),
    };
    let r_squared = r_squared(&passes, &chosen_residuals);
    let prediction_withheld = crossing.and_then(|_| withheld_reason(days.len(), r_squared, model));
    let crossing = crossing.filter(|_| prediction_withheld.is_none());
    let (orientation_day, orientation_day_sigma) =
        crossing.map_or((None, None), |(t, s)| (Some(t), Some(s)));
    Ok(DampingFit {
        rate_at_launch_deg_s: beta[0],
        rate_at_launch_sigma_deg_s: cov[(0, 0)].sqrt(),
        slope_deg_s_per_day: beta[1],
        slope_sigma_deg_s_per_day: cov[(1, 1)].sqrt(),
        residual_rms_deg_s: (rss / passes.len() as f64).sqrt(),
        linear_aic,
        exponential: exponential.map(|(e, _, _)| e),
        model,
        r_squared,
        threshold_deg_s,
        orientation_date: orientation_day
            .and_then(|d| launch.add_seconds(d * 86_400.0).ok())
            .map(|t| t.to_iso8601_ms()),
        launch: launch.to_iso8601_ms(),
        orientation_day,
        orientation_day_sigma,
        prediction_withheld,
        passes,
    })
}

/// The normal equations of the weighted straight line `rate = b0 + b1 day` (deg/s, days since
/// launch): the normal matrix and the right-hand side.
fn line_normal_equations(
    passes: &[RatePoint],
    weight: &dyn Fn(&RatePoint) -> f64,
) -> (Matrix2<f64>, Vector2<f64>) {
    let (mut n, mut rhs) = (Matrix2::zeros(), Vector2::zeros());
    for p in passes {
        let (x, w) = (Vector2::new(1.0, p.days_since_launch), weight(p));
        n += x * x.transpose() * w;
        rhs += x * (w * p.rate_deg_s);
    }
    (n, rhs)
}

/// The day (since launch) the fitted line `beta` (deg/s, deg/s per day) falls to the threshold
/// (deg/s) and its sigma from the covariance `cov`, days; None when the rate does not fall.
fn line_crossing(
    beta: &Vector2<f64>,
    cov: &Matrix2<f64>,
    threshold_deg_s: f64,
) -> Option<(f64, f64)> {
    (beta[1] < 0.0).then(|| {
        let t = (threshold_deg_s - beta[0]) / beta[1];
        // dt/d(b0) = -1/b1, dt/d(b1) = -(thr - b0)/b1^2
        let g = Vector2::new(
            -1.0 / beta[1],
            -(threshold_deg_s - beta[0]) / (beta[1] * beta[1]),
        );
        (t, (g.transpose() * cov * g)[0].max(0.0).sqrt())
    })
}

/// Why no orientation date is predicted from a fit on `days` distinct days explaining the share
/// `r_squared` of the rates' variance, if it is not.
fn withheld_reason(days: usize, r_squared: f64, model: DampingModel) -> Option<String> {
    if days < 3 {
        Some(format!(
            "passes on {days} days only: any two-parameter model fits them exactly, so nothing backs an extrapolation"
        ))
    } else if r_squared < MIN_R_SQUARED {
        Some(format!(
            "the {} model explains {:.0} % of the variance of the rates (R^2 {r_squared:.3}, at least {MIN_R_SQUARED} needed): a poor fit, so nothing backs an extrapolation",
            model.words(),
            100.0 * r_squared.max(0.0)
        ))
    } else {
        None
    }
}

impl DampingModel {
    /// The model's name.
    pub fn words(self) -> &'static str {
        match self {
            DampingModel::Linear => "linear",
            DampingModel::Exponential => "exponential",
        }
    }
}

/// The covariance of a two-parameter fit from its inverse normal matrix `n_inv` and `residuals`:
/// with per-pass sigmas as weights, scaled by the reduced chi2 when that exceeds 1 (and more than
/// two passes); with equal weights, by the residual variance.
fn scaled_covariance(
    n_inv: &Matrix2<f64>,
    passes: &[RatePoint],
    residuals: &[f64],
    weight: &dyn Fn(&RatePoint) -> f64,
    all_sigma: bool,
) -> Matrix2<f64> {
    let dof = (passes.len() as f64 - 2.0).max(1.0);
    if all_sigma {
        let chi2: f64 = passes
            .iter()
            .zip(residuals)
            .map(|(p, r)| weight(p) * r * r)
            .sum();
        if passes.len() > 2 {
            n_inv * (chi2 / dof).max(1.0)
        } else {
            *n_inv
        }
    } else {
        n_inv * (residuals.iter().map(|r| r * r).sum::<f64>() / dof)
    }
}

/// The corrected AIC of a two-parameter model with weighted residual sum `rss_w` over `n` passes
/// (the small-sample term is left out where `n <= 3` makes it infinite).
/// The AICc of a two-parameter fit of `passes` with `residuals`, weighted by `weight`.
fn weighted_aicc(passes: &[RatePoint], weight: &dyn Fn(&RatePoint) -> f64, r: &[f64]) -> f64 {
    const K: f64 = 2.0;
    let rss_w: f64 = passes.iter().zip(r).map(|(p, r)| weight(p) * r * r).sum();
    let (n, n_f) = (passes.len(), passes.len() as f64);
    let small_sample = if n > 3 {
        2.0 * K * (K + 1.0) / (n_f - K - 1.0)
    } else {
        0.0
    };
    n_f * (rss_w.max(f64::MIN_POSITIVE) / n_f).ln() + 2.0 * K + small_sample
}

/// The share of the variance of |w| the model explains: 1 - RSS / TSS (unweighted).
fn r_squared(passes: &[RatePoint], residuals: &[f64]) -> f64 {
    let n = passes.len().max(1) as f64;
    let mean = passes.iter().map(|p| p.rate_deg_s).sum::<f64>() / n;
    let tss: f64 = passes.iter().map(|p| (p.rate_deg_s - mean).powi(2)).sum();
    let rss: f64 = residuals.iter().map(|r| r * r).sum();
    if tss > 0.0 { 1.0 - rss / tss } else { 1.0 }
}

/// The exponential model by weighted Gauss-Newton on |w| from the line through ln |w|, with its
/// residuals and the covariance of (w_launch, 1/tau); `None` when a rate is not positive or the
/// normal matrix is singular.
fn exponential_fit(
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
        aic: weighted_aicc(passes, weight, &residuals),
    };
    (w0.is_finite() && k.is_finite()).then_some((fit, residuals, cov))
}

/// Days since launch when the exponential reaches `threshold`, with its sigma from the covariance
/// of (w0, k): t = ln(w0 / thr) / k; none when it does not decay or starts below the threshold.
fn exponential_crossing(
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

/// |w| against days since launch with the fitted line and exponential.
pub fn figure(fit: &DampingFit) -> Figure {
    let last = fit
        .passes
        .iter()
        .map(|p| p.days_since_launch)
        .fold(0.0, f64::max)
        .max(fit.orientation_day.unwrap_or(0.0));
    let days = || (0..=50).map(move |k| last * f64::from(k) / 50.0);
    let chosen = |m: DampingModel| {
        if fit.model == m { " (chosen)" } else { "" }
    };
    let mut figure = Figure::new(
        "fig-damping",
        "Body rate against days since launch, with the linear and the exponential damping fits",
        "days since launch",
        "|w|, deg/s",
    )
    .with(Series::points(
        "passes",
        fit.passes
            .iter()
            .map(|p| (p.days_since_launch, p.rate_deg_s))
            .collect(),
    ))
    .with(Series::line(
        &format!("linear fit{}", chosen(DampingModel::Linear)),
        days()
            .map(|t| (t, fit.rate_at_launch_deg_s + fit.slope_deg_s_per_day * t))
            .collect(),
    ));
    if let Some(e) = &fit.exponential {
        figure = figure.with(Series::line(
            &format!("exponential fit{}", chosen(DampingModel::Exponential)),
            days()
                .map(|t| (t, e.rate_at_launch_deg_s * (-t / e.decay_time_days).exp()))
                .collect(),
        ));
    }
    figure.with(Series::line(
        "magnetic orientation threshold",
        vec![(0.0, fit.threshold_deg_s), (last, fit.threshold_deg_s)],
    ))
}

#[cfg(test)]
#[path = "damping_tests.rs"]
mod tests;
