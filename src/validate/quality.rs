//! Data quality of a telemetry pass, checked before anything is estimated from it: sampling and
//! gaps, missing cells, saturation and outliers (magnetometer units are checked at reading,
//! [`Telemetry::check_usable`]).

use serde::Serialize;

use crate::io::telemetry::{ReadReport, Telemetry};
use crate::time::Epoch;
use crate::validate::mask::{ExcludedCell, ExclusionCount, ExclusionMask, ExclusionReason};

/// Plausible range of the geomagnetic field magnitude in low Earth orbit plus a magnetometer bias,
/// nT: telemetry whose median magnitude is outside is refused as being in the wrong unit
/// ([`Telemetry::check_usable`]).
pub const MAG_PLAUSIBLE_NT: (f64, f64) = (5_000.0, 200_000.0);
/// A step longer than this many median steps is a gap.
pub const GAP_FACTOR: f64 = 1.5;
/// A gap longer than this many median steps is also a warning.
pub const GAP_WARNING_STEPS: f64 = 10.0;

/// A gap in the sampling.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Gap {
    /// Last time before the gap (ISO 8601).
    pub after: String,
    /// Length of the gap, s.
    pub length_s: f64,
}

/// What the quality check found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DataQuality {
    /// Number of rows.
    pub samples: usize,
    /// First to last time, s.
    pub span_s: f64,
    /// Median sampling step, s.
    pub median_step_s: f64,
    /// Gaps longer than [`GAP_FACTOR`] median steps.
    pub gaps: Vec<Gap>,
    /// Missing cells per column: (column, count).
    pub missing: Vec<(String, usize)>,
    /// Median magnetometer magnitude, nT.
    pub mag_median_nt: Option<f64>,
    /// Rows (0-based) whose magnetometer reading the screening or the magnetometer calibration left
    /// out as a spike, a burst or a magnitude outlier (from the final mask; see `excluded` for
    /// every cell and why).
    pub mag_outlier_rows: Vec<usize>,
    /// Columns with cells at 0 or at the ADC full scale (from the final mask: reason `saturated`).
    pub saturated: Vec<String>,
    /// Human-readable warnings (units that look wrong, too few samples, gaps, exclusions, ...).
    pub warnings: Vec<String>,
    /// Rows dropped as exact repeats of the previous row.
    pub duplicate_rows: usize,
    /// Every cell left out of the pass, each `column`, `time`, `reason` (see [`crate::validate::mask`]).
    pub excluded: Vec<ExcludedCell>,
    /// Cells left out per column and reason.
    pub excluded_counts: Vec<ExclusionCount>,
}

impl DataQuality {
    /// Records the final exclusion mask of the pass and the rows the reader dropped, with a warning
    /// for each kind.
    pub fn record_exclusions(&mut self, mask: &ExclusionMask, times: &[Epoch], read: &ReadReport) {
        self.excluded = mask.excluded(times);
        self.excluded_counts = mask.counts();
        let outlier = |r: Option<ExclusionReason>| {
            matches!(
                r,
                Some(
                    ExclusionReason::Spike
                        | ExclusionReason::NoiseBurst
                        | ExclusionReason::MagnitudeOutlier
                )
            )
        };
        self.mag_outlier_rows = (0..mask.samples())
            .filter(|&k| (0..3).any(|a| outlier(mask.reason(a, k))))
            .collect();
        self.saturated = self
            .excluded_counts
            .iter()
            .filter(|c| c.reason == ExclusionReason::Saturated)
            .map(|c| c.column.clone())
            .collect();
        self.saturated.dedup();
        self.duplicate_rows = read.duplicate_rows.len();
        if let Some(first) = read.duplicate_rows.first() {
            self.warnings.push(format!(
                "{} rows repeat the previous row exactly and were dropped (first: line {} repeats line {})",
                read.duplicate_rows.len(),
                first.line,
                first.first_line
            ));
        }
        let mut by_reason: std::collections::BTreeMap<&str, usize> = Default::default();
        for c in &self.excluded_counts {
            *by_reason.entry(c.reason.as_str()).or_default() += c.count;
        }
        if !by_reason.is_empty() {
            let parts: Vec<String> = by_reason.iter().map(|(r, n)| format!("{n} {r}")).collect();
            self.warnings.push(format!(
                "cells left out of every estimate: {}",
                parts.join(", ")
            ));
        }
    }
}

/// Checks one pass; `names` are the column names in the order mag x, y, z, photodiodes, uv, ir.
pub fn check(t: &Telemetry, names: &[String]) -> DataQuality {
    let steps: Vec<f64> = t
        .times
        .windows(2)
        .map(|w| w[1].seconds_since(&w[0]))
        .collect();
    let median_step_s = median(&steps).unwrap_or(0.0);
    let gaps = steps
        .iter()
        .enumerate()
        .filter(|(_, s)| median_step_s > 0.0 && **s > GAP_FACTOR * median_step_s)
        .map(|(k, s)| Gap {
            after: t.times[k].to_iso8601_ms(),
            length_s: *s,
        })
        .collect::<Vec<Gap>>();
    let columns = columns(t);
    let missing = names
        .iter()
        .zip(&columns)
        .map(|(n, c)| (n.clone(), c.iter().filter(|v| v.is_none()).count()))
        .collect();
    let magnitudes: Vec<f64> = (0..t.mag_nt.len())
        .filter_map(|k| t.mag_reading_nt(k).map(|m| m.norm()))
        .filter(|x| x.is_finite())
        .collect();
    let mag_median_nt = median(&magnitudes);
    let mut warnings = Vec::new();
    for gap in gaps
        .iter()
        .filter(|g: &&Gap| g.length_s > GAP_WARNING_STEPS * median_step_s)
    {
        warnings.push(format!(
            "data gap of {:.0} s after {}",
            gap.length_s, gap.after
        ));
    }
    if t.times.len() < 10 {
        warnings.push(format!("only {} samples", t.times.len()));
    }
    DataQuality {
        samples: t.times.len(),
        span_s: t.times.last().map_or(0.0, |l| l.seconds_since(&t.times[0])),
        median_step_s,
        gaps,
        missing,
        mag_median_nt,
        mag_outlier_rows: vec![],
        saturated: vec![],
        warnings,
        duplicate_rows: 0,
        excluded: vec![],
        excluded_counts: vec![],
    }
}

fn columns(t: &Telemetry) -> Vec<Vec<Option<f64>>> {
    let mut cols: Vec<Vec<Option<f64>>> = (0..3)
        .map(|a| t.mag_nt.iter().map(|m| m[a]).collect())
        .collect();
    let n_pd = t.photodiodes.first().map_or(0, Vec::len);
    cols.extend((0..n_pd).map(|p| {
        t.photodiodes
            .iter()
            .map(|r| r.get(p).copied().flatten())
            .collect()
    }));
    cols.push(t.uv.clone());
    cols.push(t.ir.clone());
    cols
}

fn median(v: &[f64]) -> Option<f64> {
    crate::validate::stats::Quantiles::of(v.iter().copied()).map(|q| q.q50)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::time::Epoch;

    fn pass(n: usize, mag: impl Fn(usize) -> f64) -> Telemetry {
        let t0 = Epoch::parse_iso8601("2017-10-02T12:00:00Z").unwrap();
        let mut times: Vec<Epoch> = (0..n).map(|k| t0.add_seconds(k as f64).unwrap()).collect();
        times[n - 1] = t0.add_seconds(n as f64 + 30.0).unwrap(); // a gap before the last sample
        Telemetry {
            times,
            mag_nt: (0..n)
                .map(|k| [Some(mag(k)), Some(0.0), Some(0.0)])
                .collect(),
            photodiodes: (0..n)
                .map(|k| vec![Some(if k > 20 && k < 30 { 4095.0 } else { k as f64 })])
                .collect(),
            uv: vec![None; n],
            ir: vec![None; n],
        }
    }

    fn names() -> Vec<String> {
        ["mag_x", "mag_y", "mag_z", "pd1", "uv", "ir"]
            .map(String::from)
            .to_vec()
    }

    #[test]
    fn finds_gaps_and_missing_cells() {
        let q = check(
            &pass(100, |k| {
                if k == 50 {
                    90_000.0
                } else {
                    30_000.0 + k as f64
                }
            }),
            &names(),
        );
        assert_eq!(q.gaps.len(), 1);
        assert!((q.gaps[0].length_s - 32.0).abs() < 1e-9);
        assert_eq!(q.missing[4], ("uv".to_owned(), 100));
        assert_eq!(q.warnings.len(), 1, "{:?}", q.warnings);
        assert!(
            q.warnings[0].starts_with("data gap of 32 s"),
            "{:?}",
            q.warnings
        );
    }
}
