//! IR horizon sensor: a smooth step from the space level to the Earth level as its axis crosses the
//! limb, a spike when the Sun is in its field of view, and the limb-crossing times.
//!
//! ```text
//! rho    = asin((R + h_atm) / |r|)               Earth angular radius (IR-bright atmosphere included)
//! alpha  = angle(boresight, -r)                  boresight angle from nadir
//! output = space + (earth - space) s((rho - alpha) / w)
//!          + sun_spike illum   when angle(boresight, Sun) < w and illum > 0
//!          + noise
//! s(x)   = 0 for x <= -1,  1/2 + 1/2 sin(pi x / 2) for -1 < x < 1,  1 for x >= 1
//! ```
//!
//! with `w` the field-of-view half-width: the output starts to rise when the edge of the field of view
//! touches the limb (axis at `w` outside it) and is at the Earth level once the whole field of view is
//! on the disk. `s` is C1 (zero slope at both ends). The spike is scaled by the illuminated fraction
//! `illum` of the Sun (0 when the Sun is behind the Earth).
//!
//! # Units
//! Output in counts; angles in rad; positions and heights in km.
//!
//! # Frames
//! The boresight, the satellite position and the Sun direction in one Earth-centred frame (the caller
//! rotates the body-fixed boresight of [`crate::spacecraft::IrHorizonSensor`] into it).
//!
//! # References
//! Paper section 2.2 (the IR sensor shows a sharp jump when its axis crosses the limb, works in eclipse);
//! Wertz, "Spacecraft Attitude Determination and Control" (1978), section 4.2 (horizon sensors).

use std::f64::consts::FRAC_PI_2;

use nalgebra::Vector3;
use thiserror::Error;

use super::albedo::EARTH_RADIUS_KM;
use crate::spacecraft::IrHorizonSensor;
use crate::time::Epoch;

/// Errors of this module.
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum IrError {
    /// The satellite is not above the IR-bright atmosphere (or its position is not finite).
    #[error(
        "satellite at {r_km} km from the centre is not above the IR horizon at {horizon_km} km"
    )]
    BelowHorizon {
        /// Distance from the Earth's centre, km.
        r_km: f64,
        /// Radius of the IR horizon, km.
        horizon_km: f64,
    },
    /// The field-of-view half-width is not a positive finite angle.
    #[error("field-of-view half-width {value_rad} rad is not positive")]
    FieldOfView {
        /// The value given, rad.
        value_rad: f64,
    },
    /// A direction (boresight or Sun) is zero or not finite.
    #[error("{name} has norm {norm}, expected a finite non-zero vector")]
    Direction {
        /// Which vector.
        name: &'static str,
        /// Its norm.
        norm: f64,
    },
    /// The time and limb-offset series differ in length.
    #[error("{times} times but {offsets} limb offsets")]
    LengthMismatch {
        /// Number of times.
        times: usize,
        /// Number of offsets.
        offsets: usize,
    },
    /// Times are not strictly increasing.
    #[error("time {index} ({time}) is not after the previous one")]
    NotIncreasing {
        /// 0-based sample index.
        index: usize,
        /// The time.
        time: Epoch,
    },
}

/// Result alias of this module.
pub type Result<T> = std::result::Result<T, IrError>;

/// What the IR sensor sees at one instant, all in one Earth-centred frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IrInput {
    /// Boresight direction (normalised here).
    pub boresight_unit: Vector3<f64>,
    /// Satellite position, km.
    pub r_sat_km: Vector3<f64>,
    /// Direction to the Sun (normalised here).
    pub sun_unit: Vector3<f64>,
    /// Illuminated fraction of the Sun from the shadow model, [0, 1].
    pub illum_fraction: f64,
}

/// One IR sample with its parts, for the truth file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IrReading {
    /// Output, counts.
    pub output_counts: f64,
    /// alpha - rho, rad: negative while the axis is on the Earth disk.
    pub alpha_minus_rho_rad: f64,
    /// Step value s in [0, 1] (0 on space, 1 on the Earth).
    pub earth_fraction: f64,
    /// Sun spike added, counts.
    pub sun_spike_counts: f64,
    /// Noise added, counts.
    pub noise_counts: f64,
}

/// The smooth step s(x) of the module doc: 0 at and below -1, 1 at and above +1, C1.
pub fn smooth_step(x: f64) -> f64 {
    if x.is_nan() {
        return 0.0;
    }
    let x = x.clamp(-1.0, 1.0);
    0.5 + 0.5 * (FRAC_PI_2 * x).sin()
}

/// The Earth's angular radius rho = asin((R + h_atm) / |r|) seen from `r_sat_km`, rad.
pub fn earth_angular_radius_rad(ir: &IrHorizonSensor, r_sat_km: &Vector3<f64>) -> Result<f64> {
    let r_km = r_sat_km.norm();
    let horizon_km = EARTH_RADIUS_KM + ir.atmosphere_height_km;
    if r_km.is_nan() || r_km.is_infinite() || r_km <= horizon_km {
        return Err(IrError::BelowHorizon { r_km, horizon_km });
    }
    Ok((horizon_km / r_km).asin())
}

/// alpha - rho, rad, for a boresight in the frame of `r_sat_km` (negative on the disk).
pub fn limb_offset_rad(
    ir: &IrHorizonSensor,
    boresight_unit: &Vector3<f64>,
    r_sat_km: &Vector3<f64>,
) -> Result<f64> {
    let rho_rad = earth_angular_radius_rad(ir, r_sat_km)?;
    let b = unit(boresight_unit, "boresight")?;
    let nadir = -r_sat_km.normalize();
    Ok(angle_between(&b, &nadir) - rho_rad)
}

/// The noiseless output and its parts.
pub fn output_noiseless(ir: &IrHorizonSensor, input: &IrInput) -> Result<IrReading> {
    let w = ir.fov_half_width_rad;
    if w.is_nan() || w <= 0.0 || w.is_infinite() {
        return Err(IrError::FieldOfView { value_rad: w });
    }
    let alpha_minus_rho_rad = limb_offset_rad(ir, &input.boresight_unit, &input.r_sat_km)?;
    let earth_fraction = smooth_step(-alpha_minus_rho_rad / w);
    let illum = super::unit_fraction(input.illum_fraction);
    let sun = unit(&input.sun_unit, "sun_unit")?;
    let b = unit(&input.boresight_unit, "boresight")?;
    let sun_spike_counts = if illum > 0.0 && angle_between(&b, &sun) < w {
        ir.sun_spike_counts * illum
    } else {
        0.0
    };
    let output_counts = ir.space_level_counts
        + (ir.earth_level_counts - ir.space_level_counts) * earth_fraction
        + sun_spike_counts;
    Ok(IrReading {
        output_counts,
        alpha_minus_rho_rad,
        earth_fraction,
        sun_spike_counts,
        noise_counts: 0.0,
    })
}

/// The output with Gaussian noise of `ir.noise_counts` (1 sigma).
pub fn output<R: rand::Rng + ?Sized>(
    ir: &IrHorizonSensor,
    input: &IrInput,
    rng: &mut R,
) -> Result<IrReading> {
    let mut reading = output_noiseless(ir, input)?;
    reading.noise_counts = super::gaussian(ir.noise_counts, rng);
    reading.output_counts += reading.noise_counts;
    Ok(reading)
}

/// Direction of a limb crossing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum CrossingKind {
    /// The axis moves onto the Earth disk (alpha - rho goes from >= 0 to < 0).
    Entering,
    /// The axis leaves the Earth disk (alpha - rho goes from < 0 to >= 0).
    Leaving,
}

/// One true limb crossing of the boresight.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HorizonCrossing {
    /// Crossing time, linearly interpolated between the two samples around it.
    pub time: Epoch,
    /// Entering or leaving the disk.
    pub kind: CrossingKind,
}

/// The limb crossings of a sampled series of alpha - rho (rad, negative on the disk): one per sign
/// change between consecutive samples, at the zero of the straight line through them. Pairs with a
/// non-finite value are skipped (a gap in the truth), times must increase strictly.
pub fn horizon_crossings(
    times: &[Epoch],
    alpha_minus_rho_rad: &[f64],
) -> Result<Vec<HorizonCrossing>> {
    if times.len() != alpha_minus_rho_rad.len() {
        return Err(IrError::LengthMismatch {
            times: times.len(),
            offsets: alpha_minus_rho_rad.len(),
        });
    }
    let mut crossings = Vec::new();
    for i in 1..times.len() {
        let (t0, t1) = (times[i - 1], times[i]);
        if t1 <= t0 {
            return Err(IrError::NotIncreasing { index: i, time: t1 });
        }
        let (f0, f1) = (alpha_minus_rho_rad[i - 1], alpha_minus_rho_rad[i]);
        if !(f0.is_finite() && f1.is_finite()) || (f0 < 0.0) == (f1 < 0.0) {
            continue;
        }
        let fraction = f0 / (f0 - f1); // in [0, 1]: f0 and f1 differ in sign and f0 != f1
        let time = t0
            .add_seconds(fraction * t1.seconds_since(&t0))
            .unwrap_or(t0);
        let kind = if f1 < 0.0 {
            CrossingKind::Entering
        } else {
            CrossingKind::Leaving
        };
        crossings.push(HorizonCrossing { time, kind });
    }
    Ok(crossings)
}

fn unit(v: &Vector3<f64>, name: &'static str) -> Result<Vector3<f64>> {
    let norm = v.norm();
    if norm.is_finite() && norm > 0.0 {
        Ok(v / norm)
    } else {
        Err(IrError::Direction { name, norm })
    }
}

/// Angle between two unit vectors, rad, accurate at small angles too (atan2 of |a x b| and a . b).
fn angle_between(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    a.cross(b).norm().atan2(a.dot(b))
}

#[cfg(test)]
#[path = "ir_tests.rs"]
mod tests;
