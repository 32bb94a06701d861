//! The panel method against classical unsteady thin-aerofoil theory for a rigid flat plate (Wagner,
//! Theodorsen, Garrick), Kelvin's theorem, the two linear solvers, the added-mass operator, and the
//! no-allocation budget of a step. References are computed here from their formulas (`fluid::theory`).
//!
//! Plate of chord c = 1 m in a stream U = 1 m/s, rho = 1 kg/m^3; k = omega c / (2 U), s = 2 U t / c.
//! Time steps are chosen with U dt = one panel length: the refinement study (`refinement_study`, ignored,
//! run with `cargo test --release --test fluid refinement_study -- --ignored --nocapture`) shows the error
//! of this discretisation is smallest there and falls with panels and steps refined together, while at a
//! fixed panel count a smaller step alone converges to a limit with a first-order (in panels) error.

mod common;

use common::allocations::count_allocations;
use common::fit::{fit_harmonic, observed_order, orders_over_halvings};
use nalgebra::DMatrix;
use std::f64::consts::PI;
use swimfsi::config::PlateMotion;
use swimfsi::config::{KernelKind, LinearSolver};
use swimfsi::fluid::plate::{self, Motion, Plate, PlateSummary, PlateTheory};
use swimfsi::fluid::theory;
use swimfsi::fluid::{AddedMass, BodyKinematics, FluidParams, PanelMethod, added_mass};
use swimfsi::wake::{DirectSum, FarWakeParams, FastSum, FastSumParams, Particles, WakeVelocity};

// ---------------------------------------------------------------------------------------------------------
// Harness.

const U: f64 = 1.0;
const CHORD: f64 = 1.0;
const RHO: f64 = 1.0;
const B: f64 = 0.5 * CHORD;

fn params(panels: usize) -> FluidParams {
    let mut case = swimfsi::Case::default();
    case.fluid.density = RHO;
    case.fluid.stream_velocity = [U, 0.0];
    case.wake.kernel = KernelKind::Gaussian;
    // The classical plate theories are met at U dt = h by the pressure loads (the vortex-force loads, the
    // swimmer's default, are 4-8% off there: README, "Load model").
    case.fluid.load_model = swimfsi::fluid::LoadModel::Pressure;
    // A core well inside the last panel's quarter, so that the kernel does not blunt the near wake.
    case.wake.core_radius = 0.1 * CHORD / panels as f64;
    FluidParams::from_case(&case)
}

/// Time step with U dt equal to one panel length.
fn matched_dt(panels: usize) -> f64 {
    CHORD / panels as f64 / U
}

#[derive(Default)]
struct History {
    t: Vec<f64>,
    fx: Vec<f64>,
    fy: Vec<f64>,
    power: Vec<f64>,
    /// Moment about the quarter chord of the undisplaced plate.
    moment: Vec<f64>,
}

fn run_plate(plate: &Plate, p: FluidParams, dt: f64, steps: usize) -> History {
    run_plate_with(plate, p, Box::new(DirectSum::new(p.kernel)), dt, steps).0
}

/// [`run_plate`] with the given wake evaluator; also returns the final wake size and the removed circulation.
fn run_plate_with(
    plate: &Plate,
    p: FluidParams,
    evaluator: Box<dyn WakeVelocity>,
    dt: f64,
    steps: usize,
) -> (History, usize, f64) {
    let nodes = plate.panels + 1;
    let mut fluid = PanelMethod::new(p, nodes, steps + 1, evaluator);
    let mut s = State::new(nodes);
    plate.kinematics(0.0, &mut s.x, &mut s.y, &mut s.u, &mut s.v);
    fluid.start(0.0, &s.body()).unwrap();
    let mut h = History::default();
    for k in 1..=steps {
        let t = k as f64 * dt;
        plate.kinematics(t, &mut s.x, &mut s.y, &mut s.u, &mut s.v);
        let loads = fluid.solve(t, dt, &s.body()).unwrap();
        h.t.push(t);
        h.fx.push(loads.force[0]);
        h.fy.push(loads.force[1]);
        h.power.push(loads.power);
        h.moment.push(loads.moment_about([0.25 * CHORD, 0.0]));
        fluid.commit();
        let (bound, wake) = fluid.circulation();
        assert!((bound + wake).abs() < 1e-12, "Kelvin at step {k}: {bound} + {wake}");
    }
    let removed = fluid.far_wake().removed_circulation();
    (h, fluid.wake().len(), removed)
}

struct State {
    x: Vec<f64>,
    y: Vec<f64>,
    u: Vec<f64>,
    v: Vec<f64>,
}

impl State {
    fn new(nodes: usize) -> Self {
        State {
            x: vec![0.0; nodes],
            y: vec![0.0; nodes],
            u: vec![0.0; nodes],
            v: vec![0.0; nodes],
        }
    }
    fn body(&self) -> BodyKinematics<'_> {
        BodyKinematics {
            x: &self.x,
            y: &self.y,
            u: &self.u,
            v: &self.v,
        }
    }
    /// A deforming plate in the stream: heave plus a travelling bending wave growing towards the tail.
    fn deforming(&mut self, t: f64) {
        let n = self.x.len() - 1;
        let w = 2.0 * PI * 0.5;
        for i in 0..=n {
            let xi = CHORD * i as f64 / n as f64;
            let env = 0.02 + 0.05 * xi * xi;
            let ph = w * t - 2.0 * PI * xi;
            self.x[i] = xi;
            self.y[i] = env * ph.sin();
            self.u[i] = 0.0;
            self.v[i] = env * w * ph.cos();
        }
    }
}

// ---------------------------------------------------------------------------------------------------------
// Wagner.

/// Max over s in [1, s_end] of |C_L / (2 pi alpha phi(s)) - 1|, the last C_L / (2 pi alpha) and the last
/// centre of pressure (chords behind the leading edge).
fn wagner_error(panels: usize, s_end: f64, wagner: &theory::Wagner) -> (f64, f64, f64) {
    let alpha = 0.05;
    let plate = Plate {
        chord: CHORD,
        panels,
        pitch_axis: 0.25,
        motion: Motion::Impulsive { alpha },
    };
    let dt = matched_dt(panels);
    let steps = (s_end * B / (U * dt)).round() as usize;
    let h = run_plate(&plate, params(panels), dt, steps);
    let q = 0.5 * RHO * U * U * CHORD;
    let mut worst: f64 = 0.0;
    for (t, fy) in h.t.iter().zip(&h.fy) {
        let s = U * t / B;
        if s >= 1.0 - 1e-9 {
            let ratio = fy / q / (2.0 * PI * alpha) / wagner.eval(s);
            worst = worst.max((ratio - 1.0).abs());
        }
    }
    let cp = 0.25 - h.moment[steps - 1] / h.fy[steps - 1] / CHORD;
    (worst, h.fy[steps - 1] / q / (2.0 * PI * alpha), cp)
}

#[test]
fn impulsive_start_follows_wagner() {
    // Wagner's function by Fourier inversion of Theodorsen's function (fluid::theory::Wagner; its quadrature
    // and its agreement with R. T. Jones' approximation are checked in the unit tests).
    let wagner = theory::Wagner::new();
    let (e20, cl_end, _) = wagner_error(20, 40.0, &wagner);
    assert!(e20 < 0.02, "20 panels: max Wagner error from s = 1 on {e20}");
    // Lift tends to 2 pi alpha: at s = 40, phi = 0.98.
    let phi40 = wagner.eval(40.0);
    println!("C_L / (2 pi alpha) at s = 40: {cl_end:.4}, Wagner {phi40:.4}");
    assert!(
        (cl_end / phi40 - 1.0).abs() < 0.01 && 1.0 - phi40 < 0.03,
        "C_L / 2 pi alpha at s = 40: {cl_end}"
    );
    let runs: Vec<(f64, f64, f64)> = [20, 40, 80].iter().map(|&n| wagner_error(n, 20.0, &wagner)).collect();
    let errors: Vec<f64> = runs.iter().map(|r| r.0).collect();
    let p = orders_over_halvings(&errors);
    println!("Wagner max error s in [1, 20], N = 20, 40, 80 (U dt = panel): {errors:?}, orders {p:?}");
    assert!(p.iter().all(|&p| p > 0.8), "error must fall at first order: {errors:?}");
    // The centre of pressure tends to the quarter chord (thin-aerofoil theory, at every s after the start).
    let cp: Vec<f64> = runs.iter().map(|r| (r.2 - 0.25).abs()).collect();
    let pc = orders_over_halvings(&cp);
    println!("centre of pressure - c/4 at s = 20, N = 20, 40, 80: {cp:?} chords, orders {pc:?}");
    assert!(cp[0] < 0.02, "20 panels: centre of pressure {} chords off c/4", cp[0]);
    assert!(pc.iter().all(|&p| p > 0.8), "centre of pressure must converge: {cp:?}");
}

// ---------------------------------------------------------------------------------------------------------
// Theodorsen and Garrick.

struct Harmonic {
    amplitude_ratio: f64,
    phase_error_deg: f64,
    thrust_ratio: f64,
    power_ratio: f64,
}

/// A plate of `panels` panels heaving at `w` (rad/s) with amplitude `h0` (m) at zero angle of attack.
fn heaving_plate(panels: usize, w: f64, h0: f64) -> Plate {
    Plate {
        chord: CHORD,
        panels,
        pitch_axis: 0.25,
        motion: Motion::Heave {
            alpha: 0.0,
            amplitude: h0,
            frequency: w / (2.0 * PI),
        },
    }
}

fn heave(k: f64, panels: usize, periods: f64, suction: bool) -> Harmonic {
    let mut p = params(panels);
    p.leading_edge_suction = suction;
    heave_with(k, panels, periods, p, matched_dt(panels))
}

/// [`heave`] with the given fluid parameters and time step (s).
fn heave_with(k: f64, panels: usize, periods: f64, p: FluidParams, dt: f64) -> Harmonic {
    let w = 2.0 * k * U / CHORD;
    let h0 = 0.005 * CHORD;
    let plate = heaving_plate(panels, w, h0);
    let period = 2.0 * PI / w;
    let steps = (periods * period / dt).round() as usize;
    let h = run_plate(&plate, p, dt, steps);
    // The last whole period.
    let win = (period / dt).round() as usize;
    let i0 = steps - win;
    let (a, b) = fit_harmonic(&h.t[i0..], &h.fy[i0..], w);
    // h = Im(h0 e^{iwt}) so lift = Im(L e^{iwt}) = Re(L) sin + Im(L) cos.
    let lref = theory::theodorsen_heave_lift(RHO, U, B, w, h0);
    let mut dphase = (b.atan2(a) - lref.im.atan2(lref.re)).to_degrees();
    dphase = (dphase + 180.0).rem_euclid(360.0) - 180.0;
    let thrust = -h.fx[i0..].iter().sum::<f64>() / win as f64;
    let power = h.power[i0..].iter().sum::<f64>() / win as f64;
    Harmonic {
        power_ratio: power / theory::theodorsen_heave_power(RHO, U, B, w, h0),
        amplitude_ratio: a.hypot(b) / lref.norm(),
        phase_error_deg: dphase,
        thrust_ratio: thrust / theory::garrick_heave_thrust(RHO, U, B, w, h0),
    }
}

#[test]
fn harmonic_heave_follows_theodorsen() {
    // 20 panels suffice up to k = 0.5; at k = 1 and 2 the 20-panel amplitude is 3.1 % and 4.0 % high (the
    // refinement below), so those run on 40 panels. The fit covers the last period; its trend term absorbs
    // the slow decay of the starting vortex's influence.
    for (k, panels, periods) in [(0.1, 20, 2.0), (0.5, 20, 3.0), (1.0, 40, 4.0), (2.0, 40, 5.0)] {
        let r = heave(k, panels, periods, true);
        println!(
            "Theodorsen k = {k}, N = {panels}: amplitude ratio {:.4}, phase error {:.2} deg",
            r.amplitude_ratio, r.phase_error_deg
        );
        assert!(
            (r.amplitude_ratio - 1.0).abs() < 0.03,
            "k = {k}: amplitude ratio {}",
            r.amplitude_ratio
        );
        assert!(
            r.phase_error_deg.abs() < 3.0,
            "k = {k}: phase error {} deg",
            r.phase_error_deg
        );
    }
    // Refinement at k = 2: panels and step halved together.
    let errors: Vec<f64> = [20, 40, 80]
        .iter()
        .map(|&n| (heave(2.0, n, 5.0, true).amplitude_ratio - 1.0).abs())
        .collect();
    let p = orders_over_halvings(&errors);
    println!("Theodorsen k = 2 amplitude error, N = 20, 40, 80: {errors:?}, orders {p:?}");
    assert!(
        p.iter().all(|&p| p > 0.8),
        "amplitude error must fall at first order: {errors:?}"
    );
}

/// Refining the step at fixed panels (k = 1, 20 panels, U dt from h to h / 10, a core of 0.02 h so that the
/// kernel does not hide the newest particles 0.14 h from the last collocation point): with the lattice rule
/// the lift error stays at or below its value at U dt = h (within 4 % of Theodorsen at 20 panels), for both
/// load models; the quarter-panel rule's grows.
#[test]
fn lattice_shedding_keeps_the_lift_error_as_the_step_shrinks() {
    use swimfsi::fluid::{LoadModel, Shedding};
    let panels = 20;
    let error = |load_model, shedding, dt: f64| {
        let mut p = params(panels);
        p.load_model = load_model;
        p.shedding = shedding;
        p.kernel = swimfsi::wake::Kernel::new(KernelKind::Gaussian, 0.02 * CHORD / panels as f64);
        heave_with(1.0, panels, 4.0, p, dt).amplitude_ratio - 1.0
    };
    let h = matched_dt(panels);
    for model in [LoadModel::Pressure, LoadModel::VortexForce] {
        let coarse = error(model, Shedding::Lattice, h);
        let fine = error(model, Shedding::Lattice, h / 10.0);
        let quarter = error(model, Shedding::QuarterPanel, h / 10.0);
        println!(
            "{model:?}: lift amplitude error {coarse:.4} at U dt = h, {fine:.4} at h / 10 (quarter-panel rule {quarter:.4})"
        );
        assert!(fine.abs() < 0.04, "{model:?}: {fine} at h / 10");
        assert!(fine.abs() <= coarse.abs() + 0.005, "{model:?}: {fine} against {coarse}");
        assert!(quarter.abs() > fine.abs() + 0.03, "{model:?}: {quarter} against {fine}");
    }
}

#[test]
fn harmonic_pitch_follows_theodorsen() {
    for (k, axis) in [(0.5, 0.25), (1.0, 0.25), (1.0, 0.5)] {
        let w = 2.0 * k * U / CHORD;
        let amplitude = 0.01;
        let plate = Plate {
            chord: CHORD,
            panels: 20,
            pitch_axis: axis,
            motion: Motion::Pitch {
                alpha: 0.0,
                amplitude,
                frequency: w / (2.0 * PI),
            },
        };
        let dt = matched_dt(20);
        let period = 2.0 * PI / w;
        let steps = (4.0 * period / dt).round() as usize;
        let h = run_plate(&plate, params(20), dt, steps);
        let win = (period / dt).round() as usize;
        let i0 = steps - win;
        let (a, b) = fit_harmonic(&h.t[i0..], &h.fy[i0..], w);
        let lref = theory::theodorsen_pitch_lift(RHO, U, B, 2.0 * axis - 1.0, w, amplitude);
        let ratio = a.hypot(b) / lref.norm();
        let dphase = (b.atan2(a) - lref.im.atan2(lref.re)).to_degrees();
        println!(
            "Theodorsen pitch k = {k} about {axis} c, N = 20: amplitude ratio {ratio:.4}, phase error {dphase:.2} deg"
        );
        assert!((ratio - 1.0).abs() < 0.03, "pitch k = {k}: amplitude ratio {ratio}");
        assert!(dphase.abs() < 3.0, "pitch k = {k}: phase error {dphase} deg");
    }
}

/// The rig's case (`swimfsi fluid`) of a plate heaving at reduced frequency `k` with amplitude 0.005 c on
/// `panels` panels for `periods` periods, step `dt` (s), kernel core `core` (panel lengths); the fluid as
/// [`params`].
fn heave_case(k: f64, panels: usize, periods: f64, dt: f64, core: f64) -> swimfsi::Case {
    let mut case = swimfsi::Case::default();
    case.fluid.density = RHO;
    case.fluid.stream_velocity = [U, 0.0];
    case.fluid.load_model = swimfsi::fluid::LoadModel::Pressure;
    case.wake.kernel = KernelKind::Gaussian;
    case.wake.core_radius = core * CHORD / panels as f64;
    let w = 2.0 * k * U / CHORD;
    let pl = &mut case.plate;
    pl.motion = PlateMotion::Heave;
    pl.chord = CHORD;
    pl.panels = panels;
    pl.angle_of_attack = 0.0;
    pl.amplitude = 0.005 * CHORD;
    pl.frequency = w / (2.0 * PI);
    pl.pitch_axis = 0.25;
    pl.dt = dt;
    pl.steps = (periods * 2.0 * PI / w / dt).round() as usize;
    case
}

/// The rig's summary of [`heave_case`].
fn rig_summary(case: &swimfsi::Case) -> PlateSummary {
    plate::run(case).unwrap().outcome.unwrap()
}

/// Garrick's mean thrust (N), mean input power (W) and Froude efficiency of the heaving plate of `case`, from
/// Theodorsen's function C = F + i G: pi rho b omega^2 h0^2 |C|^2, pi rho U b omega^2 h0^2 F and their
/// ratio times U, |C|^2 / F.
fn garrick(case: &swimfsi::Case) -> (f64, f64, f64) {
    let (w, h0) = (2.0 * PI * case.plate.frequency, case.plate.amplitude);
    let c = theory::theodorsen(w * B / U);
    let thrust = PI * RHO * B * w * w * h0 * h0 * (c.re * c.re + c.im * c.im);
    let power = PI * RHO * U * B * w * w * h0 * h0 * c.re;
    (thrust, power, thrust * U / power)
}

/// The thrust's accuracy against Garrick on 20 panels at U dt = h (k = 0.5 to 2), which the input power and
/// the efficiency are held to.
const GARRICK_TOLERANCE: f64 = 0.05;

/// The rig's mean thrust, input power and Froude efficiency against Garrick's at k = 0.5, 1, 2 on 20 and 80
/// panels (U dt = h), and its Garrick values against the formulas. Prints the table of
/// docs/energetics.md: `cargo test --release --test fluid heave_thrust_power -- --nocapture`.
#[test]
fn heave_thrust_power_and_efficiency_follow_garrick() {
    println!(
        "{:>4} {:>3} | {:>11} {:>11} {:>6} | {:>11} {:>11} {:>6} | {:>6} {:>6} {:>6}",
        "k", "N", "thrust N/m", "Garrick", "ratio", "power W/m", "Garrick", "ratio", "eta", "Garrick", "ratio"
    );
    for k in [0.5, 1.0, 2.0] {
        for panels in [20, 80] {
            let case = heave_case(k, panels, 4.0, matched_dt(panels), 0.1);
            let s = rig_summary(&case);
            let (thrust, power, eta) = garrick(&case);
            let PlateTheory::Heave {
                garrick_mean_thrust,
                garrick_mean_power_input,
                garrick_froude_efficiency,
                ..
            } = s.theory
            else {
                panic!("a heaving plate's theory is Garrick's: {:?}", s.theory)
            };
            for (reported, formula) in [
                (garrick_mean_thrust, thrust),
                (garrick_mean_power_input, power),
                (garrick_froude_efficiency, eta),
            ] {
                assert!((reported / formula - 1.0).abs() < 1e-12, "{reported} against {formula}");
            }
            let efficiency = s.froude_efficiency.expect("a heaving plate works on the fluid");
            assert!((efficiency - s.mean_thrust * U / s.mean_power_input).abs() < 1e-15);
            let ratios = [s.mean_thrust / thrust, s.mean_power_input / power, efficiency / eta];
            println!(
                "{k:>4} {panels:>3} | {:>11.5e} {thrust:>11.5e} {:>6.4} | {:>11.5e} {power:>11.5e} {:>6.4} | \
                 {efficiency:>6.4} {eta:>6.4} {:>6.4}",
                s.mean_thrust, ratios[0], s.mean_power_input, ratios[1], ratios[2]
            );
            assert!(
                (ratios[0] - 1.0).abs() < GARRICK_TOLERANCE,
                "k = {k}, N = {panels}: thrust {}",
                ratios[0]
            );
            assert!(
                (ratios[1] - 1.0).abs() < GARRICK_TOLERANCE,
                "k = {k}, N = {panels}: power {}",
                ratios[1]
            );
            // The efficiency carries the thrust's error (low) and the power's (high) together: 7.4 % low at
            // k = 2 on 20 panels, where the test below asserts that it falls at first order in the panels.
            if !(k == 2.0 && panels == 20) {
                assert!(
                    (ratios[2] - 1.0).abs() < GARRICK_TOLERANCE,
                    "k = {k}, N = {panels}: efficiency {}",
                    ratios[2]
                );
            }
        }
    }
}

/// Where the efficiency misses the thrust's 5 % (k = 2, 20 panels): its error is the panels'. With panels
/// and step refined together (N = 20, 40, 80, U dt = h) it falls at first order; at 20 panels a step of h / 2
/// and h / 4 (core 0.02 h, as in `lattice_shedding_keeps_the_lift_error_as_the_step_shrinks`) leaves it
/// where it is, within a tenth of itself.
#[test]
fn heave_efficiency_error_falls_at_first_order_in_the_panels() {
    let error = |case: &swimfsi::Case| {
        let s = rig_summary(case);
        let (_, _, eta) = garrick(case);
        (s.froude_efficiency.unwrap() / eta - 1.0).abs()
    };
    let k = 2.0;
    let errors: Vec<f64> = [20, 40, 80]
        .iter()
        .map(|&n| error(&heave_case(k, n, 4.0, matched_dt(n), 0.1)))
        .collect();
    let orders = orders_over_halvings(&errors);
    println!("Garrick efficiency error at k = 2, N = 20, 40, 80 (U dt = h): {errors:.4?}, orders {orders:.2?}");
    assert!(
        orders.iter().all(|&p| p > 0.8),
        "efficiency error must fall at first order: {errors:?}"
    );
    assert!(errors[1] < GARRICK_TOLERANCE, "40 panels: {}", errors[1]);
    let steps: Vec<f64> = [2.0, 4.0]
        .iter()
        .map(|&r| error(&heave_case(k, 20, 4.0, matched_dt(20) / r, 0.02)))
        .collect();
    println!("at N = 20, U dt = h / 2, h / 4 (core 0.02 h): {steps:.4?}");
    assert!(
        (steps[0] - steps[1]).abs() < 0.1 * steps[1],
        "the step must not matter at fixed panels: {steps:?}"
    );
}

/// Each step's input power is the work of the lift on the heave and of the moment on the pitch,
/// P = -L dh/dt + M dalpha/dt (M counter-clockwise about the pitch axis, stream along +x), to round-off.
#[test]
fn rig_power_is_the_work_of_lift_and_moment() {
    let heave = heave_case(1.0, 20, 1.0, matched_dt(20), 0.1);
    let mut pitch = heave.clone();
    pitch.plate.motion = PlateMotion::Pitch;
    pitch.plate.amplitude = 0.01;
    pitch.plate.pitch_axis = 0.4;
    for case in [heave, pitch] {
        let report = plate::run(&case).unwrap();
        let p = Plate::from_case(&case);
        let (mut defect, mut scale): (f64, f64) = (0.0, 0.0);
        for s in &report.samples {
            let (_, hdot, _, adot) = p.state(s.t);
            let (lift_work, moment_work) = (-s.lift * hdot, s.moment * adot);
            defect = defect.max((s.power - lift_work - moment_work).abs());
            scale = scale.max(lift_work.abs() + moment_work.abs());
        }
        let relative = defect / scale;
        println!(
            "{:?}: largest |P + L h' - M alpha'| over the largest |L h'| + |M alpha'|: {relative:.2e}",
            case.plate.motion
        );
        assert!(relative < 1e-12, "{:?}: {relative}", case.plate.motion);
    }
}

/// The rig's pitching plate (0.01 rad about the leading edge and the quarter chord, k = 0.5, 1, 2, U dt = h)
/// against Theodorsen's mean input power and Garrick's mean thrust, computed here from Theodorsen's function
/// (the moment's and the suction's formulas, not `fluid::theory`'s): the power's error falls at first order
/// from 20 to 80 panels and is within 2% there, and the thrust is within 2% of P / U there (the efficiency
/// within 0.02). `cargo test --release --test fluid pitch_power -- --nocapture` prints the table.
#[test]
fn pitch_power_and_thrust_follow_garrick() {
    println!(
        "{:>4} {:>4} {:>3} | {:>11} {:>11} {:>6} | {:>11} {:>11} | {:>7} {:>7}",
        "axis", "k", "N", "power W/m", "Theodorsen", "ratio", "thrust N/m", "Garrick", "eta", "Garrick"
    );
    for axis in [0.0, 0.25] {
        for k in [0.5, 1.0, 2.0] {
            let (w, alpha0) = (2.0 * k * U / CHORD, 0.01);
            let a = 2.0 * axis - 1.0;
            let c = theory::theodorsen(k);
            let power = PI
                * RHO
                * U
                * U
                * B
                * B
                * w
                * alpha0
                * alpha0
                * (0.5 * k * (0.5 - a) - (a + 0.5) * (c.im + k * (0.5 - a) * c.re));
            // Suction pi rho b <s^2>, s = (2 C Q - b alpha') / sqrt(2), less <L alpha>, L Theodorsen's lift.
            let (qr, qi) = (U * alpha0, B * (0.5 - a) * w * alpha0);
            let (sr, si) = (
                2.0 * (c.re * qr - c.im * qi),
                2.0 * (c.re * qi + c.im * qr) - w * B * alpha0,
            );
            let lift_in_phase = 2.0 * PI * RHO * U * B * alpha0 * (c.re * U - c.im * B * (0.5 - a) * w)
                + PI * RHO * B * B * B * a * w * w * alpha0;
            let thrust = 0.25 * PI * RHO * B * (sr * sr + si * si) - 0.5 * alpha0 * lift_in_phase;
            let mut errors = Vec::new();
            for panels in [20, 80] {
                let mut case = heave_case(k, panels, 4.0, matched_dt(panels), 0.1);
                case.plate.motion = PlateMotion::Pitch;
                case.plate.amplitude = alpha0;
                case.plate.pitch_axis = axis;
                let s = rig_summary(&case);
                let PlateTheory::Pitch {
                    garrick_mean_thrust,
                    garrick_mean_power_input,
                    garrick_froude_efficiency,
                    ..
                } = s.theory
                else {
                    panic!("a pitching plate's theory: {:?}", s.theory)
                };
                assert!(
                    (garrick_mean_power_input / power - 1.0).abs() < 1e-12,
                    "{garrick_mean_power_input}"
                );
                assert!(
                    (garrick_mean_thrust / thrust - 1.0).abs() < 1e-12,
                    "{garrick_mean_thrust}"
                );
                assert_eq!(
                    garrick_froude_efficiency,
                    Some(garrick_mean_thrust * U / garrick_mean_power_input)
                );
                let eta = s.froude_efficiency.unwrap();
                println!(
                    "{axis:>4} {k:>4} {panels:>3} | {:>11.5e} {power:>11.5e} {:>6.4} | {:>11.4e} {thrust:>11.4e} | \
                     {eta:>7.4} {:>7.4}",
                    s.mean_power_input,
                    s.mean_power_input / power,
                    s.mean_thrust,
                    thrust * U / power
                );
                errors.push((
                    (s.mean_power_input / power - 1.0).abs(),
                    (eta - thrust * U / power).abs(),
                ));
            }
            let order = observed_order(errors[0].0, errors[1].0, 4.0);
            assert!(
                order > 0.8,
                "axis {axis}, k = {k}: power errors {errors:?}, order {order}"
            );
            assert!(
                errors[1].0 < 0.02,
                "axis {axis}, k = {k}: power error {} at 80 panels",
                errors[1].0
            );
            assert!(
                errors[1].1 < 0.02,
                "axis {axis}, k = {k}: efficiency error {} at 80 panels",
                errors[1].1
            );
        }
    }
}

#[test]
fn heave_without_leading_edge_suction_has_no_thrust() {
    // The pressure acts normal to a flat plate: a heaving one at zero angle of attack has no thrust but the
    // leading-edge suction, Garrick's whole thrust.
    for k in [0.5, 1.0, 2.0] {
        let off = heave(k, 20, 4.0, false);
        println!(
            "Garrick k = {k}, N = 20, suction off: thrust ratio {:.4}",
            off.thrust_ratio
        );
        assert!(
            off.thrust_ratio.abs() < 0.1,
            "k = {k}: thrust without suction {}",
            off.thrust_ratio
        );
    }
}

// ---------------------------------------------------------------------------------------------------------
// Kelvin, solvers.

/// A wake evaluator that ignores wake-on-wake and wake-on-body induction: cheap, for long runs whose
/// point is bookkeeping, not the flow.
struct Silent;

impl WakeVelocity for Silent {
    fn prepare(&mut self, _sources: &Particles) {}
    fn add_velocity(&self, _x: &[f64], _y: &[f64], _u: &mut [f64], _v: &mut [f64]) {}
}

fn kelvin_drift(fluid: &mut PanelMethod, steps: usize, dt: f64) -> (f64, f64) {
    let nodes = fluid.nodes();
    let mut s = State::new(nodes);
    s.deforming(0.0);
    fluid.start(0.0, &s.body()).unwrap();
    let mut worst: f64 = 0.0;
    let mut scale: f64 = 0.0;
    for k in 1..=steps {
        let t = k as f64 * dt;
        s.deforming(t);
        fluid.solve(t, dt, &s.body()).unwrap();
        fluid.commit();
        let (b, w) = fluid.circulation();
        worst = worst.max((b + w).abs());
        scale = scale.max(fluid.wake().gamma.iter().map(|g| g.abs()).sum::<f64>());
    }
    (worst, scale)
}

#[test]
fn total_circulation_is_conserved() {
    let p = params(20);
    let dt = 0.01;
    // Thousands of steps with the bookkeeping-only evaluator, and a free wake for a shorter run.
    let mut long = PanelMethod::new(p, 21, 5001, Box::new(Silent));
    let (drift, scale) = kelvin_drift(&mut long, 5000, dt);
    println!("Kelvin, 5000 steps: max |bound + wake| = {drift:e}, sum |wake gamma| = {scale:e}");
    assert!(drift <= 1e-13 * scale, "circulation drift {drift} against {scale}");
    let mut free = PanelMethod::new(p, 21, 1001, Box::new(DirectSum::new(p.kernel)));
    let (drift, scale) = kelvin_drift(&mut free, 1000, dt);
    println!("Kelvin, free wake, 1000 steps: max |bound + wake| = {drift:e}, sum |wake gamma| = {scale:e}");
    assert!(drift <= 1e-13 * scale, "circulation drift {drift} against {scale}");
}

#[test]
fn newton_inverse_matches_lu_on_a_deforming_body() {
    for (panels, steps) in [(20, 300), (100, 60)] {
        let (worst, per_step, fallbacks) = newton_against_lu(panels, steps);
        println!(
            "Newton inverse vs LU, N = {panels}, {steps} steps: max relative difference {worst:e}, \
             {per_step:.2} Newton updates per step, {fallbacks} fallbacks"
        );
        assert!(worst < 1e-10, "relative difference {worst}");
        assert_eq!(fallbacks, 0, "Newton must converge from the previous inverse");
        assert!(per_step >= 1.0, "the iteration must actually run");
    }
}

/// One run stepping with the Newton inverse; at every step the same trial state is also solved by LU
/// (solve is repeatable within a step), so both see identical matrices. Returns the largest relative
/// difference of the strengths, the Newton updates per step and the LU fallbacks.
fn newton_against_lu(panels: usize, steps: usize) -> (f64, f64, usize) {
    let nodes = panels + 1;
    let mut p = params(panels);
    p.linear_solver = LinearSolver::NewtonInverse;
    let mut fluid = PanelMethod::new(p, nodes, steps + 1, Box::new(DirectSum::new(p.kernel)));
    let mut s = State::new(nodes);
    s.deforming(0.0);
    fluid.start(0.0, &s.body()).unwrap();
    let dt = 0.01;
    let mut worst: f64 = 0.0;
    let mut iterations = 0;
    let mut reference = vec![0.0; nodes + 1];
    for k in 1..=steps {
        let t = k as f64 * dt;
        s.deforming(t);
        fluid.set_linear_solver(LinearSolver::Lu);
        fluid.solve(t, dt, &s.body()).unwrap();
        reference[..nodes].copy_from_slice(fluid.trial_strengths());
        reference[nodes] = fluid.shed_particle()[2];
        fluid.set_linear_solver(LinearSolver::NewtonInverse);
        fluid.solve(t, dt, &s.body()).unwrap();
        if k > 1 {
            iterations += fluid.stats().newton_iterations;
        }
        let scale = reference.iter().fold(0.0f64, |m, g| m.max(g.abs()));
        let shed = fluid.shed_particle()[2];
        let newton = fluid.trial_strengths().iter().chain([&shed]);
        for (a, b) in reference.iter().zip(newton) {
            worst = worst.max((a - b).abs() / scale);
        }
        fluid.commit();
    }
    (
        worst,
        iterations as f64 / (steps - 1) as f64,
        fluid.stats().newton_fallbacks,
    )
}

// ---------------------------------------------------------------------------------------------------------
// Added mass.

#[test]
fn added_mass_of_a_heaving_plate() {
    let exact = RHO * PI * B * B;
    let mut errors = Vec::new();
    for n in [10, 20, 40, 80, 160] {
        let x: Vec<f64> = (0..=n).map(|i| CHORD * i as f64 / n as f64).collect();
        let y = vec![0.0; n + 1];
        let mut m = DMatrix::zeros(2 * (n + 1), 2 * (n + 1));
        added_mass(&x, &y, RHO, &mut m).unwrap();
        let mut total = 0.0;
        let mut surge: f64 = 0.0;
        for p in 0..=n {
            for q in 0..=n {
                total += m[(2 * p + 1, 2 * q + 1)];
                surge += m[(2 * p, 2 * q)];
            }
        }
        let asym = (&m - m.transpose()).amax() / m.amax();
        println!("added mass N = {n}: total {total:.6} vs {exact:.6}, relative asymmetry {asym:.2e}");
        assert!(
            surge.abs() < 1e-14 * exact,
            "a zero-thickness plate has no surge added mass"
        );
        errors.push((total / exact - 1.0).abs());
    }
    let p = orders_over_halvings(&errors);
    println!("added-mass errors {errors:?}, orders {p:?}");
    // The discrete plate is a quarter panel longer at each end without the Kutta condition: error h / c.
    assert!(errors[1] < 1.01 / 20.0, "20 panels: error {}", errors[1]);
    assert!(
        p.iter().all(|&p| (p - 1.0).abs() < 0.05),
        "added mass must converge at first order: {errors:?}"
    );
}

#[test]
fn added_mass_is_invariant_under_rotation() {
    // The operator rotates with the body: heave of a plate at 30 degrees sees the same total along its normal.
    let n = 20;
    let th: f64 = 0.5;
    let x: Vec<f64> = (0..=n).map(|i| th.cos() * i as f64 / n as f64).collect();
    let y: Vec<f64> = (0..=n).map(|i| th.sin() * i as f64 / n as f64).collect();
    let mut ws = AddedMass::new(n + 1);
    let mut m = DMatrix::zeros(2 * (n + 1), 2 * (n + 1));
    ws.compute(&x, &y, RHO, &mut m).unwrap();
    let (nx, ny) = (-th.sin(), th.cos());
    let mut along = 0.0;
    for p in 0..=n {
        for q in 0..=n {
            let block = [
                m[(2 * p, 2 * q)],
                m[(2 * p, 2 * q + 1)],
                m[(2 * p + 1, 2 * q)],
                m[(2 * p + 1, 2 * q + 1)],
            ];
            along += nx * (block[0] * nx + block[1] * ny) + ny * (block[2] * nx + block[3] * ny);
        }
    }
    let xs: Vec<f64> = (0..=n).map(|i| i as f64 / n as f64).collect();
    let mut m0 = DMatrix::zeros(2 * (n + 1), 2 * (n + 1));
    ws.compute(&xs, &vec![0.0; n + 1], RHO, &mut m0).unwrap();
    let flat: f64 = (0..=n)
        .flat_map(|p| (0..=n).map(move |q| (p, q)))
        .map(|(p, q)| m0[(2 * p + 1, 2 * q + 1)])
        .sum();
    assert!((along - flat).abs() < 1e-12 * flat, "{along} vs {flat}");
}

// ---------------------------------------------------------------------------------------------------------
// No allocation in a step.

#[test]
fn a_step_allocates_nothing_after_warm_up() {
    let p = params(20);
    let mut fluid = PanelMethod::new(p, 21, 400, Box::new(DirectSum::new(p.kernel)));
    let mut s = State::new(21);
    s.deforming(0.0);
    fluid.start(0.0, &s.body()).unwrap();
    let dt = 0.01;
    let mut counted = 0;
    for k in 1..=240 {
        let t = k as f64 * dt;
        s.deforming(t);
        // DirectSum keeps its own copy of the sources, growing by doubling: 129..=256 particles need no growth.
        let allocations = count_allocations(|| {
            for _ in 0..3 {
                fluid.solve(t, dt, &s.body()).unwrap();
            }
            fluid.commit();
        });
        if k > 130 {
            counted += allocations;
        }
    }
    assert_eq!(counted, 0, "allocations in 110 steps of 3 solves and a commit");
}

// ---------------------------------------------------------------------------------------------------------
// Refinement study (not part of the suite).

#[test]
#[ignore]
fn refinement_study() {
    let wagner = theory::Wagner::new();
    for n in [20, 40, 80] {
        println!(
            "Wagner N = {n}, U dt = panel: max error s in [1, 20] = {:.4}",
            wagner_error(n, 20.0, &wagner).0
        );
    }
    for k in [0.5, 1.0, 2.0] {
        for n in [20, 40, 80] {
            let r = heave(k, n, 5.0, true);
            println!(
                "heave k = {k} N = {n}: amplitude {:.4}, phase {:.2} deg, thrust / Garrick {:.4}, power / Garrick \
                 {:.4}, efficiency / Garrick {:.4}",
                r.amplitude_ratio,
                r.phase_error_deg,
                r.thrust_ratio,
                r.power_ratio,
                r.thrust_ratio / r.power_ratio
            );
        }
    }
}

// ---------------------------------------------------------------------------------------------------------
// The `swimfsi fluid` driver.

#[test]
fn driver_writes_timeseries_and_summary() {
    let dir = std::env::temp_dir().join(format!("swimfsi-fluid-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let case = dir.join("case.toml");
    let text = "[fluid]\ndensity = 1.0\nstream_velocity = [1.0, 0.0]\nload_model = \"pressure\"\n[wake]\ncore_radius = 0.005\n\
                [plate]\nmotion = \"impulsive\"\nangle_of_attack = 0.05\nsteps = 100\n";
    std::fs::write(&case, text).unwrap();
    let out = dir.join("out");
    let exe = env!("CARGO_BIN_EXE_swimfsi");
    let driver = || {
        std::process::Command::new(exe)
            .arg("fluid")
            .arg(&case)
            .arg("--out")
            .arg(&out)
            // Each case replaces the previous one's output (only with --force).
            .arg("--force")
            .output()
            .unwrap()
    };
    let status = driver();
    assert!(status.status.success(), "{}", String::from_utf8_lossy(&status.stderr));
    let csv = std::fs::read_to_string(out.join("timeseries.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next().unwrap(),
        "t,lift,thrust,moment,bound_circulation,wake_circulation,power"
    );
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    // timeseries_every = 8 by default, plus the last step.
    assert_eq!(rows.len(), 100 / 8 + 1);
    for r in &rows {
        assert_eq!(r.len(), 7);
        assert!((r[4] + r[5]).abs() < 1e-14, "Kelvin in the time series");
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let cl = summary["final_lift_coefficient"].as_f64().unwrap();
    let reference = summary["theory"]["wagner_lift_coefficient_at_end"].as_f64().unwrap();
    assert!(
        (cl / reference - 1.0).abs() < 0.02,
        "driver lift {cl} vs Wagner {reference}"
    );
    assert!(!out.join("summary.tmp").exists() && !out.join("timeseries.tmp").exists());
    // A plate at rest does no work on the fluid: no efficiency, no harmonic, each null with its reason.
    assert_eq!(summary["mean_power_input"].as_f64(), Some(0.0));
    let warnings: Vec<&str> = summary["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w.as_str().unwrap())
        .collect();
    for key in ["froude_efficiency", "lift_amplitude"] {
        assert!(summary[key].is_null(), "{key}: {}", summary[key]);
        assert!(warnings.iter().any(|w| w.starts_with(key)), "{key}: {warnings:?}");
    }
    // The report says so too.
    let (stdout, stderr) = (
        String::from_utf8_lossy(&status.stdout),
        String::from_utf8_lossy(&status.stderr),
    );
    assert!(stdout.contains("Froude efficiency null (see the warnings)"), "{stdout}");
    assert!(stderr.contains("warning: froude_efficiency: null"), "{stderr}");

    // A plate pitching by 1 rad at 3 Hz about mid-chord sweeps its tail through the particles it shed a moment
    // before: the run stops there, says where, and keeps its rows; the previous run's summary is gone.
    let pitching = "[fluid]\nstream_velocity = [1.0, 0.0]\n[wake]\ncore_radius = 0.005\n\
                    [plate]\nmotion = \"pitch\"\namplitude = 1.0\nfrequency = 3.0\npitch_axis = 0.5\ndt = 0.02\nsteps = 300\n";
    std::fs::write(&case, pitching).unwrap();
    let r = driver();
    let stderr = String::from_utf8_lossy(&r.stderr);
    assert!(
        !r.status.success() && stderr.contains("crossed panel") && stderr.contains("step "),
        "{stderr}"
    );
    let failure: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("failure.json")).unwrap()).unwrap();
    let step = failure["step"].as_u64().unwrap();
    assert!(step > 1 && step < 300, "failed at step {step}");
    let partial = std::fs::read_to_string(out.join("timeseries.csv.partial")).unwrap();
    assert_eq!(
        partial.lines().count() as u64,
        1 + (step - 1) / 8,
        "header + the rows before the failure"
    );
    assert!(!out.join("summary.json").exists() && !out.join("timeseries.csv").exists());

    // Unknown keys and bad values are refused before any work, naming the key.
    for (bad, key) in [
        ("[plate]\nwobble = 1.0\n", "plate.wobble"),
        ("[plate]\nchord = -1.0\n", "plate.chord"),
    ] {
        std::fs::write(&case, format!("[fluid]\nstream_velocity = [1.0, 0.0]\n{bad}")).unwrap();
        let r = driver();
        assert!(!r.status.success());
        assert!(
            String::from_utf8_lossy(&r.stderr).contains(key),
            "{}",
            String::from_utf8_lossy(&r.stderr)
        );
    }
    // No stream: refused with the reason.
    std::fs::write(&case, "[plate]\nsteps = 10\n").unwrap();
    let r = driver();
    assert!(!r.status.success() && String::from_utf8_lossy(&r.stderr).contains("stream_velocity"));
    std::fs::remove_dir_all(&dir).ok();
}

// ---------------------------------------------------------------------------------------------------------
// A swimmer-like body in fluid at rest (the default case's fluid and wake).

#[test]
fn travelling_wave_in_still_fluid_pushes_head_first() {
    // Lateral wave y = A(s) sin(2 pi (f t - s / L)) running head to tail at 1 m/s on a 1 m body held in place:
    // the reaction of the shed reverse von Karman street pushes the body towards its head (-x).
    let case = swimfsi::Case::default();
    let n = case.structure.elements;
    let mut fluid = PanelMethod::from_case(&case, n + 1, 1000);
    let dt = 0.005;
    let mut s = State::new(n + 1);
    let set = |s: &mut State, t: f64| {
        for i in 0..=n {
            let x = i as f64 / n as f64;
            let env = 0.02 + 0.08 * x * x;
            let ph = 2.0 * PI * (t - x);
            s.x[i] = x;
            s.y[i] = env * ph.sin();
            s.u[i] = 0.0;
            s.v[i] = env * 2.0 * PI * ph.cos();
        }
    };
    set(&mut s, 0.0);
    fluid.start(0.0, &s.body()).unwrap();
    let (mut fx, mut count) = (0.0, 0);
    let mut kelvin: f64 = 0.0;
    for k in 1..=400 {
        let t = k as f64 * dt;
        set(&mut s, t);
        let loads = fluid.solve(t, dt, &s.body()).unwrap();
        assert!(loads.fx.iter().chain(&loads.fy).all(|f| f.is_finite()));
        if k > 200 {
            fx += loads.force[0];
            count += 1;
        }
        fluid.commit();
        let (b, w) = fluid.circulation();
        kelvin = kelvin.max((b + w).abs());
    }
    let mean = fx / count as f64;
    println!("travelling wave in still water: mean x force over the second period {mean:.4} N, Kelvin {kelvin:e}");
    assert!(mean < 0.0, "mean x force {mean} must push head first (-x)");
    assert!(kelvin < 1e-12);
}

// ---------------------------------------------------------------------------------------------------------
// Fast wake and far-wake management against the all-direct reference, end to end.

/// Mean thrust and lift amplitude over the last `periods` periods of a heaving plate (k = 1, 20 panels), with
/// the fast summation and the default far-wake settings of the case (`fast = true`) or the direct sum and no
/// far-wake management; also the wall time (s), the final wake size and the removed circulation.
fn heave_thrust_and_lift(steps: usize, fast: bool, far: FarWakeParams) -> (f64, f64, f64, usize, f64) {
    let (panels, k) = (20, 1.0);
    let w = 2.0 * k * U / CHORD;
    let plate = heaving_plate(panels, w, 0.005 * CHORD);
    let dt = matched_dt(panels);
    let mut p = params(panels);
    p.far_wake = far;
    // The README's 40,000-step figures were measured with this rule (at U dt = h the lattice rule differs
    // from it only by the heave's share of the path).
    p.shedding = swimfsi::fluid::Shedding::QuarterPanel;
    let evaluator: Box<dyn WakeVelocity> = if fast {
        Box::new(FastSum::new(p.kernel, FastSumParams::default()))
    } else {
        Box::new(DirectSum::new(p.kernel))
    };
    let start = std::time::Instant::now();
    let (h, wake, removed) = run_plate_with(&plate, p, evaluator, dt, steps);
    let wall = start.elapsed().as_secs_f64();
    let win = ((10.0 * 2.0 * PI / w) / dt).round() as usize;
    let i0 = steps - win;
    let thrust = -h.fx[i0..].iter().sum::<f64>() / win as f64;
    let (a, b) = fit_harmonic(&h.t[i0..], &h.fy[i0..], w);
    (thrust, a.hypot(b), wall, wake, removed)
}

/// Far-wake settings on, at distances this short run reaches: particles are removed (and merged), the removed
/// circulation keeps Kelvin's total exact (checked every step in `run_plate_with`), and thrust and lift stay
/// within 0.5% of the run without management; the error falls as the distances grow.
#[test]
fn far_wake_management_keeps_thrust_lift_and_kelvin() {
    let steps = 4000; // 200 chords of wake
    let (t0, l0, ..) = heave_thrust_and_lift(steps, true, FarWakeParams::default());
    let mut errors = Vec::new();
    // Freezing is for a body that swims away from its wake: behind this fixed plate frozen particles would
    // stay at the freezing distance and never reach the removal distance.
    for remove in [50.0, 100.0] {
        let far = FarWakeParams {
            freeze_distance: None,
            remove_distance: Some(remove),
            ..FarWakeParams::from_case(&swimfsi::Case::default())
        };
        let (t, l, _, wake, removed) = heave_thrust_and_lift(steps, true, far);
        let e = ((t - t0) / t0).abs().max(((l - l0) / l0).abs());
        eprintln!(
            "remove beyond {remove} L: thrust {t:.6e} vs {t0:.6e}, lift {l:.6e} vs {l0:.6e}, \
             {wake} particles left, removed circulation {removed:.3e}: relative difference {e:.2e}"
        );
        assert!(wake < steps / 2 && removed != 0.0);
        errors.push(e);
    }
    assert!(errors[1] < 5e-3, "{errors:?}");
    assert!(errors[1] <= errors[0], "{errors:?}");
}

/// The fast wake's end-to-end check: a heaving plate for `SWIMFSI_STEPS` steps (default 40000) with the fast wake
/// and the case's default far-wake settings (freezing off: see above), against the
/// all-direct run without far-wake management: mean thrust and lift amplitude over the last 10 periods within
/// 0.5%. The direct run costs O(N^3) over the run (hours at 40000 steps):
/// `SWIMFSI_STEPS=20000 cargo test --release --test fluid fast_wake_matches_direct -- --ignored --nocapture`.
/// Measured at 40000 steps (both cores): fast thrust 4.65465617e-5 N/m and lift amplitude
/// 2.17493796e-2 N/m (1985 particles, 47.2 s), all direct 4.64840245e-5 and 2.17346627e-2 N/m (40000
/// particles, 7671.1 s): 0.135% and 0.068% apart.
#[test]
#[ignore]
fn fast_wake_matches_direct_on_a_long_heaving_run() {
    let steps = std::env::var("SWIMFSI_STEPS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(40_000);
    let far = FarWakeParams {
        freeze_distance: None,
        ..FarWakeParams::from_case(&swimfsi::Case::default())
    };
    let (tf, lf, wf, nf, _) = heave_thrust_and_lift(steps, true, far);
    eprintln!("fast + far wake: thrust {tf:.8e} N/m, lift amplitude {lf:.8e} N/m, {wf:.1} s, {nf} particles");
    let (td, ld, wd, nd, _) = heave_thrust_and_lift(steps, false, FarWakeParams::default());
    eprintln!("all direct:      thrust {td:.8e} N/m, lift amplitude {ld:.8e} N/m, {wd:.1} s, {nd} particles");
    let (et, el) = (((tf - td) / td).abs(), ((lf - ld) / ld).abs());
    eprintln!(
        "{steps} steps: thrust differs by {et:.2e}, lift amplitude by {el:.2e}; wall time {wf:.1} s vs {wd:.1} s"
    );
    assert!(et < 5e-3 && el < 5e-3);
}

// ---------------------------------------------------------------------------------------------------------
// Impulse theorem.

/// Trapezoidal integral of the total force on the body over the steps (N s per unit span); the first step
/// takes its own force at both ends.
#[derive(Default)]
struct ForceIntegral {
    sum: [f64; 2],
    previous: Option<[f64; 2]>,
}

impl ForceIntegral {
    fn add(&mut self, force: [f64; 2], dt: f64) {
        let before = self.previous.unwrap_or(force);
        for d in 0..2 {
            self.sum[d] += 0.5 * (before[d] + force[d]) * dt;
        }
        self.previous = Some(force);
    }
}

/// The discretisation's vortex impulse rho sum Gamma_k (y_k, -x_k) over bound vortices and wake particles
/// (N s per unit span).
fn vortex_impulse(f: &PanelMethod, rho: f64) -> [f64; 2] {
    let (bx, by, bg) = f.bound_vortices();
    let w = f.wake();
    let mut p = [0.0; 2];
    for ((x, y), g) in bx.iter().zip(by).zip(bg).chain(w.x.iter().zip(&w.y).zip(&w.gamma)) {
        p[0] += rho * g * y;
        p[1] -= rho * g * x;
    }
    p
}

/// Largest |integral of the total force + P(t) - P(0)| over the run relative to the largest |integral of the
/// force|, P = rho sum Gamma (y, -x) the impulse of the node vortices and the wake, for a body that swims
/// head first at 0.2 m/s into still water while a travelling wave y = A(s) sin(2 pi (f t - s / L)) runs down
/// it (A from 0.02 to 0.07 m, f = 1.071 Hz), both ramped in smoothly over 0.25 s (C^2, so the loads have no
/// jump for the time integration to smear). The force integral is trapezoidal: F at t_{n+1} stands for
/// -dP/dt there, the impulse change over a step for its value at the step's middle.
fn impulse_residual(model: swimfsi::fluid::LoadModel, panels: usize, dt: f64, duration: f64) -> f64 {
    let case = swimfsi::Case::default();
    let mut p = FluidParams::from_case(&case);
    p.load_model = model;
    let rho = p.density;
    let steps = (duration / dt).round() as usize;
    let n = panels;
    let mut fluid = PanelMethod::new(p, n + 1, steps + 1, Box::new(DirectSum::new(p.kernel)));
    let mut s = State::new(n + 1);
    let set = |s: &mut State, t: f64| {
        let (w, tr, uf) = (2.0 * PI * 1.071, 0.25, 0.2);
        let tau = (t / tr).min(1.0);
        let r = tau.powi(3) * (10.0 - 15.0 * tau + 6.0 * tau * tau);
        let rd = 30.0 * tau * tau * (1.0 - tau) * (1.0 - tau) / tr;
        let xf = if t < tr {
            tr * tau.powi(4) * (2.5 - 3.0 * tau + tau * tau)
        } else {
            t - 0.5 * tr
        };
        for i in 0..=n {
            let x = i as f64 / n as f64;
            let env = 0.02 + 0.05 * x * x;
            let ph = w * t - 2.0 * PI * x;
            s.x[i] = x - uf * xf;
            s.u[i] = -uf * r;
            s.y[i] = r * env * ph.sin();
            s.v[i] = r * env * w * ph.cos() + rd * env * ph.sin();
        }
    };
    let impulse = |f: &PanelMethod| vortex_impulse(f, rho);
    set(&mut s, 0.0);
    fluid.start(0.0, &s.body()).unwrap();
    let p0 = impulse(&fluid);
    let mut integral = ForceIntegral::default();
    let (mut residual, mut scale) = (0.0f64, 0.0f64);
    for k in 1..=steps {
        let t = k as f64 * dt;
        set(&mut s, t);
        integral.add(fluid.solve(t, dt, &s.body()).unwrap().force, dt);
        fluid.commit();
        let p = impulse(&fluid);
        residual = residual.max((integral.sum[0] + p[0] - p0[0]).hypot(integral.sum[1] + p[1] - p0[1]));
        scale = scale.max(integral.sum[0].hypot(integral.sum[1]));
    }
    residual / scale
}

/// The impulse theorem on the discretisation itself: with `load_model = "vortex-force"` the total force is
/// minus the rate of change of the vortex impulse to second order in dt at every panel count; the pressure
/// loads miss it at first order in the panel size, whatever dt.
#[test]
fn vortex_force_loads_follow_the_vortex_impulse() {
    use swimfsi::fluid::LoadModel;
    let dt = 0.00125;
    let duration = 0.6;
    let v20 = impulse_residual(LoadModel::VortexForce, 20, dt, duration);
    let v40 = impulse_residual(LoadModel::VortexForce, 40, dt, duration);
    let v40h = impulse_residual(LoadModel::VortexForce, 40, dt / 2.0, duration);
    let p20 = impulse_residual(LoadModel::Pressure, 20, dt, duration);
    let p40 = impulse_residual(LoadModel::Pressure, 40, dt, duration);
    let order_dt = (v40 / v40h).log2();
    let order_h = (p20 / p40).log2();
    println!(
        "impulse residual / impulse exchanged: vortex force {v20:.3e} (20 panels), {v40:.3e} (40), {v40h:.3e} \
         (40, dt / 2), order in dt {order_dt:.2}; pressure {p20:.3e} (20), {p40:.3e} (40), order in h {order_h:.2}"
    );
    assert!(v20 < 1e-3 && v40 < 1e-3, "vortex force: {v20}, {v40}");
    assert!(
        order_dt > 1.5,
        "vortex force must converge at second order in dt: {v40} then {v40h}"
    );
    assert!(p40 > 10.0 * v40, "pressure {p40} against vortex force {v40}");
    assert!(order_h > 0.7, "pressure loads: {p20} then {p40}");
}

/// A particle on the body joins its bound circulation: the body takes the particle's circulation (Kelvin to
/// round-off), and the potential-jump history is shifted so that the loads book no impulse for it. The
/// impulse theorem (force integral + vortex impulse = constant) then moves across the absorption by rho Gamma
/// times the particle's distance from the panel, at most rho Gamma `within` h, where without the shift the
/// unsteady term would book the whole circulation as moved from the trailing edge to the particle,
/// rho Gamma |r_p - r_TE|.
#[test]
fn a_particle_on_the_body_joins_its_bound_circulation() {
    use swimfsi::fluid::LoadModel;
    let n = 20;
    let h = CHORD / n as f64;
    let mut case = swimfsi::Case::default();
    case.fluid.density = RHO;
    case.fluid.load_model = LoadModel::VortexForce;
    case.wake.core_radius = 0.1 * h;
    let p = FluidParams::from_case(&case);
    let dt = 0.2 * h / U;
    let steps = 40;
    let mut absorbed_at = None;
    let mut fluid = PanelMethod::new(p, n + 1, steps + 2, Box::new(DirectSum::new(p.kernel)));
    // The plate moves head first (-x) at U through still fluid.
    let mut s = State::new(n + 1);
    let set = |s: &mut State, t: f64| {
        for i in 0..=n {
            s.x[i] = i as f64 * h - U * t;
            s.u[i] = -U;
        }
    };
    let impulse = |f: &PanelMethod| vortex_impulse(f, RHO);
    set(&mut s, 0.0);
    fluid.start(0.0, &s.body()).unwrap();
    // One particle 0.3 panels above the middle of panel 8, which the plate passes under; it is absorbed
    // at step 20 with the largest distance allowed, half a panel.
    let within = 0.5;
    let gamma = 0.001;
    let mut particle = Particles::with_capacity(1);
    particle.push(8.5 * h, 0.3 * h, gamma);
    fluid.set_wake(&particle);
    let p0 = impulse(&fluid);
    let mut integral = ForceIntegral::default();
    let mut residual = Vec::new();
    let mut te_distance = 0.0;
    for k in 1..=steps {
        let t = k as f64 * dt;
        set(&mut s, t);
        integral.add(fluid.solve(t, dt, &s.body()).unwrap().force, dt);
        let absorbed = fluid.absorb_near_body(if k == 20 { within } else { 0.0 }, 1);
        if absorbed > 0 {
            assert_eq!(absorbed, 1, "only the particle comes near the panels");
            let w = fluid.wake();
            te_distance = (w.x[0] - s.x[n]).hypot(w.y[0] - s.y[n]);
            absorbed_at = Some(k);
        }
        fluid.commit();
        let (b, w) = fluid.circulation();
        assert!((b + w).abs() < 1e-14, "Kelvin after step {k}: {b} + {w}");
        let p = impulse(&fluid);
        residual.push([integral.sum[0] + p[0] - p0[0], integral.sum[1] + p[1] - p0[1]]);
    }
    let absorbed_at: usize = absorbed_at.expect("the particle stays within half a panel");
    assert_eq!(fluid.absorbed(), (1, gamma));
    // The residual oscillates with the period of the particle passing one collocation point (5 steps, the
    // loads' O(h) error for a vortex this close to the panels): compare its means over one period.
    let mean = |from: usize| {
        let w = &residual[from..from + 5];
        [
            w.iter().map(|r| r[0]).sum::<f64>() / 5.0,
            w.iter().map(|r| r[1]).sum::<f64>() / 5.0,
        ]
    };
    // residual[k - 1] is after step k; the loads take the absorption in the two steps after it.
    let (before, after) = (mean(absorbed_at - 6), mean(absorbed_at + 2));
    let jump = (after[0] - before[0]).hypot(after[1] - before[1]);
    let bound_by_distance = RHO * gamma * within * h;
    let naive = RHO * gamma * te_distance;
    println!(
        "impulse-theorem residual across the absorption (means over 5 steps): {jump:.3e}; \
         rho Gamma within h = {bound_by_distance:.3e}, rho Gamma |r_p - r_TE| = {naive:.3e}"
    );
    assert!(jump < bound_by_distance, "{jump} against {bound_by_distance}");
    assert!(naive > 10.0 * bound_by_distance);
}
