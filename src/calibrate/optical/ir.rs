//! IR horizon sensor: limb crossings detected in the raw output, predicted from the attitude, matched.
//!
//! # Detection
//! 0. With an attitude, samples with the Sun predicted in the field of view are dropped
//!    ([`sun_in_view_mask`]): a Sun spike next to a limb crossing would otherwise stretch it.
//! 1. The valid samples are split into segments at gaps longer than
//!    [`IrSettings::max_gap_periods`] sample periods: the filter does not reach across them and no
//!    crossing is timed across one (the state machine runs on, so a crossing just before or after a
//!    gap is still found).
//! 2. A running median of [`IrSettings::median_window`] samples removes Sun spikes shorter than half
//!    the window (a median keeps monotone edges unchanged).
//! 3. The space and Earth levels are the two modes of the filtered output: a two-cluster split
//!    (cluster medians, iterated to a fixed partition) started from the 5th and 95th percentiles.
//!    The noise is from the median absolute deviation of consecutive differences. The levels
//!    must be [`IrSettings::min_level_separation_sigma`] noise sigmas apart, else nothing is detected.
//! 4. A hysteresis state machine: on space, the axis enters the disk when the output rises above
//!    `mid + h (earth - space)`; on the disk it leaves when it falls below `mid - h (earth - space)`,
//!    with `mid` the level half-way and `h` [`IrSettings::hysteresis_fraction`]. The crossing time is
//!    where the straight line between the two samples around `mid` reaches it (the step
//!    of the forward model is symmetric about the limb, so `mid` is the limb itself).
//!
//! Every step is equivariant under `output -> a + b output` with `b > 0`, so the crossings are the
//! same for any offset and gain of the raw output. Nothing uses the Sun, so it works in eclipse.
//!
//! # Prediction and matching
//! The boresight's angle from nadir minus the Earth's angular radius (with the atmosphere height of
//! the settings, or the sensor's) changes sign at each predicted crossing
//! ([`crate::sensors::ir::horizon_crossings`]). Detected and predicted crossings of the same kind are
//! paired one to one, closest first, within [`IrSettings::match_window_s`]; predictions inside a long
//! telemetry gap are not counted as missed.
//!
//! # Units
//! Times in s; outputs in counts.
//!
//! # References
//! Paper section 2.2; Wertz (1978) section 4.2.

use serde::Serialize;

use super::geometry::PassGeometry;
use super::photodiode::median;
use super::{OpticalError, Result};
use crate::sensors::ir::{CrossingKind, horizon_crossings, limb_offset_rad};
use crate::spacecraft::IrHorizonSensor;
use crate::time::Epoch;

/// Scale from a median absolute deviation to a Gaussian sigma.
const MAD_TO_SIGMA: f64 = 1.4826;
/// Iterations of the two-level split (it settles in a few).
const LEVEL_MAX_ITER: usize = 50;

/// Settings of the IR crossing detection and matching.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IrSettings {
    /// Running-median length, samples (odd). Default 3: removes single-sample spikes and noise
    /// bursts while keeping the peak of a graze of the disk a few samples long; the Sun spikes
    /// proper are masked with the attitude ([`IrSettings::sun_mask_margin_rad`]). Without an
    /// attitude, 5 removes spikes of up to 2 samples.
    pub median_window: usize,
    /// Half-width of the hysteresis band about the mid level, as a fraction of the level
    /// separation. Default 0.05 (thresholds at 45 % and 55 % of the step, 7 noise sigmas apart for
    /// TNS-0 No. 2: a shallower graze of the disk is still seen, noise never toggles the state).
    pub hysteresis_fraction: f64,
    /// Gaps longer than this many sample periods split the data. Default 3.
    pub max_gap_periods: f64,
    /// Largest |detected - predicted| of a match, s. Default 3.
    pub match_window_s: f64,
    /// Smallest separation of the two levels, in noise sigmas. Default 10.
    pub min_level_separation_sigma: f64,
    /// Height of the IR-bright atmosphere for the prediction, km; `None` takes the sensor's.
    pub atmosphere_height_km: Option<f64>,
    /// With an attitude, samples with the Sun predicted within the field-of-view half-width plus
    /// this margin are left out of the detection, rad; `None` keeps them. Default 1.5 deg (three times a
    /// 0.5 deg attitude error).
    pub sun_mask_margin_rad: Option<f64>,
}

impl Default for IrSettings {
    fn default() -> Self {
        Self {
            median_window: 3,
            hysteresis_fraction: 0.05,
            max_gap_periods: 3.0,
            match_window_s: 3.0,
            min_level_separation_sigma: 10.0,
            atmosphere_height_km: None,
            sun_mask_margin_rad: Some(1.5f64.to_radians()),
        }
    }
}

impl IrSettings {
    /// Checks the ranges: odd median window, hysteresis in [0, 0.5), gap limit at least one period,
    /// positive match window and separation, margin in [0, pi/2), atmosphere in [0, 200] km.
    pub fn validate(&self) -> Result<()> {
        use super::{check_setting as check, is_margin, is_positive};
        let w = self.median_window;
        check(
            "ir.median_window",
            w as f64,
            w % 2 == 1,
            "an odd number of samples",
        )?;
        let h = self.hysteresis_fraction;
        check(
            "ir.hysteresis_fraction",
            h,
            (0.0..0.5).contains(&h),
            "[0, 0.5)",
        )?;
        let g = self.max_gap_periods;
        check(
            "ir.max_gap_periods",
            g,
            g >= 1.0 && g.is_finite(),
            "at least 1",
        )?;
        check(
            "ir.match_window_s",
            self.match_window_s,
            is_positive(self.match_window_s),
            "a positive number of seconds",
        )?;
        let sep = self.min_level_separation_sigma;
        check(
            "ir.min_level_separation_sigma",
            sep,
            is_positive(sep),
            "a positive number",
        )?;
        let m = self.sun_mask_margin_rad.unwrap_or(0.0);
        check(
            "ir.sun_mask_margin_rad",
            m,
            is_margin(m),
            "[0, pi/2), or none",
        )?;
        let a = self.atmosphere_height_km.unwrap_or(0.0);
        check(
            "ir.atmosphere_height_km",
            a,
            (0.0..=200.0).contains(&a),
            "[0, 200] km, or none",
        )
    }
}

/// What the detection found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum DetectionStatus {
    /// Two levels were found and the crossings between them detected.
    Detected,
    /// The output has one level only (the axis never crossed the limb, or the sensor is dead).
    SingleLevel,
    /// Fewer valid samples than the median window.
    TooFewSamples,
}

/// One crossing detected in the raw output.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DetectedCrossing {
    /// Interpolated time of the mid-level crossing.
    pub time: Epoch,
    /// Entering or leaving the Earth disk.
    pub kind: CrossingKind,
}

/// The detection of a series.
#[derive(Debug, Clone, PartialEq)]
pub struct Detection {
    /// Outcome.
    pub status: DetectionStatus,
    /// Space level, counts (None with too few samples).
    pub space_level: Option<f64>,
    /// Earth level, counts.
    pub earth_level: Option<f64>,
    /// Noise estimate, counts (1 sigma).
    pub noise: Option<f64>,
    /// Crossings, in time order.
    pub crossings: Vec<DetectedCrossing>,
    /// Gaps longer than the limit: (last time before, first time after).
    pub gaps: Vec<(Epoch, Epoch)>,
}

/// Detects the limb crossings of a raw IR series (`None` for a missing sample). `times` must
/// increase strictly. Samples flagged in `sun_mask` (the Sun predicted in the field of view, see
/// [`sun_in_view_mask`]) are treated as missing; without a mask only the running median protects
/// against Sun spikes.
pub fn detect_crossings(
    times: &[Epoch],
    raw: &[Option<f64>],
    sun_mask: Option<&[bool]>,
    settings: &IrSettings,
) -> Result<Detection> {
    for (what, found) in [
        ("IR samples", raw.len()),
        ("IR Sun mask", sun_mask.map_or(times.len(), <[bool]>::len)),
    ] {
        if found != times.len() {
            return Err(OpticalError::LengthMismatch {
                what,
                expected: times.len(),
                found,
            });
        }
    }
    let t0 = times.first().copied();
    let valid = valid_samples(times, raw, sun_mask);
    let mut empty = Detection {
        status: DetectionStatus::TooFewSamples,
        space_level: None,
        earth_level: None,
        noise: None,
        crossings: vec![],
        gaps: vec![],
    };
    let window = settings.median_window.max(1) | 1;
    let (Some(t0), true) = (t0, valid.len() >= window) else {
        return Ok(empty);
    };
    let (segments, gap_limit_s) = split_at_gaps(&valid, settings.max_gap_periods);
    let filtered: Vec<Vec<f64>> = segments
        .iter()
        .map(|seg| running_median(&valid[seg.clone()], window))
        .collect();
    let all: Vec<f64> = filtered.iter().flatten().copied().collect();
    let levels = two_levels(&all);
    let noise = noise_sigma(&valid, &segments);
    let at = |s: f64| t0.add_seconds(s).unwrap_or(t0);
    empty.gaps = segments
        .windows(2)
        .map(|w| (at(valid[w[0].end - 1].0), at(valid[w[1].start].0)))
        .collect();
    empty.space_level = levels.map(|l| l.0);
    empty.earth_level = levels.map(|l| l.1);
    empty.noise = Some(noise).filter(|n| n.is_finite());
    let separated =
        |(space, earth): &(f64, f64)| earth - space > settings.min_level_separation_sigma * noise;
    let Some((space, earth)) = levels.filter(separated) else {
        empty.status = DetectionStatus::SingleLevel;
        return Ok(empty);
    };
    let band = Hysteresis::new(space, earth, settings.hysteresis_fraction);
    let t: Vec<f64> = valid.iter().map(|p| p.0).collect();
    let f: Vec<f64> = filtered.into_iter().flatten().collect();
    for (s, kind) in band.crossings(&t, &f, gap_limit_s) {
        empty.crossings.push(DetectedCrossing { time: at(s), kind });
    }
    empty.status = DetectionStatus::Detected;
    Ok(empty)
}

/// (seconds since the first time, value) of the finite samples outside the Sun mask.
fn valid_samples(
    times: &[Epoch],
    raw: &[Option<f64>],
    sun_mask: Option<&[bool]>,
) -> Vec<(f64, f64)> {
    let Some(t0) = times.first() else {
        return vec![];
    };
    times
        .iter()
        .zip(raw)
        .enumerate()
        .filter(|(k, _)| !sun_mask.is_some_and(|m| m.get(*k).copied().unwrap_or(false)))
        .filter_map(|(_, (t, v))| {
            v.filter(|v| v.is_finite())
                .map(|v| (t.seconds_since(t0), v))
        })
        .collect()
}

/// Index ranges of the valid samples between gaps longer than `max_gap_periods` periods (the period
/// is the median spacing).
fn split_at_gaps(valid: &[(f64, f64)], max_gap_periods: f64) -> (Vec<std::ops::Range<usize>>, f64) {
    let mut dt: Vec<f64> = valid.windows(2).map(|w| w[1].0 - w[0].0).collect();
    let period = median(&mut dt).unwrap_or(1.0);
    let limit = max_gap_periods * period;
    let mut segments = vec![];
    let mut start = 0;
    for i in 1..valid.len() {
        if valid[i].0 - valid[i - 1].0 > limit {
            segments.push(start..i);
            start = i;
        }
    }
    segments.push(start..valid.len());
    (segments, limit)
}

/// Noise sigma from the spread of consecutive differences inside the segments: 1.4826 times their
/// median absolute deviation over sqrt(2) (edges and spikes are a minority of the differences).
fn noise_sigma(valid: &[(f64, f64)], segments: &[std::ops::Range<usize>]) -> f64 {
    let mut d: Vec<f64> = segments
        .iter()
        .flat_map(|seg| valid[seg.clone()].windows(2).map(|w| w[1].1 - w[0].1))
        .collect();
    let Some(centre) = median(&mut d) else {
        return 0.0;
    };
    let mut dev: Vec<f64> = d.iter().map(|x| (x - centre).abs()).collect();
    MAD_TO_SIGMA * median(&mut dev).unwrap_or(0.0) / std::f64::consts::SQRT_2
}

/// Running median of the values of `samples`; the window stays centred, so it shrinks towards the
/// ends (the last sample of a segment is its raw value, and a monotone edge is kept unchanged).
fn running_median(samples: &[(f64, f64)], window: usize) -> Vec<f64> {
    let n = samples.len();
    let mut buf = Vec::with_capacity(window);
    (0..n)
        .map(|i| {
            buf.clear();
            let half = (window / 2).min(i).min(n - 1 - i);
            let (lo, hi) = (i - half, i + half + 1);
            buf.extend(samples[lo..hi].iter().map(|p| p.1));
            median(&mut buf).unwrap_or(f64::NAN)
        })
        .collect()
}

/// The two modes (low, high) of `values`: cluster medians of a two-way split at their midpoint,
/// iterated until the split no longer changes (None without values, or when not finite).
fn two_levels(values: &[f64]) -> Option<(f64, f64)> {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let n = sorted.len();
    if n == 0 {
        return None;
    }
    let (mut lo, mut hi) = (sorted[n / 20], sorted[(n * 19) / 20]);
    let mut split = usize::MAX;
    for _ in 0..LEVEL_MAX_ITER {
        let mid = 0.5 * (lo + hi);
        let k = sorted.partition_point(|v| *v < mid);
        if k == split || k == 0 || k == n {
            break;
        }
        split = k;
        lo = median_sorted(&sorted[..k]);
        hi = median_sorted(&sorted[k..]);
    }
    (lo.is_finite() && hi.is_finite()).then_some((lo, hi))
}

fn median_sorted(v: &[f64]) -> f64 {
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// The hysteresis thresholds about the mid level.
struct Hysteresis {
    mid: f64,
    low: f64,
    high: f64,
}

impl Hysteresis {
    fn new(space: f64, earth: f64, fraction: f64) -> Self {
        let mid = 0.5 * (space + earth);
        let h = fraction.clamp(0.0, 0.49) * (earth - space);
        Self {
            mid,
            low: mid - h,
            high: mid + h,
        }
    }

    /// The crossings of a filtered series: (time s, kind). A crossing whose straddling pair spans
    /// more than `gap_limit_s` toggles the state but is not reported (it is inside a long gap).
    fn crossings(&self, t: &[f64], f: &[f64], gap_limit_s: f64) -> Vec<(f64, CrossingKind)> {
        let mut out = vec![];
        let Some(&first) = f.first() else {
            return out;
        };
        let mut on_earth = first > self.mid;
        for i in 1..f.len() {
            let kind = if !on_earth && f[i] > self.high {
                CrossingKind::Entering
            } else if on_earth && f[i] < self.low {
                CrossingKind::Leaving
            } else {
                continue;
            };
            on_earth = !on_earth;
            // The latest pair (j, j + 1) before i that straddles the mid level in this direction.
            let up = kind == CrossingKind::Entering;
            let j = (0..i)
                .rev()
                .find(|&j| {
                    if up {
                        f[j] <= self.mid && f[j + 1] > self.mid
                    } else {
                        f[j] >= self.mid && f[j + 1] < self.mid
                    }
                })
                .unwrap_or(i - 1);
            if t[j + 1] - t[j] > gap_limit_s {
                continue;
            }
            let frac = ((self.mid - f[j]) / (f[j + 1] - f[j])).clamp(0.0, 1.0);
            out.push((t[j] + frac * (t[j + 1] - t[j]), kind));
        }
        out
    }
}

/// Samples where the attitude puts the Sun within the field-of-view half-width plus `margin_rad` of
/// the boresight while the Sun is at least partly lit: the Sun spike may be there.
pub fn sun_in_view_mask(
    ir: &IrHorizonSensor,
    geometry: &PassGeometry,
    margin_rad: f64,
) -> Vec<bool> {
    let axis = ir.axis_body.normalize();
    let cos_limit = (ir.fov_half_width_rad + margin_rad)
        .min(std::f64::consts::PI)
        .cos();
    geometry
        .sun_body_unit
        .iter()
        .zip(&geometry.illum)
        .map(|(sun, illum)| *illum > 0.0 && axis.dot(sun) > cos_limit)
        .collect()
}

/// The crossings the attitude predicts, with the atmosphere height of `settings` or the sensor's.
pub fn predict_crossings(
    ir: &IrHorizonSensor,
    times: &[Epoch],
    geometry: &PassGeometry,
    settings: &IrSettings,
) -> Result<Vec<DetectedCrossing>> {
    let mut sensor = ir.clone();
    if let Some(h) = settings.atmosphere_height_km {
        sensor.atmosphere_height_km = h;
    }
    let axis = ir.axis_body.normalize();
    let offsets = geometry
        .dcm_teme_to_body
        .iter()
        .zip(&geometry.r_teme_km)
        .map(|(dcm, r)| limb_offset_rad(&sensor, &(dcm.transpose() * axis), r))
        .collect::<std::result::Result<Vec<f64>, _>>()
        .map_err(|source| OpticalError::Ir { source })?;
    let n = offsets.len().min(times.len());
    Ok(horizon_crossings(&times[..n], &offsets[..n])
        .map_err(|source| OpticalError::Ir { source })?
        .into_iter()
        .map(|c| DetectedCrossing {
            time: c.time,
            kind: c.kind,
        })
        .collect())
}

/// Pairs `detected` with `predicted` crossings of the same kind, closest first, within `window_s`:
/// for each detected crossing the index of its prediction.
pub fn match_crossings(
    detected: &[DetectedCrossing],
    predicted: &[DetectedCrossing],
    window_s: f64,
) -> Vec<Option<usize>> {
    let mut pairs: Vec<(f64, usize, usize)> = vec![];
    for (i, d) in detected.iter().enumerate() {
        // Predictions are in time order: only look at those within the window.
        let from = predicted.partition_point(|p| d.time.seconds_since(&p.time) > window_s);
        for (j, p) in predicted.iter().enumerate().skip(from) {
            let dt = d.time.seconds_since(&p.time);
            if dt < -window_s {
                break;
            }
            if p.kind == d.kind {
                pairs.push((dt.abs(), i, j));
            }
        }
    }
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut of_detected = vec![None; detected.len()];
    let mut taken = vec![false; predicted.len()];
    for (_, i, j) in pairs {
        if of_detected[i].is_none() && !taken[j] {
            of_detected[i] = Some(j);
            taken[j] = true;
        }
    }
    of_detected
}

#[cfg(test)]
#[path = "ir_tests.rs"]
mod tests;
