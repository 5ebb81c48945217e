//! Low-precision solar ephemeris (Astronomical Almanac), rotated into TEME.
//!
//! # Equations
//! With n the days of TT since J2000:
//! L = 280.460 + 0.9856474 n (mean longitude, aberration included), g = 357.528 + 0.9856003 n
//! (mean anomaly), lambda = L + 1.915 sin g + 0.020 sin 2g (ecliptic longitude), beta = 0,
//! eps = 23.439 - 0.0000004 n (obliquity), R = 1.00014 - 0.01671 cos g - 0.00014 cos 2g (AU), all in
//! degrees. This gives the apparent direction in the mean equator and equinox of date; TEME shares
//! the mean equinox but has the true equator, so the vector is turned by the dominant nutation term
//! (18.6-year, Delta psi = -17.20" sin Omega, Delta epsilon = 9.20" cos Omega) from the mean to the
//! true equator, keeping the mean equinox (Vallado eq. 3-86 and section 3.7: r_TEME = ROT3(Delta psi cos eps) r_TOD).
//!
//! # Units
//! Positions in km, directions as unit vectors.

use nalgebra::{Matrix3, Vector3};

use crate::time::Epoch;

/// The astronomical unit, km (IAU 2012).
pub const AU_KM: f64 = 149_597_870.7;

fn rot1(angle_rad: f64) -> Matrix3<f64> {
    let (s, c) = angle_rad.sin_cos();
    Matrix3::new(1.0, 0.0, 0.0, 0.0, c, s, 0.0, -s, c)
}

/// Geocentric position of the Sun in TEME, km.
pub fn sun_position_teme_km(epoch: &Epoch) -> Vector3<f64> {
    let n = epoch.julian_centuries_tt() * 36_525.0;
    let l_deg = 280.460 + 0.985_647_4 * n;
    let g = (357.528 + 0.985_600_3 * n).to_radians();
    let lambda = (l_deg + 1.915 * g.sin() + 0.020 * (2.0 * g).sin()).to_radians();
    let eps = (23.439 - 0.000_000_4 * n).to_radians();
    let r_au = 1.000_14 - 0.016_71 * g.cos() - 0.000_14 * (2.0 * g).cos();
    let (sl, cl) = lambda.sin_cos();
    let r_mod_km = Vector3::new(cl, eps.cos() * sl, eps.sin() * sl) * (r_au * AU_KM);
    // Dominant nutation term: mean of date -> true of date -> TEME (mean equinox, true equator).
    let omega = (125.04 - 0.052_954 * n).to_radians();
    let dpsi = (-17.20 / 3600.0 * omega.sin()).to_radians();
    let deps = (9.20 / 3600.0 * omega.cos()).to_radians();
    let dcm_mod_to_tod = rot1(-(eps + deps)) * crate::frames::rot3(-dpsi) * rot1(eps);
    let dcm_tod_to_teme = crate::frames::rot3(dpsi * eps.cos());
    dcm_tod_to_teme * dcm_mod_to_tod * r_mod_km
}

/// Unit vector from the Earth's centre to the Sun in TEME.
pub fn sun_unit_teme(epoch: &Epoch) -> Vector3<f64> {
    sun_position_teme_km(epoch).normalize()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equinox_and_solstice_directions() {
        // March equinox 2017-03-20 10:29 UTC: the Sun crosses the equator at longitude 0.
        let eq = sun_unit_teme(&Epoch::parse_iso8601("2017-03-20T10:29:00Z").unwrap());
        assert!(eq.z.abs() < 2e-4 && eq.x > 0.9999, "{eq:?}");
        // June solstice 2017-06-21 04:24 UTC: declination = obliquity, 23.44 deg.
        let sol = sun_unit_teme(&Epoch::parse_iso8601("2017-06-21T04:24:00Z").unwrap());
        assert!(
            (sol.z.asin().to_degrees() - 23.437).abs() < 0.01,
            "{}",
            sol.z.asin().to_degrees()
        );
    }
}
