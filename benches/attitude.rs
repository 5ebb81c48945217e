//! Benchmark of the attitude reconstruction: the steady two-orbit pass at 1 Hz (11 201 samples),
//! global search included, joint calibration from the true bias + 300 nT and an identity matrix;
//! and one propagation of the fit's motion model over that pass, in `f64` (a residual) and with
//! jets of 3 directions (half a Jacobian, the two halves run in parallel). Run with `cargo bench
//! --bench attitude`.

use std::path::Path;

use calval::attitude::model::FitDynamics;
use calval::attitude::{AttitudeInput, FitSettings, MagCalibration, fit_attitude};
use calval::dynamics::jet::Jet;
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
    let dynamics = FitDynamics::new(&sc, settings.torques).unwrap();
    let t_s = input.offsets_s();
    let (q0, w0) = ([1.0, 0.0, 0.0, 0.0], [0.001, -0.002, 0.0015]);
    group.bench_function("one propagation over the pass, f64", |bch| {
        bch.iter(|| {
            dynamics
                .propagate(&input.table, q0, w0, 1.0, None, None, 0.0, &t_s, 1.0)
                .unwrap()
                .q_orb_to_body
                .len()
        });
    });
    let jq0 = q0.map(Jet::<3>::constant);
    let jw0 = [0, 1, 2].map(|i| Jet::<3>::variable(w0[i], i));
    group.bench_function(
        "one propagation over the pass, jets of 3 directions",
        |bch| {
            bch.iter(|| {
                dynamics
                    .propagate(
                        &input.table,
                        jq0,
                        jw0,
                        Jet::constant(1.0),
                        None,
                        None,
                        0.0,
                        &t_s,
                        1.0,
                    )
                    .unwrap()
                    .q_orb_to_body
                    .len()
            });
        },
    );
    group.finish();
}

criterion_group!(benches, two_orbits);
criterion_main!(benches);
