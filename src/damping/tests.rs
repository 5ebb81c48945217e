//! Tests of the damping fit.

use super::*;

fn launch() -> Epoch {
    Epoch::parse_iso8601("2017-08-17T15:21:00Z").unwrap()
}

fn point(day: f64, rate: f64) -> RatePoint {
    RatePoint {
        pass: format!("d{day}"),
        days_since_launch: day,
        rate_deg_s: rate,
        rate_sigma_deg_s: None,
    }
}

#[test]
fn recovers_a_line_and_its_crossing() {
    // 79 deg/s at launch, reaching 1 deg/s at day 36: slope -78/36 deg/s per day.
    let slope = -78.0 / 36.0;
    let passes: Vec<RatePoint> = [2.0, 6.0, 11.0, 20.0, 30.0]
        .iter()
        .map(|&d| point(d, 79.0 + slope * d))
        .collect();
    let f = fit(passes, 1.0, &launch()).unwrap();
    assert!(
        (f.rate_at_launch_deg_s - 79.0).abs() < 1e-9
            && (f.slope_deg_s_per_day - slope).abs() < 1e-9
    );
    assert!((f.orientation_day.unwrap() - 36.0).abs() < 1e-9);
    assert!(f.orientation_day_sigma.unwrap() < 1e-6);
    assert_eq!(
        f.orientation_date.as_deref(),
        Some("2017-09-22T15:21:00.000Z")
    );
}

/// Days since launch and |w| of five noisy passes, deg/s.
const NOISY: [(f64, f64); 5] = [
    (2.0, 75.0),
    (6.0, 67.0),
    (11.0, 54.0),
    (20.0, 38.0),
    (30.0, 13.0),
];

#[test]
fn noisy_rates_give_an_honest_sigma_and_too_few_passes_fail() {
    let passes: Vec<RatePoint> = NOISY.iter().map(|&(d, r)| point(d, r)).collect();
    let f = fit(passes, 1.0, &launch()).unwrap();
    assert!(f.slope_sigma_deg_s_per_day > 0.0 && f.orientation_day_sigma.unwrap() > 0.0);
    // Per-pass sigmas far below the scatter about the line: the scatter sets the 1-sigma.
    let tight: Vec<RatePoint> = NOISY
        .iter()
        .map(|&(d, r)| RatePoint {
            rate_sigma_deg_s: Some(1e-4),
            ..point(d, r)
        })
        .collect();
    let g = fit(tight, 1.0, &launch()).unwrap();
    let ratio = g.slope_sigma_deg_s_per_day / f.slope_sigma_deg_s_per_day;
    assert!((ratio - 1.0).abs() < 1e-9, "sigma ratio {ratio}");
    assert!(matches!(
        fit(vec![point(3.0, 50.0), point(3.0, 40.0)], 1.0, &launch()),
        Err(DampingError::TooFewPasses { found: 1 })
    ));
}

#[test]
fn an_exact_exponential_is_chosen_and_recovered() {
    // 79 deg/s at launch decaying with tau = 10 days: 1 deg/s at day 10 ln 79 = 43.69.
    let passes: Vec<RatePoint> = [2.0, 6.0, 11.0, 20.0, 30.0]
        .iter()
        .map(|&d| point(d, 79.0 * (-d / 10.0f64).exp()))
        .collect();
    let f = fit(passes, 1.0, &launch()).unwrap();
    assert_eq!(f.model, DampingModel::Exponential);
    let e = f.exponential.as_ref().unwrap();
    assert!((e.decay_time_days - 10.0).abs() < 1e-6, "{e:?}");
    assert!((e.rate_at_launch_deg_s - 79.0).abs() < 1e-6, "{e:?}");
    assert!(e.aic < f.linear_aic);
    assert!((f.orientation_day.unwrap() - 10.0 * 79.0f64.ln()).abs() < 1e-5);
    assert!(f.r_squared > 1.0 - 1e-9 && f.prediction_withheld.is_none());
}

#[test]
fn a_line_stays_linear_and_a_poor_fit_or_two_passes_predict_no_date() {
    let slope = -78.0 / 36.0;
    let line: Vec<RatePoint> = [2.0, 6.0, 11.0, 20.0, 30.0]
        .iter()
        .map(|&d| point(d, 79.0 + slope * d))
        .collect();
    assert_eq!(
        fit(line, 1.0, &launch()).unwrap().model,
        DampingModel::Linear
    );
    // The four passes: 80, 12.3, 1.37 and 0.45 deg/s decay far from a line.
    let decay: Vec<RatePoint> = [(2.0, 80.0), (9.0, 12.3), (20.0, 1.37), (30.0, 0.45)]
        .iter()
        .map(|&(d, r)| RatePoint {
            rate_sigma_deg_s: Some(1e-4),
            ..point(d, r)
        })
        .collect();
    let f = fit(decay, 1.0, &launch()).unwrap();
    assert_eq!(f.model, DampingModel::Exponential, "{f:?}");
    assert!(f.r_squared > MIN_R_SQUARED, "{f:?}");
    assert!(
        f.orientation_day.is_some_and(|d| d > 9.0 && d < 30.0),
        "{f:?}"
    );
    // Rates that scatter about a weak decrease: neither model explains them.
    let scatter: Vec<RatePoint> = [(2.0, 50.0), (9.0, 20.0), (20.0, 55.0), (30.0, 15.0)]
        .iter()
        .map(|&(d, r)| point(d, r))
        .collect();
    let f = fit(scatter, 1.0, &launch()).unwrap();
    assert!(
        f.slope_deg_s_per_day < 0.0 && f.r_squared < MIN_R_SQUARED,
        "{f:?}"
    );
    assert!(f.orientation_date.is_none(), "{f:?}");
    assert!(
        f.prediction_withheld
            .as_deref()
            .is_some_and(|w| w.contains("poor fit")),
        "{f:?}"
    );
    let two = fit(vec![point(2.0, 60.0), point(9.0, 40.0)], 1.0, &launch()).unwrap();
    assert!(two.orientation_date.is_none());
    assert!(two.prediction_withheld.unwrap().contains("2 days only"));
}

/// A mission's law: 79 deg/s at launch falling linearly (-78/36 deg/s per day) until it settles
/// at 1.2 deg/s, on day 36 (77.8 / 78) = 35.91.
fn mission_rate(day: f64) -> f64 {
    (79.0 - 78.0 / 36.0 * day).max(1.2)
}

const MISSION_KNEE: f64 = 36.0 * (77.8 / 78.0);

#[test]
fn linear_damping_to_a_settled_rate_is_chosen_and_its_knee_is_the_orientation_day() {
    let passes: Vec<RatePoint> = (0..12)
        .map(|k| 3.0 + 5.0 * f64::from(k))
        .map(|d| point(d, mission_rate(d)))
        .collect();
    let f = fit(passes, 1.0, &launch()).unwrap();
    assert_eq!(f.model, DampingModel::LinearToSettled, "{f:?}");
    let s = f.linear_to_settled.as_ref().unwrap();
    assert!((s.orientation_day - MISSION_KNEE).abs() < 1e-6, "{s:?}");
    assert!((s.settled_rate_deg_s - 1.2).abs() < 1e-9, "{s:?}");
    assert!((s.slope_deg_s_per_day + 78.0 / 36.0).abs() < 1e-9, "{s:?}");
    assert_eq!(f.orientation_day, Some(s.orientation_day));
    assert!(f.r_squared > 1.0 - 1e-9 && f.prediction_withheld.is_none());
    // Neither the line nor the exponential describes it.
    assert!(s.aic < f.linear_aic && s.aic < f.exponential.as_ref().unwrap().aic);
    // Passes before the knee only: no settled fit, the line as before.
    let early: Vec<RatePoint> = [3.0, 8.0, 13.0, 18.0, 23.0]
        .iter()
        .map(|&d| point(d, mission_rate(d)))
        .collect();
    let g = fit(early, 1.0, &launch()).unwrap();
    assert!(
        g.linear_to_settled.is_none() && g.model == DampingModel::Linear,
        "{g:?}"
    );
}

/// The knee's sigma is honest: over 400 noisy draws of the mission's 12 passes (each rate with
/// its sigma of 0.5 deg/s), the knee's normalised error has an RMS within 15 % of 1, and at least
/// 93 % of draws fall within 2 sigmas (the covariance is scaled up by the reduced chi2 when that
/// exceeds 1 and never down, so the share is above the Gaussian 95 %: 0.940 and 98.0 % measured).
#[test]
fn the_knee_sigma_is_honest_over_noisy_draws() {
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};
    const DRAWS: usize = 400;
    const SIGMA_DEG_S: f64 = 0.5;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(15);
    let noise = Normal::new(0.0, SIGMA_DEG_S).unwrap();
    let (mut sum_sq, mut within) = (0.0, 0);
    for _ in 0..DRAWS {
        let passes: Vec<RatePoint> = (0..12)
            .map(|k| 3.0 + 5.0 * f64::from(k))
            .map(|d| RatePoint {
                rate_sigma_deg_s: Some(SIGMA_DEG_S),
                ..point(d, mission_rate(d) + noise.sample(&mut rng))
            })
            .collect();
        let f = fit(passes, 1.0, &launch()).unwrap();
        let s = f.linear_to_settled.unwrap();
        let z = (s.orientation_day - MISSION_KNEE) / s.orientation_day_sigma;
        sum_sq += z * z;
        within += usize::from(z.abs() <= 2.0);
    }
    let rms = (sum_sq / DRAWS as f64).sqrt();
    let share = within as f64 / DRAWS as f64;
    eprintln!("knee: RMS of normalised errors {rms:.3}, share within 2 sigma {share:.3}");
    assert!(
        (rms - 1.0).abs() < 0.15,
        "RMS of normalised knee errors {rms}"
    );
    assert!(
        (0.93..=0.995).contains(&share),
        "share within 2 sigma {share}"
    );
}

/// Damping that ends at 10 deg/s (ten times the threshold) is no magnetic orientation: the knee is
/// fitted and reported, the orientation day withheld with the reason.
#[test]
fn a_rate_settled_far_above_the_threshold_is_no_orientation() {
    let passes: Vec<RatePoint> = (0..12)
        .map(|k| 3.0 + 5.0 * f64::from(k))
        .map(|d| point(d, (79.0 - 78.0 / 36.0 * d).max(10.0)))
        .collect();
    let f = fit(passes, 1.0, &launch()).unwrap();
    assert_eq!(f.model, DampingModel::LinearToSettled, "{f:?}");
    let s = f.linear_to_settled.as_ref().unwrap();
    assert!((s.settled_rate_deg_s - 10.0).abs() < 1e-9, "{s:?}");
    assert!(
        f.orientation_day.is_none() && f.orientation_date.is_none(),
        "{f:?}"
    );
    assert!(
        f.prediction_withheld
            .as_deref()
            .is_some_and(|w| w.contains("short of magnetic orientation")),
        "{f:?}"
    );
}
