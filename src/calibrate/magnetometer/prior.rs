//! A previous calibration used as a Gaussian prior on the observables.

use nalgebra::{Matrix3, Vector3};

use super::model::{Matrix9, N_PARAMS, NormalisedPrior, OBSERVABLE_NAMES, Observable, S_UPPER};
use super::start::Scales;
use super::{MagCalError, MagnetometerCalibration, Result};

/// Largest asymmetry accepted in a prior matrix, relative to its largest element.
pub const PRIOR_SYMMETRY_REL: f64 = 1e-9;

/// How far a calibration is from a prior ([`MagnetometerPrior::distance_to`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PriorDistance {
    /// Squared Mahalanobis distance over the 9 observables.
    pub mahalanobis2: f64,
    /// The observable that differs most in its sigmas (a name of `covariance_order`).
    pub largest: &'static str,
    /// Its difference, calibration minus prior (nT for a bias, 1 for the matrix).
    pub largest_difference: f64,
    /// Its difference over the root of the summed variances.
    pub largest_sigmas: f64,
}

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
        let prior = Self {
            bias_nt: previous.bias(),
            matrix: previous.matrix(),
            covariance: previous.covariance,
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

    /// How far a pass calibrated without the prior (`alone`) is from it: the squared Mahalanobis
    /// distance of the difference of the observables under the sum of both covariances (chi2 with
    /// 9 degrees of freedom when both estimate one sensor), and the observable that differs most in
    /// its sigmas. `None` when the sum is singular.
    pub fn distance_to(&self, alone: &MagnetometerCalibration) -> Option<PriorDistance> {
        let other = Self {
            bias_nt: alone.bias(),
            matrix: alone.matrix(),
            covariance: alone.covariance,
        };
        let delta = other.observables() - self.observables();
        let sum = self.covariance + other.covariance;
        let d2 = (delta.transpose() * sum.try_inverse()? * delta)[(0, 0)];
        let (k, sigmas) = (0..N_PARAMS)
            .map(|k| (k, delta[k].abs() / sum[(k, k)].max(0.0).sqrt()))
            .max_by(|a, b| a.1.total_cmp(&b.1))?;
        (d2.is_finite() && d2 >= 0.0).then(|| PriorDistance {
            mahalanobis2: d2,
            largest: OBSERVABLE_NAMES[k],
            largest_difference: delta[k],
            largest_sigmas: sigmas,
        })
    }

    /// `[bias (nT), upper triangle of S]`.
    fn observables(&self) -> Observable {
        Observable::from_fn(|i, _| {
            if i < 3 {
                self.bias_nt[i]
            } else {
                let (r, c) = S_UPPER[i - 3];
                self.matrix[(r, c)]
            }
        })
    }

    /// The prior in the units of the data normalised by `scales`.
    pub(crate) fn normalised(&self, scales: &Scales) -> Result<NormalisedPrior> {
        let mut mean = Observable::zeros();
        mean.fixed_rows_mut::<3>(0)
            .copy_from(&(self.bias_nt / scales.meas));
        for (i, &(r, c)) in S_UPPER.iter().enumerate() {
            mean[3 + i] = self.matrix[(r, c)] / scales.matrix();
        }
        let d = Matrix9::from_diagonal(&Observable::from_fn(|i, _| {
            1.0 / if i < 3 { scales.meas } else { scales.matrix() }
        }));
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
