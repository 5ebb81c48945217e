use super::*;
use proptest::prelude::*;

const DEG: f64 = PI / 180.0;
/// Midpoint-rule error of the default grid on the sphere-to-plate view factor (about 1e-4 measured).
const VIEW_FACTOR_TOL_REL: f64 = 1e-3;
/// Default grid against a 400 x 800 grid (the requirement of the albedo model).
const CONVERGENCE_TOL_REL: f64 = 0.01;
/// Floor for the convergence check where the irradiance itself is tiny (terminator, grazing), in E_sun.
const CONVERGENCE_TOL_ABS: f64 = 1e-4;
/// Angular margin for the cone-edge smoothing (half a cell of the default grid is below 3 deg).
const CONE_MARGIN_RAD: f64 = 5.0 * DEG;

fn r_sat(alt_km: f64) -> Vector3<f64> {
    Vector3::new(0.3, -0.5, 0.8).normalize() * (EARTH_RADIUS_KM + alt_km)
}

/// A unit vector at `angle_rad` from `axis` (unit), turned by `azimuth_rad` about it.
fn tilted(axis: &Vector3<f64>, angle_rad: f64, azimuth_rad: f64) -> Vector3<f64> {
    let (e1, e2) = perpendicular_basis(axis);
    let h = e1 * azimuth_rad.cos() + e2 * azimuth_rad.sin();
    axis * angle_rad.cos() + h * angle_rad.sin()
}

#[test]
fn view_factor_of_a_glowing_sphere_on_a_plate_facing_the_centre() {
    let model = AlbedoModel::uniform(DEFAULT_ALBEDO).unwrap();
    for alt_km in [300.0, 420.0, 1000.0, 5000.0, 35_786.0] {
        let r = r_sat(alt_km);
        let nadir = -r.normalize();
        let sources = model.sources_self_luminous(&r, 1.0).unwrap();
        let expected = (EARTH_RADIUS_KM / r.norm()).powi(2);
        let got = sources.irradiance_on(&nadir, FRAC_PI_2);
        println!(
            "view factor {alt_km} km: {got:.6} vs {expected:.6}, rel {:.1e}",
            got / expected - 1.0
        );
        assert!(
            (got / expected - 1.0).abs() < VIEW_FACTOR_TOL_REL,
            "{alt_km} km: {got} vs {expected}"
        );
    }
}

#[test]
fn view_factor_of_a_tilted_plate_that_sees_the_whole_sphere() {
    // F = (R/r)^2 cos(beta) while the plate's plane does not cut the sphere: beta <= 90 deg - eta_max.
    let model = AlbedoModel::uniform(DEFAULT_ALBEDO).unwrap();
    for (alt_km, beta_deg) in [(420.0, 15.0), (5000.0, 40.0), (35_786.0, 75.0)] {
        let r = r_sat(alt_km);
        let normal = tilted(&-r.normalize(), beta_deg * DEG, 0.7);
        let got = model
            .sources_self_luminous(&r, 1.0)
            .unwrap()
            .irradiance_on(&normal, FRAC_PI_2);
        let expected = (EARTH_RADIUS_KM / r.norm()).powi(2) * (beta_deg * DEG).cos();
        println!(
            "tilted view factor {alt_km} km {beta_deg} deg: {got:.6} vs {expected:.6}, rel {:.1e}",
            got / expected - 1.0
        );
        assert!(
            (got / expected - 1.0).abs() < VIEW_FACTOR_TOL_REL,
            "{alt_km} km {beta_deg} deg: {got} vs {expected}"
        );
    }
}

/// (Sun angle from the local vertical at the sub-satellite point, normal tilt from nadir, half angle,
/// azimuth of the normal's tilt from the Sun's), deg.
const GEOMETRIES_DEG: [(f64, f64, f64, f64); 8] = [
    (0.0, 0.0, 90.0, 0.0),
    (0.0, 0.0, 60.0, 0.0),
    (60.0, 30.0, 60.0, 45.0),
    (85.0, 45.0, 60.0, 45.0),
    (30.0, 70.0, 60.0, 120.0),
    (100.0, 60.0, 60.0, 0.0),
    (45.0, 90.0, 60.0, 0.0),
    (70.0, 50.0, 30.0, 180.0),
];

#[test]
fn default_grid_is_within_one_percent_of_a_fine_grid() {
    let coarse = AlbedoModel::uniform(DEFAULT_ALBEDO).unwrap();
    let fine = AlbedoModel::new(
        AlbedoSettings {
            rings: 400,
            sectors: 800,
        },
        UniformAlbedo::default(),
    )
    .unwrap();
    let r = r_sat(420.0);
    let up = r.normalize();
    for (sun_deg, tilt_deg, half_deg, az_deg) in GEOMETRIES_DEG {
        let sun = tilted(&up, sun_deg * DEG, 0.3);
        // tilted(-up, ..) turns the other way about the reversed axis: PI - az keeps "towards the Sun" at 0.
        let normal = tilted(&-up, tilt_deg * DEG, PI - 0.3 - az_deg * DEG);
        let e_coarse = coarse
            .sources(&r, &sun)
            .unwrap()
            .irradiance_on(&normal, half_deg * DEG);
        let e_fine = fine
            .sources(&r, &sun)
            .unwrap()
            .irradiance_on(&normal, half_deg * DEG);
        let err = (e_coarse - e_fine).abs();
        println!(
            "sun {sun_deg} tilt {tilt_deg} half {half_deg}: fine {e_fine:.5} default {e_coarse:.5} rel {:.2e}",
            err / e_fine
        );
        assert!(
            err < CONVERGENCE_TOL_REL * e_fine || err < CONVERGENCE_TOL_ABS,
            "{sun_deg} {tilt_deg}: {e_coarse} vs {e_fine}"
        );
    }
}

#[test]
fn nadir_plate_under_an_overhead_sun_gets_about_a_quarter() {
    // Paper section 2.2: albedo adds up to 30 % of I0. With a = 0.3 at 420 km the nadir plate gets
    // a (R/r)^2 < 0.3 times a factor below 1 from the solar zenith angle away from the sub-satellite point.
    let model = AlbedoModel::uniform(DEFAULT_ALBEDO).unwrap();
    let r = r_sat(420.0);
    let e = model
        .sources(&r, &r.normalize())
        .unwrap()
        .irradiance_on(&-r.normalize(), FRAC_PI_2);
    assert!((0.2..0.3).contains(&e), "{e}");
}

#[test]
fn map_reflectivity_is_used() {
    // A closure that is bright only in the northern hemisphere of the frame.
    let north_only = |p: &Vector3<f64>| if p.z > 0.0 { 0.3 } else { 0.0 };
    let map = AlbedoModel::new(AlbedoSettings::default(), north_only).unwrap();
    let uniform = AlbedoModel::uniform(0.3).unwrap();
    let r = Vector3::new(EARTH_RADIUS_KM + 420.0, 0.0, 0.0); // above the equator
    let (n, sun) = (-Vector3::x(), Vector3::x());
    let half = map.sources(&r, &sun).unwrap().irradiance_on(&n, FRAC_PI_2);
    let full = uniform
        .sources(&r, &sun)
        .unwrap()
        .irradiance_on(&n, FRAC_PI_2);
    assert!((half / full - 0.5).abs() < 0.01, "{half} {full}");
}

#[test]
fn rejects_bad_inputs() {
    let model = AlbedoModel::uniform(0.3).unwrap();
    assert!(matches!(
        model.sources(&Vector3::new(6000.0, 0.0, 0.0), &Vector3::x()),
        Err(AlbedoError::InsideEarth { .. })
    ));
    assert!(matches!(
        model.sources(&r_sat(420.0), &Vector3::zeros()),
        Err(AlbedoError::SunDirection { .. })
    ));
    assert!(
        model
            .sources(&Vector3::new(f64::NAN, 0.0, 0.0), &Vector3::x())
            .is_err()
    );
    assert!(AlbedoModel::uniform(1.5).is_err());
    assert!(
        AlbedoModel::new(
            AlbedoSettings {
                rings: 0,
                sectors: 10
            },
            UniformAlbedo::default()
        )
        .is_err()
    );
    assert!(
        AlbedoModel::new(
            AlbedoSettings {
                rings: usize::MAX,
                sectors: 10
            },
            UniformAlbedo::default()
        )
        .is_err()
    );
    let sources = model
        .sources(&r_sat(420.0), &r_sat(1.0).normalize())
        .unwrap();
    let nadir = -r_sat(1.0).normalize();
    assert!(sources.irradiance_on(&Vector3::zeros(), 1.0).abs() < 1e-300);
    assert!(sources.irradiance_on(&nadir, 0.0).abs() < 1e-300);
    assert!(sources.irradiance_on(&nadir, f64::NAN).abs() < 1e-300);
}

proptest! {
    #[test]
    fn dark_cap_gives_nothing(alt_km in 200.0f64..2000.0, extra_deg in 0.5f64..60.0, az in 0.0f64..6.0,
            tilt_deg in 0.0f64..180.0) {
        let r = r_sat(alt_km);
        let up = r.normalize();
        let theta_max_rad = (EARTH_RADIUS_KM / r.norm()).acos();
        let sun_angle_rad = (FRAC_PI_2 + theta_max_rad + extra_deg * DEG).min(PI);
        let sources = AlbedoModel::uniform(0.3).unwrap().sources(&r, &tilted(&up, sun_angle_rad, az)).unwrap();
        prop_assert!(sources.is_empty());
        prop_assert!(sources.irradiance_on(&tilted(&-up, tilt_deg * DEG, az), FRAC_PI_2).abs() < 1e-300);
    }

    #[test]
    fn irradiance_is_never_negative(alt_km in 200.0f64..40000.0, sun_deg in 0.0f64..180.0, tilt_deg in 0.0f64..180.0,
            half_deg in 0.0f64..180.0, az1 in 0.0f64..6.0, az2 in 0.0f64..6.0) {
        let r = r_sat(alt_km);
        let up = r.normalize();
        let sources = AlbedoModel::uniform(0.3).unwrap().sources(&r, &tilted(&up, sun_deg * DEG, az1)).unwrap();
        let e = sources.irradiance_on(&tilted(&-up, tilt_deg * DEG, az2), half_deg * DEG);
        prop_assert!(e >= 0.0);
        prop_assert!(e < 1.0);
    }

    #[test]
    fn sensor_looking_away_from_the_earth_gets_nothing(alt_km in 200.0f64..40000.0, tilt_deg in 0.0f64..180.0,
            half_deg in 1.0f64..180.0, az in 0.0f64..6.0) {
        // The Earth fills directions within eta_max of nadir; a cone of half angle h about a normal at
        // tau from zenith reaches down to 180 deg - tau - h from nadir, and the cosine response stops at
        // 90 deg from the normal whatever h: nothing is seen when min(h, 90 deg) + tau < 180 deg - eta_max.
        let r = r_sat(alt_km);
        let up = r.normalize();
        let eta_max_rad = (EARTH_RADIUS_KM / r.norm()).asin();
        let (tau, h) = (tilt_deg * DEG, half_deg * DEG);
        prop_assume!(h.min(FRAC_PI_2) + tau + CONE_MARGIN_RAD < PI - eta_max_rad);
        let sources = AlbedoModel::uniform(0.3).unwrap().sources(&r, &up).unwrap();
        prop_assert!(sources.irradiance_on(&tilted(&up, tau, az), h).abs() < 1e-300);
    }
}

/// The definition summed cell by cell: every sunlit cell's direction from the satellite built
/// as a vector, `weight cos(phi)` times its inside fraction of the cone (1 for the hemisphere).
fn cell_by_cell(sources: &AlbedoSources, normal: &Vector3<f64>, half_rad: f64) -> f64 {
    let n = normal.normalize();
    let (sin_h, cos_h) = half_rad.sin_cos();
    let mut sum = 0.0;
    for ring in &sources.rings {
        for i in ring.cells.clone() {
            let h = sources.e1 * sources.cos_az[i] + sources.e2 * sources.sin_az[i];
            let dir = h * ring.sin_eta - sources.up * ring.cos_eta;
            let cos_phi = n.dot(&dir);
            if cos_phi > 0.0 {
                let fraction = if half_rad >= FRAC_PI_2 {
                    1.0
                } else {
                    (0.5 + (cos_phi - cos_h) / (sin_h * ring.size_rad)).clamp(0.0, 1.0)
                };
                sum += sources.weight[i] * cos_phi * fraction;
            }
        }
    }
    sum
}

proptest! {
    /// The rings skipped as wholly outside the cone and summed at once as wholly inside give the
    /// cell-by-cell sum (round-off), from low orbit to geostationary, for any Sun, normal and cone.
    #[test]
    fn ring_sums_are_the_cell_by_cell_sum(alt_km in 200.0f64..40000.0, sun_deg in 0.0f64..180.0,
            tilt_deg in 0.0f64..180.0, half_deg in 0.5f64..180.0, az1 in 0.0f64..6.3,
            az2 in 0.0f64..6.3) {
        let r = r_sat(alt_km);
        let up = r.normalize();
        let sources = AlbedoModel::uniform(0.3).unwrap()
            .sources(&r, &tilted(&up, sun_deg * DEG, az1)).unwrap();
        let normal = tilted(&-up, tilt_deg * DEG, az2);
        let fast = sources.irradiance_on(&normal, half_deg * DEG);
        let reference = cell_by_cell(&sources, &normal, half_deg * DEG);
        prop_assert!((fast - reference).abs() <= 1e-13 + 1e-12 * reference, "{} vs {}", fast, reference);
    }
}
