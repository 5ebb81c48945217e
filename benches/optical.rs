//! Speed of the optical calibration on the steady two-orbit pass at 1 Hz (11 201 samples): the
//! albedo table of six photodiodes (the sensor-independent sources once per sample, summed for every
//! photodiode; target under 1 s) and the whole calibration (albedo table, six photodiode fits, Sun
//! directions, UV, IR). Run: `cargo bench --bench optical` (`RAYON_NUM_THREADS=1` for one core).

use std::hint::black_box;
use std::path::PathBuf;

use calval::calibrate::optical::{
    EarthAlbedo, OpticalInputs, OpticalSample, OpticalSettings, PassGeometry, calibrate,
};
use calval::environment::EnvironmentModel;
use calval::frames::from_paper_components;
use calval::geomag::IgrfModel;
use calval::orbit::{Orbit, TleFile};
use calval::sensors::albedo::DEFAULT_ALBEDO;
use calval::simulate::{Scenario, simulate};
use calval::spacecraft::Spacecraft;
use criterion::{Criterion, criterion_group, criterion_main};

fn optical(c: &mut Criterion) {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let (Ok(sc), Ok(scenario)) = (
        Spacecraft::read_toml(&root.join("calib/tns0-2/spacecraft.toml")),
        Scenario::read(&root.join("fixtures/scenarios/steady-2017-10-02.toml")),
    ) else {
        return;
    };
    let (Ok(pass), Ok(tle), Ok(igrf)) = (
        simulate(&sc, &scenario),
        TleFile::read(&scenario.tle),
        IgrfModel::igrf14(),
    ) else {
        return;
    };
    let Ok(orbit) = Orbit::new(tle.choose_for(&scenario.start).set) else {
        return;
    };
    let model = EnvironmentModel::new(&orbit, &igrf);
    let samples: Vec<OpticalSample> = pass
        .telemetry
        .times
        .iter()
        .filter_map(|t| model.sample(t).ok().map(|s| OpticalSample::from(&s)))
        .collect();
    let q: Vec<_> = pass
        .truth
        .samples
        .q_orb_to_body
        .iter()
        .map(|l| from_paper_components(*l))
        .collect();
    let settings = OpticalSettings::default();
    let Ok(albedo) = EarthAlbedo::uniform(DEFAULT_ALBEDO, settings.albedo_grid) else {
        return;
    };
    let mut group = c.benchmark_group("optical");
    group
        .sample_size(10)
        .measurement_time(std::time::Duration::from_secs(10));
    group.bench_function("albedo_table_six_photodiodes_11201_samples", |b| {
        b.iter(|| {
            PassGeometry::new(black_box(&samples), &q, &sc.photodiodes, &albedo).map(|g| g.len())
        });
    });
    let inputs = OpticalInputs {
        telemetry: &pass.telemetry,
        samples: &samples,
        q_orb_to_body: &q,
        spacecraft: &sc,
    };
    group.bench_function("calibrate_all_11201_samples", |b| {
        b.iter(|| calibrate(black_box(&inputs), &albedo, &settings).map(|r| r.photodiodes.len()));
    });
    group.finish();
}

criterion_group!(benches, optical);
criterion_main!(benches);
