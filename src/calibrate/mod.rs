//! Estimators that calibrate sensors from telemetry passes.
//!
//! - [`magnetometer`]: bias and matrix of the magnetometer against the reference field magnitude.
//! - [`lm`]: the Levenberg-Marquardt solver (an argmin `Solver`) the estimators share.
//! - [`history`]: the calibration document and the spacecraft's calibration history.

pub mod history;
pub mod lm;
pub mod magnetometer;
