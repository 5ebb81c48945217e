//! Typed inside, documents at the edge (issue 16): the conversions from the documents' forms (the
//! paper's scalar-last quaternion components, ISO 8601 text) appear only where documents and
//! arguments are read, never in domain code.

use std::path::{Path, PathBuf};

/// Where the conversions belong, with the reason.
const BOUNDARY: [(&str, &str); 7] = [
    ("src/io/", "the documents calval reads and writes"),
    ("src/cli/", "the command line's arguments"),
    ("src/time.rs", "defines parse_iso8601"),
    ("src/frames.rs", "defines from_paper_components"),
    ("src/spacecraft/toml_file/", "the spacecraft file's reader"),
    ("src/simulate/scenario.rs", "the scenario file's reader"),
    (
        "src/design/mod.rs",
        "the design file's reader (its [design] epoch)",
    ),
];

/// The conversions.
const CONVERSIONS: [&str; 2] = ["from_paper_components(", "parse_iso8601("];

fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            sources(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The non-test code of a source file: test files are skipped, and a file's `#[cfg(test)]` module
/// is cut off (the crate keeps its unit tests at the end of a file).
fn code_of(relative: &str, text: &str) -> Option<String> {
    let name = relative.rsplit('/').next().unwrap_or(relative);
    if name == "tests.rs" || name.ends_with("_tests.rs") || relative.contains("/tests/") {
        return None;
    }
    Some(match text.find("#[cfg(test)]") {
        Some(at) => text[..at].to_owned(),
        None => text.to_owned(),
    })
}

fn leaks(root: &Path) -> Vec<String> {
    let mut files = vec![];
    sources(&root.join("src"), &mut files);
    let mut found = vec![];
    for path in files {
        let relative = path
            .strip_prefix(root)
            .unwrap()
            .to_string_lossy()
            .replace('\\', "/");
        if BOUNDARY.iter().any(|(p, _)| relative.starts_with(p)) {
            continue;
        }
        let Some(code) = code_of(&relative, &std::fs::read_to_string(&path).unwrap()) else {
            continue;
        };
        for (i, line) in code.lines().enumerate() {
            let is_doc = line.trim_start().starts_with("//");
            for c in CONVERSIONS.iter().filter(|c| !is_doc && line.contains(*c)) {
                found.push(format!("{relative}:{}: {c}", i + 1));
            }
        }
    }
    found
}

#[test]
fn document_conversions_stay_at_the_boundary() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let found = leaks(&root);
    assert!(
        found.is_empty(),
        "conversions in domain code:\n{}",
        found.join("\n")
    );
}

#[test]
fn a_planted_conversion_is_found() {
    let dir = tempfile::tempdir().unwrap();
    let planted = dir.path().join("src/attitude");
    std::fs::create_dir_all(&planted).unwrap();
    std::fs::write(
        planted.join("plant.rs"),
        "fn f() { let q = crate::frames::from_paper_components(l); }\n\
         #[cfg(test)]\nmod tests { fn g() { Epoch::parse_iso8601(\"x\"); } }\n",
    )
    .unwrap();
    std::fs::create_dir_all(dir.path().join("src/io")).unwrap();
    std::fs::write(
        dir.path().join("src/io/reader.rs"),
        "fn r() { Epoch::parse_iso8601(t); }\n",
    )
    .unwrap();
    assert_eq!(
        leaks(dir.path()),
        ["src/attitude/plant.rs:1: from_paper_components("]
    );
}
