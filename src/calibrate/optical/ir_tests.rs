use super::*;
use crate::sensors::ir::smooth_step;
use proptest::prelude::*;
use rand::{Rng, SeedableRng};

const TIMING_TOL_S: f64 = 0.5; // half a 1 s sample period on a clean synthetic edge
const INVARIANCE_TOL_S: f64 = 1e-6; // round-off of the interpolation under offset and gain
const FOV_HALF_WIDTH_DEG: f64 = 5.0;

/// A synthetic pass at 1 Hz: the limb offset swings as a sine, so the axis crosses the limb twice
/// per period; returns the times, the output and the true crossing offsets in s.
fn synthetic(seed: u64, missing: f64, spikes: bool) -> (Vec<Epoch>, Vec<Option<f64>>, Vec<f64>) {
    let start = Epoch::parse_iso8601("2017-08-23T22:05:13Z").unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let (n, period_s, amp_deg, bias_deg) = (900, 97.0, 40.0, 7.0);
    let offset_deg = |t: f64| amp_deg * (std::f64::consts::TAU * t / period_s).sin() + bias_deg;
    let times: Vec<Epoch> = (0..n)
        .map(|k| start.add_seconds(k as f64).unwrap())
        .collect();
    let mut out = Vec::with_capacity(n);
    let mut truth = vec![];
    for k in 0..n {
        let t = k as f64;
        let x = offset_deg(t);
        let mut v = 100.0 + 700.0 * smooth_step(-x / FOV_HALF_WIDTH_DEG) + 5.0 * gaussian(&mut rng);
        // Spikes on space, away from the edges (a Sun passage), one or two samples long.
        if spikes && x > 15.0 && k % 37 < 2 {
            v += 600.0;
        }
        out.push((rng.random::<f64>() >= missing).then_some(v));
        if k > 0 && (offset_deg(t - 1.0) < 0.0) != (x < 0.0) {
            // Bisection of the sine's zero between the two samples.
            let (mut a, mut b) = (t - 1.0, t);
            for _ in 0..60 {
                let m = 0.5 * (a + b);
                if (offset_deg(a) < 0.0) == (offset_deg(m) < 0.0) {
                    a = m;
                } else {
                    b = m;
                }
            }
            truth.push(0.5 * (a + b));
        }
    }
    (times, out, truth)
}

fn gaussian(rng: &mut rand_chacha::ChaCha8Rng) -> f64 {
    rng.sample(rand_distr::StandardNormal)
}

fn offsets_s(d: &Detection) -> Vec<f64> {
    let t0 = Epoch::parse_iso8601("2017-08-23T22:05:13Z").unwrap();
    d.crossings
        .iter()
        .map(|c| c.time.seconds_since(&t0))
        .collect()
}

#[test]
fn finds_every_crossing_through_spikes_and_gaps() {
    let settings = IrSettings {
        median_window: 5,
        ..IrSettings::default()
    };
    for seed in [1, 2, 3] {
        let (times, raw, truth) = synthetic(seed, 0.02, true);
        let d = detect_crossings(&times, &raw, None, &settings).unwrap();
        assert_eq!(d.status, DetectionStatus::Detected);
        let found = offsets_s(&d);
        assert_eq!(
            found.len(),
            truth.len(),
            "seed {seed}: {found:?} vs {truth:?}"
        );
        for (f, t) in found.iter().zip(&truth) {
            assert!((f - t).abs() < TIMING_TOL_S, "seed {seed}: {f} vs {t}");
        }
        // Kinds alternate, starting with entering (the offset starts positive: on space).
        for (i, c) in d.crossings.iter().enumerate() {
            let expected = if i % 2 == 0 {
                CrossingKind::Entering
            } else {
                CrossingKind::Leaving
            };
            assert_eq!(c.kind, expected);
        }
        let (space, earth, noise) = (
            d.space_level.unwrap(),
            d.earth_level.unwrap(),
            d.noise.unwrap(),
        );
        assert!((space - 100.0).abs() < 5.0 && (earth - 800.0).abs() < 5.0);
        assert!((noise / 5.0 - 1.0).abs() < 0.2, "noise {noise}");
    }
}

#[test]
fn a_long_gap_hides_its_crossing_but_not_the_others() {
    let (times, mut raw, truth) = synthetic(4, 0.0, false);
    let hidden = truth[2].round() as usize;
    for cell in &mut raw[hidden - 4..hidden + 4] {
        *cell = None;
    }
    let d = detect_crossings(&times, &raw, None, &IrSettings::default()).unwrap();
    assert_eq!(d.crossings.len(), truth.len() - 1);
    assert_eq!(d.gaps.len(), 1);
}

#[test]
fn one_level_is_not_a_crossing() {
    let start = Epoch::parse_iso8601("2017-08-23T22:05:13Z").unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
    let times: Vec<Epoch> = (0..300)
        .map(|k| start.add_seconds(f64::from(k)).unwrap())
        .collect();
    let raw: Vec<Option<f64>> = (0..300)
        .map(|_| Some(100.0 + 5.0 * gaussian(&mut rng)))
        .collect();
    let d = detect_crossings(&times, &raw, None, &IrSettings::default()).unwrap();
    assert_eq!(d.status, DetectionStatus::SingleLevel);
    assert!(d.crossings.is_empty());
    let short = detect_crossings(&times[..2], &raw[..2], None, &IrSettings::default()).unwrap();
    assert_eq!(short.status, DetectionStatus::TooFewSamples);
    assert!(detect_crossings(&times, &raw[..10], None, &IrSettings::default()).is_err());
}

#[test]
fn matching_pairs_closest_first_and_by_kind() {
    let t0 = Epoch::parse_iso8601("2017-08-23T22:05:13Z").unwrap();
    let c = |s: f64, kind| DetectedCrossing {
        time: t0.add_seconds(s).unwrap(),
        kind,
    };
    let detected = [
        c(10.0, CrossingKind::Entering),
        c(10.4, CrossingKind::Entering),
        c(50.0, CrossingKind::Leaving),
        c(90.0, CrossingKind::Leaving),
    ];
    let predicted = [
        c(10.3, CrossingKind::Entering),
        c(50.2, CrossingKind::Entering),
        c(95.0, CrossingKind::Leaving),
    ];
    let m = match_crossings(&detected, &predicted, 3.0);
    assert_eq!(m, vec![None, Some(0), None, None]);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(32))]
    #[test]
    fn detection_is_invariant_to_offset_and_gain(seed in 0u64..1000, offset in -1e4f64..1e4,
            gain in 0.01f64..100.0) {
        let (times, raw, _) = synthetic(seed, 0.02, true);
        let scaled: Vec<Option<f64>> = raw.iter().map(|v| v.map(|v| offset + gain * v)).collect();
        let settings = IrSettings::default();
        let a = detect_crossings(&times, &raw, None, &settings).unwrap();
        let b = detect_crossings(&times, &scaled, None, &settings).unwrap();
        prop_assert_eq!(a.crossings.len(), b.crossings.len());
        for (x, y) in a.crossings.iter().zip(&b.crossings) {
            prop_assert_eq!(x.kind, y.kind);
            prop_assert!(x.time.seconds_since(&y.time).abs() < INVARIANCE_TOL_S);
        }
    }
}
