//! The spacecraft description: mass properties, magnetic attitude-control hardware and sensors.
//!
//! These are plain data types, loaded once from the spacecraft's TOML file (see
//! `calib/<spacecraft>/spacecraft.toml` and [`Spacecraft::read_toml`], whose module documents the
//! format) and passed by reference to the models.
//!
//! # Frames and units
//! Every vector is in body axes; SI units unless the field name says otherwise.

use std::collections::BTreeMap;
use std::path::PathBuf;

use nalgebra::{Matrix3, Vector3};

use crate::time::Epoch;

pub mod summary;
pub mod toml_file;

pub use toml_file::{
    DCM_ORTHONORMALITY_ABS, DEFAULT_ATMOSPHERE_HEIGHT_KM, INERTIA_SYMMETRY_REL,
    INERTIA_TRIANGLE_REL, Problem, Result, SpacecraftError,
};

/// The whole description of one spacecraft.
#[derive(Debug, Clone, PartialEq)]
pub struct Spacecraft {
    /// Short name (e.g. `tns0-2`), used for its calibration history folder.
    pub name: String,
    /// Inertia tensor about the centre of mass in body axes, kg m^2 (symmetric positive definite).
    pub inertia_body_kg_m2: Matrix3<f64>,
    /// Permanent magnet dipole in body axes, A m^2.
    pub magnet_dipole_body_a_m2: Vector3<f64>,
    /// Hysteresis rods.
    pub rods: Vec<HysteresisRod>,
    /// The three-axis magnetometer.
    pub magnetometer: Magnetometer,
    /// Photodiode sun sensors, in telemetry order (pd1, pd2, ...).
    pub photodiodes: Vec<Photodiode>,
    /// The UV sun sensor, if fitted.
    pub uv: Option<UvSensor>,
    /// The IR horizon sensor, if fitted.
    pub ir: Option<IrHorizonSensor>,
    /// Telemetry column names.
    pub columns: TelemetryColumns,
    /// OBJECT_NAME of the attitude ephemeris (AEM); `name` when the file gives none.
    pub object_name: Option<String>,
    /// OBJECT_ID of the AEM, the international designator (e.g. `2017-049A`); `UNKNOWN` when the
    /// file gives none.
    pub object_id: Option<String>,
    /// `[orbit]`: the spacecraft's own TLE file and its launch.
    pub orbit: OrbitSources,
    /// `[validation]`: thresholds that replace the defaults of the pass validation.
    pub validation: ValidationThresholds,
}

/// Where a pass's element sets come from, and when the spacecraft was launched.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct OrbitSources {
    /// TLE file of `[orbit] tle`, resolved against the spacecraft file's folder.
    pub tle: Option<PathBuf>,
    /// 1-based line of that key in the spacecraft file (0 when absent), for errors.
    pub tle_line: usize,
    /// Launch (or deployment) time, from which the damping trend counts its days.
    pub launch: Option<Epoch>,
}

/// The spacecraft file's `[validation]` table: thresholds on q95 that replace the error model's
/// (see `calval::validate`), the false-alarm probability of the error-model thresholds, and the
/// limits of a plausible calibration (see `calval::validate::plausibility`); `None` keeps the
/// default. Each is positive and finite.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ValidationThresholds {
    /// Magnetometer direction residual, deg.
    pub magnetometer_direction_deg: Option<f64>,
    /// Magnetometer magnitude residual, nT.
    pub magnetometer_magnitude_nt: Option<f64>,
    /// Photodiode output residual (with the albedo model), counts, every photodiode.
    pub photodiode_counts: Option<f64>,
    /// The same for single photodiodes, by name (over `photodiode_counts`).
    pub photodiode_counts_by_name: BTreeMap<String, f64>,
    /// UV Sun incidence angle residual, deg.
    pub uv_angle_deg: Option<f64>,
    /// IR limb-crossing timing residual, s.
    pub ir_timing_s: Option<f64>,
    /// Largest IR miss rate (grazes excluded), fraction in (0, 1].
    pub ir_miss_rate: Option<f64>,
    /// Largest reduced chi2 of the attitude fit (by default from the error model).
    pub attitude_chi2_reduced: Option<f64>,
    /// False-alarm probability of each error-model threshold, in (0, 0.5).
    pub false_alarm_probability: Option<f64>,
    /// Largest rotation of the magnetometer axes the joint calibration may imply, deg.
    pub magnetometer_axis_rotation_deg: Option<f64>,
    /// Largest relative departure of a magnetometer axis scale from 1, in (0, 1).
    pub magnetometer_scale_rel: Option<f64>,
    /// Largest non-orthogonality of two magnetometer axes, deg.
    pub magnetometer_nonorthogonality_deg: Option<f64>,
    /// Largest relative departure of a photodiode's fitted I0 from the declared one, in (0, 1).
    pub photodiode_i0_rel: Option<f64>,
}

impl ValidationThresholds {
    /// The photodiode threshold of the file for `name`, counts, if any.
    pub fn photodiode_counts_for(&self, name: &str) -> Option<f64> {
        self.photodiode_counts_by_name
            .get(name)
            .copied()
            .or(self.photodiode_counts)
    }
}

/// Magnetic material of a hysteresis rod, for the parallelogram loop model.
#[derive(Debug, Clone, PartialEq)]
pub struct RodMaterial {
    /// Material name, for reports.
    pub name: String,
    /// Coercive force H_c, A/m.
    pub coercive_force_a_m: f64,
    /// Remanent induction B_r of the material's loop, T.
    pub remanence_t: f64,
    /// Saturation induction B_s, T.
    pub saturation_t: f64,
}

/// One hysteresis rod.
#[derive(Debug, Clone, PartialEq)]
pub struct HysteresisRod {
    /// Unit vector of the rod's axis, body axes.
    pub axis_body: Vector3<f64>,
    /// Length, m.
    pub length_m: f64,
    /// Cross-section area, m^2.
    pub cross_section_m2: f64,
    /// Material.
    pub material: RodMaterial,
}

impl HysteresisRod {
    /// Volume, m^3.
    pub fn volume_m3(&self) -> f64 {
        self.length_m * self.cross_section_m2
    }
}

/// ADC full scale of an optical sensor when the spacecraft file does not give one: 12 bits, counts.
pub const DEFAULT_FULL_SCALE_COUNTS: f64 = 4095.0;

/// Three-axis magnetometer.
#[derive(Debug, Clone, PartialEq)]
pub struct Magnetometer {
    /// Body to magnetometer axes: `b_mag = dcm_body_to_mag * b_body` (identity when aligned).
    pub dcm_body_to_mag: Matrix3<f64>,
    /// Noise standard deviation per axis, nT.
    pub noise_sigma_nt: f64,
}

/// A photodiode sun sensor with a cosine response inside its cone.
#[derive(Debug, Clone, PartialEq)]
pub struct Photodiode {
    /// Name (the telemetry column, e.g. `pd1`).
    pub name: String,
    /// Unit normal, body axes.
    pub normal_body: Vector3<f64>,
    /// Cone half-angle, rad (60 deg for a 120 deg cone).
    pub half_angle_rad: f64,
    /// Nominal output for the Sun on the normal, counts.
    pub i0_counts: f64,
    /// Nominal dark level, counts.
    pub dark_counts: f64,
    /// Output noise, counts (1 sigma).
    pub noise_counts: f64,
    /// ADC full scale, counts (the largest output the converter can give; 4095 for 12 bits by
    /// default). An output at 0 or at full scale is a saturated or stuck reading.
    pub full_scale_counts: f64,
}

/// The UV sun sensor (cosine response inside its cone, blind to the Earth's albedo).
#[derive(Debug, Clone, PartialEq)]
pub struct UvSensor {
    /// Unit boresight, body axes.
    pub axis_body: Vector3<f64>,
    /// Cone half-angle, rad.
    pub half_angle_rad: f64,
    /// Nominal output for the Sun on the axis, counts.
    pub i0_counts: f64,
    /// Nominal dark level, counts.
    pub dark_counts: f64,
    /// Output noise, counts (1 sigma).
    pub noise_counts: f64,
    /// ADC full scale, counts (the largest output the converter can give; 4095 for 12 bits by
    /// default). An output at 0 or at full scale is a saturated or stuck reading.
    pub full_scale_counts: f64,
}

/// The IR horizon sensor: high while its axis sees the Earth disk, low on space.
#[derive(Debug, Clone, PartialEq)]
pub struct IrHorizonSensor {
    /// Unit boresight, body axes.
    pub axis_body: Vector3<f64>,
    /// Field-of-view half-width over which the limb edge is spread, rad.
    pub fov_half_width_rad: f64,
    /// Output on the Earth disk, counts.
    pub earth_level_counts: f64,
    /// Output on space, counts.
    pub space_level_counts: f64,
    /// Extra output with the Sun in the field of view, counts.
    pub sun_spike_counts: f64,
    /// Output noise, counts (1 sigma).
    pub noise_counts: f64,
    /// ADC full scale, counts (the largest output the converter can give; 4095 for 12 bits by
    /// default). An output at 0 or at full scale is a saturated or stuck reading.
    pub full_scale_counts: f64,
    /// Height of the IR-bright atmosphere above the surface, km (40 km by default).
    pub atmosphere_height_km: f64,
}

/// The unit of the telemetry's magnetometer columns (`[telemetry] mag_unit`); readings are
/// converted to nT on reading and back on writing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MagUnit {
    /// Nanotesla (the default).
    Nanotesla,
    /// Microtesla.
    Microtesla,
    /// Gauss (1 G = 1e5 nT).
    Gauss,
    /// Raw converter counts, with the nominal scale of `[telemetry] mag_nt_per_count` when the
    /// file gives one. Counts carry the converter's offsets (thousands of counts), so their raw
    /// magnitude is not checked against the field in orbit; `calval magcal` finds bias and matrix
    /// from any scale and offset, and without a nominal scale reads one count as 1 nT (its matrix
    /// then holds counts per nT). The other commands need the nominal scale.
    Counts {
        /// Nominal nT per count, if known.
        nt_per_count: Option<f64>,
    },
}

impl MagUnit {
    /// nT per unit of the telemetry.
    pub fn nt_per_unit(self) -> f64 {
        match self {
            MagUnit::Nanotesla => 1.0,
            MagUnit::Microtesla => 1.0e3,
            MagUnit::Gauss => 1.0e5,
            MagUnit::Counts { nt_per_count } => nt_per_count.unwrap_or(1.0),
        }
    }

    /// The unit as the spacecraft file writes it.
    pub fn words(self) -> &'static str {
        match self {
            MagUnit::Nanotesla => "nT",
            MagUnit::Microtesla => "uT",
            MagUnit::Gauss => "G",
            MagUnit::Counts { .. } => "counts",
        }
    }
}

/// Names of the telemetry CSV columns (the canonical ones unless the spacecraft file says otherwise),
/// and the unit of the magnetometer columns.
#[derive(Debug, Clone, PartialEq)]
pub struct TelemetryColumns {
    /// Time column (ISO 8601 UTC).
    pub time: String,
    /// Magnetometer X, Y, Z columns (magnetometer axes, in `mag_unit`).
    pub mag: [String; 3],
    /// The unit of the magnetometer columns (`[telemetry] mag_unit`, nT by default).
    pub mag_unit: MagUnit,
    /// Photodiode columns, one per photodiode, in order.
    pub photodiodes: Vec<String>,
    /// UV sensor column.
    pub uv: String,
    /// IR sensor column.
    pub ir: String,
}

impl TelemetryColumns {
    /// Every sensor column in the order of the pass's exclusion mask: mag x, y, z, the photodiodes,
    /// uv, ir (see [`crate::validate::mask`]).
    pub fn in_mask_order(&self) -> Vec<String> {
        self.mag
            .iter()
            .chain(&self.photodiodes)
            .chain([&self.uv, &self.ir])
            .cloned()
            .collect()
    }

    /// The canonical names: `time,mag_x,mag_y,mag_z,pd1..pdN,uv,ir`.
    pub fn canonical(n_photodiodes: usize) -> Self {
        Self {
            time: "time".into(),
            mag: ["mag_x".into(), "mag_y".into(), "mag_z".into()],
            mag_unit: MagUnit::Nanotesla,
            photodiodes: (1..=n_photodiodes).map(|k| format!("pd{k}")).collect(),
            uv: "uv".into(),
            ir: "ir".into(),
        }
    }
}
