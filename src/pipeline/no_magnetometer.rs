//! A pass whose magnetometer has too few valid samples (dead: all zeros, which the screening calls
//! stuck; or its columns empty): there is no attitude without it, so no other sensor can be judged.
//! The pass still gets its verdicts: `result.json` and `report.html` are written with the
//! magnetometer's checks `insufficient_data` and every other check not judged, and `calibrate`
//! exits 1 naming the magnetometer ([`PipelineError::NoMagnetometer`]). Nothing goes into the
//! history: there is no calibration to keep.

use super::context::PassContext;
use super::validation::{Validation, verdicts};
use super::{PipelineError, PipelineInputs, Result, result_document};
use crate::io::staging::Staging;
use crate::report::{Block, Report, Section};
use crate::validate::Check;
use crate::validate::quality::DataQuality;
use crate::validate::sensor_checks::{MIN_VALID_SAMPLES, false_alarm_probability, metric};

/// Valid magnetometer readings (all three axes present after the screening) of the pass.
pub(super) fn valid_readings(ctx: &PassContext) -> usize {
    ctx.telemetry
        .mag_nt
        .iter()
        .filter(|m| m.iter().all(Option::is_some))
        .count()
}

/// True when the magnetometer has too few valid readings to calibrate it or fit an attitude.
pub(super) fn too_few(ctx: &PassContext) -> bool {
    valid_readings(ctx) < MIN_VALID_SAMPLES
}

/// The checks of a pass without a usable magnetometer.
fn checks(ctx: &PassContext) -> Vec<Check> {
    let sc = &ctx.spacecraft;
    let mut out = vec![
        Check::insufficient("magnetometer", metric::MAG_DIRECTION, "deg"),
        Check::insufficient("magnetometer", metric::MAG_MAGNITUDE, "nT"),
        Check::not_judged("attitude", "fit status, reduced chi2", ""),
    ];
    for pd in &sc.photodiodes {
        out.push(Check::not_judged(&pd.name, metric::PHOTODIODE, "counts"));
    }
    if sc.uv.is_some() {
        out.push(Check::not_judged("uv", metric::UV_ANGLE, "deg"));
    }
    if sc.ir.is_some() {
        out.push(Check::not_judged("ir", metric::IR_TIMING, "s"));
    }
    out
}

/// Why the pass has no magnetometer, for the message, the result and the report.
fn reason(ctx: &PassContext) -> String {
    let n = ctx.telemetry.times.len();
    let excluded = (0..n).filter(|&k| ctx.mask.mag_excluded(k)).count();
    let by_reason = ctx
        .mask
        .counts()
        .iter()
        .filter(|c| ctx.spacecraft.columns.mag.contains(&c.column))
        .map(|c| format!("{} {} {}", c.count, c.column, c.reason.as_str()))
        .collect::<Vec<_>>()
        .join(", ");
    format!(
        "magnetometer: insufficient data: {} of {n} samples have three valid magnetometer values, fewer than {MIN_VALID_SAMPLES} ({excluded} left out by the screening{}); without it there is no attitude, so no other sensor is judged",
        valid_readings(ctx),
        if by_reason.is_empty() {
            String::new()
        } else {
            format!(": {by_reason}")
        }
    )
}

/// Writes `result.json` and `report.html` of a pass without a usable magnetometer (all or nothing)
/// and returns the error that says so.
pub(super) fn judge(
    ctx: &PassContext,
    mut quality: DataQuality,
    inputs: &PipelineInputs,
    history_dir: &std::path::Path,
) -> Result<PipelineError> {
    quality.record_exclusions(&ctx.mask, &ctx.telemetry.times, &ctx.read_report);
    let validation = verdicts(
        checks(ctx),
        false_alarm_probability(&ctx.spacecraft.validation),
    );
    let reason = reason(ctx);
    let rest = serde_json::json!({
        "settings": {
            "out_dir": inputs.out_dir.display().to_string(),
            "prior": null,
            "prior_source": "none",
            "history_dir": history_dir.display().to_string(),
        },
        "data_quality": quality,
        "magnetometer": null,
        "attitude": null,
        "reason": reason,
        "validation": validation,
        "history_file": null,
    });
    let json = result_document(ctx, rest);
    let html = report(ctx, &quality, &validation, &reason)
        .to_html()
        .map_err(PipelineError::Report)?;
    let mut staging = Staging::new();
    staging.stage(&inputs.out_dir.join("result.json"), json.as_bytes())?;
    staging.stage(&inputs.out_dir.join("report.html"), html.as_bytes())?;
    staging.commit()?.finish();
    Ok(PipelineError::NoMagnetometer {
        telemetry: ctx.telemetry_path.clone(),
        reason,
        out_dir: inputs.out_dir.clone(),
    })
}

fn report(
    ctx: &PassContext,
    quality: &DataQuality,
    validation: &Validation,
    reason: &str,
) -> Report {
    let mut r = Report::new(&format!(
        "calval: {} pass of {}",
        ctx.spacecraft.name,
        ctx.telemetry.times[0].to_iso8601_ms()
    ));
    let mut verdict = Section::new("verdict", "Verdict: FAIL (magnetometer: insufficient data)");
    verdict.push(Block::Text(reason.to_owned()));
    verdict.push(Block::Table {
        header: vec!["sensor".into(), "check".into(), "verdict".into()],
        rows: validation
            .checks
            .iter()
            .map(|c| vec![c.sensor.clone(), c.metric.clone(), c.verdict.words().into()])
            .collect(),
    });
    r.sections.push(verdict);
    let mut dq = Section::new("data-quality", "Data quality");
    dq.push(Block::Text(format!(
        "Telemetry {}: {} samples over {:.0} s.",
        ctx.telemetry_path.display(),
        quality.samples,
        quality.span_s
    )));
    for w in &quality.warnings {
        dq.push(Block::Text(w.clone()));
    }
    dq.push(Block::Table {
        header: vec!["column".into(), "reason".into(), "cells excluded".into()],
        rows: quality
            .excluded_counts
            .iter()
            .map(|c| {
                vec![
                    c.column.clone(),
                    c.reason.as_str().into(),
                    c.count.to_string(),
                ]
            })
            .collect(),
    });
    r.sections.push(dq);
    r
}
