//! Physical ranges of everything calval reads from a file, stated once.
//!
//! A value outside its range never reaches a numeric routine: a telemetry cell outside it is excluded
//! from the pass with the reason `out_of_range` (see [`crate::validate::screen`]), and a column with
//! more than [`OUT_OF_RANGE_COLUMN_FRACTION`] of its cells out of range is refused as a unit or format
//! problem.
//!
//! # Units
//! nT for the magnetometer, ADC counts for the optical sensors.

/// Largest magnetometer axis reading accepted, nT: the geomagnetic field in low Earth orbit is below
/// 70 000 nT; a bias of a few 100 000 nT is possible on a poorly placed sensor; beyond 1e6 nT (1 mT)
/// the value is not a field reading.
pub const MAG_AXIS_ABS_MAX_NT: f64 = 1.0e6;

/// How far past the ADC range (below 0 or above the full scale) an optical reading may lie and still
/// be a reading, as a fraction of the full scale (a calibrated output may carry a small offset).
pub const COUNTS_MARGIN_OF_FULL_SCALE: f64 = 0.05;

/// Fraction of a column's present cells out of range above which the column is refused (a unit or
/// format problem rather than isolated bad samples).
pub const OUT_OF_RANGE_COLUMN_FRACTION: f64 = 0.05;

/// The accepted range of an optical reading for an ADC of `full_scale_counts`, counts.
pub fn counts_range(full_scale_counts: f64) -> (f64, f64) {
    let margin = COUNTS_MARGIN_OF_FULL_SCALE * full_scale_counts;
    (-margin, full_scale_counts + margin)
}

/// The accepted range of a value of the spacecraft file, with its text for errors.
///
/// The spacecraft bounds below are generous on purpose: they let through every satellite up to about
/// 1000 kg and refuse only what is not a description of one (a unit slip of 1e3 or more, a value
/// typed in the wrong key, 1e308). A value outside its range is refused at that key's line.
#[derive(Debug, Clone, Copy)]
pub struct Bounds {
    /// Lower end.
    pub min: f64,
    /// True when `min` itself is excluded.
    pub min_open: bool,
    /// Upper end (included).
    pub max: f64,
    /// The range as the error shows it, with its unit.
    pub text: &'static str,
}

impl Bounds {
    /// True when `x` lies in the range (a NaN never does).
    pub fn contains(&self, x: f64) -> bool {
        let above_min = if self.min_open {
            x > self.min
        } else {
            x >= self.min
        };
        above_min && x <= self.max
    }
}

/// Each principal moment of inertia, kg m^2: a 1000 kg, 2 m satellite has about 700 kg m^2 and a
/// CubeSat 1e-3 to 1e-1; 1e4 leaves a factor of ten over the largest with deployed appendages.
pub const INERTIA_MOMENT_KG_M2: Bounds = Bounds {
    min: 0.0,
    min_open: true,
    max: 1.0e4,
    text: "(0, 1e4] kg m^2",
};

/// Magnitude of the permanent magnet's dipole, A m^2: CubeSat magnets are 0.1 to 5 A m^2, the
/// largest magnetorquers of 1000 kg satellites a few 100 A m^2.
pub const MAGNET_DIPOLE_NORM_A_M2: Bounds = Bounds {
    min: 0.0,
    min_open: false,
    max: 1.0e3,
    text: "[0, 1e3] A m^2 (magnitude)",
};

/// Scale of a magnetometer in raw counts (`[telemetry] mag_nt_per_count`), nT per count: from a
/// 24-bit converter on a 100 uT range (about 0.01 nT) to an 8-bit one on 1 mT (about 1e4 nT).
pub const MAG_NT_PER_COUNT: Bounds = Bounds {
    min: 0.0,
    min_open: true,
    max: 1.0e4,
    text: "(0, 1e4] nT per count",
};

/// 1-sigma noise of a magnetometer axis, nT: good fluxgates reach 0.1 nT, poor magnetoresistive
/// sensors a few 1000 nT; 1e5 nT is larger than the field being measured.
pub const MAG_NOISE_SIGMA_NT: Bounds = Bounds {
    min: 0.0,
    min_open: true,
    max: 1.0e5,
    text: "(0, 1e5] nT",
};

/// Largest ADC full scale accepted, counts (24 bits).
pub const FULL_SCALE_MAX_COUNTS: f64 = 16_777_215.0;

/// Full scale of an optical sensor's ADC, counts: 1 bit to 24 bits.
pub const FULL_SCALE_COUNTS: Bounds = Bounds {
    min: 1.0,
    min_open: false,
    max: FULL_SCALE_MAX_COUNTS,
    text: "[1, 2^24 - 1] counts",
};

/// An optical sensor's peak output I0, its Earth and space levels and its Sun spike, counts: positive
/// (a level of zero is allowed where the key says so) and within the largest ADC range; a sensor
/// that saturates has an I0 above its full scale, which is fine.
pub const OPTICAL_LEVEL_COUNTS: Bounds = Bounds {
    min: 0.0,
    min_open: true,
    max: FULL_SCALE_MAX_COUNTS,
    text: "(0, 2^24 - 1] counts",
};

/// A dark or background level of an optical sensor, counts.
pub const OPTICAL_OFFSET_COUNTS: Bounds = Bounds {
    min: 0.0,
    min_open: false,
    max: FULL_SCALE_MAX_COUNTS,
    text: "[0, 2^24 - 1] counts",
};

/// 1-sigma noise of an optical sensor, counts: positive and below 1/4 of the largest ADC range
/// (a noise as large as the range is no measurement).
pub const OPTICAL_NOISE_COUNTS: Bounds = Bounds {
    min: 0.0,
    min_open: true,
    max: 4.0e6,
    text: "(0, 4e6] counts",
};
