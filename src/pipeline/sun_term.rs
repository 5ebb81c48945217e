//! The Sun term of the attitude fit inside a pass: the photodiodes, calibrated against the
//! magnetometer-only attitude, give per sample one scalar equation per lit photodiode and one bound
//! per unlit one ([`crate::calibrate::optical::sun_projection`], with their error model); the fit is
//! refined with them (issue 5: over a short fast tumble the field hardly turns in the orbital frame
//! and the rotation about it is weakly observable from the magnetometer alone) and the optical
//! calibration is run again with the refined attitude.
//!
//! The Sun directions derived from the photodiodes (`optical.sun_direction`) do not enter the fit
//! (issue 12: one from two lit photodiodes assumes its out-of-plane part, an error of up to 5 deg
//! that is the same for every sample of a tumble phase, not noise): a Sun direction is one
//! photodiode equation per lit photodiode, and a sample with one lit photodiode counts too.
//!
//! For an honest attitude sigma (issue 12 item 5) the errors the samples cannot average out are
//! fitted under Gaussian priors, an offset per photodiode (`offset_sigmas`) and a bias of the
//! photodiodes' Sun in orbital axes (`bias_sigma`), and each photodiode's sigmas are scaled by the
//! root of its residuals' correlation time after a first refinement.
//!
//! The magnetometer-only fit is kept in the result (`attitude_sun_term`) as the independent check:
//! the refined attitude has seen the photodiodes, so their validation against it is no longer
//! independent of them, while the UV sensor and the IR horizon sensor still are.

use serde::Serialize;

use super::context::PassContext;
use super::rejection::REJECTION_ROUNDS;
use super::{PipelineError, Result};
use crate::attitude::{
    AttitudeFit, AttitudeInput, FitSettings, FitStatus, MagCalibration, PhotodiodeSunEquation,
    SunInputs, refine_fit_same_shape,
};
use crate::calibrate::optical::OpticalCalibration;
use crate::validate::{screen, sensor_checks};

mod equations;
pub use equations::{ArcEquations, arc_equations};
use equations::{correlation_times, photodiode_residuals};

/// Fewest samples with a lit photodiode worth a refinement (below, a handful of samples could not
/// change the fit but could pull it with an outlier).
pub const MIN_SUN_OBSERVATIONS: usize = 10;

/// What became of the Sun term, in `result.json` as `attitude_sun_term.outcome` (snake case), beside
/// the words of `reason`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SunTermOutcome {
    /// The refined fit is the pass's attitude (in at least one arc of a pass fitted as arcs).
    Used,
    /// Fewer than [`MIN_SUN_OBSERVATIONS`] samples with a lit photodiode.
    TooFewObservations,
    /// The magnetometer-only fit did not converge: no refinement from it.
    MagnetometerOnlyNotConverged,
    /// The refined fit converged but not within the error model (the attitude check fails on it):
    /// the photodiodes pull the fit beyond their errors.
    BeyondTheNoise,
    /// The refined fit did not converge.
    NotConverged,
    /// A pass fitted as arcs whose arcs came out differently, none used (`reason` names each).
    Mixed,
}

/// What the Sun term did, in `result.json` under `attitude_sun_term`.
#[derive(Debug, Clone, Serialize)]
pub struct SunTermReport {
    /// Samples with at least one lit photodiode's Sun equation offered to the fit.
    pub observations: usize,
    /// Lit photodiodes' Sun equations offered to the fit (one scalar each).
    pub photodiode_equations: usize,
    /// Unlit photodiodes' one-sided bounds offered to the fit.
    pub photodiode_bounds: usize,
    /// True when the refined fit (with the Sun term) is the pass's attitude (in at least one of its
    /// arcs, for a pass fitted as separate arcs: `reason` names each arc's outcome).
    pub used: bool,
    /// Whether it is used, and why not.
    pub outcome: SunTermOutcome,
    /// Why it is used or not, in words.
    pub reason: String,
    /// The magnetometer-only fit: status.
    pub magnetometer_only_status: FitStatus,
    /// Its reduced chi-square.
    pub magnetometer_only_chi2_reduced: f64,
    /// Its field-direction residual rms, deg.
    pub magnetometer_only_residual_rms_deg: f64,
    /// RMS over the pass of the angle between the magnetometer-only and the refined attitude, deg.
    pub change_rms_deg: Option<f64>,
    /// Photodiode equations and bounds the k-sigma rejection left out of the refined fit.
    pub rejected: usize,
    /// Per photodiode, the integrated autocorrelation time (in equations) of its Sun residuals
    /// about the first refined fit; its equations' sigmas were multiplied by the root of it.
    pub photodiode_correlation: Vec<f64>,
}

/// What a refinement starts from: one arc of the magnetometer-only fit.
pub struct ArcStart<'a> {
    /// The arc's magnetometer-only fit.
    pub fit: &'a AttitudeFit,
    /// The magnetometer calibration that fit started from.
    pub calibration: &'a MagCalibration,
    /// The fit settings.
    pub settings: &'a FitSettings,
    /// The arc's refined fit of an earlier round, with the photodiodes calibrated before it: the
    /// refinement then starts at its minimum, nearer than the magnetometer-only one.
    pub earlier_round: Option<&'a AttitudeFit>,
}

/// The refined fit of an arc when the Sun term helps, with the report; `None` for the fit when it
/// is not used. The photodiode equations of the arc's samples (`sun`, [`arc_equations`]) are used
/// in `input`, the arc's input, in place of its Sun observations, which it holds again after.
pub fn refine(
    ctx: &PassContext,
    input: &mut AttitudeInput,
    arc: &ArcStart<'_>,
    optical: &OpticalCalibration,
    sun: ArcEquations,
) -> Result<(Option<AttitudeFit>, SunTermReport)> {
    let fit = arc.fit;
    let equations = sun.equations;
    let lit = |e: &PhotodiodeSunEquation| e.is_lit();
    let observations = equations.iter().filter(|e| e.iter().any(lit)).count();
    let lit_count: usize = equations
        .iter()
        .map(|e| e.iter().filter(|e| lit(e)).count())
        .sum();
    let all_count: usize = equations.iter().map(Vec::len).sum();
    let mut report = SunTermReport {
        observations,
        photodiode_equations: lit_count,
        photodiode_bounds: all_count - lit_count,
        used: false,
        outcome: SunTermOutcome::TooFewObservations,
        reason: String::new(),
        magnetometer_only_status: fit.status,
        magnetometer_only_chi2_reduced: fit.statistics.chi2_reduced,
        magnetometer_only_residual_rms_deg: fit.statistics.residual_rms_deg,
        change_rms_deg: None,
        rejected: 0,
        photodiode_correlation: vec![],
    };
    if observations < MIN_SUN_OBSERVATIONS {
        report.reason = format!(
            "{observations} samples with a lit photodiode, fewer than {MIN_SUN_OBSERVATIONS}"
        );
        return Ok((None, report));
    }
    if fit.status != FitStatus::Converged {
        report.outcome = SunTermOutcome::MagnetometerOnlyNotConverged;
        report.reason = format!(
            "the magnetometer-only fit is {}: no refinement from it",
            fit.status.words()
        );
        return Ok((None, report));
    }
    // The arc's own input with the photodiode equations in place of its Sun observations (no copy
    // of a long pass's input), its own given back after the refinements.
    let own = input.replace_sun(SunInputs {
        sun_body: vec![],
        sun_photodiodes: equations,
        sun_photodiode_normals_body: sun.normals_body,
        sun_offset_sigmas: sun.offset_sigmas,
        sun_bias_sigma: sun.bias_sigma,
    });
    let refined = refine_with_equations(ctx, input, arc, optical, &mut report);
    input.replace_sun(own);
    finish(ctx, arc.fit, refined?, report)
}

/// The refinements of [`refine`] on `with_sun`, the arc's input with its photodiode equations.
fn refine_with_equations(
    ctx: &PassContext,
    with_sun: &mut AttitudeInput,
    arc: &ArcStart<'_>,
    optical: &OpticalCalibration,
    report: &mut SunTermReport,
) -> Result<AttitudeFit> {
    let (fit, start_calibration, settings) = (arc.fit, arc.calibration, arc.settings);
    // The magnetometer-only minimum's joint calibration is the one every refinement's is
    // relative to (the centre of the refinement's prior); each refinement starts at the minimum
    // of the one before.
    let calibration = super::rejection::joint_calibration(fit, start_calibration);
    let solve = |with_sun: &AttitudeInput, settings: &FitSettings, previous: &AttitudeFit| {
        refine_fit_same_shape(with_sun, &ctx.spacecraft, &calibration, settings, previous).map_err(
            |source| PipelineError::Attitude {
                step: "attitude reconstruction with the Sun term",
                telemetry: ctx.telemetry_path.clone(),
                source,
            },
        )
    };
    let refine =
        |with_sun: &AttitudeInput, previous: &AttitudeFit| solve(with_sun, settings, previous);
    // The first solve only scales the photodiode sigmas of the next (by its residuals'
    // correlation) and starts it: provisional, without its covariance.
    let provisional = FitSettings {
        covariance: false,
        ..settings.clone()
    };
    let refined = solve(with_sun, &provisional, arc.earlier_round.unwrap_or(fit))?;
    scaled_and_screened(with_sun, refined, optical, report, &refine)
}

/// The refinements after the first: the photodiode sigmas scaled by their correlation, then the
/// k-sigma rejection of single equations, each refined from the minimum before it.
fn scaled_and_screened(
    with_sun: &mut AttitudeInput,
    mut refined: AttitudeFit,
    optical: &OpticalCalibration,
    report: &mut SunTermReport,
    refine: &dyn Fn(&AttitudeInput, &AttitudeFit) -> Result<AttitudeFit>,
) -> Result<AttitudeFit> {
    // Residuals correlated over many samples (an albedo error that changes with the footprint, not
    // from sample to sample) carry fewer independent errors than equations: each photodiode's
    // sigmas are scaled by the root of its residuals' correlation time, then refined again.
    report.photodiode_correlation =
        correlation_times(with_sun, &refined, optical.photodiodes.len());
    for equations in &mut with_sun.sun_photodiodes {
        for e in equations.iter_mut().filter(|e| e.is_lit()) {
            if let Some(tau) = report.photodiode_correlation.get(e.photodiode) {
                e.sigma *= tau.sqrt();
            }
        }
    }
    refined = refine(with_sun, &refined.into_refinement_start())?;
    // The k-sigma rejection of photodiode equations (a shifted stamp, a burst of photodiode
    // noise, a stuck photodiode), each round refined from the minimum before it.
    for _ in 0..REJECTION_ROUNDS {
        let (norms, at) = photodiode_residuals(with_sun, &refined);
        let flagged = screen::fit_outliers(&norms, 1);
        if flagged.is_empty() {
            break;
        }
        // Removed from the last of a sample's equations first, so that the indices hold.
        for &i in flagged.iter().rev() {
            let (k, j) = at[i];
            with_sun.sun_photodiodes[k].remove(j);
        }
        report.rejected += flagged.len();
        refined = refine(with_sun, &refined.into_refinement_start())?;
    }
    Ok(refined)
}

/// The report's change and reason, and the refined fit when it converged and is consistent with
/// the error model: the attitude check ([`sensor_checks::attitude_check`]) passes on it. A refined
/// fit whose chi2 the photodiodes pull beyond that (a photodiode declared or calibrated wrong, seen
/// with pd1's normal 15 deg off) is not the pass's attitude: the magnetometer-only fit is kept and
/// the photodiode checks judge the photodiodes against it.
fn finish(
    ctx: &PassContext,
    fit: &AttitudeFit,
    refined: AttitudeFit,
    mut report: SunTermReport,
) -> Result<(Option<AttitudeFit>, SunTermReport)> {
    let n = fit.history.len().min(refined.history.len()).max(1);
    let sum_sq: f64 = fit
        .history
        .iter()
        .zip(&refined.history)
        .map(|(a, b)| {
            a.q_orb_to_body
                .angle_to(&b.q_orb_to_body)
                .to_degrees()
                .powi(2)
        })
        .sum();
    report.change_rms_deg = Some((sum_sq / n as f64).sqrt());
    let file = &ctx.spacecraft.validation;
    let p = sensor_checks::false_alarm_probability(file);
    let check = sensor_checks::attitude_check(
        &crate::validate::magnetometer_residuals::fit_summary(&refined),
        file,
        p,
    );
    if refined.status == FitStatus::Converged && !check.failed() {
        report.used = true;
        report.outcome = SunTermOutcome::Used;
        report.reason = format!(
            "{} photodiode Sun equations added: reduced chi2 {:.2}, Sun residual rms {:.2} deg ({:.2} sigma)",
            refined.statistics.sun_photodiode_equations,
            refined.statistics.chi2_reduced,
            refined.statistics.sun_residual_rms_deg.unwrap_or(f64::NAN),
            refined
                .statistics
                .sun_photodiode_residual_rms_sigma
                .unwrap_or(f64::NAN)
        );
        Ok((Some(refined), report))
    } else if refined.status == FitStatus::Converged {
        report.outcome = SunTermOutcome::BeyondTheNoise;
        report.reason = format!(
            "the fit with the Sun term does not fit within the noise (reduced chi2 {:.3}, over {}): the magnetometer-only fit is kept",
            refined.statistics.chi2_reduced,
            check
                .threshold
                .map_or_else(|| "its limit".into(), |t| format!("{t:.3}"))
        );
        Ok((None, report))
    } else {
        report.outcome = SunTermOutcome::NotConverged;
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
        photodiode_equations: reports.iter().map(|r| r.0.photodiode_equations).sum(),
        photodiode_bounds: reports.iter().map(|r| r.0.photodiode_bounds).sum(),
        used: reports.iter().any(|r| r.0.used),
        outcome: combined_outcome(reports.iter().map(|r| r.0.outcome)),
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
        // The largest of the arcs', photodiode by photodiode.
        photodiode_correlation: reports.iter().fold(vec![], |acc: Vec<f64>, r| {
            let c = &r.0.photodiode_correlation;
            (0..acc.len().max(c.len()))
                .map(|i| {
                    let (a, b) = (acc.get(i).copied(), c.get(i).copied());
                    a.unwrap_or(0.0).max(b.unwrap_or(0.0))
                })
                .collect()
        }),
    }
}

/// The outcome of arcs' Sun terms together: used when used in any arc, the arcs' outcome when they
/// share one, else [`SunTermOutcome::Mixed`].
fn combined_outcome(outcomes: impl Iterator<Item = SunTermOutcome>) -> SunTermOutcome {
    let all: Vec<SunTermOutcome> = outcomes.collect();
    if all.contains(&SunTermOutcome::Used) {
        SunTermOutcome::Used
    } else if all.windows(2).all(|w| w[0] == w[1]) {
        all.first()
            .copied()
            .unwrap_or(SunTermOutcome::TooFewObservations)
    } else {
        SunTermOutcome::Mixed
    }
}

#[cfg(test)]
mod tests {
    use super::{SunTermOutcome as O, combined_outcome};

    #[test]
    fn arcs_outcomes_combine() {
        let c = |v: &[O]| combined_outcome(v.iter().copied());
        assert_eq!(c(&[O::NotConverged, O::Used]), O::Used);
        assert_eq!(
            c(&[O::TooFewObservations, O::TooFewObservations]),
            O::TooFewObservations
        );
        assert_eq!(c(&[O::TooFewObservations, O::BeyondTheNoise]), O::Mixed);
        assert_eq!(
            serde_json::to_string(&O::MagnetometerOnlyNotConverged).unwrap(),
            "\"magnetometer_only_not_converged\""
        );
    }
}
