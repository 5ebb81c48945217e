//! The Sun: its direction (a low-precision analytic ephemeris) and the Earth's shadow.
//!
//! # Frames
//! Sun vectors are in TEME, as the orbit is; see [`crate::frames`].
//!
//! # References
//! The Astronomical Almanac, section C "Low-precision formulas for the Sun" (good to 0.01 deg
//! from 1950 to 2050); Montenbruck and Gill, "Satellite Orbits" (2000), section 3.4.2 (conical shadow).

mod eclipse;
mod ephemeris;

pub use eclipse::{EARTH_SHADOW_RADIUS_KM, SUN_RADIUS_KM, illuminated_fraction, shadow_geometry};
pub use ephemeris::{AU_KM, sun_position_teme_km, sun_unit_teme};
