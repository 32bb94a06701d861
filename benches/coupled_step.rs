//! The non-wake part of a coupled step: the default swimmer with its wake removed as it is shed
//! (`wake.remove_distance` far inside the body, so every particle goes at the commit that sheds it), advanced
//! 600 steps from its start (past the feedback delay of 471 steps), then timed one step at a time. Two
//! benchmarks: the whole [`Simulation::step`] (actuation, coupling, commit, health checks, observation), and
//! the coupled solve alone (`Coupler::step` with the beam's and the fluid's commits, the actuator's moment),
//! whose coupling and structural Newton iterations per step it prints.
//!
//! Times are the thread's CPU time (on a shared machine wall time also counts the other jobs' turns).
//!
//! `cargo bench --bench coupled_step` (RAYON_NUM_THREADS=1 for the one-thread cost).

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use std::time::Duration;
use swimfsi::Case;
use swimfsi::sim::Simulation;

#[path = "../tests/common/hand_driven.rs"]
mod hand_driven;
use hand_driven::HandDriven;

/// Steps taken before timing: past the feedback delay, so the moment follows the body.
const WARM_UP_STEPS: usize = 600;
/// Steps whose iteration counts are printed.
const COUNTED_STEPS: usize = 400;

/// CPU time of the calling thread.
fn thread_cpu_time() -> Duration {
    let mut t = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: `t` is a valid timespec for the call to write into.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut t) };
    assert_eq!(rc, 0, "clock_gettime(CLOCK_THREAD_CPUTIME_ID)");
    Duration::new(t.tv_sec as u64, t.tv_nsec as u32)
}

/// `iterations` calls of `f`, timed in CPU time.
fn cpu_time_of<R>(iterations: u64, mut f: impl FnMut() -> R) -> Duration {
    let start = thread_cpu_time();
    for _ in 0..iterations {
        black_box(f());
    }
    thread_cpu_time() - start
}

/// The default case with a wake that never outlives its step.
fn case_without_wake() -> Case {
    let mut case = Case::default();
    case.wake.remove = true;
    case.wake.remove_distance = 1e-3;
    case
}

fn bench(c: &mut Criterion) {
    let case = case_without_wake();

    let mut swimmer = HandDriven::new(&case);
    for _ in 0..WARM_UP_STEPS {
        swimmer.advance();
    }
    let (mut coupling, mut newton) = (0, 0);
    for _ in 0..COUNTED_STEPS {
        let r = swimmer.advance();
        coupling += r.iterations;
        newton += r.newton_iterations;
    }
    let per_step = |n: usize| n as f64 / COUNTED_STEPS as f64;
    println!(
        "steps {}..{}: {:.2} coupling iterations, {:.2} structural Newton iterations per step; wake particles {}",
        WARM_UP_STEPS,
        WARM_UP_STEPS + COUNTED_STEPS,
        per_step(coupling),
        per_step(newton),
        swimmer.fluid.wake().len(),
    );
    c.bench_function("coupled_solve_no_wake", |b| {
        b.iter_custom(|n| cpu_time_of(n, || swimmer.advance()))
    });

    let mut sim = Simulation::new(&case).unwrap();
    for _ in 0..WARM_UP_STEPS {
        sim.step().unwrap();
    }
    c.bench_function("simulation_step_no_wake", |b| {
        b.iter_custom(|n| cpu_time_of(n, || sim.step().unwrap()))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
