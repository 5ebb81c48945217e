//! The least-squares problem of one arc: parameters, residuals (paper eq. (6), the joint-calibration
//! vector residual, the Sun term, the Huber loss) and their Jacobian by forward-mode AD.
//!
//! # Parameters
//! `theta = [delta (3), w_rel0 (3), (dipole scale - 1), (c_x, c_y), (bias correction (3), L (6)),
//! (dt)]`, `c_x`, `c_y` the relative corrections of J_xx and J_yy:
//! `q0 = normalise(1, delta / 2) * q_ref` (a smooth chart around a reference attitude, valid for turns
//! under 180 deg), `w_rel0` in rad/s, body axes; the calibrated body field is
//! `D^T (I + L) C0 (B_meas - b0 - db)` with `L` lower triangular (rows l00; l10 l11; l20 l21 l22);
//! then the telemetry time offset `dt` (s, the true time of a sample minus its stamp) when fitted.
//!
//! # Weighting of the joint residual
//! The sensor's white noise is in the raw reading; in body axes the calibrated field carries it as
//! `D^T K n` with `K = (I + L) C0`, so the body-axes difference over a fixed sigma has a noise term
//! that shrinks with K. The search uses it (a smooth surrogate); the final estimate whitens it,
//! `r = K^-1 D (calibrated - predicted) / sigma = (B_meas - b - K^-1 D p) / sigma`, the
//! maximum-likelihood cost ([`FitProblem::whiten`]).
//!
//! # Time offset
//! A sample stamped t_k was taken at t_k + dt; its prediction is the motion's there, to second
//! order: `p(t_k + dt) = p + dt p' + dt^2 / 2 p''` for `p = A v_orb` (the field, its direction or
//! the Sun), `p' = -w_rel x p + A dv_orb/dt` from the motion (`dv_orb/dt` by central differences
//! of the environment at the samples) and `p''` by central differences of `p'` between the
//! neighbouring samples. Valid while |w_rel| |dt| is well under a radian and the sampling resolves
//! the motion (the first order alone biased a 3 s offset on the steady pass by 11 %: its
//! oscillation's curvature).

use nalgebra::{DVector, Matrix3, Vector3};
use std::sync::{Arc, Mutex};

use super::model::{FitDynamics, Q4, Rates, Scalar, Start, Trajectory, V3};
use super::{AttitudeInput, MagCalibration, Result};

/// Which unknowns are fitted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Layout {
    /// Magnet dipole scale.
    pub dipole: bool,
    /// Bias and matrix refinement.
    pub calib: bool,
    /// Telemetry time offset.
    pub time_offset: bool,
    /// Relative corrections of the x and y principal moments (J_zz held).
    pub inertia: bool,
    /// Photodiodes with a fitted offset of their Sun projection (0: none; else one per photodiode
    /// of `AttitudeInput::sun_offset_sigmas`, each with its Gaussian prior).
    pub sun_offsets: usize,
    /// The bias of the photodiodes' Sun in orbital axes (3, with a Gaussian prior of
    /// `AttitudeInput::sun_bias_sigma`), after the offsets.
    pub sun_bias: bool,
}

impl Layout {
    /// The attitude and rate only.
    pub const MOTION: Self = Self {
        dipole: false,
        calib: false,
        time_offset: false,
        inertia: false,
        sun_offsets: 0,
        sun_bias: false,
    };
    /// Parameters that drive the motion.
    pub fn n_dyn(&self) -> usize {
        6 + usize::from(self.dipole) + 2 * usize::from(self.inertia)
    }
    /// Index of the two inertia corrections, when fitted.
    pub fn inertia_index(&self) -> Option<usize> {
        self.inertia.then(|| 6 + usize::from(self.dipole))
    }
    /// Index of the time offset, when fitted.
    pub fn time_offset_index(&self) -> Option<usize> {
        self.time_offset
            .then(|| self.n_dyn() + if self.calib { 9 } else { 0 })
    }
    /// Index of the first photodiode offset, when fitted.
    pub fn sun_offset_index(&self) -> Option<usize> {
        (self.sun_offsets > 0)
            .then(|| self.n_dyn() + if self.calib { 9 } else { 0 } + usize::from(self.time_offset))
    }
    /// Index of the Sun bias (three, orbital axes), when fitted.
    pub fn sun_bias_index(&self) -> Option<usize> {
        self.sun_bias.then(|| self.n() - 3)
    }
    /// All parameters.
    pub fn n(&self) -> usize {
        self.n_dyn()
            + if self.calib { 9 } else { 0 }
            + usize::from(self.time_offset)
            + self.sun_offsets
            + if self.sun_bias { 3 } else { 0 }
    }
}

mod blocks;
use blocks::{Block, Kind};
mod halves;
mod jacobian;
pub(super) use jacobian::Sensitivities;
mod sun;
mod time_offset;

/// Indices of the lower triangle, in parameter order.
pub const LOWER: [(usize, usize); 6] = [(0, 0), (1, 0), (1, 1), (2, 0), (2, 1), (2, 2)];

/// One arc of the fit.
#[derive(Debug, Clone)]
pub struct FitProblem<'a> {
    pub input: &'a AttitudeInput,
    pub dynamics: &'a FitDynamics,
    pub calibration: &'a MagCalibration,
    pub c0: Matrix3<f64>,
    pub q_ref: Q4<f64>,
    pub layout: Layout,
    /// Samples `start..end`; the state is estimated at `start`.
    pub start: usize,
    pub end: usize,
    pub offsets_s: &'a [f64],
    pub h_max_s: f64,
    pub huber: f64,
    /// Weigh the joint vector residual in the sensor's axes, `K^-1 D (calibrated - predicted)`
    /// (the maximum-likelihood cost, module docs); false: in body axes with the sensor's sigma,
    /// the search's surrogate, which favours refinements that shrink the correction.
    pub whiten: bool,
    /// Rod inductions at `start`, T (None: demagnetised and brought onto their loops there).
    pub rods0_t: Option<&'a [f64]>,
    /// The last motion propagated in `f64` ([`Self::motion`]); a clone starts empty.
    pub cache: MotionCache,
}

/// What determines a propagated motion besides the problem's fixed parts: the motion parameters,
/// the chart's reference attitude and the samples (compared to the bit).
#[derive(Debug, Clone, PartialEq)]
struct MotionKey {
    theta_dyn: Vec<u64>,
    q_ref: [u64; 4],
    samples: (usize, usize),
}

/// The last motion a problem propagated in `f64` ([`FitProblem::motion`]), so that the residual,
/// the Jacobian and the statistics at one point share one propagation (the least squares evaluates
/// the residual at a trial point, then, once it is accepted, the Jacobian there); and the motion
/// with its derivatives propagated ahead of the residuals when the Jacobian is expected to follow
/// ([`FitProblem::expect_normal_equations`]: its value part is the `f64` motion, to the bit).
/// Cloning gives an empty cache: a clone may change the chart (`q_ref`).
#[derive(Debug, Default)]
pub struct MotionCache {
    values: Mutex<Option<(MotionKey, Arc<Trajectory<f64>>)>>,
    derivatives: Mutex<Option<(MotionKey, jacobian::DualMotion)>>,
}

impl Clone for MotionCache {
    fn clone(&self) -> Self {
        Self::default()
    }
}

fn locked<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

fn v3(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

/// Hamilton product of a generic and an f64 quaternion.
fn qmul<T: Scalar>(p: &Q4<T>, q: &Q4<f64>) -> Q4<T> {
    let [pw, px, py, pz] = *p;
    let [qw, qx, qy, qz] = *q;
    [
        pw * qw - px * qx - py * qy - pz * qz,
        pw * qx + px * qw + py * qz - pz * qy,
        pw * qy - px * qz + py * qw + pz * qx,
        pw * qz + px * qy - py * qx + pz * qw,
    ]
}

impl FitProblem<'_> {
    /// `q0` of the parameters `delta`.
    pub fn q0<T: Scalar>(&self, delta: &[T]) -> Q4<T> {
        let d = [T::from(1.0), delta[0] * 0.5, delta[1] * 0.5, delta[2] * 0.5];
        let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2] + d[3] * d[3]).sqrt();
        qmul(&d.map(|c| c / n), &self.q_ref)
    }

    /// Predicted motion at samples `start..end` from the motion parameters.
    pub fn trajectory<T: Scalar>(&self, p: &[T]) -> Result<Trajectory<T>> {
        self.trajectory_with(p, Rates::Keep)
    }

    /// [`Self::trajectory`], the rates kept or handed on as `rates` says.
    pub(super) fn trajectory_with<T: Scalar>(
        &self,
        p: &[T],
        rates: Rates<'_, T>,
    ) -> Result<Trajectory<T>> {
        let dipole_scale = if self.layout.dipole {
            p[6] + 1.0
        } else {
            T::from(1.0)
        };
        let inertia = self.layout.inertia_index().map(|i| [p[i], p[i + 1]]);
        let start = Start {
            q0: self.q0(&p[0..3]),
            w_rel0_body_rad_s: [p[3], p[4], p[5]],
            dipole_scale,
            rods0_t: self.rods0_t,
            t0_s: self.offsets_s[self.start],
        };
        let t_out_s = &self.offsets_s[self.start..self.end];
        (self.dynamics).propagate_from(
            &self.input.table,
            start,
            inertia,
            t_out_s,
            self.h_max_s,
            rates,
        )
    }

    /// What the motion at the parameters depends on.
    fn motion_key(&self, theta: &DVector<f64>) -> MotionKey {
        MotionKey {
            theta_dyn: theta.as_slice()[..self.layout.n_dyn()]
                .iter()
                .map(|v| v.to_bits())
                .collect(),
            q_ref: self.q_ref.map(f64::to_bits),
            samples: (self.start, self.end),
        }
    }

    /// The predicted motion in `f64` at the parameters, from the cache when it holds this point.
    pub fn motion(&self, theta: &DVector<f64>) -> Result<Arc<Trajectory<f64>>> {
        let key = self.motion_key(theta);
        if let Some((k, traj)) = locked(&self.cache.values).as_ref()
            && *k == key
        {
            return Ok(Arc::clone(traj));
        }
        let traj = Arc::new(self.trajectory(&theta.as_slice()[..self.layout.n_dyn()])?);
        *locked(&self.cache.values) = Some((key, Arc::clone(&traj)));
        Ok(traj)
    }

    /// Calibrated body field of sample k, nT.
    pub fn calibrated_body_nt(&self, theta: &DVector<f64>, k: usize) -> Option<Vector3<f64>> {
        let meas = self.input.reading(k)?;
        let (bias, l) = self.calibration_of(theta);
        Some(
            self.calibration.dcm_body_to_mag.transpose()
                * (Matrix3::identity() + l)
                * self.c0
                * (meas - bias),
        )
    }

    /// The time offset of the parameters, s (0 when not fitted).
    pub fn time_offset_s(&self, theta: &DVector<f64>) -> f64 {
        self.layout.time_offset_index().map_or(0.0, |i| theta[i])
    }

    /// Bias and refinement of the parameters.
    pub fn calibration_of(&self, theta: &DVector<f64>) -> (Vector3<f64>, Matrix3<f64>) {
        let mut l = Matrix3::zeros();
        let mut bias = self.calibration.bias_nt;
        if self.layout.calib {
            let o = self.layout.n_dyn();
            bias += Vector3::new(theta[o], theta[o + 1], theta[o + 2]);
            for (i, &(r, c)) in LOWER.iter().enumerate() {
                l[(r, c)] = theta[o + 3 + i];
            }
        }
        (bias, l)
    }

    /// The whitening of the vector residual, `K^-1 D` with `K = (I + L) C0` (module docs): maps
    /// calibrated minus predicted body field to raw reading minus predicted raw reading, whose
    /// noise is the sensor's white noise whatever the calibration.
    fn whitening(&self, theta: &DVector<f64>) -> Matrix3<f64> {
        let (_, l) = self.calibration_of(theta);
        ((Matrix3::identity() + l) * self.c0)
            .try_inverse()
            .map_or_else(
                || Matrix3::from_element(f64::NAN),
                |k_inv| k_inv * self.calibration.dcm_body_to_mag,
            )
    }

    /// Measured residual components of the samples `start..end` (a photodiode bound is not one):
    /// the count behind the degrees of freedom.
    pub fn measured_components(&self) -> usize {
        (self.start..self.end)
            .map(|k| self.input.residual_components(k))
            .sum::<usize>()
            + self.layout.sun_offsets
            + if self.layout.sun_bias { 3 } else { 0 }
    }

    /// Huber factor sqrt(rho(e)) / e of a residual of norm e (sigmas).
    fn loss_factor(&self, e: f64) -> f64 {
        if self.huber <= 0.0 || e <= self.huber {
            1.0
        } else {
            (2.0 * self.huber / e - self.huber * self.huber / (e * e)).sqrt()
        }
    }

    /// Residuals after the loss, and the number of down-weighted samples.
    pub fn residuals_with_count(&self, theta: &DVector<f64>) -> Result<(DVector<f64>, usize)> {
        let traj = self.motion(theta)?;
        let (blocks, rows) = self.block_counts(theta);
        let mut r = DVector::zeros(rows);
        let mut down = 0;
        self.each_block(theta, &traj, 0..blocks, |b, o| {
            let f = self.loss_factor(b.r.norm());
            down += usize::from(f < 1.0);
            r.rows_mut(o, b.rows).copy_from(&(b.r * f).rows(0, b.rows));
        });
        Ok((r, down))
    }

    /// Raw residual angles of the magnetometer (deg) and of the Sun (deg) per used sample: a Sun
    /// direction's angle, a lit photodiode's incidence-angle residual (signed).
    pub fn residual_angles_deg(&self, theta: &DVector<f64>) -> Result<(Vec<f64>, Vec<f64>)> {
        let traj = self.motion(theta)?;
        let dt = self.time_offset_s(theta);
        let offsets = self.sun_offsets(theta);
        let bias = self.sun_bias_orb(theta);
        let (mut mag, mut sun) = (vec![], vec![]);
        for k in self.start..self.end {
            if let Some(b) = self.calibrated_body_nt(theta, k) {
                let pred = self
                    .predicted(&traj, k, Kind::Vector { sigma_nt: 1.0 }, dt)
                    .0;
                mag.push(b.angle(&vec3(&pred)).to_degrees());
            }
            if let Some(Some(s)) = self.input.sun_body.get(k) {
                let pred = self.predicted(&traj, k, Kind::Sun { sigma_rad: 1.0 }, dt).0;
                sun.push(s.sun_body_unit.angle(&vec3(&pred)).to_degrees());
            }
            let equations = self.input.photodiode_equations(k);
            if !equations.is_empty() {
                let kind = Kind::Photodiode {
                    sigma: 1.0,
                    offset: None,
                    bias_orb: v3(&bias),
                };
                let pred = vec3(&self.predicted(&traj, k, kind, dt).0);
                sun.extend(equations.iter().filter_map(|e| {
                    let n_dot_s = self.input.sun_normal(e).dot(&pred);
                    e.incidence_residual_deg(n_dot_s, &offsets)
                }));
            }
        }
        Ok((mag, sun))
    }
}

/// The `q_orb_to_body` of a propagated state's Hamilton components, normalised.
pub fn unit_of(q: &Q4<f64>) -> nalgebra::UnitQuaternion<f64> {
    nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[0], q[1], q[2], q[3]))
}

/// Hamilton components of a unit quaternion.
pub fn hamilton_of(q: &nalgebra::UnitQuaternion<f64>) -> Q4<f64> {
    let c = q.quaternion();
    [c.w, c.i, c.j, c.k]
}

/// V3 of an f64 array.
pub fn vec3(v: &V3<f64>) -> Vector3<f64> {
    Vector3::new(v[0], v[1], v[2])
}
