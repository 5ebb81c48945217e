//! The documents of a bundled pass stay as they are (issue 16: a refactoring changes no document).
//!
//! `calval calibrate` runs on the bundled fast-tumble pass and each document it writes is compared
//! byte for byte with the copy in `fixtures/documents/fast-tumble-2017-08-19/`, after two
//! normalisations: the output folder's path becomes `<DIR>` and the repository's `<ROOT>`, and the
//! per-stage times (`seconds` and `total_s` in `result.json`, the "time per stage" row of the
//! report) are dropped. The report's figures
//! (its `<svg>` blocks) are left out of its copy to keep the fixture small; their numbers are
//! those of `attitude.csv` and `result.json`.
//!
//! A change that alters a document on purpose re-writes the copies with
//! `CALVAL_BLESS_DOCUMENTS=1 cargo test --test documents` and says why in its commit.

mod common;

use std::path::Path;

use common::pass::{calibrate, root, spacecraft_path};

const PASS: &str = "fast-tumble-2017-08-19";

/// The documents compared: the name in the output folder and the name of the copy.
const DOCUMENTS: [(&str, &str); 5] = [
    ("out/result.json", "result.json"),
    ("out/attitude.json", "attitude.json"),
    ("out/attitude.csv", "attitude.csv"),
    ("out/attitude.aem", "attitude.aem"),
    ("out/report.html", "report-without-figures.html"),
];

fn normalised(text: &str, dir: &Path) -> String {
    let text = text
        .replace(&dir.display().to_string(), "<DIR>")
        .replace(&root().display().to_string(), "<ROOT>");
    let mut out = String::with_capacity(text.len());
    let mut in_svg = false;
    for line in text.lines() {
        let trimmed = line.trim_start();
        let timing = ["\"seconds\":", "\"total_s\":"]
            .iter()
            .any(|key| trimmed.starts_with(key));
        if timing || line.contains("time per stage") {
            continue;
        }
        // Figures: from the line opening an <svg> to the one closing it.
        if let Some(at) = line.find("<svg") {
            out.push_str(&line[..at]);
            out.push_str("<svg/>");
            in_svg = !line[at..].contains("</svg>");
            if !in_svg {
                let end = line.rfind("</svg>").unwrap() + "</svg>".len();
                out.push_str(&line[end..]);
            }
            out.push('\n');
            continue;
        }
        if in_svg {
            if let Some(end) = line.find("</svg>") {
                in_svg = false;
                out.push_str(&line[end + "</svg>".len()..]);
                out.push('\n');
            }
            continue;
        }
        out.push_str(line);
        out.push('\n');
    }
    out
}

fn first_difference(a: &str, b: &str) -> String {
    for (i, (x, y)) in a.lines().zip(b.lines()).enumerate() {
        if x != y {
            return format!("line {}:\n  fixture: {x}\n  now:     {y}", i + 1);
        }
    }
    format!(
        "one is a prefix of the other ({} and {} lines)",
        a.lines().count(),
        b.lines().count()
    )
}

#[test]
fn the_documents_of_the_bundled_fast_tumble_pass_are_unchanged() {
    let dir = tempfile::tempdir().unwrap();
    let telemetry = root().join(format!("fixtures/passes/{PASS}/telemetry.csv"));
    let out = calibrate(dir.path(), &spacecraft_path(), &telemetry);
    assert!(
        out.status.code().is_some_and(|c| c <= 1),
        "calibrate failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let history: Vec<_> = std::fs::read_dir(dir.path().join("history"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert_eq!(history.len(), 1, "one history document: {history:?}");
    let mut documents: Vec<(std::path::PathBuf, String)> = DOCUMENTS
        .iter()
        .map(|(made, copy)| (dir.path().join(made), (*copy).to_owned()))
        .collect();
    documents.push((history[0].clone(), "history.json".into()));
    let fixtures = root().join(format!("fixtures/documents/{PASS}"));
    let bless = std::env::var_os("CALVAL_BLESS_DOCUMENTS").is_some();
    let mut changed = vec![];
    for (made, copy) in &documents {
        let now = normalised(&std::fs::read_to_string(made).unwrap(), dir.path());
        let fixture = fixtures.join(copy);
        if bless {
            std::fs::create_dir_all(&fixtures).unwrap();
            std::fs::write(&fixture, &now).unwrap();
            continue;
        }
        let before = std::fs::read_to_string(&fixture)
            .unwrap_or_else(|e| panic!("{}: {e} (bless to create it)", fixture.display()));
        if before != now {
            changed.push(format!("{copy}: {}", first_difference(&before, &now)));
        }
    }
    assert!(
        changed.is_empty(),
        "documents changed (re-bless only when on purpose):\n{}",
        changed.join("\n")
    );
}
