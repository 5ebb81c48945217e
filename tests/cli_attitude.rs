//! End-to-end tests of `calval attitude`: the real binary in a temporary folder, on the simulated
//! one-minute fast tumble (fixtures/scenarios/fast-tumble-2017-08-19.toml) written as telemetry CSV.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use calval::simulate::{Scenario, simulate};
use calval::spacecraft::Spacecraft;
use serde_json::Value;

/// The contract of attitude.csv: these columns first (issue 5).
const CSV_COLUMNS: &str = "time,q1,q2,q3,q0,w_x_deg_s,w_y_deg_s,w_z_deg_s";

struct Setup {
    _dir: tempfile::TempDir,
    root: PathBuf,
    spacecraft: PathBuf,
    telemetry: PathBuf,
    rows: usize,
}

fn manifest() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn setup() -> Setup {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().to_owned();
    let spacecraft = manifest().join("calib/tns0-2/spacecraft.toml");
    let sc = Spacecraft::read_toml(&spacecraft).unwrap();
    let scenario =
        Scenario::read(&manifest().join("fixtures/scenarios/fast-tumble-2017-08-19.toml")).unwrap();
    let pass = simulate(&sc, &scenario).unwrap();
    let telemetry = root.join("pass.csv");
    pass.telemetry.write(&telemetry, &sc.columns).unwrap();
    Setup {
        _dir: dir,
        root,
        spacecraft,
        telemetry,
        rows: pass.telemetry.times.len(),
    }
}

fn attitude(s: &Setup, out: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_calval"))
        .arg("attitude")
        .arg("--spacecraft")
        .arg(&s.spacecraft)
        .arg("--telemetry")
        .arg(&s.telemetry)
        .arg("--tle")
        .arg(manifest().join("fixtures/tle/iss-2017.tle"))
        .arg("--out")
        .arg(out)
        .output()
        .unwrap()
}

#[test]
fn writes_the_csv_the_aem_and_the_json() {
    let s = setup();
    let out = s.root.join("out");
    let o = attitude(&s, &out);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{err}");
    let csv = std::fs::read_to_string(out.join("attitude.csv")).unwrap();
    let mut lines = csv.lines();
    assert!(lines.next().unwrap().starts_with(CSV_COLUMNS));
    assert_eq!(lines.count(), s.rows);
    let aem = std::fs::read_to_string(out.join("attitude.aem")).unwrap();
    for key in [
        "CCSDS_AEM_VERS",
        "META_START",
        "REF_FRAME_A",
        "REF_FRAME_B",
        "ATTITUDE_DIR",
        "TIME_SYSTEM = UTC",
        "START_TIME",
        "STOP_TIME",
        "ATTITUDE_TYPE = QUATERNION",
        "QUATERNION_TYPE = LAST",
        "META_STOP",
        "DATA_START",
        "DATA_STOP",
    ] {
        assert!(aem.contains(key), "AEM without {key}");
    }
    let data = aem
        .lines()
        .skip_while(|l| *l != "DATA_START")
        .skip(1)
        .take_while(|l| *l != "DATA_STOP")
        .count();
    assert_eq!(data, s.rows);
    let doc: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("attitude.json")).unwrap()).unwrap();
    let a = &doc["attitude"];
    assert_eq!(a["status"], "converged");
    assert_eq!(a["xi"]["q_vec"].as_array().map(Vec::len), Some(3));
    for key in [
        "rate_norm_mean_deg_s",
        "rate_norm_sigma_deg_s",
        "z_field_angle_max_deg",
    ] {
        assert!(a["motion"][key].is_number(), "attitude.motion.{key}");
    }
    assert!(a["statistics"]["chi2_reduced"].is_number());
}

#[test]
fn bad_input_exits_2_naming_file_and_line() {
    let s = setup();
    let mut text = std::fs::read_to_string(&s.telemetry).unwrap();
    let fields = text.lines().next().unwrap().split(',').count();
    let mut row = vec![String::new(); fields];
    row[0] = "2017-08-19T17:12:00.500Z".into();
    row[1] = "abc".into();
    text.push_str(&row.join(","));
    text.push('\n');
    std::fs::write(&s.telemetry, text).unwrap();
    let out = s.root.join("out");
    let o = attitude(&s, &out);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    let line = s.rows + 2; // header, the rows, then the bad one
    assert!(err.contains(&format!("pass.csv:{line}:")), "{err}");
    assert!(!out.join("attitude.csv").exists());
}
