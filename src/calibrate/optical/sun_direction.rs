//! The Sun direction in body axes from the calibrated photodiodes, sample by sample.
//!
//! Each lit photodiode output is turned into the projection of the Sun on its normal, with the
//! albedo share of the fit removed:
//!
//! ```text
//! S_p = (I_p - dark_p - g_p I0_p E_p) / (I0_p illum),     sigma_S = residual_rms_p / (I0_p illum)
//! ```
//!
//! A photodiode sees the Sun when `S_p` exceeds [`SunDirectionSettings::seen_fraction`] of the
//! cosine of its cone half-angle (inside the cone S >= cos(half angle); outside it is 0 up to noise).
//! The weighted least squares `n_p . s = S_p` over the photodiodes that see the Sun gives s:
//! - with normals spanning three dimensions, directly, then normalised;
//! - with normals spanning a plane, from the in-plane part p and |s| = 1, which leaves the sign of the
//!   out-of-plane part z = sqrt(1 - |p|^2) open: a sign is kept when only one candidate is consistent
//!   with the photodiodes that do not see the Sun; when both are, and they are at most
//!   [`SunDirectionSettings::ambiguity_max_rad`] apart, p / |p| is used with the out-of-plane
//!   angle added to its uncertainty (asin of z at one sigma of z^2 = 1 - |p|^2, which is large when
//!   |p| is near 1); otherwise the sample is ambiguous;
//! - with fewer, the sample is underdetermined.
//!
//! The uncertainty is the 1-sigma angle (isotropic: the root of half the trace of the tangential
//! covariance) from the photodiode residuals.
//!
//! # Frames
//! Body axes. The albedo share comes from the attitude the calibration was run with.

use nalgebra::{Matrix3, Vector3};
use serde::Serialize;

use super::geometry::PassGeometry;
use super::photodiode::PhotodiodeCalibration;
use crate::spacecraft::Photodiode;

/// Relative singular-value floor below which a direction of the normals counts as missing.
const RANK_TOL_REL: f64 = 1e-6;

/// Settings of the Sun direction estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SunDirectionSettings {
    /// A photodiode sees the Sun when S exceeds this fraction of cos(half angle). Default 0.5.
    pub seen_fraction: f64,
    /// Largest separation of the two sign candidates that still gives an estimate, rad. Default 10 deg.
    pub ambiguity_max_rad: f64,
    /// Smallest lit fraction of the Sun for an estimate. Default 0.5.
    pub illum_min: f64,
}

impl Default for SunDirectionSettings {
    fn default() -> Self {
        Self {
            seen_fraction: 0.5,
            ambiguity_max_rad: 10f64.to_radians(),
            illum_min: 0.5,
        }
    }
}

impl SunDirectionSettings {
    /// Checks the ranges: fractions in (0, 1], ambiguity in [0, pi].
    pub fn validate(&self) -> super::Result<()> {
        use super::check_setting as check;
        let frac = |v: f64| v > 0.0 && v <= 1.0;
        check(
            "sun.seen_fraction",
            self.seen_fraction,
            frac(self.seen_fraction),
            "(0, 1]",
        )?;
        let a = self.ambiguity_max_rad;
        check(
            "sun.ambiguity_max_rad",
            a,
            (0.0..=std::f64::consts::PI).contains(&a),
            "[0, pi]",
        )?;
        check(
            "sun.illum_min",
            self.illum_min,
            frac(self.illum_min),
            "(0, 1]",
        )
    }
}

/// One Sun direction, for the attitude reconstruction and the validation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SunObservation {
    /// 0-based telemetry sample.
    pub index: usize,
    /// Unit vector to the Sun, body axes.
    pub sun_body_unit: Vector3<f64>,
    /// 1-sigma angular uncertainty, rad.
    pub sigma_rad: f64,
    /// Photodiodes that saw the Sun.
    pub sensors_used: usize,
}

/// The Sun directions of a pass and why the other lit samples gave none.
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct SunDirections {
    /// The estimates, in sample order.
    pub observations: Vec<SunObservation>,
    /// Lit samples considered.
    pub lit_samples: usize,
    /// Lit samples where no photodiode saw the Sun.
    pub unseen: usize,
    /// Lit samples whose photodiodes seeing the Sun span fewer than two directions.
    pub underdetermined: usize,
    /// Lit samples left with two sign candidates too far apart.
    pub ambiguous: usize,
}

/// One photodiode's projection at one sample.
struct Projection {
    normal: Vector3<f64>,
    value: f64,
    sigma: f64,
    seen: bool,
    cos_half: f64,
}

/// Estimates the Sun direction at every lit sample from the calibrated photodiodes.
pub fn estimate(
    outputs: &[Vec<Option<f64>>],
    photodiodes: &[Photodiode],
    calibrations: &[PhotodiodeCalibration],
    geometry: &PassGeometry,
    settings: &SunDirectionSettings,
) -> SunDirections {
    let mut out = SunDirections::default();
    for (k, row) in outputs.iter().enumerate().take(geometry.len()) {
        let illum = geometry.illum[k];
        if illum < settings.illum_min {
            continue;
        }
        out.lit_samples += 1;
        let projections: Vec<Projection> = photodiodes
            .iter()
            .zip(calibrations)
            .enumerate()
            .filter_map(|(p, (pd, cal))| {
                let v = row.get(p).copied().flatten()?;
                project(pd, cal, v, geometry.albedo_rel[k][p], illum, settings)
            })
            .collect();
        match solve(&projections, settings) {
            Solve::Estimate(s, sigma_rad, used) => out.observations.push(SunObservation {
                index: k,
                sun_body_unit: s,
                sigma_rad,
                sensors_used: used,
            }),
            Solve::Unseen => out.unseen += 1,
            Solve::Underdetermined => out.underdetermined += 1,
            Solve::Ambiguous => out.ambiguous += 1,
        }
    }
    out
}

fn project(
    pd: &Photodiode,
    cal: &PhotodiodeCalibration,
    output: f64,
    albedo_rel: f64,
    illum: f64,
    settings: &SunDirectionSettings,
) -> Option<Projection> {
    let (response, residual_rms_counts) = (cal.response()?, cal.residual_rms_counts?);
    if !(cal.status.is_usable() && response.i0_counts > 0.0 && output.is_finite()) {
        return None;
    }
    let scale = response.i0_counts * illum;
    let value = response.projection(output, illum, albedo_rel);
    let cos_half = pd.half_angle_rad.cos();
    Some(Projection {
        normal: pd.normal_body.normalize(),
        value,
        sigma: (residual_rms_counts / scale).max(f64::MIN_POSITIVE),
        seen: value > settings.seen_fraction * cos_half,
        cos_half,
    })
}

enum Solve {
    Estimate(Vector3<f64>, f64, usize),
    Unseen,
    Underdetermined,
    Ambiguous,
}

fn solve(projections: &[Projection], settings: &SunDirectionSettings) -> Solve {
    let seen: Vec<&Projection> = projections.iter().filter(|p| p.seen).collect();
    if seen.is_empty() {
        return Solve::Unseen;
    }
    let mut info = Matrix3::zeros();
    let mut rhs = Vector3::zeros();
    for p in &seen {
        let w = 1.0 / (p.sigma * p.sigma);
        info += p.normal * p.normal.transpose() * w;
        rhs += p.normal * (p.value * w);
    }
    let eig = info.symmetric_eigen();
    let max_ev = eig.eigenvalues.max();
    let rank = eig
        .eigenvalues
        .iter()
        .filter(|&&e| e > RANK_TOL_REL * max_ev)
        .count();
    // Pseudo-inverse on the observed directions: covariance and in-span solution.
    let mut cov = Matrix3::zeros();
    for (i, &e) in eig.eigenvalues.iter().enumerate() {
        if e > RANK_TOL_REL * max_ev {
            let v = eig.eigenvectors.column(i);
            cov += v * v.transpose() / e;
        }
    }
    let p = cov * rhs;
    match rank {
        3 => {
            let norm = p.norm();
            let u = p / norm;
            Solve::Estimate(u, tangential_sigma(&cov, &u, norm), seen.len())
        }
        2 => {
            let i_min = eig.eigenvalues.imin();
            let m = eig.eigenvectors.column(i_min).into_owned();
            in_plane(&p, &cov, &m, projections, settings, seen.len())
        }
        _ => Solve::Underdetermined,
    }
}

/// The estimate when the normals seeing the Sun span the plane normal to `m`.
fn in_plane(
    p: &Vector3<f64>,
    cov: &Matrix3<f64>,
    m: &Vector3<f64>,
    projections: &[Projection],
    settings: &SunDirectionSettings,
    used: usize,
) -> Solve {
    let norm = p.norm();
    if norm.is_nan() || norm <= 0.0 {
        return Solve::Underdetermined;
    }
    let z = (1.0 - norm * norm).max(0.0).sqrt();
    let consistent = |s: &Vector3<f64>| {
        projections
            .iter()
            .filter(|q| !q.seen)
            .all(|q| q.normal.dot(s) < q.cos_half + 3.0 * q.sigma)
    };
    let (plus, minus) = (p + m * z, p - m * z);
    let sigma_plane = tangential_sigma(cov, &(p / norm), norm);
    match (consistent(&plus), consistent(&minus)) {
        (true, false) | (false, true) if z > 0.0 => {
            let s = if consistent(&plus) { plus } else { minus };
            // Out of plane, z = sqrt(1 - |p|^2) moves by |p| sigma_|p| / z.
            let sigma_norm = (p.transpose() * cov * p)[(0, 0)].max(0.0).sqrt() / norm;
            let sigma_out = (norm * sigma_norm / z.max(sigma_norm)).min(1.0).asin();
            Solve::Estimate(s.normalize(), sigma_plane.hypot(sigma_out), used)
        }
        _ if 2.0 * z.min(1.0).asin() <= settings.ambiguity_max_rad => {
            // The out-of-plane angle is asin(z) with z^2 = 1 - |p|^2 uncertain by 2 |p| sigma_|p|,
            // which dominates when |p| is near 1.
            let sigma_norm = (p.transpose() * cov * p)[(0, 0)].max(0.0).sqrt() / norm;
            let z_1sigma = (z * z + 2.0 * norm * sigma_norm).min(1.0).sqrt();
            Solve::Estimate(p / norm, sigma_plane.hypot(z_1sigma.asin()), used)
        }
        _ => Solve::Ambiguous,
    }
}

/// Isotropic 1-sigma angle of the direction `u` of a vector of length `norm` with covariance `cov`.
fn tangential_sigma(cov: &Matrix3<f64>, u: &Vector3<f64>, norm: f64) -> f64 {
    let proj = Matrix3::identity() - u * u.transpose();
    let ct = proj * cov * proj;
    (0.5 * ct.trace()).max(0.0).sqrt() / norm
}
