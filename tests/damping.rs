//! `calval damping` over pass result folders: the linear damping fit and the orientation date.

use std::path::Path;
use std::process::Command;

/// Writes `dir/result.json` with the two keys `calval damping` reads.
fn pass(dir: &Path, start: &str, rate_deg_s: f64) {
    std::fs::create_dir_all(dir).unwrap();
    let json = serde_json::json!({ "pass": { "start": start }, "attitude": { "motion": { "rate_norm_mean_deg_s": rate_deg_s } } });
    std::fs::write(dir.join("result.json"), json.to_string()).unwrap();
}

#[test]
fn fits_passes_and_predicts_the_orientation_date() {
    let dir = tempfile::tempdir().unwrap();
    // 79 deg/s at launch falling by 2 deg/s per day: 1 deg/s at day 39.
    let passes = [
        ("a", "2017-08-19T15:21:00Z", 75.0),
        ("b", "2017-08-28T15:21:00Z", 57.0),
        ("c", "2017-09-07T15:21:00Z", 37.0),
    ];
    for (name, start, rate) in passes {
        pass(&dir.path().join(name), start, rate);
    }
    let out = dir.path().join("damping.json");
    let plot = dir.path().join("damping.svg");
    let o = Command::new(env!("CARGO_BIN_EXE_calval"))
        .arg("damping")
        .args(passes.map(|p| dir.path().join(p.0)))
        .args(["--launch", "2017-08-17T15:21:00Z", "--out"])
        .arg(&out)
        .arg("--plot")
        .arg(&plot)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    let d = &v["damping"];
    assert!((d["slope_deg_s_per_day"].as_f64().unwrap() + 2.0).abs() < 1e-9);
    assert!((d["orientation_day"].as_f64().unwrap() - 39.0).abs() < 1e-6);
    assert_eq!(d["orientation_date"], "2017-09-25T15:21:00.000Z");
    assert!(std::fs::read_to_string(&plot).unwrap().contains("<svg"));

    // A folder without result.json: exit 2 naming it.
    let o = Command::new(env!("CARGO_BIN_EXE_calval"))
        .args(["damping", "--launch", "2017-08-17T15:21:00Z"])
        .arg(dir.path().join("a"))
        .arg(dir.path().join("missing"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("missing/result.json"));
}
