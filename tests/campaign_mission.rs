//! The mission campaign of issue 15: 12 passes of the bundled spacecraft over 55 days after launch,
//! with a magnetometer bias drifting by a few nT per day per axis, two photodiodes losing 0.05 % of
//! their I0 per day, and the body rate damped as the paper found it (79 deg/s at launch, magnetic
//! orientation after about 36 days, then the field-aligned libration of about 1 deg/s). The passes
//! follow the rate: a minute at 10 Hz while it tumbles fast, ten minutes at 2 Hz below 20 deg/s,
//! twenty minutes at 1 Hz once settled. In one pass a third photodiode is made faulty (its I0 at
//! 40 %).
//!
//! `calval campaign` must recover each drift within 2 of its sigmas, the day of magnetic
//! orientation within 20 % of the generating law's, and flag the faulty pass for that photodiode.
//!
//! Not yet met, so not in the plain `cargo test` (run it with `cargo test --locked --test
//! campaign_mission -- --ignored --nocapture`, 6 s). Last run (2026-12-25): both I0 drifts within
//! 0.7 and 0.8 sigma, the bias drifts of x and z within 0.1 and 1.1 sigma, the faulty pass flagged
//! for pd2 (-2423 sigma); missed: the bias drift of y (-3.35 +- 0.52 nT/day against -2, 2.6 sigma),
//! and the orientation day, withheld (the exponential model's R^2 0.896 below 0.9: neither model
//! describes the settled phase after orientation); one pass flagged without a fault (m09, bias z
//! at -3.6 sigma and matrix zz at 3.1 sigma, a settled pass whose field stays along Z).

mod common;

use std::path::Path;
use std::process::Command;

use calval::simulate::{Scenario, simulate};
use calval::spacecraft::Spacecraft;
use serde_json::Value;

const LAUNCH: &str = "2017-08-17T15:21:00Z";
const FIRST_DAY: f64 = 3.0;
const DAYS_APART: f64 = 5.0;
const PASSES: usize = 12;
const RATE_AT_LAUNCH_DEG_S: f64 = 79.0;
const ORIENTATION_DAYS: f64 = 36.0;
const SETTLED_RATE_DEG_S: f64 = 1.2;
const BIAS_NT: [f64; 3] = [5800.0, -90800.0, -20900.0];
const BIAS_DRIFT_NT_PER_DAY: [f64; 3] = [3.0, -2.0, 4.0];
const DEGRADING: [&str; 2] = ["pd1", "pd4"];
const I0_LOSS_PER_DAY: f64 = 0.0005;
const NOMINAL_I0_COUNTS: f64 = 1000.0;
const FAULTY_PASS: usize = 5;
const FAULTY_DIODE: &str = "pd2";
const FAULTY_I0_SCALE: f64 = 0.4;
/// Drifts within this many sigmas (the acceptance).
const DRIFT_SIGMAS: f64 = 2.0;
/// The orientation day within this fraction of the generating law's.
const ORIENTATION_TOL_REL: f64 = 0.2;

/// The generating law of the mean body rate, deg/s: linear damping to orientation, then settled.
fn rate_deg_s(day: f64) -> f64 {
    (RATE_AT_LAUNCH_DEG_S * (1.0 - day / ORIENTATION_DAYS)).max(SETTLED_RATE_DEG_S)
}

/// The scenario of pass `k`.
fn scenario_text(k: usize, tle: &Path) -> String {
    let day = FIRST_DAY + DAYS_APART * k as f64;
    let start = calval::time::Epoch::parse_iso8601(LAUNCH)
        .unwrap()
        .add_seconds(day * 86_400.0)
        .unwrap();
    let rate = rate_deg_s(day);
    let (duration_s, hz, initial) = if rate >= 20.0 {
        let w = [0.44 * rate, 0.0, 0.9 * rate];
        (
            60.0,
            10.0,
            format!("q_orb_to_body = [0.3, -0.2, 0.5, 0.787]\nw_rel_body_deg_s = {w:?}"),
        )
    } else if rate >= 4.0 {
        let w = [0.08 * rate, 0.99 * rate, 0.12 * rate];
        (
            600.0,
            2.0,
            format!("q_orb_to_body = [0.1, 0.4, -0.3, 0.86]\nw_rel_body_deg_s = {w:?}"),
        )
    } else {
        (
            1200.0,
            1.0,
            "z_from_field_deg = 10.0\nw_rel_body_deg_s = [0.3, -0.4, 1.2]".to_owned(),
        )
    };
    let bias: Vec<f64> = (0..3)
        .map(|i| BIAS_NT[i] + BIAS_DRIFT_NT_PER_DAY[i] * day)
        .collect();
    let mut i0: Vec<String> = DEGRADING
        .iter()
        .map(|pd| format!("{pd} = {}", 1.0 - I0_LOSS_PER_DAY * day))
        .collect();
    if k == FAULTY_PASS {
        i0.push(format!("{FAULTY_DIODE} = {FAULTY_I0_SCALE}"));
    }
    format!(
        "name = \"mission-{k:02}\"\ntle = {:?}\nstart = \"{}\"\nduration_s = {duration_s}\nsample_rate_hz = {hz}\nseed = {}\n\n[initial]\n{initial}\n\n[magnetometer]\nbias_nt = {bias:?}\nscale = [0.005, -0.004, 0.003]\nnonorthogonality_deg = [1.0, -0.6, 0.8]\n\n[optical]\nalbedo = 0.3\ni0_scale = {{ {} }}\n",
        tle.display().to_string(),
        start.to_iso8601_ms(),
        15_000 + k,
        i0.join(", ")
    )
}

fn trend<'a>(doc: &'a Value, parameter: &str) -> &'a Value {
    doc["trends"]
        .as_array()
        .unwrap()
        .iter()
        .find(|t| t["parameter"] == parameter)
        .unwrap_or_else(|| panic!("no trend of {parameter}"))
}

fn within(doc: &Value, parameter: &str, truth: f64) -> bool {
    let t = trend(doc, parameter);
    let (drift, sigma) = (
        t["drift_per_day"].as_f64().unwrap(),
        t["drift_sigma_per_day"].as_f64().unwrap(),
    );
    let ok = (drift - truth).abs() <= DRIFT_SIGMAS * sigma;
    eprintln!(
        "{parameter}: drift {drift:.4} +- {sigma:.4} per day (true {truth:.4}), chi2 {:.2}, {} passes: {}",
        t["chi2_reduced"].as_f64().unwrap(),
        t["passes_used"],
        if ok { "ok" } else { "MISSED" }
    );
    ok
}

#[test]
#[ignore = "issue 15's mission acceptance, not yet met: see the module doc"]
fn a_mission_campaign_recovers_the_drifts_the_damping_and_the_faulty_pass() {
    let dir = tempfile::tempdir().unwrap();
    let root = common::pass::root();
    let tle = root.join("fixtures/tle/iss-2017.tle");
    let sc = Spacecraft::read_toml(&common::pass::spacecraft_path()).unwrap();
    for k in 0..PASSES {
        let text = scenario_text(k, &tle);
        let scenario = Scenario::from_toml_str(&text, &dir.path().join("s.toml")).unwrap();
        let pass = simulate(&sc, &scenario).unwrap();
        pass.write(&dir.path().join(format!("passes/m{k:02}")), &sc)
            .unwrap();
    }
    let out = dir.path().join("campaign");
    let o = Command::new(env!("CARGO_BIN_EXE_calval"))
        .arg("campaign")
        .arg("--spacecraft")
        .arg(common::pass::spacecraft_path())
        .arg("--passes")
        .arg(dir.path().join("passes"))
        .arg("--out")
        .arg(&out)
        .arg("--tle")
        .arg(&tle)
        .output()
        .unwrap();
    eprintln!("{}", String::from_utf8_lossy(&o.stderr));
    let doc: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("campaign.json")).unwrap()).unwrap();
    for (k, r) in doc["passes"].as_array().unwrap().iter().enumerate() {
        let day = FIRST_DAY + DAYS_APART * k as f64;
        let line: Vec<String> = (0..3)
            .map(|i| {
                let e = &r["estimates"]["bias_nt"][i];
                let truth = BIAS_NT[i] + BIAS_DRIFT_NT_PER_DAY[i] * day;
                format!(
                    "{:+.0} ({:.0})",
                    e["value"].as_f64().unwrap_or(f64::NAN) - truth,
                    e["sigma"].as_f64().unwrap_or(f64::NAN)
                )
            })
            .collect();
        eprintln!("pass {k} day {day}: bias error (sigma) {}", line.join(" "));
    }
    let mut ok = true;
    for (i, axis) in ["x", "y", "z"].iter().enumerate() {
        ok &= within(
            &doc,
            &format!("magnetometer.bias_{axis}_nt"),
            BIAS_DRIFT_NT_PER_DAY[i],
        );
    }
    for pd in DEGRADING {
        ok &= within(
            &doc,
            &format!("{pd}.i0_counts"),
            -I0_LOSS_PER_DAY * NOMINAL_I0_COUNTS,
        );
    }
    let damping = &doc["damping"];
    let day = damping["orientation_day"].as_f64();
    let truth = ORIENTATION_DAYS * (1.0 - SETTLED_RATE_DEG_S / RATE_AT_LAUNCH_DEG_S);
    eprintln!(
        "damping: model {}, orientation day {day:?} (generating law {truth:.1}), R^2 {}",
        damping["model"], damping["r_squared"]
    );
    ok &= day.is_some_and(|d| (d - truth).abs() <= ORIENTATION_TOL_REL * truth);
    let faulty = format!("m{FAULTY_PASS:02}");
    let flags = doc["flags"].as_array().unwrap();
    eprintln!("flags: {flags:?}");
    ok &= flags.iter().any(|f| {
        f["pass"] == faulty.as_str() && f["parameter"] == format!("{FAULTY_DIODE}.i0_counts")
    });
    assert!(ok, "see the lines above");
}
