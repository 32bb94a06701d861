//! The structure: a 2D co-rotational Euler–Bernoulli beam with lumped mass, Kelvin–Voigt bending damping and
//! a distributed active moment, integrated by the Wood–Bossak–Zienkiewicz alpha scheme with Newton iterations
//! (the paper's §2, Eq. 4-5; the conventions are the crate docs').
//!
//! ## Model
//!
//! - **Elements**: N co-rotational elements (see `element.rs` for the local formulation). Small strain, large
//!   displacement and rotation; DOFs are absolute: (x_i, y_i, theta_i) at 3i..3i+2, theta the tangent angle.
//!   In-extensibility is a penalty: axial stiffness EA (`structure.axial_stiffness`). The axial stretch is
//!   measured against the chord of a circular arc of the element's length with the same end rotations, so a
//!   constant-curvature shape is exactly stretch-free and a pure end moment rolls the beam onto the exact
//!   circle of radius EI / M.
//! - **Mass**: direct diagonal lumping, each element's mass m L_e split equally between its end nodes.
//!   Rotational inertia is lumped as J = c m L_e^3 per element end, c = [`BeamParams::rotary_inertia`],
//!   default [`DEFAULT_ROTARY_INERTIA`] = 1/420. Why not zero, the Euler–Bernoulli value: zero gives the
//!   best frequencies (any rotary inertia only adds mass to modes that the lumping already makes too slow),
//!   but massless rotations are algebraic unknowns, and the Newmark rates of an algebraic unknown grow
//!   without bound at alpha_B = 0 (a double eigenvalue -1 at infinite frequency) and have no consistent
//!   initial acceleration. c = 1/420, a quarter of the rotational diagonal of the consistent mass, keeps the
//!   mass matrix positive definite at a small cost: measured free-free frequency errors at 20 elements are
//!   -0.80 %, -1.35 %, -1.90 % for the first three modes (-0.77 %, -1.29 %, -1.80 % with c = 0), all
//!   converging at order 2 in the element length. [`modes::modal_analysis`] also accepts c = 0 (it condenses
//!   the rotations statically), the time stepper does not.
//! - **Damping**: Kelvin–Voigt on bending, internal moment EI (kappa + eta dkappa/dt), with the curvature
//!   rate from the rates of the co-rotational local rotations.
//! - **Active moment**: nodal values M_a,i, linear in s over each element; internal moment
//!   EI (kappa + eta dkappa/dt) - M_a, so a uniform M_a on a free beam settles to curvature M_a / EI.
//!   Its virtual work ∫ M_a delta kappa ds is integrated exactly.
//! - **Ends**: free, or node 0 (the head) prescribed in x, y and theta at t_{n+1} ([`StepLoads::head`]).
//!
//! ## Time step (Bossak)
//!
//! With alpha_B in [-1/3, 0], gamma = 1/2 - alpha_B, beta = (1 - alpha_B)^2 / 4 and the Newmark relations for
//! q, v, a, each step solves for q_{n+1}
//!
//! M ((1 - alpha_B) a_{n+1} + alpha_B a_n) + F_int(q_{n+1}, v_{n+1}) + M_A (a_{n+1} - a_ref) = F_ext(t_{n+1})
//!
//! by Newton with the consistent tangent (1 - alpha_B) M / (beta dt^2) + M_A / (beta dt^2) + dF/dq +
//! gamma / (beta dt) dF/dv, factorised by a dense in-place LU. The fluid added mass M_A (translational DOFs
//! only) enters at full weight: it is part of the load at t_{n+1}, and vanishes when the coupling has
//! converged (a_{n+1} = a_ref). A step whose Newton does not converge is solved once more from the same
//! predictor with backtracking (a correction that raises the residual is halved until it lowers it, at most
//! eight times): on fine meshes the axial penalty EA / L_e makes the first corrections from a far predictor
//! overshoot, and the Fig. 2 start at 80 elements diverged without it; plain Newton stays first because a
//! residual may also rise on the way to converging. Nothing is allocated inside a step.

mod element;
use crate::linalg as lu;
pub mod modes;

pub use modes::{
    Mode, ModeKind, Support, modal_analysis, modal_analysis_supported, natural_frequencies,
    natural_frequencies_supported,
};

use element::ElementProps;
use nalgebra::{DMatrix, DVector, Matrix6};

/// Rotary inertia factor c of the default lumping, J = c m L_e^3 per element end (dimensionless); see the
/// module docs for the choice.
pub const DEFAULT_ROTARY_INERTIA: f64 = 1.0 / 420.0;

/// A beam solver failure, with the context needed to act on it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BeamError {
    /// Newton iterations on a step did not reach the tolerance.
    #[error("structural Newton did not converge at t = {t} s: residual {residual:e} after {iterations} iterations")]
    NewtonNotConverged { t: f64, iterations: usize, residual: f64 },
    /// The Newton matrix is singular (e.g. a static solve of an unconstrained beam).
    #[error("singular structural matrix at t = {t} s (pivot at DOF {dof})")]
    SingularMatrix { t: f64, dof: usize },
    /// A load or state array has the wrong length.
    #[error("{what} has length {got}, expected {expected}")]
    WrongLength {
        what: &'static str,
        expected: usize,
        got: usize,
    },
    /// A parameter outside its allowed range.
    #[error("beam parameter {name} = {value}: {rule}")]
    InvalidParameter {
        name: &'static str,
        value: f64,
        rule: &'static str,
    },
}

/// Physical and numerical parameters of a beam (SI units).
#[derive(Debug, Clone, PartialEq)]
pub struct BeamParams {
    /// Length L (m).
    pub length: f64,
    /// Mass per unit length m (kg/m).
    pub mass_per_length: f64,
    /// Bending stiffness EI (N m^2).
    pub bending_stiffness: f64,
    /// Kelvin–Voigt coefficient eta (s).
    pub damping: f64,
    /// Number of elements N (nodes N + 1).
    pub elements: usize,
    /// Axial penalty stiffness EA (N).
    pub axial_stiffness: f64,
    /// Rotary inertia factor c: J = c m L_e^3 lumped at each element end (dimensionless).
    pub rotary_inertia: f64,
    /// Bossak alpha_B, in [-1/3, 0].
    pub bossak_alpha: f64,
    /// Newton tolerance on the scaled residual (dimensionless, see [`StepReport::residual`]).
    pub newton_tolerance: f64,
    /// Newton iteration limit per step.
    pub newton_max_iterations: usize,
}

impl BeamParams {
    /// The structural and numerical parameters of a case.
    pub fn from_case(case: &crate::Case) -> BeamParams {
        let s = &case.structure;
        BeamParams {
            length: s.length,
            mass_per_length: s.mass_per_length,
            bending_stiffness: s.bending_stiffness,
            damping: s.damping,
            elements: s.elements,
            axial_stiffness: s.axial_stiffness,
            rotary_inertia: DEFAULT_ROTARY_INERTIA,
            bossak_alpha: case.numerics.bossak_alpha,
            newton_tolerance: case.numerics.newton_tolerance,
            newton_max_iterations: case.numerics.newton_max_iterations,
        }
    }

    /// Number of nodes N + 1.
    pub fn nodes(&self) -> usize {
        self.elements + 1
    }

    /// Element length L / N (m).
    pub fn element_length(&self) -> f64 {
        self.length / self.elements as f64
    }

    /// Checks the ranges (the same rules as the case file).
    pub fn validate(&self) -> Result<(), BeamError> {
        let check = |name: &'static str, value: f64, ok: bool, rule: &'static str| {
            if ok {
                Ok(())
            } else {
                Err(BeamError::InvalidParameter { name, value, rule })
            }
        };
        let pos = |name, value: f64| check(name, value, value.is_finite() && value > 0.0, "must be > 0");
        let nonneg = |name, value: f64| check(name, value, value.is_finite() && value >= 0.0, "must be >= 0");
        pos("length", self.length)?;
        pos("mass_per_length", self.mass_per_length)?;
        pos("bending_stiffness", self.bending_stiffness)?;
        pos("axial_stiffness", self.axial_stiffness)?;
        pos("newton_tolerance", self.newton_tolerance)?;
        nonneg("damping", self.damping)?;
        nonneg("rotary_inertia", self.rotary_inertia)?;
        if self.elements < 2 {
            return Err(BeamError::InvalidParameter {
                name: "elements",
                value: self.elements as f64,
                rule: "must be >= 2",
            });
        }
        if self.newton_max_iterations < 1 {
            return Err(BeamError::InvalidParameter {
                name: "newton_max_iterations",
                value: 0.0,
                rule: "must be >= 1",
            });
        }
        if !(-1.0 / 3.0..=0.0).contains(&self.bossak_alpha) {
            return Err(BeamError::InvalidParameter {
                name: "bossak_alpha",
                value: self.bossak_alpha,
                rule: "must be in [-1/3, 0]",
            });
        }
        Ok(())
    }

    pub(crate) fn element_props(&self) -> ElementProps {
        ElementProps {
            l0: self.element_length(),
            ea: self.axial_stiffness,
            ei: self.bending_stiffness,
            eta: self.damping,
        }
    }

    /// The diagonal of the lumped mass matrix, 3(N+1) entries in DOF order (kg/m for translations,
    /// kg m for rotations).
    pub fn lumped_mass(&self) -> DVector<f64> {
        let n = self.nodes();
        let le = self.element_length();
        let me = self.mass_per_length * le;
        let je = self.rotary_inertia * self.mass_per_length * le.powi(3);
        let mut m = DVector::zeros(3 * n);
        for e in 0..self.elements {
            for node in [e, e + 1] {
                m[3 * node] += 0.5 * me;
                m[3 * node + 1] += 0.5 * me;
                m[3 * node + 2] += je;
            }
        }
        m
    }
}

/// Positions, velocities and accelerations of all DOFs, 3(N+1) each in the order (x_i, y_i, theta_i).
///
/// Plain data ([`crate::state`]): between steps the trial equals the committed state and the workspace holds
/// nothing, so [`Beam::state`] and [`Beam::time`] are all a restart needs ([`Beam::set_state`] puts them back).
/// Serialised as three arrays of f64.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BeamState {
    /// Node positions (m) and tangent angles (rad).
    #[serde(with = "dvector_as_array")]
    pub q: DVector<f64>,
    /// Their rates (m/s, rad/s).
    #[serde(with = "dvector_as_array")]
    pub v: DVector<f64>,
    /// Their second rates (m/s^2, rad/s^2).
    #[serde(with = "dvector_as_array")]
    pub a: DVector<f64>,
}

/// The serde form of a `DVector<f64>`: its values as one array (nalgebra's own adds the shape, which the
/// length already gives).
mod dvector_as_array {
    use nalgebra::DVector;
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    pub fn serialize<S: Serializer>(v: &DVector<f64>, s: S) -> Result<S::Ok, S::Error> {
        v.as_slice().serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<DVector<f64>, D::Error> {
        Vec::<f64>::deserialize(d).map(DVector::from_vec)
    }
}

impl BeamState {
    /// The straight beam on the x axis, head at the origin, at rest.
    pub fn straight(params: &BeamParams) -> BeamState {
        BeamState::arc(params, 0.0, 0.0)
    }

    /// An arc of length L and uniform curvature `curvature` (1/m) starting at the origin heading +x, every node
    /// moving with velocity `velocity` (m/s) towards -x (head first), at zero acceleration.
    pub fn arc(params: &BeamParams, curvature: f64, velocity: f64) -> BeamState {
        let n = params.nodes();
        let le = params.element_length();
        let mut q = DVector::zeros(3 * n);
        let mut v = DVector::zeros(3 * n);
        for i in 0..n {
            let s = i as f64 * le;
            let th = curvature * s;
            // x = sin(k s) / k, y = (1 - cos(k s)) / k, written to stay exact as k -> 0.
            let (x, y) = if curvature == 0.0 {
                (s, 0.0)
            } else {
                let h = 0.5 * th;
                (s * element::sinc3(th).0, s * h.sin() * element::sinc3(h).0)
            };
            q[3 * i] = x;
            q[3 * i + 1] = y;
            q[3 * i + 2] = th;
            v[3 * i] = -velocity;
        }
        BeamState {
            q,
            v,
            a: DVector::zeros(3 * n),
        }
    }

    /// The stretch-free shape with nodal tangent angles `theta` (rad, length N + 1) and node 0 at `head`
    /// (m), at rest. Each element's chord takes the mean of its end angles and the length of the circular
    /// arc through them, L_e sinc((theta_(i+1) - theta_i) / 2), so the axial penalty starts unloaded.
    pub fn from_tangent_angles(params: &BeamParams, head: [f64; 2], theta: &[f64]) -> Result<BeamState, BeamError> {
        let n = params.nodes();
        if theta.len() != n {
            return Err(BeamError::WrongLength {
                what: "theta",
                expected: n,
                got: theta.len(),
            });
        }
        let le = params.element_length();
        let mut q = DVector::zeros(3 * n);
        q[0] = head[0];
        q[1] = head[1];
        for i in 0..n {
            q[3 * i + 2] = theta[i];
            if i + 1 < n {
                let beta = 0.5 * (theta[i] + theta[i + 1]);
                let chord = le * element::sinc3(0.5 * (theta[i + 1] - theta[i])).0;
                q[3 * i + 3] = q[3 * i] + chord * beta.cos();
                q[3 * i + 4] = q[3 * i + 1] + chord * beta.sin();
            }
        }
        Ok(BeamState {
            q,
            v: DVector::zeros(3 * n),
            a: DVector::zeros(3 * n),
        })
    }
}

/// Loads on one step, all at t_{n+1}.
#[derive(Debug, Clone, Copy)]
pub struct StepLoads<'a> {
    /// Nodal external forces along x (N per unit span), length N + 1.
    pub force_x: &'a [f64],
    /// Nodal external forces along y (N per unit span), length N + 1.
    pub force_y: &'a [f64],
    /// Active bending moment M_a at the nodes (N m per unit span), length N + 1, linear in s between nodes.
    pub active_moment: &'a [f64],
    /// Fluid added mass acting on the translational accelerations.
    pub added_mass: Option<AddedMass<'a>>,
    /// Prescribed (x (m), y (m), theta (rad)) of node 0 at t_{n+1}; `None` for a free head.
    pub head: Option<[f64; 3]>,
}

/// Fluid added mass: the residual gets + `matrix` (a_trans_{n+1} - `reference_acceleration`), the tangent
/// + `matrix` / (beta dt^2).
#[derive(Debug, Clone, Copy)]
pub struct AddedMass<'a> {
    /// 2(N+1) x 2(N+1) added mass (kg/m) over the translational DOFs (x0, y0, x1, y1, ...).
    pub matrix: &'a DMatrix<f64>,
    /// Translational accelerations (m/s^2) at which the fluid load was evaluated, same ordering.
    pub reference_acceleration: &'a [f64],
}

/// What a step's Newton solve did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepReport {
    /// Newton iterations (linear solves) used.
    pub newton_iterations: usize,
    /// Final scaled residual: max over DOFs of |R_i| / F (translations) and |R_i| / (F L) (rotations), with
    /// F = EI / L^2 + max |nodal force| + max |M_a| / L (dimensionless).
    pub residual: f64,
}

/// Preallocated scratch memory of a step.
#[derive(Debug, Clone)]
struct Workspace {
    /// Newton matrix, factorised in place.
    k: DMatrix<f64>,
    /// Residual, then Newton correction.
    r: DVector<f64>,
    piv: Vec<usize>,
    /// The Newton unknown: the increment q_{n+1} - q_n. Working with it rather than with q_{n+1} keeps the
    /// accelerations and the element chords free of the round-off of large absolute positions (a body
    /// metres from the origin), which would otherwise set a residual floor far above the tolerance once the
    /// stiff inertia of small steps and the fluid added mass multiply it.
    delta: DVector<f64>,
    /// The last Newton correction, kept for backtracking.
    step: DVector<f64>,
    /// The predictor a step's Newton started from, for the retry with backtracking.
    start: DVector<f64>,
}

/// The structural solver: parameters, committed and trial states, workspace.
///
/// One time step, possibly inside fluid-structure iterations:
///
/// ```
/// use swimfsi::beam::{Beam, StepLoads};
/// let case = swimfsi::Case::default();
/// let mut beam = Beam::from_case(&case)?;
/// let n = beam.nodes();
/// let (fx, fy, ma) = (vec![0.0; n], vec![0.0; n], vec![0.5; n]);
/// let loads = StepLoads { force_x: &fx, force_y: &fy, active_moment: &ma, added_mass: None, head: None };
/// beam.make_consistent(&loads)?; // consistent start: second order in dt from the first step
/// for _ in 0..10 {
///     // Coupling iterations would call solve_step again with updated loads before committing.
///     let report = beam.solve_step(case.numerics.dt, &loads)?;
///     assert!(report.residual <= case.numerics.newton_tolerance * 1e3);
///     beam.commit();
/// }
/// assert!((beam.time() - 10.0 * case.numerics.dt).abs() < 1e-12);
/// # Ok::<(), swimfsi::beam::BeamError>(())
/// ```
#[derive(Debug, Clone)]
pub struct Beam {
    params: BeamParams,
    props: ElementProps,
    mass: DVector<f64>,
    time: f64,
    state: BeamState,
    trial: BeamState,
    /// The step size of the current trial, if it is a solve from the committed state.
    trial_dt: Option<f64>,
    ws: Workspace,
}

/// Halvings of a Newton correction that raised the residual, at most, before it is taken as it is.
const MAX_BACKTRACKS: usize = 8;

/// Whether a residual that can no longer be reduced is acceptable: within a factor 1e3 of the tolerance.
fn stalled_ok(res: f64, tol: f64) -> bool {
    res <= 1e3 * tol
}

/// What a residual evaluation includes.
#[derive(Clone, Copy)]
struct Eval<'a> {
    loads: &'a StepLoads<'a>,
    /// The Bossak constants of a step; `None` for a static solve (no inertia, no damping).
    dynamic: Option<Dyn>,
    /// Fraction of the loads applied (load stepping of a static solve).
    load_factor: f64,
}

#[derive(Clone, Copy)]
struct Dyn {
    dt: f64,
    alpha: f64,
    beta: f64,
    gamma: f64,
}

/// Checks that q, v and a of `state` have `n` entries each; `names` name them in the error.
fn check_lengths(state: &BeamState, n: usize, names: [&'static str; 3]) -> Result<(), BeamError> {
    for (what, len) in names.into_iter().zip([state.q.len(), state.v.len(), state.a.len()]) {
        if len != n {
            return Err(BeamError::WrongLength {
                what,
                expected: n,
                got: len,
            });
        }
    }
    Ok(())
}

impl Beam {
    /// A beam with `params` starting from `initial` at t = 0.
    pub fn new(params: BeamParams, initial: BeamState) -> Result<Beam, BeamError> {
        params.validate()?;
        let n = 3 * params.nodes();
        check_lengths(&initial, n, ["initial.q", "initial.v", "initial.a"])?;
        Ok(Beam {
            props: params.element_props(),
            mass: params.lumped_mass(),
            time: 0.0,
            trial: initial.clone(),
            state: initial,
            trial_dt: None,
            ws: Workspace {
                k: DMatrix::zeros(n, n),
                r: DVector::zeros(n),
                piv: vec![0; n],
                delta: DVector::zeros(n),
                step: DVector::zeros(n),
                start: DVector::zeros(n),
            },
            params,
        })
    }

    /// The beam of a case: an arc of length L and curvature `initial.curvature` from the origin heading +x,
    /// every node moving at `initial.velocity` towards -x, with zero acceleration. Call
    /// [`Beam::make_consistent`] (with the initial loads, fluid added mass included) before the first step
    /// for a second-order start.
    pub fn from_case(case: &crate::Case) -> Result<Beam, BeamError> {
        let params = BeamParams::from_case(case);
        let initial = BeamState::arc(&params, case.initial.curvature, case.initial.velocity);
        Beam::new(params, initial)
    }

    /// The parameters.
    pub fn params(&self) -> &BeamParams {
        &self.params
    }

    /// Number of nodes N + 1.
    pub fn nodes(&self) -> usize {
        self.params.nodes()
    }

    /// The committed state at [`Beam::time`].
    pub fn state(&self) -> &BeamState {
        &self.state
    }

    /// The result of the last [`Beam::solve_step`] (the committed state before any).
    pub fn trial(&self) -> &BeamState {
        &self.trial
    }

    /// Time of the committed state (s).
    pub fn time(&self) -> f64 {
        self.time
    }

    /// The diagonal lumped mass matrix (see [`BeamParams::lumped_mass`]).
    pub fn mass(&self) -> &DVector<f64> {
        &self.mass
    }

    /// Replaces the committed state (and the trial) and sets the time (s).
    pub fn set_state(&mut self, state: BeamState, time: f64) -> Result<(), BeamError> {
        check_lengths(&state, 3 * self.nodes(), ["state.q", "state.v", "state.a"])?;
        self.trial.clone_from(&state);
        self.state = state;
        self.time = time;
        self.trial_dt = None;
        self.ws.delta.fill(0.0);
        Ok(())
    }

    /// The trial becomes the committed state, at time + dt of the last solve.
    pub fn commit(&mut self) {
        if let Some(dt) = self.trial_dt.take() {
            self.time += dt;
        }
        self.state.q.copy_from(&self.trial.q);
        self.state.v.copy_from(&self.trial.v);
        self.state.a.copy_from(&self.trial.a);
        self.ws.delta.fill(0.0);
    }

    /// The prescribed head exactly, not as committed + increment (which rounds).
    fn pin_head(&mut self, head: Option<[f64; 3]>) {
        if let Some(h) = head {
            self.trial.q[0] = h[0];
            self.trial.q[1] = h[1];
            self.trial.q[2] = h[2];
        }
    }

    /// trial.q = state.q + delta.
    fn sync_trial_q(&mut self) {
        for i in 0..self.ws.delta.len() {
            self.trial.q[i] = self.state.q[i] + self.ws.delta[i];
        }
    }

    /// Solves one Bossak step of size `dt` (s) from the committed state under `loads` (at t + dt) into the
    /// trial state. May be called repeatedly before [`Beam::commit`] (coupling iterations): each call starts
    /// from the committed state, warm-started from the previous trial of the same dt. On an error the trial
    /// is reset to the committed state (a retry, e.g. with a smaller dt, starts clean; a commit is a no-op).
    pub fn solve_step(&mut self, dt: f64, loads: &StepLoads) -> Result<StepReport, BeamError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(BeamError::InvalidParameter {
                name: "dt",
                value: dt,
                rule: "must be > 0 (s)",
            });
        }
        self.check_loads(loads)?;
        let alpha = self.params.bossak_alpha;
        let gamma = 0.5 - alpha;
        let beta = 0.25 * (1.0 - alpha) * (1.0 - alpha);
        let d = Dyn { dt, alpha, beta, gamma };
        if self.trial_dt != Some(dt) {
            // Predictor: the committed state carried forward at constant acceleration.
            let n = self.state.q.len();
            for i in 0..n {
                // Massless DOFs are algebraic: their Newmark acceleration is no information.
                let a = if self.mass[i] > 0.0 { self.state.a[i] } else { 0.0 };
                self.ws.delta[i] = dt * self.state.v[i] + 0.5 * dt * dt * a;
            }
        }
        self.trial_dt = Some(dt);
        let eval = Eval {
            loads,
            dynamic: Some(d),
            load_factor: 1.0,
        };
        let result = self.newton(&eval, self.time + dt);
        if result.is_err() {
            // A failed trial is no warm start, and committing it must not advance the beam.
            self.reset_trial();
        }
        result
    }

    /// The trial back to the committed state, with no step pending.
    fn reset_trial(&mut self) {
        self.trial.q.copy_from(&self.state.q);
        self.trial.v.copy_from(&self.state.v);
        self.trial.a.copy_from(&self.state.a);
        self.ws.delta.fill(0.0);
        self.trial_dt = None;
    }

    /// Static equilibrium under `loads` (inertia, damping and added mass ignored), applied in `increments`
    /// equal load steps from the committed shape; the result is committed at rest (v = a = 0) at the same
    /// time. Needs a prescribed head: a free beam has no static equilibrium to solve for.
    pub fn solve_static(&mut self, loads: &StepLoads, increments: usize) -> Result<StepReport, BeamError> {
        self.check_loads(loads)?;
        let inc = increments.max(1);
        self.ws.delta.fill(0.0);
        self.trial.q.copy_from(&self.state.q);
        self.trial.v.fill(0.0);
        self.trial.a.fill(0.0);
        self.trial_dt = None;
        let mut report = StepReport {
            newton_iterations: 0,
            residual: 0.0,
        };
        for k in 1..=inc {
            let eval = Eval {
                loads,
                dynamic: None,
                load_factor: k as f64 / inc as f64,
            };
            let r = match self.newton(&eval, self.time) {
                Ok(r) => r,
                Err(e) => {
                    self.reset_trial();
                    return Err(e);
                }
            };
            report.newton_iterations += r.newton_iterations;
            report.residual = r.residual;
        }
        self.commit();
        Ok(report)
    }

    fn check_loads(&self, loads: &StepLoads) -> Result<(), BeamError> {
        let n = self.nodes();
        for (what, len) in [
            ("force_x", loads.force_x.len()),
            ("force_y", loads.force_y.len()),
            ("active_moment", loads.active_moment.len()),
        ] {
            if len != n {
                return Err(BeamError::WrongLength {
                    what,
                    expected: n,
                    got: len,
                });
            }
        }
        if let Some(am) = &loads.added_mass {
            if am.matrix.nrows() != 2 * n || am.matrix.ncols() != 2 * n {
                return Err(BeamError::WrongLength {
                    what: "added_mass.matrix (rows x cols)",
                    expected: 2 * n,
                    got: if am.matrix.nrows() != 2 * n {
                        am.matrix.nrows()
                    } else {
                        am.matrix.ncols()
                    },
                });
            }
            if am.reference_acceleration.len() != 2 * n {
                return Err(BeamError::WrongLength {
                    what: "added_mass.reference_acceleration",
                    expected: 2 * n,
                    got: am.reference_acceleration.len(),
                });
            }
        }
        Ok(())
    }

    /// Newton on the trial state; `t` only labels errors. In a step, plain Newton first and, if it does not
    /// converge, once more from the same predictor with backtracking.
    fn newton(&mut self, eval: &Eval, t: f64) -> Result<StepReport, BeamError> {
        self.ws.start.copy_from(&self.ws.delta);
        match self.newton_from(eval, t, false) {
            Err(BeamError::NewtonNotConverged { iterations: first, .. }) if eval.dynamic.is_some() => {
                self.ws.delta.copy_from(&self.ws.start);
                // Both attempts count: the report is the step's cost.
                match self.newton_from(eval, t, true) {
                    Ok(mut report) => {
                        report.newton_iterations += first;
                        Ok(report)
                    }
                    Err(BeamError::NewtonNotConverged {
                        t,
                        iterations,
                        residual,
                    }) => Err(BeamError::NewtonNotConverged {
                        t,
                        iterations: iterations + first,
                        residual,
                    }),
                    Err(e) => Err(e),
                }
            }
            result => result,
        }
    }

    /// Newton from the increment in ws.delta; with `backtrack`, a correction that raised the residual is
    /// halved until it lowers it, a few times at most.
    fn newton_from(&mut self, eval: &Eval, t: f64, backtrack: bool) -> Result<StepReport, BeamError> {
        let max_it = self.params.newton_max_iterations;
        let tol = self.params.newton_tolerance;
        if let Some(h) = eval.loads.head {
            for (i, hi) in h.iter().enumerate() {
                self.ws.delta[i] = hi - self.state.q[i];
            }
        }
        self.sync_trial_q();
        self.pin_head(eval.loads.head);
        let mut it = 0;
        let mut at_round_off = false;
        let mut previous = f64::INFINITY;
        loop {
            self.update_rates(eval);
            // Residual alone first: the tangent is assembled only when another correction is needed.
            let mut res = self.assemble(eval, false);
            let mut backtracks = 0;
            while backtrack
                && res.partial_cmp(&previous) != Some(std::cmp::Ordering::Less)
                && !stalled_ok(res, tol)
                && previous.is_finite()
                && backtracks < MAX_BACKTRACKS
            {
                self.ws.step *= 0.5;
                self.ws.delta += &self.ws.step;
                self.sync_trial_q();
                self.pin_head(eval.loads.head);
                self.update_rates(eval);
                res = self.assemble(eval, false);
                backtracks += 1;
            }
            previous = res;
            if !res.is_finite() {
                return Err(BeamError::NewtonNotConverged {
                    t,
                    iterations: it,
                    residual: res,
                });
            }
            // The residual has a round-off floor set by the stiffest terms (the axial penalty EA / L_e, and
            // M / (beta dt^2) at small steps, times the round-off of the increments); after a correction at
            // the round-off of the positions Newton has done all it can, and a residual within a factor
            // 1e3 of the tolerance is accepted.
            if res <= tol || (at_round_off && stalled_ok(res, tol)) {
                return Ok(StepReport {
                    newton_iterations: it,
                    residual: res,
                });
            }
            if it >= max_it {
                return Err(BeamError::NewtonNotConverged {
                    t,
                    iterations: it,
                    residual: res,
                });
            }
            self.assemble(eval, true);
            if eval.loads.head.is_some() {
                for i in 0..3 {
                    self.ws.k.row_mut(i).fill(0.0);
                    self.ws.k.column_mut(i).fill(0.0);
                    self.ws.k[(i, i)] = 1.0;
                    self.ws.r[i] = 0.0;
                }
            }
            lu::factor(&mut self.ws.k, &mut self.ws.piv).map_err(|dof| BeamError::SingularMatrix { t, dof })?;
            lu::solve(&self.ws.k, &self.ws.piv, &mut self.ws.r);
            self.ws.delta -= &self.ws.r;
            self.ws.step.copy_from(&self.ws.r);
            self.sync_trial_q();
            self.pin_head(eval.loads.head);
            it += 1;
            let qmax = self.ws.delta.amax() + self.params.length;
            at_round_off = self.ws.r.amax() <= 16.0 * f64::EPSILON * qmax;
        }
    }

    /// Trial v and a from the trial q by the Newmark relations (static: zero).
    fn update_rates(&mut self, eval: &Eval) {
        let Some(d) = eval.dynamic else {
            return;
        };
        let (dt, beta, gamma) = (d.dt, d.beta, d.gamma);
        let n = self.state.q.len();
        for i in 0..n {
            let (v0, a0) = (self.state.v[i], self.state.a[i]);
            let a = (self.ws.delta[i] - dt * v0 - dt * dt * (0.5 - beta) * a0) / (beta * dt * dt);
            self.trial.a[i] = a;
            self.trial.v[i] = v0 + dt * ((1.0 - gamma) * a0 + gamma * a);
        }
    }

    /// Element DOFs of the trial, translated so node 1 is at the origin (the element is translation
    /// invariant), the chord formed from committed differences plus increment differences.
    fn element_dofs(q: &DVector<f64>, d: &DVector<f64>, e: usize) -> [f64; 6] {
        let b = 3 * e;
        [
            0.0,
            0.0,
            q[b + 2] + d[b + 2],
            (q[b + 3] - q[b]) + (d[b + 3] - d[b]),
            (q[b + 4] - q[b + 1]) + (d[b + 4] - d[b + 1]),
            q[b + 5] + d[b + 5],
        ]
    }

    /// Residual into ws.r and (if `tangent`) the Newton matrix into ws.k; returns the scaled residual norm
    /// over the free DOFs.
    fn assemble(&mut self, eval: &Eval, tangent: bool) -> f64 {
        // A static solve has no rates, hence no damping.
        let props = if eval.dynamic.is_some() {
            self.props
        } else {
            ElementProps { eta: 0.0, ..self.props }
        };
        self.assemble_with(*eval, tangent, props)
    }

    fn assemble_with(&mut self, eval: Eval, tangent: bool, props: ElementProps) -> f64 {
        let loads = eval.loads;
        let lf = eval.load_factor;
        let nn = self.nodes();
        let r = &mut self.ws.r;
        let k = &mut self.ws.k;
        r.fill(0.0);
        if tangent {
            k.fill(0.0);
        }
        let cv = match eval.dynamic {
            Some(d) => d.gamma / (d.beta * d.dt),
            None => 0.0,
        };
        let mut ke = Matrix6::zeros();
        for e in 0..self.params.elements {
            let mut ve = [0.0; 6];
            let qe = Self::element_dofs(&self.state.q, &self.ws.delta, e);
            ve.copy_from_slice(&self.trial.v.as_slice()[3 * e..3 * e + 6]);
            let ma = [lf * loads.active_moment[e], lf * loads.active_moment[e + 1]];
            let fe = element::internal_force(&props, &qe, &ve, ma, cv, tangent.then_some(&mut ke));
            for i in 0..6 {
                r[3 * e + i] += fe[i];
            }
            if tangent {
                for j in 0..6 {
                    for i in 0..6 {
                        k[(3 * e + i, 3 * e + j)] += ke[(i, j)];
                    }
                }
            }
        }
        for i in 0..nn {
            r[3 * i] -= lf * loads.force_x[i];
            r[3 * i + 1] -= lf * loads.force_y[i];
        }
        if let Some(d) = eval.dynamic {
            let w = (1.0 - d.alpha) / (d.beta * d.dt * d.dt);
            for i in 0..3 * nn {
                let m = self.mass[i];
                r[i] += m * ((1.0 - d.alpha) * self.trial.a[i] + d.alpha * self.state.a[i]);
                if tangent {
                    k[(i, i)] += m * w;
                }
            }
            if let Some(am) = &loads.added_mass {
                let wa = 1.0 / (d.beta * d.dt * d.dt);
                for j in 0..2 * nn {
                    let dj = 3 * (j / 2) + j % 2;
                    let da = self.trial.a[dj] - am.reference_acceleration[j];
                    for i in 0..2 * nn {
                        let di = 3 * (i / 2) + i % 2;
                        let mij = am.matrix[(i, j)];
                        r[di] += mij * da;
                        if tangent {
                            k[(di, dj)] += mij * wa;
                        }
                    }
                }
            }
        }
        // Scaled norm over the free DOFs.
        let p = &self.params;
        let mut fmax: f64 = 0.0;
        let mut mmax: f64 = 0.0;
        for i in 0..nn {
            fmax = fmax.max(loads.force_x[i].abs()).max(loads.force_y[i].abs());
            mmax = mmax.max(loads.active_moment[i].abs());
        }
        let fs = p.bending_stiffness / (p.length * p.length) + lf * (fmax + mmax / p.length);
        let first = if loads.head.is_some() { 1 } else { 0 };
        let mut res: f64 = 0.0;
        for node in first..nn {
            res = res
                .max(r[3 * node].abs() / fs)
                .max(r[3 * node + 1].abs() / fs)
                .max(r[3 * node + 2].abs() / (fs * p.length));
        }
        if r.iter().any(|x| !x.is_finite()) {
            return f64::NAN;
        }
        res
    }

    /// Internal nodal forces F_int(q, v) under the active moment `active_moment` (length N + 1) into `out`
    /// (length 3(N+1); N per unit span for translations, N m for rotations). Damping uses `v`.
    pub fn internal_force(&self, state: &BeamState, active_moment: &[f64], out: &mut [f64]) -> Result<(), BeamError> {
        let n = self.nodes();
        if active_moment.len() != n {
            return Err(BeamError::WrongLength {
                what: "active_moment",
                expected: n,
                got: active_moment.len(),
            });
        }
        if out.len() != 3 * n || state.q.len() != 3 * n || state.v.len() != 3 * n {
            return Err(BeamError::WrongLength {
                what: "internal_force out/state",
                expected: 3 * n,
                got: out.len(),
            });
        }
        out.fill(0.0);
        for e in 0..self.params.elements {
            let mut qe = [0.0; 6];
            let mut ve = [0.0; 6];
            qe.copy_from_slice(&state.q.as_slice()[3 * e..3 * e + 6]);
            ve.copy_from_slice(&state.v.as_slice()[3 * e..3 * e + 6]);
            let fe = element::internal_force(
                &self.props,
                &qe,
                &ve,
                [active_moment[e], active_moment[e + 1]],
                0.0,
                None,
            );
            for i in 0..6 {
                out[3 * e + i] += fe[i];
            }
        }
        Ok(())
    }

    /// Curvature (1/m) at the nodes into `out` (length N + 1): the mean of the linear element curvatures
    /// meeting at a node, the element-end value at the two ends.
    pub fn curvature_at_nodes(&self, state: &BeamState, out: &mut [f64]) {
        let n = self.nodes();
        let l0 = self.props.l0;
        out[..n].fill(0.0);
        for e in 0..self.params.elements {
            let mut qe = [0.0; 6];
            qe.copy_from_slice(&state.q.as_slice()[3 * e..3 * e + 6]);
            let d = element::local(&self.props, &qe);
            let k0 = (-4.0 * d.t1 - 2.0 * d.t2) / l0;
            let k1 = (2.0 * d.t1 + 4.0 * d.t2) / l0;
            let w0 = if e == 0 { 1.0 } else { 0.5 };
            let w1 = if e + 1 == self.params.elements { 1.0 } else { 0.5 };
            out[e] += w0 * k0;
            out[e + 1] += w1 * k1;
        }
    }

    /// Kinetic energy 1/2 v^T M v (J per unit span).
    pub fn kinetic_energy(&self, state: &BeamState) -> f64 {
        0.5 * state
            .v
            .iter()
            .zip(self.mass.iter())
            .map(|(v, m)| m * v * v)
            .sum::<f64>()
    }

    /// Length of the body curve the nodes and their tangent angles define (m): each element's chord divided
    /// by sinc((theta_(i+1) - theta_i) / 2), the arc of the circle with those end tangents. It is L for an
    /// in-extensible beam in any bent shape (the plain polygon is short by about kappa^2 L_e^2 / 24), so it
    /// measures stretch alone.
    pub fn curve_length(&self, state: &BeamState) -> f64 {
        let q = &state.q;
        (0..self.params.elements)
            .map(|e| {
                let chord = (q[3 * e + 3] - q[3 * e]).hypot(q[3 * e + 4] - q[3 * e + 1]);
                let half = 0.5 * element::wrap(q[3 * e + 5] - q[3 * e + 2]);
                chord / element::sinc3(half).0
            })
            .sum()
    }

    /// Elastic energy of bending and axial stretch (J per unit span).
    pub fn strain_energy(&self, state: &BeamState) -> f64 {
        (0..self.params.elements)
            .map(|e| {
                let mut qe = [0.0; 6];
                qe.copy_from_slice(&state.q.as_slice()[3 * e..3 * e + 6]);
                element::strain_energy(&self.props, &qe)
            })
            .sum()
    }

    /// Static tangent stiffness dF_int/dq (no damping, no active moment) at `q`, 3(N+1) square.
    pub fn stiffness_matrix(&self, q: &DVector<f64>) -> DMatrix<f64> {
        stiffness_matrix(&self.params, q)
    }

    /// Makes the committed state a consistent start under `loads`: first the node rotations are relaxed
    /// onto moment equilibrium with the translations held (the rotations are quasi-static: massless, or
    /// with a rotary inertia so small that any imbalance would ring at a frequency no step resolves), then
    /// the accelerations are set from (M + M_A) a = F_ext - F_int(q, v) + M_A a_ref (zero for massless
    /// DOFs). The Bossak scheme is second order only from a consistent start; an inconsistent one (e.g. the
    /// zero acceleration of [`Beam::from_case`]) leaves an O(dt) velocity error from the first step. A
    /// prescribed head keeps its rotation and acceleration.
    pub fn make_consistent(&mut self, loads: &StepLoads) -> Result<(), BeamError> {
        self.check_loads(loads)?;
        if let Err(e) = self.relax_rotations(loads) {
            self.reset_trial();
            return Err(e);
        }
        self.initialize_acceleration(loads)
    }

    /// Newton on the rotational DOFs alone (translations held) for the static moment balance.
    fn relax_rotations(&mut self, loads: &StepLoads) -> Result<(), BeamError> {
        let nn = self.nodes();
        let t = self.time;
        self.ws.delta.fill(0.0);
        self.trial.clone_from(&self.state);
        self.trial.v.fill(0.0);
        let eval = Eval {
            loads,
            dynamic: None,
            load_factor: 1.0,
        };
        let tol = self.params.newton_tolerance;
        let max_it = self.params.newton_max_iterations;
        let first = if loads.head.is_some() { 1 } else { 0 };
        let mut it = 0;
        loop {
            self.assemble(&eval, true);
            let p = &self.params;
            let fs = p.bending_stiffness / (p.length * p.length);
            let mut res: f64 = 0.0;
            for i in first..nn {
                res = res.max(self.ws.r[3 * i + 2].abs() / (fs * p.length));
            }
            if res <= tol {
                break;
            }
            if it >= max_it || !res.is_finite() {
                return Err(BeamError::NewtonNotConverged {
                    t,
                    iterations: it,
                    residual: res,
                });
            }
            for i in 0..3 * nn {
                if i % 3 != 2 || i < 3 * first {
                    self.ws.k.row_mut(i).fill(0.0);
                    self.ws.k.column_mut(i).fill(0.0);
                    self.ws.k[(i, i)] = 1.0;
                    self.ws.r[i] = 0.0;
                }
            }
            lu::factor(&mut self.ws.k, &mut self.ws.piv).map_err(|dof| BeamError::SingularMatrix { t, dof })?;
            lu::solve(&self.ws.k, &self.ws.piv, &mut self.ws.r);
            self.ws.delta -= &self.ws.r;
            self.sync_trial_q();
            it += 1;
        }
        self.sync_trial_q();
        self.state.q.copy_from(&self.trial.q);
        self.ws.delta.fill(0.0);
        self.trial.v.copy_from(&self.state.v);
        Ok(())
    }

    /// The acceleration half of [`Beam::make_consistent`], without touching q.
    pub fn initialize_acceleration(&mut self, loads: &StepLoads) -> Result<(), BeamError> {
        self.check_loads(loads)?;
        self.ws.delta.fill(0.0);
        self.trial.clone_from(&self.state);
        self.trial_dt = None;
        // Residual without inertia at the committed state: F_int - F_ext (+ added-mass term with a = 0).
        let eval = Eval {
            loads,
            dynamic: None,
            load_factor: 1.0,
        };
        let props = self.props;
        self.assemble_with(eval, false, props);
        let nn = self.nodes();
        let k = &mut self.ws.k;
        k.fill(0.0);
        for i in 0..3 * nn {
            k[(i, i)] = self.mass[i];
        }
        // Massless DOFs keep a = 0: the identity row with a zero right-hand side (set below).
        let massless = |i: usize, m: &DVector<f64>| m[i] == 0.0;
        if let Some(am) = &loads.added_mass {
            for j in 0..2 * nn {
                let dj = 3 * (j / 2) + j % 2;
                for i in 0..2 * nn {
                    let di = 3 * (i / 2) + i % 2;
                    k[(di, dj)] += am.matrix[(i, j)];
                    self.ws.r[di] -= am.matrix[(i, j)] * am.reference_acceleration[j];
                }
            }
        }
        // k a = -r
        self.ws.r.neg_mut();
        for i in 0..3 * nn {
            if massless(i, &self.mass) {
                self.ws.k[(i, i)] = 1.0;
                self.ws.r[i] = 0.0;
            }
        }
        if loads.head.is_some() {
            for i in 0..3 {
                let ai = self.state.a[i];
                for row in 0..3 * nn {
                    let kri = self.ws.k[(row, i)];
                    self.ws.r[row] -= kri * ai;
                }
                self.ws.k.row_mut(i).fill(0.0);
                self.ws.k.column_mut(i).fill(0.0);
                self.ws.k[(i, i)] = 1.0;
                self.ws.r[i] = ai;
            }
        }
        let t = self.time;
        lu::factor(&mut self.ws.k, &mut self.ws.piv).map_err(|dof| BeamError::SingularMatrix { t, dof })?;
        lu::solve(&self.ws.k, &self.ws.piv, &mut self.ws.r);
        self.state.a.copy_from(&self.ws.r);
        self.trial.a.copy_from(&self.ws.r);
        Ok(())
    }
}

/// Static tangent stiffness dF_int/dq of a beam with `params` at `q` (no damping, no active moment).
pub fn stiffness_matrix(params: &BeamParams, q: &DVector<f64>) -> DMatrix<f64> {
    let n = 3 * params.nodes();
    let mut k = DMatrix::zeros(n, n);
    let mut ke = Matrix6::zeros();
    let props = ElementProps {
        eta: 0.0,
        ..params.element_props()
    };
    {
        for e in 0..params.elements {
            let mut qe = [0.0; 6];
            qe.copy_from_slice(&q.as_slice()[3 * e..3 * e + 6]);
            element::internal_force(&props, &qe, &[0.0; 6], [0.0, 0.0], 0.0, Some(&mut ke));
            for j in 0..6 {
                for i in 0..6 {
                    k[(3 * e + i, 3 * e + j)] += ke[(i, j)];
                }
            }
        }
    }
    k
}

#[cfg(test)]
mod tests;
