//! Attitude-independent magnetometer calibration against the reference field magnitude along the
//! orbit: the paper's bias-only method and a full bias + matrix fit, with 1-sigma uncertainties,
//! a robust loss, an observability analysis and an optional prior.
//!
//! # Model
//! ```text
//! B_meas_k = M B_true_k + b + noise,      |B_true_k| = |B_ref_k|  (IGRF at the sample's position)
//! ```
//! Only magnitudes are compared, so no attitude is needed. Write `M = S R` (polar decomposition) with
//! `S = (M M^T)^(1/2)` symmetric positive definite and `R` a rotation. Since
//! `|M^-1 (B_meas - b)| = |R^T S^-1 (B_meas - b)| = |S^-1 (B_meas - b)|`, magnitudes determine `S`
//! (6 parameters) and `b` (3) but never `R`: a rotation of the sensor (misalignment) is invisible
//! without attitude. calval reports **`matrix = S`, the symmetric part, with the rotation assumed
//! identity** (`matrix_convention: "symmetric"`). To compare with a known `M`, compare with
//! `(M M^T)^(1/2)`; to apply the calibration use `B_cal = S^-1 (B_meas - b)`, which is the true field
//! up to the unobservable rotation `R`.
//!
//! # Estimators
//! 1. The paper's method, eq. (4): `Phi(b) = sum_k (|B_ref_k| - |B_meas_k - b|)^2`, minimised by
//!    Levenberg-Marquardt from the centred linear bias-only estimate. Reported as `paper_bias_nt`.
//! 2. The full fit: a linear centred start in the spirit of TWOSTEP ([`linear`]), then nonlinear least
//!    squares on `e_k = |S^-1 (B_meas_k - b)| - |B_ref_k|` with the Levenberg-Marquardt solver of
//!    [`crate::calibrate::lm`] (an argmin `Solver`). `S^-2 = L L^T` with `L` lower triangular and
//!    positive (exponential) diagonal, so `S` stays positive definite ([`model`]). The start is the
//!    lowest-cost of the linear estimate, the bias with one scale (any unit), the bias-only estimate
//!    with `S = I`, the prior and (feature `sdp`) the semidefinite ellipsoid fit. The simpler models
//!    (bias alone, bias and per-axis scale) are fitted beside it and the reported one is chosen by
//!    an information criterion among those the data determine ([`order`], key `model_order`).
//! 3. Robustness: Huber loss by iteratively reweighted least squares; samples whose final residual
//!    exceeds `outlier_k_sigma` sigmas are listed in `outliers`.
//! 4. Uncertainty: covariance `(J^T W J / sigma^2 + prior information)^-1` from the Fisher
//!    information, mapped to `b` and `S`; `sigma` is the larger of the given sensor noise and the
//!    residual scatter.
//! 5. Observability: from the data-only information, the bias direction with the largest sigma
//!    (`weakest_direction`) and the spread of field directions in the sensor frame. When the data
//!    alone leave a bias sigma above `bias_sigma_max_nt` or a matrix sigma above `matrix_sigma_max`
//!    the status is `weakly_observable`: the estimate is not trusted without a prior, and the sigmas
//!    say by how much.
//! 6. Prior: a previous calibration with its covariance adds the Gaussian penalty
//!    `(q - q_prior)^T C^-1 (q - q_prior)` on `q = [b, upper triangle of S]`.
//!
//! # JSON (`magnetometer` object of the calibration document)
//! | key | type | unit | meaning |
//! | --- | --- | --- | --- |
//! | `method` | string | | `attitude_independent_lm_huber` |
//! | `status` | string | | `converged`, `weakly_observable` or `not_converged` |
//! | `bias_nt` | `[3]` | nT | bias `b` in sensing axes |
//! | `bias_sigma_nt` | `[3]` | nT | 1-sigma of `bias_nt` (prior included) |
//! | `matrix` | `[3][3]` rows | 1 | symmetric `S` of `M = S R`, rotation `R` taken as identity |
//! | `matrix_sigma` | `[3][3]` rows | 1 | 1-sigma of each element of `matrix` |
//! | `matrix_convention` | string | | `symmetric` |
//! | `residual_rms_nt.before` | number | nT | RMS of `|B_meas| - |B_ref|` (raw) |
//! | `residual_rms_nt.after` | number | nT | RMS of `|S^-1 (B_meas - b)| - |B_ref|`, all samples |
//! | `residual_rms_nt.after_inliers` | number | nT | the same without the outliers |
//! | `residual_rms_nt.paper` | number | nT | RMS of `|B_meas - paper_bias| - |B_ref|` |
//! | `paper_bias_nt` | `[3]` | nT | the paper's bias-only estimate, eq. (4) |
//! | `paper_bias_sigma_nt` | `[3]` | nT | its 1-sigma from its own residual scatter |
//! | `weakest_direction` | `[3]` | unit | sensor-axes direction in which the data know the bias least |
//! | `observability.direction_spread` | `[3]` | 1 | ascending eigenvalues of mean `u u^T`, `u` the calibrated field direction (1/3 each: isotropic) |
//! | `observability.weakest_direction` | `[3]` | unit | as `weakest_direction` |
//! | `observability.weakest_bias_sigma_nt` | number | nT | data-only bias 1-sigma along it |
//! | `observability.largest_matrix_sigma` | number | 1 | data-only largest matrix-element 1-sigma |
//! | `observability.condition_number` | number | 1 | of the data-only information (normalised parameters) |
//! | `outliers` | `[int]` | | 0-based sample indices with residual > `outlier_k_sigma` sigma |
//! | `sample_count` | int | | samples used |
//! | `noise_sigma_nt` | number | nT | noise level behind the sigmas |
//! | `observability.weak_parameters` | `[string]` | | names of `covariance_order` whose data-only sigma (full model, referred to the field) exceeds its budget |
//! | `start` | string | | `linear_centred`, `linear_scale`, `bias_only`, `prior` or `sdp` |
//! | `iterations` | int | | LM iterations over all reweightings |
//! | `prior_used` | bool | | a prior entered the fit |
//! | `covariance_order` | `[9]` string | | `bias_x_nt` .. `bias_z_nt`, `matrix_xx`, `matrix_xy`, `matrix_xz`, `matrix_yy`, `matrix_yz`, `matrix_zz` |
//! | `covariance` | `[9][9]` | nT^2, nT, 1 | full covariance in that order (used as the next prior) |
//! | `model_order.order` | string | | `bias` (`S = I`), `bias_scale` (`S` diagonal) or `full`: the model reported ([`order`]) |
//! | `model_order.reason` | string | | why, in words, with each order's criterion |
//! | `model_order.candidates[]` | objects | | `order`, `criterion` (robust BIC), `converged`, `determined` (by the data alone) |
//!
//! Elements of `matrix` that the chosen `model_order` fixes (the off-diagonals of `bias_scale`,
//! all of `S` for `bias`) are reported at their fixed value with the sigma the full model's
//! information gives them, without correlations: what this data set could say of them.
//!
//! # Units and frames
//! Fields and biases in nT in the magnetometer's sensing axes; the matrix is dimensionless. A
//! magnetometer read in raw counts (spacecraft file `[telemetry] mag_unit = "counts"`) is calibrated
//! in counts times its nominal `nt_per_count` (1 when none is declared): `bias_nt` is then in those
//! units and `matrix` in them per nT, so that `S^-1 (B_meas - b)` is still the field in nT. No
//! start assumes a near-identity matrix ([`start`]); the budgets of the status are referred to the
//! field (divided by the mean diagonal of `S`).
//!
//! # References
//! Paper eq. (3), (4); R. Alonso and M. D. Shuster, J. Astronaut. Sci. 50 (2002) 433-451 and 477-490;
//! K. Madsen, H. B. Nielsen, O. Tingleff, "Methods for non-linear least squares problems" (2004).

mod fit;
pub mod linear;
pub mod model;
pub mod order;
mod prior;
mod result;
#[cfg(feature = "sdp")]
pub mod sdp;
mod settings;
pub mod start;
mod uncertainty;

use nalgebra::{Matrix3, Vector3};
use thiserror::Error;

pub use model::ModelOrder;
pub use order::{ModelOrderChoice, OrderCandidate};
pub use prior::{MagnetometerPrior, PRIOR_SYMMETRY_REL, PriorDistance};
pub use result::{CalibrationStatus, MagnetometerCalibration, Observability, ResidualRms};
pub use settings::MagCalSettings;

use model::{Matrix9, NormalisedPrior, OBSERVABLE_NAMES, S_UPPER};
use start::{PaperFit, Scales};

/// Fewest samples accepted (9 parameters and some redundancy).
pub const MIN_SAMPLES: usize = 12;
/// The `method` string of the full fit.
pub const METHOD: &str = "attitude_independent_lm_huber";

/// Errors of the magnetometer calibration: bad input only (convergence is a status).
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum MagCalError {
    /// The measured and reference series differ in length.
    #[error("{measured} measured vectors but {reference} reference magnitudes")]
    LengthMismatch {
        /// Measured vectors given.
        measured: usize,
        /// Reference magnitudes given.
        reference: usize,
    },
    /// Too few samples.
    #[error("{found} samples, at least {needed} needed")]
    TooFewSamples {
        /// Samples given.
        found: usize,
        /// Samples needed.
        needed: usize,
    },
    /// A sample is not finite, or its reference magnitude is not positive.
    #[error("sample {index}: {what} = {value} is not a finite (positive for the reference) number")]
    BadSample {
        /// 0-based sample index.
        index: usize,
        /// `measured` or `reference`.
        what: &'static str,
        /// The offending value.
        value: f64,
    },
    /// A setting out of its range.
    #[error("setting {name} = {value} must be a positive finite number")]
    Setting {
        /// Setting name.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// The prior calibration cannot be used.
    #[error("prior calibration: {reason}")]
    Prior {
        /// What is wrong.
        reason: &'static str,
    },
    /// The solver failed on its input (non-finite cost, wrong sizes).
    #[error("least-squares solver: {reason}")]
    Solver {
        /// The solver's message.
        reason: String,
    },
}

/// Result alias of this module.
pub type Result<T> = std::result::Result<T, MagCalError>;

/// Calibrates a magnetometer from measured vectors (nT, sensing axes) and the reference field
/// magnitude at each sample (nT, e.g. IGRF at the SGP4 position). No attitude is needed. See the
/// module doc for the model, the estimators and the fields of the result.
pub fn calibrate(
    b_meas_nt: &[Vector3<f64>],
    b_ref_norm_nt: &[f64],
    settings: &MagCalSettings,
    prior: Option<&MagnetometerPrior>,
) -> Result<MagnetometerCalibration> {
    settings.validate()?;
    check_inputs(b_meas_nt, b_ref_norm_nt)?;
    let scales = Scales::of(b_meas_nt, b_ref_norm_nt);
    let y: Vec<Vector3<f64>> = b_meas_nt.iter().map(|b| b / scales.meas).collect();
    let r: Vec<f64> = b_ref_norm_nt.iter().map(|b| b / scales.field_nt).collect();
    let prior_n = prior.map(|p| p.normalised(&scales)).transpose()?;
    let paper = start::paper_method(&y, &r, settings)?;
    let (start, theta0) = start::choose_start(&y, &r, &paper.0, prior_n.as_ref());
    let input = fit::RobustInput {
        y: &y,
        r: &r,
        prior: prior_n.as_ref(),
        sigma_given: settings.noise_sigma_nt.map(|s| s / scales.field_nt),
    };
    let full = fit::robust(&input, &theta0, ModelOrder::Full, settings)?;
    let chosen = order::choose(&input, full, &scales, settings)?;
    let parts = Parts {
        y: &y,
        r: &r,
        scales,
        prior: prior_n.as_ref(),
        paper,
        start,
    };
    assemble(&parts, &chosen, settings)
}

fn check_inputs(b_meas_nt: &[Vector3<f64>], b_ref_norm_nt: &[f64]) -> Result<()> {
    if b_meas_nt.len() != b_ref_norm_nt.len() {
        return Err(MagCalError::LengthMismatch {
            measured: b_meas_nt.len(),
            reference: b_ref_norm_nt.len(),
        });
    }
    if b_meas_nt.len() < MIN_SAMPLES {
        return Err(MagCalError::TooFewSamples {
            found: b_meas_nt.len(),
            needed: MIN_SAMPLES,
        });
    }
    for (index, (b, r)) in b_meas_nt.iter().zip(b_ref_norm_nt).enumerate() {
        if let Some(&value) = b.iter().find(|v| !v.is_finite()) {
            return Err(MagCalError::BadSample {
                index,
                what: "measured",
                value,
            });
        }
        if !(r.is_finite() && *r > 0.0) {
            return Err(MagCalError::BadSample {
                index,
                what: "reference",
                value: *r,
            });
        }
    }
    Ok(())
}

/// What [`assemble`] needs besides the robust fit.
struct Parts<'a> {
    y: &'a [Vector3<f64>],
    r: &'a [f64],
    scales: Scales,
    prior: Option<&'a NormalisedPrior>,
    paper: PaperFit,
    start: &'static str,
}

fn rms(values: impl Iterator<Item = f64>) -> f64 {
    let (sum, n) = values.fold((0.0, 0usize), |(s, n), v| (s + v * v, n + 1));
    (sum / n.max(1) as f64).sqrt()
}

/// Covariance (prior included) of the chosen order, its fixed parameters as the full model's
/// information says, and the data-only observability of the full model at the fitted point.
fn uncertainty_and_observability(
    parts: &Parts<'_>,
    chosen: &order::Chosen,
    settings: &MagCalSettings,
) -> Result<(Matrix9, Observability)> {
    let fit = &chosen.fit;
    let scales = &parts.scales;
    let info = uncertainty::information(
        parts.y,
        parts.r,
        &fit.weights,
        fit.sigma,
        parts.prior,
        &fit.theta,
    )?;
    let full = ModelOrder::Full;
    let (cov, _) = uncertainty::observable_covariance(
        &info.total,
        &fit.theta,
        chosen.choice.order,
        uncertainty::Fixed::AsFull,
    );
    let cov = scales.denormalise(&cov);
    let (cov_data, condition) =
        uncertainty::observable_covariance(&info.data, &fit.theta, full, uncertainty::Fixed::Known);
    let cov_data = scales.denormalise(&cov_data);
    let (weak_var, weak_dir) =
        uncertainty::weakest(&cov_data.fixed_view::<3, 3>(0, 0).into_owned());
    let unit = order::mean_diagonal(&model::shape_matrix(&fit.theta)) * scales.matrix();
    let sd = |i: usize| cov_data[(i, i)].max(0.0).sqrt();
    let weak_parameters = OBSERVABLE_NAMES
        .iter()
        .enumerate()
        .filter(|&(i, _)| {
            let limit = if i < 3 {
                settings.bias_sigma_max_nt
            } else {
                settings.matrix_sigma_max
            };
            sd(i) / unit > limit
        })
        .map(|(_, name)| (*name).to_owned())
        .collect();
    let observability = Observability {
        direction_spread: uncertainty::direction_spread(parts.y, &fit.theta),
        weakest_direction: weak_dir.into(),
        weakest_bias_sigma_nt: weak_var.sqrt(),
        largest_matrix_sigma: (3..9).map(sd).fold(0.0, f64::max),
        condition_number: condition,
        weak_parameters,
    };
    Ok((cov, observability))
}

fn status_of(chosen: &order::Chosen) -> CalibrationStatus {
    match (chosen.fit.converged, chosen.determined) {
        (false, _) => CalibrationStatus::NotConverged,
        (true, false) => CalibrationStatus::WeaklyObservable,
        (true, true) => CalibrationStatus::Converged,
    }
}

fn residual_rms(parts: &Parts<'_>, fit: &fit::RobustFit, outlier_threshold: f64) -> ResidualRms {
    let rho = parts.scales.field_nt;
    ResidualRms {
        before: rms(parts
            .y
            .iter()
            .zip(parts.r)
            .map(|(y, r)| y.norm() * parts.scales.meas - r * rho)),
        after: rho * rms(fit.errors.iter().copied()),
        after_inliers: rho
            * rms(fit
                .errors
                .iter()
                .copied()
                .filter(|e| e.abs() <= outlier_threshold)),
        paper: rho * parts.paper.2,
    }
}

fn assemble(
    parts: &Parts<'_>,
    chosen: &order::Chosen,
    settings: &MagCalSettings,
) -> Result<MagnetometerCalibration> {
    let fit = &chosen.fit;
    let meas = parts.scales.meas;
    let (cov, observability) = uncertainty_and_observability(parts, chosen, settings)?;
    let q = model::observables(&fit.theta);
    let sd = |i: usize| cov[(i, i)].max(0.0).sqrt();
    let s = model::shape_matrix(&fit.theta) * parts.scales.matrix();
    let mut matrix_sigma = Matrix3::zeros();
    for (k, &(i, j)) in S_UPPER.iter().enumerate() {
        matrix_sigma[(i, j)] = sd(3 + k);
        matrix_sigma[(j, i)] = sd(3 + k);
    }
    let outlier_threshold = settings.outlier_k_sigma * fit.sigma;
    let (paper_b, paper_cov, _) = &parts.paper;
    Ok(MagnetometerCalibration {
        method: METHOD.to_owned(),
        status: status_of(chosen),
        bias_nt: Vector3::new(q[0] * meas, q[1] * meas, q[2] * meas),
        bias_sigma_nt: Vector3::new(sd(0), sd(1), sd(2)),
        matrix: s,
        matrix_sigma,
        matrix_convention: "symmetric".to_owned(),
        residual_rms_nt: residual_rms(parts, fit, outlier_threshold),
        paper_bias_nt: paper_b * meas,
        paper_bias_sigma_nt: Vector3::from_fn(|i, _| paper_cov[(i, i)].max(0.0).sqrt() * meas),
        weakest_direction: Vector3::from(observability.weakest_direction),
        observability,
        outliers: (0..fit.errors.len())
            .filter(|&k| fit.errors[k].abs() > outlier_threshold)
            .collect(),
        sample_count: parts.y.len(),
        noise_sigma_nt: fit.sigma * parts.scales.field_nt,
        start: parts.start.to_owned(),
        iterations: fit.iterations,
        prior_used: parts.prior.is_some(),
        covariance_order: OBSERVABLE_NAMES.iter().map(|s| (*s).to_owned()).collect(),
        covariance: cov,
        model_order: chosen.choice.clone(),
    })
}

#[cfg(test)]
mod tests;
