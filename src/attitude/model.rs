//! The motion model of the fit: paper eqs. (1) and (2) with gravity-gradient, magnet and hysteresis
//! torques, integrated by a fixed-step classical Runge-Kutta scheme that is generic over the scalar,
//! so that the same code gives the predicted motion in `f64` and, with [`Jet`](super::jet::Jet)s, its
//! exact derivatives with respect to the initial state (forward-mode automatic differentiation
//! through the integration, equivalent to integrating the variational equations with the same steps).
//!
//! The equations are the simulator's, the same code: [`crate::dynamics::rigid_body`] (the torques, the
//! rods' play operator and the kinematics written once over the scalar), with the same operator
//! splitting of the hysteresis: every stage plays the rods from their state at the step start, and
//! the rods advance at each step end. Only the integrator is the fit's own. The fixed step sequence depends only on the output times and the step
//! bound, never on the state, so the fitted model is a smooth function of the unknowns between
//! kinks of the rods' play operator.
//!
//! # Units and frames
//! As in [`crate::dynamics`]: SI units, Hamilton `q_orb_to_body` components (w, i, j, k), absolute
//! rate W and relative rate w in body axes, environment in orbital axes, time in seconds since the
//! first telemetry sample.

use super::{AttitudeError, Result};
use crate::dynamics::rigid_body::{InertiaOps, MotionState, RigidBodyEquations};
use crate::dynamics::scalar::mul_tt;
use crate::dynamics::{Environment, TabulatedEnvironment, TorqueSwitches};
use crate::spacecraft::Spacecraft;

pub use crate::dynamics::scalar::{Q4, Scalar, V3, cross, dcm, mul_tf};

/// The rigid-body model of the fit: the shared equations of motion, integrated in RK4 steps.
#[derive(Debug, Clone)]
pub struct FitDynamics {
    equations: RigidBodyEquations,
}

/// Predicted motion at the output times.
#[derive(Debug, Clone)]
pub struct Trajectory<T> {
    /// Hamilton components of `q_orb_to_body`, normalised.
    pub q_orb_to_body: Vec<Q4<T>>,
    /// Body rate relative to the orbital frame, body axes, rad/s.
    pub w_rel_body_rad_s: Vec<V3<T>>,
    /// Induction of each rod after the last output, T (the state a following window starts from).
    pub rods_end_t: Vec<T>,
}

/// A tensor of the fit's scalar and its inverse.
struct FittedInertia<T> {
    j: [[T; 3]; 3],
    inv: [[T; 3]; 3],
}

impl<T: Scalar> FittedInertia<T> {
    /// `J + diag(c_x J_xx, c_y J_yy, 0)`: relative corrections of the x and y moments, J_zz held
    /// (with the magnet's dipole along Z, the ratios J_xx / J_zz and J_yy / J_zz are what the
    /// motion tells; the absolute scale acts as the dipole scale does).
    fn corrected(j0: &[[f64; 3]; 3], c: [T; 2]) -> Self {
        let mut j = j0.map(|row| row.map(T::from));
        j[0][0] += c[0] * j0[0][0];
        j[1][1] += c[1] * j0[1][1];
        // Adjugate over determinant.
        let m = |r: usize, k: usize| j[r][k];
        let cof = |r: usize, k: usize| {
            let (r1, r2) = ((r + 1) % 3, (r + 2) % 3);
            let (k1, k2) = ((k + 1) % 3, (k + 2) % 3);
            m(r1, k1) * m(r2, k2) - m(r1, k2) * m(r2, k1)
        };
        let det = m(0, 0) * cof(0, 0) + m(0, 1) * cof(0, 1) + m(0, 2) * cof(0, 2);
        let inv = [0, 1, 2].map(|r| [0, 1, 2].map(|k| cof(k, r) / det));
        Self { j, inv }
    }
}

impl<T: Scalar> InertiaOps<T> for FittedInertia<T> {
    fn j(&self, v: &V3<T>) -> V3<T> {
        mul_tt(&self.j, v)
    }
    fn j_inv(&self, v: &V3<T>) -> V3<T> {
        mul_tt(&self.inv, v)
    }
}

/// The initial state of one integration.
struct Start<'a, T> {
    q0: Q4<T>,
    w_rel0_body_rad_s: V3<T>,
    dipole_scale: T,
    rods0_t: Option<&'a [f64]>,
    t0_s: f64,
}

impl FitDynamics {
    /// The model of a spacecraft with the given torques.
    pub fn new(spacecraft: &Spacecraft, torques: TorqueSwitches) -> Result<Self> {
        let j = spacecraft.inertia_body_kg_m2;
        let inv = j.try_inverse().ok_or(AttitudeError::Spacecraft {
            reason: "inertia tensor is singular",
        })?;
        let rods = crate::dynamics::RodSet::from_spacecraft(spacecraft).map_err(|_| {
            AttitudeError::Spacecraft {
                reason: "a hysteresis rod is invalid",
            }
        })?;
        let m = spacecraft.magnet_dipole_body_a_m2;
        Ok(Self {
            equations: RigidBodyEquations::new(&j, &inv, &m, rods.rods(), torques),
        })
    }

    /// The same model with the inertia tensor scaled to `inertia_kg_m2`.
    pub fn with_inertia(&self, inertia_kg_m2: &nalgebra::Matrix3<f64>) -> Option<Self> {
        let inv = inertia_kg_m2.try_inverse()?;
        Some(Self {
            equations: self.equations.with_inertia(inertia_kg_m2, &inv),
        })
    }

    /// The equations of motion (shared with the simulator, [`crate::dynamics::AttitudeModel`]).
    pub fn equations(&self) -> &RigidBodyEquations {
        &self.equations
    }

    /// Largest over smallest principal moment (bounds the body-frame nutation rate).
    pub fn inertia_spread(&self) -> f64 {
        let j0 = self.equations.inertia_body_kg_m2();
        let j = nalgebra::Matrix3::from_fn(|r, c| j0[r][c]);
        let p = nalgebra::SymmetricEigen::new(j).eigenvalues;
        p.max() / p.min().max(f64::MIN_POSITIVE)
    }

    /// The state's time derivative as a stage of the fit's RK4 evaluates it (test support): (dq/dt
    /// of the Hamilton components of `q_orb_to_body`, 1/s; dW/dt of the ABSOLUTE rate `w_body_rad_s`,
    /// body axes, rad/s^2), the rods played from `rods_t` (T), the inertia corrected by
    /// `inertia_corrections` as in [`Self::propagate`].
    #[cfg(test)]
    pub(crate) fn derivative_at<T: Scalar>(
        &self,
        env: &crate::dynamics::EnvSample,
        x: &MotionState<T>,
        rods_t: &[T],
        dipole_scale: T,
        inertia_corrections: Option<[T; 2]>,
    ) -> MotionState<T> {
        let e = &self.equations;
        match inertia_corrections {
            Some(c) => e.derivative(
                env,
                x,
                rods_t,
                dipole_scale,
                &FittedInertia::corrected(e.inertia_body_kg_m2(), c),
            ),
            None => e.derivative(env, x, rods_t, dipole_scale, &e.fixed_inertia()),
        }
    }

    /// Integrates from `q0` and the relative rate `w_rel0_body_rad_s` at `t0_s` to each of `t_out_s`
    /// (sorted, >= `t0_s`), in RK4 steps of at most `h_max_s`. The rods start from `rods0_t` (T, one
    /// per rod, e.g. the [`Trajectory::rods_end_t`] of a previous arc) or, when `None`, demagnetised
    /// and brought onto their loops by the initial field, as
    /// [`crate::dynamics::RodSet::demagnetised_b_t`]. `inertia_corrections`: relative corrections
    /// of J_xx and J_yy (see `FittedInertia`), None for the spacecraft's tensor.
    #[allow(clippy::too_many_arguments)] // the initial state, its time, the outputs, the step
    pub fn propagate<T: Scalar>(
        &self,
        env: &TabulatedEnvironment,
        q0: Q4<T>,
        w_rel0_body_rad_s: V3<T>,
        dipole_scale: T,
        inertia_corrections: Option<[T; 2]>,
        rods0_t: Option<&[f64]>,
        t0_s: f64,
        t_out_s: &[f64],
        h_max_s: f64,
    ) -> Result<Trajectory<T>> {
        let start = Start {
            q0,
            w_rel0_body_rad_s,
            dipole_scale,
            rods0_t,
            t0_s,
        };
        match inertia_corrections {
            Some(c) => self.run(
                env,
                start,
                t_out_s,
                h_max_s,
                &FittedInertia::corrected(self.equations.inertia_body_kg_m2(), c),
            ),
            None => self.run(
                env,
                start,
                t_out_s,
                h_max_s,
                &self.equations.fixed_inertia(),
            ),
        }
    }

    fn run<T: Scalar, I: InertiaOps<T>>(
        &self,
        env: &TabulatedEnvironment,
        start: Start<'_, T>,
        t_out_s: &[f64],
        h_max_s: f64,
        inertia: &I,
    ) -> Result<Trajectory<T>> {
        let Start {
            q0,
            w_rel0_body_rad_s,
            dipole_scale,
            rods0_t,
            t0_s,
        } = start;
        let e0 = env.sample(t0_s);
        let w_orb0 = [e0.w_orb_rad_s.x, e0.w_orb_rad_s.y, e0.w_orb_rad_s.z];
        let rw = mul_tf(&dcm(&q0), &w_orb0);
        let mut x = MotionState {
            q_orb_to_body: q0,
            w_body_rad_s: [0, 1, 2].map(|i| w_rel0_body_rad_s[i] + rw[i]),
        };
        let n_rods = self.equations.rods().len();
        let mut rods = match rods0_t {
            Some(b) if b.len() == n_rods => b.iter().map(|&v| T::from(v)).collect(),
            Some(b) => {
                return Err(AttitudeError::LengthMismatch {
                    what: "initial rod state",
                    expected: n_rods,
                    got: b.len(),
                });
            }
            None => {
                let mut r = vec![T::from(0.0); n_rods];
                self.equations.advance_rods(&e0, &x.q_orb_to_body, &mut r);
                r
            }
        };
        let mut out = Trajectory {
            q_orb_to_body: Vec::with_capacity(t_out_s.len()),
            w_rel_body_rad_s: Vec::with_capacity(t_out_s.len()),
            rods_end_t: vec![],
        };
        let mut t = t0_s;
        for &t_next in t_out_s {
            if !(t_next >= t && t_next.is_finite()) {
                return Err(AttitudeError::TimesNotIncreasing { t_s: t_next });
            }
            let n = ((t_next - t) / h_max_s - 1e-9).ceil().max(0.0) as usize;
            let h = if n > 0 { (t_next - t) / n as f64 } else { 0.0 };
            for _ in 0..n {
                x = self.rk4_step(env, t, h, &x, &rods, dipole_scale, inertia);
                t += h;
                self.equations
                    .advance_rods(&env.sample(t), &x.q_orb_to_body, &mut rods);
            }
            t = t_next;
            if !x
                .q_orb_to_body
                .iter()
                .chain(&x.w_body_rad_s)
                .all(|v| v.re().is_finite())
            {
                return Err(AttitudeError::Diverged { t_s: t });
            }
            let e = env.sample(t);
            let rw = mul_tf(
                &dcm(&x.q_orb_to_body),
                &[e.w_orb_rad_s.x, e.w_orb_rad_s.y, e.w_orb_rad_s.z],
            );
            out.q_orb_to_body.push(x.q_orb_to_body);
            out.w_rel_body_rad_s
                .push([0, 1, 2].map(|i| x.w_body_rad_s[i] - rw[i]));
        }
        out.rods_end_t = rods;
        Ok(out)
    }

    #[allow(clippy::too_many_arguments)] // the state, the step, the model's parameters
    fn rk4_step<T: Scalar, I: InertiaOps<T>>(
        &self,
        env: &TabulatedEnvironment,
        t: f64,
        h: f64,
        x: &MotionState<T>,
        rods: &[T],
        scale: T,
        inertia: &I,
    ) -> MotionState<T> {
        let e = &self.equations;
        let (e0, em, e1) = (env.sample(t), env.sample(t + 0.5 * h), env.sample(t + h));
        let k1 = e.derivative(&e0, x, rods, scale, inertia);
        let k2 = e.derivative(&em, &x.axpy(0.5 * h, &k1), rods, scale, inertia);
        let k3 = e.derivative(&em, &x.axpy(0.5 * h, &k2), rods, scale, inertia);
        let k4 = e.derivative(&e1, &x.axpy(h, &k3), rods, scale, inertia);
        let mut next = *x;
        let (k1q, k2q, k3q, k4q) = (
            &k1.q_orb_to_body,
            &k2.q_orb_to_body,
            &k3.q_orb_to_body,
            &k4.q_orb_to_body,
        );
        for i in 0..4 {
            next.q_orb_to_body[i] += (k1q[i] + (k2q[i] + k3q[i]) * 2.0 + k4q[i]) * (h / 6.0);
        }
        let (k1w, k2w, k3w, k4w) = (
            &k1.w_body_rad_s,
            &k2.w_body_rad_s,
            &k3.w_body_rad_s,
            &k4.w_body_rad_s,
        );
        for i in 0..3 {
            next.w_body_rad_s[i] += (k1w[i] + (k2w[i] + k3w[i]) * 2.0 + k4w[i]) * (h / 6.0);
        }
        let q = next.q_orb_to_body;
        let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
        next.q_orb_to_body = q.map(|c| c / n);
        next
    }
}
