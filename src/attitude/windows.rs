//! Overlapping windows: when one arc over the whole pass does not fit within the noise (a long
//! tumble is chaotic: the hysteresis rods' kinks and any model error grow until a single initial
//! state cannot predict the end of the pass), the pass is cut into overlapping windows of at most
//! `WindowSettings::length_s`, of equal length, and fitted one after the other:
//!
//! - the first window by the global search (or from the known initial state of the fit),
//! - each further window from the state the previous window's motion reaches at its first sample
//!   (attitude, rate and the rods' inductions), refined over arcs growing from half the overlap, so
//!   that the start is always inside an arc the previous window fitted;
//!
//! and stitched: every sample is taken from the window whose centre part covers it (the switch is
//! in the middle of each overlap). The result says which windows, why, and how each fitted.
//!
//! # Statistics of the stitched fit
//! Residual quantiles and attitude sigmas are those of the stitched history (each sample with its
//! own window's motion and calibration). The reduced chi-square is the windows' cost over their
//! degrees of freedom; the overlaps count twice there, as in the calibration estimate, whose bias
//! is the inverse-variance mean of the windows' biases with its sigma inflated by the square root
//! of the samples the windows used over the distinct samples (data used twice is not twice the
//! information).
//!
//! Whether a pass is windowed is decided above this layer (`fit::or_windows`).

use nalgebra::{Matrix3, Vector3};

use super::arc::Context;
use super::continuation::fit_one_arc_from;
use super::problem::hamilton_of;
use super::request::{FitRequest, InitialState};
use super::result::{Windowing, WindowingKind};
use super::search::global_fit;
use super::sun_photodiodes::PhotodiodeResiduals;
use super::{
    AttitudeFit, AttitudeInput, AttitudeSample, CalibrationEstimate, FitStatistics, FitStatus,
    MagCalibration, Result, WindowReport, WindowStart,
};
use crate::spacecraft::Spacecraft;

/// The windows of a pass: sample ranges `first..end` of at most `length_s`, overlapping by at
/// least `overlap_s`, all of one length, covering every sample.
pub(super) fn plan(offsets_s: &[f64], length_s: f64, overlap_s: f64) -> Vec<(usize, usize)> {
    let n = offsets_s.len();
    let total_s = offsets_s[n - 1];
    if total_s <= length_s {
        return vec![(0, n)];
    }
    let count = ((total_s - overlap_s) / (length_s - overlap_s)).ceil() as usize;
    let len_s = (total_s + (count - 1) as f64 * overlap_s) / count as f64;
    let step_s = len_s - overlap_s;
    (0..count)
        .map(|i| {
            let (t_a, t_b) = (i as f64 * step_s, i as f64 * step_s + len_s);
            let first = offsets_s.partition_point(|&t| t < t_a - 1e-9);
            let end = if i + 1 == count {
                n
            } else {
                offsets_s.partition_point(|&t| t <= t_b + 1e-9)
            };
            (first, end)
        })
        .collect()
}

/// Severity order of the statuses: the windowed fit is as good as its worst window.
fn rank(s: FitStatus) -> u8 {
    match s {
        FitStatus::Converged => 0,
        FitStatus::Ambiguous => 1,
        FitStatus::NotConverged => 2,
        FitStatus::Unobservable => 3,
    }
}

/// The windowed fit of a pass, `why` it is windowed; window 1 by the global search, or from
/// `initial` when given. Each further window is refined over arcs growing from half the overlap
/// even when refining a previous windowed fit: its start moves with the refined motion before it,
/// and one step over a whole window of a chaotic motion does not converge (seen on the tumbling
/// orbit: reduced chi2 17 instead of 0.95).
pub(super) fn windowed(
    request: &FitRequest<'_>,
    why: &str,
    initial: Option<&InitialState>,
) -> Result<AttitudeFit> {
    let FitRequest {
        input,
        spacecraft,
        calibration,
        settings,
    } = *request;
    let w = &settings.windows;
    let offsets_s = input.offsets_s();
    let windows = plan(&offsets_s, w.length_s, w.overlap_s);
    let because = why.to_owned();
    let why = format!(
        "{why}: {} windows of {:.0} s overlapping by at least {:.0} s",
        windows.len(),
        offsets_s[windows[0].1 - 1],
        w.overlap_s
    );
    let mut fits: Vec<AttitudeFit> = Vec::with_capacity(windows.len());
    let mut reasons = Vec::with_capacity(windows.len());
    let mut next: Option<InitialState> = initial.cloned();
    for (i, &(first, end)) in windows.iter().enumerate() {
        let sub = input.window(first, end)?;
        let sub_request = request.with_input(&sub);
        let fit = match &next {
            None => {
                reasons.push((
                    WindowStart::GlobalSearch,
                    format!("{why}; window {} by the global search", i + 1),
                ));
                let (ctx, hints) = Context::new(&sub_request)?;
                global_fit(&ctx, &hints)?
            }
            Some(state) => {
                reasons.push(if i == 0 {
                    (
                        WindowStart::KnownState,
                        format!("{why}; window 1 from the known initial state"),
                    )
                } else {
                    (
                        WindowStart::PreviousWindow,
                        format!(
                            "window {} from the motion of window {i} at {}",
                            i + 1,
                            sub.times[0].to_iso8601_ms()
                        ),
                    )
                });
                fit_one_arc_from(&sub_request, state, 0.5 * w.overlap_s)?
            }
        };
        // A window after a gap that it does not overlap starts by the global search.
        if let Some(&(next_first, _)) = windows.get(i + 1).filter(|(f, _)| *f < end) {
            let rods0 = if i == 0 {
                initial.and_then(|s| s.rods_t.clone())
            } else {
                next.as_ref().and_then(|s| s.rods_t.clone())
            };
            next = Some(state_at(&sub_request, &fit, rods0, next_first - first)?);
        } else {
            next = None;
        }
        fits.push(fit);
    }
    let mut fit = stitch(input, spacecraft, calibration, &windows, fits, reasons);
    fit.windowing = Some(Windowing {
        kind: WindowingKind::Windows,
        because,
    });
    Ok(fit)
}

/// The state a window's fitted motion reaches at its sample `k` (attitude, relative rate, rods).
fn state_at(
    sub: &FitRequest<'_>,
    fit: &AttitudeFit,
    rods0_t: Option<Vec<f64>>,
    k: usize,
) -> Result<InitialState> {
    let (ctx, _) = Context::new(sub)?;
    let x = &fit.xi;
    let (q0, w0) = (x.q_orb_to_body, x.w_rel_body_rad_s);
    let traj = ctx.dynamics.propagate(
        &sub.input.table,
        hamilton_of(&q0),
        [w0.x, w0.y, w0.z],
        x.dipole_scale.unwrap_or(1.0),
        x.inertia_scale.map(|c| [c[0] - 1.0, c[1] - 1.0]),
        rods0_t.as_deref(),
        0.0,
        &ctx.offsets_s[..=k],
        ctx.h_max_s,
    )?;
    let q = traj.q_orb_to_body[k];
    let w = traj.w_rel_body_rad_s[k];
    Ok(InitialState {
        q_orb_to_body: nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            q[0], q[1], q[2], q[3],
        )),
        w_rel_body_rad_s: Vector3::new(w[0], w[1], w[2]),
        rods_t: Some(traj.rods_end_t),
    })
}

/// The correction matrix and bias a window's samples are calibrated with.
fn window_calibration(fit: &AttitudeFit, cal: &MagCalibration) -> (Matrix3<f64>, Vector3<f64>) {
    match &fit.calibration {
        Some(c) => (c.correction, c.bias_nt),
        None => (
            cal.correction().unwrap_or_else(Matrix3::identity),
            cal.bias_nt,
        ),
    }
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    sorted
        .get(((sorted.len().max(1) - 1) as f64 * p).round() as usize)
        .copied()
        .unwrap_or(0.0)
}

/// The stitched fit of the windows (or of arcs: windows that do not overlap).
pub(super) fn stitch(
    input: &AttitudeInput,
    spacecraft: &Spacecraft,
    cal: &MagCalibration,
    windows: &[(usize, usize)],
    fits: Vec<AttitudeFit>,
    reasons: Vec<(WindowStart, String)>,
) -> AttitudeFit {
    let n = input.times.len();
    let cuts = core_cuts(windows, n);
    let inflation = overlap_inflation(windows, &fits);
    let stitched = stitched_history(input, cal, windows, &cuts, &fits, inflation);
    let statistics = stitched_statistics(&fits, &stitched, inflation);
    let reports = window_reports(input, windows, &cuts, &fits, reasons);
    let status = fits
        .iter()
        .map(|f| f.status)
        .max_by_key(|s| rank(*s))
        .unwrap_or(FitStatus::NotConverged);
    let history = stitched.history;
    let mut motion = super::analysis::analyse(input, &history, &spacecraft.inertia_body_kg_m2);
    // The mean rate over the pass is the core-weighted mean of the windows' means; its sigma
    // combines the windows' (independent) sigmas with the same weights.
    motion.rate_norm_sigma_deg_s = fits
        .iter()
        .enumerate()
        .map(|(i, f)| {
            let share = (cuts[i + 1] - cuts[i]) as f64 / n as f64;
            f.motion.rate_norm_sigma_deg_s.map(|s| (share * s).powi(2))
        })
        .sum::<Option<f64>>()
        .map(f64::sqrt);
    let used: usize = fits.iter().map(|f| f.statistics.samples).sum();
    let reuse = used as f64 / stitched.mag_deg.len().max(1) as f64;
    let calibration = combined_calibration(&fits, reuse);
    let first = fits.into_iter().next().expect("at least one window");
    AttitudeFit {
        status,
        xi: first.xi,
        calibration,
        statistics,
        search: first.search,
        windows: reports,
        windowing: None,
        arcs: vec![],
        motion,
        history,
    }
}

/// The first sample of each window's core, then `n`: the core of window i runs from the middle of
/// its overlap with the previous window to the middle of its overlap with the next.
fn core_cuts(windows: &[(usize, usize)], n: usize) -> Vec<usize> {
    (0..=windows.len())
        .map(|i| match i {
            0 => 0,
            i if i == windows.len() => n,
            i => (windows[i].0 + windows[i - 1].1).div_ceil(2),
        })
        .collect()
}

/// The history stitched from the windows' cores (sigmas multiplied by `inflation`) with the
/// residuals of the samples there.
struct Stitched {
    history: Vec<AttitudeSample>,
    /// Field direction residuals, deg.
    mag_deg: Vec<f64>,
    /// Sun direction residuals, deg.
    sun_deg: Vec<f64>,
    photodiodes: PhotodiodeResiduals,
}

fn stitched_history(
    input: &AttitudeInput,
    cal: &MagCalibration,
    windows: &[(usize, usize)],
    cuts: &[usize],
    fits: &[AttitudeFit],
    inflation: f64,
) -> Stitched {
    let n = input.times.len();
    let mut out = Stitched {
        history: Vec::with_capacity(n),
        mag_deg: vec![],
        sun_deg: vec![],
        photodiodes: PhotodiodeResiduals::default(),
    };
    for (i, fit) in fits.iter().enumerate() {
        let first = windows[i].0;
        let (c, bias) = window_calibration(fit, cal);
        let d_t = cal.dcm_body_to_mag.transpose();
        let sun_bias = fit.xi.sun_bias_orb.unwrap_or_else(Vector3::zeros);
        for k in cuts[i]..cuts[i + 1] {
            let mut h = fit.history[k - first].clone();
            h.sigma_deg *= inflation;
            let a = h.q_orb_to_body;
            if let Some(m) = input.reading(k) {
                out.mag_deg.push(
                    (d_t * c * (m - bias))
                        .angle(&(a * input.b_orb_nt[k]))
                        .to_degrees(),
                );
            }
            if let Some(Some(s)) = input.sun_body.get(k) {
                out.sun_deg.push(
                    s.sun_body_unit
                        .angle(&(a * input.sun_orb_unit[k]))
                        .to_degrees(),
                );
            }
            out.photodiodes.add(
                input.photodiode_equations(k),
                &(a * (input.sun_orb_unit[k] + sun_bias)),
                fit.xi.sun_photodiode_offsets.as_deref().unwrap_or(&[]),
            );
            out.history.push(h);
        }
    }
    out
}

/// The statistics of the stitched fit: counts and residuals over the cores, the reduced chi-square
/// of the windows weighted by their degrees of freedom.
fn stitched_statistics(fits: &[AttitudeFit], s: &Stitched, inflation: f64) -> FitStatistics {
    let rms = |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / v.len().max(1) as f64).sqrt();
    let mut sorted = s.mag_deg.clone();
    sorted.sort_by(f64::total_cmp);
    let dof = |f: &AttitudeFit| {
        (3 * (f.statistics.samples + f.statistics.sun_samples)
            + f.statistics.sun_photodiode_equations) as f64
    };
    let dof_sum: f64 = fits.iter().map(dof).sum();
    let sigmas: Vec<f64> = s.history.iter().map(|h| h.sigma_deg).collect();
    let photodiodes = &s.photodiodes;
    FitStatistics {
        samples: s.mag_deg.len(),
        sun_samples: s.sun_deg.len(),
        sun_photodiode_equations: photodiodes.equations,
        sun_photodiode_bounds_violated: photodiodes.bounds_violated,
        downweighted: fits.iter().map(|f| f.statistics.downweighted).sum(),
        chi2_reduced: fits
            .iter()
            .map(|f| f.statistics.chi2_reduced * dof(f))
            .sum::<f64>()
            / dof_sum.max(1.0),
        residual_rms_deg: rms(&s.mag_deg),
        residual_q50_deg: percentile(&sorted, 0.5),
        residual_q99_deg: percentile(&sorted, 0.99),
        residual_max_deg: percentile(&sorted, 1.0),
        sun_residual_rms_deg: (!s.sun_deg.is_empty() || photodiodes.equations > 0).then(|| {
            ((s.sun_deg.iter().map(|x| x * x).sum::<f64>() + photodiodes.sum_sq_deg2)
                / (s.sun_deg.len() + photodiodes.equations) as f64)
                .sqrt()
        }),
        sun_photodiode_residual_rms_sigma: photodiodes.rms_sigma(),
        iterations: fits.iter().map(|f| f.statistics.iterations).sum(),
        condition: fits
            .iter()
            .map(|f| f.statistics.condition)
            .fold(0.0, f64::max),
        attitude_sigma_mean_deg: sigmas.iter().sum::<f64>() / sigmas.len().max(1) as f64,
        attitude_sigma_max_deg: sigmas.iter().copied().fold(0.0, f64::max),
        sigma_inflation: inflation,
        rejected: 0,
    }
}

/// One report per window: its span, the core it gave the history, its fit, how it started.
fn window_reports(
    input: &AttitudeInput,
    windows: &[(usize, usize)],
    cuts: &[usize],
    fits: &[AttitudeFit],
    reasons: Vec<(WindowStart, String)>,
) -> Vec<WindowReport> {
    fits.iter()
        .zip(reasons)
        .enumerate()
        .map(|(i, (f, (started_by, reason)))| WindowReport {
            start: input.times[windows[i].0],
            stop: input.times[windows[i].1 - 1],
            used_from: input.times[cuts[i]],
            used_to: input.times[cuts[i + 1] - 1],
            status: f.status,
            samples: f.statistics.samples,
            chi2_reduced: f.statistics.chi2_reduced,
            residual_rms_deg: f.statistics.residual_rms_deg,
            bias_nt: f.calibration.as_ref().map(|c| c.bias_nt),
            started_by,
            reason,
        })
        .collect()
}

/// The factor on the attitude sigmas from the overlaps: sqrt(mean d^2 / mean (s_a^2 + s_b^2)) over
/// every overlap sample, d the angle between the two windows' attitudes and s_a, s_b their sigmas,
/// when above 1. A lower bound of the true factor: a window starts from the one before, so their
/// errors are correlated and their disagreement understates them.
fn overlap_inflation(windows: &[(usize, usize)], fits: &[AttitudeFit]) -> f64 {
    let (mut d2, mut s2) = (0.0, 0.0);
    for i in 1..windows.len() {
        let (a, b) = (&fits[i - 1], &fits[i]);
        for k in windows[i].0..windows[i - 1].1 {
            let (ha, hb) = (
                &a.history[k - windows[i - 1].0],
                &b.history[k - windows[i].0],
            );
            d2 += ha
                .q_orb_to_body
                .angle_to(&hb.q_orb_to_body)
                .to_degrees()
                .powi(2);
            s2 += ha.sigma_deg.powi(2) + hb.sigma_deg.powi(2);
        }
    }
    if s2 > 0.0 {
        (d2 / s2).sqrt().max(1.0)
    } else {
        1.0
    }
}

/// The windows' joint calibrations combined: bias by inverse variance (sigma inflated by the
/// square root of `reuse`, the samples the windows used over the distinct samples), matrices by
/// sample-weighted mean.
fn combined_calibration(fits: &[AttitudeFit], reuse: f64) -> Option<CalibrationEstimate> {
    let cals: Vec<(&CalibrationEstimate, f64)> = fits
        .iter()
        .map(|f| Some((f.calibration.as_ref()?, f.statistics.samples as f64)))
        .collect::<Option<_>>()?;
    let total: f64 = cals.iter().map(|c| c.1).sum();
    let mut bias_nt = Vector3::zeros();
    let mut bias_sigma_nt = Vector3::zeros();
    for i in 0..3 {
        let w: Vec<f64> = cals
            .iter()
            .map(|(c, _)| c.bias_sigma_nt[i].max(1e-9).powi(-2))
            .collect();
        let wsum: f64 = w.iter().sum();
        bias_nt[i] = cals
            .iter()
            .zip(&w)
            .map(|((c, _), w)| c.bias_nt[i] * w)
            .sum::<f64>()
            / wsum;
        bias_sigma_nt[i] = (reuse.max(1.0) / wsum).sqrt();
    }
    let mean = |pick: fn(&CalibrationEstimate) -> Matrix3<f64>| {
        let mut m = Matrix3::zeros();
        for (c, s) in &cals {
            m += pick(c).map(|v| v * s / total);
        }
        m
    };
    // element by element by inverse variance, as the bias
    let correction_sigma = Matrix3::from_fn(|r, k| {
        let wsum: f64 = cals
            .iter()
            .map(|(c, _)| c.correction_sigma[(r, k)].max(1e-12).powi(-2))
            .sum();
        (reuse.max(1.0) / wsum).sqrt()
    });
    Some(CalibrationEstimate {
        bias_nt,
        bias_sigma_nt,
        correction_sigma,
        correction: mean(|c| c.correction),
        matrix: mean(|c| c.matrix),
    })
}

#[cfg(test)]
mod tests {
    use super::plan;

    #[test]
    fn windows_cover_the_pass_with_the_overlap() {
        let t: Vec<f64> = (0..=5600).map(f64::from).collect();
        let w = plan(&t, 2400.0, 600.0);
        assert_eq!(w.len(), 3);
        assert_eq!(w[0].0, 0);
        assert_eq!(w[2].1, t.len());
        for p in w.windows(2) {
            let overlap = t[p[0].1 - 1] - t[p[1].0];
            assert!(overlap >= 600.0 - 1.0, "{overlap}");
        }
        for &(a, b) in &w {
            assert!(t[b - 1] - t[a] <= 2400.0 + 1e-9);
        }
        assert_eq!(plan(&t[..2000], 2400.0, 600.0), vec![(0, 2000)]);
    }
}
