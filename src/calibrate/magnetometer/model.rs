//! The attitude-independent measurement model in its Cholesky parametrisation, as an argmin
//! least-squares problem.
//!
//! Data are normalised by a field scale `rho` (nT) before fitting: `y = B_meas / rho`,
//! `r = |B_ref| / rho`, `b = bias / rho`, so that every parameter is of order one.
//!
//! ```text
//! theta = [b_x, b_y, b_z, ln L00, ln L11, ln L22, L10, L20, L21]       (9 parameters)
//! Q = L L^T = S^-2,   S = Q^(-1/2)  (symmetric positive definite for any theta)
//! e_k = |L^T (y_k - b)| - r_k = |S^-1 (B_meas_k - bias)| / rho - |B_ref_k| / rho
//! residual_k = sqrt(w_k) e_k / sigma        (w_k: robust weight, sigma: noise / rho)
//! ```
//!
//! A prior on `q = [b, S00, S01, S02, S11, S12, S22]` adds the residuals `U (q(theta) - q_prior)`
//! with `U^T U` the inverse prior covariance (a Gaussian penalty).

use argmin::core::{Error, Jacobian, Operator};
use nalgebra::{DMatrix, DVector, Matrix3, SMatrix, SVector, Vector3};

/// Number of estimated parameters (3 bias, 6 shape).
pub const N_PARAMS: usize = 9;
/// Parameter vector.
pub type Theta = SVector<f64, N_PARAMS>;
/// Observable quantities `[b_x, b_y, b_z, S00, S01, S02, S11, S12, S22]`.
pub type Observable = SVector<f64, N_PARAMS>;
/// 9x9 matrix over parameters or observables.
pub type Matrix9 = SMatrix<f64, N_PARAMS, N_PARAMS>;

/// Upper-triangle index pairs of `S` in [`Observable`] order.
pub const S_UPPER: [(usize, usize); 6] = [(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)];
/// Names of the [`Observable`] entries, as written in the JSON `covariance_order`.
pub const OBSERVABLE_NAMES: [&str; N_PARAMS] = [
    "bias_x_nt",
    "bias_y_nt",
    "bias_z_nt",
    "matrix_xx",
    "matrix_xy",
    "matrix_xz",
    "matrix_yy",
    "matrix_yz",
    "matrix_zz",
];

/// The magnetometer model a fit estimates (JSON `model_order.order`). The free parameters are a
/// prefix of [`Theta`]; the others stay at zero.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ModelOrder {
    /// `bias`: the bias alone, `S = I` (the paper's eq. (4)), 3 parameters.
    Bias,
    /// `bias_scale`: the bias and a scale per axis, `S` diagonal, 6 parameters.
    BiasScale,
    /// `full`: the bias and the symmetric `S`, 9 parameters.
    Full,
}

impl ModelOrder {
    /// Every order, simplest first.
    pub const ALL: [Self; 3] = [Self::Bias, Self::BiasScale, Self::Full];

    /// Number of free parameters (the first entries of [`Theta`]).
    pub fn n_free(self) -> usize {
        match self {
            Self::Bias => 3,
            Self::BiasScale => 6,
            Self::Full => N_PARAMS,
        }
    }

    /// The JSON name.
    pub fn name(self) -> &'static str {
        match self {
            Self::Bias => "bias",
            Self::BiasScale => "bias_scale",
            Self::Full => "full",
        }
    }

    /// `theta` with the parameters this order fixes set to zero.
    pub fn project(self, theta: &Theta) -> Theta {
        Theta::from_fn(|i, _| if i < self.n_free() { theta[i] } else { 0.0 })
    }
}

/// Central-difference step for the derivative of the observables with respect to theta.
const DIFF_STEP: f64 = 1e-6;

/// The lower-triangular Cholesky factor `L` of `Q = S^-2`.
pub fn cholesky_factor(theta: &Theta) -> Matrix3<f64> {
    Matrix3::new(
        theta[3].exp(),
        0.0,
        0.0,
        theta[6],
        theta[4].exp(),
        0.0,
        theta[7],
        theta[8],
        theta[5].exp(),
    )
}

/// Theta from a normalised bias and a Cholesky factor with a positive diagonal.
pub fn theta_from(b: &Vector3<f64>, l: &Matrix3<f64>) -> Theta {
    Theta::from_column_slice(&[
        b.x,
        b.y,
        b.z,
        l[(0, 0)].ln(),
        l[(1, 1)].ln(),
        l[(2, 2)].ln(),
        l[(1, 0)],
        l[(2, 0)],
        l[(2, 1)],
    ])
}

/// The symmetric positive definite `S = (L L^T)^(-1/2)`.
pub fn shape_matrix(theta: &Theta) -> Matrix3<f64> {
    let l = cholesky_factor(theta);
    let eigen = (l * l.transpose()).symmetric_eigen();
    let inv_sqrt = eigen
        .eigenvalues
        .map(|v| 1.0 / v.max(f64::MIN_POSITIVE).sqrt());
    eigen.eigenvectors * Matrix3::from_diagonal(&inv_sqrt) * eigen.eigenvectors.transpose()
}

/// The observables of theta (normalised bias, then the upper triangle of `S`).
pub fn observables(theta: &Theta) -> Observable {
    let s = shape_matrix(theta);
    let mut q = Observable::zeros();
    q.fixed_rows_mut::<3>(0)
        .copy_from(&theta.fixed_rows::<3>(0));
    for (i, &(r, c)) in S_UPPER.iter().enumerate() {
        q[3 + i] = s[(r, c)];
    }
    q
}

/// `d observables / d theta` by central differences (a 9x9 map, cheap beside the data).
pub fn observables_jacobian(theta: &Theta) -> Matrix9 {
    let mut g = Matrix9::zeros();
    for j in 0..N_PARAMS {
        let mut plus = *theta;
        let mut minus = *theta;
        plus[j] += DIFF_STEP;
        minus[j] -= DIFF_STEP;
        let column = (observables(&plus) - observables(&minus)) / (2.0 * DIFF_STEP);
        g.set_column(j, &column);
    }
    g
}

/// A Gaussian prior on the observables in normalised units.
#[derive(Debug, Clone)]
pub struct NormalisedPrior {
    /// Prior mean of the observables.
    pub mean: Observable,
    /// `U` with `U^T U` the inverse prior covariance.
    pub sqrt_information: Matrix9,
}

/// Magnitude residuals of the normalised data, with per-sample weights and an optional prior.
pub struct MagnitudeProblem<'a> {
    /// Normalised measured vectors.
    pub y: &'a [Vector3<f64>],
    /// Normalised reference magnitudes.
    pub r: &'a [f64],
    /// `sqrt(w_k) / sigma` per sample.
    pub scale: &'a [f64],
    /// Prior, if any.
    pub prior: Option<&'a NormalisedPrior>,
    /// The parameters estimated: the first `order.n_free()` of theta, the others zero. A prior
    /// enters only the full model.
    pub order: ModelOrder,
}

impl MagnitudeProblem<'_> {
    fn full_theta(&self, p: &DVector<f64>) -> Theta {
        Theta::from_fn(|i, _| if i < self.n_params() { p[i] } else { 0.0 })
    }

    fn n_params(&self) -> usize {
        self.order.n_free()
    }

    fn full_prior(&self) -> Option<&NormalisedPrior> {
        self.prior.filter(|_| self.order == ModelOrder::Full)
    }

    fn n_residuals(&self) -> usize {
        self.y.len() + self.full_prior().map_or(0, |_| N_PARAMS)
    }

    /// Unweighted magnitude errors `e_k` (normalised units).
    pub fn errors(&self, theta: &Theta) -> Vec<f64> {
        let lt = cholesky_factor(theta).transpose();
        let b = theta.fixed_rows::<3>(0).into_owned();
        self.y
            .iter()
            .zip(self.r)
            .map(|(y, r)| (lt * (y - b)).norm() - r)
            .collect()
    }

    fn check_param(&self, p: &DVector<f64>) -> Result<(), Error> {
        if p.len() != self.n_params() {
            return Err(Error::msg(format!(
                "magnitude problem: {} parameters given, {} expected",
                p.len(),
                self.n_params()
            )));
        }
        Ok(())
    }
}

impl Operator for MagnitudeProblem<'_> {
    type Param = DVector<f64>;
    type Output = DVector<f64>;

    fn apply(&self, p: &DVector<f64>) -> Result<DVector<f64>, Error> {
        self.check_param(p)?;
        let theta = self.full_theta(p);
        let mut out = DVector::zeros(self.n_residuals());
        for (k, (e, s)) in self.errors(&theta).iter().zip(self.scale).enumerate() {
            out[k] = e * s;
        }
        if let Some(prior) = self.full_prior() {
            let penalty = prior.sqrt_information * (observables(&theta) - prior.mean);
            out.rows_mut(self.y.len(), N_PARAMS).copy_from(&penalty);
        }
        Ok(out)
    }
}

impl Jacobian for MagnitudeProblem<'_> {
    type Param = DVector<f64>;
    type Jacobian = DMatrix<f64>;

    fn jacobian(&self, p: &DVector<f64>) -> Result<DMatrix<f64>, Error> {
        self.check_param(p)?;
        let theta = self.full_theta(p);
        let l = cholesky_factor(&theta);
        let b = theta.fixed_rows::<3>(0).into_owned();
        let n_params = self.n_params();
        let mut jac = DMatrix::zeros(self.n_residuals(), n_params);
        for (k, (y, s)) in self.y.iter().zip(self.scale).enumerate() {
            let d = y - b;
            let v = l.transpose() * d;
            let norm = v.norm().max(f64::MIN_POSITIVE);
            let u = v / norm; // de/dv
            let de_db = -(l * u);
            let mut row = [0.0; N_PARAMS];
            row[..3].copy_from_slice(de_db.as_slice());
            // e depends on L_ij (i >= j) through v_j = sum_i L_ij d_i.
            row[3] = u[0] * d[0] * l[(0, 0)];
            row[4] = u[1] * d[1] * l[(1, 1)];
            row[5] = u[2] * d[2] * l[(2, 2)];
            row[6] = u[0] * d[1];
            row[7] = u[0] * d[2];
            row[8] = u[1] * d[2];
            for (c, value) in row.iter().take(n_params).enumerate() {
                jac[(k, c)] = value * s;
            }
        }
        if let Some(prior) = self.full_prior() {
            let block = prior.sqrt_information * observables_jacobian(&theta);
            jac.view_mut((self.y.len(), 0), (N_PARAMS, N_PARAMS))
                .copy_from(&block);
        }
        Ok(jac)
    }
}

impl crate::calibrate::lm::NormalEquations for MagnitudeProblem<'_> {
    fn normal_equations(
        &self,
        p: &DVector<f64>,
        r: &DVector<f64>,
    ) -> Result<crate::calibrate::lm::Normal, Error> {
        Ok(crate::calibrate::lm::Normal::of_jacobian(
            &self.jacobian(p)?,
            r,
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const JACOBIAN_TOL_ABS: f64 = 1e-6; // central differences with h = 1e-6 on O(1) residuals

    #[test]
    fn analytic_jacobian_matches_central_differences() {
        let y: Vec<Vector3<f64>> = (0..20)
            .map(|k| {
                let a = f64::from(k) * 0.7;
                Vector3::new(a.cos() + 0.3, (1.3 * a).sin() - 0.2, (0.4 * a).cos() * 0.8)
            })
            .collect();
        let r: Vec<f64> = (0..20).map(|k| 0.9 + 0.01 * f64::from(k)).collect();
        let scale = vec![1.5; 20];
        let prior = NormalisedPrior {
            mean: Observable::from_element(0.1),
            sqrt_information: Matrix9::identity() * 3.0,
        };
        let problem = MagnitudeProblem {
            y: &y,
            r: &r,
            scale: &scale,
            prior: Some(&prior),
            order: ModelOrder::Full,
        };
        let p = DVector::from_vec(vec![0.1, -0.2, 0.05, 0.02, -0.03, 0.01, 0.02, -0.01, 0.03]);
        let analytic = problem.jacobian(&p).unwrap();
        let h = 1e-6;
        for j in 0..N_PARAMS {
            let mut plus = p.clone();
            let mut minus = p.clone();
            plus[j] += h;
            minus[j] -= h;
            let numeric =
                (problem.apply(&plus).unwrap() - problem.apply(&minus).unwrap()) / (2.0 * h);
            let diff = (numeric - analytic.column(j)).abs().max();
            assert!(diff < JACOBIAN_TOL_ABS, "column {j}: {diff}");
        }
    }

    #[test]
    fn shape_matrix_inverts_the_parametrisation() {
        const SHAPE_TOL: f64 = 1e-12; // eigen-decomposition round-off
        let s_true = Matrix3::new(
            1.01, 0.004, -0.002, 0.004, 0.995, 0.003, -0.002, 0.003, 1.005,
        );
        let q = (s_true * s_true).try_inverse().unwrap();
        let l = q.cholesky().unwrap().l();
        let theta = theta_from(&Vector3::new(1.0, 2.0, 3.0), &l);
        assert!((shape_matrix(&theta) - s_true).abs().max() < SHAPE_TOL);
    }
}
