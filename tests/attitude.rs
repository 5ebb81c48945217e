//! Acceptance of the attitude reconstruction on simulated passes of known truth (issue 5).

use std::path::Path;

use calval::attitude::{
    AttitudeFit, AttitudeInput, FitSettings, FitStatus, MagCalibration, SunObservation,
    fit_attitude,
};
use calval::environment::EnvironmentModel;
use calval::frames::from_paper_components;
use calval::geomag::IgrfModel;
use calval::orbit::{Orbit, TleFile};
use calval::simulate::{Scenario, SimulatedPass, simulate};
use calval::spacecraft::Spacecraft;
use nalgebra::{Matrix3, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// Issue 5 budgets.
const STEADY_ATTITUDE_RMS_DEG: f64 = 1.0;
const STEADY_RATE_RMS_DEG_S: f64 = 0.05;
const TUMBLE_ATTITUDE_RMS_DEG: f64 = 2.0;
/// The true minimum: within this of the truth at every sample (rms), deg.
const TRUE_MINIMUM_DEG: f64 = 3.0;
/// 100 nT on a 25 000..50 000 nT field: 0.16..0.32 deg of direction noise (rms over 2 axes).
const TRUTH_RESIDUAL_DEG: f64 = 0.35;
/// Sun direction noise of the test's stand-in Sun sensor, deg (1 sigma per axis).
const SUN_SIGMA_DEG: f64 = 1.0;
/// Deliberate bias error of the initial calibration, nT per axis.
const BIAS_ERROR_NT: f64 = 300.0;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn spacecraft() -> Spacecraft {
    Spacecraft::read_toml(&root().join("calib/tns0-2/spacecraft.toml")).unwrap()
}

fn scenario(name: &str, seed: u64) -> Scenario {
    let mut s = Scenario::read(&root().join(format!("fixtures/scenarios/{name}.toml"))).unwrap();
    s.seed = seed;
    s
}

fn input_of(sc: &Spacecraft, scen: &Scenario, pass: &SimulatedPass, sun: bool) -> AttitudeInput {
    let tle = TleFile::read(&scen.tle).unwrap();
    let orbit = Orbit::new(tle.choose_for(&scen.start).set).unwrap();
    let igrf = IgrfModel::igrf14().unwrap();
    let model = EnvironmentModel::new(&orbit, &igrf);
    let mut input = AttitudeInput::from_telemetry(&model, &pass.telemetry).unwrap();
    if sun {
        let mut rng = ChaCha8Rng::seed_from_u64(scen.seed ^ 0x5u64);
        let noise = Normal::new(0.0, SUN_SIGMA_DEG.to_radians()).unwrap();
        let s = &pass.truth.samples;
        input.sun_body = (0..s.time.len())
            .map(|k| {
                (s.illum[k] > 0.99).then(|| {
                    let v = Vector3::from(s.sun_body_unit[k])
                        + Vector3::from_fn(|_, _| noise.sample(&mut rng));
                    SunObservation {
                        sun_body_unit: v.normalize(),
                        sigma_rad: SUN_SIGMA_DEG.to_radians(),
                    }
                })
            })
            .collect();
    }
    let _ = sc;
    input
}

/// Initial calibration: the true bias plus an error, identity matrix.
fn imperfect_calibration(sc: &Spacecraft, pass: &SimulatedPass) -> MagCalibration {
    let b = pass.truth.magnetometer.bias_nt;
    MagCalibration {
        matrix: Matrix3::identity(),
        bias_nt: Vector3::new(
            b[0] + BIAS_ERROR_NT,
            b[1] - BIAS_ERROR_NT,
            b[2] + BIAS_ERROR_NT,
        ),
        dcm_body_to_mag: sc.magnetometer.dcm_body_to_mag,
        noise_sigma_nt: sc.magnetometer.noise_sigma_nt,
    }
}

/// RMS attitude error (deg) and rate error (deg/s) against the truth.
fn errors(fit: &AttitudeFit, pass: &SimulatedPass) -> (f64, f64) {
    let s = &pass.truth.samples;
    let n = fit.history.len();
    let (mut a2, mut w2) = (0.0, 0.0);
    for (k, h) in fit.history.iter().enumerate() {
        let q_fit = from_paper_components(h.q_orb_to_body);
        let q_true = from_paper_components(s.q_orb_to_body[k]);
        a2 += q_fit.angle_to(&q_true).to_degrees().powi(2);
        w2 += (Vector3::from(h.w_rel_body_deg_s) - Vector3::from(s.w_rel_body_deg_s[k]))
            .norm_squared();
    }
    ((a2 / n as f64).sqrt(), (w2 / n as f64).sqrt())
}

fn run(name: &str, seed: u64, sun: bool) -> (AttitudeFit, SimulatedPass, f64, f64) {
    let sc = spacecraft();
    let scen = scenario(name, seed);
    let pass = simulate(&sc, &scen).unwrap();
    let input = input_of(&sc, &scen, &pass, sun);
    let cal = imperfect_calibration(&sc, &pass);
    let t = std::time::Instant::now();
    let fit = fit_attitude(&input, &sc, &cal, &FitSettings::default()).unwrap();
    let (a, w) = errors(&fit, &pass);
    eprintln!(
        "  sigma mean {:.3} deg, iterations {}, calibration {:?}, truth bias {:?}, ratio {:?}",
        fit.statistics.attitude_sigma_mean_deg,
        fit.statistics.iterations,
        fit.calibration.as_ref().map(|c| c.bias_nt),
        pass.truth.magnetometer.bias_nt,
        fit.search.second_cost_ratio
    );
    eprintln!(
        "{name} seed {seed}: {:?}, attitude rms {a:.3} deg, rate rms {w:.4} deg/s, residual {:.3} deg, chi2 {:.2}, same minimum {}/{}, {:.2} s",
        fit.status,
        fit.statistics.residual_rms_deg,
        fit.statistics.chi2_reduced,
        fit.search.same_minimum,
        fit.search.refined,
        t.elapsed().as_secs_f64()
    );
    (fit, pass, a, w)
}

#[test]
fn steady_two_orbits_with_joint_calibration() {
    let (fit, _, a, w) = run("steady-2017-10-02", 20171002, false);
    assert_eq!(fit.status, FitStatus::Converged);
    assert!(a < STEADY_ATTITUDE_RMS_DEG, "attitude rms {a} deg");
    assert!(w < STEADY_RATE_RMS_DEG_S, "rate rms {w} deg/s");
}

/// The global start over seeds (issue 5: at least 19 of 20); the normal suite runs 3 seeds.
fn seeds_campaign(name: &str, seeds: std::ops::Range<u64>, sun: bool) -> usize {
    seeds
        .filter(|&s| run(name, s, sun).2 < TRUE_MINIMUM_DEG)
        .count()
}

#[test]
fn global_start_finds_the_true_minimum_on_3_seeds_of_the_tumble() {
    assert_eq!(seeds_campaign("fast-tumble-2017-08-19", 1..4, true), 3);
}

#[test]
#[ignore = "long: 20 seeds of each scenario, several minutes"]
fn global_start_finds_the_true_minimum_on_19_of_20_seeds() {
    assert!(seeds_campaign("fast-tumble-2017-08-19", 100..120, true) >= 19);
    assert!(seeds_campaign("steady-2017-10-02", 100..120, false) >= 19);
}

#[test]
fn fast_tumble_with_the_sun_term() {
    let (fit, _, a, _) = run("fast-tumble-2017-08-19", 20170819, true);
    assert!(fit.statistics.sun_samples > 0);
    assert!(a < TUMBLE_ATTITUDE_RMS_DEG, "attitude rms {a} deg");
}

#[test]
fn the_true_state_fits_within_the_noise() {
    for name in ["steady-2017-10-02", "fast-tumble-2017-08-19"] {
        let sc = spacecraft();
        let scen = scenario(
            name,
            if name.starts_with('s') {
                20171002
            } else {
                20170819
            },
        );
        let pass = simulate(&sc, &scen).unwrap();
        let input = input_of(&sc, &scen, &pass, false);
        let m = pass.truth.magnetometer.matrix;
        let cal = MagCalibration {
            matrix: Matrix3::from_fn(|r, c| m[r][c]),
            bias_nt: Vector3::from(pass.truth.magnetometer.bias_nt),
            dcm_body_to_mag: sc.magnetometer.dcm_body_to_mag,
            noise_sigma_nt: 100.0,
        };
        let q0 = from_paper_components(pass.truth.samples.q_orb_to_body[0]);
        let w0 = Vector3::from(pass.truth.samples.w_rel_body_deg_s[0]).map(f64::to_radians);
        let r = calval::attitude::residual_rms_deg_at(
            &input,
            &sc,
            &cal,
            &FitSettings::default(),
            &q0,
            &w0,
        )
        .unwrap();
        assert!(r < TRUTH_RESIDUAL_DEG, "{name}: {r} deg");
    }
}
