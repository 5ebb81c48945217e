//! The motion model of the fit: paper eqs. (1) and (2) with gravity-gradient, magnet and hysteresis
//! torques, integrated by a fixed-step classical Runge-Kutta scheme that is generic over the scalar,
//! so that the same code gives the predicted motion in `f64` and, with
//! [`Jet`](crate::dynamics::jet::Jet)s, its exact derivatives with respect to the initial state
//! (forward-mode automatic differentiation through the integration, equivalent to integrating the
//! variational equations with the same steps).
//!
//! The equations of motion are the simulator's own, [`crate::dynamics::equations`] (same torques,
//! same rod loops, same operator splitting of the hysteresis: every stage plays the rods from their
//! state at the step start, and the rods advance at each step end); only the integrator differs.
//! The fixed step sequence depends only on the output times and the step bound, never on the
//! state, so the fitted model is a smooth function of the unknowns between kinks of the rods' play
//! operator. A step ends on an output time: when several outputs fall within one step bound, one
//! step goes to the farthest of them and the ones before it are read off the step's continuous
//! extension (its own stages, no further evaluation); the rods play at each of those outputs too,
//! so that their memory follows the field at the samples' resolution.
//!
//! # Units and frames
//! As in [`crate::dynamics`]: SI units, Hamilton `q_orb_to_body` components (w, i, j, k), absolute
//! rate W and relative rate w in body axes, environment in orbital axes, time in seconds since the
//! first telemetry sample.

use super::{AttitudeError, Result};
use crate::dynamics::equations::{
    BodyState, Equations, FittedInertia, InertiaOps, RodState, dcm, mul_tf,
};
use crate::dynamics::{EnvSample, Environment, TabulatedEnvironment, TorqueSwitches};
use crate::spacecraft::Spacecraft;

pub use crate::dynamics::equations::{Q4, V3, cross};
pub use crate::dynamics::jet::Scalar;

/// One integrator state: quaternion (w, i, j, k) and absolute rate W.
type X<T> = BodyState<T>;

/// The rigid-body model of the fit: the shared equations of motion ([`Equations`], the
/// simulator's too) and their fixed-step integration.
#[derive(Debug, Clone)]
pub struct FitDynamics {
    equations: Equations,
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

/// What a propagation does with the relative rate at each output.
pub(super) enum Rates<'a, T> {
    /// Keeps them, in [`Trajectory::w_rel_body_rad_s`].
    Keep,
    /// Hands each to the closure, in output order, and keeps none (that vector stays empty): a
    /// long pass's rates with their derivatives are large and read once.
    Each(&'a mut dyn FnMut(&V3<T>)),
}

/// The initial state of one integration.
pub(super) struct Start<'a, T> {
    /// `q_orb_to_body` at `t0_s`.
    pub q0: Q4<T>,
    /// The relative rate at `t0_s`, body axes, rad/s.
    pub w_rel0_body_rad_s: V3<T>,
    /// The scale of the magnet's dipole (1: as declared).
    pub dipole_scale: T,
    /// The rods' inductions at `t0_s`, T (None: demagnetised, as [`FitDynamics::propagate`]).
    pub rods0_t: Option<&'a [f64]>,
    /// The start time, s.
    pub t0_s: f64,
}

impl FitDynamics {
    /// The model of a spacecraft with the given torques.
    pub fn new(spacecraft: &Spacecraft, torques: TorqueSwitches) -> Result<Self> {
        let rods = crate::dynamics::RodSet::from_spacecraft(spacecraft).map_err(|_| {
            AttitudeError::Spacecraft {
                reason: "a hysteresis rod is invalid",
            }
        })?;
        let equations =
            Equations::new(spacecraft, &rods, torques).ok_or(AttitudeError::Spacecraft {
                reason: "inertia tensor is singular",
            })?;
        Ok(Self { equations })
    }

    /// The same model with the inertia tensor scaled to `inertia_kg_m2`.
    pub fn with_inertia(&self, inertia_kg_m2: &nalgebra::Matrix3<f64>) -> Option<Self> {
        Some(Self {
            equations: self.equations.with_inertia(inertia_kg_m2)?,
        })
    }

    /// Largest over smallest principal moment (bounds the body-frame nutation rate).
    pub fn inertia_spread(&self) -> f64 {
        let j = crate::frames::matrix_of_rows(&self.equations.inertia_kg_m2);
        let p = nalgebra::SymmetricEigen::new(j).eigenvalues;
        p.max() / p.min().max(f64::MIN_POSITIVE)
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
        self.propagate_from(
            env,
            start,
            inertia_corrections,
            t_out_s,
            h_max_s,
            Rates::Keep,
        )
    }

    /// [`Self::propagate`] from `start`, the rates at the outputs kept or handed on as `rates`
    /// says.
    pub(super) fn propagate_from<T: Scalar>(
        &self,
        env: &TabulatedEnvironment,
        start: Start<'_, T>,
        inertia_corrections: Option<[T; 2]>,
        t_out_s: &[f64],
        h_max_s: f64,
        rates: Rates<'_, T>,
    ) -> Result<Trajectory<T>> {
        let (start, out) = ((start, rates), (t_out_s, h_max_s));
        match inertia_corrections {
            Some(c) => self.run(
                env,
                start,
                out,
                &FittedInertia::corrected(&self.equations.inertia_kg_m2, c),
            ),
            None => self.run(env, start, out, &self.equations.fixed_inertia()),
        }
    }

    fn run<T: Scalar, I: InertiaOps<T>>(
        &self,
        env: &TabulatedEnvironment,
        (start, mut rates): (Start<'_, T>, Rates<'_, T>),
        (t_out_s, h_max_s): (&[f64], f64),
        inertia: &I,
    ) -> Result<Trajectory<T>> {
        let (mut x, rods) = self.initial(env, &start)?;
        let mut rods = self.equations.rod_state(rods);
        let mut out = Trajectory {
            q_orb_to_body: Vec::with_capacity(t_out_s.len()),
            w_rel_body_rad_s: match rates {
                Rates::Keep => Vec::with_capacity(t_out_s.len()),
                Rates::Each(_) => Vec::new(),
            },
            rods_end_t: vec![],
        };
        let scale = start.dipole_scale;
        let mut t = start.t0_s;
        let mut i = 0;
        while i < t_out_s.len() {
            let t_next = t_out_s[i];
            if !(t_next >= t && t_next.is_finite()) {
                return Err(AttitudeError::TimesNotIncreasing { t_s: t_next });
            }
            // the farthest output one step of at most h_max reaches: the ones before it are read
            // off the step's continuous extension
            let reach = t + h_max_s * (1.0 + 1e-9);
            let mut j = i;
            while j + 1 < t_out_s.len() && t_out_s[j + 1] >= t_out_s[j] && t_out_s[j + 1] <= reach {
                j += 1;
            }
            if j > i && t_out_s[j] > t {
                let (x0, t0) = (x, t);
                let h = t_out_s[j] - t;
                let stages;
                (x, stages) = self.rk4_step(env, t, h, &x, &rods, scale, inertia);
                t = t_out_s[j];
                self.check_finite(&x, t)?;
                // the rods play at every output inside the step too: their memory keeps the
                // field's reversals at the samples' resolution, not the step's
                for &t_k in &t_out_s[i..j] {
                    let xk = dense(&x0, &stages, h, (t_k - t0) / h);
                    let e = env.sample(t_k);
                    self.equations.advance_rod_state(&e, &xk.q, &mut rods);
                    Self::push_output(&e, &mut out, &mut rates, &xk);
                }
                let e = env.sample(t);
                self.equations.advance_rod_state(&e, &x.q, &mut rods);
                Self::push_output(&e, &mut out, &mut rates, &x);
                i = j + 1;
                continue;
            }
            let n = ((t_next - t) / h_max_s - 1e-9).ceil().max(0.0) as usize;
            let h = if n > 0 { (t_next - t) / n as f64 } else { 0.0 };
            for _ in 0..n {
                x = self.rk4_step(env, t, h, &x, &rods, scale, inertia).0;
                t += h;
                self.equations
                    .advance_rod_state(&env.sample(t), &x.q, &mut rods);
            }
            t = t_next;
            self.check_finite(&x, t)?;
            Self::push_output(&env.sample(t), &mut out, &mut rates, &x);
            i += 1;
        }
        out.rods_end_t = rods.into_b_t();
        Ok(out)
    }

    /// The integrator state and the rods' inductions at the start of a propagation.
    fn initial<T: Scalar>(
        &self,
        env: &TabulatedEnvironment,
        start: &Start<'_, T>,
    ) -> Result<(X<T>, Vec<T>)> {
        let e0 = env.sample(start.t0_s);
        let w_orb0 = [e0.w_orb_rad_s.x, e0.w_orb_rad_s.y, e0.w_orb_rad_s.z];
        let rw = mul_tf(&dcm(&start.q0), &w_orb0);
        let x = X {
            q: start.q0,
            w_abs: [0, 1, 2].map(|i| start.w_rel0_body_rad_s[i] + rw[i]),
        };
        let rods = match start.rods0_t {
            Some(b) if b.len() == self.equations.rod_count() => {
                b.iter().map(|&v| T::from(v)).collect()
            }
            Some(b) => {
                return Err(AttitudeError::LengthMismatch {
                    what: "initial rod state",
                    expected: self.equations.rod_count(),
                    got: b.len(),
                });
            }
            None => {
                let mut r = vec![T::from(0.0); self.equations.rod_count()];
                self.equations.advance_rods(&e0, &x.q, &mut r);
                r
            }
        };
        Ok((x, rods))
    }

    fn check_finite<T: Scalar>(&self, x: &X<T>, t_s: f64) -> Result<()> {
        if x.q.iter().chain(&x.w_abs).all(|v| v.re().is_finite()) {
            Ok(())
        } else {
            Err(AttitudeError::Diverged { t_s })
        }
    }

    /// Appends the state `x` to the outputs, `e` the environment at its time: the normalised
    /// attitude and the rate relative to the orbital frame.
    fn push_output<T: Scalar>(
        e: &EnvSample,
        out: &mut Trajectory<T>,
        rates: &mut Rates<'_, T>,
        x: &X<T>,
    ) {
        let rw = mul_tf(
            &dcm(&x.q),
            &[e.w_orb_rad_s.x, e.w_orb_rad_s.y, e.w_orb_rad_s.z],
        );
        out.q_orb_to_body.push(x.q);
        let w = [0, 1, 2].map(|i| x.w_abs[i] - rw[i]);
        match rates {
            Rates::Keep => out.w_rel_body_rad_s.push(w),
            Rates::Each(f) => f(&w),
        }
    }

    #[allow(clippy::too_many_arguments)] // the state, the step, the model's parameters
    fn rk4_step<T: Scalar, I: InertiaOps<T>>(
        &self,
        env: &TabulatedEnvironment,
        t: f64,
        h: f64,
        x: &X<T>,
        rods: &RodState<T>,
        scale: T,
        inertia: &I,
    ) -> (X<T>, [X<T>; 4]) {
        let (e0, em, e1) = (env.sample(t), env.sample(t + 0.5 * h), env.sample(t + h));
        let k1 = self.equations.derivative(&e0, x, rods, scale, inertia);
        let k2 = self
            .equations
            .derivative(&em, &x.axpy(0.5 * h, &k1), rods, scale, inertia);
        let k3 = self
            .equations
            .derivative(&em, &x.axpy(0.5 * h, &k2), rods, scale, inertia);
        let k4 = self
            .equations
            .derivative(&e1, &x.axpy(h, &k3), rods, scale, inertia);
        let mut next = *x;
        for i in 0..4 {
            next.q[i] += (k1.q[i] + (k2.q[i] + k3.q[i]) * 2.0 + k4.q[i]) * (h / 6.0);
        }
        for i in 0..3 {
            next.w_abs[i] +=
                (k1.w_abs[i] + (k2.w_abs[i] + k3.w_abs[i]) * 2.0 + k4.w_abs[i]) * (h / 6.0);
        }
        let n = (next.q[0] * next.q[0]
            + next.q[1] * next.q[1]
            + next.q[2] * next.q[2]
            + next.q[3] * next.q[3])
            .sqrt();
        next.q = next.q.map(|c| c / n);
        (next, [k1, k2, k3, k4])
    }
}

/// The state at the fraction `s` (0..1) of a classical Runge-Kutta step of length `h_s` from `x0`
/// with the stages `k`: the step's continuous extension of order 3, `x0 + h sum b_i(s) k_i` with
/// `b_1 = s - 3 s^2 / 2 + 2 s^3 / 3`, `b_2 = b_3 = s^2 - 2 s^3 / 3`, `b_4 = -s^2 / 2 + 2 s^3 / 3`
/// (the step's own weights 1/6, 1/3, 1/3, 1/6 at s = 1; Hairer, Norsett and Wanner, Solving
/// Ordinary Differential Equations I, II.6), its quaternion normalised. It needs no evaluation
/// beyond the step's and none at its end, where the rods have moved on.
fn dense<T: Scalar>(x0: &X<T>, k: &[X<T>; 4], h_s: f64, s: f64) -> X<T> {
    let (s2, s3) = (s * s, s * s * s);
    let b1 = (s - 1.5 * s2 + s3 * (2.0 / 3.0)) * h_s;
    let b23 = (s2 - s3 * (2.0 / 3.0)) * h_s;
    let b4 = (s3 * (2.0 / 3.0) - 0.5 * s2) * h_s;
    let mix = |x: T, k1: T, k2: T, k3: T, k4: T| x + k1 * b1 + (k2 + k3) * b23 + k4 * b4;
    let q = [0, 1, 2, 3].map(|i| mix(x0.q[i], k[0].q[i], k[1].q[i], k[2].q[i], k[3].q[i]));
    let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    let w = |i: usize| {
        mix(
            x0.w_abs[i],
            k[0].w_abs[i],
            k[1].w_abs[i],
            k[2].w_abs[i],
            k[3].w_abs[i],
        )
    };
    X {
        q: q.map(|c| c / n),
        w_abs: [w(0), w(1), w(2)],
    }
}
