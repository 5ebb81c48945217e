//! Validation of the fitted attitude against the sensors: residuals as quantiles against thresholds.
//!
//! # Default thresholds (from the sensor noise)
//! - magnetometer direction: q95 of the angle between the measured (calibrated) and the predicted
//!   field direction within 1 deg + 4 sigma_dir, sigma_dir = noise / median |B| (the fit's attitude
//!   budget plus the noise);
//! - magnetometer magnitude: q95 of | |B_cal| - |B_IGRF| | within 250 nT + 4 noise (IGRF omits the
//!   crust and the external fields, a few hundred nT in low orbit);
//! - attitude: the fit's status only (converged passes), unless the spacecraft file sets
//!   `validation.attitude_chi2_reduced`.
//!
//! The spacecraft file's `[validation]` table replaces any of them; each check records the value used
//! and its [`ThresholdSource`].

use nalgebra::{Matrix3, Vector3};
use serde::Serialize;

use super::context::PassContext;
use crate::attitude::AttitudeFit;
use crate::calibrate::magnetometer::MagnetometerCalibration;
use crate::frames::from_paper_components;
use crate::validate::{Quantiles, Verdict, stats_words, threshold_words};

/// Fixed part of the direction threshold, deg.
pub const DIRECTION_BASE_DEG: f64 = 1.0;
/// Fixed part of the magnitude threshold, nT.
pub const MAGNITUDE_BASE_NT: f64 = 250.0;
/// Noise multiple in the thresholds.
pub const NOISE_MULTIPLE: f64 = 4.0;

/// Where a threshold comes from (`threshold_source` in `result.json`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum ThresholdSource {
    /// The spacecraft file's `[validation]` table.
    #[serde(rename = "spacecraft file")]
    SpacecraftFile,
    /// The default derived from the sensor noise (and the pass).
    #[serde(rename = "default from sensor noise")]
    SensorNoise,
    /// A fixed default.
    #[serde(rename = "default")]
    Default,
}

/// A threshold and where it comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Threshold {
    /// The value, in the unit of its check.
    pub value: f64,
    /// Its source.
    pub source: ThresholdSource,
}

impl Threshold {
    /// The spacecraft file's value when it gives one, else `default()` from `source`.
    pub fn pick(file: Option<f64>, default: impl FnOnce() -> f64, source: ThresholdSource) -> Self {
        match file {
            Some(value) => Self {
                value,
                source: ThresholdSource::SpacecraftFile,
            },
            None => Self {
                value: default(),
                source,
            },
        }
    }
}

/// One check of one sensor.
#[derive(Debug, Clone, Serialize)]
pub struct Check {
    /// Sensor name (`magnetometer`, `pd1`, `uv`, `ir`, ...).
    pub sensor: String,
    /// What is measured.
    pub metric: String,
    /// Unit of the statistics and the threshold.
    pub unit: String,
    /// Quantiles of the residuals (absent without data).
    pub stats: Option<Quantiles>,
    /// Threshold on q95 (`null`: none, the verdict is the attitude fit's status).
    pub threshold: f64,
    /// Where the threshold comes from.
    pub threshold_source: ThresholdSource,
    /// Outcome.
    pub verdict: Verdict,
}

impl Check {
    /// A check of a sensor without enough valid samples to judge it.
    pub fn insufficient(sensor: &str, metric: &str, unit: &str) -> Self {
        Self {
            sensor: sensor.into(),
            metric: metric.into(),
            unit: unit.into(),
            verdict: Verdict::InsufficientData,
            stats: None,
            threshold: f64::NAN,
            threshold_source: ThresholdSource::Default,
        }
    }

    /// A check that cannot be judged in this pass (`not judged`: what it needs is missing, e.g. the
    /// attitude of a pass whose magnetometer is dead).
    pub fn not_judged(sensor: &str, metric: &str, unit: &str) -> Self {
        Self {
            verdict: Verdict::NotAvailable,
            ..Self::insufficient(sensor, metric, unit)
        }
    }

    /// A check of `values` against a q95 threshold.
    pub fn q95(
        sensor: &str,
        metric: &str,
        unit: &str,
        values: impl IntoIterator<Item = f64>,
        threshold: Threshold,
    ) -> Self {
        let stats = Quantiles::of(values);
        Self {
            sensor: sensor.into(),
            metric: metric.into(),
            unit: unit.into(),
            verdict: Verdict::from_q95(stats.as_ref(), threshold.value),
            stats,
            threshold: threshold.value,
            threshold_source: threshold.source,
        }
    }

    /// The check in one line of words, the same on the console and in the report (without the
    /// verdict): `magnetometer direction residual: q95 0.310 deg (threshold q95 <= 1.200 deg)`, see
    /// [`stats_words`] and [`threshold_words`];
    /// with `q50` and `max` when `full`.
    pub fn words(&self, full: bool) -> String {
        format!(
            "{} {}: {} ({})",
            self.sensor,
            self.metric,
            stats_words(self.stats.as_ref(), &self.unit, full),
            threshold_words(
                self.verdict,
                self.threshold,
                &self.unit,
                self.stats.is_some_and(|q| q.n == 1)
            )
        )
    }
}

/// Per-sample magnetometer residuals of the fitted attitude, for the checks and the report.
pub struct MagResiduals {
    /// Angle between measured and predicted field direction, deg (NaN where missing).
    pub direction_deg: Vec<f64>,
    /// |B_cal| - |B_IGRF|, nT (NaN where missing).
    pub magnitude_nt: Vec<f64>,
    /// Calibrated field, body axes, nT (NaN where missing).
    pub b_cal_body_nt: Vec<Vector3<f64>>,
    /// Predicted field, body axes, nT.
    pub b_pred_body_nt: Vec<Vector3<f64>>,
}

/// The correction C and bias b of B_body = dcm_mag_to_body C (B_meas - b): the attitude fit's joint
/// estimate when it made one, else the magnitude-only calibration (its symmetric matrix).
pub fn correction(
    fit: &AttitudeFit,
    magcal: &MagnetometerCalibration,
) -> (Matrix3<f64>, Vector3<f64>) {
    match &fit.calibration {
        Some(c) => (
            Matrix3::from_fn(|r, k| c.correction[r][k]),
            Vector3::from(c.bias_nt),
        ),
        None => {
            let s = Matrix3::from_fn(|r, k| magcal.matrix[r][k]);
            (
                s.try_inverse().unwrap_or_else(Matrix3::identity),
                Vector3::from(magcal.bias_nt),
            )
        }
    }
}

/// Residuals of every sample.
pub fn mag_residuals(
    ctx: &PassContext,
    fit: &AttitudeFit,
    magcal: &MagnetometerCalibration,
) -> MagResiduals {
    let (c, b) = correction(fit, magcal);
    let s_inv = Matrix3::from_fn(|r, k| magcal.matrix[r][k])
        .try_inverse()
        .unwrap_or_else(Matrix3::identity);
    let mag_to_body = ctx.spacecraft.magnetometer.dcm_body_to_mag.transpose();
    let mut r = MagResiduals {
        direction_deg: vec![],
        magnitude_nt: vec![],
        b_cal_body_nt: vec![],
        b_pred_body_nt: vec![],
    };
    for (k, s) in fit.history.iter().enumerate() {
        let predicted = from_paper_components(s.q_orb_to_body) * ctx.env[k].b_orb_nt;
        let reading = ctx.telemetry.mag_nt[k];
        let (cal, magnitude) = match reading {
            [Some(x), Some(y), Some(z)] => {
                let m = Vector3::new(x, y, z);
                (
                    mag_to_body * (c * (m - b)),
                    (s_inv * (m - Vector3::from(magcal.bias_nt))).norm()
                        - ctx.env[k].b_teme_nt.norm(),
                )
            }
            _ => (Vector3::repeat(f64::NAN), f64::NAN),
        };
        r.direction_deg.push(cal.angle(&predicted).to_degrees());
        r.magnitude_nt.push(magnitude);
        r.b_cal_body_nt.push(cal);
        r.b_pred_body_nt.push(predicted);
    }
    r
}

/// The attitude fit itself: a fit that did not converge (or is ambiguous or unobservable) fails,
/// whatever its residuals; with `validation.attitude_chi2_reduced` in the spacecraft file, so does
/// one whose reduced chi2 exceeds it.
pub fn attitude_check(ctx: &PassContext, fit: &AttitudeFit) -> Check {
    let converged = fit.status == crate::attitude::FitStatus::Converged;
    let limit = ctx.spacecraft.validation.attitude_chi2_reduced;
    let stats = Quantiles::of([fit.statistics.chi2_reduced]);
    let within = match limit {
        Some(l) => Verdict::from_q95(stats.as_ref(), l) != Verdict::Fail,
        None => true,
    };
    Check {
        sensor: "attitude".into(),
        metric: format!("fit status {}, reduced chi2", fit.status.words()),
        unit: "1".into(),
        stats,
        threshold: limit.unwrap_or(f64::NAN),
        threshold_source: if limit.is_some() {
            ThresholdSource::SpacecraftFile
        } else {
            ThresholdSource::Default
        },
        verdict: if converged && within {
            Verdict::Pass
        } else {
            Verdict::Fail
        },
    }
}

/// The magnetometer checks.
pub fn magnetometer_checks(ctx: &PassContext, res: &MagResiduals) -> Vec<Check> {
    let noise = ctx.spacecraft.magnetometer.noise_sigma_nt;
    let median_b =
        Quantiles::of(ctx.env.iter().map(|e| e.b_teme_nt.norm())).map_or(30_000.0, |q| q.q50);
    let sigma_dir_deg = (noise / median_b).to_degrees();
    let file = &ctx.spacecraft.validation;
    let noise_based = ThresholdSource::SensorNoise;
    vec![
        Check::q95(
            "magnetometer",
            "direction residual",
            "deg",
            res.direction_deg.iter().copied(),
            Threshold::pick(
                file.magnetometer_direction_deg,
                || DIRECTION_BASE_DEG + NOISE_MULTIPLE * sigma_dir_deg,
                noise_based,
            ),
        ),
        Check::q95(
            "magnetometer",
            "magnitude residual",
            "nT",
            res.magnitude_nt.iter().map(|m| m.abs()),
            Threshold::pick(
                file.magnetometer_magnitude_nt,
                || MAGNITUDE_BASE_NT + NOISE_MULTIPLE * noise,
                noise_based,
            ),
        ),
    ]
}
