//! Scaling of the wake velocity evaluation: fast multipole sum against the direct sum, on wake-like particle
//! sets, printed as tables (time per particle, accuracy, crossover, speed-up, log-log slope).
//!
//! `cargo run --release --example wake_scaling` (a few minutes: the direct sum at N = 1e5 runs once);
//! `-- --crossover` measures only the crossover; `-- --quick` stops at N = 1e5 for the fast sum and 3e4 for the direct sum;
//! `-- --one N [tolerance [theta [leaf_size [order]]]]` times one configuration (tuning).

use std::time::Instant;
use swimfsi::config::KernelKind;
use swimfsi::wake::{DirectSum, FastSum, FastSumParams, Kernel, Particles, WakeVelocity, sample};

const DELTA: f64 = 0.01;

/// Best wall time (s) of `reps` runs of prepare + evaluation at all particles, and the velocities.
/// Best time (s) of `reps` runs of prepare + evaluation at all particles, and the velocities. On a one-thread
/// pool (see [`one_thread`]) the time is the CPU time of the pool's worker thread, which is immune to other
/// processes competing for the cores; otherwise wall time.
fn time_eval(w: &mut dyn WakeVelocity, p: &Particles, reps: usize) -> (f64, Vec<f64>, Vec<f64>) {
    let n = p.len();
    let (mut u, mut v) = (vec![0.0; n], vec![0.0; n]);
    let mut best = f64::MAX;
    let cpu = rayon::current_num_threads() == 1 && thread_cpu_seconds().is_some();
    for _ in 0..reps {
        u.fill(0.0);
        v.fill(0.0);
        let (t, c) = (Instant::now(), thread_cpu_seconds());
        w.prepare(p);
        w.add_self_velocity(p, &mut u, &mut v);
        let dt = match (cpu, c, thread_cpu_seconds()) {
            (true, Some(a), Some(b)) => b - a,
            _ => t.elapsed().as_secs_f64(),
        };
        best = best.min(dt);
    }
    (best, u, v)
}

/// CPU time (s) the calling thread has run (Linux: clock_gettime(CLOCK_THREAD_CPUTIME_ID), exact to the ns).
#[cfg(target_os = "linux")]
fn thread_cpu_seconds() -> Option<f64> {
    #[repr(C)]
    struct Timespec {
        tv_sec: i64,
        tv_nsec: i64,
    }
    unsafe extern "C" {
        fn clock_gettime(clock: i32, tp: *mut Timespec) -> i32;
    }
    const CLOCK_THREAD_CPUTIME_ID: i32 = 3;
    let mut t = Timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: a valid pointer to a timespec, as the C library expects.
    let rc = unsafe { clock_gettime(CLOCK_THREAD_CPUTIME_ID, &mut t) };
    (rc == 0).then_some(t.tv_sec as f64 + t.tv_nsec as f64 * 1e-9)
}

#[cfg(not(target_os = "linux"))]
fn thread_cpu_seconds() -> Option<f64> {
    None
}

fn rel_errors(u: &[f64], v: &[f64], ur: &[f64], vr: &[f64]) -> (f64, f64) {
    let (mut e2, mut r2, mut emax, mut rmax) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for i in 0..u.len() {
        let e = (u[i] - ur[i]).powi(2) + (v[i] - vr[i]).powi(2);
        let r = ur[i].powi(2) + vr[i].powi(2);
        e2 += e;
        r2 += r;
        emax = emax.max(e.sqrt());
        rmax = rmax.max(r.sqrt());
    }
    ((e2 / r2).sqrt(), emax / rmax)
}

fn reps_for(n: usize) -> usize {
    (2_000_000 / n).clamp(3, 20)
}

fn load() -> String {
    std::fs::read_to_string("/proc/loadavg").map_or("?".into(), |s| {
        s.split_whitespace().take(3).collect::<Vec<_>>().join(" ")
    })
}

fn one_thread<T: Send>(f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(f)
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let kernel = Kernel::new(KernelKind::Gaussian, DELTA);
    if args.first().map(String::as_str) == Some("--one") {
        let get = |i: usize| args.get(i).map(|s| s.parse::<f64>().expect("a number"));
        let n = get(1).unwrap_or(1e5) as usize;
        let mut prm = FastSumParams::with_tolerance(get(2).unwrap_or(1e-6));
        prm.theta = get(3).unwrap_or(prm.theta);
        prm.leaf_size = get(4).map_or(prm.leaf_size, |x| x as usize);
        prm.order = get(5).map_or(0, |x| x as usize);
        let p = sample::wake_like(n, DELTA);
        let mut f = FastSum::new(kernel, prm);
        let (t1, _, _) = one_thread(|| time_eval(&mut f, &p, reps_for(n)));
        let (m2l, near) = f.last_counts();
        let prep = one_thread(|| {
            (0..reps_for(n))
                .map(|_| {
                    let t = Instant::now();
                    f.prepare(&p);
                    t.elapsed().as_secs_f64()
                })
                .fold(f64::MAX, f64::min)
        });
        let (t2, _, _) = time_eval(&mut f, &p, reps_for(n));
        println!(
            "N {n}: p {} cells {} | 1 thread {:.3} us/particle (prepare {:.3}) | {} threads {:.3} | M2L {:.2}, near pairs {:.0} per particle",
            f.order(),
            f.cell_count(),
            t1 * 1e6 / n as f64,
            prep * 1e6 / n as f64,
            rayon::current_num_threads(),
            t2 * 1e6 / n as f64,
            m2l as f64 / n as f64,
            near as f64 / n as f64
        );
        // Body points: 100 targets on [0, 1] x {0}, against the prepared sources.
        let bx: Vec<f64> = (0..100).map(|i| i as f64 / 99.0).collect();
        let by = vec![0.0; 100];
        f.prepare(&p);
        let per_target = one_thread(|| {
            let (mut u, mut v) = (vec![0.0; 100], vec![0.0; 100]);
            (0..20)
                .map(|_| {
                    let c = thread_cpu_seconds().unwrap_or(0.0);
                    f.add_velocity(&bx, &by, &mut u, &mut v);
                    thread_cpu_seconds().unwrap_or(0.0) - c
                })
                .fold(f64::MAX, f64::min)
                / 100.0
        });
        println!(
            "  100 body points: {:.2} us per target (one thread, CPU time)",
            per_target * 1e6
        );
        return;
    }
    let quick = args.iter().any(|a| a == "--quick");
    if !args.iter().any(|a| a == "--crossover") {
        tables(kernel, quick);
    }
    crossover(kernel);
}

fn tables(kernel: Kernel, quick: bool) {
    let threads = rayon::current_num_threads();
    let fast_sizes: &[usize] = if quick {
        &[1_000, 3_000, 10_000, 30_000, 100_000]
    } else {
        &[1_000, 3_000, 10_000, 30_000, 100_000, 300_000, 1_000_000]
    };
    let direct_max = if quick { 30_000 } else { 100_000 };

    println!("Wake-like particle sets (sample::wake_like, core radius {DELTA} m), Gaussian kernel, default settings");
    println!("(tolerance 1e-6); time of one prepare + evaluation at every particle, best of several runs;");
    println!(
        "one-thread columns are CPU time of the worker thread (load average now: {}).\n",
        load()
    );
    println!(
        "{:>9} | {:>11} {:>11} | {:>11} {:>11} | {:>9} | {:>9} {:>9}",
        "N", "fast 1thr", "us/particle", "direct 1thr", "us/particle", "speed-up", "rel L2", "rel max"
    );
    let mut fast_times = Vec::new();
    for &n in fast_sizes {
        let p = sample::wake_like(n, DELTA);
        let mut f = FastSum::new(kernel, FastSumParams::default());
        let (tf, u, v) = one_thread(|| time_eval(&mut f, &p, reps_for(n)));
        fast_times.push((n, tf));
        let (direct, errs) = if n <= direct_max {
            let mut d = DirectSum::new(kernel);
            let reps = if n >= 30_000 { 1 } else { 3 };
            let (td, ud, vd) = one_thread(|| time_eval(&mut d, &p, reps));
            (Some(td), Some(rel_errors(&u, &v, &ud, &vd)))
        } else {
            (None, None)
        };
        let fmt_t = |t: f64| {
            if t < 1.0 {
                format!("{:.2} ms", t * 1e3)
            } else {
                format!("{t:.2} s")
            }
        };
        println!(
            "{n:>9} | {:>11} {:>11.3} | {:>11} {:>11} | {:>9} | {:>9} {:>9}",
            fmt_t(tf),
            tf * 1e6 / n as f64,
            direct.map_or("-".into(), fmt_t),
            direct.map_or("-".into(), |t| format!("{:.3}", t * 1e6 / n as f64)),
            direct.map_or("-".into(), |t| format!("{:.1}x", t / tf)),
            errs.map_or("-".into(), |e| format!("{:.1e}", e.0)),
            errs.map_or("-".into(), |e| format!("{:.1e}", e.1)),
        );
    }
    let slope = |a: (usize, f64), b: (usize, f64)| (b.1 / a.1).ln() / (b.0 as f64 / a.0 as f64).ln();
    let at = |n: usize| fast_times.iter().copied().find(|x| x.0 == n);
    if let (Some(a), Some(b)) = (at(10_000), at(1_000_000).or(at(100_000))) {
        println!(
            "\nlog-log slope of the fast sum's time from N = {} to {}: {:.3}",
            a.0,
            b.0,
            slope(a, b)
        );
    }

    // All cores.
    println!("\nAll {threads} threads (wall time; load average now: {}):", load());
    for &n in fast_sizes.iter().filter(|&&n| n >= 10_000) {
        let p = sample::wake_like(n, DELTA);
        let mut f = FastSum::new(kernel, FastSumParams::default());
        let (tf, _, _) = time_eval(&mut f, &p, reps_for(n));
        println!("{n:>9} | {:>9.2} ms | {:.3} us/particle", tf * 1e3, tf * 1e6 / n as f64);
    }
}

fn crossover(kernel: Kernel) {
    // The tree (direct_below = 0) against FastSum's own all-pairs mode (direct_below = usize::MAX, the same
    // vectorised kernel code as the near field) and against the reference DirectSum, one thread.
    println!("\nCrossover (one thread): tree against all pairs, and the reference direct sum:");
    println!(
        "{:>7} | {:>11} | {:>11} | {:>11}",
        "N", "tree", "all pairs", "DirectSum"
    );
    let mut crossover = None;
    for &n in &[50usize, 100, 200, 300, 500, 700, 1000, 1500, 2000, 3000, 5000] {
        let p = sample::wake_like(n, DELTA);
        let with = |direct_below: usize| {
            FastSum::new(
                kernel,
                FastSumParams {
                    direct_below,
                    ..Default::default()
                },
            )
        };
        let (mut tree, mut pairs, mut d) = (with(0), with(usize::MAX), DirectSum::new(kernel));
        let reps = (4_000_000 / (n * n / 100 + 1)).clamp(5, 200);
        let (tt, _, _) = one_thread(|| time_eval(&mut tree, &p, reps));
        let (ta, _, _) = one_thread(|| time_eval(&mut pairs, &p, reps));
        let (td, _, _) = one_thread(|| time_eval(&mut d, &p, reps.min(20)));
        println!(
            "{n:>7} | {:>8.1} us | {:>8.1} us | {:>8.1} us",
            tt * 1e6,
            ta * 1e6,
            td * 1e6
        );
        if crossover.is_none() && tt < ta {
            crossover = Some(n);
        }
    }
    match crossover {
        Some(n) => println!(
            "the tree beats all pairs from N ~ {n} (FastSumParams::direct_below defaults to {})",
            FastSumParams::default().direct_below
        ),
        None => println!("all pairs won at every size tried"),
    }
}
