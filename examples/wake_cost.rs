//! The cost of the wake's self-evaluation on the swimmers' own wakes: the snapshots of runs
//! (`output.snapshot_interval`), one rayon thread, CPU time of the thread, best of several repetitions.
//! MODE is one of:
//! - `crossover`: all pairs against the multipole on each snapshot's newest N = 300-3,000 particles (the near
//!   sheet and as much of the older wake as fits), `FastSumParams::direct_below` forcing either path: where
//!   the default `direct_below` should sit;
//! - `leaf`: the multipole's prepare + self-evaluation of the whole wake at leaf sizes 16-128 and opening
//!   angles 0.4-0.6, each with its largest velocity error against the direct sum over the largest velocity;
//! - `far-split`: what a far wake on its own clock would still evaluate every step, with "near" the particles
//!   within D = 0.05, 0.1, 0.2 m of a body node: the near ones from every source (tree walks at targets), the
//!   far ones from the near ones alone; against the self-evaluation of the whole wake, which the split would
//!   need only every 8th step for the far ones' mutual velocities.
//!
//! ```sh
//! swimfsi run CASE.toml --out RUN          # with [output] snapshot_interval = 10.0, vtk = false
//! cargo run --release --example wake_cost -- MODE RUN [RUN...]
//! ```

use anyhow::bail;
use std::path::Path;
use swimfsi::config::KernelKind;
use swimfsi::io::snapshot::SnapshotReader;
use swimfsi::wake::{DirectSum, FastSum, FastSumParams, Kernel, Particles, WakeVelocity};

/// CPU time (s) the calling thread has run.
fn thread_cpu_seconds() -> f64 {
    let mut t = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: a valid pointer to a timespec, as the C library expects.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut t) };
    t.tv_sec as f64 + t.tv_nsec as f64 * 1e-9
}

/// Best CPU time (us) of `reps` calls of `f`.
fn best_of(reps: usize, mut f: impl FnMut()) -> f64 {
    let mut best = f64::MAX;
    for _ in 0..reps {
        let t0 = thread_cpu_seconds();
        f();
        best = best.min(thread_cpu_seconds() - t0);
    }
    best * 1e6
}

/// Repetitions for a set of `n` particles: about the same total work for every n.
fn reps(n: usize) -> usize {
    (400_000 / n.max(1)).clamp(5, 50)
}

/// Best CPU time (us) of prepare + self-evaluation of `p` with `params`, and the velocities.
fn self_evaluation(p: &Particles, params: FastSumParams, kernel: Kernel) -> (f64, Vec<f64>, Vec<f64>) {
    let mut w = FastSum::new(kernel, params);
    let (mut u, mut v) = (vec![0.0; p.len()], vec![0.0; p.len()]);
    let t = best_of(reps(p.len()), || {
        u.fill(0.0);
        v.fill(0.0);
        w.prepare(p);
        w.add_self_velocity(p, &mut u, &mut v);
    });
    (t, u, v)
}

/// The particles of `p` whose flag in `near` is `want`.
fn subset(p: &Particles, near: &[bool], want: bool) -> Particles {
    let mut q = Particles::default();
    for (i, _) in near.iter().enumerate().filter(|(_, n)| **n == want) {
        q.x.push(p.x[i]);
        q.y.push(p.y[i]);
        q.gamma.push(p.gamma[i]);
    }
    q
}

fn crossover(run: &str, t: f64, wake: &Particles, kernel: Kernel) {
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
        let (ta, tt) = (self_evaluation(&p, all, kernel).0, self_evaluation(&p, tree, kernel).0);
        println!("{run}, {t}, {n}, {ta:.1}, {tt:.1}, {:.2}", tt / ta);
    }
}

fn leaf(run: &str, t: f64, wake: &Particles, kernel: Kernel) {
    let n = wake.len();
    let (mut ud, mut vd) = (vec![0.0; n], vec![0.0; n]);
    let mut direct = DirectSum::new(kernel);
    direct.prepare(wake);
    direct.add_self_velocity(wake, &mut ud, &mut vd);
    let scale = ud.iter().zip(&vd).map(|(u, v)| u.hypot(*v)).fold(0.0, f64::max);
    for (leaf_size, theta) in [
        (16, 0.5),
        (32, 0.5),
        (48, 0.5),
        (64, 0.5),
        (96, 0.5),
        (128, 0.5),
        (64, 0.4),
        (64, 0.6),
    ] {
        let params = FastSumParams {
            leaf_size,
            theta,
            direct_below: 0,
            ..FastSumParams::with_tolerance(1e-6)
        };
        let (time, u, v) = self_evaluation(wake, params, kernel);
        let error = (0..n).map(|i| (u[i] - ud[i]).hypot(v[i] - vd[i])).fold(0.0, f64::max) / scale;
        println!("{run}, {t}, {n}, {leaf_size}, {theta}, {time:.1}, {error:.1e}");
    }
}

fn far_split(run: &str, t: f64, wake: &Particles, body: (&[f64], &[f64]), kernel: Kernel) {
    let n = wake.len();
    let params = FastSumParams::with_tolerance(1e-6);
    let (now, _, _) = self_evaluation(wake, params, kernel);
    for distance in [0.05, 0.1, 0.2] {
        let near: Vec<bool> = (0..n)
            .map(|i| {
                body.0
                    .iter()
                    .zip(body.1)
                    .any(|(x, y)| (wake.x[i] - x).hypot(wake.y[i] - y) < distance)
            })
            .collect();
        let (pn, pf) = (subset(wake, &near, true), subset(wake, &near, false));
        let (mut all, mut from_near) = (FastSum::new(kernel, params), FastSum::new(kernel, params));
        let (mut u, mut v) = (vec![0.0; n], vec![0.0; n]);
        all.prepare(wake);
        let near_from_all = best_of(reps(n), || {
            all.add_velocity(&pn.x, &pn.y, &mut u[..pn.len()], &mut v[..pn.len()])
        });
        let far_from_near = best_of(reps(n), || {
            from_near.prepare(&pn);
            from_near.add_velocity(&pf.x, &pf.y, &mut u[..pf.len()], &mut v[..pf.len()]);
        });
        let split = near_from_all + far_from_near + now / 8.0;
        println!(
            "{run}, {t}, {n}, {distance}, {}, {now:.0}, {near_from_all:.0}, {far_from_near:.0}, {split:.0}, {:.2}",
            pn.len(),
            split / now
        );
    }
}

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some((mode, runs)) = args.split_first().filter(|(_, runs)| !runs.is_empty()) else {
        bail!("usage: wake_cost crossover|leaf|far-split RUN_DIR [RUN_DIR...] (runs with snapshots)");
    };
    match mode.as_str() {
        "crossover" => println!("run, t (s), particles N, all pairs (us), multipole (us), multipole / all pairs"),
        "leaf" => println!("run, t (s), particles N, leaf size, theta, multipole (us), error / largest velocity"),
        "far-split" => println!(
            "run, t (s), particles N, near distance (m), near particles, self-evaluation (us), near from all (us), \
             far from near (us), split with the far-far part every 8th step (us), split / self-evaluation"
        ),
        _ => bail!("MODE {mode:?} is not one of crossover, leaf, far-split"),
    }
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build()?;
    let kernel = Kernel::new(KernelKind::Gaussian, swimfsi::Case::default().wake.core_radius);
    for run in runs {
        let snaps = SnapshotReader::open(Path::new(run))?;
        for (k, e) in snaps.entries.iter().enumerate() {
            if !e.has_wake {
                continue;
            }
            let wake = snaps.wake(k)?;
            if wake.is_empty() {
                continue;
            }
            let body = snaps.body(k)?;
            pool.install(|| match mode.as_str() {
                "crossover" => crossover(run, e.t, &wake, kernel),
                "leaf" => leaf(run, e.t, &wake, kernel),
                _ => far_split(run, e.t, &wake, (&body.x, &body.y), kernel),
            });
        }
    }
    Ok(())
}
