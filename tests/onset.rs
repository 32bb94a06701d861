//! The linear stability model of `swimfsi onset` (src/onset/): its modal projection, its two root finders
//! against each other and against the semi-discretization of src/delay, and the undamped closed form.

use nalgebra::{Complex, DMatrix};
use std::f64::consts::PI;
use swimfsi::delay::{DelaySystem, SdConfig, dsubdivision::undamped_branch};
use swimfsi::onset::{LinearModel, ModalDde, OnsetChart, OnsetSpec, WindowKind, scalar_roots};

fn default_model() -> (swimfsi::Case, LinearModel) {
    let case = swimfsi::Case::default();
    let model = LinearModel::from_case(&case, 4).expect("model of the default case");
    (case, model)
}

fn scalar(k: f64, c: f64, b: f64, tau: f64) -> ModalDde {
    ModalDde {
        stiffness: DMatrix::from_element(1, 1, k),
        damping: DMatrix::from_element(1, 1, c),
        feedback: DMatrix::from_element(1, 1, b),
        tau,
    }
}

/// The rightmost growth rate of one scalar oscillator.
fn growth(k: f64, c: f64, b: f64, tau: f64) -> f64 {
    scalar_roots(k, c, b, tau)[0].re
}

/// Collocation nodes enough for spectral accuracy of the rightmost roots: a few nodes per radian of the
/// fastest oscillation over the delay.
fn nodes_for(tau: f64, omega: f64) -> usize {
    30 + (tau * omega).ceil() as usize
}

#[test]
fn feedback_projects_on_the_modes_as_chi_over_ei_times_the_modal_stiffness() {
    // Default case and a finer, stiffer body: the natural spline through the nodes is the beam's own
    // piecewise-cubic deflection when the rotations are condensed (it minimises the bending energy with free
    // ends), so the spline curvature is the element's; the rotary inertia (1/420) is what departs from it.
    let mut other = swimfsi::Case::default();
    other.structure.elements = 32;
    other.structure.bending_stiffness = 45.0;
    for case in [swimfsi::Case::default(), other] {
        let model = LinearModel::from_case(&case, 4).unwrap();
        let p = &model.projection;
        for (n, r) in p.feedback_diagonal_ratio.iter().enumerate() {
            assert!((r - 1.0).abs() < 1e-6, "mode {}: G EI / omega^2 = {r}", n + 1);
        }
        assert!(p.feedback_coupling < 1e-6, "feedback coupling {}", p.feedback_coupling);
        // Kelvin–Voigt on bending: C = eta K_bending, and the bending modes carry no axial strain.
        for (n, r) in p.damping_diagonal_ratio.iter().enumerate() {
            assert!((r - 1.0).abs() < 1e-9, "mode {}: D1 / omega^2 = {r}", n + 1);
        }
        assert!(p.damping_coupling < 1e-9 && p.stiffness_coupling < 1e-9, "{p:?}");
        // The modes are the fluid-loaded ones of `swimfsi modes`.
        let f = swimfsi::coupling::fluid_loaded_frequencies(&case).unwrap();
        for (n, &fn_hz) in f.iter().enumerate().take(4) {
            assert!((model.frequencies_hz[n] - fn_hz).abs() < 1e-12 * fn_hz);
            let w = 2.0 * PI * fn_hz;
            assert!((model.omega2[n] - w * w).abs() < 1e-9 * w * w, "mode {}", n + 1);
        }
    }
}

#[test]
fn default_case_coupled_and_mode_by_mode_roots_agree() {
    let (case, model) = default_model();
    for steps in [150usize, 471, 1000] {
        let sys = model.system(
            case.structure.damping,
            case.actuation.feedback.gain,
            steps as f64 * case.numerics.dt,
        );
        let coupled = sys.roots_solved(true).unwrap();
        let single = sys.roots_solved(false).unwrap();
        for n in 0..4 {
            let a = coupled.iter().find(|r| r.mode == n).unwrap().lambda;
            let b = single.iter().find(|r| r.mode == n).unwrap().lambda;
            assert!((a - b).norm() < 1e-10, "{steps} steps, mode {}: {a} vs {b}", n + 1);
        }
    }
}

#[test]
fn undamped_boundaries_are_the_closed_form() {
    // eta = 0: a root lambda = i omega needs e^(-i omega tau) = +-1, so delta - omega^2 = +-b: the stability
    // boundaries along tau are tau = 2 j pi / sqrt(delta - b) and (2 j + 1) pi / sqrt(delta + b), stable in
    // between from the first to the second (the paper's Eq. 8 with eta = 0; delay::dsubdivision's b_n).
    let (case, model) = default_model();
    let chi = 7.5;
    let t1 = 1.0 / case.analysis.first_natural_frequency;
    for n in 0..3 {
        let delta = model.omega2[n];
        let b = chi * model.feedback_per_gain[(n, n)];
        let (w_minus, w_plus) = ((delta - b).sqrt(), (delta + b).sqrt());
        let mut checked = 0;
        for j in 0..40u32 {
            let (start, end) = (2.0 * j as f64 * PI / w_minus, (2 * j + 1) as f64 * PI / w_plus);
            if end > 3.0 * t1 {
                break;
            }
            if start >= end {
                continue;
            }
            for (tau, branch) in [(start, 2 * j), (end, 2 * j + 1)] {
                if tau == 0.0 {
                    continue;
                }
                // The independent closed form in b: b_n(tau) of the D-subdivision.
                assert!(
                    (undamped_branch(delta, branch, tau) - b).abs() < 1e-9 * delta,
                    "branch {branch}"
                );
                // Bisection of the growth rate's sign change near tau.
                let (mut lo, mut hi) = (tau * (1.0 - 2e-3), tau * (1.0 + 2e-3));
                let glo = growth(delta, 0.0, b, lo);
                assert!(
                    glo * growth(delta, 0.0, b, hi) < 0.0,
                    "mode {} no sign change at {tau}",
                    n + 1
                );
                for _ in 0..60 {
                    let mid = 0.5 * (lo + hi);
                    if growth(delta, 0.0, b, mid) * glo > 0.0 {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                assert!(
                    (0.5 * (lo + hi) - tau).abs() < 1e-9 * tau,
                    "mode {}: {} vs {tau}",
                    n + 1,
                    0.5 * (lo + hi)
                );
                checked += 1;
            }
            let mid = 0.5 * (start + end);
            assert!(
                growth(delta, 0.0, b, mid) < 0.0,
                "mode {} stable inside ({start}, {end})",
                n + 1
            );
        }
        assert!(checked >= 3, "mode {}: only {checked} boundaries", n + 1);
    }

    // The chart finds the same windows from its grid (delays rounded to steps, ends interpolated linearly).
    let spec = OnsetSpec {
        damping: vec![0.0],
        gain: vec![chi],
        tau_over_t1: (1..=300).map(|k| 0.01 * k as f64).collect(),
        dt: case.numerics.dt,
        first_natural_frequency: case.analysis.first_natural_frequency,
        speed: 0.0,
    };
    let chart = OnsetChart::compute(&model, &spec, None).unwrap();
    let delta = model.omega2[0];
    let b = chi * model.feedback_per_gain[(0, 0)];
    // The ends of the non-empty stable bands (2 j pi / sqrt(delta - b), (2 j + 1) pi / sqrt(delta + b)).
    let ends: Vec<f64> = (0..4)
        .filter(|&j| 2.0 * j as f64 / (delta - b).sqrt() < (2 * j + 1) as f64 / (delta + b).sqrt())
        .map(|j| (2 * j + 1) as f64 * PI / (delta + b).sqrt() / t1)
        .filter(|&x| x < 3.0)
        .collect();
    assert!(ends.len() >= 2, "{ends:?}");
    let mode1: Vec<_> = chart
        .windows
        .iter()
        .filter(|w| w.kind == WindowKind::Unstable && w.mode == 1)
        .collect();
    for e in ends {
        // An unstable window of mode 1 starts at each end of a stable band.
        assert!(
            mode1.iter().any(|w| (w.from_tau_over_t1 - e).abs() < 0.01),
            "no window starting at tau/T1 = {e}: {mode1:?}"
        );
    }
}

#[test]
fn newton_and_collocation_agree_on_a_grid() {
    let (case, model) = default_model();
    let t1 = 1.0 / case.analysis.first_natural_frequency;
    let mut worst: f64 = 0.0;
    for eta in [0.0, 0.01] {
        for chi in [2.5, 7.5] {
            for tau_over_t1 in [0.3, 0.85, 1.4, 2.2] {
                let tau = tau_over_t1 * t1;
                for n in 0..3 {
                    let (k, c, b) = (
                        model.omega2[n],
                        eta * model.damping_per_eta[(n, n)],
                        chi * model.feedback_per_gain[(n, n)],
                    );
                    let newton = scalar_roots(k, c, b, tau);
                    let sys = scalar(k, c, b, tau);
                    let nodes = nodes_for(tau, k.sqrt());
                    let colloc = sys.collocation_roots(nodes).unwrap();
                    let diff = (newton[0] - colloc[0]).norm();
                    worst = worst.max(diff);
                    assert!(
                        diff < 1e-8,
                        "eta {eta} chi {chi} tau/T1 {tau_over_t1} mode {}: {} vs {}",
                        n + 1,
                        newton[0],
                        colloc[0]
                    );
                    // Every collocation root within 2 1/s of the rightmost is one Newton found, where the
                    // collocation resolves it (tau |lambda| well below the node count).
                    let resolved = |z: &&Complex<f64>| z.re > colloc[0].re - 2.0 && tau * z.norm() < 0.5 * nodes as f64;
                    for z in colloc.iter().filter(resolved) {
                        assert!(
                            newton.iter().any(|w| (w - z).norm() < 1e-6 * (1.0 + z.norm())),
                            "eta {eta} chi {chi} tau/T1 {tau_over_t1} mode {}: collocation root {z} missed",
                            n + 1
                        );
                    }
                }
            }
        }
    }
    println!("largest difference of the rightmost roots: {worst:.2e} 1/s");
}

#[test]
fn coupled_newton_agrees_with_collocation() {
    // A deliberately coupled system (5% off-diagonal feedback and damping) is solved as one.
    let (case, model) = default_model();
    let t1 = 1.0 / case.analysis.first_natural_frequency;
    let m = 3;
    let mut sys = model.system(0.005, 7.5, 0.0);
    sys.stiffness = sys.stiffness.view((0, 0), (m, m)).into_owned();
    sys.damping = sys.damping.view((0, 0), (m, m)).into_owned();
    sys.feedback = sys.feedback.view((0, 0), (m, m)).into_owned();
    for i in 0..m {
        for j in 0..m {
            if i != j {
                let s = (sys.feedback[(i, i)] * sys.feedback[(j, j)]).sqrt();
                sys.feedback[(i, j)] = 0.05 * s * if i < j { 1.0 } else { -0.7 };
                sys.damping[(i, j)] = 0.05 * (sys.damping[(i, i)] * sys.damping[(j, j)]).sqrt();
            }
        }
    }
    assert!(sys.coupling() > 0.04);
    for tau_over_t1 in [0.63, 1.15, 1.9] {
        sys.tau = tau_over_t1 * t1;
        let newton = sys.roots().unwrap();
        let colloc = sys
            .collocation_roots(nodes_for(sys.tau, sys.stiffness[(m - 1, m - 1)].sqrt()))
            .unwrap();
        for z in colloc.iter().filter(|z| z.re > colloc[0].re - 1.0) {
            let near = newton
                .iter()
                .map(|r| (r.lambda - z).norm())
                .fold(f64::INFINITY, f64::min);
            assert!(
                near < 1e-8,
                "tau/T1 {tau_over_t1}: collocation root {z}, nearest Newton root {near:.2e} away"
            );
        }
        // The modes keep their identity under a weak coupling: the rightmost root of each mode stays near
        // that mode's frequency band.
        for r in sys.rightmost_per_mode().unwrap().into_iter().flatten() {
            assert!(r.lambda.im > 0.0);
        }
    }
}

#[test]
fn semi_discretization_confirms_the_growth_rates_at_its_order() {
    // The Fig. 2 delay (471 steps) and two landmarks; src/delay's semi-discretization (order 3 interpolant,
    // error O(dt^4)) of the same modal oscillators.
    let (case, model) = default_model();
    let (eta, chi) = (case.structure.damping, case.actuation.feedback.gain);
    for steps in [471usize, 680, 1100] {
        let tau = steps as f64 * case.numerics.dt;
        let sys = model.system(eta, chi, tau);
        let per_mode = sys.rightmost_per_mode().unwrap();
        for (n, root) in per_mode.iter().enumerate().take(2) {
            let exact = root.unwrap().lambda;
            let osc = DelaySystem::oscillator(
                model.omega2[n],
                eta * model.damping_per_eta[(n, n)],
                chi * model.feedback_per_gain[(n, n)],
                tau,
            )
            .unwrap();
            let error =
                |r: f64| (osc.semi_discretize(&SdConfig::new(3, tau / r)).unwrap().growth_rate() - exact.re).abs();
            let (coarse, fine) = (error(100.0), error(200.0));
            println!(
                "{steps} steps, mode {}: lambda = {exact}, SD errors {coarse:.2e}, {fine:.2e}",
                n + 1
            );
            assert!(fine < 2e-5, "{steps} steps, mode {}: SD error {fine:e}", n + 1);
            // Fourth order, once the error is above round-off.
            if fine > 1e-11 {
                assert!(coarse / fine > 10.0, "order: {coarse:e} -> {fine:e}");
            }
        }
    }
}

#[test]
fn roots_solve_the_characteristic_equation() {
    let sys = scalar(46.25, 0.23, 11.56, 0.58875);
    for r in scalar_roots(46.25, 0.23, 11.56, 0.58875).iter().take(6) {
        let f = r * r + 0.23 * r + 46.25 - 11.56 * (-r * 0.58875).exp();
        assert!(f.norm() < 1e-10 * (1.0 + r.norm_sqr()), "{r}: {f}");
    }
    // tau = 0: the oscillator with stiffness delta - b.
    let z = scalar_roots(46.25, 0.23, 11.56, 0.0)[0];
    assert!((z - Complex::new(-0.115, (46.25f64 - 11.56 - 0.115 * 0.115).sqrt())).norm() < 1e-12);
    assert!(sys.validate().is_ok());
    let bad = scalar(1.0, 0.0, 0.0, -1.0);
    assert!(bad.roots().is_err());
}

/// A rigid plate motion y(x) = y0 + slope (x - x0) for the panel model.
struct Rigid {
    heave: f64,
    slope: f64,
    axis: f64,
}

impl swimfsi::onset::wake::Shape for Rigid {
    fn at(&self, x: f64) -> (f64, f64) {
        (self.heave + self.slope * (x - self.axis), self.slope)
    }
}

#[test]
fn exponential_integral_matches_known_values() {
    use swimfsi::onset::wake::exponential_integral_e1 as e1;
    // E1(1) and E1(i) = -Ci(1) + i (Si(1) - pi/2), from tables (Abramowitz & Stegun 5.1, 5.2).
    assert!((e1(Complex::new(1.0, 0.0)) - Complex::new(0.219_383_934_395_520_3, 0.0)).norm() < 1e-13);
    let want = Complex::new(-0.337_403_922_900_968_1, 0.946_083_070_367_183 - PI / 2.0);
    assert!(
        (e1(Complex::new(0.0, 1.0)) - want).norm() < 1e-13,
        "{}",
        e1(Complex::new(0.0, 1.0))
    );
    // The series (|z| < 2) and the continued fraction meet: E1(z) e^z is smooth across |z| = 2.
    for arg in [0.0, 0.7, 1.4] {
        let z = Complex::from_polar(2.0, arg);
        let (a, b) = (e1(z * (1.0 - 1e-9)), e1(z * (1.0 + 1e-9)));
        assert!((a - b).norm() < 1e-8 * a.norm(), "{arg}: {a} {b}");
    }
}

#[test]
fn heave_and_pitch_loads_are_theodorsens() {
    use swimfsi::fluid::theory::{theodorsen_heave_lift, theodorsen_pitch_lift};
    use swimfsi::onset::wake::{Shape, WakePanels};
    let (length, rho, u) = (1.0, 1000.0, 1.0);
    let b = 0.5 * length;
    let panels = WakePanels::new(length, rho, 100);
    for k in [0.5, 1.0, 2.0] {
        let omega = k * u / b;
        let heave = Rigid {
            heave: 1.0,
            slope: 0.0,
            axis: 0.0,
        };
        let f = panels.panel_forces(omega, Some(u), &[&heave as &dyn Shape]);
        let lift: Complex<f64> = f.column(0).iter().sum();
        let theory = theodorsen_heave_lift(rho, u, b, omega, 1.0);
        // Heave damping: the force against the velocity i omega h0, 2 pi rho U b F(k) in the theory.
        let (damping, damping_theory) = (-lift.im / omega, -theory.im / omega);
        println!("k = {k}: heave lift {lift:.4} vs {theory:.4}, damping {damping:.3} vs {damping_theory:.3}");
        assert!(
            (damping / damping_theory - 1.0).abs() < 0.01,
            "k = {k}: damping {damping} vs {damping_theory}"
        );
        assert!(
            (lift - theory).norm() < 0.01 * theory.norm(),
            "k = {k}: {lift} vs {theory}"
        );
        // Pitch nose up about the quarter chord (a = -1/2): y = -alpha (x - x_axis), the head at x = 0.
        let pitch = Rigid {
            heave: 0.0,
            slope: -1.0,
            axis: 0.5 * b,
        };
        let f = panels.panel_forces(omega, Some(u), &[&pitch as &dyn Shape]);
        let lift: Complex<f64> = f.column(0).iter().sum();
        let theory = theodorsen_pitch_lift(rho, u, b, -0.5, omega, 1.0);
        println!("k = {k}: pitch lift {lift:.4} vs {theory:.4}");
        assert!(
            (lift - theory).norm() < 0.02 * theory.norm(),
            "k = {k}: {lift} vs {theory}"
        );
        // U -> 0: only the added mass pi rho b^2 remains (heave force pi rho b^2 omega^2 h0).
        let f0 = panels.panel_forces(omega, None, &[&heave as &dyn Shape]);
        let added: Complex<f64> = f0.column(0).iter().sum();
        let want = PI * rho * b * b * omega * omega;
        assert!((added - want).norm() < 0.02 * want, "k = {k}: {added} vs {want}");
    }
}
#[test]
fn heave_damping_converges_at_first_order_in_the_panel_length() {
    use swimfsi::fluid::theory::theodorsen_heave_lift;
    use swimfsi::onset::wake::{Shape, WakePanels};
    let heave = Rigid {
        heave: 1.0,
        slope: 0.0,
        axis: 0.0,
    };
    for k in [0.5, 2.0] {
        let omega = k / 0.5;
        let theory = theodorsen_heave_lift(1000.0, 1.0, 0.5, omega, 1.0).im;
        let error = |n: usize| {
            let f = WakePanels::new(1.0, 1000.0, n).panel_forces(omega, Some(1.0), &[&heave as &dyn Shape]);
            (f.column(0).iter().sum::<Complex<f64>>().im / theory - 1.0).abs()
        };
        let (e1, e2, e3) = (error(50), error(100), error(200));
        println!("k = {k}: heave damping errors {e1:.2e}, {e2:.2e}, {e3:.2e} at 50, 100, 200 panels");
        for ratio in [e1 / e2, e2 / e3] {
            assert!((ratio - 2.0).abs() < 0.2, "k = {k}: ratio {ratio}");
        }
    }
}

#[test]
fn the_wake_damps_the_bending_modes_of_a_swimming_body() {
    // Energy goes into the wake: the share's force on each mode, against its velocity i omega, is a
    // damping (Im Q_nn < 0) at its own frequency; and the p-k root solves its own frozen equation.
    let (case, model) = default_model();
    let table = model.wake_table(&case, 1.3, 60);
    for n in 0..3 {
        let omega = model.omega2[n].sqrt();
        let q = table.at(omega);
        assert!(q[(n, n)].im < 0.0, "mode {}: Q_w = {}", n + 1, q[(n, n)]);
    }
    let sys = model.system(
        case.structure.damping,
        case.actuation.feedback.gain,
        471.0 * case.numerics.dt,
    );
    let dry = sys.rightmost_per_mode().unwrap();
    let wet = swimfsi::onset::wake::rightmost_with_wake(&sys, &table, &dry);
    for (d, w) in dry.iter().zip(&wet) {
        let (d, w) = (d.unwrap(), w.unwrap());
        assert_eq!(d.mode, w.mode);
        assert!(
            w.growth_rate() < d.growth_rate(),
            "mode {}: {} -> {}",
            d.mode + 1,
            d.lambda,
            w.lambda
        );
    }
}

/// e^(sigma t) sin(2 pi f t + 0.3) sampled every `dt` (s) over [0, `duration`] (s), plus `leak` sin(2 pi 1.1 t).
fn damped(sigma: f64, f: f64, leak: f64, dt: f64, duration: f64) -> (Vec<f64>, Vec<f64>) {
    let n = (duration / dt) as usize;
    let t: Vec<f64> = (0..=n).map(|k| k as f64 * dt).collect();
    let x = t
        .iter()
        .map(|&t| (sigma * t).exp() * (2.0 * PI * f * t + 0.3).sin() + leak * (2.0 * PI * 1.1 * t).sin())
        .collect();
    (t, x)
}

/// The peak fit of `onset --measure` recovers the rate and frequency of a sampled damped or growing sine
/// (the peaks of |x| fall half a period apart at a fixed phase, so ln|x| at them rises at exactly sigma).
#[test]
fn the_peak_fit_recovers_a_sampled_sines_rate_and_frequency() {
    use swimfsi::onset::measure::{peak_frequency, peak_growth};
    for (sigma, f) in [(0.43, 1.18), (-0.23, 0.96), (-1.1, 3.3)] {
        let (t, x) = damped(sigma, f, 0.0, 0.00125, 8.0);
        let g = peak_growth(&t, &x, 1.0, f64::INFINITY).unwrap();
        let h = peak_frequency(&t, &x, 1.0, f64::INFINITY).unwrap();
        assert!((g - sigma).abs() < 2e-3, "sigma {sigma}: fitted {g}");
        assert!((h - f).abs() < 2e-3 * f, "f {f}: fitted {h}");
    }
}

/// A decaying mode that sinks below the leakage of another mode (3e-4 of its start, from 7.4 s of 12):
/// every peak fitted would bias the rate (by more than a tenth here, measured in the test); the fit stopped
/// at the leakage floor is within 2%.
#[test]
fn the_peak_fit_stops_at_the_leakage_floor() {
    use swimfsi::onset::measure::{LEAKAGE_FLOOR, peak_growth, peaks};
    let (sigma, f, leak) = (-1.1, 3.3, 3e-4);
    let (t, x) = damped(sigma, f, leak, 0.00125, 12.0);
    let fitted = peak_growth(&t, &x, 1.0, f64::INFINITY).unwrap();
    assert!(
        (fitted - sigma).abs() < 0.02 * sigma.abs(),
        "fitted {fitted} against {sigma}"
    );
    // Every peak of |x| after 1 s, without the floor.
    let all: Vec<(f64, f64)> = (1..x.len() - 1)
        .filter(|&k| t[k] >= 1.0 && x[k].abs() >= x[k - 1].abs() && x[k].abs() > x[k + 1].abs())
        .map(|k| (t[k], x[k].abs().ln()))
        .collect();
    let m = all.len() as f64;
    let (mt, ml) = (
        all.iter().map(|p| p.0).sum::<f64>() / m,
        all.iter().map(|p| p.1).sum::<f64>() / m,
    );
    let slope =
        all.iter().map(|p| (p.0 - mt) * (p.1 - ml)).sum::<f64>() / all.iter().map(|p| (p.0 - mt).powi(2)).sum::<f64>();
    assert!(
        (slope - sigma).abs() > 0.1 * sigma.abs(),
        "every peak: {slope}; the floor would not matter"
    );
    let kept = peaks(&t, &x, 1.0, f64::INFINITY);
    let largest = kept.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max);
    assert!(kept.iter().all(|p| p.1 >= largest + LEAKAGE_FLOOR.ln()) && kept.len() < all.len());
}

/// Calibrated with the model's own free decay (its gain-0 root), the calibrated root is the model's root:
/// delta' = omega_d^2 + sigma^2 = delta, -2 sigma = eta delta, and the feedback unchanged.
#[test]
fn calibrating_with_the_models_own_free_decay_gives_back_its_roots() {
    use swimfsi::onset::measure::calibrated_root;
    let (case, model) = default_model();
    let eta = case.structure.damping;
    let tau = 471.0 * case.numerics.dt;
    let free = model.system(eta, 0.0, tau).rightmost_per_mode().unwrap();
    let sys = model.system(eta, case.actuation.feedback.gain, tau);
    let roots = sys.rightmost_per_mode().unwrap();
    for n in 0..3 {
        let (sigma, f) = (free[n].unwrap().growth_rate(), free[n].unwrap().frequency_hz());
        let c = calibrated_root(&sys, n, f, sigma).unwrap();
        let r = roots[n].unwrap().lambda;
        assert!((c - r).norm() < 1e-8 * r.norm(), "mode {}: {c} against {r}", n + 1);
    }
}

/// A run seeded in a mode starts as that mode: its projection on the seeded mode is the bend's scale (the
/// modes are mass-normalised) and on the others a small fraction of it (the fit onto the straight body is
/// geometric, not mass-weighted); a 6-element body, 0.1 s.
#[test]
fn a_seeded_run_starts_in_its_mode() {
    use swimfsi::onset::measure::{AMPLITUDE_M, run_seeded};
    let mut case = swimfsi::Case::default();
    case.structure.elements = 6;
    case.initial.curvature = 0.0;
    case.numerics.duration = 0.1;
    case.analysis.window_steps = 40;
    let model = LinearModel::from_case(&case, 3).unwrap();
    for seed in [1, 2] {
        let run = run_seeded(&case, &model, seed, AMPLITUDE_M).unwrap();
        let phi = &model.shapes[seed - 1];
        let scale = AMPLITUDE_M / phi[phi.len() - 2].abs();
        let xi0: Vec<f64> = run.xi.iter().map(|x| x[0]).collect();
        assert!(
            (xi0[seed - 1].abs() - scale).abs() < 0.05 * scale,
            "mode {seed}: {xi0:?} against {scale}"
        );
        for (n, x) in xi0.iter().enumerate().filter(|(n, _)| n + 1 != seed) {
            assert!(x.abs() < 0.2 * scale, "mode {seed} seeded, mode {}: {x}", n + 1);
        }
        assert!(run.failure.is_none() && run.t.len() == case.total_steps());
    }
}

/// Every refusal of a measurement names the spec's field and comes before any run: a gain beyond 1000 EI, an
/// empty list, a damping or delay out of range, mode 0, a duration out of (2, 20] s; and a heave case and an
/// under-resolved one are refused. The spec each starts from passes.
#[test]
fn a_measurement_refuses_each_bad_value_by_its_field() {
    use swimfsi::onset::measure::{MAX_DURATION_S, MIN_DURATION_S, MeasureError, MeasureSpec};
    let case = swimfsi::Case::default();
    let good = MeasureSpec {
        gain: None,
        damping: vec![0.005],
        delays_over_t1: vec![0.63],
        modes: vec![1, 2],
        duration_s: 8.0,
        calibrate: true,
    };
    good.check(&case).unwrap();
    let field = |change: &dyn Fn(&mut MeasureSpec)| {
        let mut s = good.clone();
        change(&mut s);
        match s.check(&case) {
            Err(MeasureError::Parameter { argument, .. } | MeasureError::NoValues { argument }) => argument,
            other => panic!("{other:?}"),
        }
    };
    let ei = case.structure.bending_stiffness;
    assert_eq!(field(&|s| s.gain = Some(-1000.0 * ei * (1.0 + 1e-9))), "gain");
    assert_eq!(field(&|s| s.gain = Some(f64::NAN)), "gain");
    assert_eq!(field(&|s| s.damping.clear()), "damping");
    assert_eq!(field(&|s| s.damping = vec![0.005, -0.001]), "damping");
    assert_eq!(field(&|s| s.damping = vec![f64::NAN]), "damping");
    assert_eq!(field(&|s| s.delays_over_t1.clear()), "delays_over_t1");
    assert_eq!(field(&|s| s.delays_over_t1 = vec![0.0]), "delays_over_t1");
    assert_eq!(field(&|s| s.delays_over_t1 = vec![0.5, 101.0]), "delays_over_t1");
    assert_eq!(field(&|s| s.modes = vec![1, 0]), "modes");
    assert_eq!(field(&|s| s.modes.clear()), "modes");
    assert_eq!(field(&|s| s.duration_s = MIN_DURATION_S), "duration_s");
    assert_eq!(field(&|s| s.duration_s = MAX_DURATION_S + 1e-9), "duration_s");
    assert_eq!(field(&|s| s.duration_s = f64::INFINITY), "duration_s");
    let mut edge = good.clone();
    (edge.duration_s, edge.gain) = (MAX_DURATION_S, Some(1000.0 * ei));
    edge.check(&case).unwrap();
    let mut heave = case.clone();
    heave.actuation.kind = swimfsi::config::ActuationKind::Heave;
    assert!(matches!(
        good.check(&heave),
        Err(MeasureError::Onset(swimfsi::onset::OnsetError::Heave))
    ));
    let mut coarse = case.clone();
    coarse.numerics.dt = 0.05;
    assert!(matches!(good.check(&coarse), Err(MeasureError::UnderResolved(_))));
    coarse.numerics.allow_under_resolved = true;
    good.check(&coarse).unwrap();
}

/// A calibration that measured the model's own loading (each mode's gain-0 root) leaves the chart as it
/// is; one that measured a different loading moves each mode's root to the calibrated delayed oscillator of
/// that mode ([`calibrated_root`], the formula `onset --measure` compares with the runs), and leaves a mode it
/// did not fit as the model has it.
#[test]
fn a_calibrated_chart_is_the_model_with_each_modes_measured_loading() {
    use swimfsi::onset::calibration::Calibration;
    use swimfsi::onset::measure::{Passive, calibrated_root};
    let case = swimfsi::Case::default();
    let model = LinearModel::from_case(&case, 3).unwrap();
    let (eta, chi, tau) = (0.005, 7.5, 0.58875);
    let passive = |shift: f64, fitted: usize| -> Vec<Passive> {
        let free = model.system(eta, 0.0, 0.0).rightmost_per_mode().unwrap();
        (0..3)
            .map(|n| {
                let r = free[n].unwrap();
                Passive {
                    eta,
                    mode: n + 1,
                    growth_rate_per_s: (n < fitted).then(|| r.growth_rate() * (1.0 + shift)),
                    frequency_hz: (n < fitted).then(|| r.frequency_hz() * (1.0 + shift)),
                    predicted: Some((r.growth_rate(), r.frequency_hz())),
                }
            })
            .collect()
    };
    let plain = model.system(eta, chi, tau).rightmost_per_mode().unwrap();
    let mut same = model.clone();
    same.calibration = Some(Calibration {
        passive: passive(0.0, 3),
    });
    let roots = same.system(eta, chi, tau).rightmost_per_mode().unwrap();
    for (r, p) in roots.iter().zip(&plain) {
        let (r, p) = (r.unwrap().lambda, p.unwrap().lambda);
        assert!((r - p).norm() < 1e-9 * p.norm(), "{r} against {p}");
    }
    // The solver's loading: 5% higher frequencies and rates, modes 1 and 2 fitted, mode 3 not.
    let mut shifted = model.clone();
    let measured = passive(0.05, 2);
    shifted.calibration = Some(Calibration {
        passive: measured.clone(),
    });
    let roots = shifted.system(eta, chi, tau).rightmost_per_mode().unwrap();
    for n in 0..2 {
        let (sigma, f) = (
            measured[n].growth_rate_per_s.unwrap(),
            measured[n].frequency_hz.unwrap(),
        );
        let expected = calibrated_root(&model.system(eta, chi, tau), n, f, sigma).unwrap();
        let r = roots[n].unwrap().lambda;
        assert!(
            (r - expected).norm() < 1e-6 * expected.norm(),
            "mode {}: {r} against {expected}",
            n + 1
        );
        assert!(
            (r - plain[n].unwrap().lambda).norm() > 1e-3,
            "mode {} did not move",
            n + 1
        );
    }
    let (r, p) = (roots[2].unwrap().lambda, plain[2].unwrap().lambda);
    assert!((r - p).norm() < 1e-6 * p.norm(), "mode 3 moved: {r} against {p}");
}

/// The matrix pencil recovers the two components of a beating signal, e^(0.217 t) cos(2 pi 3.54 t) +
/// 0.8 e^(0.104 t) cos(2 pi 3.00 t + 1), roots and amplitudes to round-off, where the peak fit returns one rate that is neither;
/// and the one component of a single damped oscillation.
#[test]
fn the_pencil_separates_two_beating_components() {
    use swimfsi::onset::measure::{PENCIL_COMPONENTS, PENCIL_SAMPLE_S, peak_growth, pencil_roots};
    let dt = 0.00125;
    let t: Vec<f64> = (0..6400).map(|k| k as f64 * dt).collect();
    let (a, b) = (
        Complex::new(0.217, 2.0 * PI * 3.54),
        Complex::new(0.104, 2.0 * PI * 3.00),
    );
    let xi: Vec<f64> = t
        .iter()
        .map(|&t| (a * t).exp().re + 0.8 * ((b * t).exp() * Complex::from_polar(1.0, 1.0)).re)
        .collect();
    let fit = pencil_roots(&t, &xi, 1.0, 8.0, 0.0125, 4);
    assert_eq!(fit.len(), 4);
    let upper: Vec<_> = fit.iter().filter(|c| c.lambda.im > 0.0).collect();
    assert_eq!(upper.len(), 2, "{fit:?}");
    // Largest first: at t = 1 s the first component's amplitude is e^0.217, the second's 0.8 e^0.104.
    for (c, (expected, amplitude)) in upper.iter().zip([(a, a.re.exp()), (b, 0.8 * b.re.exp())]) {
        assert!((c.lambda - expected).norm() < 1e-8, "{} against {expected}", c.lambda);
        assert!(
            (c.amplitude - amplitude).abs() < 1e-8,
            "{} against {amplitude}",
            c.amplitude
        );
    }
    let one = peak_growth(&t, &xi, 1.0, 8.0).unwrap();
    assert!((one - a.re).abs() > 0.01 && (one - b.re).abs() > 0.01, "{one}");
    let single: Vec<f64> = t
        .iter()
        .map(|&t| (-1.1 * t).exp() * (2.0 * PI * 3.3 * t).cos())
        .collect();
    let fit = pencil_roots(&t, &single, 0.5, 5.0, 0.0125, 2);
    let expected = Complex::new(-1.1, 2.0 * PI * 3.3);
    assert!(fit.iter().any(|c| (c.lambda - expected).norm() < 1e-8), "{fit:?}");
    // With `--measure`'s settings, more exponentials than the signal holds: the two components still lead,
    // the extra ones (fitting round-off) are left out or far smaller, and every amplitude is finite.
    let fit = pencil_roots(&t, &xi, 1.0, 8.0, PENCIL_SAMPLE_S, PENCIL_COMPONENTS);
    let upper: Vec<_> = fit.iter().filter(|c| c.lambda.im > 0.0).collect();
    assert!(
        upper.len() >= 2 && fit.iter().all(|c| c.amplitude.is_finite()),
        "{fit:?}"
    );
    for (c, expected) in upper.iter().zip([a, b]) {
        assert!((c.lambda - expected).norm() < 1e-6, "{} against {expected}", c.lambda);
    }
    assert!(upper.iter().skip(2).all(|c| c.amplitude < 1e-6), "{fit:?}");
    // A non-finite sample: nothing fitted, no panic.
    let mut broken = xi.clone();
    broken[4000] = f64::NAN;
    assert!(pencil_roots(&t, &broken, 1.0, 8.0, PENCIL_SAMPLE_S, PENCIL_COMPONENTS).is_empty());
}

/// A case with fewer than three bending modes (3 elements: two) is measured in the modes it has rather than
/// refused for the third the rows would carry; a seeded mode beyond them is refused by the model.
#[test]
fn a_measurement_takes_the_modes_a_coarse_case_has() {
    use swimfsi::onset::OnsetError;
    use swimfsi::onset::measure::{MeasureError, MeasureSpec, measure};
    let mut case = swimfsi::Case::default();
    case.structure.elements = 3;
    case.numerics.allow_under_resolved = true;
    assert!(matches!(
        LinearModel::from_case(&case, 3),
        Err(OnsetError::Modes { available: 2, .. })
    ));
    let spec = MeasureSpec {
        gain: None,
        damping: vec![0.005],
        delays_over_t1: vec![0.63],
        modes: vec![1],
        duration_s: 2.5,
        calibrate: false,
    };
    let m = measure(&case, &spec).unwrap();
    assert_eq!(m.rows.iter().map(|r| r.mode).collect::<Vec<_>>(), [1, 2]);
    let beyond = MeasureSpec { modes: vec![3], ..spec };
    assert!(matches!(
        measure(&case, &beyond),
        Err(MeasureError::Onset(OnsetError::Modes { asked: 3, available: 2 }))
    ));
}

/// A free decay is fitted from two of the model's periods or 1 s, whichever is sooner, so that a fast mode
/// is fitted before it sinks into what leaks from the slow ones: the default case's mode 3 decaying at
/// 9 1/s from 1 at 1.04 times the model's frequency, beside a 1.1 Hz leak of 5e-5, is fitted (from 1 s it
/// would be the leak's); a transient before the start is not seen. A fit more than
/// [`FREE_DECAY_FREQUENCY_TOLERANCE`] off the model's frequency is left out, one within it kept.
#[test]
fn a_free_decay_is_fitted_from_two_model_periods_and_only_near_the_models_frequency() {
    use swimfsi::onset::measure::{FREE_DECAY_FREQUENCY_TOLERANCE, SeededRun, free_decay, peak_frequency};
    let (case, model) = default_model();
    let eta = case.structure.damping;
    let free = model.system(eta, 0.0, 0.0).rightmost_per_mode().unwrap();
    let f3 = free[2].unwrap().frequency_hz();
    let start = 2.0 / f3;
    assert!(start < 1.0, "mode 3 at {f3} Hz");
    let run_of = |sigma: f64, f: f64| {
        let (t, mut x) = damped(sigma, f, 5e-5, case.numerics.dt, 8.0);
        for (x, t) in x.iter_mut().zip(&t) {
            if *t < start {
                // A transient the fit must not see: twice as large, at a third of the frequency.
                *x = 2.0 * (2.0 * PI * f / 3.0 * t).sin();
            }
        }
        let mut xi = vec![vec![0.0; t.len()]; model.modes()];
        xi[2] = x;
        SeededRun {
            v_par: vec![0.0; t.len()],
            t,
            xi,
            largest_tail_m: 0.0,
            until_s: f64::INFINITY,
            failure: None,
        }
    };
    let (sigma, f) = (-9.0, 1.04 * f3);
    let run = run_of(sigma, f);
    let p = free_decay(&run, &model, eta, 3).unwrap();
    let (g, h) = (p.growth_rate_per_s.unwrap(), p.frequency_hz.unwrap());
    assert!((g - sigma).abs() < 0.02 * sigma.abs(), "fitted {g} against {sigma}");
    assert!((h - f).abs() < 0.005 * f, "fitted {h} Hz against {f}");
    let late = peak_frequency(&run.t, &run.xi[2], 1.0, f64::INFINITY).unwrap();
    assert!(
        (late / f3 - 1.0).abs() > FREE_DECAY_FREQUENCY_TOLERANCE,
        "from 1 s: {late} Hz"
    );
    for (ratio, kept) in [(1.2, true), (1.3, false), (0.8, true), (0.7, false)] {
        let p = free_decay(&run_of(sigma, ratio * f3), &model, eta, 3).unwrap();
        assert_eq!(
            p.growth_rate_per_s.is_some(),
            kept,
            "{ratio} times the model's frequency"
        );
        assert_eq!(p.frequency_hz.is_some(), kept, "{ratio} times the model's frequency");
    }
}
