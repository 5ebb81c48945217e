//! The file's shape, one struct per table, exactly as written (file units, unknown keys rejected).
//! Values that validation may reject are `Spanned`, so that the error can name their line.

use std::collections::BTreeMap;

use serde::Deserialize;
use toml::Spanned;

/// A 3-vector as written.
pub(super) type Vec3 = Spanned<[f64; 3]>;
/// A 3x3 matrix as written, row by row.
pub(super) type Mat3 = Spanned<[[f64; 3]; 3]>;
/// A number as written.
pub(super) type Num = Spanned<f64>;

/// The whole file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, expecting = "a spacecraft description")]
pub(super) struct RawSpacecraft {
    pub name: Spanned<String>,
    pub object_name: Option<Spanned<String>>,
    pub object_id: Option<Spanned<String>>,
    pub inertia_body_kg_m2: Mat3,
    pub magnet: RawMagnet,
    #[serde(default)]
    pub materials: BTreeMap<String, RawMaterial>,
    #[serde(default)]
    pub rods: Vec<RawRod>,
    #[serde(default)]
    pub rod_groups: Vec<RawRodGroup>,
    pub magnetometer: RawMagnetometer,
    #[serde(default)]
    pub photodiodes: Vec<RawPhotodiode>,
    pub uv: Option<RawUv>,
    pub ir: Option<RawIr>,
    pub telemetry: Option<RawTelemetry>,
    pub orbit: Option<RawOrbit>,
    pub validation: Option<RawValidation>,
    /// `[design]`: inputs of the design checks, their shape checked here for every command and
    /// their values by `crate::design`.
    #[serde(default)]
    #[allow(dead_code)]
    pub design: Option<DesignKeys>,
}

/// `[design]`: the inputs of the design checks (see `crate::design` for their meaning), as
/// written; unknown keys and wrong types are refused by every command that reads the file.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields, expecting = "a [design] table")]
pub struct DesignKeys {
    /// Equatorial moment of inertia, kg m^2.
    pub equatorial_inertia_kg_m2: Option<f64>,
    /// Magnet height, mm.
    pub magnet_height_mm: Option<f64>,
    /// Magnet radius, mm.
    pub magnet_radius_mm: Option<f64>,
    /// Magnet induction, T.
    pub magnet_induction_t: Option<f64>,
    /// Orbit height, km.
    pub orbit_height_km: Option<f64>,
    /// Inclination, deg.
    pub inclination_deg: Option<f64>,
    /// Field strength along the rods, A/m.
    pub field_strength_a_m: Option<f64>,
    /// Earth's dipole constant, T m^3.
    pub earth_dipole_t_m3: Option<f64>,
    /// Design epoch, ISO 8601 UTC.
    pub epoch: Option<String>,
}

/// `[magnet]`
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, expecting = "a [magnet] table")]
pub(super) struct RawMagnet {
    pub dipole_body_a_m2: Vec3,
}

/// `[materials.<name>]`
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, expecting = "a [materials.<name>] table")]
pub(super) struct RawMaterial {
    pub coercive_force_a_m: Num,
    pub remanence_t: Num,
    pub saturation_t: Num,
}

/// `[[rods]]`: one rod.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, expecting = "a [[rods]] table")]
pub(super) struct RawRod {
    pub axis_body: Vec3,
    pub length_mm: Num,
    pub section_mm2: Num,
    pub material: Spanned<String>,
}

/// `[[rod_groups]]`: rods sharing axis, section and material.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, expecting = "a [[rod_groups]] table")]
pub(super) struct RawRodGroup {
    pub axis_body: Vec3,
    pub lengths_mm: Vec<Num>,
    pub section_mm2: Num,
    pub material: Spanned<String>,
}

/// `[magnetometer]`
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, expecting = "a [magnetometer] table")]
pub(super) struct RawMagnetometer {
    pub dcm_body_to_mag: Option<Mat3>,
    pub noise_sigma_nt: Num,
}

/// `[[photodiodes]]`
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, expecting = "a [[photodiodes]] table")]
pub(super) struct RawPhotodiode {
    pub name: Spanned<String>,
    pub normal_body: Vec3,
    pub half_angle_deg: Num,
    pub i0_counts: Num,
    pub dark_counts: Num,
    pub noise_counts: Num,
    pub full_scale_counts: Option<Num>,
}

/// `[uv]`
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, expecting = "a [uv] table")]
pub(super) struct RawUv {
    pub axis_body: Vec3,
    pub half_angle_deg: Num,
    pub i0_counts: Num,
    pub dark_counts: Num,
    pub noise_counts: Num,
    pub full_scale_counts: Option<Num>,
}

/// `[ir]`
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, expecting = "an [ir] table")]
pub(super) struct RawIr {
    pub axis_body: Vec3,
    pub fov_half_width_deg: Num,
    pub earth_level_counts: Num,
    pub space_level_counts: Num,
    pub sun_spike_counts: Num,
    pub noise_counts: Num,
    pub full_scale_counts: Option<Num>,
    pub atmosphere_height_km: Option<Num>,
}

/// `[telemetry]`
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, expecting = "a [telemetry] table")]
pub(super) struct RawTelemetry {
    pub columns: Option<RawColumns>,
    pub mag_unit: Option<Spanned<String>>,
    pub mag_nt_per_count: Option<Num>,
}

/// `[telemetry.columns]`: each key overrides one canonical name.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, expecting = "a [telemetry.columns] table")]
pub(super) struct RawColumns {
    pub time: Option<String>,
    pub mag: Option<[String; 3]>,
    pub photodiodes: Option<Spanned<Vec<String>>>,
    pub uv: Option<String>,
    pub ir: Option<String>,
}

/// `[orbit]`: where the pass's element sets come from, and the launch.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, expecting = "an [orbit] table")]
pub(super) struct RawOrbit {
    pub tle: Option<Spanned<String>>,
    pub launch: Option<Spanned<String>>,
}

/// `[validation]`: thresholds on q95 that replace the defaults.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, expecting = "a [validation] table")]
pub(super) struct RawValidation {
    pub magnetometer_direction_deg: Option<Num>,
    pub magnetometer_magnitude_nt: Option<Num>,
    pub photodiode_counts: Option<Num>,
    #[serde(default)]
    pub photodiode_counts_by_name: BTreeMap<String, Num>,
    pub uv_angle_deg: Option<Num>,
    pub ir_timing_s: Option<Num>,
    pub ir_miss_rate: Option<Num>,
    pub attitude_chi2_reduced: Option<Num>,
    pub false_alarm_probability: Option<Num>,
    pub magnetometer_axis_rotation_deg: Option<Num>,
    pub magnetometer_scale_rel: Option<Num>,
    pub magnetometer_nonorthogonality_deg: Option<Num>,
    pub photodiode_i0_rel: Option<Num>,
}
