//! The equations of motion, written once and generic over the scalar: paper eq. (1) (Euler's
//! equation with the gravity-gradient, magnet and hysteresis torques) and eq. (2) (the kinematics
//! of `q_orb_to_body`), and the rods' advance at a step end (the operator splitting of the parent
//! module).
//!
//! The simulator ([`super::AttitudeModel`], Dormand-Prince) evaluates them in `f64`; the attitude
//! fit (`crate::attitude::model::FitDynamics`, fixed-step RK4) in its jets, which gives the fit's
//! derivatives with respect to the unknowns through the same operations. The fit's model therefore
//! cannot drift from the simulator's: only the integrators differ.
//!
//! # Hysteresis
//! Within a step every stage plays each rod from its induction at the step start
//! ([`RigidBodyEquations::derivative`] with `rods_start_t`); at the step end
//! [`RigidBodyEquations::advance_rods`] plays them to the field there. Rods with the same axis
//! (one group of the spacecraft file) form a run: the field along the axis is computed once per run,
//! and the run's moments summed before they turn into a dipole.
//!
//! # Units
//! SI: rad/s, T, A/m, A m^2, kg m^2, N m, s^-2 for mu/r^3.
//!
//! # Frames
//! Hamilton `q_orb_to_body` components (w, i, j, k) with `v_body = A v_orb`; the ABSOLUTE rate W,
//! torques, dipoles, rod axes and the inertia in body axes; the environment ([`EnvSample`]) in
//! orbital axes.

use nalgebra::{Matrix3, Vector3};

use super::env_table::EnvSample;
use super::hysteresis::{MU0_T_M_PER_A, RodLoop};
use super::scalar::{Q4, Scalar, V3, cross, dcm, mat3, mul_mf, mul_tf};
use super::torques::{TorqueSwitches, dipole_body_n_m, gravity_gradient_body_n_m};

/// An inertia tensor (kg m^2, body axes) and its inverse applied to vectors of the scalar: fixed
/// (`f64`, [`FixedInertia`]), or with fitted corrections in the scalar itself (the fit's), so that
/// the jets differentiate through them.
pub trait InertiaOps<T: Scalar> {
    /// `J v`.
    fn j(&self, v: &V3<T>) -> V3<T>;
    /// `J^-1 v`.
    fn j_inv(&self, v: &V3<T>) -> V3<T>;
}

/// A fixed tensor, kg m^2, and its inverse, kg^-1 m^-2, body axes.
#[derive(Debug, Clone, Copy)]
pub struct FixedInertia<'a> {
    /// J, kg m^2.
    pub j_kg_m2: &'a [[f64; 3]; 3],
    /// J^-1, kg^-1 m^-2.
    pub inv: &'a [[f64; 3]; 3],
}

impl<T: Scalar> InertiaOps<T> for FixedInertia<'_> {
    fn j(&self, v: &V3<T>) -> V3<T> {
        mul_mf(self.j_kg_m2, v)
    }
    fn j_inv(&self, v: &V3<T>) -> V3<T> {
        mul_mf(self.inv, v)
    }
}

/// The integrated state, or its time derivative: Hamilton `q_orb_to_body` (w, i, j, k; not
/// necessarily normalised) and the ABSOLUTE body rate W, body axes, rad/s (as a derivative: dq/dt
/// in 1/s and dW/dt in rad/s^2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionState<T> {
    /// `q_orb_to_body` components (w, i, j, k), or their rates, 1/s.
    pub q_orb_to_body: Q4<T>,
    /// Absolute rate W, body axes, rad/s, or its rate, rad/s^2.
    pub w_body_rad_s: V3<T>,
}

impl<T: Scalar> MotionState<T> {
    /// `self + h d` (one Runge-Kutta stage), `h` in s.
    pub fn axpy(&self, h: f64, d: &MotionState<T>) -> MotionState<T> {
        MotionState {
            q_orb_to_body: [0, 1, 2, 3].map(|i| self.q_orb_to_body[i] + d.q_orb_to_body[i] * h),
            w_body_rad_s: [0, 1, 2].map(|i| self.w_body_rad_s[i] + d.w_body_rad_s[i] * h),
        }
    }
}

/// Paper eq. (2) in Hamilton form for a `q_orb_to_body`: dq/dt = -1/2 (0, w_rel) q, with w_rel
/// the body rate relative to the orbital frame (body axes, rad/s); 1/s.
#[inline]
pub fn quaternion_rate<T: Scalar>(q: &Q4<T>, w_rel_body_rad_s: &V3<T>) -> Q4<T> {
    let w = w_rel_body_rad_s;
    let [qw, qx, qy, qz] = *q;
    let dot = w[0] * qx + w[1] * qy + w[2] * qz;
    let c = cross(w, &[qx, qy, qz]);
    [
        dot * 0.5,
        -(w[0] * qw + c[0]) * 0.5,
        -(w[1] * qw + c[1]) * 0.5,
        -(w[2] * qw + c[2]) * 0.5,
    ]
}

/// Consecutive rods along one axis.
#[derive(Debug, Clone, PartialEq)]
struct RodRun {
    /// Unit axis, body axes.
    axis_body: [f64; 3],
    /// The rods' indices.
    rods: std::ops::Range<usize>,
}

/// The runs of consecutive rods with the same axis.
fn rod_runs(rods: &[RodLoop]) -> Vec<RodRun> {
    let mut runs: Vec<RodRun> = vec![];
    for (k, rod) in rods.iter().enumerate() {
        let a = [rod.axis_body.x, rod.axis_body.y, rod.axis_body.z];
        match runs.last_mut() {
            // the same axis, to the bit (one group of the spacecraft file)
            Some(run) if run.axis_body.map(f64::to_bits) == a.map(f64::to_bits) => {
                run.rods.end = k + 1;
            }
            _ => runs.push(RodRun {
                axis_body: a,
                rods: k..k + 1,
            }),
        }
    }
    runs
}

/// Field strength from induction in vacuum, H = B / mu0 (A/m from T), per component.
fn h_body_a_m<T: Scalar>(b_body_t: &V3<T>) -> V3<T> {
    b_body_t.map(|b| b * (1.0 / MU0_T_M_PER_A))
}

/// The spacecraft's part of the equations: inertia, magnet, rods (in runs along one axis) and the
/// torques applied.
#[derive(Debug, Clone, PartialEq)]
pub struct RigidBodyEquations {
    inertia_body_kg_m2: [[f64; 3]; 3],
    inertia_inv_body: [[f64; 3]; 3],
    magnet_dipole_body_a_m2: [f64; 3],
    rods: Vec<RodLoop>,
    rod_runs: Vec<RodRun>,
    torques: TorqueSwitches,
}

impl RigidBodyEquations {
    /// The equations of a body of inertia `inertia_body_kg_m2` (its inverse `inertia_inv_body`
    /// given, kg^-1 m^-2), a magnet of dipole `magnet_dipole_body_a_m2` (A m^2), `rods` (in the
    /// spacecraft's order) and the `torques` applied; all in body axes.
    pub fn new(
        inertia_body_kg_m2: &Matrix3<f64>,
        inertia_inv_body: &Matrix3<f64>,
        magnet_dipole_body_a_m2: &Vector3<f64>,
        rods: &[RodLoop],
        torques: TorqueSwitches,
    ) -> Self {
        let m = magnet_dipole_body_a_m2;
        Self {
            inertia_body_kg_m2: mat3(inertia_body_kg_m2),
            inertia_inv_body: mat3(inertia_inv_body),
            magnet_dipole_body_a_m2: [m.x, m.y, m.z],
            rods: rods.to_vec(),
            rod_runs: rod_runs(rods),
            torques,
        }
    }

    /// The same equations with another inertia tensor and its inverse (body axes).
    pub fn with_inertia(
        &self,
        inertia_body_kg_m2: &Matrix3<f64>,
        inertia_inv_body: &Matrix3<f64>,
    ) -> Self {
        Self {
            inertia_body_kg_m2: mat3(inertia_body_kg_m2),
            inertia_inv_body: mat3(inertia_inv_body),
            ..self.clone()
        }
    }

    /// Inertia tensor, body axes, kg m^2 (rows first).
    pub fn inertia_body_kg_m2(&self) -> &[[f64; 3]; 3] {
        &self.inertia_body_kg_m2
    }

    /// The fixed tensor and its inverse, as the equations apply them.
    pub fn fixed_inertia(&self) -> FixedInertia<'_> {
        FixedInertia {
            j_kg_m2: &self.inertia_body_kg_m2,
            inv: &self.inertia_inv_body,
        }
    }

    /// The rods' loops, in the spacecraft's order.
    pub fn rods(&self) -> &[RodLoop] {
        &self.rods
    }

    /// The torques applied.
    pub fn torques(&self) -> &TorqueSwitches {
        &self.torques
    }

    /// The time derivative of `x` in the environment `env` (paper eqs. (1) and (2)): dq/dt (1/s)
    /// and dW/dt (rad/s^2). The rods are played from `rods_start_t` (T, one per rod, their
    /// inductions at the step start) to the field of `x`; the magnet's dipole is scaled by
    /// `dipole_scale`; `inertia` applies J and J^-1.
    pub fn derivative<T: Scalar, I: InertiaOps<T>>(
        &self,
        env: &EnvSample,
        x: &MotionState<T>,
        rods_start_t: &[T],
        dipole_scale: T,
        inertia: &I,
    ) -> MotionState<T> {
        let dcm_orb_to_body = dcm(&x.q_orb_to_body);
        let b_orb_t = [env.b_orb_t.x, env.b_orb_t.y, env.b_orb_t.z];
        let b_body_t = mul_tf(&dcm_orb_to_body, &b_orb_t);
        let mut torque_body_n_m = [T::from(0.0); 3];
        if self.torques.gravity_gradient {
            let gg = gravity_gradient_body_n_m(env.mu_over_r3_s2, &dcm_orb_to_body, inertia);
            torque_body_n_m = [0, 1, 2].map(|i| torque_body_n_m[i] + gg[i]);
        }
        let mut dipole_body_a_m2 = [T::from(0.0); 3];
        if self.torques.magnet {
            dipole_body_a_m2 = self.magnet_dipole_body_a_m2.map(|m| dipole_scale * m);
        }
        if self.torques.hysteresis && !self.rods.is_empty() {
            let h = h_body_a_m(&b_body_t);
            for run in &self.rod_runs {
                let a = &run.axis_body;
                let h_rod = h[0] * a[0] + h[1] * a[1] + h[2] * a[2];
                let mut m = T::from(0.0);
                for (rod, b_old) in self.rods[run.rods.clone()]
                    .iter()
                    .zip(&rods_start_t[run.rods.clone()])
                {
                    m += rod.moment_a_m2(rod.play(*b_old, h_rod), h_rod);
                }
                dipole_body_a_m2 = [0, 1, 2].map(|i| dipole_body_a_m2[i] + m * a[i]);
            }
        }
        let mt = dipole_body_n_m(&dipole_body_a_m2, &b_body_t);
        let w = &x.w_body_rad_s;
        let jw = inertia.j(w);
        let gyro = cross(w, &jw);
        let net = [0, 1, 2].map(|i| torque_body_n_m[i] + mt[i] - gyro[i]);
        // eq. (1): J dW/dt = M - W x J W
        let dw = inertia.j_inv(&net);
        // eq. (2) in Hamilton form: dq/dt = -1/2 (0, w_rel) q, w_rel = W - A w_orb
        let w_orb = [env.w_orb_rad_s.x, env.w_orb_rad_s.y, env.w_orb_rad_s.z];
        let rw = mul_tf(&dcm_orb_to_body, &w_orb);
        let w_rel = [0, 1, 2].map(|i| w[i] - rw[i]);
        MotionState {
            q_orb_to_body: quaternion_rate(&x.q_orb_to_body, &w_rel),
            w_body_rad_s: dw,
        }
    }

    /// Plays the rods' inductions `rods_t` (T, in place) to the field of the attitude
    /// `q_orb_to_body` in `env`: the rods' advance at a step end. Nothing when the hysteresis torque
    /// is off.
    pub fn advance_rods<T: Scalar>(
        &self,
        env: &EnvSample,
        q_orb_to_body: &Q4<T>,
        rods_t: &mut [T],
    ) {
        if !self.torques.hysteresis {
            return;
        }
        let b_orb_t = [env.b_orb_t.x, env.b_orb_t.y, env.b_orb_t.z];
        let h = h_body_a_m(&mul_tf(&dcm(q_orb_to_body), &b_orb_t));
        for run in &self.rod_runs {
            let a = &run.axis_body;
            let h_rod = h[0] * a[0] + h[1] * a[1] + h[2] * a[2];
            for (rod, b) in self.rods[run.rods.clone()]
                .iter()
                .zip(&mut rods_t[run.rods.clone()])
            {
                *b = rod.play(*b, h_rod);
            }
        }
    }
}
