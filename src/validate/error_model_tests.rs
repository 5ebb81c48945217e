//! Tests of the error models.

use super::*;
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};

/// Agreement with published values of the special functions (Abramowitz and Stegun tables).
const TABLE_TOL: f64 = 1e-9;

#[test]
fn the_densities_of_abs_z_integrate_to_the_distribution_functions() {
    // Simpson's rule on the density against the closed-form distribution of |z|.
    for dof in [Dof::One, Dof::Two] {
        for x in [0.5, 1.0, 2.0, 3.0, 8.0] {
            let n = 2000;
            let h = x / f64::from(n);
            let integral: f64 = (0..=n)
                .map(|k| {
                    let w = if k == 0 || k == n {
                        1.0
                    } else if k % 2 == 1 {
                        4.0
                    } else {
                        2.0
                    };
                    w * dof.abs_density(f64::from(k) * h)
                })
                .sum::<f64>()
                * h
                / 3.0;
            let cdf = shifted_cdf(dof, 0.0, 1.0, x);
            assert!(
                (integral - cdf).abs() < 1e-9,
                "{dof:?} at {x}: {integral} vs {cdf}"
            );
        }
        assert!(dof.abs_density(-1.0).abs() < f64::MIN_POSITIVE);
    }
}

#[test]
fn special_functions_match_published_values() {
    // erfc(0.5) = 0.4795001222, erfc(1) = 0.1572992071, erfc(3) = 2.209049700e-5
    assert!((erfc(0.5) - 0.479_500_122_2).abs() < TABLE_TOL);
    assert!((erfc(1.0) - 0.157_299_207_1).abs() < TABLE_TOL);
    assert!((erfc(3.0) / 2.209_049_700e-5 - 1.0).abs() < 1e-8);
    assert!((normal_quantile(0.975) - 1.959_963_985).abs() < TABLE_TOL);
    assert!((normal_quantile(0.999) - 3.090_232_306).abs() < TABLE_TOL);
    // Rayleigh q95 = sqrt(-2 ln 0.05); the Rice cdf without shift is the Rayleigh cdf
    let rayleigh_q95 = (-2.0 * 0.05f64.ln()).sqrt();
    assert!((shifted_quantile(Dof::Two, 0.0, 1.0, 0.95) - rayleigh_q95).abs() < 1e-5);
    assert!((shifted_quantile(Dof::One, 0.0, 1.0, 0.95) - 1.959_963_985).abs() < 1e-9);
}

#[test]
fn rice_cdf_agrees_with_a_monte_carlo_of_the_shifted_vector() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let (nu, x, n) = (1.5, 2.0, 200_000);
    let inside = (0..n)
        .filter(|_| {
            let a: f64 = StandardNormal.sample(&mut rng);
            let b: f64 = StandardNormal.sample(&mut rng);
            (nu + a).hypot(b) <= x
        })
        .count();
    let mc = inside as f64 / f64::from(n);
    // binomial sigma of the estimate is 0.0011
    assert!(
        (rice_cdf(nu, x) - mc).abs() < 0.005,
        "{} vs {mc}",
        rice_cdf(nu, x)
    );
}

/// The threshold's false-alarm rate, measured on simulated healthy series with a common and
/// an independent part: at most the stated probability (within the Monte Carlo's spread).
#[test]
fn thresholds_hold_their_false_alarm_probability() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let p = 0.02;
    let trials = 2000;
    for dof in [Dof::One, Dof::Two] {
        for (rho, n) in [(0.0f64, 50), (0.3, 200), (0.8, 500), (0.98, 100)] {
            let mut alarms = 0;
            for _ in 0..trials {
                let mut draw = || -> f64 { StandardNormal.sample(&mut rng) };
                let common = [draw(), draw()];
                let mut s = ResidualSeries::new();
                let (si, sc): (f64, f64) = ((1.0 - rho).sqrt(), rho.sqrt());
                for _ in 0..n {
                    let r = match dof {
                        Dof::One => common[0] * sc + draw() * si,
                        Dof::Two => {
                            (common[0] * sc + draw() * si).hypot(common[1] * sc + draw() * si)
                        }
                    };
                    // the series enlarges the independent sigma by NOISE_SIGMA_REL
                    s.push(r, si / (1.0 + NOISE_SIGMA_REL), sc);
                }
                let z = crate::validate::Quantiles::of(s.normalised()).unwrap();
                if z.q95 > s.threshold(dof, p).unwrap() {
                    alarms += 1;
                }
            }
            let rate = f64::from(alarms) / f64::from(trials);
            eprintln!("{dof:?} rho {rho} n {n}: false-alarm rate {rate}");
            // The split of P between the common draw and the sampling makes the threshold
            // conservative by a factor 2 to 6 (measured: 0.35 % to 0.95 % at P = 2 %), not
            // vacuous.
            assert!(
                rate >= p / 10.0,
                "{dof:?} rho {rho} n {n}: {rate} far below {p}"
            );
            // 3 binomial sigmas above p
            let limit = p + 3.0 * (p * (1.0 - p) / f64::from(trials)).sqrt();
            assert!(rate <= limit, "{dof:?} rho {rho} n {n}: {rate} > {limit}");
        }
    }
}

#[test]
fn thresholds_grow_as_the_false_alarm_probability_falls() {
    for dof in [Dof::One, Dof::Two] {
        for rho in [0.0, 0.5, 1.0] {
            let t: Vec<f64> = [0.1, 0.01, 0.001]
                .iter()
                .map(|p| q95_threshold(dof, rho, 100, *p))
                .collect();
            assert!(t[0] < t[1] && t[1] < t[2], "{dof:?} {rho}: {t:?}");
        }
    }
}

#[test]
fn noise_bursts_are_left_out_and_smooth_departures_are_not() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let mut draw = || -> f64 { StandardNormal.sample(&mut rng) };
    let mut burst = ResidualSeries::new();
    let mut smooth = ResidualSeries::new();
    let mut noisy_sensor = ResidualSeries::new();
    for k in 0..300 {
        let in_burst = (100..160).contains(&k);
        burst.push(draw() * if in_burst { 10.0 } else { 1.0 }, 1.0, 0.0);
        // a wrong declaration: a slow departure of many sigmas, and one jump (a cone edge)
        let jump = if k == 200 { 30.0 } else { 0.0 };
        smooth.push(draw() + 8.0 * (f64::from(k) / 50.0).sin() + jump, 1.0, 0.0);
        noisy_sensor.push(draw() * 10.0, 1.0, 0.0);
    }
    let (kept, left_out) = burst.without_noise_bursts();
    // the 60 burst samples and at most a window's width around them
    assert!(
        (60..=60 + BURST_WINDOW + 1).contains(&left_out),
        "{left_out}"
    );
    let z = crate::validate::Quantiles::of(kept.normalised()).unwrap();
    assert!(z.q95 < 3.0, "{z:?}");
    assert_eq!(smooth.without_noise_bursts().1, 0);
    assert_eq!(noisy_sensor.without_noise_bursts().1, 0);
}

#[test]
fn series_skip_samples_without_a_residual_or_a_sigma() {
    let mut s = ResidualSeries::new();
    s.push(f64::NAN, 1.0, 0.0);
    s.push(1.0, f64::INFINITY, 0.0);
    s.push(1.0, 0.0, 0.0);
    assert!(s.is_empty() && s.threshold(Dof::One, 0.01).is_none());
    s.push(2.0, 1.0 / (1.0 + NOISE_SIGMA_REL), 0.0);
    assert!((s.normalised()[0] - 2.0).abs() < 1e-12);
}
