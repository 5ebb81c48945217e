//! One pass of a campaign as its table holds it: where it came from, how it ended, and the estimates
//! the trends are fitted to, each with its 1-sigma (`passes[]` of `campaign.json`).

use serde::{Deserialize, Serialize};

use crate::calibrate::magnetometer::model::S_UPPER;
use crate::pipeline::PassOutcome;
use crate::time::Epoch;
use crate::validate::Verdict;

/// How a pass of the campaign ended (`passes[].status`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PassStatus {
    /// Calibrated, every check passed.
    Validated,
    /// Calibrated, some check failed (`failed_sensors`).
    Failed,
    /// Not calibrated: its error is in `error`.
    Error,
}

impl PassStatus {
    /// How a pass ended, in words: `validated`, `validation failed for` its `failed` sensors, or
    /// `not calibrated` with its `error`.
    pub fn words(self, failed: &[String], error: Option<&str>) -> String {
        match (self, error) {
            (PassStatus::Validated, _) => "validated".to_owned(),
            (PassStatus::Failed, _) => format!("validation failed for {}", failed.join(", ")),
            (PassStatus::Error, Some(e)) => format!("not calibrated: {e}"),
            (PassStatus::Error, None) => "not calibrated".to_owned(),
        }
    }
}

/// An estimate with its 1-sigma.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Estimate {
    /// The value.
    pub value: f64,
    /// Its 1-sigma (same unit).
    pub sigma: f64,
}

impl Estimate {
    /// Both present and finite, the sigma positive.
    pub fn of(value: Option<f64>, sigma: Option<f64>) -> Option<Self> {
        let (value, sigma) = (value?, sigma?);
        (value.is_finite() && sigma.is_finite() && sigma > 0.0).then_some(Self { value, sigma })
    }
}

/// A photodiode's calibration in one pass.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PhotodiodeRow {
    /// Its name (telemetry column).
    pub name: String,
    /// I0, counts.
    pub i0: Option<Estimate>,
    /// Dark level, counts.
    pub dark: Option<Estimate>,
}

/// The estimates of one pass that the trends follow.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct PassEstimates {
    /// Magnetometer bias x, y, z, nT (the magnitude-only calibration); `None` where not finite.
    pub bias_nt: Vec<Option<Estimate>>,
    /// Its symmetric matrix `S`, upper triangle `xx, xy, xz, yy, yz, zz`.
    pub matrix: Vec<Option<Estimate>>,
    /// Each photodiode, in telemetry order.
    pub photodiodes: Vec<PhotodiodeRow>,
    /// The UV sensor's I0, counts.
    pub uv_i0: Option<Estimate>,
    /// Mean body rate over the pass, deg/s, when the attitude fit converged.
    pub rate_deg_s: Option<Estimate>,
}

/// One pass of the campaign (`passes[]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PassRow {
    /// The pass's name (its folder under `passes/`).
    pub name: String,
    /// Its telemetry file as found.
    pub telemetry: String,
    /// Its TLE file, when the pass names one.
    pub tle: Option<String>,
    /// First sample (ISO 8601 UTC), when the telemetry could be read.
    #[serde(with = "crate::io::iso_time::option")]
    pub start: Option<Epoch>,
    /// How it ended.
    pub status: PassStatus,
    /// Sensors with a failed check.
    pub failed_sensors: Vec<String>,
    /// The error of a pass that could not be calibrated.
    pub error: Option<String>,
    /// The pass's report, relative to the campaign folder.
    pub report: Option<String>,
    /// The estimates (empty for an error).
    pub estimates: PassEstimates,
    /// True when this run kept the pass's earlier result (inputs and settings unchanged).
    pub reused: bool,
}

/// The estimates of a calibrated pass.
pub fn estimates_of(outcome: &PassOutcome) -> PassEstimates {
    let m = &outcome.magnetometer;
    let bias_nt = (0..3)
        .map(|i| Estimate::of(Some(m.bias_nt[i]), Some(m.bias_sigma_nt[i])))
        .collect();
    let matrix = S_UPPER
        .iter()
        .map(|&(r, c)| Estimate::of(Some(m.matrix[(r, c)]), Some(m.matrix_sigma[(r, c)])))
        .collect();
    let photodiodes = outcome
        .optical
        .photodiodes
        .iter()
        .map(|p| PhotodiodeRow {
            name: p.name.clone(),
            i0: Estimate::of(p.i0, p.i0_sigma),
            dark: Estimate::of(p.dark, p.dark_sigma),
        })
        .collect();
    let uv_i0 = outcome
        .optical
        .uv
        .as_ref()
        .and_then(|u| Estimate::of(u.i0, u.i0_sigma));
    let a = &outcome.attitude;
    let rate_deg_s = (a.status == crate::attitude::FitStatus::Converged)
        .then(|| {
            Estimate::of(
                Some(a.motion.rate_norm_mean_deg_s),
                a.motion.rate_norm_sigma_deg_s,
            )
        })
        .flatten();
    PassEstimates {
        bias_nt,
        matrix,
        photodiodes,
        uv_i0,
        rate_deg_s,
    }
}

/// The status of a calibrated pass and its failed sensors.
pub fn status_of(outcome: &PassOutcome) -> (PassStatus, Vec<String>) {
    let v = &outcome.validation;
    if v.overall == Verdict::Fail {
        (PassStatus::Failed, v.failed.clone())
    } else {
        (PassStatus::Validated, vec![])
    }
}
