//! The fluid's committed state as plain data ([`FluidState`]: the body's flow and the wake's), how a panel
//! method gives and takes it.

use super::{FluidError, PanelMethod};
use crate::state::StateMismatch;
use crate::wake::{BodyNodes, WakeState};
use serde::{Deserialize, Serialize};

/// The committed flow on the body between two steps, as plain data (nodes 0..=N from the head, N panels).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BodyFlowState {
    /// Whether [`PanelMethod::start`] has set the initial flow.
    pub started: bool,
    /// The last committed step size (s); 0 after `start`. History, not a clock: the variable-step backward
    /// difference and Adams-Bashforth weights of the next step need it. (The committed time is the caller's.)
    pub last_dt: f64,
    /// Potential jump on each panel at the committed time (m^2/s), N values ...
    pub mu1: Vec<f64>,
    /// ... and one step before (m^2/s); equal to `mu1` after `start`.
    pub mu2: Vec<f64>,
    /// How many solved states the potential-jump history holds, 1 (after `start`: dmu/dt is first order
    /// on the first step) or 2 (second order from the second step on).
    pub history: usize,
    /// Trailing-edge position at the committed time (m).
    pub trailing_edge: [f64; 2],
    /// The particle shed by the last committed step: (x (m), y (m), circulation (m^2/s)).
    pub shed: [f64; 3],
    /// Node positions of the bound vortices (m), N + 1 values.
    pub bound_x: Vec<f64>,
    /// See `bound_x` (m).
    pub bound_y: Vec<f64>,
    /// Their circulations (m^2/s), N + 1 values (the trailing-edge one zero once a step was committed).
    pub bound_gamma: Vec<f64>,
    /// The last committed influence matrix's inverse ((N+1) x (N+1), column-major; 1/m), from which the Newton
    /// solver starts; empty when there is none (the LU solver, or no step committed yet).
    pub previous_inverse: Vec<f64>,
}

impl BodyFlowState {
    /// The bound vortices' nodes at the committed time (m).
    pub(super) fn bound_nodes(&self) -> BodyNodes<'_> {
        BodyNodes {
            x: &self.bound_x,
            y: &self.bound_y,
        }
    }

    /// The state of a body of `nodes` nodes before `start`, with room for the inverse.
    pub(super) fn with_nodes(nodes: usize) -> Self {
        let n = nodes - 1;
        BodyFlowState {
            started: false,
            last_dt: 0.0,
            mu1: vec![0.0; n],
            mu2: vec![0.0; n],
            history: 0,
            trailing_edge: [0.0; 2],
            shed: [0.0; 3],
            bound_x: vec![0.0; nodes],
            bound_y: vec![0.0; nodes],
            bound_gamma: vec![0.0; nodes],
            previous_inverse: Vec::with_capacity(nodes * nodes),
        }
    }
}

/// The committed state of a [`PanelMethod`] as plain data: what a checkpoint needs to continue bit for bit.
/// The trial of a solve is not part of it; the next solve rebuilds it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FluidState {
    /// The body's flow.
    pub body: BodyFlowState,
    /// Solves since construction where the Newton inverse did not converge and LU took over.
    pub newton_fallbacks: usize,
    /// The wake's.
    pub wake: WakeState,
}

impl PanelMethod {
    /// The committed state as plain data (it copies the wake).
    pub fn state(&self) -> FluidState {
        FluidState {
            body: self.committed.clone(),
            newton_fallbacks: self.trial.stats.newton_fallbacks,
            wake: self.wake.state(),
        }
    }

    /// Takes a committed state (from [`PanelMethod::state`] of a panel method built alike); the next solve
    /// starts as it would have in the state's run. Refuses, naming the array, a state that does not fit the
    /// built sizes (the body's nodes, the wake's capacity), and then changes nothing. Allocates nothing
    /// within the wake capacity.
    pub fn set_state(&mut self, state: FluidState) -> Result<(), FluidError> {
        let (nodes, b) = (self.n + 1, &state.body);
        for (field, found, expected) in [
            ("fluid.body.mu1", b.mu1.len(), nodes - 1),
            ("fluid.body.mu2", b.mu2.len(), nodes - 1),
            ("fluid.body.bound_x", b.bound_x.len(), nodes),
            ("fluid.body.bound_y", b.bound_y.len(), nodes),
            ("fluid.body.bound_gamma", b.bound_gamma.len(), nodes),
        ] {
            if found != expected {
                return Err(StateMismatch::Length { field, found, expected }.into());
            }
        }
        let inverse = b.previous_inverse.len();
        if inverse != 0 && inverse != nodes * nodes {
            // Empty means "no inverse yet"; anything else must be the whole matrix.
            return Err(StateMismatch::Length {
                field: "fluid.body.previous_inverse",
                found: inverse,
                expected: nodes * nodes,
            }
            .into());
        }
        crate::state::at_most("fluid.body.history", b.history, 2)?;
        self.wake.set_state(&state.wake, b.bound_nodes())?;
        let c = &mut self.committed;
        c.started = b.started;
        c.last_dt = b.last_dt;
        c.mu1.copy_from_slice(&b.mu1);
        c.mu2.copy_from_slice(&b.mu2);
        c.history = b.history;
        c.trailing_edge = b.trailing_edge;
        c.shed = b.shed;
        c.bound_x.copy_from_slice(&b.bound_x);
        c.bound_y.copy_from_slice(&b.bound_y);
        c.bound_gamma.copy_from_slice(&b.bound_gamma);
        c.previous_inverse.clear();
        c.previous_inverse.extend_from_slice(&b.previous_inverse);
        self.trial.stats.newton_fallbacks = state.newton_fallbacks;
        self.trial.solved = None;
        Ok(())
    }
}
