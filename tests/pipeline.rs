//! `calval calibrate` end to end on simulated passes of known truth: the real binary in a temporary
//! folder, its exit codes, its outputs and their agreement with the truth.

mod common;

use std::path::{Path, PathBuf};

use common::pass::{
    TYPE_NAMES, calibrate, calibrate_with, read_result, root, simulate_into, spacecraft_path,
};

use calval::frames::from_paper_components;

const STEADY_ATTITUDE_RMS_DEG: f64 = 1.0; // issue 5 budget, steady two-orbit pass
const BIAS_TOL_NT: f64 = 300.0; // joint bias against the truth (the magnitude-only one is weak here)
const REPORT_MAX_BYTES: u64 = 5_000_000; // issue 7: the steady report stays under 5 MB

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
    // The photodiodes' Sun term refines the steady pass, and says so in the enum and in words.
    let sun = &result["attitude_sun_term"];
    assert_eq!(sun["outcome"], "used", "{sun}");
    assert_eq!(sun["used"], true);
    assert!(
        sun["reason"]
            .as_str()
            .unwrap()
            .contains("photodiode Sun equations added")
    );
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
    common::browser::check_pass_report_in_browser(&report, &common::browser::PASS_FIGURES);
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
    let mut cells: Vec<String> = lines.iter().map(std::string::ToString::to_string).collect();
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
    // How each window started, in the enum and in the words: window 1 by the global search, each
    // after it from the motion of the one before; after the Sun term's refinement every window
    // from its own minimum before (or, when that does not converge, window 1 from the known state
    // and the others from the motion before them).
    let words =
        |w: &serde_json::Value, needle: &str| w["reason"].as_str().unwrap().contains(needle);
    let own_minimum = |w: &serde_json::Value| {
        w["started_by"] == "previous_minimum" && words(w, "from its own minimum before")
    };
    match windows[0]["started_by"].as_str().unwrap() {
        "global_search" => assert!(words(&windows[0], "by the global search")),
        "known_state" => assert!(words(&windows[0], "from the known initial state")),
        "previous_minimum" => assert!(own_minimum(&windows[0])),
        other => panic!("window 1 started by {other}"),
    }
    for w in &windows[1..] {
        assert!(
            own_minimum(w)
                || (w["started_by"] == "previous_window" && words(w, "from the motion of window")),
            "{w}"
        );
    }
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
    assert_eq!(magnitude["threshold_source"], "error model");
    assert_eq!(magnitude["threshold_unit"], "sigma");
    assert_eq!(magnitude["false_alarm_probability"], 0.001);
    assert_eq!(magnitude["verdict"], "pass");
    // Issue 12: one final calibration, the joint one of a converged fit, in the result and in the
    // history document.
    assert_eq!(result["calibration"]["magnetometer"]["source"], "joint");
    assert_eq!(
        result["calibration"]["magnetometer"]["bias_nt"],
        result["attitude"]["calibration"]["bias_nt"]
    );
    let history_file = result["history_file"].as_str().unwrap();
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(history_file).unwrap()).unwrap();
    assert_eq!(doc["calibration"], result["calibration"]);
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
