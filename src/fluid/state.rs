//! The fluid's committed state as plain data ([`FluidState`]: the body's flow and the wake's), how a panel
//! method gives and takes it, and the checkpoint section written from it.

use super::{FluidError, PanelMethod};
use crate::checkpoint::{CheckpointError, StateReader, StateWriter};
use crate::wake::{BodyNodes, Particles, WakeState};
use serde::{Deserialize, Serialize};

/// The committed flow on the body between two steps, as plain data (nodes 0..=N from the head, N panels).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BodyFlowState {
    /// Whether [`PanelMethod::start`] has set the initial flow.
    pub started: bool,
    /// Committed time (s).
    pub time: f64,
    /// The last committed step (s); 0 after `start`.
    pub step: f64,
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
    /// The state of a body of `nodes` nodes before `start`, with room for the inverse.
    pub(super) fn with_nodes(nodes: usize) -> Self {
        let n = nodes - 1;
        BodyFlowState {
            started: false,
            time: 0.0,
            step: 0.0,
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
        let fail = |what: String| Err(FluidError::State(what));
        for (what, len, want) in [
            ("mu1", b.mu1.len(), nodes - 1),
            ("mu2", b.mu2.len(), nodes - 1),
            ("bound_x", b.bound_x.len(), nodes),
            ("bound_y", b.bound_y.len(), nodes),
            ("bound_gamma", b.bound_gamma.len(), nodes),
        ] {
            if len != want {
                return fail(format!("{what} has {len} values, the body has {want}"));
            }
        }
        let inverse = b.previous_inverse.len();
        if inverse != 0 && inverse != nodes * nodes {
            return fail(format!(
                "previous_inverse has {inverse} values, the influence matrix {} (or none)",
                nodes * nodes
            ));
        }
        if b.history > 2 {
            return fail(format!("history = {} exceeds 2", b.history));
        }
        let body = BodyNodes {
            x: &b.bound_x,
            y: &b.bound_y,
        };
        self.wake
            .set_state(&state.wake, body)
            .map_err(|e| FluidError::State(e.to_string()))?;
        let c = &mut self.committed;
        c.started = b.started;
        c.time = b.time;
        c.step = b.step;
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

    /// Writes [`PanelMethod::state`] into a checkpoint section, in the order of the checkpoint format: the
    /// wake, its last two velocity evaluations (for Adams–Bashforth), the potential-jump history, the
    /// bound vortices, the trailing edge, the previous inverse (Newton solver, zeros when there is none), the
    /// last shed particle, the step sizes and the wake's accounts.
    pub fn save_state(&self, w: &mut StateWriter) {
        let s = self.state();
        let (b, wake) = (&s.body, &s.wake);
        w.section(b"FLUI");
        w.bool(b.started);
        w.f64(b.time);
        w.f64(b.step);
        w.f64s(&wake.particles.x);
        w.f64s(&wake.particles.y);
        w.f64s(&wake.particles.gamma);
        w.f64s(&wake.u);
        w.f64s(&wake.v);
        w.f64s(&wake.u_old);
        w.f64s(&wake.v_old);
        w.usize(wake.with_history);
        w.f64s(&b.mu1);
        w.f64s(&b.mu2);
        w.usize(b.history);
        w.f64(b.trailing_edge[0]);
        w.f64(b.trailing_edge[1]);
        w.f64(b.shed[0]);
        w.f64(b.shed[1]);
        w.f64(b.shed[2]);
        w.f64s(&b.bound_x);
        w.f64s(&b.bound_y);
        w.f64s(&b.bound_gamma);
        w.bool(!b.previous_inverse.is_empty());
        let nodes = self.n + 1;
        if b.previous_inverse.is_empty() {
            w.f64s(&vec![0.0; nodes * nodes]);
        } else {
            w.f64s(&b.previous_inverse);
        }
        w.usize(s.newton_fallbacks);
        w.usize(wake.removed_count);
        w.f64(wake.removed_circulation);
        w.usize(wake.reflections);
        w.usize(wake.absorbed_count);
        w.f64(wake.absorbed_circulation);
    }

    /// Restores what [`PanelMethod::save_state`] wrote, bit for bit, through [`PanelMethod::set_state`].
    pub fn restore_state(&mut self, r: &mut StateReader) -> Result<(), CheckpointError> {
        r.section(b"FLUI")?;
        let (nodes, cap) = (self.n + 1, self.wake.capacity());
        let started = r.bool("fluid started")?;
        let (time, step) = (r.f64()?, r.f64()?);
        let particles = Particles {
            x: read_vec(r, "wake x", cap)?,
            y: read_vec(r, "wake y", cap)?,
            gamma: read_vec(r, "wake gamma", cap)?,
        };
        let (u, v) = (read_vec(r, "wake u", cap)?, read_vec(r, "wake v", cap)?);
        let (u_old, v_old) = (read_vec(r, "wake u old", cap)?, read_vec(r, "wake v old", cap)?);
        let with_history = r.usize_at_most("wake n_old", particles.len())?;
        let mu1 = read_exact(r, "fluid mu1", nodes - 1)?;
        let mu2 = read_exact(r, "fluid mu2", nodes - 1)?;
        let history = r.usize_at_most("fluid history", 2)?;
        let trailing_edge = [r.f64()?, r.f64()?];
        let shed = [r.f64()?, r.f64()?, r.f64()?];
        let bound_x = read_exact(r, "bound x", nodes)?;
        let bound_y = read_exact(r, "bound y", nodes)?;
        let bound_gamma = read_exact(r, "bound gamma", nodes)?;
        let have_inverse = r.bool("fluid have_inverse")?;
        let mut previous_inverse = read_exact(r, "fluid previous inverse", nodes * nodes)?;
        if !have_inverse {
            previous_inverse.clear();
        }
        let newton_fallbacks = r.usize("newton fallbacks")?;
        let removed_count = r.usize("far-wake removed count")?;
        let removed_circulation = r.f64()?;
        let reflections = r.usize("wake reflections")?;
        let (absorbed_count, absorbed_circulation) = (r.usize("wake absorptions")?, r.f64()?);
        let state = FluidState {
            body: BodyFlowState {
                started,
                time,
                step,
                mu1,
                mu2,
                history,
                trailing_edge,
                shed,
                bound_x,
                bound_y,
                bound_gamma,
                previous_inverse,
            },
            newton_fallbacks,
            wake: WakeState {
                particles,
                u,
                v,
                u_old,
                v_old,
                with_history,
                removed_count,
                removed_circulation,
                reflections,
                absorbed_count,
                absorbed_circulation,
            },
        };
        self.set_state(state)
            .map_err(|e| CheckpointError::Payload(e.to_string()))
    }
}

/// An array of at most `max` values.
fn read_vec(r: &mut StateReader, what: &str, max: usize) -> Result<Vec<f64>, CheckpointError> {
    let mut v = Vec::new();
    r.f64s_vec(what, max, &mut v)?;
    Ok(v)
}

/// An array of exactly `len` values.
fn read_exact(r: &mut StateReader, what: &str, len: usize) -> Result<Vec<f64>, CheckpointError> {
    let mut v = vec![0.0; len];
    r.f64s_into(what, &mut v)?;
    Ok(v)
}
