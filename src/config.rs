//! The case file: what is simulated, in SI units, validated once at load (no physics here).
//!
//! A case is a TOML document. The embedded default ([`DEFAULT_CASE_TOML`], printed by `swimfsi init`) holds
//! every key with the paper's values; a user file is merged over it key by key, so it needs only the keys it
//! changes. Unknown keys are rejected, and every value is checked against its allowed range: a bad value is
//! reported as `key = value: rule (unit)` before any work starts.

use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::Path;

/// The embedded default case, with comments: the paper's swimmer under delayed feedback (Fig. 2).
pub const DEFAULT_CASE_TOML: &str = include_str!("cases/default.toml");

/// A whole simulation case.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Case {
    /// `[structure]`: the beam (length, mass, stiffness, damping, elements).
    pub structure: Structure,
    /// `[fluid]`: density, free stream, panel-method options, friction drag.
    pub fluid: Fluid,
    /// `[wake]`: the vortex-particle kernel, its summation and far-wake management.
    pub wake: Wake,
    /// `[actuation]`: which actuator drives the body, and the settings of each.
    pub actuation: Actuation,
    /// `[initial]`: the starting bend and forward velocity.
    pub initial: Initial,
    /// `[numerics]`: time step, duration, integrator and solver tolerances.
    pub numerics: Numerics,
    /// `[analysis]`: the analysis window and the F1 used for tau/T1 and T/T1.
    pub analysis: Analysis,
    /// `[output]`: time series, snapshots and checkpoints.
    pub output: Output,
    /// `[plate]`: the rigid plate of the `swimfsi fluid` driver.
    pub plate: Plate,
    /// `[health]`: the checks made after every step.
    pub health: Health,
}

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
    /// Gain chi (N m/rad).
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
    /// Simulated time at which the run stops (s).
    pub duration: f64,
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

/// A case that could not be read or is not valid.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("cannot read case file {path}: {source}")]
    Io { path: String, source: std::io::Error },
    /// Not TOML, an unknown key, or a value of the wrong type.
    #[error("{origin}: {message}")]
    Parse { origin: String, message: String },
    /// One or more values outside their allowed range.
    #[error("{}", .0.iter().map(ToString::to_string).collect::<Vec<_>>().join("\n"))]
    Invalid(Vec<Violation>),
}

/// One value that breaks its rule, e.g. `structure.bending_stiffness = -3: must be > 0 (N m^2)`.
#[derive(Debug, Clone, PartialEq)]
pub struct Violation {
    /// Dotted key, e.g. `structure.bending_stiffness`.
    pub key: String,
    /// The offending value as written.
    pub value: String,
    /// What is allowed, with the unit.
    pub rule: String,
}

impl fmt::Display for Violation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} = {}: {}", self.key, self.value, self.rule)
    }
}

impl Default for Case {
    fn default() -> Self {
        Case::from_toml_str(DEFAULT_CASE_TOML, "default case").expect("the embedded default case is valid")
    }
}

impl Case {
    /// Reads a case file, merged over the default, and validates it.
    pub fn from_file(path: &Path) -> Result<Case, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Io {
            path: path.display().to_string(),
            source,
        })?;
        Case::from_toml_str(&text, &path.display().to_string())
    }

    /// Reads the case from an optional file; without one, the embedded default.
    pub fn load(path: Option<&Path>) -> Result<Case, ConfigError> {
        match path {
            Some(p) => Case::from_file(p),
            None => Ok(Case::default()),
        }
    }

    /// Parses TOML text (merged over the default case) and validates it; `origin` names it in errors.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Case, ConfigError> {
        let user = parse_table(text, origin)?;
        let mut merged = default_table().clone();
        reject_unknown_keys(&user, &merged, "", origin)?;
        merge_into(&mut merged, user);
        Case::from_table(merged, origin)
    }

    /// Builds a case from an already merged TOML table and validates it.
    pub fn from_table(table: toml::Table, origin: &str) -> Result<Case, ConfigError> {
        let case: Case =
            serde_path_to_error::deserialize(toml::Value::Table(table)).map_err(|e| ConfigError::Parse {
                origin: origin.to_string(),
                message: format!("{}: {}", e.path(), e.inner().message().trim()),
            })?;
        case.validate()?;
        Ok(case)
    }

    /// The case as TOML text (the effective case a run records).
    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).expect("a case always serialises")
    }

    /// Time step count of the feedback delay, when it is a whole number of steps.
    pub fn delay_steps(&self) -> Option<usize> {
        whole_steps(self.actuation.feedback.delay, self.numerics.dt)
    }

    /// Number of time steps until `numerics.duration`.
    pub fn total_steps(&self) -> usize {
        (self.numerics.duration / self.numerics.dt).round() as usize
    }

    /// Checks every value against its allowed range; all violations are reported together.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let mut c = Checker::default();
        let s = &self.structure;
        c.positive("structure.length", s.length, "m");
        c.positive("structure.mass_per_length", s.mass_per_length, "kg/m");
        c.positive("structure.bending_stiffness", s.bending_stiffness, "N m^2");
        c.non_negative("structure.damping", s.damping, "s");
        c.count("structure.elements", s.elements, 2, 2000);
        c.positive("structure.axial_stiffness", s.axial_stiffness, "N");
        if s.axial_stiffness.is_finite() && s.bending_stiffness > 0.0 && s.length > 0.0 {
            // The penalty must dominate bending, or the beam visibly stretches.
            let min = 100.0 * s.bending_stiffness / (s.length * s.length);
            c.rule(
                "structure.axial_stiffness",
                s.axial_stiffness,
                s.axial_stiffness >= min,
                format!("must be >= 100 EI / L^2 = {min} to keep the beam in-extensible (N)"),
            );
        }

        let f = &self.fluid;
        c.positive("fluid.density", f.density, "kg/m^3");
        for (i, v) in f.stream_velocity.iter().enumerate() {
            c.finite(&format!("fluid.stream_velocity[{i}]"), *v, "m/s");
        }
        c.positive("fluid.kinematic_viscosity", f.kinematic_viscosity, "m^2/s");

        let w = &self.wake;
        c.positive("wake.core_radius", w.core_radius, "m");
        c.rule(
            "wake.tolerance",
            w.tolerance,
            (1e-12..=1e-2).contains(&w.tolerance),
            "must be in [1e-12, 1e-2] (relative velocity error, dimensionless)".to_string(),
        );
        c.positive("wake.freeze_distance", w.freeze_distance, "body lengths");
        c.positive("wake.remove_distance", w.remove_distance, "body lengths");
        c.non_negative("wake.merge_distance", w.merge_distance, "body lengths");
        c.rule(
            "wake.merge_radius",
            w.merge_radius,
            w.merge_radius > 0.0 && w.merge_radius <= 10.0,
            "must be in (0, 10] (core radii)".to_string(),
        );
        c.rule(
            "wake.absorb_distance",
            w.absorb_distance,
            (0.0..=0.5).contains(&w.absorb_distance),
            "must be in [0, 0.5] (panel lengths; 0 = never absorb)".to_string(),
        );

        let dt = self.numerics.dt;
        let a = &self.actuation;
        match a.kind {
            ActuationKind::Feedback => {
                c.finite("actuation.feedback.gain", a.feedback.gain, "N m/rad");
                c.non_negative("actuation.feedback.delay", a.feedback.delay, "s");
                if dt > 0.0 && a.feedback.delay.is_finite() && a.feedback.delay >= 0.0 && self.delay_steps().is_none() {
                    let n = (a.feedback.delay / dt).floor();
                    c.rule(
                        "actuation.feedback.delay",
                        a.feedback.delay,
                        false,
                        format!(
                            "must be a whole number of time steps (dt = {dt} s); the nearest valid delays are {} and {} (s)",
                            fmt_g(n * dt),
                            fmt_g((n + 1.0) * dt)
                        ),
                    );
                }
            }
            ActuationKind::Wave => {
                c.non_negative("actuation.wave.amplitude_head", a.wave.amplitude_head, "N m");
                c.non_negative("actuation.wave.amplitude_tail", a.wave.amplitude_tail, "N m");
                c.positive("actuation.wave.wavelength", a.wave.wavelength, "m");
                c.positive("actuation.wave.frequency", a.wave.frequency, "Hz");
                c.non_negative("actuation.wave.ramp", a.wave.ramp, "s");
            }
            ActuationKind::Heave => {
                c.non_negative("actuation.heave.amplitude", a.heave.amplitude, "m");
                c.positive("actuation.heave.frequency", a.heave.frequency, "Hz");
            }
            ActuationKind::None => {}
        }

        c.finite("initial.curvature", self.initial.curvature, "1/m");
        if self.initial.curvature.is_finite() && s.length > 0.0 {
            let max = std::f64::consts::PI / s.length;
            c.rule(
                "initial.curvature",
                self.initial.curvature,
                self.initial.curvature.abs() <= max,
                format!(
                    "must be within +-pi / L = {} so the start shape is at most a half circle (1/m)",
                    fmt_g(max)
                ),
            );
        }
        c.finite("initial.velocity", self.initial.velocity, "m/s");

        let n = &self.numerics;
        c.positive("numerics.dt", n.dt, "s");
        c.positive("numerics.duration", n.duration, "s");
        if n.dt > 0.0 && n.duration.is_finite() {
            c.rule(
                "numerics.duration",
                n.duration,
                n.duration >= n.dt,
                format!("must be at least one time step, dt = {} (s)", fmt_g(n.dt)),
            );
        }
        c.rule(
            "numerics.bossak_alpha",
            n.bossak_alpha,
            (-1.0 / 3.0..=0.0).contains(&n.bossak_alpha),
            "must be in [-1/3, 0] (dimensionless)".to_string(),
        );
        c.positive("numerics.newton_tolerance", n.newton_tolerance, "dimensionless");
        c.count("numerics.newton_max_iterations", n.newton_max_iterations, 1, 1000);
        c.positive("numerics.coupling_tolerance", n.coupling_tolerance, "dimensionless");
        c.count("numerics.coupling_max_iterations", n.coupling_max_iterations, 1, 10000);

        c.count("analysis.window_steps", self.analysis.window_steps, 2, usize::MAX);
        if n.dt > 0.0 && n.duration.is_finite() && n.duration >= n.dt {
            let steps = self.total_steps();
            c.rule(
                "analysis.window_steps",
                self.analysis.window_steps,
                self.analysis.window_steps <= steps,
                format!("must not exceed the run's {steps} steps (numerics.duration / numerics.dt)"),
            );
        }
        c.positive(
            "analysis.first_natural_frequency",
            self.analysis.first_natural_frequency,
            "Hz",
        );
        c.count("output.timeseries_every", self.output.timeseries_every, 1, usize::MAX);
        let o = &self.output;
        c.non_negative("output.snapshot_interval", o.snapshot_interval, "s");
        if o.snapshot_interval > 0.0 && o.snapshot_interval.is_finite() && n.dt > 0.0 {
            let ok = whole_steps(o.snapshot_interval, n.dt).is_some_and(|k| k >= 1);
            let k = (o.snapshot_interval / n.dt).floor().max(1.0);
            c.rule(
                "output.snapshot_interval",
                o.snapshot_interval,
                ok,
                format!(
                    "must be a whole number of time steps (dt = {} s); the nearest valid intervals are {} and {} (s)",
                    fmt_g(n.dt),
                    fmt_g(k * n.dt),
                    fmt_g((k + 1.0) * n.dt)
                ),
            );
            c.rule(
                "output.snapshot_every",
                o.snapshot_every,
                o.snapshot_every == 0,
                "must be 0 when output.snapshot_interval is set (give one schedule, steps or seconds)".to_string(),
            );
        }
        c.non_negative("output.checkpoint_interval", self.output.checkpoint_interval, "s");
        let h = &self.health;
        c.rule(
            "health.max_stretch",
            h.max_stretch,
            h.max_stretch > 0.0 && h.max_stretch <= 1.0,
            "must be in (0, 1] (relative length change, dimensionless)".to_string(),
        );
        c.positive("health.energy_growth", h.energy_growth, "dimensionless");
        if n.dt > 0.0 && n.duration.is_finite() && n.duration >= n.dt {
            // The wake is preallocated for one particle per step: bound it before anything is allocated.
            c.rule(
                "numerics.duration",
                n.duration,
                self.total_steps() <= MAX_STEPS,
                format!(
                    "must be at most {MAX_STEPS} time steps of numerics.dt = {} (s)",
                    fmt_g(n.dt)
                ),
            );
        }
        if a.kind == ActuationKind::Feedback && n.dt > 0.0 && a.feedback.delay.is_finite() && a.feedback.delay >= 0.0 {
            // The delay buffer holds one body shape per delay step.
            c.rule(
                "actuation.feedback.delay",
                a.feedback.delay,
                a.feedback.delay / n.dt <= MAX_STEPS as f64,
                format!(
                    "must be at most {MAX_STEPS} time steps of numerics.dt = {} (s)",
                    fmt_g(n.dt)
                ),
            );
        }

        let pl = &self.plate;
        c.positive("plate.chord", pl.chord, "m");
        c.count("plate.panels", pl.panels, 2, 2000);
        c.finite("plate.angle_of_attack", pl.angle_of_attack, "rad");
        c.non_negative("plate.amplitude", pl.amplitude, "m or rad");
        c.positive("plate.frequency", pl.frequency, "Hz");
        c.finite("plate.pitch_axis", pl.pitch_axis, "chords");
        c.positive("plate.dt", pl.dt, "s");
        c.count("plate.steps", pl.steps, 1, 10_000_000);
        c.finish()
    }
}

/// The embedded default case as a TOML table, parsed once (every case and sweep point is merged over it).
pub fn default_table() -> &'static toml::Table {
    static TABLE: std::sync::OnceLock<toml::Table> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| DEFAULT_CASE_TOML.parse().expect("the embedded default case parses"))
}

/// Largest number of time steps of a run (the wake and the delay buffer are preallocated for the run).
pub const MAX_STEPS: usize = 10_000_000;

/// Whole number of steps of `dt` in `duration`, within round-off.
pub fn whole_steps(duration: f64, dt: f64) -> Option<usize> {
    if !(duration >= 0.0 && dt > 0.0 && duration.is_finite()) {
        return None;
    }
    let n = (duration / dt).round();
    ((duration - n * dt).abs() <= 1e-9 * dt.max(duration)).then_some(n as usize)
}

/// Shortest round-trip text of a value, for messages.
fn fmt_g(x: f64) -> String {
    let s = format!("{:.12}", x);
    let s = s.trim_end_matches('0').trim_end_matches('.');
    s.to_string()
}

fn parse_table(text: &str, origin: &str) -> Result<toml::Table, ConfigError> {
    text.parse::<toml::Table>().map_err(|e| ConfigError::Parse {
        origin: origin.to_string(),
        message: e.to_string().trim().to_string(),
    })
}

/// Every key of `user` must exist in `reference` (the full default case), with tables where it has tables.
fn reject_unknown_keys(
    user: &toml::Table,
    reference: &toml::Table,
    prefix: &str,
    origin: &str,
) -> Result<(), ConfigError> {
    for (key, value) in user {
        let path = if prefix.is_empty() {
            key.clone()
        } else {
            format!("{prefix}.{key}")
        };
        match (reference.get(key), value) {
            (None, _) => {
                let allowed: Vec<&str> = reference.keys().map(String::as_str).collect();
                return Err(ConfigError::Parse {
                    origin: origin.to_string(),
                    message: format!("unknown key `{path}`; allowed here: {}", allowed.join(", ")),
                });
            }
            (Some(toml::Value::Table(r)), toml::Value::Table(u)) => reject_unknown_keys(u, r, &path, origin)?,
            (Some(toml::Value::Table(_)), other) => {
                return Err(ConfigError::Parse {
                    origin: origin.to_string(),
                    message: format!("`{path}` must be a table, not the {} `{other}`", other.type_str()),
                });
            }
            _ => {}
        }
    }
    Ok(())
}

/// Merges `over` into `base`: tables recursively, every other value replaced.
pub fn merge_into(base: &mut toml::Table, over: toml::Table) {
    for (key, value) in over {
        match (base.get_mut(&key), value) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge_into(b, o),
            (_, v) => {
                base.insert(key, v);
            }
        }
    }
}

#[derive(Default)]
struct Checker {
    violations: Vec<Violation>,
}

impl Checker {
    fn rule(&mut self, key: &str, value: impl fmt::Display, ok: bool, rule: String) {
        if !ok {
            self.violations.push(Violation {
                key: key.to_string(),
                value: value.to_string(),
                rule,
            });
        }
    }
    fn positive(&mut self, key: &str, v: f64, unit: &str) {
        self.rule(key, v, v.is_finite() && v > 0.0, format!("must be > 0 ({unit})"));
    }
    fn non_negative(&mut self, key: &str, v: f64, unit: &str) {
        self.rule(key, v, v.is_finite() && v >= 0.0, format!("must be >= 0 ({unit})"));
    }
    fn finite(&mut self, key: &str, v: f64, unit: &str) {
        self.rule(key, v, v.is_finite(), format!("must be a finite number ({unit})"));
    }
    fn count(&mut self, key: &str, v: usize, min: usize, max: usize) {
        let rule = if max == usize::MAX {
            format!("must be a whole number >= {min}")
        } else {
            format!("must be a whole number in [{min}, {max}]")
        };
        self.rule(key, v, (min..=max).contains(&v), rule);
    }
    fn finish(self) -> Result<(), ConfigError> {
        if self.violations.is_empty() {
            Ok(())
        } else {
            Err(ConfigError::Invalid(self.violations))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_case_is_valid_and_round_trips() {
        let case = Case::default();
        assert_eq!(case.structure.elements, 20);
        assert_eq!(case.delay_steps(), Some(471));
        let again = Case::from_toml_str(&case.to_toml_string(), "round trip").unwrap();
        assert_eq!(case, again);
    }

    #[test]
    fn whole_steps_detects_fractions() {
        assert_eq!(whole_steps(0.58875, 0.00125), Some(471));
        assert_eq!(whole_steps(0.5882, 0.00125), None);
        assert_eq!(whole_steps(0.0, 0.00125), Some(0));
    }
}
