//! Figures for the reports: line and point plots drawn as inline SVG with plotters.
//!
//! Long series are thinned to the minimum and maximum of each horizontal pixel column, so a figure
//! keeps the envelope of a 24-hour pass while its SVG stays small. Non-finite values break a line.

use plotters::prelude::*;

use super::{ReportError, Result};

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mark {
    /// A polyline.
    Line,
    /// Small dots.
    Points,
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
}

impl Series {
    /// A line series.
    pub fn line(name: &str, points: Vec<(f64, f64)>) -> Self {
        Self {
            name: name.to_owned(),
            points,
            mark: Mark::Line,
        }
    }

    /// A point series.
    pub fn points(name: &str, points: Vec<(f64, f64)>) -> Self {
        Self {
            name: name.to_owned(),
            points,
            mark: Mark::Points,
        }
    }
}

/// A figure: axes labels and series.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// Identifier, unique in a report (used as the HTML id).
    pub id: String,
    /// Caption.
    pub title: String,
    /// X axis label with unit.
    pub x_label: String,
    /// Y axis label with unit.
    pub y_label: String,
    /// The series.
    pub series: Vec<Series>,
}

const WIDTH_PX: u32 = 1000;
/// Width of the legend column right of the plotting area, px (legends never cover data).
const LEGEND_PX: u32 = 210;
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

impl Figure {
    /// A figure without series yet.
    pub fn new(id: &str, title: &str, x_label: &str, y_label: &str) -> Self {
        Self {
            id: id.to_owned(),
            title: title.to_owned(),
            x_label: x_label.to_owned(),
            y_label: y_label.to_owned(),
            series: vec![],
        }
    }

    /// Adds a series.
    pub fn with(mut self, series: Series) -> Self {
        self.series.push(series);
        self
    }

    /// The figure as an SVG document (no XML declaration, ready to inline in HTML).
    pub fn to_svg(&self) -> Result<String> {
        let (x_range, y_range) = self.ranges();
        let mut svg = String::new();
        {
            let root = SVGBackend::with_string(&mut svg, (WIDTH_PX, HEIGHT_PX)).into_drawing_area();
            self.draw(&root, x_range, y_range)
                .map_err(|e| ReportError::Plot {
                    figure: self.id.clone(),
                    reason: e.to_string(),
                })?;
            root.present().map_err(|e| ReportError::Plot {
                figure: self.id.clone(),
                reason: e.to_string(),
            })?;
        }
        Ok(svg)
    }

    fn draw(
        &self,
        root: &DrawingArea<SVGBackend<'_>, plotters::coord::Shift>,
        x_range: std::ops::Range<f64>,
        y_range: std::ops::Range<f64>,
    ) -> std::result::Result<(), Box<dyn std::error::Error + '_>> {
        root.fill(&WHITE)?;
        let with_legend = self.series.len() > 1;
        let (plot_area, legend_area) = if with_legend {
            let (p, l) = root.split_horizontally(WIDTH_PX - LEGEND_PX);
            (p, Some(l))
        } else {
            (root.clone(), None)
        };
        let mut chart = ChartBuilder::on(&plot_area)
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(80)
            .build_cartesian_2d(x_range.clone(), y_range)?;
        chart
            .configure_mesh()
            .x_desc(self.x_label.as_str())
            .y_desc(self.y_label.as_str())
            .x_label_formatter(&|v| tick(*v))
            .y_label_formatter(&|v| tick(*v))
            .label_style(("sans-serif", LABEL_FONT_PX))
            .axis_desc_style(("sans-serif", LABEL_FONT_PX + 1))
            .light_line_style(WHITE.mix(0.0))
            .draw()?;
        for (k, series) in self.series.iter().enumerate() {
            let color = PALETTE[k % PALETTE.len()];
            let thinned = thin(&series.points, &x_range, WIDTH_PX as usize);
            let drawn = match series.mark {
                Mark::Line => {
                    let mut anno = None;
                    for run in thinned
                        .split(|p| !(p.0.is_finite() && p.1.is_finite()))
                        .filter(|r| !r.is_empty())
                    {
                        anno = Some(chart.draw_series(LineSeries::new(
                            run.iter().copied(),
                            color.stroke_width(1),
                        ))?);
                    }
                    anno
                }
                Mark::Points => Some(
                    chart.draw_series(
                        thinned
                            .iter()
                            .filter(|p| p.0.is_finite() && p.1.is_finite())
                            .map(|p| Circle::new(*p, 2, color.filled())),
                    )?,
                ),
            };
            if let (Some(_), Some(legend)) = (drawn, &legend_area) {
                // One entry per series in the legend column, beside the plotting area.
                let y = 24 + 20 * k as i32;
                match series.mark {
                    Mark::Line => legend.draw(&PathElement::new(
                        vec![(6, y), (26, y)],
                        color.stroke_width(2),
                    ))?,
                    Mark::Points => legend.draw(&Circle::new((16, y), 3, color.filled()))?,
                }
                legend.draw(&Text::new(
                    series.name.clone(),
                    (32, y - LABEL_FONT_PX as i32 / 2),
                    ("sans-serif", LABEL_FONT_PX).into_font().color(&BLACK),
                ))?;
            }
        }
        Ok(())
    }

    /// Data ranges over all finite points, padded by 5 %; a unit range around a constant.
    fn ranges(&self) -> (std::ops::Range<f64>, std::ops::Range<f64>) {
        let finite = self
            .series
            .iter()
            .flat_map(|s| s.points.iter())
            .filter(|p| p.0.is_finite() && p.1.is_finite());
        let (mut x0, mut x1, mut y0, mut y1) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for p in finite {
            (x0, x1, y0, y1) = (x0.min(p.0), x1.max(p.0), y0.min(p.1), y1.max(p.1));
        }
        let pad = |a: f64, b: f64| {
            if !(a.is_finite() && b.is_finite()) {
                0.0..1.0
            } else if b - a < 1e-12 * a.abs().max(1.0) {
                a - 0.5 * a.abs().max(1.0)..b + 0.5 * b.abs().max(1.0)
            } else {
                a - 0.05 * (b - a)..b + 0.05 * (b - a)
            }
        };
        (pad(x0, x1), pad(y0, y1))
    }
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

/// A tick label: at most 4 significant decimals, no trailing zeros, no `-0` (ticks like `2000.0`
/// and `-0.0` read as noise).
fn tick(v: f64) -> String {
    let text = if v.abs() >= 1e5 || (v != 0.0 && v.abs() < 1e-3) {
        format!("{v:.2e}")
    } else {
        let s = format!("{v:.4}");
        s.trim_end_matches('0').trim_end_matches('.').to_owned()
    };
    if text == "-0" { "0".to_owned() } else { text }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_an_svg_with_its_labels() {
        let sine: Vec<(f64, f64)> = (0..100)
            .map(|k| (k as f64, (k as f64 / 10.0).sin()))
            .collect();
        let fig = Figure::new("f1", "A sine", "time, s", "value, nT")
            .with(Series::line("sin", sine))
            .with(Series::points("dots", vec![(1.0, 0.5)]));
        let svg = fig.to_svg().unwrap();
        assert!(svg.starts_with("<svg"), "{}", &svg[..40]);
        assert!(svg.contains("time, s") && svg.contains("value, nT") && svg.contains("sin"));
        assert!(svg.contains("<polyline") || svg.contains("<path"));
        // The legend entries sit right of the plotting area, never over the data.
        for name in ["sin", "dots"] {
            let x = svg
                .split("<text")
                .skip(1)
                .find(|t| {
                    let content = t.split('>').nth(1).and_then(|c| c.split('<').next());
                    content.map(str::trim) == Some(name)
                })
                .and_then(|t| t.split("x=\"").nth(1))
                .and_then(|r| r.split('"').next())
                .and_then(|v| v.parse::<f64>().ok())
                .unwrap_or_else(|| panic!("no legend entry {name}: {svg}"));
            assert!(x >= f64::from(WIDTH_PX - LEGEND_PX), "{name} at x = {x}");
        }
    }

    #[test]
    fn thinning_keeps_the_envelope_and_shrinks_long_series() {
        let n = 100_000;
        let points: Vec<(f64, f64)> = (0..n)
            .map(|k| {
                (
                    k as f64,
                    if k == 54_321 {
                        10.0
                    } else {
                        (k as f64 * 0.01).sin()
                    },
                )
            })
            .collect();
        let thinned = thin(&points, &(0.0..n as f64), 900);
        assert!(thinned.len() <= 4 * 901);
        assert!(
            thinned.iter().any(|p| (p.1 - 10.0).abs() < 1e-12),
            "the spike survives"
        );
        let max = thinned
            .iter()
            .map(|p| p.1)
            .filter(|y| *y < 5.0)
            .fold(f64::MIN, f64::max);
        assert!((max - 1.0).abs() < 1e-3);
    }

    #[test]
    fn ticks_read_as_numbers() {
        assert_eq!(tick(2000.0), "2000");
        assert_eq!(tick(-0.0), "0");
        assert_eq!(tick(-0.00001), "-1.00e-5");
        assert_eq!(tick(0.25), "0.25");
        assert_eq!(tick(-1.5), "-1.5");
        assert_eq!(tick(123_456.0), "1.23e5");
    }

    #[test]
    fn empty_and_constant_figures_still_draw() {
        assert!(Figure::new("e", "empty", "x", "y").to_svg().is_ok());
        let flat = Figure::new("c", "flat", "x", "y")
            .with(Series::line("c", vec![(0.0, 3.0), (1.0, 3.0)]));
        assert!(flat.to_svg().is_ok());
    }
}
