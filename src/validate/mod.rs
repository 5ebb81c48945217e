//! Validation: data quality of the input, residual series judged against their error model, the
//! plausibility of the calibration, the isolation of a failure to a sensor, and the words the
//! console and the report show for them ([`Verdict::words`], [`Check::words`]).

pub mod check;
pub mod error_model;
pub mod isolation;
pub mod magnetometer_residuals;
pub mod mask;
pub mod optical_residuals;
pub mod pass;
pub mod plausibility;
pub mod quality;
pub mod screen;
pub mod sensor_checks;
pub mod spread;
pub mod stats;

pub use check::{Check, Threshold, ThresholdSource};
pub use stats::{Quantiles, Verdict, stats_words, with_unit};
