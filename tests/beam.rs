//! The structural solver against analytic references: free-free modes, the cantilever rolled into a circle by
//! an end moment, rigid-motion invariance, energy conservation and dissipation, the shapes settled under an
//! active moment, second-order convergence in dt, the added-mass term, and zero allocation per step.
//!
//! Run: `cargo test --release --test beam`.

mod common;

use common::allocations::count_allocations;
use common::fit::observed_order;
use nalgebra::{DMatrix, DVector};
use std::f64::consts::PI;
use swimfsi::beam::{AddedMass, Beam, BeamParams, BeamState, ModeKind, StepLoads, modal_analysis, natural_frequencies};

// ---------------------------------------------------------------------------------------------------------

/// The paper's beam (L = 1 m, m = 100 kg/m, EI = 30 N m^2).
fn params(elements: usize) -> BeamParams {
    BeamParams {
        length: 1.0,
        mass_per_length: 100.0,
        bending_stiffness: 30.0,
        damping: 0.0,
        elements,
        axial_stiffness: 1e6,
        rotary_inertia: swimfsi::beam::DEFAULT_ROTARY_INERTIA,
        bossak_alpha: -0.05,
        newton_tolerance: 1e-10,
        newton_max_iterations: 30,
    }
}

/// Loads with no force and a given active moment.
struct Loads {
    fx: Vec<f64>,
    fy: Vec<f64>,
    ma: Vec<f64>,
}

impl Loads {
    fn zero(nodes: usize) -> Loads {
        Loads {
            fx: vec![0.0; nodes],
            fy: vec![0.0; nodes],
            ma: vec![0.0; nodes],
        }
    }
    fn step(&self) -> StepLoads<'_> {
        StepLoads {
            force_x: &self.fx,
            force_y: &self.fy,
            active_moment: &self.ma,
            added_mass: None,
            head: None,
        }
    }
}

/// A smooth, stretch-free bent shape at rest: tangent angle theta(s) = amplitude cos(pi s / L), whose
/// curvature vanishes at both free ends (mostly the first free-free mode).
fn smooth_initial(p: &BeamParams, amplitude: f64) -> BeamState {
    let theta: Vec<f64> = (0..p.nodes())
        .map(|i| amplitude * (PI * i as f64 / p.elements as f64).cos())
        .collect();
    BeamState::from_tangent_angles(p, [0.0, 0.0], &theta).unwrap()
}

// ---------------------------------------------------------------------------------------------------------
// Modes

/// beta_n L of the free-free Euler–Bernoulli beam, roots of cos(x) cosh(x) = 1, refined by Newton from the
/// textbook values 4.7300, 7.8532, 10.9956 (so the reference is exact to round-off, not to 4 decimals).
fn free_free_roots() -> [f64; 3] {
    let mut roots: [f64; 3] = [4.7300, 7.8532, 10.9956];
    for x in roots.iter_mut() {
        for _ in 0..30 {
            let f = x.cos() * x.cosh() - 1.0;
            let df = -x.sin() * x.cosh() + x.cos() * x.sinh();
            *x -= f / df;
        }
        assert!((x.cos() * x.cosh() - 1.0).abs() < 1e-6);
    }
    roots
}

fn analytic_frequencies_hz(p: &BeamParams) -> [f64; 3] {
    free_free_roots().map(|bl| {
        let beta = bl / p.length;
        beta * beta * (p.bending_stiffness / p.mass_per_length).sqrt() / (2.0 * PI)
    })
}

/// Free-free frequencies in vacuum against beta_n^2 sqrt(EI / m): the lumped mass makes every mode too slow
/// by an error of order 2 in the element length, for the default rotary inertia and for none; Richardson
/// extrapolation of the two finest meshes removes it down to 1e-5.
#[test]
fn free_free_frequencies_converge_at_order_two() {
    let exact = analytic_frequencies_hz(&params(20));
    let counts = [10, 20, 40, 80];
    for c in [swimfsi::beam::DEFAULT_ROTARY_INERTIA, 0.0] {
        let freqs: Vec<Vec<f64>> = counts
            .iter()
            .map(|&n| {
                let mut p = params(n);
                p.rotary_inertia = c;
                natural_frequencies(&p, None).unwrap()
            })
            .collect();
        let errors: Vec<[f64; 3]> = freqs
            .iter()
            .map(|f| [0, 1, 2].map(|k| (f[k] - exact[k]) / exact[k]))
            .collect();
        eprintln!("c = {c}: relative frequency errors at {counts:?} elements: {errors:?}");
        // At 20 elements (measured): -0.80 %, -1.35 %, -1.90 % with c = 1/420; -0.77 %, -1.29 %, -1.80 % with 0.
        let e20 = errors[1];
        for k in 0..3 {
            let bound = [0.0085, 0.0140, 0.0195][k];
            assert!(
                e20[k] < 0.0 && -e20[k] < bound,
                "c {c}: mode {} at 20 elements: relative error {:e}",
                k + 1,
                e20[k]
            );
        }
        for w in 1..counts.len() {
            for k in 0..3 {
                let order = observed_order(errors[w - 1][k].abs(), errors[w][k].abs(), 2.0);
                assert!(
                    (1.8..=2.2).contains(&order),
                    "c {c}: mode {} from {} to {} elements: observed order {order} (errors {errors:?})",
                    k + 1,
                    counts[w - 1],
                    counts[w],
                );
            }
        }
        for k in 0..3 {
            let extrapolated = (4.0 * freqs[3][k] - freqs[2][k]) / 3.0;
            let e = (extrapolated - exact[k]) / exact[k];
            eprintln!("c = {c}: mode {}: Richardson (40, 80) error {e:e}", k + 1);
            assert!(
                e.abs() < 1e-5,
                "c {c}: mode {}: Richardson-extrapolated error {e:e}",
                k + 1
            );
        }
    }
}

#[test]
fn modal_analysis_separates_axial_modes_and_accepts_extra_mass() {
    let p = params(20);
    let modes = modal_analysis(&p, None).unwrap();
    // 63 DOFs, 3 rigid: 60 flexible modes, 20 axial (one per element), 21 of the rotary inertia (one per
    // node), 19 bending.
    assert_eq!(modes.len(), 60);
    assert_eq!(modes.iter().filter(|m| m.kind == ModeKind::Axial).count(), 20);
    assert_eq!(modes.iter().filter(|m| m.kind == ModeKind::Rotary).count(), 21);
    let mut massless = p.clone();
    massless.rotary_inertia = 0.0;
    let condensed = modal_analysis(&massless, None).unwrap();
    assert_eq!(condensed.len(), 39);
    assert_eq!(condensed.iter().filter(|m| m.kind == ModeKind::Bending).count(), 19);
    // The first axial mode of the free-free bar: f = (1 / 2L) sqrt(EA / m), lumped to O(h^2).
    let axial = modes.iter().find(|m| m.kind == ModeKind::Axial).unwrap().frequency_hz;
    let exact = (p.axial_stiffness / p.mass_per_length).sqrt() / (2.0 * p.length);
    assert!(
        ((axial - exact) / exact).abs() < 5e-3,
        "first axial {axial} Hz vs {exact} Hz"
    );
    // A uniform extra translational mass 3 m per node scales every frequency by sqrt(m / (m + 3 m)) = 1/2,
    // exactly when all the mass is translational (c = 0).
    let p = massless;
    let n = p.nodes();
    let le = p.element_length();
    let mut extra = DMatrix::zeros(2 * n, 2 * n);
    for i in 0..n {
        let share = if i == 0 || i == n - 1 { 0.5 } else { 1.0 };
        extra[(2 * i, 2 * i)] = 3.0 * p.mass_per_length * le * share;
        extra[(2 * i + 1, 2 * i + 1)] = 3.0 * p.mass_per_length * le * share;
    }
    let dry = natural_frequencies(&p, None).unwrap();
    let wet = natural_frequencies(&p, Some(&extra)).unwrap();
    for k in 0..3 {
        assert!(
            (wet[k] / dry[k] - 0.5).abs() < 1e-9,
            "mode {}: ratio {}",
            k + 1,
            wet[k] / dry[k]
        );
    }
}

// ---------------------------------------------------------------------------------------------------------
// Statics

/// A cantilever (head clamped at the origin, heading +x) under a tail moment M rolls onto the circle of
/// radius EI / M, up to the full circle M = 2 pi EI / L. The tail moment is applied as a uniform active
/// moment: with the head clamped its virtual work ∫ M_a delta kappa ds = M_a delta theta(L) is that of a tail
/// moment M_a.
#[test]
fn cantilever_under_end_moment_rolls_into_exact_circle() {
    let p = params(20);
    let (ei, l) = (p.bending_stiffness, p.length);
    let n = p.nodes();
    let mut beam = Beam::new(p.clone(), BeamState::straight(&p)).unwrap();
    for fraction in [0.25, 0.5, 0.75, 1.0] {
        let m = fraction * 2.0 * PI * ei / l;
        let mut loads = Loads::zero(n);
        loads.ma.fill(m);
        let mut step = loads.step();
        step.head = Some([0.0, 0.0, 0.0]);
        beam.solve_static(&step, 8).unwrap();
        let r = ei / m;
        let q = &beam.state().q;
        let mut worst: f64 = 0.0;
        for i in 0..n {
            let s = i as f64 * p.element_length();
            let (x, y) = (r * (s / r).sin(), r * (1.0 - (s / r).cos()));
            worst = worst.max((q[3 * i] - x).hypot(q[3 * i + 1] - y));
            worst = worst.max((q[3 * i + 2] - s / r).abs() * l);
        }
        eprintln!("cantilever M = {fraction} x 2 pi EI / L: worst distance from the exact circle {worst:e} m");
        assert!(
            worst < 1e-8 * l,
            "M = {fraction} x 2 pi EI / L: worst node distance from the circle {worst:e} m"
        );
    }
}

/// Rigid translations and rotations (90 and 360 degrees) of the straight beam, at rest and with a rigid
/// velocity field, create no internal force or strain energy; and the internal force of a bent, moving beam
/// rotates with the beam (objectivity, with damping on).
#[test]
fn rigid_motions_create_no_internal_force() {
    let mut p = params(20);
    p.damping = 0.05;
    let n = p.nodes();
    let beam = Beam::new(p.clone(), BeamState::straight(&p)).unwrap();
    // Positions metres from the origin are known to ~1e-16 m, so the axial penalty alone leaves forces of
    // order EA / L_e * 1e-16 m: forces are measured against EA (the force of unit strain), moments against
    // EI / L (those of unit curvature).
    let force_scale = p.axial_stiffness;
    let moment_scale = p.bending_stiffness / p.length;
    let zero_ma = vec![0.0; n];
    let mut f = vec![0.0; 3 * n];
    for angle in [PI / 2.0, 2.0 * PI, 1.0] {
        let (c, s) = (angle.cos(), angle.sin());
        let mut st = BeamState::straight(&p);
        let omega = 0.7;
        let (tx, ty) = (3.0, -2.0);
        for i in 0..n {
            let x0 = i as f64 * p.element_length();
            st.q[3 * i] = tx + c * x0;
            st.q[3 * i + 1] = ty + s * x0;
            st.q[3 * i + 2] = angle;
            // Rigid velocity: translation plus rotation about the head.
            st.v[3 * i] = 0.4 - omega * s * x0;
            st.v[3 * i + 1] = -0.1 + omega * c * x0;
            st.v[3 * i + 2] = omega;
        }
        beam.internal_force(&st, &zero_ma, &mut f).unwrap();
        let fmax = (0..n)
            .map(|i| f[3 * i].abs().max(f[3 * i + 1].abs()))
            .fold(0.0f64, f64::max);
        let mmax = (0..n).map(|i| f[3 * i + 2].abs()).fold(0.0f64, f64::max);
        eprintln!("rigid rotation {angle}: max force {fmax:e} N, max moment {mmax:e} N m");
        assert!(
            fmax < 1e-10 * force_scale,
            "rotation {angle}: internal force {fmax:e} N"
        );
        assert!(
            mmax < 1e-10 * moment_scale,
            "rotation {angle}: internal moment {mmax:e} N m"
        );
        assert!(beam.strain_energy(&st) < 1e-10 * moment_scale);
    }

    let bent = BeamState::arc(&p, 2.0, 0.3);
    let mut bent_v = bent.clone();
    for i in 0..n {
        bent_v.v[3 * i + 2] = 0.5 * i as f64 / n as f64;
    }
    let ma: Vec<f64> = (0..n).map(|i| 1.0 + 0.1 * i as f64).collect();
    let mut f0 = vec![0.0; 3 * n];
    beam.internal_force(&bent_v, &ma, &mut f0).unwrap();
    let fscale = f0.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    for angle in [PI / 2.0, 2.0 * PI, -2.5] {
        let (c, s) = (angle.cos(), angle.sin());
        let mut rot = bent_v.clone();
        for i in 0..n {
            let (x, y) = (bent_v.q[3 * i], bent_v.q[3 * i + 1]);
            rot.q[3 * i] = c * x - s * y + 5.0;
            rot.q[3 * i + 1] = s * x + c * y - 1.0;
            rot.q[3 * i + 2] = bent_v.q[3 * i + 2] + angle;
            let (vx, vy) = (bent_v.v[3 * i], bent_v.v[3 * i + 1]);
            rot.v[3 * i] = c * vx - s * vy;
            rot.v[3 * i + 1] = s * vx + c * vy;
        }
        beam.internal_force(&rot, &ma, &mut f).unwrap();
        let mut worst: f64 = 0.0;
        for i in 0..n {
            let (fx, fy) = (f0[3 * i], f0[3 * i + 1]);
            worst = worst
                .max((f[3 * i] - (c * fx - s * fy)).abs())
                .max((f[3 * i + 1] - (s * fx + c * fy)).abs())
                .max((f[3 * i + 2] - f0[3 * i + 2]).abs());
        }
        eprintln!("objectivity, rotation {angle}: error {worst:e} N of {fscale:e} N");
        assert!(
            worst < 1e-10 * fscale,
            "rotation {angle}: objectivity error {worst:e} N of {fscale:e} N"
        );
    }
}

// ---------------------------------------------------------------------------------------------------------
// Dynamics

/// Total energy history of a free beam released at rest from the smooth bent shape of tangent amplitude
/// `amplitude` (rad), started consistently.
fn free_vibration_energy(p: &BeamParams, amplitude: f64, dt: f64, duration: f64) -> Vec<f64> {
    let n = p.nodes();
    let mut beam = Beam::new(p.clone(), smooth_initial(p, amplitude)).unwrap();
    let loads = Loads::zero(n);
    beam.make_consistent(&loads.step()).unwrap();
    let steps = (duration / dt).round() as usize;
    let mut e = vec![beam.kinetic_energy(beam.state()) + beam.strain_energy(beam.state())];
    for _ in 0..steps {
        beam.solve_step(dt, &loads.step()).unwrap();
        beam.commit();
        e.push(beam.kinetic_energy(beam.state()) + beam.strain_energy(beam.state()));
    }
    e
}

/// Undamped, strongly nonlinear free vibration (tangent swinging by +-0.8 rad) with the trapezoidal rule
/// (alpha_B = 0): the energy error stays bounded and shrinks as dt^2. With eta > 0 and alpha_B < 0 the energy
/// decays monotonically.
#[test]
fn undamped_energy_is_conserved_to_order_dt2_and_damping_dissipates() {
    let mut p = params(10);
    p.bossak_alpha = 0.0;
    let duration = 1.0;
    // Relative energy error: (max, rms) over the run. The max samples an oscillating error and so
    // converges less regularly; the order is taken on the rms.
    let drift = |dt: f64| {
        let e = free_vibration_energy(&p, 0.8, dt, duration);
        let max = e.iter().map(|x| (x - e[0]).abs()).fold(0.0f64, f64::max) / e[0];
        let rms = (e.iter().map(|x| (x - e[0]).powi(2)).sum::<f64>() / e.len() as f64).sqrt() / e[0];
        (max, rms)
    };
    let dts = [0.004, 0.002, 0.001];
    let drifts: Vec<(f64, f64)> = dts.iter().map(|&dt| drift(dt)).collect();
    eprintln!("undamped energy error (max, rms) at dt {dts:?}: {drifts:?}");
    // Measured: max 1.2e-3, 3.4e-4, 7.2e-5; rms 3.8e-4, 9.6e-5, 2.3e-5.
    assert!(drifts[2].0 < 1e-4, "energy drift {drifts:?}");
    for w in 1..dts.len() {
        let order = observed_order(drifts[w - 1].1, drifts[w].1, 2.0);
        assert!(
            (1.8..=2.2).contains(&order),
            "energy drift (max, rms) {drifts:?}: order {order}"
        );
    }

    p.damping = 0.01;
    p.bossak_alpha = -0.05;
    let e = free_vibration_energy(&p, 0.8, 0.002, duration);
    for w in e.windows(2) {
        assert!(w[1] <= w[0] * (1.0 + 1e-12), "damped energy rose: {} -> {}", w[0], w[1]);
    }
    assert!(
        e.last().unwrap() < &(0.5 * e[0]),
        "damped energy {} of {}",
        e.last().unwrap(),
        e[0]
    );
}

/// Runs a free, strongly damped beam from rest under a constant active moment until it settles.
fn settle(p: &BeamParams, ma: &[f64]) -> Beam {
    let n = p.nodes();
    let mut beam = Beam::new(p.clone(), BeamState::straight(p)).unwrap();
    let mut loads = Loads::zero(n);
    loads.ma.copy_from_slice(ma);
    for _ in 0..1200 {
        beam.solve_step(0.01, &loads.step()).unwrap();
        beam.commit();
    }
    beam
}

/// A uniform active moment M on a free damped beam settles to the circular arc of curvature M / EI (all
/// nodes on a circle of radius EI / M); a linearly varying one to the curvature profile M_a(s) / EI, with the
/// tangent angle its exact integral.
#[test]
fn active_moment_settles_to_matching_curvature() {
    let mut p = params(20);
    p.damping = 0.15;
    let n = p.nodes();
    let ei = p.bending_stiffness;
    let le = p.element_length();

    let m = 20.0;
    let beam = settle(&p, &vec![m; n]);
    let q = &beam.state().q;
    let vmax = beam.state().v.amax();
    assert!(vmax < 1e-9, "not settled: max velocity {vmax:e}");
    let mut kappa = vec![0.0; n];
    beam.curvature_at_nodes(beam.state(), &mut kappa);
    let worst_k = kappa.iter().map(|k| (k - m / ei).abs()).fold(0.0f64, f64::max);
    eprintln!("uniform active moment: max velocity {vmax:e} m/s, curvature error {worst_k:e} 1/m");
    for k in &kappa {
        assert!((k - m / ei).abs() < 1e-8 * m / ei, "curvature {k} vs {}", m / ei);
    }
    // Centre of the circle: from node 0 along its normal at distance R.
    let r = ei / m;
    let (th0, x0, y0) = (q[2], q[0], q[1]);
    let (cx, cy) = (x0 - r * th0.sin(), y0 + r * th0.cos());
    let worst_r = (0..n)
        .map(|i| ((q[3 * i] - cx).hypot(q[3 * i + 1] - cy) - r).abs())
        .fold(0.0f64, f64::max);
    eprintln!("uniform active moment: worst node distance from the circle {worst_r:e} m");
    for i in 0..n {
        let d = (q[3 * i] - cx).hypot(q[3 * i + 1] - cy);
        assert!(
            (d - r).abs() < 1e-8 * p.length,
            "node {i}: distance from centre {d} vs R = {r}"
        );
    }

    let (m0, m1) = (5.0, 25.0);
    let ma: Vec<f64> = (0..n).map(|i| m0 + (m1 - m0) * i as f64 / (n - 1) as f64).collect();
    let beam = settle(&p, &ma);
    beam.curvature_at_nodes(beam.state(), &mut kappa);
    let q = &beam.state().q;
    let mut worst = (0.0f64, 0.0f64);
    for i in 0..n {
        let s = i as f64 * le;
        let exact = (m0 + (m1 - m0) * s / p.length) / ei;
        let turn = (m0 * s + 0.5 * (m1 - m0) * s * s / p.length) / ei;
        worst = (
            worst.0.max((kappa[i] - exact).abs()),
            worst.1.max((q[3 * i + 2] - q[2] - turn).abs()),
        );
    }
    eprintln!(
        "linear active moment: worst curvature error {:e} 1/m, tangent-turn error {:e} rad",
        worst.0, worst.1
    );
    for i in 0..n {
        let s = i as f64 * le;
        let exact = (m0 + (m1 - m0) * s / p.length) / ei;
        assert!(
            (kappa[i] - exact).abs() < 1e-8 * m1 / ei,
            "node {i}: curvature {} vs {exact}",
            kappa[i]
        );
        let turn = (m0 * s + 0.5 * (m1 - m0) * s * s / p.length) / ei;
        assert!(
            (q[3 * i + 2] - q[2] - turn).abs() < 1e-8,
            "node {i}: tangent turn {} vs {turn}",
            q[3 * i + 2] - q[2]
        );
    }
}

/// The Bossak scheme is second order in dt: strongly nonlinear free vibration (tangent swinging by +-0.5
/// rad) of a damped beam with alpha_B = -0.1, started consistently, errors against a run at dt / 16 of the
/// finest. The axial penalty is lowered to EA = 1e4 N here so that its (undamped) axial modes are resolved
/// by the coarsest step; with EA = 1e6 they are not, and the coarse runs are outside the asymptotic range.
#[test]
fn bossak_converges_at_order_two_in_dt() {
    let mut p = params(10);
    p.bossak_alpha = -0.1;
    p.damping = 0.01;
    p.axial_stiffness = 1e4;
    let duration = 0.5;
    let run = |dt: f64| {
        let n = p.nodes();
        let mut beam = Beam::new(p.clone(), smooth_initial(&p, 0.5)).unwrap();
        let loads = Loads::zero(n);
        beam.make_consistent(&loads.step()).unwrap();
        for _ in 0..(duration / dt).round() as usize {
            beam.solve_step(dt, &loads.step()).unwrap();
            beam.commit();
        }
        beam.state().q.clone()
    };
    let dts = [0.004, 0.002, 0.001];
    let reference = run(0.0000625);
    let errors: Vec<f64> = dts.iter().map(|&dt| (run(dt) - &reference).amax()).collect();
    eprintln!("Bossak errors {errors:?}");
    for w in 1..dts.len() {
        let order = observed_order(errors[w - 1], errors[w], 2.0);
        assert!(
            (1.8..=2.2).contains(&order),
            "errors {errors:?}: observed order {order}"
        );
    }
}

/// With the added mass at full weight and a consistent initial acceleration, a uniform force accelerates
/// the straight beam rigidly at f_i / (m_i + mu_i) step after step, and q follows a t^2 / 2 exactly.
#[test]
fn added_mass_enters_at_full_weight() {
    let p = params(10);
    let n = p.nodes();
    let mass = p.lumped_mass();
    let mu = 2.5; // extra mass ratio per node
    let mut extra = DMatrix::zeros(2 * n, 2 * n);
    let mut initial = BeamState::straight(&p);
    let mut loads = Loads::zero(n);
    for i in 0..n {
        extra[(2 * i, 2 * i)] = mu * mass[3 * i];
        extra[(2 * i + 1, 2 * i + 1)] = mu * mass[3 * i + 1];
        loads.fx[i] = 0.3 * mass[3 * i];
        loads.fy[i] = -0.2 * mass[3 * i + 1];
        initial.a[3 * i] = 0.3 / (1.0 + mu);
        initial.a[3 * i + 1] = -0.2 / (1.0 + mu);
    }
    let mut beam = Beam::new(p.clone(), initial).unwrap();
    let reference = vec![0.0; 2 * n];
    let dt = 0.01;
    let steps = 10;
    for _ in 0..steps {
        let mut step = loads.step();
        step.added_mass = Some(AddedMass {
            matrix: &extra,
            reference_acceleration: &reference,
        });
        beam.solve_step(dt, &step).unwrap();
        beam.commit();
    }
    let t = steps as f64 * dt;
    let st = beam.state();
    for i in 0..n {
        let x0 = i as f64 * p.element_length();
        assert!((st.a[3 * i] - 0.3 / (1.0 + mu)).abs() < 1e-9);
        assert!((st.q[3 * i] - x0 - 0.5 * 0.3 / (1.0 + mu) * t * t).abs() < 1e-11);
        assert!((st.q[3 * i + 1] + 0.5 * 0.2 / (1.0 + mu) * t * t).abs() < 1e-11);
    }
}

/// A prescribed head follows its motion exactly and the coupling-style repeated solves from the committed
/// state give the same trial.
#[test]
fn prescribed_head_and_repeated_solves() {
    let p = params(20);
    let n = p.nodes();
    let mut beam = Beam::new(p.clone(), BeamState::straight(&p)).unwrap();
    let loads = Loads::zero(n);
    let dt = 0.00125;
    for k in 1..=200 {
        let t = k as f64 * dt;
        let head = [0.0, 0.004 * (2.0 * PI * 2.0 * t).sin(), 0.0];
        let mut step = loads.step();
        step.head = Some(head);
        let first = beam.solve_step(dt, &step).unwrap();
        let trial = beam.trial().clone();
        let again = beam.solve_step(dt, &step).unwrap();
        assert!(again.newton_iterations <= first.newton_iterations);
        assert!((beam.trial().q.clone() - trial.q).amax() < 1e-12);
        beam.commit();
        let q = &beam.state().q;
        assert!(q[0] == head[0] && q[1] == head[1] && q[2] == head[2]);
    }
    // The tail responds.
    assert!(beam.state().q[3 * (n - 1) + 1].abs() > 1e-4);
}

#[test]
fn from_case_starts_on_the_initial_arc() {
    let case = swimfsi::Case::default();
    let beam = Beam::from_case(&case).unwrap();
    let k = case.initial.curvature;
    let st = beam.state();
    assert_eq!(beam.nodes(), case.structure.elements + 1);
    for i in 0..beam.nodes() {
        let s = i as f64 * case.structure.length / case.structure.elements as f64;
        assert!((st.q[3 * i] - (k * s).sin() / k).abs() < 1e-14);
        assert!((st.q[3 * i + 1] - (1.0 - (k * s).cos()) / k).abs() < 1e-14);
        assert!((st.q[3 * i + 2] - k * s).abs() < 1e-15);
        assert_eq!(st.v[3 * i], -case.initial.velocity);
        assert_eq!(st.v[3 * i + 1], 0.0);
    }
    // The arc is stretch-free: only bending energy EI kappa^2 L / 2.
    let e = beam.strain_energy(st);
    let exact = 0.5 * case.structure.bending_stiffness * k * k * case.structure.length;
    assert!((e - exact).abs() < 1e-12 * exact, "{e} vs {exact}");
}

#[test]
fn a_step_allocates_nothing_after_warm_up() {
    let mut p = params(20);
    p.damping = 0.005;
    let n = p.nodes();
    let mut beam = Beam::new(p.clone(), BeamState::arc(&p, 0.5, 0.01)).unwrap();
    let loads = Loads {
        fx: vec![0.1; n],
        fy: vec![-0.1; n],
        ma: vec![1.0; n],
    };
    let extra = DMatrix::from_fn(2 * n, 2 * n, |i, j| if i == j { 10.0 } else { 0.1 });
    let reference = DVector::<f64>::zeros(2 * n);
    let dt = 0.00125;
    let mut run = |steps: usize| {
        for _ in 0..steps {
            let step = StepLoads {
                added_mass: Some(AddedMass {
                    matrix: &extra,
                    reference_acceleration: reference.as_slice(),
                }),
                ..loads.step()
            };
            beam.solve_step(dt, &step).unwrap();
            beam.solve_step(dt, &step).unwrap();
            beam.commit();
        }
    };
    run(3);
    let allocations = count_allocations(|| run(20));
    assert_eq!(allocations, 0, "allocations in 20 steps");
}

/// `swimfsi modes --vacuum --json` prints exactly the library's frequencies; without `--vacuum` the medium is the fluid.
#[test]
fn modes_subcommand_prints_the_vacuum_frequencies() {
    let exe = env!("CARGO_BIN_EXE_swimfsi");
    let out = std::process::Command::new(exe)
        .args(["modes", "--vacuum", "--json"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["medium"], "vacuum");
    let printed: Vec<f64> = v["frequencies_hz"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    let expected = natural_frequencies(&BeamParams::from_case(&swimfsi::Case::default()), None).unwrap();
    // serde_json parses floats to within an ulp or two, not exactly.
    assert_eq!(printed.len(), expected.len());
    for (a, b) in printed.iter().zip(&expected) {
        assert!((a - b).abs() < 1e-14 * b, "{a} vs {b}");
    }
    let fluid = std::process::Command::new(exe)
        .args(["modes", "--json"])
        .output()
        .unwrap();
    assert!(fluid.status.success());
    let v: serde_json::Value = serde_json::from_slice(&fluid.stdout).unwrap();
    assert_eq!(v["medium"], "fluid");
}

/// The paper's beam from its case start (bent arc moving head first), driven in vacuum by the imposed
/// travelling moment wave of Eq. 7 for 4 s: internal and active forces are self-equilibrated, so the total
/// linear momentum keeps its initial value to round-off (the Bossak inertia term conserves it exactly), and
/// Newton stays within a few iterations per step.
#[test]
fn travelling_wave_in_vacuum_conserves_linear_momentum() {
    let case = swimfsi::Case::default();
    let mut beam = Beam::from_case(&case).unwrap();
    let n = beam.nodes();
    let w = &case.actuation.wave;
    let l = case.structure.length;
    let dt = case.numerics.dt;
    let mut loads = Loads::zero(n);
    beam.make_consistent(&loads.step()).unwrap();
    let momentum = |b: &Beam| {
        let (m, v) = (b.mass(), &b.state().v);
        (0..n).fold((0.0, 0.0), |(px, py), i| {
            (px + m[3 * i] * v[3 * i], py + m[3 * i + 1] * v[3 * i + 1])
        })
    };
    let p0 = momentum(&beam);
    let total_mass = case.structure.mass_per_length * l;
    assert!((p0.0 + total_mass * case.initial.velocity).abs() < 1e-12);
    let steps = (4.0 / dt) as usize;
    let mut max_its = 0;
    let mut worst: f64 = 0.0;
    for k in 1..=steps {
        let t = k as f64 * dt;
        for i in 0..n {
            let s = i as f64 * l / (n - 1) as f64;
            let amp = w.amplitude_head + (w.amplitude_tail - w.amplitude_head) * s / l;
            loads.ma[i] = amp * (2.0 * PI * s / w.wavelength - 2.0 * PI * w.frequency * t).sin();
        }
        let r = beam.solve_step(dt, &loads.step()).unwrap();
        max_its = max_its.max(r.newton_iterations);
        beam.commit();
        let p = momentum(&beam);
        worst = worst.max((p.0 - p0.0).abs()).max((p.1 - p0.1).abs());
    }
    let mut kappa = vec![0.0; n];
    beam.curvature_at_nodes(beam.state(), &mut kappa);
    let kmax = kappa.iter().fold(0.0f64, |m, k| m.max(k.abs()));
    eprintln!(
        "wave in vacuum: momentum drift {worst:e} kg m/s, max Newton iterations {max_its}, max |kappa| {kmax} 1/m"
    );
    assert!(kmax > 0.01, "the wave bends the body");
    assert!(worst < 1e-10 * total_mass * 1.0, "momentum drift {worst:e}");
    assert!(max_its <= 4, "Newton iterations per step up to {max_its}");
}

/// Kelvin–Voigt damping on bending is stiffness-proportional at the straight state (C = eta K for the
/// bending DOFs), so a small free vibration in the first mode decays with the damping ratio
/// zeta = eta omega_1 / 2 exactly for the discrete beam: measured from the logarithmic decrement of the
/// tail's peaks (trapezoidal rule, no numerical damping, 400 steps per period).
#[test]
fn kelvin_voigt_damping_ratio_of_the_first_mode() {
    let mut p = params(20);
    p.damping = 0.005;
    p.bossak_alpha = 0.0;
    let n = p.nodes();
    let modes = modal_analysis(&p, None).unwrap();
    let first = modes.iter().find(|m| m.kind == ModeKind::Bending).unwrap();
    let omega = 2.0 * PI * first.frequency_hz;
    let tail = 3 * (n - 1) + 1;
    let mut init = BeamState::straight(&p);
    init.q += &first.shape * (1e-4 / first.shape[tail].abs());
    let mut beam = Beam::new(p.clone(), init).unwrap();
    let loads = Loads::zero(n);
    beam.make_consistent(&loads.step()).unwrap();
    let period = 1.0 / first.frequency_hz;
    let dt = period / 400.0;
    let mut y = vec![beam.state().q[tail]];
    for _ in 0..(3.2 * period / dt) as usize {
        beam.solve_step(dt, &loads.step()).unwrap();
        beam.commit();
        y.push(beam.state().q[tail]);
    }
    // Peaks of |y| with parabolic interpolation (sign alternates every half period).
    let mut peaks = Vec::new();
    for k in 1..y.len() - 1 {
        let (a, b, c) = (y[k - 1].abs(), y[k].abs(), y[k + 1].abs());
        if b > a && b >= c {
            let denom = a - 2.0 * b + c;
            peaks.push(b - 0.125 * (a - c) * (a - c) / denom);
        }
    }
    assert!(peaks.len() >= 5, "peaks {peaks:?}");
    // Between |y| peaks half a damped period apart: ln ratio = pi zeta / sqrt(1 - zeta^2).
    let half_periods = (peaks.len() - 1) as f64;
    let delta = (peaks[0] / peaks[peaks.len() - 1]).ln() / half_periods;
    let zeta = delta / (PI * PI + delta * delta).sqrt();
    let expected = 0.5 * p.damping * omega;
    eprintln!("first-mode damping ratio {zeta} vs eta omega / 2 = {expected}");
    assert!((zeta - expected).abs() < 1e-3 * expected, "zeta {zeta} vs {expected}");
}
