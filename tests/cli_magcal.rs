//! End-to-end tests of `calval magcal`: the real binary in a temporary folder, on a synthetic
//! tumbling pass (tests/support/magcal_pass.rs) written as telemetry CSV.

#[path = "support/magcal_pass.rs"]
mod support;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use calval::io::telemetry::Telemetry;
use calval::spacecraft::Spacecraft;
use calval::time::Epoch;
use serde_json::Value;

const STEP_S: f64 = 10.0;
/// Bias budget per axis, nT (issue); the CSV's 0.1 nT rounding is far below it.
const BIAS_BUDGET_NT: f64 = 50.0;

struct Setup {
    _dir: tempfile::TempDir,
    root: PathBuf,
    spacecraft: PathBuf,
    telemetry: PathBuf,
}

fn setup() -> Setup {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().to_owned();
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR"));
    let spacecraft = root.join("tns0-2/spacecraft.toml");
    std::fs::create_dir_all(spacecraft.parent().unwrap()).unwrap();
    std::fs::copy(manifest.join("calib/tns0-2/spacecraft.toml"), &spacecraft).unwrap();
    let sc = Spacecraft::read_toml(&spacecraft).unwrap();
    let field = support::field_orb_nt(STEP_S, support::ORBIT_S);
    let pass = support::pass(
        &field,
        STEP_S,
        support::Attitude::Tumbling { rate_deg_s: 3.0 },
        11,
        0.0,
    );
    let start = Epoch::parse_iso8601(support::START).unwrap();
    let n = pass.b_meas_nt.len();
    let telemetry = Telemetry {
        times: (0..n)
            .map(|k| start.add_seconds(k as f64 * STEP_S).unwrap())
            .collect(),
        mag_nt: pass
            .b_meas_nt
            .iter()
            .map(|b| [Some(b.x), Some(b.y), Some(b.z)])
            .collect(),
        photodiodes: vec![vec![None; sc.columns.photodiodes.len()]; n],
        uv: vec![None; n],
        ir: vec![None; n],
    };
    let path = root.join("pass.csv");
    telemetry.write(&path, &sc.columns).unwrap();
    Setup {
        _dir: dir,
        root,
        spacecraft,
        telemetry: path,
    }
}

fn magcal(s: &Setup, out: &Path, prior: Option<&Path>) -> Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_calval"));
    cmd.arg("magcal")
        .arg("--spacecraft")
        .arg(&s.spacecraft)
        .arg("--telemetry")
        .arg(&s.telemetry);
    cmd.arg("--tle")
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/tle/iss-2017.tle"));
    cmd.arg("--out").arg(out);
    if let Some(p) = prior {
        cmd.arg("--prior").arg(p);
    }
    cmd.output().unwrap()
}

/// `magcal` run to success: the document it wrote to `out`.
fn calibrated(s: &Setup, out: &Path, prior: Option<&Path>) -> Value {
    let o = magcal(s, out, prior);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_str(&std::fs::read_to_string(out).unwrap()).unwrap()
}

#[test]
fn writes_the_contract_keys_and_the_history() {
    let s = setup();
    let out = s.root.join("magcal.json");
    let doc = calibrated(&s, &out, None);
    let m = &doc["magnetometer"];
    for key in [
        "bias_nt",
        "bias_sigma_nt",
        "paper_bias_nt",
        "weakest_direction",
    ] {
        assert_eq!(m[key].as_array().map(Vec::len), Some(3), "{key}");
    }
    for key in ["matrix", "matrix_sigma"] {
        let rows = m[key].as_array().unwrap();
        assert!(
            rows.len() == 3 && rows.iter().all(|r| r.as_array().unwrap().len() == 3),
            "{key}"
        );
    }
    assert!(
        m["residual_rms_nt"]["before"].is_number() && m["residual_rms_nt"]["after"].is_number()
    );
    assert_eq!(m["method"], "attitude_independent_lm_huber");
    assert_eq!(m["status"], "converged");
    assert!(m["outliers"].is_array() && m["sample_count"].as_u64() == Some(557));
    for (i, truth) in support::PAPER_BIAS_NT.iter().enumerate() {
        let b = m["bias_nt"][i].as_f64().unwrap();
        assert!((b - truth).abs() < BIAS_BUDGET_NT, "axis {i}: {b}");
    }
    let history = s.root.join("tns0-2/history");
    let first = history.join("magcal_2017-10-02T12-02-27.000Z.json");
    assert_eq!(std::fs::read(&first).unwrap(), std::fs::read(&out).unwrap());
    // A second run with the first as prior never overwrites the history.
    let o = magcal(&s, &s.root.join("second.json"), Some(&first));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        history
            .join("magcal_2017-10-02T12-02-27.000Z_2.json")
            .exists()
    );
    assert_eq!(std::fs::read(&first).unwrap(), std::fs::read(&out).unwrap());
    let second: Value =
        serde_json::from_str(&std::fs::read_to_string(s.root.join("second.json")).unwrap())
            .unwrap();
    assert_eq!(second["magnetometer"]["prior_used"], true);
}

#[test]
fn bad_input_exits_2_with_file_and_line() {
    let s = setup();
    let mut text = std::fs::read_to_string(&s.telemetry).unwrap();
    text.push_str("2017-10-02T14:00:00.000Z,abc,1,2,,,,,,,,\n");
    std::fs::write(&s.telemetry, text).unwrap();
    let o = magcal(&s, &s.root.join("out.json"), None);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("pass.csv:559:"), "{err}");
    assert!(!s.root.join("out.json").exists());
    let bad_prior = s.root.join("prior.json");
    std::fs::write(&bad_prior, "{\n  \"magnetometer\": 3\n}\n").unwrap();
    let o = magcal(&s, &s.root.join("out.json"), Some(&bad_prior));
    assert_eq!(o.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("prior.json:2:"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// Issue 15: `magcal` uses the magnetometer only, so a file with the time and magnetometer columns
/// alone is a pass, calibrated as the same readings with empty optical columns are.
#[test]
fn a_file_of_magnetometer_columns_only_is_a_pass() {
    let s = setup();
    let a = calibrated(&s, &s.root.join("full.json"), None);
    let text = std::fs::read_to_string(&s.telemetry).unwrap();
    let mag_only: String = text
        .lines()
        .map(|line| line.split(',').take(4).collect::<Vec<_>>().join(",") + "\n")
        .collect();
    assert!(mag_only.lines().next().unwrap().split(',').count() == 4);
    std::fs::write(&s.telemetry, mag_only).unwrap();
    let b = calibrated(&s, &s.root.join("mag_only.json"), None);
    assert_eq!(b["magnetometer"]["status"], "converged");
    for key in ["bias_nt", "matrix", "bias_sigma_nt", "sample_count"] {
        assert_eq!(a["magnetometer"][key], b["magnetometer"][key], "{key}");
    }
}

/// Issue 15: a calibration that did not converge is never a prior: `--prior` with one is refused
/// before any work, naming the file, and nothing is written.
#[test]
fn a_prior_that_did_not_converge_is_refused() {
    let s = setup();
    let mut doc = calibrated(&s, &s.root.join("first.json"), None);
    doc["magnetometer"]["status"] = "not_converged".into();
    let prior = s.root.join("stalled.json");
    std::fs::write(&prior, serde_json::to_string_pretty(&doc).unwrap()).unwrap();
    let out = s.root.join("second.json");
    let o = magcal(&s, &out, Some(&prior));
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("stalled.json") && err.contains("not_converged"),
        "{err}"
    );
    assert!(!out.exists());
}

/// The pass's data rows split into `parts` files of consecutive rows: their paths.
fn split_pass(s: &Setup, parts: usize) -> Vec<PathBuf> {
    let text = std::fs::read_to_string(&s.telemetry).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap();
    let rows: Vec<&str> = lines.collect();
    rows.chunks(rows.len().div_ceil(parts))
        .enumerate()
        .map(|(i, chunk)| {
            let path = s.root.join(format!("part{i}.csv"));
            std::fs::write(&path, format!("{header}\n{}\n", chunk.join("\n"))).unwrap();
            path
        })
        .collect()
}

fn magcal_files(s: &Setup, files: &[PathBuf], out: &Path) -> Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_calval"));
    cmd.arg("magcal").arg("--spacecraft").arg(&s.spacecraft);
    for f in files {
        cmd.arg("--telemetry").arg(f);
    }
    cmd.arg("--tle")
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/tle/iss-2017.tle"))
        .arg("--out")
        .arg(out);
    cmd.output().unwrap()
}

/// Issue 15: several `--telemetry` pool their samples into one calibration, listed in time order in
/// `pass.pooled`; the same rows split into files give the same calibration; a file given twice is
/// refused.
#[test]
fn several_telemetry_files_pool_into_one_calibration() {
    let s = setup();
    let whole = calibrated(&s, &s.root.join("whole.json"), None);
    let mut parts = split_pass(&s, 3);
    parts.reverse(); // given out of time order
    let out = s.root.join("pooled.json");
    let o = magcal_files(&s, &parts, &out);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("of 3 passes"));
    let pooled: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    let list = pooled["pass"]["pooled"].as_array().unwrap();
    assert_eq!(list.len(), 3);
    assert!(
        list[0]["telemetry"]
            .as_str()
            .unwrap()
            .ends_with("part0.csv")
    );
    assert_eq!(pooled["pass"]["start"], whole["pass"]["start"]);
    assert_eq!(pooled["pass"]["end"], whole["pass"]["end"]);
    let (a, b) = (&whole["magnetometer"], &pooled["magnetometer"]);
    assert_eq!(a["sample_count"], b["sample_count"]);
    for i in 0..3 {
        let d = a["bias_nt"][i].as_f64().unwrap() - b["bias_nt"][i].as_f64().unwrap();
        // the same samples, solved along another path of round-off: the stopping rule (relative
        // cost change 1e-12) leaves about 1e-4 nT, far below the bias sigma of tens of nT
        assert!(d.abs() < 1e-3, "axis {i}: {d}");
    }
    let o = magcal_files(
        &s,
        &[parts[0].clone(), parts[0].clone()],
        &s.root.join("x.json"),
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("given twice"));
}

/// Issue 15: a magnetometer in raw counts of an unknown scale (`mag_unit = "counts"` without
/// `mag_nt_per_count`) is calibrated by `magcal` in counts (matrix in counts per nT); `calibrate`
/// refuses such a file and says what to declare.
#[test]
fn raw_counts_of_an_unknown_scale_are_calibrated_and_other_commands_ask_for_the_scale() {
    const NT_PER_COUNT: f64 = 90.0;
    let s = setup();
    let text = std::fs::read_to_string(&s.spacecraft).unwrap();
    std::fs::write(
        &s.spacecraft,
        format!("{text}\n[telemetry]\nmag_unit = \"counts\"\n"),
    )
    .unwrap();
    let sc = Spacecraft::read_toml(&s.spacecraft).unwrap();
    let mut tm = Telemetry::read(&s.telemetry, &sc.columns).unwrap();
    for m in &mut tm.mag_nt {
        for v in m.iter_mut() {
            *v = v.map(|nt| (nt / NT_PER_COUNT).round());
        }
    }
    tm.write(&s.telemetry, &sc.columns).unwrap();
    let doc = calibrated(&s, &s.root.join("counts.json"), None);
    let m = &doc["magnetometer"];
    assert_eq!(m["status"], "converged", "{}", m["model_order"]["reason"]);
    for (i, truth) in support::PAPER_BIAS_NT.iter().enumerate() {
        let b = m["bias_nt"][i].as_f64().unwrap();
        assert!(
            (b - truth / NT_PER_COUNT).abs() < BIAS_BUDGET_NT / NT_PER_COUNT,
            "axis {i}: {b} counts"
        );
        let s_ii = m["matrix"][i][i].as_f64().unwrap();
        assert!(
            (s_ii * NT_PER_COUNT - 1.0).abs() < 0.02,
            "S[{i}][{i}] {s_ii}"
        );
    }
    let o = Command::new(env!("CARGO_BIN_EXE_calval"))
        .args(["calibrate", "--spacecraft"])
        .arg(&s.spacecraft)
        .arg("--telemetry")
        .arg(&s.telemetry)
        .arg("--tle")
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/tle/iss-2017.tle"))
        .arg("--out")
        .arg(s.root.join("out"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("mag_nt_per_count"), "{err}");
    assert!(!s.root.join("out").exists());
}

/// Issue 15: `calval campaign --pooled` pools the passes of a campaign folder into the calibration
/// that `magcal` gives for the same files, written to `DIR/pooled-calibration.json` and into the
/// campaign's history; a pass it cannot read leaves no folder behind.
#[test]
fn a_pooled_campaign_is_magcal_over_its_passes() {
    let s = setup();
    let parts = split_pass(&s, 3);
    let via_magcal = s.root.join("pooled.json");
    let o = magcal_files(&s, &parts, &via_magcal);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let folder = s.root.join("sparse");
    std::fs::create_dir_all(&folder).unwrap();
    for p in &parts {
        std::fs::copy(p, folder.join(p.file_name().unwrap())).unwrap();
    }
    let out = s.root.join("campaign");
    let o = Command::new(env!("CARGO_BIN_EXE_calval"))
        .arg("campaign")
        .arg("--pooled")
        .arg("--spacecraft")
        .arg(&s.spacecraft)
        .arg("--passes")
        .arg(&folder)
        .arg("--out")
        .arg(&out)
        .arg("--tle")
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/tle/iss-2017.tle"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("of 3 passes"));
    let read =
        |p: &Path| -> Value { serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap() };
    let (a, b) = (
        read(&via_magcal),
        read(&out.join("pooled-calibration.json")),
    );
    assert_eq!(a["magnetometer"]["bias_nt"], b["magnetometer"]["bias_nt"]);
    assert_eq!(a["magnetometer"]["matrix"], b["magnetometer"]["matrix"]);
    assert_eq!(b["pass"]["pooled"].as_array().unwrap().len(), 3);
    let history: Vec<_> = std::fs::read_dir(out.join("history")).unwrap().collect();
    assert_eq!(history.len(), 1);
    assert!(!out.join("campaign.json").exists());
    // A pass that cannot be read: exit 2 naming it, and no campaign folder left behind.
    std::fs::write(folder.join("part9.csv"), "time,mag_x\nbad,1\n").unwrap();
    let refused = s.root.join("refused");
    let o = Command::new(env!("CARGO_BIN_EXE_calval"))
        .arg("campaign")
        .arg("--pooled")
        .arg("--spacecraft")
        .arg(&s.spacecraft)
        .arg("--passes")
        .arg(&folder)
        .arg("--out")
        .arg(&refused)
        .arg("--tle")
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/tle/iss-2017.tle"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("part9.csv"));
    assert!(!refused.exists());
}
