//! Linear stability of the full model about the straight body at rest (`swimfsi onset`): which bending modes
//! the delayed curvature feedback destabilises, how fast they grow, at which frequency, and where along
//! tau/T1 the body starts to swim.
//!
//! - [`LinearModel`] ([`model`]): the case's own fluid-loaded modes and, projected on them, the Kelvin–Voigt
//!   damping and the feedback's generalised force, each taken from the code the time stepper runs (the
//!   natural-spline curvature, the element's active-moment work, the added-mass operator), with their
//!   departures from the uniform continuum measured ([`ModalProjection`]).
//! - [`ModalDde`] ([`roots`]): the modal delay system xi'' + D xi' + K xi = B xi(t - tau) and its
//!   characteristic roots, by Newton on the characteristic equation's branches (coupled when the projection
//!   couples the modes) and, independently, by Chebyshev collocation of the delay equation.
//! - [`OnsetChart`] ([`chart`]): the rightmost root of each mode over a grid of eta, chi and tau/T1, the delay
//!   rounded to whole time steps as a run rounds it, and the tau/T1 windows where each mode is unstable and
//!   where a mode other than the first grows fastest.
//! - [`calibration::Calibration`]: the solver's own fluid loading at rest, measured by a free decay of each
//!   mode, put into the model in place of the straight body's added mass; [`measure`]: the growth rates
//!   measured on the nonlinear solver beside the predictions.
//!
//! This is the paper's Eq. 8 (§3.4) once per mode, with the coefficients of the case's discretisation
//! instead of one fitted oscillator. It leaves out the wake (the circulation shed at the trailing edge and
//! its forces, zero at rest to first order), the friction drag and every non-linear effect, so
//! it predicts where and in which mode the straight body becomes unstable and how fast a small bend grows,
//! not the amplitude or the speed it swims at.

pub mod calibration;
pub mod chart;
pub mod measure;
pub mod model;
pub mod request;
pub mod roots;
pub mod wake;

pub use chart::{OnsetChart, OnsetRow, OnsetSpec, Window, WindowKind, delay_steps_of};
pub use model::{LinearModel, ModalProjection};
pub use request::{OnsetRequest, TauGrid};
pub use roots::{ModalDde, Root, scalar_roots};

use crate::Case;
use crate::config::ActuationKind;

/// The growth rate (1/s) of the rightmost root of the case's own linear model at its damping, gain and
/// delay, over [`request::DEFAULT_MODES`] modes: the straight body at rest, uncalibrated, without the wake's
/// share (`swimfsi onset`'s default chart at one point). Positive: a small bend of the straight body grows,
/// so a body that looks still is not at rest yet. `None` for an actuator other than the feedback.
pub fn case_growth_rate(case: &Case) -> Result<Option<f64>, OnsetError> {
    if case.actuation.kind != ActuationKind::Feedback {
        return Ok(None);
    }
    let model = LinearModel::from_case(case, request::DEFAULT_MODES)?;
    let fb = &case.actuation.feedback;
    let roots = model
        .system(case.structure.damping, fb.gain, fb.delay)
        .rightmost_per_mode()?;
    Ok(roots.iter().flatten().map(|r| r.growth_rate()).reduce(f64::max))
}

/// Errors of the onset analysis.
#[derive(Debug, thiserror::Error)]
pub enum OnsetError {
    /// The number of modes is not available.
    #[error(
        "onset: {asked} modes asked for, the case's discretisation has {available} bending modes (allowed: 1..={available})"
    )]
    Modes { asked: usize, available: usize },
    /// A modal matrix has the wrong shape.
    #[error("onset: the modal {what} matrix is {rows}x{cols}, it must be {modes}x{modes}")]
    Shape {
        what: &'static str,
        rows: usize,
        cols: usize,
        modes: usize,
    },
    /// A value is not finite.
    #[error("onset: {what} has a non-finite entry")]
    NonFinite { what: &'static str },
    /// The delay is negative or not finite.
    #[error("onset: delay tau = {tau} s must be finite and >= 0")]
    Delay { tau: f64 },
    /// A swept parameter is out of range: `argument` names it as the command line and Python do (`damping`,
    /// `gain`, `tau_over_t1`, `speed`; `dt` and `first_natural_frequency` are the case's), `what` in words.
    #[error("onset: {what} = {value} is not allowed (allowed: {rule})")]
    Parameter {
        argument: &'static str,
        what: &'static str,
        value: f64,
        rule: String,
    },
    /// The grid is too large to chart in one call.
    #[error(
        "onset: {points} points (damping x gain x delay) asked for; allowed: at most {}",
        chart::MAX_POINTS
    )]
    TooManyPoints { points: usize },
    /// A list of swept values is empty.
    #[error("onset: no {what} given (allowed: at least one)")]
    NoValues { what: &'static str },
    /// A delay grid FROM:TO:STEP is not one.
    #[error("onset: delays tau/T1 from {from} to {to} by {step}: {rule}")]
    Grid {
        from: f64,
        to: f64,
        step: f64,
        rule: String,
    },
    /// Too few or too many panels for the wake's model.
    #[error(
        "onset: {panels} wake panels: allowed: {} to {} (the wake's model, used at a speed above 0)",
        request::MIN_WAKE_PANELS,
        request::MAX_WAKE_PANELS
    )]
    WakePanels { panels: usize },
    /// `calibrate` on a case whose runs would be under-resolved (its `numerics.allow_under_resolved` unset).
    #[error("onset --calibrate: {0}")]
    UnderResolved(String),
    /// `calibrate` asked for more free-decay runs than [`calibration::MAX_RUNS`].
    #[error(
        "onset --calibrate: {runs} free-decay runs (dampings x modes) asked for; allowed: at most {} (each about 11 CPU seconds for the default case)",
        calibration::MAX_RUNS
    )]
    CalibrationRuns { runs: usize },
    /// A free-decay run of the calibration failed.
    #[error("onset --calibrate: a free-decay run failed: {0}")]
    Calibration(String),
    /// The case is the heave rig.
    #[error(
        "onset: actuation.kind = \"heave\": the onset analysis is of the free body under delayed feedback; allowed: \
         \"feedback\", \"wave\" or \"none\" (the feedback section's gain and delay are used)"
    )]
    Heave,
    /// The structural model could not be built.
    #[error(transparent)]
    Beam(#[from] crate::beam::BeamError),
    /// The added mass could not be computed.
    #[error(transparent)]
    Coupling(#[from] crate::coupling::CouplingError),
}
