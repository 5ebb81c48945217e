//! Spherical-harmonic synthesis of the main field from Gauss coefficients at one epoch.
//!
//! # Equations
//! V = a sum_n (a/r)^(n+1) sum_m (g_n^m cos m phi + h_n^m sin m phi) P_n^m(cos theta), B = -grad V:
//!
//! ```text
//! B_r     =  sum_n (n+1) (a/r)^(n+2) sum_m (g cos m phi + h sin m phi) P_n^m
//! B_theta = -sum_n       (a/r)^(n+2) sum_m (g cos m phi + h sin m phi) dP_n^m/dtheta
//! B_phi   = -1/sin(theta) sum_n (a/r)^(n+2) sum_m m (h cos m phi - g sin m phi) P_n^m
//! ```
//!
//! with P_n^m the Schmidt semi-normalised associated Legendre functions, by the recursions
//! P_1^1 = sin theta, P_n^n = sqrt((2n-1)/(2n)) sin theta P_{n-1}^{n-1} (n >= 2), and
//! P_n^m = ((2n-1) cos theta P_{n-1}^m - sqrt((n-1)^2 - m^2) P_{n-2}^m) / sqrt(n^2 - m^2) (n > m),
//! differentiated term by term. Within 1e-9 rad of a pole the colatitude is held at 1e-9 rad, where
//! B_phi takes its limit (the position is then less than 7 mm from the pole).

use nalgebra::Vector3;

use super::{GeomagError, IGRF_REFERENCE_RADIUS_KM, MIN_ALT_KM, MIN_RADIUS_KM, Result, nm_index};
use crate::frames::{self, Geodetic, Spherical};

/// Highest degree the synthesis supports (the stack tables are sized for it).
pub const N_MAX_SUPPORTED: usize = 20;
const TABLE: usize = (N_MAX_SUPPORTED + 1) * (N_MAX_SUPPORTED + 2) / 2;
const POLE_COLAT_RAD: f64 = 1e-9;

/// Gauss coefficients at one epoch, with the Legendre recursion constants, ready for synthesis.
#[derive(Debug, Clone)]
pub struct FieldCoefficients {
    year: f64,
    n_max: usize,
    g_nt: Vec<f64>,
    h_nt: Vec<f64>,
    /// (2n-1)/sqrt(n^2-m^2) and sqrt((n-1)^2-m^2)/sqrt(n^2-m^2), per (n, m) with n > m.
    rec_a: Vec<f64>,
    rec_b: Vec<f64>,
    /// sqrt((2n-1)/(2n)) per n.
    diag: Vec<f64>,
}

impl FieldCoefficients {
    /// Coefficients (nT, packed at n(n+1)/2 + m) for degree up to `n_max` at decimal year `year`.
    pub(super) fn new(year: f64, n_max: usize, g_nt: Vec<f64>, h_nt: Vec<f64>) -> Self {
        let n_max = n_max.min(N_MAX_SUPPORTED);
        let size = nm_index(n_max, n_max) + 1;
        let (mut rec_a, mut rec_b) = (vec![0.0; size], vec![0.0; size]);
        for n in 1..=n_max {
            for m in 0..n {
                let d = ((n * n - m * m) as f64).sqrt();
                rec_a[nm_index(n, m)] = (2 * n - 1) as f64 / d;
                rec_b[nm_index(n, m)] = if n >= m + 2 {
                    (((n - 1) * (n - 1) - m * m) as f64).sqrt() / d
                } else {
                    0.0
                };
            }
        }
        let diag = (0..=n_max)
            .map(|n| {
                if n >= 2 {
                    ((2 * n - 1) as f64 / (2 * n) as f64).sqrt()
                } else {
                    1.0
                }
            })
            .collect();
        Self {
            year,
            n_max,
            g_nt,
            h_nt,
            rec_a,
            rec_b,
            diag,
        }
    }

    /// The decimal year these coefficients are for.
    pub fn year(&self) -> f64 {
        self.year
    }

    /// g_n^m in nT.
    pub fn g_nt(&self, n: usize, m: usize) -> f64 {
        self.g_nt[nm_index(n, m)]
    }

    /// h_n^m in nT.
    pub fn h_nt(&self, n: usize, m: usize) -> f64 {
        self.h_nt[nm_index(n, m)]
    }

    /// Field (B_r, B_theta, B_phi) in nT at a geocentric spherical position.
    pub fn field_spherical_nt(&self, s: &Spherical) -> Result<Vector3<f64>> {
        if s.r_km.is_nan() || s.r_km < MIN_RADIUS_KM {
            return Err(GeomagError::BelowSurface {
                what: format!("radius {:.3} km", s.r_km),
            });
        }
        let theta = s
            .colat_rad
            .clamp(POLE_COLAT_RAD, std::f64::consts::PI - POLE_COLAT_RAD);
        let (st, ct) = theta.sin_cos();
        let (s1, c1) = s.lon_rad.sin_cos();
        let mut cos_m = [0.0; N_MAX_SUPPORTED + 1];
        let mut sin_m = [0.0; N_MAX_SUPPORTED + 1];
        cos_m[0] = 1.0;
        for m in 1..=self.n_max {
            cos_m[m] = cos_m[m - 1] * c1 - sin_m[m - 1] * s1;
            sin_m[m] = sin_m[m - 1] * c1 + cos_m[m - 1] * s1;
        }
        let mut p = [0.0; TABLE];
        let mut dp = [0.0; TABLE];
        p[0] = 1.0;
        let ar = IGRF_REFERENCE_RADIUS_KM / s.r_km;
        let mut ar_n2 = ar * ar;
        let (mut b_r, mut b_t, mut b_p) = (0.0, 0.0, 0.0);
        for n in 1..=self.n_max {
            ar_n2 *= ar;
            let (mut sum_r, mut sum_t, mut sum_p) = (0.0, 0.0, 0.0);
            for m in 0..=n {
                let k = nm_index(n, m);
                if m == n {
                    let kd = nm_index(n - 1, n - 1);
                    let d = self.diag[n];
                    let (pd, dpd) = if n == 1 { (1.0, 0.0) } else { (p[kd], dp[kd]) };
                    p[k] = if n == 1 { st } else { d * st * pd };
                    dp[k] = if n == 1 { ct } else { d * (ct * pd + st * dpd) };
                } else {
                    let k1 = nm_index(n - 1, m);
                    let (p2, dp2) = if n >= m + 2 {
                        (p[nm_index(n - 2, m)], dp[nm_index(n - 2, m)])
                    } else {
                        (0.0, 0.0)
                    };
                    p[k] = self.rec_a[k] * ct * p[k1] - self.rec_b[k] * p2;
                    dp[k] = self.rec_a[k] * (ct * dp[k1] - st * p[k1]) - self.rec_b[k] * dp2;
                }
                let (g, h) = (self.g_nt[k], self.h_nt[k]);
                let gc = g * cos_m[m] + h * sin_m[m];
                sum_r += gc * p[k];
                sum_t += gc * dp[k];
                sum_p += m as f64 * (h * cos_m[m] - g * sin_m[m]) * p[k];
            }
            b_r += (n + 1) as f64 * ar_n2 * sum_r;
            b_t -= ar_n2 * sum_t;
            b_p -= ar_n2 * sum_p;
        }
        Ok(Vector3::new(b_r, b_t, b_p / st))
    }

    /// Field in ECEF components, nT, at an ECEF position in km.
    pub fn field_ecef_nt(&self, r_ecef_km: &Vector3<f64>) -> Result<Vector3<f64>> {
        let s = frames::ecef_to_spherical(r_ecef_km);
        let b_sph = self.field_spherical_nt(&s)?;
        let theta = s
            .colat_rad
            .clamp(POLE_COLAT_RAD, std::f64::consts::PI - POLE_COLAT_RAD);
        Ok(frames::dcm_ecef_to_spherical_basis(theta, s.lon_rad).transpose() * b_sph)
    }

    /// Field in local geodetic north, east, down components, nT.
    pub fn field_ned_nt(&self, g: &Geodetic) -> Result<Vector3<f64>> {
        if g.alt_km.is_nan() || g.alt_km < MIN_ALT_KM {
            return Err(GeomagError::BelowSurface {
                what: format!("height {:.3} km", g.alt_km),
            });
        }
        let b_ecef = self.field_ecef_nt(&frames::geodetic_to_ecef_km(g))?;
        Ok(frames::dcm_ecef_to_ned(g.lat_gd_rad, g.lon_rad) * b_ecef)
    }
}

#[cfg(test)]
mod tests {
    use super::super::IgrfModel;
    use super::*;
    use proptest::prelude::*;

    const FRAME_TOL_NT: f64 = 1e-6; // round-off of rotating a 60 000 nT vector

    #[test]
    fn dipole_term_alone_matches_the_closed_form() {
        // Only g_1^0: B_r = 2 g (a/r)^3 cos(theta), B_theta = g (a/r)^3 sin(theta), B_phi = 0.
        let mut g = vec![0.0; 3];
        g[nm_index(1, 0)] = -30_000.0;
        let c = FieldCoefficients::new(2000.0, 1, g, vec![0.0; 3]);
        let s = Spherical {
            r_km: 7000.0,
            colat_rad: 0.7,
            lon_rad: 1.1,
        };
        let b = c.field_spherical_nt(&s).unwrap();
        let k = (IGRF_REFERENCE_RADIUS_KM / 7000.0).powi(3) * -30_000.0;
        assert!((b.x - 2.0 * k * 0.7f64.cos()).abs() < 1e-9);
        assert!((b.y - k * 0.7f64.sin()).abs() < 1e-9);
        assert!(b.z.abs() < 1e-9);
    }

    #[test]
    fn refuses_positions_below_the_surface() {
        let c = IgrfModel::igrf14()
            .unwrap()
            .at_decimal_year(2017.5)
            .unwrap();
        let deep = Geodetic {
            lat_gd_rad: 0.3,
            lon_rad: 0.2,
            alt_km: -5.0,
        };
        assert!(matches!(
            c.field_ned_nt(&deep),
            Err(GeomagError::BelowSurface { .. })
        ));
        assert!(c.field_ecef_nt(&Vector3::new(100.0, 0.0, 0.0)).is_err());
        assert!(c.field_ecef_nt(&Vector3::new(f64::NAN, 0.0, 0.0)).is_err());
    }

    proptest! {
        #[test]
        fn magnitude_is_the_same_in_every_frame(lat in -90.0f64..=90.0, lon in -180.0f64..=180.0,
                alt in 0.0f64..1000.0, year in 1900.0f64..2030.0) {
            let model = IgrfModel::igrf14().unwrap();
            let c = model.at_decimal_year(year).unwrap();
            let g = Geodetic { lat_gd_rad: lat.to_radians(), lon_rad: lon.to_radians(), alt_km: alt };
            let r = frames::geodetic_to_ecef_km(&g);
            let ned = c.field_ned_nt(&g).unwrap();
            let ecef = c.field_ecef_nt(&r).unwrap();
            let sph = c.field_spherical_nt(&frames::ecef_to_spherical(&r)).unwrap();
            prop_assert!((ned.norm() - ecef.norm()).abs() < FRAME_TOL_NT);
            prop_assert!((sph.norm() - ecef.norm()).abs() < FRAME_TOL_NT);
            prop_assert!(ned.norm() > 15_000.0 && ned.norm() < 70_000.0);
        }
    }
}
