//! A non-uniform Earth for the simulator: reflectivity in latitude bands, so that simulated passes
//! can be made with an albedo that differs from the calibration's uniform Lambertian Earth.
//!
//! A simple analytic stand-in for the zonal mean of the Earth's albedo (cloudy tropics, clear
//! subtropical oceans, storm-track clouds, ice and cloud towards the poles), symmetric about the
//! equator, constant inside each band (a step at each band edge):
//!
//! | geocentric latitude, abs | shape value | what it stands for |
//! | --- | --- | --- |
//! | 0 .. 10 deg | 0.30 | the equatorial cloud band (ITCZ) |
//! | 10 .. 35 deg | 0.14 | clear subtropical oceans |
//! | 35 .. 60 deg | 0.40 | mid-latitude storm-track clouds |
//! | 60 .. 90 deg | 0.65 | sea ice, snow, polar cloud |
//!
//! The values are scaled so that their area-weighted mean over the sphere equals the requested
//! global mean albedo (then clamped to [0, 1]): with 0.3 the bands are 0.29, 0.13, 0.38, 0.62.
//!
//! # Frames
//! The surface unit vector in any Earth-centred frame whose z axis is the Earth's rotation axis
//! (TEME and ECEF both: latitude does not depend on the Earth's rotation angle).
//!
//! # References
//! The zonal pattern as in Bhanderi, "Modeling Earth albedo for satellites in Earth orbit", AIAA GNC
//! 2005 (TOMS reflectivity maps: bright poles and tropics, darker subtropics); values rounded, not
//! fitted to a data set.

use nalgebra::Vector3;

use super::albedo::Reflectivity;

/// Upper edges of the bands, abs geocentric latitude, deg, and the shape value of each band.
const BANDS: [(f64, f64); 4] = [(10.0, 0.30), (35.0, 0.14), (60.0, 0.40), (90.0, 0.65)];

/// Reflectivity constant in latitude bands (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LatitudeBands {
    /// Albedo of each band of [`BANDS`], after scaling.
    values: [f64; 4],
}

impl LatitudeBands {
    /// The bands scaled to the area-weighted global mean `mean_albedo` (each then clamped to
    /// [0, 1]; a negative or NaN mean gives a black Earth).
    pub fn with_mean(mean_albedo: f64) -> Self {
        let scale = if mean_albedo > 0.0 {
            mean_albedo / shape_mean()
        } else {
            0.0
        };
        Self {
            values: BANDS.map(|(_, v)| (v * scale).clamp(0.0, 1.0)),
        }
    }

    /// The albedo of each band, equator to pole.
    pub fn values(&self) -> [f64; 4] {
        self.values
    }
}

/// Area-weighted mean of the shape values: band (a, b) covers sin(b) - sin(a) of a hemisphere.
fn shape_mean() -> f64 {
    let mut lo = 0f64;
    let mut sum = 0.0;
    for (hi, v) in BANDS {
        sum += v * (hi.to_radians().sin() - lo.to_radians().sin());
        lo = hi;
    }
    sum
}

impl Reflectivity for LatitudeBands {
    fn albedo_at(&self, surface_unit: &Vector3<f64>) -> f64 {
        let norm = surface_unit.norm();
        if !(norm > 0.0 && norm.is_finite()) {
            return 0.0;
        }
        let lat_deg = (surface_unit.z / norm)
            .clamp(-1.0, 1.0)
            .asin()
            .abs()
            .to_degrees();
        BANDS
            .iter()
            .zip(self.values)
            .find(|((hi, _), _)| lat_deg < *hi)
            .map_or(self.values[3], |(_, v)| v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_area_weighted_mean_is_the_one_asked_for() {
        let b = LatitudeBands::with_mean(0.3);
        // Mean over the sphere by quadrature in sin(latitude) (uniform in area).
        let n = 200_000;
        let mean: f64 = (0..n)
            .map(|i| {
                let z = -1.0 + 2.0 * (f64::from(i) + 0.5) / f64::from(n);
                b.albedo_at(&Vector3::new((1.0 - z * z).sqrt(), 0.0, z))
            })
            .sum::<f64>()
            / f64::from(n);
        assert!((mean - 0.3).abs() < 1e-4, "{mean}");
    }

    #[test]
    fn poles_are_brighter_than_subtropical_oceans_and_the_map_is_symmetric() {
        let b = LatitudeBands::with_mean(0.3);
        let at = |lat_deg: f64| {
            let l = f64::to_radians(lat_deg);
            b.albedo_at(&Vector3::new(l.cos(), 0.0, l.sin()))
        };
        assert!(at(75.0) > 2.0 * at(20.0));
        assert!((at(-45.0) - at(45.0)).abs() < 1e-12);
        assert!((at(5.0) - b.values()[0]).abs() < 1e-12);
        assert!(at(90.0) <= 1.0);
        assert!(
            LatitudeBands::with_mean(-1.0)
                .albedo_at(&Vector3::z())
                .abs()
                < 1e-12
        );
    }
}
