//! Reference frames, rotations between them, and the one quaternion convention of calval.
//!
//! # Conventions
//! Every rotation is named from the frame whose components it takes to the frame whose components it
//! gives: `dcm_teme_to_ecef * r_teme_km = r_ecef_km`, and rotations compose like operators,
//! `dcm_a_to_c = dcm_b_to_c * dcm_a_to_b`. Rotations are passive: they re-express one physical vector
//! in other axes.
//!
//! Attitude is the paper's quaternion L = (q1, q2, q3, q0), **scalar part last**, of the rotation from
//! the orbital frame to the body frame. Its matrix A(L) takes orbital components to body components,
//! `b_body = A(L) b_orb`, with
//!
//! ```text
//! A(L) = (q0^2 - |q|^2) I + 2 q q^T - 2 q0 [q x]
//! ```
//!
//! and the kinematics of the paper's eq. (2), dL/dt = 1/2 C(w) L, with w the body rate relative to the
//! orbital frame in body axes. This is the Shuster (JPL) convention; in Hamilton terms L is the
//! quaternion that turns body components into orbital ones. In code a `q_orb_to_body` is an
//! [`UnitQuaternion`] `q` with `q * v_orb = v_body` (nalgebra's Hamilton product, so that rotations
//! compose like the matrices above); [`paper_components`] and [`from_paper_components`] convert to and
//! from (q1, q2, q3, q0), the form every file calval writes uses.
//!
//! # Frames
//! - TEME: the true-equator, mean-equinox frame SGP4 works in.
//! - ECEF: the Earth-fixed frame, TEME turned about Z by the IAU-1982 GMST (no polar motion: the
//!   pole offset is below 20 m at the surface and far below what the field models resolve).
//! - Geodetic: WGS84 latitude, longitude and height above the ellipsoid.
//! - NED: local north, east, down on the WGS84 ellipsoid (geodetic vertical).
//! - Geocentric spherical: radius, colatitude, longitude; the frame IGRF is synthesised in.
//! - Orbital (the paper's O Xo Yo Zo): Zo along the radius vector, Yo along the orbit normal r x v,
//!   Xo = Yo x Zo (along the velocity for a circular orbit).
//! - Body: the spacecraft's axes, defined by its description file.
//!
//! # References
//! Vallado, "Fundamentals of Astrodynamics and Applications", 4th ed., sections 3.2 (geodetic
//! coordinates) and 3.7 (TEME); Shuster, "A survey of attitude representations", J. Astronaut. Sci. 41
//! (1993).

use nalgebra::{Matrix3, Quaternion, Rotation3, UnitQuaternion, Vector3};

/// WGS-84 semi-major axis, km (see [`crate::constants`]).
pub use crate::constants::WGS84_A_KM;
/// WGS84 flattening.
pub const WGS84_F: f64 = 1.0 / 298.257_223_563;
/// Earth rotation rate used with GMST (IERS value), rad/s.
pub const EARTH_ROTATION_RAD_S: f64 = 7.292_115_146_706_979e-5;

/// A position in WGS84 geodetic coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Geodetic {
    /// Geodetic latitude, rad, in [-pi/2, pi/2].
    pub lat_gd_rad: f64,
    /// Longitude east, rad, in (-pi, pi].
    pub lon_rad: f64,
    /// Height above the WGS84 ellipsoid, km.
    pub alt_km: f64,
}

/// A position in geocentric spherical coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spherical {
    /// Distance from the Earth's centre, km.
    pub r_km: f64,
    /// Geocentric colatitude, rad, in [0, pi].
    pub colat_rad: f64,
    /// Longitude east, rad.
    pub lon_rad: f64,
}

/// Rotation about the Z axis by `angle_rad` as a passive frame change (Vallado's ROT3).
pub fn rot3(angle_rad: f64) -> Matrix3<f64> {
    let (s, c) = angle_rad.sin_cos();
    Matrix3::new(c, s, 0.0, -s, c, 0.0, 0.0, 0.0, 1.0)
}

/// TEME to ECEF for a Greenwich mean sidereal time in radians: `r_ecef = dcm * r_teme`.
pub fn dcm_teme_to_ecef(gmst_rad: f64) -> Matrix3<f64> {
    rot3(gmst_rad)
}

/// Velocity in ECEF from TEME position and velocity: v_ecef = R v_teme - omega_e x r_ecef.
pub fn velocity_teme_to_ecef_km_s(
    gmst_rad: f64,
    r_teme_km: &Vector3<f64>,
    v_teme_km_s: &Vector3<f64>,
) -> Vector3<f64> {
    let dcm = dcm_teme_to_ecef(gmst_rad);
    let w_earth = Vector3::new(0.0, 0.0, EARTH_ROTATION_RAD_S);
    dcm * v_teme_km_s - w_earth.cross(&(dcm * r_teme_km))
}

/// ECEF position (km) to WGS84 geodetic coordinates, by Bowring's iteration to 1e-13 rad.
pub fn ecef_to_geodetic(r_ecef_km: &Vector3<f64>) -> Geodetic {
    let (a, f) = (WGS84_A_KM, WGS84_F);
    let e2 = f * (2.0 - f);
    let p = r_ecef_km.x.hypot(r_ecef_km.y);
    let z = r_ecef_km.z;
    let lon_rad = r_ecef_km.y.atan2(r_ecef_km.x);
    // Start from the geocentric latitude and refine; converges in a few steps at any height.
    let mut lat = z.atan2(p * (1.0 - e2));
    for _ in 0..10 {
        let n = a / (1.0 - e2 * lat.sin().powi(2)).sqrt();
        let next = (z + e2 * n * lat.sin()).atan2(p);
        let done = (next - lat).abs() < 1e-13;
        lat = next;
        if done {
            break;
        }
    }
    let (s, c) = lat.sin_cos();
    let n = a / (1.0 - e2 * s * s).sqrt();
    // Height along the normal, well conditioned at both the equator and the poles.
    let alt_km = p * c + z * s - a * a / n;
    Geodetic {
        lat_gd_rad: lat,
        lon_rad,
        alt_km,
    }
}

/// WGS84 geodetic coordinates to ECEF position, km.
pub fn geodetic_to_ecef_km(g: &Geodetic) -> Vector3<f64> {
    let e2 = WGS84_F * (2.0 - WGS84_F);
    let (s, c) = g.lat_gd_rad.sin_cos();
    let n = WGS84_A_KM / (1.0 - e2 * s * s).sqrt();
    let (sl, cl) = g.lon_rad.sin_cos();
    Vector3::new(
        (n + g.alt_km) * c * cl,
        (n + g.alt_km) * c * sl,
        (n * (1.0 - e2) + g.alt_km) * s,
    )
}

/// ECEF position (km) to geocentric spherical coordinates.
pub fn ecef_to_spherical(r_ecef_km: &Vector3<f64>) -> Spherical {
    let r_km = r_ecef_km.norm();
    let p = r_ecef_km.x.hypot(r_ecef_km.y);
    Spherical {
        r_km,
        colat_rad: p.atan2(r_ecef_km.z),
        lon_rad: r_ecef_km.y.atan2(r_ecef_km.x),
    }
}

/// ECEF to local north-east-down at a geodetic latitude and longitude: `v_ned = dcm * v_ecef`.
pub fn dcm_ecef_to_ned(lat_gd_rad: f64, lon_rad: f64) -> Matrix3<f64> {
    let (sp, cp) = lat_gd_rad.sin_cos();
    let (sl, cl) = lon_rad.sin_cos();
    Matrix3::new(
        -sp * cl,
        -sp * sl,
        cp,
        -sl,
        cl,
        0.0,
        -cp * cl,
        -cp * sl,
        -sp,
    )
}

/// ECEF to the local geocentric (r, theta, phi) unit vectors (up, south, east):
/// `(v_r, v_theta, v_phi) = dcm * v_ecef`.
pub fn dcm_ecef_to_spherical_basis(colat_rad: f64, lon_rad: f64) -> Matrix3<f64> {
    let (st, ct) = colat_rad.sin_cos();
    let (sl, cl) = lon_rad.sin_cos();
    Matrix3::new(st * cl, st * sl, ct, ct * cl, ct * sl, -st, -sl, cl, 0.0)
}

/// The paper's orbital frame from a position and velocity in any inertial-like frame F:
/// rows are Xo, Yo, Zo in F, so that `v_orb = dcm * v_f`. `None` when r and v are parallel or zero.
pub fn dcm_inertial_to_orbital(r: &Vector3<f64>, v: &Vector3<f64>) -> Option<Matrix3<f64>> {
    let z_o = r.try_normalize(1e-12)?;
    let y_o = r.cross(v).try_normalize(1e-12)?;
    let x_o = y_o.cross(&z_o);
    Some(Matrix3::from_rows(&[
        x_o.transpose(),
        y_o.transpose(),
        z_o.transpose(),
    ]))
}

/// Angular rate of the orbital frame about Yo for a two-body orbit, |r x v| / |r|^2, rad/s,
/// with r in km and v in km/s.
pub fn orbital_rate_rad_s(r_km: &Vector3<f64>, v_km_s: &Vector3<f64>) -> f64 {
    r_km.cross(v_km_s).norm() / r_km.norm_squared()
}

/// The paper's (q1, q2, q3, q0), scalar last, of a `q_orb_to_body` (see the module conventions).
pub fn paper_components(q_orb_to_body: &UnitQuaternion<f64>) -> [f64; 4] {
    let q = q_orb_to_body.quaternion();
    // L is the conjugate of nalgebra's q: the same rotation read as body-to-orbital in Hamilton terms.
    let sign = if q.w < 0.0 { -1.0 } else { 1.0 }; // report the hemisphere with q0 >= 0
    [-q.i * sign, -q.j * sign, -q.k * sign, q.w * sign]
}

/// A `q_orb_to_body` from the paper's (q1, q2, q3, q0), scalar last; normalised on the way in.
pub fn from_paper_components(l: [f64; 4]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(Quaternion::new(l[3], -l[0], -l[1], -l[2]))
}

/// The paper's A(L) = (q0^2 - |q|^2) I + 2 q q^T - 2 q0 [q x], evaluated from the components directly.
pub fn paper_attitude_matrix(l: [f64; 4]) -> Matrix3<f64> {
    let q = Vector3::new(l[0], l[1], l[2]);
    let q0 = l[3];
    Matrix3::identity() * (q0 * q0 - q.norm_squared()) + q * q.transpose() * 2.0
        - q.cross_matrix() * (2.0 * q0)
}

/// The rows of a 3x3 matrix, `rows[r][c] = m[(r, c)]` (the documents write matrices by rows).
pub fn rows_of(m: &Matrix3<f64>) -> [[f64; 3]; 3] {
    [0, 1, 2].map(|r| [m[(r, 0)], m[(r, 1)], m[(r, 2)]])
}

/// The matrix of its rows, the inverse of [`rows_of`].
pub fn matrix_of_rows(rows: &[[f64; 3]; 3]) -> Matrix3<f64> {
    Matrix3::from_fn(|r, c| rows[r][c])
}

/// The rotation matrix of a `q_orb_to_body`: `b_body = m * b_orb`.
pub fn dcm_of(q: &UnitQuaternion<f64>) -> Matrix3<f64> {
    *Rotation3::from(*q).matrix()
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const ORTHO_TOL: f64 = 1e-12; // round-off of a product of a few 3x3 rotations
    const GEODETIC_TOL_KM: f64 = 1e-9; // 1 micrometre round trip

    fn orthonormal(m: &Matrix3<f64>) -> bool {
        (m * m.transpose() - Matrix3::identity()).abs().max() < ORTHO_TOL
            && (m.determinant() - 1.0).abs() < ORTHO_TOL
    }

    proptest! {
        #[test]
        fn geodetic_round_trip(lat in -90.0f64..=90.0, lon in -180.0f64..180.0, alt in -5.0f64..2000.0) {
            let g = Geodetic { lat_gd_rad: lat.to_radians(), lon_rad: lon.to_radians(), alt_km: alt };
            let r = geodetic_to_ecef_km(&g);
            let back = geodetic_to_ecef_km(&ecef_to_geodetic(&r));
            prop_assert!((back - r).norm() < GEODETIC_TOL_KM, "{:e}", (back - r).norm());
        }

        #[test]
        fn frame_rotations_are_orthonormal(lat in -90.0f64..=90.0, lon in -180.0f64..180.0,
                gmst in 0.0f64..6.3, rx in -8e3f64..8e3, ry in -8e3f64..8e3, rz in -8e3f64..8e3,
                vx in -8.0f64..8.0, vy in -8.0f64..8.0, vz in -8.0f64..8.0) {
            prop_assert!(orthonormal(&dcm_teme_to_ecef(gmst)));
            prop_assert!(orthonormal(&dcm_ecef_to_ned(lat.to_radians(), lon.to_radians())));
            prop_assert!(orthonormal(&dcm_ecef_to_spherical_basis((90.0 - lat).to_radians(), lon.to_radians())));
            if let Some(m) = dcm_inertial_to_orbital(&Vector3::new(rx, ry, rz), &Vector3::new(vx, vy, vz)) {
                prop_assert!(orthonormal(&m));
            }
        }

        #[test]
        fn paper_quaternion_round_trips_and_matches_a(l0 in -1.0f64..1.0, l1 in -1.0f64..1.0,
                l2 in -1.0f64..1.0, l3 in 0.01f64..1.0) {
            let n = (l0 * l0 + l1 * l1 + l2 * l2 + l3 * l3).sqrt();
            let l = [l0 / n, l1 / n, l2 / n, l3 / n];
            let q = from_paper_components(l);
            let back = paper_components(&q);
            for k in 0..4 { prop_assert!((back[k] - l[k]).abs() < 1e-12); }
            prop_assert!((dcm_of(&q) - paper_attitude_matrix(l)).abs().max() < 1e-12);
        }
    }

    #[test]
    fn ned_axes_at_the_equator_and_greenwich() {
        let m = dcm_ecef_to_ned(0.0, 0.0);
        // North is +Z, east is +Y, down is -X.
        assert!((m * Vector3::z() - Vector3::x()).norm() < ORTHO_TOL);
        assert!((m * Vector3::y() - Vector3::y()).norm() < ORTHO_TOL);
        assert!((m * Vector3::x() + Vector3::z()).norm() < ORTHO_TOL);
    }

    #[test]
    fn orbital_frame_of_a_circular_equatorial_orbit() {
        let r = Vector3::new(7000.0, 0.0, 0.0);
        let v = Vector3::new(0.0, 7.5, 0.0);
        let m = dcm_inertial_to_orbital(&r, &v).unwrap();
        assert!((m * v.normalize() - Vector3::x()).norm() < ORTHO_TOL); // Xo along the velocity
        assert!((m * Vector3::z() - Vector3::y()).norm() < ORTHO_TOL); // Yo along the orbit normal
        assert!((orbital_rate_rad_s(&r, &v) - 7.5 / 7000.0).abs() < 1e-15);
    }
}
