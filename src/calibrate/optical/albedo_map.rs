//! A latitude-longitude reflectivity map of the Earth, read from a CSV file, for the albedo model.
//!
//! ```text
//! # provenance: where the map comes from and the command that made it (any number of # lines)
//! lat_step_deg=10,lon_step_deg=20
//! 0.61,0.60,...            one row per latitude band, north to south (180 / lat_step rows),
//! ...                      one value per longitude band from -180 deg eastwards (360 / lon_step)
//! ```
//!
//! Cell (i, j) covers latitudes `90 - (i + 1) lat_step .. 90 - i lat_step` and longitudes
//! `-180 + j lon_step .. -180 + (j + 1) lon_step` (geocentric latitude, Earth-fixed axes). Values are
//! albedos in [0, 1]. The map is looked up at the cell containing a surface point (no interpolation).
//! Every error names the file, the 1-based line and, for a value, the 1-based column.
//!
//! # Frames
//! The surface unit vectors passed to [`Reflectivity::albedo_at`] must be Earth-fixed (ECEF); the
//! calibration evaluates a map's albedo in ECEF.

use std::path::{Path, PathBuf};

use nalgebra::Vector3;

use super::{OpticalError, Result};
use crate::sensors::albedo::Reflectivity;

/// How far a step may be from dividing 180 or 360 deg evenly, in cells.
const STEP_DIVISION_ABS: f64 = 1e-9;

/// A reflectivity map on a regular latitude-longitude grid.
#[derive(Debug, Clone, PartialEq)]
pub struct ReflectivityMap {
    lat_step_deg: f64,
    lon_step_deg: f64,
    n_lat: usize,
    n_lon: usize,
    /// Albedo per cell, row-major from the north-west corner.
    values: Vec<f64>,
}

impl ReflectivityMap {
    /// Reads a map file (format in the module doc).
    pub fn read(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|source| OpticalError::MapIo {
            path: path.to_owned(),
            source,
        })?;
        Self::parse(&text, path)
    }

    /// Parses the text of a map file; `path` names it in errors.
    pub fn parse(text: &str, path: &Path) -> Result<Self> {
        let mut lines = text
            .lines()
            .enumerate()
            .map(|(i, l)| (i + 1, l.trim()))
            .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
        let Some((header_line, header)) = lines.next() else {
            return Err(map_error(
                path,
                1,
                0,
                "empty map, expected a `lat_step_deg=..,lon_step_deg=..` header",
            ));
        };
        let (lat_step_deg, lon_step_deg) = parse_header(header, path, header_line)?;
        let n_lat = (180.0 / lat_step_deg).round() as usize;
        let n_lon = (360.0 / lon_step_deg).round() as usize;
        let mut values = Vec::with_capacity(n_lat * n_lon);
        let mut rows = 0;
        let mut last_line = header_line;
        for (line, row) in lines {
            last_line = line;
            rows += 1;
            if rows > n_lat {
                return Err(map_error(
                    path,
                    line,
                    0,
                    &format!("more than the {n_lat} rows of the header's resolution"),
                ));
            }
            parse_row(row, n_lon, path, line, &mut values)?;
        }
        if rows != n_lat {
            return Err(map_error(
                path,
                last_line,
                0,
                &format!("{rows} rows, expected {n_lat}"),
            ));
        }
        Ok(Self {
            lat_step_deg,
            lon_step_deg,
            n_lat,
            n_lon,
            values,
        })
    }

    /// Latitude and longitude steps, deg.
    pub fn resolution_deg(&self) -> (f64, f64) {
        (self.lat_step_deg, self.lon_step_deg)
    }

    /// The albedo at geocentric latitude and longitude, deg.
    pub fn albedo_at_deg(&self, lat_deg: f64, lon_deg: f64) -> f64 {
        if !(lat_deg.is_finite() && lon_deg.is_finite()) {
            return 0.0;
        }
        let i =
            (((90.0 - lat_deg) / self.lat_step_deg).floor().max(0.0) as usize).min(self.n_lat - 1);
        let lon = (lon_deg + 180.0).rem_euclid(360.0);
        let j = ((lon / self.lon_step_deg).floor() as usize).min(self.n_lon - 1);
        self.values[i * self.n_lon + j]
    }
}

impl Reflectivity for ReflectivityMap {
    fn albedo_at(&self, surface_unit: &Vector3<f64>) -> f64 {
        let lat_deg = surface_unit.z.clamp(-1.0, 1.0).asin().to_degrees();
        let lon_deg = surface_unit.y.atan2(surface_unit.x).to_degrees();
        self.albedo_at_deg(lat_deg, lon_deg)
    }
}

/// Appends the `n_lon` albedos of one row to `values`.
fn parse_row(
    row: &str,
    n_lon: usize,
    path: &Path,
    line: usize,
    values: &mut Vec<f64>,
) -> Result<()> {
    let cells: Vec<&str> = row.split(',').map(str::trim).collect();
    if cells.len() != n_lon {
        let reason = format!("{} values, expected {n_lon}", cells.len());
        return Err(map_error(path, line, 0, &reason));
    }
    for (c, cell) in cells.iter().enumerate() {
        match cell.parse::<f64>() {
            Ok(v) if (0.0..=1.0).contains(&v) => values.push(v),
            _ => {
                let reason = format!("`{cell}` is not an albedo in [0, 1]");
                return Err(map_error(path, line, c + 1, &reason));
            }
        }
    }
    Ok(())
}

fn parse_header(header: &str, path: &Path, line: usize) -> Result<(f64, f64)> {
    let mut lat = None;
    let mut lon = None;
    for part in header.split(',') {
        let (key, value) = part.split_once('=').unwrap_or((part, ""));
        let value: Option<f64> = value.trim().parse().ok();
        match key.trim() {
            "lat_step_deg" => lat = value,
            "lon_step_deg" => lon = value,
            other => {
                return Err(map_error(
                    path,
                    line,
                    0,
                    &format!(
                        "unknown header key `{other}`, expected lat_step_deg and lon_step_deg"
                    ),
                ));
            }
        }
    }
    let check = |step: Option<f64>, span: f64, name: &str| -> Result<f64> {
        match step {
            Some(s)
                if s > 0.0
                    && s <= span
                    && ((span / s) - (span / s).round()).abs() < STEP_DIVISION_ABS =>
            {
                Ok(s)
            }
            _ => Err(map_error(
                path,
                line,
                0,
                &format!("`{name}` must be a positive step that divides {span} deg"),
            )),
        }
    };
    Ok((
        check(lat, 180.0, "lat_step_deg")?,
        check(lon, 360.0, "lon_step_deg")?,
    ))
}

fn map_error(path: &Path, line: usize, column: usize, reason: &str) -> OpticalError {
    OpticalError::MapFormat {
        path: PathBuf::from(path),
        line,
        column,
        reason: reason.to_owned(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const ALBEDO_TOL: f64 = 1e-12;

    fn map_text() -> String {
        // 90 deg x 180 deg cells: north-west 0.1, north-east 0.2, south-west 0.3, south-east 0.4.
        "# test map\nlat_step_deg=90,lon_step_deg=180\n0.1,0.2\n0.3,0.4\n".to_owned()
    }

    #[test]
    fn lookup_by_cell() {
        let m = ReflectivityMap::parse(&map_text(), Path::new("m.csv")).unwrap();
        assert!((m.albedo_at_deg(45.0, -90.0) - 0.1).abs() < ALBEDO_TOL);
        assert!((m.albedo_at_deg(45.0, 90.0) - 0.2).abs() < ALBEDO_TOL);
        assert!((m.albedo_at_deg(-45.0, -90.0) - 0.3).abs() < ALBEDO_TOL);
        assert!((m.albedo_at(&Vector3::new(0.0, 0.7, -0.7)) - 0.4).abs() < ALBEDO_TOL);
        assert!((m.albedo_at_deg(-90.0, 180.0) - 0.3).abs() < ALBEDO_TOL); // edges stay on the map
    }

    #[test]
    fn errors_name_the_line_and_column() {
        let bad_value = map_text().replace("0.3,0.4", "0.3,1.4");
        let e = ReflectivityMap::parse(&bad_value, Path::new("m.csv")).unwrap_err();
        assert!(e.to_string().starts_with("m.csv:4:2:"), "{e}");
        let bad_header = "lat_step_deg=7,lon_step_deg=180\n";
        let e = ReflectivityMap::parse(bad_header, Path::new("m.csv")).unwrap_err();
        assert!(e.to_string().starts_with("m.csv:1:"), "{e}");
        let short = "lat_step_deg=90,lon_step_deg=180\n0.1,0.2\n";
        let e = ReflectivityMap::parse(short, Path::new("m.csv")).unwrap_err();
        assert!(e.to_string().contains("1 rows, expected 2"), "{e}");
    }
}
