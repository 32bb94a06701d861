//! The crossover between all-pairs and multipole summation of the wake's self-evaluation, measured on real
//! wakes: the snapshots of runs (`output.snapshot_interval`), each cut to its newest N particles (the near
//! sheet and as much of the older wake as fits), timed with `FastSumParams::direct_below` forcing either
//! path. One rayon thread, CPU time of the thread, best of several repetitions.
//!
//! ```sh
//! swimfsi run CASE.toml --out RUN          # with [output] snapshot_interval = 10.0, vtk = false
//! cargo run --release --example wake_crossover -- RUN [RUN...]
//! ```

use std::path::Path;
use swimfsi::config::KernelKind;
use swimfsi::io::snapshot::SnapshotReader;
use swimfsi::wake::{FastSum, FastSumParams, Kernel, Particles, WakeVelocity};

/// CPU time (s) the calling thread has run.
fn thread_cpu_seconds() -> f64 {
    let mut t = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: a valid pointer to a timespec, as the C library expects.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut t) };
    t.tv_sec as f64 + t.tv_nsec as f64 * 1e-9
}

/// Best CPU time (s) of prepare + self-evaluation of `p` with `params`.
fn time(p: &Particles, params: FastSumParams, core: f64) -> f64 {
    let mut w = FastSum::new(Kernel::new(KernelKind::Gaussian, core), params);
    let (mut u, mut v) = (vec![0.0; p.len()], vec![0.0; p.len()]);
    let mut best = f64::MAX;
    for _ in 0..(400_000 / p.len()).clamp(5, 50) {
        let t0 = thread_cpu_seconds();
        w.prepare(p);
        w.add_self_velocity(p, &mut u, &mut v);
        best = best.min(thread_cpu_seconds() - t0);
    }
    best
}

fn main() -> anyhow::Result<()> {
    let runs: Vec<String> = std::env::args().skip(1).collect();
    anyhow::ensure!(
        !runs.is_empty(),
        "usage: wake_crossover RUN_DIR [RUN_DIR...] (runs with snapshots)"
    );
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build()?;
    let core = swimfsi::Case::default().wake.core_radius;
    println!("run, t (s), particles N, all pairs (us), multipole (us), multipole / all pairs");
    for run in &runs {
        let snaps = SnapshotReader::open(Path::new(run))?;
        for (k, e) in snaps.entries.iter().enumerate() {
            if !e.has_wake {
                continue;
            }
            let wake = snaps.wake(k)?;
            for n in [300, 500, 800, 1000, 1200, 1500, 2000, 3000] {
                if n > wake.len() {
                    continue;
                }
                let from = wake.len() - n;
                let p = Particles {
                    x: wake.x[from..].to_vec(),
                    y: wake.y[from..].to_vec(),
                    gamma: wake.gamma[from..].to_vec(),
                };
                let all = FastSumParams {
                    direct_below: usize::MAX,
                    ..FastSumParams::with_tolerance(1e-6)
                };
                let tree = FastSumParams { direct_below: 0, ..all };
                let (ta, tt) = pool.install(|| (time(&p, all, core), time(&p, tree, core)));
                println!("{run}, {}, {n}, {:.1}, {:.1}, {:.2}", e.t, ta * 1e6, tt * 1e6, tt / ta);
            }
        }
    }
    Ok(())
}
