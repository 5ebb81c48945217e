//! The Earth's shadow: a conical umbra and penumbra from the apparent disks of the Sun and the Earth.
//!
//! # Equations
//! Seen from the satellite at r (Earth-centred), with the Sun at s: apparent Sun radius
//! a = asin(R_sun / |s - r|), apparent Earth radius b = asin(R_earth / |r|), and c the angle
//! between s - r and -r. The illuminated fraction is 1 for c >= a + b, 0 for c <= b - a (umbra),
//! 1 - b^2/a^2 for c <= a - b (annular), and otherwise 1 - A / (pi a^2) with A the overlap of the two
//! disks, A = a^2 acos(x/a) + b^2 acos((c - x)/b) - c y, x = (c^2 + a^2 - b^2) / (2c),
//! y = sqrt(a^2 - x^2) (Montenbruck and Gill eq. 3.87-3.94), evaluated as two circular segments. The Earth is a sphere of radius
//! [`EARTH_SHADOW_RADIUS_KM`] (the WGS84 equatorial radius, no atmosphere).

use nalgebra::Vector3;

/// Radius of the Sun, km (IAU 2015 nominal).
pub const SUN_RADIUS_KM: f64 = 695_700.0;
/// Radius of the Earth's shadow-casting sphere, km.
pub const EARTH_SHADOW_RADIUS_KM: f64 = crate::constants::WGS84_A_KM;

/// Apparent radii of the Sun and the Earth and their separation, rad, seen from `r_sat_km`.
pub fn shadow_geometry(r_sat_km: &Vector3<f64>, r_sun_km: &Vector3<f64>) -> (f64, f64, f64) {
    let to_sun = r_sun_km - r_sat_km;
    let a = (SUN_RADIUS_KM / to_sun.norm()).min(1.0).asin();
    let b = (EARTH_SHADOW_RADIUS_KM / r_sat_km.norm()).min(1.0).asin();
    let c = to_sun.angle(&(-r_sat_km));
    (a, b, c)
}

/// Illuminated fraction of the solar disk, 0 (umbra) to 1 (full Sun), at `r_sat_km`, with the Sun
/// at `r_sun_km` (both Earth-centred, same frame, km).
pub fn illuminated_fraction(r_sat_km: &Vector3<f64>, r_sun_km: &Vector3<f64>) -> f64 {
    let (a, b, c) = shadow_geometry(r_sat_km, r_sun_km);
    disk_fraction(a, b, c)
}

/// Visible fraction of a disk of radius a behind a disk of radius b at separation c (all rad).
fn disk_fraction(a: f64, b: f64, c: f64) -> f64 {
    if c >= a + b {
        1.0
    } else if c <= b - a {
        0.0
    } else if c <= a - b {
        1.0 - (b * b) / (a * a)
    } else {
        // Overlap as two circular segments, in a form that keeps its precision near the contacts.
        let x = ((c - b) * (c + b) + a * a) / (2.0 * c);
        let y = ((a - x) * (a + x)).max(0.0).sqrt();
        let area = segment_area(a, y.atan2(x)) + segment_area(b, y.atan2(c - x));
        (1.0 - area / (std::f64::consts::PI * a * a)).clamp(0.0, 1.0)
    }
}

/// Area of the segment of a circle of radius `r` cut by a chord seen under half-angle `theta` from
/// the centre: r^2 (2 theta - sin 2 theta) / 2, with a series where the difference would cancel.
fn segment_area(r: f64, theta: f64) -> f64 {
    let u = 2.0 * theta;
    let u_minus_sin = if u < 0.1 {
        let u2 = u * u;
        u * u2 / 6.0 * (1.0 - u2 / 20.0 * (1.0 - u2 / 42.0 * (1.0 - u2 / 72.0)))
    } else {
        u - u.sin()
    };
    0.5 * r * r * u_minus_sin
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn fraction_is_monotonic_through_the_penumbra(a in 0.004f64..0.006, b in 0.5f64..1.3,
                c0 in 0.0f64..1.0, dc in 0.0f64..1e-3) {
            // As the separation grows the Sun emerges: the lit fraction never decreases.
            let lo = b - a - 1e-3;
            let c1 = lo + c0 * (2.0 * a + 2e-3);
            let f1 = disk_fraction(a, b, c1);
            let f2 = disk_fraction(a, b, c1 + dc);
            prop_assert!((0.0..=1.0).contains(&f1));
            prop_assert!(f2 >= f1 - 1e-12, "{} then {}", f1, f2);
        }
    }

    #[test]
    fn limits_and_continuity() {
        let (a, b) = (0.00465, 1.2);
        assert!((disk_fraction(a, b, b - a) - 0.0).abs() < 1e-12);
        assert!((disk_fraction(a, b, a + b) - 1.0).abs() < 1e-12);
        // Half way through the penumbra of a small disk about half of it is lit.
        assert!((disk_fraction(a, b, b) - 0.5).abs() < 0.01);
        // Continuous at the edges.
        assert!((disk_fraction(a, b, b - a + 1e-12)).abs() < 1e-6);
        assert!((disk_fraction(a, b, a + b - 1e-12) - 1.0).abs() < 1e-6);
    }
}
