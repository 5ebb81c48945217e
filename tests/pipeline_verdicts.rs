//! `calval calibrate` verdicts that do not come from the estimates: sensors with too little data
//! (issue 11), the bundled demo's inputs and history, and which history documents may become a
//! prior (issue 14).

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use common::pass::{TYPE_NAMES, calibrate, read_result, simulate_into, spacecraft_path};

/// Rewrites the telemetry CSV at `from` into `to`, each data row through `edit` (cells by header).
fn rewrite_csv(
    from: &Path,
    to: &Path,
    keep: impl Fn(&str) -> bool,
    edit: impl Fn(&str, &str) -> String,
) {
    let text = std::fs::read_to_string(from).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let kept: Vec<usize> = (0..header.len()).filter(|&i| keep(header[i])).collect();
    let mut out = kept
        .iter()
        .map(|&i| header[i])
        .collect::<Vec<_>>()
        .join(",")
        + "\n";
    for line in lines {
        let cells: Vec<&str> = line.split(',').collect();
        let row: Vec<String> = kept.iter().map(|&i| edit(header[i], cells[i])).collect();
        out += &(row.join(",") + "\n");
    }
    std::fs::write(to, out).unwrap();
}

fn verdicts(result: &serde_json::Value, sensor: &str) -> Vec<String> {
    result["validation"]["checks"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| c["sensor"] == sensor)
        .map(|c| c["verdict"].as_str().unwrap().to_owned())
        .collect()
}

/// Issue 11: a pass without UV and IR columns keeps the other sensors' results and says
/// `insufficient_data` for those two; a dead magnetometer (all zeros) gets its verdicts written with
/// nothing else judged and nothing in the history. Both exit 1 naming the sensors.
#[test]
fn too_little_data_of_a_sensor_is_insufficient_data_and_exit_1_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    simulate_into("fast-tumble-2017-08-19", dir.path());
    let telemetry = dir.path().join("pass/telemetry.csv");

    let optical_dir = dir.path().join("no-uv-ir");
    std::fs::create_dir_all(&optical_dir).unwrap();
    let no_uv_ir = optical_dir.join("telemetry.csv");
    rewrite_csv(
        &telemetry,
        &no_uv_ir,
        |h| h != "uv" && h != "ir",
        |_, v| v.to_owned(),
    );
    let out = calibrate(&optical_dir, &spacecraft_path(), &no_uv_ir);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("uv") && stderr.contains("ir"), "{stderr}");
    let result = read_result(&optical_dir.join("out"));
    assert_eq!(verdicts(&result, "uv"), ["insufficient_data"]);
    assert!(
        verdicts(&result, "ir")
            .iter()
            .all(|v| v == "insufficient_data")
    );
    // its residual checks and the plausibility of its calibration
    let magnetometer = verdicts(&result, "magnetometer");
    assert!(
        magnetometer.len() >= 4 && magnetometer.iter().all(|v| v == "pass"),
        "{magnetometer:?}"
    );
    assert_eq!(result["attitude"]["status"], "converged");
    let failed: Vec<&str> = result["validation"]["failed"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert_eq!(failed, ["ir", "uv"]);

    let dead_dir = dir.path().join("dead-magnetometer");
    std::fs::create_dir_all(&dead_dir).unwrap();
    let dead = dead_dir.join("telemetry.csv");
    rewrite_csv(
        &telemetry,
        &dead,
        |_| true,
        |h, v| {
            if h.starts_with("mag_") {
                "0".into()
            } else {
                v.to_owned()
            }
        },
    );
    let out = calibrate(&dead_dir, &spacecraft_path(), &dead);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("magnetometer: insufficient data"),
        "{stderr}"
    );
    let result = read_result(&dead_dir.join("out"));
    assert!(result["magnetometer"].is_null() && result["attitude"].is_null());
    assert_eq!(
        verdicts(&result, "magnetometer"),
        ["insufficient_data", "insufficient_data"]
    );
    assert_eq!(verdicts(&result, "pd1"), ["not_available"]);
    assert_eq!(
        result["validation"]["failed"],
        serde_json::json!(["magnetometer"])
    );
    assert!(result["reason"].as_str().unwrap().contains("stuck"));
    assert!(
        stderr.contains(&format!(
            "calval: history folder {}: nothing added",
            dead_dir.join("history").display()
        )),
        "{stderr}"
    );
    assert_eq!(
        result["settings"]["history_dir"],
        dead_dir.join("history").display().to_string()
    );
    let report = std::fs::read_to_string(dead_dir.join("out/report.html")).unwrap();
    assert!(report.contains("insufficient data"));
    assert!(!dead_dir.join("out/attitude.csv").exists());
    let history = dead_dir.join("history");
    assert!(!history.exists() || std::fs::read_dir(&history).unwrap().next().is_none());
}

/// Issue 14: `calval demo` reads only what is compiled into the binary. Run from another folder, it
/// writes the bundled spacecraft file, element sets and scenario under `--out`/bundled (where the
/// spacecraft file's relative `[orbit] tle` finds the element sets) and the history into
/// `--out`/history, and says where on the console.
#[test]
fn demo_writes_its_bundled_inputs_and_history_into_its_output_folder() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("demo");
    let o = Command::new(env!("CARGO_BIN_EXE_calval"))
        .current_dir(dir.path())
        .args(["demo", "--out", "demo"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{stderr}");
    let spacecraft = out.join("bundled/calib/tns0-2/spacecraft.toml");
    assert!(spacecraft.is_file() && out.join("bundled/fixtures/tle/iss-2017.tle").is_file());
    let result = read_result(&out);
    assert_eq!(
        result["inputs"][0]["path"],
        Path::new("demo/bundled/calib/tns0-2/spacecraft.toml")
            .display()
            .to_string()
    );
    assert_eq!(
        result["inputs"][2]["path"],
        Path::new("demo/bundled/fixtures/tle/iss-2017.tle")
            .display()
            .to_string()
    );
    assert_eq!(result["settings"]["history_dir"], "demo/history");
    assert_eq!(std::fs::read_dir(out.join("history")).unwrap().count(), 1);
    assert!(
        stderr.contains("calval: history folder demo/history: this pass added as demo/history/"),
        "{stderr}"
    );
    assert!(stderr.contains("calval: prior: none"), "{stderr}");
    for bad in TYPE_NAMES.iter().chain(&["NaN"]) {
        assert!(!stderr.contains(bad), "`{bad}` in: {stderr}");
    }
}

/// Issue 14: a history document of a pass whose magnetometer checks failed is kept, marked, and
/// never used as a prior; a validated one is; one the pass contradicts is not used, with a warning.
#[test]
fn a_pass_whose_magnetometer_checks_failed_never_becomes_a_prior() {
    let dir = tempfile::tempdir().unwrap();
    simulate_into("fast-tumble-2017-08-19", dir.path());
    let telemetry = dir.path().join("pass/telemetry.csv");
    let first = dir.path().join("first");
    let out = calibrate(&first, &spacecraft_path(), &telemetry);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let written: Vec<PathBuf> = std::fs::read_dir(first.join("history"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert_eq!(written.len(), 1);
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&written[0]).unwrap()).unwrap();
    assert_eq!(doc["magnetometer_validated"], true);
    // Two earlier passes in a history of their own: a validated one two days before, and one a day
    // before whose magnetometer checks failed.
    let second = dir.path().join("second");
    std::fs::create_dir_all(second.join("history")).unwrap();
    let earlier = |days: i64, validated: bool| {
        let mut d = doc.clone();
        let start = d["pass"]["start"].as_str().unwrap().to_owned();
        let day: i64 = start[8..10].parse().unwrap();
        d["pass"]["start"] = format!("{}{:02}{}", &start[..8], day - days, &start[10..]).into();
        d["magnetometer_validated"] = validated.into();
        let path = second.join(format!("history/earlier_{days}.json"));
        std::fs::write(&path, serde_json::to_string_pretty(&d).unwrap()).unwrap();
        path
    };
    let good = earlier(2, true);
    let _failed = earlier(1, false);
    let out = calibrate(&second, &spacecraft_path(), &telemetry);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let result = read_result(&second.join("out"));
    assert_eq!(
        result["settings"]["prior"].as_str().map(PathBuf::from),
        Some(good),
        "{}",
        result["settings"]
    );
    assert!(result["settings"]["prior_rejected"].is_null());

    // A poisoned document marked validated (a microtesla pass of an older version: bias and matrix
    // 1000 times too small): the pass contradicts it, so it is not used, with a warning.
    let third = dir.path().join("third");
    std::fs::create_dir_all(third.join("history")).unwrap();
    let mut poisoned = doc.clone();
    let start = poisoned["pass"]["start"].as_str().unwrap().to_owned();
    let day: i64 = start[8..10].parse().unwrap();
    poisoned["pass"]["start"] = format!("{}{:02}{}", &start[..8], day - 1, &start[10..]).into();
    let m = &mut poisoned["magnetometer"];
    for key in ["bias_nt", "bias_sigma_nt"] {
        for v in m[key].as_array_mut().unwrap() {
            *v = (v.as_f64().unwrap() * 1e-3).into();
        }
    }
    for row in m["matrix"].as_array_mut().unwrap() {
        for v in row.as_array_mut().unwrap() {
            *v = (v.as_f64().unwrap() * 1e-3).into();
        }
    }
    let poisoned_path = third.join("history/poisoned.json");
    std::fs::write(
        &poisoned_path,
        serde_json::to_string_pretty(&poisoned).unwrap(),
    )
    .unwrap();
    let out = calibrate(&third, &spacecraft_path(), &telemetry);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    assert!(
        stderr.contains(&format!(
            "prior {} not used: the pass contradicts it",
            poisoned_path.display()
        )),
        "{stderr}"
    );
    let result = read_result(&third.join("out"));
    assert!(
        result["settings"]["prior"].is_null(),
        "{}",
        result["settings"]
    );
    assert_eq!(result["settings"]["prior_source"], "none");
    assert_eq!(
        result["settings"]["prior_rejected"]["file"],
        poisoned_path.display().to_string()
    );
}
