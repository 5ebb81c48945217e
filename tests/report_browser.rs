//! A report with figures opens in a real headless browser, is not blank, shows every figure, and
//! is valid HTML.

mod common;

use calval::report::{Block, Figure, Report, Section, Series};

#[test]
#[ignore = "needs chromium and tidy; .ci/run installs them and runs this"]
fn report_renders_in_chromium_and_validates() {
    let mut s = Section::new("fields", "Field & friends");
    for k in 0..3 {
        let points = (0..2000)
            .map(|t| {
                (
                    f64::from(t),
                    (f64::from(t) / (50.0 + 10.0 * f64::from(k))).sin(),
                )
            })
            .collect();
        s.push(Block::Figure(
            Figure::new(&format!("fig-{k}"), "a sine", "time, s", "B, nT")
                .with(Series::line("x", points)),
        ));
    }
    s.push(Block::Table {
        header: vec!["a".into(), "b".into()],
        rows: vec![vec!["1".into(), "<2>".into()]],
    });
    let html = Report {
        title: "test report".into(),
        sections: vec![s],
    }
    .to_html()
    .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("report.html");
    std::fs::write(&path, html).unwrap();
    common::browser::check_html_valid(&path);
    common::browser::check_in_browser(&path, &["fig-0", "fig-1", "fig-2"]);
}

#[test]
#[ignore = "needs tidy; .ci/run installs it and runs this"]
#[should_panic(expected = "tidy")]
fn the_validity_check_rejects_a_stray_tag() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.html");
    std::fs::write(&path, "<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>x</title></head><body><div>x</div></span></body></html>").unwrap();
    common::browser::check_html_valid(&path);
}
