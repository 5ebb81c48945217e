//! The IR part of the result: detected crossings with their matched predictions, and the statistics.

use serde::Serialize;

use super::Result;
use super::geometry::PassGeometry;
use super::ir::{
    DetectedCrossing, DetectionStatus, IrSettings, detect_crossings, match_crossings,
    predict_crossings, sun_in_view_mask,
};
use crate::sensors::ir::CrossingKind;
use crate::spacecraft::IrHorizonSensor;
use crate::time::Epoch;

/// One detected crossing (JSON `ir.crossings[k]`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct IrCrossingReport {
    /// Detected time (JSON: ISO 8601 UTC, ms).
    #[serde(serialize_with = "crate::time::serialize_iso_ms")]
    pub time: Epoch,
    /// `entering` or `leaving` the Earth disk.
    pub kind: CrossingKind,
    /// Matched predicted time (JSON: ISO 8601 UTC, ms; null when unmatched: a false detection).
    #[serde(serialize_with = "crate::time::serialize_iso_ms_option")]
    pub predicted_time: Option<Epoch>,
    /// Detected minus predicted time, s (null when unmatched).
    pub residual_s: Option<f64>,
    /// The satellite was in the Earth's shadow (lit fraction 0).
    pub in_eclipse: bool,
}

/// A predicted crossing without a detection (JSON `ir.missed_predictions[k]`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct IrPredictionReport {
    /// Predicted time (JSON: ISO 8601 UTC, ms).
    #[serde(serialize_with = "crate::time::serialize_iso_ms")]
    pub time: Epoch,
    /// `entering` or `leaving`.
    pub kind: CrossingKind,
}

/// The IR result (JSON `ir`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct IrCalibration {
    /// Outcome of the detection.
    pub status: DetectionStatus,
    /// Space level, counts (None with too few samples: JSON null).
    pub space_level: Option<f64>,
    /// Earth level, counts.
    pub earth_level: Option<f64>,
    /// Output noise estimate, counts.
    pub noise_counts: Option<f64>,
    /// Atmosphere height used in the prediction, km.
    pub atmosphere_height_km: f64,
    /// Detected crossings, in time order.
    pub crossings: Vec<IrCrossingReport>,
    /// Predicted crossings with no detection.
    pub missed_predictions: Vec<IrPredictionReport>,
    /// Number of detected crossings.
    pub detected: usize,
    /// Number of predicted crossings outside long telemetry gaps.
    pub predicted: usize,
    /// Detected crossings matched with a prediction.
    pub matched: usize,
    /// Predictions without a detection.
    pub missed: usize,
    /// Detections without a prediction.
    #[serde(rename = "false")]
    pub false_detections: usize,
    /// Predicted crossings inside long telemetry gaps (not counted as missed).
    pub predicted_in_gaps: usize,
    /// RMS of the matched timing residuals, s (None without a matched crossing).
    pub residual_rms_s: Option<f64>,
    /// Largest absolute matched timing residual, s.
    pub residual_max_abs_s: f64,
    /// Matched crossings in eclipse.
    pub matched_in_eclipse: usize,
}

/// Detects, predicts and matches the crossings of a pass.
pub fn calibrate(
    ir: &IrHorizonSensor,
    times: &[Epoch],
    raw: &[Option<f64>],
    geometry: &PassGeometry,
    settings: &IrSettings,
) -> Result<IrCalibration> {
    let mask = settings
        .sun_mask_margin_rad
        .map(|margin| sun_in_view_mask(ir, geometry, margin));
    let detection = detect_crossings(times, raw, mask.as_deref(), settings)?;
    let all_predicted = predict_crossings(ir, times, geometry, settings)?;
    let in_gap = |t: &Epoch| detection.gaps.iter().any(|(a, b)| t > a && t < b);
    let predicted: Vec<DetectedCrossing> = all_predicted
        .iter()
        .filter(|c| !in_gap(&c.time))
        .copied()
        .collect();
    let matches = match_crossings(&detection.crossings, &predicted, settings.match_window_s);
    let eclipse_at = |t: &Epoch| {
        let k = times
            .partition_point(|s| s < t)
            .min(times.len().saturating_sub(1));
        geometry.illum.get(k).is_some_and(|il| *il <= 0.0)
    };
    let crossings: Vec<IrCrossingReport> = detection
        .crossings
        .iter()
        .zip(&matches)
        .map(|(d, m)| crossing_report(d, m.map(|j| &predicted[j]), eclipse_at(&d.time)))
        .collect();
    let missed_predictions = unmatched(&predicted, &matches);
    let residuals: Vec<f64> = crossings.iter().filter_map(|c| c.residual_s).collect();
    let n_res = residuals.len();
    Ok(IrCalibration {
        status: detection.status,
        space_level: detection.space_level,
        earth_level: detection.earth_level,
        noise_counts: detection.noise,
        atmosphere_height_km: settings
            .atmosphere_height_km
            .unwrap_or(ir.atmosphere_height_km),
        detected: crossings.len(),
        predicted: predicted.len(),
        matched: n_res,
        missed: missed_predictions.len(),
        false_detections: crossings.len() - n_res,
        predicted_in_gaps: all_predicted.len() - predicted.len(),
        residual_rms_s: (n_res > 0)
            .then(|| (residuals.iter().map(|r| r * r).sum::<f64>() / n_res as f64).sqrt()),
        residual_max_abs_s: residuals.iter().fold(0.0, |m, r| m.max(r.abs())),
        matched_in_eclipse: crossings
            .iter()
            .filter(|c| c.in_eclipse && c.residual_s.is_some())
            .count(),
        crossings,
        missed_predictions,
    })
}

/// The predictions no detection was matched with.
fn unmatched(predicted: &[DetectedCrossing], matches: &[Option<usize>]) -> Vec<IrPredictionReport> {
    let mut matched = vec![false; predicted.len()];
    for j in matches.iter().flatten() {
        matched[*j] = true;
    }
    predicted
        .iter()
        .zip(&matched)
        .filter(|(_, m)| !**m)
        .map(|(p, _)| IrPredictionReport {
            time: p.time,
            kind: p.kind,
        })
        .collect()
}

fn crossing_report(
    d: &DetectedCrossing,
    predicted: Option<&DetectedCrossing>,
    in_eclipse: bool,
) -> IrCrossingReport {
    IrCrossingReport {
        time: d.time,
        kind: d.kind,
        predicted_time: predicted.map(|p| p.time),
        residual_s: predicted.map(|p| d.time.seconds_since(&p.time)),
        in_eclipse,
    }
}
