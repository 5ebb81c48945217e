//! The pass as the residual checks read it: the spacecraft, the telemetry with the exclusion mask
//! applied, and the environment at every telemetry time.
//!
//! # Units
//! Times in seconds since the first sample; rates in Hz.

use crate::environment::EnvironmentSample;
use crate::io::telemetry::Telemetry;
use crate::spacecraft::Spacecraft;

/// One pass's data, borrowed.
#[derive(Clone, Copy)]
pub struct PassData<'a> {
    /// The spacecraft description.
    pub spacecraft: &'a Spacecraft,
    /// The telemetry every estimator reads (excluded cells missing).
    pub telemetry: &'a Telemetry,
    /// The environment at every telemetry time.
    pub env: &'a [EnvironmentSample],
}

impl PassData<'_> {
    /// The median sample rate, Hz (1 for fewer than two samples).
    pub fn sample_rate_hz(&self) -> f64 {
        let steps: Vec<f64> = self
            .telemetry
            .times
            .windows(2)
            .map(|w| w[1].seconds_since(&w[0]))
            .collect();
        super::Quantiles::of(steps).map_or(1.0, |q| 1.0 / q.q50)
    }

    /// Seconds of each sample since the first.
    pub fn offsets_s(&self) -> Vec<f64> {
        self.telemetry
            .times
            .iter()
            .map(|t| t.seconds_since(&self.telemetry.times[0]))
            .collect()
    }
}
