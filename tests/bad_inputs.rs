//! The bad-input corpus: every case of `tests/bad_inputs/cases.toml` runs the real binary in a
//! temporary folder and must exit with its code (2), print a message matching its pattern, create no
//! file (the folder listings before and after are compared) and end within [`CASE_TIME_LIMIT_S`].
//!
//! # The folder of a case
//! Each case starts from the same valid files: `sc.toml` (the bundled TNS-0 No. 2 spacecraft file,
//! its `[orbit] tle` pointing at `iss.tle`), `iss.tle` (the bundled ISS element sets), `tel.csv` (a
//! valid three-row pass at 2017-10-02T12:02:27Z), `scen.toml` (the bundled steady scenario, 60 s,
//! its `tle` pointing at `iss.tle`), `att.csv` (an attitude of the three rows) and `pass/result.json`
//! (a pass result for `damping`). A case then writes (`write`), edits (`edit`: from, to, in one
//! file; the text must be found), creates folders (`mkdir`) and runs `args` (split at spaces) in
//! that folder. In written text, `<FF>` stands for the byte 0xFF (invalid UTF-8).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use serde::Deserialize;

/// Longest time a case may take, s: each fails at reading or checking, before any fitting.
const CASE_TIME_LIMIT_S: f64 = 10.0;
/// Smallest corpus (issue 17).
const MIN_CASES: usize = 60;

#[derive(Deserialize)]
struct Corpus {
    case: Vec<Case>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Case {
    name: String,
    /// telemetry, tle, spacecraft, scenario or paths.
    kind: String,
    args: String,
    #[serde(default)]
    write: BTreeMap<String, String>,
    #[serde(default)]
    edit: Vec<[String; 3]>,
    #[serde(default)]
    mkdir: Vec<String>,
    #[serde(default = "two")]
    exit: i32,
    /// Regular expression the standard error must match.
    expect: String,
}

fn two() -> i32 {
    2
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

const TELEMETRY: &str = "time,mag_x,mag_y,mag_z,pd1,pd2,pd3,pd4,pd5,pd6,uv,ir
2017-10-02T12:02:27.000Z,5800.0,-90800.0,-20900.0,20.00,20.00,20.00,20.00,20.00,20.00,,100.00
2017-10-02T12:02:28.000Z,5810.0,-90790.0,-20910.0,20.00,20.00,20.00,20.00,20.00,20.00,,100.00
2017-10-02T12:02:29.000Z,5820.0,-90780.0,-20920.0,20.00,20.00,20.00,20.00,20.00,20.00,,100.00
";

const ATTITUDE: &str = "time,q1,q2,q3,q0,w_x_deg_s,w_y_deg_s,w_z_deg_s
2017-10-02T12:02:27.000Z,0,0,0,1,0,0,0
2017-10-02T12:02:28.000Z,0,0,0,1,0,0,0
2017-10-02T12:02:29.000Z,0,0,0,1,0,0,0
";

const RESULT: &str = r#"{"pass": {"start": "2017-10-02T12:02:27.000Z"},
 "attitude": {"motion": {"rate_norm_mean_deg_s": 0.5}}}
"#;

fn read(path: &str) -> String {
    std::fs::read_to_string(root().join(path)).unwrap()
}

/// The valid starting files of every case.
fn base_files() -> Vec<(&'static str, String)> {
    let sc = read("calib/tns0-2/spacecraft.toml").replace(
        "tle = \"../../fixtures/tle/iss-2017.tle\"",
        "tle = \"iss.tle\"",
    );
    assert!(
        sc.contains("tle = \"iss.tle\""),
        "the bundled [orbit] tle moved"
    );
    let scen = read("fixtures/scenarios/steady-2017-10-02.toml")
        .replace("tle = \"../tle/iss-2017.tle\"", "tle = \"iss.tle\"")
        .replace("duration_s = 11200.0", "duration_s = 60.0");
    assert!(scen.contains("duration_s = 60.0") && scen.contains("\"iss.tle\""));
    vec![
        ("sc.toml", sc),
        ("iss.tle", read("fixtures/tle/iss-2017.tle")),
        ("tel.csv", TELEMETRY.to_owned()),
        ("scen.toml", scen),
        ("att.csv", ATTITUDE.to_owned()),
        ("pass/result.json", RESULT.to_owned()),
    ]
}

fn bytes_of(text: &str) -> Vec<u8> {
    let mut out = Vec::new();
    for (k, part) in text.split("<FF>").enumerate() {
        if k > 0 {
            out.push(0xFF);
        }
        out.extend_from_slice(part.as_bytes());
    }
    out
}

fn put(dir: &Path, name: &str, bytes: &[u8]) {
    let path = dir.join(name);
    if let Some(parent) = path.parent() {
        std::fs::create_dir_all(parent).unwrap();
    }
    std::fs::write(path, bytes).unwrap();
}

/// Every path under `dir` with its size, sorted.
fn listing(dir: &Path) -> Vec<(String, u64)> {
    fn walk(dir: &Path, base: &Path, out: &mut Vec<(String, u64)>) {
        for e in std::fs::read_dir(dir).unwrap().flatten() {
            let p = e.path();
            let size = e.metadata().map(|m| m.len()).unwrap_or(0);
            let name = p.strip_prefix(base).unwrap().display().to_string();
            if p.is_dir() {
                out.push((format!("{name}/"), 0));
                walk(&p, base, out);
            } else {
                out.push((name, size));
            }
        }
    }
    let mut out = Vec::new();
    walk(dir, dir, &mut out);
    out.sort();
    out
}

fn prepare(case: &Case, dir: &Path) {
    for (name, text) in base_files() {
        put(dir, name, text.as_bytes());
    }
    for [file, from, to] in &case.edit {
        let path = dir.join(file);
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(
            text.contains(from.as_str()),
            "{}: edit: `{from}` not in {file}",
            case.name
        );
        std::fs::write(&path, bytes_of(&text.replacen(from.as_str(), to, 1))).unwrap();
    }
    for (name, text) in &case.write {
        put(dir, name, &bytes_of(text));
    }
    for folder in &case.mkdir {
        std::fs::create_dir_all(dir.join(folder)).unwrap();
    }
}

/// What went wrong with one case, if anything.
fn run_case(case: &Case) -> Option<String> {
    let dir = tempfile::tempdir().unwrap();
    prepare(case, dir.path());
    let before = listing(dir.path());
    let started = Instant::now();
    let out = Command::new(env!("CARGO_BIN_EXE_calval"))
        .args(case.args.split_whitespace())
        .current_dir(dir.path())
        .output()
        .unwrap();
    let elapsed = started.elapsed();
    let stderr = String::from_utf8_lossy(&out.stderr);
    let pattern = regex::Regex::new(&case.expect).unwrap();
    let mut faults = Vec::new();
    if out.status.code() != Some(case.exit) {
        faults.push(format!(
            "exit {:?}, expected {}",
            out.status.code(),
            case.exit
        ));
    }
    if !pattern.is_match(&stderr) {
        faults.push(format!("message does not match /{}/", case.expect));
    }
    let after = listing(dir.path());
    if after != before {
        let new: Vec<_> = after.iter().filter(|e| !before.contains(e)).collect();
        let gone: Vec<_> = before.iter().filter(|e| !after.contains(e)).collect();
        faults.push(format!(
            "files changed: new {new:?}, changed or gone {gone:?}"
        ));
    }
    if elapsed > Duration::from_secs_f64(CASE_TIME_LIMIT_S) {
        faults.push(format!("took {:.1} s", elapsed.as_secs_f64()));
    }
    (!faults.is_empty()).then(|| {
        format!(
            "{}: {}\n    stderr: {}",
            case.name,
            faults.join("; "),
            stderr.trim()
        )
    })
}

fn corpus() -> Corpus {
    toml::from_str(&read("tests/bad_inputs/cases.toml")).unwrap()
}

#[test]
fn every_bad_input_exits_2_with_its_message_and_writes_nothing() {
    let corpus = corpus();
    assert!(
        corpus.case.len() >= MIN_CASES,
        "{} cases, at least {MIN_CASES} wanted",
        corpus.case.len()
    );
    let failures: Vec<String> = corpus.case.iter().filter_map(run_case).collect();
    assert!(
        failures.is_empty(),
        "{} of {} cases failed:\n{}",
        failures.len(),
        corpus.case.len(),
        failures.join("\n")
    );
}

#[test]
fn the_corpus_covers_every_kind_of_input_with_unique_names() {
    let corpus = corpus();
    let mut names: Vec<&str> = corpus.case.iter().map(|c| c.name.as_str()).collect();
    names.sort_unstable();
    let before = names.len();
    names.dedup();
    assert_eq!(names.len(), before, "case names repeat");
    for kind in ["telemetry", "tle", "spacecraft", "scenario", "paths"] {
        let n = corpus.case.iter().filter(|c| c.kind == kind).count();
        assert!(n >= 5, "only {n} cases of kind {kind}");
    }
    assert!(
        corpus.case.iter().all(|c| {
            ["telemetry", "tle", "spacecraft", "scenario", "paths"].contains(&c.kind.as_str())
        }),
        "unknown kind"
    );
}

/// The harness itself: the base files are valid (a case fails for its own change only).
#[test]
fn the_base_files_are_accepted() {
    let dir = tempfile::tempdir().unwrap();
    for (name, text) in base_files() {
        put(dir.path(), name, text.as_bytes());
    }
    let sc = calval::spacecraft::Spacecraft::read_toml(&dir.path().join("sc.toml")).unwrap();
    let t = calval::io::telemetry::Telemetry::read(&dir.path().join("tel.csv"), &sc.columns);
    assert_eq!(t.unwrap().len(), 3);
    calval::simulate::Scenario::read(&dir.path().join("scen.toml")).unwrap();
    calval::orbit::TleFile::read(&dir.path().join("iss.tle")).unwrap();
}
