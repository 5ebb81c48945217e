//! The Jacobian of [`super::FitProblem`]: the motion columns by forward-mode AD through the
//! integration (two halves of the directions propagated in parallel), the time offset, Sun and
//! calibration columns in closed form; the least squares' normal equations accumulated block by
//! block without forming it; and the attitude sensitivities from the same propagation of jets.

use argmin::core::{Error, Operator};
use nalgebra::{DMatrix, DVector, Matrix3, SMatrix, Vector3};
use std::sync::Arc;

use super::{Block, FitProblem, Kind, LOWER, qmul};
use crate::attitude::Result;
use crate::attitude::model::{Q4, Trajectory};
use crate::calibrate::lm::{Normal, NormalEquations};
use crate::dynamics::jet::Jet;

impl FitProblem<'_> {
    /// The motion with its derivatives with respect to all the motion parameters: the first
    /// three directions and the others, in two propagations run in parallel (the integration is
    /// sequential in time, the derivative directions are not); with its value part, the `f64`
    /// motion, when asked. The rates' jets are kept only at a time offset, where the predictions
    /// use them: a long pass's are not held (their gradient is taken as they come out).
    fn dual_motion(
        &self,
        theta: &DVector<f64>,
        values: bool,
    ) -> Result<(DualMotion, Option<Trajectory<f64>>)> {
        let keep = self.layout.time_offset;
        let row = |m: &[f64]| DMatrix::from_row_slice(1, m.len(), m);
        let (left, right) = rayon::join(
            || self.dual_half::<3>(theta, 0, keep, values),
            || match self.layout.n_dyn() - 3 {
                3 => (self.dual_half::<3>(theta, 3, keep, false))
                    .map(|h| (row(h.rate.as_slice()), Right::P3(h.traj))),
                4 => (self.dual_half::<4>(theta, 3, keep, false))
                    .map(|h| (row(h.rate.as_slice()), Right::P4(h.traj))),
                5 => (self.dual_half::<5>(theta, 3, keep, false))
                    .map(|h| (row(h.rate.as_slice()), Right::P5(h.traj))),
                _ => (self.dual_half::<6>(theta, 3, keep, false))
                    .map(|h| (row(h.rate.as_slice()), Right::P6(h.traj))),
            },
        );
        let (left, (right_rate, right)) = (left?, right?);
        let mut rate = DMatrix::zeros(1, 3 + right_rate.ncols());
        rate.columns_mut(0, 3).copy_from(&left.rate);
        rate.columns_mut(3, right_rate.ncols())
            .copy_from(&right_rate);
        let traj = left.traj;
        let values = values.then(|| Trajectory {
            q_orb_to_body: traj.q_orb_to_body.iter().map(|q| q.map(|c| c.re)).collect(),
            w_rel_body_rad_s: left.w_values,
            rods_end_t: traj.rods_end_t.iter().map(|c| c.re).collect(),
        });
        let dual = DualMotion {
            left: traj,
            right,
            rate,
        };
        Ok((dual, values))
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
        // a rejected trial's motion is not needed: not held beside the new one
        *super::locked(&self.cache.derivatives) = None;
        *super::locked(&self.cache.values) = None;
        let Ok((dual, Some(values))) = self.dual_motion(theta, true) else {
            return;
        };
        *super::locked(&self.cache.values) = Some((key.clone(), Arc::new(values)));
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
                Ok(self.dual_motion(theta, false)?.0)
            }
        }
    }

    /// The motion columns of block `b`'s Jacobian rows, `first..first + P`, into `out` from the
    /// motion `traj` with the derivatives with respect to them.
    fn motion_rows<const P: usize>(
        &self,
        traj: &Trajectory<Jet<P>>,
        b: &Block,
        dt: f64,
        first: usize,
        out: &mut DMatrix<f64>,
    ) {
        let f = self.loss_factor(b.r.norm());
        let sigma = self.target(b.k, b.kind).1;
        let pred = self.predicted(traj, b.k, b.kind, dt).0;
        // on the stack: this runs for every block of every Jacobian
        let d = nalgebra::SMatrix::<f64, 3, P>::from_fn(|row, col| pred[row].eps[col]);
        let rows = -(b.white * d) * (f / sigma);
        out.view_mut((0, first), (b.rows, P))
            .copy_from(&rows.rows(0, b.rows));
    }

    /// Visits the blocks `range` ([`Self::each_block`]) with their first residual row and their
    /// Jacobian rows (the first `b.rows` of a 3 x n matrix): the motion columns from `dual`, the
    /// motion with its derivatives at the parameters, the others in closed form.
    fn each_jacobian_block(
        &self,
        theta: &DVector<f64>,
        traj: &Trajectory<f64>,
        dual: &DualMotion,
        range: std::ops::Range<usize>,
        mut visit: impl FnMut(&Block, usize, &DMatrix<f64>),
    ) {
        let closed = self.closed_form(theta);
        let mut rows = DMatrix::zeros(3, self.layout.n());
        // the Sun bias's sensitivity is the sample's, shared by its blocks
        let mut bias: Option<(usize, Option<Matrix3<f64>>)> = None;
        self.each_block(theta, traj, range, |b, i| {
            if bias.as_ref().is_none_or(|(k, _)| *k != b.k) {
                bias = Some((b.k, self.bias_sensitivity(theta, traj, b.k)));
            }
            let sensitivity = bias.as_ref().and_then(|(_, m)| m.as_ref());
            self.block_jacobian(b, dual, &closed, sensitivity, &mut rows);
            visit(b, i, &rows);
        });
    }

    /// The Jacobian of [`Self::residuals_with_count`] (the Huber factor held fixed): the motion
    /// columns by forward AD ([`Self::dual_motion`]), the others in closed form
    /// ([`Self::block_jacobian`]). The solver works on the normal equations; this formed Jacobian
    /// is what the tests check them and the AD against.
    #[cfg(test)]
    pub fn jacobian_matrix(&self, theta: &DVector<f64>) -> Result<DMatrix<f64>> {
        let traj = self.motion(theta)?;
        let dual = self.take_dual_motion(theta)?;
        let (blocks, n_rows) = self.block_counts(theta);
        let mut jac = DMatrix::zeros(n_rows, self.layout.n());
        self.each_jacobian_block(theta, &traj, &dual, 0..blocks, |b, i, rows| {
            jac.rows_mut(i, b.rows).copy_from(&rows.rows(0, b.rows));
        });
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
        let dual = self.take_dual_motion(theta)?;
        let (blocks, _) = self.block_counts(theta);
        // the two halves of the blocks accumulated on the two cores, then summed
        let n = self.layout.n();
        let half = blocks / 2;
        let accumulate = |range: std::ops::Range<usize>| {
            let mut normal = Normal::zeros(n);
            let mut nz = Vec::with_capacity(n);
            self.each_jacobian_block(theta, &traj, &dual, range, |b, i, rows| {
                normal.add_rows(&rows.rows(0, b.rows), &r.rows(i, b.rows), &mut nz);
            });
            normal
        };
        let (low, high) = rayon::join(|| accumulate(0..half), || accumulate(half..blocks));
        let normal = low.plus(high).finish();
        Ok((normal, sensitivities.then_some(Sensitivities { dual })))
    }

    /// What the closed-form columns of every block need at the parameters.
    fn closed_form(&self, theta: &DVector<f64>) -> ClosedForm {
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
            dt: self.time_offset_s(theta),
        }
    }

    /// The Jacobian rows of block `b` into the first `b.rows` rows of `out` (3 x n): the motion
    /// columns from `dual`, the time offset, Sun and calibration columns in closed form;
    /// `sensitivity` the block's sample's [`Self::bias_sensitivity`].
    fn block_jacobian(
        &self,
        b: &Block,
        dual: &DualMotion,
        closed: &ClosedForm,
        sensitivity: Option<&Matrix3<f64>>,
        out: &mut DMatrix<f64>,
    ) {
        out.fill(0.0);
        self.motion_rows(&dual.left, b, closed.dt, 0, out);
        with_right!(&dual.right, t => self.motion_rows(t, b, closed.dt, 3, out));
        let f = self.loss_factor(b.r.norm());
        if let Some(c) = self.layout.time_offset_index() {
            out.view_mut((0, c), (b.rows, 1))
                .copy_from(&(-b.p_dot * f).rows(0, b.rows));
        }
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
    /// The gradient (1 x n_dyn, rad/s) of the mean relative rate norm over the arc.
    rate: DMatrix<f64>,
}

/// `$body` with `$t` the right half's trajectory, whatever its number of directions.
macro_rules! with_right {
    ($right:expr, $t:ident => $body:expr) => {
        match $right {
            Right::P3($t) => $body,
            Right::P4($t) => $body,
            Right::P5($t) => $body,
            Right::P6($t) => $body,
        }
    };
}
use with_right;

#[derive(Debug)]
enum Right {
    P3(Trajectory<Jet<3>>),
    P4(Trajectory<Jet<4>>),
    P5(Trajectory<Jet<5>>),
    P6(Trajectory<Jet<6>>),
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
    /// The time offset, s.
    dt: f64,
}

/// The sensitivities of the fitted attitude to the motion parameters, read from the motion's
/// derivatives at the minimum when asked (a long pass's are not all stored).
#[derive(Debug)]
pub struct Sensitivities {
    dual: DualMotion,
}

impl Sensitivities {
    /// The number of samples `start..end`.
    pub fn len(&self) -> usize {
        self.dual.left.q_orb_to_body.len()
    }

    /// Sample `start + i`: the 3 x n_dyn derivative of the small attitude error (rotation
    /// vector, body axes).
    pub fn attitude(&self, i: usize) -> DMatrix<f64> {
        let left = attitude_of(&self.dual.left.q_orb_to_body[i]);
        with_right!(&self.dual.right, t => beside(&left, &attitude_of(&t.q_orb_to_body[i])))
    }

    /// The gradient (1 x n_dyn, rad/s) of the mean relative rate norm over the arc.
    pub fn rate(&self) -> DMatrix<f64> {
        self.dual.rate.clone()
    }
}

/// The derivative of the small attitude error (rotation vector, body axes) to the directions a
/// quaternion of jets carries.
fn attitude_of<const P: usize>(q: &Q4<Jet<P>>) -> SMatrix<f64, 3, P> {
    let re = q.map(|c| c.re);
    let conj = [re[0], -re[1], -re[2], -re[3]];
    SMatrix::from_fn(|r, j| {
        let dq = [q[0].eps[j], q[1].eps[j], q[2].eps[j], q[3].eps[j]];
        2.0 * qmul(&dq, &conj)[r + 1]
    })
}

/// `a` (the first directions) beside `b` (the next ones).
fn beside<const R: usize, const A: usize, const B: usize>(
    a: &SMatrix<f64, R, A>,
    b: &SMatrix<f64, R, B>,
) -> DMatrix<f64> {
    let mut m = DMatrix::zeros(R, A + B);
    m.columns_mut(0, A).copy_from(a);
    m.columns_mut(A, B).copy_from(b);
    m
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
