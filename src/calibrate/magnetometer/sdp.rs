//! The ellipsoid fit as a semidefinite program (feature `sdp`, clarabel with PSD cones, which need
//! system OpenBLAS): a convex start when the linear centred estimate is ill-conditioned.
//!
//! With `Q = S^-2`, `c = Q b` and `k = b^T Q b`, the magnitude model `(y - b)^T Q (y - b) = r^2` is
//! `tr(E Y_k) = r_k^2` with
//!
//! ```text
//! E = | Q    -c |   (4x4 symmetric),      Y_k = [y_k; 1] [y_k; 1]^T
//!     | -c^T  k |
//! ```
//!
//! `E` is positive semidefinite of rank 3 for a true ellipsoid (`k = c^T Q^-1 c`). The convex
//! relaxation drops the rank condition and keeps `E >= 0`:
//!
//! ```text
//! minimise  sum_k w_k (tr(E Y_k) - r_k^2)^2 / sum_k w_k     subject to  E in the PSD cone
//! ```
//!
//! (weights `1 / r_k^2` as in [`super::linear`]); then `b = Q^-1 c`. Unlike the unconstrained linear
//! estimate it never returns an indefinite `Q`.
//!
//! # References
//! Clarabel's PSD cone: upper triangle, column-major, off-diagonals scaled by sqrt 2.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, PSDTriangleConeT, SolverStatus,
};
use nalgebra::{DMatrix, DVector, Matrix3, Matrix4, Vector3, Vector4};

/// Entries of the upper triangle of the 4x4 `E` in clarabel's column-major order.
const UPPER: [(usize, usize); 10] = [
    (0, 0),
    (0, 1),
    (1, 1),
    (0, 2),
    (1, 2),
    (2, 2),
    (0, 3),
    (1, 3),
    (2, 3),
    (3, 3),
];
/// Interior-point tolerances (clarabel's 1e-8 defaults leave 1e-7 errors).
const SDP_TOL_ABS: f64 = 1e-10;

/// The regressor `a` with `a^T x = tr(E Y)` for `x` the upper entries of `E`.
fn regressor(y: &Vector3<f64>) -> [f64; 10] {
    let v = Vector4::new(y.x, y.y, y.z, 1.0);
    UPPER.map(|(i, j)| {
        if i == j {
            v[i] * v[i]
        } else {
            2.0 * v[i] * v[j]
        }
    })
}

fn upper_triplets(p: &DMatrix<f64>) -> CscMatrix<f64> {
    let (mut rows, mut cols, mut vals) = (vec![], vec![], vec![]);
    for j in 0..p.ncols() {
        for i in 0..=j {
            rows.push(i);
            cols.push(j);
            vals.push(p[(i, j)]);
        }
    }
    CscMatrix::new_from_triplets(p.nrows(), p.ncols(), rows, cols, vals)
}

/// Solves the relaxation; returns the upper entries of `E`.
fn solve(y: &[Vector3<f64>], r: &[f64]) -> Option<DVector<f64>> {
    let mut p = DMatrix::zeros(10, 10);
    let mut q = DVector::zeros(10);
    let w_sum: f64 = r.iter().map(|r| 1.0 / (r * r)).sum();
    for (y, r) in y.iter().zip(r) {
        let a = DVector::from_column_slice(&regressor(y));
        let w = 1.0 / (r * r * w_sum);
        p.ger(2.0 * w, &a, &a, 1.0);
        q.axpy(-2.0 * w * r * r, &a, 1.0);
    }
    let sqrt2 = std::f64::consts::SQRT_2;
    let (rows, cols, vals): (Vec<usize>, Vec<usize>, Vec<f64>) = UPPER
        .iter()
        .enumerate()
        .map(|(k, (i, j))| (k, k, if i == j { -1.0 } else { -sqrt2 }))
        .fold(
            (vec![], vec![], vec![]),
            |(mut r, mut c, mut v), (a, b, x)| {
                r.push(a);
                c.push(b);
                v.push(x);
                (r, c, v)
            },
        );
    let a = CscMatrix::new_from_triplets(10, 10, rows, cols, vals);
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .tol_gap_abs(SDP_TOL_ABS)
        .tol_gap_rel(SDP_TOL_ABS)
        .tol_feas(SDP_TOL_ABS)
        .build()
        .ok()?;
    let cones = [PSDTriangleConeT(4)];
    let q = q.as_slice().to_vec();
    let mut solver =
        DefaultSolver::new(&upper_triplets(&p), &q, &a, &[0.0; 10], &cones, settings).ok()?;
    solver.solve();
    matches!(
        solver.solution.status,
        SolverStatus::Solved | SolverStatus::AlmostSolved
    )
    .then(|| DVector::from_column_slice(&solver.solution.x))
}

/// The convex start: normalised bias and lower Cholesky factor of `Q = S^-2`; `None` when the solver
/// fails or `Q` is singular.
pub fn ellipsoid_start(y: &[Vector3<f64>], r: &[f64]) -> Option<(Vector3<f64>, Matrix3<f64>)> {
    let x = solve(y, r)?;
    let mut e = Matrix4::zeros();
    for (k, &(i, j)) in UPPER.iter().enumerate() {
        e[(i, j)] = x[k];
        e[(j, i)] = x[k];
    }
    let q: Matrix3<f64> = e.fixed_view::<3, 3>(0, 0).into_owned();
    let c = -e.fixed_view::<3, 1>(0, 3).into_owned();
    let chol = q.cholesky()?;
    let b = chol.solve(&c);
    b.iter().all(|v| v.is_finite()).then(|| (b, chol.l()))
}

#[cfg(test)]
mod tests {
    use super::*;

    const SDP_BIAS_TOL: f64 = 1e-6; // noiseless data, interior-point tolerance 1e-10
    const SDP_SHAPE_TOL: f64 = 1e-6;

    #[test]
    fn noiseless_ellipsoid_is_recovered() {
        let s = Matrix3::new(1.02, 0.01, -0.005, 0.01, 0.98, 0.002, -0.005, 0.002, 1.01);
        let b = Vector3::new(0.1, -1.9, -0.45);
        let (y, r): (Vec<_>, Vec<_>) = (0..300)
            .map(|k| {
                let t = k as f64 * 0.37;
                let rr = 1.0 + 0.5 * (0.05 * k as f64).sin();
                let u = Vector3::new(
                    t.cos() * (0.3 * t).sin(),
                    t.sin() * (0.3 * t).sin(),
                    (0.3 * t).cos(),
                );
                (s * u * rr + b, rr)
            })
            .unzip();
        let (b_est, l) = ellipsoid_start(&y, &r).unwrap();
        assert!((b_est - b).abs().max() < SDP_BIAS_TOL, "{b_est}");
        let q = (s * s).try_inverse().unwrap();
        assert!((l * l.transpose() - q).abs().max() < SDP_SHAPE_TOL);
    }
}
