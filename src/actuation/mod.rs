//! What drives the body (the paper's Eq. 6 and 7 of §2, the heave rig of §3.1): one small [`Actuator`] trait,
//! with delayed curvature feedback, the imposed travelling wave and the prescribed leading-edge heave as
//! implementations, and `()` for a passive body.
//!
//! The trait holds only what actuation needs. The state an actuator carries between steps (only the
//! feedback's delay history) stays in its concrete type; [`CaseActuator`], the closed set of actuators a case
//! can name, is what a simulation holds, and it hands that state out as plain data ([`ActuatorState`]). A saved
//! state can only name the actuators the format knows, so the set is closed there anyway: putting `state()`
//! on the open trait would make every actuator know that closed set.
//!
//! Sign convention (crate docs): a positive active moment bends the body towards positive curvature; the
//! internal bending moment is EI (kappa + eta dkappa/dt) - M_a.

mod feedback;
mod spline;
mod wave;

pub use feedback::{DelayedFeedback, FeedbackState};
pub use spline::SplineCurvature;
pub use wave::{Heave, TravellingWave};

use crate::config::{ActuationKind, Case};
use crate::state::StateMismatch;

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
}

/// The passive body: no active moment.
impl Actuator for () {
    fn active_moment(&mut self, _step: usize, _t: f64, _trial: Shape<'_>, out: &mut [f64]) {
        out.fill(0.0);
    }
}

/// The actuator a case names: one of the built-in ones, dispatched by a match.
#[derive(Debug, Clone)]
pub enum CaseActuator {
    /// A passive body (`actuation.kind = "none"`).
    Passive,
    /// Delayed curvature feedback.
    Feedback(DelayedFeedback),
    /// The imposed travelling moment wave.
    Wave(TravellingWave),
    /// The prescribed leading-edge heave.
    Heave(Heave),
}

/// What an actuator carries from one step to the next, as plain data ([`crate::state`]).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum ActuatorState {
    /// An actuator whose moment is a function of time and the current shape (passive, wave, heave).
    Stateless,
    /// The delay history of [`DelayedFeedback`].
    Feedback(FeedbackState),
}

impl ActuatorState {
    fn kind(&self) -> &'static str {
        match self {
            ActuatorState::Stateless => "a stateless actuator",
            ActuatorState::Feedback(_) => "delayed feedback",
        }
    }
}

impl CaseActuator {
    /// The actuator `case` asks for, starting from the initial shape.
    pub fn from_case(case: &Case, initial: Shape<'_>) -> Self {
        let a = &case.actuation;
        match a.kind {
            ActuationKind::None => CaseActuator::Passive,
            ActuationKind::Feedback => CaseActuator::Feedback(DelayedFeedback::new(
                a.feedback.gain,
                case.delay_steps()
                    .expect("validated: the delay is a whole number of steps"),
                initial,
            )),
            ActuationKind::Wave => {
                CaseActuator::Wave(TravellingWave::new(&a.wave, case.structure.length, initial.x.len()))
            }
            ActuationKind::Heave => CaseActuator::Heave(Heave::new(&a.heave, [initial.x[0], initial.y[0]])),
        }
    }

    fn get(&self) -> &dyn Actuator {
        match self {
            CaseActuator::Passive => &(),
            CaseActuator::Feedback(f) => f,
            CaseActuator::Wave(w) => w,
            CaseActuator::Heave(h) => h,
        }
    }

    fn with_mut<R>(&mut self, f: impl FnOnce(&mut dyn Actuator) -> R) -> R {
        match self {
            CaseActuator::Passive => f(&mut ()),
            CaseActuator::Feedback(a) => f(a),
            CaseActuator::Wave(a) => f(a),
            CaseActuator::Heave(a) => f(a),
        }
    }

    /// The state carried between steps.
    pub fn state(&self) -> ActuatorState {
        match self {
            CaseActuator::Feedback(f) => ActuatorState::Feedback(f.state()),
            CaseActuator::Passive | CaseActuator::Wave(_) | CaseActuator::Heave(_) => ActuatorState::Stateless,
        }
    }

    /// Puts back what [`CaseActuator::state`] gave; refuses the state of another kind of actuator.
    pub fn set_state(&mut self, state: ActuatorState) -> Result<(), StateMismatch> {
        let expected = self.state().kind();
        match (self, state) {
            (CaseActuator::Feedback(f), ActuatorState::Feedback(s)) => f.set_state(s),
            (CaseActuator::Passive | CaseActuator::Wave(_) | CaseActuator::Heave(_), ActuatorState::Stateless) => {
                Ok(())
            }
            (_, other) => Err(StateMismatch::Kind {
                field: "actuator",
                found: other.kind(),
                expected,
            }),
        }
    }
}

impl Actuator for CaseActuator {
    fn active_moment(&mut self, step: usize, t: f64, trial: Shape<'_>, out: &mut [f64]) {
        self.with_mut(|a| a.active_moment(step, t, trial, out));
    }

    fn commit(&mut self, step: usize, shape: Shape<'_>) {
        self.with_mut(|a| a.commit(step, shape));
    }

    fn prescribed_head(&self, t: f64) -> Option<[f64; 3]> {
        self.get().prescribed_head(t)
    }
}
