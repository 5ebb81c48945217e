//! One check of one sensor: its residual statistics, the threshold it is judged against and where
//! that comes from, and its verdict.
//!
//! A check built from a [`ResidualSeries`] is judged on the residuals normalised by their expected
//! spread ([`crate::validate::error_model`]): the q95 of `|r| / sigma` against the threshold of the
//! error model at the check's false-alarm probability, in unit `sigma`. A value the spacecraft file's
//! `[validation]` table gives replaces it: then the q95 of `|r|` is judged in the check's own unit.

use serde::Serialize;

use super::error_model::{Dof, ResidualSeries};
use super::stats::{Quantiles, Verdict, stats_words, with_unit};

/// The unit of a threshold on normalised residuals.
pub const SIGMA_UNIT: &str = "sigma";

/// Where a threshold comes from (`threshold_source` in `result.json`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum ThresholdSource {
    /// The spacecraft file's `[validation]` table.
    #[serde(rename = "spacecraft file")]
    SpacecraftFile,
    /// The error model: a quantile of the normalised residuals at the false-alarm probability.
    #[serde(rename = "error model")]
    ErrorModel,
    /// A fixed default (named in the check's module).
    #[serde(rename = "default")]
    Default,
}

/// A threshold and where it comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Threshold {
    /// The value, in the unit of its check.
    pub value: f64,
    /// Its source.
    pub source: ThresholdSource,
}

impl Threshold {
    /// The spacecraft file's value when it gives one, else `default()` from `source`.
    pub fn pick(file: Option<f64>, default: impl FnOnce() -> f64, source: ThresholdSource) -> Self {
        match file {
            Some(value) => Self {
                value,
                source: ThresholdSource::SpacecraftFile,
            },
            None => Self {
                value: default(),
                source,
            },
        }
    }
}

/// One check of one sensor.
#[derive(Debug, Clone, Serialize)]
pub struct Check {
    /// Sensor name (`magnetometer`, `pd1`, `uv`, `ir`, `attitude`, ...).
    pub sensor: String,
    /// What is measured.
    pub metric: String,
    /// Unit of the statistics (`""`: dimensionless).
    pub unit: String,
    /// Quantiles of the absolute residuals, in `unit` (absent without data).
    pub stats: Option<Quantiles>,
    /// Quantiles of the absolute residuals over their expected spread (checks with an error model).
    pub normalised: Option<Quantiles>,
    /// Quantiles of the expected spread (1 sigma) of the samples, in `unit`.
    pub sigma: Option<Quantiles>,
    /// The threshold the verdict compares with (`null`: none).
    pub threshold: Option<f64>,
    /// Its unit: `sigma` for normalised residuals, else the check's unit.
    pub threshold_unit: String,
    /// Where the threshold comes from.
    pub threshold_source: ThresholdSource,
    /// The false-alarm probability of an error-model threshold.
    pub false_alarm_probability: Option<f64>,
    /// Outcome.
    pub verdict: Verdict,
    /// For a failure that follows from another one, the sensor named as its likely cause (see
    /// [`crate::validate::isolation`]).
    pub likely_cause: Option<String>,
    /// Samples left out of the check in stretches of noise beyond the sensor's (telemetry noise
    /// bursts, see [`ResidualSeries::without_noise_bursts`]).
    pub noise_burst_samples: usize,
}

impl Check {
    /// A check of a sensor without enough valid samples to judge it.
    pub fn insufficient(sensor: &str, metric: &str, unit: &str) -> Self {
        Self {
            sensor: sensor.into(),
            metric: metric.into(),
            unit: unit.into(),
            verdict: Verdict::InsufficientData,
            stats: None,
            normalised: None,
            sigma: None,
            threshold: None,
            threshold_unit: unit.into(),
            threshold_source: ThresholdSource::Default,
            false_alarm_probability: None,
            likely_cause: None,
            noise_burst_samples: 0,
        }
    }

    /// A check that cannot be judged in this pass (`not judged`: what it needs is missing, e.g. the
    /// attitude of a pass whose magnetometer is dead).
    pub fn not_judged(sensor: &str, metric: &str, unit: &str) -> Self {
        Self {
            verdict: Verdict::NotAvailable,
            ..Self::insufficient(sensor, metric, unit)
        }
    }

    /// A check of `values` against a q95 threshold in their own unit.
    pub fn q95(
        sensor: &str,
        metric: &str,
        unit: &str,
        values: impl IntoIterator<Item = f64>,
        threshold: Threshold,
    ) -> Self {
        let stats = Quantiles::of(values);
        Self {
            verdict: Verdict::from_q95(stats.as_ref(), threshold.value),
            stats,
            threshold: Some(threshold.value),
            threshold_source: threshold.source,
            ..Self::not_judged(sensor, metric, unit)
        }
    }

    /// A check of a residual series with its error model: the q95 of the normalised residuals
    /// against the error model's threshold at `probability`, or, when the spacecraft file gives
    /// `file_limit` (in `unit`), the q95 of the residuals against it. `not judged` without samples.
    /// A scalar series is judged without its noise bursts
    /// ([`ResidualSeries::without_noise_bursts`]).
    pub fn of_series(
        sensor: &str,
        metric: &str,
        unit: &str,
        series: &ResidualSeries,
        dof: Dof,
        file_limit: Option<f64>,
        probability: f64,
    ) -> Self {
        let (series, noise_burst_samples) = match dof {
            Dof::One => series.without_noise_bursts(),
            Dof::Two => (series.clone(), 0),
        };
        let series = &series;
        let stats = Quantiles::of(series.residual.iter().map(|r| r.abs()));
        let normalised = Quantiles::of(series.normalised());
        let sigma = Quantiles::of(series.sigma_total());
        let base = Self {
            stats,
            normalised,
            sigma,
            noise_burst_samples,
            ..Self::not_judged(sensor, metric, unit)
        };
        match file_limit {
            Some(limit) => Self {
                verdict: Verdict::from_q95(stats.as_ref(), limit),
                threshold: Some(limit),
                threshold_source: ThresholdSource::SpacecraftFile,
                ..base
            },
            None => match series.threshold(dof, probability) {
                Some(t) => Self {
                    verdict: Verdict::from_q95(normalised.as_ref(), t),
                    threshold: Some(t),
                    threshold_unit: SIGMA_UNIT.into(),
                    threshold_source: ThresholdSource::ErrorModel,
                    false_alarm_probability: Some(probability),
                    ..base
                },
                None => base,
            },
        }
    }

    /// True for a verdict that fails the pass.
    pub fn failed(&self) -> bool {
        matches!(self.verdict, Verdict::Fail | Verdict::InsufficientData)
    }

    /// The check in one line of words, the same on the console and in the report (without the
    /// verdict): `uv Sun angle residual: q95 2.250 deg, 1.402 sigma (threshold q95 <= 2.981 sigma,
    /// error model at false-alarm probability 0.1 %)`; with `q50` and `max` when `full`.
    pub fn words(&self, full: bool) -> String {
        let single = self.stats.is_some_and(|q| q.n == 1);
        let mut stats = stats_words(self.stats.as_ref(), &self.unit, full);
        if let Some(z) = &self.normalised {
            stats += &format!(", {}", with_unit(z.q95, 3, SIGMA_UNIT));
        }
        if self.noise_burst_samples > 0 {
            stats += &format!(
                ", {} samples in bursts of noise left out",
                self.noise_burst_samples
            );
        }
        let cause = match &self.likely_cause {
            Some(c) => format!("; follows from {c}"),
            None => String::new(),
        };
        format!(
            "{} {}: {stats} ({}){cause}",
            self.sensor,
            self.metric,
            self.threshold_words(single)
        )
    }

    /// The threshold in words: `threshold q95 <= 2.981 sigma, error model at false-alarm
    /// probability 0.1 %`, `threshold q95 <= 2.000 deg, spacecraft file`, `no threshold`, or for a
    /// check reported but not judged `not judged against ...`.
    fn threshold_words(&self, single: bool) -> String {
        let Some(t) = self.threshold.filter(|t| t.is_finite()) else {
            return "no threshold".into();
        };
        let quantity = if single { "" } else { "q95 " };
        let source = match (self.threshold_source, self.false_alarm_probability) {
            (ThresholdSource::ErrorModel, Some(p)) => {
                format!("error model at false-alarm probability {}", percent(p))
            }
            (ThresholdSource::SpacecraftFile, _) => "spacecraft file".into(),
            _ => "default".into(),
        };
        let limit = format!(
            "{quantity}<= {}, {source}",
            with_unit(t, 3, &self.threshold_unit)
        );
        match self.verdict {
            Verdict::NotAvailable => format!("not judged against {limit}"),
            _ => format!("threshold {limit}"),
        }
    }
}

/// A probability in percent: `0.1 %`.
pub fn percent(p: f64) -> String {
    let v = p * 100.0;
    let decimals = if v >= 1.0 { 0 } else { 2 };
    let s = format!("{v:.decimals$}");
    let s = if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_owned()
    } else {
        s
    };
    format!("{s} %")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn series(residuals: &[f64], sigma: f64) -> ResidualSeries {
        let mut s = ResidualSeries::new();
        for r in residuals {
            s.push(*r, sigma, 0.0);
        }
        s
    }

    #[test]
    fn an_error_model_check_judges_normalised_residuals_and_says_so() {
        let healthy: Vec<f64> = (0..200).map(|k| (f64::from(k) * 0.7).sin()).collect();
        let c = Check::of_series(
            "uv",
            "Sun angle residual",
            "deg",
            &series(&healthy, 1.0),
            Dof::One,
            None,
            1e-3,
        );
        assert_eq!(c.verdict, Verdict::Pass);
        assert_eq!(c.threshold_source, ThresholdSource::ErrorModel);
        let words = c.words(false);
        assert!(
            words.contains(" sigma (threshold q95 <= ")
                && words.contains("false-alarm probability 0.1 %"),
            "{words}"
        );
        let biased: Vec<f64> = healthy.iter().map(|r| r + 5.0).collect();
        let c = Check::of_series(
            "uv",
            "Sun angle residual",
            "deg",
            &series(&biased, 1.0),
            Dof::One,
            None,
            1e-3,
        );
        assert_eq!(c.verdict, Verdict::Fail);
    }

    #[test]
    fn a_spacecraft_file_limit_replaces_the_error_model_in_the_checks_unit() {
        let s = series(&[0.5; 50], 0.01);
        let c = Check::of_series(
            "uv",
            "Sun angle residual",
            "deg",
            &s,
            Dof::One,
            Some(1.0),
            1e-3,
        );
        assert_eq!(
            (c.verdict, c.threshold_source),
            (Verdict::Pass, ThresholdSource::SpacecraftFile)
        );
        assert!(
            c.words(false)
                .ends_with("(threshold q95 <= 1.000 deg, spacecraft file)"),
            "{}",
            c.words(false)
        );
        let none = Check::of_series(
            "uv",
            "Sun angle residual",
            "deg",
            &ResidualSeries::new(),
            Dof::One,
            None,
            1e-3,
        );
        assert_eq!(none.verdict, Verdict::NotAvailable);
        assert!(
            none.words(false)
                .contains("no samples to judge (no threshold)"),
            "{}",
            none.words(false)
        );
        assert!(!none.words(false).contains("NaN"));
    }

    #[test]
    fn probabilities_read_in_percent() {
        assert_eq!(percent(1e-3), "0.1 %");
        assert_eq!(percent(0.01), "1 %");
        assert_eq!(percent(0.0025), "0.25 %");
    }
}
