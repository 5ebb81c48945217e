//! Validation: data quality of the input, residual statistics as quantiles, and verdicts.

pub mod quality;
pub mod stats;

pub use stats::{Quantiles, Verdict};
