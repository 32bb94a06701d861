//! What a run's end is: terminal by the stopping rule (quasi-steady or at rest), or, for a run the
//! duration cut, which of the ways of not having settled it shows, with the evidence from its last two
//! analysis windows ([`EndState`], [`classify_end`]). The swept figures put it in `labels.csv`
//! (`end_state` and the evidence columns) and mark the points that are not terminal.
//!
//! For a run the duration ended, the tests come in this order, the first that holds naming the state:
//! 0. **Quasi-steady** after all: the rule's own tests hold over the last two windows (a run of the duration
//!    rule that settled, or one cut between two checks).
//! 1. **Unstable, not yet grown**: the straight body's linear growth rate is positive and the tail still
//!    moves less than the at-rest limit: the wait the growth needs from the last window's tail amplitude
//!    to [`GROWN_TAIL_OVER_L`] L at that rate is the evidence.
//! 2. **Mode switch**: the last window's dominant frequency lies in another mode's band than the window
//!    before's (bands as in [`super::labels::mode_of`]).
//! 3. **Modulated**: the last window's tail spectrum has a second line at least [`SECOND_LINE`] times the
//!    main one's height that is not a harmonic of it: the two frequencies and their ratio.
//! 4. **Settling**: the two windows beat at one frequency and amplitude (within the rule's tolerance) but
//!    V-bar's trend still projects more change than the tolerance to twice the elapsed time: the trend and,
//!    where the trend over the last window is smaller than over the one before, the time at which an
//!    exponential approach with that ratio would satisfy the rule.
//! 5. **Irregular**: none of these, and the two windows do not agree: no repeatable window.

use super::labels::mode_of;
use super::spectrum::Spectrum;
use super::stopping::{MIN_PERIODS, projected_drift, rms, trend, windows_agree};
use super::summarise_window;
use serde::{Deserialize, Serialize};

/// The tail amplitude over the body length at which a growing straight body counts as grown into a beat
/// (dimensionless): ten times the default at-rest limit, about a tenth of the feedback swimmers' tail
/// amplitudes. A choice, stated with the wait it gives.
pub const GROWN_TAIL_OVER_L: f64 = 0.01;

/// Height of a second spectral line, relative to the main one, from which a window counts as modulated
/// (dimensionless).
pub const SECOND_LINE: f64 = 0.25;

/// Relative distance of a line from a whole multiple of the main frequency within which it counts as a
/// harmonic rather than a second frequency (dimensionless).
const HARMONIC_SLACK: f64 = 0.03;

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum EndState {
    /// The quasi-steady rule ended it: terminal.
    QuasiSteady,
    /// The at-rest rule ended it (a straight body the linear analysis finds stable): terminal.
    AtRest,
    /// A linearly unstable straight body still too small to see.
    UnstableNotGrown,
    /// Changing from one mode to another.
    ModeSwitch,
    /// Two frequencies that are not harmonics of each other.
    Modulated,
    /// One beat, V-bar still drifting.
    Settling,
    /// No repeatable window.
    Irregular,
}

impl EndState {
    /// Whether the run reached its terminal state.
    pub fn is_terminal(self) -> bool {
        matches!(self, EndState::QuasiSteady | EndState::AtRest)
    }

    /// The name `labels.csv` writes.
    pub fn name(self) -> &'static str {
        match self {
            EndState::QuasiSteady => "quasi-steady",
            EndState::AtRest => "at-rest",
            EndState::UnstableNotGrown => "unstable-not-grown",
            EndState::ModeSwitch => "mode-switch",
            EndState::Modulated => "modulated",
            EndState::Settling => "settling",
            EndState::Irregular => "irregular",
        }
    }
}

/// A run's end and its evidence.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EndReport {
    /// Which end.
    pub state: EndState,
    /// V-bar's trend over the last two windows over V-bar (1/s; [`trend`]): `None` for a run without two
    /// windows or without a mean speed.
    pub trend_per_s: Option<f64>,
    /// The change of V-bar projected to twice the elapsed time over the RMS of V_par ([`projected_drift`]).
    pub projected_drift: Option<f64>,
    /// Settling: when (s of simulated time) an exponential approach with the ratio of the two windows' trends
    /// would first satisfy the rule; `None` where the trend is not falling.
    pub settles_at_s: Option<f64>,
    /// Unstable, not yet grown: the time (s) the linear growth needs from the last window's tail amplitude
    /// to [`GROWN_TAIL_OVER_L`] L.
    pub growth_wait_s: Option<f64>,
    /// Modulated: the second line's frequency (Hz) and its ratio to the main one.
    pub second_frequency_hz: Option<f64>,
    /// Modulated: second frequency over the main one.
    pub frequency_ratio: Option<f64>,
}

impl EndReport {
    fn of(state: EndState) -> EndReport {
        EndReport {
            state,
            trend_per_s: None,
            projected_drift: None,
            settles_at_s: None,
            growth_wait_s: None,
            second_frequency_hz: None,
            frequency_ratio: None,
        }
    }
}

/// What [`classify_end`] needs of a run besides its samples.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EndContext<'a> {
    /// The stopping rule's verdict, `summary.json`'s `stop_reason`: "quasi-steady", "at-rest" or
    /// "duration".
    pub stop_reason: &'a str,
    /// Samples in an analysis window.
    pub window: usize,
    /// The rule's tolerance (`numerics.steady_tolerance`, dimensionless).
    pub tolerance: f64,
    /// The straight body's linear growth rate (1/s), if known.
    pub linear_growth: Option<f64>,
    /// The at-rest limit of the tail's displacement (m): `numerics.rest_tolerance` L.
    pub rest_tail: f64,
    /// The body length L (m).
    pub length: f64,
    /// The body's increasing fluid-loaded natural frequencies (Hz).
    pub natural_hz: &'a [f64],
}

/// The end of a run from its samples of V_par (m/s) and of the tail's lateral displacement (m), spaced `dt`
/// (s), the last one at `elapsed` s (module docs).
pub fn classify_end(v_par: &[f64], tail: &[f64], dt: f64, elapsed: f64, context: &EndContext) -> EndReport {
    let w = context.window;
    let n = v_par.len().min(tail.len());
    let mut report = match context.stop_reason {
        "quasi-steady" => EndReport::of(EndState::QuasiSteady),
        "at-rest" => EndReport::of(EndState::AtRest),
        _ => EndReport::of(EndState::Irregular),
    };
    if w < 4 || n < 2 * w {
        return report;
    }
    let (v, y) = (&v_par[n - 2 * w..n], &tail[n - 2 * w..n]);
    let previous = summarise_window(&v[..w], &y[..w], dt);
    let last = summarise_window(&v[w..], &y[w..], dt);
    // V-bar over both windows: their mean (no spectrum of the pair is needed).
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    let slope = trend(v, dt, last.frequency_hz);
    report.trend_per_s = (mean != 0.0).then(|| slope / mean);
    let drift = projected_drift(v, dt, last.frequency_hz, elapsed);
    report.projected_drift = drift.is_finite().then_some(drift);
    if report.state.is_terminal() {
        return report;
    }
    if windows_agree(&v[..w], &y[..w], &v[w..], &y[w..], dt, context.tolerance) && drift <= context.tolerance {
        // Cut by the duration (or run by the duration rule) where the rule would have stopped it.
        report.state = EndState::QuasiSteady;
        return report;
    }
    if let Some(g) = context.linear_growth.filter(|&g| g > 0.0)
        && last.tail_amplitude_m <= context.rest_tail
    {
        report.state = EndState::UnstableNotGrown;
        let grown = GROWN_TAIL_OVER_L * context.length;
        report.growth_wait_s = (last.tail_amplitude_m > 0.0).then(|| (grown / last.tail_amplitude_m).ln().max(0.0) / g);
        return report;
    }
    let mode = |f: f64| mode_of(f, context.natural_hz);
    if mode(last.frequency_hz).is_some() && mode(last.frequency_hz) != mode(previous.frequency_hz) {
        report.state = EndState::ModeSwitch;
        return report;
    }
    if let Some(second) = second_line(&y[w..], dt, last.frequency_hz) {
        report.state = EndState::Modulated;
        report.second_frequency_hz = Some(second);
        report.frequency_ratio = Some(second / last.frequency_hz);
        return report;
    }
    let (fp, fl) = (previous.frequency_hz, last.frequency_hz);
    let (ap, al) = (previous.tail_amplitude_m, last.tail_amplitude_m);
    let periods = |f: f64| f * w as f64 * dt >= MIN_PERIODS;
    let close = |a: f64, b: f64| a.max(b) > 0.0 && (a - b).abs() <= context.tolerance * a.max(b);
    if periods(fp) && periods(fl) && close(fp, fl) && close(ap, al) {
        report.state = EndState::Settling;
        report.settles_at_s = settles_at(v, dt, fl, elapsed, context.tolerance);
    }
    report
}

/// The frequency (Hz) of the highest local maximum of the tail's spectrum over `tail` (samples spaced `dt`
/// s) that is at least [`SECOND_LINE`] of the main line at `main_hz` and is neither it nor one of its whole
/// multiples (within [`HARMONIC_SLACK`]); `None` without one.
fn second_line(tail: &[f64], dt: f64, main_hz: f64) -> Option<f64> {
    if main_hz.is_nan() || main_hz <= 0.0 {
        return None;
    }
    let s = Spectrum::of(tail, dt);
    let a = &s.amplitude;
    let df = s.frequency.get(1).copied()?;
    let main = a
        .iter()
        .zip(&s.frequency)
        .filter(|(_, f)| (**f - main_hz).abs() <= 1.5 * df)
        .map(|(a, _)| *a)
        .fold(0.0, f64::max);
    let harmonic = |f: f64| {
        let k = (f / main_hz).round();
        k >= 1.0 && (f - k * main_hz).abs() <= HARMONIC_SLACK * k * main_hz + 1.5 * df
    };
    (1..a.len().saturating_sub(1))
        .filter(|&k| a[k] > a[k - 1] && a[k] >= a[k + 1] && a[k] >= SECOND_LINE * main)
        .map(|k| (a[k], s.frequency[k]))
        .filter(|&(_, f)| !harmonic(f) && f > 1.5 * df)
        .max_by(|x, y| x.0.total_cmp(&y.0))
        .map(|(_, f)| f)
}

/// When (s) V_par would satisfy the rule's trend test, if its trend kept falling by the ratio of the trend
/// over the last window of `v` (two windows of samples spaced `dt` s, the last at `elapsed` s, beating at
/// `frequency_hz`) to that over the window before: an exponential approach. `None` where the trend is
/// not falling (or changes sign: no exponential approach to extrapolate).
fn settles_at(v: &[f64], dt: f64, frequency_hz: f64, elapsed: f64, tolerance: f64) -> Option<f64> {
    let w = v.len() / 2;
    let (s_previous, s_last) = (trend(&v[..w], dt, frequency_hz), trend(&v[w..], dt, frequency_hz));
    if s_previous * s_last <= 0.0 || s_last.abs() >= s_previous.abs() {
        return None;
    }
    let window_s = w as f64 * dt;
    let time_constant = window_s / (s_previous / s_last).ln();
    let rms = rms(v);
    // The rule at time t fits its line over [t - 2 W, t], which measures the slope at about t - W; the last
    // window's trend is the slope at elapsed - W / 2. So the rule's projection at t is
    // |s_last| exp(-(t - W - elapsed + W / 2) / T) t / RMS, stepped in hundredths of the time constant.
    let projection = |t: f64| s_last.abs() * (-(t - elapsed - 0.5 * window_s) / time_constant).exp() * t / rms;
    let step = 0.01 * time_constant;
    (0..100_000)
        .map(|k| elapsed + k as f64 * step)
        .find(|&t| t >= time_constant && projection(t) <= tolerance)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    const DT: f64 = 0.01;
    const W: usize = 2000;
    const NATURAL: [f64; 3] = [1.1, 3.2, 6.8];

    fn context<'a>(stop_reason: &'a str, growth: Option<f64>) -> EndContext<'a> {
        EndContext {
            stop_reason,
            window: W,
            tolerance: 0.005,
            linear_growth: growth,
            rest_tail: 1e-3,
            length: 1.0,
            natural_hz: &NATURAL,
        }
    }

    /// Two windows ending at `elapsed` s: V_par = v(t) + 0.05 sin(4 pi f t), tail = a sin(2 pi f(t) t)
    /// with a second line `b sin(2 pi g t)`.
    fn run(
        elapsed: f64,
        v: impl Fn(f64) -> f64,
        f: impl Fn(f64) -> f64,
        a: f64,
        b: f64,
        g: f64,
    ) -> (Vec<f64>, Vec<f64>) {
        let t = |i: usize| elapsed - (2 * W - i) as f64 * DT;
        let v_par = (0..2 * W)
            .map(|i| v(t(i)) + 0.05 * (4.0 * PI * f(t(i)) * t(i)).sin())
            .collect();
        let tail = (0..2 * W)
            .map(|i| a * (2.0 * PI * f(t(i)) * t(i)).sin() + b * (2.0 * PI * g * t(i)).sin())
            .collect();
        (v_par, tail)
    }

    #[test]
    fn the_rule_s_verdicts_are_terminal_and_keep_their_evidence() {
        let (v, y) = run(100.0, |_| 0.5, |_| 1.2, 0.05, 0.0, 0.0);
        let r = classify_end(&v, &y, DT, 100.0, &context("quasi-steady", None));
        assert_eq!(r.state, EndState::QuasiSteady);
        assert!(r.state.is_terminal());
        assert!(r.projected_drift.unwrap() < 1e-3, "{r:?}");
        let still = vec![0.0; 2 * W];
        let r = classify_end(&still, &still, DT, 100.0, &context("at-rest", Some(-0.1)));
        assert_eq!(r.state, EndState::AtRest);
    }

    #[test]
    fn a_run_the_duration_cut_where_the_rule_holds_is_quasi_steady() {
        let (v, y) = run(100.0, |_| 0.5, |_| 1.2, 0.05, 0.0, 0.0);
        let r = classify_end(&v, &y, DT, 100.0, &context("duration", None));
        assert_eq!(r.state, EndState::QuasiSteady, "{r:?}");
    }

    #[test]
    fn a_still_unstable_body_waits_for_its_growth() {
        // A tail growing at 0.1 1/s to 5.5e-4 m at 300 s, below the 1e-3 m at-rest limit: the wait is the
        // time to 1 cm at that rate from the last window's amplitude, ln(0.01 / A) / 0.1.
        let (v, mut y) = run(300.0, |_| 1e-5, |_| 1.2, 1.0, 0.0, 0.0);
        for (i, s) in y.iter_mut().enumerate() {
            *s *= 1e-5 * (0.1 * (i as f64 * DT)).exp();
        }
        let (lo, hi) = y[W..]
            .iter()
            .fold((f64::MAX, f64::MIN), |(lo, hi), &s| (lo.min(s), hi.max(s)));
        let amplitude = 0.5 * (hi - lo);
        assert!(amplitude < 1e-3);
        let r = classify_end(&v, &y, DT, 300.0, &context("duration", Some(0.1)));
        assert_eq!(r.state, EndState::UnstableNotGrown, "{r:?}");
        let wait = (0.01 / amplitude).ln() / 0.1;
        assert!(
            (r.growth_wait_s.unwrap() - wait).abs() < 1e-9 * wait,
            "{r:?} against {wait}"
        );
        // Stable, the same still body is not waiting for anything.
        let r = classify_end(&v, &y, DT, 300.0, &context("duration", Some(-0.1)));
        assert_ne!(r.state, EndState::UnstableNotGrown);
    }

    #[test]
    fn a_frequency_that_crosses_into_the_next_mode_s_band_is_a_switch() {
        // 1.2 Hz in the window before, 3.0 Hz in the last (the band boundary is 2.15 Hz).
        let (v, y) = run(300.0, |_| 0.5, |t| if t < 280.0 { 1.2 } else { 3.0 }, 0.05, 0.0, 0.0);
        let r = classify_end(&v, &y, DT, 300.0, &context("duration", None));
        assert_eq!(r.state, EndState::ModeSwitch, "{r:?}");
    }

    #[test]
    fn a_second_line_that_is_no_harmonic_is_a_modulation_and_a_harmonic_is_not() {
        // A second line that grows from 0.01 to 0.02 between the windows, so they do not agree.
        let with_second = |g: f64| {
            let (v, mut y) = run(300.0, |_| 0.5, |_| 1.2, 0.05, 0.0, 0.0);
            for (i, s) in y.iter_mut().enumerate() {
                let t = 300.0 - (2 * W - i) as f64 * DT;
                *s += if i < W { 0.01 } else { 0.02 } * (2.0 * PI * g * t).sin();
            }
            classify_end(&v, &y, DT, 300.0, &context("duration", None))
        };
        let r = with_second(3.3);
        assert_eq!(r.state, EndState::Modulated, "{r:?}");
        assert!((r.second_frequency_hz.unwrap() - 3.3).abs() < 0.05);
        assert!((r.frequency_ratio.unwrap() - 3.3 / 1.2).abs() < 0.05);
        let r = with_second(3.6);
        assert_ne!(r.state, EndState::Modulated, "the third harmonic: {r:?}");
    }

    #[test]
    fn a_steady_beat_whose_speed_still_creeps_is_settling_with_the_time_it_needs() {
        // V = 0.5 - 0.1 exp(-t / 40), two windows to 60 s: the trend is that of a line fitted to V alone
        // (the beat does not tilt it), and the rule, whose line over [t - 40, t] measures V' at about t - 20,
        // meets its 0.5% where V'(t - 20) t / RMS falls to 0.005, found here by bisection.
        let v_of = |t: f64| 0.5 - 0.1 * (-t / 40.0).exp();
        let (v, y) = run(60.0, v_of, |_| 1.2, 0.05, 0.0, 0.0);
        let r = classify_end(&v, &y, DT, 60.0, &context("duration", None));
        assert_eq!(r.state, EndState::Settling, "{r:?}");
        let t: Vec<f64> = (0..2 * W).map(|i| 60.0 - (2 * W - i) as f64 * DT).collect();
        let mean = |x: &[f64]| x.iter().sum::<f64>() / x.len() as f64;
        let plain: Vec<f64> = t.iter().map(|&t| v_of(t)).collect();
        let (tm, vm) = (mean(&t), mean(&plain));
        let slope = t.iter().zip(&plain).map(|(t, v)| (t - tm) * (v - vm)).sum::<f64>()
            / t.iter().map(|t| (t - tm) * (t - tm)).sum::<f64>();
        let rate = slope / mean(&v);
        assert!(
            (r.trend_per_s.unwrap() - rate).abs() < 1e-3 * rate,
            "{r:?} against {rate}"
        );
        let rms = (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt();
        let projection = |t: f64| 0.1 / 40.0 * (-(t - 20.0) / 40.0).exp() * t / rms;
        let (mut lo, mut hi) = (60.0, 1000.0);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if projection(mid) > 0.005 { lo = mid } else { hi = mid }
        }
        let settles = r.settles_at_s.unwrap();
        assert!((settles - hi).abs() < 0.02 * hi, "{settles} against {hi}");
    }

    #[test]
    fn windows_of_different_beats_are_irregular() {
        // The frequency jumps within mode 1's band and the amplitude doubles: no repeatable window.
        let (v, mut y) = run(300.0, |_| 0.5, |t| if t < 280.0 { 1.0 } else { 1.3 }, 0.05, 0.0, 0.0);
        for s in &mut y[W..] {
            *s *= 2.0;
        }
        let r = classify_end(&v, &y, DT, 300.0, &context("duration", None));
        assert_eq!(r.state, EndState::Irregular, "{r:?}");
    }
}
