//! The onset chart: the rightmost characteristic root of each mode over a grid of Kelvin–Voigt damping eta,
//! gain chi and delay tau/T1, and the windows of tau/T1 it implies.
//!
//! Each grid delay is rounded to whole time steps exactly as a sweep's `actuation.feedback.delay_over_t1`
//! is ([`delay_steps_of`]: steps = round(tau/T1 / (F1 dt))), and the roots are those of that rounded delay.

use super::wake::{WakeTable, rightmost_with_wake};
use super::{LinearModel, OnsetError, Root};
use rayon::prelude::*;

/// What to compute.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct OnsetSpec {
    /// Kelvin–Voigt coefficients eta (s, >= 0).
    pub damping: Vec<f64>,
    /// Feedback gains chi (the case's units, N m^2 per unit span).
    pub gain: Vec<f64>,
    /// Delays tau/T1 (>= 0), ascending.
    pub tau_over_t1: Vec<f64>,
    /// The time step the delay is rounded to (s).
    pub dt: f64,
    /// F1 = 1/T1 (Hz), the case's `analysis.first_natural_frequency`.
    pub first_natural_frequency: f64,
    /// The swimming speed U of the wake's share (m/s, >= 0; 0: at rest, where the share is zero).
    pub speed: f64,
}

/// One (eta, chi, tau) point and one mode.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct OnsetRow {
    /// eta (s).
    pub eta: f64,
    /// chi.
    pub chi: f64,
    /// The grid's tau/T1.
    pub tau_over_t1: f64,
    /// The delay in whole steps.
    pub tau_steps: usize,
    /// The delay (s) = tau_steps dt.
    pub tau_s: f64,
    /// Mode number (1-based).
    pub mode: usize,
    /// Re lambda of the mode's rightmost root (s^-1); NaN where none was found.
    pub growth_rate_per_s: f64,
    /// Im lambda / (2 pi) of that root (Hz).
    pub frequency_hz: f64,
    /// Re lambda of the same root with the wake's share at the spec's speed (s^-1; at U = 0 the same as
    /// without); NaN where the p-k iteration did not settle.
    pub growth_rate_wake_per_s: f64,
    /// Its frequency (Hz).
    pub frequency_wake_hz: f64,
}

/// What a window is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum WindowKind {
    /// The mode's growth rate is positive.
    Unstable,
    /// The mode grows, and faster than every other mode.
    Leading,
    /// [`WindowKind::Unstable`] with the wake's share.
    UnstableWithWake,
    /// [`WindowKind::Leading`] with the wake's share.
    LeadingWithWake,
}

impl WindowKind {
    /// The name in windows.csv.
    pub fn name(self) -> &'static str {
        match self {
            WindowKind::Unstable => "unstable",
            WindowKind::Leading => "leading",
            WindowKind::UnstableWithWake => "unstable_wake",
            WindowKind::LeadingWithWake => "leading_wake",
        }
    }
}

/// A tau/T1 interval of one (eta, chi).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Window {
    /// eta (s).
    pub eta: f64,
    /// chi.
    pub chi: f64,
    /// Which kind.
    pub kind: WindowKind,
    /// Mode number (1-based).
    pub mode: usize,
    /// Start of the interval (tau/T1): the zero of the indicator linearly interpolated between grid
    /// delays, or the first grid delay when the interval starts there.
    pub from_tau_over_t1: f64,
    /// End of the interval, likewise.
    pub to_tau_over_t1: f64,
    /// Largest growth rate of the mode inside (s^-1).
    pub peak_growth_rate_per_s: f64,
    /// tau/T1 of that largest growth rate (a grid delay).
    pub peak_at_tau_over_t1: f64,
}

/// The chart: rows by (eta, chi) in spec order, then by delay, then by mode; and the windows.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct OnsetChart {
    /// What was computed.
    pub spec: OnsetSpec,
    /// Every point and mode.
    pub rows: Vec<OnsetRow>,
    /// The windows, by (eta, chi), kind, mode, position.
    pub windows: Vec<Window>,
}

/// The number of time steps of `dt` (s) closest to the delay tau/T1 = `tau_over_t1`, T1 = 1/`f1` (Hz), as a
/// sweep snaps `actuation.feedback.delay_over_t1`.
pub fn delay_steps_of(tau_over_t1: f64, f1: f64, dt: f64) -> usize {
    (tau_over_t1 / f1 / dt).round() as usize
}

/// Largest delay charted (tau/T1): the root search seeds about 1.5 reach tau / pi points per mode and delay
/// (reach the mode's frequency scale, [`super::roots`]), so its cost grows with the delay; the paper's
/// figures end at 3.
pub const MAX_TAU_OVER_T1: f64 = 100.0;

/// Largest Kelvin–Voigt coefficient charted (s), 200 times the paper's 0.005 s: the mode's damping eta
/// omega^2 widens the root search as the delay does.
pub const MAX_DAMPING: f64 = 1.0;

/// Most (damping, gain, delay) points of one chart: about 0.2 s of CPU per 300 points at 4 modes, so a
/// chart at the limit takes some 10 CPU minutes.
pub const MAX_POINTS: usize = 1_000_000;

impl OnsetSpec {
    /// Checks every value; the error names the first bad one.
    pub fn validate(&self) -> Result<(), OnsetError> {
        let bad = |argument, what, value, rule: String| {
            Err(OnsetError::Parameter {
                argument,
                what,
                value,
                rule,
            })
        };
        for (what, values) in [
            ("damping eta (s)", &self.damping),
            ("gain chi", &self.gain),
            ("delay tau/T1", &self.tau_over_t1),
        ] {
            if values.is_empty() {
                return Err(OnsetError::NoValues { what });
            }
        }
        let points = self.damping.len() * self.gain.len() * self.tau_over_t1.len();
        if points > MAX_POINTS {
            return Err(OnsetError::TooManyPoints { points });
        }
        for &e in &self.damping {
            if !(e.is_finite() && (0.0..=MAX_DAMPING).contains(&e)) {
                return bad("damping", "damping eta (s)", e, format!("finite, 0 to {MAX_DAMPING}"));
            }
        }
        for &c in &self.gain {
            if !c.is_finite() {
                return bad("gain", "gain chi (N m^2)", c, "finite".into());
            }
        }
        for (i, &t) in self.tau_over_t1.iter().enumerate() {
            if !(t.is_finite() && (0.0..=MAX_TAU_OVER_T1).contains(&t)) {
                return bad("tau_over_t1", "tau/T1", t, format!("finite, 0 to {MAX_TAU_OVER_T1}"));
            }
            if i > 0 && t <= self.tau_over_t1[i - 1] {
                return bad("tau_over_t1", "tau/T1", t, "strictly ascending".into());
            }
        }
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return bad("dt", "dt (s)", self.dt, "finite and > 0".into());
        }
        if !(self.speed.is_finite() && self.speed >= 0.0) {
            return bad("speed", "speed (m/s)", self.speed, "finite and >= 0".into());
        }
        if !(self.first_natural_frequency.is_finite() && self.first_natural_frequency > 0.0) {
            return bad(
                "first_natural_frequency",
                "first_natural_frequency (Hz)",
                self.first_natural_frequency,
                "finite and > 0".into(),
            );
        }
        Ok(())
    }
}

impl OnsetChart {
    /// Computes the chart of `model` (one thread per core through rayon). `wake` is the wake's share at
    /// `spec.speed` ([`LinearModel::wake_table`]); without it (it must be None only at speed 0, where the
    /// share is zero) the wake columns repeat the others.
    pub fn compute(model: &LinearModel, spec: &OnsetSpec, wake: Option<&WakeTable>) -> Result<OnsetChart, OnsetError> {
        spec.validate()?;
        if wake.is_none() && spec.speed != 0.0 {
            return Err(OnsetError::Parameter {
                argument: "speed",
                what: "speed (m/s)",
                value: spec.speed,
                rule: "0 without the wake's table".into(),
            });
        }
        let m = model.modes();
        let mut rows = Vec::new();
        let mut windows = Vec::new();
        for &eta in &spec.damping {
            for &chi in &spec.gain {
                type Roots = Vec<Option<Root>>;
                let points: Vec<(Roots, Roots)> = spec
                    .tau_over_t1
                    .par_iter()
                    .map(|&t| {
                        let steps = delay_steps_of(t, spec.first_natural_frequency, spec.dt);
                        let sys = model.system(eta, chi, steps as f64 * spec.dt);
                        let dry = sys.rightmost_per_mode()?;
                        let wet = wake.map_or_else(|| dry.clone(), |w| rightmost_with_wake(&sys, w, &dry));
                        Ok((dry, wet))
                    })
                    .collect::<Result<_, OnsetError>>()?;
                let growth = |wet: bool| -> Vec<Vec<f64>> {
                    (0..m)
                        .map(|n| {
                            points
                                .iter()
                                .map(|p| if wet { &p.1 } else { &p.0 }[n].map_or(f64::NAN, |r| r.growth_rate()))
                                .collect()
                        })
                        .collect()
                };
                let (dry, wet) = (growth(false), growth(true));
                for (k, &t) in spec.tau_over_t1.iter().enumerate() {
                    let steps = delay_steps_of(t, spec.first_natural_frequency, spec.dt);
                    for (n, (r, w)) in points[k].0.iter().zip(&points[k].1).enumerate() {
                        rows.push(OnsetRow {
                            eta,
                            chi,
                            tau_over_t1: t,
                            tau_steps: steps,
                            tau_s: steps as f64 * spec.dt,
                            mode: n + 1,
                            growth_rate_per_s: r.map_or(f64::NAN, |r| r.growth_rate()),
                            frequency_hz: r.map_or(f64::NAN, |r| r.frequency_hz()),
                            growth_rate_wake_per_s: w.map_or(f64::NAN, |r| r.growth_rate()),
                            frequency_wake_hz: w.map_or(f64::NAN, |r| r.frequency_hz()),
                        });
                    }
                }
                for (growth, unstable, leading) in [
                    (&dry, WindowKind::Unstable, WindowKind::Leading),
                    (&wet, WindowKind::UnstableWithWake, WindowKind::LeadingWithWake),
                ] {
                    let mut add = |kind, n: usize, indicator: &[f64]| {
                        let found = intervals(&spec.tau_over_t1, indicator, &growth[n]);
                        windows.extend(found.into_iter().map(|(from, to, peak, at)| Window {
                            eta,
                            chi,
                            kind,
                            mode: n + 1,
                            from_tau_over_t1: from,
                            to_tau_over_t1: to,
                            peak_growth_rate_per_s: peak,
                            peak_at_tau_over_t1: at,
                        }));
                    };
                    for (n, g) in growth.iter().enumerate() {
                        add(unstable, n, g);
                    }
                    for (n, g) in growth.iter().enumerate() {
                        // Positive where mode n grows and outgrows every other mode.
                        let lead: Vec<f64> = (0..spec.tau_over_t1.len())
                            .map(|k| {
                                let others = (0..m)
                                    .filter(|&o| o != n)
                                    .map(|o| growth[o][k])
                                    .fold(f64::NEG_INFINITY, f64::max);
                                g[k].min(g[k] - others)
                            })
                            .collect();
                        add(leading, n, &lead);
                    }
                }
            }
        }
        Ok(OnsetChart {
            spec: spec.clone(),
            rows,
            windows,
        })
    }

    /// The growth rates of one (eta, chi) and mode (1-based) along the delays, or None if not computed.
    pub fn curve(&self, eta: f64, chi: f64, mode: usize) -> Option<Vec<(f64, f64)>> {
        let pts: Vec<(f64, f64)> = self
            .rows
            .iter()
            .filter(|r| r.eta == eta && r.chi == chi && r.mode == mode)
            .map(|r| (r.tau_over_t1, r.growth_rate_per_s))
            .collect();
        (!pts.is_empty()).then_some(pts)
    }

    /// onset.csv: header
    /// `eta,chi,tau_over_t1,tau_steps,tau_s,mode,growth_rate_per_s,frequency_hz,growth_rate_wake_per_s,frequency_wake_hz`.
    pub fn csv(&self) -> String {
        let mut s = String::from(
            "eta,chi,tau_over_t1,tau_steps,tau_s,mode,growth_rate_per_s,frequency_hz,growth_rate_wake_per_s,\
             frequency_wake_hz\n",
        );
        for r in &self.rows {
            s.push_str(&format!(
                "{},{},{},{},{},{},{},{},{},{}\n",
                r.eta,
                r.chi,
                r.tau_over_t1,
                r.tau_steps,
                r.tau_s,
                r.mode,
                num(r.growth_rate_per_s),
                num(r.frequency_hz),
                num(r.growth_rate_wake_per_s),
                num(r.frequency_wake_hz)
            ));
        }
        s
    }

    /// windows.csv (kind: unstable, leading, unstable_wake, leading_wake): header
    /// `eta,chi,kind,mode,from_tau_over_t1,to_tau_over_t1,peak_growth_rate_per_s,peak_at_tau_over_t1`.
    pub fn windows_csv(&self) -> String {
        let mut s = String::from(
            "eta,chi,kind,mode,from_tau_over_t1,to_tau_over_t1,peak_growth_rate_per_s,peak_at_tau_over_t1\n",
        );
        for w in &self.windows {
            let kind = w.kind.name();
            s.push_str(&format!(
                "{},{},{kind},{},{:.4},{:.4},{:.6},{}\n",
                w.eta,
                w.chi,
                w.mode,
                w.from_tau_over_t1,
                w.to_tau_over_t1,
                w.peak_growth_rate_per_s,
                w.peak_at_tau_over_t1
            ));
        }
        s
    }
}

/// A float for a CSV field; empty for NaN.
fn num(x: f64) -> String {
    if x.is_nan() { String::new() } else { format!("{x}") }
}

/// The intervals of `x` where `indicator` > 0, ends by linear interpolation of its zero between grid points,
/// each with the largest `value` inside and where it is.
fn intervals(x: &[f64], indicator: &[f64], value: &[f64]) -> Vec<(f64, f64, f64, f64)> {
    let mut out = Vec::new();
    let mut start: Option<(usize, f64)> = None;
    let zero = |k: usize| {
        let (a, b) = (indicator[k - 1], indicator[k]);
        x[k - 1] + (x[k] - x[k - 1]) * a / (a - b)
    };
    let inside = |k: usize| indicator[k] > 0.0;
    let close = |from: (usize, f64), last: usize, to: f64, out: &mut Vec<_>| {
        let (mut peak, mut at) = (f64::NEG_INFINITY, x[from.0]);
        for k in from.0..=last {
            if value[k] > peak {
                peak = value[k];
                at = x[k];
            }
        }
        out.push((from.1, to, peak, at));
    };
    for k in 0..x.len() {
        match (start, inside(k)) {
            (None, true) => {
                let from = if k == 0 || indicator[k - 1].is_nan() {
                    x[k]
                } else {
                    zero(k)
                };
                start = Some((k, from));
            }
            (Some(s), false) => {
                let to = if indicator[k].is_nan() { x[k - 1] } else { zero(k) };
                close(s, k - 1, to, &mut out);
                start = None;
            }
            _ => {}
        }
    }
    if let Some(s) = start {
        close(s, x.len() - 1, x[x.len() - 1], &mut out);
    }
    out
}
