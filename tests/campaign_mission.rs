//! The mission campaign of issue 15: 13 passes of the bundled spacecraft over 60 days (days 3 to 63),
//! with a magnetometer bias drifting by a few nT per day per axis, two photodiodes losing 0.05 % of
//! their I0 per day, and the body rate damped as the paper found it (79 deg/s at launch, magnetic
//! orientation after about 36 days, then the field-aligned libration of about 1 deg/s). The passes
//! follow the rate: a minute at 10 Hz while it tumbles fast, ten minutes at 2 Hz below 20 deg/s,
//! twenty minutes at 1 Hz once settled. In one pass a third photodiode is made faulty (its I0 at
//! 40 %).
//!
//! `calval campaign` must recover each drift within 2 of its sigmas, the day of magnetic
//! orientation within 20 % of the generating law's, and flag the faulty pass for that photodiode.
//! One campaign meets or misses 2 sigma by chance (seed 15000 had the y drift at 2.6 sigma with
//! the others within 1.1), so the acceptance is over 10 seeds: the sigmas are honest (the RMS of
//! each drift's normalised errors within the 99 % interval of 10 normal draws, 95 % of them within
//! 2 sigma), every seed's orientation day within 20 %, the faulty pass flagged in every faulty
//! campaign, and the false alarms of the healthy campaigns measured (at most 1 in 10). 20
//! campaigns, about a minute in the test profile (`cargo test --locked --test campaign_mission --
//! --nocapture` prints the figures; `CALVAL_MISSION_KEEP=DIR` keeps each `campaign.json`).
//!
//! Last run (2026-12-25): the drifts' RMS 0.64-1.21, 96 % within 2 sigma; orientation days within
//! 20 % on 10 of 10 (day 35.65 against the law's 35.45); the faulty pass flagged on 10 of 10; 1
//! healthy campaign of 10 flagged (seed 20800, m02 pd6 I0 at -5.3 sigma: the photodiode I0 sigmas
//! leave out the attitude's own error, which moved that I0 by 3.4 of its sigmas). The per-pass bias sigmas are
//! honest on tumbling and slowing passes (RMS of normalised errors 1.02 and 0.96) but overconfident
//! on settled ones (1.46: docs/models-and-validation.md).

mod common;

use std::path::Path;
use std::process::Command;

use calval::simulate::{Scenario, simulate};
use calval::spacecraft::Spacecraft;
use serde_json::Value;

const LAUNCH: &str = "2017-08-17T15:21:00Z";
const FIRST_DAY: f64 = 3.0;
const DAYS_APART: f64 = 5.0;
const PASSES: usize = 13;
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

/// The scenario of pass `k` of the campaign of seeds from `seed_base`, with the faulty photodiode
/// when `faulty`.
fn scenario_text(k: usize, tle: &Path, seed_base: u64, faulty: bool) -> String {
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
    if faulty && k == FAULTY_PASS {
        i0.push(format!("{FAULTY_DIODE} = {FAULTY_I0_SCALE}"));
    }
    format!(
        "name = \"mission-{k:02}\"\ntle = {:?}\nstart = \"{}\"\nduration_s = {duration_s}\nsample_rate_hz = {hz}\nseed = {}\n\n[initial]\n{initial}\n\n[magnetometer]\nbias_nt = {bias:?}\nscale = [0.005, -0.004, 0.003]\nnonorthogonality_deg = [1.0, -0.6, 0.8]\n\n[optical]\nalbedo = 0.3\ni0_scale = {{ {} }}\n",
        tle.display().to_string(),
        start.to_iso8601_ms(),
        seed_base + k as u64,
        i0.join(", ")
    )
}

/// Simulates the campaign of seeds from `seed_base` (with the faulty pass when `faulty`) into
/// `dir` and runs `calval campaign` on it: its document.
fn run_mission(dir: &Path, seed_base: u64, faulty: bool) -> Value {
    let root = common::pass::root();
    let tle = root.join("fixtures/tle/iss-2017.tle");
    let sc = Spacecraft::read_toml(&common::pass::spacecraft_path()).unwrap();
    for k in 0..PASSES {
        let text = scenario_text(k, &tle, seed_base, faulty);
        let scenario = Scenario::from_toml_str(&text, &dir.join("s.toml")).unwrap();
        let pass = simulate(&sc, &scenario).unwrap();
        pass.write(&dir.join(format!("passes/m{k:02}")), &sc)
            .unwrap();
    }
    let out = dir.join("campaign");
    let o = Command::new(env!("CARGO_BIN_EXE_calval"))
        .arg("campaign")
        .arg("--spacecraft")
        .arg(common::pass::spacecraft_path())
        .arg("--passes")
        .arg(dir.join("passes"))
        .arg("--out")
        .arg(&out)
        .arg("--tle")
        .arg(&tle)
        .output()
        .unwrap();
    assert!(o.status.code().is_some_and(|c| c < 2), "{o:?}");
    // A study may keep each campaign's document for a closer look.
    if let Some(keep) = std::env::var_os("CALVAL_MISSION_KEEP") {
        let keep = Path::new(&keep);
        std::fs::create_dir_all(keep).unwrap();
        let name = format!(
            "campaign-{seed_base}-{}.json",
            if faulty { "faulty" } else { "healthy" }
        );
        std::fs::copy(out.join("campaign.json"), keep.join(name)).unwrap();
    }
    serde_json::from_str(&std::fs::read_to_string(out.join("campaign.json")).unwrap()).unwrap()
}

/// The normalised error of pass `k`'s magnetometer bias on each axis in `doc`.
fn bias_errors(doc: &Value, k: usize) -> [f64; 3] {
    let r = &doc["passes"][k];
    let day = FIRST_DAY + DAYS_APART * k as f64;
    std::array::from_fn(|i| {
        let e = &r["estimates"]["bias_nt"][i];
        let truth = BIAS_NT[i] + BIAS_DRIFT_NT_PER_DAY[i] * day;
        (e["value"].as_f64().unwrap_or(f64::NAN) - truth) / e["sigma"].as_f64().unwrap_or(f64::NAN)
    })
}

/// The normalised error of the drift of `parameter` in `doc` against `truth`.
fn drift_error(doc: &Value, parameter: &str, truth: f64) -> f64 {
    let t = doc["trends"]
        .as_array()
        .unwrap()
        .iter()
        .find(|t| t["parameter"] == parameter)
        .unwrap_or_else(|| panic!("no trend of {parameter}"));
    (t["drift_per_day"].as_f64().unwrap() - truth) / t["drift_sigma_per_day"].as_f64().unwrap()
}

/// The drifts the campaign must recover: parameter and true drift per day.
fn drifts() -> Vec<(String, f64)> {
    let mut d: Vec<(String, f64)> = ["x", "y", "z"]
        .iter()
        .zip(BIAS_DRIFT_NT_PER_DAY)
        .map(|(axis, v)| (format!("magnetometer.bias_{axis}_nt"), v))
        .collect();
    for pd in DEGRADING {
        d.push((
            format!("{pd}.i0_counts"),
            -I0_LOSS_PER_DAY * NOMINAL_I0_COUNTS,
        ));
    }
    d
}

/// The phase of pass `k`: 0 tumbling (a minute at 10 Hz), 1 slowing, 2 settled.
fn phase_of(k: usize) -> usize {
    let rate = rate_deg_s(FIRST_DAY + DAYS_APART * k as f64);
    if rate >= 20.0 {
        0
    } else if rate >= 4.0 {
        1
    } else {
        2
    }
}

/// Whether the campaign `doc` found the damping linear to a settled rate with its orientation day
/// within [`ORIENTATION_TOL_REL`] of the `law`'s.
fn oriented_as_the_law(doc: &Value, law: f64, seed_base: u64) -> bool {
    let damping = &doc["damping"];
    let day = damping["orientation_day"].as_f64();
    eprintln!(
        "seed {seed_base}: model {}, orientation day {day:?} +- {} (law {law:.2})",
        damping["model"], damping["orientation_day_sigma"]
    );
    damping["model"] == "linear_to_settled"
        && day.is_some_and(|d| (d - law).abs() <= ORIENTATION_TOL_REL * law)
}

/// Seeds of the acceptance: each a healthy campaign and one with the faulty pass.
const SEEDS: u64 = 10;
/// The 99 % interval of the RMS of 10 standard normal errors, sqrt(chi2(10) / 10): chi2 quantiles
/// 2.156 and 25.19 (published tables).
const RMS_OF_TEN: (f64, f64) = (0.464, 1.587);
/// At most this share of healthy campaigns flagged (the rule's own level is 0.27 %).
const MAX_FALSE_ALARM_SHARE: f64 = 0.1;

/// Over 10 seeds: each drift's normalised error has the RMS of honest sigmas and 95 % of the
/// drifts are within 2 sigmas, the orientation day of every seed is within 20 % of the law's, the
/// faulty pass is flagged for its photodiode in every faulty campaign, and at most one healthy
/// campaign in ten shows a flag.
#[test]
fn over_ten_seeds_the_mission_campaign_recovers_its_drifts_damping_and_faulty_pass() {
    let mut drift_sq = vec![0.0; drifts().len()];
    let mut drifts_within = 0;
    let (mut phase_sq, mut phase_n) = ([0.0; 3], [0usize; 3]);
    let (mut flagged_healthy, mut detected, mut oriented) = (0, 0, 0);
    let law = ORIENTATION_DAYS * (1.0 - SETTLED_RATE_DEG_S / RATE_AT_LAUNCH_DEG_S);
    for s in 0..SEEDS {
        let seed_base = 20_000 + 100 * s;
        for faulty in [false, true] {
            let dir = tempfile::tempdir().unwrap();
            let doc = run_mission(dir.path(), seed_base, faulty);
            let fault = format!("m{FAULTY_PASS:02}");
            let is_fault = |f: &Value| {
                faulty
                    && f["pass"] == fault.as_str()
                    && f["parameter"] == format!("{FAULTY_DIODE}.i0_counts")
            };
            let flags = doc["flags"].as_array().unwrap();
            let others: Vec<String> = flags
                .iter()
                .filter(|f| !is_fault(f))
                .map(|f| format!("{} {} {:+.1}", f["pass"], f["parameter"], f["sigmas"]))
                .collect();
            eprintln!("seed {seed_base} faulty {faulty}: other flags {others:?}");
            if faulty {
                detected += usize::from(flags.iter().any(is_fault));
                continue;
            }
            flagged_healthy += usize::from(!others.is_empty());
            for (i, (parameter, truth)) in drifts().iter().enumerate() {
                let z = drift_error(&doc, parameter, *truth);
                drift_sq[i] += z * z;
                drifts_within += usize::from(z.abs() <= 2.0);
            }
            oriented += usize::from(oriented_as_the_law(&doc, law, seed_base));
            for k in 0..PASSES {
                let phase = phase_of(k);
                for z in bias_errors(&doc, k).iter().filter(|z| z.is_finite()) {
                    phase_sq[phase] += z * z;
                    phase_n[phase] += 1;
                }
            }
        }
    }
    for (name, (sq, n)) in ["tumbling", "slowing", "settled"]
        .iter()
        .zip(phase_sq.iter().zip(phase_n))
    {
        eprintln!(
            "{name} passes: RMS of the bias's normalised errors {:.2} over {n}",
            (sq / n as f64).sqrt()
        );
    }
    let mut ok = true;
    for ((parameter, _), sq) in drifts().iter().zip(&drift_sq) {
        let rms = (sq / SEEDS as f64).sqrt();
        let honest = (RMS_OF_TEN.0..=RMS_OF_TEN.1).contains(&rms);
        eprintln!(
            "{parameter}: RMS of the drift's normalised errors {rms:.2}{}",
            if honest { "" } else { " MISSED" }
        );
        ok &= honest;
    }
    let share = drifts_within as f64 / (drift_sq.len() as u64 * SEEDS) as f64;
    eprintln!(
        "drifts within {DRIFT_SIGMAS} sigma: {:.0} %; orientation day within 20 %: {oriented} of {SEEDS}; faulty pass flagged: {detected} of {SEEDS}; healthy campaigns flagged: {flagged_healthy} of {SEEDS}",
        100.0 * share
    );
    // 50 drifts: 95 % within 2 sigma has a binomial sigma of 3 %, so at least 89 %.
    ok &= share >= 0.89;
    ok &= oriented == SEEDS as usize && detected == SEEDS as usize;
    ok &= flagged_healthy as f64 <= MAX_FALSE_ALARM_SHARE * SEEDS as f64;
    assert!(ok, "see the lines above");
}
