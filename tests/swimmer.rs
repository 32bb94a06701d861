//! The coupled swimmer: fluid-loaded modes, the quasi-monolithic coupling, conservation laws, and
//! bad input refused before any step. Long paper runs are `#[ignore]` tests:
//! `cargo test --release --test swimmer -- --ignored --nocapture`.

mod common;

use common::fit::observed_order;
use swimfsi::Case;
use swimfsi::coupling::fluid_loaded_frequencies;
use swimfsi::sim::{Simulation, coupling_params};

fn case(extra: &str) -> Case {
    Case::from_toml_str(extra, "test case").unwrap()
}

/// Table 1 of the paper: 1.071, 3.126, 6.397 Hz. The paper does not say how it computed them, so the check
/// is loose (8%) at its resolution, and the analysis must converge under refinement: successive changes
/// shrink, and the last doubling moves each frequency by less than 0.5%.
#[test]
fn fluid_loaded_modes_match_table_1_and_converge() {
    let table1 = [1.071, 3.126, 6.397];
    let f20 = fluid_loaded_frequencies(&Case::default()).unwrap();
    for (f, t) in f20.iter().zip(table1) {
        assert!((f - t).abs() < 0.08 * t, "{f} Hz against Table 1's {t} Hz");
    }
    let f: Vec<Vec<f64>> = [20, 40, 80, 160]
        .iter()
        .map(|n| fluid_loaded_frequencies(&case(&format!("[structure]\nelements = {n}\n"))).unwrap())
        .collect();
    for (mode, ((a, b), c)) in f[1].iter().zip(&f[2]).zip(&f[3]).take(3).enumerate() {
        let last = (c - b).abs() / c;
        assert!(last < 5e-3, "mode {}: last doubling changes it by {last}", mode + 1);
        // Mode 3 mixes the beam's O(h^2) and the added mass's O(h) errors of the same sign at these
        // resolutions; its changes are small but not yet monotone.
        if mode < 2 {
            let (d1, d2) = ((b - a).abs(), (c - b).abs());
            assert!(d2 < 0.75 * d1, "mode {}: changes {d1} then {d2}", mode + 1);
        }
    }
    let first3: Vec<&[f64]> = f.iter().map(|v| &v[..3]).collect();
    eprintln!("fluid-loaded F1..F3 at 20/40/80/160 elements: {first3:?}");
}

/// In vacuum the same analysis gives the free-free beam, so the fluid lowers every frequency.
#[test]
fn the_fluid_lowers_every_frequency() {
    let c = Case::default();
    let dry = swimfsi::beam::natural_frequencies(&swimfsi::beam::BeamParams::from_case(&c), None).unwrap();
    let wet = fluid_loaded_frequencies(&c).unwrap();
    for (w, d) in wet.iter().zip(&dry).take(3) {
        assert!(w < d, "wet {w} dry {d}");
    }
}

fn wave_case(extra: &str) -> Case {
    case(&format!(
        "[actuation]\nkind = \"wave\"\n[numerics]\nduration = 0.5\n[analysis]\nwindow_steps = 200\n{extra}"
    ))
}

/// At the paper's mass ratio (m = 100 kg/m against rho L = 1000 kg/m) the quasi-monolithic iterations
/// converge in a few iterations per step; the same loop without the added-mass operator fails on the
/// first step.
#[test]
fn added_mass_operator_makes_the_coupling_converge() {
    let c = wave_case("");
    let mut sim = Simulation::new(&c).unwrap();
    let mut worst = 0;
    let mut total = 0;
    for _ in 0..100 {
        let o = sim.step().unwrap();
        worst = worst.max(o.coupling_iterations);
        total += o.coupling_iterations;
    }
    eprintln!(
        "with M_add: mean {} max {worst} iterations per step",
        total as f64 / 100.0
    );
    // The plain loop took 10.9 on average and 13 at most with the lattice shedding rule, whose new particle
    // sits 0.14 panels from the last collocation point (the quarter-panel rule's half a panel took 8 to 12):
    // the circulatory response, which M_add leaves out, is the stronger the nearer it is. The quasi-Newton
    // acceleration, which learns that response within the step, takes 5 ([`swimfsi::coupling`]).
    assert!(
        total <= 6 * 100 && worst <= 8,
        "mean {} max {worst} iterations",
        total as f64 / 100.0
    );

    let mut plain = Simulation::new(&c).unwrap();
    plain.set_coupling(coupling_params(&c, false));
    let failed = (0..5).map(|_| plain.step()).find_map(Result::err);
    let e = failed.expect("the partitioned loop without added mass diverges");
    eprintln!("without M_add: {e}");
}

/// Mean V_par over the second half of a 1 s travelling-wave run, at a given coupling tolerance.
fn mean_velocity(tolerance: f64) -> f64 {
    let mut c = wave_case("");
    c.numerics.duration = 1.0;
    c.numerics.coupling_tolerance = tolerance;
    c.validate().unwrap();
    let mut sim = Simulation::new(&c).unwrap();
    let steps = c.total_steps();
    let mut sum = 0.0;
    for k in 0..steps {
        let o = sim.step().unwrap();
        if k >= steps / 2 {
            sum += o.v_par;
        }
    }
    sum / (steps - steps / 2) as f64
}

/// Converged results do not depend on the coupling tolerance: halving it moves V-bar by < 0.1%.
#[test]
fn results_do_not_depend_on_the_coupling_tolerance() {
    let tol = Case::default().numerics.coupling_tolerance;
    let (a, b) = (mean_velocity(tol), mean_velocity(tol / 2.0));
    eprintln!("V-bar at tol {tol}: {a}, at tol/2: {b}");
    assert!((a - b).abs() < 1e-3 * a.abs(), "{a} vs {b}");
}

/// The Fig. 2 start (initial bend, feedback) on 80 elements: the structural Newton of the first steps starts
/// from a predictor whose scaled residual is 3.7e4 (tolerance 1e-9), and plain Newton diverged from it.
#[test]
fn the_fig2_start_converges_on_a_fine_mesh() {
    let c = case("[structure]\nelements = 80\n[numerics]\nduration = 0.01\n[analysis]\nwindow_steps = 4\n");
    let mut sim = Simulation::new(&c).unwrap();
    for k in 0..c.total_steps() {
        if let Err(e) = sim.step() {
            panic!("step {}: {e}", k + 1);
        }
    }
}

/// Body momentum sum(m v) and fluid impulse rho sum(Gamma (y, -x)) over bound and wake vortices.
fn momenta(sim: &Simulation) -> ([f64; 2], [f64; 2]) {
    let m = sim.beam().mass();
    let (_, _, u, v) = sim.nodes();
    let mut body = [0.0, 0.0];
    for i in 0..u.len() {
        body[0] += m[3 * i] * u[i];
        body[1] += m[3 * i + 1] * v[i];
    }
    let rho = sim.case().fluid.density;
    let (bx, by, bg) = sim.fluid().bound_vortices();
    let w = sim.fluid().wake();
    let mut fluid = [0.0, 0.0];
    let vortices = bx.iter().zip(by).zip(bg).chain(w.x.iter().zip(&w.y).zip(&w.gamma));
    for ((x, y), g) in vortices {
        fluid[0] += rho * g * y;
        fluid[1] -= rho * g * x;
    }
    (body, fluid)
}

/// Largest drift of the total momentum from its initial value, relative to the peak body momentum, over
/// 0.5 s of the travelling wave without friction drag, with the impulse-consistent loads
/// (`fluid.load_model = "vortex-force"`) at dt / `refine`; and the largest total circulation. The body starts
/// straight and the wave is ramped in over 0.1 s (`actuation.wave.ramp`): released from the default initial
/// bend, the elastic moment EI kappa_0 = 3 N m accelerates the body impulsively at t = 0, which leaves a
/// first-order start-up offset (1.4% of the peak body momentum at 40 elements and dt, measured).
fn momentum_drift(elements: usize, refine: usize) -> (f64, f64) {
    let mut c = wave_case(&format!(
        "[fluid]\nfriction_drag = false\nload_model = \"vortex-force\"\n[structure]\nelements = {elements}\n\
         [actuation.wave]\nramp = 0.1\n[initial]\ncurvature = 0.0\n"
    ));
    c.numerics.dt /= refine as f64;
    c.validate().unwrap();
    let mut sim = Simulation::new(&c).unwrap();
    let (b0, f0) = momenta(&sim);
    let (mut drift, mut peak, mut circulation) = (0.0f64, 0.0f64, 0.0f64);
    for _ in 0..c.total_steps() {
        sim.step().unwrap();
        let (b, f) = momenta(&sim);
        peak = peak.max(b[0].hypot(b[1]));
        drift = drift.max((b[0] + f[0] - b0[0] - f0[0]).hypot(b[1] + f[1] - b0[1] - f0[1]));
        let (bound, wake) = sim.fluid().circulation();
        circulation = circulation.max((bound + wake).abs());
    }
    (drift / peak, circulation)
}

/// With no external force the momentum of body plus fluid impulse is conserved: its drift stays below 1e-3
/// of the peak body momentum at every resolution and falls at second order in dt. Kelvin's theorem holds to
/// round-off.
#[test]
fn momentum_of_body_and_fluid_is_conserved_and_kelvin_holds() {
    let runs: Vec<(usize, usize, (f64, f64))> = [(20, 1), (40, 1), (80, 1), (40, 2), (40, 4)]
        .iter()
        .map(|&(n, r)| (n, r, momentum_drift(n, r)))
        .collect();
    for (n, r, (drift, circ)) in &runs {
        eprintln!("{n} elements, dt / {r}: drift / peak body momentum {drift:.3e}; Kelvin {circ:.1e}");
        assert!(*circ < 1e-13, "total circulation {circ:e}");
        assert!(*drift < 1e-3, "{n} elements, dt / {r}: drift {drift}");
    }
    let (p1, p2) = (
        observed_order(runs[1].2.0, runs[3].2.0, 2.0),
        observed_order(runs[3].2.0, runs[4].2.0, 2.0),
    );
    eprintln!("drift: orders in dt {p1:.2}, {p2:.2}");
    assert!(
        p1 > 1.5 && p2 > 1.5,
        "the drift must fall at second order in dt: {p1}, {p2}"
    );
}

/// A bad case is refused before any step runs: non-zero exit, the key in the message, no output written.
#[test]
fn bad_cases_are_refused_before_any_step() {
    let exe = env!("CARGO_BIN_EXE_swimfsi");
    let dir = std::env::temp_dir().join(format!("swimfsi-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (text, key) in [
        ("[actuation.feedback]\ndelay = 0.5882\n", "actuation.feedback.delay"),
        ("[structure]\nbending_stiffness = -30\n", "structure.bending_stiffness"),
        ("[numerics]\nduration = 5.0\n", "analysis.window_steps"),
    ] {
        let file = dir.join("bad.toml");
        std::fs::write(&file, text).unwrap();
        let out_dir = dir.join("out");
        let out = std::process::Command::new(exe)
            .args([
                "run",
                file.to_str().unwrap(),
                "--out",
                out_dir.to_str().unwrap(),
                "--quiet",
            ])
            .output()
            .unwrap();
        assert!(!out.status.success());
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(key), "{err}");
        assert!(!out_dir.exists(), "output written for a refused case");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Runs a case to its end and returns per-step V_par and tail lateral displacement, and the time step.
fn run_series(c: &Case) -> (Vec<f64>, Vec<f64>) {
    let mut sim = Simulation::new(c).unwrap();
    let (mut v, mut tail) = (Vec::new(), Vec::new());
    for _ in 0..c.total_steps() {
        let o = sim.step().unwrap();
        v.push(o.v_par);
        tail.push(o.tail_lateral);
    }
    (v, tail)
}

/// The paper's Fig. 2 case: within the first 20 s the bend grows into a first-mode oscillation (period within
/// 20% of T1), the swimmer swims head first, and V_par oscillates at twice the beat frequency; measured over
/// 6.9-12 s, once the gait is established and before the second mode, which grows from its small seed at
/// about 0.4 1/s and takes over at 18-21 s, disturbs V_par (docs/reproduction.md, Fig. 2). A few minutes:
/// `cargo test --release --test swimmer fig2 -- --ignored --nocapture`.
#[test]
#[ignore]
fn fig2_case_grows_into_a_first_mode_gait_and_swims_head_first() {
    let c = case("[numerics]\nduration = 12.0\n[analysis]\nwindow_steps = 4096\n");
    let (v, tail) = run_series(&c);
    let w = c.analysis.window_steps;
    let s = swimfsi::analysis::summarise_window(&v[v.len() - w..], &tail[tail.len() - w..], c.numerics.dt);
    let t1 = 1.0 / c.analysis.first_natural_frequency;
    // The swimmer is still accelerating, faster and faster: the oscillation of V_par is what is measured, so
    // its least-squares parabola goes first (the mean alone leaves the ramp's low-frequency peak on top).
    let vw = &v[v.len() - w..];
    let basis = nalgebra::DMatrix::from_fn(w, 3, |i, k| (2.0 * i as f64 / (w - 1) as f64 - 1.0).powi(k as i32));
    let coef = basis
        .clone()
        .svd(true, true)
        .solve(&nalgebra::DVector::from_column_slice(vw), 1e-12)
        .unwrap();
    let trend = basis * coef;
    let oscillation: Vec<f64> = vw.iter().zip(trend.iter()).map(|(x, t)| x - t).collect();
    let v_freq = swimfsi::analysis::dominant_frequency(&oscillation, c.numerics.dt);
    eprintln!(
        "Fig. 2 case over the last {w} steps of {} s: {s:?}, T/T1 = {}, V_par frequency {v_freq} Hz",
        c.numerics.duration,
        s.period_s / t1
    );
    assert!((s.period_s / t1 - 1.0).abs() < 0.2);
    assert!(s.mean_velocity > 0.0);
    assert!(
        (v_freq / s.frequency_hz - 2.0).abs() < 0.2,
        "V_par at {v_freq} Hz, beat {} Hz",
        s.frequency_hz
    );
}

/// chi = 2.5 N m^2, otherwise Fig. 2: V-bar stays far below the Fig. 2 case's. The oscillation does not
/// decay: at tau/T1 = 0.63 the reduced model's critical gain is b = 2.02 s^-2 (eta delta = 0.2265 s^-1), and
/// chi = 2.5 gives b = delta chi / EI = 3.78 s^-2, so the straight body is unstable; the oscillation saturates
/// at a few millimetres (measured: 5.2 to 6.0 mm from 2 to 20 s, V-bar 0.011 m/s).
/// `cargo test --release --test swimmer weak_feedback -- --ignored --nocapture`.
#[test]
#[ignore]
fn weak_feedback_saturates_small_and_barely_swims() {
    let c = case("[actuation.feedback]\ngain = 2.5\n[numerics]\nduration = 20.0\n[analysis]\nwindow_steps = 4096\n");
    let (v, tail) = run_series(&c);
    let amp = |a: &[f64]| a.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let early = amp(&tail[1600..4000]);
    let late = amp(&tail[tail.len() - 4000..]);
    let vbar = v[v.len() - 4096..].iter().sum::<f64>() / 4096.0;
    eprintln!("chi = 2.5: tail amplitude {early} m (2-5 s) -> {late} m (last 5 s), V-bar {vbar} m/s");
    assert!(late < 2.0 * early && late > 0.5 * early, "{early} -> {late}");
    assert!(late < 0.01, "{late}");
    assert!(vbar < 0.03, "{vbar}");
}

/// Travelling wave, eta = 0.005 s: V-bar at f = F1 clearly exceeds V-bar at f = 1.5 F1.
/// `cargo test --release --test swimmer wave_resonance -- --ignored --nocapture`.
#[test]
#[ignore]
fn wave_resonance_beats_off_resonance() {
    let vbar = |f: f64| {
        let c = case(&format!(
            "[actuation]\nkind = \"wave\"\n[actuation.wave]\nfrequency = {f}\n[numerics]\nduration = 20.0\n[analysis]\nwindow_steps = 4096\n"
        ));
        let (v, _) = run_series(&c);
        v[v.len() - 4096..].iter().sum::<f64>() / 4096.0
    };
    let f1 = Case::default().analysis.first_natural_frequency;
    let (a, b) = (vbar(f1), vbar(1.5 * f1));
    eprintln!("wave: V-bar {a} m/s at F1, {b} m/s at 1.5 F1");
    assert!(a > 1.5 * b);
}
