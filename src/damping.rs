//! Multi-pass damping trend: the body rate against days since launch, fitted by a straight line
//! (the paper finds hysteresis damping close to linear: about 36 days from 79 deg/s to magnetic
//! orientation), with its uncertainty and the predicted date of magnetic orientation.
//!
//! # Model
//! |w|(t) = w_launch + slope t, t in days since launch, by weighted least squares (weights 1/sigma^2
//! when every pass gives a sigma, else equal weights with sigma estimated from the residuals). With
//! weights, the covariance is scaled by the reduced chi2 when that exceeds 1 (the per-pass sigmas,
//! from each fit's covariance, know nothing of how far the damping is from a line). The
//! predicted date is where the line reaches the threshold rate; its sigma comes from the fit's
//! covariance by first-order propagation.

use nalgebra::{Matrix2, Vector2};
use serde::Serialize;

use crate::calibrate::history::CalibrationDocument;
use crate::report::{Figure, Series};
use crate::time::Epoch;

/// The body rate taken as magnetic orientation by default, deg/s.
pub const DEFAULT_THRESHOLD_DEG_S: f64 = 1.0;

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
    /// Residual RMS, deg/s.
    pub residual_rms_deg_s: f64,
    /// Rate taken as magnetic orientation, deg/s.
    pub threshold_deg_s: f64,
    /// Days since launch when the line reaches the threshold (none when it does not decrease).
    pub orientation_day: Option<f64>,
    /// Its 1-sigma, days.
    pub orientation_day_sigma: Option<f64>,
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
        let Ok(start) = Epoch::parse_iso8601(&doc.pass.start) else {
            continue;
        };
        if doc.pass.spacecraft != spacecraft || a.status != "converged" {
            continue;
        }
        by_start.insert(
            start,
            RatePoint {
                pass: doc.pass.start.clone(),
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
    let (mut n, mut rhs) = (Matrix2::zeros(), Vector2::zeros());
    for p in &passes {
        let (x, w) = (Vector2::new(1.0, p.days_since_launch), weight(p));
        n += x * x.transpose() * w;
        rhs += x * (w * p.rate_deg_s);
    }
    let n_inv = n
        .try_inverse()
        .ok_or(DampingError::TooFewPasses { found: days.len() })?;
    let beta = n_inv * rhs;
    let residuals: Vec<f64> = passes
        .iter()
        .map(|p| p.rate_deg_s - beta[0] - beta[1] * p.days_since_launch)
        .collect();
    let rss: f64 = residuals.iter().map(|r| r * r).sum();
    let dof = (passes.len() as f64 - 2.0).max(1.0);
    let cov = if all_sigma {
        let chi2: f64 = passes
            .iter()
            .zip(&residuals)
            .map(|(p, r)| weight(p) * r * r)
            .sum();
        if passes.len() > 2 {
            n_inv * (chi2 / dof).max(1.0)
        } else {
            n_inv
        }
    } else {
        n_inv * (rss / dof)
    };
    let (orientation_day, orientation_day_sigma) = if beta[1] < 0.0 {
        let t = (threshold_deg_s - beta[0]) / beta[1];
        // dt/d(b0) = -1/b1, dt/d(b1) = -(thr - b0)/b1^2
        let g = Vector2::new(
            -1.0 / beta[1],
            -(threshold_deg_s - beta[0]) / (beta[1] * beta[1]),
        );
        (Some(t), Some((g.transpose() * cov * g)[0].max(0.0).sqrt()))
    } else {
        (None, None)
    };
    Ok(DampingFit {
        rate_at_launch_deg_s: beta[0],
        rate_at_launch_sigma_deg_s: cov[(0, 0)].sqrt(),
        slope_deg_s_per_day: beta[1],
        slope_sigma_deg_s_per_day: cov[(1, 1)].sqrt(),
        residual_rms_deg_s: (rss / passes.len() as f64).sqrt(),
        threshold_deg_s,
        orientation_date: orientation_day
            .and_then(|d| launch.add_seconds(d * 86_400.0).ok())
            .map(|t| t.to_iso8601_ms()),
        launch: launch.to_iso8601_ms(),
        orientation_day,
        orientation_day_sigma,
        passes,
    })
}

/// |w| against days since launch with the fitted line.
pub fn figure(fit: &DampingFit) -> Figure {
    let last = fit
        .passes
        .iter()
        .map(|p| p.days_since_launch)
        .fold(0.0, f64::max)
        .max(fit.orientation_day.unwrap_or(0.0));
    let line = (0..=50).map(|k| {
        let t = last * f64::from(k) / 50.0;
        (t, fit.rate_at_launch_deg_s + fit.slope_deg_s_per_day * t)
    });
    Figure::new(
        "fig-damping",
        "Body rate against days since launch, with the linear damping fit",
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
    .with(Series::line("fit", line.collect()))
    .with(Series::line(
        "magnetic orientation threshold",
        vec![(0.0, fit.threshold_deg_s), (last, fit.threshold_deg_s)],
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn launch() -> Epoch {
        Epoch::parse_iso8601("2017-08-17T15:21:00Z").unwrap()
    }

    fn point(day: f64, rate: f64) -> RatePoint {
        RatePoint {
            pass: format!("d{day}"),
            days_since_launch: day,
            rate_deg_s: rate,
            rate_sigma_deg_s: None,
        }
    }

    #[test]
    fn recovers_a_line_and_its_crossing() {
        // 79 deg/s at launch, reaching 1 deg/s at day 36: slope -78/36 deg/s per day.
        let slope = -78.0 / 36.0;
        let passes: Vec<RatePoint> = [2.0, 6.0, 11.0, 20.0, 30.0]
            .iter()
            .map(|&d| point(d, 79.0 + slope * d))
            .collect();
        let f = fit(passes, 1.0, &launch()).unwrap();
        assert!(
            (f.rate_at_launch_deg_s - 79.0).abs() < 1e-9
                && (f.slope_deg_s_per_day - slope).abs() < 1e-9
        );
        assert!((f.orientation_day.unwrap() - 36.0).abs() < 1e-9);
        assert!(f.orientation_day_sigma.unwrap() < 1e-6);
        assert_eq!(
            f.orientation_date.as_deref(),
            Some("2017-09-22T15:21:00.000Z")
        );
    }

    /// Days since launch and |w| of five noisy passes, deg/s.
    const NOISY: [(f64, f64); 5] = [
        (2.0, 75.0),
        (6.0, 67.0),
        (11.0, 54.0),
        (20.0, 38.0),
        (30.0, 13.0),
    ];

    #[test]
    fn noisy_rates_give_an_honest_sigma_and_too_few_passes_fail() {
        let passes: Vec<RatePoint> = NOISY.iter().map(|&(d, r)| point(d, r)).collect();
        let f = fit(passes, 1.0, &launch()).unwrap();
        assert!(f.slope_sigma_deg_s_per_day > 0.0 && f.orientation_day_sigma.unwrap() > 0.0);
        // Per-pass sigmas far below the scatter about the line: the scatter sets the 1-sigma.
        let tight: Vec<RatePoint> = NOISY
            .iter()
            .map(|&(d, r)| RatePoint {
                rate_sigma_deg_s: Some(1e-4),
                ..point(d, r)
            })
            .collect();
        let g = fit(tight, 1.0, &launch()).unwrap();
        let ratio = g.slope_sigma_deg_s_per_day / f.slope_sigma_deg_s_per_day;
        assert!((ratio - 1.0).abs() < 1e-9, "sigma ratio {ratio}");
        assert!(matches!(
            fit(vec![point(3.0, 50.0), point(3.0, 40.0)], 1.0, &launch()),
            Err(DampingError::TooFewPasses { found: 1 })
        ));
    }
}
