//! Property tests of the optical models the calibration stands on (issue 6): the albedo irradiance
//! is zero when the Earth's cap seen from the satellite is all in night, and a photodiode with real
//! albedo sources never reads below its dark level nor responds directly to a Sun outside its cone.

use calval::sensors::albedo::{AlbedoModel, EARTH_RADIUS_KM};
use calval::sensors::photodiode::{PhotodiodeInput, output_noiseless};
use calval::spacecraft::Photodiode;
use nalgebra::Vector3;
use proptest::prelude::*;

const COUNTS_TOL: f64 = 1e-9; // round-off on outputs of a few thousand counts
const NIGHT_MARGIN_RAD: f64 = 1e-6; // keeps the Sun strictly below every visible cell's horizon

fn unit(theta: f64, phi: f64) -> Vector3<f64> {
    Vector3::new(
        theta.sin() * phi.cos(),
        theta.sin() * phi.sin(),
        theta.cos(),
    )
}

/// Any unit vector making at least `min_angle_rad` with `up`, from two numbers in [0, 1).
fn away_from(up: &Vector3<f64>, min_angle_rad: f64, a: f64, b: f64) -> Vector3<f64> {
    let helper = if up.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let e1 = up.cross(&helper).normalize();
    let e2 = up.cross(&e1);
    let angle = min_angle_rad + a * (std::f64::consts::PI - min_angle_rad);
    let az = b * std::f64::consts::TAU;
    up * angle.cos() + (e1 * az.cos() + e2 * az.sin()) * angle.sin()
}

fn photodiode(normal_body: Vector3<f64>, half_angle_deg: f64) -> Photodiode {
    Photodiode {
        name: "pd".into(),
        normal_body,
        half_angle_rad: half_angle_deg.to_radians(),
        i0_counts: 1000.0,
        dark_counts: 20.0,
        noise_counts: 2.0,
        full_scale_counts: 4095.0,
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn albedo_is_zero_over_a_night_hemisphere(alt_km in 200.0f64..2000.0, th in 0.0f64..3.1,
            ph in -3.1f64..3.1, a in 0.0f64..1.0, b in 0.0f64..1.0, nth in 0.0f64..3.1,
            nph in -3.1f64..3.1, half_deg in 1.0f64..90.0, albedo in 0.0f64..1.0) {
        let up = unit(th, ph);
        let r_km = up * (EARTH_RADIUS_KM + alt_km);
        // Visible cap: within acos(R / r) of the sub-satellite point. Its every point is in night
        // when the Sun is more than 90 deg plus that from the zenith.
        let cap_rad = (EARTH_RADIUS_KM / r_km.norm()).acos();
        let sun = away_from(&up, std::f64::consts::FRAC_PI_2 + cap_rad + NIGHT_MARGIN_RAD, a, b);
        let model = AlbedoModel::uniform(albedo).unwrap();
        let sources = model.sources(&r_km, &sun).unwrap();
        prop_assert!(sources.is_empty());
        let e = sources.irradiance_on(&unit(nth, nph), half_deg.to_radians());
        prop_assert!(e.abs() < COUNTS_TOL);
    }

    #[test]
    fn photodiode_with_albedo_never_reads_below_dark(alt_km in 200.0f64..2000.0, th in 0.0f64..3.1,
            ph in -3.1f64..3.1, sth in 0.0f64..3.1, sph in -3.1f64..3.1, nth in 0.0f64..3.1,
            nph in -3.1f64..3.1, half_deg in 1.0f64..90.0, illum in 0.0f64..1.0) {
        let r_km = unit(th, ph) * (EARTH_RADIUS_KM + alt_km);
        let sun = unit(sth, sph);
        let normal = unit(nth, nph);
        let model = AlbedoModel::uniform(0.3).unwrap();
        let albedo = model.sources(&r_km, &sun).unwrap().irradiance_on(&normal, half_deg.to_radians());
        // One frame for everything: body = the model's frame here.
        let pd = photodiode(normal, half_deg);
        let reading = output_noiseless(&pd, &PhotodiodeInput {
            sun_body_unit: sun,
            illum_fraction: illum,
            albedo_irradiance_rel: albedo,
        });
        prop_assert!(albedo >= 0.0);
        prop_assert!(reading.output_counts >= pd.dark_counts - COUNTS_TOL);
        if normal.angle(&sun) > pd.half_angle_rad.min(std::f64::consts::FRAC_PI_2) + 1e-9 {
            prop_assert!(reading.direct_counts.abs() < COUNTS_TOL);
        }
    }
}
