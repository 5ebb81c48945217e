//! The residuals of a pass's magnetometer and attitude fit as the validation judges them: series
//! with their expected spread ([`super::spread`]); the checks themselves are
//! [`super::sensor_checks`].

use nalgebra::{Matrix3, Vector3};

use super::error_model::ResidualSeries;
use super::pass::PassData;
use super::sensor_checks::{FitSummary, MagnetometerSeries};
use super::spread;
use crate::attitude::AttitudeFit;
use crate::calibrate::magnetometer::MagnetometerCalibration;

/// Per-sample magnetometer residuals of the fitted attitude, for the checks and the report.
pub struct MagResiduals {
    /// Angle between measured and predicted field direction, deg (None without a reading).
    pub direction_deg: Vec<Option<f64>>,
    /// |B_cal| - |B_IGRF|, nT (None without a reading).
    pub magnitude_nt: Vec<Option<f64>>,
    /// Calibrated field, body axes, nT (None without a reading).
    pub b_cal_body_nt: Vec<Option<Vector3<f64>>>,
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
        Some(c) => (c.correction, c.bias_nt),
        None => (
            magcal
                .matrix
                .try_inverse()
                .unwrap_or_else(Matrix3::identity),
            magcal.bias_nt,
        ),
    }
}

/// Residuals of every sample.
pub fn mag_residuals(
    pass: &PassData<'_>,
    fit: &AttitudeFit,
    magcal: &MagnetometerCalibration,
) -> MagResiduals {
    let (c, b) = correction(fit, magcal);
    let s_inv = magcal
        .matrix
        .try_inverse()
        .unwrap_or_else(Matrix3::identity);
    let mag_to_body = pass.spacecraft.magnetometer.dcm_body_to_mag.transpose();
    let mut r = MagResiduals {
        direction_deg: vec![],
        magnitude_nt: vec![],
        b_cal_body_nt: vec![],
        b_pred_body_nt: vec![],
    };
    for (k, s) in fit.history.iter().enumerate() {
        let predicted = s.q_orb_to_body * pass.env[k].b_orb_nt;
        let reading = pass.telemetry.mag_reading_nt(k);
        let cal = reading.map(|m| mag_to_body * (c * (m - b)));
        let magnitude =
            reading.map(|m| (s_inv * (m - magcal.bias_nt)).norm() - pass.env[k].b_teme_nt.norm());
        r.direction_deg
            .push(cal.map(|cal| cal.angle(&predicted).to_degrees()));
        r.magnitude_nt.push(magnitude);
        r.b_cal_body_nt.push(cal);
        r.b_pred_body_nt.push(predicted);
    }
    r
}

/// What the attitude check judges of the fit.
pub fn fit_summary(fit: &AttitudeFit) -> FitSummary {
    FitSummary {
        status: fit.status,
        chi2_reduced: fit.statistics.chi2_reduced,
        rows: 3 * (fit.statistics.samples + fit.statistics.sun_samples)
            + fit.statistics.sun_photodiode_equations,
    }
}

/// The magnetometer's residual series with their spread.
pub fn mag_series(pass: &PassData<'_>, r: &MagResiduals) -> MagnetometerSeries {
    let noise = pass.spacecraft.magnetometer.noise_sigma_nt;
    let mut out = MagnetometerSeries {
        direction_deg: ResidualSeries::new(),
        magnitude_nt: ResidualSeries::new(),
    };
    for (k, t) in pass
        .offsets_s()
        .into_iter()
        .enumerate()
        .take(r.direction_deg.len())
    {
        let b_norm = r.b_pred_body_nt[k].norm();
        let d = spread::mag_direction_rad(noise, b_norm);
        if let Some(direction_deg) = r.direction_deg[k] {
            out.direction_deg.push_at(
                t,
                direction_deg,
                d.independent.to_degrees(),
                d.common.to_degrees(),
            );
        }
        let m = spread::mag_magnitude_nt(noise);
        if let Some(magnitude_nt) = r.magnitude_nt[k] {
            out.magnitude_nt
                .push_at(t, magnitude_nt, m.independent, m.common);
        }
    }
    out.direction_deg.shrink_to_fit();
    out.magnitude_nt.shrink_to_fit();
    out
}
