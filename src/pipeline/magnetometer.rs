//! The magnetometer step of a pass: the attitude-independent calibration against the IGRF magnitude
//! at every complete sample, with a prior from the spacecraft's history when there is one.

use std::path::{Path, PathBuf};

use nalgebra::Vector3;

use super::context::PassContext;
use super::{PipelineError, Result};
use crate::calibrate::history::CalibrationDocument;
use crate::calibrate::magnetometer::{
    self, CalibrationStatus, MagCalSettings, MagnetometerCalibration, MagnetometerPrior,
};
use crate::time::Epoch;
use crate::validate::mask::ExclusionReason;
use crate::validate::{screen, sensor_checks};

/// Most calibrations of one pass: the first, then one after each round of magnitude outliers.
const MAGNITUDE_SCREENING_ROUNDS: usize = 3;

/// Calibrates the pass on the samples the screening kept, leaves out the samples whose calibrated
/// magnitude disagrees with IGRF ([`screen::magnitude_outliers`]) and calibrates again without them
/// until none is left; `outliers` in the result are telemetry data-row indices.
pub fn calibrate_pass(
    ctx: &mut PassContext,
    prior: Option<&MagnetometerPrior>,
) -> Result<MagnetometerCalibration> {
    let mut cal = calibrate_once(ctx, prior)?;
    for _ in 1..MAGNITUDE_SCREENING_ROUNDS {
        let residuals = magnitude_residuals_nt(ctx, &cal);
        let flagged =
            screen::magnitude_outliers(&residuals, ctx.spacecraft.magnetometer.noise_sigma_nt);
        if ctx.exclude_mag_samples(&flagged, ExclusionReason::MagnitudeOutlier) == 0 {
            break;
        }
        cal = calibrate_once(ctx, prior)?;
    }
    Ok(cal)
}

/// |M^-1 (B_meas - b)| - |B_IGRF| of every complete sample, nT (`None` where missing).
fn magnitude_residuals_nt(ctx: &PassContext, cal: &MagnetometerCalibration) -> Vec<Option<f64>> {
    let Some(correction) = cal.matrix().try_inverse() else {
        return vec![None; ctx.telemetry.times.len()];
    };
    let bias = cal.bias();
    (0..ctx.telemetry.times.len())
        .map(|k| {
            let m = ctx.telemetry.mag_reading_nt(k)?;
            Some((correction * (m - bias)).norm() - ctx.env[k].b_teme_nt.norm())
        })
        .collect()
}

fn calibrate_once(
    ctx: &PassContext,
    prior: Option<&MagnetometerPrior>,
) -> Result<MagnetometerCalibration> {
    let (rows, b_meas_nt): (Vec<usize>, Vec<Vector3<f64>>) = (0..ctx.telemetry.times.len())
        .filter_map(|k| Some((k, ctx.telemetry.mag_reading_nt(k)?)))
        .unzip();
    if rows.is_empty() {
        return Err(PipelineError::Input {
            path: ctx.telemetry_path.clone(),
            reason: format!(
                "magnetometer: insufficient data: no row has three valid magnetometer values ({} of {} samples left out by the screening: {})",
                (0..ctx.telemetry.times.len())
                    .filter(|&k| ctx.mask.mag_excluded(k))
                    .count(),
                ctx.telemetry.times.len(),
                ctx.mask
                    .counts()
                    .iter()
                    .filter(|c| ctx.spacecraft.columns.mag.contains(&c.column))
                    .take(3)
                    .map(|c| format!("{} {} {}", c.count, c.column, c.reason.as_str()))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        });
    }
    let b_ref_norm_nt: Vec<f64> = rows.iter().map(|&k| ctx.env[k].b_teme_nt.norm()).collect();
    let settings = MagCalSettings {
        noise_sigma_nt: Some(ctx.spacecraft.magnetometer.noise_sigma_nt),
        ..MagCalSettings::default()
    };
    let mut cal = magnetometer::calibrate(&b_meas_nt, &b_ref_norm_nt, &settings, prior).map_err(
        |source| PipelineError::Magnetometer {
            telemetry: ctx.telemetry_path.clone(),
            source,
        },
    )?;
    cal.outliers = cal.outliers.iter().map(|&k| rows[k]).collect();
    Ok(cal)
}

/// The prior a pass was calibrated with, and one it refused.
#[derive(Debug, Clone, Default)]
pub struct PriorChoice {
    /// The prior's file, when one is used.
    pub path: Option<PathBuf>,
    /// The prior used.
    pub prior: Option<MagnetometerPrior>,
    /// A prior the pass contradicts (its file and why), not used.
    pub rejected: Option<(PathBuf, String)>,
}

/// Calibrates the pass with the prior `candidate` (read from its file by [`read_prior`]) unless the pass
/// contradicts it: the pass is calibrated alone first, and a prior whose observables are further
/// from that calibration than the chi2 quantile of 9 degrees of freedom at the spacecraft file's
/// false-alarm probability (Mahalanobis distance under both covariances) is not used (issue 14: one
/// bad pass written into the history must not poison the next). Without a candidate, the pass alone.
pub fn calibrate_with_prior(
    ctx: &mut PassContext,
    candidate: Option<(PathBuf, MagnetometerPrior)>,
) -> Result<(MagnetometerCalibration, PriorChoice)> {
    let Some((path, prior)) = candidate else {
        return Ok((calibrate_pass(ctx, None)?, PriorChoice::default()));
    };
    let alone = calibrate_pass(ctx, None)?;
    let p = sensor_checks::false_alarm_probability(&ctx.spacecraft.validation);
    let dof = crate::calibrate::magnetometer::model::N_PARAMS;
    let limit = dof as f64 * sensor_checks::chi2_reduced_quantile(dof, 1.0 - p);
    match prior.distance_to(&alone) {
        Some(d) if d.mahalanobis2 > limit => {
            let reason = format!(
                "the pass contradicts it: Mahalanobis distance^2 {:.1} over {dof} parameters, limit {limit:.1} at false-alarm probability {}; {} differs by {:.4} ({:.1} sigma)",
                d.mahalanobis2,
                crate::validate::check::percent(p),
                d.largest,
                d.largest_difference,
                d.largest_sigmas
            );
            let choice = PriorChoice {
                rejected: Some((path, reason)),
                ..PriorChoice::default()
            };
            Ok((alone, choice))
        }
        _ => {
            let cal = calibrate_pass(ctx, Some(&prior))?;
            let choice = PriorChoice {
                path: Some(path),
                prior: Some(prior),
                rejected: None,
            };
            Ok((cal, choice))
        }
    }
}

/// Reads a calibration document as a prior; one whose calibration did not converge is refused
/// ([`CalibrationDocument::usable_as_prior`]).
pub fn read_prior(path: &Path) -> Result<MagnetometerPrior> {
    let doc = CalibrationDocument::read(path).map_err(PipelineError::PriorDocument)?;
    if doc.magnetometer.status == CalibrationStatus::NotConverged {
        return Err(PipelineError::PriorNotConverged {
            path: path.to_owned(),
        });
    }
    MagnetometerPrior::from_calibration(&doc.magnetometer).map_err(|source| PipelineError::Prior {
        path: path.to_owned(),
        source,
    })
}

/// The latest calibration in `folder` of a pass that started before `start` (history files are named
/// by their pass start, so name order is time order); `None` when there is none.
pub fn latest_before(folder: &Path, start: &Epoch) -> Option<PathBuf> {
    let mut candidates: Vec<(Epoch, PathBuf)> = std::fs::read_dir(folder)
        .ok()?
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .filter_map(|p| {
            let doc = CalibrationDocument::read(&p).ok()?;
            let t = doc.pass.start;
            (t < *start && doc.usable_as_prior()).then_some((t, p))
        })
        .collect();
    candidates.sort_by(|a, b| a.0.cmp(&b.0).then_with(|| a.1.cmp(&b.1)));
    candidates.pop().map(|(_, p)| p)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The bundled fast tumble's history document, its pass started `days_before` days earlier,
    /// with the calibration's `status`, written into `folder` as `name`.
    fn write_document(folder: &Path, name: &str, days_before: f64, status: CalibrationStatus) {
        let mut doc: CalibrationDocument = serde_json::from_str(include_str!(
            "../../fixtures/documents/fast-tumble-2017-08-19/history.json"
        ))
        .unwrap();
        doc.pass.start = doc.pass.start.add_seconds(-86_400.0 * days_before).unwrap();
        doc.magnetometer.status = status;
        std::fs::write(folder.join(name), doc.to_json()).unwrap();
    }

    #[test]
    fn a_calibration_that_did_not_converge_never_becomes_a_prior() {
        let dir = tempfile::tempdir().unwrap();
        let folder = dir.path();
        write_document(folder, "a.json", 2.0, CalibrationStatus::Converged);
        write_document(folder, "b.json", 1.0, CalibrationStatus::NotConverged);
        let start = Epoch::parse_iso8601("2017-08-19T17:11:00Z").unwrap();
        assert_eq!(latest_before(folder, &start), Some(folder.join("a.json")));
        assert!(read_prior(&folder.join("a.json")).is_ok());
        let refused = read_prior(&folder.join("b.json")).unwrap_err().to_string();
        assert!(
            refused.contains("b.json") && refused.contains("not_converged"),
            "{refused}"
        );
    }
}
