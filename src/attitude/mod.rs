//! Attitude reconstruction: the batch least-squares fit of the motion to the measured field
//! directions (paper eq. (6)), found without a user guess.
//!
//! # The fit
//! Unknowns xi = (vector part of `q_orb_to_body` at t0, body rate relative to the orbital frame at
//! t0), t0 the first telemetry sample; optionally the magnet's dipole scale and a joint magnetometer
//! calibration (bias and a lower-triangular refinement of the correction matrix). The motion model is
//! paper eqs. (1) and (2) with every torque ([`model`]); the cost is
//!
//! ```text
//! eq. (6):  Phi(xi) = sum_k | b_pred^k - b_meas^k |^2 / sigma_dir,k^2      (direction residual)
//! joint:    Phi      = sum_k | A(t_k) B_o^k - D^T C (B_meas^k - b) |^2 / sigma^2   (vector residual, nT)
//!           + sum_j | s_meas^j - A(t_j) s_o^j |^2 / sigma_sun,j^2                    (Sun term)
//!           + sum_p (S_p - n_p . A(t_p) s_o^p)^2 / sigma_p^2        (photodiode Sun term)
//! ```
//!
//! The Sun term takes Sun directions from a Sun sensor that gives them (`AttitudeInput::sun_body`)
//! or, as the photodiodes measure it, one scalar equation per lit photodiode and a one-sided bound
//! per unlit one ([`sun_photodiodes`], `AttitudeInput::sun_photodiodes`).
//!
//! (the search weighs the vector residual so, the final estimate in the sensor's axes,
//! `| (B_meas - b) - ((I + L) C0)^-1 D A(t_k) B_o^k |^2 / sigma^2`, the maximum likelihood) with a Huber loss on each sample's residual, minimised by a Levenberg-Marquardt trust-region
//! solver written against argmin's `Solver` trait ([`crate::calibrate::lm`], shared with the magnetometer calibration), Jacobians by forward-mode automatic
//! differentiation through the integration ([`crate::dynamics::jet`]), checked against central differences.
//!
//! # Global start
//! [`search`] and `continuation`: a low-discrepancy (Halton) set over the rotation about the first
//! measured field direction (the rest of the attitude sphere is fixed by that direction) times the
//! rate along it within a bound the data suggest (the field's apparent rotation in the sensor frame
//! gives the rate across it), screened on a short arc, the best refined in parallel (rayon); the
//! distinct minima (up to `SearchSettings::carried`, those within `carry_cost_rel` of the best or
//! fitting within the noise) carried in parallel over growing arcs to the whole pass. When none of
//! them fits the whole pass within the noise (reduced chi-square under `chi2_converged`) with a
//! plausible joint calibration, a back-off attempt runs from the bias the first attempt estimated
//! on the whole pass (the initial bias's error is what makes the short arcs ambiguous): a longer
//! search arc, twice the candidates, the half-turn mirrors of every minimum, slower arc growth, the
//! bias alone refined jointly from shorter arcs on, the matrix from `CALIBRATION_ARC_SHARE`. The
//! matrix refinement has a Gaussian prior (`FitSettings::refinement_sigma`).
//!
//! # Long passes
//! When even that does not fit the whole pass within the noise, `windows` fits overlapping
//! windows, each started from the motion of the one before, and stitches them.
//!
//! # Layers
//! Lowest first; each module imports only modules before it in this list (checked by the test in
//! `layering.rs`), and nothing here imports `crate::simulate`:
//!
//! 1. the leaves: [`sun_photodiodes`], `input`, `settings`, `request` (the `FitRequest`
//!    of input, spacecraft, calibration and settings that the fit carries down, and
//!    [`InitialState`]), [`model`], `problem`, `result`, [`analysis`], [`output`];
//! 2. the arc fit: `arc` (the context of a pass, the solve of one arc from a start), then `finish`
//!    (the fit of a minimum: polish, covariance, statistics; the refinement from a previous one);
//! 3. the global search: `continuation` (minima carried over growing arcs, the fit from a known
//!    start), then [`search`] (candidates, the search arc, the back-off);
//! 4. windows and gap arcs: `windows` (overlapping windows, stitching), then `gaps` (arcs cut at
//!    the gaps, each fitted by the entry point, which passes itself down);
//! 5. the entry points: `fit` ([`fit_attitude`], [`fit_attitude_from`], [`refine_fit`],
//!    [`refine_fit_same_shape`], [`residual_rms_deg_at`]), which decides windows and arcs;
//! 6. [`arcs`]: the separate arcs of a pass and their whole fit, above the entry point.
//!
//! # Conventions
//! [`crate::frames`]: `q_orb_to_body`, paper components scalar last.
//!
//! # References
//! Paper eqs. (1), (2), (6) (Ivanov, Ovchinnikov et al., Cosmic Research 57, 2019); Madsen, Nielsen and Tingleff, "Methods for
//! non-linear least squares problems" (2004), section 3.2 (damping update); Shoemake (1992) and
//! Halton (1960) for the low-discrepancy sets.

pub mod analysis;
mod arc;
pub mod arcs;
mod continuation;
mod finish;
mod fit;
mod gaps;
mod input;
pub mod model;
pub mod output;
mod problem;
mod request;
mod result;
pub mod search;
mod settings;
pub mod sun_photodiodes;
mod windows;

#[cfg(test)]
mod layering;
#[cfg(test)]
mod tests;

use thiserror::Error;

pub use analysis::{MotionAnalysis, oscillation_period_s, with_oscillation_period};
pub use fit::{
    fit_attitude, fit_attitude_from, refine_fit, refine_fit_same_shape, residual_rms_deg_at,
};
pub use input::{AttitudeInput, MagCalibration, SunInputs, SunObservation};
pub use request::InitialState;
pub use result::{
    AttitudeFit, AttitudeSample, CalibrationEstimate, FitStatistics, FitStatus, Minimum,
    SearchReport, WindowReport, WindowStart, Windowing, WindowingKind, Xi,
};
pub use settings::{FitOptions, FitSettings, SearchSettings, WindowSettings};
pub use sun_photodiodes::{PhotodiodeSun, PhotodiodeSunEquation};

/// Errors of this module (bad input; a fit that does not converge is a [`FitStatus`], not an error).
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum AttitudeError {
    /// The spacecraft description cannot be used by the model.
    #[error("spacecraft: {reason}")]
    Spacecraft {
        /// What is wrong.
        reason: &'static str,
    },
    /// Output times are not increasing.
    #[error("time {t_s} s is not after the previous one")]
    TimesNotIncreasing {
        /// The offending time since t0, s.
        t_s: f64,
    },
    /// The integration diverged.
    #[error("the motion model diverged at {t_s} s")]
    Diverged {
        /// Time since t0, s.
        t_s: f64,
    },
    /// Too few valid magnetometer samples.
    #[error("{valid} valid magnetometer samples, at least {needed} needed")]
    TooFewSamples {
        /// Valid samples.
        valid: usize,
        /// Needed.
        needed: usize,
    },
    /// Two inputs of different lengths.
    #[error("{what}: {got} entries, expected {expected}")]
    LengthMismatch {
        /// Which input.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Given length.
        got: usize,
    },
    /// A setting is out of range.
    #[error("attitude setting {name} = {value} is out of range")]
    BadSetting {
        /// Setting name.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// A value of the input is not finite or out of range.
    #[error("input {what} at sample {index} is invalid")]
    BadInput {
        /// Which input.
        what: &'static str,
        /// 0-based sample.
        index: usize,
    },
    /// The environment could not be evaluated.
    #[error(transparent)]
    Environment(#[from] crate::environment::EnvironmentError),
    /// The dynamics' environment table could not be built.
    #[error("environment table: {0}")]
    Table(#[from] crate::dynamics::env_table::TableError),
    /// An output could not be written.
    #[error(transparent)]
    Write(#[from] crate::io::WriteError),
}

/// Result alias of this module.
pub type Result<T> = std::result::Result<T, AttitudeError>;
