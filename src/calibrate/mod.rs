//! Estimators that calibrate the attitude sensors from a telemetry pass.
//!
//! - [`optical`]: photodiodes (I0, dark level, albedo gain), the UV sun sensor and the IR horizon
//!   sensor, against the environment and a reconstructed attitude.

pub mod optical;
