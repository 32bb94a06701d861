//! One fluid step (solve + commit, direct-sum wake) at 1e3, 1e4 and 5e4 wake particles; one swimmer-like
//! step with the fast wake (8 solves, as 8 coupling iterations, then the commit) at 2e4 particles, with and
//! without the focus box of the body; the influence-system solve by LU against the Newton-inverse update;
//! and the search for wake particles that crossed the body in a trial step, with 2,000 particles lying
//! beside the body as a slow swimmer's wake does (every particle inside the body's box).
//!
//! `cargo bench --bench fluid_step` (the 5e4 case takes about a minute on 2 cores).

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use std::f64::consts::PI;
use std::hint::black_box;
use std::time::{Duration, Instant};
use swimfsi::config::LinearSolver;
use swimfsi::fluid::{BodyKinematics, FluidParams, PanelMethod};
use swimfsi::wake::{DirectSum, FastSum, FastSumParams, Particles, WakeVelocity};

/// The fast sum without its focus box (the trait's default, a no-op): the cost before the box existed.
struct Unfocused(FastSum);

impl WakeVelocity for Unfocused {
    fn prepare(&mut self, sources: &Particles) {
        self.0.prepare(sources)
    }
    fn add_velocity(&self, x: &[f64], y: &[f64], u: &mut [f64], v: &mut [f64]) {
        self.0.add_velocity(x, y, u, v)
    }
    fn add_velocity_skipping(&self, x: &[f64], y: &[f64], skip: &[bool], u: &mut [f64], v: &mut [f64]) {
        self.0.add_velocity_skipping(x, y, skip, u, v)
    }
    fn add_self_velocity(&self, sources: &Particles, u: &mut [f64], v: &mut [f64]) {
        self.0.add_self_velocity(sources, u, v)
    }
    // Without these forwards the trait's defaults would take the fast sum's per-target walk for the wake itself.
    fn add_self_velocity_skipping(&self, sources: &Particles, skip: &[bool], u: &mut [f64], v: &mut [f64]) {
        self.0.add_self_velocity_skipping(sources, skip, u, v)
    }
}

struct Body {
    x: Vec<f64>,
    y: Vec<f64>,
    u: Vec<f64>,
    v: Vec<f64>,
}

impl Body {
    /// A swimmer-like travelling wave on a unit-length body, nodes 0..=n.
    fn at(n: usize, t: f64) -> Body {
        let w = 2.0 * PI;
        let mut b = Body {
            x: vec![0.0; n + 1],
            y: vec![0.0; n + 1],
            u: vec![0.0; n + 1],
            v: vec![0.0; n + 1],
        };
        for i in 0..=n {
            let s = i as f64 / n as f64;
            let env = 0.02 + 0.08 * s * s;
            let ph = w * t - 2.0 * PI * s;
            b.x[i] = s;
            b.y[i] = env * ph.sin();
            b.v[i] = env * w * ph.cos();
        }
        b
    }
    fn kin(&self) -> BodyKinematics<'_> {
        BodyKinematics {
            x: &self.x,
            y: &self.y,
            u: &self.u,
            v: &self.v,
        }
    }
}

fn params(solver: LinearSolver) -> FluidParams {
    let mut case = swimfsi::Case::default();
    case.fluid.stream_velocity = [0.5, 0.0];
    case.fluid.linear_solver = solver;
    FluidParams::from_case(&case)
}

/// A reverse-von-Karman-like strip of m particles behind the body.
fn wake(m: usize) -> Particles {
    let mut p = Particles::with_capacity(m);
    for k in 0..m {
        let s = k as f64;
        p.push(1.0 + 0.002 * s, 0.05 * (0.05 * s).sin(), 1e-3 * (0.37 * s).sin());
    }
    p
}

/// Time of `iters` steps, each `solves` solves (trial bodies 1e-4 s apart in phase) and the commit. The wake
/// is restored now and then (untimed) so that it stays near its initial size. `steps` counts the fluid's
/// committed steps, the bench's clock (t = steps dt).
fn timed_steps(
    fluid: &mut PanelMethod,
    steps: &mut u64,
    w: &Particles,
    iters: u64,
    n: usize,
    dt: f64,
    solves: usize,
) -> Duration {
    let mut total = Duration::ZERO;
    for i in 0..iters {
        if i % 50 == 0 {
            fluid.set_wake(w);
        }
        *steps += 1;
        let t = *steps as f64 * dt;
        let clock = Instant::now();
        for k in 0..solves {
            let body = Body::at(n, t + 1e-4 * k as f64);
            black_box(fluid.solve(t, dt, &body.kin()).unwrap());
        }
        fluid.commit();
        total += clock.elapsed();
    }
    total
}

fn step(c: &mut Criterion) {
    let n = 20;
    let dt = 0.00125;
    let mut group = c.benchmark_group("fluid_step");
    group.sample_size(10).warm_up_time(Duration::from_millis(500));
    for m in [1_000, 10_000, 50_000] {
        let p = params(LinearSolver::Lu);
        let mut fluid = PanelMethod::new(p, n + 1, m + 10_000, Box::new(DirectSum::new(p.kernel)));
        fluid.start(0.0, &Body::at(n, 0.0).kin()).unwrap();
        let (w, mut steps) = (wake(m), 0);
        group.bench_with_input(BenchmarkId::new("direct_sum", m), &m, |bench, _| {
            bench.iter_custom(|iters| timed_steps(&mut fluid, &mut steps, &w, iters, n, dt, 1))
        });
    }
    group.finish();
}

fn coupled_step(c: &mut Criterion) {
    let (n, dt, m) = (20, 0.00125, 20_000);
    let mut group = c.benchmark_group("coupled_step");
    group.sample_size(10).warm_up_time(Duration::from_millis(500));
    for focused in [false, true] {
        let p = params(LinearSolver::Lu);
        let fast = FastSum::new(p.kernel, FastSumParams::with_tolerance(1e-6));
        let evaluator: Box<dyn WakeVelocity> = if focused {
            Box::new(fast)
        } else {
            Box::new(Unfocused(fast))
        };
        let mut fluid = PanelMethod::new(p, n + 1, m + 10_000, evaluator);
        fluid.start(0.0, &Body::at(n, 0.0).kin()).unwrap();
        let (w, mut steps) = (wake(m), 0);
        let name = if focused {
            "fast_sum_focused"
        } else {
            "fast_sum_tree_walk"
        };
        group.bench_with_input(BenchmarkId::new(name, m), &m, |bench, _| {
            // Eight trial bodies a little apart, as the coupling iterations of one step.
            bench.iter_custom(|iters| timed_steps(&mut fluid, &mut steps, &w, iters, n, dt, 8))
        });
    }
    group.finish();
}

fn solvers(c: &mut Criterion) {
    let dt = 0.00125;
    let mut group = c.benchmark_group("influence_solve");
    for n in [20, 100] {
        for solver in [LinearSolver::Lu, LinearSolver::NewtonInverse] {
            let p = params(solver);
            let mut fluid = PanelMethod::new(p, n + 1, 16, Box::new(DirectSum::new(p.kernel)));
            fluid.start(0.0, &Body::at(n, 0.0).kin()).unwrap();
            fluid.solve(dt, dt, &Body::at(n, dt).kin()).unwrap();
            fluid.commit();
            // The next step's solve, repeated: Newton starts from the committed inverse every time.
            let body = Body::at(n, 2.0 * dt);
            let name = match solver {
                LinearSolver::Lu => "lu",
                LinearSolver::NewtonInverse => "newton_inverse",
            };
            group.bench_with_input(BenchmarkId::new(name, n), &n, |bench, _| {
                bench.iter(|| black_box(fluid.solve(2.0 * dt, dt, &body.kin()).unwrap().force))
            });
        }
    }
    group.finish();
}

/// 2,000 particles in a band along the rear half of the body, 2-12 mm from it on either side: inside the body's
/// box, as the wake of a slow swimmer lies, so that the search tests every panel for each of them.
fn wake_beside_body(m: usize) -> Particles {
    let mut p = Particles::with_capacity(m);
    for k in 0..m {
        let s = k as f64 / m as f64;
        let side = if k % 2 == 0 { 1.0 } else { -1.0 };
        let x = 0.5 + 0.5 * s;
        let env = 0.02 + 0.08 * x * x;
        p.push(x, side * (env + 0.002 + 0.01 * (0.37 * k as f64).sin().abs()), 1e-4);
    }
    p
}

fn crossing_search(c: &mut Criterion) {
    let (n, dt, m) = (20, 0.00125, 2_000);
    let p = params(LinearSolver::Lu);
    let fast = FastSum::new(p.kernel, FastSumParams::with_tolerance(1e-6));
    let mut fluid = PanelMethod::new(p, n + 1, m + 16, Box::new(fast));
    fluid.start(0.0, &Body::at(n, 0.0).kin()).unwrap();
    fluid.set_wake(&wake_beside_body(m));
    fluid.solve(dt, dt, &Body::at(n, dt).kin()).unwrap();
    assert!(fluid.wake_crossing(1).is_none(), "the band must not cross the body");
    c.bench_function("wake_crossing_2000_beside_body", |b| {
        b.iter(|| black_box(fluid.wake_crossing(1)))
    });
}

criterion_group!(benches, step, coupled_step, solvers, crossing_search);
criterion_main!(benches);
