//! The case file's sections: one struct per `[section]` (and `[actuation.*]` sub-table), each key a field
//! with its unit, each struct followed by the enums its keys take. The allowed ranges are in `validate.rs`.

use serde::{Deserialize, Serialize};

/// The beam (the paper's §2, Eq. 4-5).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Structure {
    /// Body length L (m).
    pub length: f64,
    /// Mass per unit length m (kg/m).
    pub mass_per_length: f64,
    /// Bending stiffness EI (N m^2).
    pub bending_stiffness: f64,
    /// Kelvin–Voigt coefficient eta (s): bending moment EI (kappa + eta dkappa/dt).
    pub damping: f64,
    /// Number of beam elements (= fluid panels).
    pub elements: usize,
    /// Axial stiffness EA (N), a penalty that keeps the beam in-extensible.
    pub axial_stiffness: f64,
}

/// The surrounding fluid and its loads (the paper's §2: panel method, Kutta condition, loads, friction drag).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fluid {
    /// Density rho (kg/m^3).
    pub density: f64,
    /// Uniform free-stream velocity (x, y) (m/s).
    pub stream_velocity: [f64; 2],
    /// How the influence system is solved each step.
    pub linear_solver: LinearSolver,
    /// Whether the leading-edge suction force is included.
    pub leading_edge_suction: bool,
    /// How the nodal loads follow from the solved flow.
    pub load_model: LoadModel,
    /// Where the trailing edge puts the particle it sheds.
    pub shedding: Shedding,
    /// Whether the turbulent flat-plate friction drag acts.
    pub friction_drag: bool,
    /// Kinematic viscosity nu (m^2/s), used only by the friction drag.
    pub kinematic_viscosity: f64,
}

/// Solver of the panel influence system.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LinearSolver {
    /// Direct LU factorisation of the current matrix.
    Lu,
    /// Newton's iteration X <- X (2I - A X) from the previous step's inverse (the paper's).
    NewtonInverse,
}

/// How the panel method turns the solved flow into nodal loads ([`crate::fluid`] module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LoadModel {
    /// Lumped-vortex Bernoulli pressure jump on each panel plus the calibrated leading-edge suction on node
    /// 0, forward Euler for a new wake particle's first step: the most accurate against the classical
    /// rigid-plate theory at U dt = h, but O(h) inconsistent with the vortex impulse.
    Pressure,
    /// Forces on the discrete vortices (unsteady potential-jump term on each panel, Kutta–Joukowski on each
    /// node vortex, the force of creating the shed particle away from the trailing-edge node) and the same
    /// Adams–Bashforth weights for every particle: momentum of body plus vortex impulse conserved to second
    /// order in dt.
    VortexForce,
}

/// Where the trailing edge puts the particle it sheds ([`crate::fluid::shedding`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Shedding {
    /// At the distance from the last collocation point that balances the near wake's particles against the
    /// body's vortex row for the step's particle spacing: the near-wake error does not grow as the step
    /// shrinks.
    Lattice,
    /// A quarter of the step's relative path behind an effective trailing edge a quarter panel ahead of the
    /// node (the lumped-vortex rule): exact in the same sense at U dt = one panel, too far from the body when
    /// the particles are spaced more finely.
    QuarterPanel,
}

/// The free vortex-particle wake.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Wake {
    /// Desingularised kernel of the wake vortices.
    pub kernel: KernelKind,
    /// Kernel core radius delta (m).
    pub core_radius: f64,
    /// How wake velocities are summed.
    pub summation: Summation,
    /// Fast summation: requested relative velocity error (dimensionless), in [1e-12, 1e-2].
    pub tolerance: f64,
    /// Whether particles farther than `freeze_distance` from the body stop being convected.
    pub freeze: bool,
    /// Distance from the body centre beyond which particles are frozen (body lengths).
    pub freeze_distance: f64,
    /// Whether particles farther than `remove_distance` from the body are removed (their circulation is
    /// accounted for).
    pub remove: bool,
    /// Distance from the body centre beyond which particles are removed (body lengths).
    pub remove_distance: f64,
    /// Whether same-sign neighbours (consecutive in shedding order) beyond `merge_distance` are merged.
    pub merge: bool,
    /// Distance from every body node beyond which particles may be merged (body lengths).
    pub merge_distance: f64,
    /// Largest separation of two particles that are merged (core radii).
    pub merge_radius: f64,
    /// The newest this-many particles (one is shed per step: the last this-many steps' particles) are never
    /// merged.
    pub merge_after: usize,
    /// Whether runs of four same-sign particles (consecutive in shedding order) closer together than a spacing
    /// growing with their distance from the body are replaced by two, conserving circulation, linear and
    /// angular impulse ([`crate::wake::coarsen`]).
    pub coarsen: bool,
    /// Distance from every body node within which particles are never coarsened (body lengths).
    pub coarsen_distance: f64,
    /// Target spacing of coarsened particles per unit distance from the nearest body node (dimensionless).
    pub coarsen_spacing_ratio: f64,
    /// Smallest target spacing, near the body (core radii).
    pub coarsen_min_spacing: f64,
    /// The newest this-many particles (the last this-many steps' particles) are never coarsened (steps).
    pub coarsen_after: usize,
    /// Whether a particle that crossed a body panel (all but the last) during a step is mirrored back across
    /// it before the step is accepted.
    pub reflect_crossings: bool,
    /// A particle closer than this fraction of a panel's length to a panel (all but the last) at the end of a
    /// step joins the body's bound circulation (dimensionless, panel lengths); 0 = never.
    pub absorb_distance: f64,
}

/// Regularisation of the point-vortex kernel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum KernelKind {
    /// Gaussian core: factor 1 - exp(-r^2 / delta^2); equals a point vortex beyond a few delta.
    Gaussian,
    /// Algebraic (Krasny) core: 1 / (r^2 + delta^2) in place of 1 / r^2.
    Algebraic,
}

/// Wake velocity evaluation method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Summation {
    /// All pairs, exact: O(N^2) per evaluation.
    Direct,
    /// Fast multipole method to `wake.tolerance`, O(N); all pairs summed directly below 800 particles, and the
    /// direct sum for the algebraic kernel (which has no exact point-vortex far field).
    Fast,
}

/// What drives the body (the paper's Eq. 6 and 7 of §2, the heave rig of §3.1). `kind` selects one of the sub-tables.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Actuation {
    /// Which actuator runs.
    pub kind: ActuationKind,
    /// `[actuation.feedback]`: delayed curvature feedback.
    pub feedback: Feedback,
    /// `[actuation.wave]`: the imposed travelling bending-moment wave.
    pub wave: Wave,
    /// `[actuation.heave]`: the validation rig's leading-edge heave.
    pub heave: Heave,
}

/// The actuator in use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ActuationKind {
    /// Passive body.
    None,
    /// Delayed curvature feedback M_f = chi kappa(s, t - tau).
    Feedback,
    /// Imposed travelling bending-moment wave (Eq. 7).
    Wave,
    /// Prescribed leading-edge heave with a clamped head, in a uniform stream (validation rig).
    Heave,
}

/// Delayed curvature feedback (Eq. 6).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Feedback {
    /// Gain chi (N m^2).
    pub gain: f64,
    /// Delay tau (s); must be a whole number of time steps.
    pub delay: f64,
}

/// Imposed travelling wave M(s, t) = M_amp(s) sin(2 pi s / lambda - 2 pi f t) (Eq. 7).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Wave {
    /// Moment amplitude at the head (N m); M_amp is linear in s.
    pub amplitude_head: f64,
    /// Moment amplitude at the tail (N m).
    pub amplitude_tail: f64,
    /// Wavelength lambda (m).
    pub wavelength: f64,
    /// Frequency f (Hz).
    pub frequency: f64,
    /// Soft start: the amplitude rises over this time with a C^2 smoothstep (s); 0 starts at full amplitude.
    pub ramp: f64,
}

/// Prescribed leading-edge heave y(0, t) = A sin(2 pi f t).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Heave {
    /// Heave amplitude A (m).
    pub amplitude: f64,
    /// Heave frequency f (Hz).
    pub frequency: f64,
}

/// The starting state (the paper's §2: a slight initial bend).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Initial {
    /// Uniform curvature of the slightly bent starting shape (1/m).
    pub curvature: f64,
    /// Initial head-first velocity (m/s).
    pub velocity: f64,
}

/// Time integration and iteration controls.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Numerics {
    /// Time step (s).
    pub dt: f64,
    /// Simulated time at which the run stops (s); with `stop = "quasi-steady"` the longest it may run.
    pub duration: f64,
    /// When the run ends: at `duration`, or as soon as the analysis window is quasi-steady or the body at
    /// rest ([`StopRule`]).
    pub stop: StopRule,
    /// `stop = "quasi-steady"`: how closely the last analysis window and the one before must agree, relative
    /// to the signal (dimensionless, in (0, 1)): V-bar within this times the RMS of V_par over both windows,
    /// the tail's dominant frequency (at least [`crate::analysis::MIN_PERIODS`] periods in each window) and
    /// its amplitude each within this times the larger of the two ([`crate::analysis::windows_agree`]);
    /// and the trend of V_par over both windows projects at most this times that RMS of change from now to
    /// twice the elapsed time ([`crate::analysis::projected_drift`]), so a run it stops is terminal, not
    /// merely slow to change.
    pub steady_tolerance: f64,
    /// `stop = "quasi-steady"`: the body is at rest when, over the whole last analysis window, its speed |V|
    /// stays below this times L F1 and its tail's lateral displacement below this times L, neither growing
    /// from the window's first half to its second (dimensionless, in (0, 1); F1 =
    /// `analysis.first_natural_frequency`); never where the linear analysis of the straight body finds it
    /// unstable ([`crate::onset::case_growth_rate`] positive), since a bend too small to see still grows.
    pub rest_tolerance: f64,
    /// Bossak alpha_B, in [-1/3, 0].
    pub bossak_alpha: f64,
    /// Structural Newton tolerance (residual relative to the load scale).
    pub newton_tolerance: f64,
    /// Structural Newton iteration limit.
    pub newton_max_iterations: usize,
    /// Fluid–structure coupling tolerance (relative change of nodal accelerations).
    pub coupling_tolerance: f64,
    /// Fluid–structure coupling iteration limit.
    pub coupling_max_iterations: usize,
    /// Run a case whose `dt` resolves the highest mode it can excite with fewer than
    /// [`crate::run::MIN_STEPS_PER_PERIOD`] steps per period (refused otherwise), with a warning on stderr and
    /// in `summary.json`. Left out of the case's TOML when false, so a case's hash (its sweep point id and
    /// checkpoint case hash) is the one it had before the key existed.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub allow_under_resolved: bool,
}

/// When a run ends (`numerics.stop`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum StopRule {
    /// At `numerics.duration`.
    Duration,
    /// At the check (every [`StopRule::check_every`] steps) at which the last analysis window and the one
    /// before agree within `numerics.steady_tolerance`, and their trend projects no more change than that to
    /// twice the elapsed time, for the second time in a row (the paper's "until a quasi-steady state is
    /// achieved", in the terminal sense; [`crate::run::STEADY_CHECKS`]), or at which the body is at rest over
    /// the last window (`numerics.rest_tolerance`; never a body whose straight shape is linearly unstable);
    /// at `numerics.duration` at the latest.
    QuasiSteady,
}

impl StopRule {
    /// Steps between two checks of the quasi-steady rule for an analysis window of `window_steps` steps: an
    /// eighth of the window, so a run stops at most an eighth of a window after it became steady, and the
    /// checks (two FFTs of a window each) cost next to nothing against the steps between them.
    pub fn check_every(window_steps: usize) -> usize {
        (window_steps / 8).max(1)
    }
}

/// Post-processing of a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Analysis {
    /// Length of the analysis window at the end of the run (steps).
    pub window_steps: usize,
    /// F1 (Hz): delays and periods are reported relative to T1 = 1/F1.
    pub first_natural_frequency: f64,
}

/// What a run writes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Output {
    /// One time-series row every this many steps.
    pub timeseries_every: usize,
    /// One snapshot (body and wake, see [`crate::io::snapshot`]) every this many steps; 0 = by
    /// `snapshot_interval`, or off when that is 0 too.
    pub snapshot_every: usize,
    /// One snapshot every this much simulated time (s), a whole number of steps; 0 = off (use
    /// `snapshot_every`). At most one of the two is non-zero.
    pub snapshot_interval: f64,
    /// The wake goes into every this-many-th snapshot (1 = all, 0 = none); the body is in every snapshot and
    /// the last snapshot of a run always holds the wake.
    pub snapshot_wake_every: usize,
    /// Also write each snapshot as VTK polydata (`.vtp`) with a ParaView collection `snapshots.pvd`.
    pub vtk: bool,
    /// Write a checkpoint every this many steps (0: not on a step schedule).
    pub checkpoint_every: usize,
    /// Write a checkpoint when this much wall-clock time passed since the last one (s; 0: not on a clock).
    pub checkpoint_interval: f64,
    /// Measure the wall time of each step's phases on the stepping thread ([`crate::cost::StepCost`]) and
    /// write it into `summary.json` as `phase_wall_time`.
    pub step_cost: bool,
}

/// What a run watches each step; a breach stops it with a diagnostic (`failure.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Health {
    /// Largest relative deviation of the body length (along the arcs of its tangents, [`crate::beam::Beam::curve_length`]) from L (dimensionless).
    pub max_stretch: f64,
    /// Passive body in still fluid: largest growth of kinetic + strain energy over its initial value
    /// (including the fluid's initial added-mass energy), relative to it (dimensionless).
    pub energy_growth: f64,
    /// Whether a wake particle crossing a body panel (the last panel excepted) stops the run.
    pub wake_crossing: bool,
}

/// The rigid flat plate of the `swimfsi fluid` prescribed-motion driver (validation rig in the stream
/// `fluid.stream_velocity`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Plate {
    /// The prescribed motion.
    pub motion: PlateMotion,
    /// Chord c (m).
    pub chord: f64,
    /// Number of panels.
    pub panels: usize,
    /// (Mean) angle of attack, nose up (rad).
    pub angle_of_attack: f64,
    /// Heave amplitude (m) or pitch amplitude (rad).
    pub amplitude: f64,
    /// Heave or pitch frequency f (Hz).
    pub frequency: f64,
    /// Pitch axis behind the leading edge (chords); also the moment reference point.
    pub pitch_axis: f64,
    /// Time step (s).
    pub dt: f64,
    /// Number of time steps.
    pub steps: usize,
}

/// Prescribed motion of the plate driver.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PlateMotion {
    /// Impulsive start at the angle of attack (Wagner).
    Impulsive,
    /// Harmonic heave h = amplitude sin(2 pi f t) (Theodorsen, Garrick).
    Heave,
    /// Harmonic pitch alpha = angle_of_attack + amplitude sin(2 pi f t) about the pitch axis.
    Pitch,
}
