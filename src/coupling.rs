//! The quasi-monolithic fluid–structure step (the paper's §2; Durand et al. 2014).
//!
//! The fluid's added-mass operator M_add (the part of the panel loads proportional to the nodal
//! accelerations, for the body alone on the geometry at the start of the step) enters the structural Newton
//! matrix. Within a step, iterate k:
//!
//! 1. solve the beam with the fluid load F_k of the last fluid solve and the extra inertia
//!    M_add (a_{k+1} - a_k), where a_k is the acceleration that load belongs to;
//! 2. solve the fluid for the new trial motion, giving F_{k+1};
//! 3. stop when the accelerations agree: |a_{k+1} - a_k| <= tol (|a_{k+1}| + a_scale); or, once the
//!    iterations are spent, when the change is within [`NOISE_FLOOR_MARGIN`] times the acceleration the
//!    structural Newton tolerance leaves unresolved (a body nearly at rest, whose relative tolerance asks
//!    for less than that).
//!
//! At convergence a_{k+1} = a_k, the extra term vanishes and the result is the coupled solution: M_add only
//! changes the path, so converged results do not depend on it. Without it (`use_added_mass = false`) this is
//! the plain partitioned loop, which diverges when the added mass exceeds the body's.
//!
//! With M_add the loop contracts, at about 0.34 per iteration on the default swimmer: what M_add leaves out
//! is the circulatory response (the shed vortex and the Kutta condition), a few directions of the interface.
//! The next a_k is therefore not the structure's last answer but that answer corrected by interface
//! quasi-Newton ([`InterfaceAcceleration::QuasiNewton`], IQN-ILS): the differences of the step's residuals
//! and answers give the residual's inverse Jacobian on their span. The fixed point and the stopping test
//! are the plain loop's. Two things carry over from the steps before: the first guess is the linear
//! extrapolation of the last two committed accelerations and fluid loads ([`PredictorHistory`]), and the
//! differences of the last [`REUSE_STEPS`] steps stay in the quasi-Newton's span ([`SecantHistory`]), the
//! residual's Jacobian changing little from one step to the next. The first solve of a step, which takes
//! the extrapolated loads rather than the fluid's answer to its guess, is a plain step outside the
//! differences. All of it is in [`CouplerState`], so a resumed run continues bit for bit. The differences
//! start afresh when the residual grows, which near the noise floor of the structural Newton tolerance it
//! does. The default swimmer needs 3.5 iterations a step (the first 4 s; 5.2 without the carried
//! information, 10-12 without quasi-Newton).

use crate::analysis::BodyFrame;
use crate::beam::{AddedMass, Beam, BeamError, BeamState, StepLoads, Support};
use crate::cost::PhaseTimer;
use crate::fluid::{AddedMass as AddedMassSolver, BodyKinematics, FluidError, PanelMethod, added_mass};
use crate::state::{StateMismatch, copy_exact};
use nalgebra::DMatrix;

/// A coupled step that failed.
#[derive(Debug, thiserror::Error)]
pub enum CouplingError {
    /// The fluid–structure iterations did not settle.
    #[error(
        "fluid-structure coupling did not converge at t = {t} s after {iterations} iterations (residual {residual:.3e})"
    )]
    NotConverged { t: f64, iterations: usize, residual: f64 },
    /// The structural solve failed.
    #[error(transparent)]
    Beam(#[from] BeamError),
    /// The fluid solve failed.
    #[error(transparent)]
    Fluid(#[from] FluidError),
}

/// Coupling controls.
#[derive(Debug, Clone, Copy)]
pub struct CouplingParams {
    /// Relative tolerance on the change of nodal accelerations between iterations.
    pub tolerance: f64,
    /// Iteration limit.
    pub max_iterations: usize,
    /// Whether M_add enters the structural matrix (false only to show the partitioned loop diverging).
    pub use_added_mass: bool,
    /// Fluid density (kg/m^3), for M_add.
    pub density: f64,
    /// Friction drag, if any.
    pub drag: Option<FrictionDrag>,
}

/// Turbulent flat-plate friction drag (Prandtl 1/7 law, both sides): D = rho U^2 L C_f, C_f = 0.074 Re_L^(-1/5),
/// Re_L = |U| L / nu, opposing the forward velocity U = V_par along the mean body orientation. It is spread over
/// the nodes in proportion to their lumped length.
#[derive(Debug, Clone, Copy)]
pub struct FrictionDrag {
    /// rho (kg/m^3).
    pub density: f64,
    /// nu (m^2/s).
    pub kinematic_viscosity: f64,
    /// L (m).
    pub length: f64,
}

impl FrictionDrag {
    /// Drag magnitude (N per unit span) at forward speed `u` (m/s), signed to oppose it.
    pub fn force(&self, u: f64) -> f64 {
        if u == 0.0 {
            return 0.0;
        }
        let re = u.abs() * self.length / self.kinematic_viscosity;
        let cf = 0.074 * re.powf(-0.2);
        -u.signum() * self.density * u * u * self.length * cf
    }

    /// The drag of `body`'s motion spread over its nodes in proportion to their lumped length: calls
    /// `add(i, fx, fy)` with node i's share (N/m) along the mean heading; returns the total along the heading
    /// (N/m, negative when the body moves head first).
    pub fn on_nodes(&self, body: &Body, mut add: impl FnMut(usize, f64, f64)) -> f64 {
        let n = body.x.len();
        let frame = BodyFrame::from_nodes(&body.x, &body.y);
        let vel = crate::analysis::mean_velocity(&body.u, &body.v);
        let (u_par, _) = frame.components(vel);
        let total = self.force(u_par);
        for i in 0..n {
            let w = if i == 0 || i == n - 1 { 0.5 } else { 1.0 } / (n - 1) as f64;
            add(i, total * w * frame.forward[0], total * w * frame.forward[1]);
        }
        total
    }
}

/// The body's nodes 0..=N (node 0 the head) as the fluid, the coupling and the actuator see them, struct of
/// arrays: positions (m) and velocities (m/s) unpacked from the beam's 3-DOF layout (x_i, y_i, theta_i at
/// 3i..3i+2) by [`Body::fill_from`], the one place that does it. One buffer serves a whole step: between
/// steps it holds the beam's committed state, within [`Coupler::step`] each iteration's trial.
#[derive(Debug, Clone, PartialEq)]
pub struct Body {
    /// x positions (m).
    pub x: Vec<f64>,
    /// y positions (m).
    pub y: Vec<f64>,
    /// x velocities (m/s).
    pub u: Vec<f64>,
    /// y velocities (m/s).
    pub v: Vec<f64>,
}

impl Body {
    /// A buffer for a body of `nodes` nodes, all at rest at the origin until filled.
    pub fn with_nodes(nodes: usize) -> Self {
        let z = || vec![0.0; nodes];
        Body {
            x: z(),
            y: z(),
            u: z(),
            v: z(),
        }
    }

    /// The node positions and velocities of the beam state `state` (its rotations and accelerations are
    /// not the body's shape and are left out).
    pub fn fill_from(&mut self, state: &BeamState) {
        for i in 0..self.x.len() {
            self.x[i] = state.q[3 * i];
            self.y[i] = state.q[3 * i + 1];
            self.u[i] = state.v[3 * i];
            self.v[i] = state.v[3 * i + 1];
        }
    }

    /// The node positions and velocities the beam `beam` would end a step `dt` (s) with if its nodal
    /// accelerations were `interface` (m/s^2; x, y of nodes 0..=N interleaved), by its Newmark relations;
    /// the head at `head` (x (m), y (m), theta (rad)) when it is prescribed.
    pub fn fill_from_interface(&mut self, beam: &Beam, dt: f64, interface: &[f64], head: Option<[f64; 3]>) {
        for i in 0..self.x.len() {
            (self.x[i], self.u[i]) = beam.newmark_motion(dt, 3 * i, interface[2 * i]);
            (self.y[i], self.v[i]) = beam.newmark_motion(dt, 3 * i + 1, interface[2 * i + 1]);
        }
        if let Some([x, y, _]) = head {
            self.x[0] = x;
            self.y[0] = y;
        }
    }

    /// The buffer as the fluid takes it.
    pub fn kinematics(&self) -> BodyKinematics<'_> {
        BodyKinematics {
            x: &self.x,
            y: &self.y,
            u: &self.u,
            v: &self.v,
        }
    }
}

/// How the coupling iterations of a step choose the next interface accelerations.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InterfaceAcceleration {
    /// The structure's last answer as it is: the plain fixed-point loop.
    None,
    /// Interface quasi-Newton by inverse least squares (IQN-ILS, Degroote et al. 2009; Anderson mixing):
    /// the next accelerations are the structure's last answer corrected by the inverse Jacobian of the
    /// residual that the step's earlier iterations measured. Same fixed point, fewer iterations.
    QuasiNewton,
}

/// Scratch memory of the coupled step, allocated once.
pub struct Coupler {
    params: CouplingParams,
    acceleration: InterfaceAcceleration,
    added_mass: DMatrix<f64>,
    /// Workspace of the added-mass computation, so a step allocates nothing.
    added_mass_solver: AddedMassSolver,
    /// The interface accelerations the current fluid loads belong to (m/s^2; x, y of nodes 0..=N
    /// interleaved): the added-mass term's reference.
    reference: Vec<f64>,
    /// The structure's answer to them (m/s^2, same layout).
    answer: Vec<f64>,
    quasi_newton: QuasiNewton,
    /// Fluid loads of the last fluid solve (N): with `history`, the first guess of the next step.
    fluid_fx: Vec<f64>,
    fluid_fy: Vec<f64>,
    /// The committed state one step back, for the first guess ([`CouplerState`]).
    history: PredictorHistory,
    fx: Vec<f64>,
    fy: Vec<f64>,
    /// Wall time of the beam solves and of the fluid solves, when measured ([`crate::cost`]).
    structure_time: PhaseTimer,
    fluid_time: PhaseTimer,
}

/// What the coupler carries from one step to the next ([`crate::state`]): the rest is scratch.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CouplerState {
    /// Fluid loads of the last fluid solve (N per unit span, nodes 0..=N): the first guess of the next step.
    pub fluid_fx: Vec<f64>,
    /// See `fluid_fx`.
    pub fluid_fy: Vec<f64>,
    /// The committed state one step back, from which the first guess extrapolates.
    pub history: PredictorHistory,
    /// The quasi-Newton differences of the last steps ([`REUSE_STEPS`]).
    pub secants: SecantHistory,
}

/// The committed interface accelerations and fluid loads of the step before the last, so that a step's first
/// guess is the linear extrapolation a_{n+1} = 2 a_n - a_{n-1}, F = 2 F_n - F_{n-1} of the last two
/// committed steps instead of a_n and F_n themselves. The converged accelerations change by about omega dt
/// (relative) from one step to the next, the extrapolation's error is (omega dt)^2: on the default swimmer
/// (3 Hz, dt = 1.25 ms, omega dt = 0.024) this saves about two coupling iterations a step. The fixed point
/// and the stopping test are unchanged, so the answer moves within the coupling tolerance only.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PredictorHistory {
    /// Whether the values below hold a committed step (false at the start: the first step guesses a_n, F_n).
    pub known: bool,
    /// Interface accelerations a_{n-1} (m/s^2; x, y of nodes 0..=N interleaved).
    pub acceleration: Vec<f64>,
    /// Fluid loads F_{n-1} (N per unit span, nodes 0..=N).
    pub fx: Vec<f64>,
    /// See `fx`.
    pub fy: Vec<f64>,
}

impl PredictorHistory {
    fn with_nodes(nodes: usize) -> Self {
        PredictorHistory {
            known: false,
            acceleration: vec![0.0; 2 * nodes],
            fx: vec![0.0; nodes],
            fy: vec![0.0; nodes],
        }
    }
}

/// `current` becomes 2 current - previous and `previous` the old current, element by element.
fn extrapolate_and_shift(current: &mut [f64], previous: &mut [f64]) {
    for (c, p) in current.iter_mut().zip(previous.iter_mut()) {
        let now = *c;
        *c = 2.0 * now - *p;
        *p = now;
    }
}

/// What one coupled step did.
#[derive(Debug, Clone, Copy, Default)]
pub struct CoupledStep {
    /// Fluid–structure iterations.
    pub iterations: usize,
    /// Final relative acceleration change.
    pub residual: f64,
    /// Total structural Newton iterations over the coupling iterations.
    pub newton_iterations: usize,
    /// Whether the step used every iteration allowed and was accepted with its acceleration change above
    /// the tolerance but within [`NOISE_FLOOR_MARGIN`] times what the structural solves resolve.
    pub at_noise_floor: bool,
}

/// How many times the acceleration a structural solve leaves unresolved
/// ([`crate::beam::StepReport::acceleration_resolution`]) the last iteration's change of the accelerations
/// may be, once the iterations are spent, for the step to be accepted at the structure's noise floor: the
/// change mixes two solves' errors, each bounded only to within the nodal added mass.
pub const NOISE_FLOOR_MARGIN: f64 = 10.0;

impl Coupler {
    /// Scratch for a body of `nodes` nodes, iterating with [`InterfaceAcceleration::QuasiNewton`]; the
    /// partitioned loop without the added mass (`params.use_added_mass = false`, there to show it diverging)
    /// stays the plain loop.
    pub fn new(params: CouplingParams, nodes: usize) -> Self {
        let acceleration = if params.use_added_mass {
            InterfaceAcceleration::QuasiNewton
        } else {
            InterfaceAcceleration::None
        };
        Self::with_acceleration(params, nodes, acceleration)
    }

    /// Scratch for a body of `nodes` nodes, iterating with `acceleration`.
    pub fn with_acceleration(params: CouplingParams, nodes: usize, acceleration: InterfaceAcceleration) -> Self {
        let z = || vec![0.0; nodes];
        Coupler {
            params,
            acceleration,
            added_mass: DMatrix::zeros(2 * nodes, 2 * nodes),
            added_mass_solver: AddedMassSolver::new(nodes.max(3)),
            reference: vec![0.0; 2 * nodes],
            answer: vec![0.0; 2 * nodes],
            quasi_newton: QuasiNewton::new(2 * nodes, params.max_iterations),
            fluid_fx: z(),
            fluid_fy: z(),
            history: PredictorHistory::with_nodes(nodes),
            fx: z(),
            fy: z(),
            structure_time: PhaseTimer::default(),
            fluid_time: PhaseTimer::default(),
        }
    }

    /// Starts measuring (from zero) or stops measuring the wall time of the beam and fluid solves.
    pub fn measure_time(&mut self, on: bool) {
        self.structure_time = PhaseTimer::new(on);
        self.fluid_time = PhaseTimer::new(on);
    }

    /// Wall time (s) of the beam solves and of the fluid solves since [`Coupler::measure_time`] (0 if off).
    pub fn solve_times(&self) -> (f64, f64) {
        (self.structure_time.seconds(), self.fluid_time.seconds())
    }

    /// Advances beam and fluid together from the committed time to `t_new` (s), with the active moment
    /// `moment` (N m, nodal) and a prescribed head if any. `body` holds the beam's committed nodes on entry
    /// and each iteration's trial after it: on success the converged trial, which the beam's commit makes
    /// its committed state. Leaves beam and fluid with converged trial states; the caller commits them.
    #[allow(clippy::too_many_arguments)]
    pub fn step(
        &mut self,
        beam: &mut Beam,
        fluid: &mut PanelMethod,
        body: &mut Body,
        t_new: f64,
        dt: f64,
        moment: &[f64],
        head: Option<[f64; 3]>,
    ) -> Result<CoupledStep, CouplingError> {
        if self.params.use_added_mass {
            self.added_mass_of_committed_shape(body)?;
            // The discrete loads see a_{n+1} only through v_{n+1} = v* + gamma dt a_{n+1} inside the backward
            // difference of the potential jump, whose weight on the new value is c0 = 1/dt on the fluid's first
            // step and 3/(2 dt) after (BDF2, constant dt): the fluid knows which
            // ([`PanelMethod::new_value_weight`]). The operator the iteration needs is thus c0 gamma dt M_add:
            // with it the contraction is set by the weaker circulatory terms alone.
            let gamma = 0.5 - beam.params().bossak_alpha;
            self.added_mass *= fluid.new_value_weight(dt) * gamma;
        }
        interface_of(&beam.state().a, &mut self.reference);
        self.fx.copy_from_slice(&self.fluid_fx);
        self.fy.copy_from_slice(&self.fluid_fy);
        self.predict();
        self.quasi_newton.start_step();
        let mut report = CoupledStep::default();
        let mut previous_residual = f64::INFINITY;
        // The largest acceleration (m/s^2) the structural solves of this step left unresolved.
        let mut resolution = 0.0f64;
        loop {
            report.iterations += 1;
            self.add_drag(body);
            let loads = self.loads(moment, head);
            let timed = self.structure_time.start();
            let s = beam.solve_step(dt, &loads)?;
            self.structure_time.stop(timed);
            report.newton_iterations += s.newton_iterations;
            resolution = resolution.max(s.acceleration_resolution);

            let trial = beam.trial();
            interface_of(&trial.a, &mut self.answer);
            let (mut change, mut size) = (0.0f64, 0.0f64);
            for (new, old) in self.answer.iter().zip(&self.reference) {
                change = change.max((new - old).abs());
                size = size.max(new.abs());
            }
            // The acceleration scale floor keeps a body at rest from demanding relative accuracy of round-off.
            report.residual = change / (size + 1e-6);
            let last = !report.residual.is_finite()
                || report.iterations >= self.params.max_iterations
                || (report.residual <= self.params.tolerance && report.iterations > 1);

            // The fluid solves for the motion of the next iterate; the last iteration's is the structure's
            // answer, so that the fluid's trial is the beam's.
            if last || self.acceleration == InterfaceAcceleration::None {
                self.reference.copy_from_slice(&self.answer);
                body.fill_from(trial);
            } else if report.iterations == 1 {
                // The first solve took the extrapolated loads, not the fluid's answer to the first guess: its
                // residual is not the map's, so it neither forms a difference nor takes the correction.
                self.reference.copy_from_slice(&self.answer);
                body.fill_from_interface(beam, dt, &self.reference, head);
            } else {
                // A residual that grew says the differences no longer describe the map (near the noise floor
                // the structural Newton tolerance sets, they describe the noise): start them afresh, from a
                // plain step.
                if report.residual > previous_residual {
                    self.quasi_newton.clear();
                }
                self.quasi_newton.next(&mut self.reference, &self.answer);
                body.fill_from_interface(beam, dt, &self.reference, head);
            }
            previous_residual = report.residual;
            let timed = self.fluid_time.start();
            let loads = fluid.solve(t_new, dt, &body.kinematics())?;
            self.fluid_time.stop(timed);
            self.fx.copy_from_slice(&loads.fx);
            self.fy.copy_from_slice(&loads.fy);
            self.fluid_fx.copy_from_slice(&loads.fx);
            self.fluid_fy.copy_from_slice(&loads.fy);

            if last {
                if report.residual <= self.params.tolerance {
                    return Ok(report);
                }
                // Near rest the tolerance can ask for less than the structure resolves: the iterations then
                // stall at the Newton tolerance's noise. Such a step is as converged as the structure can make
                // it; anything else that did not settle is a failure.
                if report.iterations >= self.params.max_iterations && change <= NOISE_FLOOR_MARGIN * resolution {
                    report.at_noise_floor = true;
                    return Ok(report);
                }
                return Err(CouplingError::NotConverged {
                    t: t_new,
                    iterations: report.iterations,
                    residual: report.residual,
                });
            }
        }
    }

    /// The first guess of a step: `reference`, `fx`, `fy` hold the committed a_n, F_n on entry and their
    /// extrapolation from the step before on return ([`PredictorHistory`]), which then holds a_n, F_n.
    fn predict(&mut self) {
        let h = &mut self.history;
        if h.known {
            extrapolate_and_shift(&mut self.reference, &mut h.acceleration);
            extrapolate_and_shift(&mut self.fx, &mut h.fx);
            extrapolate_and_shift(&mut self.fy, &mut h.fy);
        } else {
            h.acceleration.copy_from_slice(&self.reference);
            h.fx.copy_from_slice(&self.fx);
            h.fy.copy_from_slice(&self.fy);
            h.known = true;
        }
    }

    /// The added mass (body alone) of the committed shape `body` holds at the start of a step, into
    /// `self.added_mass`.
    fn added_mass_of_committed_shape(&mut self, body: &Body) -> Result<(), CouplingError> {
        self.added_mass_solver
            .compute(&body.x, &body.y, self.params.density, &mut self.added_mass)?;
        Ok(())
    }

    /// The structural loads of an iteration: the current forces, the active moment, the head, and the added
    /// mass with the accelerations the forces belong to.
    fn loads<'a>(&'a self, moment: &'a [f64], head: Option<[f64; 3]>) -> StepLoads<'a> {
        StepLoads {
            force_x: &self.fx,
            force_y: &self.fy,
            active_moment: moment,
            added_mass: self.params.use_added_mass.then_some(AddedMass {
                matrix: &self.added_mass,
                reference_acceleration: &self.reference,
            }),
            head,
        }
    }

    /// Makes the beam's starting state consistent (rotations in moment balance, accelerations from the loads)
    /// under the active moment `moment` (N m) and the added mass of the starting geometry, with no fluid load
    /// yet: the body starts from a fluid at rest relative to it up to the small initial velocity. `body`
    /// holds the beam's committed nodes (the consistent start moves none of them).
    pub fn start(
        &mut self,
        beam: &mut Beam,
        body: &Body,
        moment: &[f64],
        head: Option<[f64; 3]>,
    ) -> Result<(), CouplingError> {
        if self.params.use_added_mass {
            self.added_mass_of_committed_shape(body)?;
        }
        self.reference.fill(0.0);
        self.fx.fill(0.0);
        self.fy.fill(0.0);
        self.history.known = false;
        self.quasi_newton.clear();
        let loads = self.loads(moment, head);
        beam.make_consistent(&loads)?;
        Ok(())
    }

    /// The state carried from step to step, as plain data.
    pub fn state(&self) -> CouplerState {
        CouplerState {
            fluid_fx: self.fluid_fx.clone(),
            fluid_fy: self.fluid_fy.clone(),
            history: self.history.clone(),
            secants: self.quasi_newton.history(),
        }
    }

    /// Puts back what [`Coupler::state`] gave, bit for bit; refuses load arrays of another node count.
    pub fn set_state(&mut self, state: CouplerState) -> Result<(), StateMismatch> {
        copy_exact("coupler.fluid_fx", &mut self.fluid_fx, &state.fluid_fx)?;
        copy_exact("coupler.fluid_fy", &mut self.fluid_fy, &state.fluid_fy)?;
        let (h, saved) = (&mut self.history, &state.history);
        copy_exact("coupler.history.acceleration", &mut h.acceleration, &saved.acceleration)?;
        copy_exact("coupler.history.fx", &mut h.fx, &saved.fx)?;
        copy_exact("coupler.history.fy", &mut h.fy, &saved.fy)?;
        h.known = saved.known;
        self.quasi_newton.set_history(&state.secants)
    }

    /// Adds the friction drag for the current trial velocities (`body`: the beam's trial, the committed state
    /// before the first solve of a step) to the fluid forces in `fx`, `fy`.
    fn add_drag(&mut self, body: &Body) {
        let Some(drag) = self.params.drag else { return };
        let (fx, fy) = (&mut self.fx, &mut self.fy);
        drag.on_nodes(body, |i, x, y| {
            fx[i] += x;
            fy[i] += y;
        });
    }

    /// The fluid loads of the last fluid solve (N/m at nodes 0..=N, x and y): after a step, those of its
    /// converged motion. The friction drag is not among them ([`FrictionDrag::on_nodes`]).
    pub fn fluid_loads(&self) -> (&[f64], &[f64]) {
        (&self.fluid_fx, &self.fluid_fy)
    }

    /// The friction drag of the case, if it has one.
    pub fn friction_drag(&self) -> Option<FrictionDrag> {
        self.params.drag
    }
}

/// The interface accelerations (m/s^2; x, y of nodes 0..=N interleaved) of the beam's DOF vector `a`
/// (x, y, theta per node).
fn interface_of(a: &nalgebra::DVector<f64>, interface: &mut [f64]) {
    for (i, pair) in interface.chunks_exact_mut(2).enumerate() {
        pair[0] = a[3 * i];
        pair[1] = a[3 * i + 1];
    }
}

/// IQN-ILS on the interface accelerations x: the fixed-point map H (structure under the fluid loads of x)
/// has the residual r(x) = H(x) - x. From the differences of the step's residuals, V = [r_{i+1} - r_i], and
/// of its answers, W = [H(x_{i+1}) - H(x_i)], the next iterate is x_{k+1} = H(x_k) + W c with c the
/// least-squares solution of V c = -r_k: the residual's inverse Jacobian, known on the span of V, applied.
/// The first iterate of a step (no differences yet) is H(x_0). Differences that are numerically dependent
/// on newer ones are dropped (the QR filter), as is the oldest when the storage is full.
struct QuasiNewton {
    /// Columns 0..columns of V and W, oldest first.
    v: DMatrix<f64>,
    w: DMatrix<f64>,
    columns: usize,
    /// How many steps before the current one each column was measured (0: in this step).
    age: Vec<usize>,
    /// The last iteration's residual and answer, if any.
    last_residual: Vec<f64>,
    last_answer: Vec<f64>,
    has_last: bool,
    residual: Vec<f64>,
    /// QR of V (newest column first): Q's columns and R, upper triangular.
    q: DMatrix<f64>,
    r: DMatrix<f64>,
    /// The column of V (and W) behind each column of Q.
    source: Vec<usize>,
    /// Least-squares coefficients, in the order of Q's columns.
    c: Vec<f64>,
}

/// The differences IQN-ILS keeps from earlier steps (IQN-ILS(q), Degroote et al. 2010): those measured in
/// the last [`REUSE_STEPS`] steps before the current one. The residual's Jacobian changes little from one
/// step to the next, so the first iterate of a step is already corrected on the directions the earlier steps
/// measured. On the first 4 s of the default swimmer (`examples/run_cost.rs`) the mean iterations a step
/// were 4.99 with none kept, 3.98 with 2 steps, 3.73 with 4, 3.49 with 8, 3.35 with 16.
pub const REUSE_STEPS: usize = 8;

/// The differences [`QuasiNewton`] carries into the next step, as plain data ([`CouplerState`]).
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SecantHistory {
    /// The columns of V (residual differences, m/s^2), column after column, oldest first.
    pub residual_differences: Vec<f64>,
    /// The matching columns of W (answer differences, m/s^2).
    pub answer_differences: Vec<f64>,
    /// How many steps before the next one each column was measured.
    pub age: Vec<usize>,
}

/// A difference whose part orthogonal to the newer ones is below this fraction of its norm carries no new
/// direction (it would only amplify round-off) and is dropped.
const QR_FILTER: f64 = 1e-8;

impl QuasiNewton {
    /// Storage for interfaces of `size` values over at most `iterations` iterations a step.
    fn new(size: usize, iterations: usize) -> Self {
        let capacity = size.min(iterations).max(1);
        QuasiNewton {
            v: DMatrix::zeros(size, capacity),
            w: DMatrix::zeros(size, capacity),
            columns: 0,
            age: vec![0; capacity],
            last_residual: vec![0.0; size],
            last_answer: vec![0.0; size],
            has_last: false,
            residual: vec![0.0; size],
            q: DMatrix::zeros(size, capacity),
            r: DMatrix::zeros(capacity, capacity),
            source: vec![0; capacity],
            c: vec![0.0; capacity],
        }
    }

    /// Forgets the differences: all of them, when they stopped helping.
    fn clear(&mut self) {
        self.columns = 0;
        self.has_last = false;
    }

    /// Starts a new step: the differences age by one step and those older than [`REUSE_STEPS`] go; the
    /// next iterate forms no difference with the last step's.
    fn start_step(&mut self) {
        self.has_last = false;
        for a in &mut self.age[..self.columns] {
            *a += 1;
        }
        let keep_from = self.age[..self.columns].iter().position(|&a| a <= REUSE_STEPS);
        let dropped = keep_from.unwrap_or(self.columns);
        for _ in 0..dropped {
            self.drop_column(0);
        }
    }

    /// The differences to carry to the next step.
    fn history(&self) -> SecantHistory {
        let k = self.columns;
        SecantHistory {
            residual_differences: self.v.columns(0, k).iter().copied().collect(),
            answer_differences: self.w.columns(0, k).iter().copied().collect(),
            age: self.age[..k].to_vec(),
        }
    }

    /// Takes back what [`QuasiNewton::history`] gave; refuses columns of another length or more than fit.
    fn set_history(&mut self, h: &SecantHistory) -> Result<(), StateMismatch> {
        let (size, k) = (self.v.nrows(), h.age.len());
        let max = self.v.ncols();
        if k > max {
            return Err(StateMismatch::TooLong {
                field: "coupler.secants.age",
                found: k,
                max,
            });
        }
        for (field, data) in [
            ("coupler.secants.residual_differences", &h.residual_differences),
            ("coupler.secants.answer_differences", &h.answer_differences),
        ] {
            if data.len() != k * size {
                return Err(StateMismatch::Length {
                    field,
                    found: data.len(),
                    expected: k * size,
                });
            }
        }
        self.v
            .columns_mut(0, k)
            .iter_mut()
            .zip(&h.residual_differences)
            .for_each(|(a, b)| *a = *b);
        self.w
            .columns_mut(0, k)
            .iter_mut()
            .zip(&h.answer_differences)
            .for_each(|(a, b)| *a = *b);
        self.age[..k].copy_from_slice(&h.age);
        self.columns = k;
        self.has_last = false;
        Ok(())
    }

    /// From the iterate `x` and the structure's answer `answer` = H(x), the next iterate into `x`.
    fn next(&mut self, x: &mut [f64], answer: &[f64]) {
        for ((r, a), x) in self.residual.iter_mut().zip(answer).zip(x.iter()) {
            *r = a - x;
        }
        if self.has_last {
            if self.columns == self.v.ncols() {
                self.drop_column(0);
            }
            let k = self.columns;
            self.age[k] = 0;
            let differences = self.residual.iter().zip(&self.last_residual).map(|(r, last)| r - last);
            for (v, d) in self.v.column_mut(k).iter_mut().zip(differences) {
                *v = d;
            }
            let differences = answer.iter().zip(&self.last_answer).map(|(a, last)| a - last);
            for (w, d) in self.w.column_mut(k).iter_mut().zip(differences) {
                *w = d;
            }
            self.columns += 1;
        }
        self.last_residual.copy_from_slice(&self.residual);
        self.last_answer.copy_from_slice(answer);
        self.has_last = true;
        x.copy_from_slice(answer);
        let kept = self.factor();
        if kept == 0 {
            return;
        }
        // c = R^-1 Q^T (-r).
        for j in 0..kept {
            self.c[j] = -self
                .q
                .column(j)
                .iter()
                .zip(&self.residual)
                .map(|(q, r)| q * r)
                .sum::<f64>();
        }
        for j in (0..kept).rev() {
            let mut cj = self.c[j];
            for l in j + 1..kept {
                cj -= self.r[(j, l)] * self.c[l];
            }
            self.c[j] = cj / self.r[(j, j)];
        }
        for j in 0..kept {
            let (col, cj) = (self.source[j], self.c[j]);
            for (xi, wi) in x.iter_mut().zip(self.w.column(col).iter()) {
                *xi += cj * wi;
            }
        }
    }

    /// Modified Gram–Schmidt QR of V's columns, newest first, dropping the dependent ones; returns how many
    /// columns Q has.
    fn factor(&mut self) -> usize {
        let mut kept = 0;
        let mut col = self.columns;
        while col > 0 {
            col -= 1;
            let norm = self.v.column(col).norm();
            self.q.set_column(kept, &self.v.column(col));
            for j in 0..kept {
                let rjk = self.q.column(j).dot(&self.q.column(kept));
                self.r[(j, kept)] = rjk;
                for i in 0..self.q.nrows() {
                    let qij = self.q[(i, j)];
                    self.q[(i, kept)] -= rjk * qij;
                }
            }
            let rest = self.q.column(kept).norm();
            // Written so that a NaN norm drops the column too.
            if rest.partial_cmp(&(QR_FILTER * norm)) != Some(std::cmp::Ordering::Greater) {
                self.drop_column(col);
                // The columns after `col` moved down by one: the ones already in Q point one too far.
                for s in &mut self.source[..kept] {
                    *s -= 1;
                }
                continue;
            }
            self.r[(kept, kept)] = rest;
            self.q.column_mut(kept).unscale_mut(rest);
            self.source[kept] = col;
            kept += 1;
        }
        kept
    }

    /// Removes column `col` of V and W, keeping the order of the others.
    fn drop_column(&mut self, col: usize) {
        for k in col + 1..self.columns {
            self.v.swap_columns(k - 1, k);
            self.w.swap_columns(k - 1, k);
            self.age.swap(k - 1, k);
        }
        self.columns -= 1;
    }
}

/// Natural frequencies (Hz, ascending, flexible modes only) of the case's free body loaded by the fluid's
/// added mass: the generalised eigenproblem K phi = omega^2 (M + M_add) phi linearised about the straight
/// body, with M_add the potential-flow added mass of the body alone with zero net circulation (no Kutta
/// condition, no wake; [`crate::fluid::added_mass`]). Undamped (eta plays no part), in still fluid.
pub fn fluid_loaded_frequencies(case: &crate::Case) -> Result<Vec<f64>, CouplingError> {
    fluid_loaded_frequencies_supported(case, Support::Free)
}

/// How the body of a case is held: the heave rig clamps its head ([`Support::ClampedHead`]), every other
/// actuation leaves both ends free.
pub fn case_support(case: &crate::Case) -> Support {
    match case.actuation.kind {
        crate::config::ActuationKind::Heave => Support::ClampedHead,
        _ => Support::Free,
    }
}

/// [`fluid_loaded_frequencies`] with the body held as `support` says. For [`Support::ClampedHead`] (the heave
/// rig's own boundary condition: node 0 held in x, y and theta) these are the rig's fluid-loaded natural
/// frequencies F1, F2, ...: K phi = omega^2 (M + M_add) phi over the DOFs of nodes 1..N, M_add the added mass
/// of the whole straight body alone (the same operator as the swimmer's, its head rows and columns dropped
/// with the clamped DOFs), in still fluid. The stream `fluid.stream_velocity` is ignored: its circulatory
/// (wake) forces damp the rig and shift its resonance, which the modal analysis leaves out, as it leaves out
/// eta.
pub fn fluid_loaded_frequencies_supported(case: &crate::Case, support: Support) -> Result<Vec<f64>, CouplingError> {
    let params = crate::beam::BeamParams::from_case(case);
    let m = straight_body_added_mass(case)?;
    Ok(crate::beam::natural_frequencies_supported(&params, Some(&m), support)?)
}

/// The potential-flow added mass (kg/m, 2(N+1) square, ordered x0, y0, x1, y1, ...) of the case's straight
/// body on the x axis, head at the origin: the operator of [`fluid_loaded_frequencies`] and of the linear
/// stability model ([`crate::onset`]).
pub fn straight_body_added_mass(case: &crate::Case) -> Result<DMatrix<f64>, CouplingError> {
    let params = crate::beam::BeamParams::from_case(case);
    let n = params.nodes();
    let x: Vec<f64> = (0..n).map(|i| params.length * i as f64 / (n - 1) as f64).collect();
    let y = vec![0.0; n];
    let mut m = DMatrix::zeros(2 * n, 2 * n);
    added_mass(&x, &y, case.fluid.density, &mut m)?;
    Ok(m)
}
