//! The Jacobian of [`super::FitProblem`]: the motion columns by forward-mode AD through the
//! integration (two halves of the directions propagated in parallel), the time offset, Sun and
//! calibration columns in closed form; the least squares' normal equations accumulated block by
//! block without forming it; and the attitude sensitivities from the same propagation of jets.

use argmin::core::{Error, Operator};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use std::sync::Arc;

use super::{Block, FitProblem, Kind, LOWER, qmul};
use crate::attitude::Result;
use crate::attitude::model::{Scalar, Trajectory};
use crate::calibrate::lm::{Normal, NormalEquations};
use crate::dynamics::jet::Jet;

impl FitProblem<'_> {
    /// The motion with its derivatives with respect to the motion parameters `first..first + P`
    /// (the others held fixed).
    fn dual_trajectory_of<const P: usize>(
        &self,
        theta: &DVector<f64>,
        first: usize,
    ) -> Result<Trajectory<Jet<P>>> {
        let p: Vec<Jet<P>> = (0..self.layout.n_dyn())
            .map(|i| {
                if (first..first + P).contains(&i) {
                    Jet::variable(theta[i], i - first)
                } else {
                    Jet::constant(theta[i])
                }
            })
            .collect();
        self.trajectory(&p)
    }

    /// The motion with its derivatives with respect to all the motion parameters: the first
    /// three directions and the others, in two propagations run in parallel (the integration is
    /// sequential in time, the derivative directions are not).
    fn dual_motion(&self, theta: &DVector<f64>) -> Result<DualMotion> {
        let (left, right) = rayon::join(
            || self.dual_trajectory_of::<3>(theta, 0),
            || match self.layout.n_dyn() - 3 {
                3 => self.dual_trajectory_of::<3>(theta, 3).map(Right::P3),
                4 => self.dual_trajectory_of::<4>(theta, 3).map(Right::P4),
                5 => self.dual_trajectory_of::<5>(theta, 3).map(Right::P5),
                _ => self.dual_trajectory_of::<6>(theta, 3).map(Right::P6),
            },
        );
        Ok(DualMotion {
            left: left?,
            right: right?,
        })
    }

    /// The normal equations at the parameters are expected next: the motion is propagated once
    /// with its derivatives, its value part cached as the `f64` motion the residuals use (the
    /// same to the bit) and the derivatives kept for the normal equations. A failed propagation
    /// caches nothing: the residuals then report it.
    pub fn expect_normal_equations(&self, theta: &DVector<f64>) {
        let key = self.motion_key(theta);
        if super::locked(&self.cache.derivatives)
            .as_ref()
            .is_some_and(|(k, _)| *k == key)
        {
            return;
        }
        // a rejected trial's derivatives are not needed: not held beside the new ones
        *super::locked(&self.cache.derivatives) = None;
        let Ok(dual) = self.dual_motion(theta) else {
            return;
        };
        *super::locked(&self.cache.values) = Some((key.clone(), Arc::new(dual.values())));
        *super::locked(&self.cache.derivatives) = Some((key, dual));
    }

    /// The motion with its derivatives at the parameters: the expected one, taken from the
    /// cache (the normal equations use it once), else propagated.
    fn take_dual_motion(&self, theta: &DVector<f64>) -> Result<DualMotion> {
        let key = self.motion_key(theta);
        let mut cached = super::locked(&self.cache.derivatives);
        match cached.take() {
            Some((k, dual)) if k == key => Ok(dual),
            other => {
                *cached = other;
                drop(cached);
                self.dual_motion(theta)
            }
        }
    }

    /// Columns `first..first + P` of the Jacobian (motion parameters) for the given blocks from
    /// the motion `traj` with the derivatives with respect to them, and the same columns of the
    /// attitude sensitivities when asked ([`Sensitivities`]).
    fn motion_columns<const P: usize>(
        &self,
        traj: &Trajectory<Jet<P>>,
        theta: &DVector<f64>,
        blocks: &[Block],
        sensitivities: bool,
    ) -> (DMatrix<f64>, Option<Sensitivities>) {
        let dt = self.time_offset_s(theta);
        let (offsets, n_rows) = Self::row_offsets(blocks);
        let mut jac = DMatrix::zeros(n_rows, P);
        for (b, &o) in blocks.iter().zip(&offsets) {
            let f = self.loss_factor(b.r.norm());
            let sigma = self.target(b.k, b.kind).1;
            let pred = self.predicted(traj, b.k, b.kind, dt).0;
            // on the stack: this runs for every block of every Jacobian
            let d = nalgebra::SMatrix::<f64, 3, P>::from_fn(|row, col| pred[row].eps[col]);
            let rows = -(b.white * d) * (f / sigma);
            jac.view_mut((o, 0), (b.rows, P))
                .copy_from(&rows.rows(0, b.rows));
        }
        (jac, sensitivities.then(|| Sensitivities::of(traj)))
    }

    /// The motion columns of the Jacobian (forward AD through the integration,
    /// [`Self::dual_motion`]), the two halves of the directions on the two cores, and the
    /// attitude sensitivities from the same propagations when asked.
    fn motion_jacobian(
        &self,
        theta: &DVector<f64>,
        blocks: &[Block],
        sensitivities: bool,
    ) -> Result<(DMatrix<f64>, Option<Sensitivities>)> {
        let dual = self.take_dual_motion(theta)?;
        let (left, right) = rayon::join(
            || self.motion_columns(&dual.left, theta, blocks, sensitivities),
            || match &dual.right {
                Right::P3(t) => self.motion_columns(t, theta, blocks, sensitivities),
                Right::P4(t) => self.motion_columns(t, theta, blocks, sensitivities),
                Right::P5(t) => self.motion_columns(t, theta, blocks, sensitivities),
                Right::P6(t) => self.motion_columns(t, theta, blocks, sensitivities),
            },
        );
        let ((left, sl), (right, sr)) = (left, right);
        let mut jac = DMatrix::zeros(left.nrows(), left.ncols() + right.ncols());
        jac.columns_mut(0, left.ncols()).copy_from(&left);
        jac.columns_mut(left.ncols(), right.ncols())
            .copy_from(&right);
        Ok((jac, sl.zip(sr).map(|(l, r)| l.beside(&r))))
    }

    /// The Jacobian of [`Self::residuals_with_count`] (the Huber factor held fixed): the motion
    /// columns by forward AD ([`Self::motion_jacobian`]), the others in closed form
    /// ([`Self::block_jacobian`]). The solver works on the normal equations; this formed Jacobian
    /// is what the tests check them and the AD against.
    #[cfg(test)]
    pub fn jacobian_matrix(&self, theta: &DVector<f64>) -> Result<DMatrix<f64>> {
        let traj = self.motion(theta)?;
        let blocks = self.blocks(theta, &traj);
        let (motion, _) = self.motion_jacobian(theta, &blocks, false)?;
        let closed = self.closed_form(theta, &traj);
        let (offsets, n_rows) = Self::row_offsets(&blocks);
        let mut jac = DMatrix::zeros(n_rows, self.layout.n());
        let mut rows = DMatrix::zeros(3, self.layout.n());
        for (b, &i) in blocks.iter().zip(&offsets) {
            self.block_jacobian(b, &motion, i, &closed, &mut rows);
            jac.rows_mut(i, b.rows).copy_from(&rows.rows(0, b.rows));
        }
        Ok(jac)
    }

    /// The normal equations at the parameters, where the residuals are `r` (the rows of
    /// [`Self::residuals_with_count`] first), accumulated block by block without forming the
    /// Jacobian; with the attitude sensitivities from the same propagation when asked.
    pub fn normal_equations_with(
        &self,
        theta: &DVector<f64>,
        r: &DVector<f64>,
        sensitivities: bool,
    ) -> Result<(Normal, Option<Sensitivities>)> {
        let traj = self.motion(theta)?;
        let blocks = self.blocks(theta, &traj);
        let (motion, sens) = self.motion_jacobian(theta, &blocks, sensitivities)?;
        let closed = self.closed_form(theta, &traj);
        let (offsets, _) = Self::row_offsets(&blocks);
        // the two halves of the blocks accumulated on the two cores, then summed
        let n = self.layout.n();
        let half = blocks.len() / 2;
        let accumulate = |range: std::ops::Range<usize>| {
            let mut normal = Normal::zeros(n);
            let (mut rows, mut nz) = (DMatrix::zeros(3, n), Vec::with_capacity(n));
            for (b, &i) in blocks[range.clone()].iter().zip(&offsets[range]) {
                self.block_jacobian(b, &motion, i, &closed, &mut rows);
                normal.add_rows(&rows.rows(0, b.rows), &r.rows(i, b.rows), &mut nz);
            }
            normal
        };
        let (low, high) = rayon::join(|| accumulate(0..half), || accumulate(half..blocks.len()));
        let normal = low.plus(high).finish();
        Ok((normal, sens))
    }

    /// What the closed-form columns of every block need at the parameters.
    fn closed_form(&self, theta: &DVector<f64>, traj: &Trajectory<f64>) -> ClosedForm {
        let (bias, l) = self.calibration_of(theta);
        let k = (Matrix3::identity() + l) * self.c0;
        let k_inv = k
            .try_inverse()
            .unwrap_or_else(|| Matrix3::from_element(f64::NAN));
        ClosedForm {
            bias,
            k,
            k_inv,
            d_t: self.calibration.dcm_body_to_mag.transpose(),
            sun_bias_dp: self.bias_sensitivities(theta, traj),
        }
    }

    /// The Jacobian rows of block `b` (its first row `i` of the residuals) into the first
    /// `b.rows` rows of `out` (3 x n): the motion columns from `motion` (the motion Jacobian of
    /// every row), the time offset, Sun and calibration columns in closed form.
    fn block_jacobian(
        &self,
        b: &Block,
        motion: &DMatrix<f64>,
        i: usize,
        closed: &ClosedForm,
        out: &mut DMatrix<f64>,
    ) {
        out.fill(0.0);
        let nd = motion.ncols();
        out.view_mut((0, 0), (b.rows, nd))
            .copy_from(&motion.view((i, 0), (b.rows, nd)));
        let f = self.loss_factor(b.r.norm());
        if let Some(c) = self.layout.time_offset_index() {
            out.view_mut((0, c), (b.rows, 1))
                .copy_from(&(-b.p_dot * f).rows(0, b.rows));
        }
        let sensitivity = closed
            .sun_bias_dp
            .get(b.k - self.start)
            .and_then(Option::as_ref);
        self.sun_columns(b, 0, f, sensitivity, out);
        let (Kind::Vector { sigma_nt }, Some(meas)) = (b.kind, self.input.reading(b.k)) else {
            return;
        };
        let o = self.layout.n_dyn();
        let g = f / sigma_nt;
        // Whitened: r = (B_meas - b - K^-1 D p) / sigma, so d/db = -I / sigma and, with
        // v = K^-1 D p, d/dl_rc = K^-1 e_r (C0 v)_c / sigma (dK^-1 = -K^-1 dK K^-1).
        // Surrogate: r = (D^T K (B_meas - b) - p) / sigma.
        let (d_bias, cols, u) = if self.whiten {
            let v = meas - closed.bias - b.r * sigma_nt;
            (-Matrix3::identity(), closed.k_inv, self.c0 * v)
        } else {
            (
                -(closed.d_t * closed.k),
                closed.d_t,
                self.c0 * (meas - closed.bias),
            )
        };
        out.view_mut((0, o), (3, 3)).copy_from(&(d_bias * g));
        for (m, &(r, c)) in LOWER.iter().enumerate() {
            let col: Vector3<f64> = cols.column(r) * (u[c] * g);
            out.view_mut((0, o + 3 + m), (3, 1)).copy_from(&col);
        }
    }
}

/// The motion with its derivatives with respect to the motion parameters: the first three
/// directions (`left`) and the others (`right`, three to six).
#[derive(Debug)]
pub(in crate::attitude) struct DualMotion {
    left: Trajectory<Jet<3>>,
    right: Right,
}

#[derive(Debug)]
enum Right {
    P3(Trajectory<Jet<3>>),
    P4(Trajectory<Jet<4>>),
    P5(Trajectory<Jet<5>>),
    P6(Trajectory<Jet<6>>),
}

impl DualMotion {
    /// The value part: the `f64` motion (to the bit, the jets' values being computed as `f64`s).
    fn values(&self) -> Trajectory<f64> {
        let re = |q: &[Jet<3>]| -> Vec<f64> { q.iter().map(|c| c.re).collect() };
        Trajectory {
            q_orb_to_body: self
                .left
                .q_orb_to_body
                .iter()
                .map(|q| q.map(|c| c.re))
                .collect(),
            w_rel_body_rad_s: self
                .left
                .w_rel_body_rad_s
                .iter()
                .map(|w| w.map(|c| c.re))
                .collect(),
            rods_end_t: re(&self.left.rods_end_t),
        }
    }
}

/// The parts of the closed-form Jacobian columns shared by the blocks at one point.
struct ClosedForm {
    /// Calibration bias, nT.
    bias: Vector3<f64>,
    /// The correction `K = (I + L) C0` and its inverse.
    k: Matrix3<f64>,
    k_inv: Matrix3<f64>,
    /// `D^T`, sensor to body axes.
    d_t: Matrix3<f64>,
    /// Per sample, [`FitProblem::bias_sensitivities`].
    sun_bias_dp: Vec<Option<Matrix3<f64>>>,
}

/// The sensitivities of the fitted attitude to the motion parameters.
#[derive(Debug, Clone)]
pub struct Sensitivities {
    /// Per sample `start..end`: 3 x n_dyn derivative of the small attitude error (rotation
    /// vector, body axes).
    pub attitude: Vec<DMatrix<f64>>,
    /// The gradient (1 x n_dyn, rad/s) of the mean relative rate norm over the arc.
    pub rate: DMatrix<f64>,
}

impl Sensitivities {
    /// The sensitivities to the directions a propagation of jets carries.
    fn of<const P: usize>(traj: &Trajectory<Jet<P>>) -> Self {
        let attitude = traj
            .q_orb_to_body
            .iter()
            .map(|q| {
                let re = q.map(|c| c.re);
                let conj = [re[0], -re[1], -re[2], -re[3]];
                let d: Vec<_> = q.iter().map(|c| c.eps).collect();
                DMatrix::from_fn(3, P, |r, j| {
                    let dq = [d[0][j], d[1][j], d[2][j], d[3][j]];
                    2.0 * qmul(&dq, &conj)[r + 1]
                })
            })
            .collect();
        let n = traj.w_rel_body_rad_s.len().max(1) as f64;
        let mut rate = DMatrix::zeros(1, P);
        for w in &traj.w_rel_body_rad_s {
            let norm = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
            if norm.re > 0.0 {
                let d = norm.eps;
                for j in 0..P {
                    rate[(0, j)] += d[j] / n;
                }
            }
        }
        Self { attitude, rate }
    }

    /// These sensitivities (to the first directions) beside `other` (to the next ones).
    fn beside(&self, other: &Self) -> Self {
        let join = |a: &DMatrix<f64>, b: &DMatrix<f64>| {
            let mut m = DMatrix::zeros(a.nrows(), a.ncols() + b.ncols());
            m.columns_mut(0, a.ncols()).copy_from(a);
            m.columns_mut(a.ncols(), b.ncols()).copy_from(b);
            m
        };
        Self {
            attitude: self
                .attitude
                .iter()
                .zip(&other.attitude)
                .map(|(a, b)| join(a, b))
                .collect(),
            rate: join(&self.rate, &other.rate),
        }
    }
}

impl Operator for FitProblem<'_> {
    type Param = DVector<f64>;
    type Output = DVector<f64>;
    fn apply(&self, theta: &DVector<f64>) -> std::result::Result<DVector<f64>, Error> {
        Ok(self.residuals_with_count(theta)?.0)
    }
}

impl NormalEquations for FitProblem<'_> {
    fn expect_normal_equations(&self, theta: &DVector<f64>) {
        FitProblem::expect_normal_equations(self, theta);
    }

    fn normal_equations(
        &self,
        theta: &DVector<f64>,
        r: &DVector<f64>,
    ) -> std::result::Result<Normal, Error> {
        Ok(self.normal_equations_with(theta, r, false)?.0)
    }
}
