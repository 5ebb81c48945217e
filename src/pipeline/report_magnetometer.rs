//! The report's section on the magnetometer: its raw readings, the calibrated field magnitude
//! against IGRF-14, the magnitude-only calibration beside the paper's bias-only method, and the
//! joint refinement with the attitude.

use super::PassOutcome;
use super::report::{RawColumns, fmt, opt_series, series};
use crate::report::{Block, Figure, Section, TimeAxis};

/// The magnetometer section.
pub(super) fn magnetometer(
    o: &PassOutcome,
    raw: &RawColumns,
    t: &[f64],
    axis: &TimeAxis,
) -> Section {
    let mut s = Section::new("magnetometer", "Magnetometer");
    s.push(Block::Figure(raw_figure(raw, t, axis)));
    s.push(Block::Figure(magnitude_figure(o, t, axis)));
    push_calibration(&mut s, o);
    push_joint_refinement(&mut s, o);
    s
}

/// The raw readings on the sensing axes, with the cells left out marked.
fn raw_figure(raw: &RawColumns, t: &[f64], axis: &TimeAxis) -> Figure {
    Figure::over_time(
        "fig-mag-raw",
        "Raw magnetometer readings (sensing axes)",
        "B, nT",
        axis,
    )
    .with(opt_series("x", t, raw.column(0).into_iter()))
    .with(opt_series("y", t, raw.column(1).into_iter()))
    .with(opt_series("z", t, raw.column(2).into_iter()))
    .with(raw.excluded_points(t, 0..3))
}

/// The calibrated field magnitude against IGRF-14's at the SGP4 position.
fn magnitude_figure(o: &PassOutcome, t: &[f64], axis: &TimeAxis) -> Figure {
    let r = &o.mag_residuals;
    Figure::over_time(
        "fig-mag-magnitude",
        "Calibrated field magnitude against IGRF-14 at the SGP4 position",
        "|B|, nT",
        axis,
    )
    .with(opt_series(
        "calibrated",
        t,
        r.b_cal_body_nt.iter().map(|b| b.map(|b| b.norm())),
    ))
    .with(series(
        "IGRF-14",
        t,
        o.ctx.env.iter().map(|e| e.b_teme_nt.norm()),
    ))
}

/// The magnitude-only calibration's words and its table of estimates, the paper's bias-only
/// method of eq. (4) beside each.
fn push_calibration(s: &mut Section, o: &PassOutcome) {
    let m = &o.magnetometer;
    let mut rows = Vec::new();
    for (a, axis) in ["x", "y", "z"].iter().enumerate() {
        rows.push(vec![
            format!("bias {axis}, nT"),
            fmt(m.bias_nt[a], 1),
            fmt(m.bias_sigma_nt[a], 1),
            fmt(m.paper_bias_nt[a], 1),
            fmt(m.paper_bias_sigma_nt[a], 1),
        ]);
    }
    for r in 0..3 {
        for c in r..3 {
            rows.push(vec![
                format!("matrix S[{r}][{c}]"),
                fmt(m.matrix[(r, c)], 5),
                fmt(m.matrix_sigma[(r, c)], 5),
                "1 (bias only)".into(),
                "-".into(),
            ]);
        }
    }
    rows.push(vec![
        "residual rms before / after, nT".into(),
        fmt(m.residual_rms_nt.before, 1),
        fmt(m.residual_rms_nt.after, 1),
        fmt(m.residual_rms_nt.paper, 1),
        "-".into(),
    ]);
    s.push(Block::Text(format!("Magnitude-only calibration ({}), status {}; the paper's bias-only method of eq. (4) beside it. Weakest direction (sensing axes): [{}, {}, {}].", m.method, m.status.words(), fmt(m.weakest_direction[0], 3), fmt(m.weakest_direction[1], 3), fmt(m.weakest_direction[2], 3))));
    s.push(Block::Table {
        header: [
            "estimate",
            "value",
            "1-sigma",
            "paper method",
            "paper 1-sigma",
        ]
        .map(String::from)
        .to_vec(),
        rows,
    });
}

/// The bias refined jointly with the attitude, when the fit refined it.
fn push_joint_refinement(s: &mut Section, o: &PassOutcome) {
    if let Some(c) = &o.attitude.calibration {
        let rows = (0..3)
            .map(|a| {
                vec![
                    format!("bias {}, nT", ["x", "y", "z"][a]),
                    fmt(c.bias_nt[a], 1),
                    fmt(c.bias_sigma_nt[a], 1),
                ]
            })
            .collect();
        s.push(Block::Text(
            "Joint refinement with the attitude (attitude-dependent calibration):".into(),
        ));
        s.push(Block::Table {
            header: ["estimate", "value", "1-sigma"].map(String::from).to_vec(),
            rows,
        });
    }
}
