//! Acceptance of the optical calibration on simulated passes of known truth (issue 6): the one-orbit
//! tumbling pass with an eclipse (albedo 0.3), two seeds, the attitude perturbed by about 0.5 deg as a
//! reconstruction would leave it.

use std::path::PathBuf;

use calval::calibrate::optical::albedo_map::ReflectivityMap;
use calval::calibrate::optical::ir::{Detection, IrSettings, detect_crossings, sun_in_view_mask};
use calval::calibrate::optical::sun_projection::projections;
use calval::calibrate::optical::{
    EarthAlbedo, OpticalCalibration, OpticalInputs, OpticalSample, OpticalSettings, PassGeometry,
    calibrate,
};
use calval::environment::EnvironmentModel;
use calval::frames::from_paper_components;
use calval::geomag::IgrfModel;
use calval::orbit::{Orbit, TleFile};
use calval::sensors::albedo::DEFAULT_ALBEDO;
use calval::simulate::{Scenario, SimulatedPass, simulate};
use calval::spacecraft::Spacecraft;
use calval::time::Epoch;
use calval::validate::optical_residuals::{GRAZE_SAMPLES, in_grazes};
use nalgebra::{UnitQuaternion, Vector3};

/// An estimate the calibration must have made.
fn est(x: Option<f64>) -> f64 {
    x.expect("estimated")
}

const SEEDS: [u64; 2] = [20170823, 7];
const I0_TOL_REL: f64 = 0.01; // issue 6: I0 within 1 %
const DARK_TOL_COUNTS: f64 = 2.0; // issue 6: dark level within 2 counts
const GAIN_TOL: f64 = 0.05; // issue 6: albedo gain within 0.05 of truth (1.0: same albedo as the model)
const TRUE_I0_COUNTS: f64 = 1000.0; // calib/tns0-2/spacecraft.toml
const TRUE_DARK_COUNTS: f64 = 20.0;
const UV_ANGLE_RMS_MAX_DEG: f64 = 1.0; // issue 6
const IR_DETECTED_MIN_REL: f64 = 0.98; // issue 6: at least 98 % of true crossings
const IR_FALSE_MAX_REL: f64 = 0.01; // issue 6: at most 1 % false detections
const SAMPLE_PERIOD_S: f64 = 1.0; // 1 Hz telemetry; timing error budget is one period
const ATTITUDE_ERROR_DEG: f64 = 0.5;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

struct Case {
    sc: Spacecraft,
    pass: SimulatedPass,
    samples: Vec<OpticalSample>,
    q_perturbed: Vec<UnitQuaternion<f64>>,
}

impl Case {
    /// The optical calibration's inputs: the pass with the perturbed attitude.
    fn inputs(&self) -> OpticalInputs<'_> {
        OpticalInputs {
            telemetry: &self.pass.telemetry,
            samples: &self.samples,
            q_orb_to_body: &self.q_perturbed,
            spacecraft: &self.sc,
        }
    }
}

fn case(seed: u64, missing_rate: f64) -> Case {
    let scenario =
        Scenario::read(&root().join("fixtures/scenarios/tumble-orbit-2017-08-23.toml")).unwrap();
    case_of(scenario, seed, missing_rate)
}

fn case_of(mut scenario: Scenario, seed: u64, missing_rate: f64) -> Case {
    let sc = Spacecraft::read_toml(&root().join("calib/tns0-2/spacecraft.toml")).unwrap();
    scenario.seed = seed;
    scenario.faults.missing_rate = missing_rate;
    if seed != SEEDS[0] {
        // A second geometry as well as a second noise stream.
        scenario.w0_rel_body_rad_s = Vector3::new(-3.0, 5.0, 4.0) * 1f64.to_radians();
    }
    let pass = simulate(&sc, &scenario).unwrap();
    let tle = TleFile::read(&scenario.tle).unwrap();
    let orbit = Orbit::new(tle.choose_for(&scenario.start).set).unwrap();
    let igrf = IgrfModel::igrf14().unwrap();
    let model = EnvironmentModel::new(&orbit, &igrf);
    let samples = pass
        .telemetry
        .times
        .iter()
        .map(|t| OpticalSample::from(&model.sample(t).unwrap()))
        .collect();
    let q_perturbed = perturbed_attitude(&pass, seed);
    Case {
        sc,
        pass,
        samples,
        q_perturbed,
    }
}

/// The true attitude turned by a slowly varying error of about 0.5 deg (three sinusoids of
/// different periods and phases per seed).
fn perturbed_attitude(pass: &SimulatedPass, seed: u64) -> Vec<UnitQuaternion<f64>> {
    let amp_rad = (ATTITUDE_ERROR_DEG / 3f64.sqrt()).to_radians() * 2f64.sqrt();
    let phase = seed as f64 * 0.37;
    pass.truth
        .samples
        .q_orb_to_body
        .iter()
        .enumerate()
        .map(|(k, l)| {
            let t = k as f64;
            let err = Vector3::new(
                (t / 170.0 + phase).sin(),
                (t / 410.0 + 2.0 * phase).sin(),
                (t / 260.0 + 3.0 * phase).cos(),
            ) * amp_rad;
            UnitQuaternion::from_scaled_axis(err) * from_paper_components(*l)
        })
        .collect()
}

fn run(c: &Case) -> OpticalCalibration {
    let settings = OpticalSettings::default();
    let albedo = EarthAlbedo::uniform(DEFAULT_ALBEDO, settings.albedo_grid).unwrap();
    let inputs = c.inputs();
    calibrate(&inputs, &albedo, &settings).unwrap()
}

#[test]
fn photodiodes_uv_and_sun_direction_on_the_tumbling_orbit() {
    for seed in SEEDS {
        let c = case(seed, 0.01);
        let result = run(&c);
        for pd in &result.photodiodes {
            eprintln!(
                "seed {seed} {}: i0 {:.2} +- {:.2}, dark {:.2} +- {:.2}, gain {:.4} +- {:.4}, rms {:.2} vs {:.2} without albedo; paper i0 {:?} dark {:?}; active {:?}, rejected {}",
                pd.name,
                est(pd.i0),
                est(pd.i0_sigma),
                est(pd.dark),
                est(pd.dark_sigma),
                est(pd.albedo_gain),
                est(pd.albedo_gain_sigma),
                est(pd.residual_rms_counts),
                est(pd.residual_rms_no_albedo_counts),
                pd.paper_i0,
                pd.paper_dark,
                pd.active_constraints,
                pd.samples_rejected
            );
            assert!(pd.status.is_usable(), "{}: {:?}", pd.name, pd.status);
            assert!(((est(pd.i0) - TRUE_I0_COUNTS) / TRUE_I0_COUNTS).abs() < I0_TOL_REL);
            assert!((est(pd.dark) - TRUE_DARK_COUNTS).abs() < DARK_TOL_COUNTS);
            assert!((est(pd.albedo_gain) - 1.0).abs() < GAIN_TOL);
            assert!(est(pd.residual_rms_counts) < est(pd.residual_rms_no_albedo_counts));
            assert!(
                est(pd.i0_sigma) > 0.0
                    && est(pd.dark_sigma) > 0.0
                    && est(pd.albedo_gain_sigma) > 0.0
            );
        }
        let uv = result.uv.as_ref().unwrap();
        eprintln!(
            "seed {seed} uv: i0 {:.2} dark {:.2} angle rms {:.3} deg max {:.3} over {} (rejected {})",
            est(uv.i0),
            est(uv.dark),
            est(uv.angle_residual_rms_deg),
            uv.angle_residual_max_deg,
            uv.angle_samples,
            uv.angle_rejected
        );
        assert!(uv.angle_samples > 100);
        assert!(est(uv.angle_residual_rms_deg) < UV_ANGLE_RMS_MAX_DEG);
        assert!(((est(uv.i0) - TRUE_I0_COUNTS) / TRUE_I0_COUNTS).abs() < I0_TOL_REL);
        check_sun_directions(&c, &result);
    }
}

/// The Sun directions agree with the truth within their stated sigmas (chi-square sense).
fn check_sun_directions(c: &Case, result: &OpticalCalibration) {
    let sun = &result.sun_direction;
    let mut errors_deg = vec![];
    let mut within_3_sigma = 0;
    for o in &sun.observations {
        let t = c.pass.truth.samples.sun_body_unit[o.index];
        let truth = Vector3::new(t[0], t[1], t[2]);
        let err = o.sun_body_unit.angle(&truth);
        errors_deg.push(err.to_degrees());
        within_3_sigma += usize::from(err < 3.0 * o.sigma_rad);
        if err > 3.0 * o.sigma_rad && std::env::var("SUN_DEBUG").is_ok() {
            eprintln!(
                "k {} used {} err {:.2} sigma {:.2} truth {:?} est {:?}",
                o.index,
                o.sensors_used,
                err.to_degrees(),
                o.sigma_rad.to_degrees(),
                truth.as_slice(),
                o.sun_body_unit.as_slice()
            );
        }
    }
    errors_deg.sort_by(f64::total_cmp);
    let n = errors_deg.len();
    eprintln!(
        "sun direction: {n} of {} lit samples (unseen {}, underdetermined {}, ambiguous {}); error q50 {:.2} q99 {:.2} deg; {} within 3 sigma",
        sun.lit_samples,
        sun.unseen,
        sun.underdetermined,
        sun.ambiguous,
        errors_deg[n / 2],
        errors_deg[n * 99 / 100],
        within_3_sigma
    );
    assert!(n > 100);
    assert!(within_3_sigma as f64 > 0.95 * n as f64);
    // Photodiode by photodiode: the projections agree with the true Sun within their sigmas.
    let geometry = PassGeometry::new(
        &c.samples,
        &c.q_perturbed,
        &c.sc.photodiodes,
        &EarthAlbedo::uniform(DEFAULT_ALBEDO, Default::default()).unwrap(),
    )
    .unwrap();
    let proj = projections(
        &c.pass.telemetry.photodiodes,
        &c.sc.photodiodes,
        &result.photodiodes,
        &geometry,
        &Default::default(),
    );
    let truth_of = |k: usize| {
        let t = c.pass.truth.samples.sun_body_unit[k];
        Vector3::new(t[0], t[1], t[2])
    };
    // Every unlit photodiode's bound holds at the true Sun (its cone edge margin left out).
    let unlit: Vec<_> = proj.iter().filter(|p| !p.lit).collect();
    let held = unlit
        .iter()
        .filter(|p| p.normal_body.dot(&truth_of(p.index)) <= p.cos_half_angle)
        .count();
    eprintln!("bounds: {held} of {} hold at the true Sun", unlit.len());
    assert!(unlit.len() > 1000 && held == unlit.len());
    let proj: Vec<_> = proj.into_iter().filter(|p| p.lit).collect();
    let within = proj
        .iter()
        .filter(|p| {
            let t = c.pass.truth.samples.sun_body_unit[p.index];
            (p.normal_body.dot(&Vector3::new(t[0], t[1], t[2])) - p.projection).abs()
                < 3.0 * p.sigma
        })
        .count();
    eprintln!("projections: {} of {} within 3 sigma", within, proj.len());
    assert!(proj.len() > 1000 && within as f64 > 0.95 * proj.len() as f64);
}

/// The crossings of `events` that are not in a graze ([`in_grazes`], the validation's definition).
fn without_grazes<K: PartialEq + Copy>(events: &[(Epoch, K)], window_s: f64) -> Vec<(Epoch, K)> {
    let grazes = in_grazes(events, window_s);
    events
        .iter()
        .zip(grazes)
        .filter(|(_, g)| !g)
        .map(|(e, _)| *e)
        .collect()
}

fn truth_crossings(pass: &SimulatedPass) -> Vec<(Epoch, &'static str)> {
    pass.truth
        .ir_crossings
        .iter()
        .map(|c| (Epoch::parse_iso8601(&c.time).unwrap(), c.kind))
        .collect()
}

/// Detection as the calibration runs it: Sun spikes masked with the (perturbed) attitude.
fn detect(c: &Case) -> Detection {
    let settings = IrSettings::default();
    let albedo = EarthAlbedo::uniform(DEFAULT_ALBEDO, Default::default()).unwrap();
    let geometry = PassGeometry::new(&c.samples, &c.q_perturbed, &[], &albedo).unwrap();
    let ir = c.sc.ir.as_ref().unwrap();
    let mask = sun_in_view_mask(ir, &geometry, settings.sun_mask_margin_rad.unwrap());
    detect_crossings(
        &c.pass.telemetry.times,
        &c.pass.telemetry.ir,
        Some(&mask),
        &settings,
    )
    .unwrap()
}

#[test]
fn ir_crossings_detected_with_missing_samples() {
    for (seed, missing) in [(SEEDS[0], 0.0), (SEEDS[0], 0.02), (SEEDS[1], 0.02)] {
        let c = case(seed, missing);
        let all = truth_crossings(&c.pass);
        // an entry and an exit closer than GRAZE_SAMPLES periods graze the limb below the
        // sensor's resolution: the validation's miss rate leaves them out, and so does the count
        // here (they stay rare: asserted)
        let truth = without_grazes(&all, GRAZE_SAMPLES * SAMPLE_PERIOD_S);
        assert!(
            all.len() - truth.len() <= all.len() / 20,
            "{} grazes",
            all.len() - truth.len()
        );
        let detection = detect(&c);
        let error_s = |(t, kind): &(Epoch, &str)| {
            detection
                .crossings
                .iter()
                .filter(|d| format!("{:?}", d.kind).to_lowercase() == *kind)
                .map(|d| d.time.seconds_since(t).abs())
                .fold(f64::INFINITY, f64::min)
        };
        let errors: Vec<f64> = truth
            .iter()
            .map(error_s)
            .filter(|e| *e < SAMPLE_PERIOD_S)
            .collect();
        let (found, worst_s) = (errors.len(), errors.iter().copied().fold(0.0, f64::max));
        // a detection of a graze is no false one
        let found_all = all.iter().filter(|c| error_s(c) < SAMPLE_PERIOD_S).count();
        let false_count = detection.crossings.len().saturating_sub(found_all);
        eprintln!(
            "seed {seed} missing {missing}: {} true ({} in grazes), {found} of the rest found, {} detected, worst {worst_s:.3} s",
            all.len(),
            all.len() - truth.len(),
            detection.crossings.len()
        );
        assert!(truth.len() > 50);
        assert!(found as f64 >= IR_DETECTED_MIN_REL * truth.len() as f64);
        assert!(false_count as f64 <= IR_FALSE_MAX_REL * truth.len() as f64);
        // Against the prediction from the perturbed attitude, through the full calibration.
        let ir = run(&c).ir.unwrap();
        eprintln!(
            "  report: detected {} predicted {} matched {} missed {} false {} rms {:.3} s max {:.3} s, {} in eclipse",
            ir.detected,
            ir.predicted,
            ir.matched,
            ir.missed,
            ir.false_detections,
            est(ir.residual_rms_s),
            ir.residual_max_abs_s,
            ir.matched_in_eclipse
        );
        // the predictions missed in grazes, by the validation's definition, are not expected
        let mut missed: Vec<_> = ir
            .missed_predictions
            .iter()
            .map(|m| (m.time, m.kind))
            .collect();
        missed.sort_by_key(|m| m.0);
        let grazes = missed.len() - without_grazes(&missed, GRAZE_SAMPLES * SAMPLE_PERIOD_S).len();
        assert!(ir.matched as f64 >= IR_DETECTED_MIN_REL * (ir.predicted - grazes) as f64);
        // Grazing crossings are slow, so a 0.5 deg attitude error moves a few predictions by more
        // than a period; the detection itself is timed against the truth above.
        assert!(est(ir.residual_rms_s) < 0.5 * SAMPLE_PERIOD_S);
        assert!(ir.matched_in_eclipse > 0);
    }
}

/// The gain scales with the Earth's brightness against the model, and a reflectivity map (the
/// Earth-fixed path, read from a file) of the same uniform albedo gives the same gain as the sphere.
#[test]
fn albedo_gain_follows_the_earth_and_the_map_path_agrees() {
    let sc = Spacecraft::read_toml(&root().join("calib/tns0-2/spacecraft.toml")).unwrap();
    let mut c = case(SEEDS[0], 0.01);
    let mut scenario =
        Scenario::read(&root().join("fixtures/scenarios/tumble-orbit-2017-08-23.toml")).unwrap();
    scenario.albedo = 0.15;
    c.pass = simulate(&sc, &scenario).unwrap();
    for pd in &run(&c).photodiodes {
        assert!(
            (est(pd.albedo_gain) - 0.5).abs() < GAIN_TOL,
            "{}: {}",
            pd.name,
            est(pd.albedo_gain)
        );
    }
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("map.csv");
    let row = vec!["0.15"; 36].join(",");
    let text = format!(
        "# uniform test map\nlat_step_deg=10,lon_step_deg=10\n{}",
        format!("{row}\n").repeat(18)
    );
    std::fs::write(&path, text).unwrap();
    let map = ReflectivityMap::read(&path).unwrap();
    let settings = OpticalSettings::default();
    let albedo = EarthAlbedo::map(map, settings.albedo_grid).unwrap();
    let inputs = c.inputs();
    for pd in &calibrate(&inputs, &albedo, &settings).unwrap().photodiodes {
        assert!(
            (est(pd.albedo_gain) - 1.0).abs() < GAIN_TOL,
            "{}: {}",
            pd.name,
            est(pd.albedo_gain)
        );
        assert!(((est(pd.i0) - TRUE_I0_COUNTS) / TRUE_I0_COUNTS).abs() < I0_TOL_REL);
    }
}

/// Every bundled scenario calibrates without error (short passes without eclipse, 10 Hz, a steady
/// magnetic orientation where some photodiodes rarely see the Sun): statuses, not failures.
#[test]
fn every_bundled_pass_calibrates() {
    let sc = Spacecraft::read_toml(&root().join("calib/tns0-2/spacecraft.toml")).unwrap();
    for name in [
        "fast-tumble-2017-08-19",
        "rotation-y-2017-08-28",
        "settling-2017-09-24",
    ] {
        let scenario =
            Scenario::read(&root().join(format!("fixtures/scenarios/{name}.toml"))).unwrap();
        let pass = simulate(&sc, &scenario).unwrap();
        let tle = TleFile::read(&scenario.tle).unwrap();
        let orbit = Orbit::new(tle.choose_for(&scenario.start).set).unwrap();
        let igrf = IgrfModel::igrf14().unwrap();
        let model = EnvironmentModel::new(&orbit, &igrf);
        let samples: Vec<OpticalSample> = pass
            .telemetry
            .times
            .iter()
            .map(|t| OpticalSample::from(&model.sample(t).unwrap()))
            .collect();
        let q_perturbed = perturbed_attitude(&pass, 1);
        let c = Case {
            sc: sc.clone(),
            pass,
            samples,
            q_perturbed,
        };
        let result = run(&c);
        let json: serde_json::Value = serde_json::from_str(&result.to_json()).unwrap();
        assert_eq!(json["photodiodes"].as_array().unwrap().len(), 6);
        let ir = result.ir.as_ref().unwrap();
        // Every detection is a real crossing (a 1 s graze of the settling pass is too shallow to see).
        assert_eq!(ir.false_detections, 0, "{name}");
        assert!(
            result.photodiodes.iter().any(|p| p.status.is_usable()),
            "{name}"
        );
        eprintln!(
            "{name}: statuses {:?}; i0 {:?}; uv rms {:.2?} deg; ir detected {} predicted {} matched {} rms {:.3?} s",
            result
                .photodiodes
                .iter()
                .map(|p| p.status)
                .collect::<Vec<_>>(),
            result
                .photodiodes
                .iter()
                .map(|p| p.i0.map(f64::round))
                .collect::<Vec<_>>(),
            result.uv.as_ref().unwrap().angle_residual_rms_deg,
            ir.detected,
            ir.predicted,
            ir.matched,
            ir.residual_rms_s
        );
    }
}

/// Telemetry glitches (1 % of the photodiode samples 300 counts high) are dropped as outliers and
/// leave the calibration within its budgets.
#[test]
fn photodiode_outliers_are_rejected() {
    let mut c = case(SEEDS[0], 0.01);
    let mut corrupted = 0;
    for (k, row) in c.pass.telemetry.photodiodes.iter_mut().enumerate() {
        for (p, cell) in row.iter_mut().enumerate() {
            if (k * 7 + p * 13) % 100 == 0
                && let Some(v) = cell
            {
                *v += 300.0;
                corrupted += 1;
            }
        }
    }
    let result = run(&c);
    for pd in &result.photodiodes {
        assert!(
            ((est(pd.i0) - TRUE_I0_COUNTS) / TRUE_I0_COUNTS).abs() < I0_TOL_REL,
            "{}",
            est(pd.i0)
        );
        assert!(
            (est(pd.dark) - TRUE_DARK_COUNTS).abs() < DARK_TOL_COUNTS,
            "{}",
            est(pd.dark)
        );
        assert!(
            (est(pd.albedo_gain) - 1.0).abs() < GAIN_TOL,
            "{}",
            est(pd.albedo_gain)
        );
    }
    let rejected: usize = result.photodiodes.iter().map(|p| p.samples_rejected).sum();
    // The glitches in the fitted samples are all caught (a few near the cone edge are not fitted).
    assert!(
        rejected as f64 >= 0.9 * corrupted as f64 && rejected < corrupted + 20,
        "{rejected} of {corrupted}"
    );
}

/// At 2 Hz the detection is still timed within one (shorter) period, and the atmosphere height of
/// the prediction is the one configured: predicting the limb at the surface instead of 40 km up makes
/// entering crossings come out early and leaving ones late against the predictions.
#[test]
fn ir_at_2_hz_and_the_atmosphere_height_of_the_prediction() {
    let mut scenario =
        Scenario::read(&root().join("fixtures/scenarios/tumble-orbit-2017-08-23.toml")).unwrap();
    scenario.sample_rate_hz = 2.0;
    scenario.duration_s = 2400.0;
    let c = case_of(scenario, SEEDS[1], 0.02);
    let truth = truth_crossings(&c.pass);
    let detection = detect(&c);
    let period_s = 0.5;
    let found = truth
        .iter()
        .filter(|(t, kind)| {
            detection.crossings.iter().any(|d| {
                format!("{:?}", d.kind).to_lowercase() == *kind
                    && d.time.seconds_since(t).abs() < period_s
            })
        })
        .count();
    assert!(
        truth.len() > 20 && found as f64 >= IR_DETECTED_MIN_REL * truth.len() as f64,
        "{found} of {}",
        truth.len()
    );
    let mut settings = OpticalSettings::default();
    let albedo = EarthAlbedo::uniform(DEFAULT_ALBEDO, settings.albedo_grid).unwrap();
    let inputs = c.inputs();
    settings.ir.atmosphere_height_km = Some(0.0);
    let ir = calibrate(&inputs, &albedo, &settings).unwrap().ir.unwrap();
    assert!((ir.atmosphere_height_km).abs() < 1e-12);
    let mean = |kind: calval::sensors::ir::CrossingKind| {
        let r: Vec<f64> = ir
            .crossings
            .iter()
            .filter(|x| x.kind == kind)
            .filter_map(|x| x.residual_s)
            .collect();
        r.iter().sum::<f64>() / r.len() as f64
    };
    let (entering_s, leaving_s) = (
        mean(calval::sensors::ir::CrossingKind::Entering),
        mean(calval::sensors::ir::CrossingKind::Leaving),
    );
    assert!(
        entering_s < -0.05 && leaving_s > 0.05,
        "{entering_s} {leaving_s}"
    );
}
