//! The `magnetometer` object of `calval magcal`'s document, of `result.json` and of the history
//! documents, made from and read into a typed
//! [`MagnetometerCalibration`](crate::calibrate::magnetometer::MagnetometerCalibration). Its keys
//! are a contract (the table in [`crate::calibrate::magnetometer`]): vectors as `[x, y, z]` in
//! sensing axes, matrices and the covariance as rows.

use nalgebra::{SMatrix, Vector3};
use serde::{Deserialize, Serialize};

use crate::calibrate::magnetometer::{
    CalibrationStatus, MagnetometerCalibration, ModelOrderChoice, Observability, ResidualRms,
};
use crate::frames::{matrix_of_rows, rows_of as rows};

/// Rows and columns of the covariance: bias (3) and the upper triangle of the matrix (6).
const COVARIANCE_SIZE: usize = 9;

/// The document form, key for key.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[allow(missing_docs)] // each key is documented in the module table of `calibrate::magnetometer`
pub struct MagnetometerDocument {
    pub method: String,
    pub status: CalibrationStatus,
    pub bias_nt: [f64; 3],
    pub bias_sigma_nt: [f64; 3],
    pub matrix: [[f64; 3]; 3],
    pub matrix_sigma: [[f64; 3]; 3],
    pub matrix_convention: String,
    pub residual_rms_nt: ResidualRms,
    pub paper_bias_nt: [f64; 3],
    pub paper_bias_sigma_nt: [f64; 3],
    pub weakest_direction: [f64; 3],
    pub observability: Observability,
    pub outliers: Vec<usize>,
    pub sample_count: usize,
    pub noise_sigma_nt: f64,
    pub start: String,
    pub iterations: u64,
    pub prior_used: bool,
    pub covariance_order: Vec<String>,
    pub covariance: Vec<Vec<f64>>,
    #[serde(default)]
    pub model_order: ModelOrderChoice,
}

impl From<MagnetometerCalibration> for MagnetometerDocument {
    fn from(c: MagnetometerCalibration) -> Self {
        Self {
            method: c.method,
            status: c.status,
            bias_nt: c.bias_nt.into(),
            bias_sigma_nt: c.bias_sigma_nt.into(),
            matrix: rows(&c.matrix),
            matrix_sigma: rows(&c.matrix_sigma),
            matrix_convention: c.matrix_convention,
            residual_rms_nt: c.residual_rms_nt,
            paper_bias_nt: c.paper_bias_nt.into(),
            paper_bias_sigma_nt: c.paper_bias_sigma_nt.into(),
            weakest_direction: c.weakest_direction.into(),
            observability: c.observability,
            outliers: c.outliers,
            sample_count: c.sample_count,
            noise_sigma_nt: c.noise_sigma_nt,
            start: c.start,
            iterations: c.iterations,
            prior_used: c.prior_used,
            covariance_order: c.covariance_order,
            covariance: c
                .covariance
                .row_iter()
                .map(|r| r.iter().copied().collect())
                .collect(),
            model_order: c.model_order,
        }
    }
}

impl TryFrom<MagnetometerDocument> for MagnetometerCalibration {
    type Error = String;

    /// Refuses a covariance that is not 9 x 9.
    fn try_from(d: MagnetometerDocument) -> Result<Self, String> {
        let square = d.covariance.len() == COVARIANCE_SIZE
            && d.covariance.iter().all(|r| r.len() == COVARIANCE_SIZE);
        if !square {
            return Err(format!(
                "magnetometer.covariance must be {COVARIANCE_SIZE} rows of {COVARIANCE_SIZE} numbers"
            ));
        }
        Ok(Self {
            method: d.method,
            status: d.status,
            bias_nt: Vector3::from(d.bias_nt),
            bias_sigma_nt: Vector3::from(d.bias_sigma_nt),
            matrix: matrix_of_rows(&d.matrix),
            matrix_sigma: matrix_of_rows(&d.matrix_sigma),
            matrix_convention: d.matrix_convention,
            residual_rms_nt: d.residual_rms_nt,
            paper_bias_nt: Vector3::from(d.paper_bias_nt),
            paper_bias_sigma_nt: Vector3::from(d.paper_bias_sigma_nt),
            weakest_direction: Vector3::from(d.weakest_direction),
            observability: d.observability,
            outliers: d.outliers,
            sample_count: d.sample_count,
            noise_sigma_nt: d.noise_sigma_nt,
            start: d.start,
            iterations: d.iterations,
            prior_used: d.prior_used,
            covariance_order: d.covariance_order,
            covariance: SMatrix::from_fn(|r, k| d.covariance[r][k]),
            model_order: d.model_order,
        })
    }
}
