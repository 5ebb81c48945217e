//! Attitude dynamics of a magnetically stabilised spacecraft: Euler's equation with gravity-gradient,
//! permanent-magnet and hysteresis torques, the kinematics of the orbital-to-body quaternion, and
//! an adaptive integrator to propagate them.
//!
//! # Equations
//! Paper eq. (1): J dW/dt + W x J W = M_grav + M_mag + M_hyst, with W the ABSOLUTE (inertial)
//! angular velocity in body axes and the full inertia tensor J.
//!
//! Paper eq. (2): dL/dt = 1/2 C(w) L with w = W - A w_orb the rate relative to the orbital frame.
//! In code the attitude is `q_orb_to_body` (q * v_orb = v_body, [`crate::frames`]); since the
//! matrix A = R(q) obeys dA/dt = -[w x] A, the Hamilton quaternion obeys
//!
//! ```text
//! dq/dt = -1/2 (0, w) * q
//! ```
//!
//! which is eq. (2) after the change of components L = (-q_vec, q_w) (checked in the tests). The
//! integrator carries (q_w, q_i, q_j, q_k, W_x, W_y, W_z); q is renormalised at every step end.
//!
//! # One implementation of the equations
//! [`equations`] writes the torques and the kinematics once, generic over the scalar ([`jet`]:
//! `f64` or a jet of derivatives). [`AttitudeModel`] integrates them in `f64` with an adaptive
//! Dormand-Prince scheme (the simulator's truth); the attitude fit integrates the same equations
//! with fixed Runge-Kutta steps, in `f64` and in jets ([`crate::attitude::model`]).
//!
//! # Hysteresis and operator splitting
//! Rod inductions are not ODE states (the play operator is rate independent and not smooth). Within
//! a step from t_n, every stage evaluates each rod as B = play(B_n, H(stage)), with B_n the rods'
//! state at t_n; at each accepted step end the rods are advanced to play(B_n, H(t_n+1)). This is
//! exact whenever the field along each rod is monotone over the step; if it reverses inside a step,
//! the history between the reversal and the step end is lost, an error of at most k_app |dH| with
//! |dH| the field excursion after the reversal within one step (bounded by `max_step_s`). The
//! derivative at the step end (FSAL) stays valid after the rod update because
//! play(play(B_n, H), H) = play(B_n, H).
//!
//! # Circular orbit
//! The paper's simplification is an environment with w_orb = (0, w0, 0) and mu/r^3 = w0^2
//! ([`env_table::EnvSample::circular`]).
//!
//! # Units
//! SI: rad/s, T, A m^2, kg m^2, N m, J, seconds since the start of the pass.
//!
//! # Frames
//! Body axes for rates, torques and dipoles; orbital axes for the environment; A = dcm_orb_to_body.
//!
//! # References
//! Paper eqs. (1) and (2) (Ivanov, Ovchinnikov et al., Cosmic Research 57, 2019); Wertz, "Spacecraft Attitude Determination
//! and Control" (1978), sections 16.1 and 17.2; Shuster (1993) for the quaternion conventions.

pub mod env_table;
pub mod equations;
pub mod hysteresis;
pub mod integrator;
pub mod jet;
mod model;
pub mod torques;

#[cfg(test)]
mod tests;

use nalgebra::{UnitQuaternion, Vector3};
use thiserror::Error;

pub use env_table::{
    ConstantEnvironment, ENV_TABLE_STEP_S, EnvSample, Environment, TabulatedEnvironment,
    dynamics_sample,
};
pub use hysteresis::{RodLoop, RodSet};
pub use model::AttitudeModel;
pub use torques::TorqueSwitches;

use crate::frames::dcm_of;

/// Errors of this module.
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum DynamicsError {
    /// The inertia tensor is not symmetric.
    #[error("inertia tensor is not symmetric (largest asymmetry {asymmetry_kg_m2} kg m^2)")]
    InertiaNotSymmetric {
        /// max |J - J^T|, kg m^2.
        asymmetry_kg_m2: f64,
    },
    /// The inertia tensor is not positive definite, or not finite.
    #[error(
        "inertia tensor is not positive definite (principal moments {principal_kg_m2:?} kg m^2)"
    )]
    InertiaNotPositive {
        /// Principal moments, kg m^2.
        principal_kg_m2: [f64; 3],
    },
    /// The principal moments break the triangle inequality (no rigid body has them).
    #[error("principal moments {principal_kg_m2:?} kg m^2 break the triangle inequality")]
    InertiaTriangle {
        /// Principal moments, kg m^2.
        principal_kg_m2: [f64; 3],
    },
    /// The magnet dipole is not finite.
    #[error("magnet dipole {dipole_a_m2:?} A m^2 is not finite")]
    MagnetNotFinite {
        /// The dipole, A m^2.
        dipole_a_m2: [f64; 3],
    },
    /// The state carries a different number of rod inductions than the model has rods.
    #[error("state has {given} rod inductions, the model has {expected} rods")]
    RodCount {
        /// Rods in the model.
        expected: usize,
        /// Inductions in the state.
        given: usize,
    },
    /// The initial state is not finite.
    #[error("initial state is not finite")]
    StateNotFinite,
    /// A setting is out of range.
    #[error("dynamics setting {name} = {value} is out of range")]
    BadSetting {
        /// Setting name.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// A rod description is invalid.
    #[error(transparent)]
    Rod(#[from] hysteresis::HysteresisError),
    /// The integration failed or its inputs were invalid.
    #[error(transparent)]
    Integrator(#[from] integrator::IntegratorError),
}

/// Result alias of this module.
pub type Result<T> = std::result::Result<T, DynamicsError>;

/// The attitude state at one time.
#[derive(Debug, Clone, PartialEq)]
pub struct AttitudeState {
    /// Orbital-to-body rotation (the paper's A(L)), see [`crate::frames`].
    pub q_orb_to_body: UnitQuaternion<f64>,
    /// ABSOLUTE (inertial) angular velocity W, body axes, rad/s.
    pub w_body_rad_s: Vector3<f64>,
    /// Induction of each rod, T, in the order of the spacecraft's rods.
    pub rods_b_t: Vec<f64>,
}

impl AttitudeState {
    /// A state from the attitude and the body rate RELATIVE to the orbital frame (body axes, rad/s):
    /// W = w + A w_orb.
    pub fn from_relative_rate(
        q_orb_to_body: UnitQuaternion<f64>,
        w_rel_body_rad_s: Vector3<f64>,
        env: &EnvSample,
        rods_b_t: Vec<f64>,
    ) -> Self {
        let w_body_rad_s = w_rel_body_rad_s + dcm_of(&q_orb_to_body) * env.w_orb_rad_s;
        Self {
            q_orb_to_body,
            w_body_rad_s,
            rods_b_t,
        }
    }

    /// Body rate relative to the orbital frame, body axes, rad/s: w = W - A w_orb (paper eq. (2)).
    pub fn w_rel_body_rad_s(&self, env: &EnvSample) -> Vector3<f64> {
        self.w_body_rad_s - dcm_of(&self.q_orb_to_body) * env.w_orb_rad_s
    }
}

/// Settings of the attitude model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DynamicsSettings {
    /// Torques applied.
    pub torques: TorqueSwitches,
    /// Relative tolerance of the integrator (per state component).
    pub tol_rel: f64,
    /// Absolute tolerance of the integrator (quaternion components, and rates in rad/s).
    pub tol_abs: f64,
    /// Largest integration step, s (bounds the hysteresis splitting error and resolves the
    /// environment table).
    pub max_step_s: f64,
    /// Largest number of attempted steps per call.
    pub max_steps: usize,
}

impl Default for DynamicsSettings {
    /// All torques on; tol_rel = 1e-9 and tol_abs = 1e-11 (local error control per step; the global
    /// attitude error over two orbits has not been measured, but these are far tighter than the
    /// 2.5e-3 rad that 100 nT of magnetometer noise resolves); steps of at most 10 s; at most 10^7
    /// steps.
    fn default() -> Self {
        Self {
            torques: TorqueSwitches::default(),
            tol_rel: 1e-9,
            tol_abs: 1e-11,
            max_step_s: 10.0,
            max_steps: 10_000_000,
        }
    }
}

impl DynamicsSettings {
    /// Checks that tolerances and the step bound are finite and positive.
    pub fn validate(&self) -> Result<()> {
        self.integrator().validate().map_err(|e| match e {
            integrator::IntegratorError::BadSetting { name, value } => {
                DynamicsError::BadSetting { name, value }
            }
            other => DynamicsError::Integrator(other),
        })
    }

    fn integrator(&self) -> integrator::Dopri5Settings {
        integrator::Dopri5Settings {
            tol_rel: self.tol_rel,
            tol_abs: self.tol_abs,
            max_step_s: self.max_step_s,
            max_steps: self.max_steps,
        }
    }
}
