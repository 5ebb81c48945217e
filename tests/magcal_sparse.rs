//! Pooled magnetometer calibration from sparse housekeeping frames (issue 15, item 3): 30 ground
//! passes of 5-15 frames at 42 s spacing over 5 days, a magnetometer read in raw counts of about
//! 90 nT with offsets of thousands of counts, per-axis scale errors and about 1 deg of axis
//! non-orthogonality, and no nominal scale in the spacecraft file. Each pass is simulated with the
//! full dynamics from its own attitude, written as telemetry and read back as `calval magcal`
//! reads it; the passes are then calibrated together.
//!
//! - Spread geometry (passes at random times, tumbling): the pooled calibration recovers the bias
//!   and the matrix within 3 sigma, and its sigmas are honest over the seeds (the RMS of the
//!   normalised errors near 1).
//! - Poor geometry (every frame over one ground station, the spacecraft settled along the field by
//!   its magnet): the calibration says `weakly_observable` and names the weak parameters.
//!
//! The 20 seeds take about 3 s (`CALVAL_SPARSE_SEEDS=N` runs another number, `-- --nocapture`
//! prints each seed).

mod common;

use std::path::{Path, PathBuf};

use calval::calibrate::magnetometer::{CalibrationStatus, MagnetometerCalibration};
use calval::io::telemetry::OpticalColumns;
use calval::orbit::{Orbit, TleFile};
use calval::pipeline::{LoadOptions, PassContext, calibrate_pooled};
use calval::simulate::{Scenario, simulate};
use calval::spacecraft::Spacecraft;
use calval::time::Epoch;
use nalgebra::{Matrix3, SymmetricEigen, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const PASSES: usize = 30;
const FRAMES: std::ops::RangeInclusive<usize> = 5..=15;
const SPACING_S: f64 = 42.0;
const SPAN_S: f64 = 5.0 * 86_400.0;
const START: &str = "2017-09-01T00:00:00Z";
const TRUE_NT_PER_COUNT: f64 = 90.0;
/// Beyond 3 sigma: an honest Gaussian sigma leaves 0.27 % of the errors there (0.5 of the 180
/// of 20 seeds); more than this many in a campaign is a failure.
const SIGMAS: f64 = 3.0;
/// RMS of the normalised errors over a campaign: 1 for honest sigmas; outside these bounds the
/// sigmas are optimistic or pessimistic by more than 35 % (chi2 of 180 values: +-11 % at 2 sigma).
const Z_RMS_BOUNDS: (f64, f64) = (0.65, 1.35);
/// The ground station of the poor geometry, and the ground distance within which it sees the
/// spacecraft (ISS altitude, about 10 deg elevation).
const STATION_LAT_LON_DEG: (f64, f64) = (50.0, 10.0);
const STATION_RANGE_KM: f64 = 1_500.0;

#[derive(Clone, Copy, PartialEq, Debug)]
enum Geometry {
    /// Passes at random times over the 5 days, each tumbling from its own attitude.
    Spread,
    /// Every frame over one station, the spacecraft near its field-aligned equilibrium.
    OneStation,
}

fn seeds() -> u64 {
    std::env::var("CALVAL_SPARSE_SEEDS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(20)
}

/// The bundled spacecraft with its magnetometer declared in counts of an unknown scale.
fn counts_spacecraft(dir: &Path) -> PathBuf {
    let root = common::pass::root();
    let text = std::fs::read_to_string(root.join("calib/tns0-2/spacecraft.toml")).unwrap();
    let tle = root.join("fixtures/tle/iss-2017.tle");
    let text = text.replace(
        "tle = \"../../fixtures/tle/iss-2017.tle\"",
        &format!("tle = {:?}", tle.display().to_string()),
    );
    let path = dir.join("spacecraft.toml");
    std::fs::write(
        &path,
        format!("{text}\n[telemetry]\nmag_unit = \"counts\"\n"),
    )
    .unwrap();
    path
}

/// The true magnetometer of a seed: bias (nT), scale errors, non-orthogonality (deg).
struct TrueMagnetometer {
    bias_nt: [f64; 3],
    scale: [f64; 3],
    nonorthogonality_deg: [f64; 3],
}

fn true_magnetometer(rng: &mut ChaCha8Rng) -> TrueMagnetometer {
    let offset = |rng: &mut ChaCha8Rng| {
        let counts = rng.random_range(1_000.0..4_000.0) * if rng.random() { 1.0 } else { -1.0 };
        counts * TRUE_NT_PER_COUNT
    };
    TrueMagnetometer {
        bias_nt: [offset(rng), offset(rng), offset(rng)],
        scale: [(); 3].map(|()| rng.random_range(-0.02..0.02)),
        nonorthogonality_deg: [(); 3].map(|()| rng.random_range(-1.0..1.0)),
    }
}

/// Seconds after [`START`] of the passes' first frames, and their frame counts.
fn schedule(geometry: Geometry, rng: &mut ChaCha8Rng, tle: &Path) -> Vec<(f64, usize)> {
    let start = Epoch::parse_iso8601(START).unwrap();
    match geometry {
        Geometry::Spread => {
            let mut passes: Vec<(f64, usize)> = (0..PASSES)
                .map(|_| {
                    let t = rng.random_range(0.0..SPAN_S - 900.0);
                    (
                        (t / SPACING_S).round() * SPACING_S,
                        rng.random_range(FRAMES),
                    )
                })
                .collect();
            passes.sort_by(|a, b| a.0.total_cmp(&b.0));
            passes
        }
        Geometry::OneStation => {
            let file = TleFile::read(tle).unwrap();
            let orbit = Orbit::new(file.choose_for(&start).set).unwrap();
            let station = Vector3::new(
                STATION_LAT_LON_DEG.0.to_radians().cos() * STATION_LAT_LON_DEG.1.to_radians().cos(),
                STATION_LAT_LON_DEG.0.to_radians().cos() * STATION_LAT_LON_DEG.1.to_radians().sin(),
                STATION_LAT_LON_DEG.0.to_radians().sin(),
            );
            let visible = |t: f64| {
                let g = orbit
                    .state_at(&start.add_seconds(t).unwrap())
                    .unwrap()
                    .geodetic();
                let u = Vector3::new(
                    g.lat_gd_rad.cos() * g.lon_rad.cos(),
                    g.lat_gd_rad.cos() * g.lon_rad.sin(),
                    g.lat_gd_rad.sin(),
                );
                u.angle(&station) * 6_371.0 < STATION_RANGE_KM
            };
            let mut passes = vec![];
            let mut t = 0.0;
            while t < SPAN_S && passes.len() < PASSES {
                if visible(t) {
                    let mut n = 1;
                    while n < *FRAMES.end() && visible(t + n as f64 * SPACING_S) {
                        n += 1;
                    }
                    passes.push((t, n.max(*FRAMES.start())));
                    t += 3_600.0;
                } else {
                    t += SPACING_S;
                }
            }
            passes
        }
    }
}

/// One pass's scenario file.
fn scenario_text(
    tle: &Path,
    t0_s: f64,
    frames: usize,
    seed: u64,
    geometry: Geometry,
    mag: &TrueMagnetometer,
    rng: &mut ChaCha8Rng,
) -> String {
    let start = Epoch::parse_iso8601(START)
        .unwrap()
        .add_seconds(t0_s)
        .unwrap();
    let initial = match geometry {
        Geometry::Spread => {
            let q = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            ));
            let w: [f64; 3] = [(); 3].map(|()| rng.random_range(-6.0..6.0));
            format!(
                "q_orb_to_body = [{}, {}, {}, {}]\nw_rel_body_deg_s = {w:?}",
                q.i, q.j, q.k, q.w
            )
        }
        Geometry::OneStation => {
            "z_from_field_deg = 2.0\nw_rel_body_deg_s = [0.0, 0.0, 0.3]".to_owned()
        }
    };
    format!(
        "name = \"sparse\"\ntle = {:?}\nstart = \"{}\"\nduration_s = {}\nsample_rate_hz = {}\nseed = {seed}\n\n[initial]\n{initial}\n\n[magnetometer]\nbias_nt = {:?}\nscale = {:?}\nnonorthogonality_deg = {:?}\nnt_per_count = {TRUE_NT_PER_COUNT}\n",
        tle.display().to_string(),
        start.to_iso8601_ms(),
        (frames - 1) as f64 * SPACING_S,
        1.0 / SPACING_S,
        mag.bias_nt,
        mag.scale,
        mag.nonorthogonality_deg,
    )
}

/// The pooled calibration of one seed's passes, and the truth in counts: bias and symmetric matrix.
fn campaign(
    seed: u64,
    geometry: Geometry,
) -> (MagnetometerCalibration, Vector3<f64>, Matrix3<f64>) {
    let dir = tempfile::tempdir().unwrap();
    let sc_path = counts_spacecraft(dir.path());
    let sc = Spacecraft::read_toml(&sc_path).unwrap();
    let tle = common::pass::root().join("fixtures/tle/iss-2017.tle");
    let mut rng = ChaCha8Rng::seed_from_u64(0x5eed_0015 ^ seed);
    let mag = true_magnetometer(&mut rng);
    let options = LoadOptions {
        optical_columns: OpticalColumns::Optional,
        ..LoadOptions::default()
    };
    let mut truth = None;
    let mut passes = vec![];
    for (k, (t0, frames)) in schedule(geometry, &mut rng, &tle).into_iter().enumerate() {
        let text = scenario_text(
            &tle,
            t0,
            frames,
            seed * 1000 + k as u64,
            geometry,
            &mag,
            &mut rng,
        );
        let scenario = Scenario::from_toml_str(&text, &dir.path().join("scenario.toml")).unwrap();
        let pass = simulate(&sc, &scenario).unwrap();
        let out = dir.path().join(format!("pass{k:02}"));
        pass.write(&out, &sc).unwrap();
        truth.get_or_insert(pass.truth.magnetometer);
        passes.push(
            PassContext::load_with(&sc_path, &out.join("telemetry.csv"), Some(&tle), &options)
                .unwrap(),
        );
    }
    let cal = calibrate_pooled(&mut passes, None).unwrap();
    let truth = truth.unwrap();
    // Magnitudes observe the symmetric part S = (M M^T)^(1/2); in counts, M / 90 and b / 90.
    let m = Matrix3::from_fn(|r, c| truth.matrix[r][c]) / TRUE_NT_PER_COUNT;
    let eig = SymmetricEigen::new(m * m.transpose());
    let s = eig.eigenvectors
        * Matrix3::from_diagonal(&eig.eigenvalues.map(f64::sqrt))
        * eig.eigenvectors.transpose();
    (cal, Vector3::from(truth.bias_nt) / TRUE_NT_PER_COUNT, s)
}

/// The normalised errors of bias and matrix (upper triangle), (estimate - truth) / sigma.
fn normalised_errors(
    cal: &MagnetometerCalibration,
    b: &Vector3<f64>,
    s: &Matrix3<f64>,
) -> Vec<f64> {
    let mut z: Vec<f64> = (0..3)
        .map(|i| (cal.bias_nt[i] - b[i]) / cal.bias_sigma_nt[i])
        .collect();
    for r in 0..3 {
        for c in r..3 {
            z.push((cal.matrix[(r, c)] - s[(r, c)]) / cal.matrix_sigma[(r, c)]);
        }
    }
    z
}

#[test]
fn sparse_passes_in_raw_counts_pool_into_a_calibration_with_honest_sigmas() {
    let seeds: Vec<u64> = (1..=seeds()).collect();
    let results = common::parallel::map(
        &seeds,
        |&seed| campaign(seed, Geometry::Spread),
        |seed, (cal, _, _)| {
            eprintln!(
                "seed {seed}: {} samples, {}, model {}, residual {:.1} nT",
                cal.sample_count,
                cal.status.name(),
                cal.model_order.order.name(),
                cal.residual_rms_nt.after_inliers
            );
        },
    );
    let mut z_all = vec![];
    for (seed, (cal, b, s)) in seeds.iter().zip(&results) {
        assert_eq!(
            cal.status,
            CalibrationStatus::Converged,
            "seed {seed}: {}",
            cal.model_order.reason
        );
        let z = normalised_errors(cal, b, s);
        eprintln!("seed {seed}: normalised errors {z:.2?}");
        z_all.extend(z);
    }
    let beyond = z_all.iter().filter(|z| z.abs() > SIGMAS).count();
    let allowed = (z_all.len() / 90).max(1);
    assert!(
        beyond <= allowed,
        "{beyond} of {} errors beyond {SIGMAS} sigma (at most {allowed})",
        z_all.len()
    );
    let rms = (z_all.iter().map(|z| z * z).sum::<f64>() / z_all.len() as f64).sqrt();
    eprintln!(
        "RMS of the normalised errors over {} seeds: {rms:.2}",
        seeds.len()
    );
    if seeds.len() >= 10 {
        assert!(
            (Z_RMS_BOUNDS.0..=Z_RMS_BOUNDS.1).contains(&rms),
            "RMS of normalised errors {rms:.2} outside {Z_RMS_BOUNDS:?}"
        );
    }
}

#[test]
fn frames_over_one_station_of_a_field_aligned_spacecraft_are_weakly_observable() {
    for seed in 1..=5 {
        let (cal, b, s) = campaign(seed, Geometry::OneStation);
        eprintln!(
            "one station, seed {seed}: {} samples, {}, model {} ({}), weak {:?}",
            cal.sample_count,
            cal.status.name(),
            cal.model_order.order.name(),
            cal.model_order.reason,
            cal.observability.weak_parameters
        );
        assert_eq!(
            cal.status,
            CalibrationStatus::WeaklyObservable,
            "seed {seed}"
        );
        assert!(!cal.observability.weak_parameters.is_empty(), "seed {seed}");
        // not a confident wrong answer: the errors stay within the (large) reported sigmas
        let z = normalised_errors(&cal, &b, &s);
        assert!(
            z.iter().all(|z| z.abs() < 4.0 * SIGMAS),
            "seed {seed}: {z:.2?}"
        );
    }
}
