//! The outputs of a pass that ran through, written all or nothing: `result.json` (its keys in the
//! module docs), the attitude files and the report.

use super::timing::{self, Stage};
use super::{
    PassContext, PassInfoOut, PassOutcome, PipelineError, PipelineInputs, Result, aem_header,
    report,
};
use crate::attitude::output as attitude_output;
use crate::calibrate::history::{self, CalibrationDocument};
use crate::io::TextWriter;
use crate::io::staging::Staging;

/// Writes the outputs of a pass, all or nothing: every file is written into a staging folder, then
/// moved into the output folder; the history document comes last, and when it cannot be written
/// the move is undone, so a failed run leaves no new file in the output folder or the history.
///
/// The stage times in `result.json` (and the report's) are those up to the drawing of the report,
/// which is the last stage timed in them: writing comes after.
pub(super) fn write_pass(
    o: &mut PassOutcome,
    inputs: &PipelineInputs,
    doc: &CalibrationDocument,
    clock: &mut timing::Clock<'_>,
) -> Result<()> {
    clock.start(Stage::Report);
    // The report shows the times up to its own start; result.json, its own too.
    o.timings = clock.times();
    let html = report::build(o).to_html().map_err(PipelineError::Report)?;
    clock.stop();
    o.timings = clock.times();
    clock.start(Stage::Write);
    let start = o.ctx.telemetry.times[0].to_iso8601_ms();
    let creation = start.trim_end_matches('Z');
    let header = aem_header(&o.ctx.spacecraft);
    let out = |name: &str| inputs.out_dir.join(name);
    // each document staged as soon as it is made, the long ones written straight into their
    // files (a long pass's are large)
    let mut staging = Staging::new();
    staging.stage(&out("result.json"), result_json(o, inputs).as_bytes())?;
    staging.stage_with(&out("attitude.csv"), |w| {
        TextWriter::write(w, |t| attitude_output::write_attitude_csv(t, &o.attitude))
    })?;
    let attitude_json = attitude_output::result_json(&o.attitude);
    staging.stage(&out("attitude.json"), attitude_json.as_bytes())?;
    drop(attitude_json);
    staging.stage_with(&out("attitude.aem"), |w| {
        TextWriter::write(w, |t| {
            attitude_output::write_aem(t, &o.attitude, &header, creation)
        })
    })?;
    staging.stage(&out("report.html"), html.as_bytes())?;
    drop(html);
    let committed = staging.commit()?;
    // On error `committed` is dropped, which undoes the move.
    history::append_as(&o.history_file, doc.to_json().as_bytes())
        .map_err(PipelineError::History)?;
    committed.finish();
    Ok(())
}

/// Where the prior came from (`settings.prior_source` in `result.json`): `--prior`, `history` (the
/// latest earlier pass in the history folder) or `none`.
fn prior_source(used: bool, given: bool) -> &'static str {
    match (used, given) {
        (true, true) => "--prior",
        (true, false) => "history",
        (false, _) => "none",
    }
}

/// `result.json` of a pass: the keys every pass has (`calval_version`, `pass`, `inputs`, `tle`)
/// and the object `rest`, pretty, with a final newline.
pub(super) fn result_document(ctx: &PassContext, rest: serde_json::Value) -> String {
    let mut value = serde_json::json!({
        "calval_version": env!("CARGO_PKG_VERSION"),
        "pass": PassInfoOut::of(ctx),
        "inputs": ctx.inputs,
        "tle": {
            "line": ctx.tle_line,
            "epoch": ctx.orbit.epoch().to_iso8601_ms(),
            "age_days": ctx.tle_age_days(),
            "warning": ctx.tle_warning,
        },
    });
    if let (Some(all), serde_json::Value::Object(more)) = (value.as_object_mut(), rest) {
        all.extend(more);
    }
    let mut s = serde_json::to_string_pretty(&value).unwrap_or_default();
    s.push('\n');
    s
}

/// `result.json` of a pass that ran through: its settings, calibrations, attitude, validation
/// and stage times.
fn result_json(o: &PassOutcome, inputs: &PipelineInputs) -> String {
    let rest = serde_json::json!({
        "settings": {
            "prior": o.prior.as_ref().map(|p| p.display().to_string()),
            "prior_source": prior_source(o.prior.is_some(), inputs.prior.is_some()),
            "prior_rejected": o.prior_rejected.as_ref().map(|(path, reason)| serde_json::json!({
                "file": path.display().to_string(),
                "reason": reason,
            })),
            "history_dir": o.history_dir.display().to_string(),
            "joint_calibration": true,
            "fit_dipole_scale": inputs.fit.dipole_scale,
            "fit_time_offset": inputs.fit.time_offset,
            "fit_inertia_ratios": inputs.fit.inertia_ratios,
            "windows": !inputs.fit.no_windows,
            "out_dir": inputs.out_dir.display().to_string(),
            "false_alarm_probability": o.validation.false_alarm_probability,
        },
        "data_quality": o.quality,
        "calibration": o.calibration,
        "magnetometer": o.magnetometer,
        "attitude": o.attitude,
        "attitude_sun_term": o.sun_term,
        "photodiodes": o.optical.photodiodes,
        "uv": o.optical.uv,
        "ir": o.optical.ir,
        "sun_direction": { "observations": o.optical.sun_direction.observations.len() },
        "validation": o.validation,
        "history_file": o.history_file.display().to_string(),
        "timings": {
            "total_s": o.timings.total_s(),
            "stages": o.timings.stages,
        },
    });
    result_document(&o.ctx, rest)
}
