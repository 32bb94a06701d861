//! The growth rates of the linear model measured on the nonlinear solver (`swimfsi onset --measure`).
//!
//! For each damping eta, delay tau/T1 and seeded mode n the case starts straight, at its small forward
//! velocity, bent into a small copy of fluid-loaded mode n (tail displacement [`AMPLITUDE_M`], the feedback's
//! history made that shape too), and runs for a few seconds. After each step the deformation (rigid motion
//! removed by a least-squares fit of the nodes onto the straight body) is projected on the modes,
//! xi = Phi^T (M + M_A) dq ([`LinearModel::modal_amplitudes`]); a mode's growth rate is the least-squares
//! slope of ln of the successive peaks of |xi_n| after max(1 s, 2 tau), until the tail first deflects more
//! than [`LINEAR_LIMIT_M`] or a decaying mode reaches the leakage floor ([`LEAKAGE_FLOOR`]).
//!
//! Beside the linear model's prediction, a **calibrated** one: a run of the same bend without the feedback
//! (gain 0) measures the seeded mode's free decay rate sigma (1/s) and frequency f (Hz) in the solver itself,
//! and the mode's delayed oscillator is solved again with delta' = (2 pi f)^2 + sigma^2, damping -2 sigma and
//! feedback b delta' / delta: the fluid at rest taken to change the mode's inertia and damping, not its
//! stiffness ([`calibrated_root`]). Only the seeded mode's rows are measurements of their own: what grows in
//! the others starts from what the projection leaks and what the motion excites.

use super::chart::{MAX_DAMPING, MAX_TAU_OVER_T1};
use super::request::gain_refused;
use super::wake::rightmost_with_wake;
use super::{LinearModel, ModalDde, OnsetError, delay_steps_of, scalar_roots};
use crate::Case;
use crate::actuation::{ActuatorState, SplineCurvature};
use crate::sim::{SimError, Simulation, StateError};
use nalgebra::{Complex, DMatrix, DVector};
use rayon::prelude::*;
use std::f64::consts::PI;

/// Tail displacement of the initial bend (m). Smaller bends cost far more: at 10 um the coupling iterations
/// stalled at their relative tolerance, and a 0.1 mm run had not finished its 10 s after 5.3 CPU minutes,
/// against about one for 1 mm. A 1 mm bend of a mode growing at 0.4 1/s saturates within 10 s (the Fig. 2
/// run's mode 1 at 0.033 m), so the fit stops at [`LINEAR_LIMIT_M`].
pub const AMPLITUDE_M: f64 = 1e-3;

/// Tail deflection (m) beyond which a run is no longer fitted: well below the 0.033 m where the Fig. 2 run's
/// mode 1 saturates, but half the 0.01 m tail amplitude of the mode-2 gait the runs end in.
pub const LINEAR_LIMIT_M: f64 = 5e-3;

/// How far below the largest peak before it a peak of a decaying mode may fall and still be fitted: the
/// modes not seeded start at up to a tenth of the seeded one and leak back into its projection at a few per
/// cent of theirs, so below a hundredth the peaks are the leakage's (the default case's mode 2 without the
/// feedback decays cleanly at about 1.1 1/s from 7e-3 to 2e-5 in 5.5 s, then sits at 2e-5 to 7e-5).
pub const LEAKAGE_FLOOR: f64 = 1e-2;

/// Mean V_par (m/s) above which the wake's share about straight swimming at it is added to the prediction.
const WAKE_SPEED: f64 = 0.01;

/// Panels of the wake's frequency-domain model for that share.
const WAKE_PANELS: usize = 100;

/// A measurement that could not be made.
#[derive(Debug, thiserror::Error)]
pub enum MeasureError {
    /// The case's simulation could not be built.
    #[error(transparent)]
    Setup(#[from] SimError),
    /// The bent state could not be set.
    #[error(transparent)]
    State(#[from] StateError),
    /// The linear model failed.
    #[error(transparent)]
    Onset(#[from] OnsetError),
    /// A seeded mode outside the model.
    #[error("onset --measure: mode {mode} seeded, allowed: 1..={modes} (the model's bending modes)")]
    Mode { mode: usize, modes: usize },
    /// A value of the spec that is not allowed: `argument` names the field of [`MeasureSpec`]
    /// (`gain`, `damping`, `delays_over_t1`, `modes`, `duration_s`), so that each front end can name its own option.
    #[error("onset --measure: {argument} = {value} is not allowed (allowed: {rule})")]
    Parameter {
        argument: &'static str,
        value: f64,
        rule: String,
    },
    /// A list of the spec is empty.
    #[error("onset --measure: no {argument} given")]
    NoValues { argument: &'static str },
    /// The case's runs would be under-resolved (its `numerics.allow_under_resolved` unset).
    #[error("onset --measure: {0}")]
    UnderResolved(String),
}

/// Simulated time of a measuring run (s): more than [`MIN_DURATION_S`], at most [`MAX_DURATION_S`]. Below
/// 2 s the fit, which starts at max(1 s, 2 tau), has too few peaks; beyond 20 s a run costs several CPU
/// minutes and a growing mode has long left the linear range ([`LINEAR_LIMIT_M`]).
pub const MIN_DURATION_S: f64 = 2.0;
/// See [`MIN_DURATION_S`].
pub const MAX_DURATION_S: f64 = 20.0;

/// What to measure.
#[derive(Debug, Clone)]
pub struct MeasureSpec {
    /// Feedback gain chi of the runs (N m^2 per unit span); None: the case's `actuation.feedback.gain`.
    pub gain: Option<f64>,
    /// Kelvin–Voigt coefficients eta (s).
    pub damping: Vec<f64>,
    /// Delays tau/T1, each rounded to whole steps as a run rounds it.
    pub delays_over_t1: Vec<f64>,
    /// Seeded modes, 1-based.
    pub modes: Vec<usize>,
    /// Simulated time of each run (s).
    pub duration_s: f64,
    /// Whether to run each seeded mode's free decay and give the calibrated prediction.
    pub calibrate: bool,
}

impl MeasureSpec {
    /// Checks the spec against `case`, whose settings but the spec's the runs take: every refusal comes
    /// before the first run. A heave case is refused (its body is held at the head); a seeded mode beyond the
    /// case's bending modes is refused by [`measure`] as [`OnsetError::Modes`] once the model is built (a
    /// fraction of a second).
    pub fn check(&self, case: &Case) -> Result<(), MeasureError> {
        let bad = |argument, value, rule: String| Err(MeasureError::Parameter { argument, value, rule });
        if case.actuation.kind == crate::config::ActuationKind::Heave {
            return Err(OnsetError::Heave.into());
        }
        let chi = self.gain.unwrap_or(case.actuation.feedback.gain);
        if let Some(rule) = gain_refused(case, chi) {
            return bad("gain", chi, rule);
        }
        for (argument, empty) in [
            ("damping", self.damping.is_empty()),
            ("delays_over_t1", self.delays_over_t1.is_empty()),
            ("modes", self.modes.is_empty()),
        ] {
            if empty {
                return Err(MeasureError::NoValues { argument });
            }
        }
        if let Some(&e) = self
            .damping
            .iter()
            .find(|e| !(e.is_finite() && (0.0..=MAX_DAMPING).contains(*e)))
        {
            return bad("damping", e, format!("finite, 0 to {MAX_DAMPING} s"));
        }
        if let Some(&d) = (self.delays_over_t1.iter()).find(|d| !(d.is_finite() && **d > 0.0 && **d <= MAX_TAU_OVER_T1))
        {
            return bad(
                "delays_over_t1",
                d,
                format!("finite, above 0, at most {MAX_TAU_OVER_T1}"),
            );
        }
        if let Some(&m) = self.modes.iter().find(|m| **m == 0) {
            return bad("modes", m as f64, "1 or more (1-based)".into());
        }
        if !(self.duration_s > MIN_DURATION_S && self.duration_s <= MAX_DURATION_S) {
            return bad(
                "duration_s",
                self.duration_s,
                format!("more than {MIN_DURATION_S} s, at most {MAX_DURATION_S} s (simulated time a run)"),
            );
        }
        match crate::run::refuse_under_resolved(&self.runs_case(case)) {
            Ok(()) => Ok(()),
            Err(e) => Err(MeasureError::UnderResolved(e.to_string())),
        }
    }

    /// The case the runs start from: `case` at the spec's gain and duration, straight.
    fn runs_case(&self, case: &Case) -> Case {
        let mut base = case.clone();
        if let Some(chi) = self.gain {
            base.actuation.feedback.gain = chi;
        }
        base.initial.curvature = 0.0;
        base.numerics.duration = self.duration_s;
        base
    }
}

/// One run from a bend shaped like mode `seed`: its time (s), the modal amplitudes of its deformation after
/// every step (sqrt(kg per unit span) m: the modes are mass-normalised), V_par (m/s), its largest tail
/// deflection (m) and the time (s) its tail first deflected more than [`LINEAR_LIMIT_M`] or it failed
/// (infinite if neither), with the failure if any.
#[derive(Debug, Clone)]
pub struct SeededRun {
    pub t: Vec<f64>,
    pub xi: Vec<Vec<f64>>,
    pub v_par: Vec<f64>,
    pub largest_tail_m: f64,
    pub until_s: f64,
    pub failure: Option<String>,
}

/// The deformation of the nodes (x, y, theta) in the frame that best fits them onto the straight body whose
/// nodes lie at `reference` (m, along +x): (dx, dy, dtheta) per node, into `dq`.
fn deformation(x: &[f64], y: &[f64], theta: &[f64], reference: &[f64], dq: &mut DVector<f64>) {
    let n = x.len() as f64;
    let (cx, cy) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let cr = reference.iter().sum::<f64>() / n;
    let (mut s, mut c) = (0.0, 0.0);
    for ((x, y), r) in x.iter().zip(y).zip(reference) {
        let (px, py, rx) = (x - cx, y - cy, r - cr);
        s += rx * py;
        c += rx * px;
    }
    let angle = s.atan2(c);
    let (sa, ca) = angle.sin_cos();
    for i in 0..x.len() {
        let (px, py) = (x[i] - cx, y[i] - cy);
        dq[3 * i] = ca * px + sa * py + cr - reference[i];
        dq[3 * i + 1] = -sa * px + ca * py;
        dq[3 * i + 2] = theta[i] - angle;
    }
}

/// Runs `case` (its `numerics.duration`) from a bend of tail displacement `amplitude` (m) shaped like mode
/// `seed` (1-based) of `model`. A failure of the solver ends the run and is kept in the result: what ran
/// before it is still a measurement.
pub fn run_seeded(case: &Case, model: &LinearModel, seed: usize, amplitude: f64) -> Result<SeededRun, MeasureError> {
    if seed == 0 || seed > model.modes() {
        return Err(MeasureError::Mode {
            mode: seed,
            modes: model.modes(),
        });
    }
    let mut sim = Simulation::new(case)?;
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
    let steps = case.total_steps();
    let mut run = SeededRun {
        t: Vec::with_capacity(steps),
        xi: (0..model.modes()).map(|_| Vec::with_capacity(steps)).collect(),
        v_par: Vec::with_capacity(steps),
        largest_tail_m: 0.0,
        until_s: f64::INFINITY,
        failure: None,
    };
    // The loop's buffers, made once: the nodes, the straight body's, the deformation and its projection.
    let (mut x, mut y, mut th) = (vec![0.0; nn], vec![0.0; nn], vec![0.0; nn]);
    let reference: Vec<f64> = (0..nn)
        .map(|i| case.structure.length * i as f64 / (nn - 1) as f64)
        .collect();
    let (mut bend, mut scratch) = (DVector::zeros(3 * nn), DVector::zeros(3 * nn));
    let mut xi = vec![0.0; model.modes()];
    for _ in 0..steps {
        let obs = match sim.step() {
            Ok(obs) => obs,
            Err(e) => {
                run.until_s = run.until_s.min(run.t.last().copied().unwrap_or(0.0));
                run.failure = Some(e.to_string());
                break;
            }
        };
        let q = &sim.beam().state().q;
        for i in 0..nn {
            (x[i], y[i], th[i]) = (q[3 * i], q[3 * i + 1], q[3 * i + 2]);
        }
        deformation(&x, &y, &th, &reference, &mut bend);
        run.largest_tail_m = run.largest_tail_m.max(bend[3 * (nn - 1) + 1].abs());
        if run.largest_tail_m > LINEAR_LIMIT_M && run.until_s.is_infinite() {
            run.until_s = obs.t;
        }
        model.modal_amplitudes_into(&bend, &mut scratch, &mut xi);
        for (series, a) in run.xi.iter_mut().zip(&xi) {
            series.push(*a);
        }
        run.t.push(obs.t);
        run.v_par.push(obs.v_par);
    }
    Ok(run)
}

/// The successive peaks of |xi| sampled at times `t` (s) in [`from`, `until`] (s), up to the first that
/// falls below [`LEAKAGE_FLOOR`] times the largest before it: (t (s), ln|xi|).
pub fn peaks(t: &[f64], xi: &[f64], from: f64, until: f64) -> Vec<(f64, f64)> {
    let mut largest = f64::NEG_INFINITY;
    (1..xi.len().saturating_sub(1))
        .filter(|&k| t[k] >= from && t[k] <= until && xi[k].abs() >= xi[k - 1].abs() && xi[k].abs() > xi[k + 1].abs())
        .map(|k| (t[k], xi[k].abs().ln()))
        .take_while(|&(_, ln)| {
            largest = largest.max(ln);
            ln >= largest + LEAKAGE_FLOOR.ln()
        })
        .collect()
}

/// Growth rate (1/s): the least-squares slope of ln|xi| at its [`peaks`]; None with fewer than 4.
pub fn peak_growth(t: &[f64], xi: &[f64], from: f64, until: f64) -> Option<f64> {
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

/// The oscillation's frequency (Hz) from its [`peaks`], two per period; None with fewer than 4.
pub fn peak_frequency(t: &[f64], xi: &[f64], from: f64, until: f64) -> Option<f64> {
    let pts = peaks(t, xi, from, until);
    let (first, last) = (pts.first()?, pts.last()?);
    (pts.len() >= 4).then(|| (pts.len() - 1) as f64 / (2.0 * (last.0 - first.0)))
}

/// One exponential of a [`pencil_roots`] fit: its root lambda (1/s) and its amplitude at the start of the
/// interval (the signal's units; for a root off the real axis, that of the real oscillation it makes with
/// its conjugate, 2 |c|).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PencilComponent {
    pub lambda: Complex<f64>,
    pub amplitude: f64,
}

/// The `count` exponentials of a sum sum_k c_k e^(lambda_k t) that best fit `xi`, sampled at times `t` (s,
/// uniform) in [`from`, `until`] (s), one sample every `sample_s` seconds (or fewer, at most
/// [`MAX_PENCIL_SAMPLES`]): the matrix pencil method (Hua & Sarkar 1990: the Hankel matrix of the samples,
/// its `count` leading right singular vectors, the eigenvalues of the shifted pencil), the amplitudes c_k
/// then by least squares. A real oscillation is a conjugate pair, so two beating modes take `count = 4`.
/// Unlike [`peak_growth`], which fits one rate to the peaks, it separates components of near growth and
/// different frequency. With more exponentials than the signal holds, the extra ones fit the noise: those
/// that grow by more than [`MAX_PENCIL_GROWTH`] over the interval, and the real negative or zero
/// eigenvalues (no rate of their own), are left out. Sorted by decreasing amplitude; empty with fewer than
/// 3 `count` samples or a non-finite one.
pub fn pencil_roots(t: &[f64], xi: &[f64], from: f64, until: f64, sample_s: f64, count: usize) -> Vec<PencilComponent> {
    let inside: Vec<(f64, f64)> = (t.iter().zip(xi))
        .filter(|p| *p.0 >= from && *p.0 <= until)
        .map(|(t, x)| (*t, *x))
        .collect();
    let step = match inside.len() {
        0 | 1 => 1.0,
        n => (inside[n - 1].0 - inside[0].0) / (n - 1) as f64,
    };
    let stride = ((sample_s / step).round().max(1.0) as usize).max(inside.len().div_ceil(MAX_PENCIL_SAMPLES));
    let samples: Vec<(f64, f64)> = inside.into_iter().step_by(stride).collect();
    let n = samples.len();
    if count == 0 || n < 3 * count || samples.iter().any(|p| !p.1.is_finite()) {
        return Vec::new();
    }
    let dt = (samples[n - 1].0 - samples[0].0) / (n - 1) as f64;
    // The pencil parameter between n/3 and n/2 is the least sensitive to noise (Hua & Sarkar).
    let l = n / 3;
    let hankel = DMatrix::from_fn(n - l, l + 1, |i, j| samples[i + j].1);
    let svd = hankel.svd(false, true);
    let Some(v_t) = svd.v_t else {
        return Vec::new();
    };
    // The singular values come sorted, largest first: the leading rows of V^T span the signal.
    let v = v_t.rows(0, count).transpose();
    let (v1, v2) = (v.rows(0, l).clone_owned(), v.rows(1, l).clone_owned());
    let Ok(pinv) = v1.pseudo_inverse(1e-12) else {
        return Vec::new();
    };
    let span = (n - 1) as f64;
    let z: Vec<Complex<f64>> = (pinv * v2)
        .complex_eigenvalues()
        .iter()
        .copied()
        .filter(|z| z.is_finite() && !(z.im == 0.0 && z.re <= 0.0) && z.norm().ln() * span <= MAX_PENCIL_GROWTH.ln())
        .collect();
    if z.is_empty() {
        return Vec::new();
    }
    // c from the Vandermonde system sum_k c_k z_k^i = xi_i, i counted from the interval's start; its columns
    // grow by at most MAX_PENCIL_GROWTH, so a threshold relative to the largest singular value is sound.
    let vandermonde = DMatrix::from_fn(n, z.len(), |i, k| z[k].powf(i as f64));
    let y = DVector::from_fn(n, |i, _| Complex::new(samples[i].1, 0.0));
    let svd = vandermonde.svd(true, true);
    let tolerance = 1e-12 * svd.singular_values.max();
    let Ok(c) = svd.solve(&y, tolerance) else {
        return Vec::new();
    };
    let mut components: Vec<PencilComponent> = (z.iter().zip(c.iter()))
        .map(|(z, c)| PencilComponent {
            lambda: z.ln() / dt,
            amplitude: if z.im != 0.0 { 2.0 * c.norm() } else { c.norm() },
        })
        .filter(|c| c.amplitude.is_finite())
        .collect();
    components.sort_by(|a, b| b.amplitude.total_cmp(&a.amplitude));
    components
}

/// Most samples [`pencil_roots`] takes: the SVD of its Hankel matrix grows as the cube of their number.
pub const MAX_PENCIL_SAMPLES: usize = 1000;

/// The largest growth over the fitted interval (a factor) of a component [`pencil_roots`] keeps: beyond it
/// the component is one of the extra exponentials fitting noise, and its Vandermonde column would swamp the
/// others' amplitudes.
pub const MAX_PENCIL_GROWTH: f64 = 1e12;

/// Exponentials of the pencil fit of `--measure`: two beating roots' conjugate pairs and one pair for what
/// leaks from the other modes (`examples/beating_modes.rs` at tau/T1 = 1.4: docs/onset.md).
pub const PENCIL_COMPONENTS: usize = 6;

/// The pencil's sampling interval (s): about 15 samples a period of the default case's mode 3 (6.8 Hz), 8
/// steps of the paper's 1.25 ms.
pub const PENCIL_SAMPLE_S: f64 = 0.01;

/// The two largest oscillating components of `fit` (sorted by decreasing amplitude), as (growth rate 1/s,
/// frequency Hz).
fn leading_pair(fit: &[PencilComponent]) -> [Option<(f64, f64)>; 2] {
    let mut upper = (fit.iter())
        .filter(|c| c.lambda.im > 0.0)
        .map(|c| (c.lambda.re, c.lambda.im / (2.0 * PI)));
    [upper.next(), upper.next()]
}

/// A mode's stiffness over inertia delta' = (2 pi f)^2 + sigma^2 (s^-2) that rings at `f` (Hz) decaying at
/// `sigma` (1/s): the oscillator lambda^2 - 2 sigma lambda + delta' has the roots sigma +- 2 pi i f.
pub fn loaded_stiffness(f: f64, sigma: f64) -> f64 {
    (2.0 * PI * f).powi(2) + sigma * sigma
}

/// Mode `n`'s (0-based) rightmost root of `sys` with the fluid loading a free-decay run measured: decay rate
/// `sigma` (1/s, negative when it decays) and frequency `f` (Hz) fix the mode's stiffness over inertia
/// delta' = (2 pi f)^2 + sigma^2 and its damping -2 sigma; the feedback over inertia scales as
/// delta' / delta, the fluid at rest taken to add inertia and damping only.
pub fn calibrated_root(sys: &ModalDde, n: usize, f: f64, sigma: f64) -> Option<Complex<f64>> {
    let delta = loaded_stiffness(f, sigma);
    let b = sys.feedback[(n, n)] * delta / sys.stiffness[(n, n)];
    scalar_roots(delta, -2.0 * sigma, b, sys.tau).first().copied()
}

/// How far (relative) a free decay's fitted frequency may lie from the model's and still be the mode's:
/// the solver's modes 1 and 2 ring 3-5% above the model (docs/onset.md); a fit further off is of what leaks
/// from the other modes once the mode itself has decayed (the default case's mode 3 at eta = 0.01 s, decaying
/// at 9 1/s, fitted 1.99 Hz against 6.62 from 1 s on).
pub const FREE_DECAY_FREQUENCY_TOLERANCE: f64 = 0.25;

/// The free decay of mode `seed` (1-based) in `run` (a run without the feedback at damping `eta`, s): its
/// rate and frequency fitted to the peaks after 1 s or two of the model's periods, whichever is sooner,
/// beside `model`'s root of the mode at gain 0; not fitted (None) where the fitted frequency is more than
/// [`FREE_DECAY_FREQUENCY_TOLERANCE`] from the model's.
pub fn free_decay(run: &SeededRun, model: &LinearModel, eta: f64, seed: usize) -> Result<Passive, OnsetError> {
    let xi = &run.xi[seed - 1];
    let free = model.system(eta, 0.0, 0.0).rightmost_per_mode()?;
    let predicted = free[seed - 1].map(|r| (r.growth_rate(), r.frequency_hz()));
    let from = predicted.map_or(1.0, |(_, f)| (2.0 / f).min(1.0));
    let frequency = peak_frequency(&run.t, xi, from, run.until_s);
    let the_modes = match (frequency, predicted) {
        (Some(f), Some((_, model_f))) => (f / model_f - 1.0).abs() <= FREE_DECAY_FREQUENCY_TOLERANCE,
        _ => true,
    };
    Ok(Passive {
        eta,
        mode: seed,
        growth_rate_per_s: peak_growth(&run.t, xi, from, run.until_s).filter(|_| the_modes),
        frequency_hz: frequency.filter(|_| the_modes),
        predicted,
    })
}

/// A seeded mode's free decay in the solver (no feedback).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Passive {
    /// Kelvin–Voigt coefficient of the run (s).
    pub eta: f64,
    /// The seeded mode, 1-based.
    pub mode: usize,
    /// Measured decay rate (1/s; negative when it decays), if fitted.
    pub growth_rate_per_s: Option<f64>,
    /// Measured frequency (Hz), if fitted.
    pub frequency_hz: Option<f64>,
    /// The linear model's decay rate and frequency of that mode at gain 0 (1/s, Hz).
    pub predicted: Option<(f64, f64)>,
}

/// One mode of one run with the feedback, beside the predictions.
#[derive(Debug, Clone, PartialEq)]
pub struct MeasuredRow {
    pub eta: f64,
    pub tau_over_t1: f64,
    pub tau_steps: usize,
    /// The mode the bend was shaped like, 1-based.
    pub seeded_mode: usize,
    /// The mode of this row, 1-based.
    pub mode: usize,
    /// Growth rate fitted to the run (1/s).
    pub measured_per_s: Option<f64>,
    /// The linear model's rightmost root of this mode, at rest (1/s).
    pub predicted_per_s: Option<f64>,
    /// Mean V_par after max(1 s, 2 tau) (m/s).
    pub mean_v_par: f64,
    /// With the wake's share about straight swimming at `mean_v_par` when that exceeds 0.01 m/s (1/s).
    pub predicted_wake_per_s: Option<f64>,
    /// Largest tail deflection of the run (m).
    pub largest_tail_m: f64,
    /// Time of the last peak fitted (s).
    pub fitted_until_s: Option<f64>,
    pub measured_hz: Option<f64>,
    pub predicted_hz: Option<f64>,
    /// Calibrated growth rate and frequency (1/s, Hz): the seeded mode's row only.
    pub calibrated: Option<(f64, f64)>,
    /// The two largest oscillating components of the seeded mode's amplitude fitted together by the matrix
    /// pencil ([`pencil_roots`], [`PENCIL_COMPONENTS`] exponentials from max(1 s, 2 tau) until the tail
    /// leaves the linear range, [`LINEAR_LIMIT_M`]; the peak fit stops earlier where the peaks reach the
    /// leakage floor): growth rate (1/s) and frequency (Hz) each, by decreasing amplitude at the interval's
    /// start; the seeded mode's row only. Where two roots of nearly one growth beat, these are both and the
    /// peak fit is neither.
    pub pencil: [Option<(f64, f64)>; 2],
    /// Why the run stopped early, if it failed.
    pub failure: Option<String>,
}

/// The whole measurement: the free decays (with `calibrate`) and the rows of the runs with the feedback.
#[derive(Debug, Clone, PartialEq)]
pub struct Measurement {
    pub passive: Vec<Passive>,
    pub rows: Vec<MeasuredRow>,
}

impl Measurement {
    /// measure.csv: one row per run with the feedback and mode, header
    /// `eta,tau_over_t1,tau_steps,seeded_mode,mode,measured_per_s,predicted_per_s,mean_v_par,predicted_wake_per_s,largest_tail_m,fitted_until_s,measured_hz,predicted_hz,calibrated_per_s,calibrated_hz,pencil_per_s,pencil_hz,pencil2_per_s,pencil2_hz,failure`
    /// (empty where not fitted or not calibrated).
    pub fn csv(&self) -> String {
        let f = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v:.6}"));
        let mut text = String::from(
            "eta,tau_over_t1,tau_steps,seeded_mode,mode,measured_per_s,predicted_per_s,mean_v_par,\
             predicted_wake_per_s,largest_tail_m,fitted_until_s,measured_hz,predicted_hz,calibrated_per_s,\
             calibrated_hz,pencil_per_s,pencil_hz,pencil2_per_s,pencil2_hz,failure\n",
        );
        for r in &self.rows {
            text.push_str(&format!(
                "{},{:.6},{},{},{},{},{},{:.6},{},{:.6e},{},{},{},{},{},{},{},{},{},\"{}\"\n",
                r.eta,
                r.tau_over_t1,
                r.tau_steps,
                r.seeded_mode,
                r.mode,
                f(r.measured_per_s),
                f(r.predicted_per_s),
                r.mean_v_par,
                f(r.predicted_wake_per_s),
                r.largest_tail_m,
                f(r.fitted_until_s),
                f(r.measured_hz),
                f(r.predicted_hz),
                f(r.calibrated.map(|c| c.0)),
                f(r.calibrated.map(|c| c.1)),
                f(r.pencil[0].map(|c| c.0)),
                f(r.pencil[0].map(|c| c.1)),
                f(r.pencil[1].map(|c| c.0)),
                f(r.pencil[1].map(|c| c.1)),
                r.failure.as_deref().unwrap_or("").replace('"', "'"),
            ));
        }
        text
    }

    /// passive.csv: [`passive_csv`] of the free decays.
    pub fn passive_csv(&self) -> String {
        passive_csv(&self.passive)
    }
}

/// One row per free decay, header `eta,mode,growth_per_s,frequency_hz,predicted_per_s,predicted_hz` (empty
/// where not fitted).
pub fn passive_csv(passive: &[Passive]) -> String {
    let f = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v:.6}"));
    let mut text = String::from("eta,mode,growth_per_s,frequency_hz,predicted_per_s,predicted_hz\n");
    for p in passive {
        text.push_str(&format!(
            "{},{},{},{},{},{}\n",
            p.eta,
            p.mode,
            f(p.growth_rate_per_s),
            f(p.frequency_hz),
            f(p.predicted.map(|p| p.0)),
            f(p.predicted.map(|p| p.1)),
        ));
    }
    text
}

/// Runs every (eta, seeded mode, delay) of `spec` on `case` (at the spec's gain, or the case's; the case's
/// time step, which rounds the delays), the free decays first when calibrating, in parallel over rayon's pool, and fits them.
pub fn measure(case: &Case, spec: &MeasureSpec) -> Result<Measurement, MeasureError> {
    spec.check(case)?;
    let f1 = case.analysis.first_natural_frequency;
    let dt = case.numerics.dt;
    // One model per damping: its modes do not depend on eta, but each run's case does.
    let mut jobs = Vec::new();
    for &eta in &spec.damping {
        for &seed in &spec.modes {
            if spec.calibrate {
                jobs.push((eta, seed, None));
            }
            for &d in &spec.delays_over_t1 {
                jobs.push((eta, seed, Some(delay_steps_of(d, f1, dt))));
            }
        }
    }
    let base = spec.runs_case(case);
    // The rows carry at least three modes (the seeded one and those it leaks into), or all a coarse case has.
    let seeded = spec.modes.iter().copied().max().unwrap_or(1);
    let model = match LinearModel::from_case(&base, seeded.max(3)) {
        Err(OnsetError::Modes { available, .. }) if available >= seeded => LinearModel::from_case(&base, available)?,
        built => built?,
    };
    let runs: Vec<Result<SeededRun, MeasureError>> = jobs
        .par_iter()
        .map(|&(eta, seed, steps)| {
            let mut c = base.clone();
            c.structure.damping = eta;
            match steps {
                Some(s) => c.actuation.feedback.delay = s as f64 * dt,
                None => c.actuation.feedback.gain = 0.0,
            }
            run_seeded(&c, &model, seed, AMPLITUDE_M)
        })
        .collect();
    let mut passive = Vec::new();
    let mut rows = Vec::new();
    let chi = base.actuation.feedback.gain;
    for ((eta, seed, steps), run) in jobs.iter().copied().zip(runs) {
        let run = run?;
        let Some(steps) = steps else {
            passive.push(free_decay(&run, &model, eta, seed)?);
            continue;
        };
        let tau = steps as f64 * dt;
        let from = 1f64.max(2.0 * tau);
        let window: Vec<f64> = run
            .t
            .iter()
            .zip(&run.v_par)
            .filter(|p| *p.0 >= from)
            .map(|p| *p.1)
            .collect();
        let mean_v = window.iter().sum::<f64>() / window.len().max(1) as f64;
        let sys = model.system(eta, chi, tau);
        let dry = sys.rightmost_per_mode()?;
        let wet = (mean_v > WAKE_SPEED)
            .then(|| rightmost_with_wake(&sys, &model.wake_table(&base, mean_v, WAKE_PANELS), &dry));
        let free = passive
            .iter()
            .find(|p| p.eta == eta && p.mode == seed)
            .and_then(|p| p.growth_rate_per_s.zip(p.frequency_hz));
        let calibrated = free
            .and_then(|(sigma, f)| calibrated_root(&sys, seed - 1, f, sigma))
            .map(|r| (r.re, r.im / (2.0 * PI)));
        for n in 0..model.modes() {
            let xi = &run.xi[n];
            rows.push(MeasuredRow {
                eta,
                tau_over_t1: tau * f1,
                tau_steps: steps,
                seeded_mode: seed,
                mode: n + 1,
                measured_per_s: peak_growth(&run.t, xi, from, run.until_s),
                predicted_per_s: dry[n].map(|r| r.growth_rate()),
                mean_v_par: mean_v,
                predicted_wake_per_s: wet.as_ref().map_or(dry[n], |w| w[n]).map(|r| r.growth_rate()),
                largest_tail_m: run.largest_tail_m,
                fitted_until_s: peaks(&run.t, xi, from, run.until_s).last().map(|p| p.0),
                measured_hz: peak_frequency(&run.t, xi, from, run.until_s),
                predicted_hz: dry[n].map(|r| r.frequency_hz()),
                calibrated: (n + 1 == seed).then_some(calibrated).flatten(),
                pencil: match n + 1 == seed {
                    true => leading_pair(&pencil_roots(
                        &run.t,
                        xi,
                        from,
                        run.until_s,
                        PENCIL_SAMPLE_S,
                        PENCIL_COMPONENTS,
                    )),
                    false => [None, None],
                },
                failure: run.failure.clone(),
            });
        }
    }
    Ok(Measurement { passive, rows })
}
