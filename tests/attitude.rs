//! Acceptance of the attitude reconstruction on simulated passes of known truth (issue 5).

use std::path::Path;

use calval::attitude::analysis::{analyse, oscillation_period_s};
use calval::attitude::{
    AttitudeFit, AttitudeInput, AttitudeSample, FitSettings, FitStatus, MagCalibration,
    MotionAnalysis, SunObservation, fit_attitude, refine_fit_same_shape,
};
use calval::environment::EnvironmentModel;
use calval::frames::from_paper_components;
use calval::geomag::IgrfModel;
use calval::orbit::{Orbit, TleFile};
use calval::simulate::scenario::InitialAttitude;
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
/// Issue 5: the motion analysis reports the deviation angle and period of the truth within 10 %.
const MOTION_TOL_REL: f64 = 0.10;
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

/// The scenario with its noise seed and an initial state drawn from the seed within plausible
/// ranges: steady, body Z 2..12 deg from the field, any turn about it, each rate component within
/// +-0.5 deg/s; tumble, any attitude, 60..75 deg/s about Z and 25..40 deg/s across it.
fn varied_scenario(name: &str, seed: u64) -> Scenario {
    use rand::Rng;
    let mut s = scenario(name, seed);
    let mut rng = ChaCha8Rng::seed_from_u64(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15));
    if name.starts_with("steady") {
        s.initial = InitialAttitude::ZFromField {
            offset_rad: rng.random_range(2.0f64..12.0).to_radians(),
            spin_rad: rng.random_range(0.0..std::f64::consts::TAU),
        };
        s.w0_rel_body_rad_s = Vector3::from_fn(|_, _| rng.random_range(-0.5f64..0.5).to_radians());
    } else {
        let q = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        ));
        s.initial = InitialAttitude::Quaternion(q);
        let (across, azimuth) = (
            rng.random_range(25.0f64..40.0),
            rng.random_range(0.0..std::f64::consts::TAU),
        );
        s.w0_rel_body_rad_s = Vector3::new(
            across * azimuth.cos(),
            across * azimuth.sin(),
            rng.random_range(60.0..75.0),
        )
        .map(f64::to_radians);
    }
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

/// Errors of a fit against the truth.
struct Errors {
    /// RMS attitude error, deg.
    attitude_rms_deg: f64,
    /// RMS rate error, deg/s.
    rate_rms_deg_s: f64,
    /// RMS over the samples of the attitude error over its reported 1-sigma.
    normalised_rms: f64,
}

fn errors(fit: &AttitudeFit, pass: &SimulatedPass) -> Errors {
    let s = &pass.truth.samples;
    let n = fit.history.len() as f64;
    let (mut a2, mut w2, mut z2) = (0.0, 0.0, 0.0);
    for (k, h) in fit.history.iter().enumerate() {
        let q_fit = h.q_orb_to_body;
        let q_true = from_paper_components(s.q_orb_to_body[k]);
        let e_deg = q_fit.angle_to(&q_true).to_degrees();
        a2 += e_deg * e_deg;
        z2 += (e_deg / h.sigma_deg).powi(2);
        w2 += (h.w_rel_body_rad_s.map(f64::to_degrees) - Vector3::from(s.w_rel_body_deg_s[k]))
            .norm_squared();
    }
    Errors {
        attitude_rms_deg: (a2 / n).sqrt(),
        rate_rms_deg_s: (w2 / n).sqrt(),
        normalised_rms: (z2 / n).sqrt(),
    }
}

/// The bundled spacecraft, a simulated pass of scenario `name` with `seed` and its fit input (with
/// the Sun directions when `sun`).
fn simulated(name: &str, seed: u64, sun: bool) -> (Spacecraft, SimulatedPass, AttitudeInput) {
    let (sc, scen) = (spacecraft(), scenario(name, seed));
    let pass = simulate(&sc, &scen).unwrap();
    let input = input_of(&sc, &scen, &pass, sun);
    (sc, pass, input)
}

fn run_scenario(scen: &Scenario, sun: bool) -> (AttitudeFit, SimulatedPass, Errors) {
    let sc = spacecraft();
    let pass = simulate(&sc, scen).unwrap();
    let input = input_of(&sc, scen, &pass, sun);
    let cal = imperfect_calibration(&sc, &pass);
    let t = std::time::Instant::now();
    let fit = fit_attitude(&input, &sc, &cal, &FitSettings::default()).unwrap();
    let e = errors(&fit, &pass);
    eprintln!(
        "{} seed {}: {:?}, attitude rms {:.3} deg (sigma mean {:.3} deg, normalised rms {:.2}), rate rms {:.4} deg/s, residual {:.3} deg, chi2 {:.2}, same minimum {}/{}, carried {:?}, {:.2} s",
        scen.name,
        scen.seed,
        fit.status,
        e.attitude_rms_deg,
        fit.statistics.attitude_sigma_mean_deg,
        e.normalised_rms,
        e.rate_rms_deg_s,
        fit.statistics.residual_rms_deg,
        fit.statistics.chi2_reduced,
        fit.search.same_minimum,
        fit.search.refined,
        fit.search.carried_minima,
        t.elapsed().as_secs_f64()
    );
    (fit, pass, e)
}

fn run(name: &str, seed: u64, sun: bool) -> (AttitudeFit, SimulatedPass, Errors) {
    run_scenario(&scenario(name, seed), sun)
}

/// The global start over seeds with varied initial states: how many reached the true minimum, and
/// the normalised attitude errors of those.
fn seeds_campaign(name: &str, seeds: std::ops::Range<u64>, sun: bool) -> (usize, Vec<f64>) {
    let z: Vec<f64> = seeds
        .map(|s| run_scenario(&varied_scenario(name, s), sun).2)
        .filter(|e| e.attitude_rms_deg < TRUE_MINIMUM_DEG)
        .map(|e| e.normalised_rms)
        .collect();
    (z.len(), z)
}

fn quantiles(v: &[f64]) -> (f64, f64) {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    (s[s.len() / 2], s[s.len() - 1])
}

/// The truth's attitude history at the samples of `input`.
fn truth_history(input: &AttitudeInput, pass: &SimulatedPass) -> Vec<AttitudeSample> {
    let s = &pass.truth.samples;
    (0..s.time.len())
        .map(|k| AttitudeSample {
            time: input.times[k],
            q_orb_to_body: from_paper_components(s.q_orb_to_body[k]),
            w_rel_body_rad_s: Vector3::from(s.w_rel_body_deg_s[k]).map(f64::to_radians),
            sigma_deg: 0.0,
        })
        .collect()
}

/// The motion analysis of the truth's history (the same analysis as the fit's).
fn truth_motion(sc: &Spacecraft, scen: &Scenario, pass: &SimulatedPass) -> MotionAnalysis {
    let input = input_of(sc, scen, pass, false);
    analyse(
        &input,
        &truth_history(&input, pass),
        &sc.inertia_body_kg_m2,
        true,
    )
}

/// The analysis without its oscillation period (what the pipeline's refinements compute) is the
/// full analysis but for the period, and `oscillation_period_s` (what completes the fit the pass
/// keeps) gives the full analysis's period to the bit.
#[test]
fn the_oscillation_period_left_out_completes_to_the_full_analysis() {
    let (sc, pass, input) = simulated("steady-2017-10-02", 20171002, false);
    let history = truth_history(&input, &pass);
    let full = analyse(&input, &history, &sc.inertia_body_kg_m2, true);
    let mut without = analyse(&input, &history, &sc.inertia_body_kg_m2, false);
    assert!(full.oscillation_period_s.is_some());
    assert_eq!(without.oscillation_period_s, None);
    without.oscillation_period_s = oscillation_period_s(&input, &history);
    assert_eq!(format!("{without:?}"), format!("{full:?}"));
}

fn assert_within_rel(what: &str, got: f64, truth: f64, tol_rel: f64) {
    assert!(
        (got - truth).abs() <= tol_rel * truth.abs(),
        "{what}: {got} against the truth's {truth}"
    );
}

#[test]
fn steady_two_orbits_with_joint_calibration() {
    let (fit, pass, e) = run("steady-2017-10-02", 20171002, false);
    assert_eq!(fit.status, FitStatus::Converged);
    let truth = truth_motion(
        &spacecraft(),
        &scenario("steady-2017-10-02", 20171002),
        &pass,
    );
    let m = &fit.motion;
    eprintln!("motion: fit {m:?}\n        truth {truth:?}");
    assert_within_rel(
        "Z-field angle max",
        m.z_field_angle_max_deg,
        truth.z_field_angle_max_deg,
        MOTION_TOL_REL,
    );
    assert_within_rel(
        "Z-field angle mean",
        m.z_field_angle_mean_deg,
        truth.z_field_angle_mean_deg,
        MOTION_TOL_REL,
    );
    assert_within_rel(
        "dominant period",
        m.oscillation_period_s.unwrap(),
        truth.oscillation_period_s.unwrap(),
        MOTION_TOL_REL,
    );
    assert_within_rel(
        "mean rate norm",
        m.rate_norm_mean_deg_s,
        truth.rate_norm_mean_deg_s,
        MOTION_TOL_REL,
    );
    assert!(
        m.rate_norm_sigma_deg_s
            .is_some_and(|s| s.is_finite() && s > 0.0)
    );
    assert!(
        e.attitude_rms_deg < STEADY_ATTITUDE_RMS_DEG,
        "attitude rms {} deg",
        e.attitude_rms_deg
    );
    assert!(
        e.rate_rms_deg_s < STEADY_RATE_RMS_DEG_S,
        "rate rms {} deg/s",
        e.rate_rms_deg_s
    );
}

#[test]
fn global_start_finds_the_true_minimum_on_3_seeds_of_the_tumble() {
    assert_eq!(seeds_campaign("fast-tumble-2017-08-19", 1..4, true).0, 3);
}

#[test]
fn global_start_finds_the_true_minimum_on_3_seeds_of_the_steady_pass() {
    assert_eq!(seeds_campaign("steady-2017-10-02", 1..4, false).0, 3);
}

#[test]
#[ignore = "long: 20 seeds of each scenario, about 2.5 minutes in release (136 s measured); cargo test --release --test attitude -- --ignored"]
fn global_start_finds_the_true_minimum_on_19_of_20_seeds() {
    for (name, sun) in [
        ("fast-tumble-2017-08-19", true),
        ("steady-2017-10-02", false),
    ] {
        let (found, z) = seeds_campaign(name, 100..120, sun);
        let (q50, max) = quantiles(&z);
        eprintln!(
            "CAMPAIGN {name}: true minimum on {found} of 20 seeds; normalised attitude error rms q50 {q50:.2}, max {max:.2}"
        );
        assert!(found >= 19, "{name}: {found} of 20");
    }
}

#[test]
fn fast_tumble_with_the_sun_term() {
    let (fit, _, e) = run("fast-tumble-2017-08-19", 20170819, true);
    assert!(fit.statistics.sun_samples > 0);
    assert!(
        e.attitude_rms_deg < TUMBLE_ATTITUDE_RMS_DEG,
        "attitude rms {} deg",
        e.attitude_rms_deg
    );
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

/// A provisional refinement (`FitSettings::covariance` off) reaches the refinement's own minimum
/// to the bit, its attitude history and initial state, with its sigmas unknown (NaN) where the
/// full one has them.
#[test]
fn a_provisional_refinement_has_the_full_ones_minimum_without_its_sigmas() {
    let (sc, pass, input) = simulated("fast-tumble-2017-08-19", 20170819, true);
    let cal = imperfect_calibration(&sc, &pass);
    let settings = FitSettings::default();
    let fit = fit_attitude(&input, &sc, &cal, &settings).unwrap();
    let provisional = FitSettings {
        covariance: false,
        ..settings.clone()
    };
    let full = refine_fit_same_shape(&input, &sc, &cal, &settings, &fit).unwrap();
    let brief = refine_fit_same_shape(&input, &sc, &cal, &provisional, &fit).unwrap();
    assert_eq!(full.history.len(), brief.history.len());
    for (a, b) in full.history.iter().zip(&brief.history) {
        assert_eq!(a.q_orb_to_body, b.q_orb_to_body);
        assert_eq!(a.w_rel_body_rad_s, b.w_rel_body_rad_s);
        assert!(a.sigma_deg.is_finite() && b.sigma_deg.is_nan());
    }
    assert_eq!(full.xi.q_orb_to_body, brief.xi.q_orb_to_body);
    assert_eq!(full.xi.w_rel_body_rad_s, brief.xi.w_rel_body_rad_s);
    assert_eq!(
        full.xi.sun_photodiode_offsets,
        brief.xi.sun_photodiode_offsets
    );
    assert_eq!(full.statistics.iterations, brief.statistics.iterations);
    assert!(full.xi.q_vec_sigma.iter().all(|s| s.is_finite()));
    assert!(brief.xi.q_vec_sigma.iter().all(|s| s.is_nan()));
    assert!(full.motion.rate_norm_sigma_deg_s.is_some());
    assert_eq!(brief.motion.rate_norm_sigma_deg_s, None);
}
