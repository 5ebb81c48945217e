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
