//! The optical sensors' residuals as the validation judges them: per sample, the photodiode outputs
//! and the UV Sun angle predicted from the fitted attitude and the optical calibration, and the IR
//! crossing timing and miss rate, each as a series with its expected spread ([`super::spread`]);
//! the checks themselves are [`super::sensor_checks`].
//!
//! # Units
//! Photodiode outputs in counts, angles in deg, times in s.

use super::error_model::ResidualSeries;
use super::pass::PassData;
use super::sensor_checks::{IrSeries, PhotodiodeSeries, UvSeries};
use super::spread::{self, PhotodiodeTerms};
use crate::attitude::AttitudeFit;
use crate::calibrate::optical::{OpticalCalibration, PassGeometry, PhotodiodeCalibration};
use crate::sensors::cosine_in_cone;
use crate::sensors::ir::CrossingKind;
use crate::spacecraft::Photodiode;

/// Margin inside the UV cone edge for the angle comparison, deg.
const UV_EDGE_MARGIN_DEG: f64 = 2.0;
/// Least margin from a photodiode's cone edge for its residual to be judged, deg: at the edge the
/// predicted output jumps from `I0 cos(half angle)` to nothing, and any attitude error can put a
/// sample on the other side.
pub const PD_EDGE_MARGIN_DEG: f64 = 1.0;
/// The edge margin in attitude sigmas (per axis), when that is larger.
pub const PD_EDGE_MARGIN_SIGMAS: f64 = 4.0;

/// Measured and predicted optical outputs per sample.
pub struct OpticalResiduals {
    /// Predicted photodiode outputs with the albedo term, `[photodiode][sample]`, counts (None
    /// when the calibration has no I0).
    pub pd_predicted: Vec<Vec<Option<f64>>>,
    /// Predicted photodiode outputs without the albedo term, `[photodiode][sample]`, counts.
    pub pd_predicted_no_albedo: Vec<Vec<Option<f64>>>,
    /// UV incidence angle measured and predicted, deg, where they are compared (the measured one
    /// None without a reading or an angle from it).
    pub uv_angle_deg: Vec<(Option<f64>, Option<f64>)>,
    /// The geometry of each photodiode prediction, `[photodiode][sample]` (`None` where it is not
    /// judged: in the penumbra, within the edge margin of the cone, or without a fitted I0 and
    /// albedo gain); [`series`] adds the calibration and noise terms.
    pub pd_terms: Vec<Vec<Option<PhotodiodeGeometry>>>,
}

/// What one photodiode prediction's spread takes from the sample's geometry (the per-sample part
/// of [`PhotodiodeTerms`]; a long pass holds one per photodiode and sample).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhotodiodeGeometry {
    /// Lit fraction of the Sun times the cosine of the incidence (0 outside the cone).
    pub direct: f64,
    /// Sine of the incidence (its sensitivity to a rotation), 0 outside the cone.
    pub sin_incidence: f64,
    /// The albedo share g E the fit predicts, in units of I0.
    pub albedo: f64,
}

/// The optical residuals of a pass at the fitted attitude, with the calibration and the pass's
/// Sun and albedo geometry.
pub fn residuals(
    pass: &PassData<'_>,
    fit: &AttitudeFit,
    cal: &OpticalCalibration,
    g: &PassGeometry,
) -> OpticalResiduals {
    let sc = &pass.spacecraft;
    let mut r = OpticalResiduals {
        pd_predicted: vec![],
        pd_predicted_no_albedo: vec![],
        uv_angle_deg: vec![],
        pd_terms: vec![],
    };
    let margin_rad: Vec<f64> = fit
        .history
        .iter()
        .map(|s| {
            (PD_EDGE_MARGIN_SIGMAS * spread::attitude_axis_sigma_rad(s.sigma_deg))
                .max(PD_EDGE_MARGIN_DEG.to_radians())
        })
        .collect();
    for (p, (pd, c)) in sc.photodiodes.iter().zip(&cal.photodiodes).enumerate() {
        let cos_phi =
            |k: usize| cosine_in_cone(&pd.normal_body, &g.sun_body_unit[k], pd.half_angle_rad);
        let direct = |k: usize| g.illum[k] * cos_phi(k);
        let (with_albedo, without_albedo) = (c.response(), c.response_no_albedo());
        r.pd_predicted.push(
            (0..g.len())
                .map(|k| with_albedo.map(|r| r.counts(g.illum[k], cos_phi(k), g.albedo_rel[k][p])))
                .collect(),
        );
        r.pd_predicted_no_albedo.push(
            (0..g.len())
                .map(|k| without_albedo.map(|r| r.counts(g.illum[k], cos_phi(k), 0.0)))
                .collect(),
        );
        r.pd_terms.push(
            (0..g.len())
                .map(|k| {
                    // judged only with a fitted I0 (the series' scale) and albedo gain
                    c.i0?;
                    let albedo_gain = c.albedo_gain?;
                    let incidence = pd.normal_body.angle(&g.sun_body_unit[k]);
                    let lit = g.illum[k] > 0.0;
                    let near_edge = (incidence - pd.half_angle_rad).abs() < margin_rad[k];
                    if lit && (g.illum[k] < 1.0 || near_edge) {
                        return None;
                    }
                    let inside = lit && incidence < pd.half_angle_rad;
                    Some(PhotodiodeGeometry {
                        direct: direct(k),
                        sin_incidence: if inside { incidence.sin() } else { 0.0 },
                        albedo: albedo_gain * g.albedo_rel[k][p],
                    })
                })
                .collect(),
        );
    }
    if let (Some(uv), Some(u)) = (&sc.uv, &cal.uv) {
        r.uv_angle_deg = uv_angles(pass, uv, u, g);
    }
    r
}

/// The measured and predicted UV Sun angles of each sample, deg (None where not compared: the Sun
/// partly eclipsed or near the edge of the cone; the measured one also without a reading).
fn uv_angles(
    pass: &PassData<'_>,
    uv: &crate::spacecraft::UvSensor,
    u: &crate::calibrate::optical::UvCalibration,
    g: &PassGeometry,
) -> Vec<(Option<f64>, Option<f64>)> {
    let limit = (uv.half_angle_rad.to_degrees() - UV_EDGE_MARGIN_DEG).max(0.0);
    (0..g.len())
        .map(|k| {
            let predicted = uv.axis_body.angle(&g.sun_body_unit[k]).to_degrees();
            let measured = pass.telemetry.uv[k]
                .zip(u.i0.zip(u.dark))
                .and_then(|(v, (i0, dark))| {
                    crate::sensors::uv::angle_from_output(v, i0, dark)
                        .ok()
                        .flatten()
                })
                .map(f64::to_degrees);
            if g.illum[k] >= 1.0 && predicted < limit {
                (measured, Some(predicted))
            } else {
                (None, None)
            }
        })
        .collect()
}

/// The optical residual series with their spread: every photodiode with and without the albedo
/// model, the UV Sun angle, the IR crossing timing and miss rate. The photodiodes' spread terms
/// are taken from `r` (`pd_terms` is empty after): each photodiode's are dropped once its series
/// holds them, so that a long pass does not hold both.
pub fn series(
    pass: &PassData<'_>,
    fit: &AttitudeFit,
    cal: &OpticalCalibration,
    r: &mut OpticalResiduals,
) -> (Vec<PhotodiodeSeries>, Option<UvSeries>, Option<IrSeries>) {
    let sc = &pass.spacecraft;
    let tm = &pass.telemetry;
    let attitude_rad: Vec<f64> = fit
        .history
        .iter()
        .map(|s| spread::attitude_axis_sigma_rad(s.sigma_deg))
        .collect();
    let t = pass.offsets_s();
    let photodiodes = sc
        .photodiodes
        .iter()
        .enumerate()
        .map(|(p, pd)| {
            let terms = r
                .pd_terms
                .get_mut(p)
                .map(std::mem::take)
                .unwrap_or_default();
            photodiode_series(
                pass,
                (p, pd, &cal.photodiodes[p]),
                r,
                terms,
                &t,
                &attitude_rad,
            )
        })
        .collect();
    r.pd_terms = Vec::new();
    let uv = sc.uv.as_ref().map(|uv| UvSeries {
        valid_samples: valid_samples(&tm.uv),
        angle_deg: cal.uv.as_ref().map_or_else(ResidualSeries::new, |u| {
            uv_angle_series(uv, u, r, &t, &attitude_rad)
        }),
    });
    let ir = sc.ir.as_ref().map(|ir| {
        let timing = cal
            .ir
            .as_ref()
            .map(|c| ir_timing_series(pass, fit, ir, c, &attitude_rad));
        IrSeries {
            valid_samples: valid_samples(&tm.ir),
            offset_s: timing.as_ref().map(|t| t.offset_s.clone()),
            timing_s: timing.map(|t| t.residual_s),
            miss_rate: cal.ir.as_ref().and_then(|c| miss_rate(pass, c)),
        }
    });
    (photodiodes, uv, ir)
}

/// The samples with a value.
fn valid_samples(values: &[Option<f64>]) -> usize {
    values.iter().flatten().count()
}

/// Photodiode `p`'s count residuals (with and without the albedo model) with their spread, from
/// its predictions in `r` and its spread terms `terms`.
fn photodiode_series(
    pass: &PassData<'_>,
    (p, pd, c): (usize, &Photodiode, &PhotodiodeCalibration),
    r: &OpticalResiduals,
    terms: Vec<Option<PhotodiodeGeometry>>,
    t: &[f64],
    attitude_rad: &[f64],
) -> PhotodiodeSeries {
    let measured = pass.telemetry.photodiode_series(p);
    let mut out = PhotodiodeSeries {
        name: pd.name.clone(),
        valid_samples: valid_samples(&measured),
        counts: ResidualSeries::new(),
        counts_no_albedo: ResidualSeries::new(),
    };
    let (Some(i0_counts), Some(i0_sigma_counts), Some(dark_sigma_counts)) =
        (c.i0, c.i0_sigma, c.dark_sigma)
    else {
        return out;
    };
    for (k, m) in measured.iter().enumerate() {
        let (Some(m), Some(geometry)) = (m, terms[k]) else {
            continue;
        };
        let s = spread::photodiode_counts(&PhotodiodeTerms {
            noise_counts: pd.noise_counts,
            i0_counts,
            i0_sigma_counts,
            dark_sigma_counts,
            direct: geometry.direct,
            sin_incidence: geometry.sin_incidence,
            albedo: geometry.albedo,
            attitude_rad: attitude_rad[k],
        });
        if let Some(predicted) = r.pd_predicted[p][k] {
            out.counts
                .push_at(t[k], m - predicted, s.independent, s.common);
        }
        if let Some(predicted) = r.pd_predicted_no_albedo[p][k] {
            out.counts_no_albedo
                .push_at(t[k], m - predicted, s.independent, s.common);
        }
    }
    out.counts.shrink_to_fit();
    out.counts_no_albedo.shrink_to_fit();
    out
}

/// The UV Sun angle residuals, deg, with their spread.
fn uv_angle_series(
    uv: &crate::spacecraft::UvSensor,
    u: &crate::calibrate::optical::UvCalibration,
    r: &OpticalResiduals,
    t: &[f64],
    attitude_rad: &[f64],
) -> ResidualSeries {
    let mut angle_deg = ResidualSeries::new();
    let (Some(i0), Some(i0_sigma), Some(dark_sigma)) = (u.i0, u.i0_sigma, u.dark_sigma) else {
        return angle_deg;
    };
    for (k, angles) in r.uv_angle_deg.iter().enumerate() {
        let (Some(m), Some(q)) = *angles else {
            continue;
        };
        let s = spread::uv_angle_rad(
            uv.noise_counts,
            i0,
            i0_sigma,
            dark_sigma,
            q.to_radians(),
            attitude_rad[k],
        );
        angle_deg.push_at(
            t[k],
            m - q,
            s.independent.to_degrees(),
            s.common.to_degrees(),
        );
    }
    angle_deg.shrink_to_fit();
    angle_deg
}

/// The IR crossing time residuals with their spread (the attitude and limb-height errors swept at
/// the boresight's rate across the limb at each crossing), and their offset: the mean residual of
/// the entries and that of the exits averaged, in which a limb height error cancels (it moves
/// entries and exits opposite ways) while late stamps or a turn along the sweep do not.
fn ir_timing_series(
    pass: &PassData<'_>,
    fit: &AttitudeFit,
    ir: &crate::spacecraft::IrHorizonSensor,
    cal: &crate::calibrate::optical::ir_report::IrCalibration,
    attitude_rad: &[f64],
) -> IrTiming {
    let period_s = 1.0 / pass.sample_rate_hz();
    let rates = limb_rate_deg_s(pass, fit, ir);
    let horizon_km = crate::sensors::albedo::EARTH_RADIUS_KM + ir.atmosphere_height_km;
    let mut out = IrTiming::default();
    let (mut entering, mut leaving) = (vec![], vec![]);
    let mut attitude_s = vec![];
    for c in &cal.crossings {
        let (Some(residual), t) = (c.residual_s, c.time) else {
            continue;
        };
        let k = pass
            .telemetry
            .times
            .partition_point(|x| *x < t)
            .min(rates.len().saturating_sub(1));
        let height = spread::limb_height_rad(pass.env[k].orbit.r_teme_km.norm(), horizon_km);
        // no rate across the limb (the limb not in view around the crossing): not judged
        let Some(rate_deg_s) = rates[k] else {
            continue;
        };
        let rate_rad_s = rate_deg_s.to_radians();
        let s = spread::ir_timing_s(period_s, rate_rad_s, attitude_rad[k], height);
        out.residual_s.push_at(
            t.seconds_since(&pass.telemetry.times[0]),
            residual,
            s.independent,
            s.common,
        );
        if s.common.is_finite() {
            attitude_s.push(attitude_rad[k] / rate_rad_s);
            match c.kind {
                CrossingKind::Entering => entering.push(residual),
                CrossingKind::Leaving => leaving.push(residual),
            }
        }
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    if !entering.is_empty()
        && !leaving.is_empty()
        && let Some(q) = crate::validate::Quantiles::of(attitude_s)
    {
        let s = spread::ir_offset_s(period_s, entering.len(), leaving.len(), q.q50);
        out.offset_s.push(
            0.5 * (mean(&entering) + mean(&leaving)),
            s.independent,
            s.common,
        );
    }
    out
}

/// The IR timing residuals and their offset.
#[derive(Debug, Default)]
struct IrTiming {
    residual_s: ResidualSeries,
    offset_s: ResidualSeries,
}

/// Missed predicted crossings over those expected, grazes excluded (None without any expected).
fn miss_rate(
    pass: &PassData<'_>,
    ir: &crate::calibrate::optical::ir_report::IrCalibration,
) -> Option<f64> {
    let expected = ir.predicted.saturating_sub(ir.predicted_in_gaps);
    let grazes = grazing_misses(ir, GRAZE_SAMPLES / pass.sample_rate_hz());
    let misses = ir.missed.saturating_sub(grazes);
    (expected > 0).then(|| misses as f64 / expected as f64)
}

/// A predicted entry and exit closer than this many sample periods is a graze of the limb, below
/// the sensor's resolution: missing both is no fault.
pub const GRAZE_SAMPLES: f64 = 5.0;

/// Missed predictions that come as entry-exit pairs closer than `window_s` (grazes).
fn grazing_misses(
    ir: &crate::calibrate::optical::ir_report::IrCalibration,
    window_s: f64,
) -> usize {
    let mut missed: Vec<(crate::time::Epoch, CrossingKind)> = ir
        .missed_predictions
        .iter()
        .map(|m| (m.time, m.kind))
        .collect();
    missed.sort_by_key(|m| m.0);
    in_grazes(&missed, window_s).iter().filter(|g| **g).count()
}

/// Which of the crossings `events` (time and kind, sorted by time) are in a graze: an entry and
/// an exit, in either order, closer than `window_s`, paired from the first on.
pub fn in_grazes<K: PartialEq>(events: &[(crate::time::Epoch, K)], window_s: f64) -> Vec<bool> {
    let mut grazes = vec![false; events.len()];
    let mut k = 0;
    while k + 1 < events.len() {
        let (a, b) = (&events[k], &events[k + 1]);
        if a.1 != b.1 && b.0.seconds_since(&a.0) < window_s {
            (grazes[k], grazes[k + 1]) = (true, true);
            k += 2;
        } else {
            k += 1;
        }
    }
    grazes
}

/// Rate of the IR boresight's angle from the limb at each sample, deg/s (central differences of the
/// predicted alpha - rho along the fitted attitude; None where it cannot be predicted).
fn limb_rate_deg_s(
    pass: &PassData<'_>,
    fit: &AttitudeFit,
    ir: &crate::spacecraft::IrHorizonSensor,
) -> Vec<Option<f64>> {
    let offsets: Vec<Option<f64>> = pass
        .env
        .iter()
        .zip(&fit.history)
        .map(|(e, s)| {
            let dcm_body_to_teme =
                (crate::frames::dcm_of(&s.q_orb_to_body) * e.dcm_teme_to_orb).transpose();
            crate::sensors::ir::limb_offset_rad(
                ir,
                &(dcm_body_to_teme * ir.axis_body),
                &e.orbit.r_teme_km,
            )
            .ok()
            .map(f64::to_degrees)
        })
        .collect();
    let t = pass.offsets_s();
    (0..offsets.len())
        .map(|k| {
            let (a, b) = (k.saturating_sub(1), (k + 1).min(offsets.len() - 1));
            let (Some(after), Some(before)) = (offsets[b], offsets[a]) else {
                return None;
            };
            (b > a).then(|| ((after - before) / (t[b] - t[a])).abs())
        })
        .collect()
}
