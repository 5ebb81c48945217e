//! Earth albedo: sunlight reflected by the Earth onto a flat sensor with a cosine response in a cone.
//!
//! The Earth is a Lambertian sphere of radius [`EARTH_RADIUS_KM`] with a reflectivity `a` that is
//! uniform ([`UniformAlbedo`], 0.3 by default) or given per surface point by any [`Reflectivity`]
//! (a closure works), so that a latitude-longitude map can be plugged in later. A surface element of
//! area dA at solar zenith angle z, seen from the satellite at emission angle e and distance d, gives
//! on a plate whose normal makes the angle phi with the element's direction
//!
//! ```text
//! dE / E_sun = a cos(z) cos(e) dA / (pi d^2) * cos(phi)        (phi inside the cone, cos(phi) > 0)
//! ```
//!
//! # Grid
//! Only the spherical cap visible from the satellite is gridded, so the cost does not depend on a
//! whole-Earth grid: `rings` rings of angular distance from the sub-satellite point times `sectors`
//! equal azimuth sectors about it. The ring boundaries are placed at equal steps of the nadir angle
//! eta seen from the satellite (0 to the Earth's angular radius asin(R/r)), so every ring spans the
//! same angle on the sensor's sky and the grid is finest, on the ground, near the limb where the
//! cap is foreshortened. For each cell the factor `cos(e) dA / d^2` integrates exactly to the cell's
//! solid angle `dOmega = (cos eta_lo - cos eta_hi) dAz` (the identity dOmega = cos(e) dA / d^2), so the
//! weight of a cell is `a cos(z) dOmega / pi` with `a cos(z)` at the cell centre.
//!
//! Per time sample [`AlbedoModel::sources`] computes, once for all sensors, the unit direction and the
//! weight of every sunlit visible cell; [`AlbedoSources::irradiance_on`] then sums `weight cos(phi)`
//! over the cells in a sensor's cone. The cone edge is smoothed over one cell width (a linear ramp of
//! the inside fraction), which makes the result continuous in the normal and halves the grid error.
//!
//! # Units
//! Positions in km; irradiance relative to the direct solar irradiance E_sun at the satellite (so a
//! plate facing the Sun gets 1.0 directly and the albedo adds [`AlbedoSources::irradiance_on`]).
//!
//! # Frames
//! Any Earth-centred frame: the satellite position, the Sun direction, the sensor normals and, for a
//! [`Reflectivity`] map, the surface unit vectors are all in the caller's one frame (use ECEF when the
//! map is Earth-fixed). The Sun is at infinity (parallel rays).
//!
//! # References
//! Paper section 2.2 (albedo adds up to 30 % of I0); Bhanderi, "Modeling Earth albedo for satellites
//! in Earth orbit", AIAA GNC 2005 (cell-sum form); Modest, "Radiative Heat Transfer", sphere-to-plate
//! view factor F = (R/r)^2 for a plate facing the centre.

use std::f64::consts::{FRAC_PI_2, PI, TAU};

use nalgebra::Vector3;
use thiserror::Error;

/// Radius of the spherical Earth of the albedo model (WGS84 equatorial radius), km.
pub const EARTH_RADIUS_KM: f64 = crate::frames::WGS84_A_KM;
/// Default uniform Earth albedo (global mean Bond albedo, about 0.3).
pub const DEFAULT_ALBEDO: f64 = 0.3;
/// The uniform model's own error, a fraction of the albedo it predicts (1 sigma): the real Earth's
/// reflectivity under the footprint runs from about 0.1 (open ocean) to 0.7 (ice, thick cloud).
pub const MODEL_ERROR_REL: f64 = 0.3;
/// Largest grid accepted by [`AlbedoSettings::validate`], cells.
pub const MAX_CELLS: usize = 4_000_000;

/// Errors of this module.
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum AlbedoError {
    /// The grid has too few rings or sectors, or too many cells.
    #[error(
        "albedo grid of {rings} rings x {sectors} sectors is invalid (need rings >= 1, sectors >= 3, at most {MAX_CELLS} cells)"
    )]
    Grid {
        /// Rings asked for.
        rings: usize,
        /// Sectors asked for.
        sectors: usize,
    },
    /// A uniform albedo outside [0, 1].
    #[error("albedo {value} is outside [0, 1]")]
    Albedo {
        /// The value given.
        value: f64,
    },
    /// The satellite is not above the Earth's surface (or its position is not finite).
    #[error(
        "satellite at {r_km} km from the centre is not above the Earth (radius {EARTH_RADIUS_KM} km)"
    )]
    InsideEarth {
        /// Distance from the Earth's centre, km.
        r_km: f64,
    },
    /// The Sun direction is zero or not finite.
    #[error("Sun direction has norm {norm}, expected a finite non-zero vector")]
    SunDirection {
        /// Its norm.
        norm: f64,
    },
}

/// Result alias of this module.
pub type Result<T> = std::result::Result<T, AlbedoError>;

/// Resolution of the visible-cap grid.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct AlbedoSettings {
    /// Rings of nadir angle from the sub-satellite point to the limb. Default 24.
    pub rings: usize,
    /// Azimuth sectors about the sub-satellite point. Default 48.
    pub sectors: usize,
}

impl Default for AlbedoSettings {
    /// 24 rings x 48 sectors (1152 cells): within 1 % of a 400 x 800 grid (see the tests).
    fn default() -> Self {
        Self {
            rings: 24,
            sectors: 48,
        }
    }
}

impl AlbedoSettings {
    /// Checks that the grid is usable: at least 1 ring, 3 sectors, at most [`MAX_CELLS`] cells.
    pub fn validate(&self) -> Result<()> {
        let cells = self.rings.saturating_mul(self.sectors);
        if self.rings == 0 || self.sectors < 3 || cells > MAX_CELLS {
            return Err(AlbedoError::Grid {
                rings: self.rings,
                sectors: self.sectors,
            });
        }
        Ok(())
    }
}

/// Reflectivity of the Earth's surface at a point.
pub trait Reflectivity {
    /// Albedo at the geocentric unit vector `surface_unit` (in the caller's Earth-centred frame).
    /// Values outside [0, 1] are clamped by the model; NaN counts as 0.
    fn albedo_at(&self, surface_unit: &Vector3<f64>) -> f64;
}

/// The same albedo everywhere.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UniformAlbedo(f64);

impl UniformAlbedo {
    /// A uniform albedo in [0, 1].
    pub fn new(albedo: f64) -> Result<Self> {
        if (0.0..=1.0).contains(&albedo) {
            Ok(Self(albedo))
        } else {
            Err(AlbedoError::Albedo { value: albedo })
        }
    }

    /// The albedo value.
    pub fn value(&self) -> f64 {
        self.0
    }
}

impl Default for UniformAlbedo {
    fn default() -> Self {
        Self(DEFAULT_ALBEDO)
    }
}

impl Reflectivity for UniformAlbedo {
    fn albedo_at(&self, _surface_unit: &Vector3<f64>) -> f64 {
        self.0
    }
}

impl<F: Fn(&Vector3<f64>) -> f64> Reflectivity for F {
    fn albedo_at(&self, surface_unit: &Vector3<f64>) -> f64 {
        self(surface_unit)
    }
}

/// The albedo model: a reflectivity and a grid, with the per-sector trigonometry precomputed.
#[derive(Debug, Clone)]
pub struct AlbedoModel<R: Reflectivity = UniformAlbedo> {
    settings: AlbedoSettings,
    reflectivity: R,
    /// (cos, sin) of each sector's central azimuth.
    sector_cos_sin: Vec<(f64, f64)>,
}

/// One ring of the visible cap seen from the satellite: the cells of one band of nadir angle
/// `eta`, the sunlit ones among them kept.
#[derive(Debug, Clone, PartialEq)]
struct Ring {
    /// sin and cos of the nadir angle of the ring's centre line.
    sin_eta: f64,
    cos_eta: f64,
    /// Angular size of its cells seen from the satellite, sqrt(dOmega), rad.
    size_rad: f64,
    /// Its sunlit cells, a range of [`AlbedoSources`]'s cell arrays.
    cells: std::ops::Range<usize>,
    /// Over its sunlit cells: the sums of `weight`, `weight cos(az)` and `weight sin(az)`.
    sums: [f64; 3],
}

/// The sunlit visible cells of one time sample, ready to be summed for any number of sensors.
///
/// A cell of ring `eta` at azimuth `az` lies in the direction `h(az) sin(eta) - up cos(eta)`
/// from the satellite, `h(az) = e1 cos(az) + e2 sin(az)` horizontal, so a sensor normal `n` makes
/// with it `cos(phi) = sin(eta) (a cos(az) + b sin(az)) - cos(eta) u` with `a = n.e1`, `b = n.e2`,
/// `u = n.up`: over a ring it runs between `-sin(eta) rho - cos(eta) u` and
/// `sin(eta) rho - cos(eta) u`, `rho = sqrt(a^2 + b^2)`. A ring wholly outside the sensor's
/// cone adds nothing and one wholly inside adds `sum weight cos(phi)`, which its three sums give
/// at once; only the rings the cone's edge crosses are summed cell by cell.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct AlbedoSources {
    /// The local vertical (unit, from the Earth's centre to the satellite) and two horizontals.
    up: Vector3<f64>,
    e1: Vector3<f64>,
    e2: Vector3<f64>,
    rings: Vec<Ring>,
    /// Per sunlit cell: cos and sin of its azimuth, and its irradiance on a plate facing it,
    /// relative to E_sun, `a cos(z) dOmega / pi`.
    cos_az: Vec<f64>,
    sin_az: Vec<f64>,
    weight: Vec<f64>,
}

impl AlbedoModel<UniformAlbedo> {
    /// A uniform-albedo model with the default grid.
    pub fn uniform(albedo: f64) -> Result<Self> {
        Self::new(AlbedoSettings::default(), UniformAlbedo::new(albedo)?)
    }
}

impl<R: Reflectivity> AlbedoModel<R> {
    /// A model with the given grid and reflectivity.
    pub fn new(settings: AlbedoSettings, reflectivity: R) -> Result<Self> {
        settings.validate()?;
        let d_az = TAU / settings.sectors as f64;
        let sector_cos_sin = (0..settings.sectors)
            .map(|k| {
                let (s, c) = ((k as f64 + 0.5) * d_az).sin_cos();
                (c, s)
            })
            .collect();
        Ok(Self {
            settings,
            reflectivity,
            sector_cos_sin,
        })
    }

    /// The grid settings.
    pub fn settings(&self) -> AlbedoSettings {
        self.settings
    }

    /// The sunlit visible cells for a satellite at `r_sat_km` with the Sun along `sun_unit` (both in one
    /// Earth-centred frame; `sun_unit` is normalised here).
    pub fn sources(
        &self,
        r_sat_km: &Vector3<f64>,
        sun_unit: &Vector3<f64>,
    ) -> Result<AlbedoSources> {
        let norm = sun_unit.norm();
        if !(norm.is_finite() && norm > 0.0) {
            return Err(AlbedoError::SunDirection { norm });
        }
        let sun = sun_unit / norm;
        self.cells_with(r_sat_km, Some(&sun), |surface_unit| {
            self.reflectivity.albedo_at(surface_unit).clamp(0.0, 1.0)
        })
    }

    /// Reference case: every visible cell glows as a Lambertian emitter of exitance `exitance_rel`
    /// (relative to E_sun), whatever the Sun. A plate facing the Earth's centre with a full hemisphere
    /// then gets `exitance_rel (R / r)^2` (the sphere-to-plate view factor).
    pub fn sources_self_luminous(
        &self,
        r_sat_km: &Vector3<f64>,
        exitance_rel: f64,
    ) -> Result<AlbedoSources> {
        self.cells_with(r_sat_km, None, |_| exitance_rel)
    }

    /// Builds the cells whose brightness is positive: `a cos(z)` with `a` from `albedo` and `z`
    /// the solar zenith angle of the cell under the Sun `sun_unit`, or `albedo` alone (an
    /// exitance) without a Sun. `cos(z)` comes from the cell's ring and azimuth (a cell centre
    /// is `up cos(theta) + h(az) sin(theta)`), so that a dark cell costs four products.
    fn cells_with<F: Fn(&Vector3<f64>) -> f64>(
        &self,
        r_sat_km: &Vector3<f64>,
        sun_unit: Option<&Vector3<f64>>,
        albedo: F,
    ) -> Result<AlbedoSources> {
        let r_km = r_sat_km.norm();
        if !(r_km > EARTH_RADIUS_KM && r_km.is_finite()) {
            return Err(AlbedoError::InsideEarth { r_km });
        }
        let up = r_sat_km / r_km;
        let (e1, e2) = perpendicular_basis(&up);
        // the Sun along the vertical and the two horizontals
        let sun_along = sun_unit.map_or([0.0; 3], |s| [s.dot(&up), s.dot(&e1), s.dot(&e2)]);
        let eta_max_rad = (EARTH_RADIUS_KM / r_km).asin();
        let d_eta = eta_max_rad / self.settings.rings as f64;
        let d_az = TAU / self.settings.sectors as f64;
        let capacity = self.settings.rings * self.settings.sectors;
        let mut out = AlbedoSources {
            up,
            e1,
            e2,
            rings: Vec::with_capacity(self.settings.rings),
            cos_az: Vec::with_capacity(capacity),
            sin_az: Vec::with_capacity(capacity),
            weight: Vec::with_capacity(capacity),
        };
        for j in 0..self.settings.rings {
            let (eta_lo, eta_hi) = (j as f64 * d_eta, (j + 1) as f64 * d_eta);
            let d_omega_sr = (eta_lo.cos() - eta_hi.cos()) * d_az;
            let (sin_eta, cos_eta) = (0.5 * (eta_lo + eta_hi)).sin_cos();
            let ring = RingGeometry::new(r_km, sin_eta, cos_eta);
            let first = out.weight.len();
            let mut sums = [0.0; 3];
            let vertical = sun_along[0] * ring.cos_theta;
            for &(c, s) in &self.sector_cos_sin {
                let cos_zenith = match sun_unit {
                    Some(_) => vertical + ring.sin_theta * (c * sun_along[1] + s * sun_along[2]),
                    None => 1.0,
                };
                if cos_zenith <= 0.0 {
                    continue;
                }
                let surface_unit = up * ring.cos_theta + (e1 * c + e2 * s) * ring.sin_theta;
                let b = albedo(&surface_unit) * cos_zenith;
                if b > 0.0 {
                    let weight = b * d_omega_sr / PI;
                    out.cos_az.push(c);
                    out.sin_az.push(s);
                    out.weight.push(weight);
                    sums[0] += weight;
                    sums[1] += weight * c;
                    sums[2] += weight * s;
                }
            }
            if out.weight.len() > first {
                out.rings.push(Ring {
                    sin_eta,
                    cos_eta,
                    size_rad: d_omega_sr.sqrt(),
                    cells: first..out.weight.len(),
                    sums,
                });
            }
        }
        Ok(out)
    }
}

/// Where the line of sight at nadir angle eta meets the sphere, as a geocentric angle theta from the
/// sub-satellite point: distance d = r cos(eta) - sqrt(R^2 - r^2 sin^2(eta)), point = (r - d cos eta) up
/// + d sin(eta) h.
struct RingGeometry {
    cos_theta: f64,
    sin_theta: f64,
}

impl RingGeometry {
    fn new(r_km: f64, sin_eta: f64, cos_eta: f64) -> Self {
        let rr = EARTH_RADIUS_KM;
        let d_km = r_km * cos_eta - (rr * rr - r_km * r_km * sin_eta * sin_eta).max(0.0).sqrt();
        Self {
            cos_theta: (r_km - d_km * cos_eta) / rr,
            sin_theta: d_km * sin_eta / rr,
        }
    }
}

/// Two unit vectors completing `up` to a right-handed orthonormal triad.
fn perpendicular_basis(up: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let helper = if up.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let e1 = up.cross(&helper).normalize();
    (e1, up.cross(&e1))
}

impl AlbedoSources {
    /// Albedo irradiance on a plate with unit normal `normal_unit` (same frame as the model's inputs,
    /// normalised here) and a cosine response inside a cone of `half_angle_rad`, relative to E_sun.
    /// Zero for a zero or non-finite normal or a non-positive half angle.
    pub fn irradiance_on(&self, normal_unit: &Vector3<f64>, half_angle_rad: f64) -> f64 {
        let Some(n) = normal_unit.try_normalize(0.0) else {
            return 0.0;
        };
        if half_angle_rad.is_nan() || half_angle_rad <= 0.0 {
            return 0.0;
        }
        let (a, b, u) = (n.dot(&self.e1), n.dot(&self.e2), n.dot(&self.up));
        let rho = a.hypot(b);
        let (sin_h, cos_h) = half_angle_rad.min(FRAC_PI_2).sin_cos();
        let cone = half_angle_rad < FRAC_PI_2;
        let mut sum = 0.0;
        for ring in &self.rings {
            let centre = -ring.cos_eta * u;
            let (lowest, highest) = (centre - ring.sin_eta * rho, centre + ring.sin_eta * rho);
            // A cell's inside fraction of the cone: 1/2 + (half angle - phi) / cell size, with
            // half - phi ~ (cos phi - cos h) / sin h; 1 for the hemisphere.
            let ramp = if cone { sin_h * ring.size_rad } else { 0.0 };
            let (outside, inside) = if cone {
                ((cos_h - 0.5 * ramp).max(0.0), cos_h + 0.5 * ramp)
            } else {
                (0.0, 0.0)
            };
            if highest <= outside {
                continue;
            }
            if lowest >= inside {
                let [w, wc, ws] = ring.sums;
                sum += ring.sin_eta * (a * wc + b * ws) + centre * w;
                continue;
            }
            let cells = ring.cells.clone();
            for ((&c, &s), &w) in self.cos_az[cells.clone()]
                .iter()
                .zip(&self.sin_az[cells.clone()])
                .zip(&self.weight[cells])
            {
                let cos_phi = ring.sin_eta * (a * c + b * s) + centre;
                if cos_phi > 0.0 {
                    let fraction = if cone {
                        (0.5 + (cos_phi - cos_h) / ramp).clamp(0.0, 1.0)
                    } else {
                        1.0
                    };
                    sum += w * cos_phi * fraction;
                }
            }
        }
        sum
    }

    /// Number of sunlit visible cells.
    pub fn len(&self) -> usize {
        self.weight.len()
    }

    /// True when no visible cell is sunlit.
    pub fn is_empty(&self) -> bool {
        self.weight.is_empty()
    }
}

#[cfg(test)]
#[path = "albedo_tests.rs"]
mod tests;
