//! The photodiodes as the attitude fit's Sun term: one scalar equation per photodiode and sample,
//! with the error model of each.
//!
//! A photodiode measures one number, the projection of the Sun on its normal. With the albedo share
//! of the photodiode calibration removed (paper eq. (5) solved for the cosine):
//!
//! ```text
//! S_p = (I_p - dark_p - g_p I0_p E_p) / (I0_p illum)
//! lit   (S_p > seen_fraction cos(half angle)):   n_p . s_body = S_p
//! unlit (otherwise):                             n_p . s_body <= cos(half angle)   (one-sided)
//! ```
//!
//! A Sun direction derived from two lit photodiodes has to assume its out-of-plane part (zero when
//! both signs are plausible: up to 5 deg off, the same way for every sample of a tumble phase); the
//! equations carry only what was measured, and one lit photodiode is one equation instead of
//! nothing.
//!
//! # Error model
//! The 1-sigma of `S_p`, each part in units of `S` (fractions of I0 illum), added in quadrature:
//! - the photodiode's white noise, `noise_counts / (I0 illum)` (spacecraft file);
//! - the albedo model's own error, [`ALBEDO_MODEL_ERROR_REL`] of the modelled albedo share
//!   `g I0 E / (I0 illum)`, and the albedo gain's sigma `sigma_g E / illum`;
//! - the photodiode calibration's error: `S sigma_I0 / I0` and `sigma_dark / (I0 illum)`.
//!
//! Photodiodes whose Sun, at the attitude the calibration was run with, is within
//! [`SunProjectionSettings::cone_edge_margin_rad`] of the cone edge give no equation: there the
//! response steps between `cos(half angle)` and 0, which a small attitude error or a soft edge of a
//! real sensor flips.
//!
//! # Units
//! `S`, its sigma and the cosines are dimensionless.
//!
//! # Frames
//! Body axes (normals). The albedo share comes from the attitude the calibration was run with.
//!
//! # References
//! Paper eq. (5) and section 2.2 (120 deg cone, albedo up to 30 % of I0).

use nalgebra::Vector3;
use serde::Serialize;

use super::geometry::PassGeometry;
use super::photodiode::PhotodiodeCalibration;
use crate::spacecraft::Photodiode;

/// Error of the albedo model's share of a photodiode output, as a fraction of that share (1 sigma).
/// The calibration's model is a uniform Lambertian Earth on a 24 x 48 grid with one gain per
/// photodiode; the real Earth's reflectivity varies from about 0.1 (open ocean) to 0.7 (ice,
/// thick cloud) under the footprint, which moves the albedo share about its pass-mean fit by tens
/// of percent; the grid and the attitude the share was computed with add a few percent.
pub const ALBEDO_MODEL_ERROR_REL: f64 = crate::sensors::albedo::MODEL_ERROR_REL;

/// Ratio of the horizontal to the vertical component of the albedo irradiance from one half of the
/// visible cap on a nadir-facing plate (cells weighted by cos(nadir angle) dOmega, the Earth's
/// angular radius 70 deg at 350-400 km: `(2 / pi) (sin^3 eta / 3) / ((1 - cos^3 eta) / 3)` = 0.55,
/// rounded). With each half of the footprint off the model by an independent
/// [`ALBEDO_MODEL_ERROR_REL`] (1 sigma), the albedo irradiance turns by this times
/// `ALBEDO_MODEL_ERROR_REL / sqrt(2)` of its size (1 sigma): the same shift of every lit photodiode's
/// projection in orbital axes (the Sun bias the fit estimates, `AttitudeInput::sun_bias_sigma`).
pub const ALBEDO_HALF_CAP_LEVER: f64 = 0.5;

/// Settings of the equations.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SunProjectionSettings {
    /// A photodiode is lit when S exceeds this fraction of cos(half angle) (as
    /// [`super::sun_direction::SunDirectionSettings::seen_fraction`]). Default 0.5.
    pub seen_fraction: f64,
    /// Smallest lit fraction of the Sun for an equation. Default 0.5.
    pub illum_min: f64,
    /// Photodiodes whose predicted Sun is this close to the cone edge give no equation, rad.
    /// Default 2 deg (as the photodiode calibration's).
    pub cone_edge_margin_rad: f64,
    /// Whether the projections are computed at all (a calibration that no Sun term will use
    /// needs none; a long pass's are large). Default true.
    pub wanted: bool,
}

impl Default for SunProjectionSettings {
    fn default() -> Self {
        Self {
            seen_fraction: 0.5,
            illum_min: 0.5,
            cone_edge_margin_rad: 2f64.to_radians(),
            wanted: true,
        }
    }
}

impl SunProjectionSettings {
    /// Checks the ranges: fractions in (0, 1], margin in [0, pi/2).
    pub fn validate(&self) -> super::Result<()> {
        use super::check_setting as check;
        let frac = |v: f64| v > 0.0 && v <= 1.0;
        check(
            "sun_projection.seen_fraction",
            self.seen_fraction,
            frac(self.seen_fraction),
            "(0, 1]",
        )?;
        check(
            "sun_projection.illum_min",
            self.illum_min,
            frac(self.illum_min),
            "(0, 1]",
        )?;
        check(
            "sun_projection.cone_edge_margin_rad",
            self.cone_edge_margin_rad,
            super::is_margin(self.cone_edge_margin_rad),
            "[0, pi/2)",
        )
    }
}

/// One photodiode's measured projection of the Sun on its normal at one sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SunProjection {
    /// 0-based telemetry sample.
    pub index: usize,
    /// 0-based photodiode.
    pub photodiode: usize,
    /// Unit normal, body axes.
    pub normal_body: Vector3<f64>,
    /// True when the photodiode sees the Sun (an equation); false for a bound.
    pub lit: bool,
    /// S = (I - dark - g I0 E_albedo) / (I0 illum): the cosine of the Sun's angle from the normal
    /// when lit, about 0 when not.
    pub projection: f64,
    /// The modelled albedo share removed from it, `g E / illum` (fractions of I0 illum).
    pub albedo_share: f64,
    /// cos(half angle) of the cone: the bound `n . s <= cos_half_angle` of an unlit photodiode.
    pub cos_half_angle: f64,
    /// 1-sigma of `projection` (module docs: noise, albedo model, calibration).
    pub sigma: f64,
}

/// The equations of every lit sample's photodiodes (lit and unlit), in sample order.
pub fn projections(
    outputs: &[Vec<Option<f64>>],
    photodiodes: &[Photodiode],
    calibrations: &[PhotodiodeCalibration],
    geometry: &PassGeometry,
    settings: &SunProjectionSettings,
) -> Vec<SunProjection> {
    let lit = |k: usize| {
        let illum = geometry.illum[k];
        !illum.is_nan() && illum >= settings.illum_min
    };
    let samples = outputs.len().min(geometry.len());
    // at most one per photodiode of each lit sample: allocated once (a long pass's are many)
    let mut out = Vec::with_capacity((0..samples).filter(|&k| lit(k)).count() * photodiodes.len());
    for k in (0..samples).filter(|&k| lit(k)) {
        let illum = geometry.illum[k];
        for (p, (pd, cal)) in photodiodes.iter().zip(calibrations).enumerate() {
            let Some(v) = outputs[k].get(p).copied().flatten() else {
                continue;
            };
            let edge = geometry.sun_body_unit[k].angle(&pd.normal_body) - pd.half_angle_rad;
            if edge.abs() < settings.cone_edge_margin_rad {
                continue;
            }
            if let Some(mut pr) = project(pd, cal, v, geometry.albedo_rel[k][p], illum, settings) {
                pr.index = k;
                pr.photodiode = p;
                out.push(pr);
            }
        }
    }
    out.shrink_to_fit();
    out
}

/// One photodiode output's projection with its error model; `None` when the calibration is not
/// usable or the output not finite.
fn project(
    pd: &Photodiode,
    cal: &PhotodiodeCalibration,
    output: f64,
    albedo_rel: f64,
    illum: f64,
    settings: &SunProjectionSettings,
) -> Option<SunProjection> {
    let (response, i0_sigma) = (cal.response()?, cal.i0_sigma?);
    let (gain_sigma, dark_sigma) = (cal.albedo_gain_sigma?, cal.dark_sigma?);
    let i0 = response.i0_counts;
    if !(cal.status.is_usable() && i0 > 0.0 && output.is_finite() && pd.half_angle_rad > 0.0) {
        return None;
    }
    let scale = i0 * illum;
    let albedo_share = response.albedo_gain * albedo_rel / illum;
    let value = response.projection(output, illum, albedo_rel);
    let cos_half_angle = pd.half_angle_rad.cos();
    let lit = value > settings.seen_fraction * cos_half_angle;
    let noise = pd.noise_counts / scale;
    let albedo = ALBEDO_MODEL_ERROR_REL * albedo_share;
    let gain = gain_sigma * albedo_rel / illum;
    let i0 = value * i0_sigma / i0;
    let dark = dark_sigma / scale;
    let sigma = [noise, albedo, gain, i0, dark]
        .iter()
        .map(|x| x * x)
        .sum::<f64>()
        .sqrt();
    (sigma.is_finite() && sigma > 0.0).then(|| SunProjection {
        index: 0,
        photodiode: 0,
        normal_body: pd.normal_body.normalize(),
        lit,
        projection: value,
        albedo_share,
        cos_half_angle,
        sigma,
    })
}
