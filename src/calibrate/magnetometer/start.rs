//! What the nonlinear fit starts from: the scales that make its parameters of order one whatever the
//! magnetometer's unit, the paper's bias-only estimate, and the lowest-cost of the candidate starts.

use nalgebra::{Matrix3, Vector3};

use super::fit;
use super::linear;
use super::model::{self, MagnitudeProblem, Matrix9, ModelOrder, NormalisedPrior, S_UPPER, Theta};
use super::{MagCalSettings, Result};

/// The normalisation of the data: `y = B_meas / meas`, `r = |B_ref| / field_nt`. Then the bias is
/// `meas * b` and the matrix `(meas / field_nt) * S_n`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scales {
    /// Mean reference magnitude, nT.
    pub field_nt: f64,
    /// Measurement units per unit of `y`: `field_nt` times the power of two nearest to the
    /// readings' scale per nT (so exactly `field_nt` for a sensor read in nT with errors of less
    /// than 40 %, and any unit, e.g. raw counts, is brought to order one).
    pub meas: f64,
}

impl Scales {
    /// The scales of the readings `b_meas` against the reference magnitudes `b_ref_norm_nt`.
    pub fn of(b_meas: &[Vector3<f64>], b_ref_norm_nt: &[f64]) -> Self {
        let field_nt = b_ref_norm_nt.iter().sum::<f64>() / b_ref_norm_nt.len() as f64;
        let y: Vec<Vector3<f64>> = b_meas.iter().map(|b| b / field_nt).collect();
        let r: Vec<f64> = b_ref_norm_nt.iter().map(|b| b / field_nt).collect();
        let k = linear::bias_and_scale(&y, &r)
            .map(|(_, k)| k)
            .filter(|k| k.is_finite() && *k > 0.0)
            .unwrap_or(1.0);
        Self {
            field_nt,
            meas: field_nt * k.log2().round().exp2(),
        }
    }

    /// Units of the matrix per unit of the normalised matrix.
    pub fn matrix(&self) -> f64 {
        self.meas / self.field_nt
    }

    /// Denormalised covariance of the observables (bias rows and columns times `meas`, matrix ones
    /// times `meas / field_nt`).
    pub fn denormalise(&self, cov: &Matrix9) -> Matrix9 {
        let f = |i: usize| if i < 3 { self.meas } else { self.matrix() };
        Matrix9::from_fn(|i, j| cov[(i, j)] * f(i) * f(j))
    }
}

/// The paper's bias (normalised), its covariance (normalised) and residual RMS (normalised).
pub type PaperFit = (Vector3<f64>, Matrix3<f64>, f64);

/// The paper's eq. (4) from the centred linear bias-only estimate, with its covariance from its own
/// residual scatter.
pub fn paper_method(y: &[Vector3<f64>], r: &[f64], settings: &MagCalSettings) -> Result<PaperFit> {
    let b0 = linear::bias_only(y, r).unwrap_or_default();
    let (b, out) = fit::paper_bias(y, r, &b0, settings)?;
    let n = y.len() as f64;
    let rms = (out.cost / n).sqrt();
    let sigma2 = out.cost / (n - 3.0);
    let mut info = Matrix3::zeros();
    for y in y {
        let u = (y - b).try_normalize(f64::MIN_POSITIVE).unwrap_or_default();
        info += u * u.transpose();
    }
    let cov = info
        .try_inverse()
        .unwrap_or_else(|| Matrix3::from_diagonal_element(f64::MAX.sqrt()))
        * sigma2;
    Ok((b, cov, rms))
}

/// The lowest-cost start of the full fit: the paper's bias with `S = I`, the bias with one scale
/// (`linear_scale`), the full linear estimate, the prior and (feature `sdp`) the ellipsoid fit.
pub fn choose_start(
    y: &[Vector3<f64>],
    r: &[f64],
    paper_b: &Vector3<f64>,
    prior: Option<&NormalisedPrior>,
) -> (&'static str, Theta) {
    let mut candidates: Vec<(&'static str, Theta)> = vec![(
        "bias_only",
        model::theta_from(paper_b, &Matrix3::identity()),
    )];
    if let Some((b, k)) = linear::bias_and_scale(y, r) {
        candidates.push((
            "linear_scale",
            model::theta_from(&b, &Matrix3::from_diagonal_element(1.0 / k)),
        ));
    }
    if let Some((b, chol)) = linear::full(y, r).and_then(|(b, q)| Some((b, q.cholesky()?))) {
        candidates.push(("linear_centred", model::theta_from(&b, &chol.l())));
    }
    if let Some(p) = prior {
        let s = Matrix3::from_fn(|i, j| {
            let k = S_UPPER
                .iter()
                .position(|&(a, b)| (a, b) == (i.min(j), i.max(j)))
                .unwrap_or(0);
            p.mean[3 + k]
        });
        let q = (s * s).try_inverse().and_then(nalgebra::Matrix::cholesky);
        if let Some(chol) = q {
            let b = p.mean.fixed_rows::<3>(0).into_owned();
            candidates.push(("prior", model::theta_from(&b, &chol.l())));
        }
    }
    #[cfg(feature = "sdp")]
    if let Some((b, l)) = super::sdp::ellipsoid_start(y, r) {
        candidates.push(("sdp", model::theta_from(&b, &l)));
    }
    let scale = vec![1.0; y.len()];
    let problem = MagnitudeProblem {
        y,
        r,
        scale: &scale,
        prior: None,
        order: ModelOrder::Full,
    };
    let cost = |t: &Theta| {
        let c: f64 = problem.errors(t).iter().map(|e| e * e).sum();
        if c.is_finite() { c } else { f64::INFINITY }
    };
    candidates
        .into_iter()
        .min_by(|a, b| cost(&a.1).total_cmp(&cost(&b.1)))
        .expect("the bias-only candidate is always present")
}
