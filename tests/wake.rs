//! Wake velocity evaluation: the fast multipole summation against the direct sum, thread-count independence,
//! and the velocity error far-wake management causes at the body.
//!
//! Run: `cargo test --release --test wake -- --nocapture` (prints the measured figures);
//! the N = 1e5 accuracy check: `cargo test --release --test wake -- --ignored --nocapture`.

use std::sync::OnceLock;
use swimfsi::Case;
use swimfsi::config::KernelKind;
use swimfsi::wake::{
    Coarsening, DirectSum, FarWake, FarWakeParams, FastSum, FastSumParams, Kernel, Particles, WakeVelocity,
    evaluator_from_case, order_for_tolerance, replace_run, sample,
};

const DELTA: f64 = 0.01;

fn gaussian() -> Kernel {
    Kernel::new(KernelKind::Gaussian, DELTA)
}

/// Velocities at the given targets.
fn eval(w: &dyn WakeVelocity, x: &[f64], y: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let (mut u, mut v) = (vec![0.0; x.len()], vec![0.0; x.len()]);
    w.add_velocity(x, y, &mut u, &mut v);
    (u, v)
}

fn self_velocity(w: &mut dyn WakeVelocity, p: &Particles) -> (Vec<f64>, Vec<f64>) {
    w.prepare(p);
    let (mut u, mut v) = (vec![0.0; p.len()], vec![0.0; p.len()]);
    w.add_self_velocity(p, &mut u, &mut v);
    (u, v)
}

/// Relative L2 error and max error relative to the largest reference speed.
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

/// The N = 1e4 wake-like set and its direct-sum velocities, shared by the tests.
fn reference_1e4() -> &'static (Particles, Vec<f64>, Vec<f64>) {
    static R: OnceLock<(Particles, Vec<f64>, Vec<f64>)> = OnceLock::new();
    R.get_or_init(|| {
        let p = sample::wake_like(10_000, DELTA);
        let (u, v) = self_velocity(&mut DirectSum::new(gaussian()), &p);
        (p, u, v)
    })
}

#[test]
fn fast_matches_direct_at_1e4_default_settings() {
    let (p, ur, vr) = reference_1e4();
    let mut f = FastSum::new(gaussian(), FastSumParams::default());
    let (u, v) = self_velocity(&mut f, p);
    assert!(!f.is_direct());
    let (l2, max) = rel_errors(&u, &v, ur, vr);
    println!(
        "N = 1e4, default (tol 1e-6, p = {}): rel L2 {l2:.2e}, rel max {max:.2e}",
        f.order()
    );
    assert!(l2 <= 1e-6 && max <= 1e-6, "l2 {l2:e} max {max:e}");
}

#[test]
fn tolerance_knob_trades_error() {
    let (p, ur, vr) = reference_1e4();
    let mut last = f64::INFINITY;
    for tol in [1e-2, 1e-4, 1e-6, 1e-8, 1e-10] {
        let mut f = FastSum::new(gaussian(), FastSumParams::with_tolerance(tol));
        let (u, v) = self_velocity(&mut f, p);
        let (l2, max) = rel_errors(&u, &v, ur, vr);
        println!(
            "tolerance {tol:.0e}: p = {:2}, rel L2 {l2:.2e}, rel max {max:.2e}",
            f.order()
        );
        assert!(l2 <= tol && max <= tol, "tol {tol:e}: l2 {l2:e} max {max:e}");
        assert!(l2 < last, "error must fall as the tolerance falls");
        last = l2;
    }
}

#[test]
fn expansion_error_converges_geometrically_in_the_order() {
    // Truncation error ~ theta^(c p): observed rate per order at theta = 0.5 must be at least theta.
    let (p, ur, vr) = reference_1e4();
    let err = |order: usize| {
        let prm = FastSumParams {
            order,
            ..Default::default()
        };
        let (u, v) = self_velocity(&mut FastSum::new(gaussian(), prm), p);
        rel_errors(&u, &v, ur, vr).0
    };
    let (e4, e8, e12) = (err(4), err(8), err(12));
    let rate = (e12 / e4).powf(1.0 / 8.0);
    println!("order 4/8/12: rel L2 {e4:.2e} {e8:.2e} {e12:.2e}; observed rate per order {rate:.3}");
    assert!(e4 > e8 && e8 > e12);
    assert!(rate <= 0.5, "rate {rate}");
}

/// The slow early wake of a run: a wavy sheet of particles 0.1 core radii apart, hundreds of near pairs per
/// particle, where the near field is the whole cost. The fast sum's merged runs of near sources (one per
/// stretch of neighbouring leaves) must give the direct sum's velocities to the tolerance at every leaf size,
/// leaves smaller than a lane group and larger than the default included.
#[test]
fn dense_sheet_matches_direct_at_any_leaf_size() {
    let n = 4000;
    let spacing = 0.1 * DELTA;
    let mut p = Particles::with_capacity(n);
    for k in 0..n {
        let x = 1.0 + k as f64 * spacing;
        p.push(
            x,
            0.02 * (2.0 * std::f64::consts::PI * x / 0.3).sin(),
            1e-4 * (1.5 + (x * 40.0).cos()),
        );
    }
    let (ur, vr) = self_velocity(&mut DirectSum::new(gaussian()), &p);
    for leaf_size in [3, 16, 64, 200] {
        let prm = FastSumParams {
            leaf_size,
            ..Default::default()
        };
        let mut f = FastSum::new(gaussian(), prm);
        let (u, v) = self_velocity(&mut f, &p);
        let (_, pairs) = f.last_counts();
        let (l2, max) = rel_errors(&u, &v, &ur, &vr);
        println!(
            "dense sheet, leaf {leaf_size}: {:.0} near pairs per particle, rel L2 {l2:.2e}, rel max {max:.2e}",
            pairs as f64 / n as f64
        );
        assert!(pairs > 60 * n, "not a dense near field: {pairs} pairs");
        assert!(l2 <= 1e-6 && max <= 1e-6, "leaf {leaf_size}: l2 {l2:e} max {max:e}");
    }
}

#[test]
fn arbitrary_targets_match_direct() {
    // Body points and points scattered through the wake, evaluated by walking the tree.
    let (p, _, _) = reference_1e4();
    let mut x: Vec<f64> = (0..=40).map(|i| i as f64 / 40.0).collect();
    let mut y = vec![0.0; x.len()];
    for k in 0..400 {
        let j = (k * 24) % p.len();
        x.push(p.x[j] + 0.3 * DELTA);
        y.push(p.y[j] - 0.2 * DELTA);
    }
    let mut d = DirectSum::new(gaussian());
    d.prepare(p);
    let (ur, vr) = eval(&d, &x, &y);
    let mut f = FastSum::new(gaussian(), FastSumParams::default());
    f.prepare(p);
    let (u, v) = eval(&f, &x, &y);
    let (l2, max) = rel_errors(&u, &v, &ur, &vr);
    println!("arbitrary targets: rel L2 {l2:.2e}, rel max {max:.2e}");
    assert!(l2 <= 1e-6 && max <= 1e-6);
}

/// The focus box: targets inside it take the box's local expansion and gathered near particles, to the same
/// accuracy as the tree walk against the direct sum; targets outside it are the tree walk's, bit for bit; the
/// next `prepare` forgets the box.
#[test]
fn focused_targets_match_direct_and_the_rest_are_the_tree_walk_s() {
    let (p, _, _) = reference_1e4();
    // A box around a stretch of wake (many near particles and close pairs) and targets in and around it.
    let (cx, cy) = (p.x[5000], p.y[5000]);
    let (h, box_) = (
        0.05,
        [p.x[5000] - 0.05, p.x[5000] + 0.05, p.y[5000] - 0.05, p.y[5000] + 0.05],
    );
    let (mut x, mut y) = (Vec::new(), Vec::new());
    for k in 0..400 {
        let j = (k * 24) % p.len();
        x.push(p.x[j] + 0.3 * DELTA);
        y.push(p.y[j] - 0.2 * DELTA);
    }
    for i in 0..=40 {
        for j in [-1.0, 0.0, 1.0] {
            x.push(cx - 1.2 * h + 2.4 * h * i as f64 / 40.0);
            y.push(cy + 0.9 * h * j);
        }
    }
    let inside: Vec<bool> = (0..x.len())
        .map(|i| x[i] >= box_[0] && x[i] <= box_[1] && y[i] >= box_[2] && y[i] <= box_[3])
        .collect();
    let n_in = inside.iter().filter(|&&b| b).count();
    assert!(n_in > 50 && n_in < x.len() - 50, "{n_in} of {} inside", x.len());
    let mut d = DirectSum::new(gaussian());
    d.prepare(p);
    let (ur, vr) = eval(&d, &x, &y);
    let mut f = FastSum::new(gaussian(), FastSumParams::default());
    f.prepare(p);
    let (uw, vw) = eval(&f, &x, &y);
    f.focus(box_[0], box_[1], box_[2], box_[3]);
    let (u, v) = eval(&f, &x, &y);
    let (l2, max) = rel_errors(&u, &v, &ur, &vr);
    println!(
        "focused targets: rel L2 {l2:.2e}, rel max {max:.2e}, {n_in} of {} in the box",
        x.len()
    );
    assert!(l2 <= 1e-6 && max <= 1e-6);
    let mut changed = 0;
    for i in 0..x.len() {
        if inside[i] {
            changed += usize::from(u[i] != uw[i] || v[i] != vw[i]);
        } else {
            assert_eq!((u[i].to_bits(), v[i].to_bits()), (uw[i].to_bits(), vw[i].to_bits()));
        }
    }
    assert!(changed > n_in / 2, "the box was not used: {changed} of {n_in} changed");
    f.prepare(p);
    let (u2, v2) = eval(&f, &x, &y);
    assert!(u2 == uw && v2 == vw, "prepare keeps a stale box");
}

#[test]
fn wide_cores_keep_the_near_field_exact() {
    // Core radius 4x the sample's (0.04 m, about 5 particle spacings): the Gaussian cutoff (sqrt(ln(100 /
    // tolerance)) = 4.3 delta = 0.17 m at the default tolerance 1e-6) is then as large as the tree's cells, so
    // the opening criterion must keep every pair closer than it in the exact near field.
    let p = sample::wake_like(6000, DELTA);
    let k = Kernel::new(KernelKind::Gaussian, 4.0 * DELTA);
    let (ur, vr) = self_velocity(&mut DirectSum::new(k), &p);
    let (u, v) = self_velocity(&mut FastSum::new(k, FastSumParams::default()), &p);
    let (l2, max) = rel_errors(&u, &v, &ur, &vr);
    println!("delta = 0.04 m: rel L2 {l2:.2e}, rel max {max:.2e}");
    assert!(l2 <= 1e-6 && max <= 1e-6);
    // A point vortex far field would be wrong by the core's deficit there: the same sum with the core ignored
    // beyond the leaf differs by far more, so the test can tell.
    let pv = Kernel::new(KernelKind::Gaussian, 1e-6);
    let (up, vp) = self_velocity(&mut DirectSum::new(pv), &p);
    assert!(rel_errors(&up, &vp, &ur, &vr).0 > 1e-3);
}

#[test]
fn small_sets_sum_all_pairs_and_algebraic_kernel_is_the_direct_sum_bit_for_bit() {
    // Below the crossover: every pair with the near-field kernel code, equal to the reference to round-off.
    let small = sample::wake_like(FastSumParams::default().direct_below - 1, DELTA);
    let (ur, vr) = self_velocity(&mut DirectSum::new(gaussian()), &small);
    let mut f = FastSum::new(gaussian(), FastSumParams::default());
    let (u, v) = self_velocity(&mut f, &small);
    assert!(f.is_direct());
    let (l2, max) = rel_errors(&u, &v, &ur, &vr);
    assert!(l2 < 1e-14 && max < 1e-14, "{l2:e} {max:e}");

    let p = sample::wake_like(4000, DELTA);
    let k = Kernel::new(KernelKind::Algebraic, DELTA);
    let (ur, vr) = self_velocity(&mut DirectSum::new(k), &p);
    let mut f = FastSum::new(k, FastSumParams::default());
    let (u, v) = self_velocity(&mut f, &p);
    assert!(f.is_direct());
    assert_eq!((u, v), (ur, vr));
}

#[test]
fn results_are_bit_identical_for_any_thread_count() {
    let p = sample::wake_like(30_000, DELTA);
    let bx: Vec<f64> = (0..1000).map(|i| 1.0 + i as f64 * 0.02).collect();
    let by: Vec<f64> = (0..1000).map(|i| 0.03 * (i as f64).sin()).collect();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let mut f = FastSum::new(gaussian(), FastSumParams::default());
            let own = self_velocity(&mut f, &p);
            let body = eval(&f, &bx, &by);
            (own, body)
        })
    };
    let one = run(1);
    let two = run(2);
    let bits = |a: &[f64]| a.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&one.0.0), bits(&two.0.0));
    assert_eq!(bits(&one.0.1), bits(&two.0.1));
    assert_eq!(bits(&one.1.0), bits(&two.1.0));
    assert_eq!(bits(&one.1.1), bits(&two.1.1));
    assert_eq!(run(3).0.0, one.0.0);
}

#[test]
fn repeated_prepare_reuses_and_agrees() {
    // Buffers are reused across steps: a second set, then the first again, gives the first result exactly.
    let a = sample::wake_like(8000, DELTA);
    let b = sample::wake_like(12_000, DELTA);
    let mut f = FastSum::new(gaussian(), FastSumParams::default());
    let first = self_velocity(&mut f, &a);
    let _ = self_velocity(&mut f, &b);
    assert_eq!(self_velocity(&mut f, &a), first);
}

#[test]
fn skipped_targets_are_left_alone_and_the_others_unchanged() {
    // Tree self path, all-pairs path and the point path: skipping targets must not change the others' bits.
    for (n, shift) in [(20_000usize, 0.0), (200, 0.0), (5000, 1e-4)] {
        let p = sample::wake_like(n, DELTA);
        let x: Vec<f64> = p.x.iter().map(|x| x + shift).collect();
        let skip: Vec<bool> = (0..n).map(|i| i % 3 == 1).collect();
        let mut f = FastSum::new(gaussian(), FastSumParams::default());
        f.prepare(&p);
        let xs = if shift == 0.0 { &p.x } else { &x };
        let (u, v) = if shift == 0.0 {
            self_velocity(&mut f, &p)
        } else {
            eval(&f, xs, &p.y)
        };
        let (mut us, mut vs) = (vec![7.0; n], vec![7.0; n]);
        if shift == 0.0 {
            f.add_self_velocity_skipping(&p, &skip, &mut us, &mut vs);
        } else {
            f.add_velocity_skipping(xs, &p.y, &skip, &mut us, &mut vs);
        }
        for i in 0..n {
            if skip[i] {
                assert_eq!((us[i], vs[i]), (7.0, 7.0));
            } else {
                assert_eq!((us[i], vs[i]), (7.0 + u[i], 7.0 + v[i]));
            }
        }
    }
}

#[test]
fn case_selects_the_evaluator_and_validates_the_tolerance() {
    // The reference sum uses DELTA as its core.
    let core = format!("[wake]\ncore_radius = {DELTA}\n");
    let case = Case::from_toml_str(&core, "t").unwrap();
    let (p, ur, vr) = reference_1e4();
    let mut w = evaluator_from_case(&case);
    let (u, v) = self_velocity(w.as_mut(), p);
    let (l2, _) = rel_errors(&u, &v, ur, vr);
    assert!(
        l2 > 0.0 && l2 <= case.wake.tolerance,
        "default case must use the fast sum within tolerance"
    );
    let direct = Case::from_toml_str(&format!("{core}summation = \"direct\"\n"), "t").unwrap();
    let mut w = evaluator_from_case(&direct);
    assert_eq!(self_velocity(w.as_mut(), p), (ur.clone(), vr.clone()));
    // Fast with the algebraic kernel: the reference direct sum, bit for bit.
    let alg = Case::from_toml_str("[wake]\nkernel = \"algebraic\"\n", "t").unwrap();
    let k = Kernel::new(KernelKind::Algebraic, alg.wake.core_radius);
    assert_eq!(
        self_velocity(evaluator_from_case(&alg).as_mut(), p),
        self_velocity(&mut DirectSum::new(k), p)
    );
    for bad in [
        "tolerance = 0.5",
        "tolerance = 0.0",
        "merge_radius = -1.0",
        "remove_distance = 0.0",
        "absorb_distance = -0.1",
        "absorb_distance = 0.6",
    ] {
        let e = Case::from_toml_str(&format!("[wake]\n{bad}\n"), "t").unwrap_err();
        assert!(e.to_string().contains("wake."), "{e}");
    }
    let e = Case::from_toml_str("[wake]\nabsorb_distance = 0.6\n", "t")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("wake.absorb_distance") && e.contains("0.6") && e.contains("[0, 0.5]"),
        "{e}"
    );
    assert_eq!(
        order_for_tolerance(1e-6, 0.5),
        FastSum::new(gaussian(), FastSumParams::default()).order()
    );
}

#[test]
#[ignore = "N = 1e5 against the direct sum: ~30 s; cargo test --release --test wake -- --ignored --nocapture"]
fn fast_matches_direct_at_1e5_default_settings() {
    let p = sample::wake_like(100_000, DELTA);
    let (ur, vr) = self_velocity(&mut DirectSum::new(gaussian()), &p);
    for tol in [1e-4, 1e-6, 1e-8] {
        let (u, v) = self_velocity(&mut FastSum::new(gaussian(), FastSumParams::with_tolerance(tol)), &p);
        let (l2, max) = rel_errors(&u, &v, &ur, &vr);
        println!("N = 1e5, tolerance {tol:.0e}: rel L2 {l2:.2e}, rel max {max:.2e}");
        assert!(l2 <= tol && max <= tol);
    }
}

// ---- far wake ----

/// Body on [0, 1] x {0}: its nodes (centre (0.5, 0), length 1) and the points where the error is measured.
const BODY_X: [f64; 3] = [0.0, 0.5, 1.0];
const BODY_Y: [f64; 3] = [0.0; 3];
fn body_points() -> (Vec<f64>, Vec<f64>) {
    ((0..=20).map(|i| i as f64 / 20.0).collect(), vec![0.0; 21])
}

/// Velocity at the body points induced by `p` (direct sum: the reference), and its largest speed.
fn body_velocity(p: &Particles) -> (Vec<f64>, Vec<f64>) {
    let mut d = DirectSum::new(gaussian());
    d.prepare(p);
    let (bx, by) = body_points();
    eval(&d, &bx, &by)
}

fn body_error(p: &Particles, reference: &(Vec<f64>, Vec<f64>)) -> f64 {
    let (u, v) = body_velocity(p);
    rel_errors(&u, &v, &reference.0, &reference.1).1
}

#[test]
fn far_wake_follows_the_case() {
    let off = Case::from_toml_str(
        "[wake]\nfreeze = false\nremove = false\nmerge = false\ncoarsen = false\n",
        "t",
    )
    .unwrap();
    assert!(!FarWakeParams::from_case(&off).is_active());
    let on = Case::from_toml_str("[wake]\nfreeze = true\nremove = true\nmerge = true\n", "t").unwrap();
    let prm = FarWakeParams::from_case(&on);
    assert_eq!(prm.freeze_distance, Some(on.wake.freeze_distance));
    assert_eq!(prm.remove_distance, Some(on.wake.remove_distance));
    assert_eq!(prm.merge_distance, Some(on.wake.merge_distance));
    assert_eq!(prm.merge_radius, on.wake.merge_radius * on.wake.core_radius);
    assert_eq!(prm.merge_after, on.wake.merge_after);
    let w = &on.wake;
    assert_eq!(
        prm.coarsen,
        w.coarsen.then_some(Coarsening {
            distance: w.coarsen_distance,
            spacing_ratio: w.coarsen_spacing_ratio,
            min_spacing: w.coarsen_min_spacing * w.core_radius,
            after: w.coarsen_after,
        })
    );
    assert!(prm.coarsen.is_some(), "the default coarsens");
}

#[test]
fn far_wake_removal_accounts_circulation_and_its_error_falls_with_distance() {
    // A 65 m long street (20000 particles); removal beyond 20 L and beyond 50 L.
    let full = sample::wake_like(20_000, DELTA);
    let reference = body_velocity(&full);
    let mut errors = Vec::new();
    for d in [20.0, 50.0] {
        let prm = FarWakeParams {
            remove_distance: Some(d),
            ..Default::default()
        };
        let mut p = full.clone();
        let mut far = FarWake::new(prm, p.len());
        let r = far.apply(&mut p, &BODY_X, &BODY_Y);
        assert!(r.removed > 0 && r.removed + p.len() == full.len());
        let scale: f64 = full.gamma.iter().map(|g| g.abs()).sum();
        assert!((p.total_circulation() + r.total_removed_circulation - full.total_circulation()).abs() < 1e-13 * scale);
        assert!(p.x.iter().zip(&p.y).all(|(x, y)| (x - 0.5).hypot(*y) <= d));
        let e = body_error(&p, &reference);
        println!(
            "remove beyond {d} L: {} of {} removed, body velocity error {e:.2e} (rel max)",
            r.removed,
            full.len()
        );
        errors.push(e);
        // Again: nothing more to remove, the account stays.
        let r2 = far.apply(&mut p, &BODY_X, &BODY_Y);
        assert_eq!(
            (r2.removed, r2.total_removed_circulation),
            (0, r.total_removed_circulation)
        );
    }
    assert!(errors[1] < errors[0], "removing farther must disturb less");
    assert!(errors[1] < 1e-3);
}

#[test]
fn far_wake_merging_conserves_circulation_and_centroid() {
    let full = sample::wake_like(20_000, DELTA);
    let reference = body_velocity(&full);
    // Far merging: beyond 10 L, pairs within one core radius.
    let (distance, radius) = (10.0, 1.0);
    let prm = FarWakeParams {
        merge_distance: Some(distance),
        merge_radius: radius * DELTA,
        ..Default::default()
    };
    let mut p = full.clone();
    let r = FarWake::new(prm, p.len()).apply(&mut p, &BODY_X, &BODY_Y);
    assert!(r.merged > 1000 && p.len() == full.len() - r.merged, "{r:?}");
    let (gabs, xabs): (f64, f64) = (
        full.gamma.iter().map(|g| g.abs()).sum(),
        full.gamma.iter().zip(&full.x).map(|(g, x)| (g * x).abs()).sum(),
    );
    assert!((p.total_circulation() - full.total_circulation()).abs() < 1e-13 * gabs);
    let moment = |q: &Particles, c: &[f64]| q.gamma.iter().zip(c).map(|(g, x)| g * x).sum::<f64>();
    assert!((moment(&p, &p.x) - moment(&full, &full.x)).abs() < 1e-12 * xabs);
    assert!((moment(&p, &p.y) - moment(&full, &full.y)).abs() < 1e-12 * xabs);
    let e = body_error(&p, &reference);
    println!(
        "merge beyond {} L within {} delta: {} merges, body velocity error {e:.2e} (rel max)",
        distance, radius, r.merged
    );
    assert!(e < 1e-6);
}

/// Body velocity error (rel max) after convecting a 26 m street for `steps` forward-Euler steps of 0.05 s (fast
/// sum) with freezing beyond `distance` body lengths, against the same run without freezing.
fn freeze_error(distance: f64, steps: usize) -> f64 {
    let start = sample::wake_like(8000, DELTA);
    let run = |freeze: Option<f64>| {
        let prm = FarWakeParams {
            freeze_distance: freeze,
            ..Default::default()
        };
        let mut far = FarWake::new(prm, start.len());
        let mut p = start.clone();
        let mut f = FastSum::new(gaussian(), FastSumParams::default());
        let (mut u, mut v) = (vec![0.0; p.len()], vec![0.0; p.len()]);
        let mut frozen = 0;
        for _ in 0..steps {
            frozen = far.apply(&mut p, &BODY_X, &BODY_Y).frozen;
            f.prepare(&p);
            u.fill(0.0);
            v.fill(0.0);
            f.add_self_velocity_skipping(&p, far.frozen(), &mut u, &mut v);
            for &i in far.active() {
                p.x[i] += 0.05 * u[i];
                p.y[i] += 0.05 * v[i];
            }
        }
        (p, frozen)
    };
    let (free, none) = run(None);
    let (frozen, count) = run(Some(distance));
    assert_eq!(none, 0);
    assert!(count > 1000);
    let moved = free
        .x
        .iter()
        .zip(&start.x)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(moved > 1e-3, "the wake must move for the test to mean anything");
    let e = body_error(&frozen, &body_velocity(&free));
    println!(
        "freeze beyond {distance} L ({count} of {} frozen), after {:.0} s: body velocity error {e:.2e} (rel max)",
        start.len(),
        steps as f64 * 0.05
    );
    e
}

#[test]
fn far_wake_freezing_error_at_the_body() {
    let e = freeze_error(Case::default().wake.freeze_distance, 40);
    assert!(e > 0.0 && e < 1e-4);
}

#[test]
#[ignore = "a 10 s horizon, ~10 s to run: cargo test --release --test wake -- --ignored --nocapture"]
fn far_wake_freezing_error_grows_with_time_and_nearness() {
    let d = Case::default().wake.freeze_distance;
    let (e2, e10) = (freeze_error(d, 40), freeze_error(d, 200));
    let e10_near = freeze_error(10.0, 200);
    assert!(e10 > e2, "the error accumulates with time");
    assert!(e10_near > e10, "freezing nearer the body disturbs more");
    assert!(e10 < 1e-4);
}

/// Coarsening settings of the tests: beyond `distance` body lengths, spacing `ratio` d (at least `min` m).
fn coarsening(distance: f64, ratio: f64, min: f64) -> FarWakeParams {
    FarWakeParams {
        coarsen: Some(Coarsening {
            distance,
            spacing_ratio: ratio,
            min_spacing: min,
            after: 0,
        }),
        ..Default::default()
    }
}

/// Circulation, linear impulse (x, y) and angular impulse about the origin: sum g, sum g x, sum g y, sum g |z|^2.
fn invariants(p: &Particles) -> [f64; 4] {
    let mut s = [0.0; 4];
    for k in 0..p.len() {
        let (x, y, g) = (p.x[k], p.y[k], p.gamma[k]);
        s[0] += g;
        s[1] += g * x;
        s[2] += g * y;
        s[3] += g * (x * x + y * y);
    }
    s
}

#[test]
fn coarsening_conserves_circulation_linear_and_angular_impulse() {
    // The wake-like street (runs of either sign, a spiral) and a run with unequal circulations.
    let full = sample::wake_like(20_000, DELTA);
    let mut p = full.clone();
    let r = FarWake::new(coarsening(0.5, 0.2, DELTA), p.len()).apply(&mut p, &BODY_X, &BODY_Y);
    assert!(r.coarsened > 1000 && p.len() == full.len() - 2 * r.coarsened, "{r:?}");
    let (before, after) = (invariants(&full), invariants(&p));
    let scale = [
        full.gamma.iter().map(|g| g.abs()).sum::<f64>(),
        full.gamma.iter().zip(&full.x).map(|(g, x)| (g * x).abs()).sum(),
        full.gamma.iter().zip(&full.y).map(|(g, y)| (g * y).abs()).sum(),
        full.gamma
            .iter()
            .zip(full.x.iter().zip(&full.y))
            .map(|(g, (x, y))| (g * (x * x + y * y)).abs())
            .sum(),
    ];
    for k in 0..4 {
        assert!(
            (after[k] - before[k]).abs() < 1e-12 * scale[k],
            "invariant {k}: {} -> {}",
            before[k],
            after[k]
        );
    }
    // The pair merge keeps the first three but not the fourth: what the two-particle replacement is for.
    let mut merged = full.clone();
    let prm = FarWakeParams {
        merge_distance: Some(0.5),
        merge_radius: DELTA,
        ..Default::default()
    };
    FarWake::new(prm, merged.len()).apply(&mut merged, &BODY_X, &BODY_Y);
    let lost = (invariants(&merged)[3] - before[3]).abs();
    println!(
        "angular impulse: coarsened {:.1e}, pair-merged {lost:.1e} (of {:.1e})",
        (after[3] - before[3]).abs(),
        scale[3]
    );
    // ... by far more than the tolerance the coarsening meets.
    assert!(lost > 100.0 * 1e-12 * scale[3]);

    let (x, y, g) = ([0.3, 0.1, -0.2, 0.4], [1.0, 1.2, 0.9, 1.5], [-1.0, -3.0, -0.5, -2.0]);
    let rep = replace_run(&x, &y, &g);
    let two = Particles {
        x: vec![rep.first[0], rep.second[0]],
        y: vec![rep.first[1], rep.second[1]],
        gamma: vec![rep.gamma; 2],
    };
    let four = Particles {
        x: x.to_vec(),
        y: y.to_vec(),
        gamma: g.to_vec(),
    };
    for (a, b) in invariants(&two).iter().zip(invariants(&four)) {
        assert!((a - b).abs() < 1e-13 * b.abs().max(1.0), "{a} vs {b}");
    }
    // Ordered along the run: the first new particle on the side of the run's first.
    let d = |p: [f64; 2]| (p[0] - x[0]).hypot(p[1] - y[0]);
    assert!(d(rep.first) < d(rep.second));
}

/// Largest velocity difference at points a distance `d` (m) above the middle of a straight row of equal vortices
/// spaced `s` (m), before and after one coarsening pass, relative to the sheet's velocity gamma / (2 s).
fn coarsened_row_error(s: f64, d: f64) -> f64 {
    let n = 4000;
    let g = 1e-3;
    let row = Particles {
        x: (0..n).map(|k| (k as f64 + 0.5) * s).collect(),
        y: vec![0.0; n],
        gamma: vec![g; n],
    };
    let mut coarse = row.clone();
    // A body far away and a fixed target spacing whose cells (side min_spacing / sqrt 2) hold four particles
    // each, consecutive.
    let (bx, by) = ([0.5 * n as f64 * s; 2], [-1e3, -1e3 + 1.0]);
    let r = FarWake::new(coarsening(0.0, 0.0, 4.0 * std::f64::consts::SQRT_2 * s), n).apply(&mut coarse, &bx, &by);
    assert_eq!(r.coarsened, n / 4);
    let mid = 0.5 * n as f64 * s;
    let tx: Vec<f64> = (0..16).map(|k| mid + k as f64 * s / 4.0).collect();
    let ty = vec![d; tx.len()];
    let kernel = Kernel::new(KernelKind::Gaussian, 0.1 * s);
    let mut a = DirectSum::new(kernel);
    a.prepare(&row);
    let mut b = DirectSum::new(kernel);
    b.prepare(&coarse);
    let (ua, va) = eval(&a, &tx, &ty);
    let (ub, vb) = eval(&b, &tx, &ty);
    let e = (0..tx.len())
        .map(|k| (ua[k] - ub[k]).hypot(va[k] - vb[k]))
        .fold(0.0, f64::max);
    e / (g / (2.0 * s))
}

#[test]
fn coarsened_row_field_error_falls_as_the_new_period_predicts() {
    // Four particles become two: the row's period becomes 4 s, and its field departs from the sheet's by
    // O(exp(-2 pi d / (4 s))), while the original row's departure, O(exp(-2 pi d / s)), is far below.
    let s = 0.01;
    let ds = [0.04, 0.06, 0.08];
    let e: Vec<f64> = ds.iter().map(|&d| coarsened_row_error(s, d)).collect();
    let expected = 2.0 * std::f64::consts::PI / (4.0 * s);
    for k in 0..2 {
        let rate = (e[k] / e[k + 1]).ln() / (ds[k + 1] - ds[k]);
        println!(
            "d {} -> {} m: error {:.2e} -> {:.2e}, decay rate {rate:.1} /m (expected {expected:.1})",
            ds[k],
            ds[k + 1],
            e[k],
            e[k + 1]
        );
        assert!((rate / expected - 1.0).abs() < 0.05, "rate {rate}, expected {expected}");
    }
    assert!(e[0] < 1e-2);
}

/// A square vortex patch of side `side` (m), its near edge `gap` (m) behind the unit body's tail, four equal
/// particles in each of k x k cells (the coarsening's cells at a fixed target spacing, so that each four
/// become two) at the same offsets in every cell; total circulation 1e-3 m^2/s. Returns the particles, their
/// target spacing (m) and the patch's spread J = sum over cells of sum g |z - c_cell|^2 (m^4/s).
fn lattice_patch(side: f64, gap: f64, k: usize) -> (Particles, f64, f64) {
    let cell = side / k as f64;
    // Corners on whole multiples of the side, so that every finer lattice is aligned with the cells too.
    let (x0, y0) = (((1.0 + gap) / side).round() * side, -0.5 * side);
    assert!((x0 - 1.0 - gap).abs() < 1e-12, "the gap is a multiple of the side");
    let offsets = [[0.2, 0.3], [0.7, 0.15], [0.4, 0.8], [0.85, 0.6]];
    let centroid = [0, 1].map(|a| offsets.iter().map(|o| o[a]).sum::<f64>() / 4.0);
    let cell_spread: f64 = offsets
        .iter()
        .map(|o| (o[0] - centroid[0]).powi(2) + (o[1] - centroid[1]).powi(2))
        .sum();
    let g = 1e-3 / (4 * k * k) as f64;
    let mut p = Particles::default();
    for i in 0..k {
        for j in 0..k {
            for [ox, oy] in offsets {
                p.x.push(x0 + (i as f64 + ox) * cell);
                p.y.push(y0 + (j as f64 + oy) * cell);
                p.gamma.push(g);
            }
        }
    }
    // The coarsening's cells have the side min_spacing / sqrt 2 (see `Coarsening`).
    let spread = (k * k) as f64 * g * cell_spread * cell * cell;
    (p, cell * std::f64::consts::SQRT_2, spread)
}

#[test]
fn coarsening_near_the_body_errs_at_second_order_in_the_spacing_and_within_its_bound() {
    // A patch 3 core radii wide, its near edge 5 core radii behind the tail (with the default core radius,
    // 0.0125 body lengths: well inside the 0.05 the coarsening once left untouched). Replacing four by two keeps each cell's
    // circulation G and centroid c, so the field at a distance r > a from c (a: the cell's diagonal, which
    // bounds every old and new particle's distance from c) changes only through the cell's moments
    // M_n = sum g (z - c)^n, n >= 2: |dM_n| <= 2 J a^(n - 2) (the two keep J), so the velocity changes by at
    // most 2 J / (2 pi r^3) / (1 - a / r). The Gaussian cores add exp(-r^2 / delta^2) < 1e-10 at 5 core radii.
    let (side, gap) = (3.0 * DELTA, 5.0 * DELTA);
    let (bx, by) = body_points();
    let mut errors = Vec::new();
    for k in [6, 12, 24] {
        let (patch, spacing, spread) = lattice_patch(side, gap, k);
        let reference = body_velocity(&patch);
        let mut coarse = patch.clone();
        let r = FarWake::new(coarsening(0.0, 0.0, spacing), patch.len()).apply(&mut coarse, &BODY_X, &BODY_Y);
        assert_eq!(r.coarsened, k * k, "one replacement per cell");
        let (u, v) = body_velocity(&coarse);
        let error = (0..bx.len())
            .map(|i| (u[i] - reference.0[i]).hypot(v[i] - reference.1[i]))
            .fold(0.0, f64::max);
        let bound = 2.0 * spread / (2.0 * std::f64::consts::PI * gap.powi(3)) / (1.0 - spacing / gap);
        let speed = (0..by.len())
            .map(|i| reference.0[i].hypot(reference.1[i]))
            .fold(0.0, f64::max);
        println!(
            "{k} x {k} cells, spacing {:.3} core radii: error at the body {error:.3e} m/s ({:.2e} of the \
             patch's largest {speed:.3e}), bound {bound:.3e}",
            spacing / DELTA,
            error / speed
        );
        assert!(error <= bound, "error {error:e} above its bound {bound:e}");
        errors.push(error);
    }
    for w in errors.windows(2) {
        let order = (w[0] / w[1]).log2();
        println!("order {order:.3}");
        assert!((order - 2.0).abs() < 0.1, "order {order}");
    }
}

#[test]
fn coarsening_makes_the_count_grow_with_the_log_of_the_extent() {
    // A straight sheet behind the body, from its tail out to `extent` m, 0.1 core radii apart (a slow
    // trailing edge's spacing); coarsened until nothing changes.
    let count = |extent: f64| {
        let s = 0.1 * DELTA;
        let n = (extent / s) as usize;
        let mut p = Particles {
            x: (0..n).map(|k| 1.0 + k as f64 * s).collect(),
            y: vec![0.0; n],
            gamma: vec![1e-4; n],
        };
        let mut far = FarWake::new(coarsening(0.05, 0.1, 0.5 * DELTA), n);
        while far.apply(&mut p, &BODY_X, &BODY_Y).coarsened > 0 {}
        (n, p.len())
    };
    let (n1, c1) = count(1.0);
    let (n10, c10) = count(10.0);
    let (n100, c100) = count(100.0);
    println!("sheet of {n1}, {n10}, {n100} particles coarsened to {c1}, {c10}, {c100}");
    // Each decade of extent adds about the same number of particles.
    let (first, second) = ((c10 - c1) as f64, (c100 - c10) as f64);
    assert!((second / first - 1.0).abs() < 0.3, "{first} then {second}");
    assert!(c100 < n100 / 100);
}

#[test]
fn coarsening_spares_the_body_s_neighbourhood_the_newest_and_mixed_signs() {
    // Eight particles of one sign within a core radius of (x0, 0.5), 0.5 m above the unit body.
    let cluster = |x0: f64, sign: f64| Particles {
        x: (0..8).map(|k| x0 + 1e-3 * (k % 3) as f64).collect(),
        y: (0..8).map(|k| 0.5 + 1e-3 * (k / 3) as f64).collect(),
        gamma: vec![sign * 1e-4; 8],
    };
    let apply = |prm: FarWakeParams, mut p: Particles| {
        let r = FarWake::new(prm, p.len()).apply(&mut p, &BODY_X, &BODY_Y);
        (r.coarsened, p.len())
    };
    assert_eq!(apply(coarsening(0.1, 0.1, DELTA), cluster(0.5, 1.0)), (2, 4));
    assert_eq!(
        apply(coarsening(0.6, 0.1, DELTA), cluster(0.5, 1.0)),
        (0, 8),
        "within the distance"
    );
    let mut newest = coarsening(0.1, 0.1, DELTA);
    if let Some(c) = newest.coarsen.as_mut() {
        c.after = 5;
    }
    assert_eq!(apply(newest, cluster(0.5, 1.0)), (0, 8), "three old ones are not four");
    let mut mixed = cluster(0.5, 1.0);
    for k in (0..8).step_by(2) {
        mixed.gamma[k] = -mixed.gamma[k];
    }
    assert_eq!(
        apply(coarsening(0.1, 0.1, DELTA), mixed.clone()),
        (2, 4),
        "each sign in fours of its own"
    );
    let mut three = mixed.clone();
    three.gamma[7] = -three.gamma[7];
    assert_eq!(
        apply(coarsening(0.1, 0.1, DELTA), three).0,
        1,
        "five of one sign, three of the other"
    );
}
