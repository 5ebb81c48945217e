use super::*;
use proptest::prelude::*;

const DEG: f64 = std::f64::consts::PI / 180.0;
const COUNTS_TOL: f64 = 1e-9; // round-off on outputs of a few thousand counts
const ANGLE_TOL_RAD: f64 = 1e-12; // round-off of atan2 / asin
const CROSSING_TOL_S: f64 = 1e-6; // linear interpolation of a linear series, to the nanosecond clock

fn ir() -> IrHorizonSensor {
    IrHorizonSensor {
        axis_body: Vector3::x(),
        fov_half_width_rad: 2.0 * DEG,
        earth_level_counts: 3000.0,
        space_level_counts: 200.0,
        sun_spike_counts: 1500.0,
        noise_counts: 5.0,
        full_scale_counts: 4095.0,
        atmosphere_height_km: 40.0,
    }
}

fn r_sat() -> Vector3<f64> {
    Vector3::new(EARTH_RADIUS_KM + 420.0, 0.0, 0.0)
}

/// A boresight at `alpha_rad` from nadir (-x), tilted in the x-y plane.
fn boresight(alpha_rad: f64) -> Vector3<f64> {
    Vector3::new(-alpha_rad.cos(), alpha_rad.sin(), 0.0)
}

fn input(alpha_rad: f64, sun_unit: Vector3<f64>, illum: f64) -> IrInput {
    IrInput {
        boresight_unit: boresight(alpha_rad),
        r_sat_km: r_sat(),
        sun_unit,
        illum_fraction: illum,
    }
}

#[test]
fn earth_radius_and_levels() {
    let rho = earth_angular_radius_rad(&ir(), &r_sat()).unwrap();
    assert!(
        (rho - ((EARTH_RADIUS_KM + 40.0) / (EARTH_RADIUS_KM + 420.0)).asin()).abs() < ANGLE_TOL_RAD
    );
    let sun_away = Vector3::new(0.0, 0.0, 1.0);
    let on_disk = output_noiseless(&ir(), &input(rho - 3.0 * DEG, sun_away, 1.0)).unwrap();
    let on_space = output_noiseless(&ir(), &input(rho + 3.0 * DEG, sun_away, 1.0)).unwrap();
    let on_limb = output_noiseless(&ir(), &input(rho, sun_away, 1.0)).unwrap();
    assert!((on_disk.output_counts - 3000.0).abs() < COUNTS_TOL);
    assert!((on_space.output_counts - 200.0).abs() < COUNTS_TOL);
    assert!((on_limb.output_counts - 1600.0).abs() < COUNTS_TOL);
    assert!(on_limb.alpha_minus_rho_rad.abs() < ANGLE_TOL_RAD);
}

#[test]
fn sun_spike_only_when_the_sun_is_in_view_and_lit() {
    let (alpha, sun) = (100.0 * DEG, boresight(100.0 * DEG));
    let lit = output_noiseless(&ir(), &input(alpha, sun, 1.0)).unwrap();
    let eclipsed = output_noiseless(&ir(), &input(alpha, sun, 0.0)).unwrap();
    let off_axis = output_noiseless(&ir(), &input(alpha, boresight(97.0 * DEG), 1.0)).unwrap();
    assert!((lit.output_counts - 1700.0).abs() < COUNTS_TOL);
    assert!((eclipsed.output_counts - 200.0).abs() < COUNTS_TOL);
    assert!((off_axis.output_counts - 200.0).abs() < COUNTS_TOL);
}

#[test]
fn bad_inputs_are_errors() {
    let sun = Vector3::z();
    let inside = IrInput {
        r_sat_km: Vector3::new(6400.0, 0.0, 0.0),
        ..input(0.0, sun, 1.0)
    };
    assert!(matches!(
        output_noiseless(&ir(), &inside),
        Err(IrError::BelowHorizon { .. })
    ));
    let zero = IrInput {
        boresight_unit: Vector3::zeros(),
        ..input(0.0, sun, 1.0)
    };
    assert!(matches!(
        output_noiseless(&ir(), &zero),
        Err(IrError::Direction {
            name: "boresight",
            ..
        })
    ));
    let narrow = IrHorizonSensor {
        fov_half_width_rad: 0.0,
        ..ir()
    };
    assert!(matches!(
        output_noiseless(&narrow, &input(0.0, sun, 1.0)),
        Err(IrError::FieldOfView { .. })
    ));
}

proptest! {
    #[test]
    fn step_is_monotone_and_bounded(x in -3.0f64..3.0, dx in 0.0f64..1.0) {
        let (a, b) = (smooth_step(x), smooth_step(x + dx));
        prop_assert!((0.0..=1.0).contains(&a));
        prop_assert!(b >= a);
    }

    #[test]
    fn output_between_levels_without_the_sun(alpha_deg in 0.0f64..180.0) {
        let r = output_noiseless(&ir(), &input(alpha_deg * DEG, Vector3::z(), 1.0)).unwrap();
        prop_assert!(r.output_counts >= 200.0 - COUNTS_TOL && r.output_counts <= 3000.0 + COUNTS_TOL);
    }
}

#[test]
fn crossings_of_a_scanning_axis_are_found_at_the_true_times() {
    // alpha - rho = cos(2 pi t / P) - 0.3 sampled at 1 Hz: it falls through zero (axis enters the disk)
    // at t = acos(0.3) / w and rises through zero (leaves) at P - acos(0.3) / w.
    // Linear interpolation errs by about f'' h^2 / (8 f') = 4e-3 s here.
    const INTERPOLATION_TOL_S: f64 = 0.01;
    let t0 = Epoch::parse_iso8601("2017-10-02T12:02:27Z").unwrap();
    let period_s = 100.0;
    let w = std::f64::consts::TAU / period_s;
    let times: Vec<Epoch> = (0..150)
        .map(|k| t0.add_seconds(f64::from(k)).unwrap())
        .collect();
    let f: Vec<f64> = times
        .iter()
        .map(|t| (w * t.seconds_since(&t0)).cos() - 0.3)
        .collect();
    let crossings = horizon_crossings(&times, &f).unwrap();
    let t_enter = 0.3f64.acos() / w;
    let expected = [
        (t_enter, CrossingKind::Entering),
        (period_s - t_enter, CrossingKind::Leaving),
        (period_s + t_enter, CrossingKind::Entering),
    ];
    assert_eq!(crossings.len(), expected.len());
    for (c, (t_s, kind)) in crossings.iter().zip(expected) {
        assert_eq!(c.kind, kind);
        assert!(
            (c.time.seconds_since(&t0) - t_s).abs() < INTERPOLATION_TOL_S,
            "{} vs {t_s}",
            c.time.seconds_since(&t0)
        );
    }
}

#[test]
fn crossing_of_a_linear_series_is_exact() {
    let t0 = Epoch::parse_iso8601("2017-10-02T12:00:00Z").unwrap();
    let times: Vec<Epoch> = (0..10)
        .map(|k| t0.add_seconds(f64::from(k)).unwrap())
        .collect();
    let f: Vec<f64> = (0..10).map(|k| 0.3 - 0.1 * f64::from(k)).collect(); // zero at 3 s (sampled) ...
    let shifted: Vec<f64> = f.iter().map(|v| v - 0.025).collect(); // ... and at 2.75 s
    let c = horizon_crossings(&times, &shifted).unwrap();
    assert_eq!(c.len(), 1);
    assert_eq!(c[0].kind, CrossingKind::Entering);
    assert!((c[0].time.seconds_since(&t0) - 2.75).abs() < CROSSING_TOL_S);
    assert!(matches!(
        horizon_crossings(&times[..3], &f),
        Err(IrError::LengthMismatch { .. })
    ));
    let backwards = [times[1], times[0]];
    assert!(matches!(
        horizon_crossings(&backwards, &f[..2]),
        Err(IrError::NotIncreasing { index: 1, .. })
    ));
    let gap = [0.1, f64::NAN, -0.1];
    assert!(horizon_crossings(&times[..3], &gap).unwrap().is_empty());
}
