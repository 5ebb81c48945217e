//! Tests of the SVG plots.

use super::super::axes::tests::axis;
use super::*;

#[test]
fn draws_an_svg_with_its_labels() {
    let sine: Vec<(f64, f64)> = (0..100)
        .map(|k| (f64::from(k), (f64::from(k) / 10.0).sin()))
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
                f64::from(k),
                if k == 54_321 {
                    10.0
                } else {
                    (f64::from(k) * 0.01).sin()
                },
            )
        })
        .collect();
    let thinned = thin(&points, &(0.0..f64::from(n)), 900);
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
fn figures_over_one_time_axis_align_and_shade_it() {
    let a = axis("2017-08-19T12:00:00Z", 1000.0);
    let short = Figure::over_time("a", "a", "y", &a)
        .with(Series::line("y", vec![(400.0, 1.0), (500.0, 2.0)]));
    let long = Figure::over_time("b", "b", "y", &a)
        .with(Series::line("y", vec![(0.0, 1.0), (1000.0, 2.0)]));
    assert_eq!(
        short.ranges().0,
        long.ranges().0,
        "one x range over the pass"
    );
    let svg = short.to_svg().unwrap();
    let area = |svg: &str| {
        svg.split("class=\"plot-area\"")
            .nth(1)
            .map(|r| r[..60].to_owned())
    };
    assert_eq!(
        area(&svg),
        area(&long.to_svg().unwrap()),
        "one plotting area"
    );
    assert!(svg.contains(">eclipse</text>") && svg.contains("UTC on 2017-08-19"));
    assert!(svg.contains("12:05"), "a UTC tick: {svg}");
}

#[test]
fn empty_and_constant_figures_still_draw() {
    assert!(Figure::new("e", "empty", "x", "y").to_svg().is_ok());
    let flat =
        Figure::new("c", "flat", "x", "y").with(Series::line("c", vec![(0.0, 3.0), (1.0, 3.0)]));
    assert!(flat.to_svg().is_ok());
}
