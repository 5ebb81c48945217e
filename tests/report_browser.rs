//! A report with figures opens in a real headless browser, is not blank, shows every figure, and
//! is valid HTML: a synthetic report, and the report of `calval calibrate` on a second pass of a
//! spacecraft's history, which has every figure of a pass and the multi-pass damping trend.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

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
    // The layout check can fail: a legend moved over the data is found.
    let moved = std::fs::read_to_string(&path).unwrap().replace(
        "<g class=\"legend\"",
        "<g class=\"legend\" transform=\"translate(-500 40)\"",
    );
    std::fs::write(&path, moved).unwrap();
    let findings = common::browser::layout_findings(&path);
    assert!(
        findings.contains("fig-1: legend entry over the plotting area: x"),
        "{findings}"
    );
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

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// `calval calibrate` of a bundled pass (TLE from the spacecraft file) into `out`, history `history`.
fn calibrate(pass: &str, out: &Path, history: &Path) {
    let o = Command::new(env!("CARGO_BIN_EXE_calval"))
        .args(["calibrate", "--spacecraft"])
        .arg(root().join("calib/tns0-2/spacecraft.toml"))
        .arg("--telemetry")
        .arg(root().join(format!("fixtures/passes/{pass}/telemetry.csv")))
        .arg("--out")
        .arg(out)
        .arg("--history-dir")
        .arg(history)
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{pass}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

#[test]
#[ignore = "needs chromium and tidy; .ci/run installs them and runs this"]
fn pass_report_with_the_damping_trend_renders_in_chromium_and_validates() {
    let dir = tempfile::tempdir().unwrap();
    let history = dir.path().join("history");
    calibrate(
        "fast-tumble-2017-08-19",
        &dir.path().join("first"),
        &history,
    );
    let out = dir.path().join("second");
    calibrate("settling-2017-09-24", &out, &history);
    let report = out.join("report.html");
    let html = std::fs::read_to_string(&report).unwrap();
    assert!(html.contains("Mean |w| of 2 passes"), "damping fit numbers");
    common::browser::check_html_valid(&report);
    let mut figures = common::browser::PASS_FIGURES.to_vec();
    figures.push("fig-damping");
    common::browser::check_pass_report_in_browser(&report, &figures);
}
