//! One full wake evaluation (prepare + velocity at every particle) on wake-like sets, fast against direct,
//! and the cheap repeated evaluation at a few body points. `cargo bench --bench wake`; the one-thread figures,
//! crossover and speed-up as a table: `cargo run --release --example wake_scaling`.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;
use std::time::Duration;
use swimfsi::config::KernelKind;
use swimfsi::wake::{DirectSum, FastSum, FastSumParams, Kernel, Particles, WakeVelocity, sample};

const DELTA: f64 = 0.01;

fn full_eval(w: &mut dyn WakeVelocity, p: &Particles, u: &mut [f64], v: &mut [f64]) {
    u.fill(0.0);
    v.fill(0.0);
    w.prepare(p);
    w.add_self_velocity(p, u, v);
}

fn bench(c: &mut Criterion) {
    let kernel = Kernel::new(KernelKind::Gaussian, DELTA);
    let mut g = c.benchmark_group("wake_full_evaluation");
    g.sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(4));
    for n in [1_000usize, 10_000, 100_000, 1_000_000] {
        let p = sample::wake_like(n, DELTA);
        let (mut u, mut v) = (vec![0.0; n], vec![0.0; n]);
        g.throughput(Throughput::Elements(n as u64));
        let mut f = FastSum::new(kernel, FastSumParams::default());
        g.bench_with_input(BenchmarkId::new("fast", n), &n, |b, _| {
            b.iter(|| full_eval(&mut f, &p, &mut u, &mut v))
        });
        if n <= 10_000 {
            let mut d = DirectSum::new(kernel);
            g.bench_with_input(BenchmarkId::new("direct", n), &n, |b, _| {
                b.iter(|| full_eval(&mut d, &p, &mut u, &mut v))
            });
        }
    }
    g.finish();

    // Body points: prepared once per step, evaluated many times in the coupling iterations.
    let mut g = c.benchmark_group("wake_body_points");
    g.sample_size(20)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3));
    let p = sample::wake_like(100_000, DELTA);
    let bx: Vec<f64> = (0..100).map(|i| i as f64 / 99.0).collect();
    let by = vec![0.0; 100];
    let (mut u, mut v) = (vec![0.0; 100], vec![0.0; 100]);
    let mut f = FastSum::new(kernel, FastSumParams::default());
    f.prepare(&p);
    g.throughput(Throughput::Elements(100));
    g.bench_function("fast_100_targets_N1e5", |b| {
        b.iter(|| f.add_velocity(black_box(&bx), &by, &mut u, &mut v))
    });
    g.bench_function("fast_prepare_N1e5", |b| b.iter(|| f.prepare(black_box(&p))));
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
