//! Checks of a rendered HTML report in a real headless browser (Debian's chromium) and with an HTML
//! validator (tidy). `.ci/run` installs both; the tests that use this are `#[ignore]`d in a plain
//! `cargo test` on a machine without them, and `.ci/run` runs them.

use std::path::Path;
use std::process::Command;

/// Flags for a root, headless, offline chromium (see the env notes: no background networking).
const CHROMIUM_FLAGS: [&str; 9] = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--hide-scrollbars",
];

/// A screenshot of an empty white page of this size is a few kB; a page with figures is far larger.
const NOT_BLANK_MIN_BYTES: u64 = 20_000;

/// Renders `html` in chromium and checks that the page is not blank and that every figure id is in
/// the rendered DOM with an SVG inside.
pub fn check_in_browser(html: &Path, figure_ids: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let profile = dir.path().join("profile");
    let shot = dir.path().join("shot.png");
    let url = format!("file://{}", html.canonicalize().unwrap().display());
    let run = |extra: &[String]| {
        Command::new("chromium")
            .args(CHROMIUM_FLAGS)
            .arg(format!("--user-data-dir={}", profile.display()))
            .args(extra)
            .arg(&url)
            .output()
            .expect("chromium runs (apt-get install chromium)")
    };
    let dom = run(&["--dump-dom".to_owned()]);
    assert!(
        dom.status.success(),
        "{}",
        String::from_utf8_lossy(&dom.stderr)
    );
    let dom = String::from_utf8_lossy(&dom.stdout);
    for id in figure_ids {
        let at = dom
            .find(&format!("id=\"{id}\""))
            .unwrap_or_else(|| panic!("figure {id} missing in the rendered page"));
        assert!(
            dom[at..].find("<svg").is_some_and(|p| p < 400),
            "figure {id} has no SVG"
        );
    }
    let o = run(&[
        format!("--screenshot={}", shot.display()),
        "--window-size=1200,2400".to_owned(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let bytes = std::fs::metadata(&shot).unwrap().len();
    assert!(
        bytes > NOT_BLANK_MIN_BYTES,
        "screenshot of {bytes} bytes looks blank"
    );
}

/// Runs tidy on `html` and fails on any error or warning (misnested or stray tags, bad attributes).
pub fn check_html_valid(html: &Path) {
    let o = Command::new("tidy")
        .args(["-q", "-e"])
        .arg(html)
        .output()
        .expect("tidy runs (apt-get install tidy)");
    let report = String::from_utf8_lossy(&o.stderr);
    assert!(
        o.status.success() && report.trim().is_empty(),
        "tidy: {report}"
    );
}

/// The figures every pass report has (the damping trend only with two passes or more).
pub const PASS_FIGURES: [&str; 15] = [
    "fig-mag-raw",
    "fig-mag-magnitude",
    "fig-field-direction",
    "fig-direction-residual",
    "fig-quaternion",
    "fig-attitude-sigma",
    "fig-rates",
    "fig-z-field",
    "fig-photodiodes-raw",
    "fig-pd-pd1",
    "fig-pd-pd6",
    "fig-uv-raw",
    "fig-uv-angle",
    "fig-ir-raw",
    "fig-illumination",
];
