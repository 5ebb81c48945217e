//! Issue 12 item 5, "honest sigma with the Sun term": with the photodiodes fitted as scalar
//! equations with their error model, the attitude sigma that `calibrate` reports matches the
//! attitude's actual error, on passes whose Earth is not the calibration's.
//!
//! Each pass is simulated from a faulty scenario (`fixtures/scenarios/*-faulty.toml`: missing
//! cells and rows, spikes, saturated optical cells, a stuck sensor, a noise burst, repeated rows, a
//! shifted stamp, a gap) with its seed replaced, on an Earth in latitude bands
//! (`albedo_map = "latitude-bands"`, [`calval::sensors::albedo_bands`]) gridded [`SIM_RINGS`] x
//! [`SIM_SECTORS`], while the calibration models a uniform Earth of albedo 0.3 on 24 x 48 cells;
//! it is calibrated end to end by the library (`pipeline::run`).
//!
//! Per pass: the normalised error, the rms over the pass of the attitude error angle over the
//! reported 1-sigma (as `tests/attitude.rs`; the sigma is the root of the covariance's trace, so the
//! ratio's rms is 1 for an honest sigma). Per scenario: the rms of the normalised errors over the
//! seeds is within [`NORMALISED_RMS_MIN`, `NORMALISED_RMS_MAX`], and the Sun term is used on every
//! pass.
//!
//! ```sh
//! cargo test --release --test sun_term_sigma -- --ignored --nocapture
//! ```
//!
//! `CALVAL_CAMPAIGN_SEEDS` sets the seeds per scenario (default 20), `CALVAL_CAMPAIGN_SCENARIO` runs
//! one scenario only.

mod common;

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use calval::frames::from_paper_components;
use calval::pipeline::{PipelineInputs, Quiet, run};
use calval::sensors::albedo::AlbedoSettings;
use calval::simulate::{AlbedoMap, Scenario, simulate};
use calval::spacecraft::Spacecraft;
use common::parallel;

/// Lower bound of the normalised error's rms over the seeds (below: sigmas too pessimistic).
const NORMALISED_RMS_MIN: f64 = 0.7;
/// Upper bound of the normalised error's rms over the seeds (above: sigmas too optimistic).
const NORMALISED_RMS_MAX: f64 = 1.5;
/// Rings of the simulator's albedo grid (twice the calibration's 24).
const SIM_RINGS: usize = 48;
/// Sectors of the simulator's albedo grid (twice the calibration's 48).
const SIM_SECTORS: usize = 96;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// What one pass gave against its truth.
struct Figures {
    attitude_rms_deg: f64,
    sigma_mean_deg: f64,
    normalised_rms: f64,
    sun_used: bool,
    equations: usize,
    sun_rms_deg: f64,
    sun_rms_sigma: f64,
    chi2: f64,
}

fn run_pass(sc_path: &Path, sc: &Spacecraft, name: &str, seed: u64) -> Figures {
    let mut scenario =
        Scenario::read(&root().join(format!("fixtures/scenarios/{name}-faulty.toml"))).unwrap();
    scenario.seed = seed;
    scenario.albedo_map = AlbedoMap::LatitudeBands;
    scenario.albedo_grid = AlbedoSettings {
        rings: SIM_RINGS,
        sectors: SIM_SECTORS,
    };
    let pass = simulate(sc, &scenario).unwrap();
    let dir = tempfile::tempdir().unwrap();
    pass.write(&dir.path().join("pass"), sc).unwrap();
    let inputs = PipelineInputs::in_folder(
        sc_path,
        &dir.path().join("pass/telemetry.csv"),
        &scenario.tle,
        dir.path(),
    );
    let o = run(&inputs, &mut Quiet).unwrap_or_else(|e| panic!("{name} seed {seed}: {e}"));
    let truth = &pass.truth.samples;
    let q_true: HashMap<&str, [f64; 4]> = truth
        .time
        .iter()
        .map(String::as_str)
        .zip(truth.q_orb_to_body.iter().copied())
        .collect();
    let (mut a2, mut z2, mut s) = (0.0, 0.0, 0.0);
    for h in &o.attitude.history {
        let qt = q_true[h.time.to_iso8601_ms().as_str()];
        let e_deg = h
            .q_orb_to_body
            .angle_to(&from_paper_components(qt))
            .to_degrees();
        a2 += e_deg * e_deg;
        z2 += (e_deg / h.sigma_deg).powi(2);
        s += h.sigma_deg;
    }
    let n = o.attitude.history.len().max(1) as f64;
    let st = &o.attitude.statistics;
    Figures {
        attitude_rms_deg: (a2 / n).sqrt(),
        sigma_mean_deg: s / n,
        normalised_rms: (z2 / n).sqrt(),
        sun_used: o.sun_term.used,
        equations: st.sun_photodiode_equations,
        sun_rms_deg: st.sun_residual_rms_deg.unwrap_or(f64::NAN),
        sun_rms_sigma: st.sun_photodiode_residual_rms_sigma.unwrap_or(f64::NAN),
        chi2: st.chi2_reduced,
    }
}

/// Runs `seeds` of the scenario, prints a row per pass; the failures, and the rms over the seeds
/// of the normalised error.
fn campaign(name: &str, seeds: impl Iterator<Item = u64>) -> (f64, Vec<String>) {
    let sc_path = root().join("calib/tns0-2/spacecraft.toml");
    let sc = Spacecraft::read_toml(&sc_path).unwrap();
    let mut failures = vec![];
    let mut z = vec![];
    println!(
        "scenario | seed | error rms deg | sigma mean deg | error / sigma rms | Sun used | equations | Sun rms deg | Sun rms sigma | chi2 | s"
    );
    let seeds: Vec<u64> = seeds.collect();
    let figures = parallel::map(
        &seeds,
        |&seed| {
            let clock = std::time::Instant::now();
            (run_pass(&sc_path, &sc, name, seed), clock.elapsed())
        },
        |seed, (f, elapsed)| {
            println!(
                "{name} | {seed} | {:.4} | {:.4} | {:.2} | {} | {} | {:.2} | {:.2} | {:.2} | {:.1}",
                f.attitude_rms_deg,
                f.sigma_mean_deg,
                f.normalised_rms,
                f.sun_used,
                f.equations,
                f.sun_rms_deg,
                f.sun_rms_sigma,
                f.chi2,
                elapsed.as_secs_f64()
            );
        },
    );
    for (seed, (f, _)) in seeds.iter().zip(&figures) {
        if !f.sun_used {
            failures.push(format!("{name} seed {seed}: the Sun term was not used"));
        }
        z.push(f.normalised_rms);
    }
    let rms = (z.iter().map(|x| x * x).sum::<f64>() / z.len().max(1) as f64).sqrt();
    println!(
        "{name}: rms over {} seeds of the normalised error {rms:.2}",
        z.len()
    );
    if !(NORMALISED_RMS_MIN..=NORMALISED_RMS_MAX).contains(&rms) {
        failures.push(format!(
            "{name}: normalised error rms {rms:.2} outside [{NORMALISED_RMS_MIN}, {NORMALISED_RMS_MAX}]"
        ));
    }
    (rms, failures)
}

/// Seeds per scenario: `CALVAL_CAMPAIGN_SEEDS` (default 20), from 2001.
fn seeds() -> std::ops::RangeInclusive<u64> {
    let n: u64 = std::env::var("CALVAL_CAMPAIGN_SEEDS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(20);
    2001..=2000 + n
}

#[test]
#[ignore = "long: 20 seeds of the fast tumble and 20 of the steady pass, about 15 minutes in release"]
fn reported_sigma_matches_the_error_over_20_seeds() {
    let mut failures = vec![];
    let only = std::env::var("CALVAL_CAMPAIGN_SCENARIO").ok();
    for name in ["fast-tumble-2017-08-19", "steady-2017-10-02"] {
        if only.as_deref().is_some_and(|o| o != name) {
            continue;
        }
        failures.extend(campaign(name, seeds()).1);
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn reported_sigma_matches_the_error_on_three_fast_tumbles() {
    let (_, failures) = campaign("fast-tumble-2017-08-19", 2001..=2003);
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
