//! The nonlinear fits: the paper's bias-only least squares and the robust (Huber, IRLS) full fit,
//! both solved by [`crate::calibrate::lm`].

use nalgebra::{DVector, Vector3};

use super::model::{MagnitudeProblem, ModelOrder, NormalisedPrior, Theta};
use super::{MagCalError, MagCalSettings, Result};
use crate::calibrate::lm::{self, LevenbergMarquardt, LmOutcome};

/// Smallest noise level used, relative to the mean reference magnitude (noiseless data would
/// otherwise give residuals divided by zero).
pub const SIGMA_FLOOR_REL: f64 = 1e-9;
/// Median absolute deviation to Gaussian sigma.
const MAD_TO_SIGMA: f64 = 1.4826;

/// The outcome of a robust fit, in normalised units.
#[derive(Debug, Clone)]
pub struct RobustFit {
    /// Estimated parameters.
    pub theta: Theta,
    /// Final Huber weights per sample, in (0, 1].
    pub weights: Vec<f64>,
    /// Unweighted magnitude errors per sample at `theta`.
    pub errors: Vec<f64>,
    /// Noise level used for the weights and the covariance.
    pub sigma: f64,
    /// LM iterations summed over the reweightings.
    pub iterations: u64,
    /// True when the last LM run converged.
    pub converged: bool,
}

fn run_lm(
    problem: MagnitudeProblem<'_>,
    x0: DVector<f64>,
    settings: &MagCalSettings,
) -> Result<LmOutcome> {
    let solver = LevenbergMarquardt::with_cost_tol_rel(settings.lm_cost_tol_rel);
    lm::solve(problem, solver, x0, settings.lm_max_iterations).map_err(|e| MagCalError::Solver {
        reason: e.to_string(),
    })
}

/// Robust scale of the errors: `1.4826 * median |e|`, not below `floor`.
pub fn robust_sigma(errors: &[f64], floor: f64) -> f64 {
    let mut abs: Vec<f64> = errors.iter().map(|e| e.abs()).collect();
    if abs.is_empty() {
        return floor;
    }
    let mid = abs.len() / 2;
    let (_, median, _) = abs.select_nth_unstable_by(mid, f64::total_cmp);
    (MAD_TO_SIGMA * *median).max(floor)
}

/// RMS of the errors within `k_sigma * sigma`, with `n_params` degrees of freedom removed.
pub fn inlier_sigma(errors: &[f64], sigma: f64, k_sigma: f64, n_params: usize) -> f64 {
    let inliers: Vec<f64> = errors
        .iter()
        .copied()
        .filter(|e| e.abs() <= k_sigma * sigma)
        .collect();
    let dof = inliers.len().saturating_sub(n_params).max(1);
    (inliers.iter().map(|e| e * e).sum::<f64>() / dof as f64).sqrt()
}

fn huber_weight(e: f64, threshold: f64) -> f64 {
    if e.abs() <= threshold {
        1.0
    } else {
        threshold / e.abs()
    }
}

/// The paper's eq. (4) by least squares from the start `b0` (normalised): returns the bias and the
/// LM outcome.
pub fn paper_bias(
    y: &[Vector3<f64>],
    r: &[f64],
    b0: &Vector3<f64>,
    settings: &MagCalSettings,
) -> Result<(Vector3<f64>, LmOutcome)> {
    let scale = vec![1.0; y.len()];
    let problem = MagnitudeProblem {
        y,
        r,
        scale: &scale,
        prior: None,
        order: ModelOrder::Bias,
    };
    let out = run_lm(problem, DVector::from_column_slice(b0.as_slice()), settings)?;
    Ok((Vector3::new(out.param[0], out.param[1], out.param[2]), out))
}

/// Inputs of [`robust`].
pub struct RobustInput<'a> {
    /// Normalised measurements.
    pub y: &'a [Vector3<f64>],
    /// Normalised reference magnitudes.
    pub r: &'a [f64],
    /// Normalised prior.
    pub prior: Option<&'a NormalisedPrior>,
    /// Normalised sensor noise, if known.
    pub sigma_given: Option<f64>,
}

/// The Huber-weighted fit of the model `order` by iteratively reweighted least squares from
/// `theta0` (its parameters that `order` fixes are set to zero).
pub fn robust(
    input: &RobustInput<'_>,
    theta0: &Theta,
    order: ModelOrder,
    settings: &MagCalSettings,
) -> Result<RobustFit> {
    let floor = input.sigma_given.unwrap_or(0.0).max(SIGMA_FLOOR_REL);
    let n_free = order.n_free();
    let mut theta = order.project(theta0);
    let mut weights: Vec<f64> = vec![1.0; input.y.len()];
    let mut sigma = robust_sigma(&errors_at(input, &theta), floor);
    let (mut iterations, mut converged) = (0, false);
    for _ in 0..settings.irls_max_iterations {
        let scale: Vec<f64> = weights.iter().map(|w| w.sqrt() / sigma).collect();
        let problem = MagnitudeProblem {
            y: input.y,
            r: input.r,
            scale: &scale,
            prior: input.prior,
            order,
        };
        let out = run_lm(
            problem,
            DVector::from_column_slice(&theta.as_slice()[..n_free]),
            settings,
        )?;
        theta = Theta::from_fn(|i, _| if i < n_free { out.param[i] } else { 0.0 });
        iterations += out.iterations;
        converged = out.converged;
        let errors = errors_at(input, &theta);
        sigma = robust_sigma(&errors, floor);
        let threshold = settings.huber_k_sigma * sigma;
        let new_weights: Vec<f64> = errors.iter().map(|e| huber_weight(*e, threshold)).collect();
        let change = weights
            .iter()
            .zip(&new_weights)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        weights = new_weights;
        if change <= settings.irls_weight_tol_abs {
            break;
        }
    }
    let errors = errors_at(input, &theta);
    let scatter = inlier_sigma(
        &errors,
        robust_sigma(&errors, 0.0),
        settings.outlier_k_sigma,
        n_free,
    );
    Ok(RobustFit {
        theta,
        weights,
        errors,
        sigma: scatter.max(floor),
        iterations,
        converged,
    })
}

fn errors_at(input: &RobustInput<'_>, theta: &Theta) -> Vec<f64> {
    let scale = vec![1.0; input.y.len()];
    MagnitudeProblem {
        y: input.y,
        r: input.r,
        scale: &scale,
        prior: None,
        order: ModelOrder::Full,
    }
    .errors(theta)
}
