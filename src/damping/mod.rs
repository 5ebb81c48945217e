//! Multi-pass damping trend: the body rate against days since launch, fitted by a straight line
//! (the paper finds hysteresis damping close to linear: about 36 days from 79 deg/s to magnetic
//! orientation) and by an exponential decay, the better of the two chosen by Akaike's information
//! criterion, with its uncertainty, its goodness of fit and the predicted date of magnetic
//! orientation.
//!
//! A third model, linear damping to a settled rate ([`settled`]), holds once passes after the
//! orientation are in: its knee is the day of orientation.
//!
//! # Models
//! - linear: |w|(t) = w_launch + slope t;
//! - exponential: |w|(t) = w_launch exp(-t / tau) (a damping torque proportional to the rate),
//!   started from the straight line through ln |w| and refined by Gauss-Newton on |w| itself;
//! - linear to settled: |w|(t) = w_launch + slope min(t, t_o) ([`settled`]), the day of
//!   orientation t_o a parameter;
//!
//! t in days since launch, both by weighted least squares on |w| (weights 1/sigma^2 when every pass
//! gives a sigma, else equal weights with sigma estimated from the residuals). With weights, the
//! covariance is scaled by the reduced chi2 when that exceeds 1 (the per-pass sigmas, from each
//! fit's covariance, know nothing of how far the damping is from the model). The predicted date is
//! where the chosen model reaches the threshold rate; its sigma comes from the fit's covariance by
//! first-order propagation.
//!
//! # Choice and goodness of fit
//! The corrected AIC (`n ln(RSS_w / n) + 2k + 2k(k+1)/(n-k-1)`, RSS_w the weighted residual sum,
//! k = 2 for the line and the exponential, 3 for linear to settled) picks the model; the AIC of
//! each is reported. The settled model's orientation day is its knee, the day the damping ended,
//! when the rate it settled at is within 2 sigma of at most twice the threshold (the paper's
//! oriented spacecraft kept 1.2 deg/s about Z); a higher level is damping that ended short of
//! orientation, and the result says so. The chosen model's R^2 (the share of the variance of |w| it explains) is its
//! goodness of fit. No date is predicted from two passes (any two-parameter model fits them
//! exactly: nothing says which holds) or from a fit with R^2 below [`MIN_R_SQUARED`]; the result
//! says why.

use nalgebra::{Matrix2, Vector2};
use serde::Serialize;

use crate::calibrate::history::CalibrationDocument;
use crate::report::{Figure, Series};
use crate::time::Epoch;

pub mod exponential;
pub mod settled;

pub use exponential::ExponentialFit;
use exponential::{exponential_crossing, exponential_fit};
pub use settled::SettledFit;

/// The body rate taken as magnetic orientation by default, deg/s.
pub const DEFAULT_THRESHOLD_DEG_S: f64 = 1.0;

/// Smallest R^2 of the chosen model for a predicted date: below, the model explains less than 90 %
/// of the variance of the rates, and an extrapolation from it is not backed.
pub const MIN_R_SQUARED: f64 = 0.9;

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
    /// |w| = w_launch + slope min(t, t_o): linear damping to a settled rate.
    #[serde(rename = "linear_to_settled")]
    LinearToSettled,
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
    /// Linear damping to a settled rate (none when the passes do not determine a knee: passes on
    /// fewer than four days, none after it, or a rate that does not fall).
    pub linear_to_settled: Option<SettledFit>,
    /// The model chosen (the smallest AIC).
    pub model: DampingModel,
    /// R^2 of the chosen model on |w|.
    pub r_squared: f64,
    /// Rate taken as magnetic orientation, deg/s.
    pub threshold_deg_s: f64,
    /// Days since launch when the chosen model reaches the threshold, or the knee of the settled
    /// model (none when it does not decrease, or when the prediction is withheld).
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
    let days = distinct_days(&passes).len();
    if days < 2 {
        return Err(DampingError::TooFewPasses { found: days });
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
    let (beta, cov, residuals) =
        line_fit(&passes, &weight, all_sigma).ok_or(DampingError::TooFewPasses { found: days })?;
    let rss: f64 = residuals.iter().map(|r| r * r).sum();
    let line_crossing = line_crossing(&beta, &cov, threshold_deg_s);
    let linear_aic = weighted_aicc(&passes, &weight, &residuals, 2);
    let exponential = exponential_fit(&passes, &weight, all_sigma);
    let settled = settled::fit(&passes, &weight, all_sigma);
    let model = smallest_aic(&[
        Some((DampingModel::Linear, linear_aic)),
        exponential
            .as_ref()
            .map(|(e, _, _)| (DampingModel::Exponential, e.aic)),
        settled
            .as_ref()
            .map(|(s, _)| (DampingModel::LinearToSettled, s.aic)),
    ]);
    let (chosen_residuals, crossing) = match (model, &exponential, &settled) {
        (DampingModel::Exponential, Some((e, r, cov_e)), _) => {
            (r.clone(), exponential_crossing(e, cov_e, threshold_deg_s))
        }
        (DampingModel::LinearToSettled, _, Some((s, r))) => (
            r.clone(),
            Some((s.orientation_day, s.orientation_day_sigma)),
        ),
        _ => (residuals.clone(), line_crossing),
    };
    let r_squared = r_squared(&passes, &chosen_residuals);
    let short = settled
        .as_ref()
        .filter(|(s, _)| model == DampingModel::LinearToSettled && !s.oriented(threshold_deg_s))
        .map(|(s, _)| s.short_of_orientation(threshold_deg_s));
    let prediction_withheld =
        short.or_else(|| crossing.and_then(|_| withheld_reason(days, r_squared, model)));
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
        linear_to_settled: settled.map(|(s, _)| s),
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

/// The different days the passes fall on, in order.
fn distinct_days(passes: &[RatePoint]) -> Vec<f64> {
    let mut days: Vec<f64> = passes.iter().map(|p| p.days_since_launch).collect();
    days.sort_by(f64::total_cmp);
    days.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
    days
}

/// The model of the smallest AIC among those fitted (the first of equal ones; the line when none).
fn smallest_aic(candidates: &[Option<(DampingModel, f64)>]) -> DampingModel {
    candidates
        .iter()
        .flatten()
        .fold(None, |best: Option<(DampingModel, f64)>, &c| match best {
            Some(b) if b.1 <= c.1 => Some(b),
            _ => Some(c),
        })
        .map_or(DampingModel::Linear, |b| b.0)
}

/// The weighted straight line (w_launch, slope), its covariance and residuals; `None` when
/// singular.
fn line_fit(
    passes: &[RatePoint],
    weight: &dyn Fn(&RatePoint) -> f64,
    all_sigma: bool,
) -> Option<(Vector2<f64>, Matrix2<f64>, Vec<f64>)> {
    let (n, rhs) = line_normal_equations(passes, weight, &|p| p.days_since_launch);
    let n_inv = n.try_inverse()?;
    let beta = n_inv * rhs;
    let residuals: Vec<f64> = passes
        .iter()
        .map(|p| p.rate_deg_s - beta[0] - beta[1] * p.days_since_launch)
        .collect();
    let cov = scaled_covariance(&n_inv, passes, &residuals, weight, all_sigma);
    Some((beta, cov, residuals))
}

/// The normal equations of the weighted straight line `rate = b0 + b1 x` (deg/s), `x` the
/// `abscissa` of each pass in days (the days since launch, or the settled model's min(t, knee)):
/// the normal matrix and the right-hand side.
pub(super) fn line_normal_equations(
    passes: &[RatePoint],
    weight: &dyn Fn(&RatePoint) -> f64,
    abscissa: &dyn Fn(&RatePoint) -> f64,
) -> (Matrix2<f64>, Vector2<f64>) {
    let (mut n, mut rhs) = (Matrix2::zeros(), Vector2::zeros());
    for p in passes {
        let (x, w) = (Vector2::new(1.0, abscissa(p)), weight(p));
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
            DampingModel::LinearToSettled => "linear-to-settled",
        }
    }
}

/// The factor that scales the inverse normal matrix of a fit of `parameters` unknowns to its
/// covariance, from its `residuals`: with per-pass sigmas as weights, the reduced chi2 when that
/// exceeds 1 (and there are more passes than unknowns); with equal weights, the residual variance.
fn covariance_scale(
    passes: &[RatePoint],
    residuals: &[f64],
    weight: &dyn Fn(&RatePoint) -> f64,
    all_sigma: bool,
    parameters: usize,
) -> f64 {
    let dof = (passes.len() as f64 - parameters as f64).max(1.0);
    if all_sigma {
        let chi2: f64 = passes
            .iter()
            .zip(residuals)
            .map(|(p, r)| weight(p) * r * r)
            .sum();
        if passes.len() > parameters {
            (chi2 / dof).max(1.0)
        } else {
            1.0
        }
    } else {
        residuals.iter().map(|r| r * r).sum::<f64>() / dof
    }
}

/// The covariance of a two-parameter fit from its inverse normal matrix `n_inv` and `residuals`
/// ([`covariance_scale`]).
fn scaled_covariance(
    n_inv: &Matrix2<f64>,
    passes: &[RatePoint],
    residuals: &[f64],
    weight: &dyn Fn(&RatePoint) -> f64,
    all_sigma: bool,
) -> Matrix2<f64> {
    n_inv * covariance_scale(passes, residuals, weight, all_sigma, 2)
}

/// The corrected AIC (`n ln(RSS_w / n) + 2k + 2k(k+1)/(n-k-1)`) of a fit of `parameters` unknowns
/// to `passes` with residuals `r` weighted by `weight` (the small-sample term left out where
/// `n <= k + 1` makes it infinite).
fn weighted_aicc(
    passes: &[RatePoint],
    weight: &dyn Fn(&RatePoint) -> f64,
    r: &[f64],
    parameters: usize,
) -> f64 {
    let k = parameters as f64;
    let rss_w: f64 = passes.iter().zip(r).map(|(p, r)| weight(p) * r * r).sum();
    let (n, n_f) = (passes.len(), passes.len() as f64);
    let small_sample = if n > parameters + 1 {
        2.0 * k * (k + 1.0) / (n_f - k - 1.0)
    } else {
        0.0
    };
    n_f * (rss_w.max(f64::MIN_POSITIVE) / n_f).ln() + 2.0 * k + small_sample
}

/// The share of the variance of |w| the model explains: 1 - RSS / TSS (unweighted).
fn r_squared(passes: &[RatePoint], residuals: &[f64]) -> f64 {
    let n = passes.len().max(1) as f64;
    let mean = passes.iter().map(|p| p.rate_deg_s).sum::<f64>() / n;
    let tss: f64 = passes.iter().map(|p| (p.rate_deg_s - mean).powi(2)).sum();
    let rss: f64 = residuals.iter().map(|r| r * r).sum();
    if tss > 0.0 { 1.0 - rss / tss } else { 1.0 }
}

/// |w| against days since launch with the fitted line, exponential and linear to settled.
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
        "Body rate against days since launch, with the linear, exponential and linear-to-settled damping fits",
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
    if let Some(s) = &fit.linear_to_settled {
        figure = figure.with(Series::line(
            &format!(
                "linear to settled fit{}",
                chosen(DampingModel::LinearToSettled)
            ),
            days().map(|t| (t, s.rate_deg_s(t))).collect(),
        ));
    }
    figure.with(Series::line(
        "magnetic orientation threshold",
        vec![(0.0, fit.threshold_deg_s), (last, fit.threshold_deg_s)],
    ))
}

#[cfg(test)]
mod tests;
