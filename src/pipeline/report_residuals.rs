//! The report's residual figures: every judged residual series over the pass against its error
//! model (the expected 1-sigma and the check's threshold as bands), and the histogram of its
//! normalised residuals against the distribution a healthy sensor gives.

use super::PassOutcome;
use crate::report::{Block, Figure, Section, Series, TimeAxis};
use crate::validate::Check;
use crate::validate::error_model::{Dof, ResidualSeries};
use crate::validate::sensor_checks::metric;

/// Bins of a residual histogram.
const BINS: usize = 30;
/// The histogram's axis reaches at least this many sigma.
const MIN_AXIS_SIGMA: f64 = 4.0;

/// One judged series: which check judged it, and how to name it.
struct Judged<'a> {
    id: String,
    title: String,
    unit: &'static str,
    dof: Dof,
    series: &'a ResidualSeries,
    check: Option<&'a Check>,
}

/// The residual section of the report.
pub(super) fn section(o: &PassOutcome, axis: &TimeAxis) -> Section {
    let mut s = Section::new("residuals", "Residuals against the error model");
    s.push(Block::Text(
        "Each residual series over the pass, with its expected 1-sigma (sensor noise, calibration, \
         attitude and model errors) and its check's threshold, then the histogram of the residuals \
         over their 1-sigma against the distribution of a healthy sensor (half-normal for a signed \
         residual, Rayleigh for the angle between two directions; without the errors common to \
         the whole pass, which widen it). A check fails when more than 5 % of its samples lie \
         beyond the threshold, i.e. when the 95th percentile of |residual| / sigma exceeds it."
            .into(),
    ));
    for judged in judged_series(o) {
        if judged.series.is_empty() {
            continue;
        }
        s.push(Block::Figure(over_time(&judged, axis)));
        s.push(Block::Figure(histogram(&judged)));
    }
    s
}

/// The judged series of a pass, in the checks' order.
fn judged_series(o: &PassOutcome) -> Vec<Judged<'_>> {
    let check = |sensor: &str, metric: &str| {
        o.validation
            .checks
            .iter()
            .find(|c| c.sensor == sensor && c.metric == metric)
    };
    let m = &o.series.magnetometer;
    let mut out = vec![
        Judged {
            id: "mag-direction".into(),
            title: "Magnetometer field direction residual".into(),
            unit: "deg",
            dof: Dof::Two,
            series: &m.direction_deg,
            check: check("magnetometer", metric::MAG_DIRECTION),
        },
        Judged {
            id: "mag-magnitude".into(),
            title: "Magnetometer field magnitude residual (calibrated - IGRF-14)".into(),
            unit: "nT",
            dof: Dof::One,
            series: &m.magnitude_nt,
            check: check("magnetometer", metric::MAG_MAGNITUDE),
        },
    ];
    for pd in &o.series.photodiodes {
        out.push(Judged {
            id: pd.name.clone(),
            title: format!(
                "Photodiode {} output residual (with the albedo model)",
                pd.name
            ),
            unit: "counts",
            dof: Dof::One,
            series: &pd.counts,
            check: check(&pd.name, metric::PHOTODIODE),
        });
    }
    if let Some(uv) = &o.series.uv {
        out.push(Judged {
            id: "uv".into(),
            title: "UV Sun incidence angle residual".into(),
            unit: "deg",
            dof: Dof::One,
            series: &uv.angle_deg,
            check: check("uv", metric::UV_ANGLE),
        });
    }
    if let Some(timing) = o.series.ir.as_ref().and_then(|ir| ir.timing_s.as_ref()) {
        out.push(Judged {
            id: "ir".into(),
            title: "IR limb crossing time residual (detected - predicted)".into(),
            unit: "s",
            dof: Dof::One,
            series: timing,
            check: check("ir", metric::IR_TIMING),
        });
    }
    out
}

/// The check's threshold: in sigma (an error-model threshold), or in the check's unit (one the
/// spacecraft file sets).
enum Limit {
    Sigma(f64),
    Absolute(f64),
    Unset,
}

fn limit(check: Option<&Check>) -> Limit {
    match check.and_then(|c| {
        c.threshold
            .map(|t| (t, c.threshold_unit == crate::validate::check::SIGMA_UNIT))
    }) {
        Some((t, true)) => Limit::Sigma(t),
        Some((t, false)) => Limit::Absolute(t),
        None => Limit::Unset,
    }
}

/// The residuals over the pass with their 1-sigma and threshold bands.
fn over_time(j: &Judged<'_>, axis: &TimeAxis) -> Figure {
    let r = j.series;
    let sigma = r.sigma_total();
    let signed = j.dof == Dof::One;
    let at = |values: &[f64], sign: f64| -> Vec<(f64, f64)> {
        r.time_s
            .iter()
            .zip(values)
            .map(|(&t, &v)| (t, sign * v))
            .collect()
    };
    let mut fig = Figure::over_time(
        &format!("fig-resid-{}", j.id),
        &format!("{} with its expected 1-sigma and threshold", j.title),
        &format!("residual, {}", j.unit),
        axis,
    )
    .with(Series::points("residual", at(&r.residual, 1.0)).colored(0));
    let sigma_name = if signed {
        "+-1 sigma (expected)"
    } else {
        "1 sigma per axis (expected)"
    };
    let threshold = match limit(j.check) {
        Limit::Sigma(t) => Some((
            format!("threshold {} sigma", super::report::fmt(t, 2)),
            sigma.iter().map(|s| t * s).collect::<Vec<f64>>(),
        )),
        Limit::Absolute(t) => Some((
            format!("threshold {} {}", super::report::fmt(t, 3), j.unit),
            vec![t; r.len()],
        )),
        Limit::Unset => None,
    };
    let signs: &[f64] = if signed { &[1.0, -1.0] } else { &[1.0] };
    for &sign in signs {
        fig = fig.with(Series::dashed(sigma_name, at(&sigma, sign)).colored(2));
    }
    if let Some((name, values)) = &threshold {
        for &sign in signs {
            fig = fig.with(Series::dashed(name, at(values, sign)).colored(1));
        }
    }
    fig
}

/// The histogram of |residual| / sigma against a healthy sensor's density, with the threshold and
/// the observed 95th percentile.
fn histogram(j: &Judged<'_>) -> Figure {
    let z = j.series.normalised();
    let threshold = match limit(j.check) {
        Limit::Sigma(t) => Some(t),
        _ => None,
    };
    let q95 = crate::validate::Quantiles::of(z.iter().copied()).map(|q| q.q95);
    let x_max = [
        MIN_AXIS_SIGMA,
        1.3 * threshold.unwrap_or(0.0),
        1.1 * q95.unwrap_or(0.0),
    ]
    .into_iter()
    .fold(0.0, f64::max);
    let width = x_max / BINS as f64;
    let mut counts = [0usize; BINS];
    let mut beyond = 0;
    for v in &z {
        match (v / width).floor() as usize {
            b if b < BINS => counts[b] += 1,
            _ => beyond += 1,
        }
    }
    let n = z.len().max(1) as f64;
    let mut observed = vec![];
    for (b, &c) in counts.iter().enumerate() {
        let density = c as f64 / (n * width);
        observed.push((b as f64 * width, density));
        observed.push(((b + 1) as f64 * width, density));
    }
    let expected: Vec<(f64, f64)> = (0..=200)
        .map(|k| {
            let x = x_max * f64::from(k) / 200.0;
            (x, j.dof.abs_density(x))
        })
        .collect();
    let top = observed
        .iter()
        .chain(&expected)
        .map(|p| p.1)
        .fold(0.0, f64::max);
    let vertical = |x: f64| vec![(x, 0.0), (x, top)];
    let observed_name = if beyond > 0 {
        format!("observed ({beyond} beyond the axis)")
    } else {
        "observed".to_owned()
    };
    let mut fig = Figure::new(
        &format!("fig-hist-{}", j.id),
        &format!(
            "{}: histogram of |residual| / sigma over {} samples",
            j.title,
            z.len()
        ),
        "|residual| / sigma",
        "probability density",
    )
    .with(Series::line(&observed_name, observed).colored(0))
    .with(Series::line("healthy sensor", expected).colored(2));
    if let Some(q) = q95 {
        fig = fig.with(Series::dashed("observed 95th percentile", vertical(q)).colored(3));
    }
    if let Some(t) = threshold {
        fig = fig.with(Series::dashed("threshold", vertical(t)).colored(1));
    }
    fig
}
