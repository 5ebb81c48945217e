//! The attitude fit's k-sigma rejection inside a pass: the magnetometer samples whose residual about
//! the fitted attitude lies beyond [`screen::FIT_K`] robust scales join the pass's exclusion mask,
//! and the fit is refined from its own minimum without them, until no sample is left to reject (at
//! most [`REJECTION_ROUNDS`] times). The fit's status and statistics are then those of the samples it
//! kept; `statistics.rejected` says how many it left out.

use nalgebra::Matrix3;

use super::context::PassContext;
use super::{PipelineError, Result};
use crate::attitude::{
    AttitudeFit, AttitudeInput, FitSettings, FitStatus, MagCalibration, refine_fit,
};
use crate::validate::mask::ExclusionReason;
use crate::validate::screen;

/// Most refinements after a rejection.
pub const REJECTION_ROUNDS: usize = 3;

/// The calibration a refinement starts from: the fit's joint one when it has one, else `start`.
pub fn joint_calibration(fit: &AttitudeFit, start: &MagCalibration) -> MagCalibration {
    match &fit.calibration {
        Some(c) => MagCalibration {
            matrix: c.matrix,
            bias_nt: c.bias_nt,
            ..start.clone()
        },
        None => start.clone(),
    }
}

/// |C (B_meas - b) - A(q) B_orb| / sigma of every sample with a reading, body axes, in noise sigmas.
fn residual_norms(
    ctx: &PassContext,
    input: &AttitudeInput,
    fit: &AttitudeFit,
    cal: &MagCalibration,
) -> Vec<Option<f64>> {
    let (c, b) = match &fit.calibration {
        Some(e) => (e.correction, e.bias_nt),
        None => (
            cal.correction().unwrap_or_else(Matrix3::identity),
            cal.bias_nt,
        ),
    };
    let mag_to_body = ctx.spacecraft.magnetometer.dcm_body_to_mag.transpose();
    let sigma = ctx.spacecraft.magnetometer.noise_sigma_nt;
    fit.history
        .iter()
        .enumerate()
        .map(|(k, s)| {
            let m = input.reading(k)?;
            let predicted = s.q_orb_to_body * input.b_orb_nt[k];
            Some((mag_to_body * (c * (m - b)) - predicted).norm() / sigma)
        })
        .collect()
}

/// Rejects and refines until no residual is beyond the limit; returns the last fit. `input` is the
/// pass's samples `first..` (an arc of it).
pub fn reject_and_refine(
    ctx: &mut PassContext,
    first: usize,
    input: &mut AttitudeInput,
    start: &MagCalibration,
    settings: &FitSettings,
    mut fit: AttitudeFit,
) -> Result<AttitudeFit> {
    let mut rejected = 0;
    for _ in 0..REJECTION_ROUNDS {
        // An ambiguous or unobservable fit has no residuals to trust: rejecting what disagrees
        // with one of its branches would remove the evidence for the other.
        let judged = matches!(fit.status, FitStatus::Converged | FitStatus::NotConverged);
        if fit.history.len() != input.times.len() || !judged {
            break;
        }
        let flagged: Vec<usize> = screen::fit_outliers(&residual_norms(ctx, input, &fit, start), 3)
            .into_iter()
            .map(|k| k + first)
            .collect();
        let new = ctx.exclude_mag_samples(&flagged, ExclusionReason::FitResidual);
        if new == 0 {
            break;
        }
        rejected += new;
        input.mag_nt = ctx.telemetry.mag_nt[first..first + input.times.len()].to_vec();
        let calibration = joint_calibration(&fit, start);
        fit =
            refine_fit(input, &ctx.spacecraft, &calibration, settings, &fit).map_err(|source| {
                PipelineError::Attitude {
                    step: "attitude reconstruction after the k-sigma rejection",
                    telemetry: ctx.telemetry_path.clone(),
                    source,
                }
            })?;
    }
    fit.statistics.rejected = rejected;
    Ok(fit)
}
