//! End-to-end tests of `calval optical`: the real binary in a temporary folder, on a simulated pass
//! with its true attitude written as the attitude engineer's CSV.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use calval::simulate::{Scenario, simulate};
use calval::spacecraft::Spacecraft;

const I0_TOL_REL: f64 = 0.01; // issue 6 budget; the true attitude is used here

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Writes telemetry.csv and attitude.csv of a 25-minute stretch of the tumbling pass into `dir`.
fn write_pass(dir: &Path) {
    let spacecraft = root().join("calib/tns0-2/spacecraft.toml");
    let sc = Spacecraft::read_toml(&spacecraft).unwrap();
    let mut scenario =
        Scenario::read(&root().join("fixtures/scenarios/tumble-orbit-2017-08-23.toml")).unwrap();
    scenario.duration_s = 1500.0;
    let pass = simulate(&sc, &scenario).unwrap();
    pass.telemetry
        .write(&dir.join("telemetry.csv"), &sc.columns)
        .unwrap();
    let mut csv = String::from("time,q1,q2,q3,q0,w_x_deg_s,w_y_deg_s,w_z_deg_s\n");
    let s = &pass.truth.samples;
    for ((t, q), w) in s.time.iter().zip(&s.q_orb_to_body).zip(&s.w_rel_body_deg_s) {
        writeln!(
            csv,
            "{t},{},{},{},{},{},{},{}",
            q[0], q[1], q[2], q[3], w[0], w[1], w[2]
        )
        .unwrap();
    }
    std::fs::write(dir.join("attitude.csv"), csv).unwrap();
}

fn optical(dir: &Path, attitude: &str) -> Output {
    optical_with(dir, attitude, &[])
}

fn optical_with(dir: &Path, attitude: &str, extra: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_calval"))
        .arg("optical")
        .arg("--spacecraft")
        .arg(root().join("calib/tns0-2/spacecraft.toml"))
        .arg("--telemetry")
        .arg(dir.join("telemetry.csv"))
        .arg("--tle")
        .arg(root().join("fixtures/tle/iss-2017.tle"))
        .arg("--attitude")
        .arg(dir.join(attitude))
        .arg("--out")
        .arg(dir.join("optical.json"))
        .args(extra)
        .output()
        .unwrap()
}

#[test]
fn writes_the_contract_keys_and_rejects_bad_attitude() {
    let dir = tempfile::tempdir().unwrap();
    write_pass(dir.path());
    let o = optical(dir.path(), "attitude.csv");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("optical.json")).unwrap())
            .unwrap();
    let pds = json["photodiodes"].as_array().unwrap();
    assert_eq!(pds.len(), 6);
    for pd in pds {
        for key in [
            "i0",
            "i0_sigma",
            "dark",
            "dark_sigma",
            "albedo_gain",
            "albedo_gain_sigma",
            "residual_rms_counts",
            "residual_rms_no_albedo_counts",
            "paper_i0",
            "paper_dark",
        ] {
            assert!(pd.get(key).is_some(), "photodiodes[k].{key} missing");
        }
        assert!((pd["i0"].as_f64().unwrap() / 1000.0 - 1.0).abs() < I0_TOL_REL);
    }
    for key in ["i0", "dark", "angle_residual_rms_deg"] {
        assert!(json["uv"][key].is_number(), "uv.{key}");
    }
    let ir = &json["ir"];
    for key in ["detected", "predicted", "matched", "missed", "false"] {
        assert!(ir[key].is_u64(), "ir.{key}");
    }
    let crossing = &ir["crossings"][0];
    for key in ["time", "kind", "predicted_time", "residual_s"] {
        assert!(crossing.get(key).is_some(), "ir.crossings[k].{key}");
    }

    // A bad cell: exit 2, the file and line named, no output written.
    let text = std::fs::read_to_string(dir.path().join("attitude.csv")).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_owned).collect();
    lines[3] = lines[3]
        .replacen(",", ",abc,", 1)
        .replacen(",abc,", ",abc", 1);
    std::fs::write(dir.path().join("bad.csv"), lines.join("\n")).unwrap();
    std::fs::remove_file(dir.path().join("optical.json")).unwrap();
    let o = optical(dir.path(), "bad.csv");
    assert_eq!(o.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(stderr.contains("bad.csv:4:"), "{stderr}");
    assert!(!dir.path().join("optical.json").exists());

    // A reflectivity map with a bad value: exit 2 naming its line and column.
    let map = dir.path().join("map.csv");
    std::fs::write(
        &map,
        "# test\nlat_step_deg=90,lon_step_deg=180\n0.3,0.3\n0.3,nan\n",
    )
    .unwrap();
    let map_arg = map.to_string_lossy().into_owned();
    let o = optical_with(dir.path(), "attitude.csv", &["--albedo-map", &map_arg]);
    assert_eq!(o.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(stderr.contains("map.csv:4:2:"), "{stderr}");
    assert!(!dir.path().join("optical.json").exists());
}
