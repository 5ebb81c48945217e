//! External torques on the spacecraft, each switchable: gravity gradient, permanent magnet and
//! hysteresis rods (paper eq. (1)). Their models, generic over the scalar, are in
//! [`super::equations`].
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
