//! The validation step of a pass: the residual series of every sensor judged by
//! [`crate::validate::sensor_checks`], the final calibration chosen and judged for plausibility
//! ([`crate::validate::plausibility`]), and the failures isolated to their likely cause
//! ([`crate::validate::isolation`]).

use nalgebra::Matrix3;
use serde::Serialize;

use super::context::PassContext;
use crate::attitude::{AttitudeFit, FitStatus};
use crate::calibrate::final_calibration::{CalibrationSource, FinalCalibration, FinalMagnetometer};
use crate::calibrate::magnetometer::MagnetometerCalibration;
use crate::calibrate::optical::OpticalCalibration;
use crate::frames::rows_of as rows;
use crate::validate::isolation::{LikelyCause, isolate};
use crate::validate::magnetometer_residuals::{self as mag, MagResiduals};
use crate::validate::optical_residuals::{self as optical, OpticalResiduals};
use crate::validate::plausibility::{self, PhotodiodeLevels};
use crate::validate::sensor_checks::{self, PassSeries};
use crate::validate::{Check, Verdict};

/// Verdicts of the validation (`validation` in `result.json`).
#[derive(Debug, Clone, Serialize)]
pub struct Validation {
    /// Every check.
    pub checks: Vec<Check>,
    /// `pass` when no check failed.
    pub overall: Verdict,
    /// Sensors with a failed check (or `insufficient_data`), sorted.
    pub failed: Vec<String>,
    /// The sensors the failures point to, most likely first (empty when none failed).
    pub likely_causes: Vec<LikelyCause>,
    /// The false-alarm probability of each error-model threshold.
    pub false_alarm_probability: f64,
}

/// The verdicts of `checks`, with the failures isolated.
pub(super) fn verdicts(mut checks: Vec<Check>, false_alarm_probability: f64) -> Validation {
    let likely_causes = isolate(&mut checks);
    let mut failed: Vec<String> = checks
        .iter()
        .filter(|c| c.failed())
        .map(|c| c.sensor.clone())
        .collect();
    failed.sort();
    failed.dedup();
    let overall = if failed.is_empty() {
        Verdict::Pass
    } else {
        Verdict::Fail
    };
    Validation {
        checks,
        overall,
        failed,
        likely_causes,
        false_alarm_probability,
    }
}

/// The magnetometer calibration a pass hands on: the joint one when the attitude fit converged
/// with one, else the magnitude-only one.
pub(super) fn final_magnetometer(
    magcal: &MagnetometerCalibration,
    fit: &AttitudeFit,
) -> FinalMagnetometer {
    match (&fit.calibration, fit.status) {
        (Some(c), FitStatus::Converged) => FinalMagnetometer {
            source: CalibrationSource::Joint,
            bias_nt: c.bias_nt.into(),
            bias_sigma_nt: c.bias_sigma_nt.into(),
            correction: rows(&c.correction),
            correction_sigma: rows(&c.correction_sigma),
            matrix: rows(&c.matrix),
        },
        _ => FinalMagnetometer::magnitude_only(magcal),
    }
}

/// Validates a pass: its checks, the final calibration and its plausibility, and the residual
/// series judged.
pub(super) fn validate_pass(
    ctx: &PassContext,
    fit: &AttitudeFit,
    magcal: &MagnetometerCalibration,
    optical_cal: &OpticalCalibration,
    optical_residuals: &mut OpticalResiduals,
    mag_residuals: &MagResiduals,
) -> (Validation, FinalCalibration, PassSeries) {
    let sc = &ctx.spacecraft;
    let pass = ctx.pass_data();
    let (photodiodes, uv, ir) = optical::series(&pass, fit, optical_cal, optical_residuals);
    let series = PassSeries {
        fit: mag::fit_summary(fit),
        magnetometer: mag::mag_series(&pass, mag_residuals),
        photodiodes,
        uv,
        ir,
    };
    let mut all = sensor_checks::judge(&series, &sc.validation);
    let calibration = FinalCalibration::new(final_magnetometer(magcal, fit), Some(optical_cal));
    let dcm_mag_to_body: Matrix3<f64> = sc.magnetometer.dcm_body_to_mag.transpose();
    all.extend(plausibility::magnetometer(
        &calibration.magnetometer.correction(),
        &dcm_mag_to_body,
        calibration.magnetometer.source == CalibrationSource::Joint,
        &sc.validation,
    ));
    for (pd, c) in sc.photodiodes.iter().zip(&optical_cal.photodiodes) {
        if let (true, Some(i0_counts), Some(dark_counts)) = (c.status.is_usable(), c.i0, c.dark) {
            let levels = PhotodiodeLevels {
                i0_counts,
                dark_counts,
            };
            all.extend(plausibility::photodiode(pd, &levels, &sc.validation));
        }
    }
    let p = sensor_checks::false_alarm_probability(&sc.validation);
    (verdicts(all, p), calibration, series)
}
