//! The Sun term of the attitude fit inside a pass: the photodiodes, calibrated against the
//! magnetometer-only attitude, give Sun directions in body axes; the fit is refined with them
//! (issue 5: over a short fast tumble the field hardly turns in the orbital frame and the rotation
//! about it is weakly observable from the magnetometer alone) and the optical calibration is run
//! again with the refined attitude.
//!
//! The magnetometer-only fit is kept in the result (`attitude_sun_term`) as the independent check:
//! the refined attitude has seen the photodiodes, so their validation against it is no longer
//! independent of them, while the UV sensor and the IR horizon sensor still are.

use serde::Serialize;

use super::context::PassContext;
use super::rejection::{REJECTION_ROUNDS, sun_residual_norms};
use super::{PipelineError, Result};
use crate::attitude::{
    AttitudeFit, AttitudeInput, FitSettings, FitStatus, MagCalibration, SunObservation, refine_fit,
};
use crate::calibrate::optical::OpticalCalibration;
use crate::frames::from_paper_components;
use crate::validate::screen;

/// Fewest Sun directions worth a refinement (below, a handful of samples could not change the fit
/// but could pull it with an outlier).
pub const MIN_SUN_OBSERVATIONS: usize = 10;

/// What the Sun term did, in `result.json` under `attitude_sun_term`.
#[derive(Debug, Clone, Serialize)]
pub struct SunTermReport {
    /// Sun directions from the calibrated photodiodes offered to the fit.
    pub observations: usize,
    /// True when the refined fit (with the Sun term) is the pass's attitude (in at least one of its
    /// arcs, for a pass fitted as separate arcs: `reason` names each arc's outcome).
    pub used: bool,
    /// Why it is used or not.
    pub reason: String,
    /// The magnetometer-only fit: status.
    pub magnetometer_only_status: FitStatus,
    /// Its reduced chi-square.
    pub magnetometer_only_chi2_reduced: f64,
    /// Its field-direction residual rms, deg.
    pub magnetometer_only_residual_rms_deg: f64,
    /// RMS over the pass of the angle between the magnetometer-only and the refined attitude, deg.
    pub change_rms_deg: Option<f64>,
    /// Sun directions the k-sigma rejection left out of the refined fit.
    pub rejected: usize,
}

/// The refined fit when the Sun term helps, with the report; `None` for the fit when it is not used.
/// `input` holds the pass's samples `first..` (an arc of it): the Sun directions of those samples
/// are used.
pub fn refine(
    ctx: &PassContext,
    first: usize,
    input: &AttitudeInput,
    start_calibration: &MagCalibration,
    settings: &FitSettings,
    fit: &AttitudeFit,
    optical: &OpticalCalibration,
) -> Result<(Option<AttitudeFit>, SunTermReport)> {
    let end = first + input.times.len();
    let observations: Vec<_> = optical
        .sun_direction
        .observations
        .iter()
        .filter(|o| (first..end).contains(&o.index))
        .collect();
    let mut report = SunTermReport {
        observations: observations.len(),
        used: false,
        reason: String::new(),
        magnetometer_only_status: fit.status,
        magnetometer_only_chi2_reduced: fit.statistics.chi2_reduced,
        magnetometer_only_residual_rms_deg: fit.statistics.residual_rms_deg,
        change_rms_deg: None,
        rejected: 0,
    };
    if observations.len() < MIN_SUN_OBSERVATIONS {
        report.reason = format!(
            "{} Sun directions from the photodiodes, fewer than {MIN_SUN_OBSERVATIONS}",
            observations.len()
        );
        return Ok((None, report));
    }
    if fit.status != FitStatus::Converged {
        report.reason = format!(
            "the magnetometer-only fit is {}: no refinement from it",
            fit.status.words()
        );
        return Ok((None, report));
    }
    let mut with_sun = input.clone();
    with_sun.sun_body = vec![None; input.times.len()];
    for o in &observations {
        if let Some(slot) = with_sun.sun_body.get_mut(o.index - first) {
            *slot = Some(SunObservation {
                sun_body_unit: o.sun_body_unit,
                sigma_rad: o.sigma_rad,
            });
        }
    }
    // Start at the previous minimum: its joint calibration as the initial one.
    let calibration = super::rejection::joint_calibration(fit, start_calibration);
    let refine = |with_sun: &AttitudeInput| {
        refine_fit(with_sun, &ctx.spacecraft, &calibration, settings, fit).map_err(|e| {
            PipelineError::Step {
                step: "attitude reconstruction with the Sun term",
                reason: format!("{}: {e}", ctx.telemetry_path.display()),
            }
        })
    };
    let mut refined = refine(&with_sun)?;
    // The k-sigma rejection of Sun directions (a shifted stamp, a burst of photodiode noise), each
    // round refined again from the magnetometer-only minimum.
    for _ in 0..REJECTION_ROUNDS {
        let flagged = screen::fit_outliers(&sun_residual_norms(&with_sun, &refined), 2);
        if flagged.is_empty() {
            break;
        }
        for k in &flagged {
            with_sun.sun_body[*k] = None;
        }
        report.rejected += flagged.len();
        refined = refine(&with_sun)?;
    }
    let n = fit.history.len().min(refined.history.len()).max(1);
    let sum_sq: f64 = fit
        .history
        .iter()
        .zip(&refined.history)
        .map(|(a, b)| {
            from_paper_components(a.q_orb_to_body)
                .angle_to(&from_paper_components(b.q_orb_to_body))
                .to_degrees()
                .powi(2)
        })
        .sum();
    report.change_rms_deg = Some((sum_sq / n as f64).sqrt());
    if refined.status == FitStatus::Converged {
        report.used = true;
        report.reason = format!(
            "{} Sun directions added: reduced chi2 {:.2}, Sun residual rms {:.2} deg",
            refined.statistics.sun_samples,
            refined.statistics.chi2_reduced,
            refined.statistics.sun_residual_rms_deg.unwrap_or(f64::NAN)
        );
        Ok((Some(refined), report))
    } else {
        report.reason = format!(
            "the fit with the Sun term is {} (reduced chi2 {:.2}): the magnetometer-only fit is kept",
            refined.status.words(),
            refined.statistics.chi2_reduced
        );
        Ok((None, report))
    }
}

/// One report for a pass fitted as arcs (`reports` with the arcs' sample counts): the Sun term is
/// used when it is used in any arc (`reason` says which); `fit` is the merged magnetometer-only fit.
pub fn combine(fit: &AttitudeFit, reports: Vec<(SunTermReport, usize)>) -> SunTermReport {
    if reports.len() == 1 {
        return reports.into_iter().next().expect("one report").0;
    }
    let samples: usize = reports.iter().map(|r| r.1).sum();
    // An arc that kept its magnetometer-only fit changed by 0.
    let change = reports.iter().any(|r| r.0.used).then(|| {
        let sum: f64 = reports
            .iter()
            .filter(|r| r.0.used)
            .map(|(r, n)| r.change_rms_deg.map_or(0.0, |c| c * c * *n as f64))
            .sum();
        (sum / samples.max(1) as f64).sqrt()
    });
    SunTermReport {
        observations: reports.iter().map(|r| r.0.observations).sum(),
        used: reports.iter().any(|r| r.0.used),
        reason: reports
            .iter()
            .enumerate()
            .map(|(i, r)| format!("arc {}: {}", i + 1, r.0.reason))
            .collect::<Vec<_>>()
            .join("; "),
        magnetometer_only_status: fit.status,
        magnetometer_only_chi2_reduced: fit.statistics.chi2_reduced,
        magnetometer_only_residual_rms_deg: fit.statistics.residual_rms_deg,
        change_rms_deg: change,
        rejected: reports.iter().map(|r| r.0.rejected).sum(),
    }
}
