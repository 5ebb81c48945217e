//! Acceptance tests of the magnetometer calibration on synthetic passes with known truth
//! (see tests/support/magcal_pass.rs). Thresholds are the budgets of the calibration issue.

#[path = "support/magcal_pass.rs"]
mod support;

use std::sync::OnceLock;

use calval::calibrate::magnetometer::{
    CalibrationStatus, MagCalSettings, MagnetometerCalibration, MagnetometerPrior, calibrate,
};
use nalgebra::{Matrix3, Vector3};
use support::{Attitude, NOISE_SIGMA_NT, ORBIT_S, Pass, observable_matrix, pass};

/// Sample step of the test passes, s (0.2 Hz keeps the tests fast: 1113 samples per orbit).
const STEP_S: f64 = 5.0;
/// Bias budget per axis, nT (issue).
const BIAS_BUDGET_NT: f64 = 50.0;
/// Matrix element budget against the observable part of M (issue).
const MATRIX_BUDGET: f64 = 2e-3;
/// Errors must lie within this many reported sigmas.
const K_SIGMA: f64 = 3.0;
const TUMBLE: Attitude = Attitude::Tumbling { rate_deg_s: 3.0 };
/// Paper, 2017-09-24: deviation about 15 deg, spin about Z 1.2 deg/s; 2017-10-02: 0.4 deg/s.
const STABILISED: Attitude = Attitude::Stabilised {
    wobble_deg: 10.0,
    spin_deg_s: 0.4,
};

fn orbit_field() -> &'static [Vector3<f64>] {
    static FIELD: OnceLock<Vec<Vector3<f64>>> = OnceLock::new();
    FIELD.get_or_init(|| support::field_orb_nt(STEP_S, ORBIT_S))
}

/// The one-orbit pass at 1 Hz of the issue (5561 samples), for the budget test.
fn orbit_field_1hz() -> &'static [Vector3<f64>] {
    static FIELD: OnceLock<Vec<Vector3<f64>>> = OnceLock::new();
    FIELD.get_or_init(|| support::field_orb_nt(1.0, ORBIT_S))
}

fn settings() -> MagCalSettings {
    MagCalSettings {
        noise_sigma_nt: Some(NOISE_SIGMA_NT),
        ..MagCalSettings::default()
    }
}

fn run(p: &Pass, prior: Option<&MagnetometerPrior>) -> MagnetometerCalibration {
    calibrate(&p.b_meas_nt, &p.b_ref_norm_nt, &settings(), prior).unwrap()
}

/// Normalised errors `(estimate - truth) / sigma` of the 3 bias and 6 matrix entries.
fn normalised_errors(c: &MagnetometerCalibration, p: &Pass) -> Vec<f64> {
    let s_true = observable_matrix(&p.truth.matrix);
    let mut z: Vec<f64> = (0..3)
        .map(|i| (c.bias_nt[i] - p.truth.bias_nt[i]) / c.bias_sigma_nt[i])
        .collect();
    for (i, j) in [(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)] {
        z.push((c.matrix[(i, j)] - s_true[(i, j)]) / c.matrix_sigma[(i, j)]);
    }
    z
}

fn bias_error(c: &MagnetometerCalibration, p: &Pass) -> Vector3<f64> {
    c.bias() - p.truth.bias_nt
}

fn matrix_error(c: &MagnetometerCalibration, p: &Pass) -> Matrix3<f64> {
    c.matrix() - observable_matrix(&p.truth.matrix)
}

#[test]
fn tumbling_pass_meets_the_budgets() {
    // At 1 Hz as in the issue: at 0.2 Hz the sigmas are sqrt(5) larger and the worst of 40 seeds
    // reaches 57 nT and 2.4e-3 (the spread test below), beyond the budgets.
    for seed in 1..=10 {
        let p = pass(orbit_field_1hz(), 1.0, TUMBLE, seed, 0.0);
        let c = run(&p, None);
        assert_eq!(c.status, CalibrationStatus::Converged, "seed {seed}: {c:?}");
        let db = bias_error(&c, &p);
        for i in 0..3 {
            assert!(db[i].abs() < BIAS_BUDGET_NT, "seed {seed} axis {i}: {db}");
            assert!(
                db[i].abs() < K_SIGMA * c.bias_sigma_nt[i],
                "seed {seed} axis {i}: {db} vs {:?}",
                c.bias_sigma_nt
            );
        }
        let dm = matrix_error(&c, &p);
        assert!(dm.abs().max() < MATRIX_BUDGET, "seed {seed}: {dm}");
        assert!(
            c.residual_rms_nt.after < 1.2 * NOISE_SIGMA_NT,
            "{:?}",
            c.residual_rms_nt
        );
        assert!(c.residual_rms_nt.before > 10.0 * NOISE_SIGMA_NT);
        assert!(c.outliers.len() <= 1, "seed {seed}: {:?}", c.outliers);
        // The paper's bias-only fit lands near the bias but absorbs the scale errors.
        let paper = Vector3::from(c.paper_bias_nt) - p.truth.bias_nt;
        assert!(paper.norm() < 2000.0, "{paper}");
    }
}

#[test]
fn reported_sigmas_match_the_errors_over_seeds() {
    // 40 seeds x 9 entries; the spread of z = error / sigma should be 1 (standard error about 4 %
    // for independent entries, more with the correlations within a seed).
    const SPREAD_LOW: f64 = 0.75;
    const SPREAD_HIGH: f64 = 1.3;
    let (mut worst_bias_nt, mut worst_matrix) = (0.0f64, 0.0f64);
    let z: Vec<f64> = (100..140)
        .flat_map(|seed| {
            let p = pass(orbit_field(), STEP_S, TUMBLE, seed, 0.0);
            let c = run(&p, None);
            worst_bias_nt = worst_bias_nt.max(bias_error(&c, &p).abs().max());
            worst_matrix = worst_matrix.max(matrix_error(&c, &p).abs().max());
            normalised_errors(&c, &p)
        })
        .collect();
    eprintln!(
        "40 seeds: largest bias error {worst_bias_nt:.1} nT, largest matrix error {worst_matrix:.2e}"
    );
    let n = z.len() as f64;
    let mean = z.iter().sum::<f64>() / n;
    let spread = (z.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    eprintln!(
        "normalised errors: {} values, mean {mean:.3}, spread {spread:.3}",
        z.len()
    );
    assert!(
        (SPREAD_LOW..SPREAD_HIGH).contains(&spread),
        "spread {spread}"
    );
    assert!(mean.abs() < 0.3, "mean {mean}");
}

#[test]
fn outliers_do_not_move_the_estimate() {
    for seed in 200..205 {
        let clean = pass(orbit_field(), STEP_S, TUMBLE, seed, 0.0);
        let dirty = pass(orbit_field(), STEP_S, TUMBLE, seed, 0.01);
        assert!(!dirty.outliers.is_empty());
        let (c, d) = (run(&clean, None), run(&dirty, None));
        // Twice the clean-data error, with the clean 1-sigma as the floor of "the clean error" (a
        // lucky clean estimate can sit arbitrarily close to the truth).
        let clean_b = bias_error(&c, &clean)
            .norm()
            .max(Vector3::from(c.bias_sigma_nt).norm());
        assert!(
            bias_error(&d, &dirty).norm() < 2.0 * clean_b,
            "seed {seed}: {} vs {clean_b}",
            bias_error(&d, &dirty)
        );
        let sigma_m = c.matrix_sigma.iter().fold(0.0f64, |a, b| a.max(*b));
        let clean_m = matrix_error(&c, &clean).abs().max().max(sigma_m);
        assert!(
            matrix_error(&d, &dirty).abs().max() < 2.0 * clean_m,
            "seed {seed}"
        );
        // Outliers whose error projects strongly on the field are flagged; few clean samples are.
        let flagged_true = dirty
            .outliers
            .iter()
            .filter(|k| d.outliers.contains(k))
            .count();
        let false_flags = d.outliers.len() - flagged_true;
        assert!(
            flagged_true * 2 >= dirty.outliers.len(),
            "seed {seed}: {flagged_true} of {}",
            dirty.outliers.len()
        );
        assert!(false_flags <= 2, "seed {seed}: {false_flags} false flags");
    }
}

#[test]
fn stabilised_pass_reports_weak_observability() {
    for seed in 300..303 {
        let p = pass(orbit_field(), STEP_S, STABILISED, seed, 0.0);
        let c = run(&p, None);
        assert_eq!(
            c.status,
            CalibrationStatus::WeaklyObservable,
            "seed {seed}: {c:?}"
        );
        // The field stays near body Z: the weak bias direction lies across it.
        let weak = Vector3::from(c.weakest_direction);
        assert!(weak.z.abs() < 0.3, "seed {seed}: {weak}");
        assert!(
            c.observability.direction_spread[0] < 0.05,
            "{:?}",
            c.observability
        );
        // Not a confident wrong answer: errors within the (large) reported sigmas.
        let db = bias_error(&c, &p);
        for i in 0..3 {
            assert!(
                db[i].abs() < K_SIGMA * c.bias_sigma_nt[i],
                "seed {seed} axis {i}: {db} vs {:?}",
                c.bias_sigma_nt
            );
        }
    }
}

#[test]
fn stabilised_pass_with_a_prior_stays_consistent_with_it() {
    for seed in 400..403 {
        // The prior: the calibration of an earlier tumbling pass of the same sensor.
        let earlier = pass(orbit_field(), STEP_S, TUMBLE, seed, 0.0);
        let previous = run(&earlier, None);
        let prior = MagnetometerPrior::from_calibration(&previous).unwrap();
        let p = support::pass_with_errors(
            orbit_field(),
            STEP_S,
            STABILISED,
            seed + 1000,
            0.0,
            earlier.truth.clone(),
        );
        let c = run(&p, Some(&prior));
        assert!(c.prior_used);
        assert_eq!(c.status, CalibrationStatus::WeaklyObservable);
        for i in 0..3 {
            let combined = (c.bias_sigma_nt[i].powi(2) + previous.bias_sigma_nt[i].powi(2)).sqrt();
            assert!(
                (c.bias_nt[i] - previous.bias_nt[i]).abs() < K_SIGMA * combined,
                "seed {seed} axis {i}"
            );
            assert!(
                c.bias_sigma_nt[i] <= previous.bias_sigma_nt[i] * 1.001,
                "the data can only add information"
            );
            assert!(
                (c.bias_nt[i] - p.truth.bias_nt[i]).abs() < K_SIGMA * c.bias_sigma_nt[i],
                "seed {seed} axis {i}"
            );
        }
        assert!(matrix_error(&c, &p).abs().max() < MATRIX_BUDGET);
    }
}

#[test]
#[ignore = "prints a calibration for inspection"]
fn print_examples() {
    for (name, motion, frac) in [
        ("tumble", TUMBLE, 0.0),
        ("tumble+outliers", TUMBLE, 0.01),
        ("stabilised", STABILISED, 0.0),
    ] {
        let p = pass(orbit_field(), STEP_S, motion, 7, frac);
        let c = run(&p, None);
        eprintln!(
            "{name}: bias err {:?} sigma {:?}\nmatrix err {:.2e}\n{}",
            bias_error(&c, &p).as_slice(),
            c.bias_sigma_nt,
            matrix_error(&c, &p).abs().max(),
            serde_json::to_string(&c).unwrap()
        );
    }
}
