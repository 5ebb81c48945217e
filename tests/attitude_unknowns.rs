//! The extra unknowns of the attitude fit (issue 5): the telemetry time offset, against a pass whose
//! time stamps were shifted from the truth's.

use std::path::Path;

use calval::attitude::{AttitudeInput, FitSettings, FitStatus, MagCalibration, fit_attitude};
use calval::environment::EnvironmentModel;
use calval::geomag::IgrfModel;
use calval::orbit::{Orbit, TleFile};
use calval::simulate::{Scenario, simulate};
use calval::spacecraft::Spacecraft;
use nalgebra::{Matrix3, Vector3};

/// The estimate must lie within this many of its sigmas of the truth.
const Z_MAX: f64 = 3.0;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// Fits the steady pass whose stamps are `true time - offset_s`, with the time offset unknown on.
fn fit_shifted(offset_s: f64) -> calval::attitude::AttitudeFit {
    let sc = Spacecraft::read_toml(&root().join("calib/tns0-2/spacecraft.toml")).unwrap();
    let scen = Scenario::read(&root().join("fixtures/scenarios/steady-2017-10-02.toml")).unwrap();
    let pass = simulate(&sc, &scen).unwrap();
    let mut telemetry = pass.telemetry.clone();
    for t in &mut telemetry.times {
        *t = t.add_seconds(-offset_s).unwrap();
    }
    let tle = TleFile::read(&scen.tle).unwrap();
    let orbit = Orbit::new(tle.choose_for(&scen.start).set).unwrap();
    let igrf = IgrfModel::igrf14().unwrap();
    let input =
        AttitudeInput::from_telemetry(&EnvironmentModel::new(&orbit, &igrf), &telemetry).unwrap();
    let m = pass.truth.magnetometer.matrix;
    let cal = MagCalibration {
        matrix: Matrix3::from_fn(|r, c| m[r][c]),
        bias_nt: Vector3::from(pass.truth.magnetometer.bias_nt),
        dcm_body_to_mag: sc.magnetometer.dcm_body_to_mag,
        noise_sigma_nt: sc.magnetometer.noise_sigma_nt,
    };
    let settings = FitSettings {
        fit_time_offset: true,
        ..FitSettings::default()
    };
    fit_attitude(&input, &sc, &cal, &settings).unwrap()
}

#[test]
fn the_time_offset_of_shifted_stamps_is_found_within_its_sigma() {
    for offset_s in [0.0, 3.0, -2.0] {
        let fit = fit_shifted(offset_s);
        let (est, sigma) = (
            fit.xi.time_offset_s.unwrap(),
            fit.xi.time_offset_sigma_s.unwrap(),
        );
        eprintln!(
            "offset {offset_s} s: estimated {est:.3} +- {sigma:.3} s, {:?}, chi2 {:.3}",
            fit.status, fit.statistics.chi2_reduced
        );
        assert_eq!(fit.status, FitStatus::Converged);
        assert!(
            (est - offset_s).abs() < Z_MAX * sigma,
            "offset {offset_s} s: {est} +- {sigma} s"
        );
    }
}
