//! The unsteady 2D panel method with a free vortex-particle wake: the fluid of Gross, Roux & Argentina (2019),
//! §2 (point vortices at the panel ends, no penetration at the midpoints, the unsteady Kutta condition by
//! shedding the trailing-edge vortex, the paper's Newton inverse), with the crate's conventions (crate docs).
//!
//! ## Discretisation
//!
//! The body is the curve through the beam's nodes 0..=N (node 0 the head / leading edge, node N the tail /
//! trailing edge). Each element carries one constant-strength doublet panel, equivalent to point vortices at
//! its end nodes; the unknowns are the node vortices Gamma_0..Gamma_{N-1} (m^2/s, counter-clockwise
//! positive). The potential jump on panel j (upper = +n side, n = tangent rotated +90 degrees, tangent
//! pointing head to tail) is mu_j = phi_upper - phi_lower = -(Gamma_0 + .. + Gamma_j).
//!
//! - **No penetration** at the N panel midpoints, relative to the panel (midpoint velocity = mean of its
//!   end-node velocities): n_j . (U_inf + u_wake + u_body - V_mid,j) = 0. Body vortices act on the body
//!   through the exact point-vortex kernel; wake particles through [`crate::wake::Kernel`].
//! - **Unsteady Kutta condition and shedding**: the trailing-edge node carries no vortex; instead each step
//!   sheds one new particle of strength Gamma_s at `r_TE - a_h t_N + f (r_TE,old - r_TE + U_inf dt)`: a
//!   fraction f = [`FluidParams::shed_fraction`] = 0.25 of the trailing edge's motion relative to the far
//!   fluid over the last step (Katz & Plotkin §13.8 place it at 0.2..0.3 of that path), measured from a
//!   point a_h ahead of the node on the last panel (tangent t_N). Vortices at the nodes with midpoint
//!   collocation are the classical quarter/three-quarter lumped-vortex scheme shifted by a quarter panel.
//!   [`Shedding::QuarterPanel`] keeps a_h at a quarter panel. [`Shedding::Lattice`] (the default) chooses
//!   a_h so that the particle lies at the distance from the last collocation point that balances the near
//!   wake's particles against the body's vortex row for the step's particle spacing ([`shedding`]): half a
//!   panel when the wake moves one panel per step (where both rules agree), 0.14 panels when it moves much
//!   less, as the swimmer's does. On the rigid plate at U dt = h / 10 the quarter-panel rule's lift is 7.9 %
//!   above Theodorsen's, the lattice rule's 3.4 % (3.0 % at U dt = h). The lattice rule needs a kernel core
//!   of about 0.05 panels or less, and such a core exposes the body to old particles that its tail sweeps
//!   back onto its surface: hence the absorption below. When the
//!   relative path is shorter than a panel the new particle lies on the last panel, between the last
//!   collocation point and the node, until it is convected. The extra
//!   equation is Kelvin's theorem, sum(Gamma_i) + Gamma_s + Gamma_wake = 0, so the total circulation stays
//!   at zero to solver round-off. (In doublet terms Gamma_s is minus the step's change of the trailing-edge
//!   potential jump, the near-wake doublet panel lumped into its far end.)
//! - **Free wake** ([`Wake`]): every particle moves with the local velocity (free stream + body vortices + wake, the
//!   desingularised kernel for everything that acts on particles). Time integration is the explicit
//!   second-order Adams–Bashforth scheme (variable-step form). A new particle has no velocity history:
//!   [`LoadModel::Pressure`] takes forward Euler for its first step; [`LoadModel::VortexForce`] takes the
//!   same Adams–Bashforth weights as every other particle with a zero previous velocity, because only with
//!   equal weights on both members of every pair do the pair's induced velocities cancel in the vortex
//!   impulse (Euler breaks it by 0.5 dt Gamma_s u_s every step, a momentum drift first order in dt; the
//!   price is a first step of 1.5 u dt, the particle half a step's convection further downstream).
//!   Second order for one velocity evaluation per step, where a Runge–Kutta stage would need the body
//!   solution at intermediate times (a full coupled solve each). Its weak instability for pure rotation
//!   grows like (omega dt)^4 per step, below Euler's (omega dt)^2.
//! - **Absorption at the body** ([`PanelMethod::absorb_near_body`], `wake.absorb_distance`): after a step, a
//!   particle closer to a panel (all but the last) than a fraction of its length joins the bound
//!   circulation, lumped onto the panel's end nodes, with the potential-jump history shifted to match so
//!   that no load is impulsive. A zero-thickness body resolves nothing finer than a panel: a particle its
//!   tail sweeps back onto it would otherwise settle on its surface and, with a small core, drive the
//!   collocation point next to it. Kelvin's theorem still holds to round-off; the vortex impulse jumps by
//!   rho Gamma times the particle's distance from the panel, which vanishes with the panels.
//! - **Linear system**: the (N+1) x (N+1) influence system (N no-penetration rows plus Kelvin) is rebuilt on
//!   the current geometry each solve and solved either by an in-place LU factorisation or by the paper's
//!   Newton iteration X <- X (2I - A X) from the previous step's inverse
//!   ([`crate::config::LinearSolver`]).
//! - **Loads**, [`LoadModel::VortexForce`] (`fluid.load_model = "vortex-force"`, the default of a case): the
//!   forces on the discrete vortices, so that their
//!   sum is minus the rate of change of the discretisation's own vortex impulse
//!   P = rho sum Gamma_k (y_k, -x_k) over node vortices and wake particles (the impulse theorem):
//!   - the unsteady term rho (dmu_j/dt) l_j n_j on each panel, split half and half to its end nodes, with
//!     dmu_j/dt following the moving, deforming panel (second-order backward difference, first order on the
//!     first step); summed by parts it is -rho sum (dGamma_i/dt) ((r_i - r_N) x e_z), the rate of the
//!     bound impulse about the trailing edge;
//!   - Kutta–Joukowski on every node vortex, rho Gamma_i (w_i x e_z), w_i the velocity at node i relative to
//!     the node (free stream, the other node vortices through the exact kernel, the shed particle and the wake
//!     through the desingularised one): it carries the bound vortices' motion and, by the pairwise
//!     cancellation of induced velocities, the wake's. Its tangential parts are the discrete leading-edge
//!     suction (concentrated on the first nodes, [`Loads::suction`] is their sum); with
//!     [`FluidParams::leading_edge_suction`] off they are dropped, leaving the part along each panel normal;
//!   - at the trailing-edge node, the force of creating the shed particle at s rather than at the node where
//!     the unsteady term books the bound circulation's loss, rho (dGamma_s/dt) ((r_N - s) x e_z) with the same
//!     backward difference as dmu/dt, rho [c0 Gamma_s (r_N - s) - c2 Gamma_s,prev (r_N - s_prev)] x e_z.
//!
//!   Against the impulse of its own vortex system this conserves momentum to second order in dt on
//!   prescribed heave, surge and a deforming travelling wave (`tests/fluid.rs`), at every panel count.
//!   [`LoadModel::Pressure`] (`"pressure"`, the paper's unsteady Bernoulli loads) is the lumped-vortex
//!   Bernoulli pressure jump
//!   `dp_j = rho [ dmu_j/dt - (v_t,j - V_t,j) Gamma_j / l_j ]` at the panel midpoints (v_t,j the mean
//!   tangential fluid velocity, V_t,j the panel's own) plus the leading-edge suction (pi / 4) rho A^2 on node
//!   0, A estimated from the first two node vortices ([`le_singularity`]): its sum misses the shed term
//!   and evaluates the quasi-steady term half a panel from the vortices, an O(h) inconsistency with the
//!   vortex impulse (13 %, 7.8 %, 3.7 % of the peak body momentum drift at 20, 40, 80 elements on the free
//!   swimmer, independent of dt).
//!
//! ## Accuracy (rigid flat plate, `tests/fluid.rs`)
//!
//! Errors are first order in the panel size h and smallest with the wake spacing matched to it,
//! U dt = h: 20 panels follow Wagner within 0.74 % from s = 1 on, Theodorsen's heave lift within 1.5 %
//! (k = 0.5) to 4 % (k = 2), Garrick's thrust within 3.5 %; the added mass of the body alone is
//! rho pi b^2 (1 + h / c) and the centre of pressure sits h / 4 ahead of the quarter chord (the quarter-panel
//! shift of the discrete plate). Refining dt alone at fixed panels converges to a limit that is still
//! first order in h, but larger: at 20 panels the Theodorsen k = 1 amplitude error grows from 3.1 % at
//! U dt = h to 4.9 % at h / 2 and 6.6 % at h / 4.
//!
//! These figures are for [`LoadModel::Pressure`]. [`LoadModel::VortexForce`] on the same 20-panel runs
//! (U dt = h, core 0.1 h) is further from the rigid-plate theory: Wagner within 4.2 % from s = 1 on,
//! Theodorsen's heave lift 0.6 % high at k = 0.1 and 5.2 % at k = 0.5 (phase 1.9 deg), pitch 4.2 % at
//! k = 0.5, Garrick's thrust within 1.8 % but its power 4.8 % (k = 0.5) and 7.5 % (k = 1) high, thrust
//! without suction 1 % of Garrick's. At U dt = h its newest particle's 1.5 U dt first step puts the near
//! wake half a panel further downstream; it is meant for the swimmer's small steps (U dt << h), where
//! momentum conservation is the check that matters.
//!
//! ## Sign conventions for loads
//!
//! [`Loads::fx`], [`Loads::fy`] are the forces (N per unit span) the **fluid exerts on the body** at each
//! node, in the inertial frame; [`Loads::force`] is their sum; [`Loads::power`] = -sum F_i . V_i is the power
//! (W per unit span) the **body puts into the fluid**; [`Loads::moment_about`] is the counter-clockwise
//! moment of the nodal forces about a point.
//!
//! ## Use within a coupled step
//!
//! [`PanelMethod::start`] once, then per step: [`PanelMethod::solve`] as often as the coupling iterates (the
//! wake's trial positions at the new time are convected and handed to the evaluator once per new time,
//! [`Wake::convect_trial`]), optionally [`PanelMethod::reflect_crossings`] and
//! [`PanelMethod::absorb_near_body`] on the accepted solve, then [`PanelMethod::commit`]. Nothing allocates
//! after construction as long as the wake stays within its capacity (beyond it, `solve` returns
//! [`FluidError::WakeFull`]). [`PanelMethod::state`] and [`PanelMethod::set_state`] give and take the
//! committed state between steps as plain data ([`FluidState`]).
//!
//! ## Layout
//!
//! This file holds the parameters, the loads' type and the panel method's public operations; the phases of
//! a solve and its trial and workspace are in `solve.rs`, the two load models in `loads.rs`, the committed
//! state and the checkpoint section in `state.rs`.

mod added_mass;
pub mod linear;
mod loads;
pub mod plate;
pub mod shedding;
mod solve;
mod state;
pub mod theory;

pub use added_mass::{AddedMass, added_mass};
pub use loads::{le_calibration, le_singularity};
pub use state::{BodyFlowState, FluidState};

use crate::config::LinearSolver;
use crate::wake::{BodyNodes, DirectSum, FarWake, FarWakeParams, FirstStep, Kernel, Particles, Wake, WakeVelocity};
use solve::{Trial, Workspace};
use std::f64::consts::PI;

const INV_2PI: f64 = 0.5 / PI;

/// Node positions (m) and velocities (m/s) of the body, nodes 0..=N (node 0 the head).
#[derive(Debug, Clone, Copy)]
pub struct BodyKinematics<'a> {
    /// x positions (m).
    pub x: &'a [f64],
    /// y positions (m).
    pub y: &'a [f64],
    /// x velocities (m/s).
    pub u: &'a [f64],
    /// y velocities (m/s).
    pub v: &'a [f64],
}

/// Physical and numerical parameters of the panel method.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FluidParams {
    /// Density rho (kg/m^3).
    pub density: f64,
    /// Uniform free stream (m/s).
    pub stream_velocity: [f64; 2],
    /// Solver of the influence system.
    pub linear_solver: LinearSolver,
    /// Whether the leading-edge suction force is applied (on node 0).
    pub leading_edge_suction: bool,
    /// Kernel of the wake particles (their action on the body and on each other, and the body's on them).
    pub kernel: Kernel,
    /// Where the new particle goes: this fraction of the trailing edge's relative path over the last step
    /// behind the trailing edge (dimensionless).
    pub shed_fraction: f64,
    /// Where the shed particle goes along the last panel ([`shedding`]).
    pub shedding: Shedding,
    /// How the nodal loads are computed from the solved flow.
    pub load_model: LoadModel,
    /// Newton-inverse convergence: max |I - A X| (dimensionless).
    pub newton_tolerance: f64,
    /// Newton-inverse iteration limit per solve; beyond it the inverse is recomputed by LU.
    pub newton_max_iterations: usize,
    /// Far-wake management, applied at every commit ([`FarWake`]).
    pub far_wake: FarWakeParams,
}

pub use crate::config::{LoadModel, Shedding};

/// Default fraction of the last step's relative trailing-edge path at which a new particle is placed.
pub const DEFAULT_SHED_FRACTION: f64 = 0.25;

/// The quarter-panel rule's effective trailing edge: this fraction of the last panel ahead of the node.
const QUARTER_PANEL_OFFSET: f64 = 0.25;

impl FluidParams {
    /// The parameters of a case: `[fluid]` and `[wake]`.
    pub fn from_case(case: &crate::Case) -> Self {
        FluidParams {
            density: case.fluid.density,
            stream_velocity: case.fluid.stream_velocity,
            linear_solver: case.fluid.linear_solver,
            leading_edge_suction: case.fluid.leading_edge_suction,
            kernel: Kernel::new(case.wake.kernel, case.wake.core_radius),
            shed_fraction: DEFAULT_SHED_FRACTION,
            shedding: case.fluid.shedding,
            load_model: case.fluid.load_model,
            newton_tolerance: 1e-12,
            newton_max_iterations: 8,
            far_wake: FarWakeParams::from_case(case),
        }
    }
}

/// A failed fluid solve.
#[derive(Debug, thiserror::Error)]
pub enum FluidError {
    /// The kinematics do not match the panel count the method was built for.
    #[error("body kinematics have {got} nodes, the panel method was built for {expected}")]
    NodeCount { expected: usize, got: usize },
    /// A position or velocity is NaN or infinite.
    #[error("non-finite body kinematics at node {node} (t = {t} s)")]
    NonFiniteKinematics { t: f64, node: usize },
    /// Two consecutive nodes coincide.
    #[error("panel {panel} has zero length at t = {t} s")]
    DegeneratePanel { t: f64, panel: usize },
    /// The step is not a positive finite number.
    #[error("time step dt = {dt} s at t = {t} s must be positive and finite")]
    InvalidStep { t: f64, dt: f64 },
    /// No room for the next wake particle.
    #[error("wake full: {capacity} particles at t = {t} s; build the panel method with a larger wake capacity")]
    WakeFull { t: f64, capacity: usize },
    /// The influence matrix could not be factorised.
    #[error("singular influence matrix at t = {t} s")]
    SingularSystem { t: f64 },
    /// The solution or the loads are not finite (e.g. a wake particle ran into the body).
    #[error("non-finite fluid solution at t = {t} s")]
    NonFiniteSolution { t: f64 },
    /// `solve` before `start`.
    #[error("the panel method must be started before it is solved")]
    NotStarted,
    /// A saved state that does not fit this panel method ([`PanelMethod::set_state`]).
    #[error(transparent)]
    State(#[from] crate::state::StateMismatch),
}

/// Fluid loads of one solve, on the body (see the module docs for the sign conventions).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Loads {
    /// Nodal force x components on the body (N per unit span), nodes 0..=N.
    pub fx: Vec<f64>,
    /// Nodal force y components on the body (N per unit span).
    pub fy: Vec<f64>,
    /// Total force on the body (N per unit span), leading-edge suction included.
    pub force: [f64; 2],
    /// Leading-edge suction force (N per unit span), already contained in the nodal forces; zero when off.
    /// [`LoadModel::VortexForce`]: the sum of the tangential parts of the node vortex forces;
    /// [`LoadModel::Pressure`]: the calibrated (pi / 4) rho A^2 on node 0.
    pub suction: [f64; 2],
    /// Power the body puts into the fluid, -sum F_i . V_i (W per unit span).
    pub power: f64,
    /// Pressure jump p_lower - p_upper on each panel (Pa), positive pushing along +n ([`LoadModel::VortexForce`]:
    /// the unsteady term plus the normal part of the panel's leading node vortex force over its length).
    pub pressure_jump: Vec<f64>,
    /// Bound circulation sum(Gamma_i) on the body (m^2/s).
    pub bound_circulation: f64,
    /// Circulation of the particle shed in this step (m^2/s).
    pub shed_circulation: f64,
    /// Node positions the loads act at (m).
    pub x: Vec<f64>,
    /// Node positions the loads act at (m).
    pub y: Vec<f64>,
}

impl Loads {
    pub(super) fn with_nodes(nodes: usize) -> Self {
        Loads {
            fx: vec![0.0; nodes],
            fy: vec![0.0; nodes],
            pressure_jump: vec![0.0; nodes - 1],
            x: vec![0.0; nodes],
            y: vec![0.0; nodes],
            ..Default::default()
        }
    }

    /// Counter-clockwise moment (N m per unit span) of the nodal forces about `point` (m).
    pub fn moment_about(&self, point: [f64; 2]) -> f64 {
        let mut m = 0.0;
        for i in 0..self.fx.len() {
            m += (self.x[i] - point[0]) * self.fy[i] - (self.y[i] - point[1]) * self.fx[i];
        }
        m
    }
}

/// A wake particle that crossed a body panel within one step ([`PanelMethod::wake_crossing`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WakeCrossing {
    /// Time at the end of the step (s).
    pub t: f64,
    /// Index of the particle in the wake (shedding order).
    pub particle: usize,
    /// Panel crossed (0 at the head).
    pub panel: usize,
    /// Particle position at the start of the step (m).
    pub from: [f64; 2],
    /// Particle position at the end of the step (m).
    pub to: [f64; 2],
}

/// Linear-solver statistics of the last solve.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SolveStats {
    /// Newton-inverse updates made (0 for LU).
    pub newton_iterations: usize,
    /// max |I - A X| after them (0 for LU).
    pub newton_residual: f64,
    /// Solves (since construction) where Newton did not converge and LU took over.
    pub newton_fallbacks: usize,
}

/// The unsteady panel method: the body's committed flow, the trial of the last solve, the workspace of the
/// solves, and the free wake it sheds into ([`Wake`]).
pub struct PanelMethod {
    p: FluidParams,
    /// Panels N (nodes - 1).
    n: usize,
    le_kappa: f64,
    wake: Wake,
    committed: BodyFlowState,
    trial: Trial,
    work: Workspace,
}

impl PanelMethod {
    /// A panel method for a body of `nodes` nodes (nodes - 1 panels, at least 2), with room for
    /// `wake_capacity` particles, evaluating wake velocities with `evaluator`.
    pub fn new(params: FluidParams, nodes: usize, wake_capacity: usize, evaluator: Box<dyn WakeVelocity>) -> Self {
        assert!(nodes >= 3, "the panel method needs at least 2 panels");
        let n = nodes - 1;
        let first_step = match params.load_model {
            LoadModel::Pressure => FirstStep::Euler,
            LoadModel::VortexForce => FirstStep::AdamsBashforth,
        };
        PanelMethod {
            p: params,
            n,
            le_kappa: le_calibration(n),
            wake: Wake::new(
                params.kernel,
                params.stream_velocity,
                first_step,
                params.far_wake,
                wake_capacity,
                evaluator,
            ),
            committed: BodyFlowState::with_nodes(nodes),
            trial: Trial::with_nodes(nodes),
            work: Workspace::with_nodes(nodes),
        }
    }

    /// The panel method of a case (`[fluid]`, `[wake]`) with the reference direct-sum wake evaluation.
    pub fn from_case(case: &crate::Case, nodes: usize, wake_capacity: usize) -> Self {
        let params = FluidParams::from_case(case);
        PanelMethod::new(params, nodes, wake_capacity, Box::new(DirectSum::new(params.kernel)))
    }

    /// The parameters in use.
    pub fn params(&self) -> &FluidParams {
        &self.p
    }

    /// Switches the influence-system solver (takes effect at the next solve).
    pub fn set_linear_solver(&mut self, solver: LinearSolver) {
        self.p.linear_solver = solver;
    }

    /// Number of body nodes (panels + 1).
    pub fn nodes(&self) -> usize {
        self.n + 1
    }

    /// Starts at time `t` (s): empties the wake and takes the body's initial flow, the potential flow of
    /// its initial motion with zero net circulation and no Kutta condition (the flow an impulsive start
    /// sets up at once, before any vortex is shed).
    pub fn start(&mut self, t: f64, body: &BodyKinematics) -> Result<(), FluidError> {
        self.check(t, body)?;
        self.work.geometry(t, body)?;
        self.wake.clear();
        self.trial.solved = None;
        self.committed.previous_inverse.clear();
        self.initial_flow(t, body)
    }

    /// Solves the flow for the body state at `t_new` = committed time + `dt` (s) and returns its loads. The
    /// fluid keeps no clock: `t_new` comes from the caller's (it labels errors and tells a new step from a
    /// repeated one), `dt` enters the time derivatives and the convection.
    /// May be repeated within a step (coupling iterations) without changing the committed state.
    ///
    /// The phases: the wake's trial convection to `t_new` (once per step), the panel geometry, the shed
    /// particle's place, the influence system, its solution, the strengths, and the loads of the chosen model.
    pub fn solve(&mut self, t_new: f64, dt: f64, body: &BodyKinematics) -> Result<&Loads, FluidError> {
        if !self.committed.started {
            return Err(FluidError::NotStarted);
        }
        if !(dt > 0.0 && dt.is_finite()) {
            return Err(FluidError::InvalidStep { t: t_new, dt });
        }
        self.check(t_new, body)?;
        if self.wake.is_full() {
            return Err(FluidError::WakeFull {
                t: t_new,
                capacity: self.wake.capacity(),
            });
        }
        let c = &self.committed;
        let trial_body = BodyNodes { x: body.x, y: body.y };
        self.wake.convect_trial(t_new, dt, c.last_dt, trial_body);
        self.work.geometry(t_new, body)?;
        let shed_at = self.shed_position(dt, body);
        self.assemble(body, shed_at);
        let previous_inverse = Some(&self.committed.previous_inverse[..]).filter(|m| !m.is_empty());
        self.work
            .solve_linear(&self.p, previous_inverse, &mut self.trial.stats, t_new)?;
        let bound_circulation = self.take_strengths(t_new, shed_at)?;
        let weights = self.time_derivative_weights(dt);
        match self.p.load_model {
            LoadModel::VortexForce => self.vortex_force_loads(body, weights),
            LoadModel::Pressure => self.pressure_loads(weights),
        }
        self.finish_loads(t_new, body, bound_circulation)?;
        self.trial.solved = Some((t_new, dt));
        Ok(&self.trial.loads)
    }

    /// Accepts the last solve: the wake accepts its step ([`Wake::accept`]: it takes its trial positions,
    /// loses the absorbed particles, gains the shed one, manages its far part and evaluates its velocities for
    /// the next convection), the body binds the absorbed circulation, and the history advances. Does nothing
    /// when there is no solve to accept.
    pub fn commit(&mut self) {
        let Some((_, dt)) = self.trial.solved.take() else {
            return;
        };
        let n = self.n;
        let tr = &self.trial;
        let body = tr.solved_nodes();
        self.wake.accept(tr.shed, body, &tr.gamma[..n]);
        self.bind_absorbed();
        self.advance_history(dt);
    }

    /// The commit's last phase: the solved step (the trial's strengths, body and shed particle, the step
    /// `dt` (s)) becomes the committed state and the history of the next step's dmu/dt.
    fn advance_history(&mut self, dt: f64) {
        let n = self.n;
        let (c, tr) = (&mut self.committed, &self.trial);
        c.mu2.copy_from_slice(&c.mu1);
        c.mu1.copy_from_slice(&tr.mu);
        c.history = (c.history + 1).min(2);
        c.trailing_edge = [tr.loads.x[n], tr.loads.y[n]];
        c.shed = tr.shed;
        c.bound_x.copy_from_slice(&tr.loads.x);
        c.bound_y.copy_from_slice(&tr.loads.y);
        c.bound_gamma.copy_from_slice(&tr.gamma);
        if self.p.linear_solver == LinearSolver::NewtonInverse {
            c.previous_inverse.clear();
            c.previous_inverse.extend_from_slice(self.work.inv.as_slice());
        }
        c.last_dt = dt;
    }

    /// Replaces the committed wake by `particles` (at most the capacity; the rest is dropped) and evaluates
    /// their velocities, e.g. to restart from a snapshot or to benchmark a large wake ([`Wake::replace`]). The
    /// next solve keeps the total circulation at the new wake's opposite (Kelvin from here on). Allocates
    /// nothing within capacity but costs one full wake evaluation.
    pub fn set_wake(&mut self, particles: &Particles) {
        let c = &self.committed;
        let body = c.bound_nodes();
        self.wake.replace(particles, body, &c.bound_gamma);
        self.trial.solved = None;
    }

    /// The first wake particle that crossed a body panel during the last solved step, if any: call after a
    /// successful [`PanelMethod::solve`] and before [`PanelMethod::commit`]. The last `skip_tail_panels`
    /// panels are not tested: the newest particles are shed onto the last panel by construction (see the
    /// module docs). The test is [`Wake::first_crossing`]'s.
    pub fn wake_crossing(&self, skip_tail_panels: usize) -> Option<WakeCrossing> {
        let (t_new, _) = self.trial.solved?;
        let (before, after) = (self.committed.bound_nodes(), self.trial.solved_nodes());
        let crossing = self.wake.first_crossing(before, after, skip_tail_panels)?;
        Some(WakeCrossing {
            t: t_new,
            particle: crossing.particle,
            panel: crossing.panel,
            from: crossing.from,
            to: crossing.to,
        })
    }

    /// Mirrors every wake particle that crossed a body panel during the last solved step (the test of
    /// [`PanelMethod::wake_crossing`]) back across that panel's line at the new time, and returns how many
    /// ([`Wake::reflect_crossings`]). Call after a successful solve and before the commit; the loads of that
    /// step saw the unmirrored position.
    pub fn reflect_crossings(&mut self, skip_tail_panels: usize) -> usize {
        if self.trial.solved.is_none() {
            return 0;
        }
        let (before, after) = (self.committed.bound_nodes(), self.trial.solved_nodes());
        self.wake.reflect_crossings(before, after, skip_tail_panels)
    }

    /// Marks for absorption into the bound circulation every wake particle that lies, at the new time of the
    /// last solve, closer to a panel than `within` times that panel's length (dimensionless; the last
    /// `skip_tail_panels` panels, and always the last one, where the near wake is shed, are not tested), and
    /// returns how many ([`Wake::mark_absorbed`]). Call after a successful [`PanelMethod::solve`] and before
    /// [`PanelMethod::commit`], which absorbs them.
    ///
    /// Why: a zero-thickness body enforces no penetration at its collocation points only, so within a
    /// fraction of a panel its discrete field does not resolve a particle's image, and a particle that the
    /// moving body sweeps onto its surface can settle there and, with a small kernel core, induce an
    /// unbounded velocity at a collocation point. Absorbed, the particle and the part of the bound sheet that
    /// images it, whose circulation is opposite, leave the flow together: the far field changes by a dipole of
    /// moment at most 2 Gamma `within` h, which vanishes with the panels. Kelvin's theorem keeps the total
    /// at zero (the bound circulation takes the particle's), and the commit shifts the potential-jump
    /// history as if the particle's circulation had always been bound at its nearest point on the panel
    /// (lumped onto the panel's end nodes), so that neither load model sees an impulsive dmu/dt; the vortex
    /// impulse then jumps by rho Gamma times the particle's distance from that point, at most `within` h.
    pub fn absorb_near_body(&mut self, within: f64, skip_tail_panels: usize) -> usize {
        if self.trial.solved.is_none() {
            return 0;
        }
        let tr = &self.trial;
        let body = tr.solved_nodes();
        self.wake.mark_absorbed(body, &self.work.len, within, skip_tail_panels)
    }

    /// The free wake: particles, velocity history, far-wake manager and evaluator.
    pub fn free_wake(&self) -> &Wake {
        &self.wake
    }

    /// The far-wake manager: what it removed, which particles it froze.
    pub fn far_wake(&self) -> &FarWake {
        self.wake.far_wake()
    }

    /// The committed wake's particles (positions at the committed time).
    pub fn wake(&self) -> &Particles {
        self.wake.particles()
    }

    /// Wake particles mirrored back by [`PanelMethod::reflect_crossings`] since the start.
    pub fn reflections(&self) -> usize {
        self.wake.reflections()
    }

    /// Wake particles absorbed into the bound circulation since the start
    /// ([`PanelMethod::absorb_near_body`]), and their total circulation (m^2/s).
    pub fn absorbed(&self) -> (usize, f64) {
        self.wake.absorbed()
    }

    /// Committed bound vortices at the nodes: positions (m) and circulations (m^2/s), nodes 0..=N. After a
    /// committed step the trailing-edge entry is zero (its vortex was shed); after `start` it holds the
    /// initial flow's trailing-edge vortex.
    pub fn bound_vortices(&self) -> (&[f64], &[f64], &[f64]) {
        let c = &self.committed;
        (&c.bound_x, &c.bound_y, &c.bound_gamma)
    }

    /// Committed circulations (m^2/s): (bound, wake), the wake's including what far-wake management removed;
    /// their sum is Kelvin's constant, zero.
    pub fn circulation(&self) -> (f64, f64) {
        (
            self.committed.bound_gamma.iter().sum(),
            self.wake.particles().total_circulation() + self.wake.far_wake().removed_circulation(),
        )
    }

    /// The particle the last solve would shed: (x (m), y (m), circulation (m^2/s)).
    pub fn shed_particle(&self) -> [f64; 3] {
        self.trial.shed
    }

    /// Loads of the last solve.
    pub fn loads(&self) -> &Loads {
        &self.trial.loads
    }

    /// Linear-solver statistics of the last solve.
    pub fn stats(&self) -> SolveStats {
        self.trial.stats
    }

    /// Node vortex strengths of the last solve (m^2/s), nodes 0..=N (the trailing-edge entry is zero).
    pub fn trial_strengths(&self) -> &[f64] {
        &self.trial.gamma
    }

    fn check(&self, t: f64, body: &BodyKinematics) -> Result<(), FluidError> {
        let nodes = self.n + 1;
        for len in [body.x.len(), body.y.len(), body.u.len(), body.v.len()] {
            if len != nodes {
                return Err(FluidError::NodeCount {
                    expected: nodes,
                    got: len,
                });
            }
        }
        for i in 0..nodes {
            if !(body.x[i].is_finite() && body.y[i].is_finite() && body.u[i].is_finite() && body.v[i].is_finite()) {
                return Err(FluidError::NonFiniteKinematics { t, node: i });
            }
        }
        Ok(())
    }

    /// The commit's binding of the particles the wake absorbed ([`PanelMethod::absorb_near_body`]), once it
    /// has removed them and before the solved step becomes the history: their circulation joins the solved
    /// node vortices, lumped onto the end nodes of each particle's panel in proportion to its nearest point,
    /// and the solved and the committed potential jumps (the history of the next step's dmu/dt) with them.
    fn bind_absorbed(&mut self) {
        let n = self.n;
        let (tr, c) = (&mut self.trial, &mut self.committed);
        for a in self.wake.absorptions() {
            let (j, along, g) = (a.panel, a.along, a.circulation);
            tr.gamma[j] += (1.0 - along) * g;
            tr.gamma[j + 1] += along * g;
            // mu_i = -(Gamma_0 + .. + Gamma_i): the panel itself takes node j's share, every later one all of it.
            for mu in [&mut tr.mu, &mut c.mu1] {
                mu[j] -= (1.0 - along) * g;
                mu[j + 1..n].iter_mut().for_each(|m| *m -= g);
            }
        }
    }
}

/// Velocity (m/s) at (x, y) of a unit point vortex at (xs, ys), the exact kernel used between body
/// vortices and collocation points (always at least half a panel apart on a smooth body).
#[inline(always)]
fn point_vortex(x: f64, y: f64, xs: f64, ys: f64) -> (f64, f64) {
    let dx = x - xs;
    let dy = y - ys;
    let k = INV_2PI / (dx * dx + dy * dy);
    (-dy * k, dx * k)
}
