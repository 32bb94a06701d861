//! The whole onset chart of the default case with the grid (tau/T1 = 0.02:3:0.01, chi = 2.5, 3.25,
//! 5, 6.25, 7.5, eta = 0.005, 0.01, 0.02; 4 modes: 17,940 rightmost roots), model included.
//! `RAYON_NUM_THREADS=1 cargo bench --bench onset` for the one-core figure.

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use std::time::Duration;
use swimfsi::onset::{LinearModel, OnsetChart, OnsetSpec};

fn bench(c: &mut Criterion) {
    let case = swimfsi::Case::default();
    let spec = OnsetSpec {
        damping: vec![0.005, 0.01, 0.02],
        gain: vec![2.5, 3.25, 5.0, 6.25, 7.5],
        tau_over_t1: (0..299).map(|k| 0.02 + 0.01 * k as f64).collect(),
        dt: case.numerics.dt,
        first_natural_frequency: case.analysis.first_natural_frequency,
        speed: 0.0,
    };
    let mut g = c.benchmark_group("onset");
    g.sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(20));
    g.bench_function("default_case_chart", |b| {
        b.iter(|| {
            let model = LinearModel::from_case(black_box(&case), 4).unwrap();
            black_box(OnsetChart::compute(&model, &spec, None).unwrap())
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
