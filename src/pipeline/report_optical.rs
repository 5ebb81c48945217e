//! The report's section on the Sun and horizon sensors: raw outputs, each photodiode against its
//! prediction with and without the albedo model, the UV angle, the IR crossings and the lit fraction.

use super::PassOutcome;
use super::report::{RawColumns, fmt, opt_series, plus_minus, series};
use crate::calibrate::optical::PhotodiodeCalibration;
use crate::report::{Block, Figure, Section, Series, TimeAxis};

/// The Sun and horizon sensors section.
pub(super) fn optical(o: &PassOutcome, raw: &RawColumns, t: &[f64], axis: &TimeAxis) -> Section {
    let mut s = Section::new("optical", "Sun and horizon sensors");
    s.push(Block::Figure(photodiodes_raw_figure(o, raw, t, axis)));
    for (k, c) in o.optical.photodiodes.iter().enumerate() {
        s.push(Block::Figure(photodiode_figure(o, raw, t, axis, k, c)));
    }
    push_photodiode_table(&mut s, o);
    push_uv(&mut s, o, raw, t, axis);
    s.push(Block::Figure(ir_figure(o, raw, t, axis)));
    if let Some(ir) = &o.optical.ir {
        s.push(Block::Text(format!(
            "IR: {} crossings detected, {} predicted ({} in data gaps), {} matched, {} missed, {} false; timing residual rms {} s, max {} s; {} matched in eclipse.",
            ir.detected, ir.predicted, ir.predicted_in_gaps, ir.matched, ir.missed, ir.false_detections, fmt(ir.residual_rms_s, 3), fmt(ir.residual_max_abs_s, 3), ir.matched_in_eclipse
        )));
    }
    s.push(Block::Figure(
        Figure::over_time(
            "fig-illumination",
            "Illuminated fraction of the Sun (conical shadow)",
            "fraction",
            axis,
        )
        .with(series("illum", t, o.ctx.env.iter().map(|e| e.illum))),
    ));
    s
}

/// The raw outputs of every photodiode, with the cells left out marked.
fn photodiodes_raw_figure(o: &PassOutcome, raw: &RawColumns, t: &[f64], axis: &TimeAxis) -> Figure {
    let n_pd = raw.photodiodes();
    let mut pd = Figure::over_time(
        "fig-photodiodes-raw",
        "Raw photodiode outputs",
        "counts",
        axis,
    );
    for (k, name) in o.ctx.spacecraft.columns.photodiodes.iter().enumerate() {
        pd = pd.with(opt_series(name, t, raw.column(3 + k).into_iter()));
    }
    pd.with(raw.excluded_points(t, 3..3 + n_pd))
}

/// Photodiode `k` (calibrated as `c`): measured against predicted with and without the albedo
/// model.
fn photodiode_figure(
    o: &PassOutcome,
    raw: &RawColumns,
    t: &[f64],
    axis: &TimeAxis,
    k: usize,
    c: &PhotodiodeCalibration,
) -> Figure {
    let r = &o.optical_residuals;
    Figure::over_time(
        &format!("fig-pd-{}", c.name),
        &format!(
            "Photodiode {}: measured against predicted, with and without the albedo model",
            c.name
        ),
        "counts",
        axis,
    )
    .with(opt_series("measured", t, raw.column(3 + k).into_iter()))
    .with(opt_series(
        "predicted with albedo",
        t,
        r.pd_predicted[k].iter().copied(),
    ))
    .with(opt_series(
        "predicted without albedo",
        t,
        r.pd_predicted_no_albedo[k].iter().copied(),
    ))
}

/// The photodiode calibration with the fitted attitude, a row per photodiode, the paper's
/// attitude-free normalisation beside it.
fn push_photodiode_table(s: &mut Section, o: &PassOutcome) {
    let rows = o
        .optical
        .photodiodes
        .iter()
        .map(|c| {
            vec![
                c.name.clone(),
                plus_minus(c.i0, c.i0_sigma, 1),
                plus_minus(c.dark, c.dark_sigma, 2),
                plus_minus(c.albedo_gain, c.albedo_gain_sigma, 3),
                format!(
                    "{} / {}",
                    fmt(c.residual_rms_counts, 2),
                    fmt(c.residual_rms_no_albedo_counts, 2)
                ),
                format!("{} %", fmt(c.albedo_rms_reduction.map(|r| 100.0 * r), 0)),
                format!("{} / {}", fmt(c.paper_i0, 1), fmt(c.paper_dark, 2)),
            ]
        })
        .collect();
    s.push(Block::Text("Photodiode calibration with the fitted attitude (constrained least squares), the paper's attitude-free normalisation beside it.".into()));
    s.push(Block::Table {
        header: [
            "photodiode",
            "I0, counts",
            "dark, counts",
            "albedo gain",
            "rms with / without albedo",
            "albedo removes",
            "paper I0 / dark",
        ]
        .map(String::from)
        .to_vec(),
        rows,
    });
}

/// The raw UV output, and when the UV sensor was calibrated its Sun angle measured against
/// predicted with the calibration in words.
fn push_uv(s: &mut Section, o: &PassOutcome, raw: &RawColumns, t: &[f64], axis: &TimeAxis) {
    let n_pd = raw.photodiodes();
    let r = &o.optical_residuals;
    s.push(Block::Figure(
        Figure::over_time("fig-uv-raw", "Raw UV sensor output", "counts", axis)
            .with(opt_series("uv", t, raw.column(3 + n_pd).into_iter()))
            .with(raw.excluded_points(t, 3 + n_pd..4 + n_pd)),
    ));
    if let Some(u) = &o.optical.uv {
        let fig = Figure::over_time(
            "fig-uv-angle",
            "UV Sun incidence angle: measured against predicted by the attitude",
            "angle, deg",
            axis,
        )
        .with(opt_series(
            "measured",
            t,
            r.uv_angle_deg.iter().map(|a| a.0),
        ))
        .with(opt_series(
            "predicted",
            t,
            r.uv_angle_deg.iter().map(|a| a.1),
        ));
        s.push(Block::Figure(fig));
        s.push(Block::Text(format!("UV: I0 {} +- {} counts, dark {} +- {} counts, angle residual rms {} deg (max {}) over {} samples.", fmt(u.i0, 1), fmt(u.i0_sigma, 1), fmt(u.dark, 2), fmt(u.dark_sigma, 2), fmt(u.angle_residual_rms_deg, 3), fmt(u.angle_residual_max_deg, 3), u.angle_samples)));
    }
}

/// The raw IR output with the detected and the predicted limb crossings marked at the two levels.
fn ir_figure(o: &PassOutcome, raw: &RawColumns, t: &[f64], axis: &TimeAxis) -> Figure {
    let n_pd = raw.photodiodes();
    let mut fig = Figure::over_time(
        "fig-ir-raw",
        "IR horizon sensor output with detected and predicted limb crossings",
        "counts",
        axis,
    )
    .with(opt_series("ir", t, raw.column(4 + n_pd).into_iter()))
    .with(raw.excluded_points(t, 4 + n_pd..5 + n_pd));
    // Without the two levels (too few samples) there are no crossings to mark.
    let levels =
        |ir: &crate::calibrate::optical::IrCalibration| Some((ir.space_level?, ir.earth_level?));
    if let Some((ir, (space_level, earth_level))) =
        o.optical.ir.as_ref().and_then(|ir| Some((ir, levels(ir)?)))
    {
        let t0 = o.ctx.telemetry.times[0];
        let at = |e: &crate::time::Epoch| e.seconds_since(&t0);
        let mid = 0.5 * (space_level + earth_level);
        let detected = ir.crossings.iter().map(|c| (at(&c.time), mid)).collect();
        let predicted = ir
            .crossings
            .iter()
            .filter_map(|c| c.predicted_time.as_ref().map(at))
            .chain(ir.missed_predictions.iter().map(|m| at(&m.time)))
            .map(|x| (x, mid + 0.1 * (earth_level - space_level)))
            .collect();
        fig = fig
            .with(Series::points("detected crossing", detected))
            .with(Series::points("predicted crossing", predicted));
    }
    fig
}
