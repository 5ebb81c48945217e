//! The data-quality screening of issue 11 (`validate::screen::screen`: range, saturation, stuck
//! values, magnetometer spikes and bursts) on the simulated two-orbit 1 Hz steady pass, clean and
//! with the fault model on; to set beside `calval calibrate` on the same pass (benches/pipeline.rs).
//! Run with `cargo bench --bench screen`.

use std::path::Path;

use calval::pipeline::column_names;
use calval::simulate::{Scenario, simulate};
use calval::spacecraft::Spacecraft;
use calval::validate::screen::{Source, screen};
use criterion::{Criterion, criterion_group, criterion_main};

fn steady(c: &mut Criterion) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let sc = Spacecraft::read_toml(&root.join("calib/tns0-2/spacecraft.toml")).unwrap();
    let names = column_names(&sc);
    let mut group = c.benchmark_group("screen");
    for name in ["steady-2017-10-02", "steady-2017-10-02-faulty"] {
        let scenario =
            Scenario::read(&root.join(format!("fixtures/scenarios/{name}.toml"))).unwrap();
        let t = simulate(&sc, &scenario).unwrap().telemetry;
        let lines: Vec<u64> = (0..t.times.len() as u64).map(|k| k + 2).collect();
        let source = Source {
            path: Path::new("telemetry.csv"),
            lines: &lines,
        };
        group.bench_function(format!("{name}, {} samples", t.times.len()), |b| {
            b.iter(|| screen(&t, &sc, &names, &source).unwrap().count());
        });
    }
    group.finish();
}

criterion_group!(benches, steady);
criterion_main!(benches);
