//! The serialisable result of a magnetometer calibration (the `magnetometer` object of the JSON
//! document; every field is described in the table of the [module doc](super)).

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use super::ModelOrderChoice;
use super::model::Matrix9;

/// How the calibration ended (the JSON `status`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum CalibrationStatus {
    /// The fit converged and the data alone determine every estimate within the budgets of
    /// [`super::MagCalSettings`].
    Converged,
    /// The fit converged but the pass does not turn the field through enough directions in the
    /// sensor frame: some combination (see `weakest_direction`) is poorly known from these data
    /// alone. With a prior, the estimate there comes from the prior.
    WeaklyObservable,
    /// The nonlinear refinement did not converge within its iteration budget.
    NotConverged,
}

impl CalibrationStatus {
    /// The snake_case name written in the JSON.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Converged => "converged",
            Self::WeaklyObservable => "weakly_observable",
            Self::NotConverged => "not_converged",
        }
    }

    /// The status in words, for the console and the report (`weakly observable`, ...).
    pub fn words(&self) -> &'static str {
        match self {
            Self::Converged => "converged",
            Self::WeaklyObservable => "weakly observable",
            Self::NotConverged => "not converged",
        }
    }
}

/// RMS of the magnitude residuals `|B_cal| - |B_ref|`, nT.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ResidualRms {
    /// Raw readings: `|B_meas| - |B_ref|`, all samples.
    pub before: f64,
    /// Calibrated: `|S^-1 (B_meas - b)| - |B_ref|`, all samples (outliers included).
    pub after: f64,
    /// Calibrated, outliers excluded.
    pub after_inliers: f64,
    /// The paper's bias-only fit: `|B_meas - b_paper| - |B_ref|`, all samples.
    pub paper: f64,
}

/// Observability of the calibration from the data alone (prior excluded).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Observability {
    /// Eigenvalues (ascending, sum 1) of the mean of `u u^T` over the calibrated field directions
    /// `u` in sensor axes: `[1/3, 1/3, 1/3]` for directions spread evenly over the sphere, near
    /// `[0, 0, 1]` when the field stays along one sensor axis.
    pub direction_spread: [f64; 3],
    /// Unit vector in sensor axes of the bias direction the data know least (largest eigenvalue of
    /// the data-only bias covariance; sign chosen so its largest component is positive).
    pub weakest_direction: [f64; 3],
    /// 1-sigma of the bias along `weakest_direction` from the data alone, nT.
    pub weakest_bias_sigma_nt: f64,
    /// Largest 1-sigma of a matrix element from the data alone.
    pub largest_matrix_sigma: f64,
    /// Ratio of the largest to the smallest eigenvalue of the data-only Fisher information in the
    /// normalised parameters.
    pub condition_number: f64,
    /// The observables (names of `covariance_order`) whose data-only sigma of the full model,
    /// referred to the field, exceeds its budget: what this geometry cannot determine. Empty in a
    /// document of an earlier calval.
    #[serde(default)]
    pub weak_parameters: Vec<String>,
}

/// The calibration of one magnetometer from one pass (the JSON object `magnetometer`, written and
/// read as [`crate::io::magnetometer_json::MagnetometerDocument`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(
    into = "crate::io::magnetometer_json::MagnetometerDocument",
    try_from = "crate::io::magnetometer_json::MagnetometerDocument"
)]
pub struct MagnetometerCalibration {
    /// The estimator: `attitude_independent_lm_huber`.
    pub method: String,
    /// How the fit ended.
    pub status: CalibrationStatus,
    /// Bias `b` in sensing axes, nT.
    pub bias_nt: Vector3<f64>,
    /// 1-sigma of each bias component, nT.
    pub bias_sigma_nt: Vector3<f64>,
    /// The observable matrix `S` (symmetric positive definite), see `matrix_convention`.
    pub matrix: Matrix3<f64>,
    /// 1-sigma of each element of `matrix`.
    pub matrix_sigma: Matrix3<f64>,
    /// `symmetric`: `matrix` is `S` of `M = S R` with the unobservable rotation `R` taken as identity.
    pub matrix_convention: String,
    /// Residual RMS before and after calibration.
    pub residual_rms_nt: ResidualRms,
    /// The paper's bias-only estimate, eq. (4), sensing axes, nT.
    pub paper_bias_nt: Vector3<f64>,
    /// 1-sigma of the paper's bias from its own residual scatter, nT.
    pub paper_bias_sigma_nt: Vector3<f64>,
    /// Same as `observability.weakest_direction` (repeated at top level for quick reading), unit,
    /// sensing axes.
    pub weakest_direction: Vector3<f64>,
    /// Observability details.
    pub observability: Observability,
    /// Indices (0-based, into the samples given to the calibration) of samples flagged as outliers.
    pub outliers: Vec<usize>,
    /// Number of samples used.
    pub sample_count: usize,
    /// Noise level behind the sigmas, nT: the larger of the given sensor noise and the residual
    /// scatter.
    pub noise_sigma_nt: f64,
    /// Starting point of the refinement: `linear_centred`, `linear_scale`, `bias_only`, `prior` or
    /// `sdp`.
    pub start: String,
    /// Levenberg-Marquardt iterations summed over the robust reweightings.
    pub iterations: u64,
    /// True when a prior calibration entered the fit.
    pub prior_used: bool,
    /// Names of the rows and columns of `covariance`.
    pub covariance_order: Vec<String>,
    /// Full covariance of `[bias (nT), upper triangle of matrix]` (nT^2, nT, 1).
    pub covariance: Matrix9,
    /// The model order the data support, and why ([`super::order`]).
    pub model_order: ModelOrderChoice,
}

impl MagnetometerCalibration {
    /// The bias as a vector, nT.
    pub fn bias(&self) -> Vector3<f64> {
        self.bias_nt
    }

    /// The matrix `S`.
    pub fn matrix(&self) -> Matrix3<f64> {
        self.matrix
    }

    /// Applies the calibration to a reading: `S^-1 (B_meas - b)`, nT; `None` if `S` is singular.
    pub fn correct(&self, b_meas_nt: &Vector3<f64>) -> Option<Vector3<f64>> {
        self.matrix()
            .try_inverse()
            .map(|s_inv| s_inv * (b_meas_nt - self.bias()))
    }
}
