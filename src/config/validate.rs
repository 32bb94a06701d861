//! Validation: every key of a [`Case`] against its allowed range, grouped by section in the order of the case
//! file, all violations reported together as `key = value: rule (unit)`.

use super::{ActuationKind, Case, ConfigError, MAX_STEPS, StopRule, Violation, whole_steps};

impl Case {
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
        c.non_negative("wake.coarsen_distance", w.coarsen_distance, "body lengths");
        c.rule(
            "wake.coarsen_spacing_ratio",
            w.coarsen_spacing_ratio,
            (0.0..=1.0).contains(&w.coarsen_spacing_ratio),
            "must be in [0, 1] (spacing per distance from the body, dimensionless)".to_string(),
        );
        c.rule(
            "wake.coarsen_min_spacing",
            w.coarsen_min_spacing,
            w.coarsen_min_spacing > 0.0 && w.coarsen_min_spacing <= 100.0,
            "must be in (0, 100] (core radii)".to_string(),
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
                c.finite("actuation.feedback.gain", a.feedback.gain, "N m^2");
                c.non_negative("actuation.feedback.delay", a.feedback.delay, "s");
                if dt > 0.0
                    && dt.is_finite()
                    && a.feedback.delay.is_finite()
                    && a.feedback.delay >= 0.0
                    && self.delay_steps().is_none()
                {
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
                    "must be within +-pi / L = {} (structure.length L = {} m) so the start shape is at most a \
                     half circle (1/m)",
                    fmt_g(max),
                    fmt_g(s.length)
                ),
            );
        }
        c.finite("initial.velocity", self.initial.velocity, "m/s");

        let n = &self.numerics;
        c.positive("numerics.dt", n.dt, "s");
        c.positive("numerics.duration", n.duration, "s");
        if n.dt > 0.0 && n.dt.is_finite() && n.duration.is_finite() {
            c.rule(
                "numerics.duration",
                n.duration,
                n.duration >= n.dt,
                format!("must be at least one time step, dt = {} (s)", fmt_g(n.dt)),
            );
        }
        if n.dt > 0.0 && n.dt.is_finite() && n.duration.is_finite() && n.duration >= n.dt {
            // A run takes whole steps: a duration between two would be recorded as a time it did not run to.
            let k = (n.duration / n.dt).floor();
            c.rule(
                "numerics.duration",
                n.duration,
                whole_steps(n.duration, n.dt).is_some(),
                format!(
                    "must be a whole number of time steps (dt = {} s); the nearest valid durations are {} and {} (s)",
                    fmt_g(n.dt),
                    fmt_g(k * n.dt),
                    fmt_g((k + 1.0) * n.dt)
                ),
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
        if n.dt > 0.0
            && n.dt.is_finite()
            && n.duration.is_finite()
            && n.duration >= n.dt
            && self.total_steps() <= MAX_STEPS
        {
            let steps = self.total_steps();
            c.rule(
                "analysis.window_steps",
                self.analysis.window_steps,
                self.analysis.window_steps <= steps,
                format!("must not exceed the run's {steps} steps (numerics.duration / numerics.dt)"),
            );
        }
        c.rule(
            "numerics.steady_tolerance",
            n.steady_tolerance,
            n.steady_tolerance > 0.0 && n.steady_tolerance < 1.0,
            "must be in (0, 1) (relative agreement of two analysis windows, dimensionless)".to_string(),
        );
        c.rule(
            "numerics.rest_tolerance",
            n.rest_tolerance,
            n.rest_tolerance > 0.0 && n.rest_tolerance < 1.0,
            "must be in (0, 1) (speed over L F1 and tail displacement over L, dimensionless)".to_string(),
        );
        if n.stop == StopRule::QuasiSteady
            && n.dt > 0.0
            && n.dt.is_finite()
            && n.duration.is_finite()
            && n.duration >= n.dt
        {
            let window = self.analysis.window_steps;
            c.rule(
                "numerics.duration",
                n.duration,
                self.total_steps() >= window.saturating_mul(2),
                format!(
                    "with numerics.stop = \"quasi-steady\" must hold two analysis windows to compare, \
                     2 analysis.window_steps = {} steps of numerics.dt, {} (s); or use numerics.stop = \"duration\"",
                    window.saturating_mul(2),
                    fmt_g(window as f64 * 2.0 * n.dt)
                ),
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
        if o.snapshot_interval > 0.0
            && o.snapshot_interval.is_finite()
            && n.dt > 0.0
            && n.dt.is_finite()
            && n.dt.is_finite()
        {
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
        if n.dt > 0.0 && n.dt.is_finite() && n.duration.is_finite() && n.duration >= n.dt {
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
        if a.kind == ActuationKind::Feedback
            && n.dt > 0.0
            && n.dt.is_finite()
            && a.feedback.delay.is_finite()
            && a.feedback.delay >= 0.0
        {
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

/// A value for messages: at most 12 decimals, trailing zeros trimmed (so 0.6000000000000001 reads 0.6); in
/// exponent form beyond 1e9 or below 1e-4 in magnitude (so 1e300 is not 301 digits, nor 1e-300 a 0); NaN
/// as TOML's `nan`.
pub(crate) fn fmt_g(x: f64) -> String {
    if x.is_nan() {
        // As TOML spells it, so the message quotes the input.
        return "nan".to_string();
    }
    if !x.is_finite() || x == 0.0 {
        return x.to_string();
    }
    if !(1e-4..1e9).contains(&x.abs()) {
        return format!("{x:e}");
    }
    let s = format!("{:.12}", x);
    let s = s.trim_end_matches('0').trim_end_matches('.');
    s.to_string()
}

/// A value as a message shows it ([`fmt_g`] for numbers).
trait Readable {
    fn readable(&self) -> String;
}

impl Readable for f64 {
    fn readable(&self) -> String {
        fmt_g(*self)
    }
}

impl Readable for usize {
    fn readable(&self) -> String {
        self.to_string()
    }
}

#[derive(Default)]
struct Checker {
    violations: Vec<Violation>,
}

impl Checker {
    fn rule(&mut self, key: &str, value: impl Readable, ok: bool, rule: String) {
        if !ok {
            self.violations.push(Violation {
                key: key.to_string(),
                value: value.readable(),
                rule,
            });
        }
    }
    fn positive(&mut self, key: &str, v: f64, unit: &str) {
        let rule = match v.is_finite() {
            true => format!("must be > 0 ({unit})"),
            false => format!("must be a finite number > 0 ({unit})"),
        };
        self.rule(key, v, v.is_finite() && v > 0.0, rule);
    }
    fn non_negative(&mut self, key: &str, v: f64, unit: &str) {
        let rule = match v.is_finite() {
            true => format!("must be >= 0 ({unit})"),
            false => format!("must be a finite number >= 0 ({unit})"),
        };
        self.rule(key, v, v.is_finite() && v >= 0.0, rule);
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
