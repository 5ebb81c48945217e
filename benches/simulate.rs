//! Benchmark of the telemetry simulator: the two-orbit 1 Hz steady pass of 2017-10-02 with every
//! sensor, albedo included (SGP4, IGRF, Sun, dynamics with 24 rods, six photodiodes, UV, IR).
//! Run with `cargo bench --bench simulate`.

use std::path::Path;

use calval::simulate::{Scenario, simulate};
use calval::spacecraft::Spacecraft;
use criterion::{Criterion, criterion_group, criterion_main};

fn two_orbits(c: &mut Criterion) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let sc = Spacecraft::read_toml(&root.join("calib/tns0-2/spacecraft.toml")).unwrap();
    let scenario = Scenario::read(&root.join("fixtures/scenarios/steady-2017-10-02.toml")).unwrap();
    let mut group = c.benchmark_group("simulate");
    group.sample_size(10);
    group.bench_function("steady pass, two orbits at 1 Hz, all sensors", |b| {
        b.iter(|| simulate(&sc, &scenario).unwrap().telemetry.times.len());
    });
    group.finish();
}

criterion_group!(benches, two_orbits);
criterion_main!(benches);
