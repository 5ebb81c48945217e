//! Sensor measurement models: each takes the true physical quantity and gives what the sensor reads.
//!
//! | model | input (frame, unit) | output |
//! | --- | --- | --- |
//! | [`magnetometer`] | field in orthogonal magnetometer axes, nT | field in the skewed sensor axes, nT: `B_meas = M B_true + b + noise` |
//! | [`albedo`] | satellite position and Sun direction in one Earth-centred frame (km, unit) | Earth-reflected irradiance on a plate, in units of the direct solar irradiance |
//! | [`photodiode`] | Sun unit vector in body axes, illuminated fraction, albedo irradiance | counts: `dark + I0 illum cos(phi) + I0 albedo + noise` (paper eq. 5) |
//! | [`uv`] | Sun unit vector in body axes, illuminated fraction | counts: `dark + I0 illum cos(phi) + noise`, blind to albedo; and the inverse |
//! | [`ir`] | boresight, satellite position and Sun in one Earth-centred frame | counts: a smooth step from space to Earth level at the limb, plus a Sun spike; limb crossings |
//!
//! # Frames
//! Body-fixed sensor directions come from [`crate::spacecraft`] (body axes). The models never rotate
//! vectors themselves: the caller expresses the sensor direction and the physical direction in the
//! same frame (see [`crate::frames`] for the conventions).
//!
//! # Units
//! Magnetic field in nT; positions in km; angles in rad; optical outputs in raw telemetry counts;
//! irradiance relative to the direct solar irradiance at the satellite (dimensionless).
//!
//! # References
//! Ivanov, Ovchinnikov et al., "Angular motion of the nanosatellite TNS-0 No. 2 after launch from the
//! ISS", Cosmic Research 57 (2019), eqs. (3) and (5).

pub mod albedo;
pub mod albedo_bands;
pub mod ir;
pub mod magnetometer;
pub mod photodiode;
pub mod uv;

use nalgebra::Vector3;

/// Cosine response of a flat detector inside a cone: `cos(phi)` when the angle `phi` between
/// `normal_unit` and `dir_unit` is within `half_angle_rad` and below 90 deg, else 0.
///
/// Both vectors must be unit vectors in the same frame (not checked, for speed). A half angle of 90 deg
/// or more is a bare cosine response (a detector never sees light from behind its plane). A NaN input
/// gives 0.
///
/// # Units
/// Dimensionless in [0, 1]; `half_angle_rad` in rad.
pub fn cosine_in_cone(
    normal_unit: &Vector3<f64>,
    dir_unit: &Vector3<f64>,
    half_angle_rad: f64,
) -> f64 {
    let cos_phi = normal_unit.dot(dir_unit);
    if cos_phi > 0.0 && cos_phi >= half_angle_rad.cos() {
        cos_phi
    } else {
        0.0
    }
}

/// `x` clamped to [0, 1], with NaN read as 0 (an illuminated fraction from a shadow model).
pub(crate) fn unit_fraction(x: f64) -> f64 {
    if x.is_nan() { 0.0 } else { x.clamp(0.0, 1.0) }
}

/// A standard normal deviate scaled by `sigma` (0 when `sigma` is not a positive finite number),
/// so that a bad noise level in a description file never panics.
pub(crate) fn gaussian<R: rand::Rng + ?Sized>(sigma: f64, rng: &mut R) -> f64 {
    if sigma.is_finite() && sigma > 0.0 {
        let z: f64 = rng.sample(rand_distr::StandardNormal);
        sigma * z
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const COS_TOL: f64 = 1e-12; // round-off of a dot product of unit vectors

    fn unit(theta: f64, phi: f64) -> Vector3<f64> {
        Vector3::new(
            theta.sin() * phi.cos(),
            theta.sin() * phi.sin(),
            theta.cos(),
        )
    }

    proptest! {
        #[test]
        fn cone_response_is_cosine_inside_and_zero_outside(theta in 0.0f64..3.1, phi in -3.1f64..3.1,
                half in 0.01f64..3.1) {
            let response = cosine_in_cone(&Vector3::z(), &unit(theta, phi), half);
            if theta < half.min(std::f64::consts::FRAC_PI_2) - 1e-9 {
                prop_assert!((response - theta.cos()).abs() < COS_TOL);
            } else if theta > half.min(std::f64::consts::FRAC_PI_2) + 1e-9 {
                prop_assert!(response.abs() < COS_TOL);
            }
            prop_assert!((0.0..=1.0).contains(&response));
        }
    }

    #[test]
    fn gaussian_of_a_bad_sigma_is_zero() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        for sigma in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert!(gaussian(sigma, &mut rng).abs() < COS_TOL);
        }
    }

    use rand::SeedableRng;
}
