//! Settings of the magnetometer calibration, with documented defaults and a `validate()`.

use super::{MagCalError, Result};

/// Settings of [`super::calibrate`]. `Default` gives the documented values.
#[derive(Debug, Clone, PartialEq)]
pub struct MagCalSettings {
    /// Sensor noise, nT per axis (1 sigma), e.g. the spacecraft file's `noise_sigma_nt`. The fit uses
    /// the larger of this and the scatter of the magnitude residuals, so that model errors it does not
    /// know about (IGRF, on-board fields) do not make the reported sigmas optimistic. `None`: the
    /// residual scatter alone. Default `None`.
    pub noise_sigma_nt: Option<f64>,
    /// Huber threshold in noise sigmas: residuals beyond it get weight `k sigma / |e|` (default 1.345,
    /// 95 % efficiency on Gaussian noise).
    pub huber_k_sigma: f64,
    /// Samples whose final residual exceeds this many sigmas are listed as outliers (default 5).
    pub outlier_k_sigma: f64,
    /// Largest number of robust reweightings (IRLS iterations, default 20).
    pub irls_max_iterations: u32,
    /// IRLS stops when no weight changes by more than this (default 1e-4).
    pub irls_weight_tol_abs: f64,
    /// Largest number of Levenberg-Marquardt iterations per fit (default 100).
    pub lm_max_iterations: u64,
    /// LM converged when a step lowers the cost by less than this fraction (default 1e-12).
    pub lm_cost_tol_rel: f64,
    /// Status `weakly_observable` when the data alone leave a bias direction with a 1-sigma above
    /// this, nT (default 50, the acceptance budget of the bias).
    pub bias_sigma_max_nt: f64,
    /// Status `weakly_observable` when the data alone leave a matrix element with a 1-sigma above
    /// this (default 2e-3, the acceptance budget of the matrix).
    pub matrix_sigma_max: f64,
}

impl Default for MagCalSettings {
    fn default() -> Self {
        Self {
            noise_sigma_nt: None,
            huber_k_sigma: 1.345,
            outlier_k_sigma: 5.0,
            irls_max_iterations: 20,
            irls_weight_tol_abs: 1e-4,
            lm_max_iterations: 100,
            lm_cost_tol_rel: 1e-12,
            bias_sigma_max_nt: 50.0,
            matrix_sigma_max: 2e-3,
        }
    }
}

impl MagCalSettings {
    /// Checks every setting; the error names the first bad one.
    pub fn validate(&self) -> Result<()> {
        let positive = |name: &'static str, value: f64| {
            if value > 0.0 && value.is_finite() {
                Ok(())
            } else {
                Err(MagCalError::Setting { name, value })
            }
        };
        if let Some(sigma) = self.noise_sigma_nt {
            positive("noise_sigma_nt", sigma)?;
        }
        positive("huber_k_sigma", self.huber_k_sigma)?;
        positive("outlier_k_sigma", self.outlier_k_sigma)?;
        positive("irls_weight_tol_abs", self.irls_weight_tol_abs)?;
        positive("lm_cost_tol_rel", self.lm_cost_tol_rel)?;
        positive("bias_sigma_max_nt", self.bias_sigma_max_nt)?;
        positive("matrix_sigma_max", self.matrix_sigma_max)?;
        positive("irls_max_iterations", f64::from(self.irls_max_iterations))?;
        positive("lm_max_iterations", self.lm_max_iterations as f64)?;
        Ok(())
    }
}
