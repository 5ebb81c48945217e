//! UV sun sensor: cosine response inside its cone, blind to the Earth (the Earth absorbs UV).
//!
//! ```text
//! I = dark + I0 illum cos(phi)   [phi inside the cone, else 0]   + noise
//! ```
//!
//! and the inverse [`angle_from_output`]: `phi = acos((I - dark) / I0)`.
//!
//! # Units
//! Output in counts; angles in rad; `illum` in [0, 1].
//!
//! # Frames
//! `sun_body_unit` in body axes, like the sensor axis ([`crate::spacecraft::UvSensor`]).
//!
//! # References
//! Paper section 2.2 (the UV sensor gives the Sun incidence angle free of albedo).

use nalgebra::Vector3;
use thiserror::Error;

use crate::spacecraft::UvSensor;

/// Errors of this module.
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum UvError {
    /// The calibration or the output is unusable: `I0` not positive, or a value not finite.
    #[error(
        "cannot invert a UV output of {output_counts} counts with I0 = {i0_counts}, dark = {dark_counts} counts"
    )]
    BadInput {
        /// Output given, counts.
        output_counts: f64,
        /// I0 given, counts.
        i0_counts: f64,
        /// Dark level given, counts.
        dark_counts: f64,
    },
}

/// Result alias of this module.
pub type Result<T> = std::result::Result<T, UvError>;

/// The noiseless output, counts, for the Sun along `sun_body_unit` with illuminated fraction `illum`
/// (clamped to [0, 1], NaN is 0).
pub fn output_noiseless(uv: &UvSensor, sun_body_unit: &Vector3<f64>, illum_fraction: f64) -> f64 {
    let illum = super::unit_fraction(illum_fraction);
    let sun = sun_body_unit
        .try_normalize(0.0)
        .unwrap_or_else(Vector3::zeros);
    let axis = uv
        .axis_body
        .try_normalize(0.0)
        .unwrap_or_else(Vector3::zeros);
    uv.dark_counts
        + uv.i0_counts.max(0.0) * illum * super::cosine_in_cone(&axis, &sun, uv.half_angle_rad)
}

/// The output with Gaussian noise of `uv.noise_counts` (1 sigma), counts.
pub fn output<R: rand::Rng + ?Sized>(
    uv: &UvSensor,
    sun_body_unit: &Vector3<f64>,
    illum_fraction: f64,
    rng: &mut R,
) -> f64 {
    output_noiseless(uv, sun_body_unit, illum_fraction) + super::gaussian(uv.noise_counts, rng)
}

/// The Sun incidence angle from the axis, rad, from an output: `acos((I - dark) / I0)`.
///
/// `Ok(None)` when the output is at or below the dark level (no Sun in the cone, or eclipse); a ratio
/// above 1 (noise near normal incidence) gives 0. The caller decides whether an angle near the cone
/// edge is trustworthy given the noise.
pub fn angle_from_output(
    output_counts: f64,
    i0_counts: f64,
    dark_counts: f64,
) -> Result<Option<f64>> {
    if !(output_counts.is_finite()
        && dark_counts.is_finite()
        && i0_counts.is_finite()
        && i0_counts > 0.0)
    {
        return Err(UvError::BadInput {
            output_counts,
            i0_counts,
            dark_counts,
        });
    }
    let ratio = (output_counts - dark_counts) / i0_counts;
    if ratio <= 0.0 {
        Ok(None)
    } else {
        Ok(Some(ratio.min(1.0).acos()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const ANGLE_TOL_RAD: f64 = 1e-9; // acos round-off away from 0
    const COUNTS_TOL: f64 = 1e-9;
    const DEG: f64 = std::f64::consts::PI / 180.0;

    fn uv() -> UvSensor {
        UvSensor {
            axis_body: Vector3::z(),
            half_angle_rad: 60.0 * DEG,
            i0_counts: 800.0,
            dark_counts: 15.0,
            noise_counts: 1.0,
            full_scale_counts: 4095.0,
        }
    }

    proptest! {
        #[test]
        fn angle_round_trips_inside_the_cone(theta_deg in 0.5f64..59.9, phi in -3.1f64..3.1) {
            let t = theta_deg * DEG;
            let sun = Vector3::new(t.sin() * phi.cos(), t.sin() * phi.sin(), t.cos());
            let out = output_noiseless(&uv(), &sun, 1.0);
            let back = angle_from_output(out, 800.0, 15.0).unwrap().unwrap();
            prop_assert!((back - t).abs() < ANGLE_TOL_RAD);
        }

        #[test]
        fn dark_outside_the_cone(theta_deg in 60.01f64..180.0) {
            let t = theta_deg * DEG;
            let out = output_noiseless(&uv(), &Vector3::new(t.sin(), 0.0, t.cos()), 1.0);
            prop_assert!((out - 15.0).abs() < COUNTS_TOL);
            prop_assert_eq!(angle_from_output(out, 800.0, 15.0).unwrap(), None);
        }
    }

    #[test]
    fn inverse_edge_cases() {
        assert!(
            angle_from_output(900.0, 800.0, 15.0)
                .unwrap()
                .unwrap()
                .abs()
                < ANGLE_TOL_RAD
        );
        assert_eq!(angle_from_output(10.0, 800.0, 15.0).unwrap(), None);
        assert!(angle_from_output(100.0, 0.0, 15.0).is_err());
        assert!(angle_from_output(f64::NAN, 800.0, 15.0).is_err());
        // Eclipse: no signal whatever the geometry.
        assert!((output_noiseless(&uv(), &Vector3::z(), 0.0) - 15.0).abs() < COUNTS_TOL);
    }
}
