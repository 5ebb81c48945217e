//! Benchmarks of the environment models: IGRF-14 evaluations per second (position to field) and
//! the environment of a whole day at 1 s steps. Run with `cargo bench --bench environment`.

use std::hint::black_box;
use std::path::Path;

use calval::environment::EnvironmentModel;
use calval::frames::{self, Geodetic};
use calval::geomag::IgrfModel;
use calval::orbit::{Orbit, TleFile};
use calval::time::Epoch;
use criterion::{Criterion, Throughput, criterion_group, criterion_main};

const N_POINTS: usize = 10_000;

/// Points spread over the globe between 0 and 1000 km (a Weyl sequence, deterministic).
fn positions_ecef_km() -> Vec<nalgebra::Vector3<f64>> {
    (0..N_POINTS)
        .map(|k| {
            let (u, v, w) = (
                (k as f64 * 0.618_034) % 1.0,
                (k as f64 * 0.754_878) % 1.0,
                (k as f64 * 0.569_840) % 1.0,
            );
            let g = Geodetic {
                lat_gd_rad: (2.0 * u - 1.0).asin(),
                lon_rad: (2.0 * v - 1.0) * std::f64::consts::PI,
                alt_km: 1000.0 * w,
            };
            frames::geodetic_to_ecef_km(&g)
        })
        .collect()
}

fn igrf(c: &mut Criterion) {
    let model = IgrfModel::igrf14().unwrap();
    let coefficients = model.at_decimal_year(2017.75).unwrap();
    let points = positions_ecef_km();
    let mut group = c.benchmark_group("igrf14");
    group.throughput(Throughput::Elements(N_POINTS as u64));
    group.bench_function("field_ecef_nt (position to field, degree 13)", |b| {
        b.iter(|| {
            points
                .iter()
                .map(|r| coefficients.field_ecef_nt(black_box(r)).unwrap().x)
                .sum::<f64>()
        });
    });
    group.finish();
}

fn env_one_day(c: &mut Criterion) {
    let file =
        TleFile::read(&Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/tle/iss-2017.tle"))
            .unwrap();
    let start = Epoch::parse_iso8601("2017-10-02T00:00:00Z").unwrap();
    let orbit = Orbit::new(file.choose_for(&start).set).unwrap();
    let igrf = IgrfModel::igrf14().unwrap();
    let mut group = c.benchmark_group("env");
    group.sample_size(10);
    group.throughput(Throughput::Elements(86_401));
    group.bench_function("one day at 1 s (SGP4, IGRF, Sun, shadow)", |b| {
        b.iter(|| {
            EnvironmentModel::new(&orbit, &igrf)
                .series(&start, 86_400.0, 1.0)
                .unwrap()
                .len()
        });
    });
    group.finish();
}

criterion_group!(benches, igrf, env_one_day);
criterion_main!(benches);
