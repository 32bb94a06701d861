//! `swimfsi.onset`: the linear stability of the case's straight body under its delayed feedback, as
//! `swimfsi onset` computes it ([`swimfsi::onset::OnsetRequest::chart`]), as NumPy arrays indexed by
//! (damping, gain, delay, mode); `swimfsi.measure_onset`: its growth rates measured on the nonlinear
//! solver, as `swimfsi onset --measure` ([`swimfsi::onset::measure::measure`]).

use crate::case::PyCase;
use crate::numbers;
use numpy::IntoPyArray;
use numpy::ndarray::Array4;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use swimfsi::Case;
use swimfsi::onset::measure::{MeasureError, MeasureSpec, MeasuredRow, Passive, measure};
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
/// `wall_seconds`. With `calibrate`, the model takes the solver's own fluid loading at rest: a free-decay
/// run of each mode at each damping first (8 s each, about 11 CPU seconds for the default case), its
/// measured rate and frequency in the mode's row (`calibration`: `eta`, `mode`, `growth_per_s`,
/// `frequency_hz`, `predicted_per_s`, `predicted_hz`, NaN where not fitted; None without). ValueError
/// names the bad value and the rule (a heave case is refused; with `calibrate`, an under-resolved one).
#[pyfunction]
#[pyo3(signature = (case = None, tau_over_t1 = None, gain = None, damping = None, modes = DEFAULT_MODES,
    speed = 0.0, wake_panels = DEFAULT_WAKE_PANELS, calibrate = false))]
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
    calibrate: bool,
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
        calibrate,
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
        | OnsetError::UnderResolved(_)
        | OnsetError::CalibrationRuns { .. }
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
    match &model.calibration {
        Some(c) => out.set_item("calibration", passive_rows(py, &c.passive)?)?,
        None => out.set_item("calibration", py.None())?,
    }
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

/// The growth rates of [`onset`] measured on the nonlinear solver, as `swimfsi onset --measure`: for each
/// damping eta (s), seeded mode and delay tau/T1 (rounded to whole time steps), a `duration`-second run of
/// the case (at `gain` chi, N m^2, default the case's) from a straight body bent into a 1 mm-tail copy of the
/// seeded fluid-loaded mode, its deformation projected on the modes after every step and each mode's growth
/// rate fitted to the successive peaks. With `calibrate`, a run of each seeded mode without the feedback
/// first measures its free decay, and the calibrated prediction is given beside the linear model's.
///
/// About 11 CPU seconds a run of 8 s of the default case, in parallel over the cores (rayon's pool,
/// RAYON_NUM_THREADS); Ctrl-C takes effect once the runs end. Returns `rows`, a dict of arrays, one entry
/// per run with the feedback and mode of the model: `eta`, `tau_over_t1` (as run), `tau_steps` (int), `seeded_mode`, `mode` (int, 1-based),
/// `measured_per_s` (1/s), `predicted_per_s` (the model's rightmost root of the mode, 1/s),
/// `mean_v_par` (m/s, after max(1 s, 2 tau)), `predicted_wake_per_s` (with the wake's share about straight
/// swimming at that speed, when above 0.01 m/s), `largest_tail_m`, `fitted_until_s`, `measured_hz`,
/// `predicted_hz`, `calibrated_per_s`, `calibrated_hz`, `pencil_per_s`, `pencil_hz`, `pencil2_per_s`,
/// `pencil2_hz` (the two leading components fitted together by the matrix pencil; the seeded mode's rows
/// only), `failure` (str, empty unless the run failed), NaN where not fitted; `passive`, the free decays:
/// `eta`, `mode`, `growth_per_s`, `frequency_hz`, `predicted_per_s`, `predicted_hz`; and `wall_seconds`. ValueError names the argument,
/// the value and the rule, before any run (a heave case and an under-resolved one are refused); `duration`
/// is simulated seconds, more than 2, at most 20.
#[pyfunction]
#[pyo3(signature = (tau_over_t1, case = None, gain = None, damping = None, modes = vec![1, 2],
    duration = 8.0, calibrate = true))]
#[allow(clippy::too_many_arguments)]
pub fn measure_onset(
    py: Python<'_>,
    tau_over_t1: &Bound<'_, PyAny>,
    case: Option<PyCase>,
    gain: Option<f64>,
    damping: Option<&Bound<'_, PyAny>>,
    modes: Vec<usize>,
    duration: f64,
    calibrate: bool,
) -> PyResult<Py<PyDict>> {
    let case = case.map_or_else(Case::default, |c| c.inner);
    let spec = MeasureSpec {
        gain,
        damping: damping
            .map(|v| numbers("damping", v))
            .transpose()?
            .unwrap_or(vec![case.structure.damping]),
        delays_over_t1: numbers("tau_over_t1", tau_over_t1)?,
        modes,
        duration_s: duration,
        calibrate,
    };
    let argument = |field: &str| {
        match field {
            "delays_over_t1" => "tau_over_t1",
            "duration_s" => "duration",
            other => other,
        }
        .to_string()
    };
    let refused = |e: MeasureError| match e {
        MeasureError::Parameter {
            argument: a,
            value,
            rule,
        } => PyValueError::new_err(format!("{} = {value}: allowed: {rule}", argument(a))),
        MeasureError::NoValues { argument: a } => PyValueError::new_err(format!("{}: no value given", argument(a))),
        MeasureError::Onset(OnsetError::Modes { available, .. }) => PyValueError::new_err(format!(
            "modes = {:?}: allowed: 1 to {available} (the case's bending modes)",
            spec.modes
        )),
        e @ (MeasureError::UnderResolved(_) | MeasureError::Onset(OnsetError::Heave) | MeasureError::Mode { .. }) => {
            PyValueError::new_err(e.to_string())
        }
        other => PyRuntimeError::new_err(other.to_string()),
    };
    spec.check(&case).map_err(refused)?;
    let start = std::time::Instant::now();
    let m = py.detach(|| measure(&case, &spec)).map_err(refused)?;
    let out = PyDict::new(py);
    out.set_item("rows", measured_rows(py, &m.rows)?)?;
    out.set_item("passive", passive_rows(py, &m.passive)?)?;
    out.set_item("wall_seconds", start.elapsed().as_secs_f64())?;
    Ok(out.unbind())
}

/// A column of optional numbers, NaN where None.
fn column<T>(rows: &[T], f: impl Fn(&T) -> Option<f64>) -> Vec<f64> {
    rows.iter().map(|r| f(r).unwrap_or(f64::NAN)).collect()
}

/// The rows of the runs with the feedback as a dict of arrays.
fn measured_rows<'py>(py: Python<'py>, rows: &[MeasuredRow]) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let ints = |f: fn(&MeasuredRow) -> usize| rows.iter().map(|r| f(r) as i64).collect::<Vec<_>>();
    d.set_item("eta", column(rows, |r| Some(r.eta)).into_pyarray(py))?;
    d.set_item("tau_over_t1", column(rows, |r| Some(r.tau_over_t1)).into_pyarray(py))?;
    d.set_item("tau_steps", ints(|r| r.tau_steps).into_pyarray(py))?;
    d.set_item("seeded_mode", ints(|r| r.seeded_mode).into_pyarray(py))?;
    d.set_item("mode", ints(|r| r.mode).into_pyarray(py))?;
    for (name, f) in [
        (
            "measured_per_s",
            (|r| r.measured_per_s) as fn(&MeasuredRow) -> Option<f64>,
        ),
        ("predicted_per_s", |r| r.predicted_per_s),
        ("mean_v_par", |r| Some(r.mean_v_par)),
        ("predicted_wake_per_s", |r| r.predicted_wake_per_s),
        ("largest_tail_m", |r| Some(r.largest_tail_m)),
        ("fitted_until_s", |r| r.fitted_until_s),
        ("measured_hz", |r| r.measured_hz),
        ("predicted_hz", |r| r.predicted_hz),
        ("calibrated_per_s", |r| r.calibrated.map(|c| c.0)),
        ("calibrated_hz", |r| r.calibrated.map(|c| c.1)),
        ("pencil_per_s", |r| r.pencil[0].map(|c| c.0)),
        ("pencil_hz", |r| r.pencil[0].map(|c| c.1)),
        ("pencil2_per_s", |r| r.pencil[1].map(|c| c.0)),
        ("pencil2_hz", |r| r.pencil[1].map(|c| c.1)),
    ] {
        d.set_item(name, column(rows, f).into_pyarray(py))?;
    }
    let failures: Vec<&str> = rows.iter().map(|r| r.failure.as_deref().unwrap_or("")).collect();
    d.set_item("failure", py.import("numpy")?.call_method1("array", (failures, "U"))?)?;
    Ok(d)
}

/// The free decays as a dict of arrays.
fn passive_rows<'py>(py: Python<'py>, rows: &[Passive]) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("eta", column(rows, |p| Some(p.eta)).into_pyarray(py))?;
    let mode: Vec<i64> = rows.iter().map(|p| p.mode as i64).collect();
    d.set_item("mode", mode.into_pyarray(py))?;
    d.set_item("growth_per_s", column(rows, |p| p.growth_rate_per_s).into_pyarray(py))?;
    d.set_item("frequency_hz", column(rows, |p| p.frequency_hz).into_pyarray(py))?;
    d.set_item(
        "predicted_per_s",
        column(rows, |p| p.predicted.map(|p| p.0)).into_pyarray(py),
    )?;
    d.set_item(
        "predicted_hz",
        column(rows, |p| p.predicted.map(|p| p.1)).into_pyarray(py),
    )?;
    Ok(d)
}
