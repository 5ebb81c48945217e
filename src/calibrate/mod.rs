//! Estimators that calibrate the attitude sensors from a telemetry pass.
//!
//! - [`magnetometer`]: bias and matrix of the magnetometer against the reference field magnitude.
//! - [`optical`]: photodiodes (I0, dark level, albedo gain), the UV sun sensor and the IR horizon
//!   sensor, against the environment and a reconstructed attitude.
//! - [`lm`]: the Levenberg-Marquardt solver (an argmin `Solver`) the estimators share.
//! - [`history`]: the calibration document and the spacecraft's calibration history.

pub mod final_calibration;
pub mod history;
pub mod lm;
pub mod magnetometer;
pub mod optical;
