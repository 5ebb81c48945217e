//! Reading a spacecraft description from TOML: [`Spacecraft::read_toml`] and
//! [`Spacecraft::from_toml_str`].
//!
//! # The spacecraft file
//!
//! One TOML file per spacecraft, `calib/<name>/spacecraft.toml` (the bundled one is
//! `calib/tns0-2/spacecraft.toml`). Every key carries its unit (`_mm`, `_deg`, `_a_m2`, ...) and
//! its frame (`_body`); the loader converts to SI and radians. Vectors are `[x, y, z]` in body
//! axes; matrices are written row by row, `[[r0], [r1], [r2]]`. Directions (`axis_body`,
//! `normal_body`) need not be unit length: they are normalised, and zero is rejected.
//! Unknown keys are rejected, so a typo or a missing unit suffix does not pass silently.
//!
//! | key | type | required | meaning, checks |
//! | --- | --- | --- | --- |
//! | `name` | string | yes | short name, e.g. `tns0-2`; not empty |
//! | `inertia_body_kg_m2` | 3x3 | yes | inertia about the CoM; symmetric (1e-6 relative), positive definite, each principal moment <= sum of the other two |
//! | `[magnet] dipole_body_a_m2` | 3-vector | yes | permanent magnet dipole, A m^2 (zero allowed, must be written) |
//! | `[materials.<id>]` | table | if rods use it | `coercive_force_a_m` > 0, `remanence_t`, `saturation_t` with 3 >= saturation > remanence > 0 |
//! | `[[rods]]` | table array | no | one rod: `axis_body`, `length_mm` in (0, 1000], `section_mm2` in (0, 100], `material = "<id>"` |
//! | `[[rod_groups]]` | table array | no | rods sharing axis, section, material: `axis_body`, `lengths_mm = [..]`, `section_mm2`, `material` |
//! | `[magnetometer]` | table | yes | `noise_sigma_nt` > 0; `dcm_body_to_mag` optional (identity when absent), a rotation: b_mag = dcm * b_body |
//! | `[[photodiodes]]` | table array | no | in telemetry order: `name` (unique), `normal_body`, `half_angle_deg` in (0, 90], `i0_counts` > 0, `dark_counts` >= 0, `noise_counts` > 0, `full_scale_counts` (ADC limit, default 4095 for 12 bits) |
//! | `[uv]` | table | no | `axis_body`, `half_angle_deg`, `i0_counts`, `dark_counts`, `noise_counts`, `full_scale_counts` as for a photodiode |
//! | `[ir]` | table | no | `axis_body`, `fov_half_width_deg` in (0, 90], `earth_level_counts` > `space_level_counts` >= 0, `sun_spike_counts` >= 0, `noise_counts` > 0, `full_scale_counts` (default 4095), `atmosphere_height_km` in [0, 200] (default 40) |
//! | `[telemetry]` | table | no | `mag_unit`: the magnetometer columns' unit, `nT` (default), `uT`, `G` or `counts` (then optionally `mag_nt_per_count` > 0, the nominal nT per count; without it only `magcal` reads the file, one count as 1 nT); readings are converted to nT on reading; counts are not checked against the field magnitude in orbit (their offsets make the raw magnitude meaningless) |
//! | `[telemetry.columns]` | table | no | overrides of the CSV column names: `time`, `mag = [x, y, z]`, `photodiodes = [..]` (one per photodiode), `uv`, `ir` |
//! | `object_name`, `object_id` | string | no | OBJECT_NAME (default: `name`) and OBJECT_ID (international designator, default `UNKNOWN`) of the AEM; not empty |
//! | `[orbit]` | table | no | `tle`: the spacecraft's TLE file, relative to this file (used when `calibrate` gets no `--tle`); `launch`: ISO 8601 UTC launch or deployment time (the damping trend counts days from it) |
//! | `[validation]` | table | no | thresholds on q95 replacing the defaults, each > 0: `magnetometer_direction_deg`, `magnetometer_magnitude_nt`, `photodiode_counts` (every photodiode), `[validation.photodiode_counts_by_name]` (`<photodiode name> = counts`), `uv_angle_deg`, `ir_timing_s`, `ir_miss_rate` in (0, 1], `attitude_chi2_reduced` (none by default: only the fit status) |
//!
//! Rods come out in file order: every `[[rods]]` entry, then each group's rods in the order of
//! its `lengths_mm`. Without `[telemetry.columns]` the columns are `time`, `mag_x`, `mag_y`,
//! `mag_z`, the photodiode names, `uv`, `ir`.
//!
//! ```toml
//! name = "example"
//! inertia_body_kg_m2 = [[0.06, 0.0, 0.0], [0.0, 0.07, 0.0], [0.0, 0.0, 0.013]]
//!
//! [magnet]
//! dipole_body_a_m2 = [0.0, 0.0, 2.2]
//!
//! [materials.79NM]
//! coercive_force_a_m = 2.0
//! remanence_t = 0.35
//! saturation_t = 0.74
//!
//! [[rod_groups]]
//! axis_body = [1, 0, 0]
//! lengths_mm = [42.0, 100.0, 164.0]
//! section_mm2 = 1.0
//! material = "79NM"
//!
//! [magnetometer]
//! noise_sigma_nt = 100.0
//!
//! [[photodiodes]]
//! name = "pd1"
//! normal_body = [1, 0, 0]
//! half_angle_deg = 60.0
//! i0_counts = 1000.0
//! dark_counts = 20.0
//! noise_counts = 2.0
//!
//! [ir]
//! axis_body = [1, 0, 0]
//! fov_half_width_deg = 5.0
//! earth_level_counts = 800.0
//! space_level_counts = 100.0
//! sun_spike_counts = 600.0
//! noise_counts = 5.0
//! ```
//!
//! # Errors
//! Every error names the file, the 1-based line and the dotted key, for example
//!
//! ```text
//! calib/x/spacecraft.toml:14: key `photodiodes[1].normal_body`: direction has length 0, it cannot be normalised
//! calib/x/spacecraft.toml:9: unknown key `magnet.dipole_a_m2`, expected `dipole_body_a_m2`
//! ```
//!
//! A missing key points at the header of its table (line 1 at the top
//! level). See [`SpacecraftError`] and [`Problem`].

mod error;
mod pass_keys;
mod schema;
mod validate;

#[cfg(test)]
mod tests;

use std::path::Path;

pub use error::{Problem, SpacecraftError};
pub use schema::DesignKeys;
pub use validate::{
    DCM_ORTHONORMALITY_ABS, DEFAULT_ATMOSPHERE_HEIGHT_KM, INERTIA_SYMMETRY_REL,
    INERTIA_TRIANGLE_REL,
};

use crate::io::toml_doc::{TomlFault, TomlFaultKind, decode};
use crate::io::{TextReadError, read_text};
use schema::RawSpacecraft;

use super::Spacecraft;

/// Result of reading a spacecraft description.
pub type Result<T> = std::result::Result<T, SpacecraftError>;

impl Spacecraft {
    /// Reads and checks the spacecraft description in the TOML file at `path`.
    pub fn read_toml(path: &Path) -> Result<Spacecraft> {
        let text = read_text(path).map_err(|e| match e {
            TextReadError::Io(source) => SpacecraftError::Io {
                path: path.to_owned(),
                source,
            },
            TextReadError::NotUtf8 { line, column } => SpacecraftError::NotUtf8 {
                path: path.to_owned(),
                line,
                column,
            },
        })?;
        Self::from_toml_str(&text, path)
    }

    /// Parses and checks a spacecraft description; `path` only names the file in errors.
    pub fn from_toml_str(text: &str, path: &Path) -> Result<Spacecraft> {
        let (doc, raw): (_, RawSpacecraft) = decode(text).map_err(|f| located_error(path, f))?;
        let dir = path.parent().unwrap_or(Path::new(""));
        validate::build(&raw, text, dir).map_err(|fault| SpacecraftError::BadValue {
            path: path.to_owned(),
            line: doc.line(fault.span.start),
            key: doc.key_at(&fault.span),
            problem: fault.problem,
        })
    }
}

/// Names a located TOML failure as a spacecraft-file error.
fn located_error(path: &Path, fault: TomlFault) -> SpacecraftError {
    let path = path.to_owned();
    let (line, key) = (fault.line, fault.key);
    match fault.kind {
        TomlFaultKind::Syntax { column, message } => SpacecraftError::Syntax {
            path,
            line,
            column,
            message,
        },
        TomlFaultKind::UnknownKey { expected } => SpacecraftError::UnknownKey {
            path,
            line,
            key,
            expected,
        },
        TomlFaultKind::MissingKey => SpacecraftError::MissingKey { path, line, key },
        TomlFaultKind::WrongType { message } => SpacecraftError::WrongType {
            path,
            line,
            key,
            message,
        },
    }
}
