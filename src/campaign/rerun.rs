//! Flagged passes calibrated again with the campaign's trend as their magnetometer prior
//! (`calval campaign --rerun-flagged`, `reruns[]` of `campaign.json`).
//!
//! The prior of a flagged pass is what the *other* passes say of it: each of the nine magnetometer
//! observables (bias, upper triangle of `S`) from its leave-one-out trend at the pass's day, with
//! the trend's variance there ([`super::trend::Line::at`]) plus the passes' scatter about the line
//! beyond their sigmas (`(chi2_reduced - 1) sigma^2` when the others' reduced chi2 exceeds 1, the
//! pass's own sigma: the spread the flags allow). The trends are fitted one parameter at
//! a time, so the prior's covariance is diagonal: the correlations of one pass (a settled pass's
//! bias z with its `S_zz`) are left to the pass itself. The prior is written as a calibration
//! document, `DIR/priors/<pass>.json` (the pass's own document with its magnetometer calibration
//! replaced, method `campaign_trend`), which `calval calibrate --prior` takes as it is.
//!
//! The pass is then calibrated with it into `DIR/passes/<pass>/trend-prior/` (its history document
//! in `DIR/history/<pass>/trend-prior/`), with `calibrate`'s own rule: a prior the pass alone
//! contradicts (Mahalanobis distance beyond the chi2 quantile of 9 degrees of freedom at the
//! spacecraft's false-alarm probability) is not used, and the re-run says why. So a re-run tells a
//! pass that only scattered (the prior is taken) from one whose magnetometer changed (refused). The
//! trends stay those of the passes alone: a trend fitted to passes that took it as their prior
//! would confirm itself.
//!
//! Only the magnetometer has a prior in `calibrate`'s pipeline: a pass flagged for a photodiode is
//! re-run with the magnetometer prior alone, and its photodiodes are calibrated as before.

use std::path::{Path, PathBuf};

use serde::Serialize;

use super::row::{self, PassEstimates, PassStatus};
use super::run::{CampaignSettings, points_of, remove_earlier};
use super::trend::Line;
use super::{CampaignDocument, PassRow, PassSpec};
use crate::calibrate::history::{CalibrationDocument, read_folder};
use crate::calibrate::magnetometer::model::{Matrix9, N_PARAMS, OBSERVABLE_NAMES, S_UPPER};
use crate::pipeline::{self, Quiet};

/// The campaign folder's sub-folder of the trend priors.
pub const PRIORS: &str = "priors";
/// A pass folder's sub-folder of its re-run.
pub const RERUN: &str = "trend-prior";
/// The `method` of a trend prior's magnetometer calibration.
pub const METHOD: &str = "campaign_trend";

/// A flagged pass calibrated again with its trend prior (`reruns[]`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Rerun {
    /// The pass's name.
    pub pass: String,
    /// The trend prior's document, relative to the campaign folder (`null` when none was made).
    pub prior: Option<String>,
    /// Whether the calibration took the prior.
    pub prior_used: bool,
    /// Why the prior was not taken: the pass contradicts its trend.
    pub prior_rejected: Option<String>,
    /// How the re-run ended.
    pub status: PassStatus,
    /// Sensors whose checks failed.
    pub failed_sensors: Vec<String>,
    /// Why there is no re-run (no prior, or the pipeline's error).
    pub error: Option<String>,
    /// The re-run's report, relative to the campaign folder.
    pub report: Option<String>,
    /// Its estimates, as `passes[].estimates`.
    pub estimates: PassEstimates,
}

impl Rerun {
    /// How the re-run went, in words: the prior taken or why not, and the checks.
    pub fn words(&self) -> String {
        if let Some(e) = &self.error {
            return format!("not run: {e}");
        }
        let prior = match (&self.prior_rejected, self.prior_used) {
            (Some(why), _) => format!("trend prior not used ({why})"),
            (None, true) => "trend prior used".to_owned(),
            (None, false) => "no prior".to_owned(),
        };
        let status = self.status.words(&self.failed_sensors, None);
        format!("{prior}; {status}")
    }
}

/// Re-runs each flagged pass of `doc` (the passes found as `specs`), in the order of the table.
pub fn rerun_flagged(
    settings: &CampaignSettings,
    doc: &CampaignDocument,
    specs: &[PassSpec],
) -> Vec<Rerun> {
    doc.summary
        .flagged
        .iter()
        .filter_map(|name| doc.passes.iter().position(|r| &r.name == name))
        .map(|k| rerun_one(settings, doc, specs, k))
        .collect()
}

fn rerun_one(
    settings: &CampaignSettings,
    doc: &CampaignDocument,
    specs: &[PassSpec],
    k: usize,
) -> Rerun {
    let row = &doc.passes[k];
    let mut rerun = Rerun {
        pass: row.name.clone(),
        prior: None,
        prior_used: false,
        prior_rejected: None,
        status: PassStatus::Error,
        failed_sensors: vec![],
        error: None,
        report: None,
        estimates: PassEstimates::default(),
    };
    let relative = format!("{PRIORS}/{}.json", row.name);
    let prior_path = settings.out_dir.join(&relative);
    if let Err(e) = write_trend_prior(settings, doc, k, &prior_path) {
        rerun.error = Some(e);
        return rerun;
    }
    rerun.prior = Some(relative);
    let out_dir = settings.out_dir.join("passes").join(&row.name).join(RERUN);
    let history = settings.out_dir.join("history").join(&row.name).join(RERUN);
    if let Err(e) = remove_earlier(&[&out_dir, &history]) {
        rerun.error = Some(e);
        return rerun;
    }
    // the pass's own paths (the row holds them as text)
    let (telemetry, tle) = specs.iter().find(|s| s.name == row.name).map_or_else(
        || {
            (
                PathBuf::from(&row.telemetry),
                row.tle.as_ref().map(PathBuf::from),
            )
        },
        |s| (s.telemetry.clone(), s.tle.clone()),
    );
    let inputs = settings.inputs(telemetry, tle, Some(prior_path), out_dir, history);
    match pipeline::run(&inputs, &mut Quiet) {
        Ok(outcome) => {
            (rerun.status, rerun.failed_sensors) = row::status_of(&outcome);
            rerun.estimates = row::estimates_of(&outcome);
            rerun.prior_used = outcome.prior.is_some();
            rerun.prior_rejected = outcome.prior_rejected.map(|(_, why)| why);
            rerun.report = Some(format!("passes/{}/{RERUN}/report.html", row.name));
        }
        Err(e) => rerun.error = Some(e.to_string()),
    }
    rerun
}

/// Writes the trend prior of pass `k` of `doc` to `path` (module doc).
fn write_trend_prior(
    settings: &CampaignSettings,
    doc: &CampaignDocument,
    k: usize,
    path: &Path,
) -> std::result::Result<(), String> {
    let row = &doc.passes[k];
    let history = settings.out_dir.join("history").join(&row.name);
    let (_, mut prior) = read_folder(&history)
        .0
        .pop()
        .ok_or_else(|| format!("{}: no calibration document of the pass", history.display()))?;
    let (mean, variance) = trend_at(doc, k)?;
    set_magnetometer(&mut prior, &mean, &variance);
    let parent = path.parent().unwrap_or(Path::new("."));
    std::fs::create_dir_all(parent)
        .map_err(|e| format!("{}: cannot create: {e}", parent.display()))?;
    crate::io::write_atomic(path, prior.to_json().as_bytes())
        .map_err(|e| format!("{}: cannot write: {e}", path.display()))
}

/// The nine magnetometer observables of pass `k` as the other passes' trends give them at its
/// day: means and variances, in [`OBSERVABLE_NAMES`] order.
fn trend_at(
    doc: &CampaignDocument,
    k: usize,
) -> std::result::Result<([f64; N_PARAMS], [f64; N_PARAMS]), String> {
    let row: &PassRow = &doc.passes[k];
    let day = match (row.start, doc.reference) {
        (Some(t), Some(r)) => t.seconds_since(&r) / 86_400.0,
        _ => return Err("the pass has no start time".to_owned()),
    };
    let (mut mean, mut variance) = ([0.0; N_PARAMS], [0.0; N_PARAMS]);
    for (i, name) in OBSERVABLE_NAMES.iter().enumerate() {
        let parameter = format!("magnetometer.{name}");
        let points = points_of(&parameter, &doc.passes, doc.reference);
        let others = || points.iter().filter(|p| p.pass != k);
        let line = Line::fit(others())
            .ok_or_else(|| format!("too few other passes with a {parameter} for a trend"))?;
        let (value, line_variance) = line.at(day);
        // the passes' own scatter about the line beyond their sigmas, as the flags count it
        let sigma = points.iter().find(|p| p.pass == k).map_or_else(
            || others().map(|p| p.sigma).sum::<f64>() / others().count() as f64,
            |p| p.sigma,
        );
        mean[i] = value;
        variance[i] = line_variance + (line.chi2_reduced - 1.0).max(0.0) * sigma * sigma;
        if !(variance[i] > 0.0 && variance[i].is_finite()) {
            return Err(format!(
                "the trend of {parameter} has no variance at the pass"
            ));
        }
    }
    Ok((mean, variance))
}

/// Puts the trend's `mean` and `variance` (diagonal) in place of the document's magnetometer
/// calibration.
fn set_magnetometer(
    doc: &mut CalibrationDocument,
    mean: &[f64; N_PARAMS],
    variance: &[f64; N_PARAMS],
) {
    let m = &mut doc.magnetometer;
    m.method = METHOD.to_owned();
    m.start = METHOD.to_owned();
    m.prior_used = false;
    m.iterations = 0;
    for axis in 0..3 {
        m.bias_nt[axis] = mean[axis];
        m.bias_sigma_nt[axis] = variance[axis].sqrt();
    }
    for (j, &(r, c)) in S_UPPER.iter().enumerate() {
        for (a, b) in [(r, c), (c, r)] {
            m.matrix[(a, b)] = mean[3 + j];
            m.matrix_sigma[(a, b)] = variance[3 + j].sqrt();
        }
    }
    m.covariance = Matrix9::from_diagonal(&nalgebra::SVector::from(*variance));
    doc.calibration = None;
    doc.attitude = None;
}
