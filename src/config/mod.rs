//! The case file: what is simulated, in SI units, validated once at load (no physics here).
//!
//! A case is a TOML document. The embedded default ([`DEFAULT_CASE_TOML`], printed by `swimfsi init`) holds
//! every key with the paper's values; a user file is merged over it key by key, so it needs only the keys it
//! changes. Unknown keys are rejected, and every value is checked against its allowed range: a bad value is
//! reported as `key = value: rule (unit)` before any work starts.
//!
//! Where a key is: `sections.rs` holds one struct per `[section]` of the case file (`structure.length` is
//! [`Structure::length`]), each key a field documented with its unit; `validate.rs` holds the allowed range
//! of every key, grouped by section; `merge.rs` reads TOML text and merges a user file over the default key
//! by key. This file holds [`Case`], its loading and its errors.

mod merge;
mod sections;
mod validate;

pub use merge::{default_table, merge_into};
pub use sections::{
    Actuation, ActuationKind, Analysis, Feedback, Fluid, Health, Heave, Initial, KernelKind, LinearSolver, LoadModel,
    Numerics, Output, Plate, PlateMotion, Shedding, StopRule, Structure, Summation, Wake, Wave,
};

use merge::{parse_table, reject_unknown_keys};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::Path;

/// The embedded default case, with comments: the paper's swimmer under delayed feedback (Fig. 2).
pub const DEFAULT_CASE_TOML: &str = include_str!("../cases/default.toml");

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
        let text = read_input(path, "case file").map_err(|source| ConfigError::Io {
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
}

/// Largest case or sweep file read (bytes): checked before reading, so a huge file is refused at once
/// instead of being parsed into gigabytes first. The largest sweep (100,000 values) takes about 2 MB.
pub const MAX_INPUT_BYTES: u64 = 4 << 20;

/// Reads an input file (`what` names it in errors) of at most [`MAX_INPUT_BYTES`]: a regular file's size
/// is checked before reading, and any other (a pipe, a device such as /dev/zero or /dev/urandom) is read
/// only up to one byte past the limit, so no input makes the reader hang or fill the memory.
pub fn read_input(path: &Path, what: &str) -> Result<String, std::io::Error> {
    use std::io::Read;
    let len = std::fs::metadata(path)?.len();
    if len > MAX_INPUT_BYTES {
        return Err(std::io::Error::other(format!(
            "{len} bytes, more than the {MAX_INPUT_BYTES} (4 MiB) a {what} may have"
        )));
    }
    let mut bytes = Vec::new();
    std::fs::File::open(path)?
        .take(MAX_INPUT_BYTES + 1)
        .read_to_end(&mut bytes)?;
    if bytes.len() as u64 > MAX_INPUT_BYTES {
        return Err(std::io::Error::other(format!(
            "more than the {MAX_INPUT_BYTES} bytes (4 MiB) a {what} may have (read up to that limit: not a regular file)"
        )));
    }
    String::from_utf8(bytes).map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidData, e))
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
