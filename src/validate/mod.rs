//! Validation: data quality of the input, residual statistics as quantiles, and verdicts (with the
//! words the console and the report show for them: [`Verdict::words`], [`threshold_words`]).

pub mod mask;
pub mod quality;
pub mod screen;
pub mod stats;

pub use stats::{Quantiles, Verdict, stats_words, threshold_words, with_unit};
