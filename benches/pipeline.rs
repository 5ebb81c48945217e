//! Benchmark of `calval calibrate` end to end, report included, on the simulated two-orbit 1 Hz
//! steady pass of 2017-10-02 (the simulation itself is outside the timing).
//! Run with `cargo bench --bench pipeline`.

use std::path::Path;

use calval::pipeline::{PipelineInputs, Quiet, run};
use calval::simulate::{Scenario, simulate};
use calval::spacecraft::Spacecraft;
use criterion::{Criterion, criterion_group, criterion_main};

fn two_orbits(c: &mut Criterion) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let spacecraft = root.join("calib/tns0-2/spacecraft.toml");
    let sc = Spacecraft::read_toml(&spacecraft).unwrap();
    let scenario = Scenario::read(&root.join("fixtures/scenarios/steady-2017-10-02.toml")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    simulate(&sc, &scenario)
        .unwrap()
        .write(&dir.path().join("pass"), &sc)
        .unwrap();
    let inputs = PipelineInputs::in_folder(
        &spacecraft,
        &dir.path().join("pass/telemetry.csv"),
        &scenario.tle,
        dir.path(),
    );
    let mut group = c.benchmark_group("calibrate");
    group.sample_size(10);
    group.bench_function("steady pass, two orbits at 1 Hz, report included", |b| {
        b.iter(|| run(&inputs, &mut Quiet).unwrap().attitude.history.len());
    });
    group.finish();
}

criterion_group!(benches, two_orbits);
criterion_main!(benches);
