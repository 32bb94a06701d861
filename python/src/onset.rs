//! `swimfsi.onset`: the linear stability of the case's straight body under its delayed feedback, as
//! `swimfsi onset` computes it ([`swimfsi::onset::OnsetRequest::chart`]), as NumPy arrays indexed by
//! (damping, gain, delay, mode).

use crate::case::PyCase;
use crate::numbers;
use numpy::IntoPyArray;
use numpy::ndarray::Array4;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use swimfsi::Case;
use swimfsi::onset::request::{DEFAULT_MODES, DEFAULT_WAKE_PANELS, MAX_WAKE_PANELS, MIN_WAKE_PANELS};
use swimfsi::onset::{OnsetChart, OnsetError, OnsetRequest, OnsetRow};

/// Linear stability of the straight body under the delayed curvature feedback, as `swimfsi onset`: for
/// each damping eta (s), gain chi (N m^2) and delay tau/T1 (rounded to whole time steps as a run rounds
/// it), the rightmost characteristic root of each of the first `modes` fluid-loaded bending modes. At
/// `speed` U > 0 (m/s) also the roots with the wake's share of a body swimming straight at U (a
/// frequency-domain panel model of `wake_panels` panels, 10 to 1000); at 0 those equal the others.
///
/// `tau_over_t1` defaults to 0.02, 0.03, ..., 3.0 (ascending, 0 to 100), `gain` (|chi| at most 1000 EI)
/// and `damping` (0 to 1 s) to the case's own; at most 1,000,000 (damping, gain, delay) points. Returns `frequencies_hz` (modes,), the model's fluid-loaded frequencies (Hz); `damping`, `gain`,
/// `tau_over_t1`, `tau_steps` (int) and `tau_s` (the delay as run, s) along their axes;
/// `growth_rate_per_s` (Re lambda, 1/s; > 0: the mode grows), `frequency_hz` (Im lambda / 2 pi, Hz),
/// `growth_rate_wake_per_s` and `frequency_wake_hz`, each of shape (damping, gain, delay, mode), NaN where
/// no root was found; `windows`, the tau/T1 intervals where each mode is unstable or leads (kind
/// "unstable", "leading", "unstable_wake", "leading_wake"), a dict of arrays `eta`, `chi`, `kind`, `mode`,
/// `from_tau_over_t1`, `to_tau_over_t1`, `peak_growth_rate_per_s`, `peak_at_tau_over_t1`; `speed` and
/// `wall_seconds`. ValueError names the bad value and the rule (a heave case is refused).
#[pyfunction]
#[pyo3(signature = (case = None, tau_over_t1 = None, gain = None, damping = None, modes = DEFAULT_MODES,
    speed = 0.0, wake_panels = DEFAULT_WAKE_PANELS))]
#[allow(clippy::too_many_arguments)]
pub fn onset(
    py: Python<'_>,
    case: Option<PyCase>,
    tau_over_t1: Option<&Bound<'_, PyAny>>,
    gain: Option<&Bound<'_, PyAny>>,
    damping: Option<&Bound<'_, PyAny>>,
    modes: usize,
    speed: f64,
    wake_panels: usize,
) -> PyResult<Py<PyDict>> {
    let case = case.map_or_else(Case::default, |c| c.inner);
    let defaults = OnsetRequest::of_case_defaults();
    let request = OnsetRequest {
        tau_over_t1: tau_over_t1
            .map(|v| numbers("tau_over_t1", v))
            .transpose()?
            .unwrap_or(defaults.tau_over_t1),
        gain: gain.map(|v| numbers("gain", v)).transpose()?,
        damping: damping.map(|v| numbers("damping", v)).transpose()?,
        modes,
        speed,
        wake_panels,
    };
    let start = std::time::Instant::now();
    let (model, _, chart) = py.detach(|| request.chart(&case)).map_err(|e| match e {
        OnsetError::Parameter {
            argument, value, rule, ..
        } if !matches!(argument, "dt" | "first_natural_frequency") => {
            PyValueError::new_err(format!("{argument} = {value}: allowed: {rule}"))
        }
        OnsetError::Modes { available, .. } => PyValueError::new_err(format!(
            "modes = {modes}: allowed: 1 to {available} (the case's bending modes)"
        )),
        OnsetError::WakePanels { .. } => PyValueError::new_err(format!(
            "wake_panels = {wake_panels}: allowed: {MIN_WAKE_PANELS} to {MAX_WAKE_PANELS} (with a speed above 0)"
        )),
        OnsetError::Heave
        | OnsetError::Parameter { .. }
        | OnsetError::NoValues { .. }
        | OnsetError::TooManyPoints { .. } => PyValueError::new_err(e.to_string()),
        other => PyRuntimeError::new_err(other.to_string()),
    })?;
    let wall_seconds = start.elapsed().as_secs_f64();
    let out = PyDict::new(py);
    out.set_item("frequencies_hz", model.frequencies_hz.clone().into_pyarray(py))?;
    let spec = &chart.spec;
    out.set_item("damping", spec.damping.clone().into_pyarray(py))?;
    out.set_item("gain", spec.gain.clone().into_pyarray(py))?;
    out.set_item("tau_over_t1", spec.tau_over_t1.clone().into_pyarray(py))?;
    // Every (eta, chi) has the same delays: the first's rows give them.
    let first: Vec<&OnsetRow> = chart
        .rows
        .iter()
        .step_by(model.modes())
        .take(spec.tau_over_t1.len())
        .collect();
    let steps: Vec<i64> = first.iter().map(|r| r.tau_steps as i64).collect();
    out.set_item("tau_steps", steps.into_pyarray(py))?;
    out.set_item(
        "tau_s",
        first.iter().map(|r| r.tau_s).collect::<Vec<_>>().into_pyarray(py),
    )?;
    let shape = (
        spec.damping.len(),
        spec.gain.len(),
        spec.tau_over_t1.len(),
        model.modes(),
    );
    for (name, field) in [
        ("growth_rate_per_s", (|r| r.growth_rate_per_s) as fn(&OnsetRow) -> f64),
        ("frequency_hz", |r| r.frequency_hz),
        ("growth_rate_wake_per_s", |r| r.growth_rate_wake_per_s),
        ("frequency_wake_hz", |r| r.frequency_wake_hz),
    ] {
        let values = Array4::from_shape_vec(shape, chart.rows.iter().map(field).collect())
            .expect("the chart's rows are by damping, gain, delay and mode");
        out.set_item(name, values.into_pyarray(py))?;
    }
    out.set_item("windows", windows(py, &chart)?)?;
    out.set_item("speed", spec.speed)?;
    out.set_item("wall_seconds", wall_seconds)?;
    Ok(out.unbind())
}

/// The chart's windows as a dict of arrays, one entry per window.
fn windows<'py>(py: Python<'py>, chart: &OnsetChart) -> PyResult<Bound<'py, PyDict>> {
    let w = &chart.windows;
    let d = PyDict::new(py);
    let column = |f: fn(&swimfsi::onset::Window) -> f64| w.iter().map(f).collect::<Vec<_>>();
    d.set_item("eta", column(|w| w.eta).into_pyarray(py))?;
    d.set_item("chi", column(|w| w.chi).into_pyarray(py))?;
    let kinds: Vec<&str> = w.iter().map(|w| w.kind.name()).collect();
    d.set_item("kind", py.import("numpy")?.call_method1("array", (kinds, "U"))?)?;
    d.set_item(
        "mode",
        w.iter().map(|w| w.mode as i64).collect::<Vec<_>>().into_pyarray(py),
    )?;
    d.set_item("from_tau_over_t1", column(|w| w.from_tau_over_t1).into_pyarray(py))?;
    d.set_item("to_tau_over_t1", column(|w| w.to_tau_over_t1).into_pyarray(py))?;
    d.set_item(
        "peak_growth_rate_per_s",
        column(|w| w.peak_growth_rate_per_s).into_pyarray(py),
    )?;
    d.set_item(
        "peak_at_tau_over_t1",
        column(|w| w.peak_at_tau_over_t1).into_pyarray(py),
    )?;
    Ok(d)
}
