//! The telemetry simulator: a pass of known truth, written as the telemetry every estimator reads.
//!
//! A [`Scenario`] gives the orbit (a TLE file), the start, length and rate, the initial attitude and
//! rate, the torques, the sensor errors and a seed. [`simulate`] propagates the orbit (SGP4), the field
//! (IGRF-14) and the Sun, integrates the attitude dynamics, evaluates every sensor of the
//! [`Spacecraft`] with its error model, and injects missing cells and outliers. The same seed gives the
//! same bytes.
//!
//! # Sensor error models
//! - magnetometer: B_meas = M B_true + b + noise in magnetometer axes ([`crate::sensors::magnetometer`]);
//! - photodiodes: I0 cos(phi) inside the cone scaled by the lit fraction, plus the dark level, plus the
//!   Earth's albedo (Lambertian sphere of the scenario's albedo, uniform or in latitude bands, over
//!   the visible cap), plus noise;
//! - UV sensor: cosine response inside its cone, no albedo;
//! - IR horizon sensor: smooth step from space to Earth level across the limb (Earth radius plus the
//!   atmosphere height), a Sun spike, noise; the true crossing times go into the truth;
//! - faults: each cell is left empty with probability `missing_rate` and each magnetometer sample is
//!   replaced by an outlier (the true reading plus `outlier_sigma` noise sigmas in a random direction)
//!   with probability `outlier_rate`, both drawn from a second random stream so that the sensor noise
//!   does not change with the fault rates; both are listed in the truth;
//! - fault events of real downlinked telemetry ([`faults`]): magnetometer spikes, optical cells at 0
//!   or full scale, stuck sensors, bursts of noise, rows left out, a gap, shifted stamps and repeated
//!   rows, each switched on by a count or a rate in the scenario's `[faults]` and recorded in the
//!   truth's `faults`.

pub mod faults;
mod measure;
mod motion;
pub mod scenario;
mod truth;

use std::path::PathBuf;

use thiserror::Error;

pub use motion::{ENV_TABLE_STEP_S, MU_EARTH_KM3_S2, PassEnvironment, dynamics_sample};
pub use scenario::{AlbedoMap, Scenario};
pub use truth::Truth;

use crate::environment::EnvironmentModel;
use crate::geomag::IgrfModel;
use crate::io::telemetry::Telemetry;
use crate::orbit::{Orbit, TleFile};
use crate::spacecraft::Spacecraft;

/// Errors of the simulator.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum SimulateError {
    /// A file could not be read.
    #[error("{}: cannot read: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The scenario file is wrong.
    #[error("{}:{line}: {}{reason}", path.display(), if key.is_empty() { String::new() } else { format!("key `{key}`: ") })]
    Scenario {
        /// The scenario file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// Dotted key.
        key: String,
        /// What is wrong.
        reason: String,
    },
    /// The orbit could not be set up.
    #[error(transparent)]
    Orbit(#[from] crate::orbit::OrbitError),
    /// The environment could not be sampled.
    #[error(transparent)]
    Environment(#[from] crate::environment::EnvironmentError),
    /// The field model could not be loaded.
    #[error(transparent)]
    Geomag(#[from] crate::geomag::GeomagError),
    /// The attitude dynamics failed.
    #[error("attitude dynamics: {0}")]
    Dynamics(#[from] crate::dynamics::DynamicsError),
    /// The dynamics' environment table could not be built.
    #[error("environment table: {0}")]
    Table(#[from] crate::dynamics::env_table::TableError),
    /// A sensor model refused its inputs.
    #[error("sensor model: {0}")]
    Sensor(String),
    /// An output could not be written.
    #[error(transparent)]
    Write(#[from] crate::io::WriteError),
}

/// Result alias of this module.
pub type Result<T> = std::result::Result<T, SimulateError>;

/// A simulated pass: the telemetry and the truth behind it.
#[derive(Debug, Clone)]
pub struct SimulatedPass {
    /// The telemetry, as `calval` reads it.
    pub telemetry: Telemetry,
    /// The truth: attitude, rates, true field, sensor errors, crossings, faults.
    pub truth: Truth,
    /// A warning about the element set's age, to show the user.
    pub tle_warning: Option<String>,
    /// Rows (indices into `telemetry`) that the written file repeats (the duplicate-row fault).
    pub duplicate_rows: Vec<usize>,
    /// The simulated grid's row behind each row of `telemetry` (all rows unless the fault model
    /// left some out).
    pub grid_rows: Vec<usize>,
}

/// Simulates a pass.
pub fn simulate(spacecraft: &Spacecraft, scenario: &Scenario) -> Result<SimulatedPass> {
    let tle = TleFile::read(&scenario.tle)?;
    let choice = tle.choose_for(&scenario.start);
    let orbit = Orbit::new(choice.set)?;
    let igrf = IgrfModel::igrf14()?;
    let model = EnvironmentModel::new(&orbit, &igrf);
    let env = PassEnvironment::new(&model, scenario)?;
    let states = motion::true_motion(spacecraft, scenario, &env)?;
    let mut measured = measure::measure(spacecraft, scenario, &env, &states)?;
    let grid_telemetry = std::mem::take(&mut measured.telemetry);
    let faulty = faults::inject(spacecraft, &scenario.faults, scenario.seed, grid_telemetry);
    let mut truth = Truth::new(spacecraft, scenario, choice.set, &env, &states, &measured)?;
    truth.faults = faulty.log;
    Ok(SimulatedPass {
        telemetry: faulty.telemetry,
        truth,
        tle_warning: choice.warning.clone(),
        duplicate_rows: faulty.duplicate_rows,
        grid_rows: faulty.grid_rows,
    })
}

impl SimulatedPass {
    /// This pass on the grid rows `rows` only (in order, each a row of this pass's grid), with the
    /// same truth: a fault-free pass on the samples a faulty one kept (its `grid_rows`), so that
    /// what the faults' values cost is told apart from what the lost samples cost.
    pub fn on_grid_rows(&self, rows: &[usize]) -> Self {
        let index: std::collections::HashMap<usize, usize> = self
            .grid_rows
            .iter()
            .enumerate()
            .map(|(k, &g)| (g, k))
            .collect();
        let keep: Vec<usize> = rows.iter().filter_map(|g| index.get(g).copied()).collect();
        Self {
            telemetry: self.telemetry.select_rows(&keep),
            truth: self.truth.clone(),
            tle_warning: self.tle_warning.clone(),
            duplicate_rows: vec![],
            grid_rows: keep.iter().map(|&k| self.grid_rows[k]).collect(),
        }
    }

    /// The telemetry CSV as written, with the repeated rows of the duplicate-row fault.
    pub fn csv(&self, spacecraft: &Spacecraft) -> String {
        let csv = self.telemetry.to_csv_string(&spacecraft.columns);
        if self.duplicate_rows.is_empty() {
            return csv;
        }
        let mut out = String::with_capacity(csv.len() + 256 * self.duplicate_rows.len());
        for (line_index, line) in csv.lines().enumerate() {
            out.push_str(line);
            out.push('\n');
            // Line 0 is the header; data row r is line r + 1.
            if line_index > 0 && self.duplicate_rows.binary_search(&(line_index - 1)).is_ok() {
                out.push_str(line);
                out.push('\n');
            }
        }
        out
    }

    /// Writes `dir/telemetry.csv` and `dir/truth.json` (each atomically), creating `dir`.
    pub fn write(&self, dir: &std::path::Path, spacecraft: &Spacecraft) -> Result<()> {
        std::fs::create_dir_all(dir).map_err(|source| SimulateError::Io {
            path: dir.to_owned(),
            source,
        })?;
        let csv = self.csv(spacecraft);
        let json = self.truth.to_json();
        crate::io::write_atomic(&dir.join("telemetry.csv"), csv.as_bytes())?;
        crate::io::write_atomic(&dir.join("truth.json"), json.as_bytes())?;
        Ok(())
    }
}
