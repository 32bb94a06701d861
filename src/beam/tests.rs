//! Unit tests that need the private residual: consistency of the tangent, quadratic Newton convergence.

use super::*;
use crate::linalg as lu;
use assembly::{Dyn, Eval};

fn params(elements: usize, ea: f64, eta: f64) -> BeamParams {
    BeamParams {
        length: 1.0,
        mass_per_length: 100.0,
        bending_stiffness: 30.0,
        damping: eta,
        elements,
        axial_stiffness: ea,
        rotary_inertia: DEFAULT_ROTARY_INERTIA,
        bossak_alpha: -0.1,
        newton_tolerance: 1e-10,
        newton_max_iterations: 30,
    }
}

/// A strongly deformed, moving state: large rotations (past pi in total), stretched elements.
fn deformed_state(p: &BeamParams) -> BeamState {
    let n = p.nodes();
    let le = p.element_length();
    let mut s = BeamState::straight(p);
    for i in 0..n {
        let si = i as f64 * le;
        let th = 4.0 * si + 0.3 * (7.0 * si).sin();
        s.q[3 * i] = (1.01 + 0.02 * (3.0 * si).cos()) * (th.sin() / 4.0) + 0.1;
        s.q[3 * i + 1] = (1.0 - th.cos()) / 4.0 - 0.2;
        s.q[3 * i + 2] = th + 0.05 * (11.0 * si).sin();
        s.v[3 * i] = 0.3 * (5.0 * si).sin();
        s.v[3 * i + 1] = -0.2 + 0.4 * si;
        s.v[3 * i + 2] = 2.0 * (2.0 * si).cos();
        s.a[3 * i] = 1.0 - si;
        s.a[3 * i + 1] = 0.5 * si;
        s.a[3 * i + 2] = -3.0 * si;
    }
    s
}

struct Setup {
    fx: Vec<f64>,
    fy: Vec<f64>,
    ma: Vec<f64>,
    mass_a: DMatrix<f64>,
    aref: Vec<f64>,
}

fn setup(n: usize) -> Setup {
    let nt = 2 * n;
    // A symmetric positive definite, fully populated added mass.
    let mass_a = DMatrix::from_fn(nt, nt, |i, j| {
        let d = (i as f64 - j as f64).abs();
        if i == j { 20.0 } else { 3.0 / (1.0 + d) }
    });
    Setup {
        fx: (0..n).map(|i| 0.3 * i as f64).collect(),
        fy: (0..n).map(|i| 1.0 - 0.1 * i as f64).collect(),
        ma: (0..n).map(|i| 2.0 + (i as f64).sin()).collect(),
        mass_a,
        aref: (0..nt).map(|i| 0.1 * (i as f64).cos()).collect(),
    }
}

/// Residual and tangent of `beam` at trial q for the given evaluation.
fn residual(beam: &mut Beam, eval: &Eval, q: &DVector<f64>) -> (DVector<f64>, DMatrix<f64>) {
    beam.ws.delta.copy_from(&(q - &beam.state.q));
    beam.sync_trial_q();
    beam.update_rates(eval);
    beam.assemble(eval, true);
    (beam.ws.r.clone(), beam.ws.k.clone())
}

fn check_tangent(ea: f64, eta: f64, dynamic: bool, added_mass: bool) {
    let p = params(6, ea, eta);
    let n = p.nodes();
    let s = setup(n);
    let loads = StepLoads {
        force_x: &s.fx,
        force_y: &s.fy,
        active_moment: &s.ma,
        added_mass: added_mass.then_some(AddedMass {
            matrix: &s.mass_a,
            reference_acceleration: &s.aref,
        }),
        head: None,
    };
    let state = deformed_state(&p);
    let mut beam = Beam::new(p, state.clone()).unwrap();
    // A large dt keeps inertia and stiffness of the same order, so the check sees both.
    let d = Dyn {
        dt: 0.05,
        alpha: -0.1,
        beta: 0.25 * 1.1 * 1.1,
        gamma: 0.6,
    };
    let eval = Eval {
        loads: &loads,
        dynamic: dynamic.then_some(d),
        load_factor: 1.0,
    };
    let mut q = state.q.clone();
    for i in 0..q.len() {
        q[i] += 0.01 * ((i * 7 % 5) as f64 - 2.0);
    }
    let (_, k) = residual(&mut beam, &eval, &q);
    let h = 1e-6;
    let mut worst: f64 = 0.0;
    for j in 0..q.len() {
        let mut qp = q.clone();
        let mut qm = q.clone();
        qp[j] += h;
        qm[j] -= h;
        let (rp, _) = residual(&mut beam, &eval, &qp);
        let (rm, _) = residual(&mut beam, &eval, &qm);
        let fd = (rp - rm) / (2.0 * h);
        let col = k.column(j);
        let scale = col.amax().max(fd.amax());
        worst = worst.max((fd - col).amax() / scale);
    }
    eprintln!(
        "tangent vs finite differences (EA {ea}, eta {eta}, dynamic {dynamic}, added mass {added_mass}): {worst:e}"
    );
    assert!(
        worst < 1e-6,
        "tangent vs central finite differences (EA {ea}, eta {eta}, dynamic {dynamic}, added mass {added_mass}): relative error {worst:e}"
    );
}

#[test]
fn tangent_matches_finite_differences_static() {
    check_tangent(1e4, 0.0, false, false);
    check_tangent(1e6, 0.0, false, false);
}

#[test]
fn tangent_matches_finite_differences_dynamic_damped_added_mass() {
    check_tangent(1e4, 0.0, true, false);
    check_tangent(1e4, 0.02, true, false);
    check_tangent(1e4, 0.02, true, true);
}

#[test]
fn sinc_series_matches_closed_form() {
    for &a in &[0.49, 0.3, 0.1, 0.01] {
        let (f, f1, f2) = element::sinc3(a);
        let (s, c) = f64::sin_cos(a);
        assert!((f - s / a).abs() < 1e-15);
        if a > 0.05 {
            assert!((f1 - (a * c - s) / (a * a)).abs() < 1e-13);
            assert!((f2 - (-s / a - 2.0 * c / (a * a) + 2.0 * s / (a * a * a))).abs() < 1e-11);
        }
    }
    // Continuity across the switch at 0.5.
    let lo = element::sinc3(0.5 - 1e-12);
    let hi = element::sinc3(0.5 + 1e-12);
    assert!((lo.0 - hi.0).abs() < 1e-11 && (lo.1 - hi.1).abs() < 1e-11 && (lo.2 - hi.2).abs() < 1e-10);
}

/// Newton on a hard step (sudden large end loads on a moving beam): the residual falls quadratically,
/// r_{k+1} <= C r_k^2, seen as log r_{k+1} / log r_k near 2 once in the asymptotic range.
#[test]
fn newton_converges_quadratically() {
    let p = params(20, 1e6, 0.01);
    let n = p.nodes();
    let mut fx = vec![0.0; n];
    let mut fy = vec![0.0; n];
    fx[n - 1] = 50.0;
    fy[n - 1] = 300.0;
    let ma = vec![5.0; n];
    let loads = StepLoads {
        force_x: &fx,
        force_y: &fy,
        active_moment: &ma,
        added_mass: None,
        head: None,
    };
    let state = BeamState::arc(&p, 1.0, 0.5);
    let mut beam = Beam::new(p, state).unwrap();
    let d = Dyn {
        dt: 0.02,
        alpha: -0.1,
        beta: 0.25 * 1.1 * 1.1,
        gamma: 0.6,
    };
    let eval = Eval {
        loads: &loads,
        dynamic: Some(d),
        load_factor: 1.0,
    };
    beam.ws.delta.fill(0.0);
    beam.sync_trial_q();
    let mut history = Vec::new();
    for _ in 0..12 {
        beam.update_rates(&eval);
        let res = beam.assemble(&eval, true);
        history.push(res);
        if res < 1e-11 {
            break;
        }
        lu::factor(&mut beam.ws.k, &mut beam.ws.piv).unwrap();
        lu::solve(&beam.ws.k, &beam.ws.piv, &mut beam.ws.r);
        beam.ws.delta -= &beam.ws.r;
        beam.sync_trial_q();
    }
    assert!(*history.last().unwrap() < 1e-11, "Newton history {history:?}");
    // Rates in the window where the residual is below 1e-1 and the next one above the round-off floor
    // (about 5e-12 here).
    let mut rates = Vec::new();
    for w in history.windows(2) {
        if w[0] < 1e-1 && w[1] > 1e-10 {
            rates.push(w[1].ln() / w[0].ln());
            assert!(
                w[1] < 10.0 * w[0] * w[0],
                "r_(k+1) / r_k^2 unbounded: history {history:?}"
            );
        }
    }
    eprintln!("Newton residual history {history:?}, rates {rates:?}");
    assert!(!rates.is_empty(), "history {history:?}");
    for r in &rates {
        assert!(
            *r > 1.8,
            "Newton convergence not quadratic: rates {rates:?}, history {history:?}"
        );
    }
}

/// On-CPU time of this thread (ns), immune to the machine's load.
fn cpu_ns() -> f64 {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").unwrap();
    s.split_whitespace().next().unwrap().parse().unwrap()
}

/// Where a step's time goes: `cargo test --release --lib profile_parts -- --ignored --nocapture`.
#[test]
#[ignore]
fn profile_parts() {
    let case = crate::Case::default();
    let mut beam = Beam::from_case(&case).unwrap();
    let n = beam.nodes();
    let z = vec![0.0; n];
    let extra = DMatrix::from_fn(2 * n, 2 * n, |i, j| {
        if i == j {
            60.0
        } else {
            5.0 / (1.0 + (i as f64 - j as f64).abs())
        }
    });
    let aref = vec![0.0; 2 * n];
    for added in [false, true] {
        let loads = StepLoads {
            force_x: &z,
            force_y: &z,
            active_moment: &z,
            added_mass: added.then_some(AddedMass {
                matrix: &extra,
                reference_acceleration: &aref,
            }),
            head: None,
        };
        let reps = 2000;
        let mut its = 0;
        let t0 = cpu_ns();
        for _ in 0..reps {
            its += beam.solve_step(0.00125, &loads).unwrap().newton_iterations;
            beam.commit();
        }
        let step = (cpu_ns() - t0) / reps as f64;
        let d = Dyn {
            dt: 0.00125,
            alpha: -0.05,
            beta: 0.25 * 1.05 * 1.05,
            gamma: 0.55,
        };
        let eval = Eval {
            loads: &loads,
            dynamic: Some(d),
            load_factor: 1.0,
        };
        let t0 = cpu_ns();
        for _ in 0..reps {
            beam.update_rates(&eval);
            beam.assemble(&eval, true);
        }
        let asm = (cpu_ns() - t0) / reps as f64;
        let t0 = cpu_ns();
        for _ in 0..reps {
            beam.update_rates(&eval);
            beam.assemble(&eval, false);
        }
        let res = (cpu_ns() - t0) / reps as f64;
        let k0 = beam.ws.k.clone();
        let t0 = cpu_ns();
        for _ in 0..reps {
            beam.ws.k.copy_from(&k0);
            lu::factor(&mut beam.ws.k, &mut beam.ws.piv).unwrap();
        }
        let fac = (cpu_ns() - t0) / reps as f64;
        let t0 = cpu_ns();
        for _ in 0..reps {
            lu::solve(&beam.ws.k, &beam.ws.piv, &mut beam.ws.r);
        }
        let sol = (cpu_ns() - t0) / reps as f64;
        eprintln!(
            "added mass {added}: step {:.1} us ({:.2} its/step), residual+tangent {:.1} us, residual {:.1} us, factor {:.1} us, solve {:.1} us",
            step * 1e-3,
            its as f64 / reps as f64,
            asm * 1e-3,
            res * 1e-3,
            fac * 1e-3,
            sol * 1e-3
        );
    }
}

/// A failed step leaves the committed state untouched: commit is a no-op, and a retry with a smaller dt
/// starts from the committed state.
#[test]
fn failed_step_resets_the_trial() {
    let mut p = params(10, 1e6, 0.0);
    p.newton_max_iterations = 1;
    let n = p.nodes();
    let mut fy = vec![0.0; n];
    fy[n - 1] = 5e3;
    let z = vec![0.0; n];
    let loads = StepLoads {
        force_x: &z,
        force_y: &fy,
        active_moment: &z,
        added_mass: None,
        head: None,
    };
    let mut beam = Beam::new(p, BeamState::arc(&params(10, 1e6, 0.0), 1.0, 0.0)).unwrap();
    let before = beam.state().clone();
    let err = beam.solve_step(0.05, &loads).unwrap_err();
    // One iteration in each attempt: plain Newton, then the retry with backtracking; both are counted.
    assert!(
        matches!(err, BeamError::NewtonNotConverged { iterations: 2, .. }),
        "{err:?}"
    );
    assert_eq!(beam.trial(), &before);
    beam.commit();
    assert_eq!(beam.state(), &before);
}
