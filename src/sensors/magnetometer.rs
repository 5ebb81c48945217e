//! Magnetometer error model: scale factors, axis non-orthogonality, bias and white noise.
//!
//! ```text
//! B_meas = M B_true + b + noise,     M = diag(1 + s) T
//! ```
//!
//! `T` maps the components of the field on ideal orthogonal magnetometer axes to its projections on
//! the three physical, slightly skewed sensing axes: row k of `T` is the unit vector of sensing axis k
//! in the orthogonal axes. The orthogonal axes are fixed to the sensor so that `T` is lower
//! triangular (the usual convention of three-axis magnetometer calibration):
//!
//! ```text
//!     | 1                     0                       0                     |   x axis exact
//! T = | sin(a_xy)             cos(a_xy)               0                     |   y in the x-y plane, tilted by a_xy towards +x
//!     | sin(a_zx)             cos(a_zx) sin(a_zy)     cos(a_zx) cos(a_zy)   |   z tilted by a_zx towards +x and a_zy towards +y
//! ```
//!
//! so that the angle between the y and x sensing axes is 90 deg - a_xy, and for small angles the z
//! axis is (a_zx, a_zy, 1). `det T = cos(a_xy) cos(a_zx) cos(a_zy)`.
//!
//! # Units
//! Field and bias in nT; scale errors as fractions (0.01 = 1 %); angles in rad.
//!
//! # Frames
//! Input: the true field in the orthogonal magnetometer axes (`b_mag_nt = dcm_body_to_mag * b_body_nt`,
//! see [`crate::spacecraft::Magnetometer`]). Output: the raw readings of the three sensing axes, the
//! `mag_x, mag_y, mag_z` telemetry columns.
//!
//! # References
//! Paper eq. (3) (bias only); Foster and Elkaim, "Extension of a two-step calibration methodology to
//! include nonorthogonal sensor axes", IEEE TAES 44 (2008), for the scale / non-orthogonality form.

use nalgebra::{Matrix3, Vector3};
use thiserror::Error;

/// Largest axis non-orthogonality angle accepted, rad (10 deg: real sensors are within a few degrees).
pub const MAX_NON_ORTHOGONALITY_RAD: f64 = 10.0 * std::f64::consts::PI / 180.0;
/// Largest scale error magnitude accepted, as a fraction (50 %).
pub const MAX_SCALE_ERROR: f64 = 0.5;

/// Errors of this module.
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum MagnetometerError {
    /// A scale error is not finite or its magnitude exceeds [`MAX_SCALE_ERROR`].
    #[error(
        "scale error of axis {axis} is {value}, expected a finite fraction within +-{MAX_SCALE_ERROR}"
    )]
    ScaleError {
        /// Axis index, 0 = x.
        axis: usize,
        /// The value given.
        value: f64,
    },
    /// A non-orthogonality angle is not finite or exceeds [`MAX_NON_ORTHOGONALITY_RAD`].
    #[error(
        "non-orthogonality angle {name} is {value_rad} rad, expected within +-{MAX_NON_ORTHOGONALITY_RAD} rad"
    )]
    Angle {
        /// Which angle (`a_xy`, `a_zx` or `a_zy`).
        name: &'static str,
        /// The value given, rad.
        value_rad: f64,
    },
    /// The bias or the noise level is not finite, or the noise level is negative.
    #[error("{name} = {value} is not a finite (non-negative for noise) number")]
    NotFinite {
        /// Which quantity.
        name: &'static str,
        /// The value given.
        value: f64,
    },
}

/// Result alias of this module.
pub type Result<T> = std::result::Result<T, MagnetometerError>;

/// The three non-orthogonality angles of the lower-triangular form (see the module doc).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct NonOrthogonality {
    /// Tilt of the y sensing axis towards +x in the x-y plane, rad.
    pub a_xy_rad: f64,
    /// Tilt of the z sensing axis towards +x, rad.
    pub a_zx_rad: f64,
    /// Tilt of the z sensing axis towards +y, rad.
    pub a_zy_rad: f64,
}

impl NonOrthogonality {
    /// The matrix `T` from orthogonal axes to the skewed sensing axes (rows are the sensing axes).
    pub fn matrix(&self) -> Matrix3<f64> {
        let (s_xy, c_xy) = self.a_xy_rad.sin_cos();
        let (s_zx, c_zx) = self.a_zx_rad.sin_cos();
        let (s_zy, c_zy) = self.a_zy_rad.sin_cos();
        Matrix3::new(
            1.0,
            0.0,
            0.0,
            s_xy,
            c_xy,
            0.0,
            s_zx,
            c_zx * s_zy,
            c_zx * c_zy,
        )
    }

    fn validate(&self) -> Result<()> {
        for (name, value_rad) in [
            ("a_xy", self.a_xy_rad),
            ("a_zx", self.a_zx_rad),
            ("a_zy", self.a_zy_rad),
        ] {
            if value_rad.is_nan() || value_rad.abs() > MAX_NON_ORTHOGONALITY_RAD {
                return Err(MagnetometerError::Angle { name, value_rad });
            }
        }
        Ok(())
    }
}

/// The geometry of the sensing axes of a matrix `M` (rows: the sensing axes in orthogonal axes,
/// scaled): each axis's scale factor and each pair's departure from orthogonal. Both are unchanged
/// when `M` is multiplied on the right by a rotation, so they are defined for a calibration known
/// only up to its rotation (the magnitude-only one).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensingAxes {
    /// `|row k of M|`: `1 + s_k` of the error model.
    pub scale: [f64; 3],
    /// Departure from 90 deg of the angle between the sensing axes x-y, x-z and y-z, rad
    /// (positive when the axes lean towards each other): `a_xy`, `a_zx` and, to first order,
    /// `a_zy` of [`NonOrthogonality`].
    pub nonorthogonality_rad: [f64; 3],
}

impl SensingAxes {
    /// The pairs of [`SensingAxes::nonorthogonality_rad`], in order.
    pub const PAIRS: [(usize, usize); 3] = [(0, 1), (0, 2), (1, 2)];

    /// The geometry of `m`'s rows.
    pub fn of(m: &Matrix3<f64>) -> Self {
        let rows: [Vector3<f64>; 3] = [0, 1, 2].map(|i| m.row(i).transpose());
        Self {
            scale: rows.map(|r| r.norm()),
            nonorthogonality_rad: Self::PAIRS
                .map(|(i, j)| std::f64::consts::FRAC_PI_2 - rows[i].angle(&rows[j])),
        }
    }
}

/// The error model `B_meas = M B_true + b + noise` of one magnetometer (see the module doc).
#[derive(Debug, Clone, PartialEq)]
pub struct MagnetometerErrors {
    /// `M = diag(1 + s) T`, true orthogonal axes to sensing axes, dimensionless.
    pub matrix: Matrix3<f64>,
    /// Bias `b` in sensing axes, nT.
    pub bias_nt: Vector3<f64>,
    /// White noise standard deviation per axis, nT.
    pub noise_sigma_nt: f64,
}

impl MagnetometerErrors {
    /// A perfect sensor: `M = I`, `b = 0`, no noise.
    pub fn ideal() -> Self {
        Self {
            matrix: Matrix3::identity(),
            bias_nt: Vector3::zeros(),
            noise_sigma_nt: 0.0,
        }
    }

    /// Builds `M = diag(1 + scale_error) T(angles)` and checks every input.
    ///
    /// # Units
    /// `scale_error` fractions per sensing axis; angles rad; `bias_nt` and `noise_sigma_nt` nT.
    pub fn from_scale_and_angles(
        scale_error: &Vector3<f64>,
        angles: &NonOrthogonality,
        bias_nt: &Vector3<f64>,
        noise_sigma_nt: f64,
    ) -> Result<Self> {
        for (axis, &value) in scale_error.iter().enumerate() {
            if value.is_nan() || value.abs() > MAX_SCALE_ERROR {
                return Err(MagnetometerError::ScaleError { axis, value });
            }
        }
        angles.validate()?;
        if let Some(&value) = bias_nt.iter().find(|b| !b.is_finite()) {
            return Err(MagnetometerError::NotFinite {
                name: "bias_nt",
                value,
            });
        }
        if !(noise_sigma_nt.is_finite() && noise_sigma_nt >= 0.0) {
            return Err(MagnetometerError::NotFinite {
                name: "noise_sigma_nt",
                value: noise_sigma_nt,
            });
        }
        let scale = Matrix3::from_diagonal(&scale_error.add_scalar(1.0));
        Ok(Self {
            matrix: scale * angles.matrix(),
            bias_nt: *bias_nt,
            noise_sigma_nt,
        })
    }

    /// The noiseless reading `M B_true + b`, nT in sensing axes.
    pub fn measure_noiseless(&self, b_true_mag_nt: &Vector3<f64>) -> Vector3<f64> {
        self.matrix * b_true_mag_nt + self.bias_nt
    }

    /// One noisy reading `M B_true + b + noise`, nT in sensing axes; independent Gaussian noise of
    /// `noise_sigma_nt` on each axis (none when the level is not a positive finite number).
    pub fn measure<R: rand::Rng + ?Sized>(
        &self,
        b_true_mag_nt: &Vector3<f64>,
        rng: &mut R,
    ) -> Vector3<f64> {
        let noise = Vector3::from_fn(|_, _| super::gaussian(self.noise_sigma_nt, rng));
        self.measure_noiseless(b_true_mag_nt) + noise
    }

    /// The inverse model `M^-1 (B_meas - b)`: the field in orthogonal axes from a reading, nT;
    /// `None` when `M` is singular.
    pub fn correct(&self, b_meas_nt: &Vector3<f64>) -> Option<Vector3<f64>> {
        self.matrix
            .try_inverse()
            .map(|m_inv| m_inv * (b_meas_nt - self.bias_nt))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    const FIELD_TOL_NT: f64 = 1e-8; // round-off on fields of 1e5 nT
    const MATRIX_TOL: f64 = 1e-14; // round-off of products of sines and cosines
    const DEG: f64 = std::f64::consts::PI / 180.0;

    fn angles(a_xy_rad: f64, a_zx_rad: f64, a_zy_rad: f64) -> NonOrthogonality {
        NonOrthogonality {
            a_xy_rad,
            a_zx_rad,
            a_zy_rad,
        }
    }

    proptest! {
        #[test]
        fn sensing_axes_recover_the_scales_and_angles_whatever_the_rotation(
                sx in -0.3f64..0.3, sy in -0.3f64..0.3, sz in -0.3f64..0.3,
                axy in -8.0f64..8.0, azx in -8.0f64..8.0, azy in -8.0f64..8.0,
                rx in -3.0f64..3.0, ry in -3.0f64..3.0, rz in -3.0f64..3.0) {
            let a = angles(axy * DEG, azx * DEG, azy * DEG);
            let s = Vector3::new(sx, sy, sz);
            let m = MagnetometerErrors::from_scale_and_angles(&s, &a, &Vector3::zeros(), 0.0).unwrap().matrix;
            let rotation = nalgebra::Rotation3::new(Vector3::new(rx, ry, rz));
            let axes = SensingAxes::of(&(m * rotation.matrix()));
            for (scale, s) in axes.scale.iter().zip(s.iter()) {
                prop_assert!((scale - (1.0 + s)).abs() < 1e-12);
            }
            // x-y and x-z by construction; y-z from the unit axes' dot product
            let yz = (a.a_xy_rad.sin() * a.a_zx_rad.sin()
                + a.a_xy_rad.cos() * a.a_zx_rad.cos() * a.a_zy_rad.sin()).asin();
            let expected = [a.a_xy_rad, a.a_zx_rad, yz];
            for (found, expected) in axes.nonorthogonality_rad.iter().zip(expected) {
                prop_assert!((found - expected).abs() < 1e-9, "{found} vs {expected}");
            }
        }

        #[test]
        fn ideal_sensor_returns_the_input(bx in -6e4f64..6e4, by in -6e4f64..6e4, bz in -6e4f64..6e4, seed in 0u64..1000) {
            let b = Vector3::new(bx, by, bz);
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            prop_assert!((MagnetometerErrors::ideal().measure(&b, &mut rng) - b).norm() < FIELD_TOL_NT);
        }

        #[test]
        fn matrix_is_non_singular_and_inverts(sx in -0.1f64..0.1, sy in -0.1f64..0.1, sz in -0.1f64..0.1,
                axy in -5.0f64..5.0, azx in -5.0f64..5.0, azy in -5.0f64..5.0, bx in -6e4f64..6e4) {
            let a = angles(axy * DEG, azx * DEG, azy * DEG);
            let s = Vector3::new(sx, sy, sz);
            let m = MagnetometerErrors::from_scale_and_angles(&s, &a, &Vector3::new(100.0, -50.0, 7.0), 0.0).unwrap();
            let det_expected = (1.0 + sx) * (1.0 + sy) * (1.0 + sz) * (axy * DEG).cos() * (azx * DEG).cos() * (azy * DEG).cos();
            prop_assert!((m.matrix.determinant() - det_expected).abs() < MATRIX_TOL * 10.0);
            prop_assert!(det_expected > 0.5);
            let b = Vector3::new(bx, -0.5 * bx, 2e4);
            let back = m.correct(&m.measure_noiseless(&b)).unwrap();
            prop_assert!((back - b).norm() < FIELD_TOL_NT);
        }

        #[test]
        fn zero_angles_give_the_diagonal_scale(sx in -0.5f64..0.5, sy in -0.5f64..0.5, sz in -0.5f64..0.5) {
            let s = Vector3::new(sx, sy, sz);
            let m = MagnetometerErrors::from_scale_and_angles(&s, &NonOrthogonality::default(), &Vector3::zeros(), 1.0).unwrap();
            prop_assert!((m.matrix - Matrix3::from_diagonal(&s.add_scalar(1.0))).abs().max() < MATRIX_TOL);
        }
    }

    #[test]
    fn sensing_axes_are_unit_and_skewed_by_the_angles() {
        let a = angles(1.0 * DEG, 0.5 * DEG, -0.7 * DEG);
        let t = a.matrix();
        for k in 0..3 {
            assert!((t.row(k).norm() - 1.0).abs() < MATRIX_TOL);
        }
        // Angle between the x and y sensing axes is 90 deg - a_xy.
        let xy_deg = t.row(0).dot(&t.row(1)).acos() / DEG;
        assert!((xy_deg - 89.0).abs() < 1e-9);
    }

    #[test]
    fn rejects_bad_inputs() {
        let ok = Vector3::zeros();
        assert!(matches!(
            MagnetometerErrors::from_scale_and_angles(
                &Vector3::new(0.0, f64::NAN, 0.0),
                &NonOrthogonality::default(),
                &ok,
                1.0
            ),
            Err(MagnetometerError::ScaleError { axis: 1, .. })
        ));
        assert!(matches!(
            MagnetometerErrors::from_scale_and_angles(&ok, &angles(0.0, 0.0, 0.3), &ok, 1.0),
            Err(MagnetometerError::Angle { name: "a_zy", .. })
        ));
        assert!(
            MagnetometerErrors::from_scale_and_angles(&ok, &NonOrthogonality::default(), &ok, -1.0)
                .is_err()
        );
        assert!(
            MagnetometerErrors::from_scale_and_angles(
                &Vector3::new(f64::INFINITY, 0.0, 0.0),
                &NonOrthogonality::default(),
                &ok,
                1.0
            )
            .is_err()
        );
    }

    #[test]
    fn noise_has_the_requested_sigma() {
        const SIGMA_TOL_REL: f64 = 0.05; // 20000 samples: standard error of sigma about 0.5 %
        let m = MagnetometerErrors {
            noise_sigma_nt: 100.0,
            ..MagnetometerErrors::ideal()
        };
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let n = 20_000;
        let sum_sq: f64 = (0..n)
            .map(|_| m.measure(&Vector3::zeros(), &mut rng).norm_squared())
            .sum();
        let sigma = (sum_sq / (3.0 * f64::from(n))).sqrt();
        assert!((sigma / 100.0 - 1.0).abs() < SIGMA_TOL_REL, "{sigma}");
    }
}
