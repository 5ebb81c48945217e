//! The pass report: the paper's figures and more, with every estimate, verdict and provenance.

use super::PassOutcome;
use crate::frames::paper_components;
use crate::report::{Block, Figure, Report, Section, Series, TimeAxis};

pub(super) fn fmt(x: impl Into<Option<f64>>, decimals: usize) -> String {
    match x.into() {
        Some(x) if x.is_finite() => format!("{x:.decimals$}"),
        _ => "-".into(),
    }
}

/// `value +- sigma` with `decimals` (`-` for a missing one).
pub(super) fn plus_minus(
    value: impl Into<Option<f64>>,
    sigma: impl Into<Option<f64>>,
    decimals: usize,
) -> String {
    format!("{} +- {}", fmt(value, decimals), fmt(sigma, decimals))
}

pub(super) fn series(name: &str, t: &[f64], y: impl Iterator<Item = f64>) -> Series {
    Series::line(name, t.iter().copied().zip(y).collect())
}

pub(super) fn opt_series(name: &str, t: &[f64], y: impl Iterator<Item = Option<f64>>) -> Series {
    series(name, t, y.map(|v| v.unwrap_or(f64::NAN)))
}

/// Builds the report of a pass.
pub fn build(o: &PassOutcome) -> Report {
    let t = o.ctx.offsets_s();
    let axis = time_axis(o, &t);
    let mut report = Report::new(&format!(
        "calval: {} pass of {}",
        o.ctx.spacecraft.name, o.ctx.telemetry.times[0]
    ));
    report.sections.push(super::report_calibration::verdict(o));
    report
        .sections
        .push(super::report_calibration::calibration(o));
    report.sections.push(summary(o));
    report.sections.push(magnetometer(o, &t, &axis));
    report.sections.push(attitude(o, &t, &axis));
    report
        .sections
        .push(super::report_optical::optical(o, &t, &axis));
    report
        .sections
        .push(super::report_residuals::section(o, &axis));
    report.sections.push(super::damping::section(&o.damping));
    report.sections.push(provenance(o));
    report
}

/// The pass's time axis: UTC over the whole pass, eclipses shaded.
fn time_axis(o: &PassOutcome, t: &[f64]) -> TimeAxis {
    let illum: Vec<f64> = o.ctx.env.iter().map(|e| e.illum).collect();
    TimeAxis {
        start: o.ctx.telemetry.times[0],
        span_s: t.last().copied().unwrap_or(0.0),
        shaded_s: eclipses(t, &illum, o.quality.median_step_s),
        shade_name: "eclipse (umbra, penumbra)".into(),
    }
}

/// The stretches where the Sun is not fully visible (`illum < 1`), s: runs of such samples, each
/// widened by half a step, broken where the telemetry has a gap (a step over 3 median steps).
fn eclipses(t: &[f64], illum: &[f64], step_s: f64) -> Vec<(f64, f64)> {
    const FULL_SUN: f64 = 1.0 - 1e-9;
    let half = if step_s.is_finite() {
        0.5 * step_s
    } else {
        0.0
    };
    let mut out: Vec<(f64, f64)> = vec![];
    let mut open: Option<(f64, f64)> = None;
    for (k, (&tk, &f)) in t.iter().zip(illum).enumerate() {
        let joined = k > 0 && tk - t[k - 1] <= 3.0 * step_s;
        match (f < FULL_SUN, open) {
            (true, Some((a, _))) if joined => open = Some((a, tk + half)),
            (true, _) => {
                out.extend(open.take());
                open = Some((tk - half, tk + half));
            }
            (false, _) => out.extend(open.take()),
        }
    }
    out.extend(open);
    out
}

fn summary(o: &PassOutcome) -> Section {
    let mut s = Section::new("summary", "Checks and data quality");
    for c in o
        .validation
        .checks
        .iter()
        .filter(|c| !super::report_calibration::is_plausibility(&c.metric))
    {
        s.push(Block::Verdict {
            label: c.words(true),
            verdict: c.verdict,
        });
    }
    let q = &o.quality;
    let mut rows = vec![
        vec!["samples".into(), q.samples.to_string()],
        vec!["span, s".into(), fmt(q.span_s, 1)],
        vec!["median step, s".into(), fmt(q.median_step_s, 3)],
        vec!["gaps".into(), q.gaps.len().to_string()],
        vec![
            "magnetometer outlier rows".into(),
            q.mag_outlier_rows.len().to_string(),
        ],
        vec!["saturated columns".into(), q.saturated.join(" ")],
    ];
    rows.extend(
        q.missing
            .iter()
            .filter(|(_, n)| *n > 0)
            .map(|(c, n)| vec![format!("missing in {c}"), n.to_string()]),
    );
    rows.extend(q.warnings.iter().map(|w| vec!["warning".into(), w.clone()]));
    s.push(Block::Text("Data quality of the telemetry.".into()));
    s.push(Block::Table {
        header: vec!["item".into(), "value".into()],
        rows,
    });
    s.push(Block::Text(format!(
        "Cells left out of every estimate ({} in all; marked \"excluded\" on the raw-data figures): \
         by the screening before any fit, by the magnetometer calibration (magnitude outliers) and by \
         the attitude fit's k-sigma rejection.",
        q.excluded.len()
    )));
    s.push(Block::Table {
        header: vec![
            "column".into(),
            "reason".into(),
            "cells".into(),
            "first".into(),
        ],
        rows: q
            .excluded_counts
            .iter()
            .map(|c| {
                let first = q
                    .excluded
                    .iter()
                    .find(|e| e.column == c.column && e.reason == c.reason)
                    .map_or(String::new(), |e| e.time.clone());
                vec![
                    c.column.clone(),
                    c.reason.as_str().into(),
                    c.count.to_string(),
                    first,
                ]
            })
            .collect(),
    });
    s
}

/// The cells of mask columns `columns` left out of the pass, as points at their raw values.
pub(super) fn excluded_points(
    o: &PassOutcome,
    t: &[f64],
    columns: std::ops::Range<usize>,
) -> Series {
    let raw = &o.ctx.raw_telemetry;
    let mut points = vec![];
    for c in columns {
        for (k, &tk) in t.iter().enumerate() {
            if o.ctx.mask.reason(c, k).is_some()
                && let Some(v) = raw.cell(c, k)
            {
                points.push((tk, v));
            }
        }
    }
    Series::points("excluded", points)
}

fn magnetometer(o: &PassOutcome, t: &[f64], axis: &TimeAxis) -> Section {
    let mut s = Section::new("magnetometer", "Magnetometer");
    let tm = &o.ctx.raw_telemetry.mag_nt;
    let raw = Figure::over_time(
        "fig-mag-raw",
        "Raw magnetometer readings (sensing axes)",
        "B, nT",
        axis,
    )
    .with(opt_series("x", t, tm.iter().map(|m| m[0])))
    .with(opt_series("y", t, tm.iter().map(|m| m[1])))
    .with(opt_series("z", t, tm.iter().map(|m| m[2])))
    .with(excluded_points(o, t, 0..3));
    s.push(Block::Figure(raw));
    let r = &o.mag_residuals;
    let magnitude = Figure::over_time(
        "fig-mag-magnitude",
        "Calibrated field magnitude against IGRF-14 at the SGP4 position",
        "|B|, nT",
        axis,
    )
    .with(series(
        "calibrated",
        t,
        r.b_cal_body_nt.iter().map(nalgebra::Matrix::norm),
    ))
    .with(series(
        "IGRF-14",
        t,
        o.ctx.env.iter().map(|e| e.b_teme_nt.norm()),
    ));
    s.push(Block::Figure(magnitude));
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
                fmt(m.matrix[r][c], 5),
                fmt(m.matrix_sigma[r][c], 5),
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
    s
}

fn attitude(o: &PassOutcome, t: &[f64], axis: &TimeAxis) -> Section {
    let mut s = Section::new("attitude", "Attitude");
    let r = &o.mag_residuals;
    let mut dir = Figure::over_time(
        "fig-field-direction",
        "Measured (calibrated) against predicted field direction, body axes",
        "unit vector component",
        axis,
    );
    for (a, axis) in ["x", "y", "z"].iter().enumerate() {
        dir = dir
            .with(series(
                &format!("measured {axis}"),
                t,
                r.b_cal_body_nt.iter().map(|b| b[a] / b.norm()),
            ))
            .with(series(
                &format!("predicted {axis}"),
                t,
                r.b_pred_body_nt.iter().map(|b| b[a] / b.norm()),
            ));
    }
    s.push(Block::Figure(dir));
    s.push(Block::Figure(
        Figure::over_time(
            "fig-direction-residual",
            "Field direction residual",
            "angle, deg",
            axis,
        )
        .with(series("residual", t, r.direction_deg.iter().copied())),
    ));
    let h = &o.attitude.history;
    let mut quat = Figure::over_time(
        "fig-quaternion",
        "Quaternion orbital to body (q1, q2, q3, q0; scalar last; sign kept continuous)",
        "component",
        axis,
    );
    let continuous = continuous_sign(h.iter().map(|s| paper_components(&s.q_orb_to_body)));
    for (k, name) in ["q1", "q2", "q3", "q0"].iter().enumerate() {
        quat = quat.with(series(name, t, continuous.iter().map(|q| q[k])));
    }
    s.push(Block::Figure(quat));
    s.push(Block::Figure(
        Figure::over_time(
            "fig-attitude-sigma",
            "Attitude 1-sigma of the fit (root of the covariance's trace)",
            "1-sigma, deg",
            axis,
        )
        .with(series("attitude 1-sigma", t, h.iter().map(|s| s.sigma_deg))),
    ));
    let mut rates = Figure::over_time(
        "fig-rates",
        "Body rate relative to the orbital frame, body axes",
        "rate, deg/s",
        axis,
    );
    for (k, name) in ["x", "y", "z"].iter().enumerate() {
        rates = rates.with(series(
            name,
            t,
            h.iter().map(|s| s.w_rel_body_rad_s[k].to_degrees()),
        ));
    }
    s.push(Block::Figure(rates));
    let z_field = r
        .b_pred_body_nt
        .iter()
        .map(|b| b.angle(&nalgebra::Vector3::z()).to_degrees());
    s.push(Block::Figure(
        Figure::over_time(
            "fig-z-field",
            "Angle between body Z (the magnet) and the local field",
            "angle, deg",
            axis,
        )
        .with(series("Z to B", t, z_field)),
    ));
    let (x, st, m) = (&o.attitude.xi, &o.attitude.statistics, &o.attitude.motion);
    let l = paper_components(&x.q_orb_to_body);
    let mut rows: Vec<Vec<String>> = (0..3)
        .map(|a| {
            vec![
                format!("q{} at t0", a + 1),
                fmt(l[a], 5),
                fmt(x.q_vec_sigma[a], 5),
            ]
        })
        .collect();
    rows.extend((0..3).map(|a| {
        vec![
            format!("w{} at t0, deg/s", a + 1),
            fmt(x.w_rel_body_rad_s[a].to_degrees(), 4),
            fmt(x.w_rel_body_sigma_rad_s[a].to_degrees(), 4),
        ]
    }));
    let search = &o.attitude.search;
    let starts = if search.refined == 0 {
        "no global search (the fit started from a known state)".to_owned()
    } else {
        format!(
            "{} of {} refined starts reached the best minimum",
            search.same_minimum, search.refined
        )
    };
    s.push(Block::Text(format!(
        "Status {}; reduced chi2 {}; residual rms {} deg (q50 {}, q99 {}, max {}); {starts}; attitude 1-sigma mean {} deg.",
        o.attitude.status.words(), fmt(st.chi2_reduced, 3), fmt(st.residual_rms_deg, 3), fmt(st.residual_q50_deg, 3), fmt(st.residual_q99_deg, 3), fmt(st.residual_max_deg, 3),
        fmt(st.attitude_sigma_mean_deg, 3)
    )));
    s.push(Block::Table {
        header: ["unknown", "value", "1-sigma"].map(String::from).to_vec(),
        rows,
    });
    let sun = &o.sun_term;
    s.push(Block::Text(format!(
        "Sun term: {}. Magnetometer-only fit: {}, reduced chi2 {}, residual rms {} deg{}.",
        sun.reason,
        sun.magnetometer_only_status.words(),
        fmt(sun.magnetometer_only_chi2_reduced, 3),
        fmt(sun.magnetometer_only_residual_rms_deg, 3),
        sun.change_rms_deg.map_or(String::new(), |d| format!(
            "; the refined attitude differs from it by {} deg rms",
            fmt(d, 3)
        ))
    )));
    if let Some(first) = o.attitude.windows.first() {
        s.push(Block::Text(format!(
            "Windows: {}. Attitude sigmas inflated {} times from the windows' disagreement over their overlaps.",
            first.reason,
            fmt(st.sigma_inflation, 2)
        )));
        s.push(Block::Table {
            header: [
                "window",
                "used from",
                "used to",
                "status",
                "samples",
                "reduced chi2",
                "residual rms, deg",
            ]
            .map(String::from)
            .to_vec(),
            rows: o
                .attitude
                .windows
                .iter()
                .enumerate()
                .map(|(i, w)| {
                    vec![
                        (i + 1).to_string(),
                        w.used_from.to_iso8601_ms(),
                        w.used_to.to_iso8601_ms(),
                        w.status.words().into(),
                        w.samples.to_string(),
                        fmt(w.chi2_reduced, 3),
                        fmt(w.residual_rms_deg, 3),
                    ]
                })
                .collect(),
        });
    }
    let motion = vec![
        vec![
            "Z to field, max / mean, deg".into(),
            format!(
                "{} / {}",
                fmt(m.z_field_angle_max_deg, 2),
                fmt(m.z_field_angle_mean_deg, 2)
            ),
        ],
        vec!["spin about Z, deg/s".into(), fmt(m.spin_z_mean_deg_s, 3)],
        vec![
            "|w| mean / max, deg/s".into(),
            format!(
                "{} / {}",
                fmt(m.rate_mean_deg_s, 3),
                fmt(m.rate_max_deg_s, 3)
            ),
        ],
        vec![
            "dominant oscillation period, s".into(),
            m.oscillation_period_s.map_or("-".into(), |p| fmt(p, 1)),
        ],
    ];
    s.push(Block::Table {
        header: vec!["motion".into(), "value".into()],
        rows: motion,
    });
    s
}

fn provenance(o: &PassOutcome) -> Section {
    let mut s = Section::new("provenance", "Provenance");
    let mut rows: Vec<Vec<String>> = o
        .ctx
        .inputs
        .iter()
        .map(|f| vec![f.path.clone(), f.sha256.clone()])
        .collect();
    rows.push(vec![
        "calval version".into(),
        env!("CARGO_PKG_VERSION").into(),
    ]);
    rows.push(vec![
        "element set".into(),
        format!(
            "epoch {}, {} days before the pass (line {} of the TLE file)",
            o.ctx.orbit.epoch().to_iso8601_ms(),
            fmt(o.ctx.tle_age_days(), 2),
            o.ctx.tle_line
        ),
    ]);
    if let Some(w) = &o.ctx.tle_warning {
        rows.push(vec!["element set warning".into(), w.clone()]);
    }
    rows.push(vec![
        "prior calibration".into(),
        match (&o.prior, &o.prior_rejected) {
            (Some(p), _) => p.display().to_string(),
            (None, Some((p, reason))) => format!("none: {} not used, {reason}", p.display()),
            (None, None) => "none".into(),
        },
    ]);
    rows.push(vec![
        "new calibration in the history".into(),
        o.history_file.display().to_string(),
    ]);
    rows.push(vec![
        "time per stage up to the report, s".into(),
        o.timings.words(),
    ]);
    s.push(Block::Table {
        header: vec!["input".into(), "SHA-256 / value".into()],
        rows,
    });
    s
}

/// Quaternions (scalar last) with the sign of each chosen so that it is within 90 deg of the one
/// before in 4-space (q and -q are one attitude; a plot of either jumps where the fit's sign
/// flips), the first with a non-negative scalar part.
fn continuous_sign(qs: impl Iterator<Item = [f64; 4]>) -> Vec<[f64; 4]> {
    let mut out: Vec<[f64; 4]> = Vec::new();
    for q in qs {
        let reference = out.last().copied().unwrap_or([0.0, 0.0, 0.0, 1.0]);
        let dot: f64 = q.iter().zip(&reference).map(|(a, b)| a * b).sum();
        out.push(if dot < 0.0 { q.map(|x| -x) } else { q });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::{continuous_sign, eclipses};

    #[test]
    fn eclipses_are_the_runs_without_full_sun_broken_at_gaps() {
        let t: Vec<f64> = [0, 1, 2, 3, 4, 5, 6, 20, 21, 22].map(f64::from).to_vec();
        let illum = [1.0, 0.5, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 1.0];
        assert_eq!(
            eclipses(&t, &illum, 1.0),
            vec![(0.5, 3.5), (5.5, 6.5), (19.5, 21.5)],
            "a penumbra counts; the 14-s gap splits the second eclipse"
        );
        assert!(eclipses(&t, &[1.0; 10], 1.0).is_empty());
    }

    #[test]
    fn a_sign_flip_of_the_quaternion_is_undone() {
        let (a, b) = ([0.1, 0.0, 0.0, 0.995], [0.12, 0.0, 0.0, 0.993]);
        let flipped = [a, b.map(|x| -x), a.map(|x| -x)];
        let out = continuous_sign(flipped.into_iter());
        assert_eq!(out, vec![a, b, a]);
        // a first quaternion with a negative scalar part starts positive
        assert_eq!(continuous_sign([a.map(|x| -x)].into_iter()), vec![a]);
    }
}
