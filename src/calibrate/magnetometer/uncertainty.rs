//! Covariance from the Fisher information and the observability analysis.
//!
//! With residuals scaled by `sqrt(w_k) / sigma`, the Fisher information of the parameters is
//! `F = J^T J` (plus `G^T U^T U G` for a prior). Its inverse, mapped to the observables with
//! `G = d q / d theta`, is the covariance `G F^-1 G^T`. The inverse is taken through the
//! eigen-decomposition of `F` with eigenvalues floored at [`INFORMATION_FLOOR_REL`] of the largest,
//! so an unobservable direction gets a huge but finite sigma instead of a failure.

use argmin::core::Jacobian;
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

use super::model::{self, MagnitudeProblem, Matrix9, ModelOrder, NormalisedPrior, Theta};
use super::{MagCalError, Result};

/// Eigenvalues of the information below this fraction of the largest are raised to it.
pub const INFORMATION_FLOOR_REL: f64 = 1e-15;

/// Data-only and total (with prior) information of the parameters.
pub struct Information {
    /// From the data alone.
    pub data: Matrix9,
    /// Data plus prior.
    pub total: Matrix9,
}

/// Fisher information at `theta` with the final weights and noise level.
pub fn information(
    y: &[Vector3<f64>],
    r: &[f64],
    weights: &[f64],
    sigma: f64,
    prior: Option<&NormalisedPrior>,
    theta: &Theta,
) -> Result<Information> {
    let scale: Vec<f64> = weights.iter().map(|w| w.sqrt() / sigma).collect();
    let problem = MagnitudeProblem {
        y,
        r,
        scale: &scale,
        prior: None,
        order: ModelOrder::Full,
    };
    let j = problem
        .jacobian(&DVector::from_column_slice(theta.as_slice()))
        .map_err(|e| MagCalError::Solver {
            reason: e.to_string(),
        })?;
    let data = Matrix9::from_iterator(j.tr_mul(&j).iter().copied());
    let total = match prior {
        Some(p) => {
            let ug = p.sqrt_information * model::observables_jacobian(theta);
            data + ug.transpose() * ug
        }
        None => data,
    };
    Ok(Information { data, total })
}

/// Inverse through the floored eigen-decomposition, and the condition number before flooring.
pub fn floored_inverse(information: &DMatrix<f64>) -> (DMatrix<f64>, f64) {
    let sym = (information + information.transpose()) * 0.5;
    let eigen = sym.symmetric_eigen();
    let max = eigen.eigenvalues.max().max(f64::MIN_POSITIVE);
    let min = eigen.eigenvalues.min().max(0.0);
    let inv = eigen
        .eigenvalues
        .map(|v| 1.0 / v.max(INFORMATION_FLOOR_REL * max));
    let cov = &eigen.eigenvectors * DMatrix::from_diagonal(&inv) * eigen.eigenvectors.transpose();
    let condition = if min > 0.0 { max / min } else { f64::INFINITY };
    (cov, condition.min(1e300))
}

/// What the covariance of a restricted model says of the parameters it fixes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fixed {
    /// Nothing: they are known (variance zero), as the model assumes.
    Known,
    /// What the full model's information says of each: its variance, without correlations.
    AsFull,
}

/// Covariance of the observables of the model `order` from the full parameter information: the
/// inverse of the information of its free parameters, the fixed ones as `fixed` says; and the
/// condition number of the free block.
pub fn observable_covariance(
    information: &Matrix9,
    theta: &Theta,
    order: ModelOrder,
    fixed: Fixed,
) -> (Matrix9, f64) {
    let n = order.n_free();
    let free = DMatrix::from_fn(n, n, |i, j| information[(i, j)]);
    let (cov_free, condition) = floored_inverse(&free);
    let mut cov_theta = Matrix9::zeros();
    cov_theta.view_mut((0, 0), (n, n)).copy_from(&cov_free);
    if fixed == Fixed::AsFull && n < model::N_PARAMS {
        let (cov_full, _) = floored_inverse(&DMatrix::from_fn(
            model::N_PARAMS,
            model::N_PARAMS,
            |i, j| information[(i, j)],
        ));
        for i in n..model::N_PARAMS {
            cov_theta[(i, i)] = cov_full[(i, i)];
        }
    }
    let g = model::observables_jacobian(theta);
    (g * cov_theta * g.transpose(), condition)
}

/// Largest eigenvalue and its unit eigenvector (largest component made positive) of a 3x3
/// symmetric matrix.
pub fn weakest(cov_bias: &Matrix3<f64>) -> (f64, Vector3<f64>) {
    let eigen = cov_bias.symmetric_eigen();
    let i = eigen.eigenvalues.imax();
    let mut v = eigen.eigenvectors.column(i).into_owned();
    if v[v.iamax()] < 0.0 {
        v = -v;
    }
    (eigen.eigenvalues[i].max(0.0), v)
}

/// Ascending eigenvalues of the mean `u u^T` over the unit vectors `S^-1 (y - b) / |...|`.
pub fn direction_spread(y: &[Vector3<f64>], theta: &Theta) -> [f64; 3] {
    let lt = model::cholesky_factor(theta).transpose();
    let s_inv = model::shape_matrix(theta)
        .try_inverse()
        .unwrap_or_else(|| lt.into_owned());
    let b = theta.fixed_rows::<3>(0).into_owned();
    let mut d = Matrix3::zeros();
    for y in y {
        let u = (s_inv * (y - b))
            .try_normalize(f64::MIN_POSITIVE)
            .unwrap_or_default();
        d += u * u.transpose();
    }
    d /= y.len().max(1) as f64;
    let mut e: Vec<f64> = d
        .symmetric_eigen()
        .eigenvalues
        .iter()
        .map(|v| v.max(0.0))
        .collect();
    e.sort_by(f64::total_cmp);
    [e[0], e[1], e[2]]
}
