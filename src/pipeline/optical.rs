//! The optical step of a pass: photodiode, UV and IR calibration with the fitted attitude, and the
//! per-sample predictions the validation and the report compare with the measurements.

use nalgebra::UnitQuaternion;

use super::checks::{Check, NOISE_MULTIPLE, Threshold, ThresholdSource};
use super::context::PassContext;
use super::{PipelineError, Result};
use crate::attitude::AttitudeFit;
use crate::calibrate::optical::{
    self, EarthAlbedo, OpticalCalibration, OpticalInputs, OpticalSample, OpticalSettings,
    PassGeometry,
};
use crate::frames::from_paper_components;
use crate::sensors::cosine_in_cone;

/// The albedo of the model Earth the photodiode fit regresses on.
pub const MODEL_ALBEDO: f64 = 0.3;
/// Photodiode residual threshold beyond the noise: a fraction of I0 (attitude error, albedo model).
pub const PD_I0_FRACTION: f64 = 0.05;
/// UV Sun-angle threshold on q95, deg.
pub const UV_ANGLE_DEG: f64 = 2.0;
/// Least fraction of predicted IR crossings that must be detected.
pub const IR_MATCH_RATE_MIN: f64 = 0.9;
/// Margin inside the UV cone edge for the angle comparison, deg.
const UV_EDGE_MARGIN_DEG: f64 = 2.0;

/// Measured and predicted optical outputs per sample.
pub struct OpticalResiduals {
    /// Predicted photodiode outputs with the albedo term, `[photodiode][sample]`, counts.
    pub pd_predicted: Vec<Vec<f64>>,
    /// Predicted photodiode outputs without the albedo term, `[photodiode][sample]`, counts.
    pub pd_predicted_no_albedo: Vec<Vec<f64>>,
    /// UV incidence angle measured and predicted, deg (NaN where not comparable).
    pub uv_angle_deg: Vec<(f64, f64)>,
}

/// Calibrates the optical sensors with the fitted attitude.
pub fn calibrate(
    ctx: &PassContext,
    fit: &AttitudeFit,
) -> Result<(OpticalCalibration, OpticalResiduals)> {
    let samples: Vec<OpticalSample> = ctx.env.iter().map(OpticalSample::from).collect();
    let q: Vec<UnitQuaternion<f64>> = fit
        .history
        .iter()
        .map(|s| from_paper_components(s.q_orb_to_body))
        .collect();
    let settings = OpticalSettings::default();
    let step = |e: optical::OpticalError| PipelineError::Step {
        step: "optical calibration",
        reason: e.to_string(),
    };
    let albedo = EarthAlbedo::uniform(MODEL_ALBEDO, settings.albedo_grid).map_err(step)?;
    let inputs = OpticalInputs {
        telemetry: &ctx.telemetry,
        samples: &samples,
        q_orb_to_body: &q,
        spacecraft: &ctx.spacecraft,
    };
    // One albedo table serves the calibration and the predictions the checks compare with.
    let geometry =
        PassGeometry::new(&samples, &q, &ctx.spacecraft.photodiodes, &albedo).map_err(step)?;
    let cal = optical::calibrate_with_geometry(&inputs, &geometry, &settings).map_err(step)?;
    let residuals = residuals(ctx, &cal, &geometry);
    Ok((cal, residuals))
}

fn residuals(ctx: &PassContext, cal: &OpticalCalibration, g: &PassGeometry) -> OpticalResiduals {
    let sc = &ctx.spacecraft;
    let mut r = OpticalResiduals {
        pd_predicted: vec![],
        pd_predicted_no_albedo: vec![],
        uv_angle_deg: vec![],
    };
    for (p, (pd, c)) in sc.photodiodes.iter().zip(&cal.photodiodes).enumerate() {
        let direct = |k: usize| {
            g.illum[k] * cosine_in_cone(&pd.normal_body, &g.sun_body_unit[k], pd.half_angle_rad)
        };
        r.pd_predicted.push(
            (0..g.len())
                .map(|k| c.dark + c.i0 * (direct(k) + c.albedo_gain * g.albedo_rel[k][p]))
                .collect(),
        );
        r.pd_predicted_no_albedo.push(
            (0..g.len())
                .map(|k| c.dark_no_albedo + c.i0_no_albedo * direct(k))
                .collect(),
        );
    }
    if let (Some(uv), Some(u)) = (&sc.uv, &cal.uv) {
        let limit = (uv.half_angle_rad.to_degrees() - UV_EDGE_MARGIN_DEG).max(0.0);
        r.uv_angle_deg = (0..g.len())
            .map(|k| {
                let predicted = uv.axis_body.angle(&g.sun_body_unit[k]).to_degrees();
                let measured = ctx.telemetry.uv[k]
                    .and_then(|v| {
                        crate::sensors::uv::angle_from_output(v, u.i0, u.dark)
                            .ok()
                            .flatten()
                    })
                    .map_or(f64::NAN, f64::to_degrees);
                if g.illum[k] >= 1.0 && predicted < limit {
                    (measured, predicted)
                } else {
                    (f64::NAN, f64::NAN)
                }
            })
            .collect();
    }
    r
}

/// Fewest valid samples of a sensor the spacecraft declares for its checks to judge it; with fewer
/// (a missing column, a dead or stuck sensor) its checks say `insufficient_data`.
pub const MIN_VALID_SAMPLES: usize = 10;

/// The optical checks: every photodiode with and without the albedo model, the UV Sun angle, the IR
/// crossing timing and match rate.
pub fn checks(
    ctx: &PassContext,
    fit: &AttitudeFit,
    cal: &OpticalCalibration,
    r: &OpticalResiduals,
) -> Vec<Check> {
    let sc = &ctx.spacecraft;
    let file = &sc.validation;
    let tm = &ctx.telemetry;
    let mut out = Vec::new();
    let too_few = |values: &mut dyn Iterator<Item = Option<f64>>| {
        values.flatten().count() < MIN_VALID_SAMPLES
    };
    for (p, pd) in sc.photodiodes.iter().enumerate() {
        if too_few(
            &mut tm
                .photodiodes
                .iter()
                .map(|row| row.get(p).copied().flatten()),
        ) {
            out.push(Check::insufficient(
                &pd.name,
                "output residual with albedo model",
                "counts",
            ));
            continue;
        }
        let measured: Vec<f64> = tm
            .photodiodes
            .iter()
            .map(|row| row.get(p).copied().flatten().unwrap_or(f64::NAN))
            .collect();
        let threshold = Threshold::pick(
            file.photodiode_counts_for(&pd.name),
            || {
                NOISE_MULTIPLE * pd.noise_counts
                    + PD_I0_FRACTION * cal.photodiodes[p].i0.max(pd.i0_counts)
            },
            ThresholdSource::SensorNoise,
        );
        let abs = |pred: &[f64]| {
            measured
                .iter()
                .zip(pred)
                .map(|(m, q)| (m - q).abs())
                .collect::<Vec<_>>()
        };
        out.push(Check::q95(
            &pd.name,
            "output residual with albedo model",
            "counts",
            abs(&r.pd_predicted[p]),
            threshold,
        ));
        let mut no_albedo = Check::q95(
            &pd.name,
            "output residual without albedo model (for comparison)",
            "counts",
            abs(&r.pd_predicted_no_albedo[p]),
            threshold,
        );
        no_albedo.verdict = crate::validate::Verdict::NotAvailable;
        out.push(no_albedo);
    }
    if sc.uv.is_some() && too_few(&mut tm.uv.iter().copied()) {
        out.push(Check::insufficient("uv", "Sun angle residual", "deg"));
    } else if sc.uv.is_some() {
        out.push(Check::q95(
            "uv",
            "Sun angle residual",
            "deg",
            r.uv_angle_deg.iter().map(|(m, q)| (m - q).abs()),
            Threshold::pick(file.uv_angle_deg, || UV_ANGLE_DEG, ThresholdSource::Default),
        ));
    }
    if sc.ir.is_some() && too_few(&mut tm.ir.iter().copied()) {
        out.push(Check::insufficient("ir", "crossing timing residual", "s"));
        out.push(Check::insufficient(
            "ir",
            "crossing miss rate (grazes excluded)",
            "fraction",
        ));
    } else if let (Some(_), Some(ir)) = (&sc.ir, &cal.ir) {
        let threshold_s = Threshold::pick(
            file.ir_timing_s,
            || ir_timing_threshold_s(ctx, fit, cal),
            ThresholdSource::SensorNoise,
        );
        out.push(Check::q95(
            "ir",
            "crossing timing residual",
            "s",
            ir.crossings
                .iter()
                .filter_map(|c| c.residual_s.map(f64::abs)),
            threshold_s,
        ));
        let expected = ir.predicted.saturating_sub(ir.predicted_in_gaps);
        let grazes = grazing_misses(ir, GRAZE_SAMPLES / ctx.sample_rate_hz());
        let misses = ir.missed.saturating_sub(grazes);
        let rate = if expected == 0 {
            f64::NAN
        } else {
            misses as f64 / expected as f64
        };
        out.push(Check::q95(
            "ir",
            "crossing miss rate (grazes excluded)",
            "fraction",
            [rate],
            Threshold::pick(
                file.ir_miss_rate,
                || 1.0 - IR_MATCH_RATE_MIN,
                ThresholdSource::Default,
            ),
        ));
    }
    out
}

/// A predicted entry and exit closer than this many sample periods is a graze of the limb, below
/// the sensor's resolution: missing both is no fault.
pub const GRAZE_SAMPLES: f64 = 5.0;

/// Missed predictions that come as entry-exit pairs closer than `window_s` (grazes).
fn grazing_misses(
    ir: &crate::calibrate::optical::ir_report::IrCalibration,
    window_s: f64,
) -> usize {
    let mut missed: Vec<(crate::time::Epoch, &str)> = ir
        .missed_predictions
        .iter()
        .filter_map(|m| {
            crate::time::Epoch::parse_iso8601(&m.time)
                .ok()
                .map(|t| (t, m.kind))
        })
        .collect();
    missed.sort_by_key(|m| m.0);
    let (mut k, mut grazes) = (0, 0);
    while k + 1 < missed.len() {
        if missed[k].1 != missed[k + 1].1 && missed[k + 1].0.seconds_since(&missed[k].0) < window_s
        {
            grazes += 2;
            k += 2;
        } else {
            k += 1;
        }
    }
    grazes
}

/// Rate of the IR boresight's angle from the limb at each sample, deg/s (central differences of the
/// predicted alpha - rho along the fitted attitude).
fn limb_rate_deg_s(
    ctx: &PassContext,
    fit: &AttitudeFit,
    ir: &crate::spacecraft::IrHorizonSensor,
) -> Vec<f64> {
    let offsets: Vec<f64> = ctx
        .env
        .iter()
        .zip(&fit.history)
        .map(|(e, s)| {
            let dcm_body_to_teme = (crate::frames::dcm_of(&from_paper_components(s.q_orb_to_body))
                * e.dcm_teme_to_orb)
                .transpose();
            crate::sensors::ir::limb_offset_rad(
                ir,
                &(dcm_body_to_teme * ir.axis_body),
                &e.orbit.r_teme_km,
            )
            .map_or(f64::NAN, f64::to_degrees)
        })
        .collect();
    let t = ctx.offsets_s();
    (0..offsets.len())
        .map(|k| {
            let (a, b) = (k.saturating_sub(1), (k + 1).min(offsets.len() - 1));
            if b > a {
                ((offsets[b] - offsets[a]) / (t[b] - t[a])).abs()
            } else {
                f64::NAN
            }
        })
        .collect()
}

/// The IR timing threshold of a pass: one sample period plus the time the boresight takes to sweep
/// the attitude budget (1 deg + 3 times the fit's mean attitude sigma) at the median limb rate of the
/// crossings, since a slowly moving boresight turns a small attitude error into a large timing error.
pub fn ir_timing_threshold_s(
    ctx: &PassContext,
    fit: &AttitudeFit,
    cal: &OpticalCalibration,
) -> f64 {
    let period_s = 1.0 / ctx.sample_rate_hz();
    let (Some(ir), Some(ir_cal)) = (&ctx.spacecraft.ir, &cal.ir) else {
        return period_s;
    };
    let rates = limb_rate_deg_s(ctx, fit, ir);
    let at_crossings = ir_cal.crossings.iter().filter_map(|c| {
        let t = crate::time::Epoch::parse_iso8601(&c.time).ok()?;
        let k = ctx
            .telemetry
            .times
            .partition_point(|x| *x < t)
            .min(rates.len().saturating_sub(1));
        Some(rates[k])
    });
    let budget_deg = 1.0 + 3.0 * fit.statistics.attitude_sigma_mean_deg;
    match crate::validate::Quantiles::of(at_crossings) {
        Some(q) if q.q50 > 0.0 => period_s + budget_deg / q.q50,
        _ => period_s,
    }
}
