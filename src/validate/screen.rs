//! The data-quality screening of a pass: which telemetry cells no estimator may use, found before
//! anything is estimated.
//!
//! - `out_of_range`: outside the sensor's physical range ([`crate::limits`]); a column with more than
//!   [`crate::limits::OUT_OF_RANGE_COLUMN_FRACTION`] of its cells out of range is an error (a unit or
//!   format problem, not bad samples).
//! - `saturated`: an optical output at or below 0 or at or above the ADC full scale (the spacecraft
//!   file's `full_scale_counts`).
//! - `stuck`: a run of identical values longer than the column's own repeat rate makes likely by
//!   chance ([`stuck_run_length`]).
//! - `spike`: a magnetometer axis farther than [`SPIKE_K`] local robust scales from the quadratic fit
//!   of its neighbours (leave-one-out, refitted without the flagged samples).
//! - `noise_burst`: magnetometer samples in a stretch whose robust scatter about that local fit is
//!   [`BURST_FACTOR`] times the axis's median scatter (and that many noise sigmas). Optical bursts
//!   are left to the optical calibrations' k-sigma rejections (see [`screen`]).
//!
//! The magnetometer calibration then adds the magnitudes that disagree with IGRF, and the attitude
//! fit its residual outliers (see [`super::mask`]).

use std::path::PathBuf;

use thiserror::Error;

use super::mask::{ExclusionMask, ExclusionReason};
use crate::io::telemetry::Telemetry;
use crate::limits::{self, MAG_AXIS_ABS_MAX_NT, OUT_OF_RANGE_COLUMN_FRACTION};
use crate::spacecraft::Spacecraft;

mod local_fit;

use local_fit::{LocalFit, bursts, spikes};

/// A spike departs from the local fit by more than this many robust scales.
pub const SPIKE_K: f64 = 10.0;
/// ... and by more than this many sensor noise sigmas (a floor for quiet stretches).
pub const SPIKE_NOISE_FLOOR: f64 = 8.0;
/// Neighbours on each side used by the local fit.
pub const SPIKE_HALF_WINDOW: usize = 3;
/// An extrapolated prediction (edge of the pass or of a gap) is trusted this many times less:
/// measured on the rotation about Y at 1 Hz, the last samples before a gap lie 30 to 60 local
/// scales from the extrapolation of the samples before them (a spike of 20 000 nT or more still
/// stands out, and the magnitude test and the fit's rejection stand behind this one).
pub const EXTRAPOLATION_FACTOR: f64 = 10.0;
/// A quadratic through neighbours on both sides but fewer than `2 SPIKE_HALF_WINDOW` of them (cells
/// missing nearby) is trusted this many times less; a line through two or three neighbours is
/// trusted as little as an extrapolation (measured on the rotation about Y at 1 Hz: a line through
/// three neighbours 35 local scales from a sample the faults had not touched).
pub const INCOMPLETE_FACTOR: f64 = 3.0;
/// Rounds of the spike test: each flags the worst sample of a neighbourhood and clears the
/// neighbours it spoiled.
const SPIKE_PASSES: usize = 8;
/// Samples on each side of the stretch over which the local scatter is measured.
pub const SCALE_HALF_WINDOW: usize = 30;
/// The local scatter is measured once per this many samples.
const SCALE_STRIDE: usize = 8;
/// A burst's local scatter is this many times the pass's median scatter.
pub const BURST_FACTOR: f64 = 4.0;
/// Chance of one run of identical values as long as the stuck threshold, over the whole column.
pub const STUCK_FALSE_ALARM: f64 = 1e-4;
/// The shortest run of identical values called stuck.
pub const STUCK_MIN_RUN: usize = 5;

/// Errors of the screening: the telemetry cannot be screened sample by sample.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum ScreenError {
    /// A column is out of range as a whole: a unit or format problem.
    #[error(
        "{}:{line}: column `{column}`: {count} of {present} values ({percent:.1} %) are outside the physical range [{min}, {max}] {unit} (first: {first}); a unit or format problem: convert the column or declare its unit",
        path.display()
    )]
    ColumnOutOfRange {
        /// The telemetry file.
        path: PathBuf,
        /// Line of the first value out of range.
        line: u64,
        /// The column.
        column: String,
        /// Values out of range.
        count: usize,
        /// Values present.
        present: usize,
        /// count / present, percent.
        percent: f64,
        /// The range.
        min: f64,
        /// The range.
        max: f64,
        /// Its unit.
        unit: &'static str,
        /// The first value out of range.
        first: f64,
    },
}

/// Where the telemetry came from, for errors: its file and the line of each row.
pub struct Source<'a> {
    /// The file.
    pub path: &'a std::path::Path,
    /// The line of each data row.
    pub lines: &'a [u64],
}

/// A column of the pass with what the screening needs to know of its sensor.
struct Column {
    values: Vec<Option<f64>>,
    range: (f64, f64),
    unit: &'static str,
    /// Optical: the ADC full scale, counts.
    full_scale_counts: Option<f64>,
    /// Optical: the declared dark level lies more than [`FLOOR_NOISE_SIGMAS`] noise sigmas above 0,
    /// so that a reading at or below 0 is not noise about the dark level.
    dark_clear_of_zero: bool,
    /// The sensor's noise sigma from the spacecraft file (nT or counts).
    noise_sigma: f64,
}

/// How many noise sigmas above 0 a dark level must lie for a reading of 0 to count as saturated.
pub const FLOOR_NOISE_SIGMAS: f64 = 4.0;

fn columns(t: &Telemetry, sc: &Spacecraft) -> Vec<Column> {
    let mag_range = (-MAG_AXIS_ABS_MAX_NT, MAG_AXIS_ABS_MAX_NT);
    let mut out: Vec<Column> = (0..3)
        .map(|a| Column {
            values: t.mag_nt.iter().map(|m| m[a]).collect(),
            range: mag_range,
            unit: "nT",
            full_scale_counts: None,
            dark_clear_of_zero: false,
            noise_sigma: sc.magnetometer.noise_sigma_nt,
        })
        .collect();
    let optical = |values: Vec<Option<f64>>, full_scale: f64, dark: f64, noise: f64| Column {
        values,
        range: limits::counts_range(full_scale),
        unit: "counts",
        full_scale_counts: Some(full_scale),
        dark_clear_of_zero: dark > FLOOR_NOISE_SIGMAS * noise,
        noise_sigma: noise,
    };
    for (p, pd) in sc.photodiodes.iter().enumerate() {
        let values = t
            .photodiodes
            .iter()
            .map(|r| r.get(p).copied().flatten())
            .collect();
        out.push(optical(
            values,
            pd.full_scale_counts,
            pd.dark_counts,
            pd.noise_counts,
        ));
    }
    // A column without its sensor in the spacecraft file reads as missing: any levels do.
    let default_fs = crate::spacecraft::DEFAULT_FULL_SCALE_COUNTS;
    out.push(match &sc.uv {
        Some(u) => optical(
            t.uv.clone(),
            u.full_scale_counts,
            u.dark_counts,
            u.noise_counts,
        ),
        None => optical(t.uv.clone(), default_fs, 0.0, 1.0),
    });
    out.push(match &sc.ir {
        Some(i) => optical(
            t.ir.clone(),
            i.full_scale_counts,
            i.space_level_counts,
            i.noise_counts,
        ),
        None => optical(t.ir.clone(), default_fs, 0.0, 1.0),
    });
    out
}

/// Screens a pass; `names` are its columns (mag x, y, z, photodiodes, uv, ir).
pub fn screen(
    t: &Telemetry,
    sc: &Spacecraft,
    names: &[String],
    source: &Source<'_>,
) -> Result<ExclusionMask, ScreenError> {
    let mut mask = ExclusionMask::new(names.to_vec(), t.times.len());
    let columns = columns(t, sc);
    for (c, column) in columns.iter().enumerate() {
        out_of_range(c, column, names, source, &mut mask)?;
        if let Some(full_scale) = column.full_scale_counts {
            // The ADC floor is a saturation only for a sensor whose dark level stands clear of it.
            let floor = if column.dark_clear_of_zero {
                0.0
            } else {
                f64::NEG_INFINITY
            };
            for (k, v) in column.values.iter().enumerate() {
                if v.is_some_and(|v| v <= floor || v >= full_scale) {
                    mask.exclude(c, k, ExclusionReason::Saturated);
                }
            }
        }
        stuck(c, &column.values, &mut mask);
    }
    let offsets: Vec<f64> = t
        .times
        .iter()
        .map(|e| e.seconds_since(&t.times[0]))
        .collect();
    let Some(step_s) = median(offsets.windows(2).map(|w| w[1] - w[0]).collect()) else {
        return Ok(mask);
    };
    // Neighbours farther than the window's span (across a gap) do not take part.
    let local = LocalFit {
        offsets_s: &offsets,
        max_dt_s: 1.5 * SPIKE_HALF_WINDOW as f64 * step_s,
    };
    // Optical outputs are left to their calibrations' own rejections: at 1 Hz a photodiode
    // crossing its cone edge or the IR sensor sweeping the limb departs from any local fit by far
    // more than its noise over many samples, which a burst test would take for noise (measured:
    // 3.5 % of a clean rotation-y pass's pd2 and IR samples).
    for (axis, column) in columns.iter().take(3).enumerate() {
        spikes(axis, &column.values, &local, column.noise_sigma, &mut mask);
        bursts(axis, &column.values, &local, column.noise_sigma, &mut mask);
    }
    Ok(mask)
}

fn out_of_range(
    c: usize,
    column: &Column,
    names: &[String],
    source: &Source<'_>,
    mask: &mut ExclusionMask,
) -> Result<(), ScreenError> {
    let (min, max) = column.range;
    let bad: Vec<usize> = (0..column.values.len())
        .filter(|&k| column.values[k].is_some_and(|v| !(min..=max).contains(&v)))
        .collect();
    let present = column.values.iter().flatten().count();
    if !bad.is_empty() && bad.len() as f64 > OUT_OF_RANGE_COLUMN_FRACTION * present as f64 {
        return Err(ScreenError::ColumnOutOfRange {
            path: source.path.to_owned(),
            line: source.lines.get(bad[0]).copied().unwrap_or(0),
            column: names[c].clone(),
            count: bad.len(),
            present,
            percent: 100.0 * bad.len() as f64 / present as f64,
            min,
            max,
            unit: column.unit,
            first: column.values[bad[0]].unwrap_or(f64::NAN),
        });
    }
    for k in bad {
        mask.exclude(c, k, ExclusionReason::OutOfRange);
    }
    Ok(())
}

/// The shortest run of identical values that chance alone would give less than [`STUCK_FALSE_ALARM`]
/// times over `n` samples, when consecutive values repeat with probability `p_repeat`.
pub fn stuck_run_length(p_repeat: f64, n: usize) -> usize {
    let p = p_repeat.clamp(1e-9, 0.9);
    let runs = (STUCK_FALSE_ALARM / n.max(1) as f64).ln() / p.ln();
    (1.0 + runs.ceil()).max(STUCK_MIN_RUN as f64) as usize
}

fn stuck(c: usize, values: &[Option<f64>], mask: &mut ExclusionMask) {
    let pairs: Vec<(f64, f64)> = values
        .windows(2)
        .filter_map(|w| Some((w[0]?, w[1]?)))
        .collect();
    if pairs.is_empty() {
        return;
    }
    let repeats = pairs
        .iter()
        .filter(|(a, b)| a.to_bits() == b.to_bits())
        .count();
    let run_min = stuck_run_length(repeats as f64 / pairs.len() as f64, values.len());
    let mut k = 0;
    while k < values.len() {
        let Some(v) = values[k] else {
            k += 1;
            continue;
        };
        let end = (k..values.len())
            .find(|&j| values[j].is_none_or(|x| x.to_bits() != v.to_bits()))
            .unwrap_or(values.len());
        if end - k >= run_min {
            for j in k..end {
                mask.exclude(c, j, ExclusionReason::Stuck);
            }
        }
        k = end.max(k + 1);
    }
}

fn median(mut v: Vec<f64>) -> Option<f64> {
    v.retain(|x| x.is_finite());
    if v.is_empty() {
        return None;
    }
    let mid = v.len() / 2;
    let (_, m, _) = v.select_nth_unstable_by(mid, f64::total_cmp);
    Some(*m)
}

/// Robust scale (1.4826 MAD about 0) of the residuals within [`SCALE_HALF_WINDOW`] of each sample,
/// measured every [`SCALE_STRIDE`] samples.
fn local_scales(residuals: &[Option<f64>]) -> Vec<Option<f64>> {
    let n = residuals.len();
    let mut out = vec![None; n];
    for start in (0..n).step_by(SCALE_STRIDE) {
        let centre = (start + SCALE_STRIDE / 2).min(n - 1);
        let lo = centre.saturating_sub(SCALE_HALF_WINDOW);
        let hi = (centre + SCALE_HALF_WINDOW + 1).min(n);
        let window: Vec<f64> = residuals[lo..hi]
            .iter()
            .flatten()
            .map(|r| r.abs())
            .collect();
        let scale = (window.len() >= 5)
            .then(|| median(window).map(|m| 1.4826 * m))
            .flatten();
        out[start..(start + SCALE_STRIDE).min(n)].fill(scale);
    }
    out
}

/// A calibrated magnitude is an outlier beyond this many robust scales of the magnitude residual ...
pub const MAGNITUDE_K: f64 = 10.0;
/// ... and beyond this many sensor noise sigmas.
pub const MAGNITUDE_NOISE_FLOOR: f64 = 8.0;

/// Samples whose magnitude residual (calibrated |B| minus the IGRF |B|, nT) departs from the running
/// median of its neighbours (the slow part: crustal and external fields, calibration error) by more
/// than [`MAGNITUDE_K`] robust scales and [`MAGNITUDE_NOISE_FLOOR`] noise sigmas.
pub fn magnitude_outliers(residuals_nt: &[Option<f64>], noise_sigma_nt: f64) -> Vec<usize> {
    let n = residuals_nt.len();
    let centred: Vec<Option<f64>> = (0..n)
        .map(|k| {
            let r = residuals_nt[k]?;
            let lo = k.saturating_sub(SCALE_HALF_WINDOW);
            let hi = (k + SCALE_HALF_WINDOW + 1).min(n);
            median(residuals_nt[lo..hi].iter().flatten().copied().collect()).map(|m| r - m)
        })
        .collect();
    let scales = local_scales(&centred);
    let Some(typical) = median(scales.iter().flatten().copied().collect()) else {
        return vec![];
    };
    let limit = (MAGNITUDE_K * typical).max(MAGNITUDE_NOISE_FLOOR * noise_sigma_nt);
    (0..n)
        .filter(|&k| centred[k].is_some_and(|r| r.abs() > limit))
        .collect()
}

/// The attitude fit rejects a sample whose whitened residual (a vector in noise sigmas) is longer
/// than this many robust scales: chi2 with 3 degrees of freedom (a magnetometer reading) exceeds 25
/// with probability 1.5e-5, with 2 (a Sun direction) 3.7e-6.
pub const FIT_K: f64 = 5.0;

/// Samples whose whitened residual norm (`dof` components) exceeds [`FIT_K`] times the robust scale of
/// the norms, the larger of the pass's and that of the samples within [`SCALE_HALF_WINDOW`]: 1 for a
/// fit within the noise, else the square root of the median chi2 over the median of chi2 with `dof`
/// degrees of freedom (Wilson-Hilferty). An isolated outlier stands out of its neighbours; a stretch
/// the model does not follow (a window whose motion drifts from the data) does not, and is left to
/// the fit: rejecting it would hide the model's failure and leave that stretch without data.
pub fn fit_outliers(norms: &[Option<f64>], dof: usize) -> Vec<usize> {
    let k = dof.max(1) as f64;
    let chi2_median = k * (1.0 - 2.0 / (9.0 * k)).powi(3);
    let scale_of = |window: &[Option<f64>]| {
        median(window.iter().flatten().map(|r| r * r).collect())
            .map(|m| (m / chi2_median).max(1.0).sqrt())
    };
    let Some(global) = scale_of(norms) else {
        return vec![];
    };
    let n = norms.len();
    let mut local = vec![global; n];
    for start in (0..n).step_by(SCALE_STRIDE) {
        let centre = (start + SCALE_STRIDE / 2).min(n - 1);
        let lo = centre.saturating_sub(SCALE_HALF_WINDOW);
        let hi = (centre + SCALE_HALF_WINDOW + 1).min(n);
        let scale = scale_of(&norms[lo..hi]).unwrap_or(global).max(global);
        local[start..(start + SCALE_STRIDE).min(n)].fill(scale);
    }
    (0..n)
        .filter(|&k| norms[k].is_some_and(|r| r > FIT_K * local[k]))
        .collect()
}

#[cfg(test)]
#[path = "screen_tests.rs"]
mod tests;
