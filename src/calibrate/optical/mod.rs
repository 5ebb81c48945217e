//! Calibration of the optical sensors from a pass: photodiode I0, dark level and albedo gain (with
//! the paper's attitude-free baseline beside them), the Sun direction in body axes, the UV sun sensor's
//! I0, dark level and incidence angles, and the IR horizon sensor's limb crossings.
//!
//! Inputs are plain data: the [`Telemetry`], the environment per sample ([`OpticalSample`], built from
//! [`crate::environment::EnvironmentSample`]), the reconstructed attitude per sample
//! (`q_orb_to_body`, see [`crate::frames`]) and the [`Spacecraft`]. [`calibrate`] runs everything and
//! returns an [`OpticalCalibration`], which serialises to the JSON result; each part is also callable
//! on its own ([`photodiode::calibrate`], [`uv::calibrate`], [`ir_report::calibrate`],
//! [`sun_direction::estimate`]).
//!
//! | part | model | method |
//! | --- | --- | --- |
//! | [`photodiode`] | `I = dark + I0 illum cos(phi) + g I0 E_albedo` (paper eq. (5) plus albedo) | constrained least squares (clarabel) |
//! | [`sun_direction`] | `n_p . s = S_p` over the photodiodes that see the Sun | weighted least squares per sample |
//! | [`sun_projection`] | `S_p` per photodiode with its error model, for the attitude fit's Sun term | closed form |
//! | [`uv`] | `I = dark + I0 illum cos(phi)`, no albedo | constrained least squares, then `acos` |
//! | [`ir`] | step from space to Earth level at the limb | median filter, two-level split, hysteresis |
//! | [`albedo_map`] | latitude-longitude reflectivity grid | CSV file |
//!
//! # Units
//! Counts, s, rad (deg where a name says so).
//!
//! # Frames
//! Body axes for sensor directions; TEME (uniform albedo) or ECEF (a map) for the albedo.
//!
//! # References
//! Paper eq. (5) and section 2.2 (Ivanov, Ovchinnikov et al., Cosmic Research 57, 2019).

pub mod albedo_map;
pub mod geometry;
pub mod ir;
pub mod ir_report;
pub mod lsq;
pub mod photodiode;
pub mod sun_direction;
pub mod sun_projection;
pub mod uv;

use std::path::PathBuf;

use nalgebra::UnitQuaternion;
use serde::Serialize;
use thiserror::Error;

pub use geometry::{EarthAlbedo, OpticalSample, PassGeometry};
pub use ir_report::IrCalibration;
pub use photodiode::PhotodiodeCalibration;
pub use sun_direction::{SunDirections, SunObservation};
pub use sun_projection::SunProjection;
pub use uv::UvCalibration;

use crate::io::telemetry::Telemetry;
use crate::sensors::albedo::{AlbedoError, AlbedoSettings};
use crate::sensors::ir::IrError;
use crate::spacecraft::Spacecraft;

/// Errors of the optical calibration: bad input, never a fit that did not converge.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum OpticalError {
    /// Two inputs that must have one entry per sample differ in length.
    #[error("{what}: {found} entries, expected {expected} (one per telemetry sample)")]
    LengthMismatch {
        /// Which input.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Length found.
        found: usize,
    },
    /// The albedo model refused its inputs (at a sample, or when built).
    #[error("albedo model{}: {source}", index.map(|k| format!(" at sample {k}")).unwrap_or_default())]
    Albedo {
        /// 0-based sample, when at one.
        index: Option<usize>,
        /// The model's error.
        source: AlbedoError,
    },
    /// The IR model refused its inputs.
    #[error("IR horizon model: {source}")]
    Ir {
        /// The model's error.
        source: IrError,
    },
    /// A reflectivity map could not be read.
    #[error("{}: cannot read: {source}", path.display())]
    MapIo {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A reflectivity map is malformed.
    #[error("{}:{line}:{}{reason}", path.display(), if *column > 0 { format!("{column}: ") } else { " ".to_owned() })]
    MapFormat {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// 1-based column (0 for the whole line).
        column: usize,
        /// What is wrong.
        reason: String,
    },
    /// A setting is out of its range.
    #[error("setting `{name}` = {value} is invalid: expected {expected}")]
    Settings {
        /// Setting name.
        name: &'static str,
        /// Value given.
        value: f64,
        /// The valid range.
        expected: &'static str,
    },
}

/// Result alias of this module.
pub type Result<T> = std::result::Result<T, OpticalError>;

/// All settings of the optical calibration, with their defaults.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct OpticalSettings {
    /// Grid of the albedo model (default 24 rings x 48 sectors).
    pub albedo_grid: AlbedoSettings,
    /// Photodiode fit.
    pub photodiode: photodiode::PhotodiodeSettings,
    /// Sun direction.
    pub sun: sun_direction::SunDirectionSettings,
    /// Per-photodiode Sun projections for the attitude fit.
    pub sun_projection: sun_projection::SunProjectionSettings,
    /// UV sensor.
    pub uv: uv::UvSettings,
    /// IR sensor.
    pub ir: ir::IrSettings,
}

impl OpticalSettings {
    /// Checks every setting's range.
    pub fn validate(&self) -> Result<()> {
        self.photodiode.validate()?;
        self.sun.validate()?;
        self.sun_projection.validate()?;
        self.uv.validate()?;
        self.ir.validate()?;
        self.albedo_grid
            .validate()
            .map_err(|source| OpticalError::Albedo {
                index: None,
                source,
            })
    }
}

/// One range check of [`OpticalSettings::validate`]: `Err` naming the setting unless `ok`.
pub(crate) fn check_setting(
    name: &'static str,
    value: f64,
    ok: bool,
    expected: &'static str,
) -> Result<()> {
    if ok {
        Ok(())
    } else {
        Err(OpticalError::Settings {
            name,
            value,
            expected,
        })
    }
}

/// A positive finite number.
pub(crate) fn is_positive(v: f64) -> bool {
    v > 0.0 && v.is_finite()
}

/// An angle margin in [0, pi/2).
pub(crate) fn is_margin(v: f64) -> bool {
    (0.0..std::f64::consts::FRAC_PI_2).contains(&v)
}

/// The inputs of a calibration, one entry per telemetry sample.
#[derive(Debug, Clone, Copy)]
pub struct OpticalInputs<'a> {
    /// The telemetry.
    pub telemetry: &'a Telemetry,
    /// The environment at each telemetry time.
    pub samples: &'a [OpticalSample],
    /// The reconstructed attitude at each telemetry time.
    pub q_orb_to_body: &'a [UnitQuaternion<f64>],
    /// The spacecraft.
    pub spacecraft: &'a Spacecraft,
}

/// The whole optical result (the JSON document).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OpticalCalibration {
    /// One entry per photodiode, in telemetry order.
    pub photodiodes: Vec<PhotodiodeCalibration>,
    /// The UV sensor (null without one).
    pub uv: Option<UvCalibration>,
    /// The IR sensor (null without one).
    pub ir: Option<IrCalibration>,
    /// Sun directions in body axes.
    pub sun_direction: SunDirections,
    /// Every lit sample's photodiode projections with their error model, in sample order (the
    /// attitude fit's Sun term; not in the JSON document, which has the Sun directions; empty in
    /// a pass's outcome, `pipeline::PassOutcome`, once the Sun term has used them).
    #[serde(skip)]
    pub sun_projections: Vec<SunProjection>,
}

impl OpticalCalibration {
    /// The result as pretty JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_default()
    }
}

/// Every per-sample input has one entry per telemetry sample.
fn check_lengths(inputs: &OpticalInputs<'_>) -> Result<()> {
    let n = inputs.telemetry.len();
    check_columns(inputs.telemetry, n)?;
    check_length("environment samples", inputs.samples.len(), n)?;
    check_length("attitude samples", inputs.q_orb_to_body.len(), n)
}

/// Each column of the telemetry has `n` samples.
fn check_columns(tm: &Telemetry, n: usize) -> Result<()> {
    check_length("telemetry samples", tm.len(), n)?;
    check_length("photodiode rows", tm.photodiodes.len(), n)?;
    check_length("UV samples", tm.uv.len(), n)?;
    check_length("IR samples", tm.ir.len(), n)
}

fn check_length(what: &'static str, found: usize, expected: usize) -> Result<()> {
    if found != expected {
        return Err(OpticalError::LengthMismatch {
            what,
            expected,
            found,
        });
    }
    Ok(())
}

/// Runs every optical calibration the spacecraft's sensors allow.
pub fn calibrate(
    inputs: &OpticalInputs<'_>,
    albedo: &EarthAlbedo,
    settings: &OpticalSettings,
) -> Result<OpticalCalibration> {
    check_lengths(inputs)?;
    let geometry = PassGeometry::new(
        inputs.samples,
        inputs.q_orb_to_body,
        &inputs.spacecraft.photodiodes,
        albedo,
    )?;
    calibrate_with_geometry(inputs.telemetry, inputs.spacecraft, &geometry, settings)
}

/// [`calibrate`] of the telemetry `tm` with the pass geometry (attitude, Sun and albedo table)
/// already built, one entry per sample, for callers that use the same geometry for their own
/// predictions.
pub fn calibrate_with_geometry(
    tm: &Telemetry,
    sc: &Spacecraft,
    geometry: &PassGeometry,
    settings: &OpticalSettings,
) -> Result<OpticalCalibration> {
    settings.validate()?;
    check_columns(tm, geometry.len())?;
    let photodiodes: Vec<PhotodiodeCalibration> = sc
        .photodiodes
        .iter()
        .enumerate()
        .map(|(p, pd)| {
            let values = tm.photodiode_series(p);
            photodiode::calibrate(p, pd, &values, geometry, &settings.photodiode)
        })
        .collect();
    let sun_direction = sun_direction::estimate(
        &tm.photodiodes,
        &sc.photodiodes,
        &photodiodes,
        geometry,
        &settings.sun,
    );
    let sun_projections = if settings.sun_projection.wanted {
        sun_projection::projections(
            &tm.photodiodes,
            &sc.photodiodes,
            &photodiodes,
            geometry,
            &settings.sun_projection,
        )
    } else {
        Vec::new()
    };
    let uv = sc
        .uv
        .as_ref()
        .map(|u| uv::calibrate(u, &tm.uv, geometry, &settings.uv));
    let ir = sc
        .ir
        .as_ref()
        .map(|ir| ir_report::calibrate(ir, &tm.times, &tm.ir, geometry, &settings.ir))
        .transpose()?;
    Ok(OpticalCalibration {
        photodiodes,
        uv,
        ir,
        sun_direction,
        sun_projections,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_settings_are_valid_and_bad_ones_are_named() {
        assert!(OpticalSettings::default().validate().is_ok());
        let mut s = OpticalSettings::default();
        s.ir.median_window = 4;
        let e = s.validate().unwrap_err().to_string();
        assert!(e.contains("ir.median_window"), "{e}");
        let mut s = OpticalSettings::default();
        s.photodiode.albedo_gain_max = -1.0;
        assert!(s.validate().is_err());
        let mut s = OpticalSettings::default();
        s.ir.atmosphere_height_km = Some(500.0);
        assert!(s.validate().is_err());
    }
}
