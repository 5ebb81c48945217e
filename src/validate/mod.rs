//! Validation: data quality of the input, residual statistics as quantiles, and verdicts.

pub mod mask;
pub mod quality;
pub mod screen;
pub mod stats;

pub use stats::{Quantiles, Verdict};
