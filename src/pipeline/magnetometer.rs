//! The magnetometer step of a pass: the attitude-independent calibration against the IGRF magnitude
//! at every complete sample, with a prior from the spacecraft's history when there is one. Several
//! passes (sparse housekeeping frames of many ground passes) pool into one calibration: their
//! samples are calibrated together, each pass screened on its own.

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
    calibrate_pooled(std::slice::from_mut(ctx), prior)
}

/// As [`calibrate_pass`] over the samples of several passes together (each pass screened on its
/// own); `outliers` index the passes' data rows one after the other, in the order of `passes`.
pub fn calibrate_pooled(
    passes: &mut [PassContext],
    prior: Option<&MagnetometerPrior>,
) -> Result<MagnetometerCalibration> {
    let mut cal = calibrate_once(passes, prior)?;
    for _ in 1..MAGNITUDE_SCREENING_ROUNDS {
        let mut excluded = 0;
        for ctx in passes.iter_mut() {
            let residuals = magnitude_residuals_nt(ctx, &cal);
            let flagged =
                screen::magnitude_outliers(&residuals, ctx.spacecraft.magnetometer.noise_sigma_nt);
            excluded += ctx.exclude_mag_samples(&flagged, ExclusionReason::MagnitudeOutlier);
        }
        if excluded == 0 {
            break;
        }
        cal = calibrate_once(passes, prior)?;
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

/// Every complete reading of the passes: its row index among all the passes' data rows, the
/// reading (nT) and the IGRF magnitude (nT).
fn pooled_samples(passes: &[PassContext]) -> (Vec<usize>, Vec<Vector3<f64>>, Vec<f64>) {
    let (mut rows, mut b_meas_nt, mut b_ref_norm_nt) = (vec![], vec![], vec![]);
    let mut first_row = 0;
    for ctx in passes {
        for k in 0..ctx.telemetry.times.len() {
            if let Some(b) = ctx.telemetry.mag_reading_nt(k) {
                rows.push(first_row + k);
                b_meas_nt.push(b);
                b_ref_norm_nt.push(ctx.env[k].b_teme_nt.norm());
            }
        }
        first_row += ctx.telemetry.times.len();
    }
    (rows, b_meas_nt, b_ref_norm_nt)
}

fn calibrate_once(
    passes: &[PassContext],
    prior: Option<&MagnetometerPrior>,
) -> Result<MagnetometerCalibration> {
    let (rows, b_meas_nt, b_ref_norm_nt) = pooled_samples(passes);
    let ctx = &passes[0];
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
    calibrate_pooled_with_prior(std::slice::from_mut(ctx), candidate)
}

/// As [`calibrate_with_prior`] over several passes pooled ([`calibrate_pooled`]).
pub fn calibrate_pooled_with_prior(
    passes: &mut [PassContext],
    candidate: Option<(PathBuf, MagnetometerPrior)>,
) -> Result<(MagnetometerCalibration, PriorChoice)> {
    let Some((path, prior)) = candidate else {
        return Ok((calibrate_pooled(passes, None)?, PriorChoice::default()));
    };
    let alone = calibrate_pooled(passes, None)?;
    let ctx = &passes[0];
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
            let cal = calibrate_pooled(passes, Some(&prior))?;
            let choice = PriorChoice {
                path: Some(path),
                prior: Some(prior),
                rejected: None,
            };
            Ok((cal, choice))
        }
    }
}

/// The calibration document of several passes pooled (in time order): the first pass's start, files
/// and spacecraft, the last one's end, and every pass in `pass.pooled`.
pub fn pooled_calibration_document(
    passes: &[PassContext],
    magcal: &MagnetometerCalibration,
    prior: Option<&Path>,
) -> CalibrationDocument {
    let mut doc = super::calibration_document(&passes[0], magcal, prior);
    if passes.len() > 1 {
        let last = &passes[passes.len() - 1].telemetry.times;
        doc.pass.end = last[last.len() - 1];
        doc.pass.pooled = passes
            .iter()
            .map(|ctx| {
                let times = &ctx.telemetry.times;
                crate::calibrate::history::PooledPass {
                    telemetry: ctx.telemetry_path.display().to_string(),
                    tle: ctx.tle_path.display().to_string(),
                    start: times[0],
                    end: times[times.len() - 1],
                    rows: times.len(),
                }
            })
            .collect();
    }
    doc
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
