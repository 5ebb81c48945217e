//! Speed of the albedo model: six photodiodes over two orbits at 1 Hz (11000 samples); budget 1 s.
//! Run: `cargo bench --bench albedo`.

use std::hint::black_box;

use calval::sensors::albedo::{AlbedoModel, DEFAULT_ALBEDO, EARTH_RADIUS_KM};
use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{Rotation3, Vector3};

const SAMPLES: usize = 11_000;

fn two_orbits(model: &AlbedoModel) -> f64 {
    let normals = [
        Vector3::x(),
        -Vector3::x(),
        Vector3::y(),
        -Vector3::y(),
        Vector3::z(),
        -Vector3::z(),
    ];
    let sun = Vector3::new(0.6, 0.7, 0.3).normalize();
    let (sin_i, cos_i) = 51.7f64.to_radians().sin_cos();
    let half_angle_rad = 60.0f64.to_radians();
    let mut total = 0.0;
    for k in 0..SAMPLES {
        let t_s = k as f64;
        let u = t_s * 1.14e-3; // argument of latitude, ISS orbital rate
        let r_km =
            Vector3::new(u.cos(), u.sin() * cos_i, u.sin() * sin_i) * (EARTH_RADIUS_KM + 420.0);
        let rot = Rotation3::from_axis_angle(&Vector3::y_axis(), t_s * 0.02); // tumbling body
        let Ok(sources) = model.sources(&r_km, &sun) else {
            continue;
        };
        total += normals
            .iter()
            .map(|n| sources.irradiance_on(&(rot * n), half_angle_rad))
            .sum::<f64>();
    }
    total
}

fn albedo(c: &mut Criterion) {
    let Ok(model) = AlbedoModel::uniform(DEFAULT_ALBEDO) else {
        return;
    };
    let mut group = c.benchmark_group("albedo");
    group
        .sample_size(10)
        .measurement_time(std::time::Duration::from_secs(8));
    group.bench_function("six_photodiodes_11000_samples_default_grid", |b| {
        b.iter(|| two_orbits(black_box(&model)));
    });
    group.finish();
}

criterion_group!(benches, albedo);
criterion_main!(benches);
