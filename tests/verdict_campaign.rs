//! Issue 12's acceptance: the false-alarm and detection rates of every verdict, measured on
//! simulated passes with the fault model on (`fixtures/scenarios/*-faulty.toml`: missing cells and
//! rows, spikes, saturations, a stuck sensor, a noise burst, repeated rows, a shifted stamp, a gap).
//!
//! - False alarms: the five bundled scenarios with healthy sensors, seed by seed: each check fails
//!   on at most [`CHECK_FALSE_ALARM_MAX`] of the passes and the pass validates on at least
//!   [`PASS_RATE_MIN`] of them.
//! - Detection: each declared-geometry fault (the spacecraft file declares one thing, the
//!   spacecraft is another) on [`DETECTION_SCENARIO`]: caught, naming that sensor (failing, and
//!   first among the likely causes), on at least [`DETECTION_MIN`] of the seeds.
//!
//! `CALVAL_VERDICT_SEEDS` (default 20) sets the seeds per scenario and fault: CI runs the fixed
//! seeds 1001-1002, docs/validation-rates.md gives the full campaign's figures (README.md the
//! table).
//!
//! ```sh
//! cargo test --release --test verdict_campaign -- --ignored --nocapture
//! ```

mod common;

use std::collections::BTreeMap;
use std::path::PathBuf;

use common::parallel;

use calval::pipeline::{PipelineInputs, Quiet, run};
use calval::simulate::{Scenario, simulate};
use calval::spacecraft::Spacecraft;

/// Largest share of healthy passes on which one check may fail (issue 12).
const CHECK_FALSE_ALARM_MAX: f64 = 0.01;
/// Least share of healthy passes that validate (issue 12).
const PASS_RATE_MIN: f64 = 0.95;
/// Least share of seeds on which a seeded fault is caught and named (issue 12).
const DETECTION_MIN: f64 = 0.95;
/// The scenario the detection runs on: three hours, every optical sensor lit and 28 IR crossings.
const DETECTION_SCENARIO: &str = "steady-2017-10-02-faulty";

const SCENARIOS: [&str; 5] = [
    "steady-2017-10-02-faulty",
    "fast-tumble-2017-08-19-faulty",
    "rotation-y-2017-08-28-faulty",
    "settling-2017-09-24-faulty",
    "tumble-orbit-2017-08-23-faulty",
];

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn seeds() -> Vec<u64> {
    let n = std::env::var("CALVAL_VERDICT_SEEDS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(20);
    (1..=n).map(|k| 1000 + k).collect()
}

/// A declared-geometry fault and the sensor it must be pinned on.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Fault {
    /// pd1's declared normal 15 deg off (turned about +Z).
    PhotodiodeNormal,
    /// The UV axis declared 5 deg off (turned about +X).
    UvAxis,
    /// The IR axis declared 5 deg off (turned about +Y).
    IrAxis,
    /// The IR time stamps 2 s late.
    IrLate,
    /// The magnetometer mounted 90 deg about Z from its declared axes.
    MagnetometerMount,
    /// pd3's I0 fallen to 40 % of the declared value.
    PhotodiodeI0,
}

const FAULTS: [Fault; 6] = [
    Fault::PhotodiodeNormal,
    Fault::UvAxis,
    Fault::IrAxis,
    Fault::IrLate,
    Fault::MagnetometerMount,
    Fault::PhotodiodeI0,
];

impl Fault {
    fn sensor(self) -> &'static str {
        match self {
            Fault::PhotodiodeNormal => "pd1",
            Fault::UvAxis => "uv",
            Fault::IrAxis | Fault::IrLate => "ir",
            Fault::MagnetometerMount => "magnetometer",
            Fault::PhotodiodeI0 => "pd3",
        }
    }

    /// The spacecraft file the pass is calibrated with, from the true one.
    fn declared(self, truth: &str) -> String {
        match self {
            Fault::PhotodiodeNormal => replace_after(
                truth,
                "name = \"pd1\"",
                "normal_body = [1.0, 0.0, 0.0]",
                "normal_body = [0.9659258, 0.2588190, 0.0]",
            ),
            Fault::UvAxis => replace_after(
                truth,
                "[uv]",
                "axis_body = [0.0, 0.0, 1.0]",
                "axis_body = [0.0, 0.0871557, 0.9961947]",
            ),
            Fault::IrAxis => replace_after(
                truth,
                "[ir]",
                "axis_body = [1.0, 0.0, 0.0]",
                "axis_body = [0.9961947, 0.0, -0.0871557]",
            ),
            Fault::MagnetometerMount => replace_after(
                truth,
                "[magnetometer]",
                "dcm_body_to_mag = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]",
                "dcm_body_to_mag = [[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]",
            ),
            Fault::IrLate | Fault::PhotodiodeI0 => truth.to_owned(),
        }
    }

    /// The spacecraft the pass is simulated with, from the true one.
    fn actual(self, truth: &str) -> String {
        match self {
            Fault::PhotodiodeI0 => replace_after(
                truth,
                "name = \"pd3\"",
                "i0_counts = 1000.0",
                "i0_counts = 400.0",
            ),
            _ => truth.to_owned(),
        }
    }
}

/// `text` with the first `old` after the line `after` replaced by `new`.
fn replace_after(text: &str, after: &str, old: &str, new: &str) -> String {
    let start = text.find(after).unwrap_or_else(|| panic!("no {after}")) + after.len();
    let at = start
        + text[start..]
            .find(old)
            .unwrap_or_else(|| panic!("no {old}"));
    format!("{}{new}{}", &text[..at], &text[at + old.len()..])
}

/// What the validation of one pass said.
struct Verdicts {
    passed: bool,
    /// `sensor metric` of every failed check.
    failed: Vec<String>,
    failed_sensors: Vec<String>,
    first_cause: Option<String>,
}

/// Simulates `scenario` with `actual` (a spacecraft file's text) and calibrates it with
/// `declared`; `ir_late_s` shifts the IR samples' stamps.
fn run_pass(scenario: &str, seed: u64, actual: &str, declared: &str, ir_late_s: f64) -> Verdicts {
    let dir = tempfile::tempdir().unwrap();
    let (actual_path, declared_path) = (
        dir.path().join("actual.toml"),
        dir.path().join("declared.toml"),
    );
    std::fs::write(&actual_path, actual).unwrap();
    std::fs::write(&declared_path, declared).unwrap();
    let sc = Spacecraft::read_toml(&actual_path).unwrap();
    let mut sim =
        Scenario::read(&root().join(format!("fixtures/scenarios/{scenario}.toml"))).unwrap();
    sim.seed = seed;
    let mut pass = simulate(&sc, &sim).unwrap();
    if ir_late_s > 0.0 {
        shift_ir(&mut pass.telemetry, ir_late_s);
    }
    pass.write(&dir.path().join("pass"), &sc).unwrap();
    let inputs = PipelineInputs::in_folder(
        &declared_path,
        &dir.path().join("pass/telemetry.csv"),
        &sim.tle,
        dir.path(),
    );
    let o = run(&inputs, &mut Quiet).unwrap_or_else(|e| panic!("{scenario} seed {seed}: {e}"));
    let v = &o.validation;
    Verdicts {
        passed: v.failed.is_empty(),
        failed: v
            .checks
            .iter()
            .filter(|c| c.failed())
            .map(|c| format!("{} {}", c.sensor, c.metric))
            .collect(),
        failed_sensors: v.failed.clone(),
        first_cause: v.likely_causes.first().map(|c| c.sensor.clone()),
    }
}

/// The IR samples stamped `late_s` after they were taken: each row gets the IR value of the row
/// `late_s` earlier (none where that row is missing).
fn shift_ir(t: &mut calval::io::telemetry::Telemetry, late_s: f64) {
    let original = t.ir.clone();
    let times = t.times.clone();
    for (k, time) in times.iter().enumerate() {
        let j = times.partition_point(|x| time.seconds_since(x) > late_s + 1e-3);
        let earlier = (j < k && (time.seconds_since(&times[j]) - late_s).abs() < 1e-3).then_some(j);
        t.ir[k] = earlier.and_then(|j| original[j]);
    }
}

/// The bundled spacecraft file, its TLE named by absolute path (the copies live in a temporary
/// folder).
fn spacecraft_text() -> String {
    let text = std::fs::read_to_string(root().join("calib/tns0-2/spacecraft.toml")).unwrap();
    let tle = root().join("fixtures/tle/iss-2017.tle");
    text.replace(
        "../../fixtures/tle/iss-2017.tle",
        &tle.display().to_string(),
    )
}

#[test]
#[ignore = "campaign: 5 scenarios x 20 seeds, about 80 min in release (CI runs 2 seeds)"]
fn healthy_passes_raise_no_more_false_alarms_than_allowed() {
    let truth = spacecraft_text();
    let runs: Vec<(&str, u64)> = SCENARIOS
        .iter()
        .flat_map(|&scenario| seeds().into_iter().map(move |seed| (scenario, seed)))
        .collect();
    println!(
        "false alarms (healthy sensors, fault model on), {} passes on {} threads",
        runs.len(),
        parallel::threads()
    );
    let verdicts = parallel::map(
        &runs,
        |&(scenario, seed)| {
            let clock = std::time::Instant::now();
            (
                run_pass(scenario, seed, &truth, &truth, 0.0),
                clock.elapsed(),
            )
        },
        |(scenario, seed), (v, elapsed)| {
            println!(
                "{scenario} {seed} ({:.0} s): {}",
                elapsed.as_secs_f64(),
                if v.passed {
                    "pass".into()
                } else {
                    v.failed.join("; ")
                }
            );
        },
    );
    let mut failures: BTreeMap<String, usize> = BTreeMap::new();
    let passes = verdicts.len();
    let validated = verdicts.iter().filter(|(v, _)| v.passed).count();
    for (v, _) in verdicts {
        for f in v.failed {
            *failures.entry(f).or_default() += 1;
        }
    }
    let pass_rate = validated as f64 / passes as f64;
    println!(
        "validated {validated} of {passes} healthy passes ({:.1} %)",
        100.0 * pass_rate
    );
    for (check, n) in &failures {
        println!("  {check}: failed on {n} of {passes}");
    }
    for (check, n) in &failures {
        let rate = *n as f64 / passes as f64;
        assert!(
            rate <= CHECK_FALSE_ALARM_MAX.max(1.0 / passes as f64),
            "{check}: false alarms on {n} of {passes}"
        );
    }
    assert!(
        pass_rate >= PASS_RATE_MIN,
        "validated {validated} of {passes}"
    );
}

#[test]
#[ignore = "campaign: 6 faults x 20 seeds of the steady pass, about 40 min in release (CI runs 2 seeds)"]
fn declared_geometry_faults_are_caught_and_named() {
    let truth = spacecraft_text();
    let runs: Vec<(Fault, u64)> = FAULTS
        .iter()
        .flat_map(|&fault| seeds().into_iter().map(move |seed| (fault, seed)))
        .collect();
    println!(
        "detection on {DETECTION_SCENARIO}, {} passes on {} threads",
        runs.len(),
        parallel::threads()
    );
    let named = parallel::map(
        &runs,
        |&(fault, seed)| {
            let late = if matches!(fault, Fault::IrLate) {
                2.0
            } else {
                0.0
            };
            let declared = fault.declared(&truth);
            let clock = std::time::Instant::now();
            let v = run_pass(
                DETECTION_SCENARIO,
                seed,
                &fault.actual(&truth),
                &declared,
                late,
            );
            let named = v.failed_sensors.iter().any(|s| s == fault.sensor())
                && v.first_cause.as_deref() == Some(fault.sensor());
            (v, named, clock.elapsed())
        },
        |(fault, seed), (v, named, elapsed)| {
            println!(
                "{fault:?} {seed} ({:.0} s): {} (first cause {:?}; failed: {})",
                elapsed.as_secs_f64(),
                if *named { "caught" } else { "MISSED" },
                v.first_cause,
                v.failed.join("; ")
            );
        },
    );
    let mut detection = Vec::new();
    for fault in FAULTS {
        let of_fault: Vec<bool> = runs
            .iter()
            .zip(&named)
            .filter(|((f, _), _)| *f == fault)
            .map(|(_, (_, named, _))| *named)
            .collect();
        let caught = of_fault.iter().filter(|&&n| n).count();
        println!(
            "  {fault:?}: caught and named {caught} of {}",
            of_fault.len()
        );
        detection.push((fault, caught as f64 / of_fault.len() as f64));
    }
    for (fault, rate) in detection {
        assert!(
            rate >= DETECTION_MIN,
            "{fault:?}: caught on {:.0} % of the seeds",
            100.0 * rate
        );
    }
}
