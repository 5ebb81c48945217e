//! The leave-one-out local fit of the screening and what it finds on the magnetometer axes:
//! spikes (farther than [`SPIKE_K`] local robust scales from the quadratic fit of their
//! neighbours) and noise bursts (stretches [`BURST_FACTOR`] times the axis's median scatter).
//!
//! # Units
//! Values in the column's units (nT for the magnetometer), times in seconds since the first sample.

use super::{
    BURST_FACTOR, EXTRAPOLATION_FACTOR, INCOMPLETE_FACTOR, SPIKE_HALF_WINDOW, SPIKE_K,
    SPIKE_NOISE_FLOOR, SPIKE_PASSES, local_scales, median,
};
use crate::validate::mask::{ExclusionMask, ExclusionReason};

/// What a local prediction stands on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Support {
    /// A quadratic through all `2 SPIKE_HALF_WINDOW` neighbours.
    Full,
    /// A quadratic through neighbours on both sides, some of them missing.
    Incomplete,
    /// A line, or neighbours on one side only.
    Extrapolated,
}

impl Support {
    /// How many times larger than a full neighbourhood's its prediction error is allowed to be.
    fn factor(self) -> f64 {
        match self {
            Self::Full => 1.0,
            Self::Incomplete => INCOMPLETE_FACTOR,
            Self::Extrapolated => EXTRAPOLATION_FACTOR,
        }
    }
}

/// Leave-one-out prediction of `values[k]` by a quadratic in time through the usable neighbours
/// within [`SPIKE_HALF_WINDOW`] samples (a line with fewer than four, nothing with fewer than two).
/// Neighbours farther than `max_dt_s` (across a gap) take no part. With the prediction comes what
/// it stands on: an incomplete neighbourhood (cells missing nearby), or a line or an extrapolation
/// (a sample at the edge of the pass or of a gap), errs more than a full one.
fn predict(
    k: usize,
    values: &[Option<f64>],
    usable: &[bool],
    offsets_s: &[f64],
    max_dt_s: f64,
) -> Option<(f64, Support)> {
    let lo = k.saturating_sub(SPIKE_HALF_WINDOW);
    let hi = (k + SPIKE_HALF_WINDOW + 1).min(values.len());
    let points: Vec<(f64, f64)> = (lo..hi)
        .filter(|&j| j != k && usable[j])
        .filter_map(|j| Some((offsets_s[j] - offsets_s[k], values[j]?)))
        .filter(|(dt, _)| dt.abs() <= max_dt_s)
        .collect();
    let one_sided = !(points.iter().any(|p| p.0 < 0.0) && points.iter().any(|p| p.0 > 0.0));
    let scale = points
        .iter()
        .map(|(x, _)| x.abs())
        .fold(0.0, f64::max)
        .max(1e-9);
    if points.len() < 4 {
        // A line through the points, evaluated at 0.
        let (mut a, mut b) = (nalgebra::Matrix2::zeros(), nalgebra::Vector2::zeros());
        for (x, y) in &points {
            let row = nalgebra::Vector2::new(1.0, x / scale);
            a += row * row.transpose();
            b += row * *y;
        }
        return a.lu().solve(&b).map(|c| (c[0], Support::Extrapolated));
    }
    let (mut a, mut b) = (nalgebra::Matrix3::zeros(), nalgebra::Vector3::zeros());
    for (x, y) in &points {
        let u = x / scale;
        let row = nalgebra::Vector3::new(1.0, u, u * u);
        a += row * row.transpose();
        b += row * *y;
    }
    let support = if one_sided {
        Support::Extrapolated
    } else if points.len() < 2 * SPIKE_HALF_WINDOW {
        Support::Incomplete
    } else {
        Support::Full
    };
    a.lu().solve(&b).map(|c| (c[0], support))
}

/// The time axis of the leave-one-out local fit.
pub(super) struct LocalFit<'a> {
    pub(super) offsets_s: &'a [f64],
    /// Neighbours farther than this from the sample take no part, s.
    pub(super) max_dt_s: f64,
}

impl LocalFit<'_> {
    /// Each sample's departure from the local fit of its usable neighbours, with whether that fit
    /// is an extrapolation; `None` where the sample is absent or not `usable`.
    fn residuals(&self, values: &[Option<f64>], usable: &[bool]) -> Vec<Option<(f64, Support)>> {
        (0..values.len())
            .map(|k| {
                let v = values[k].filter(|_| usable[k])?;
                predict(k, values, usable, self.offsets_s, self.max_dt_s)
                    .map(|(p, support)| (v - p, support))
            })
            .collect()
    }
}

/// The scatter is measured on the interpolations from full neighbourhoods only.
fn interpolated(predicted: &[Option<(f64, Support)>]) -> Vec<Option<f64>> {
    predicted
        .iter()
        .map(|p| p.filter(|p| p.1 == Support::Full).map(|p| p.0))
        .collect()
}

/// Magnetometer spikes on one axis: farther from the local fit than [`SPIKE_K`] local robust scales
/// and [`SPIKE_NOISE_FLOOR`] noise sigmas, refitted without the flagged samples.
pub(super) fn spikes(
    axis: usize,
    values: &[Option<f64>],
    local: &LocalFit<'_>,
    noise_sigma: f64,
    mask: &mut ExclusionMask,
) {
    let n = values.len();
    let screened: Vec<bool> = (0..n)
        .map(|k| values[k].is_some() && !mask.mag_excluded(k))
        .collect();
    let mut usable = screened.clone();
    for _pass in 0..SPIKE_PASSES {
        // Every screened sample is predicted, flagged ones too, so that a sample can be cleared.
        let predicted: Vec<Option<(f64, Support)>> = (0..n)
            .map(|k| {
                let v = values[k].filter(|_| screened[k])?;
                predict(k, values, &usable, local.offsets_s, local.max_dt_s)
                    .map(|(p, support)| (v - p, support))
            })
            .collect();
        let scales = local_scales(&interpolated(&predicted));
        // Each sample's departure in units of the limit of a full neighbourhood, and the factor
        // its own prediction's support allows beyond that.
        let departure: Vec<(f64, f64)> = (0..n)
            .map(|k| match (predicted[k], scales[k]) {
                (Some((r, support)), Some(s)) => (
                    r.abs() / (SPIKE_K * s).max(SPIKE_NOISE_FLOOR * noise_sigma),
                    support.factor(),
                ),
                _ => (0.0, 1.0),
            })
            .collect();
        let mut changed = false;
        for k in 0..n {
            if predicted[k].is_none() || scales[k].is_none() {
                continue;
            }
            let (d, allowed) = departure[k];
            // A spike spoils its neighbours' predictions too, and departs most itself (its
            // neighbours see it through their fits' weights): only the sample departing most in its
            // neighbourhood (among those not yet flagged) is flagged in a round, and its neighbours
            // are judged again without it.
            let lo = k.saturating_sub(SPIKE_HALF_WINDOW);
            let hi = (k + SPIKE_HALF_WINDOW + 1).min(n);
            let worst = (lo..hi).all(|j| j == k || !usable[j] || departure[j].0 <= d);
            let flag = d > allowed && worst;
            let clear = d <= allowed;
            if (flag && usable[k]) || (clear && !usable[k]) {
                usable[k] = !usable[k];
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }
    for k in 0..n {
        if screened[k] && !usable[k] {
            mask.exclude(axis, k, ExclusionReason::Spike);
        }
    }
}

/// Noise bursts in column `c`: stretches whose local scatter about the local fit (excluded samples
/// left out) is [`BURST_FACTOR`] times the column's median scatter and its noise sigma.
pub(super) fn bursts(
    c: usize,
    values: &[Option<f64>],
    local: &LocalFit<'_>,
    noise_sigma: f64,
    mask: &mut ExclusionMask,
) {
    let n = values.len();
    let usable: Vec<bool> = (0..n)
        .map(|k| values[k].is_some() && mask.reason(c, k).is_none())
        .collect();
    let scales = local_scales(&interpolated(&local.residuals(values, &usable)));
    let Some(typical) = median(scales.iter().flatten().copied().collect()) else {
        return;
    };
    let limit = BURST_FACTOR * typical.max(noise_sigma);
    for k in 0..n {
        if scales[k].is_some_and(|s| s > limit) && values[k].is_some() {
            mask.exclude(c, k, ExclusionReason::NoiseBurst);
        }
    }
}
