//! Issue 11's acceptance: the five bundled scenarios simulated clean and with the fault model on
//! (`fixtures/scenarios/*-faulty.toml`: 1 % of the cells and of the rows missing, two magnetometer
//! spikes, six optical cells at 0 or full scale, a stuck sensor, a burst of noise, three repeated
//! rows, a shifted stamp, a data gap), seed by seed, each calibrated end to end by the library
//! (`pipeline::run`).
//!
//! The clean twin is the same seed simulated without faults, on the samples the faulty pass kept
//! (its gap and missing rows left out too: [`SimulatedPass::on_grid_rows`]), so that the campaign
//! measures what the faulty values cost. What lost samples cost is information, not robustness: on
//! the 20-minute settling pass a 5-minute gap alone takes the attitude from 0.06 to 0.34 deg on one
//! seed (1.4 times its reported sigma of 0.24 deg), and the faulty pass is 0.35 deg off; the gaps
//! themselves are judged against the budgets by `benches/gaps.rs`.
//!
//! Per seed: the faulty pass's attitude error is at most twice the clean twin's plus
//! [`ATTITUDE_SLACK_DEG`], and so are the joint bias and matrix errors (plus [`BIAS_SLACK_NT`] and
//! [`MATRIX_SLACK`]); it converges whenever the clean twin does; every injected spike and optical
//! saturation is excluded. Per scenario: false exclusions (samples of a sensor without a fault behind
//! them) under 0.1 % of the samples.
//!
//! `CALVAL_CAMPAIGN_SEEDS` (default 20) sets the seeds per scenario: CI runs the fixed seeds
//! 1001-1002 (`CALVAL_CAMPAIGN_SEEDS=2`), docs/robustness.md gives the full campaign's figures
//! (README.md the summary).
//!
//! ```sh
//! cargo test --release --test fault_campaign -- --ignored --nocapture
//! ```

mod common;

use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

use calval::attitude::FitStatus;
use calval::frames::from_paper_components;
use calval::pipeline::{PipelineInputs, Quiet, run};
use calval::simulate::{Scenario, SimulatedPass, Truth, simulate};
use calval::spacecraft::Spacecraft;
use common::parallel;

/// Attitude error allowance beyond twice the clean twin's, deg (issue 11).
const ATTITUDE_SLACK_DEG: f64 = 0.02;
/// Joint bias error allowance beyond twice the clean twin's, nT (a twentieth of the noise sigma).
const BIAS_SLACK_NT: f64 = 5.0;
/// Joint matrix error allowance beyond twice the clean twin's (largest element).
const MATRIX_SLACK: f64 = 1e-3;
/// Largest share of a scenario's samples excluded without a fault behind them.
const FALSE_EXCLUSION_MAX: f64 = 1e-3;

const SCENARIOS: [&str; 5] = [
    "steady-2017-10-02",
    "fast-tumble-2017-08-19",
    "rotation-y-2017-08-28",
    "settling-2017-09-24",
    "tumble-orbit-2017-08-23",
];

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn seeds() -> Vec<u64> {
    let n = std::env::var("CALVAL_CAMPAIGN_SEEDS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(20);
    (1..=n).map(|k| 1000 + k).collect()
}

/// What one calibrated pass gave against its truth.
struct Run {
    status: FitStatus,
    attitude_rms_deg: f64,
    bias_err_nt: f64,
    matrix_err: f64,
    samples: usize,
    /// Injected spikes and saturations not excluded.
    missed: Vec<String>,
    /// Excluded samples (of one sensor: a magnetometer reading counts once) with no fault behind
    /// them.
    false_excluded: usize,
    seconds: f64,
}

fn in_span(column: &str, time: &str, spans: &[calval::simulate::faults::FaultSpan]) -> bool {
    spans.iter().any(|s| {
        s.columns.iter().any(|c| c == column) && s.start.as_str() <= time && time <= s.end.as_str()
    })
}

fn simulate_pass(sc: &Spacecraft, name: &str, seed: u64) -> (SimulatedPass, PathBuf) {
    let mut scenario =
        Scenario::read(&root().join(format!("fixtures/scenarios/{name}.toml"))).unwrap();
    scenario.seed = seed;
    (simulate(sc, &scenario).unwrap(), scenario.tle)
}

fn calibrate(sc_path: &Path, sc: &Spacecraft, pass: &SimulatedPass, tle: &Path, tag: &str) -> Run {
    let dir = tempfile::tempdir().unwrap();
    pass.write(&dir.path().join("pass"), sc).unwrap();
    let inputs = PipelineInputs::in_folder(
        sc_path,
        &dir.path().join("pass/telemetry.csv"),
        tle,
        dir.path(),
    );
    let clock = std::time::Instant::now();
    let o = run(&inputs, &mut Quiet).unwrap_or_else(|e| panic!("{tag}: {e}"));
    let seconds = clock.elapsed().as_secs_f64();
    compare(&pass.truth, &o, seconds)
}

fn compare(truth: &Truth, o: &calval::pipeline::PassOutcome, seconds: f64) -> Run {
    let q_true: HashMap<&str, [f64; 4]> = truth
        .samples
        .time
        .iter()
        .map(String::as_str)
        .zip(truth.samples.q_orb_to_body.iter().copied())
        .collect();
    let mut sum_sq = 0.0;
    for h in &o.attitude.history {
        let qt = q_true[h.time.to_iso8601_ms().as_str()];
        let e = h
            .q_orb_to_body
            .angle_to(&from_paper_components(qt))
            .to_degrees();
        sum_sq += e * e;
    }
    let cal = o.attitude.calibration.as_ref().expect("joint calibration");
    let tm = &truth.magnetometer;
    let bias_err_nt = (0..3)
        .map(|i| (cal.bias_nt[i] - tm.bias_nt[i]).powi(2))
        .sum::<f64>()
        .sqrt();
    let matrix_err = (0..9)
        .map(|i| (cal.matrix[(i / 3, i % 3)] - tm.matrix[i / 3][i % 3]).abs())
        .fold(0.0, f64::max);
    let faults = &truth.faults;
    let excluded: HashSet<(&str, &str)> = o
        .quality
        .excluded
        .iter()
        .map(|e| (e.column.as_str(), e.time.as_str()))
        .collect();
    let injected: HashSet<(&str, &str)> = faults
        .mag_spikes
        .iter()
        .chain(&faults.saturated)
        .map(|c| (c.column.as_str(), c.time.as_str()))
        .collect();
    let missed = injected
        .iter()
        .filter(|c| !excluded.contains(*c))
        .map(|(c, t)| format!("{c} {t}"))
        .collect();
    let stamps: HashSet<&str> = faults
        .stamp_offsets
        .iter()
        .map(|s| s.stamp.as_str())
        .collect();
    let false_excluded = excluded
        .iter()
        .filter(|(c, t)| {
            !(injected.contains(&(*c, *t))
                || in_span(c, t, &faults.stuck)
                || in_span(c, t, &faults.noise_bursts)
                || stamps.contains(t))
        })
        // Counted per sample of a sensor: the magnetometer's three axes are one reading.
        .map(|(c, t)| {
            (
                if c.starts_with("mag_") {
                    "magnetometer"
                } else {
                    c
                },
                *t,
            )
        })
        .collect::<HashSet<_>>()
        .len();
    let n = o.attitude.history.len();
    Run {
        status: o.attitude.status,
        attitude_rms_deg: (sum_sq / n.max(1) as f64).sqrt(),
        bias_err_nt,
        matrix_err,
        samples: o.quality.samples,
        missed,
        false_excluded,
        seconds,
    }
}

#[test]
#[ignore = "long: 20 seeds x 5 scenarios, clean and faulty, about 40 minutes in release; CI runs CALVAL_CAMPAIGN_SEEDS=2"]
fn faulty_passes_keep_the_accuracy_of_their_clean_twins() {
    let sc_path = root().join("calib/tns0-2/spacecraft.toml");
    let mut failures = vec![];
    println!(
        "scenario | seed | clean err deg | faulty err deg | clean s | faulty s | faulty status | false excl"
    );
    let sc = Spacecraft::read_toml(&sc_path).unwrap();
    let runs: Vec<(&str, u64)> = SCENARIOS
        .iter()
        .flat_map(|&name| seeds().into_iter().map(move |seed| (name, seed)))
        .collect();
    let twins = parallel::map(
        &runs,
        |&(name, seed)| {
            let tag = format!("{name} seed {seed}");
            let (faulty_pass, tle) = simulate_pass(&sc, &format!("{name}-faulty"), seed);
            // The twin: the same seed without faults, on the samples the faulty pass kept.
            let twin_pass = simulate_pass(&sc, name, seed)
                .0
                .on_grid_rows(&faulty_pass.grid_rows);
            let clean = calibrate(&sc_path, &sc, &twin_pass, &tle, &tag);
            let faulty = calibrate(&sc_path, &sc, &faulty_pass, &tle, &tag);
            (clean, faulty)
        },
        |(name, seed), (clean, faulty)| {
            println!(
                "{name} | {seed} | {:.4} | {:.4} | {:.1} | {:.1} | {:?} | {}",
                clean.attitude_rms_deg,
                faulty.attitude_rms_deg,
                clean.seconds,
                faulty.seconds,
                faulty.status,
                faulty.false_excluded
            );
        },
    );
    for name in SCENARIOS {
        let (mut false_total, mut samples_total) = (0, 0);
        for ((_, seed), (clean, faulty)) in runs.iter().zip(&twins).filter(|((n, _), _)| *n == name)
        {
            let tag = format!("{name} seed {seed}");
            if faulty.attitude_rms_deg > 2.0 * clean.attitude_rms_deg + ATTITUDE_SLACK_DEG {
                failures.push(format!(
                    "{tag}: attitude {:.4} deg, clean {:.4}",
                    faulty.attitude_rms_deg, clean.attitude_rms_deg
                ));
            }
            if faulty.bias_err_nt > 2.0 * clean.bias_err_nt + BIAS_SLACK_NT {
                failures.push(format!(
                    "{tag}: bias error {:.1} nT, clean {:.1}",
                    faulty.bias_err_nt, clean.bias_err_nt
                ));
            }
            if faulty.matrix_err > 2.0 * clean.matrix_err + MATRIX_SLACK {
                failures.push(format!(
                    "{tag}: matrix error {:.2e}, clean {:.2e}",
                    faulty.matrix_err, clean.matrix_err
                ));
            }
            if clean.status == FitStatus::Converged && faulty.status != FitStatus::Converged {
                failures.push(format!(
                    "{tag}: {:?}, the clean twin converged",
                    faulty.status
                ));
            }
            if !faulty.missed.is_empty() {
                failures.push(format!(
                    "{tag}: injected faults not excluded: {:?}",
                    faulty.missed
                ));
            }
            false_total += faulty.false_excluded;
            samples_total += faulty.samples;
        }
        let share = false_total as f64 / samples_total.max(1) as f64;
        println!(
            "{name}: false exclusions {false_total} of {samples_total} samples ({:.4} %)",
            100.0 * share
        );
        if share > FALSE_EXCLUSION_MAX {
            failures.push(format!(
                "{name}: false exclusions {:.4} % of the samples",
                100.0 * share
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
