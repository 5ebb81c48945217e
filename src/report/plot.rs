//! Figures for the reports: line and point plots drawn as inline SVG with plotters.
//!
//! Long series are thinned to the minimum and maximum of each horizontal pixel column, so a figure
//! keeps the envelope of a 24-hour pass while its SVG stays small. Non-finite values break a line.
//!
//! Every figure has the same size and the same plotting-area width, with its legend in a column to
//! the right (an SVG group of class `legend`, beside an invisible `rect` of class `plot-area` that
//! marks the plotting area, so a browser test can check that no legend covers data). The figures of
//! a pass share one [`TimeAxis`]: UTC tick labels at round times over the same span, aligned from
//! one figure to the next, with the eclipses shaded.

use std::fmt::Write as _;

use plotters::prelude::*;

pub use super::axes::TimeAxis;
use super::axes::{TickedAxis, nice_ticks, tick};
use super::{ReportError, Result, escape};

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mark {
    /// A polyline.
    Line,
    /// Small dots.
    Points,
    /// A dashed polyline (bands and thresholds).
    Dashed,
}

/// One named series of (x, y) points.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend name.
    pub name: String,
    /// Points; non-finite values break the line.
    pub points: Vec<(f64, f64)>,
    /// Line or points.
    pub mark: Mark,
    /// Palette index of its colour (`None`: the series' position); two series with one index are
    /// one legend entry (the upper and the lower line of a band).
    pub color: Option<usize>,
}

impl Series {
    /// A line series.
    pub fn line(name: &str, points: Vec<(f64, f64)>) -> Self {
        Self::of(name, points, Mark::Line)
    }

    /// A point series.
    pub fn points(name: &str, points: Vec<(f64, f64)>) -> Self {
        Self::of(name, points, Mark::Points)
    }

    /// A dashed line series.
    pub fn dashed(name: &str, points: Vec<(f64, f64)>) -> Self {
        Self::of(name, points, Mark::Dashed)
    }

    fn of(name: &str, points: Vec<(f64, f64)>, mark: Mark) -> Self {
        Self {
            name: name.to_owned(),
            points,
            mark,
            color: None,
        }
    }

    /// The series in palette colour `index`: a second series with the same index and name shares
    /// its legend entry.
    pub fn colored(mut self, index: usize) -> Self {
        self.color = Some(index);
        self
    }
}

/// A figure: axes labels and series.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// Identifier, unique in a report (used as the HTML id).
    pub id: String,
    /// Caption.
    pub title: String,
    /// X axis label with unit (replaced by the time axis's, when there is one).
    pub x_label: String,
    /// Y axis label with unit.
    pub y_label: String,
    /// The series.
    pub series: Vec<Series>,
    /// The pass's time axis, when x is time.
    pub time_axis: Option<TimeAxis>,
}

/// Width of every figure, px.
pub const WIDTH_PX: u32 = 1040;
/// Width of the legend column right of the plotting area, px (legends never cover data).
pub const LEGEND_PX: u32 = 250;
/// Font size of tick labels and legend entries, px.
const LABEL_FONT_PX: u32 = 14;
const HEIGHT_PX: u32 = 340;
const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
];
/// Opacity of the shading of [`TimeAxis::shaded_s`].
const SHADE_OPACITY: f64 = 0.12;

impl Figure {
    /// A figure without series yet.
    pub fn new(id: &str, title: &str, x_label: &str, y_label: &str) -> Self {
        Self {
            id: id.to_owned(),
            title: title.to_owned(),
            x_label: x_label.to_owned(),
            y_label: y_label.to_owned(),
            series: vec![],
            time_axis: None,
        }
    }

    /// A figure of a pass over `axis`.
    pub fn over_time(id: &str, title: &str, y_label: &str, axis: &TimeAxis) -> Self {
        Self {
            time_axis: Some(axis.clone()),
            ..Self::new(id, title, &axis.label(), y_label)
        }
    }

    /// Adds a series. One over the pass's time axis is thinned here as it is when drawn
    /// ([`thin`], the same bins), so that the report of a long pass holds the envelope of each
    /// series, not every sample.
    pub fn with(mut self, mut series: Series) -> Self {
        if let Some(axis) = &self.time_axis {
            series.points = thin(&series.points, &time_x_range(axis), WIDTH_PX as usize);
        }
        self.series.push(series);
        self
    }

    /// The figure as an SVG document (no XML declaration, ready to inline in HTML).
    pub fn to_svg(&self) -> Result<String> {
        let (x_range, y_range) = self.ranges();
        let mut svg = String::new();
        let (plot_px, dots) = {
            let root = SVGBackend::with_string(&mut svg, (WIDTH_PX, HEIGHT_PX)).into_drawing_area();
            let drawn = self
                .draw(&root, x_range, y_range)
                .map_err(|e| ReportError::Plot {
                    figure: self.id.clone(),
                    reason: e.to_string(),
                })?;
            root.present().map_err(|e| ReportError::Plot {
                figure: self.id.clone(),
                reason: e.to_string(),
            })?;
            drawn
        };
        let extra = dots + &self.legend_svg(plot_px);
        match svg.rfind("</svg>") {
            Some(end) => svg.insert_str(end, &extra),
            None => svg.push_str(&extra),
        }
        Ok(svg)
    }

    /// Draws the figure; returns the plotting area in pixels (x range, y range) and the point
    /// series as SVG paths.
    fn draw(
        &self,
        root: &DrawingArea<SVGBackend<'_>, plotters::coord::Shift>,
        x_range: std::ops::Range<f64>,
        y_range: std::ops::Range<f64>,
    ) -> std::result::Result<(PixelRect, String), Box<dyn std::error::Error + '_>> {
        root.fill(&WHITE)?;
        let mut dots = String::new();
        let (plot_area, _legend_area) = root.split_horizontally(WIDTH_PX - LEGEND_PX);
        let ticks = self.x_ticks(&x_range);
        let positions: Vec<f64> = ticks.iter().map(|t| t.0).collect();
        let label_of = |x: &f64| {
            ticks
                .iter()
                .find(|t| (t.0 - x).abs() <= 1e-9 * (1.0 + x.abs()))
                .map_or_else(|| tick(*x), |t| t.1.clone())
        };
        let (y0, y1) = (y_range.start, y_range.end);
        let mut chart = ChartBuilder::on(&plot_area)
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(80)
            .build_cartesian_2d(
                TickedAxis {
                    range: x_range.clone(),
                    ticks: positions,
                },
                y_range,
            )?;
        chart
            .configure_mesh()
            .x_desc(self.x_label.as_str())
            .y_desc(self.y_label.as_str())
            .x_label_formatter(&label_of)
            .y_label_formatter(&|v| tick(*v))
            .label_style(("sans-serif", LABEL_FONT_PX))
            .axis_desc_style(("sans-serif", LABEL_FONT_PX + 1))
            .light_line_style(WHITE.mix(0.0))
            .draw()?;
        if let Some(axis) = &self.time_axis {
            chart.draw_series(axis.shaded_s.iter().map(|&(a, b)| {
                let (a, b) = (a.max(x_range.start), b.min(x_range.end));
                Rectangle::new([(a, y0), (b, y1)], BLACK.mix(SHADE_OPACITY).filled())
            }))?;
        }
        for (k, series) in self.series.iter().enumerate() {
            let color = PALETTE[series.color.unwrap_or(k) % PALETTE.len()];
            let thinned = thin(&series.points, &x_range, WIDTH_PX as usize);
            let runs = || {
                thinned
                    .split(|p| !(p.0.is_finite() && p.1.is_finite()))
                    .filter(|r| !r.is_empty())
            };
            match series.mark {
                Mark::Line => {
                    for run in runs() {
                        chart.draw_series(LineSeries::new(
                            run.iter().copied(),
                            color.stroke_width(1),
                        ))?;
                    }
                }
                Mark::Dashed => {
                    for run in runs() {
                        chart.draw_series(DashedLineSeries::new(
                            run.iter().copied(),
                            6,
                            4,
                            color.stroke_width(2),
                        ))?;
                    }
                }
                Mark::Points => {
                    dots.push_str(&points_path(&thinned, color, |p| chart.backend_coord(p)));
                }
            }
        }
        let (xs, ys) = chart.plotting_area().get_pixel_range();
        Ok((PixelRect { xs, ys }, dots))
    }

    /// The x axis's ticks and their labels: the time axis's, else round numbers over `x_range`.
    fn x_ticks(&self, x_range: &std::ops::Range<f64>) -> Vec<(f64, String)> {
        match &self.time_axis {
            Some(axis) => axis.ticks(),
            None => nice_ticks(x_range, 8)
                .into_iter()
                .map(|x| (x, tick(x)))
                .collect(),
        }
    }

    /// The legend column (one entry per series name and colour, and the shading's) and the
    /// marker of the plotting area, as SVG elements.
    fn legend_svg(&self, plot: PixelRect) -> String {
        let mut out = format!(
            "<rect class=\"plot-area\" x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"none\"/>",
            plot.xs.start,
            plot.ys.start,
            plot.xs.end - plot.xs.start,
            plot.ys.end - plot.ys.start
        );
        out.push_str("<g class=\"legend\" font-family=\"sans-serif\" font-size=\"14\">");
        let x0 = i64::from(WIDTH_PX - LEGEND_PX) + 6;
        let mut seen: Vec<(String, usize)> = vec![];
        let mut row = 0;
        let mut entry = |out: &mut String, symbol: String, name: &str| {
            let y = 24 + 20 * row;
            row += 1;
            let _ = write!(
                out,
                "{}<text x=\"{}\" y=\"{}\" dominant-baseline=\"middle\">{}</text>",
                symbol.replace("{y}", &y.to_string()),
                x0 + 28,
                y,
                escape(name)
            );
        };
        for (k, series) in self.series.iter().enumerate() {
            let index = series.color.unwrap_or(k) % PALETTE.len();
            if seen.iter().any(|(n, i)| *n == series.name && *i == index) {
                continue;
            }
            seen.push((series.name.clone(), index));
            let RGBColor(r, g, b) = PALETTE[index];
            let color = format!("#{r:02x}{g:02x}{b:02x}");
            let symbol = match series.mark {
                Mark::Line => format!(
                    "<line x1=\"{x0}\" y1=\"{{y}}\" x2=\"{}\" y2=\"{{y}}\" stroke=\"{color}\" stroke-width=\"2\"/>",
                    x0 + 20
                ),
                Mark::Dashed => format!(
                    "<line x1=\"{x0}\" y1=\"{{y}}\" x2=\"{}\" y2=\"{{y}}\" stroke=\"{color}\" stroke-width=\"2\" stroke-dasharray=\"6 4\"/>",
                    x0 + 20
                ),
                Mark::Points => format!(
                    "<circle cx=\"{}\" cy=\"{{y}}\" r=\"3\" fill=\"{color}\"/>",
                    x0 + 10
                ),
            };
            entry(&mut out, symbol, &series.name);
        }
        if let Some(axis) = self.time_axis.as_ref().filter(|a| !a.shaded_s.is_empty()) {
            let symbol = format!(
                "<rect x=\"{x0}\" y=\"{{y}}\" transform=\"translate(0 -6)\" width=\"20\" height=\"12\" fill=\"#000000\" fill-opacity=\"{SHADE_OPACITY}\"/>"
            );
            entry(&mut out, symbol, &axis.shade_name);
        }
        out.push_str("</g>");
        out
    }

    /// Data ranges over all finite points, padded by 5 %; a unit range around a constant. A
    /// figure over a time axis spans the whole pass, so that the figures of a pass align.
    fn ranges(&self) -> (std::ops::Range<f64>, std::ops::Range<f64>) {
        let finite = || {
            self.series
                .iter()
                .flat_map(|s| s.points.iter())
                .filter(|p| p.0.is_finite() && p.1.is_finite())
        };
        let (mut x0, mut x1, mut y0, mut y1) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for p in finite() {
            (x0, x1) = (x0.min(p.0), x1.max(p.0));
        }
        if let Some(axis) = &self.time_axis {
            (x0, x1) = (0.0, axis.span_s.max(1.0));
        }
        for p in finite().filter(|p| p.0 >= x0 && p.0 <= x1) {
            (y0, y1) = (y0.min(p.1), y1.max(p.1));
        }
        let x_range = self
            .time_axis
            .as_ref()
            .map_or_else(|| pad(x0, x1, 0.05), time_x_range);
        (x_range, pad(y0, y1, 0.05))
    }
}

/// The x range of a figure over the time axis `axis`: the whole pass, padded by 1 %.
fn time_x_range(axis: &TimeAxis) -> std::ops::Range<f64> {
    pad(0.0, axis.span_s.max(1.0), 0.01)
}

/// `a..b` padded by `share` of its width on each side; a unit range around a constant.
fn pad(a: f64, b: f64, share: f64) -> std::ops::Range<f64> {
    if !(a.is_finite() && b.is_finite()) {
        0.0..1.0
    } else if b - a < 1e-12 * a.abs().max(1.0) {
        a - 0.5 * a.abs().max(1.0)..b + 0.5 * b.abs().max(1.0)
    } else {
        a - share * (b - a)..b + share * (b - a)
    }
}

/// A rectangle in SVG pixels.
#[derive(Debug, Clone, PartialEq)]
struct PixelRect {
    xs: std::ops::Range<i32>,
    ys: std::ops::Range<i32>,
}

/// A point series as one SVG path of zero-length round-capped segments, one per pixel hit (`to_px`
/// maps a point to its backend pixel): a tenth of the markup of a circle per point (a 24-hour
/// pass's scatter stays small). Points with a non-finite coordinate are left out.
fn points_path(
    points: &[(f64, f64)],
    color: RGBColor,
    to_px: impl Fn(&(f64, f64)) -> (i32, i32),
) -> String {
    let mut dots = String::new();
    let mut hit = std::collections::HashSet::new();
    let mut d = String::new();
    for p in points.iter().filter(|p| p.0.is_finite() && p.1.is_finite()) {
        let (x, y) = to_px(p);
        if hit.insert((x, y)) {
            let _ = write!(d, "M{x} {y}h0");
        }
    }
    let RGBColor(r, g, b) = color;
    let _ = write!(
        dots,
        "<path d=\"{d}\" stroke=\"#{r:02x}{g:02x}{b:02x}\" stroke-width=\"4\" stroke-opacity=\"0.6\" stroke-linecap=\"round\" fill=\"none\"/>"
    );
    dots
}

/// At most the first, minimum, maximum and last point of each of `columns` bins in x, in x order;
/// gaps (non-finite points) are kept as breaks.
fn thin(points: &[(f64, f64)], x_range: &std::ops::Range<f64>, columns: usize) -> Vec<(f64, f64)> {
    if points.len() <= 4 * columns {
        return points.to_vec();
    }
    let width = (x_range.end - x_range.start) / columns as f64;
    let mut out = Vec::with_capacity(4 * columns);
    let mut bin: Vec<(f64, f64)> = Vec::new();
    let mut current = None;
    let flush = |bin: &mut Vec<(f64, f64)>, out: &mut Vec<(f64, f64)>| {
        if let (Some(first), Some(last)) = (bin.first().copied(), bin.last().copied()) {
            let lo = bin
                .iter()
                .copied()
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .unwrap_or(first);
            let hi = bin
                .iter()
                .copied()
                .max_by(|a, b| a.1.total_cmp(&b.1))
                .unwrap_or(first);
            let mut four = [first, lo, hi, last];
            four.sort_by(|a, b| a.0.total_cmp(&b.0));
            out.extend(four);
        }
        bin.clear();
    };
    for &p in points {
        if !(p.0.is_finite() && p.1.is_finite()) {
            flush(&mut bin, &mut out);
            out.push(p);
            current = None;
            continue;
        }
        let index = ((p.0 - x_range.start) / width).floor() as i64;
        if current != Some(index) {
            flush(&mut bin, &mut out);
            current = Some(index);
        }
        bin.push(p);
    }
    flush(&mut bin, &mut out);
    out
}

#[cfg(test)]
#[path = "plot_tests.rs"]
mod tests;
