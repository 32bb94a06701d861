//! The free wake as one owner: its particles, their velocity history for the Adams–Bashforth convection, the
//! far-wake manager, the velocity evaluator, and the bookkeeping of particles that meet the body.
//!
//! A step of the wake, in the paper's terms (Gross, Roux & Argentina 2019, §2: "the vorticity of the trailing
//! edge vertex is removed and transferred to the wake", a "particle wake method \[that\] releases a particle at
//! each time step"), as the panel method drives it:
//! 1. [`Wake::convect_trial`]: every committed particle is moved to its position at the new time with the
//!    velocities already known (explicit, so the positions do not depend on the body's trial state), and the
//!    evaluator takes these trial positions. The body's solve then sees the wake through
//!    [`Wake::add_trial_velocity`], as often as the coupling iterates.
//! 2. Near the body, before the step is accepted: [`Wake::reflect_crossings`] mirrors particles that jumped
//!    across a panel, [`Wake::mark_absorbed`] marks those that came to lie on a panel.
//! 3. [`Wake::accept`]: the trial positions become the wake and their velocities are evaluated, the absorbed
//!    particles leave it ([`Wake::absorptions`] tells the body what to bind), the particle the trailing edge
//!    sheds joins it, the far wake is managed, and the body's vortices add their velocity at every particle.
//!
//! Convection is the explicit variable-step second-order Adams–Bashforth scheme,
//! x_new = x + dt (b1 u + b0 u_old) with b1 = 1 + r / 2, b0 = -r / 2, r = dt / dt_previous; a particle shed in
//! the last step has no previous velocity and takes [`FirstStep`] (see the [`crate::fluid`] module docs for
//! why the two load models choose differently).
//!
//! Every per-particle array (positions, circulations, both velocity histories) is kept in step by two
//! operations alone: the far-wake manager's compaction ([`FarWake::apply_with_history`]) and
//! [`Wake::accept`]'s removal of absorbed particles. Nothing allocates within the capacity.
//!
//! The operations near the body (crossings, their reflection, absorption) are in the child module
//! `near_body`, whose types [`Absorption`] and [`Crossing`] are re-exported here.

mod near_body;

pub use near_body::{Absorption, Crossing};

use super::far::min_max;
use super::{FarWake, FarWakeParams, Kernel, Particles, WakeVelocity};
use crate::state::StateMismatch;
use serde::{Deserialize, Serialize};

/// How a particle shed in the last step, which has no previous velocity, takes its first convection step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FirstStep {
    /// Forward Euler: dt u.
    Euler,
    /// The Adams–Bashforth weights of every other particle on a zero previous velocity: b1 dt u.
    AdamsBashforth,
}

/// Body node positions (m) at one time, nodes 0..=N from the head.
#[derive(Debug, Clone, Copy)]
pub struct BodyNodes<'a> {
    /// x positions (m).
    pub x: &'a [f64],
    /// y positions (m).
    pub y: &'a [f64],
}

/// The committed state of a [`Wake`] as plain data: what a checkpoint needs to continue bit for bit. The trial
/// positions are not part of it; the next [`Wake::convect_trial`] rebuilds them.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct WakeState {
    /// The particles at the committed time: positions (m), circulations (m^2/s).
    pub particles: Particles,
    /// Their velocities there (m/s), one per particle: the last evaluation, the next step's `u`.
    pub u: Vec<f64>,
    /// See `u` (m/s).
    pub v: Vec<f64>,
    /// The evaluation before (m/s), for the oldest `with_history` particles (it may be longer: only that
    /// prefix is read).
    pub u_old: Vec<f64>,
    /// See `u_old` (m/s).
    pub v_old: Vec<f64>,
    /// How many particles (the oldest) have a previous velocity; the others take [`FirstStep`].
    pub with_history: usize,
    /// Particles removed by far-wake management since the start.
    pub removed_count: usize,
    /// Their circulation (m^2/s), part of Kelvin's total.
    pub removed_circulation: f64,
    /// Particles mirrored back across the body since the start ([`Wake::reflect_crossings`]).
    pub reflections: usize,
    /// Particles absorbed into the body's bound circulation since the start.
    pub absorbed_count: usize,
    /// Their circulation (m^2/s).
    pub absorbed_circulation: f64,
}

/// Variable-step Adams–Bashforth weights (b1, b0) on the last and the previous velocity for a step `dt` (s)
/// after one of `previous_dt` (s); (1, 0), forward Euler, when there was none (`previous_dt` = 0).
pub fn adams_bashforth_weights(dt: f64, previous_dt: f64) -> (f64, f64) {
    let r = if previous_dt > 0.0 { dt / previous_dt } else { 0.0 };
    (1.0 + 0.5 * r, -0.5 * r)
}

/// The free vortex-particle wake (see the module docs for its step).
pub struct Wake {
    kernel: Kernel,
    stream_velocity: [f64; 2],
    first_step: FirstStep,
    capacity: usize,
    evaluator: Box<dyn WakeVelocity>,
    far: FarWake,

    // Committed, at the committed time.
    particles: Particles,
    u: Vec<f64>,
    v: Vec<f64>,
    u_old: Vec<f64>,
    v_old: Vec<f64>,
    with_history: usize,
    reflections: usize,
    /// Particles absorbed since the start, and their circulation (m^2/s).
    absorbed: (usize, f64),

    // Trial, at the new time.
    trial: Particles,
    /// (committed time, dt) (s) of the trial positions the evaluator holds.
    /// Whether a trial particle was mirrored ([`Wake::reflect_crossings`]) since the evaluator took the trial
    /// wake, so that the trial positions are no longer the evaluator's sources.
    trial_mirrored: bool,
    trial_key: Option<(f64, f64)>,
    absorbing: Vec<Absorption>,
}

impl Wake {
    /// An empty wake with room for `capacity` particles, whose particles move with the free stream
    /// `stream_velocity` (m/s) and the velocity that `evaluator` sums, with `kernel` for the body's vortices
    /// acting on them, and far-wake management `far_wake`.
    pub fn new(
        kernel: Kernel,
        stream_velocity: [f64; 2],
        first_step: FirstStep,
        far_wake: FarWakeParams,
        capacity: usize,
        evaluator: Box<dyn WakeVelocity>,
    ) -> Self {
        Wake {
            kernel,
            stream_velocity,
            first_step,
            capacity,
            evaluator,
            far: FarWake::new(far_wake, capacity),
            particles: Particles::with_capacity(capacity),
            u: Vec::with_capacity(capacity),
            v: Vec::with_capacity(capacity),
            u_old: Vec::with_capacity(capacity),
            v_old: Vec::with_capacity(capacity),
            with_history: 0,
            reflections: 0,
            absorbed: (0, 0.0),
            trial: Particles::with_capacity(capacity),
            trial_key: None,
            trial_mirrored: false,
            absorbing: Vec::with_capacity(capacity),
        }
    }

    /// Empties the wake (a new start); the far-wake, reflection and absorption accounts are kept.
    pub fn clear(&mut self) {
        self.particles.clear();
        self.trial.clear();
        self.u.clear();
        self.v.clear();
        self.u_old.clear();
        self.v_old.clear();
        self.with_history = 0;
        self.trial_key = None;
    }

    /// The committed particles (positions at the committed time).
    pub fn particles(&self) -> &Particles {
        &self.particles
    }

    /// The trial particles of the last [`Wake::convect_trial`] (positions at the new time, after any
    /// reflection).
    pub fn trial(&self) -> &Particles {
        &self.trial
    }

    /// Number of committed particles.
    pub fn len(&self) -> usize {
        self.particles.len()
    }

    /// Whether there are no committed particles.
    pub fn is_empty(&self) -> bool {
        self.particles.is_empty()
    }

    /// The most particles the wake holds.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Whether there is no room for another particle.
    pub fn is_full(&self) -> bool {
        self.particles.len() >= self.capacity
    }

    /// The far-wake manager: what it removed, which particles it froze.
    pub fn far_wake(&self) -> &FarWake {
        &self.far
    }

    /// Particles mirrored back by [`Wake::reflect_crossings`] since the start.
    pub fn reflections(&self) -> usize {
        self.reflections
    }

    /// Particles absorbed into the bound circulation since the start, and their total circulation (m^2/s).
    pub fn absorbed(&self) -> (usize, f64) {
        self.absorbed
    }

    /// The particles marked by the last [`Wake::mark_absorbed`], in wake order, until [`Wake::accept`]
    /// removes them (the body binds their circulation after it).
    pub fn absorptions(&self) -> &[Absorption] {
        &self.absorbing
    }

    /// A shed particle's first convection step in units of its velocity times `dt` (s) after a step of
    /// `previous_dt` (s): 1 for [`FirstStep::Euler`], b1 for [`FirstStep::AdamsBashforth`].
    pub fn first_step_weight(&self, dt: f64, previous_dt: f64) -> f64 {
        match self.first_step {
            FirstStep::Euler => 1.0,
            FirstStep::AdamsBashforth => adams_bashforth_weights(dt, previous_dt).0,
        }
    }

    /// Begins a trial step to the new time `t` (s) by `dt` (s), after a committed step of
    /// `previous_dt` (s, 0 before the first): forgets the marks of a previous trial, and, once per new
    /// (t, dt), convects the committed particles to their trial positions and hands these to the evaluator,
    /// focused on the box around `body` (the body at the new time, as first tried).
    pub fn convect_trial(&mut self, t: f64, dt: f64, previous_dt: f64, body: BodyNodes) {
        self.absorbing.clear();
        let key = (t, dt);
        if self.trial_key == Some(key) {
            return;
        }
        let m = self.particles.len();
        self.trial.x.clear();
        self.trial.y.clear();
        self.trial.gamma.clear();
        self.trial.gamma.extend_from_slice(&self.particles.gamma);
        let (b1, b0) = adams_bashforth_weights(dt, previous_dt);
        let first = self.first_step_weight(dt, previous_dt);
        let frozen = self.far.frozen();
        for k in 0..m {
            let (du, dv) = if frozen.get(k).copied().unwrap_or(false) {
                (0.0, 0.0)
            } else if k < self.with_history {
                (b1 * self.u[k] + b0 * self.u_old[k], b1 * self.v[k] + b0 * self.v_old[k])
            } else {
                (first * self.u[k], first * self.v[k])
            };
            self.trial.x.push(self.particles.x[k] + dt * du);
            self.trial.y.push(self.particles.y[k] + dt * dv);
        }
        self.evaluator.prepare(&self.trial);
        self.trial_mirrored = false;
        // Every coupling iteration of this step evaluates the trial wake at the collocation points and nodes of
        // a body that moves little within the step: the box around this first trial body, with a margin of
        // 5% of its size, holds them all (a point that leaves it is still evaluated, by the tree walk).
        let ((x0, x1), (y0, y1)) = (min_max(body.x), min_max(body.y));
        let margin = 0.05 * (x1 - x0).max(y1 - y0);
        self.evaluator.focus(x0 - margin, x1 + margin, y0 - margin, y1 + margin);
        self.trial_key = Some(key);
    }

    /// Adds the velocity (m/s) the trial wake induces at the targets (x, y) (m) to (u, v): the trial positions
    /// as [`Wake::convect_trial`] handed them to the evaluator (before any reflection). Nothing when the wake
    /// is empty.
    pub fn add_trial_velocity(&self, x: &[f64], y: &[f64], u: &mut [f64], v: &mut [f64]) {
        if !self.trial.is_empty() {
            self.evaluator.add_velocity(x, y, u, v);
        }
    }

    /// Accepts the trial step: the trial positions become the wake and their velocities (wake on wake) are
    /// evaluated, the marked particles leave it, `shed` (x (m), y (m), circulation (m^2/s)) joins it, the far
    /// wake is managed relative to `body` (at the new time), and the body's node vortices, of circulations
    /// `node_circulation` (m^2/s, nodes 0.. from the head; the trailing-edge node, which carries none, may be
    /// left out) at `body`'s nodes, and the shed particle add their velocity at every particle.
    ///
    /// The velocities of the marked and of the far-wake-removed particles, already evaluated, stay in the
    /// others' for that one step, as a far-wake merge's does.
    pub fn accept(&mut self, shed: [f64; 3], body: BodyNodes, node_circulation: &[f64]) {
        let evaluated = self.take_trial_positions();
        self.remove_absorbed();
        let [sx, sy, gs] = shed;
        self.particles.push(sx, sy, gs);
        self.manage_far_wake(body);
        self.add_shed_and_body_velocity(evaluated, shed, body, node_circulation);
        self.trial_key = None;
    }

    /// Replaces the committed particles by `particles` (at most the capacity; the rest is dropped) and
    /// evaluates their velocities, the body's node vortices (positions `body`, circulations
    /// `node_circulation` (m^2/s)) included, with no velocity history; the far-wake account starts afresh.
    /// Allocates nothing within capacity but costs one full wake evaluation.
    pub fn replace(&mut self, particles: &Particles, body: BodyNodes, node_circulation: &[f64]) {
        let m = particles.len().min(self.capacity);
        self.particles.clear();
        for k in 0..m {
            self.particles.push(particles.x[k], particles.y[k], particles.gamma[k]);
        }
        self.evaluator.prepare(&self.particles);
        self.far.reset();
        let [ux, uy] = self.stream_velocity;
        self.u.clear();
        self.u.resize(m, ux);
        self.v.clear();
        self.v.resize(m, uy);
        self.evaluator
            .add_self_velocity(&self.particles, &mut self.u, &mut self.v);
        let kernel = self.kernel;
        for k in 0..m {
            for (i, &g) in node_circulation.iter().enumerate() {
                let (du, dv) = kernel.velocity(self.particles.x[k], self.particles.y[k], body.x[i], body.y[i], g);
                self.u[k] += du;
                self.v[k] += dv;
            }
        }
        self.with_history = 0;
        self.trial_key = None;
    }

    /// The committed state as plain data.
    pub fn state(&self) -> WakeState {
        WakeState {
            particles: self.particles.clone(),
            u: self.u.clone(),
            v: self.v.clone(),
            u_old: self.u_old.clone(),
            v_old: self.v_old.clone(),
            with_history: self.with_history,
            removed_count: self.far.removed_count(),
            removed_circulation: self.far.removed_circulation(),
            reflections: self.reflections,
            absorbed_count: self.absorbed.0,
            absorbed_circulation: self.absorbed.1,
        }
    }

    /// Takes a committed state (from [`Wake::state`]), with `body` the body's nodes at its time (they decide
    /// which particles are frozen). Refuses, naming the array, one that does not fit: more particles than the
    /// capacity, per-particle arrays of different lengths, a history longer than the wake. The next trial step
    /// continues as it would have from the state's run. Allocates nothing within the capacity.
    pub fn set_state(&mut self, state: &WakeState, body: BodyNodes) -> Result<(), StateMismatch> {
        let m = state.particles.len();
        let cap = self.capacity;
        if m > cap {
            return Err(StateMismatch::TooLong {
                field: "fluid.wake.particles.x",
                found: m,
                max: cap,
            });
        }
        for (field, found) in [
            ("fluid.wake.particles.y", state.particles.y.len()),
            ("fluid.wake.particles.gamma", state.particles.gamma.len()),
            ("fluid.wake.u", state.u.len()),
            ("fluid.wake.v", state.v.len()),
        ] {
            if found != m {
                return Err(StateMismatch::Length {
                    field,
                    found,
                    expected: m,
                });
            }
        }
        let h = crate::state::at_most("fluid.wake.with_history", state.with_history, m)?;
        for (field, found) in [
            ("fluid.wake.u_old", state.u_old.len()),
            ("fluid.wake.v_old", state.v_old.len()),
        ] {
            if found < h {
                return Err(StateMismatch::TooShort { field, found, min: h });
            }
            if found > cap {
                return Err(StateMismatch::TooLong { field, found, max: cap });
            }
        }
        let copy = |to: &mut Vec<f64>, from: &[f64]| {
            to.clear();
            to.extend_from_slice(from);
        };
        copy(&mut self.particles.x, &state.particles.x);
        copy(&mut self.particles.y, &state.particles.y);
        copy(&mut self.particles.gamma, &state.particles.gamma);
        copy(&mut self.u, &state.u);
        copy(&mut self.v, &state.v);
        copy(&mut self.u_old, &state.u_old);
        copy(&mut self.v_old, &state.v_old);
        self.with_history = h;
        self.far.set_removed(state.removed_count, state.removed_circulation);
        self.reflections = state.reflections;
        self.absorbed = (state.absorbed_count, state.absorbed_circulation);
        // The frozen mask is a function of the wake and the committed body.
        self.far.flag_frozen(&self.particles, body.x, body.y);
        self.trial.clear();
        self.trial_key = None;
        self.absorbing.clear();
        Ok(())
    }

    /// [`Wake::accept`], first part: the trial positions (reflections included; the circulations are the
    /// committed ones) become the wake, the last velocities the previous ones, and the new velocities are the
    /// free stream plus the trial wake's, skipping the particles frozen by the last management. Returns how
    /// many particles the evaluator holds (the wake before this step's shedding).
    fn take_trial_positions(&mut self) -> usize {
        // The trial wake (positions at t_new) is what the evaluator holds; it becomes the wake, so that its
        // velocities take the evaluator's self path (O(N) for the multipole method).
        let previous = self.particles.len();
        self.particles.x.clear();
        self.particles.x.extend_from_slice(&self.trial.x);
        self.particles.y.clear();
        self.particles.y.extend_from_slice(&self.trial.y);
        std::mem::swap(&mut self.u, &mut self.u_old);
        std::mem::swap(&mut self.v, &mut self.v_old);
        self.with_history = previous;
        let [ux, uy] = self.stream_velocity;
        self.u.clear();
        self.u.resize(previous, ux);
        self.v.clear();
        self.v.resize(previous, uy);
        if previous > 0 {
            // The frozen flags of the last management still index these particles.
            let frozen = self.far.frozen();
            let (u, v) = (&mut self.u, &mut self.v);
            match (self.trial_mirrored, frozen.is_empty()) {
                (false, true) => self.evaluator.add_self_velocity(&self.trial, u, v),
                (false, false) => self.evaluator.add_self_velocity_skipping(&self.trial, frozen, u, v),
                // A mirrored particle is not where the evaluator has its source: at the positions themselves.
                (true, true) => self.evaluator.add_velocity(&self.particles.x, &self.particles.y, u, v),
                (true, false) => {
                    self.evaluator
                        .add_velocity_skipping(&self.particles.x, &self.particles.y, frozen, u, v)
                }
            }
        }
        previous
    }

    /// [`Wake::accept`], second part: the marked particles leave the wake and both its velocity histories,
    /// every array compacted in step. The marks stay for the body to bind; the account counts them.
    fn remove_absorbed(&mut self) {
        if self.absorbing.is_empty() {
            return;
        }
        // Every array covers the committed wake here (its velocities were just evaluated).
        let m = self.particles.len();
        let (mut next, mut keep) = (0, 0);
        for i in 0..m {
            if self.absorbing.get(next).is_some_and(|a| a.particle == i) {
                next += 1;
                continue;
            }
            for a in self.per_particle() {
                a[keep] = a[i];
            }
            keep += 1;
        }
        for a in self.per_particle() {
            a.truncate(keep);
        }
        self.with_history = self.u_old.len();
        for a in &self.absorbing {
            self.absorbed.0 += 1;
            self.absorbed.1 += a.circulation;
        }
    }

    /// The per-particle arrays, for [`Wake::remove_absorbed`]'s compaction only.
    fn per_particle(&mut self) -> [&mut Vec<f64>; 7] {
        [
            &mut self.particles.x,
            &mut self.particles.y,
            &mut self.particles.gamma,
            &mut self.u,
            &mut self.v,
            &mut self.u_old,
            &mut self.v_old,
        ]
    }

    /// [`Wake::accept`], fourth part (after the shed particle joined): far-wake management relative to `body`.
    /// The new velocities and the previous ones are compacted with the particles (a merged particle takes the
    /// circulation-weighted mean of both pairs); the shed particle has neither yet.
    fn manage_far_wake(&mut self, body: BodyNodes) {
        if !self.far.params().is_active() {
            return;
        }
        self.far.apply_with_history(
            &mut self.particles,
            &mut [&mut self.u, &mut self.v, &mut self.u_old, &mut self.v_old],
            body.x,
            body.y,
        );
        self.with_history = self.u_old.len();
    }

    /// [`Wake::accept`], last part: the shed particle's velocity in the field of the trial wake (inside the
    /// body's focus box: cheap; none when the evaluator holds no particle, `evaluated` = 0), then the shed
    /// particle's and the node vortices' velocity at every particle that is not frozen (frozen ones get zero).
    fn add_shed_and_body_velocity(
        &mut self,
        evaluated: usize,
        shed: [f64; 3],
        body: BodyNodes,
        node_circulation: &[f64],
    ) {
        let [sx, sy, gs] = shed;
        let m = self.particles.len();
        let [ux, uy] = self.stream_velocity;
        let (mut u_shed, mut v_shed) = ([ux], [uy]);
        if evaluated > 0 {
            self.evaluator.add_velocity(&[sx], &[sy], &mut u_shed, &mut v_shed);
        }
        self.u.push(u_shed[0]);
        self.v.push(v_shed[0]);
        debug_assert_eq!(self.u.len(), m);
        let frozen = self.far.frozen();
        let kernel = self.kernel;
        // The Gaussian core in the near-field lanes: the point vortex beyond the radius where it equals the
        // core to the bit, the vector exponential within it (the kernel's libm call per pair cost more than
        // the whole loop does now).
        use super::near_field::{POINT_VORTEX_BEYOND, avx2_available, near_sum};
        use std::f64::consts::PI;
        let lanes = kernel.kind == crate::config::KernelKind::Gaussian;
        let d2 = kernel.core_radius * kernel.core_radius;
        let (cut2, inv_d2, avx2) = (POINT_VORTEX_BEYOND * d2, 1.0 / d2, avx2_available());
        let nodes = node_circulation.len();
        let (bx, by) = (&body.x[..nodes], &body.y[..nodes]);
        for k in 0..m {
            if frozen.get(k).copied().unwrap_or(false) {
                self.u[k] = 0.0;
                self.v[k] = 0.0;
                continue;
            }
            let (x, y) = (self.particles.x[k], self.particles.y[k]);
            let (u, v) = if lanes {
                let (su, sv) = near_sum(x, y, &[sx], &[sy], &[gs], cut2, inv_d2, avx2);
                let (nu, nv) = near_sum(x, y, bx, by, node_circulation, cut2, inv_d2, avx2);
                ((su + nu) * (0.5 / PI), (sv + nv) * (0.5 / PI))
            } else {
                let (mut u, mut v) = kernel.velocity(x, y, sx, sy, gs);
                for (i, &g) in node_circulation.iter().enumerate() {
                    let (du, dv) = kernel.velocity(x, y, bx[i], by[i], g);
                    u += du;
                    v += dv;
                }
                (u, v)
            };
            self.u[k] += u;
            self.v[k] += v;
        }
    }
}
