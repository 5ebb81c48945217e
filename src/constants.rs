//! Physical constants shared by the models, each written once with its source.

/// WGS-84 semi-major axis (the Earth's equatorial radius), km (NIMA TR8350.2, table 3.1).
pub const WGS84_A_KM: f64 = 6378.137;

/// The Earth's gravitational parameter GM, km^3/s^2 (WGS-84, NIMA TR8350.2, table 3.1:
/// 3.986004418e14 m^3/s^2).
pub const MU_EARTH_KM3_S2: f64 = 398_600.441_8;

/// [`MU_EARTH_KM3_S2`] in m^3/s^2.
pub const MU_EARTH_M3_S2: f64 = MU_EARTH_KM3_S2 * 1e9;
