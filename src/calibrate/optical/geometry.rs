//! What the optical sensors see along a pass, given the environment and an attitude: the Sun in body
//! axes, the lit fraction and the albedo irradiance on every photodiode.
//!
//! The albedo sources of a sample (the sunlit visible cells of the Earth) do not depend on the
//! sensor: they are computed once per sample and summed for every photodiode at once, in parallel over
//! the samples; the resulting table is what the fits, the baseline and the Sun direction reuse.
//!
//! # Frames
//! The albedo is evaluated in TEME for a uniform Earth (as the simulator does) and in ECEF for a
//! reflectivity map, whose latitudes and longitudes are Earth-fixed. Attitude convention: see
//! [`crate::frames`].

use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use rayon::prelude::*;

use super::albedo_map::ReflectivityMap;
use super::{OpticalError, Result};
use crate::environment::EnvironmentSample;
use crate::frames::dcm_of;
use crate::sensors::albedo::{AlbedoModel, AlbedoSettings, UniformAlbedo};
use crate::spacecraft::Photodiode;

/// The environment of one sample, as the optical calibration needs it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OpticalSample {
    /// Satellite position, TEME, km.
    pub r_teme_km: Vector3<f64>,
    /// Geocentric Sun position, TEME, km.
    pub r_sun_teme_km: Vector3<f64>,
    /// Unit vector from the satellite to the Sun, TEME.
    pub sun_teme_unit: Vector3<f64>,
    /// Illuminated fraction of the solar disk, 0 (umbra) to 1.
    pub illum: f64,
    /// TEME to orbital axes.
    pub dcm_teme_to_orb: Matrix3<f64>,
    /// TEME to Earth-fixed axes.
    pub dcm_teme_to_ecef: Matrix3<f64>,
}

impl From<&EnvironmentSample> for OpticalSample {
    fn from(s: &EnvironmentSample) -> Self {
        Self {
            r_teme_km: s.orbit.r_teme_km,
            r_sun_teme_km: s.r_sun_teme_km,
            sun_teme_unit: s.sun_teme_unit,
            illum: s.illum,
            dcm_teme_to_orb: s.dcm_teme_to_orb,
            dcm_teme_to_ecef: s.orbit.dcm_teme_to_ecef(),
        }
    }
}

impl From<&OpticalSample> for OpticalSample {
    fn from(s: &OpticalSample) -> Self {
        *s
    }
}

/// The Earth's reflectivity model used for the albedo regressor.
#[derive(Debug, Clone)]
pub enum EarthAlbedo {
    /// A uniform Lambertian sphere (evaluated in TEME).
    Uniform(AlbedoModel<UniformAlbedo>),
    /// A latitude-longitude reflectivity map (evaluated in ECEF).
    Map(AlbedoModel<ReflectivityMap>),
}

impl EarthAlbedo {
    /// A uniform albedo in [0, 1] on the given grid.
    pub fn uniform(albedo: f64, grid: AlbedoSettings) -> Result<Self> {
        let r = UniformAlbedo::new(albedo).map_err(|source| OpticalError::Albedo {
            index: None,
            source,
        })?;
        AlbedoModel::new(grid, r)
            .map(Self::Uniform)
            .map_err(|source| OpticalError::Albedo {
                index: None,
                source,
            })
    }

    /// A reflectivity map on the given grid.
    pub fn map(map: ReflectivityMap, grid: AlbedoSettings) -> Result<Self> {
        AlbedoModel::new(grid, map)
            .map(Self::Map)
            .map_err(|source| OpticalError::Albedo {
                index: None,
                source,
            })
    }

    /// Albedo irradiance (relative to E_sun) on each photodiode at one sample; `dcm_teme_to_body` is
    /// the attitude at that sample.
    fn irradiance(
        &self,
        s: &OpticalSample,
        dcm_teme_to_body: &Matrix3<f64>,
        photodiodes: &[Photodiode],
    ) -> std::result::Result<Vec<f64>, crate::sensors::albedo::AlbedoError> {
        let sun_geo_teme = s.r_sun_teme_km.normalize();
        let (sources, dcm_body_to_model) = match self {
            Self::Uniform(m) => (
                m.sources(&s.r_teme_km, &sun_geo_teme)?,
                dcm_teme_to_body.transpose(),
            ),
            Self::Map(m) => (
                m.sources(
                    &(s.dcm_teme_to_ecef * s.r_teme_km),
                    &(s.dcm_teme_to_ecef * sun_geo_teme),
                )?,
                s.dcm_teme_to_ecef * dcm_teme_to_body.transpose(),
            ),
        };
        Ok(photodiodes
            .iter()
            .map(|pd| {
                sources.irradiance_on(&(dcm_body_to_model * pd.normal_body), pd.half_angle_rad)
            })
            .collect())
    }
}

/// The per-sample geometry of a pass under one attitude history.
#[derive(Debug, Clone, PartialEq)]
pub struct PassGeometry {
    /// Unit vector to the Sun, body axes, per sample.
    pub sun_body_unit: Vec<Vector3<f64>>,
    /// Illuminated fraction per sample.
    pub illum: Vec<f64>,
    /// TEME to body axes per sample.
    pub dcm_teme_to_body: Vec<Matrix3<f64>>,
    /// Satellite position, TEME, km, per sample.
    pub r_teme_km: Vec<Vector3<f64>>,
    /// Albedo irradiance relative to E_sun, `[sample][photodiode]`.
    pub albedo_rel: Vec<Vec<f64>>,
}

impl PassGeometry {
    /// Builds the geometry; `q_orb_to_body` has one attitude per sample. The samples are
    /// [`OpticalSample`]s or anything one is taken from (an [`EnvironmentSample`]: a long pass's
    /// environment is not copied).
    pub fn new<S>(
        samples: &[S],
        q_orb_to_body: &[UnitQuaternion<f64>],
        photodiodes: &[Photodiode],
        albedo: &EarthAlbedo,
    ) -> Result<Self>
    where
        S: Sync,
        for<'s> OpticalSample: From<&'s S>,
    {
        if samples.len() != q_orb_to_body.len() {
            return Err(OpticalError::LengthMismatch {
                what: "attitude samples",
                expected: samples.len(),
                found: q_orb_to_body.len(),
            });
        }
        let n = samples.len();
        let mut geometry = Self {
            sun_body_unit: Vec::with_capacity(n),
            illum: Vec::with_capacity(n),
            dcm_teme_to_body: Vec::with_capacity(n),
            r_teme_km: Vec::with_capacity(n),
            albedo_rel: vec![],
        };
        // each sample taken once here and once for its albedo
        for (s, q) in samples.iter().zip(q_orb_to_body) {
            let s = OpticalSample::from(s);
            let dcm = dcm_of(q) * s.dcm_teme_to_orb;
            geometry.sun_body_unit.push(dcm * s.sun_teme_unit);
            geometry.illum.push(s.illum);
            geometry.r_teme_km.push(s.r_teme_km);
            geometry.dcm_teme_to_body.push(dcm);
        }
        geometry.albedo_rel = samples
            .par_iter()
            .zip(geometry.dcm_teme_to_body.par_iter())
            .enumerate()
            .map(|(k, (s, dcm))| {
                albedo
                    .irradiance(&OpticalSample::from(s), dcm, photodiodes)
                    .map_err(|source| OpticalError::Albedo {
                        index: Some(k),
                        source,
                    })
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(geometry)
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.illum.len()
    }

    /// True without samples.
    pub fn is_empty(&self) -> bool {
        self.illum.is_empty()
    }
}
