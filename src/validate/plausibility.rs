//! Plausibility of a calibration against what the spacecraft file declares: a calibration can fit
//! its own data and still be impossible for the hardware (issue 12: a magnetometer mounted 90 deg
//! about Z from its declared axes was absorbed into a correction matrix with diagonal
//! 0.57/0.20/0.87).
//!
//! # The magnetometer
//! The correction `C` of `B_mag = C (B_meas - b)` is split by its polar decomposition `C = R P`
//! (`R` a rotation, `P` symmetric positive definite, from the singular value decomposition
//! `C = U S V^T`: `R = U V^T`, `P = V S V^T`):
//! - the rotation of `R` (angle and axis, in body axes) is the turn of the axes from the declared
//!   mounting, within `[validation] magnetometer_axis_rotation_deg` (default
//!   [`AXIS_ROTATION_MAX_DEG`]); the magnitude-only calibration cannot see it (its `C` is
//!   symmetric), so only a joint one is judged;
//! - the sensing axes (rows of `C^-1`, [`SensingAxes`]: `1 + s` of the error model
//!   `B_meas = diag(1 + s) T B + b`) have scales within `magnetometer_scale_rel` of 1 (default
//!   [`SCALE_REL_MAX`]) and are orthogonal within `magnetometer_nonorthogonality_deg` (default
//!   [`NONORTHOGONALITY_MAX_DEG`]).
//!
//! # The photodiodes
//! Each calibrated photodiode's I0 within `photodiode_i0_rel` of the declared one (default
//! [`I0_REL_MAX`]: degradation and the declared value's own error), and its dark level within
//! [`DARK_NOISE_MULTIPLE`] noise sigmas of the declared one.

use nalgebra::{Matrix3, Rotation3, Vector3};

use crate::sensors::magnetometer::SensingAxes;

use super::check::{Check, Threshold, ThresholdSource};
use crate::spacecraft::{Photodiode, ValidationThresholds};

/// Largest turn of the magnetometer axes from the declared mounting by default, deg (a mounting
/// drawn to a few degrees, and the joint fit's own spread).
pub const AXIS_ROTATION_MAX_DEG: f64 = 10.0;
/// Largest departure of an axis scale from 1 by default.
pub const SCALE_REL_MAX: f64 = 0.2;
/// Largest non-orthogonality of two sensing axes by default, deg.
pub const NONORTHOGONALITY_MAX_DEG: f64 = 5.0;
/// Largest departure of a photodiode's I0 from the declared one by default, relative.
pub const I0_REL_MAX: f64 = 0.3;
/// Largest departure of a photodiode's dark level from the declared one, in noise sigmas.
pub const DARK_NOISE_MULTIPLE: f64 = 10.0;

/// The geometry of a magnetometer correction `C`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CorrectionGeometry {
    /// Angle of the rotation part, rad.
    pub rotation_rad: f64,
    /// Its axis in body axes (unit; +Z when the angle is zero).
    pub rotation_axis_body: Vector3<f64>,
    /// The scale of each sensing axis, x, y, z (see [`SensingAxes`]).
    pub scales: [f64; 3],
    /// Largest departure of two sensing axes from orthogonal, rad.
    pub nonorthogonality_rad: f64,
}

impl CorrectionGeometry {
    /// The geometry of `correction` (in the magnetometer's axes), with the mounting
    /// `dcm_mag_to_body`; `None` for a singular matrix.
    pub fn of(correction: &Matrix3<f64>, dcm_mag_to_body: &Matrix3<f64>) -> Option<Self> {
        let svd = correction.svd(true, true);
        let (mut u, v_t) = (svd.u?, svd.v_t?);
        if svd.singular_values.min() <= 0.0 || !svd.singular_values.iter().all(|s| s.is_finite()) {
            return None;
        }
        if (u * v_t).determinant() < 0.0 {
            // a reflection: the rotation nearest to it, by the smallest singular value's column
            let smallest = svd.singular_values.imin();
            u.column_mut(smallest).neg_mut();
        }
        let rotation = Rotation3::from_matrix_unchecked(u * v_t);
        let (axis, angle) = rotation
            .axis_angle()
            .map_or((Vector3::z(), 0.0), |(a, t)| (a.into_inner(), t));
        let axes = SensingAxes::of(&correction.try_inverse()?);
        let nonorthogonality_rad = axes
            .nonorthogonality_rad
            .iter()
            .fold(0.0, |worst: f64, a| worst.max(a.abs()));
        Some(Self {
            rotation_rad: angle,
            rotation_axis_body: (dcm_mag_to_body * axis).normalize(),
            scales: axes.scale,
            nonorthogonality_rad,
        })
    }
}

/// The plausibility checks of a magnetometer correction `C` (magnetometer axes); its rotation is
/// judged only when `rotation_observable` (a joint calibration against the attitude).
pub fn magnetometer(
    correction: &Matrix3<f64>,
    dcm_mag_to_body: &Matrix3<f64>,
    rotation_observable: bool,
    file: &ValidationThresholds,
) -> Vec<Check> {
    let Some(g) = CorrectionGeometry::of(correction, dcm_mag_to_body) else {
        return vec![Check {
            verdict: super::Verdict::Fail,
            ..Check::not_judged("magnetometer", "calibration matrix is singular", "")
        }];
    };
    let mut out = Vec::new();
    if rotation_observable {
        // rounded, + 0.0: a component of -1e-17 reads 0.00, not -0.00
        let a = g
            .rotation_axis_body
            .map(|x| (x * 100.0).round() / 100.0 + 0.0);
        out.push(Check::q95(
            "magnetometer",
            &format!(
                "calibration: axes turned from the declared mounting, about body axis [{:+.2}, {:+.2}, {:+.2}]",
                a.x, a.y, a.z
            ),
            "deg",
            [g.rotation_rad.to_degrees()],
            Threshold::pick(
                file.magnetometer_axis_rotation_deg,
                || AXIS_ROTATION_MAX_DEG,
                ThresholdSource::Default,
            ),
        ));
    }
    let scale = g.scales.iter().map(|s| (s - 1.0).abs()).fold(0.0, f64::max);
    out.push(Check::q95(
        "magnetometer",
        &format!(
            "calibration: largest departure of a sensing axis scale from one (x/y/z {:.4}/{:.4}/{:.4})",
            g.scales[0], g.scales[1], g.scales[2]
        ),
        "",
        [scale],
        Threshold::pick(
            file.magnetometer_scale_rel,
            || SCALE_REL_MAX,
            ThresholdSource::Default,
        ),
    ));
    out.push(Check::q95(
        "magnetometer",
        "calibration: largest non-orthogonality of two sensing axes",
        "deg",
        [g.nonorthogonality_rad.to_degrees()],
        Threshold::pick(
            file.magnetometer_nonorthogonality_deg,
            || NONORTHOGONALITY_MAX_DEG,
            ThresholdSource::Default,
        ),
    ));
    out
}

/// A photodiode's fitted I0 and dark level, counts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhotodiodeLevels {
    /// I0, counts.
    pub i0_counts: f64,
    /// Dark level, counts.
    pub dark_counts: f64,
}

/// The plausibility checks of a photodiode's calibration against its declaration.
pub fn photodiode(
    declared: &Photodiode,
    fitted: &PhotodiodeLevels,
    file: &ValidationThresholds,
) -> Vec<Check> {
    vec![
        Check::q95(
            &declared.name,
            &format!(
                "calibration: I0 departure from the declared {:.1} counts (fitted {:.1})",
                declared.i0_counts, fitted.i0_counts
            ),
            "",
            [(fitted.i0_counts / declared.i0_counts - 1.0).abs()],
            Threshold::pick(
                file.photodiode_i0_rel,
                || I0_REL_MAX,
                ThresholdSource::Default,
            ),
        ),
        Check::q95(
            &declared.name,
            &format!(
                "calibration: dark level departure from the declared {:.1} counts",
                declared.dark_counts
            ),
            "counts",
            [(fitted.dark_counts - declared.dark_counts).abs()],
            Threshold {
                value: DARK_NOISE_MULTIPLE * declared.noise_counts,
                source: ThresholdSource::Default,
            },
        ),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::validate::Verdict;

    #[test]
    fn a_correction_that_turns_the_axes_by_90_deg_about_z_is_named() {
        let turn = Rotation3::from_axis_angle(&Vector3::z_axis(), 90f64.to_radians());
        let scale = Matrix3::from_diagonal(&Vector3::new(1.02, 0.99, 1.0));
        let c = turn.matrix() * scale;
        let g = CorrectionGeometry::of(&c, &Matrix3::identity()).unwrap();
        assert!((g.rotation_rad.to_degrees() - 90.0).abs() < 1e-9);
        assert!((g.rotation_axis_body.z.abs() - 1.0).abs() < 1e-9);
        assert!(g.nonorthogonality_rad < 1e-12);
        let checks = magnetometer(
            &c,
            &Matrix3::identity(),
            true,
            &ValidationThresholds::default(),
        );
        let turned = &checks[0];
        assert_eq!(turned.verdict, Verdict::Fail);
        assert!(turned.words(false).contains("axes turned from the declared mounting, about body axis [+0.00, +0.00, +1.00]: 90.000 deg"), "{}", turned.words(false));
        assert!(checks[1..].iter().all(|c| c.verdict == Verdict::Pass));
    }

    #[test]
    fn the_polar_split_recovers_scale_and_skew_of_a_plausible_sensor() {
        // a sensor 2 deg non-orthogonal with 5 % scale error, mounted as declared
        let skew = Matrix3::new(
            1.0,
            2f64.to_radians().tan(),
            0.0,
            0.0,
            1.0,
            0.0,
            0.0,
            0.0,
            1.0,
        );
        let c = (Matrix3::from_diagonal(&Vector3::new(1.05, 1.0, 0.97)) * skew)
            .try_inverse()
            .unwrap();
        let g = CorrectionGeometry::of(&c, &Matrix3::identity()).unwrap();
        assert!(
            (g.nonorthogonality_rad.to_degrees() - 2.0).abs() < 1e-6,
            "{}",
            g.nonorthogonality_rad.to_degrees()
        );
        assert!(g.rotation_rad.to_degrees() < 2.0);
        let checks = magnetometer(
            &c,
            &Matrix3::identity(),
            true,
            &ValidationThresholds::default(),
        );
        assert!(
            checks.iter().all(|c| c.verdict == Verdict::Pass),
            "{checks:?}"
        );
    }

    #[test]
    fn a_photodiode_at_40_percent_of_its_declared_i0_fails() {
        let pd = Photodiode {
            name: "pd3".into(),
            normal_body: Vector3::x(),
            half_angle_rad: 1.0,
            i0_counts: 1000.0,
            dark_counts: 20.0,
            noise_counts: 5.0,
            full_scale_counts: 4095.0,
        };
        let weak = PhotodiodeLevels {
            i0_counts: 400.0,
            dark_counts: 21.0,
        };
        let checks = photodiode(&pd, &weak, &ValidationThresholds::default());
        assert_eq!(checks[0].verdict, Verdict::Fail);
        assert_eq!(checks[1].verdict, Verdict::Pass);
        let healthy = PhotodiodeLevels {
            i0_counts: 950.0,
            dark_counts: 21.0,
        };
        assert!(
            photodiode(&pd, &healthy, &ValidationThresholds::default())
                .iter()
                .all(|c| c.verdict == Verdict::Pass)
        );
    }
}
