//! UV sun sensor: I0 and dark level against the attitude, then the Sun incidence angle from the
//! output compared with the angle the attitude predicts.
//!
//! ```text
//! I_k = dark + I0 illum_k c_k + noise       (no albedo: the Earth absorbs UV)
//! phi_meas = acos((I - dark) / (I0 illum)), phi_pred = angle(axis, Sun in body axes)
//! ```
//!
//! The fit is the constrained least squares of [`super::lsq`] (dark >= 0, I0 >= floor), leaving out
//! samples with the predicted Sun near the cone edge. Angles are compared where the predicted Sun is
//! inside the cone by more than the margin and the Sun is fully lit.
//!
//! # Units
//! Counts; angle residuals in deg.
//!
//! # References
//! Paper section 2.2 (the UV sensor gives the Sun incidence angle free of albedo).

use nalgebra::{DMatrix, DVector};
use serde::Serialize;

use super::geometry::PassGeometry;
use super::lsq::{self, Constraint, FitStatus};
use crate::sensors::cosine_in_cone;
use crate::sensors::uv::angle_from_output;
use crate::spacecraft::UvSensor;

/// Settings of the UV calibration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UvSettings {
    /// Samples with the predicted Sun this close to the cone edge are not fitted nor compared, rad.
    /// Default 2 deg.
    pub cone_edge_margin_rad: f64,
    /// Floor of I0 in the fit, counts. Default 1.
    pub i0_min_counts: f64,
    /// Smallest lit fraction for an angle comparison. Default 0.999.
    pub angle_illum_min: f64,
}

impl Default for UvSettings {
    fn default() -> Self {
        Self {
            cone_edge_margin_rad: 2f64.to_radians(),
            i0_min_counts: 1.0,
            angle_illum_min: 0.999,
        }
    }
}

impl UvSettings {
    /// Checks the ranges: margin in [0, pi/2), positive I0 floor, lit fraction in (0, 1].
    pub fn validate(&self) -> super::Result<()> {
        use super::{check_setting as check, is_margin, is_positive};
        check(
            "uv.cone_edge_margin_rad",
            self.cone_edge_margin_rad,
            is_margin(self.cone_edge_margin_rad),
            "[0, pi/2)",
        )?;
        check(
            "uv.i0_min_counts",
            self.i0_min_counts,
            is_positive(self.i0_min_counts),
            "a positive number",
        )?;
        let f = self.angle_illum_min;
        check("uv.angle_illum_min", f, f > 0.0 && f <= 1.0, "(0, 1]")
    }
}

/// The UV calibration (JSON `uv`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct UvCalibration {
    /// How the fit ended.
    pub status: FitStatus,
    /// Output for the Sun on the axis, counts (None when unobservable: JSON null).
    pub i0: Option<f64>,
    /// 1-sigma of `i0`, counts.
    pub i0_sigma: Option<f64>,
    /// Dark level, counts.
    pub dark: Option<f64>,
    /// 1-sigma of `dark`, counts.
    pub dark_sigma: Option<f64>,
    /// Constraints active at the solution.
    pub active_constraints: Vec<&'static str>,
    /// Residual RMS of the fit, counts.
    pub residual_rms_counts: Option<f64>,
    /// Samples in the fit.
    pub samples_used: usize,
    /// RMS of measured minus predicted incidence angle where the Sun is inside the cone, deg
    /// (None without such samples).
    pub angle_residual_rms_deg: Option<f64>,
    /// Largest absolute angle residual, deg.
    pub angle_residual_max_deg: f64,
    /// Samples in the angle comparison.
    pub angle_samples: usize,
    /// Samples inside the cone whose output was at or below the dark level (no angle).
    pub angle_rejected: usize,
}

/// Calibrates the UV sensor from its outputs, one per sample of `geometry`.
pub fn calibrate(
    uv: &UvSensor,
    values: &[Option<f64>],
    geometry: &PassGeometry,
    settings: &UvSettings,
) -> UvCalibration {
    let axis = uv.axis_body.normalize();
    let cos_lo = (uv.half_angle_rad + settings.cone_edge_margin_rad).cos();
    let cos_hi = (uv.half_angle_rad - settings.cone_edge_margin_rad).cos();
    let (mut direct, mut output) = (vec![], vec![]);
    for (k, value) in values.iter().enumerate().take(geometry.len()) {
        let Some(v) = value.filter(|v| v.is_finite()) else {
            continue;
        };
        let sun = &geometry.sun_body_unit[k];
        let illum = crate::sensors::unit_fraction(geometry.illum[k]);
        let cos_phi = axis.dot(sun);
        if illum > 0.0 && cos_phi > cos_lo && cos_phi < cos_hi {
            continue;
        }
        direct.push(illum * cosine_in_cone(&axis, sun, uv.half_angle_rad));
        output.push(v);
    }
    let n = output.len();
    let x = DMatrix::from_fn(n, 2, |i, j| if j == 0 { 1.0 } else { direct[i] });
    let constraints = [
        Constraint {
            coeffs: vec![-1.0, 0.0],
            bound: 0.0,
            name: "dark >= 0",
        },
        Constraint {
            coeffs: vec![0.0, -1.0],
            bound: -settings.i0_min_counts,
            name: "i0 >= i0_min_counts",
        },
    ];
    let fit = lsq::solve(&x, &DVector::from_column_slice(&output), &constraints);
    let (dark, i0) = (fit.value(0), fit.value(1));
    let angles = match (i0, dark) {
        (Some(i0), Some(dark)) => angle_residuals(&axis, uv, values, geometry, settings, i0, dark),
        _ => AngleStats::default(),
    };
    UvCalibration {
        status: fit.status,
        i0,
        i0_sigma: fit.sigma(1),
        dark,
        dark_sigma: fit.sigma(0),
        active_constraints: fit.active.clone(),
        residual_rms_counts: fit.residual_rms,
        samples_used: n,
        angle_residual_rms_deg: angles.rms_deg,
        angle_residual_max_deg: angles.max_deg,
        angle_samples: angles.count,
        angle_rejected: angles.rejected,
    }
}

#[derive(Default)]
struct AngleStats {
    rms_deg: Option<f64>,
    max_deg: f64,
    count: usize,
    rejected: usize,
}

fn angle_residuals(
    axis: &nalgebra::Vector3<f64>,
    uv: &UvSensor,
    values: &[Option<f64>],
    geometry: &PassGeometry,
    settings: &UvSettings,
    i0: f64,
    dark: f64,
) -> AngleStats {
    let inside = (uv.half_angle_rad - settings.cone_edge_margin_rad).cos();
    let (mut sum_sq, mut max_deg, mut count, mut rejected) = (0.0, 0.0f64, 0, 0);
    for (k, value) in values.iter().enumerate().take(geometry.len()) {
        let illum = geometry.illum[k];
        let cos_pred = axis.dot(&geometry.sun_body_unit[k]);
        let Some(v) = value.filter(|v| v.is_finite()) else {
            continue;
        };
        if illum < settings.angle_illum_min || cos_pred < inside {
            continue;
        }
        let corrected = dark + (v - dark) / illum;
        match angle_from_output(corrected, i0, dark) {
            Ok(Some(phi_meas)) => {
                let residual_deg = (phi_meas - cos_pred.clamp(-1.0, 1.0).acos()).to_degrees();
                sum_sq += residual_deg * residual_deg;
                max_deg = max_deg.max(residual_deg.abs());
                count += 1;
            }
            _ => rejected += 1,
        }
    }
    AngleStats {
        rms_deg: (count > 0).then(|| (sum_sq / count as f64).sqrt()),
        max_deg,
        count,
        rejected,
    }
}
