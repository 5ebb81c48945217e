//! The environment models against independent references under fixtures/ (each file's header says
//! where it came from and the command that regenerates it).

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use calval::environment::shadow_events;
use calval::frames::{self, Geodetic, Spherical};
use calval::geomag::IgrfModel;
use calval::orbit::{Orbit, TleFile};
use calval::sun;
use calval::time::Epoch;
use nalgebra::Vector3;

const IGRF_TOL_NT: f64 = 0.5; // per component, issue budget; includes ppigrf's linear-in-days interpolation
const SGP4_POS_TOL_KM: f64 = 1e-6; // same algorithm in two implementations: round-off only
const SGP4_VEL_TOL_KM_S: f64 = 1e-9;
const ECEF_TOL_KM: f64 = 1e-3; // 1 m, issue budget for TEME -> Earth-fixed -> geodetic
const LATLON_TOL_DEG: f64 = 1e-8; // about 1 mm on the ground
const GMST_TOL_DEG: f64 = 1e-7; // 0.4 mas: polynomial round-off
const SUN_TOL_DEG: f64 = 0.01; // accuracy of the Astronomical Almanac low-precision formula
const ECLIPSE_TOL_S: f64 = 2.0; // issue budget

fn fixture(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fixtures")
        .join(rel)
}

/// Rows of a fixture CSV (comment lines start with '#') as maps from column to text.
fn rows(rel: &str) -> Vec<HashMap<String, String>> {
    let mut reader = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .from_path(fixture(rel))
        .expect("fixture present");
    let header: Vec<String> = reader
        .headers()
        .unwrap()
        .iter()
        .map(str::to_owned)
        .collect();
    let rows: Vec<_> = reader
        .records()
        .map(|r| {
            header
                .iter()
                .cloned()
                .zip(r.unwrap().iter().map(str::to_owned))
                .collect()
        })
        .collect();
    assert!(!rows.is_empty(), "{rel} has no rows");
    rows
}

fn num(row: &HashMap<String, String>, key: &str) -> f64 {
    row[key]
        .parse()
        .unwrap_or_else(|_| panic!("{key} = {}", row[key]))
}

fn time(row: &HashMap<String, String>) -> Epoch {
    Epoch::parse_iso8601(&row["time"]).unwrap()
}

fn tles() -> TleFile {
    TleFile::read(&fixture("tle/iss-2017.tle")).unwrap()
}

#[test]
fn igrf_geodetic_matches_ppigrf() {
    let model = IgrfModel::igrf14().unwrap();
    let mut worst: f64 = 0.0;
    let table = rows("igrf/reference_geodetic.csv");
    assert!(table.len() >= 100);
    for row in &table {
        let c = model.at(&time(row)).unwrap();
        let g = Geodetic {
            lat_gd_rad: num(row, "lat_gd_deg").to_radians(),
            lon_rad: num(row, "lon_deg").to_radians(),
            alt_km: num(row, "alt_km"),
        };
        let b = c.field_ned_nt(&g).unwrap();
        let expected = Vector3::new(num(row, "b_n_nt"), num(row, "b_e_nt"), num(row, "b_d_nt"));
        let err = (b - expected).abs().max();
        worst = worst.max(err);
        assert!(
            err < IGRF_TOL_NT,
            "{row:?}: calval {b:?}, error {err:.3} nT"
        );
    }
    println!(
        "IGRF geodetic: {} points, worst component error {worst:.4} nT",
        table.len()
    );
}

#[test]
fn igrf_geocentric_matches_ppigrf() {
    let model = IgrfModel::igrf14().unwrap();
    for row in rows("igrf/reference_geocentric.csv") {
        let c = model.at(&time(&row)).unwrap();
        let s = Spherical {
            r_km: num(&row, "r_km"),
            colat_rad: num(&row, "colat_deg").to_radians(),
            lon_rad: num(&row, "lon_deg").to_radians(),
        };
        let b = c.field_spherical_nt(&s).unwrap();
        let expected = Vector3::new(
            num(&row, "b_r_nt"),
            num(&row, "b_theta_nt"),
            num(&row, "b_phi_nt"),
        );
        assert!(
            (b - expected).abs().max() < IGRF_TOL_NT,
            "{row:?}: calval {b:?}"
        );
    }
}

#[test]
fn sgp4_matches_python_sgp4() {
    let file = tles();
    let orbits: Vec<Orbit> = file.sets().iter().map(|s| Orbit::new(s).unwrap()).collect();
    for row in rows("orbit/sgp4_reference.csv") {
        let orbit = &orbits[num(&row, "tle_index") as usize];
        let (r, v) = orbit.propagate_minutes(num(&row, "tsince_min")).unwrap();
        let r_ref = Vector3::new(num(&row, "x_km"), num(&row, "y_km"), num(&row, "z_km"));
        let v_ref = Vector3::new(
            num(&row, "vx_km_s"),
            num(&row, "vy_km_s"),
            num(&row, "vz_km_s"),
        );
        assert!((r - r_ref).norm() < SGP4_POS_TOL_KM, "{row:?}: {r:?}");
        assert!((v - v_ref).norm() < SGP4_VEL_TOL_KM_S, "{row:?}: {v:?}");
    }
}

#[test]
fn teme_to_ecef_to_geodetic_matches_erfa() {
    for row in rows("orbit/teme_to_geodetic.csv") {
        let t = time(&row);
        let r_teme = Vector3::new(
            num(&row, "x_teme_km"),
            num(&row, "y_teme_km"),
            num(&row, "z_teme_km"),
        );
        let r_ecef = frames::dcm_teme_to_ecef(t.gmst_rad()) * r_teme;
        let r_ref = Vector3::new(
            num(&row, "x_ecef_km"),
            num(&row, "y_ecef_km"),
            num(&row, "z_ecef_km"),
        );
        assert!((r_ecef - r_ref).norm() < ECEF_TOL_KM, "{row:?}: {r_ecef:?}");
        let g = frames::ecef_to_geodetic(&r_ref);
        let dlon =
            (g.lon_rad.to_degrees() - num(&row, "lon_deg") + 540.0).rem_euclid(360.0) - 180.0;
        assert!(
            (g.lat_gd_rad.to_degrees() - num(&row, "lat_gd_deg")).abs() < LATLON_TOL_DEG,
            "{row:?}"
        );
        let at_pole = num(&row, "lat_gd_deg").abs() > 89.999_999;
        assert!(
            at_pole || dlon.abs() < LATLON_TOL_DEG,
            "{row:?}: lon {}",
            g.lon_rad.to_degrees()
        );
        assert!(
            (g.alt_km - num(&row, "alt_km")).abs() < ECEF_TOL_KM,
            "{row:?}: alt {}",
            g.alt_km
        );
    }
}

#[test]
fn gmst_matches_erfa_gmst82() {
    for row in rows("time/gmst_reference.csv") {
        let t = time(&row);
        assert!(
            (t.julian_date_utc() - num(&row, "jd_utc")).abs() < 1e-8,
            "{row:?}"
        );
        let d =
            (t.gmst_rad().to_degrees() - num(&row, "gmst_deg") + 540.0).rem_euclid(360.0) - 180.0;
        assert!(d.abs() < GMST_TOL_DEG, "{row:?}: {d:e} deg");
    }
}

#[test]
fn sun_direction_matches_astropy() {
    let mut worst: f64 = 0.0;
    for row in rows("sun/sun_reference.csv") {
        let s = sun::sun_unit_teme(&time(&row));
        let r = Vector3::new(num(&row, "x"), num(&row, "y"), num(&row, "z"));
        let err_deg = s.angle(&r).to_degrees();
        worst = worst.max(err_deg);
        assert!(err_deg < SUN_TOL_DEG, "{row:?}: {err_deg:.5} deg");
    }
    println!("Sun direction: worst error {worst:.5} deg");
}

#[test]
fn eclipse_times_match_an_independent_computation() {
    let file = tles();
    let reference = rows("sun/eclipse_reference.csv");
    let set = &file.sets()[num(&reference[0], "tle_index") as usize];
    let orbit = Orbit::new(set).unwrap();
    let start = Epoch::parse_iso8601("2017-10-02T00:00:00Z").unwrap();
    let events = shadow_events(&orbit, &start, 86_400.0, 30.0).unwrap();
    assert_eq!(events.len(), reference.len(), "{events:?}");
    let mut worst: f64 = 0.0;
    for ((kind, t), row) in events.iter().zip(&reference) {
        assert_eq!(kind.name(), row["kind"]);
        let dt = t.seconds_since(&time(row)).abs();
        worst = worst.max(dt);
        assert!(dt < ECLIPSE_TOL_S, "{row:?}: calval {t}");
    }
    println!(
        "Eclipse events: {} events, worst timing error {worst:.3} s",
        events.len()
    );
}
