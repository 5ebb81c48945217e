//! The pass report: the paper's figures and more, with every estimate, verdict and provenance.

use super::PassOutcome;
use super::context::PassContext;
use crate::report::{Block, Report, Section, Series, TimeAxis};
use crate::validate::mask::RawCell;
use crate::validate::quality::DataQuality;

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
    let raw = RawColumns::of(&o.ctx);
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
    report
        .sections
        .push(super::report_magnetometer::magnetometer(o, &raw, &t, &axis));
    report
        .sections
        .push(super::report_attitude::attitude(o, &t, &axis));
    report
        .sections
        .push(super::report_optical::optical(o, &raw, &t, &axis));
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

/// The checks other than the calibration's plausibility checks, and the data quality of the
/// telemetry.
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
    push_excluded(&mut s, q);
    s
}

/// The cells left out of every estimate: how many in all, and per column and reason how many and
/// the first.
fn push_excluded(s: &mut Section, q: &DataQuality) {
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
}

/// The telemetry as read, one column at a time for the raw-data plots: the pass's telemetry with
/// the values the mask took put back (`PassContext::excluded_values`), without a copy of a long
/// pass's whole telemetry.
pub(super) struct RawColumns<'a> {
    ctx: &'a PassContext,
    /// The values the mask took, by column and sample.
    taken: Vec<RawCell>,
}

impl<'a> RawColumns<'a> {
    pub(super) fn of(ctx: &'a PassContext) -> Self {
        let mut taken = ctx.excluded_values.clone();
        taken.sort_by_key(|c| (c.column, c.sample));
        Self { ctx, taken }
    }

    /// The values the mask took from column `column` (mask order), in time order.
    fn taken(&self, column: usize) -> &[RawCell] {
        let first = self.taken.partition_point(|c| c.column < column);
        let end = self.taken.partition_point(|c| c.column <= column);
        &self.taken[first..end]
    }

    /// Column `column` (mask order: magnetometer x, y, z, the photodiodes, uv, ir) as read.
    pub(super) fn column(&self, column: usize) -> Vec<Option<f64>> {
        let tm = &self.ctx.telemetry;
        let mut values: Vec<Option<f64>> = match column {
            0..=2 => tm.mag_nt.iter().map(|m| m[column]).collect(),
            c if c < 3 + self.photodiodes() => (tm.photodiodes.iter())
                .map(|row| row.get(c - 3).copied().flatten())
                .collect(),
            c if c == 3 + self.photodiodes() => tm.uv.clone(),
            _ => tm.ir.clone(),
        };
        for cell in self.taken(column) {
            values[cell.sample] = Some(cell.value);
        }
        values
    }

    /// The number of photodiode columns.
    pub(super) fn photodiodes(&self) -> usize {
        self.ctx.telemetry.photodiodes.first().map_or(0, Vec::len)
    }

    /// The cells of mask columns `columns` left out of the pass, as points at their values as
    /// read (`t`: each sample's time).
    pub(super) fn excluded_points(&self, t: &[f64], columns: std::ops::Range<usize>) -> Series {
        let mask = &self.ctx.mask;
        let points = columns
            .flat_map(|c| self.taken(c))
            .filter(|cell| mask.reason(cell.column, cell.sample).is_some())
            .filter_map(|cell| Some((*t.get(cell.sample)?, cell.value)))
            .collect();
        Series::points("excluded", points)
    }
}

/// The inputs with their SHA-256, the version, the element set, the calibrations used and made, and
/// the time per stage.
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

#[cfg(test)]
mod tests {
    use super::{PassContext, RawColumns, eclipses};
    use crate::validate::mask::ExclusionReason;

    #[test]
    fn the_raw_columns_are_the_telemetry_as_read_and_the_excluded_points_their_values() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let mut ctx = PassContext::load(
            &root.join("calib/tns0-2/spacecraft.toml"),
            &root.join("fixtures/passes/settling-2017-09-24/telemetry.csv"),
            Some(&root.join("fixtures/tle/iss-2017.tle")),
        )
        .unwrap();
        // an estimator's rejections on top of the screening's, one of them twice
        ctx.exclude_mag_samples(&[10, 11, 500, 10], ExclusionReason::FitResidual);
        ctx.exclude_cells(&[(3, 700), (4, 701)], ExclusionReason::Stuck);
        let raw = ctx.raw_telemetry();
        assert_eq!(
            ctx.mask.apply(&raw),
            ctx.telemetry,
            "the mask of the rebuilt raw telemetry"
        );
        assert!(
            raw.mag_nt[10].iter().all(Option::is_some) && ctx.telemetry.mag_nt[10][0].is_none()
        );
        let columns = RawColumns::of(&ctx);
        let n_pd = columns.photodiodes();
        let t: Vec<f64> = (0..raw.len()).map(|k| k as f64).collect();
        for c in 0..5 + n_pd {
            let expected: Vec<Option<f64>> = (0..raw.len()).map(|k| raw.cell(c, k)).collect();
            assert_eq!(columns.column(c), expected, "column {c}");
            let points: Vec<(f64, f64)> = (0..raw.len())
                .filter(|&k| ctx.mask.reason(c, k).is_some())
                .filter_map(|k| Some((t[k], raw.cell(c, k)?)))
                .collect();
            assert_eq!(
                columns.excluded_points(&t, c..c + 1).points,
                points,
                "column {c}"
            );
        }
    }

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
}
