//! `calval calibrate` end to end on simulated passes of known truth: the real binary in a temporary
//! folder, its exit codes, its outputs and their agreement with the truth.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use calval::frames::from_paper_components;
use calval::simulate::{Scenario, simulate};
use calval::spacecraft::Spacecraft;

const STEADY_ATTITUDE_RMS_DEG: f64 = 1.0; // issue 5 budget, steady two-orbit pass
const BIAS_TOL_NT: f64 = 300.0; // joint bias against the truth (the magnitude-only one is weak here)
const REPORT_MAX_BYTES: u64 = 5_000_000; // issue 7: the steady report stays under 5 MB

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn spacecraft_path() -> PathBuf {
    root().join("calib/tns0-2/spacecraft.toml")
}

/// Simulates `name` into `dir/pass` and returns the truth.
fn simulate_into(name: &str, dir: &Path) -> serde_json::Value {
    let sc = Spacecraft::read_toml(&spacecraft_path()).unwrap();
    let scenario = Scenario::read(&root().join(format!("fixtures/scenarios/{name}.toml"))).unwrap();
    let pass = simulate(&sc, &scenario).unwrap();
    pass.write(&dir.join("pass"), &sc).unwrap();
    serde_json::from_str(&pass.truth.to_json()).unwrap()
}

fn calibrate(dir: &Path, spacecraft: &Path, telemetry: &Path) -> Output {
    calibrate_with(
        dir,
        spacecraft,
        telemetry,
        Some(&root().join("fixtures/tle/iss-2017.tle")),
    )
}

/// `calval calibrate` into `dir/out` with the history in `dir/history`; without `tle`, no `--tle`.
fn calibrate_with(dir: &Path, spacecraft: &Path, telemetry: &Path, tle: Option<&Path>) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_calval"));
    c.args(["calibrate", "--spacecraft"])
        .arg(spacecraft)
        .arg("--telemetry")
        .arg(telemetry);
    if let Some(tle) = tle {
        c.arg("--tle").arg(tle);
    }
    c.arg("--out")
        .arg(dir.join("out"))
        .arg("--history-dir")
        .arg(dir.join("history"))
        .output()
        .unwrap()
}

/// The bundled spacecraft file with its `[orbit] tle` made absolute (so that a copy in a temporary
/// folder still finds it) and `extra` appended.
fn spacecraft_copy(dir: &Path, extra: &str) -> PathBuf {
    let text = std::fs::read_to_string(spacecraft_path()).unwrap();
    let tle = root().join("fixtures/tle/iss-2017.tle");
    let text = text.replacen(
        "tle = \"../../fixtures/tle/iss-2017.tle\"",
        &format!("tle = {:?}", tle.display().to_string()),
        1,
    );
    let path = dir.join("spacecraft.toml");
    std::fs::write(&path, format!("{text}{extra}")).unwrap();
    path
}

fn attitude_rms_error_deg(out: &Path, truth: &serde_json::Value) -> f64 {
    let text = std::fs::read_to_string(out.join("attitude.csv")).unwrap();
    let mut lines = text.lines();
    assert!(
        lines
            .next()
            .unwrap()
            .starts_with("time,q1,q2,q3,q0,w_x_deg_s,w_y_deg_s,w_z_deg_s")
    );
    let q_true = truth["samples"]["q_orb_to_body"].as_array().unwrap();
    let mut sum_sq = 0.0;
    let mut n = 0;
    for (line, qt) in lines.zip(q_true) {
        let c: Vec<f64> = line
            .split(',')
            .skip(1)
            .take(4)
            .map(|v| v.parse().unwrap())
            .collect();
        let qt: Vec<f64> = qt
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        let err = from_paper_components([c[0], c[1], c[2], c[3]])
            .angle_to(&from_paper_components([qt[0], qt[1], qt[2], qt[3]]));
        sum_sq += err.to_degrees().powi(2);
        n += 1;
    }
    assert_eq!(n, q_true.len());
    (sum_sq / n as f64).sqrt()
}

/// Simulates `name`, calibrates it with the bundled spacecraft file and checks it exits 0: the
/// folder, the truth and `result.json`.
fn calibrated(name: &str) -> (tempfile::TempDir, serde_json::Value, serde_json::Value) {
    let (dir, truth, result, _) = calibrated_with_stderr(name);
    (dir, truth, result)
}

/// As [`calibrated`], with the command's standard error.
fn calibrated_with_stderr(
    name: &str,
) -> (
    tempfile::TempDir,
    serde_json::Value,
    serde_json::Value,
    String,
) {
    let dir = tempfile::tempdir().unwrap();
    let truth = simulate_into(name, dir.path());
    let o = calibrate(
        dir.path(),
        &spacecraft_path(),
        &dir.path().join("pass/telemetry.csv"),
    );
    let stderr = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(0), "{name}: {stderr}");
    let result = read_result(&dir.path().join("out"));
    (dir, truth, result, stderr)
}

/// Rust type names of the verdicts and statuses, which the console and the report never show.
const TYPE_NAMES: [&str; 7] = [
    "NotAvailable",
    "InsufficientData",
    "WeaklyObservable",
    "NotConverged",
    "Converged",
    "Ambiguous",
    "Unobservable",
];

/// Issue 14: one verdict in words on the console and in the report, no `NaN`, no unit `1`, no type
/// names; the history folder and the prior on the console and in `result.json`.
fn assert_readable_verdicts(dir: &Path, result: &serde_json::Value, stderr: &str) {
    for bad in TYPE_NAMES.iter().chain(&["NaN", " 1 (", "threshold NaN"]) {
        assert!(!stderr.contains(bad), "`{bad}` in: {stderr}");
    }
    assert!(stderr.contains("calval: pass: magnetometer direction residual: q95 "));
    assert!(
        stderr.contains("calval: attitude converged, outputs in "),
        "{stderr}"
    );
    let history = dir.join("history");
    assert!(
        stderr.contains(&format!(
            "calval: history folder {}: this pass added as ",
            history.display()
        )),
        "{stderr}"
    );
    assert!(stderr.contains("calval: prior: none"), "{stderr}");
    assert_eq!(
        result["settings"]["history_dir"],
        history.display().to_string()
    );
    assert_eq!(result["settings"]["prior_source"], "none");
    assert!(result["settings"]["prior"].is_null());
    // Photodiode checks without the albedo model are reported, not judged: never PASS in the report.
    let not_judged: Vec<&serde_json::Value> = result["validation"]["checks"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| c["verdict"] == "not_available")
        .collect();
    assert!(!not_judged.is_empty());
    let html = std::fs::read_to_string(dir.join("out/report.html")).unwrap();
    for c in not_judged {
        let label = format!(
            "{} {}:",
            c["sensor"].as_str().unwrap(),
            c["metric"].as_str().unwrap()
        );
        let line = html
            .lines()
            .find(|l| l.contains(&label))
            .unwrap_or_else(|| panic!("no verdict line for {label}"));
        assert!(
            line.contains("class=\"verdict not-judged\">NOT JUDGED<") && !line.contains("PASS"),
            "{line}"
        );
        assert!(
            stderr.contains(&format!("calval: not judged: {label}")),
            "{stderr}"
        );
    }
    for bad in TYPE_NAMES.iter().chain(&["NaN", "q95 &lt;= -"]) {
        assert!(
            !html.contains(&format!(">{bad}")) && !html.contains(&format!(" {bad} ")),
            "`{bad}` in the report"
        );
    }
}

/// The joint bias of the fit against the truth's, per axis.
fn assert_bias_agrees(result: &serde_json::Value, truth: &serde_json::Value) {
    let bias_true = &truth["magnetometer"]["bias_nt"];
    for a in 0..3 {
        let est = result["attitude"]["calibration"]["bias_nt"][a]
            .as_f64()
            .unwrap();
        assert!(
            (est - bias_true[a].as_f64().unwrap()).abs() < BIAS_TOL_NT,
            "bias {a}: {est}"
        );
    }
}

#[test]
fn steady_pass_end_to_end_agrees_with_the_truth() {
    let (dir, truth, result, stderr) = calibrated_with_stderr("steady-2017-10-02");
    assert_readable_verdicts(dir.path(), &result, &stderr);
    let out = dir.path().join("out");
    assert_eq!(result["validation"]["overall"], "pass");
    assert_eq!(result["attitude"]["status"], "converged");
    let rms = attitude_rms_error_deg(&out, &truth);
    assert!(
        rms < STEADY_ATTITUDE_RMS_DEG,
        "attitude error rms {rms:.3} deg"
    );
    assert_bias_agrees(&result, &truth);
    assert!(
        result["pass"]["start"]
            .as_str()
            .unwrap()
            .starts_with("2017-10-02T12:02:27")
    );
    assert!(
        result["attitude"]["motion"]["rate_mean_deg_s"]
            .as_f64()
            .is_some()
    );
    let aem = std::fs::read_to_string(out.join("attitude.aem")).unwrap();
    assert!(aem.contains("CCSDS_AEM_VERS") && aem.contains("QUATERNION_TYPE = LAST"));
    assert!(std::fs::metadata(out.join("report.html")).unwrap().len() < REPORT_MAX_BYTES);
    assert_eq!(
        std::fs::read_dir(dir.path().join("history"))
            .unwrap()
            .count(),
        1
    );
}

#[test]
#[ignore = "needs chromium and tidy; .ci/run installs them and runs this"]
fn steady_report_renders_in_a_browser() {
    let dir = tempfile::tempdir().unwrap();
    simulate_into("steady-2017-10-02", dir.path());
    let o = calibrate(
        dir.path(),
        &spacecraft_path(),
        &dir.path().join("pass/telemetry.csv"),
    );
    assert!(
        o.status.code().is_some_and(|c| c <= 1),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let report = dir.path().join("out/report.html");
    common::browser::check_html_valid(&report);
    common::browser::check_in_browser(&report, &common::browser::PASS_FIGURES);
}

/// Runs `calibrate` on a broken input and expects exit code 2, `needle` in the message, and nothing in
/// the output folder.
fn fails(dir: &Path, spacecraft: &Path, telemetry: &Path, needle: &str) {
    let o = calibrate(dir, spacecraft, telemetry);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains(needle), "expected `{needle}` in: {stderr}");
    let out = dir.join("out");
    assert!(
        !out.exists() || std::fs::read_dir(&out).unwrap().count() == 0,
        "outputs were written"
    );
}

#[test]
fn bad_inputs_exit_2_naming_file_and_line_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let good = std::fs::read_to_string(
        root().join("fixtures/passes/fast-tumble-2017-08-19/telemetry.csv"),
    )
    .unwrap();
    let lines: Vec<&str> = good.lines().collect();
    let write = |name: &str, text: String| {
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let missing_column = write("missing.csv", good.replacen("mag_z,", "", 1));
    fails(
        dir.path(),
        &spacecraft_path(),
        &missing_column,
        "missing.csv:1",
    );
    let mut cells: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
    cells[5] = cells[5].replacen(',', ",abc", 1);
    let non_numeric = write("cell.csv", cells.join("\n"));
    fails(dir.path(), &spacecraft_path(), &non_numeric, "cell.csv:6");
    let mut swapped: Vec<&str> = lines.clone();
    swapped.swap(10, 11);
    let order = write("order.csv", swapped.join("\n"));
    fails(dir.path(), &spacecraft_path(), &order, "order.csv:12");
    let sc_text = std::fs::read_to_string(spacecraft_path())
        .unwrap()
        .replacen("[magnet]\n", "[magnet]\ncolour = \"red\"\n", 1);
    let sc_line = sc_text
        .lines()
        .position(|l| l.starts_with("colour"))
        .unwrap()
        + 1;
    let bad_sc = write("spacecraft.toml", sc_text);
    fails(
        dir.path(),
        &bad_sc,
        &root().join("fixtures/passes/fast-tumble-2017-08-19/telemetry.csv"),
        &format!("spacecraft.toml:{sc_line}"),
    );
}

#[test]
fn settling_pass_passes_and_a_wrong_photodiode_normal_fails_that_sensor() {
    let dir = tempfile::tempdir().unwrap();
    let telemetry = root().join("fixtures/passes/settling-2017-09-24/telemetry.csv");
    let o = calibrate(dir.path(), &spacecraft_path(), &telemetry);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let result: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("out/result.json")).unwrap())
            .unwrap();
    assert_eq!(result["validation"]["overall"], "pass");
    assert!(result["photodiodes"][0]["i0"].as_f64().is_some());

    // pd1 looks along +X; the corrupted file says +Y.
    let text = std::fs::read_to_string(spacecraft_path()).unwrap();
    let at = text.find("name = \"pd1\"").unwrap();
    let normal = at + text[at..].find("normal_body = [1.0, 0.0, 0.0]").unwrap();
    let corrupted = format!(
        "{}normal_body = [0.0, 1.0, 0.0]{}",
        &text[..normal],
        &text[normal + 29..]
    );
    let bad = dir.path().join("spacecraft.toml");
    std::fs::write(&bad, corrupted).unwrap();
    let dir2 = tempfile::tempdir().unwrap();
    let o = calibrate(dir2.path(), &bad, &telemetry);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("validation failed for: pd1"), "{stderr}");
}

#[test]
fn small_passes_end_to_end_agree_with_the_truth() {
    const SMALL_PASS_ATTITUDE_RMS_DEG: f64 = 2.0; // issue 5 budget of the fast tumble, the hardest
    for name in [
        "fast-tumble-2017-08-19",
        "rotation-y-2017-08-28",
        "settling-2017-09-24",
    ] {
        let (dir, truth, result) = calibrated(name);
        assert_eq!(result["attitude"]["status"], "converged", "{name}");
        let rms = attitude_rms_error_deg(&dir.path().join("out"), &truth);
        assert!(
            rms < SMALL_PASS_ATTITUDE_RMS_DEG,
            "{name}: attitude error rms {rms:.3} deg"
        );
    }
}

/// The one-orbit tumble does not fit in one arc (the motion is chaotic over 5600 s): the fit goes
/// to overlapping windows, says so, and the stitched attitude agrees with the truth.
#[test]
fn tumbling_orbit_is_fitted_in_windows_and_agrees_with_the_truth() {
    const TUMBLE_ORBIT_ATTITUDE_RMS_DEG: f64 = 1.0; // the steady pass's budget of issue 5
    let (dir, truth, result) = calibrated("tumble-orbit-2017-08-23");
    let out = dir.path().join("out");
    assert_eq!(result["attitude"]["status"], "converged");
    let windows = result["attitude"]["windows"].as_array().unwrap();
    assert!(windows.len() >= 2, "{windows:?}");
    assert!(
        windows[0]["reason"]
            .as_str()
            .unwrap()
            .contains("does not fit within the noise")
    );
    for w in windows {
        assert_eq!(w["status"], "converged", "{w}");
    }
    let rms = attitude_rms_error_deg(&out, &truth);
    assert!(
        rms < TUMBLE_ORBIT_ATTITUDE_RMS_DEG,
        "attitude error rms {rms:.3} deg"
    );
    assert_bias_agrees(&result, &truth);
}

fn read_result(out: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("result.json")).unwrap()).unwrap()
}

#[test]
fn spacecraft_file_thresholds_tle_and_object_name_are_used_and_the_damping_trend_grows() {
    let dir = tempfile::tempdir().unwrap();
    let sc = spacecraft_copy(
        dir.path(),
        "\n[validation]\nmagnetometer_direction_deg = 0.001\n",
    );
    let settling = root().join("fixtures/passes/settling-2017-09-24/telemetry.csv");
    // No --tle: the spacecraft file's [orbit] tle.
    let o = calibrate_with(dir.path(), &sc, &settling, None);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("validation failed for: magnetometer"),
        "{stderr}"
    );
    let out = dir.path().join("out");
    let result = read_result(&out);
    let checks = result["validation"]["checks"].as_array().unwrap();
    let direction = checks
        .iter()
        .find(|c| c["metric"] == "direction residual")
        .unwrap();
    assert_eq!(direction["threshold"], 0.001);
    assert_eq!(direction["threshold_source"], "spacecraft file");
    assert_eq!(direction["verdict"], "fail");
    let magnitude = checks
        .iter()
        .find(|c| c["metric"] == "magnitude residual")
        .unwrap();
    assert_eq!(magnitude["threshold_source"], "default from sensor noise");
    assert_eq!(magnitude["verdict"], "pass");
    assert_eq!(result["attitude"]["status"], "converged");
    assert!(
        result["inputs"][2]["path"]
            .as_str()
            .unwrap()
            .ends_with("iss-2017.tle")
    );
    let aem = std::fs::read_to_string(out.join("attitude.aem")).unwrap();
    assert!(aem.contains("OBJECT_NAME = TNS-0 No. 2"), "{aem}");
    let report = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(report.contains("needs at least two passes"));
    assert!(!report.contains("fig-damping"));

    // A second pass into the same history: the report fits the trend over both.
    let o = calibrate_with(
        dir.path(),
        &sc,
        &root().join("fixtures/passes/fast-tumble-2017-08-19/telemetry.csv"),
        None,
    );
    assert_eq!(
        o.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let report = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(report.contains("<figure id=\"fig-damping\">"));
    assert!(report.contains("Mean |w| of 2 passes"), "damping text");
    assert!(report.contains("magnetic orientation"), "orientation date");
    let history: Vec<serde_json::Value> = std::fs::read_dir(dir.path().join("history"))
        .unwrap()
        .map(|e| {
            serde_json::from_str(&std::fs::read_to_string(e.unwrap().path()).unwrap()).unwrap()
        })
        .collect();
    assert_eq!(history.len(), 2);
    for h in &history {
        assert!(h["attitude"]["rate_norm_mean_deg_s"].as_f64().is_some());
        assert_eq!(h["attitude"]["status"], "converged");
    }
}

#[test]
fn without_a_tle_anywhere_calibrate_exits_2_naming_the_spacecraft_file() {
    let dir = tempfile::tempdir().unwrap();
    let telemetry = root().join("fixtures/passes/fast-tumble-2017-08-19/telemetry.csv");
    let text = std::fs::read_to_string(spacecraft_path()).unwrap();
    let no_tle: String = text
        .lines()
        .filter(|l| !l.starts_with("tle = "))
        .map(|l| format!("{l}\n"))
        .collect();
    let sc = dir.path().join("spacecraft.toml");
    std::fs::write(&sc, no_tle).unwrap();
    let o = calibrate_with(dir.path(), &sc, &telemetry, None);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("spacecraft.toml: no TLE file") && stderr.contains("--tle"),
        "{stderr}"
    );

    // A copy of the bundled file elsewhere: its relative [orbit] tle points nowhere.
    std::fs::write(&sc, &text).unwrap();
    let line = text.lines().position(|l| l.starts_with("tle = ")).unwrap() + 1;
    let o = calibrate_with(dir.path(), &sc, &telemetry, None);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains(&format!("spacecraft.toml:{line}: key `orbit.tle`")),
        "{stderr}"
    );
    assert!(!dir.path().join("out").exists(), "no outputs");
}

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
    assert_eq!(verdicts(&result, "magnetometer"), ["pass", "pass"]);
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
/// never used as a prior; a validated one is.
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
}
