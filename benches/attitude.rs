//! Benchmark of the attitude reconstruction: the steady two-orbit pass at 1 Hz (11 201 samples),
//! global search included, joint calibration from the true bias + 300 nT and an identity matrix.
//! Run with `cargo bench --bench attitude`.

use std::path::Path;

use calval::attitude::{AttitudeInput, FitSettings, MagCalibration, fit_attitude};
use calval::environment::EnvironmentModel;
use calval::geomag::IgrfModel;
use calval::orbit::{Orbit, TleFile};
use calval::simulate::{Scenario, simulate};
use calval::spacecraft::Spacecraft;
use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{Matrix3, Vector3};

fn two_orbits(c: &mut Criterion) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let sc = Spacecraft::read_toml(&root.join("calib/tns0-2/spacecraft.toml")).unwrap();
    let scenario = Scenario::read(&root.join("fixtures/scenarios/steady-2017-10-02.toml")).unwrap();
    let pass = simulate(&sc, &scenario).unwrap();
    let tle = TleFile::read(&scenario.tle).unwrap();
    let orbit = Orbit::new(tle.choose_for(&scenario.start).set).unwrap();
    let igrf = IgrfModel::igrf14().unwrap();
    let input =
        AttitudeInput::from_telemetry(&EnvironmentModel::new(&orbit, &igrf), &pass.telemetry)
            .unwrap();
    let b = pass.truth.magnetometer.bias_nt;
    let cal = MagCalibration {
        matrix: Matrix3::identity(),
        bias_nt: Vector3::new(b[0] + 300.0, b[1] - 300.0, b[2] + 300.0),
        dcm_body_to_mag: sc.magnetometer.dcm_body_to_mag,
        noise_sigma_nt: sc.magnetometer.noise_sigma_nt,
    };
    let settings = FitSettings::default();
    let mut group = c.benchmark_group("attitude");
    group.sample_size(10);
    group.bench_function(
        "steady pass, two orbits at 1 Hz, global search + joint calibration",
        |bch| {
            bch.iter(|| {
                fit_attitude(&input, &sc, &cal, &settings)
                    .unwrap()
                    .statistics
                    .samples
            });
        },
    );
    group.finish();
}

criterion_group!(benches, two_orbits);
criterion_main!(benches);
