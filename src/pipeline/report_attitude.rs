//! The report's section on the attitude: the field direction measured against predicted, the
//! quaternion, its sigma and the body rates, the fitted unknowns, the Sun term, the windows and the
//! motion of the pass.

use super::PassOutcome;
use super::report::{fmt, opt_series, series};
use crate::frames::paper_components;
use crate::report::{Block, Figure, Section, TimeAxis};

/// The attitude section.
pub(super) fn attitude(o: &PassOutcome, t: &[f64], axis: &TimeAxis) -> Section {
    let mut s = Section::new("attitude", "Attitude");
    s.push(Block::Figure(field_direction_figure(o, t, axis)));
    s.push(Block::Figure(direction_residual_figure(o, t, axis)));
    s.push(Block::Figure(quaternion_figure(o, t, axis)));
    s.push(Block::Figure(sigma_figure(o, t, axis)));
    s.push(Block::Figure(rates_figure(o, t, axis)));
    s.push(Block::Figure(z_field_figure(o, t, axis)));
    push_unknowns(&mut s, o);
    push_sun_term(&mut s, o);
    push_windows(&mut s, o);
    s.push(motion_table(o));
    s
}

/// The measured (calibrated) and the predicted field direction, unit vector components in body
/// axes.
fn field_direction_figure(o: &PassOutcome, t: &[f64], axis: &TimeAxis) -> Figure {
    let r = &o.mag_residuals;
    let mut dir = Figure::over_time(
        "fig-field-direction",
        "Measured (calibrated) against predicted field direction, body axes",
        "unit vector component",
        axis,
    );
    for (a, axis) in ["x", "y", "z"].iter().enumerate() {
        dir = dir
            .with(opt_series(
                &format!("measured {axis}"),
                t,
                r.b_cal_body_nt.iter().map(|b| b.map(|b| b[a] / b.norm())),
            ))
            .with(series(
                &format!("predicted {axis}"),
                t,
                r.b_pred_body_nt.iter().map(|b| b[a] / b.norm()),
            ));
    }
    dir
}

/// The angle between the measured and the predicted field direction.
fn direction_residual_figure(o: &PassOutcome, t: &[f64], axis: &TimeAxis) -> Figure {
    Figure::over_time(
        "fig-direction-residual",
        "Field direction residual",
        "angle, deg",
        axis,
    )
    .with(opt_series(
        "residual",
        t,
        o.mag_residuals.direction_deg.iter().copied(),
    ))
}

/// The fitted quaternion orbital to body, its sign kept continuous.
fn quaternion_figure(o: &PassOutcome, t: &[f64], axis: &TimeAxis) -> Figure {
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
    quat
}

/// The attitude 1-sigma of the fit.
fn sigma_figure(o: &PassOutcome, t: &[f64], axis: &TimeAxis) -> Figure {
    Figure::over_time(
        "fig-attitude-sigma",
        "Attitude 1-sigma of the fit (root of the covariance's trace)",
        "1-sigma, deg",
        axis,
    )
    .with(series(
        "attitude 1-sigma",
        t,
        o.attitude.history.iter().map(|s| s.sigma_deg),
    ))
}

/// The body rate relative to the orbital frame, body axes.
fn rates_figure(o: &PassOutcome, t: &[f64], axis: &TimeAxis) -> Figure {
    let h = &o.attitude.history;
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
    rates
}

/// The angle between body Z (the magnet) and the predicted local field.
fn z_field_figure(o: &PassOutcome, t: &[f64], axis: &TimeAxis) -> Figure {
    let z_field = o
        .mag_residuals
        .b_pred_body_nt
        .iter()
        .map(|b| b.angle(&nalgebra::Vector3::z()).to_degrees());
    Figure::over_time(
        "fig-z-field",
        "Angle between body Z (the magnet) and the local field",
        "angle, deg",
        axis,
    )
    .with(series("Z to B", t, z_field))
}

/// The fit's status and statistics in words, and its unknowns at t0 with their 1-sigma.
fn push_unknowns(s: &mut Section, o: &PassOutcome) {
    let (x, st) = (&o.attitude.xi, &o.attitude.statistics);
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
}

/// What became of the Sun term, beside the magnetometer-only fit.
fn push_sun_term(s: &mut Section, o: &PassOutcome) {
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
}

/// The windows the pass was fitted in, when it was: why, the sigma inflation, and a row each.
fn push_windows(s: &mut Section, o: &PassOutcome) {
    let st = &o.attitude.statistics;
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
}

/// The motion of the pass: the Z axis to the field, the spin, the rate and the oscillation.
fn motion_table(o: &PassOutcome) -> Block {
    let m = &o.attitude.motion;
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
    Block::Table {
        header: vec!["motion".into(), "value".into()],
        rows: motion,
    }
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
    use super::continuous_sign;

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
