//! The growth rates of `swimfsi onset` measured on the nonlinear solver (issue 19, item 4).
//!
//! For each damping eta, delay tau/T1 and seeded mode n: the case (default: the Fig. 2 swimmer) starts
//! straight, at its small forward velocity, then is bent into a small copy of mode n (tail displacement
//! `AMPLITUDE`, the feedback's history made that shape too) and run for DURATION s. After each step the
//! deformation (rigid motion removed by a least-squares fit of the nodes onto the straight body) is projected
//! on the fluid-loaded modes, xi = Phi^T (M + M_A) dq ([`swimfsi::onset::LinearModel::modal_amplitudes`]);
//! the growth rate of a mode is the least-squares slope of ln of the successive peaks of |xi_n| after
//! max(1 s, 2 tau), until the tail first deflects more than `LINEAR_LIMIT`. Printed beside the linear
//! predictions at rest and with the wake's share at the window's mean V_par.
//!
//! Calibrated beside them: for each damping and seeded mode, a run without the feedback (gain 0) from the
//! same bend measures how the solver's own fluid loads that mode at rest (its free decay rate and
//! frequency), and the mode's delayed oscillator is solved again with that inertia and damping in place of
//! the added-mass operator's (`passive_*`, `calibrated_*` columns; `--no-calibration` skips those runs).
//! CPU-heavy: a run of the default
//! case, nearly at rest, costs one to two CPU minutes per simulated 8 s at 1 mm (625 s and 1,092 s for the
//! ten runs of eta = 0.005 and 0.01 s, without the calibration's four):
//! `cargo run --release --example onset_measure -- [--duration 10] [--damping 0.005,0.01]
//! [--delays 0.5,0.63,0.85,1.15,1.4] [--modes 1,2] [--amplitude 1e-3] [--linear-limit 5e-3] [--no-calibration]
//! [--passive-only] [--trace DIR] [CASE.toml]`.

use anyhow::{Context, bail};
use nalgebra::DVector;
use swimfsi::actuation::{ActuatorState, SplineCurvature};
use swimfsi::onset::wake::rightmost_with_wake;
use swimfsi::onset::{LinearModel, delay_steps_of, scalar_roots};
use swimfsi::sim::Simulation;

/// Tail displacement of the initial bend (m), unless `--amplitude` says otherwise. Smaller bends cost far
/// more: at 10 um the coupling iterations stalled at their relative tolerance (the multipole sum's error
/// does not shrink with the motion), and a 0.1 mm run had not finished its 10 s after 5.3 CPU minutes,
/// against about one for 1 mm. A 1 mm bend of a mode growing at 0.4 1/s saturates within 10 s (the Fig. 2
/// run's mode 1 at 0.033 m), so the fit stops at [`LINEAR_LIMIT`].
const AMPLITUDE: f64 = 1e-3;

/// Tail deflection (m) beyond which a run is no longer fitted, unless `--linear-limit` says otherwise: well
/// below the 0.033 m where the Fig. 2 run's mode 1 saturates, but half the 0.01 m tail amplitude of the
/// mode-2 gait the runs end in.
const LINEAR_LIMIT: f64 = 5e-3;

fn list(text: &str, option: &str) -> anyhow::Result<Vec<f64>> {
    text.split(',')
        .map(|v| {
            v.trim()
                .parse::<f64>()
                .with_context(|| format!("{option} {v:?}: not a number"))
        })
        .collect()
}

/// The deformation of the nodes (x, y, theta) in the frame that best fits them onto the straight body.
fn deformation(x: &[f64], y: &[f64], theta: &[f64], length: f64) -> DVector<f64> {
    let n = x.len();
    let xr: Vec<f64> = (0..n).map(|i| length * i as f64 / (n - 1) as f64).collect();
    let (cx, cy) = (x.iter().sum::<f64>() / n as f64, y.iter().sum::<f64>() / n as f64);
    let cr = xr.iter().sum::<f64>() / n as f64;
    let (mut s, mut c) = (0.0, 0.0);
    for i in 0..n {
        let (px, py, rx) = (x[i] - cx, y[i] - cy, xr[i] - cr);
        s += rx * py;
        c += rx * px;
    }
    let angle = s.atan2(c);
    let (sa, ca) = angle.sin_cos();
    let mut dq = DVector::zeros(3 * n);
    for i in 0..n {
        let (px, py) = (x[i] - cx, y[i] - cy);
        dq[3 * i] = ca * px + sa * py + cr - xr[i];
        dq[3 * i + 1] = -sa * px + ca * py;
        dq[3 * i + 2] = theta[i] - angle;
    }
    dq
}

/// How far below the largest peak before it a peak of a decaying mode may fall and still be fitted: the
/// modes not seeded start at up to a tenth of the seeded one and leak back into its projection at a few
/// per cent of theirs, so below a hundredth the peaks are the leakage's (mode 2 without the feedback decays
/// cleanly at about 1.1 1/s from 7e-3 to 2e-5 in 5.5 s, then sits at 2e-5 to 7e-5).
const LEAKAGE_FLOOR: f64 = 1e-2;

/// The successive peaks of |xi| in [`from`, `until`] (s), up to the first that falls below
/// [`LEAKAGE_FLOOR`] times the largest before it: (t (s), ln|xi|).
fn peaks(t: &[f64], xi: &[f64], from: f64, until: f64) -> Vec<(f64, f64)> {
    let mut largest = f64::NEG_INFINITY;
    (1..xi.len() - 1)
        .filter(|&k| t[k] >= from && t[k] <= until && xi[k].abs() >= xi[k - 1].abs() && xi[k].abs() > xi[k + 1].abs())
        .map(|k| (t[k], xi[k].abs().ln()))
        .take_while(|&(_, ln)| {
            largest = largest.max(ln);
            ln >= largest + LEAKAGE_FLOOR.ln()
        })
        .collect()
}

/// Least-squares slope of ln|xi| at its successive peaks in [`from`, `until`] (s); None with fewer than 4
/// peaks.
fn peak_growth(t: &[f64], xi: &[f64], from: f64, until: f64) -> Option<f64> {
    let pts = peaks(t, xi, from, until);
    if pts.len() < 4 {
        return None;
    }
    let m = pts.len() as f64;
    let (mt, ml) = (
        pts.iter().map(|p| p.0).sum::<f64>() / m,
        pts.iter().map(|p| p.1).sum::<f64>() / m,
    );
    let num: f64 = pts.iter().map(|p| (p.0 - mt) * (p.1 - ml)).sum();
    let den: f64 = pts.iter().map(|p| (p.0 - mt).powi(2)).sum();
    Some(num / den)
}

/// The oscillation's frequency (Hz) from the peaks of |xi| in [`from`, `until`] (s), two per period; None
/// with fewer than 4 peaks.
fn peak_frequency(t: &[f64], xi: &[f64], from: f64, until: f64) -> Option<f64> {
    let pts = peaks(t, xi, from, until);
    let (first, last) = (pts.first()?, pts.last()?);
    (pts.len() >= 4).then(|| (pts.len() - 1) as f64 / (2.0 * (last.0 - first.0)))
}

/// One run of the nonlinear solver from a small bend shaped like mode `seed` (1-based): its time (s), the
/// modal amplitudes of its deformation after every step, V_par (m/s), and the time (s) its tail first
/// deflected more than `linear_limit` (infinite if never) or it failed.
struct SeededRun {
    t: Vec<f64>,
    xi: Vec<Vec<f64>>,
    v_par: Vec<f64>,
    largest_tail: f64,
    until: f64,
}

fn run_seeded(
    c: &swimfsi::Case,
    model: &LinearModel,
    seed: usize,
    amplitude: f64,
    linear_limit: f64,
) -> anyhow::Result<SeededRun> {
    let mut sim = Simulation::new(c)?;
    let mut state = sim.state();
    let phi = &model.shapes[seed - 1];
    let nn = phi.len() / 3;
    let scale = amplitude / phi[3 * (nn - 1) + 1].abs();
    for i in 0..phi.len() {
        state.beam.q[i] += scale * phi[i];
    }
    if let ActuatorState::Feedback(f) = &mut state.actuator {
        let x: Vec<f64> = (0..nn).map(|i| state.beam.q[3 * i]).collect();
        let y: Vec<f64> = (0..nn).map(|i| state.beam.q[3 * i + 1]).collect();
        let mut kappa = vec![0.0; nn];
        SplineCurvature::new(nn).curvature(&x, &y, &mut kappa);
        for slot in f.history.chunks_exact_mut(nn) {
            slot.copy_from_slice(&kappa);
        }
    }
    sim.set_state(state)?;
    let mut run = SeededRun {
        t: Vec::new(),
        xi: vec![Vec::new(); model.modes()],
        v_par: Vec::new(),
        largest_tail: 0.0,
        until: f64::INFINITY,
    };
    for _ in 0..c.total_steps() {
        let obs = match sim.step() {
            Ok(obs) => obs,
            Err(e) => {
                // What ran before the failure is still a measurement; the row says where it ends.
                eprintln!(
                    "eta = {}, gain {}, mode {seed}: {e}",
                    c.structure.damping, c.actuation.feedback.gain
                );
                run.until = run.until.min(run.t.last().copied().unwrap_or(0.0));
                break;
            }
        };
        let s = sim.beam().state();
        let x: Vec<f64> = (0..nn).map(|i| s.q[3 * i]).collect();
        let y: Vec<f64> = (0..nn).map(|i| s.q[3 * i + 1]).collect();
        let th: Vec<f64> = (0..nn).map(|i| s.q[3 * i + 2]).collect();
        let bend = deformation(&x, &y, &th, c.structure.length);
        // The largest tail deflection from the fitted straight body (m): the run stayed linear while it is
        // small against the 0.03 m at which the modes saturate.
        run.largest_tail = run.largest_tail.max(bend[3 * (nn - 1) + 1].abs());
        if run.largest_tail > linear_limit && run.until.is_infinite() {
            run.until = obs.t;
        }
        for (n, a) in model.modal_amplitudes(&bend).into_iter().enumerate() {
            run.xi[n].push(a);
        }
        run.t.push(obs.t);
        run.v_par.push(obs.v_par);
    }
    Ok(run)
}

/// Mode `n`'s (0-based) rightmost root with the fluid loading the solver itself gives that mode at rest:
/// the passive run's decay rate `sigma` (1/s) and frequency `f` (Hz) fix the mode's stiffness over inertia
/// delta' = (2 pi f)^2 + sigma^2 and its damping c' = -2 sigma (structure and fluid); the fluid at rest is
/// taken to add inertia and damping only, so the feedback over inertia scales as delta' / delta.
fn calibrated_root(sys: &swimfsi::onset::ModalDde, n: usize, f: f64, sigma: f64) -> Option<nalgebra::Complex<f64>> {
    let delta = (2.0 * std::f64::consts::PI * f).powi(2) + sigma * sigma;
    let b = sys.feedback[(n, n)] * delta / sys.stiffness[(n, n)];
    scalar_roots(delta, -2.0 * sigma, b, sys.tau).first().copied()
}

/// With `--trace DIR`: the run's modal amplitudes every 8 steps into DIR/NAME.csv (t_s, xi_1, ...; xi in
/// sqrt(kg) m, the modes being mass-normalised), to see what a fit saw.
fn write_trace(dir: Option<&std::path::Path>, name: &str, run: &SeededRun) -> anyhow::Result<()> {
    let Some(dir) = dir else { return Ok(()) };
    std::fs::create_dir_all(dir).with_context(|| format!("--trace {}", dir.display()))?;
    let mut text = String::from("t_s");
    for n in 1..=run.xi.len() {
        text.push_str(&format!(",xi_{n}"));
    }
    text.push('\n');
    for k in (0..run.t.len()).step_by(8) {
        text.push_str(&format!("{}", run.t[k]));
        for xi in &run.xi {
            text.push_str(&format!(",{:e}", xi[k]));
        }
        text.push('\n');
    }
    let path = dir.join(format!("{name}.csv"));
    std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))
}

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let (mut duration, mut etas, mut delays, mut seeds) = (
        10.0,
        vec![0.005, 0.01],
        vec![0.5, 0.63, 0.85, 1.15, 1.4],
        vec![1.0, 2.0],
    );
    let mut case = swimfsi::Case::default();
    let mut amplitude = AMPLITUDE;
    let mut linear_limit = LINEAR_LIMIT;
    let mut calibrate = true;
    let mut passive_only = false;
    let mut trace: Option<std::path::PathBuf> = None;
    while let Some(a) = args.next() {
        let mut value = || args.next().with_context(|| format!("{a} needs a value"));
        match a.as_str() {
            "--duration" => duration = value()?.parse().context("--duration: not a number")?,
            "--damping" => etas = list(&value()?, "--damping")?,
            "--delays" => delays = list(&value()?, "--delays")?,
            "--modes" => seeds = list(&value()?, "--modes")?,
            "--amplitude" => amplitude = value()?.parse().context("--amplitude: not a number")?,
            "--linear-limit" => linear_limit = value()?.parse().context("--linear-limit: not a number")?,
            "--no-calibration" => calibrate = false,
            "--passive-only" => passive_only = true,
            "--trace" => trace = Some(std::path::PathBuf::from(value()?)),
            path => case = swimfsi::Case::from_file(std::path::Path::new(path))?,
        }
    }
    if !(duration > 0.0 && duration <= 20.0) {
        bail!("--duration {duration}: allowed: 0 < s <= 20 (simulated seconds)");
    }
    if !(linear_limit > amplitude && linear_limit <= 0.1) {
        bail!("--linear-limit {linear_limit}: allowed: --amplitude < m <= 0.1 (tail deflection that ends the fit)");
    }
    if !(amplitude > 0.0 && amplitude <= 0.05) {
        bail!("--amplitude {amplitude}: allowed: 0 < m <= 0.05 (tail displacement of the initial bend)");
    }
    let f1 = case.analysis.first_natural_frequency;
    println!(
        "eta,tau_over_t1,tau_steps,seeded_mode,mode,measured_per_s,predicted_per_s,mean_v_par,predicted_wake_per_s,\
         largest_tail_m,fitted_until_s,measured_hz,predicted_hz,passive_per_s,passive_hz,calibrated_per_s,calibrated_hz"
    );
    let fmt = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v:.4}"));
    for &eta in &etas {
        for &seed in &seeds {
            let seed = seed as usize;
            let mut base = case.clone();
            base.structure.damping = eta;
            base.initial.curvature = 0.0;
            base.numerics.duration = duration;
            let model = LinearModel::from_case(&base, 3)?;
            if seed == 0 || seed > model.modes() {
                bail!("--modes {seed}: allowed: 1..={}", model.modes());
            }
            // The seeded mode's free decay without the feedback: the solver's own fluid loading of it at rest.
            let passive = if calibrate {
                let mut free = base.clone();
                free.actuation.feedback.gain = 0.0;
                let run = run_seeded(&free, &model, seed, amplitude, linear_limit)?;
                write_trace(trace.as_deref(), &format!("passive_eta{eta}_mode{seed}"), &run)?;
                let xi = &run.xi[seed - 1];
                peak_growth(&run.t, xi, 1.0, run.until).zip(peak_frequency(&run.t, xi, 1.0, run.until))
            } else {
                None
            };
            if passive_only {
                let fmt_pair = |p: Option<(f64, f64)>| p.map_or(",".to_string(), |(g, f)| format!("{g:.4},{f:.4}"));
                eprintln!(
                    "eta = {eta} s, mode {seed} without the feedback: growth (1/s), frequency (Hz) = {}",
                    fmt_pair(passive)
                );
                continue;
            }
            for &tau_over_t1 in &delays {
                let mut c = base.clone();
                let steps = delay_steps_of(tau_over_t1, f1, c.numerics.dt);
                c.actuation.feedback.delay = steps as f64 * c.numerics.dt;
                let run = run_seeded(&c, &model, seed, amplitude, linear_limit)?;
                write_trace(trace.as_deref(), &format!("eta{eta}_tau{tau_over_t1}_mode{seed}"), &run)?;
                let from = 1f64.max(2.0 * c.actuation.feedback.delay);
                let window: Vec<f64> = run
                    .t
                    .iter()
                    .zip(&run.v_par)
                    .filter(|p| *p.0 >= from)
                    .map(|p| *p.1)
                    .collect();
                let mean_v = window.iter().sum::<f64>() / window.len().max(1) as f64;
                let sys = model.system(eta, c.actuation.feedback.gain, c.actuation.feedback.delay);
                let dry = sys.rightmost_per_mode()?;
                let wet = (mean_v > 0.01).then(|| rightmost_with_wake(&sys, &model.wake_table(&c, mean_v, 100), &dry));
                let calibrated = passive.and_then(|(sigma, f)| calibrated_root(&sys, seed - 1, f, sigma));
                for n in 0..model.modes() {
                    // The calibration is the seeded mode's: the others are not measurements of their own.
                    let (passive_n, calibrated_n) = match n + 1 == seed {
                        true => (passive, calibrated),
                        false => (None, None),
                    };
                    println!(
                        "{eta},{tau_over_t1},{steps},{seed},{},{},{},{mean_v:.4},{},{:.2e},{:.2},{},{},{},{},{},{}",
                        n + 1,
                        fmt(peak_growth(&run.t, &run.xi[n], from, run.until)),
                        fmt(dry[n].map(|r| r.growth_rate())),
                        fmt(wet.as_ref().map_or(dry[n], |w| w[n]).map(|r| r.growth_rate())),
                        run.largest_tail,
                        // The last peak fitted: where the tail's limit, a failure or the leakage floor ended it.
                        peaks(&run.t, &run.xi[n], from, run.until)
                            .last()
                            .map_or(f64::NAN, |p| p.0),
                        fmt(peak_frequency(&run.t, &run.xi[n], from, run.until)),
                        fmt(dry[n].map(|r| r.frequency_hz())),
                        fmt(passive_n.map(|p| p.0)),
                        fmt(passive_n.map(|p| p.1)),
                        fmt(calibrated_n.map(|r| r.re)),
                        fmt(calibrated_n.map(|r| r.im / (2.0 * std::f64::consts::PI))),
                    );
                }
            }
        }
    }
    Ok(())
}
