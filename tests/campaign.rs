//! `calval campaign` end to end (issue 15, items 1 and 2): six 20-minute passes over 25 days of the
//! settling spacecraft (the bundled 2017-09-24 scenario at other times and seeds) whose
//! magnetometer bias drifts along Z (the axis such passes observe best), simulated into a folder of
//! pass folders.
//! The campaign calibrates them in parallel, writes its table, trends and report, recovers the
//! drift within its sigmas, reuses unchanged passes on a re-run, carries on past a broken pass
//! (exit 1, named), and refuses a passes folder without passes (exit 2, nothing written).

mod common;

use std::path::Path;
use std::process::{Command, Output};

use calval::simulate::{Scenario, simulate};
use calval::spacecraft::Spacecraft;
use serde_json::Value;

const PASSES: usize = 6;
const DAYS_APART: f64 = 5.0;
/// The true drift of the bias's z axis, nT per day.
const DRIFT_Z_NT_PER_DAY: f64 = 8.0;
const BIAS_NT: [f64; 3] = [5800.0, -90800.0, -20900.0];
/// The drift's error within this many of its sigmas (a 3-sigma test of one number).
const DRIFT_SIGMAS: f64 = 3.0;

/// Simulates the campaign's passes into `dir/pNN/telemetry.csv`.
fn simulate_passes(dir: &Path) {
    simulate_passes_with_jump(dir, None);
}

/// As [`simulate_passes`], with the bias of one pass moved by a jump (nT) when given.
fn simulate_passes_with_jump(dir: &Path, jump: Option<(usize, [f64; 3])>) {
    let root = common::pass::root();
    let sc = Spacecraft::read_toml(&common::pass::spacecraft_path()).unwrap();
    let base =
        std::fs::read_to_string(root.join("fixtures/scenarios/settling-2017-09-24.toml")).unwrap();
    let start = calval::time::Epoch::parse_iso8601("2017-09-05T06:00:00Z").unwrap();
    for k in 0..PASSES {
        let days = DAYS_APART * k as f64;
        let t0 = start.add_seconds(days * 86_400.0).unwrap();
        let mut bias = [
            BIAS_NT[0],
            BIAS_NT[1],
            BIAS_NT[2] + DRIFT_Z_NT_PER_DAY * days,
        ];
        if let Some((_, step)) = jump.filter(|(pass, _)| *pass == k) {
            (0..3).for_each(|i| bias[i] += step[i]);
        }
        let text = base
            .replace(
                "start = \"2017-09-24T20:42:58Z\"",
                &format!("start = \"{}\"", t0.to_iso8601_ms()),
            )
            .replace("seed = 20170924", &format!("seed = {}", 4_000 + k))
            .replace(
                "bias_nt = [5800.0, -90800.0, -20900.0]",
                &format!("bias_nt = {bias:?}"),
            );
        let scenario =
            Scenario::from_toml_str(&text, &root.join("fixtures/scenarios/campaign-pass.toml"))
                .unwrap();
        let pass = simulate(&sc, &scenario).unwrap();
        pass.write(&dir.join(format!("p{k:02}")), &sc).unwrap();
    }
}

fn campaign(passes: &Path, out: &Path) -> Output {
    campaign_with(passes, out, &[])
}

fn campaign_with(passes: &Path, out: &Path, extra: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_calval"))
        .arg("campaign")
        .arg("--spacecraft")
        .arg(common::pass::spacecraft_path())
        .arg("--passes")
        .arg(passes)
        .arg("--out")
        .arg(out)
        .arg("--tle")
        .arg(common::pass::root().join("fixtures/tle/iss-2017.tle"))
        .args(["--jobs", "2"])
        .args(extra)
        .output()
        .unwrap()
}

fn document(out: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("campaign.json")).unwrap()).unwrap()
}

fn trend<'a>(doc: &'a Value, parameter: &str) -> &'a Value {
    doc["trends"]
        .as_array()
        .unwrap()
        .iter()
        .find(|t| t["parameter"] == parameter)
        .unwrap_or_else(|| panic!("no trend of {parameter}"))
}

#[test]
fn a_campaign_calibrates_trends_resumes_and_carries_on_past_a_broken_pass() {
    let dir = tempfile::tempdir().unwrap();
    let passes = dir.path().join("passes");
    simulate_passes(&passes);
    let out = dir.path().join("campaign");
    let o = campaign(&passes, &out);
    let stderr = String::from_utf8_lossy(&o.stderr);
    eprintln!("{stderr}");
    let doc = document(&out);
    let summary = &doc["summary"];
    assert_eq!(summary["passes"], PASSES);
    assert_eq!(
        o.status.code(),
        Some(if summary["validated"] == PASSES { 0 } else { 1 }),
        "{stderr}"
    );
    let rows = doc["passes"].as_array().unwrap();
    let names: Vec<&str> = rows.iter().map(|r| r["name"].as_str().unwrap()).collect();
    assert_eq!(
        names,
        ["p00", "p01", "p02", "p03", "p04", "p05"],
        "time order"
    );
    for r in rows {
        assert_eq!(r["reused"], false);
        let report = out.join(r["report"].as_str().unwrap());
        assert!(report.is_file(), "{}", report.display());
    }
    let z = trend(&doc, "magnetometer.bias_z_nt");
    let drift = z["drift_per_day"].as_f64().unwrap();
    let sigma = z["drift_sigma_per_day"].as_f64().unwrap();
    eprintln!("bias z drift {drift:.2} +- {sigma:.2} nT/day (true {DRIFT_Z_NT_PER_DAY})");
    assert!(
        (drift - DRIFT_Z_NT_PER_DAY).abs() < DRIFT_SIGMAS * sigma
            && sigma < 0.25 * DRIFT_Z_NT_PER_DAY,
        "{drift} +- {sigma}"
    );
    let html = std::fs::read_to_string(out.join("campaign.html")).unwrap();
    assert!(html.contains("href=\"passes/p00/report.html\""));
    assert!(html.contains("id=\"fig-trend-magnetometer-bias_x_nt\""));
    assert!(!html.contains("<script") && !html.contains("href=\"http"));

    // A re-run with nothing changed calibrates nothing again.
    let again = campaign(&passes, &out);
    assert_eq!(again.status.code(), o.status.code());
    let doc2 = document(&out);
    assert!(
        doc2["passes"]
            .as_array()
            .unwrap()
            .iter()
            .all(|r| r["reused"] == true)
    );
    assert_eq!(doc2["trends"], doc["trends"]);

    // A broken pass is a row with its error; the others are reused; exit 1 names it.
    let broken = passes.join("p03/telemetry.csv");
    let good = std::fs::read_to_string(&broken).unwrap();
    std::fs::write(&broken, format!("{good}not,a,row\n")).unwrap();
    let third = campaign(&passes, &out);
    assert_eq!(third.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&third.stderr);
    assert!(
        stderr.contains("not validated") && stderr.contains("p03"),
        "{stderr}"
    );
    let doc3 = document(&out);
    for r in doc3["passes"].as_array().unwrap() {
        let is_broken = r["name"] == "p03";
        assert_eq!(r["reused"], !is_broken, "{}", r["name"]);
        if is_broken {
            assert_eq!(r["status"], "error");
            assert!(
                r["error"].as_str().unwrap().contains("telemetry.csv"),
                "{r}"
            );
        }
    }
    assert_eq!(doc3["summary"]["errors"][0], "p03");

    // Mended, the pass is calibrated again (an error is never reused), the others still reused.
    std::fs::write(&broken, good).unwrap();
    assert_eq!(campaign(&passes, &out).status.code(), o.status.code());
    for r in document(&out)["passes"].as_array().unwrap() {
        assert_eq!(r["reused"], r["name"] != "p03", "{}", r["name"]);
    }
}

/// A folder of a pass's name that the campaign did not write is never removed: the pass is refused
/// with an error naming it, the others go on. A manifest's bad name is refused at its line.
#[test]
fn a_folder_the_campaign_did_not_write_is_kept_and_a_bad_manifest_is_refused_at_its_line() {
    let dir = tempfile::tempdir().unwrap();
    let passes = dir.path().join("passes");
    simulate_passes(&passes);
    let out = dir.path().join("campaign");
    let mine = out.join("passes/p02");
    std::fs::create_dir_all(&mine).unwrap();
    std::fs::write(mine.join("notes.txt"), "mine").unwrap();
    let o = campaign(&passes, &out);
    assert_eq!(o.status.code(), Some(1));
    assert_eq!(
        std::fs::read_to_string(mine.join("notes.txt")).unwrap(),
        "mine"
    );
    let doc = document(&out);
    let row = &doc["passes"].as_array().unwrap()[2];
    assert_eq!(row["status"], "error");
    assert!(
        row["error"]
            .as_str()
            .unwrap()
            .contains("campaign-pass.json"),
        "{row}"
    );
    let manifest = dir.path().join("manifest.csv");
    std::fs::write(
        &manifest,
        "pass,telemetry\np00,passes/p00/telemetry.csv\nbad name,passes/p01/telemetry.csv\n",
    )
    .unwrap();
    let o = campaign(&manifest, &dir.path().join("other"));
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("manifest.csv:3:") && err.contains("bad name"),
        "{err}"
    );
}

#[test]
fn a_passes_folder_without_passes_exits_2_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let empty = dir.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let out = dir.path().join("campaign");
    let o = campaign(&empty, &out);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("no pass found"));
    assert!(!out.exists());
}

/// Issue 15, item 4: each pass of a manifest calibrated as one task of a job array (`calibrate
/// --manifest M --index I` into a shared folder), then `campaign --collect` fits the trends of what
/// the tasks left there: the same as one local campaign of the same passes.
#[test]
fn job_array_tasks_and_collect_give_the_local_campaign() {
    let dir = tempfile::tempdir().unwrap();
    let passes = dir.path().join("passes");
    simulate_passes(&passes);
    let manifest = dir.path().join("manifest.csv");
    let rows: String = (0..PASSES)
        .rev() // the manifest's order is not the time order
        .map(|k| format!("p{k:02},passes/p{k:02}/telemetry.csv,\n"))
        .collect();
    std::fs::write(&manifest, format!("pass,telemetry,tle\n{rows}")).unwrap();
    let shared = dir.path().join("shared");
    let tle = common::pass::root().join("fixtures/tle/iss-2017.tle");
    let task = |index: usize| {
        Command::new(env!("CARGO_BIN_EXE_calval"))
            .arg("calibrate")
            .arg("--spacecraft")
            .arg(common::pass::spacecraft_path())
            .arg("--manifest")
            .arg(&manifest)
            .arg("--index")
            .arg(index.to_string())
            .arg("--tle")
            .arg(&tle)
            .arg("--out")
            .arg(&shared)
            .output()
            .unwrap()
    };
    for index in 0..PASSES {
        let o = task(index);
        assert!(
            o.status.code() == Some(0) || o.status.code() == Some(1),
            "{}",
            String::from_utf8_lossy(&o.stderr)
        );
        let name = format!("p{:02}", PASSES - 1 - index);
        assert!(
            shared
                .join("passes")
                .join(&name)
                .join("report.html")
                .is_file()
        );
    }
    let past = task(PASSES);
    assert_eq!(past.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&past.stderr).contains("--index"));
    let collect = Command::new(env!("CARGO_BIN_EXE_calval"))
        .arg("campaign")
        .arg("--spacecraft")
        .arg(common::pass::spacecraft_path())
        .arg("--collect")
        .arg(&shared)
        .output()
        .unwrap();
    assert!(collect.status.code() == Some(0) || collect.status.code() == Some(1));
    let collected = document(&shared);
    let local = dir.path().join("local");
    campaign(&manifest, &local);
    let direct = document(&local);
    assert_eq!(collected["trends"], direct["trends"]);
    assert_eq!(collected["summary"], direct["summary"]);
    let names: Vec<&str> = collected["passes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["name"].as_str().unwrap())
        .collect();
    assert_eq!(
        names,
        ["p00", "p01", "p02", "p03", "p04", "p05"],
        "time order"
    );
}

/// A pass whose magnetometer bias jumped by 3000 nT along X is flagged for it; re-run with the
/// other passes' trend as its prior, it contradicts the prior, which is not used; the prior is a
/// calibration document at the trend's value.
#[test]
fn a_flagged_pass_is_re_run_with_its_trend_prior_and_a_jump_refuses_it() {
    let dir = tempfile::tempdir().unwrap();
    let passes = dir.path().join("passes");
    simulate_passes_with_jump(&passes, Some((3, [3000.0, 0.0, 0.0])));
    let out = dir.path().join("campaign");
    let o = campaign_with(&passes, &out, &["--rerun-flagged"]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    let doc = document(&out);
    let flags = doc["flags"].as_array().unwrap();
    assert!(
        flags
            .iter()
            .any(|f| f["pass"] == "p03" && f["parameter"] == "magnetometer.bias_x_nt"),
        "{flags:?}\n{stderr}"
    );
    let reruns = doc["reruns"].as_array().unwrap();
    let r = reruns.iter().find(|r| r["pass"] == "p03").unwrap();
    assert_eq!(r["prior"], "priors/p03.json", "{r}");
    assert_eq!(r["prior_used"], false, "{r}");
    assert!(
        r["prior_rejected"]
            .as_str()
            .unwrap()
            .contains("contradicts"),
        "{r}"
    );
    assert!(out.join("passes/p03/trend-prior/report.html").exists());
    assert!(
        stderr.contains("re-run of p03 with its trend prior"),
        "{stderr}"
    );
    // The prior: the trend's bias x, far from the pass's own and close to the truth.
    let prior: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("priors/p03.json")).unwrap())
            .unwrap();
    let m = &prior["magnetometer"];
    assert_eq!(m["method"], "campaign_trend");
    let (value, sigma) = (
        m["bias_nt"][0].as_f64().unwrap(),
        m["bias_sigma_nt"][0].as_f64().unwrap(),
    );
    assert!(
        (value - BIAS_NT[0]).abs() < 3.0 * sigma,
        "{value} +- {sigma}"
    );
    // The trends are those of the passes alone: the re-run does not enter them.
    assert_eq!(trend(&doc, "magnetometer.bias_x_nt")["passes_used"], PASSES);
}

/// At a campaign level of 0.01 sigma (2.0 sigma per test over the campaign's 105 tests) a healthy
/// pass is flagged by chance (p05 for pd3's dark level, +2.1 sigma); re-run with its trend prior,
/// it takes it: a pass that only scattered agrees with what the others say of it.
#[test]
fn a_pass_flagged_by_chance_takes_its_trend_prior() {
    let dir = tempfile::tempdir().unwrap();
    let passes = dir.path().join("passes");
    simulate_passes(&passes);
    let out = dir.path().join("campaign");
    let o = campaign_with(&passes, &out, &["--rerun-flagged", "--flag-sigmas", "0.01"]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    let doc = document(&out);
    let reruns = doc["reruns"].as_array().unwrap();
    assert!(!reruns.is_empty(), "{stderr}");
    for r in reruns {
        assert_eq!(r["prior_used"], true, "{r}\n{stderr}");
        assert!(r["prior_rejected"].is_null(), "{r}");
        assert_eq!(r["status"], "validated", "{r}");
    }
}
