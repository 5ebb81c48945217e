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

/// Width of the browser window the reports are checked at, px.
pub const WINDOW_WIDTH_PX: u32 = 1400;

/// Runs chromium on `url` with `extra` flags in a fresh profile.
fn chromium(url: &str, extra: &[String]) -> std::process::Output {
    let dir = tempfile::tempdir().unwrap();
    let profile = dir.path().join("profile");
    Command::new("chromium")
        .args(CHROMIUM_FLAGS)
        .arg(format!("--user-data-dir={}", profile.display()))
        .args(extra)
        .arg(url)
        .output()
        .expect("chromium runs (apt-get install chromium)")
}

/// The DOM chromium renders from `html` at the checked width.
fn rendered_dom(html: &Path) -> String {
    let url = format!("file://{}", html.canonicalize().unwrap().display());
    let dom = chromium(
        &url,
        &[
            "--dump-dom".to_owned(),
            format!("--window-size={WINDOW_WIDTH_PX},900"),
        ],
    );
    assert!(
        dom.status.success(),
        "{}",
        String::from_utf8_lossy(&dom.stderr)
    );
    String::from_utf8_lossy(&dom.stdout).into_owned()
}

/// A script that measures, in the laid-out page, every figure's legend entries against its
/// plotting area (`rect.plot-area`) and the page, and writes what it finds into `pre#layout`.
const LAYOUT_SCRIPT: &str = r#"<script>
const out = [];
const page = document.documentElement.clientWidth;
document.querySelectorAll('figure').forEach(f => {
  const svg = f.querySelector('svg');
  const area = svg && svg.querySelector('rect.plot-area');
  if (!area) { out.push(f.id + ': no plotting area'); return; }
  const a = area.getBoundingClientRect();
  const s = svg.getBoundingClientRect();
  if (s.right > page + 0.5) out.push(f.id + ': wider than the page');
  f.querySelectorAll('g.legend > *').forEach(e => {
    const b = e.getBoundingClientRect();
    if (b.width === 0 && b.height === 0) return;
    if (b.left < a.right && b.right > a.left && b.top < a.bottom && b.bottom > a.top)
      out.push(f.id + ': legend entry over the plotting area: ' + (e.textContent || e.tagName));
    if (b.right > s.right + 0.5)
      out.push(f.id + ': legend entry cut off: ' + (e.textContent || e.tagName));
  });
});
const pre = document.createElement('pre');
pre.id = 'layout';
pre.textContent = out.length ? out.join('\n') : 'LAYOUT OK';
document.body.appendChild(pre);
</script>"#;

/// What the layout script finds in `html` laid out in chromium: `LAYOUT OK`, or one line per
/// legend entry over its plotting area, cut off, or figure wider than the page.
pub fn layout_findings(html: &Path) -> String {
    let dir = tempfile::tempdir().unwrap();
    let probe = dir.path().join("probe.html");
    let text = std::fs::read_to_string(html).unwrap();
    let at = text.rfind("</body>").expect("a </body>");
    std::fs::write(
        &probe,
        format!("{}{LAYOUT_SCRIPT}{}", &text[..at], &text[at..]),
    )
    .unwrap();
    let dom = rendered_dom(&probe);
    let start = dom
        .find("<pre id=\"layout\">")
        .expect("the layout script ran")
        + 17;
    let end = start + dom[start..].find("</pre>").unwrap();
    dom[start..end].to_owned()
}

/// Renders `html` in chromium at [`WINDOW_WIDTH_PX`] and checks that the page is not blank, that
/// every figure id is in the rendered DOM with an SVG inside, that no legend lies over its
/// plotting area or is cut off, and that every verdict reads as its style says.
pub fn check_in_browser(html: &Path, figure_ids: &[&str]) {
    let dom = rendered_dom(html);
    for id in figure_ids {
        let at = dom
            .find(&format!("id=\"{id}\""))
            .unwrap_or_else(|| panic!("figure {id} missing in the rendered page"));
        assert!(
            dom[at..].find("<svg").is_some_and(|p| p < 400),
            "figure {id} has no SVG"
        );
    }
    for (class, words) in verdicts(&dom) {
        let expected = match class.as_str() {
            "pass" => "PASS",
            "fail" => "FAIL",
            "not-judged" => "NOT JUDGED",
            "insufficient-data" => "INSUFFICIENT DATA",
            other => panic!("unknown verdict style {other}"),
        };
        assert_eq!(words, expected, "a verdict of style {class}");
    }
    let layout = layout_findings(html);
    assert_eq!(layout.trim(), "LAYOUT OK", "{layout}");
    let dir = tempfile::tempdir().unwrap();
    let shot = dir.path().join("shot.png");
    let url = format!("file://{}", html.canonicalize().unwrap().display());
    let o = chromium(
        &url,
        &[
            format!("--screenshot={}", shot.display()),
            format!("--window-size={WINDOW_WIDTH_PX},2400"),
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let bytes = std::fs::metadata(&shot).unwrap().len();
    assert!(
        bytes > NOT_BLANK_MIN_BYTES,
        "screenshot of {bytes} bytes looks blank"
    );
}

/// Every verdict span of a rendered page: its style class and its words.
pub fn verdicts(dom: &str) -> Vec<(String, String)> {
    dom.split("<span class=\"verdict ")
        .skip(1)
        .filter_map(|rest| {
            let (class, after) = rest.split_once('"')?;
            let words = after.split_once('>')?.1.split_once('<')?.0;
            Some((class.to_owned(), words.to_owned()))
        })
        .collect()
}

/// The checks of a pass report beyond [`check_in_browser`]: the verdict banner opens the page with
/// the pass's overall verdict, and the comparison rows (not judged) never read PASS.
pub fn check_pass_report_in_browser(html: &Path, figure_ids: &[&str]) {
    check_in_browser(html, figure_ids);
    let dom = rendered_dom(html);
    let banner = dom
        .find("<section id=\"verdict\">")
        .expect("a verdict section");
    assert!(
        dom[..banner].find("<section").is_none(),
        "the verdict is the first section"
    );
    let first = verdicts(&dom[banner..]);
    assert!(
        first
            .first()
            .is_some_and(|(c, _)| c == "pass" || c == "fail"),
        "the banner carries the overall verdict: {first:?}"
    );
    for line in dom.split("<p>").filter(|l| l.contains("for comparison")) {
        assert!(
            line.contains("verdict not-judged"),
            "a comparison row is judged: {line}"
        );
    }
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
pub const PASS_FIGURES: [&str; 25] = [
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
    "fig-resid-mag-direction",
    "fig-hist-mag-direction",
    "fig-resid-mag-magnitude",
    "fig-hist-mag-magnitude",
    "fig-resid-pd1",
    "fig-hist-pd1",
    "fig-resid-uv",
    "fig-hist-uv",
    "fig-resid-ir",
    "fig-hist-ir",
];
