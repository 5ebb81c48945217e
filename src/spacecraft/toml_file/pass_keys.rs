//! The keys that concern the passes rather than the hardware: the AEM identification, `[orbit]` and
//! `[validation]`.

use std::collections::BTreeMap;
use std::path::Path;

use super::error::Problem;
use super::schema::{Num, RawOrbit, RawSpacecraft, RawValidation};
use super::validate::{Checked, fault, number, positive};
use crate::io::toml_doc::line_of;
use crate::spacecraft::{OrbitSources, Photodiode, ValidationThresholds};
use crate::time::Epoch;

/// An optional non-empty name.
pub(super) fn optional_name(value: Option<&toml::Spanned<String>>) -> Checked<Option<String>> {
    match value {
        Some(v) if v.get_ref().trim().is_empty() => Err(fault(v, Problem::EmptyName)),
        Some(v) => Ok(Some(v.get_ref().trim().to_owned())),
        None => Ok(None),
    }
}

/// `[orbit]`: the TLE path resolved against `dir` (the spacecraft file's folder) and the launch.
pub(super) fn orbit(raw: Option<&RawOrbit>, dir: &Path, text: &str) -> Checked<OrbitSources> {
    let Some(raw) = raw else {
        return Ok(OrbitSources::default());
    };
    let mut out = OrbitSources::default();
    if let Some(tle) = &raw.tle {
        if tle.get_ref().trim().is_empty() {
            return Err(fault(tle, Problem::EmptyPath));
        }
        out.tle = Some(dir.join(tle.get_ref()));
        out.tle_line = line_of(text, tle.span().start);
    }
    if let Some(launch) = &raw.launch {
        let t = Epoch::parse_iso8601(launch.get_ref()).map_err(|e| {
            fault(
                launch,
                Problem::BadTime {
                    message: e.to_string(),
                },
            )
        })?;
        out.launch = Some(t);
    }
    Ok(out)
}

fn optional_positive(value: Option<&Num>, allowed: &'static str) -> Checked<Option<f64>> {
    value.map(|v| positive(v, allowed)).transpose()
}

/// `[validation]`: every threshold positive and finite, photodiode names known.
pub(super) fn validation(
    raw: &RawSpacecraft,
    photodiodes: &[Photodiode],
) -> Checked<ValidationThresholds> {
    let Some(v): Option<&RawValidation> = raw.validation.as_ref() else {
        return Ok(ValidationThresholds::default());
    };
    let mut by_name = BTreeMap::new();
    for (name, value) in &v.photodiode_counts_by_name {
        if !photodiodes.iter().any(|p| &p.name == name) {
            let name = name.clone();
            return Err(fault(value, Problem::UnknownPhotodiode { name }));
        }
        by_name.insert(name.clone(), positive(value, "(0, inf) counts")?);
    }
    Ok(ValidationThresholds {
        magnetometer_direction_deg: optional_positive(
            v.magnetometer_direction_deg.as_ref(),
            "(0, inf) deg",
        )?,
        magnetometer_magnitude_nt: optional_positive(
            v.magnetometer_magnitude_nt.as_ref(),
            "(0, inf) nT",
        )?,
        photodiode_counts: optional_positive(v.photodiode_counts.as_ref(), "(0, inf) counts")?,
        photodiode_counts_by_name: by_name,
        uv_angle_deg: optional_positive(v.uv_angle_deg.as_ref(), "(0, inf) deg")?,
        ir_timing_s: optional_positive(v.ir_timing_s.as_ref(), "(0, inf) s")?,
        ir_miss_rate: v
            .ir_miss_rate
            .as_ref()
            .map(|r| number(r, |x| x > 0.0 && x <= 1.0, "(0, 1]"))
            .transpose()?,
        attitude_chi2_reduced: optional_positive(v.attitude_chi2_reduced.as_ref(), "(0, inf)")?,
        false_alarm_probability: v
            .false_alarm_probability
            .as_ref()
            .map(|r| number(r, |x| x > 0.0 && x < 0.5, "(0, 0.5)"))
            .transpose()?,
        magnetometer_axis_rotation_deg: optional_positive(
            v.magnetometer_axis_rotation_deg.as_ref(),
            "(0, inf) deg",
        )?,
        magnetometer_scale_rel: v
            .magnetometer_scale_rel
            .as_ref()
            .map(|r| number(r, |x| x > 0.0 && x < 1.0, "(0, 1)"))
            .transpose()?,
        magnetometer_nonorthogonality_deg: optional_positive(
            v.magnetometer_nonorthogonality_deg.as_ref(),
            "(0, inf) deg",
        )?,
        photodiode_i0_rel: v
            .photodiode_i0_rel
            .as_ref()
            .map(|r| number(r, |x| x > 0.0 && x < 1.0, "(0, 1)"))
            .transpose()?,
    })
}
