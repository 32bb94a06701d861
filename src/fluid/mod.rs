//! The unsteady 2D panel method with a free vortex-particle wake (MODEL.md §3).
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
//! - **Free wake**: every particle moves with the local velocity (free stream + body vortices + wake, the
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
//! - **Loads**, [`LoadModel::VortexForce`] (`fluid.load_model = "vortex-force"`): the forces on the discrete vortices, so that their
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
//!   [`LoadModel::Pressure`] (the default) is the lumped-vortex Bernoulli pressure jump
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
//! wake's trial positions at the new time are convected and handed to the evaluator once per new time),
//! then [`PanelMethod::commit`]. Nothing allocates after construction as long as the wake stays within its
//! capacity (beyond it, `solve` returns [`FluidError::WakeFull`]).

mod added_mass;
pub mod linear;
pub mod plate;
pub mod shedding;
mod state;
pub mod theory;

pub use added_mass::{AddedMass, added_mass};
pub use state::FluidState;

use crate::config::LinearSolver;
use crate::wake::far::min_max;
use crate::wake::{DirectSum, FarWake, FarWakeParams, Kernel, Particles, WakeVelocity};
use linear::{DenseLu, NewtonInverse};
use nalgebra::{DMatrix, DVector};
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
    fn with_nodes(nodes: usize) -> Self {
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

/// Calibration factor kappa of the leading-edge vortex for `panels` equal panels: the discrete steady
/// flat-plate solution's leading node vortex is kappa * 2 A sqrt(h) where the continuous sheet's exact
/// integral over the first panel (of the effective plate, see [`le_singularity`]) is 2 A sqrt(h) to leading
/// order. The self-similar leading-edge singularity is resolved by the same discrete pattern at every panel
/// size, so kappa tends to a constant (about 0.80) instead of 1 as panels are refined.
pub fn le_calibration(panels: usize) -> f64 {
    let n = panels;
    let h = 1.0 / n as f64;
    // Unit chord along +x, stream (1, 1): angle of attack 1 in the linear theory, A = 2 U alpha sqrt(c) = 2.
    let mut a = DMatrix::zeros(n, n);
    let mut b = DVector::zeros(n);
    for j in 0..n {
        let cx = (j as f64 + 0.5) * h;
        for i in 0..n {
            let (_, v) = point_vortex(cx, 0.0, i as f64 * h, 0.0);
            a[(j, i)] = v;
        }
        b[j] = -1.0;
    }
    let mut lu = DenseLu::new(n);
    assert!(lu.factor(&a), "the steady plate system is regular");
    lu.solve_in_place(&mut b);
    b[0].abs() / (2.0 * 2.0 * h.sqrt())
}

/// Strength A of the leading-edge singularity gamma ~ A / sqrt(xi) (m^1.5/s) from the leading node vortex
/// `g0` (m^2/s), the first panel length `h0` (m) and the calibration `kappa` of [`le_calibration`].
///
/// Node vortex k stands for the sheet over [k h, (k+1) h] of an effective plate whose leading edge is a
/// quarter panel ahead of node 0 (vortices at the nodes with midpoint collocation are the classical
/// quarter/three-quarter lumped-vortex scheme shifted by a quarter panel), hence g0 = kappa 2 A sqrt(h0).
pub fn le_singularity(g0: f64, h0: f64, kappa: f64) -> f64 {
    g0 / (2.0 * kappa * h0.sqrt())
}

/// The unsteady panel method: owns the wake, its velocity evaluator, the workspaces and the history.
pub struct PanelMethod {
    p: FluidParams,
    n: usize,
    le_kappa: f64,
    evaluator: Box<dyn WakeVelocity>,
    capacity: usize,
    far: FarWake,
    reflections: usize,
    /// Particles absorbed into the bound circulation since the start, and their circulation (m^2/s).
    absorbed_total: (usize, f64),

    // Committed state at time t_c.
    started: bool,
    t_c: f64,
    dt_c: f64,
    wake: Particles,
    wake_u: Vec<f64>,
    wake_v: Vec<f64>,
    wake_u_old: Vec<f64>,
    wake_v_old: Vec<f64>,
    n_old: usize,
    mu1: Vec<f64>,
    mu2: Vec<f64>,
    history: usize,
    te_c: [f64; 2],
    /// The particle shed by the last committed step: (x (m), y (m), circulation (m^2/s)).
    shed_c: [f64; 3],
    bound_x: Vec<f64>,
    bound_y: Vec<f64>,
    bound_g: Vec<f64>,
    inv_c: DMatrix<f64>,
    have_inverse: bool,

    // Trial state of the last solve.
    trial: Particles,
    trial_key: Option<(f64, f64)>,
    solved: Option<(f64, f64)>,
    shed: [f64; 3],
    /// Particles of the trial wake that join the bound circulation at the commit: (particle, panel, the
    /// fraction along the panel of the particle's nearest point on it, circulation (m^2/s)).
    absorbing: Vec<(usize, usize, f64, f64)>,
    gamma: Vec<f64>,
    mu: Vec<f64>,
    node_x: Vec<f64>,
    node_y: Vec<f64>,
    loads: Loads,
    stats: SolveStats,

    // Scratch.
    tx: Vec<f64>,
    ty: Vec<f64>,
    nx: Vec<f64>,
    ny: Vec<f64>,
    len: Vec<f64>,
    cx: Vec<f64>,
    cy: Vec<f64>,
    vcx: Vec<f64>,
    vcy: Vec<f64>,
    uw: Vec<f64>,
    vw: Vec<f64>,
    un: Vec<f64>,
    vn: Vec<f64>,
    a: DMatrix<f64>,
    tang: DMatrix<f64>,
    rhs: DVector<f64>,
    sol: DVector<f64>,
    lu: DenseLu,
    inv: DMatrix<f64>,
    newton: NewtonInverse,
}

impl PanelMethod {
    /// A panel method for a body of `nodes` nodes (nodes - 1 panels, at least 2), with room for
    /// `wake_capacity` particles, evaluating wake velocities with `evaluator`.
    pub fn new(params: FluidParams, nodes: usize, wake_capacity: usize, evaluator: Box<dyn WakeVelocity>) -> Self {
        assert!(nodes >= 3, "the panel method needs at least 2 panels");
        let n = nodes - 1;
        let m = n + 1;
        let zn = || vec![0.0; n];
        PanelMethod {
            p: params,
            n,
            le_kappa: le_calibration(n),
            evaluator,
            capacity: wake_capacity,
            far: FarWake::new(params.far_wake, wake_capacity),
            reflections: 0,
            absorbed_total: (0, 0.0),
            started: false,
            t_c: 0.0,
            dt_c: 0.0,
            wake: Particles::with_capacity(wake_capacity),
            wake_u: Vec::with_capacity(wake_capacity),
            wake_v: Vec::with_capacity(wake_capacity),
            wake_u_old: Vec::with_capacity(wake_capacity),
            wake_v_old: Vec::with_capacity(wake_capacity),
            n_old: 0,
            mu1: zn(),
            mu2: zn(),
            history: 0,
            te_c: [0.0; 2],
            shed_c: [0.0; 3],
            bound_x: vec![0.0; nodes],
            bound_y: vec![0.0; nodes],
            bound_g: vec![0.0; nodes],
            inv_c: DMatrix::zeros(m, m),
            have_inverse: false,
            trial: Particles::with_capacity(wake_capacity),
            trial_key: None,
            solved: None,
            shed: [0.0; 3],
            absorbing: Vec::with_capacity(wake_capacity),
            gamma: vec![0.0; nodes],
            mu: zn(),
            node_x: vec![0.0; nodes],
            node_y: vec![0.0; nodes],
            loads: Loads::with_nodes(nodes),
            stats: SolveStats::default(),
            tx: zn(),
            ty: zn(),
            nx: zn(),
            ny: zn(),
            len: zn(),
            cx: zn(),
            cy: zn(),
            vcx: zn(),
            vcy: zn(),
            uw: zn(),
            vw: zn(),
            un: zn(),
            vn: zn(),
            a: DMatrix::zeros(m, m),
            tang: DMatrix::zeros(n, m),
            rhs: DVector::zeros(m),
            sol: DVector::zeros(m),
            lu: DenseLu::new(m),
            inv: DMatrix::zeros(m, m),
            newton: NewtonInverse::new(m),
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
        self.geometry(t, body)?;
        self.wake.clear();
        self.trial.clear();
        self.wake_u.clear();
        self.wake_v.clear();
        self.wake_u_old.clear();
        self.wake_v_old.clear();
        self.n_old = 0;
        self.trial_key = None;
        self.solved = None;
        self.have_inverse = false;
        let n = self.n;
        let [ux, uy] = self.p.stream_velocity;
        for j in 0..n {
            for i in 0..=n {
                let (u, v) = point_vortex(self.cx[j], self.cy[j], body.x[i], body.y[i]);
                self.a[(j, i)] = self.nx[j] * u + self.ny[j] * v;
            }
            self.rhs[j] = self.nx[j] * (self.vcx[j] - ux) + self.ny[j] * (self.vcy[j] - uy);
        }
        for i in 0..=n {
            self.a[(n, i)] = 1.0;
        }
        self.rhs[n] = 0.0;
        if !self.lu.factor(&self.a) {
            return Err(FluidError::SingularSystem { t });
        }
        self.lu.solve_in_place(&mut self.rhs);
        let mut acc = 0.0;
        for j in 0..n {
            acc += self.rhs[j];
            self.mu1[j] = -acc;
        }
        self.mu2.copy_from_slice(&self.mu1);
        for i in 0..=n {
            self.bound_g[i] = self.rhs[i];
        }
        self.bound_x.copy_from_slice(body.x);
        self.bound_y.copy_from_slice(body.y);
        self.history = 1;
        self.t_c = t;
        self.dt_c = 0.0;
        self.te_c = [body.x[n], body.y[n]];
        self.shed_c = [body.x[n], body.y[n], 0.0];
        self.started = true;
        Ok(())
    }

    /// Solves the flow for the body state at `t_new` = committed time + `dt` (s) and returns its loads.
    /// May be repeated within a step (coupling iterations) without changing the committed state.
    pub fn solve(&mut self, t_new: f64, dt: f64, body: &BodyKinematics) -> Result<&Loads, FluidError> {
        if !self.started {
            return Err(FluidError::NotStarted);
        }
        if !(dt > 0.0 && dt.is_finite()) {
            return Err(FluidError::InvalidStep { t: t_new, dt });
        }
        self.check(t_new, body)?;
        if self.wake.len() >= self.capacity {
            return Err(FluidError::WakeFull {
                t: t_new,
                capacity: self.capacity,
            });
        }
        self.absorbing.clear();
        self.prepare_wake(dt, body);
        self.geometry(t_new, body)?;
        let n = self.n;
        let [ux, uy] = self.p.stream_velocity;
        let f = self.p.shed_fraction;
        let (xte, yte) = (body.x[n], body.y[n]);
        let h = self.len[n - 1];
        // The trailing edge's path relative to the far fluid over the step, reversed.
        let (px, py) = (self.te_c[0] - xte + ux * dt, self.te_c[1] - yte + uy * dt);
        // The particle goes f of that path behind a point `ahead` ahead of the node on the last panel.
        let ahead = match self.p.shedding {
            Shedding::QuarterPanel => QUARTER_PANEL_OFFSET * h,
            Shedding::Lattice => {
                let spacing = px.hypot(py) / h;
                let first_step = self.new_particle_weight(dt);
                (0.5 + f * spacing - shedding::lattice_distance(spacing, first_step)) * h
            }
        };
        let sx = xte + f * px - ahead * self.tx[n - 1];
        let sy = yte + f * py - ahead * self.ty[n - 1];

        // Wake velocity at the collocation points (trial wake at t_new).
        self.uw.fill(0.0);
        self.vw.fill(0.0);
        if !self.trial.is_empty() {
            self.evaluator
                .add_velocity(&self.cx, &self.cy, &mut self.uw, &mut self.vw);
        }

        let kernel = self.p.kernel;
        for j in 0..n {
            let (cx, cy) = (self.cx[j], self.cy[j]);
            for i in 0..n {
                let (u, v) = point_vortex(cx, cy, body.x[i], body.y[i]);
                self.a[(j, i)] = self.nx[j] * u + self.ny[j] * v;
                self.tang[(j, i)] = self.tx[j] * u + self.ty[j] * v;
            }
            let (u, v) = kernel.velocity(cx, cy, sx, sy, 1.0);
            self.a[(j, n)] = self.nx[j] * u + self.ny[j] * v;
            self.tang[(j, n)] = self.tx[j] * u + self.ty[j] * v;
            let rx = self.vcx[j] - ux - self.uw[j];
            let ry = self.vcy[j] - uy - self.vw[j];
            self.rhs[j] = self.nx[j] * rx + self.ny[j] * ry;
        }
        for i in 0..=n {
            self.a[(n, i)] = 1.0;
        }
        self.rhs[n] = -self.wake.total_circulation() - self.far.removed_circulation();

        self.solve_system(t_new)?;

        // Strengths.
        for i in 0..n {
            self.gamma[i] = self.sol[i];
        }
        self.gamma[n] = 0.0;
        let gs = self.sol[n];
        self.shed = [sx, sy, gs];
        let mut acc = 0.0;
        for j in 0..n {
            acc += self.gamma[j];
            self.mu[j] = -acc;
        }
        if !(acc.is_finite() && gs.is_finite()) {
            return Err(FluidError::NonFiniteSolution { t: t_new });
        }

        // Time-derivative weights of mu following the panels (backward differences).
        let (c0, c1, c2) = if self.history >= 2 && self.dt_c > 0.0 {
            let (h1, h2) = (dt, self.dt_c);
            (
                (2.0 * h1 + h2) / (h1 * (h1 + h2)),
                -(h1 + h2) / (h1 * h2),
                h1 / (h2 * (h1 + h2)),
            )
        } else {
            (1.0 / dt, -1.0 / dt, 0.0)
        };

        let rho = self.p.density;
        if self.p.load_model == LoadModel::VortexForce {
            self.un.fill(ux);
            self.vn.fill(uy);
            if !self.trial.is_empty() {
                self.evaluator
                    .add_velocity(&body.x[..n], &body.y[..n], &mut self.un, &mut self.vn);
            }
            for i in 0..n {
                let (xi, yi) = (body.x[i], body.y[i]);
                let (mut u, mut v) = kernel.velocity(xi, yi, sx, sy, gs);
                for k in 0..n {
                    if k != i {
                        let (du, dv) = point_vortex(xi, yi, body.x[k], body.y[k]);
                        u += du * self.gamma[k];
                        v += dv * self.gamma[k];
                    }
                }
                self.un[i] += u - body.u[i];
                self.vn[i] += v - body.v[i];
            }
        }
        let loads = &mut self.loads;
        loads.fx.fill(0.0);
        loads.fy.fill(0.0);
        if self.p.load_model == LoadModel::VortexForce {
            let mut tangential = [0.0; 2];
            for j in 0..n {
                let dmu = c0 * self.mu[j] + c1 * self.mu1[j] + c2 * self.mu2[j];
                let fxj = 0.5 * rho * dmu * self.len[j] * self.nx[j];
                let fyj = 0.5 * rho * dmu * self.len[j] * self.ny[j];
                loads.fx[j] += fxj;
                loads.fy[j] += fyj;
                loads.fx[j + 1] += fxj;
                loads.fy[j + 1] += fyj;
                // Kutta-Joukowski on node vortex j, rho Gamma (w x e_z), w its velocity relative to the body.
                let g = rho * self.gamma[j];
                let (mut kx, mut ky) = (g * self.vn[j], -g * self.un[j]);
                let ft = kx * self.tx[j] + ky * self.ty[j];
                if !self.p.leading_edge_suction {
                    kx -= ft * self.tx[j];
                    ky -= ft * self.ty[j];
                } else {
                    tangential[0] += ft * self.tx[j];
                    tangential[1] += ft * self.ty[j];
                }
                loads.fx[j] += kx;
                loads.fy[j] += ky;
                loads.pressure_jump[j] = rho * dmu + (kx * self.nx[j] + ky * self.ny[j]) / self.len[j];
            }
            // Creating the shed particle at s rather than at the trailing-edge node, where the potential-jump
            // term books the bound circulation's loss: rho (Gamma_s / dt) (r_N - s) x e_z.
            let g = rho * c0 * gs;
            let (dx, dy) = (xte - sx, yte - sy);
            let (mut cx, mut cy) = (g * dy, -g * dx);
            let [px, py, pg] = self.shed_c;
            let g = rho * c2 * pg;
            let (dx, dy) = (xte - px, yte - py);
            cx -= g * dy;
            cy += g * dx;
            loads.fx[n] += cx;
            loads.fy[n] += cy;
            loads.suction = tangential;
        } else {
            for j in 0..n {
                let mut vt = self.tx[j] * (ux + self.uw[j]) + self.ty[j] * (uy + self.vw[j]);
                for i in 0..=n {
                    vt += self.tang[(j, i)] * self.sol[i];
                }
                let vbt = self.tx[j] * self.vcx[j] + self.ty[j] * self.vcy[j];
                let dmu = c0 * self.mu[j] + c1 * self.mu1[j] + c2 * self.mu2[j];
                let dp = rho * (dmu - (vt - vbt) * self.gamma[j] / self.len[j]);
                loads.pressure_jump[j] = dp;
                let fxj = 0.5 * dp * self.len[j] * self.nx[j];
                let fyj = 0.5 * dp * self.len[j] * self.ny[j];
                loads.fx[j] += fxj;
                loads.fy[j] += fyj;
                loads.fx[j + 1] += fxj;
                loads.fy[j + 1] += fyj;
            }
            loads.suction = [0.0; 2];
            if self.p.leading_edge_suction {
                let a = le_singularity(self.gamma[0], self.len[0], self.le_kappa);
                let s = 0.25 * PI * rho * a * a;
                loads.suction = [-s * self.tx[0], -s * self.ty[0]];
                loads.fx[0] += loads.suction[0];
                loads.fy[0] += loads.suction[1];
            }
        }
        let (mut fx, mut fy, mut power) = (0.0, 0.0, 0.0);
        for i in 0..=n {
            fx += loads.fx[i];
            fy += loads.fy[i];
            power -= loads.fx[i] * body.u[i] + loads.fy[i] * body.v[i];
        }
        loads.force = [fx, fy];
        loads.power = power;
        loads.bound_circulation = acc;
        loads.shed_circulation = gs;
        loads.x.copy_from_slice(body.x);
        loads.y.copy_from_slice(body.y);
        if !(fx.is_finite() && fy.is_finite() && power.is_finite()) {
            return Err(FluidError::NonFiniteSolution { t: t_new });
        }
        self.node_x.copy_from_slice(body.x);
        self.node_y.copy_from_slice(body.y);
        self.solved = Some((t_new, dt));
        Ok(&self.loads)
    }

    /// Accepts the last solve: the shed particle joins the wake, the wake moves to its positions at the new
    /// time, the velocities for its next convection are evaluated, and the history advances. Does nothing
    /// when there is no solve to accept.
    pub fn commit(&mut self) {
        let Some((t_new, dt)) = self.solved.take() else {
            return;
        };
        let n = self.n;
        // The trial wake (positions at t_new) is what the evaluator holds; it becomes the wake, so that its
        // velocities take the evaluator's self path (O(N) for the multipole method).
        let previous = self.wake.len();
        self.wake.x.clear();
        self.wake.x.extend_from_slice(&self.trial.x);
        self.wake.y.clear();
        self.wake.y.extend_from_slice(&self.trial.y);
        std::mem::swap(&mut self.wake_u, &mut self.wake_u_old);
        std::mem::swap(&mut self.wake_v, &mut self.wake_v_old);
        self.n_old = previous;
        let [ux, uy] = self.p.stream_velocity;
        self.wake_u.clear();
        self.wake_u.resize(previous, ux);
        self.wake_v.clear();
        self.wake_v.resize(previous, uy);
        if previous > 0 {
            // The frozen flags of the last management still index these particles.
            let frozen = self.far.frozen();
            if frozen.is_empty() {
                self.evaluator
                    .add_velocity(&self.wake.x, &self.wake.y, &mut self.wake_u, &mut self.wake_v);
            } else {
                self.evaluator.add_velocity_skipping(
                    &self.wake.x,
                    &self.wake.y,
                    frozen,
                    &mut self.wake_u,
                    &mut self.wake_v,
                );
            }
        }
        self.remove_absorbed();
        let [sx, sy, gs] = self.shed;
        self.wake.push(sx, sy, gs);
        if self.p.far_wake.is_active() {
            // The new velocities and the previous ones are compacted with the particles (a merged particle
            // takes the circulation-weighted mean of both pairs); the shed particle has neither yet.
            self.far.apply_with_history(
                &mut self.wake,
                &mut [
                    &mut self.wake_u,
                    &mut self.wake_v,
                    &mut self.wake_u_old,
                    &mut self.wake_v_old,
                ],
                &self.node_x,
                &self.node_y,
            );
            self.n_old = self.wake_u_old.len();
        }
        let m = self.wake.len();
        // The shed particle in the field of the trial wake (inside the body's focus box: cheap).
        let (mut u_shed, mut v_shed) = ([ux], [uy]);
        if previous > 0 {
            self.evaluator.add_velocity(&[sx], &[sy], &mut u_shed, &mut v_shed);
        }
        self.wake_u.push(u_shed[0]);
        self.wake_v.push(v_shed[0]);
        debug_assert_eq!(self.wake_u.len(), m);
        let frozen = self.far.frozen();
        let kernel = self.p.kernel;
        for k in 0..m {
            if frozen.get(k).copied().unwrap_or(false) {
                self.wake_u[k] = 0.0;
                self.wake_v[k] = 0.0;
                continue;
            }
            let (x, y) = (self.wake.x[k], self.wake.y[k]);
            let (mut u, mut v) = kernel.velocity(x, y, sx, sy, gs);
            for i in 0..n {
                let (du, dv) = kernel.velocity(x, y, self.node_x[i], self.node_y[i], self.gamma[i]);
                u += du;
                v += dv;
            }
            self.wake_u[k] += u;
            self.wake_v[k] += v;
        }

        self.bind_absorbed();
        self.mu2.copy_from_slice(&self.mu1);
        self.mu1.copy_from_slice(&self.mu);
        self.history = (self.history + 1).min(2);
        self.te_c = [self.node_x[n], self.node_y[n]];
        self.shed_c = self.shed;
        self.bound_x.copy_from_slice(&self.node_x);
        self.bound_y.copy_from_slice(&self.node_y);
        self.bound_g.copy_from_slice(&self.gamma);
        if self.p.linear_solver == LinearSolver::NewtonInverse {
            self.inv_c.copy_from(&self.inv);
            self.have_inverse = true;
        }
        self.t_c = t_new;
        self.dt_c = dt;
        self.trial_key = None;
    }

    /// Replaces the committed wake by `particles` (at most the capacity; the rest is dropped) and evaluates
    /// their velocities, e.g. to restart from a snapshot or to benchmark a large wake. The next solve keeps
    /// the total circulation at the new wake's opposite (Kelvin from here on). Allocates nothing within
    /// capacity but costs one full wake evaluation.
    pub fn set_wake(&mut self, particles: &Particles) {
        let m = particles.len().min(self.capacity);
        self.wake.clear();
        for k in 0..m {
            self.wake.push(particles.x[k], particles.y[k], particles.gamma[k]);
        }
        self.evaluator.prepare(&self.wake);
        self.far.reset();
        let [ux, uy] = self.p.stream_velocity;
        self.wake_u.clear();
        self.wake_u.resize(m, ux);
        self.wake_v.clear();
        self.wake_v.resize(m, uy);
        self.evaluator
            .add_velocity(&self.wake.x, &self.wake.y, &mut self.wake_u, &mut self.wake_v);
        let kernel = self.p.kernel;
        for k in 0..m {
            for i in 0..=self.n {
                let (du, dv) = kernel.velocity(
                    self.wake.x[k],
                    self.wake.y[k],
                    self.bound_x[i],
                    self.bound_y[i],
                    self.bound_g[i],
                );
                self.wake_u[k] += du;
                self.wake_v[k] += dv;
            }
        }
        self.n_old = 0;
        self.trial_key = None;
        self.solved = None;
    }

    /// The first wake particle that crossed a body panel during the last solved step, if any: call after a
    /// successful [`PanelMethod::solve`] and before [`PanelMethod::commit`].
    ///
    /// The test: for each panel, the particle's coordinates in the panel's own frame (origin at its head-side
    /// node, axes along and normal to it) at the committed time and at the new time; the particle crossed when
    /// its normal coordinate changes sign and the tangential coordinate, interpolated to the sign change, lies
    /// within the panel. Exact for a panel that translates and a particle that moves straight; a good
    /// approximation over one small step otherwise. The last `skip_tail_panels` panels are not tested: the
    /// newest particles are shed onto the last panel by construction (see the module docs). A
    /// bounding-box test of the particle's path against the body first keeps the cost at a few comparisons
    /// for the particles away from the body, so the check adds O(M) to a step whose wake evaluation is
    /// already O(M).
    pub fn wake_crossing(&self, skip_tail_panels: usize) -> Option<WakeCrossing> {
        let (t_new, _) = self.solved?;
        let (k, j, _) = self.find_crossing(skip_tail_panels, 0)?;
        Some(WakeCrossing {
            t: t_new,
            particle: k,
            panel: j,
            from: [self.wake.x[k], self.wake.y[k]],
            to: [self.trial.x[k], self.trial.y[k]],
        })
    }

    /// Mirrors every wake particle that crossed a body panel during the last solved step (the test of
    /// [`PanelMethod::wake_crossing`]) back across that panel's line at the new time, and returns how many.
    /// A zero-thickness body enforces no penetration only at its collocation points, so a particle of an old,
    /// slow near wake that the moving body sweeps into can jump across it in one step; mirrored, it keeps
    /// its circulation on the side it came from. Call after a successful solve and before the commit; the
    /// loads of that step saw the unmirrored position.
    pub fn reflect_crossings(&mut self, skip_tail_panels: usize) -> usize {
        let mut count = 0;
        let mut from = 0;
        while let Some((k, j, e1)) = self.find_crossing(skip_tail_panels, from) {
            let (dx, dy) = (self.node_x[j + 1] - self.node_x[j], self.node_y[j + 1] - self.node_y[j]);
            let l = dx.hypot(dy);
            self.trial.x[k] += 2.0 * e1 * dy / l;
            self.trial.y[k] -= 2.0 * e1 * dx / l;
            count += 1;
            from = k + 1;
        }
        self.reflections += count;
        count
    }

    /// Wake particles mirrored back by [`PanelMethod::reflect_crossings`] since the start.
    pub fn reflections(&self) -> usize {
        self.reflections
    }

    /// Marks for absorption into the bound circulation every wake particle that lies, at the new time of the
    /// last solve, closer to a panel than `within` times that panel's length (dimensionless; the last
    /// `skip_tail_panels` panels, and always the last one, where the near wake is shed, are not tested), and
    /// returns how many. Call after a successful [`PanelMethod::solve`] and before [`PanelMethod::commit`],
    /// which absorbs them.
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
        self.absorbing.clear();
        if self.solved.is_none() || within <= 0.0 || self.trial.len() != self.wake.len() {
            return 0;
        }
        let n = self.n;
        // The trailing-edge node carries no vortex to lump onto: the last panel is never tested.
        let tested = n.saturating_sub(skip_tail_panels.max(1));
        if tested == 0 {
            return 0;
        }
        let (xs, ys) = (&self.node_x[..=tested], &self.node_y[..=tested]);
        let reach = within * self.len[..tested].iter().fold(0.0_f64, |a, &l| a.max(l));
        let ((lo_x, hi_x), (lo_y, hi_y)) = (min_max(xs), min_max(ys));
        for k in 0..self.trial.len() {
            let (px, py) = (self.trial.x[k], self.trial.y[k]);
            if px < lo_x - reach || px > hi_x + reach || py < lo_y - reach || py > hi_y + reach {
                continue;
            }
            // The panel nearest in units of its own length.
            let mut best: Option<(usize, f64, f64)> = None;
            for j in 0..tested {
                let (ax, ay) = (xs[j], ys[j]);
                let (dx, dy) = (xs[j + 1] - ax, ys[j + 1] - ay);
                let l2 = dx * dx + dy * dy;
                let along = (((px - ax) * dx + (py - ay) * dy) / l2).clamp(0.0, 1.0);
                let (ex, ey) = (px - ax - along * dx, py - ay - along * dy);
                let ratio = (ex * ex + ey * ey).sqrt() / l2.sqrt();
                if ratio < within && best.is_none_or(|(_, _, r)| ratio < r) {
                    best = Some((j, along, ratio));
                }
            }
            if let Some((j, along, _)) = best {
                self.absorbing.push((k, j, along, self.trial.gamma[k]));
            }
        }
        self.absorbing.len()
    }

    /// Wake particles absorbed into the bound circulation since the start
    /// ([`PanelMethod::absorb_near_body`]), and their total circulation (m^2/s).
    pub fn absorbed(&self) -> (usize, f64) {
        self.absorbed_total
    }

    /// The committed wake's per-particle arrays: positions, circulations and both velocity histories.
    fn wake_arrays(&mut self) -> [&mut Vec<f64>; 7] {
        [
            &mut self.wake.x,
            &mut self.wake.y,
            &mut self.wake.gamma,
            &mut self.wake_u,
            &mut self.wake_v,
            &mut self.wake_u_old,
            &mut self.wake_v_old,
        ]
    }

    /// The commit's first part of [`PanelMethod::absorb_near_body`], once the committed wake's velocities
    /// are evaluated: the marked particles leave the wake and its two velocity histories. Their contribution
    /// to the other particles' next convection, already evaluated, stays for that one step, as a far-wake
    /// merge's does.
    fn remove_absorbed(&mut self) {
        if self.absorbing.is_empty() {
            return;
        }
        // Every array covers the committed wake here (its velocities were just evaluated).
        let m = self.wake.len();
        let (mut next, mut keep) = (0, 0);
        for i in 0..m {
            if self.absorbing.get(next).is_some_and(|a| a.0 == i) {
                next += 1;
                continue;
            }
            for a in self.wake_arrays() {
                a[keep] = a[i];
            }
            keep += 1;
        }
        for a in self.wake_arrays() {
            a.truncate(keep);
        }
        self.n_old = self.wake_u_old.len();
    }

    /// The commit's second part of [`PanelMethod::absorb_near_body`], before the solved step becomes the
    /// history: the absorbed circulation joins the solved node vortices, lumped onto the end nodes of each
    /// particle's panel in proportion to its nearest point, and the solved and the committed potential jumps
    /// (the history of the next step's dmu/dt) with them.
    fn bind_absorbed(&mut self) {
        let n = self.n;
        for &(_, j, along, g) in &self.absorbing {
            self.gamma[j] += (1.0 - along) * g;
            self.gamma[j + 1] += along * g;
            // mu_i = -(Gamma_0 + .. + Gamma_i): the panel itself takes node j's share, every later one all of it.
            for mu in [&mut self.mu, &mut self.mu1] {
                mu[j] -= (1.0 - along) * g;
                mu[j + 1..n].iter_mut().for_each(|m| *m -= g);
            }
            self.absorbed_total.0 += 1;
            self.absorbed_total.1 += g;
        }
        self.absorbing.clear();
    }

    /// The first particle from index `from` on that crossed one of the panels but the last `skip_tail_panels`
    /// during the last solved step: (particle, panel, its normal coordinate at the new time (m)).
    fn find_crossing(&self, skip_tail_panels: usize, from: usize) -> Option<(usize, usize, f64)> {
        self.solved?;
        let n = self.n;
        let tested = n.saturating_sub(skip_tail_panels);
        if tested == 0 || self.trial.len() != self.wake.len() {
            return None;
        }
        let (mut lo_x, mut lo_y) = (f64::INFINITY, f64::INFINITY);
        let (mut hi_x, mut hi_y) = (f64::NEG_INFINITY, f64::NEG_INFINITY);
        let mut margin: f64 = 0.0;
        for i in 0..=tested {
            for (x, y) in [(self.bound_x[i], self.bound_y[i]), (self.node_x[i], self.node_y[i])] {
                lo_x = lo_x.min(x);
                lo_y = lo_y.min(y);
                hi_x = hi_x.max(x);
                hi_y = hi_y.max(y);
            }
            if i > 0 {
                let l = (self.node_x[i] - self.node_x[i - 1]).hypot(self.node_y[i] - self.node_y[i - 1]);
                margin = margin.max(l);
            }
        }
        let (lo_x, lo_y, hi_x, hi_y) = (lo_x - margin, lo_y - margin, hi_x + margin, hi_y + margin);
        let local = |bx: &[f64], by: &[f64], j: usize, px: f64, py: f64| {
            let (ax, ay) = (bx[j], by[j]);
            let (dx, dy) = (bx[j + 1] - ax, by[j + 1] - ay);
            let l2 = dx * dx + dy * dy;
            let (rx, ry) = (px - ax, py - ay);
            // Tangential coordinate as a fraction of the panel, normal coordinate in metres.
            ((rx * dx + ry * dy) / l2, (dx * ry - dy * rx) / l2.sqrt())
        };
        for k in from..self.wake.len() {
            let (x0, y0) = (self.wake.x[k], self.wake.y[k]);
            let (x1, y1) = (self.trial.x[k], self.trial.y[k]);
            if x0.max(x1) < lo_x || x0.min(x1) > hi_x || y0.max(y1) < lo_y || y0.min(y1) > hi_y {
                continue;
            }
            for j in 0..tested {
                let (s0, e0) = local(&self.bound_x, &self.bound_y, j, x0, y0);
                let (s1, e1) = local(&self.node_x, &self.node_y, j, x1, y1);
                if e0 * e1 < 0.0 {
                    let lambda = e0 / (e0 - e1);
                    let s = s0 + lambda * (s1 - s0);
                    if (0.0..=1.0).contains(&s) {
                        return Some((k, j, e1));
                    }
                }
            }
        }
        None
    }

    /// The far-wake manager: what it removed, which particles it froze.
    pub fn far_wake(&self) -> &FarWake {
        &self.far
    }

    /// The committed wake (positions at the committed time).
    pub fn wake(&self) -> &Particles {
        &self.wake
    }

    /// Committed time (s).
    pub fn time(&self) -> f64 {
        self.t_c
    }

    /// Committed bound vortices at the nodes: positions (m) and circulations (m^2/s), nodes 0..=N. After a
    /// committed step the trailing-edge entry is zero (its vortex was shed); after `start` it holds the
    /// initial flow's trailing-edge vortex.
    pub fn bound_vortices(&self) -> (&[f64], &[f64], &[f64]) {
        (&self.bound_x, &self.bound_y, &self.bound_g)
    }

    /// Committed circulations (m^2/s): (bound, wake), the wake's including what far-wake management removed;
    /// their sum is Kelvin's constant, zero.
    pub fn circulation(&self) -> (f64, f64) {
        (
            self.bound_g.iter().sum(),
            self.wake.total_circulation() + self.far.removed_circulation(),
        )
    }

    /// The particle the last solve would shed: (x (m), y (m), circulation (m^2/s)).
    pub fn shed_particle(&self) -> [f64; 3] {
        self.shed
    }

    /// Loads of the last solve.
    pub fn loads(&self) -> &Loads {
        &self.loads
    }

    /// Linear-solver statistics of the last solve.
    pub fn stats(&self) -> SolveStats {
        self.stats
    }

    /// Node vortex strengths of the last solve (m^2/s), nodes 0..=N (the trailing-edge entry is zero).
    pub fn trial_strengths(&self) -> &[f64] {
        &self.gamma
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

    fn geometry(&mut self, t: f64, body: &BodyKinematics) -> Result<(), FluidError> {
        for j in 0..self.n {
            let dx = body.x[j + 1] - body.x[j];
            let dy = body.y[j + 1] - body.y[j];
            let l = dx.hypot(dy);
            if l.is_nan() || l <= 0.0 {
                return Err(FluidError::DegeneratePanel { t, panel: j });
            }
            self.len[j] = l;
            self.tx[j] = dx / l;
            self.ty[j] = dy / l;
            self.nx[j] = -dy / l;
            self.ny[j] = dx / l;
            self.cx[j] = 0.5 * (body.x[j] + body.x[j + 1]);
            self.cy[j] = 0.5 * (body.y[j] + body.y[j + 1]);
            self.vcx[j] = 0.5 * (body.u[j] + body.u[j + 1]);
            self.vcy[j] = 0.5 * (body.v[j] + body.v[j + 1]);
        }
        Ok(())
    }

    /// Variable-step Adams–Bashforth weights (b1, b0) on the last and the previous velocity for a step `dt`
    /// (s) after the committed one.
    fn adams_bashforth_weights(&self, dt: f64) -> (f64, f64) {
        let r = if self.dt_c > 0.0 { dt / self.dt_c } else { 0.0 };
        (1.0 + 0.5 * r, -0.5 * r)
    }

    /// A new particle's first convection step in units of its velocity times `dt`: forward Euler (1) for
    /// the pressure loads; for the vortex-force loads the Adams–Bashforth weight b1 on a zero previous
    /// velocity, the same weights as every other particle, so that each pair's velocities cancel in the
    /// impulse (see the module docs).
    fn new_particle_weight(&self, dt: f64) -> f64 {
        match self.p.load_model {
            LoadModel::Pressure => 1.0,
            LoadModel::VortexForce => self.adams_bashforth_weights(dt).0,
        }
    }

    /// Convects the committed wake to its trial positions at the committed time + dt (explicit, so they do
    /// not depend on the body state) and hands them to the evaluator, once per new (t, dt).
    fn prepare_wake(&mut self, dt: f64, body: &BodyKinematics) {
        let key = (self.t_c, dt);
        if self.trial_key == Some(key) {
            return;
        }
        let m = self.wake.len();
        self.trial.x.clear();
        self.trial.y.clear();
        self.trial.gamma.clear();
        self.trial.gamma.extend_from_slice(&self.wake.gamma);
        let (b1, b0) = self.adams_bashforth_weights(dt);
        let first = self.new_particle_weight(dt);
        let frozen = self.far.frozen();
        for k in 0..m {
            let (du, dv) = if frozen.get(k).copied().unwrap_or(false) {
                (0.0, 0.0)
            } else if k < self.n_old {
                (
                    b1 * self.wake_u[k] + b0 * self.wake_u_old[k],
                    b1 * self.wake_v[k] + b0 * self.wake_v_old[k],
                )
            } else {
                (first * self.wake_u[k], first * self.wake_v[k])
            };
            self.trial.x.push(self.wake.x[k] + dt * du);
            self.trial.y.push(self.wake.y[k] + dt * dv);
        }
        self.evaluator.prepare(&self.trial);
        // Every coupling iteration of this step evaluates the trial wake at the collocation points and nodes of
        // a body that moves little within the step: the box around this first trial body, with a margin of
        // 5% of its size, holds them all (a point that leaves it is still evaluated, by the tree walk).
        let n = self.n;
        let (bx, by) = (&body.x[..=n], &body.y[..=n]);
        let ((x0, x1), (y0, y1)) = (min_max(bx), min_max(by));
        let margin = 0.05 * (x1 - x0).max(y1 - y0);
        self.evaluator.focus(x0 - margin, x1 + margin, y0 - margin, y1 + margin);
        self.trial_key = Some(key);
    }

    fn solve_system(&mut self, t: f64) -> Result<(), FluidError> {
        match self.p.linear_solver {
            LinearSolver::Lu => {
                if !self.lu.factor(&self.a) {
                    return Err(FluidError::SingularSystem { t });
                }
                self.sol.copy_from(&self.rhs);
                self.lu.solve_in_place(&mut self.sol);
                self.stats.newton_iterations = 0;
                self.stats.newton_residual = 0.0;
            }
            LinearSolver::NewtonInverse => {
                let mut converged = false;
                if self.have_inverse {
                    self.inv.copy_from(&self.inv_c);
                    let (it, res) = self.newton.refine(
                        &self.a,
                        &mut self.inv,
                        self.p.newton_tolerance,
                        self.p.newton_max_iterations,
                    );
                    self.stats.newton_iterations = it;
                    self.stats.newton_residual = res;
                    converged = res <= self.p.newton_tolerance;
                    if !converged {
                        self.stats.newton_fallbacks += 1;
                    }
                }
                if !converged {
                    if !self.lu.factor(&self.a) {
                        return Err(FluidError::SingularSystem { t });
                    }
                    self.lu.inverse_into(&mut self.inv, &mut self.sol);
                    // One Newton update polishes the LU inverse to the same accuracy as the iteration.
                    let (_, res) = self.newton.refine(&self.a, &mut self.inv, self.p.newton_tolerance, 1);
                    self.stats.newton_residual = res;
                }
                self.sol.gemv(1.0, &self.inv, &self.rhs, 0.0);
            }
        }
        Ok(())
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
