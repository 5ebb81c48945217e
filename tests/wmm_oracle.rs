//! IGRF-14 against a second, independent main-field model: NOAA's WMM2025 (the
//! `world_magnetic_model` crate, f32, valid 2025-2030 up to 850 km). The two models are fitted to
//! different data sets, so they agree only to tens of nT, which is what this checks: a frame or sign
//! error here would show as thousands.

use calval::frames::Geodetic;
use calval::geomag::IgrfModel;
use calval::time::Epoch;
use world_magnetic_model::GeomagneticField;
use world_magnetic_model::time::Date;
use world_magnetic_model::uom::si::angle::degree;
use world_magnetic_model::uom::si::f32::{Angle, Length};
use world_magnetic_model::uom::si::length::kilometer;
use world_magnetic_model::uom::si::magnetic_flux_density::nanotesla;

const MODEL_DIFFERENCE_MAX_NT: f64 = 100.0; // IGRF-14 vs WMM2025: seen 68 nT at most
const MODEL_DIFFERENCE_RMS_NT: f64 = 20.0; // seen 7.7 nT

#[test]
fn igrf14_agrees_with_wmm2025() {
    let model = IgrfModel::igrf14().unwrap();
    let (mut sum_sq, mut n, mut worst) = (0.0, 0usize, 0.0f64);
    for (year, day) in [(2025, 100), (2026, 200), (2028, 1), (2029, 300)] {
        let epoch = Epoch::from_calendar(year, 1, 1, 0, 0, 0.0)
            .unwrap()
            .add_seconds(f64::from(day - 1) * 86_400.0)
            .unwrap();
        let c = model.at(&epoch).unwrap();
        for lat in (-80..=80).step_by(20) {
            for lon in (-180..180).step_by(30) {
                for alt_km in [0.0, 420.0, 850.0] {
                    let wmm = GeomagneticField::new(
                        Length::new::<kilometer>(alt_km as f32),
                        Angle::new::<degree>(lat as f32),
                        Angle::new::<degree>(lon as f32),
                        Date::from_ordinal_date(year, day as u16).unwrap(),
                    )
                    .unwrap();
                    let g = Geodetic {
                        lat_gd_rad: f64::from(lat).to_radians(),
                        lon_rad: f64::from(lon).to_radians(),
                        alt_km,
                    };
                    let b = c.field_ned_nt(&g).unwrap();
                    let w = [wmm.x(), wmm.y(), wmm.z()].map(|v| f64::from(v.get::<nanotesla>()));
                    for k in 0..3 {
                        let d = b[k] - w[k];
                        worst = worst.max(d.abs());
                        sum_sq += d * d;
                        n += 1;
                    }
                }
            }
        }
    }
    let rms = (sum_sq / n as f64).sqrt();
    println!("IGRF-14 - WMM2025 over {n} components: rms {rms:.1} nT, max {worst:.1} nT");
    assert!(
        worst < MODEL_DIFFERENCE_MAX_NT,
        "max difference {worst:.1} nT"
    );
    assert!(rms < MODEL_DIFFERENCE_RMS_NT, "rms difference {rms:.1} nT");
}
