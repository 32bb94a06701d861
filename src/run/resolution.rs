//! Whether a case's time step resolves the dynamics its run can excite, checked before a run starts.

use super::RunError;
use crate::Case;

/// Fewest time steps per period of the highest mode a run can excite ([`resolution_warnings`]): the
/// trapezoidal rule's period error, (omega dt)^2 / 12, is 0.8% there and grows as dt^2.
pub const MIN_STEPS_PER_PERIOD: f64 = 20.0;

/// Most elements of the body on which [`resolution_warnings`] computes the modes: its first three converge
/// at order 2 in the element size, within 1% at 40 elements, and a 2000-element modal analysis is not cheap.
const RESOLUTION_ELEMENTS: usize = 40;

/// The highest frequency (Hz) a run of `case` can excite, and what it is: the forcing frequency of a
/// travelling wave or a heave; for the feedback swimmer and the passive body the third fluid-loaded bending
/// mode of the body (free-free), since the delayed feedback destabilises the first three modes over the
/// delays of the paper's Fig. 6 and 7 (`docs/reproduction.md`).
fn highest_excited(case: &Case) -> Option<(f64, String)> {
    use crate::config::ActuationKind;
    let a = &case.actuation;
    match a.kind {
        ActuationKind::Wave => Some((a.wave.frequency, "actuation.wave.frequency".to_string())),
        ActuationKind::Heave => Some((a.heave.frequency, "actuation.heave.frequency".to_string())),
        ActuationKind::Feedback | ActuationKind::None => {
            let mut coarse = case.clone();
            coarse.structure.elements = coarse.structure.elements.min(RESOLUTION_ELEMENTS);
            let f = crate::coupling::fluid_loaded_frequencies(&coarse).ok()?;
            let k = f.len().min(3).checked_sub(1)?;
            let f = &f[k];
            let kind = if a.kind == ActuationKind::Feedback {
                "feedback"
            } else {
                "passive"
            };
            Some((
                *f,
                format!(
                    "fluid-loaded bending mode {} of the body, the highest a {kind} run can excite",
                    k + 1
                ),
            ))
        }
    }
}

/// What makes a run of `case` not resolve its own dynamics, before it starts: `numerics.dt` giving fewer
/// than [`MIN_STEPS_PER_PERIOD`] steps per period of the highest frequency the run can excite. A run with
/// such a warning is refused unless `numerics.allow_under_resolved`; then the warnings go into
/// `summary.json`.
pub fn resolution_warnings(case: &Case) -> Vec<String> {
    let dt = case.numerics.dt;
    let Some((f, what)) = highest_excited(case).filter(|(f, _)| f.is_finite() && *f > 0.0) else {
        return Vec::new();
    };
    let steps = 1.0 / (f * dt);
    if steps >= MIN_STEPS_PER_PERIOD {
        return Vec::new();
    }
    vec![format!(
        "numerics.dt = {} s: {} steps per period of {} Hz ({what}), fewer than {MIN_STEPS_PER_PERIOD}, so the \
         run does not resolve its own beat; use numerics.dt <= {} s, or set numerics.allow_under_resolved = true \
         to run anyway (summary.json then lists this warning)",
        fmt_short(dt),
        fmt_short(steps),
        fmt_short(f),
        fmt_short(1.0 / (MIN_STEPS_PER_PERIOD * f))
    )]
}

/// [`resolution_warnings`] as a refusal, unless `numerics.allow_under_resolved`: what `run`, `check` and
/// `sweep` (for every point, before the first runs) say before any work starts.
pub fn refuse_under_resolved(case: &Case) -> Result<(), RunError> {
    let warnings = resolution_warnings(case);
    match warnings.is_empty() || case.numerics.allow_under_resolved {
        true => Ok(()),
        false => Err(RunError::UnderResolved(warnings.join("\n"))),
    }
}

/// A number in at most 4 significant digits, for messages.
pub(super) fn fmt_short(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return x.to_string();
    }
    let digits = (3 - x.abs().log10().floor() as i32).max(0) as usize;
    let s = format!("{x:.digits$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}
