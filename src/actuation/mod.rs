//! What drives the body (the paper's Eq. 6 and 7 of §2, the heave rig of §3.1): one small [`Actuator`] trait,
//! with delayed curvature feedback, the imposed travelling wave and the prescribed leading-edge heave as
//! implementations, and `()` for a passive body.
//!
//! Sign convention (crate docs): a positive active moment bends the body towards positive curvature; the
//! internal bending moment is EI (kappa + eta dkappa/dt) - M_a.

mod feedback;
mod spline;
mod wave;

pub use feedback::DelayedFeedback;
pub use spline::SplineCurvature;
pub use wave::{Heave, TravellingWave};

use crate::config::{ActuationKind, Case};

/// Body shape handed to an actuator: node positions (m), head first.
#[derive(Debug, Clone, Copy)]
pub struct Shape<'a> {
    /// x of nodes 0..=N (m).
    pub x: &'a [f64],
    /// y of nodes 0..=N (m).
    pub y: &'a [f64],
}

/// A source of active bending moment.
pub trait Actuator: Send {
    /// Writes the active moment (N m) at each node for the state at time `t` (s), step `step` (t = step dt).
    /// `trial` is the body shape at that time as currently iterated; actuators that act on past states
    /// ignore it.
    fn active_moment(&mut self, step: usize, t: f64, trial: Shape<'_>, out: &mut [f64]);

    /// Records the accepted shape of step `step` (e.g. into a delay buffer).
    fn commit(&mut self, _step: usize, _shape: Shape<'_>) {}

    /// Prescribed head position and angle (x, y, theta) (m, m, rad) at time `t`, for a clamped-head rig.
    fn prescribed_head(&self, _t: f64) -> Option<[f64; 3]> {
        None
    }

    /// Writes the actuator's history (e.g. a delay buffer) into a checkpoint; stateless actuators write nothing.
    fn save_state(&self, _w: &mut crate::checkpoint::StateWriter) {}

    /// Restores what `save_state` wrote.
    fn restore_state(
        &mut self,
        _r: &mut crate::checkpoint::StateReader,
    ) -> Result<(), crate::checkpoint::CheckpointError> {
        Ok(())
    }
}

/// The passive body: no active moment.
impl Actuator for () {
    fn active_moment(&mut self, _step: usize, _t: f64, _trial: Shape<'_>, out: &mut [f64]) {
        out.fill(0.0);
    }
}

/// Builds the actuator a case asks for, starting from the initial shape.
pub fn from_case(case: &Case, initial: Shape<'_>) -> Box<dyn Actuator> {
    let a = &case.actuation;
    match a.kind {
        ActuationKind::None => Box::new(()),
        ActuationKind::Feedback => Box::new(DelayedFeedback::new(
            a.feedback.gain,
            case.delay_steps()
                .expect("validated: the delay is a whole number of steps"),
            initial,
        )),
        ActuationKind::Wave => Box::new(TravellingWave::new(&a.wave, case.structure.length, initial.x.len())),
        ActuationKind::Heave => Box::new(Heave::new(&a.heave, [initial.x[0], initial.y[0]])),
    }
}
