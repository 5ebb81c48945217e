//! Simulation scenarios: what pass to simulate, from which initial state, with which sensor errors.
//!
//! # Format (TOML; unknown keys are rejected; paths are relative to the scenario file)
//! ```toml
//! name = "steady-2017-10-02"
//! tle = "../tle/iss-2017.tle"        # element sets; the one nearest before `start` is used
//! start = "2017-10-02T12:02:27Z"
//! duration_s = 11200.0
//! sample_rate_hz = 1.0
//! seed = 20171002                     # same seed, same bytes
//! circular_orbit = false              # the paper's circular-orbit dynamics (field still SGP4 + IGRF)
//!
//! [initial]
//! q_orb_to_body = [0.0, 0.0, 0.0, 1.0]  # the paper's (q1, q2, q3, q0), scalar last; or instead:
//! z_from_field_deg = 5.0                # body Z this far from the local field ...
//! spin_about_z_deg = 0.0                # ... turned this far about Z
//! w_rel_body_deg_s = [0.0, 0.0, 0.4]    # body rate relative to the orbital frame, body axes
//!
//! [torques]                             # all default to true
//! gravity_gradient = true
//! magnet = true
//! hysteresis = true
//!
//! [magnetometer]                        # B_meas = M B_true + b + noise, magnetometer axes
//! bias_nt = [5800.0, -90800.0, -20900.0]
//! scale = [0.005, -0.005, 0.003]        # per-axis scale errors, fractions
//! nonorthogonality_deg = [1.0, 0.5, -0.7]  # y from x in the x-y plane; z from x; z from y
//! nt_per_count = 90.0                   # true nT of one count, when the spacecraft's unit is counts
//!
//! [optical]
//! albedo = 0.3                          # Lambertian Earth: the albedo, or a map's global mean
//! albedo_map = "uniform"                # or "latitude-bands" (crate::sensors::albedo_bands)
//! albedo_rings = 24                     # albedo grid over the visible cap: rings of nadir angle ...
//! albedo_sectors = 48                   # ... times azimuth sectors
//! i0_scale = { pd1 = 0.97 }             # true I0 of a photodiode over the spacecraft file's (degradation)
//!
//! [faults]                             # all default to none (see crate::simulate::faults)
//! missing_rate = 0.0                    # fraction of cells left empty
//! outlier_rate = 0.0                    # fraction of magnetometer samples replaced by outliers
//! outlier_sigma = 20.0                  # outlier size in noise sigmas
//! missing_row_rate = 0.0                # fraction of rows left out
//! mag_spikes = 0                        # one-axis magnetometer spikes of 20 000..60 000 nT
//! optical_saturated_cells = 0           # optical cells at 0 or at the ADC full scale
//! stuck_sensors = 0                     # sensors repeating one value ...
//! stuck_samples = 30                    # ... for this many samples
//! noise_bursts = 0                      # bursts of 10x noise on one sensor ...
//! burst_s = 60.0                        # ... this long
//! duplicate_rows = 0                    # rows written twice
//! stamp_offsets = 0                     # time stamps off by 1..3 whole seconds
//! gap_s = 0.0                           # one data gap this long
//! ```

use std::path::{Path, PathBuf};

use nalgebra::Vector3;
use serde::Deserialize;
use toml::Spanned;

use super::faults::FaultSettings;
use super::{Result, SimulateError};
use crate::dynamics::TorqueSwitches;
use crate::io::toml_doc::{TomlFaultKind, decode};
use crate::sensors::albedo::AlbedoSettings;
use crate::time::Epoch;

mod check;

use check::Checker;

/// The initial attitude of a scenario.
#[derive(Debug, Clone, PartialEq)]
pub enum InitialAttitude {
    /// `q_orb_to_body` (the paper's (q1, q2, q3, q0) in the scenario file).
    Quaternion(nalgebra::UnitQuaternion<f64>),
    /// Body Z at an angle from the local field, then turned about Z.
    ZFromField {
        /// Angle between body Z and the field, rad.
        offset_rad: f64,
        /// Turn about body Z, rad.
        spin_rad: f64,
    },
}

/// Magnetometer errors injected by the simulator.
#[derive(Debug, Clone, PartialEq)]
pub struct MagnetometerTruth {
    /// Bias, nT, magnetometer axes.
    pub bias_nt: Vector3<f64>,
    /// Per-axis scale errors, fractions.
    pub scale: Vector3<f64>,
    /// Axis non-orthogonality angles, rad.
    pub nonorthogonality_rad: Vector3<f64>,
    /// True nT of one count (scenario `nt_per_count`), used when the spacecraft file's
    /// `[telemetry] mag_unit` is `counts`: the readings are then whole counts of this size, written
    /// in the file's unit. `None`: the spacecraft's nominal scale (1 nT without one).
    pub nt_per_count: Option<f64>,
}

/// The Earth's reflectivity in the simulator (scenario key `optical.albedo_map`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum AlbedoMap {
    /// `"uniform"` (the default): the same albedo everywhere, as the calibration's model.
    #[default]
    Uniform,
    /// `"latitude-bands"`: [`crate::sensors::albedo_bands::LatitudeBands`] with the scenario's
    /// `albedo` as its global mean, an Earth that differs from the calibration's.
    LatitudeBands,
}

impl AlbedoMap {
    /// The scenario file's name of the map.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Uniform => "uniform",
            Self::LatitudeBands => "latitude-bands",
        }
    }
}

/// A loaded, checked scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// Scenario name.
    pub name: String,
    /// The TLE file, resolved against the scenario's folder.
    pub tle: PathBuf,
    /// 1-based line of the `tle` key in the scenario file, for errors.
    pub tle_line: usize,
    /// Pass start.
    pub start: Epoch,
    /// Pass length, s.
    pub duration_s: f64,
    /// Telemetry rate, Hz.
    pub sample_rate_hz: f64,
    /// Random seed.
    pub seed: u64,
    /// Paper's circular-orbit dynamics.
    pub circular_orbit: bool,
    /// Initial attitude.
    pub initial: InitialAttitude,
    /// Initial body rate relative to the orbital frame, body axes, rad/s.
    pub w0_rel_body_rad_s: Vector3<f64>,
    /// Torques in the true dynamics.
    pub torques: TorqueSwitches,
    /// Magnetometer errors.
    pub magnetometer: MagnetometerTruth,
    /// Earth albedo (the global mean of a map).
    pub albedo: f64,
    /// The Earth's reflectivity pattern.
    pub albedo_map: AlbedoMap,
    /// Grid of the albedo integration over the visible cap.
    pub albedo_grid: AlbedoSettings,
    /// True I0 of each named photodiode over the spacecraft file's (`[optical] i0_scale`; a
    /// degraded diode below 1), in the order given.
    pub i0_scale: Vec<(String, f64)>,
    /// The telemetry faults injected.
    pub faults: FaultSettings,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScenario {
    name: String,
    tle: Spanned<PathBuf>,
    start: Spanned<String>,
    duration_s: Spanned<f64>,
    sample_rate_hz: Spanned<f64>,
    seed: u64,
    #[serde(default)]
    circular_orbit: bool,
    initial: Spanned<RawInitial>,
    #[serde(default)]
    torques: RawTorques,
    magnetometer: RawMagnetometer,
    #[serde(default)]
    optical: RawOptical,
    #[serde(default)]
    faults: RawFaults,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawInitial {
    q_orb_to_body: Option<Spanned<[f64; 4]>>,
    z_from_field_deg: Option<f64>,
    #[serde(default)]
    spin_about_z_deg: f64,
    w_rel_body_deg_s: [f64; 3],
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTorques {
    #[serde(default = "yes")]
    gravity_gradient: bool,
    #[serde(default = "yes")]
    magnet: bool,
    #[serde(default = "yes")]
    hysteresis: bool,
}

fn yes() -> bool {
    true
}

impl Default for RawTorques {
    fn default() -> Self {
        Self {
            gravity_gradient: true,
            magnet: true,
            hysteresis: true,
        }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMagnetometer {
    bias_nt: [f64; 3],
    #[serde(default)]
    scale: [f64; 3],
    #[serde(default)]
    nonorthogonality_deg: [f64; 3],
    nt_per_count: Option<Spanned<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawOptical {
    #[serde(default = "default_albedo")]
    albedo: Spanned<f64>,
    albedo_map: Option<Spanned<String>>,
    albedo_rings: Option<Spanned<usize>>,
    albedo_sectors: Option<Spanned<usize>>,
    #[serde(default)]
    i0_scale: std::collections::BTreeMap<String, Spanned<f64>>,
}

fn default_albedo() -> Spanned<f64> {
    Spanned::new(0..0, 0.3)
}

impl Default for RawOptical {
    fn default() -> Self {
        Self {
            albedo: default_albedo(),
            albedo_map: None,
            albedo_rings: None,
            albedo_sectors: None,
            i0_scale: Default::default(),
        }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFaults {
    #[serde(default = "zero")]
    missing_rate: Spanned<f64>,
    #[serde(default = "zero")]
    outlier_rate: Spanned<f64>,
    #[serde(default = "default_outlier_sigma")]
    outlier_sigma: Spanned<f64>,
    #[serde(default = "zero")]
    missing_row_rate: Spanned<f64>,
    #[serde(default)]
    mag_spikes: usize,
    #[serde(default)]
    optical_saturated_cells: usize,
    #[serde(default)]
    stuck_sensors: usize,
    stuck_samples: Option<Spanned<usize>>,
    #[serde(default)]
    noise_bursts: usize,
    burst_s: Option<Spanned<f64>>,
    #[serde(default)]
    duplicate_rows: usize,
    #[serde(default)]
    stamp_offsets: usize,
    gap_s: Option<Spanned<f64>>,
}

fn default_outlier_sigma() -> Spanned<f64> {
    Spanned::new(0..0, 20.0)
}

fn zero() -> Spanned<f64> {
    Spanned::new(0..0, 0.0)
}

impl Default for RawFaults {
    fn default() -> Self {
        Self {
            missing_rate: zero(),
            outlier_rate: zero(),
            outlier_sigma: default_outlier_sigma(),
            missing_row_rate: zero(),
            mag_spikes: 0,
            optical_saturated_cells: 0,
            stuck_sensors: 0,
            stuck_samples: None,
            noise_bursts: 0,
            burst_s: None,
            duplicate_rows: 0,
            stamp_offsets: 0,
            gap_s: None,
        }
    }
}

impl RawMagnetometer {
    fn checked(&self, check: &Checker<'_>) -> Result<MagnetometerTruth> {
        Ok(MagnetometerTruth {
            bias_nt: Vector3::from(self.bias_nt),
            scale: Vector3::from(self.scale),
            nonorthogonality_rad: Vector3::from(self.nonorthogonality_deg).map(f64::to_radians),
            nt_per_count: self
                .nt_per_count
                .as_ref()
                .map(|v| check.positive(v))
                .transpose()?,
        })
    }
}

impl Scenario {
    /// Reads and checks a scenario file.
    pub fn read(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|source| SimulateError::Io {
            path: path.to_owned(),
            source,
        })?;
        Self::from_toml_str(&text, path)
    }

    /// Parses scenario text; `path` names it in errors and anchors relative paths.
    pub fn from_toml_str(text: &str, path: &Path) -> Result<Self> {
        let (doc, raw): (_, RawScenario) = decode(text).map_err(|f| {
            let reason = match f.kind {
                TomlFaultKind::Syntax { column, message } => format!("column {column}: {message}"),
                TomlFaultKind::UnknownKey { expected } => {
                    format!("unknown key, expected {expected}")
                }
                TomlFaultKind::MissingKey => "missing key".to_owned(),
                TomlFaultKind::WrongType { message } => message,
            };
            SimulateError::Scenario {
                path: path.to_owned(),
                line: f.line,
                key: f.key,
                reason,
            }
        })?;
        let check = Checker { doc: &doc, path };
        let start = Epoch::parse_iso8601(raw.start.get_ref())
            .map_err(|e| check.bad(&raw.start, e.to_string()))?;
        let initial = match (
            &raw.initial.get_ref().q_orb_to_body,
            raw.initial.get_ref().z_from_field_deg,
        ) {
            (Some(l), None) => {
                let norm = l.get_ref().iter().map(|x| x * x).sum::<f64>().sqrt();
                if !(norm > 1e-6 && norm.is_finite()) {
                    return Err(
                        check.bad(l, "must be a non-zero quaternion (q1, q2, q3, q0)".into())
                    );
                }
                InitialAttitude::Quaternion(crate::frames::from_paper_components(
                    l.get_ref().map(|x| x / norm),
                ))
            }
            (None, Some(offset_deg)) => InitialAttitude::ZFromField {
                offset_rad: offset_deg.to_radians(),
                spin_rad: raw.initial.get_ref().spin_about_z_deg.to_radians(),
            },
            _ => {
                return Err(check.bad(
                    &raw.initial,
                    "needs exactly one of q_orb_to_body and z_from_field_deg".into(),
                ));
            }
        };
        let base = path.parent().unwrap_or(Path::new("."));
        Ok(Self {
            name: raw.name,
            tle: base.join(raw.tle.get_ref()),
            tle_line: doc.line(raw.tle.span().start),
            start,
            duration_s: check.positive(&raw.duration_s)?,
            sample_rate_hz: check.positive(&raw.sample_rate_hz)?,
            seed: raw.seed,
            circular_orbit: raw.circular_orbit,
            initial,
            w0_rel_body_rad_s: Vector3::from(raw.initial.get_ref().w_rel_body_deg_s)
                .map(f64::to_radians),
            torques: TorqueSwitches {
                gravity_gradient: raw.torques.gravity_gradient,
                magnet: raw.torques.magnet,
                hysteresis: raw.torques.hysteresis,
            },
            magnetometer: raw.magnetometer.checked(&check)?,
            albedo: check.fraction(&raw.optical.albedo)?,
            albedo_map: check.albedo_map(&raw.optical)?,
            albedo_grid: check.albedo_grid(&raw.optical)?,
            i0_scale: raw
                .optical
                .i0_scale
                .iter()
                .map(|(name, v)| Ok((name.clone(), check.positive(v)?)))
                .collect::<Result<_>>()?,
            faults: check.faults(&raw.faults, *raw.duration_s.get_ref())?,
        })
    }
}
