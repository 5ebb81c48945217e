//! External torques on the spacecraft, each switchable: gravity gradient, permanent magnet and
//! hysteresis rods (paper eq. (1)).
//!
//! # Units
//! Torques in N m, dipoles in A m^2, fields in T, inertia in kg m^2, mu/r^3 in s^-2.
//!
//! # Frames
//! Torques, dipoles and fields are in body axes; `dcm_orb_to_body` is the paper's A, taking orbital
//! components to body components (see [`crate::frames`]).
//!
//! # References
//! Paper eq. (1): M_grav = 3 w0^2 (A e3) x J (A e3), M_mag = m x B, M_hyst = m_hyst x B; here
//! w0^2 is generalised to mu/r^3 of the actual orbit (Wertz, "Spacecraft Attitude Determination and
//! Control", eq. 17-50).

use nalgebra::{Matrix3, Vector3};

/// Which torques the attitude model applies.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TorqueSwitches {
    /// Gravity-gradient torque.
    pub gravity_gradient: bool,
    /// Torque of the permanent magnet.
    pub magnet: bool,
    /// Torque of the hysteresis rods.
    pub hysteresis: bool,
}

impl Default for TorqueSwitches {
    /// All torques on.
    fn default() -> Self {
        Self {
            gravity_gradient: true,
            magnet: true,
            hysteresis: true,
        }
    }
}

impl TorqueSwitches {
    /// All torques off (torque-free motion).
    pub fn none() -> Self {
        Self {
            gravity_gradient: false,
            magnet: false,
            hysteresis: false,
        }
    }
}

/// Gravity-gradient torque, N m, body axes: 3 (mu/r^3) (A e3) x J (A e3), e3 = (0, 0, 1) the radial
/// direction in orbital axes (paper eq. (1)).
#[inline]
pub fn gravity_gradient_body_n_m(
    mu_over_r3_s2: f64,
    dcm_orb_to_body: &Matrix3<f64>,
    inertia_body_kg_m2: &Matrix3<f64>,
) -> Vector3<f64> {
    let radial_body: Vector3<f64> = dcm_orb_to_body.column(2).into_owned(); // A e3
    (3.0 * mu_over_r3_s2) * radial_body.cross(&(inertia_body_kg_m2 * radial_body))
}

/// Torque of a magnetic dipole in a field, m x B, N m, body axes (used for both the permanent
/// magnet and the rods' total moment).
#[inline]
pub fn dipole_body_n_m(dipole_body_a_m2: &Vector3<f64>, b_body_t: &Vector3<f64>) -> Vector3<f64> {
    dipole_body_a_m2.cross(b_body_t)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::UnitQuaternion;

    const TORQUE_TOL_N_M: f64 = 1e-18; // round-off on torques of ~1e-7 N m

    fn inertia() -> Matrix3<f64> {
        Matrix3::new(
            0.06153, -0.00013, -0.00033, -0.00013, 0.06669, -0.00012, -0.00033, -0.00012, 0.01287,
        )
    }

    #[test]
    fn gravity_gradient_vanishes_on_principal_axes_and_has_the_textbook_small_angle_value() {
        let w0 = 1.144e-3;
        let j = Matrix3::from_diagonal(&Vector3::new(0.06, 0.07, 0.01));
        assert!(
            gravity_gradient_body_n_m(w0 * w0, &Matrix3::identity(), &j).norm() < TORQUE_TOL_N_M
        );
        // Roll by a small angle phi about Xo: torque about X is -3 w0^2 (J_y - J_z) phi (Wertz 17-50).
        let phi = 1e-3;
        let dcm = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), phi)
            .to_rotation_matrix()
            .inverse();
        let m = gravity_gradient_body_n_m(w0 * w0, dcm.matrix(), &j);
        let expected_x = -3.0 * w0 * w0 * (0.07 - 0.01) * phi;
        assert!(
            (m.x - expected_x).abs() < 1e-6 * expected_x.abs(),
            "{m:?} vs {expected_x:e}"
        );
        assert!(m.yz().norm() < TORQUE_TOL_N_M);
    }

    #[test]
    fn gravity_gradient_is_perpendicular_to_the_radial_direction() {
        let dcm = UnitQuaternion::from_euler_angles(0.3, -0.7, 1.9).to_rotation_matrix();
        let m = gravity_gradient_body_n_m(1.3e-6, dcm.matrix(), &inertia());
        assert!(m.dot(&dcm.matrix().column(2)).abs() < TORQUE_TOL_N_M);
        assert!(m.norm() > 1e-9);
    }

    #[test]
    fn magnet_torque_turns_the_dipole_towards_the_field() {
        let m = Vector3::new(0.0, 0.0, 2.2);
        let b = Vector3::new(3e-5, 0.0, 0.0);
        // m along Z, B along X: torque along +Y turns Z towards X.
        let t = dipole_body_n_m(&m, &b);
        assert!((t - Vector3::new(0.0, 6.6e-5, 0.0)).norm() < TORQUE_TOL_N_M);
    }
}
