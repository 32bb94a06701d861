//! The stopping rule ([`StopRule`]) applied after each step, and the quasi-steady test of a window.

use super::StopReason;
use super::record::History;
use crate::Case;
use crate::analysis::{at_rest, projected_drift, summarise_window, windows_agree};
use crate::config::StopRule;

/// Largest difference of the analysis window's halves' V-bar, relative to the RMS of V_par over the window,
/// for `quasi_steady` (dimensionless).
pub const HALVES_TOLERANCE: f64 = 0.05;

/// Whether the two halves of a window of V_par (m/s) with V-bar `halves` agree relative to the velocity's
/// own scale, its RMS over the window: V-bar itself for a swimmer, the oscillation for a body that beats in
/// place. A window without motion (RMS 0) is not judged steady.
pub(super) fn halves_agree(v_par: &[f64], halves: [f64; 2]) -> bool {
    let rms = crate::analysis::rms(v_par);
    rms > 0.0 && (halves[0] - halves[1]).abs() <= HALVES_TOLERANCE * rms
}

/// Consecutive checks at which the last two analysis windows must agree, and their trend project no more
/// than the tolerance of change to twice the elapsed time ([`projected_drift`]), for the quasi-steady rule
/// to end a run: one agreement of a signal that still wanders (a beat whose amplitude still rings, say) can be
/// chance, two an eighth of a window apart much less so.
pub const STEADY_CHECKS: usize = 2;

/// Applies the case's stopping rule ([`StopRule`]) to the history after each step.
pub(super) struct Stopper {
    pub(super) rule: StopRule,
    pub(super) window: usize,
    pub(super) every: usize,
    pub(super) dt: f64,
    pub(super) steady_tolerance: f64,
    /// The at-rest limits: speed (m/s) and tail displacement (m).
    pub(super) rest_limits: [f64; 2],
    /// The growth rate of the straight body's rightmost linear mode (1/s; [`crate::onset::case_growth_rate`]):
    /// positive, the body is never judged at rest, since a bend too small to see still grows. `None` when
    /// not known (an actuator other than the feedback, or a model the onset analysis refused).
    pub(super) linear_growth: Option<f64>,
    /// The two windows of a series, oldest first, for the tests (allocated once).
    pub(super) scratch: [Vec<f64>; 2],
}

impl Stopper {
    /// The stopper of `case`, with the linear growth rate `linear_growth` (1/s) that guards its at-rest test.
    pub(super) fn new(case: &Case, linear_growth: Option<f64>) -> Self {
        let window = case.analysis.window_steps;
        let n = &case.numerics;
        let length = case.structure.length;
        let scratch = match n.stop {
            StopRule::Duration => [Vec::new(), Vec::new()],
            StopRule::QuasiSteady => [Vec::with_capacity(2 * window), Vec::with_capacity(2 * window)],
        };
        Stopper {
            rule: n.stop,
            window,
            every: StopRule::check_every(window),
            dt: n.dt,
            steady_tolerance: n.steady_tolerance,
            rest_limits: [
                n.rest_tolerance * length * case.analysis.first_natural_frequency,
                n.rest_tolerance * length,
            ],
            linear_growth,
            scratch,
        }
    }

    /// Whether the rule ends the run after step `step`, and why; `None` to go on (the duration ends the
    /// run by the loop's end). `steady_checks` counts the consecutive checks at which the windows agreed.
    pub(super) fn decide(&mut self, step: usize, history: &History, steady_checks: &mut usize) -> Option<StopReason> {
        if self.rule == StopRule::Duration || !step.is_multiple_of(self.every) || step < self.window {
            return None;
        }
        let w = self.window;
        let [a, b] = &mut self.scratch;
        history.unroll_last_into(&history.speed, w, a);
        history.unroll_last_into(&history.tail, w, b);
        let may_rest = self.linear_growth.is_none_or(|g| g <= 0.0);
        if may_rest && at_rest(a, b, self.rest_limits[0], self.rest_limits[1]) {
            return Some(StopReason::AtRest);
        }
        if step < 2 * w {
            return None;
        }
        history.unroll_last_into(&history.v_par, 2 * w, a);
        history.unroll_last_into(&history.tail, 2 * w, b);
        let elapsed = step as f64 * self.dt;
        let terminal = windows_agree(&a[..w], &b[..w], &a[w..], &b[w..], self.dt, self.steady_tolerance) && {
            let frequency = summarise_window(&a[w..], &b[w..], self.dt).frequency_hz;
            projected_drift(a, self.dt, frequency, elapsed) <= self.steady_tolerance
        };
        match terminal {
            true => *steady_checks += 1,
            false => *steady_checks = 0,
        }
        (*steady_checks >= STEADY_CHECKS).then_some(StopReason::QuasiSteady)
    }
}
