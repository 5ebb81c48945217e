//! The photodiode Sun equations of an arc for the Sun term ([`super::refine`]): the equations of
//! its samples, the prior sigmas of the fitted photodiode offsets and Sun bias, and the residuals
//! of the equations at a fitted attitude (their correlation times and their k-sigma screening).

use nalgebra::Vector3;

use crate::attitude::sun_photodiodes::integrated_autocorrelation;
use crate::attitude::{AttitudeFit, AttitudeInput, PhotodiodeSun, PhotodiodeSunEquation};
use crate::calibrate::optical::sun_projection::{ALBEDO_HALF_CAP_LEVER, ALBEDO_MODEL_ERROR_REL};
use crate::calibrate::optical::{OpticalCalibration, SunProjection};
use crate::pipeline::context::PassContext;

/// The photodiode Sun term of one arc, built from the optical calibration's projections before
/// the arcs are fitted (the projections are then not held through the fits): the equations of its
/// samples and the prior sigmas of the fitted offsets and Sun bias.
pub struct ArcEquations {
    /// One list per sample of the arc (`AttitudeInput::sun_photodiodes`).
    pub(super) equations: Vec<Vec<PhotodiodeSunEquation>>,
    /// `AttitudeInput::sun_photodiode_normals_body`: the spacecraft's photodiodes' unit normals.
    pub(super) normals_body: Vec<Vector3<f64>>,
    /// `AttitudeInput::sun_offset_sigmas`.
    pub(super) offset_sigmas: Vec<f64>,
    /// `AttitudeInput::sun_bias_sigma`.
    pub(super) bias_sigma: Option<f64>,
}

/// The Sun term of the arc of samples `first..first + n` from the optical calibration and its
/// photodiode projections.
pub fn arc_equations(
    ctx: &PassContext,
    optical: &OpticalCalibration,
    projections: &[SunProjection],
    first: usize,
    n: usize,
) -> ArcEquations {
    ArcEquations {
        equations: equations_of(projections, first, n),
        normals_body: (ctx.spacecraft.photodiodes.iter())
            .map(|pd| pd.normal_body.normalize())
            .collect(),
        offset_sigmas: offset_sigmas(ctx, optical, projections, first, n),
        bias_sigma: bias_sigma(projections, first, n),
    }
}

/// The photodiode equations of samples `first..first + n`, one list per sample.
fn equations_of(
    projections: &[SunProjection],
    first: usize,
    n: usize,
) -> Vec<Vec<PhotodiodeSunEquation>> {
    let mut out = vec![vec![]; n];
    // one sample's projections are consecutive: each list is allocated at its size (a long
    // pass has one per lit sample)
    for sample in projections.chunk_by(|a, b| a.index == b.index) {
        let k = sample[0].index;
        if (first..first + n).contains(&k) {
            out[k - first] = sample.iter().map(equation_of).collect();
        }
    }
    out
}

/// The attitude fit's equation of one projection.
fn equation_of(p: &SunProjection) -> PhotodiodeSunEquation {
    PhotodiodeSunEquation {
        photodiode: p.photodiode,
        kind: if p.lit {
            PhotodiodeSun::Lit {
                projection: p.projection,
            }
        } else {
            PhotodiodeSun::Unlit {
                cos_half_angle: p.cos_half_angle,
            }
        },
        sigma: p.sigma,
    }
}

/// The prior 1-sigma of each photodiode's projection offset (`AttitudeInput::sun_offset_sigmas`):
/// the dark level's sigma over I0, and [`ALBEDO_MODEL_ERROR_REL`] of the photodiode's mean modelled
/// albedo share over the arc's projections (the dark level and the albedo gain absorb the albedo
/// model's error on the samples the photodiode calibration fits), at least the noise over I0.
fn offset_sigmas(
    ctx: &PassContext,
    optical: &OpticalCalibration,
    projections: &[SunProjection],
    first: usize,
    n: usize,
) -> Vec<f64> {
    let mut share = vec![(0.0, 0usize); optical.photodiodes.len()];
    for p in projections
        .iter()
        .filter(|p| (first..first + n).contains(&p.index))
    {
        if let Some(s) = share.get_mut(p.photodiode) {
            s.0 += p.albedo_share.abs();
            s.1 += 1;
        }
    }
    optical
        .photodiodes
        .iter()
        .zip(&ctx.spacecraft.photodiodes)
        .zip(share)
        .map(|((cal, pd), (sum, count))| {
            let i0 = cal.i0.filter(|i0| *i0 > 0.0).unwrap_or(pd.i0_counts);
            let albedo = ALBEDO_MODEL_ERROR_REL * sum / count.max(1) as f64;
            let dark = cal.dark_sigma.map_or(0.0, |s| s / i0);
            dark.hypot(albedo).max(pd.noise_counts / i0)
        })
        .collect()
}

/// The prior 1-sigma of each orbital-axes component of the bias of the photodiodes' Sun
/// (`AttitudeInput::sun_bias_sigma`): `ALBEDO_MODEL_ERROR_REL / sqrt(2)` times
/// [`ALBEDO_HALF_CAP_LEVER`] of the mean modelled albedo share of the arc's lit equations (two
/// halves of the footprint, each off by an independent [`ALBEDO_MODEL_ERROR_REL`]). A part of the footprint brighter or
/// darker than the model shifts every lit photodiode's projection the same way in orbital axes, a
/// Sun direction off by a fixed vector that no number of samples averages out; None without lit
/// equations.
fn bias_sigma(projections: &[SunProjection], first: usize, n: usize) -> Option<f64> {
    let (sum, count) = projections
        .iter()
        .filter(|p| p.lit && (first..first + n).contains(&p.index))
        .fold((0.0, 0usize), |(s, c), p| (s + p.albedo_share.abs(), c + 1));
    let sigma =
        ALBEDO_MODEL_ERROR_REL * std::f64::consts::FRAC_1_SQRT_2 * ALBEDO_HALF_CAP_LEVER * sum
            / count.max(1) as f64;
    (count > 0 && sigma > 0.0).then_some(sigma)
}

/// Per photodiode (`count` of them), the integrated autocorrelation time of its lit equations'
/// residuals at the fitted attitude, in equation order (the gaps between lit runs ignored).
pub(super) fn correlation_times(
    input: &AttitudeInput,
    fit: &AttitudeFit,
    count: usize,
) -> Vec<f64> {
    let offsets = fit.xi.sun_photodiode_offsets.as_deref().unwrap_or(&[]);
    let bias = fit.xi.sun_bias_orb.unwrap_or_else(Vector3::zeros);
    let mut series = vec![vec![]; count];
    for (k, equations) in input.sun_photodiodes.iter().enumerate() {
        let Some(h) = fit.history.get(k) else { break };
        let s_body = h.q_orb_to_body * (input.sun_orb_unit[k] + bias);
        for e in equations.iter().filter(|e| e.is_lit()) {
            if let Some(s) = series.get_mut(e.photodiode) {
                s.push(e.residual(input.sun_normal(e).dot(&s_body), offsets));
            }
        }
    }
    series
        .iter()
        .map(|s| integrated_autocorrelation(s))
        .collect()
}

/// The residual in sigmas of every active photodiode equation of `input` at the fitted attitude
/// (one degree of freedom each; `None` for a bound that holds), flattened in sample order, with
/// the (sample, equation) of each.
pub(super) fn photodiode_residuals(
    input: &AttitudeInput,
    fit: &AttitudeFit,
) -> (Vec<Option<f64>>, Vec<(usize, usize)>) {
    let (mut norms, mut at) = (vec![], vec![]);
    let offsets = fit.xi.sun_photodiode_offsets.as_deref().unwrap_or(&[]);
    let bias = fit.xi.sun_bias_orb.unwrap_or_else(Vector3::zeros);
    for (k, equations) in input.sun_photodiodes.iter().enumerate() {
        let Some(h) = fit.history.get(k) else { break };
        let s_body = h.q_orb_to_body * (input.sun_orb_unit[k] + bias);
        for (j, e) in equations.iter().enumerate() {
            let n_dot_s = input.sun_normal(e).dot(&s_body);
            norms.push(
                e.is_active(n_dot_s)
                    .then(|| e.residual(n_dot_s, offsets).abs()),
            );
            at.push((k, j));
        }
    }
    (norms, at)
}
