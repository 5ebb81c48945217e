//! The orbit: element sets, SGP4 propagation in TEME, and the Earth-fixed and orbital frames along it.
//!
//! SGP4 runs in the `sgp4` crate's AFSPC-compatible mode: WGS72 constants, which are the constants TLEs
//! are fitted with (the same as python-sgp4's default). Frames follow [`crate::frames`].

pub mod tle;

use std::path::PathBuf;

use nalgebra::{Matrix3, Vector3};
use thiserror::Error;

use crate::frames::{self, Geodetic};
use crate::time::Epoch;
pub use tle::{TleChoice, TleFile, TleSet};

/// Errors of this module.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum OrbitError {
    /// A file could not be read.
    #[error("{}: cannot read: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The file is not UTF-8 text.
    #[error("{}:{line}:{column}: not UTF-8 text (TLE files are ASCII)", path.display())]
    NotUtf8 {
        /// The file.
        path: PathBuf,
        /// 1-based line of the first invalid byte.
        line: usize,
        /// 1-based column (in bytes).
        column: usize,
    },
    /// A TLE line is malformed.
    #[error("{}:{line}: {reason}", path.display())]
    Tle {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        reason: String,
    },
    /// The file holds no element set.
    #[error("{}: no element set found", path.display())]
    NoElements {
        /// The file.
        path: PathBuf,
    },
    /// The element set nearest the pass is too far from it in time.
    #[error(
        "{}:{line}: the element set of epoch {epoch} is {:.1} days {} the pass start {start}, more than the {max_age_days} days allowed: get an element set nearer the pass (or allow it with --max-tle-age-days)",
        path.display(),
        age_days.abs(),
        if *age_days >= 0.0 { "before" } else { "after" }
    )]
    TleTooFar {
        /// The TLE file.
        path: PathBuf,
        /// Line 1's line number.
        line: usize,
        /// The set's epoch.
        epoch: Epoch,
        /// The pass start.
        start: Epoch,
        /// Pass start minus epoch, days.
        age_days: f64,
        /// The limit, days.
        max_age_days: f64,
    },
    /// The elements cannot be turned into SGP4 constants.
    #[error("element set at line {line}: SGP4 cannot initialise: {reason}")]
    Elements {
        /// Line 1's line number.
        line: usize,
        /// The propagator's reason.
        reason: String,
    },
    /// SGP4 failed at a time (decayed orbit, negative eccentricity, time out of range).
    #[error("SGP4 fails at {epoch} for the element set at line {line}: {reason}")]
    Propagation {
        /// The time asked for.
        epoch: Epoch,
        /// Line 1's line number.
        line: usize,
        /// The propagator's reason.
        reason: String,
    },
}

/// Result alias of this module.
pub type Result<T> = std::result::Result<T, OrbitError>;

/// An SGP4 propagator for one element set.
#[derive(Debug, Clone)]
pub struct Orbit {
    constants: sgp4::Constants,
    epoch: Epoch,
    line_no: usize,
}

/// Position and velocity of the satellite at one time, with the frames derived from them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrbitState {
    /// The time.
    pub epoch: Epoch,
    /// Position in TEME, km.
    pub r_teme_km: Vector3<f64>,
    /// Velocity in TEME, km/s.
    pub v_teme_km_s: Vector3<f64>,
    /// Greenwich mean sidereal time (IAU-1982, UT1 = UTC), rad.
    pub gmst_rad: f64,
}

impl Orbit {
    /// Initialises SGP4 for an element set.
    pub fn new(set: &TleSet) -> Result<Self> {
        let constants = sgp4::Constants::from_elements_afspc_compatibility_mode(&set.elements)
            .map_err(|e| OrbitError::Elements {
                line: set.line_no,
                reason: e.to_string(),
            })?;
        Ok(Self {
            constants,
            epoch: set.epoch,
            line_no: set.line_no,
        })
    }

    /// The element epoch.
    pub fn epoch(&self) -> Epoch {
        self.epoch
    }

    /// State at minutes since the element epoch.
    pub fn propagate_minutes(
        &self,
        minutes: f64,
    ) -> std::result::Result<(Vector3<f64>, Vector3<f64>), String> {
        let p = self
            .constants
            .propagate(sgp4::MinutesSinceEpoch(minutes))
            .map_err(|e| e.to_string())?;
        Ok((Vector3::from(p.position), Vector3::from(p.velocity)))
    }

    /// State at a UTC time.
    pub fn state_at(&self, epoch: &Epoch) -> Result<OrbitState> {
        let minutes = epoch.seconds_since(&self.epoch) / 60.0;
        let (r_teme_km, v_teme_km_s) =
            self.propagate_minutes(minutes)
                .map_err(|reason| OrbitError::Propagation {
                    epoch: *epoch,
                    line: self.line_no,
                    reason,
                })?;
        Ok(OrbitState {
            epoch: *epoch,
            r_teme_km,
            v_teme_km_s,
            gmst_rad: epoch.gmst_rad(),
        })
    }
}

impl OrbitState {
    /// TEME to ECEF rotation at this time.
    pub fn dcm_teme_to_ecef(&self) -> Matrix3<f64> {
        frames::dcm_teme_to_ecef(self.gmst_rad)
    }

    /// Position in ECEF, km.
    pub fn r_ecef_km(&self) -> Vector3<f64> {
        self.dcm_teme_to_ecef() * self.r_teme_km
    }

    /// Velocity relative to the rotating Earth, in ECEF, km/s.
    pub fn v_ecef_km_s(&self) -> Vector3<f64> {
        frames::velocity_teme_to_ecef_km_s(self.gmst_rad, &self.r_teme_km, &self.v_teme_km_s)
    }

    /// WGS84 geodetic position.
    pub fn geodetic(&self) -> Geodetic {
        frames::ecef_to_geodetic(&self.r_ecef_km())
    }

    /// TEME to the paper's orbital frame: `v_orb = dcm * v_teme`; `None` when the position and the
    /// velocity are parallel (no orbit plane: never for an SGP4 state, possible for a state built
    /// by hand).
    pub fn dcm_teme_to_orb(&self) -> Option<Matrix3<f64>> {
        frames::dcm_inertial_to_orbital(&self.r_teme_km, &self.v_teme_km_s)
    }

    /// Rate of the orbital frame about Yo, |r x v| / r^2, rad/s.
    pub fn orbital_rate_rad_s(&self) -> f64 {
        frames::orbital_rate_rad_s(&self.r_teme_km, &self.v_teme_km_s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    #[test]
    fn a_state_without_an_orbit_plane_has_no_orbital_frame() {
        let state = OrbitState {
            epoch: Epoch::parse_iso8601("2017-08-19T00:00:00Z").unwrap(),
            r_teme_km: Vector3::new(7000.0, 0.0, 0.0),
            v_teme_km_s: Vector3::new(-7.5, 0.0, 0.0),
            gmst_rad: 0.0,
        };
        assert!(state.dcm_teme_to_orb().is_none());
        let circular = OrbitState {
            v_teme_km_s: Vector3::new(0.0, 7.5, 0.0),
            ..state
        };
        assert!(circular.dcm_teme_to_orb().is_some());
    }

    #[test]
    fn iss_state_is_plausible() {
        let file = TleFile::read(Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/fixtures/tle/iss-2017.tle"
        )))
        .unwrap();
        let t = Epoch::parse_iso8601("2017-10-02T12:02:27Z").unwrap();
        let orbit = Orbit::new(file.choose_for(&t).set).unwrap();
        let s = orbit.state_at(&t).unwrap();
        let g = s.geodetic();
        assert!((390.0..440.0).contains(&g.alt_km), "{}", g.alt_km);
        assert!(g.lat_gd_rad.to_degrees().abs() < 52.0);
        // Orbital rate of a 400 km orbit is about 1.13e-3 rad/s.
        assert!((s.orbital_rate_rad_s() - 1.13e-3).abs() < 2e-5);
    }
}
