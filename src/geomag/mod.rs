//! The geomagnetic field: IGRF-14 spherical-harmonic synthesis with secular variation.
//!
//! The model's Gauss coefficients are read from a `.shc` file into an [`IgrfModel`] that callers
//! hold and pass by reference; [`IgrfModel::igrf14`] parses the copy of the official IGRF-14 file that
//! ships in this repository (`src/geomag/igrf14.shc`, its header names the source).
//!
//! # Units
//! Field in nT; radius in km; angles in radians.
//!
//! # Frames
//! Synthesis is in geocentric spherical components (B_r, B_theta, B_phi); [`FieldCoefficients`] also
//! gives the field in ECEF and in geodetic NED, and callers rotate ECEF into TEME or orbital axes with
//! [`crate::frames`].
//!
//! # Time
//! Coefficients are interpolated linearly in decimal year ([`Epoch::decimal_year`]) between the
//! file's epochs (IGRF-14: every 5 years from 1900 to 2025, and 2030 from the 2025-2030 secular
//! variation). Dates outside the file's range are refused.
//!
//! # References
//! Alken et al., "International Geomagnetic Reference Field: the thirteenth generation", Earth Planets
//! Space 73:49 (2021); IAGA Working Group V-MOD, IGRF-14 (2024), doi:10.5281/zenodo.14012302; Winch et
//! al., "Geomagnetism and Schmidt quasi-normalization", Geophys. J. Int. 160 (2005).

mod shc;
mod synthesis;

use std::path::{Path, PathBuf};

use thiserror::Error;

use crate::time::Epoch;
pub use synthesis::FieldCoefficients;

/// IGRF reference radius, km.
pub const IGRF_REFERENCE_RADIUS_KM: f64 = 6371.2;
/// Lowest geodetic height accepted, km (positions deeper are refused as below the surface).
pub const MIN_ALT_KM: f64 = -1.0;
/// Smallest geocentric radius accepted, km: the WGS84 polar radius less 1 km.
pub const MIN_RADIUS_KM: f64 = 6356.752 - 1.0;

/// The official IGRF-14 coefficient file, as shipped in this repository.
const IGRF14_SHC: &str = include_str!("igrf14.shc");

/// Errors of this module.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum GeomagError {
    /// A coefficient file could not be read.
    #[error("{}: cannot read: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A coefficient file is malformed.
    #[error("{}:{line}: {reason}", path.display())]
    Shc {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        reason: String,
    },
    /// The date is outside the model's validity.
    #[error("{model} is valid from {min_year} to {max_year}; {year:.3} is outside")]
    OutsideValidity {
        /// Model name.
        model: String,
        /// The date asked for, decimal year.
        year: f64,
        /// First valid year.
        min_year: f64,
        /// Last valid year.
        max_year: f64,
    },
    /// The position is below the Earth's surface.
    #[error("position {what} is below the Earth's surface")]
    BelowSurface {
        /// The offending coordinate, with its unit.
        what: String,
    },
}

/// Result alias of this module.
pub type Result<T> = std::result::Result<T, GeomagError>;

/// A spherical-harmonic main-field model: Gauss coefficients at a series of epochs.
#[derive(Debug, Clone)]
pub struct IgrfModel {
    /// Model name, for messages.
    pub name: String,
    /// Highest degree in the file.
    pub n_max: usize,
    /// Epochs of the coefficient columns, decimal years, increasing.
    pub epochs_yr: Vec<f64>,
    /// Per epoch, g_n^m packed at index n(n+1)/2 + m (index 0, n = 0, unused).
    g_nt: Vec<Vec<f64>>,
    /// Per epoch, h_n^m, packed as `g_nt`.
    h_nt: Vec<Vec<f64>>,
}

impl IgrfModel {
    /// IGRF-14 (1900 to 2030), parsed from the file shipped in this repository.
    pub fn igrf14() -> Result<Self> {
        Self::from_shc_str(IGRF14_SHC, Path::new("src/geomag/igrf14.shc"), "IGRF-14")
    }

    /// Reads a model from a `.shc` file.
    pub fn read_shc(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|source| GeomagError::Io {
            path: path.to_owned(),
            source,
        })?;
        let name = path
            .file_stem()
            .map_or_else(|| "model".to_owned(), |s| s.to_string_lossy().into_owned());
        Self::from_shc_str(&text, path, &name)
    }

    /// Parses `.shc` text; `path` names the source in errors.
    pub fn from_shc_str(text: &str, path: &Path, name: &str) -> Result<Self> {
        let parsed = shc::parse(text, path)?;
        Ok(Self {
            name: name.to_owned(),
            n_max: parsed.n_max,
            epochs_yr: parsed.epochs_yr,
            g_nt: parsed.g_nt,
            h_nt: parsed.h_nt,
        })
    }

    /// First and last valid decimal year.
    pub fn validity_yr(&self) -> (f64, f64) {
        (self.epochs_yr[0], self.epochs_yr[self.epochs_yr.len() - 1])
    }

    /// Coefficients interpolated to an epoch.
    pub fn at(&self, epoch: &Epoch) -> Result<FieldCoefficients> {
        self.at_decimal_year(epoch.decimal_year())
    }

    /// Coefficients interpolated linearly to a decimal year.
    pub fn at_decimal_year(&self, year: f64) -> Result<FieldCoefficients> {
        let (min_year, max_year) = self.validity_yr();
        if !(min_year..=max_year).contains(&year) {
            return Err(GeomagError::OutsideValidity {
                model: self.name.clone(),
                year,
                min_year,
                max_year,
            });
        }
        let i = self
            .epochs_yr
            .windows(2)
            .position(|w| year <= w[1])
            .unwrap_or(0);
        let (t0, t1) = (self.epochs_yr[i], self.epochs_yr[i + 1]);
        let f = (year - t0) / (t1 - t0);
        let lerp = |a: &[f64], b: &[f64]| {
            a.iter()
                .zip(b)
                .map(|(x, y)| x + f * (y - x))
                .collect::<Vec<_>>()
        };
        Ok(FieldCoefficients::new(
            year,
            self.n_max,
            lerp(&self.g_nt[i], &self.g_nt[i + 1]),
            lerp(&self.h_nt[i], &self.h_nt[i + 1]),
        ))
    }
}

/// Packed index of (n, m) in the coefficient and Legendre tables.
pub(crate) fn nm_index(n: usize, m: usize) -> usize {
    n * (n + 1) / 2 + m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn igrf14_loads_and_refuses_dates_outside() {
        let model = IgrfModel::igrf14().unwrap();
        assert_eq!(model.n_max, 13);
        assert_eq!(model.validity_yr(), (1900.0, 2030.0));
        assert!(matches!(
            model.at_decimal_year(1899.99),
            Err(GeomagError::OutsideValidity { .. })
        ));
        assert!(matches!(
            model.at_decimal_year(2030.01),
            Err(GeomagError::OutsideValidity { .. })
        ));
        // g_1^0 of IGRF-14 at 2025.0 is -29350.0 nT (the IGRF-14 table).
        let c = model.at_decimal_year(2025.0).unwrap();
        assert!((c.g_nt(1, 0) + 29_350.0).abs() < 1.0, "{}", c.g_nt(1, 0));
    }
}
