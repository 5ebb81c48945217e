//! Unit and property tests of the magnetometer calibration on compact synthetic data (field
//! directions from a Weyl sequence over the sphere, magnitudes varying by a factor of two as along an
//! orbit). The orbit-based acceptance tests are in tests/magcal.rs.

use super::*;
use nalgebra::{Rotation3, Unit};
use proptest::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::sensors::magnetometer::{MagnetometerErrors, NonOrthogonality};

const NOISE_NT: f64 = 100.0;
/// Agreement of two fits of equivalent data: LM stops at a relative cost change of 1e-12 and IRLS
/// at weight changes of 1e-4, far below the 1-sigma of about 10 nT and 3e-4.
const SAME_BIAS_TOL_NT: f64 = 0.05;
const SAME_MATRIX_TOL: f64 = 2e-6;

fn data(errors: &MagnetometerErrors, n: usize, seed: u64) -> (Vec<Vector3<f64>>, Vec<f64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|k| {
            let (u, v) = ((k as f64 * 0.618_034) % 1.0, (k as f64 * 0.754_878) % 1.0);
            let (z, phi) = (2.0 * u - 1.0, std::f64::consts::TAU * v);
            let rxy = (1.0 - z * z).sqrt();
            let r = 4.0e4 * (1.0 + 0.5 * (k as f64 * 0.01).sin());
            let b = Vector3::new(rxy * phi.cos(), rxy * phi.sin(), z) * r;
            (errors.measure(&b, &mut rng), r)
        })
        .unzip()
}

fn paper_sensor(noise_nt: f64) -> MagnetometerErrors {
    let deg = std::f64::consts::PI / 180.0;
    let angles = NonOrthogonality {
        a_xy_rad: deg,
        a_zx_rad: -deg,
        a_zy_rad: 0.5 * deg,
    };
    let scale = Vector3::new(0.005, -0.005, 0.003);
    MagnetometerErrors::from_scale_and_angles(
        &scale,
        &angles,
        &Vector3::new(5.8e3, -90.8e3, -20.9e3),
        noise_nt,
    )
    .unwrap()
}

fn settings() -> MagCalSettings {
    MagCalSettings {
        noise_sigma_nt: Some(NOISE_NT),
        ..MagCalSettings::default()
    }
}

#[test]
fn identity_and_zero_bias_are_returned() {
    const EXACT_BIAS_TOL_NT: f64 = 1e-4; // noiseless: converged to round-off of 1e5 nT fields
    const EXACT_MATRIX_TOL: f64 = 1e-9;
    let (y, r) = data(&MagnetometerErrors::ideal(), 300, 1);
    let c = calibrate(&y, &r, &MagCalSettings::default(), None).unwrap();
    assert!(c.bias().abs().max() < EXACT_BIAS_TOL_NT, "{:?}", c.bias_nt);
    assert!((c.matrix() - Matrix3::identity()).abs().max() < EXACT_MATRIX_TOL);
    assert!(c.outliers.is_empty());
    let noisy = MagnetometerErrors {
        noise_sigma_nt: NOISE_NT,
        ..MagnetometerErrors::ideal()
    };
    let (y, r) = data(&noisy, 1000, 2);
    let c = calibrate(&y, &r, &settings(), None).unwrap();
    assert_eq!(c.status, CalibrationStatus::Converged);
    for i in 0..3 {
        assert!(
            c.bias_nt[i].abs() < 3.0 * c.bias_sigma_nt[i],
            "{:?} {:?}",
            c.bias_nt,
            c.bias_sigma_nt
        );
        assert!((c.matrix[(i, i)] - 1.0).abs() < 3.0 * c.matrix_sigma[(i, i)]);
    }
}

#[test]
fn rejects_bad_input() {
    let (y, r) = data(&MagnetometerErrors::ideal(), 20, 3);
    let s = MagCalSettings::default();
    assert!(matches!(
        calibrate(&y, &r[..19], &s, None),
        Err(MagCalError::LengthMismatch { .. })
    ));
    assert!(matches!(
        calibrate(&y[..5], &r[..5], &s, None),
        Err(MagCalError::TooFewSamples { found: 5, .. })
    ));
    let mut bad = y.clone();
    bad[7].y = f64::NAN;
    assert!(matches!(
        calibrate(&bad, &r, &s, None),
        Err(MagCalError::BadSample {
            index: 7,
            what: "measured",
            ..
        })
    ));
    let mut bad_r = r.clone();
    bad_r[3] = 0.0;
    assert!(matches!(
        calibrate(&y, &bad_r, &s, None),
        Err(MagCalError::BadSample {
            index: 3,
            what: "reference",
            ..
        })
    ));
    let bad_s = MagCalSettings {
        huber_k_sigma: -1.0,
        ..s.clone()
    };
    assert!(matches!(
        calibrate(&y, &r, &bad_s, None),
        Err(MagCalError::Setting {
            name: "huber_k_sigma",
            ..
        })
    ));
    let c = calibrate(&y, &r, &s, None).unwrap();
    let mut broken = c.clone();
    broken.covariance[(4, 4)] = -1.0;
    assert!(matches!(
        MagnetometerPrior::from_calibration(&broken),
        Err(MagCalError::Prior { .. })
    ));
    // A document whose covariance is not 9 x 9 is refused on reading, naming the key.
    let mut doc: serde_json::Value = serde_json::to_value(&c).unwrap();
    doc["covariance"].as_array_mut().unwrap().pop();
    let err = serde_json::from_value::<MagnetometerCalibration>(doc).unwrap_err();
    assert!(err.to_string().contains("magnetometer.covariance"), "{err}");
}

#[test]
fn json_round_trips_and_keeps_the_contract_keys() {
    let (y, r) = data(&paper_sensor(NOISE_NT), 500, 4);
    let c = calibrate(&y, &r, &settings(), None).unwrap();
    let text = serde_json::to_string(&c).unwrap();
    let back: MagnetometerCalibration = serde_json::from_str(&text).unwrap();
    assert_eq!(back, c);
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    for key in [
        "bias_nt",
        "bias_sigma_nt",
        "matrix",
        "matrix_sigma",
        "residual_rms_nt",
        "method",
        "status",
        "paper_bias_nt",
        "weakest_direction",
        "outliers",
        "sample_count",
    ] {
        assert!(v.get(key).is_some(), "{key}");
    }
    assert_eq!(v["status"], "converged");
}

fn rotation(ax: f64, ay: f64, az: f64, angle: f64) -> Rotation3<f64> {
    let axis = Vector3::new(ax, ay, az)
        .try_normalize(1e-6)
        .unwrap_or_else(Vector3::z);
    Rotation3::from_axis_angle(&Unit::new_unchecked(axis), angle)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(12))]

    /// Rotating the sensor data by R gives b' = R b and S' = R S R^T (the reference magnitudes do not
    /// change); rotating the reference directions together with the data in the reference frame
    /// leaves the magnitudes, hence the estimate, unchanged by construction.
    #[test]
    fn rotating_the_data_rotates_the_estimate(ax in -1.0f64..1.0, ay in -1.0f64..1.0, az in -1.0f64..1.0, angle in 0.0f64..6.0, seed in 0u64..100) {
        let (y, r) = data(&paper_sensor(NOISE_NT), 400, seed);
        let rot = rotation(ax, ay, az, angle);
        let y_rot: Vec<Vector3<f64>> = y.iter().map(|v| rot * v).collect();
        let c = calibrate(&y, &r, &settings(), None).unwrap();
        let c_rot = calibrate(&y_rot, &r, &settings(), None).unwrap();
        prop_assert!((c_rot.bias() - rot * c.bias()).abs().max() < SAME_BIAS_TOL_NT, "{} vs {}", c_rot.bias(), rot * c.bias());
        let m = rot.matrix();
        prop_assert!((c_rot.matrix() - m * c.matrix() * m.transpose()).abs().max() < SAME_MATRIX_TOL);
        prop_assert!((c_rot.residual_rms_nt.after - c.residual_rms_nt.after).abs() < SAME_BIAS_TOL_NT);
    }

    /// Scaling data and reference by k scales the bias and its sigma by k and keeps the matrix.
    #[test]
    fn scaling_data_and_reference_scales_the_bias(k in 0.1f64..10.0, seed in 0u64..100) {
        let (y, r) = data(&paper_sensor(NOISE_NT), 400, seed);
        let c = calibrate(&y, &r, &settings(), None).unwrap();
        let y_k: Vec<Vector3<f64>> = y.iter().map(|v| v * k).collect();
        let r_k: Vec<f64> = r.iter().map(|v| v * k).collect();
        let s_k = MagCalSettings { noise_sigma_nt: Some(NOISE_NT * k), ..settings() };
        let c_k = calibrate(&y_k, &r_k, &s_k, None).unwrap();
        prop_assert!((c_k.bias() - c.bias() * k).abs().max() < SAME_BIAS_TOL_NT * k);
        prop_assert!((c_k.matrix() - c.matrix()).abs().max() < SAME_MATRIX_TOL);
        prop_assert!((c_k.bias_sigma_nt[0] / c.bias_sigma_nt[0] - k).abs() < 1e-6 * k);
    }
}

/// The prior check of issue 14: two passes of one sensor are within the chi2 quantile of 9
/// degrees of freedom of each other (0.999: 27.88, a chi2 table), a sensor whose bias moved by
/// 1000 nT (tens of sigmas) or a calibration 1000 times too small (microtesla) is far outside.
#[test]
fn a_prior_from_the_same_sensor_agrees_and_a_moved_bias_contradicts_it() {
    const CHI2_9_0999: f64 = 27.88;
    let sensor = paper_sensor(NOISE_NT);
    let calibrate_seed = |errors: &MagnetometerErrors, seed: u64| {
        let (meas, refs) = data(errors, 2000, seed);
        calibrate(&meas, &refs, &settings(), None).unwrap()
    };
    let first = calibrate_seed(&sensor, 1);
    let prior = MagnetometerPrior::from_calibration(&first).unwrap();
    let same = prior.distance_to(&calibrate_seed(&sensor, 2)).unwrap();
    assert!(same.mahalanobis2 < CHI2_9_0999, "{same:?}");
    let moved = MagnetometerErrors {
        bias_nt: sensor.bias_nt + Vector3::new(1000.0, 0.0, 0.0),
        ..sensor.clone()
    };
    let far = prior.distance_to(&calibrate_seed(&moved, 2)).unwrap();
    assert!(far.mahalanobis2 > 10.0 * CHI2_9_0999, "{far:?}");
    assert_eq!(far.largest, "bias_x_nt");
    assert!((far.largest_difference - 1000.0).abs() < 100.0, "{far:?}");
    let mut microtesla = first.clone();
    microtesla.bias_nt = microtesla.bias_nt.map(|b| b * 1e-3);
    microtesla.matrix = microtesla.matrix.map(|m| m * 1e-3);
    let poisoned = MagnetometerPrior::from_calibration(&microtesla).unwrap();
    let d = poisoned.distance_to(&first).unwrap();
    assert!(d.mahalanobis2 > 1e3 * CHI2_9_0999, "{d:?}");
}
