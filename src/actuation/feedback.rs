//! Delayed curvature feedback M_f(s, t) = chi kappa(s, t - tau) (Eq. 6).

use super::{Actuator, Shape, SplineCurvature};
use crate::state::{StateMismatch, copy_exact};

/// Feedback on the spline curvature delayed by a whole number of steps, held in a ring buffer.
///
/// Before t = tau the history is the initial shape. With a zero delay the moment follows the trial shape
/// inside the coupling iterations, so the feedback is implicit.
#[derive(Debug, Clone)]
pub struct DelayedFeedback {
    gain: f64,
    delay_steps: usize,
    spline: SplineCurvature,
    /// Nodal curvature of the last `delay_steps` accepted steps; slot `step % delay_steps`.
    history: Vec<f64>,
    nodes: usize,
}

/// The state of [`DelayedFeedback`] ([`crate::state`]).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FeedbackState {
    /// The delay in steps, saved to refuse a history of another delay.
    pub delay_steps: usize,
    /// Nodal spline curvature (1/m) of the last `max(delay_steps, 1)` accepted steps, one slot of N + 1 values
    /// per step; the slot of step k is `k % delay_steps`.
    pub history: Vec<f64>,
}

impl DelayedFeedback {
    /// Feedback with gain chi (N m^2) and delay `delay_steps` time steps, starting from `initial`.
    pub fn new(gain: f64, delay_steps: usize, initial: Shape<'_>) -> Self {
        let nodes = initial.x.len();
        let mut spline = SplineCurvature::new(nodes);
        let mut kappa0 = vec![0.0; nodes];
        spline.curvature(initial.x, initial.y, &mut kappa0);
        let slots = delay_steps.max(1);
        let mut history = Vec::with_capacity(slots * nodes);
        for _ in 0..slots {
            history.extend_from_slice(&kappa0);
        }
        DelayedFeedback {
            gain,
            delay_steps,
            spline,
            history,
            nodes,
        }
    }

    /// The delay in steps.
    pub fn delay_steps(&self) -> usize {
        self.delay_steps
    }

    /// The delay history, as plain data.
    pub fn state(&self) -> FeedbackState {
        FeedbackState {
            delay_steps: self.delay_steps,
            history: self.history.clone(),
        }
    }

    /// Puts back what [`DelayedFeedback::state`] gave; refuses another delay or node count.
    pub fn set_state(&mut self, state: FeedbackState) -> Result<(), StateMismatch> {
        if state.delay_steps != self.delay_steps {
            return Err(StateMismatch::Value {
                field: "actuator.delay_steps",
                found: state.delay_steps,
                expected: self.delay_steps,
            });
        }
        copy_exact("actuator.history", &mut self.history, &state.history)
    }

    fn slot(&self, step: usize) -> std::ops::Range<usize> {
        let s = step % self.delay_steps.max(1);
        s * self.nodes..(s + 1) * self.nodes
    }
}

impl Actuator for DelayedFeedback {
    fn active_moment(&mut self, step: usize, _t: f64, trial: Shape<'_>, out: &mut [f64]) {
        if self.delay_steps == 0 {
            self.spline.curvature(trial.x, trial.y, out);
        } else {
            // kappa at step - d lives in the slot that step - d (= step mod d) was written to.
            out.copy_from_slice(&self.history[self.slot(step)]);
        }
        for m in out.iter_mut() {
            *m *= self.gain;
        }
    }

    fn commit(&mut self, step: usize, shape: Shape<'_>) {
        if self.delay_steps > 0 {
            let range = self.slot(step);
            let (spline, history) = (&mut self.spline, &mut self.history);
            spline.curvature(shape.x, shape.y, &mut history[range]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn arc(curvature: f64, n: usize) -> (Vec<f64>, Vec<f64>) {
        let ds = 1.0 / (n - 1) as f64;
        let x = (0..n).map(|i| (curvature * ds * i as f64).sin() / curvature).collect();
        let y = (0..n)
            .map(|i| (1.0 - (curvature * ds * i as f64).cos()) / curvature)
            .collect();
        (x, y)
    }

    #[test]
    fn moment_is_the_curvature_exactly_delay_steps_earlier() {
        let n = 11;
        let (x0, y0) = arc(0.1, n);
        let mut fb = DelayedFeedback::new(2.0, 3, Shape { x: &x0, y: &y0 });
        let mut out = vec![0.0; n];
        let mut kappa = vec![0.0; n];
        let mut spline = SplineCurvature::new(n);
        spline.curvature(&x0, &y0, &mut kappa);
        let shapes: Vec<_> = (1..=8).map(|k| arc(0.1 + 0.05 * k as f64, n)).collect();
        for step in 1..=8usize {
            fb.active_moment(step, 0.0, Shape { x: &x0, y: &y0 }, &mut out);
            // Before t = tau the history is the initial shape.
            let (ex, ey) = if step <= 3 {
                (&x0, &y0)
            } else {
                (&shapes[step - 4].0, &shapes[step - 4].1)
            };
            spline.curvature(ex, ey, &mut kappa);
            for i in 0..n {
                assert_eq!(out[i], 2.0 * kappa[i], "step {step} node {i}");
            }
            let (sx, sy) = &shapes[step - 1];
            fb.commit(step, Shape { x: sx, y: sy });
        }
        assert_eq!(out[0], 0.0);
        assert_eq!(out[n - 1], 0.0);
    }
}
