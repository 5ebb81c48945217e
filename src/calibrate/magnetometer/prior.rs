//! A previous calibration used as a Gaussian prior on the observables.

use nalgebra::{Matrix3, Vector3};

use super::model::{Matrix9, N_PARAMS, NormalisedPrior, Observable, S_UPPER};
use super::{MagCalError, MagnetometerCalibration, Result};

/// Largest asymmetry accepted in a prior matrix, relative to its largest element.
pub const PRIOR_SYMMETRY_REL: f64 = 1e-9;

/// A prior calibration: mean and covariance of `[bias (nT), upper triangle of S]`.
#[derive(Debug, Clone, PartialEq)]
pub struct MagnetometerPrior {
    /// Prior bias, nT.
    pub bias_nt: Vector3<f64>,
    /// Prior symmetric matrix `S`.
    pub matrix: Matrix3<f64>,
    /// Covariance in the order of [`super::model::OBSERVABLE_NAMES`] (nT^2, nT, 1).
    pub covariance: Matrix9,
}

impl MagnetometerPrior {
    /// The prior that a previous calibration gives: its estimates and full covariance.
    pub fn from_calibration(previous: &MagnetometerCalibration) -> Result<Self> {
        let covariance = previous.covariance_matrix().ok_or(MagCalError::Prior {
            reason: "the covariance is not a 9x9 matrix",
        })?;
        let prior = Self {
            bias_nt: previous.bias(),
            matrix: previous.matrix(),
            covariance,
        };
        prior.validate()?;
        Ok(prior)
    }

    /// Checks finiteness, symmetry of the matrix and positive definiteness of the covariance.
    pub fn validate(&self) -> Result<()> {
        let finite = self
            .bias_nt
            .iter()
            .chain(self.matrix.iter())
            .chain(self.covariance.iter())
            .all(|v| v.is_finite());
        if !finite {
            return Err(MagCalError::Prior {
                reason: "a value is not finite",
            });
        }
        let asym = (self.matrix - self.matrix.transpose()).abs().max();
        if asym > PRIOR_SYMMETRY_REL * self.matrix.abs().max() {
            return Err(MagCalError::Prior {
                reason: "the matrix is not symmetric",
            });
        }
        if self.matrix.cholesky().is_none() {
            return Err(MagCalError::Prior {
                reason: "the matrix is not positive definite",
            });
        }
        if self.covariance.cholesky().is_none() {
            return Err(MagCalError::Prior {
                reason: "the covariance is not positive definite",
            });
        }
        Ok(())
    }

    /// The prior in the units of data normalised by `rho_nt`.
    pub(crate) fn normalised(&self, rho_nt: f64) -> Result<NormalisedPrior> {
        let mut mean = Observable::zeros();
        mean.fixed_rows_mut::<3>(0)
            .copy_from(&(self.bias_nt / rho_nt));
        for (i, &(r, c)) in S_UPPER.iter().enumerate() {
            mean[3 + i] = self.matrix[(r, c)];
        }
        let d =
            Matrix9::from_diagonal(&Observable::from_fn(
                |i, _| if i < 3 { 1.0 / rho_nt } else { 1.0 },
            ));
        let cov = d * self.covariance * d;
        let information = cov.try_inverse().ok_or(MagCalError::Prior {
            reason: "the covariance is singular",
        })?;
        let chol = ((information + information.transpose()) * 0.5)
            .cholesky()
            .ok_or(MagCalError::Prior {
                reason: "the covariance is not positive definite",
            })?;
        debug_assert_eq!(mean.len(), N_PARAMS);
        Ok(NormalisedPrior {
            mean,
            sqrt_information: chol.l().transpose(),
        })
    }
}
