//! The equations of motion, written once and generic over the scalar ([`Scalar`]): paper eq. (1)
//! with the gravity-gradient, magnet and hysteresis-rod torques, and eq. (2), the kinematics of
//! `q_orb_to_body`. The simulator ([`super::AttitudeModel`]) evaluates them in `f64` inside its
//! Dormand-Prince integrator; the attitude fit ([`crate::attitude::model`]) in `f64` and in
//! [`Jet`](super::jet::Jet)s inside its fixed-step Runge-Kutta scheme, for the exact derivatives
//! of the motion. One implementation, so the fit's model cannot drift from the simulator's.
//!
//! # Hysteresis
//! The rods are no state of the ODE (see the parent module): [`Equations::derivative`] plays each
//! rod from the inductions `rods_t` it is given (the step start's) to the stage's field, and the
//! integrator advances them ([`Equations::advance_rods`]) where it accepts a state.
//!
//! # Units and frames
//! SI: T, A/m, A m^2, kg m^2, N m, rad/s, s^-2. Hamilton `q_orb_to_body` components (w, i, j, k)
//! (not necessarily normalised: [`dcm`] divides by the norm), the absolute rate W in body axes,
//! the environment ([`EnvSample`]) in orbital axes.
//!
//! # References
//! Paper eqs. (1) and (2) (Ivanov, Ovchinnikov et al., Cosmic Research 57, 2019); Wertz,
//! "Spacecraft Attitude Determination and Control" (1978), eq. 17-50 for the gravity gradient.

use super::env_table::EnvSample;
use super::hysteresis::{MU0_T_M_PER_A, RodLoop, RodSet};
use super::jet::Scalar;
use super::torques::TorqueSwitches;
use crate::spacecraft::Spacecraft;

pub(crate) mod inertia;
mod rods;

pub(crate) use inertia::{FittedInertia, FixedInertia, InertiaOps};
use rods::{HeldRun, RodRun, held_run, play, rod_runs, run_moment_a_m2};

/// Three components.
pub type V3<T> = [T; 3];
/// Hamilton quaternion components (w, i, j, k).
pub type Q4<T> = [T; 4];

/// `m v` for a matrix of `f64` and a vector of `T`.
pub(crate) fn mul_mf<T: Scalar>(m: &[[f64; 3]; 3], v: &V3<T>) -> V3<T> {
    [0, 1, 2].map(|r| v[0] * m[r][0] + v[1] * m[r][1] + v[2] * m[r][2])
}

/// `m v` for a matrix of `T` and a vector of `f64`.
pub fn mul_tf<T: Scalar>(m: &[[T; 3]; 3], v: &[f64; 3]) -> V3<T> {
    [0, 1, 2].map(|r| m[r][0] * v[0] + m[r][1] * v[1] + m[r][2] * v[2])
}

/// `a x b`.
pub fn cross<T: Scalar>(a: &V3<T>, b: &V3<T>) -> V3<T> {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// The rotation matrix of a (not necessarily normalised) Hamilton quaternion `q_orb_to_body`:
/// `v_body = m v_orb` (the paper's A).
pub fn dcm<T: Scalar>(q: &Q4<T>) -> [[T; 3]; 3] {
    let n2 = q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3];
    let s = n2.recip() * 2.0;
    let [w, x, y, z] = *q;
    let one = T::from(1.0);
    [
        [
            one - (y * y + z * z) * s,
            (x * y - w * z) * s,
            (x * z + w * y) * s,
        ],
        [
            (x * y + w * z) * s,
            one - (x * x + z * z) * s,
            (y * z - w * x) * s,
        ],
        [
            (x * z - w * y) * s,
            (y * z + w * x) * s,
            one - (x * x + y * y) * s,
        ],
    ]
}

/// Gravity-gradient torque, N m, body axes: 3 (mu/r^3) (A e3) x J (A e3), with `e3` the radial
/// direction in orbital axes and `A` = `dcm_orb_to_body` (paper eq. (1) with w0^2 generalised to
/// mu/r^3 of the actual orbit; Wertz eq. 17-50).
pub(crate) fn gravity_gradient_body_n_m<T: Scalar, I: InertiaOps<T>>(
    mu_over_r3_s2: f64,
    dcm_orb_to_body: &[[T; 3]; 3],
    inertia: &I,
) -> V3<T> {
    let r = dcm_orb_to_body;
    let radial_body = [r[0][2], r[1][2], r[2][2]];
    cross(&radial_body, &inertia.j(&radial_body)).map(|c| c * (3.0 * mu_over_r3_s2))
}

/// Torque of a magnetic dipole in a field, m x B, N m, body axes (A m^2 and T): the permanent
/// magnet's and the rods' (paper eq. (1)).
pub(crate) fn dipole_body_n_m<T: Scalar>(dipole_body_a_m2: &V3<T>, b_body_t: &V3<T>) -> V3<T> {
    cross(dipole_body_a_m2, b_body_t)
}

/// Paper eq. (2) in Hamilton form for a `q_orb_to_body`: dq/dt = -1/2 (0, w_rel) q, with w_rel the
/// body rate relative to the orbital frame (body axes, rad/s); the paper's dL/dt = 1/2 C(w) L
/// after L = (-q_vec, q_w).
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

/// One state of the ODE: the quaternion `q_orb_to_body` (w, i, j, k) and the absolute rate W,
/// body axes, rad/s (or their derivatives).
#[derive(Clone, Copy, Debug)]
pub struct BodyState<T> {
    /// `q_orb_to_body` components (w, i, j, k).
    pub q: Q4<T>,
    /// Absolute (inertial) angular velocity W, body axes, rad/s.
    pub w_abs: V3<T>,
}

impl<T: Scalar> BodyState<T> {
    /// `self + h d`.
    pub fn axpy(&self, h: f64, d: &BodyState<T>) -> BodyState<T> {
        BodyState {
            q: [0, 1, 2, 3].map(|i| self.q[i] + d.q[i] * h),
            w_abs: [0, 1, 2].map(|i| self.w_abs[i] + d.w_abs[i] * h),
        }
    }
}

/// The rods between two plays: each rod's induction, T, and per run of rods where the play
/// holds them all ([`rods::HeldRun`]), which every derivative until the next play reads. Made and
/// advanced by [`Equations::rod_state`] and [`Equations::advance_rod_state`], so the two agree.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct RodState<T> {
    b_t: Vec<T>,
    held: Vec<HeldRun<T>>,
    /// Per rod, the field interval along its axis where the play holds it, A/m.
    intervals_a_m: Vec<[f64; 2]>,
}

impl<T> RodState<T> {
    /// The rods' inductions, T.
    pub(crate) fn b_t(&self) -> &[T] {
        &self.b_t
    }

    /// The rods' inductions, T, the state given up.
    pub(crate) fn into_b_t(self) -> Vec<T> {
        self.b_t
    }
}

/// The rigid body's equations of motion: inertia, magnet, rods and the torques applied.
#[derive(Debug, Clone, PartialEq)]
pub struct Equations {
    pub(crate) inertia_kg_m2: [[f64; 3]; 3],
    pub(crate) inertia_inv: [[f64; 3]; 3],
    dipole_body_a_m2: [f64; 3],
    rods: Vec<RodLoop>,
    /// The rods in runs along one axis (a spacecraft file's rod groups): the field along the axis
    /// is computed once per run, and the run's moments summed before they turn into a dipole.
    rod_runs: Vec<RodRun>,
    torques: TorqueSwitches,
}

impl Equations {
    /// The equations of a spacecraft (its tensor must be invertible) with the given torques;
    /// `None` when its inertia tensor is singular.
    pub fn new(spacecraft: &Spacecraft, rods: &RodSet, torques: TorqueSwitches) -> Option<Self> {
        let j = spacecraft.inertia_body_kg_m2;
        let inv = j.try_inverse()?;
        let rods = rods.rods().to_vec();
        Some(Self {
            inertia_kg_m2: crate::frames::rows_of(&j),
            inertia_inv: crate::frames::rows_of(&inv),
            dipole_body_a_m2: spacecraft.magnet_dipole_body_a_m2.into(),
            rod_runs: rod_runs(&rods),
            rods,
            torques,
        })
    }

    /// The same equations with the inertia tensor `inertia_kg_m2`; `None` when it is singular.
    pub fn with_inertia(&self, inertia_kg_m2: &nalgebra::Matrix3<f64>) -> Option<Self> {
        let inv = inertia_kg_m2.try_inverse()?;
        Some(Self {
            inertia_kg_m2: crate::frames::rows_of(inertia_kg_m2),
            inertia_inv: crate::frames::rows_of(&inv),
            ..self.clone()
        })
    }

    /// Number of rods.
    pub fn rod_count(&self) -> usize {
        self.rods.len()
    }

    /// The spacecraft's fixed inertia tensor and its inverse.
    pub(crate) fn fixed_inertia(&self) -> FixedInertia<'_> {
        FixedInertia {
            j: &self.inertia_kg_m2,
            inv: &self.inertia_inv,
        }
    }

    fn h_body<T: Scalar>(b_body_t: &V3<T>) -> V3<T> {
        b_body_t.map(|b| b * (1.0 / MU0_T_M_PER_A))
    }

    /// The rods' state of the inductions `b_t` (T, one per rod).
    pub(crate) fn rod_state<T: Scalar>(&self, b_t: Vec<T>) -> RodState<T> {
        let mut state = RodState {
            b_t,
            held: vec![],
            intervals_a_m: vec![],
        };
        self.refresh_held(&mut state);
        state
    }

    fn refresh_held<T: Scalar>(&self, state: &mut RodState<T>) {
        state.held.clear();
        state.intervals_a_m.clear();
        if self.torques.hysteresis {
            for run in &self.rod_runs {
                let held = held_run(&self.rods, run, &state.b_t, &mut state.intervals_a_m);
                state.held.push(held);
            }
        }
    }

    /// Plays every rod of `state` to the field at the attitude `q` in the environment `env`
    /// ([`Self::advance_rods`]), and what the derivative reads of them with it.
    pub(crate) fn advance_rod_state<T: Scalar>(
        &self,
        env: &EnvSample,
        q: &Q4<T>,
        state: &mut RodState<T>,
    ) {
        self.advance_rods(env, q, &mut state.b_t);
        self.refresh_held(state);
    }

    /// dx/dt at the environment `env` (the state's time), the rods played from `rods` (their
    /// state at the step start) to the field of `x`, the magnet's dipole times `dipole_scale`,
    /// the inertia `inertia` (paper eqs. (1) and (2)).
    pub(crate) fn derivative<T: Scalar, I: InertiaOps<T>>(
        &self,
        env: &EnvSample,
        x: &BodyState<T>,
        rods: &RodState<T>,
        dipole_scale: T,
        inertia: &I,
    ) -> BodyState<T> {
        let r = dcm(&x.q);
        let b_body = mul_tf(&r, &env.b_orb_t.into());
        let mut torque = [T::from(0.0); 3];
        if self.torques.gravity_gradient {
            torque = gravity_gradient_body_n_m(env.mu_over_r3_s2, &r, inertia);
        }
        let mut dipole = [T::from(0.0); 3];
        if self.torques.magnet {
            dipole = self.dipole_body_a_m2.map(|m| dipole_scale * m);
        }
        if self.torques.hysteresis && !self.rods.is_empty() {
            let h = Self::h_body(&b_body);
            for (run, held) in self.rod_runs.iter().zip(&rods.held) {
                let a = &run.axis_body;
                let h_rod = h[0] * a[0] + h[1] * a[1] + h[2] * a[2];
                let held = (held, &rods.intervals_a_m[..]);
                let m = run_moment_a_m2(&self.rods, run, &rods.b_t, held, h_rod);
                dipole = [0, 1, 2].map(|i| dipole[i] + m * a[i]);
            }
        }
        let mt = dipole_body_n_m(&dipole, &b_body);
        let jw = inertia.j(&x.w_abs);
        let gyro = cross(&x.w_abs, &jw);
        let net = [0, 1, 2].map(|i| torque[i] + mt[i] - gyro[i]);
        // eq. (1): J dW/dt = M - W x J W
        let dw = inertia.j_inv(&net);
        // eq. (2): w_rel = W - A w_orb
        let rw = mul_tf(&r, &env.w_orb_rad_s.into());
        let w = [0, 1, 2].map(|i| x.w_abs[i] - rw[i]);
        BodyState {
            q: quaternion_rate(&x.q, &w),
            w_abs: dw,
        }
    }

    /// Plays every rod from its induction in `rods_t` to the field at the attitude `q` in the
    /// environment `env` (nothing when the rods' torque is off).
    pub(crate) fn advance_rods<T: Scalar>(&self, env: &EnvSample, q: &Q4<T>, rods_t: &mut [T]) {
        if !self.torques.hysteresis {
            return;
        }
        let h = Self::h_body(&mul_tf(&dcm(q), &env.b_orb_t.into()));
        for run in &self.rod_runs {
            let a = &run.axis_body;
            let h_rod = h[0] * a[0] + h[1] * a[1] + h[2] * a[2];
            for (rod, b) in self.rods[run.rods.clone()]
                .iter()
                .zip(&mut rods_t[run.rods.clone()])
            {
                *b = play(rod, *b, h_rod);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::jet::Jet;
    use nalgebra::{Matrix3, UnitQuaternion, Vector3};
    use proptest::prelude::*;

    const TORQUE_TOL_N_M: f64 = 1e-18; // round-off on torques of ~1e-7 N m

    fn rows(m: &Matrix3<f64>) -> [[f64; 3]; 3] {
        crate::frames::rows_of(m)
    }

    fn gg(mu_over_r3_s2: f64, dcm_orb_to_body: &Matrix3<f64>, j: &Matrix3<f64>) -> Vector3<f64> {
        let (j, inv) = (rows(j), rows(&j.try_inverse().expect("invertible")));
        let t = gravity_gradient_body_n_m(
            mu_over_r3_s2,
            &rows(dcm_orb_to_body),
            &FixedInertia { j: &j, inv: &inv },
        );
        Vector3::from(t)
    }

    #[test]
    fn gravity_gradient_vanishes_on_principal_axes_and_has_the_textbook_small_angle_value() {
        let w0 = 1.144e-3;
        let j = Matrix3::from_diagonal(&Vector3::new(0.06, 0.07, 0.01));
        assert!(gg(w0 * w0, &Matrix3::identity(), &j).norm() < TORQUE_TOL_N_M);
        // Roll by a small angle phi about Xo: torque about X is -3 w0^2 (J_y - J_z) phi (Wertz 17-50).
        let phi = 1e-3;
        let dcm = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), phi)
            .to_rotation_matrix()
            .inverse();
        let m = gg(w0 * w0, dcm.matrix(), &j);
        let expected_x = -3.0 * w0 * w0 * (0.07 - 0.01) * phi;
        assert!(
            (m.x - expected_x).abs() < 1e-6 * expected_x.abs(),
            "{m:?} vs {expected_x:e}"
        );
        assert!(m.yz().norm() < TORQUE_TOL_N_M);
    }

    #[test]
    fn gravity_gradient_is_perpendicular_to_the_radial_direction() {
        let j = Matrix3::new(
            0.06153, -0.00013, -0.00033, -0.00013, 0.06669, -0.00012, -0.00033, -0.00012, 0.01287,
        );
        let dcm = UnitQuaternion::from_euler_angles(0.3, -0.7, 1.9).to_rotation_matrix();
        let m = gg(1.3e-6, dcm.matrix(), &j);
        assert!(m.dot(&dcm.matrix().column(2)).abs() < TORQUE_TOL_N_M);
        assert!(m.norm() > 1e-9);
    }

    #[test]
    fn magnet_torque_turns_the_dipole_towards_the_field() {
        // m along Z, B along X: torque along +Y turns Z towards X.
        let t = dipole_body_n_m(&[0.0, 0.0, 2.2], &[3e-5, 0.0, 0.0]);
        assert!((Vector3::from(t) - Vector3::new(0.0, 6.6e-5, 0.0)).norm() < TORQUE_TOL_N_M);
    }

    #[test]
    fn the_rotation_matrix_is_nalgebras_for_any_norm() {
        let q = UnitQuaternion::from_euler_angles(0.3, -0.7, 1.9);
        let c = q.quaternion().coords; // (i, j, k, w)
        let m = dcm(&[c.w, c.x, c.y, c.z].map(|v| v * 3.0));
        let reference = crate::frames::dcm_of(&q);
        for (r, row) in m.iter().enumerate() {
            for (k, v) in row.iter().enumerate() {
                assert!((v - reference[(r, k)]).abs() < 1e-15, "{r} {k}");
            }
        }
    }

    fn equations() -> Equations {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let sc = Spacecraft::read_toml(&root.join("calib/tns0-2/spacecraft.toml")).unwrap();
        let rods = RodSet::from_spacecraft(&sc).unwrap();
        Equations::new(&sc, &rods, TorqueSwitches::default()).unwrap()
    }

    /// dx/dt of the equations at the state `x[..7]` with the inertia corrections `x[7..]`.
    fn dw(eq: &Equations, env: &EnvSample, rods: &[f64], x: &[f64; 9]) -> [f64; 7] {
        let s = BodyState {
            q: [x[0], x[1], x[2], x[3]],
            w_abs: [x[4], x[5], x[6]],
        };
        let j = FittedInertia::corrected(&eq.inertia_kg_m2, [x[7], x[8]]);
        let d = eq.derivative(env, &s, &eq.rod_state(rods.to_vec()), 1.0, &j);
        [
            d.q[0], d.q[1], d.q[2], d.q[3], d.w_abs[0], d.w_abs[1], d.w_abs[2],
        ]
    }

    proptest! {
        /// The simulator and the fit evaluate one implementation of the equations of motion: in jets
        /// its value part is its `f64` evaluation to the bit, with the rods on every branch of their
        /// loops, and the jets' derivatives are those of the `f64` function (central differences, or a
        /// one-sided one where a rod changes branch within the difference).
        #[test]
        fn jets_carry_the_f64_values_and_derivatives(
            e in proptest::array::uniform3(-1.5f64..1.5),
            w in proptest::array::uniform3(-0.2f64..0.2),
            c in proptest::array::uniform2(-0.05f64..0.05),
            b in proptest::array::uniform3(-4.0e-5f64..4.0e-5),
            rods_t in proptest::collection::vec(-0.6f64..0.6, 24),
        ) {
            let eq = equations();
            let env = EnvSample::circular(1.13e-3, Vector3::from(b));
            let q = UnitQuaternion::from_euler_angles(e[0], e[1], e[2]);
            let qq = q.quaternion();
            let x = [qq.w, qq.i, qq.j, qq.k, w[0], w[1], w[2], c[0], c[1]];
            let f = dw(&eq, &env, &rods_t, &x);
            let v = |i: usize| Jet::<9>::variable(x[i], i);
            let s = BodyState { q: [v(0), v(1), v(2), v(3)], w_abs: [v(4), v(5), v(6)] };
            let jet_rods: Vec<Jet<9>> = rods_t.iter().map(|&r| Jet::constant(r)).collect();
            let j = FittedInertia::corrected(&eq.inertia_kg_m2, [v(7), v(8)]);
            let jet_rods = eq.rod_state(jet_rods);
            let d = eq.derivative(&env, &s, &jet_rods, Jet::constant(1.0), &j);
            let jets = [d.q[0], d.q[1], d.q[2], d.q[3], d.w_abs[0], d.w_abs[1], d.w_abs[2]];
            for (k, (a, b)) in jets.iter().zip(&f).enumerate() {
                prop_assert_eq!(a.re.to_bits(), b.to_bits(), "component {}", k);
            }
            // round-off of the differences: a few epsilon of the largest component over h
            let f_max = f.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            for i in 0..9 {
                let h = 1e-6;
                let (mut up, mut down) = (x, x);
                up[i] += h;
                down[i] -= h;
                let (fu, fd) = (dw(&eq, &env, &rods_t, &up), dw(&eq, &env, &rods_t, &down));
                for k in 0..7 {
                    let central = (fu[k] - fd[k]) / (2.0 * h);
                    let one_sided = [(fu[k] - f[k]) / h, (f[k] - fd[k]) / h];
                    let tol = 1e-6 * central.abs() + 1e-8 * f_max;
                    // a rod's kink inside the difference: one side is the jet's branch
                    let agrees = |fd: f64| (jets[k].eps[i] - fd).abs() <= tol;
                    prop_assert!(agrees(central) || one_sided.iter().any(|&s| agrees(s)),
                        "d{} / dx{}: jet {:e}, central {:e}", k, i, jets[k].eps[i], central);
                }
            }
        }
    }
}
