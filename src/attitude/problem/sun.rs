//! The photodiode Sun term of [`super::FitProblem`] (see [`crate::attitude::sun_photodiodes`]):
//! the residual blocks of the lit equations and unlit bounds, the Gaussian priors of the fitted
//! photodiode offsets and Sun bias, and their Jacobian columns.

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

use super::{Block, FitProblem, Kind, v3, vec3};
use crate::attitude::Result;
use crate::attitude::model::Trajectory;
use crate::attitude::sun_photodiodes::PhotodiodeResiduals;

impl FitProblem<'_> {
    /// The prior rows of the photodiode offsets and the Sun bias, `r = x / sigma`.
    pub(super) fn prior_blocks(&self, theta: &DVector<f64>, out: &mut Vec<Block>) {
        let offsets = self.layout.sun_offset_index().into_iter().flat_map(|o| {
            let sigmas = self.input.sun_offset_sigmas.iter().copied();
            (o..).zip(sigmas)
        });
        // the bias is fitted only with its prior sigma
        let bias = (self.layout.sun_bias_index())
            .zip(self.input.sun_bias_sigma)
            .into_iter()
            .flat_map(|(o, sigma)| (o..o + 3).map(move |c| (c, sigma)));
        for (column, sigma) in offsets.chain(bias) {
            out.push(Block {
                k: self.start,
                r: Vector3::new(theta[column] / sigma, 0.0, 0.0),
                rows: 1,
                kind: Kind::OffsetPrior { sigma, column },
                p_dot: Vector3::zeros(),
                white: Matrix3::zeros(),
            });
        }
    }

    /// The fitted bias of the photodiodes' Sun, orbital axes (zero when not fitted).
    pub fn sun_bias_orb(&self, theta: &DVector<f64>) -> Vector3<f64> {
        self.layout
            .sun_bias_index()
            .map_or_else(Vector3::zeros, |o| theta.fixed_rows::<3>(o).into_owned())
    }

    /// The fitted offsets of the photodiodes' Sun projections (zeros when not fitted), one per
    /// photodiode of `AttitudeInput::sun_offset_sigmas`.
    pub fn sun_offsets(&self, theta: &DVector<f64>) -> Vec<f64> {
        match self.layout.sun_offset_index() {
            Some(o) => theta
                .rows(o, self.layout.sun_offsets)
                .iter()
                .copied()
                .collect(),
            None => vec![],
        }
    }

    /// The photodiode equations of sample k (module `sun_photodiodes`): `r = n . ((S - b) n - p) /
    /// sigma` through `white = e_x n^T` (`b` the photodiode's fitted offset), zero (with `white`
    /// zero) for a bound that holds.
    pub(super) fn photodiode_blocks(
        &self,
        theta: &DVector<f64>,
        traj: &Trajectory<f64>,
        k: usize,
        dt: f64,
        out: &mut Vec<Block>,
    ) {
        let equations = self.input.photodiode_equations(k);
        if equations.is_empty() {
            return;
        }
        let bias_orb = v3(&self.sun_bias_orb(theta));
        let unit = Kind::Photodiode {
            sigma: 1.0,
            offset: None,
            bias_orb,
        };
        let (p, d) = self.predicted(traj, k, unit, dt);
        let (p, d) = (vec3(&p), vec3(&d));
        let first = self.layout.sun_offset_index();
        for eq in equations {
            let n = *self.input.sun_normal(eq);
            let offset = first
                .filter(|_| eq.is_lit() && eq.photodiode < self.layout.sun_offsets)
                .map(|o| o + eq.photodiode);
            let target = eq.target() - offset.map_or(0.0, |c| theta[c]);
            let white = if eq.is_lit() || n.dot(&p) > target {
                let mut w = Matrix3::zeros();
                w.set_row(0, &n.transpose());
                w
            } else {
                Matrix3::zeros()
            };
            out.push(Block {
                k,
                r: white * (n * target - p) / eq.sigma,
                rows: 1,
                kind: Kind::Photodiode {
                    sigma: eq.sigma,
                    offset,
                    bias_orb,
                },
                p_dot: white * d / eq.sigma,
                white,
            });
        }
    }

    /// The photodiode Sun term's residuals at the parameters.
    pub fn photodiode_residuals(&self, theta: &DVector<f64>) -> Result<PhotodiodeResiduals> {
        let traj = self.motion(theta)?;
        let dt = self.time_offset_s(theta);
        let offsets = self.sun_offsets(theta);
        let bias_orb = v3(&self.sun_bias_orb(theta));
        let mut out = PhotodiodeResiduals::default();
        for k in self.start..self.end {
            let equations = self.input.photodiode_equations(k);
            if !equations.is_empty() {
                let kind = Kind::Photodiode {
                    sigma: 1.0,
                    offset: None,
                    bias_orb,
                };
                out.add(
                    equations,
                    &self.input.sun_photodiode_normals_body,
                    &vec3(&self.predicted(&traj, k, kind, dt).0),
                    &offsets,
                );
            }
        }
        Ok(out)
    }

    /// For sample k, when it has photodiode equations and the Sun bias is fitted: the
    /// derivative of the predicted Sun (body axes, at the sample's true time) with respect to the
    /// bias `c`. The prediction is linear in `c` (`A (s + c)` and its rates along the motion), so
    /// the difference of two predictions a unit apart is exact.
    pub(super) fn bias_sensitivity(
        &self,
        theta: &DVector<f64>,
        traj: &Trajectory<f64>,
        k: usize,
    ) -> Option<Matrix3<f64>> {
        self.layout.sun_bias_index()?;
        if self.input.photodiode_equations(k).is_empty() {
            return None;
        }
        let c = self.sun_bias_orb(theta);
        let dt = self.time_offset_s(theta);
        let kind = |bias: Vector3<f64>| Kind::Photodiode {
            sigma: 1.0,
            offset: None,
            bias_orb: v3(&bias),
        };
        let at = vec3(&self.predicted(traj, k, kind(c), dt).0);
        Some(Matrix3::from_fn(|r, j| {
            let e = vec3(
                &self
                    .predicted(traj, k, kind(c + Vector3::ith(j, 1.0)), dt)
                    .0,
            );
            e[r] - at[r]
        }))
    }

    /// The Jacobian entries of block `b` (row `row`, Huber factor `f`) in the offset and bias
    /// columns; `bias` the block's sample's [`Self::bias_sensitivity`].
    pub(super) fn sun_columns(
        &self,
        b: &Block,
        row: usize,
        f: f64,
        bias: Option<&Matrix3<f64>>,
        jac: &mut DMatrix<f64>,
    ) {
        match b.kind {
            Kind::Photodiode { sigma, offset, .. } => {
                if let Some(c) = offset {
                    jac[(row, c)] = -f / sigma;
                }
                // r = n . ((S - b) n - p(c)) / sigma: d/dc = -n^T dp/dc / sigma.
                if let (Some(o), Some(m)) = (self.layout.sun_bias_index(), bias) {
                    let d = b.white.row(0) * m;
                    for j in 0..3 {
                        jac[(row, o + j)] = -d[j] * f / sigma;
                    }
                }
            }
            Kind::OffsetPrior { sigma, column } => jac[(row, column)] = f / sigma,
            _ => {}
        }
    }
}
