//! The environment along the orbit: position, geomagnetic field and Sun, sample by sample.
//!
//! This is the one place where the orbit, the field and the Sun are put together; the `env`
//! command, the simulator and the estimators all read their environment from here.
//!
//! # Frames and units
//! See [`crate::frames`]. Field in nT; positions in km; the Sun direction is the unit vector from the
//! satellite (not the Earth's centre) to the Sun, in TEME.

use std::cell::RefCell;

use nalgebra::{Matrix3, Vector3};
use thiserror::Error;

use crate::frames::Geodetic;
use crate::geomag::{FieldCoefficients, GeomagError, IgrfModel};
use crate::orbit::{Orbit, OrbitError, OrbitState};
use crate::sun;
use crate::time::Epoch;

/// How far (decimal years) a sample may be from the epoch of the cached field coefficients before
/// they are interpolated again: 1e-4 yr (53 min) moves the field by under 0.02 nT of secular variation.
pub const COEFFICIENT_REFRESH_YR: f64 = 1e-4;

/// Errors of this module: those of the orbit and field models it combines.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum EnvironmentError {
    /// The orbit could not be propagated.
    #[error(transparent)]
    Orbit(#[from] OrbitError),
    /// The field could not be evaluated.
    #[error(transparent)]
    Geomag(#[from] GeomagError),
    /// An orbit state without an orbit plane (position and velocity parallel).
    #[error("the orbit state at {epoch} has parallel position and velocity: no orbital frame")]
    NoOrbitPlane {
        /// When.
        epoch: Epoch,
    },
    /// A time grid that cannot be sampled.
    #[error("cannot sample {what}")]
    Grid {
        /// What is wrong with the grid.
        what: String,
    },
}

/// Result alias of this module.
pub type Result<T> = std::result::Result<T, EnvironmentError>;

/// Everything about the environment at one time.
#[derive(Debug, Clone, PartialEq)]
pub struct EnvironmentSample {
    /// Orbit state (TEME position, velocity, GMST).
    pub orbit: OrbitState,
    /// Field in TEME, nT.
    pub b_teme_nt: Vector3<f64>,
    /// Field in the orbital frame, nT.
    pub b_orb_nt: Vector3<f64>,
    /// TEME to orbital frame rotation.
    pub dcm_teme_to_orb: Matrix3<f64>,
    /// Rate of the orbital frame about Yo, rad/s.
    pub w_orb_rad_s: f64,
    /// Geocentric Sun position, TEME, km.
    pub r_sun_teme_km: Vector3<f64>,
    /// Unit vector from the satellite to the Sun, TEME.
    pub sun_teme_unit: Vector3<f64>,
    /// Illuminated fraction of the solar disk, 0 (umbra) to 1.
    pub illum: f64,
}

/// Where the satellite is over the Earth and the field there in local axes: what the `env` command
/// writes beside an [`EnvironmentSample`] (a pass does not hold it per sample).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalField {
    /// WGS84 geodetic position.
    pub geodetic: Geodetic,
    /// Field in local north, east, down, nT.
    pub b_ned_nt: Vector3<f64>,
}

/// Evaluates the environment of one orbit in one field model.
pub struct EnvironmentModel<'a> {
    orbit: &'a Orbit,
    igrf: &'a IgrfModel,
    cache: RefCell<Option<FieldCoefficients>>,
}

impl<'a> EnvironmentModel<'a> {
    /// Combines an orbit with a field model.
    pub fn new(orbit: &'a Orbit, igrf: &'a IgrfModel) -> Self {
        Self {
            orbit,
            igrf,
            cache: RefCell::new(None),
        }
    }

    /// The environment at one time.
    pub fn sample(&self, epoch: &Epoch) -> Result<EnvironmentSample> {
        Ok(self.sample_with_local(epoch)?.0)
    }

    /// [`Self::sample`] with the geodetic position and the field in local axes.
    pub fn sample_with_local(&self, epoch: &Epoch) -> Result<(EnvironmentSample, LocalField)> {
        let orbit = self.orbit.state_at(epoch)?;
        let geodetic = orbit.geodetic();
        let year = epoch.decimal_year();
        let mut cache = self.cache.borrow_mut();
        let stale = cache
            .as_ref()
            .is_none_or(|c| (c.year() - year).abs() > COEFFICIENT_REFRESH_YR);
        if stale {
            *cache = Some(self.igrf.at_decimal_year(year)?);
        }
        let coefficients = cache.as_ref().expect("filled above");
        let b_ned_nt = coefficients.field_ned_nt(&geodetic)?;
        let dcm_ecef_to_ned = crate::frames::dcm_ecef_to_ned(geodetic.lat_gd_rad, geodetic.lon_rad);
        let b_teme_nt =
            orbit.dcm_teme_to_ecef().transpose() * (dcm_ecef_to_ned.transpose() * b_ned_nt);
        let dcm_teme_to_orb = orbit
            .dcm_teme_to_orb()
            .ok_or(EnvironmentError::NoOrbitPlane { epoch: *epoch })?;
        let r_sun_teme_km = sun::sun_position_teme_km(epoch);
        let sample = EnvironmentSample {
            b_teme_nt,
            b_orb_nt: dcm_teme_to_orb * b_teme_nt,
            dcm_teme_to_orb,
            w_orb_rad_s: orbit.orbital_rate_rad_s(),
            sun_teme_unit: (r_sun_teme_km - orbit.r_teme_km).normalize(),
            illum: sun::illuminated_fraction(&orbit.r_teme_km, &r_sun_teme_km),
            r_sun_teme_km,
            orbit,
        };
        Ok((sample, LocalField { geodetic, b_ned_nt }))
    }

    /// Samples every `step_s` seconds from `start` for `duration_s` seconds (both ends included when
    /// the duration is a whole number of steps).
    pub fn series(
        &self,
        start: &Epoch,
        duration_s: f64,
        step_s: f64,
    ) -> Result<Vec<EnvironmentSample>> {
        time_grid(start, duration_s, step_s)?
            .iter()
            .map(|t| self.sample(t))
            .collect()
    }

    /// [`Self::series`] with each sample's geodetic position and field in local axes.
    pub fn series_with_local(
        &self,
        start: &Epoch,
        duration_s: f64,
        step_s: f64,
    ) -> Result<Vec<(EnvironmentSample, LocalField)>> {
        time_grid(start, duration_s, step_s)?
            .iter()
            .map(|t| self.sample_with_local(t))
            .collect()
    }
}

/// Times `start + k step_s` for k = 0.. while within `duration_s` (plus a nanosecond of slack).
pub fn time_grid(start: &Epoch, duration_s: f64, step_s: f64) -> Result<Vec<Epoch>> {
    let step_ok = step_s > 0.0 && step_s.is_finite();
    let duration_ok = duration_s >= 0.0 && duration_s.is_finite();
    if !step_ok || !duration_ok {
        return Err(EnvironmentError::Grid {
            what: format!("a duration of {duration_s} s in steps of {step_s} s"),
        });
    }
    let n = (duration_s / step_s + 1e-9).floor() as usize + 1;
    if n > 50_000_000 {
        return Err(EnvironmentError::Grid {
            what: format!("{n} samples (more than 5e7)"),
        });
    }
    (0..n)
        .map(|k| start.add_seconds(k as f64 * step_s))
        .collect::<std::result::Result<_, _>>()
        .map_err(|e| EnvironmentError::Grid {
            what: e.to_string(),
        })
}

/// Kind of a shadow boundary crossing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ShadowEvent {
    /// Entering the penumbra from full Sun.
    PenumbraEntry,
    /// Entering the umbra from the penumbra.
    UmbraEntry,
    /// Leaving the umbra into the penumbra.
    UmbraExit,
    /// Leaving the penumbra into full Sun.
    PenumbraExit,
}

impl ShadowEvent {
    /// The snake_case name used in files.
    pub fn name(&self) -> &'static str {
        match self {
            Self::PenumbraEntry => "penumbra_entry",
            Self::UmbraEntry => "umbra_entry",
            Self::UmbraExit => "umbra_exit",
            Self::PenumbraExit => "penumbra_exit",
        }
    }
}

/// Finds the shadow boundary crossings between `start` and `start + duration_s`, bracketing on a
/// `step_s` grid (keep it under a minute: the penumbra lasts about 9 s, the umbra half an hour) and
/// bisecting each bracket to 1 ms.
pub fn shadow_events(
    orbit: &Orbit,
    start: &Epoch,
    duration_s: f64,
    step_s: f64,
) -> Result<Vec<(ShadowEvent, Epoch)>> {
    // Signed distances to the two boundaries: c - (a + b) (penumbra) and c - (b - a) (umbra).
    let boundary = |t: &Epoch, umbra: bool| -> Result<f64> {
        let s = orbit.state_at(t)?;
        let (a, b, c) = sun::shadow_geometry(&s.r_teme_km, &sun::sun_position_teme_km(t));
        Ok(if umbra { c - (b - a) } else { c - (a + b) })
    };
    let grid = time_grid(start, duration_s, step_s)?;
    let mut events = Vec::new();
    for umbra in [false, true] {
        let values = grid
            .iter()
            .map(|t| boundary(t, umbra))
            .collect::<Result<Vec<_>>>()?;
        for k in 1..grid.len() {
            if (values[k - 1] > 0.0) == (values[k] > 0.0) {
                continue;
            }
            let entering = values[k - 1] > 0.0;
            let (mut lo, mut hi) = (0.0, grid[k].seconds_since(&grid[k - 1]));
            while hi - lo > 1e-3 {
                let mid = 0.5 * (lo + hi);
                let v = boundary(
                    &grid[k - 1]
                        .add_seconds(mid)
                        .map_err(|e| EnvironmentError::Grid {
                            what: e.to_string(),
                        })?,
                    umbra,
                )?;
                if (v > 0.0) == entering {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            let kind = match (umbra, entering) {
                (false, true) => ShadowEvent::PenumbraEntry,
                (true, true) => ShadowEvent::UmbraEntry,
                (true, false) => ShadowEvent::UmbraExit,
                (false, false) => ShadowEvent::PenumbraExit,
            };
            let t =
                grid[k - 1]
                    .add_seconds(0.5 * (lo + hi))
                    .map_err(|e| EnvironmentError::Grid {
                        what: e.to_string(),
                    })?;
            events.push((kind, t));
        }
    }
    events.sort_by_key(|(_, t)| *t);
    Ok(events)
}
