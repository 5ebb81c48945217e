//! Synthetic magnetometer passes with known truth, shared by the magcal tests and benchmark.
//!
//! The ISS orbit of fixtures/tle/iss-2017.tle from 2017-10-02T12:02:27Z, the IGRF-14 field in
//! orbital axes from `EnvironmentModel`, a kinematic attitude (no dynamics): either a constant-rate
//! tumble about a fixed body axis, or a magnetically stabilised motion (body Z near the field with a
//! wobble and a slow spin about Z), and the sensor errors of `MagnetometerErrors` (the paper's bias,
//! 0.5 % scale errors and 1 deg non-orthogonality with random signs, 100 nT noise). Magnetometer axes
//! are the body axes (as in calib/tns0-2/spacecraft.toml).

#![allow(dead_code)]

use std::path::Path;

use calval::environment::EnvironmentModel;
use calval::geomag::IgrfModel;
use calval::orbit::{Orbit, TleFile};
use calval::sensors::magnetometer::{MagnetometerErrors, NonOrthogonality};
use calval::time::Epoch;
use nalgebra::{Matrix3, Rotation3, Unit, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The paper's first-pass bias, nT.
pub const PAPER_BIAS_NT: [f64; 3] = [5.8e3, -90.8e3, -20.9e3];
/// Sensor noise, nT (paper).
pub const NOISE_SIGMA_NT: f64 = 100.0;
/// One ISS orbit, s.
pub const ORBIT_S: f64 = 5560.0;
/// Pass start.
pub const START: &str = "2017-10-02T12:02:27Z";

/// How the satellite moves.
#[derive(Debug, Clone, Copy)]
pub enum Attitude {
    /// Constant rate about a fixed body axis (random per seed), deg/s.
    Tumbling { rate_deg_s: f64 },
    /// Body Z near the field: tilt amplitude, deg; spin about Z, deg/s.
    Stabilised { wobble_deg: f64, spin_deg_s: f64 },
}

/// A synthetic pass.
pub struct Pass {
    /// Measured vectors, nT in sensing axes.
    pub b_meas_nt: Vec<Vector3<f64>>,
    /// IGRF magnitudes, nT.
    pub b_ref_norm_nt: Vec<f64>,
    /// The true sensor errors.
    pub truth: MagnetometerErrors,
    /// Indices of the samples given an outlier.
    pub outliers: Vec<usize>,
}

/// The field in orbital axes along the orbit every `step_s` seconds for `duration_s`, nT.
pub fn field_orb_nt(step_s: f64, duration_s: f64) -> Vec<Vector3<f64>> {
    let tle = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/tle/iss-2017.tle");
    let file = TleFile::read(&tle).unwrap();
    let start = Epoch::parse_iso8601(START).unwrap();
    let orbit = Orbit::new(file.choose_for(&start).set).unwrap();
    let igrf = IgrfModel::igrf14().unwrap();
    let model = EnvironmentModel::new(&orbit, &igrf);
    model
        .series(&start, duration_s, step_s)
        .unwrap()
        .into_iter()
        .map(|s| s.b_orb_nt)
        .collect()
}

/// The observable part `(M M^T)^(1/2)` of a sensor matrix.
pub fn observable_matrix(m: &Matrix3<f64>) -> Matrix3<f64> {
    let e = (m * m.transpose()).symmetric_eigen();
    e.eigenvectors
        * Matrix3::from_diagonal(&e.eigenvalues.map(f64::sqrt))
        * e.eigenvectors.transpose()
}

fn sign(rng: &mut ChaCha8Rng) -> f64 {
    if rng.random::<bool>() { 1.0 } else { -1.0 }
}

/// The paper's sensor errors with random signs of the scale errors and angles.
pub fn paper_errors(rng: &mut ChaCha8Rng) -> MagnetometerErrors {
    let deg = std::f64::consts::PI / 180.0;
    let scale = Vector3::new(0.005 * sign(rng), 0.005 * sign(rng), 0.005 * sign(rng));
    let angles = NonOrthogonality {
        a_xy_rad: sign(rng) * deg,
        a_zx_rad: sign(rng) * deg,
        a_zy_rad: sign(rng) * deg,
    };
    MagnetometerErrors::from_scale_and_angles(
        &scale,
        &angles,
        &Vector3::from(PAPER_BIAS_NT),
        NOISE_SIGMA_NT,
    )
    .unwrap()
}

fn random_unit(rng: &mut ChaCha8Rng) -> Unit<Vector3<f64>> {
    loop {
        let v = Vector3::new(
            rng.random::<f64>() - 0.5,
            rng.random::<f64>() - 0.5,
            rng.random::<f64>() - 0.5,
        );
        if v.norm() > 0.1 && v.norm() < 0.5 {
            return Unit::new_normalize(v);
        }
    }
}

/// Orbital to body rotation at sample k.
fn attitude(
    attitude: Attitude,
    b_orb: &Vector3<f64>,
    t_s: f64,
    r0: &Rotation3<f64>,
    axis: &Unit<Vector3<f64>>,
) -> Rotation3<f64> {
    match attitude {
        Attitude::Tumbling { rate_deg_s } => {
            Rotation3::from_axis_angle(axis, (rate_deg_s * t_s).to_radians()) * r0
        }
        Attitude::Stabilised {
            wobble_deg,
            spin_deg_s,
        } => {
            let b = b_orb.normalize();
            let e1 = Vector3::y().cross(&b).normalize();
            let e2 = b.cross(&e1);
            let tilt = (wobble_deg * (2.0 * std::f64::consts::PI * t_s / 240.0).sin()).to_radians();
            let azimuth = 2.0 * std::f64::consts::PI * t_s / 2780.0;
            let z = b * tilt.cos() + (e1 * azimuth.cos() + e2 * azimuth.sin()) * tilt.sin();
            let x0 = Vector3::y().cross(&z).normalize();
            let x = Rotation3::from_axis_angle(
                &Unit::new_normalize(z),
                (spin_deg_s * t_s).to_radians(),
            ) * x0;
            let y = z.cross(&x);
            // Rows are the body axes in orbital components: v_body = dcm * v_orb.
            Rotation3::from_matrix_unchecked(Matrix3::from_rows(&[
                x.transpose(),
                y.transpose(),
                z.transpose(),
            ]))
        }
    }
}

/// A pass over `field_orb_nt` sampled every `step_s`, with `outlier_fraction` of the samples given
/// an error of `20 sigma` on each axis (random signs).
pub fn pass(
    field_orb_nt: &[Vector3<f64>],
    step_s: f64,
    motion: Attitude,
    seed: u64,
    outlier_fraction: f64,
) -> Pass {
    let truth = paper_errors(&mut ChaCha8Rng::seed_from_u64(seed ^ 0x5eed));
    pass_with_errors(field_orb_nt, step_s, motion, seed, outlier_fraction, truth)
}

/// As [`pass`] with given sensor errors.
pub fn pass_with_errors(
    field_orb_nt: &[Vector3<f64>],
    step_s: f64,
    motion: Attitude,
    seed: u64,
    outlier_fraction: f64,
    truth: MagnetometerErrors,
) -> Pass {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let r0 = Rotation3::from_axis_angle(
        &random_unit(&mut rng),
        rng.random::<f64>() * std::f64::consts::TAU,
    );
    let axis = random_unit(&mut rng);
    let mut outliers = Vec::new();
    let b_meas_nt = field_orb_nt
        .iter()
        .enumerate()
        .map(|(k, b_orb)| {
            let dcm_orb_to_body = attitude(motion, b_orb, k as f64 * step_s, &r0, &axis);
            let mut y = truth.measure(&(dcm_orb_to_body * b_orb), &mut rng);
            if rng.random::<f64>() < outlier_fraction {
                outliers.push(k);
                y += Vector3::new(sign(&mut rng), sign(&mut rng), sign(&mut rng))
                    * 20.0
                    * NOISE_SIGMA_NT;
            }
            y
        })
        .collect();
    Pass {
        b_meas_nt,
        b_ref_norm_nt: field_orb_nt.iter().map(nalgebra::Matrix::norm).collect(),
        truth,
        outliers,
    }
}
