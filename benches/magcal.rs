//! Benchmark of the magnetometer calibration over 1e5 samples (a tumbling pass at 1 Hz along the
//! ISS orbit, about 18 orbits; tests/support/magcal_pass.rs). Target: under 0.5 s in a release
//! build. Run with `cargo bench --bench magcal`.

#[path = "../tests/support/magcal_pass.rs"]
mod support;

use std::hint::black_box;

use calval::calibrate::magnetometer::{MagCalSettings, calibrate};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};

const N_SAMPLES: usize = 100_000;

fn magcal(c: &mut Criterion) {
    let field = support::field_orb_nt(1.0, (N_SAMPLES - 1) as f64);
    let pass = support::pass(
        &field,
        1.0,
        support::Attitude::Tumbling { rate_deg_s: 3.0 },
        1,
        0.01,
    );
    assert_eq!(pass.b_meas_nt.len(), N_SAMPLES);
    let settings = MagCalSettings {
        noise_sigma_nt: Some(support::NOISE_SIGMA_NT),
        ..MagCalSettings::default()
    };
    let mut group = c.benchmark_group("magcal");
    group.sample_size(10);
    group.throughput(Throughput::Elements(N_SAMPLES as u64));
    group.bench_function("calibrate 1e5 samples (1 % outliers, Huber)", |b| {
        b.iter(|| {
            calibrate(
                black_box(&pass.b_meas_nt),
                black_box(&pass.b_ref_norm_nt),
                &settings,
                None,
            )
            .unwrap()
            .bias_nt[0]
        });
    });
    group.finish();
}

criterion_group!(benches, magcal);
criterion_main!(benches);
