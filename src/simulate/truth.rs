//! The truth of a simulated pass, as written to `truth.json`.
//!
//! # JSON keys (a contract; more may be added)
//! - `scenario`, `seed`, `start`, `duration_s`, `sample_rate_hz`, `calval_version`;
//! - `tle`: `file`, `line` (of line 1 of the set used), `epoch`;
//! - `magnetometer`: `matrix` (rows of M in B_meas = M B_true + b, magnetometer axes), `bias_nt`,
//!   `noise_sigma_nt`;
//! - `albedo`: the Earth's albedo used (the global mean of a map), `albedo_map`: `uniform` or
//!   `latitude-bands` (see [`crate::sensors::albedo_bands`]);
//! - `samples`: columns of equal length, one entry per telemetry row: `time`, `q_orb_to_body` (the
//!   paper's (q1, q2, q3, q0), scalar last), `w_rel_body_deg_s` (body rate relative to the orbital frame,
//!   body axes), `b_body_nt` (true field, body axes), `b_orb_nt` (field, orbital axes), `sun_body_unit`,
//!   `illum`, `photodiode_albedo_counts` (albedo share of each photodiode's output), `ir_alpha_minus_rho_deg`
//!   (IR boresight angle from the limb, negative on the Earth disk);
//! - `ir_crossings`: true limb crossings of the IR boresight, each `time` and `kind`
//!   (`entering` the Earth disk or `leaving` it);
//! - `missing`: the empty cells, each `row` (0-based data row) and `column`;
//! - `outliers`: the data rows whose magnetometer reading is an outlier;
//! - `faults`: the fault events ([`super::faults::FaultLog`]): `mag_spikes` and `saturated` (each
//!   `time`, `column`, `value`), `stuck` and `noise_bursts` (each `columns`, `start`, `end`),
//!   `missing_rows` (times), `gaps` (each `after`, `rows`, `length_s`), `stamp_offsets` (each
//!   `true_time`, `stamp`, `offset_s`), `duplicate_rows` (stamps of the rows written twice). Times
//!   are the stamps the telemetry carries. With rows left out, `samples` still has one entry per
//!   simulated time (match telemetry rows by `time`), and `missing` and `outliers` count rows of that
//!   simulated grid.

use serde::Serialize;

use super::measure::Measured;
use super::motion::{PassEnvironment, dynamics_sample};
use super::scenario::Scenario;
use super::{Result, SimulateError};
use crate::dynamics::AttitudeState;
use crate::frames::paper_components;
use crate::orbit::TleSet;
use crate::sensors::ir::{CrossingKind, horizon_crossings};
use crate::spacecraft::Spacecraft;

/// The truth file.
#[derive(Debug, Clone, Serialize)]
pub struct Truth {
    /// Scenario name.
    pub scenario: String,
    /// Random seed.
    pub seed: u64,
    /// Pass start, ISO 8601 UTC.
    pub start: String,
    /// Pass length, s.
    pub duration_s: f64,
    /// Telemetry rate, Hz.
    pub sample_rate_hz: f64,
    /// Version of calval that wrote it.
    pub calval_version: String,
    /// The element set used.
    pub tle: TruthTle,
    /// Magnetometer errors.
    pub magnetometer: TruthMagnetometer,
    /// Earth albedo (the global mean of a map).
    pub albedo: f64,
    /// The Earth's reflectivity pattern: `uniform` or `latitude-bands`.
    pub albedo_map: &'static str,
    /// Per-sample truth.
    pub samples: TruthSamples,
    /// True IR limb crossings.
    pub ir_crossings: Vec<TruthCrossing>,
    /// Empty cells.
    pub missing: Vec<TruthCell>,
    /// Rows with a magnetometer outlier.
    pub outliers: Vec<usize>,
    /// The fault events injected.
    pub faults: super::faults::FaultLog,
}

/// The element set used.
#[derive(Debug, Clone, Serialize)]
pub struct TruthTle {
    /// File name.
    pub file: String,
    /// Line of line 1.
    pub line: usize,
    /// Element epoch.
    pub epoch: String,
}

/// The magnetometer's true errors.
#[derive(Debug, Clone, Serialize)]
pub struct TruthMagnetometer {
    /// M, rows.
    pub matrix: [[f64; 3]; 3],
    /// b, nT.
    pub bias_nt: [f64; 3],
    /// Noise, nT (1 sigma).
    pub noise_sigma_nt: f64,
}

/// Per-sample truth, as columns.
#[derive(Debug, Clone, Serialize)]
pub struct TruthSamples {
    /// Times.
    pub time: Vec<String>,
    /// Paper's (q1, q2, q3, q0) of the orbital-to-body rotation.
    pub q_orb_to_body: Vec<[f64; 4]>,
    /// Rate relative to the orbital frame, body axes, deg/s.
    pub w_rel_body_deg_s: Vec<[f64; 3]>,
    /// True field, body axes, nT.
    pub b_body_nt: Vec<[f64; 3]>,
    /// Field, orbital axes, nT.
    pub b_orb_nt: Vec<[f64; 3]>,
    /// Sun direction, body axes.
    pub sun_body_unit: Vec<[f64; 3]>,
    /// Illuminated fraction.
    pub illum: Vec<f64>,
    /// Albedo share of each photodiode's output, counts.
    pub photodiode_albedo_counts: Vec<Vec<f64>>,
    /// IR boresight angle from the limb, deg (negative on the disk; null without an IR sensor).
    pub ir_alpha_minus_rho_deg: Vec<Option<f64>>,
}

/// One true IR crossing.
#[derive(Debug, Clone, Serialize)]
pub struct TruthCrossing {
    /// Time.
    pub time: String,
    /// `entering` or `leaving`.
    pub kind: &'static str,
}

/// One empty cell.
#[derive(Debug, Clone, Serialize)]
pub struct TruthCell {
    /// 0-based data row.
    pub row: usize,
    /// Column name.
    pub column: String,
}

fn arr3(v: &nalgebra::Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

impl TruthSamples {
    /// The per-row columns of the truth: the motion (the paper's quaternion, the rate relative to
    /// the orbital frame in deg/s, body axes, the frame turning at the circular orbit's constant
    /// rate when the scenario asks for it), the true field (nT) and Sun in body axes, the field in
    /// orbital axes, illumination, photodiode albedo shares (counts) and the IR angle from the
    /// limb (deg).
    fn of(
        scenario: &Scenario,
        env: &PassEnvironment,
        states: &[AttitudeState],
        m: &Measured,
    ) -> Self {
        let w0 = scenario.circular_orbit.then(|| env.samples[0].w_orb_rad_s);
        Self {
            time: env
                .times
                .iter()
                .map(super::super::time::Epoch::to_iso8601_ms)
                .collect(),
            q_orb_to_body: states
                .iter()
                .map(|s| paper_components(&s.q_orb_to_body))
                .collect(),
            w_rel_body_deg_s: states
                .iter()
                .zip(&env.samples)
                .map(|(s, e)| {
                    arr3(
                        &s.w_rel_body_rad_s(&dynamics_sample(e, w0))
                            .map(f64::to_degrees),
                    )
                })
                .collect(),
            b_body_nt: m.b_body_nt.iter().map(arr3).collect(),
            b_orb_nt: env.samples.iter().map(|e| arr3(&e.b_orb_nt)).collect(),
            sun_body_unit: m.sun_body_unit.iter().map(arr3).collect(),
            illum: env.samples.iter().map(|e| e.illum).collect(),
            photodiode_albedo_counts: m.pd_albedo_counts.clone(),
            ir_alpha_minus_rho_deg: m
                .ir_alpha_minus_rho_rad
                .iter()
                .map(|a| a.is_finite().then(|| a.to_degrees()))
                .collect(),
        }
    }
}

impl Truth {
    pub(super) fn new(
        _sc: &Spacecraft,
        scenario: &Scenario,
        set: &TleSet,
        env: &PassEnvironment,
        states: &[AttitudeState],
        m: &Measured,
    ) -> Result<Self> {
        let samples = TruthSamples::of(scenario, env, states, m);
        let crossings = horizon_crossings(&env.times, &m.ir_alpha_minus_rho_rad)
            .map_err(|e| SimulateError::Sensor(e.to_string()))?;
        let mm = &m.magnetometer.matrix;
        Ok(Self {
            scenario: scenario.name.clone(),
            seed: scenario.seed,
            start: scenario.start.to_iso8601_ms(),
            duration_s: scenario.duration_s,
            sample_rate_hz: scenario.sample_rate_hz,
            calval_version: env!("CARGO_PKG_VERSION").to_owned(),
            tle: TruthTle {
                file: scenario
                    .tle
                    .file_name()
                    .map_or_else(String::new, |f| f.to_string_lossy().into_owned()),
                line: set.line_no,
                epoch: set.epoch.to_iso8601_ms(),
            },
            magnetometer: TruthMagnetometer {
                matrix: crate::frames::rows_of(mm),
                bias_nt: arr3(&m.magnetometer.bias_nt),
                noise_sigma_nt: m.magnetometer.noise_sigma_nt,
            },
            albedo: scenario.albedo,
            albedo_map: scenario.albedo_map.name(),
            samples,
            ir_crossings: crossings
                .iter()
                .map(|c| TruthCrossing {
                    time: c.time.to_iso8601_ms(),
                    kind: match c.kind {
                        CrossingKind::Entering => "entering",
                        CrossingKind::Leaving => "leaving",
                    },
                })
                .collect(),
            missing: m
                .missing
                .iter()
                .map(|(row, column)| TruthCell {
                    row: *row,
                    column: column.clone(),
                })
                .collect(),
            outliers: m.outliers.clone(),
            faults: super::faults::FaultLog::default(),
        })
    }

    /// The truth as compact JSON (deterministic: fields in declaration order, shortest round-trip floats).
    pub fn to_json(&self) -> String {
        let mut s = serde_json::to_string(self).expect("truth serialises");
        s.push('\n');
        s
    }
}
