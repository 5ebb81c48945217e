//! The stitched fit of overlapping windows (or of separate arcs): the history from each window's
//! core, the statistics, the per-window reports, the overlaps' sigma inflation and the combined
//! calibration (see the parent module for the rules).

use nalgebra::{Matrix3, Vector3};

use super::super::request::FitRequest;
use super::super::sun_photodiodes::PhotodiodeResiduals;
use super::super::{
    AttitudeFit, AttitudeInput, AttitudeSample, CalibrationEstimate, FitStatistics, FitStatus,
    MagCalibration, WindowReport, WindowStart,
};

/// Severity order of the statuses: the windowed fit is as good as its worst window.
fn rank(s: FitStatus) -> u8 {
    match s {
        FitStatus::Converged => 0,
        FitStatus::Ambiguous => 1,
        FitStatus::NotConverged => 2,
        FitStatus::Unobservable => 3,
    }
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
pub(in crate::attitude) fn stitch(
    request: &FitRequest<'_>,
    windows: &[(usize, usize)],
    fits: Vec<AttitudeFit>,
    reasons: Vec<(WindowStart, String)>,
) -> AttitudeFit {
    let FitRequest {
        input,
        spacecraft,
        calibration: cal,
        settings,
    } = *request;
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
    let inertia = &spacecraft.inertia_body_kg_m2;
    let period = settings.oscillation_period;
    let mut motion = super::super::analysis::analyse(input, &history, inertia, period);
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
    let window_minima = fits.iter().map(AttitudeFit::minimum).collect();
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
        window_minima,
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
                &input.sun_photodiode_normals_body,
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
