//! The value checks of a scenario file: each refusal names the line and key of the value.

use std::path::Path;

use toml::Spanned;

use super::super::faults::FaultSettings;
use super::super::{Result, SimulateError};
use super::{AlbedoMap, RawFaults, RawOptical};
use crate::io::toml_doc::Document;
use crate::sensors::albedo::AlbedoSettings;

/// Value checks that name the line and key of the value they refuse.
pub(super) struct Checker<'a> {
    pub(super) doc: &'a Document<'a>,
    pub(super) path: &'a Path,
}

impl Checker<'_> {
    pub(super) fn bad<T>(&self, value: &Spanned<T>, reason: String) -> SimulateError {
        let span = value.span();
        SimulateError::Scenario {
            path: self.path.to_owned(),
            line: self.doc.line(span.start),
            key: self.doc.key_at(&span),
            reason,
        }
    }

    pub(super) fn positive(&self, value: &Spanned<f64>) -> Result<f64> {
        let v = *value.get_ref();
        if v > 0.0 && v.is_finite() {
            Ok(v)
        } else {
            Err(self.bad(value, format!("must be positive, found {v}")))
        }
    }

    pub(super) fn albedo_map(&self, optical: &RawOptical) -> Result<AlbedoMap> {
        let Some(v) = &optical.albedo_map else {
            return Ok(AlbedoMap::default());
        };
        [AlbedoMap::Uniform, AlbedoMap::LatitudeBands]
            .into_iter()
            .find(|m| m.name() == v.get_ref())
            .ok_or_else(|| {
                self.bad(
                    v,
                    format!(
                        "unknown albedo map `{}`, expected `uniform` or `latitude-bands`",
                        v.get_ref()
                    ),
                )
            })
    }

    pub(super) fn albedo_grid(&self, optical: &RawOptical) -> Result<AlbedoSettings> {
        let default = AlbedoSettings::default();
        let grid = AlbedoSettings {
            rings: optical
                .albedo_rings
                .as_ref()
                .map_or(default.rings, |v| *v.get_ref()),
            sectors: optical
                .albedo_sectors
                .as_ref()
                .map_or(default.sectors, |v| *v.get_ref()),
        };
        match (grid.validate(), &optical.albedo_rings) {
            (Ok(()), _) => Ok(grid),
            (Err(e), Some(rings)) => Err(self.bad(rings, e.to_string())),
            (Err(e), None) => Err(self.bad(
                optical.albedo_sectors.as_ref().expect("one was given"),
                e.to_string(),
            )),
        }
    }

    pub(super) fn faults(&self, raw: &RawFaults, duration_s: f64) -> Result<FaultSettings> {
        let default = FaultSettings::default();
        let optional =
            |v: &Option<Spanned<f64>>, or: f64| v.as_ref().map_or(Ok(or), |v| self.positive(v));
        let stuck_samples = match &raw.stuck_samples {
            Some(v) if *v.get_ref() < 2 => {
                return Err(self.bad(
                    v,
                    format!("must be at least 2 samples, found {}", v.get_ref()),
                ));
            }
            Some(v) => *v.get_ref(),
            None => default.stuck_samples,
        };
        let gap_s = match &raw.gap_s {
            Some(v) if !(v.get_ref().is_finite() && *v.get_ref() >= 0.0) => {
                return Err(self.bad(v, format!("must be a length >= 0 s, found {}", v.get_ref())));
            }
            Some(v) if *v.get_ref() >= 0.5 * duration_s => {
                return Err(self.bad(
                    v,
                    format!(
                        "must be shorter than half the pass ({duration_s} s), found {}",
                        v.get_ref()
                    ),
                ));
            }
            Some(v) => *v.get_ref(),
            None => 0.0,
        };
        Ok(FaultSettings {
            missing_rate: self.fraction(&raw.missing_rate)?,
            outlier_rate: self.fraction(&raw.outlier_rate)?,
            outlier_sigma: self.positive(&raw.outlier_sigma)?,
            missing_row_rate: self.fraction(&raw.missing_row_rate)?,
            mag_spikes: raw.mag_spikes,
            optical_saturated_cells: raw.optical_saturated_cells,
            stuck_sensors: raw.stuck_sensors,
            stuck_samples,
            noise_bursts: raw.noise_bursts,
            burst_s: optional(&raw.burst_s, default.burst_s)?,
            duplicate_rows: raw.duplicate_rows,
            stamp_offsets: raw.stamp_offsets,
            gap_s,
        })
    }

    pub(super) fn fraction(&self, value: &Spanned<f64>) -> Result<f64> {
        let v = *value.get_ref();
        if (0.0..=1.0).contains(&v) {
            Ok(v)
        } else {
            Err(self.bad(value, format!("must be in [0, 1], found {v}")))
        }
    }
}
