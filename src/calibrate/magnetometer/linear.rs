//! Linear centred estimates, the starting points of the nonlinear fits.
//!
//! Squaring the magnitude model `|S^-1 (y_k - b)| = r_k` with `Q = S^-2` and `c = Q b` gives an
//! equation linear in `(Q, c)` plus the constant `k = b^T Q b`:
//!
//! ```text
//! y^T Q y - 2 y^T c + k = r^2
//! ```
//!
//! As in TWOSTEP (Alonso and Shuster 2002), subtracting the weighted sample means ("centring")
//! removes `k`; the centred equations are solved by weighted least squares (weights `1 / r_k^2`, the
//! inverse variance of `r^2` up to a constant) and `b = Q^-1 c`. TWOSTEP's second step, which restores
//! the information held in `k`, is left to the nonlinear refinement. In orbit `r_k` changes along the
//! pass, which is what fixes the scale of `Q` here; with a constant reference magnitude the centred
//! equations are singular and the caller falls back to the bias-only start.
//!
//! # References
//! R. Alonso and M. D. Shuster, "Complete linear attitude-independent magnetometer calibration",
//! J. Astronaut. Sci. 50 (2002) 477-490; "TWOSTEP: a fast robust algorithm for attitude-independent
//! magnetometer-bias determination", J. Astronaut. Sci. 50 (2002) 433-451.

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

/// Singular values below this fraction of the largest are dropped in the centred solves.
pub const LINEAR_SVD_TOL_REL: f64 = 1e-12;

/// Weighted centred least squares `sum w (h - h_mean)(h - h_mean)^T p = sum w (h - h_mean)(z - z_mean)`
/// with column equilibration and a truncated SVD. `None` when nothing is solvable.
fn centred_solve(rows: &[Vec<f64>], z: &[f64], w: &[f64]) -> Option<DVector<f64>> {
    let m = rows.first()?.len();
    let w_sum: f64 = w.iter().sum();
    let mut h_mean = DVector::zeros(m);
    let mut z_mean = 0.0;
    for ((h, z), w) in rows.iter().zip(z).zip(w) {
        h_mean += DVector::from_column_slice(h) * *w;
        z_mean += z * w;
    }
    h_mean /= w_sum;
    z_mean /= w_sum;
    let mut a = DMatrix::zeros(m, m);
    let mut rhs = DVector::zeros(m);
    for ((h, z), w) in rows.iter().zip(z).zip(w) {
        let dh = DVector::from_column_slice(h) - &h_mean;
        a.ger(*w, &dh, &dh, 1.0);
        rhs.axpy(*w * (z - z_mean), &dh, 1.0);
    }
    let scale = a.diagonal().map(|d| 1.0 / d.max(f64::MIN_POSITIVE).sqrt());
    let d = DMatrix::from_diagonal(&scale);
    let a_eq = &d * a * &d;
    let svd = a_eq.svd(true, true);
    let tol = LINEAR_SVD_TOL_REL * svd.singular_values.max();
    let p = svd.solve(&(&d * rhs), tol).ok()?;
    let p = d * p;
    p.iter().all(|v| v.is_finite()).then_some(p)
}

/// The bias-only linear estimate (`S = I`): `|y|^2 - r^2 = 2 y^T b - |b|^2`, centred.
pub fn bias_only(y: &[Vector3<f64>], r: &[f64]) -> Option<Vector3<f64>> {
    let rows: Vec<Vec<f64>> = y.iter().map(|y| (2.0 * y).as_slice().to_vec()).collect();
    let z: Vec<f64> = y
        .iter()
        .zip(r)
        .map(|(y, r)| y.norm_squared() - r * r)
        .collect();
    let w: Vec<f64> = r.iter().map(|r| 1.0 / (r * r)).collect();
    centred_solve(&rows, &z, &w).map(|p| Vector3::new(p[0], p[1], p[2]))
}

/// The bias with one scale for every axis (`S = k I`): `|y|^2 = 2 y^T b + k^2 r^2 - |b|^2`, centred.
/// It assumes neither the unit nor the size of the readings, so it starts the fit of a magnetometer
/// read in raw counts of any scale and offset. `None` when the system is singular or `k^2 <= 0`.
pub fn bias_and_scale(y: &[Vector3<f64>], r: &[f64]) -> Option<(Vector3<f64>, f64)> {
    let rows: Vec<Vec<f64>> = y
        .iter()
        .zip(r)
        .map(|(y, r)| vec![2.0 * y.x, 2.0 * y.y, 2.0 * y.z, r * r])
        .collect();
    let z: Vec<f64> = y.iter().map(nalgebra::Matrix::norm_squared).collect();
    let w: Vec<f64> = r.iter().map(|r| 1.0 / (r * r)).collect();
    let p = centred_solve(&rows, &z, &w)?;
    (p[3] > 0.0).then(|| (Vector3::new(p[0], p[1], p[2]), p[3].sqrt()))
}

/// The full linear centred estimate: normalised bias and `Q = S^-2`; `None` when the centred system
/// is singular or `Q` is not positive definite.
pub fn full(y: &[Vector3<f64>], r: &[f64]) -> Option<(Vector3<f64>, Matrix3<f64>)> {
    let rows: Vec<Vec<f64>> = y
        .iter()
        .map(|y| {
            vec![
                y.x * y.x,
                y.y * y.y,
                y.z * y.z,
                2.0 * y.x * y.y,
                2.0 * y.x * y.z,
                2.0 * y.y * y.z,
                -2.0 * y.x,
                -2.0 * y.y,
                -2.0 * y.z,
            ]
        })
        .collect();
    let z: Vec<f64> = r.iter().map(|r| r * r).collect();
    let w: Vec<f64> = r.iter().map(|r| 1.0 / (r * r)).collect();
    let p = centred_solve(&rows, &z, &w)?;
    let q = Matrix3::new(p[0], p[3], p[4], p[3], p[1], p[5], p[4], p[5], p[2]);
    let c = Vector3::new(p[6], p[7], p[8]);
    let b = q.cholesky()?.solve(&c);
    Some((b, q))
}

#[cfg(test)]
mod tests {
    use super::*;

    const EXACT_TOL: f64 = 1e-9; // noiseless data: exact up to round-off of the normal equations

    fn synthetic(s: &Matrix3<f64>, b: &Vector3<f64>) -> (Vec<Vector3<f64>>, Vec<f64>) {
        (0..200)
            .map(|k| {
                let t = f64::from(k) * 0.37;
                let r = 1.0 + 0.5 * (0.05 * f64::from(k)).sin();
                let u = Vector3::new(
                    t.cos() * (0.3 * t).sin(),
                    t.sin() * (0.3 * t).sin(),
                    (0.3 * t).cos(),
                );
                (s * u * r + b, r)
            })
            .unzip()
    }

    #[test]
    fn noiseless_data_give_the_truth() {
        let s = Matrix3::new(1.02, 0.01, -0.005, 0.01, 0.98, 0.002, -0.005, 0.002, 1.01);
        let b = Vector3::new(0.1, -1.9, -0.45);
        let (y, r) = synthetic(&s, &b);
        let (b_est, q) = full(&y, &r).unwrap();
        assert!((b_est - b).abs().max() < EXACT_TOL);
        assert!((q - (s * s).try_inverse().unwrap()).abs().max() < EXACT_TOL);
        let (y, r) = synthetic(&Matrix3::identity(), &b);
        assert!((bias_only(&y, &r).unwrap() - b).abs().max() < EXACT_TOL);
        // raw counts: a scale of 1/90 and an offset of thousands of counts
        let k = 1.0 / 90.0;
        let b_counts = Vector3::new(40.0, -25.0, 61.0);
        let (y, r) = synthetic(&Matrix3::from_diagonal_element(k), &b_counts);
        let (b_est, k_est) = bias_and_scale(&y, &r).unwrap();
        assert!((b_est - b_counts).abs().max() < EXACT_TOL * b_counts.amax());
        assert!((k_est - k).abs() < EXACT_TOL * k);
    }
}
