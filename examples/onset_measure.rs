//! The growth rates of `swimfsi onset` measured on the nonlinear solver (issue 19, item 4).
//!
//! For each damping eta, delay tau/T1 and seeded mode n: the case (default: the Fig. 2 swimmer) starts
//! straight, at its small forward velocity, then is bent into a small copy of mode n (tail displacement
//! `AMPLITUDE`, the feedback's history made that shape too) and run for DURATION s. After each step the
//! deformation (rigid motion removed by a least-squares fit of the nodes onto the straight body) is projected
//! on the fluid-loaded modes, xi = Phi^T (M + M_A) dq ([`swimfsi::onset::LinearModel::modal_amplitudes`]);
//! the growth rate of a mode is the least-squares slope of ln of the successive peaks of |xi_n| after
//! max(1 s, 2 tau), until the tail first deflects more than `LINEAR_LIMIT`. Printed beside the linear
//! predictions at rest and with the wake's share at the window's mean V_par. CPU-heavy: a run of the default
//! case, nearly at rest, costs one to two CPU minutes per simulated 8 s at 1 mm (625 s and 1,092 s for the
//! ten runs of eta = 0.005 and 0.01 s):
//! `cargo run --release --example onset_measure -- [--duration 10] [--damping 0.005,0.01]
//! [--delays 0.5,0.63,0.85,1.15,1.4] [--modes 1,2] [--amplitude 1e-3] [--linear-limit 5e-3] [CASE.toml]`.

use anyhow::{Context, bail};
use nalgebra::DVector;
use swimfsi::actuation::{ActuatorState, SplineCurvature};
use swimfsi::onset::wake::rightmost_with_wake;
use swimfsi::onset::{LinearModel, delay_steps_of};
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

/// The successive peaks of |xi| in [`from`, `until`] (s): (t (s), ln|xi|).
fn peaks(t: &[f64], xi: &[f64], from: f64, until: f64) -> Vec<(f64, f64)> {
    (1..xi.len() - 1)
        .filter(|&k| t[k] >= from && t[k] <= until && xi[k].abs() >= xi[k - 1].abs() && xi[k].abs() > xi[k + 1].abs())
        .map(|k| (t[k], xi[k].abs().ln()))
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
    while let Some(a) = args.next() {
        let mut value = || args.next().with_context(|| format!("{a} needs a value"));
        match a.as_str() {
            "--duration" => duration = value()?.parse().context("--duration: not a number")?,
            "--damping" => etas = list(&value()?, "--damping")?,
            "--delays" => delays = list(&value()?, "--delays")?,
            "--modes" => seeds = list(&value()?, "--modes")?,
            "--amplitude" => amplitude = value()?.parse().context("--amplitude: not a number")?,
            "--linear-limit" => linear_limit = value()?.parse().context("--linear-limit: not a number")?,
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
        "eta,tau_over_t1,tau_steps,seeded_mode,mode,measured_per_s,predicted_per_s,mean_v_par,predicted_wake_per_s,largest_tail_m,fitted_until_s,measured_hz,predicted_hz"
    );
    for &eta in &etas {
        for &tau_over_t1 in &delays {
            for &seed in &seeds {
                let seed = seed as usize;
                let mut c = case.clone();
                c.structure.damping = eta;
                let steps = delay_steps_of(tau_over_t1, f1, c.numerics.dt);
                c.actuation.feedback.delay = steps as f64 * c.numerics.dt;
                c.initial.curvature = 0.0;
                c.numerics.duration = duration;
                let model = LinearModel::from_case(&c, 3)?;
                if seed == 0 || seed > model.modes() {
                    bail!("--modes {seed}: allowed: 1..={}", model.modes());
                }
                let mut sim = Simulation::new(&c)?;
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
                let (mut t, mut xi, mut vpar) = (Vec::new(), vec![Vec::new(); model.modes()], Vec::new());
                // The largest tail deflection from the fitted straight body (m): the run stayed linear when
                // it is small against the 0.03 m at which the modes saturate.
                let mut largest_tail: f64 = 0.0;
                let mut until = f64::INFINITY;
                for _ in 0..c.total_steps() {
                    let obs = match sim.step() {
                        Ok(obs) => obs,
                        Err(e) => {
                            // What ran before the failure is still a measurement; the row says where it ends.
                            eprintln!("eta = {eta}, tau/T1 = {tau_over_t1}, mode {seed}: {e}");
                            until = until.min(t.last().copied().unwrap_or(0.0));
                            break;
                        }
                    };
                    let s = sim.beam().state();
                    let x: Vec<f64> = (0..nn).map(|i| s.q[3 * i]).collect();
                    let y: Vec<f64> = (0..nn).map(|i| s.q[3 * i + 1]).collect();
                    let th: Vec<f64> = (0..nn).map(|i| s.q[3 * i + 2]).collect();
                    let bend = deformation(&x, &y, &th, c.structure.length);
                    largest_tail = largest_tail.max(bend[3 * (nn - 1) + 1].abs());
                    if largest_tail > linear_limit && until.is_infinite() {
                        until = obs.t;
                    }
                    let amps = model.modal_amplitudes(&bend);
                    for (n, a) in amps.into_iter().enumerate() {
                        xi[n].push(a);
                    }
                    t.push(obs.t);
                    vpar.push(obs.v_par);
                }
                let from = 1f64.max(2.0 * c.actuation.feedback.delay);
                let window: Vec<f64> = t.iter().zip(&vpar).filter(|p| *p.0 >= from).map(|p| *p.1).collect();
                let mean_v = window.iter().sum::<f64>() / window.len().max(1) as f64;
                let sys = model.system(eta, c.actuation.feedback.gain, c.actuation.feedback.delay);
                let dry = sys.rightmost_per_mode()?;
                let wet = (mean_v > 0.01).then(|| rightmost_with_wake(&sys, &model.wake_table(&c, mean_v, 100), &dry));
                for n in 0..model.modes() {
                    let measured = peak_growth(&t, &xi[n], from, until);
                    let fmt = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v:.4}"));
                    println!(
                        "{eta},{tau_over_t1},{steps},{seed},{},{},{},{mean_v:.4},{},{largest_tail:.2e},{:.2},{},{}",
                        n + 1,
                        fmt(measured),
                        fmt(dry[n].map(|r| r.growth_rate())),
                        fmt(wet.as_ref().map_or(dry[n], |w| w[n]).map(|r| r.growth_rate())),
                        until.min(duration),
                        fmt(peak_frequency(&t, &xi[n], from, until)),
                        fmt(dry[n].map(|r| r.frequency_hz())),
                    );
                }
            }
        }
    }
    Ok(())
}
