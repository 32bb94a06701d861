//! `swimfsi.modes`, `swimfsi.stability`, `swimfsi.sweep` and `swimfsi.keep`: the body's natural
//! frequencies, the reduced model's stability chart and parameter studies, as dicts of NumPy arrays, and a
//! study's results kept without its time series.

use crate::case::PyCase;
use crate::run::{json_to_python, temporary_dir};
use numpy::IntoPyArray;
use numpy::ndarray::Array2;
use pyo3::exceptions::{PyKeyboardInterrupt, PyOSError, PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use swimfsi::Case;
use swimfsi::beam::{BeamParams, Support, natural_frequencies_supported};
use swimfsi::coupling::{case_support, fluid_loaded_frequencies_supported};
use swimfsi::delay::chart::Curve;
use swimfsi::delay::{Chart, ChartError, ChartSpec};
use swimfsi::sweep::{PointOutcome, Sweep, SweepInterrupted, SweepOptions, SweepProgress, extend_sweep, run_sweep};

/// Natural bending frequencies of the case's body, as `swimfsi modes --json`: `medium` ("fluid" or
/// "vacuum"), `support` ("free-free", or "clamped-head" for a heave case) and `frequencies_hz` (Hz,
/// ascending). In still fluid with the body's potential-flow added mass (default), or in vacuum.
#[pyfunction]
#[pyo3(signature = (case = None, vacuum = false))]
pub fn modes(py: Python<'_>, case: Option<PyCase>, vacuum: bool) -> PyResult<Py<PyDict>> {
    let case = case.map_or_else(Case::default, |c| c.inner);
    let support = case_support(&case);
    let frequencies = py
        .detach(|| match vacuum {
            true => natural_frequencies_supported(&BeamParams::from_case(&case), None, support)
                .map_err(|e| format!("modal analysis of the beam in vacuum: {e}")),
            false => fluid_loaded_frequencies_supported(&case, support)
                .map_err(|e| format!("fluid-loaded modal analysis: {e}")),
        })
        .map_err(PyRuntimeError::new_err)?;
    let d = PyDict::new(py);
    d.set_item("medium", if vacuum { "vacuum" } else { "fluid" })?;
    d.set_item(
        "support",
        match support {
            Support::Free => "free-free",
            Support::ClampedHead => "clamped-head",
        },
    )?;
    d.set_item("frequencies_hz", frequencies.into_pyarray(py))?;
    Ok(d.unbind())
}

/// Stability chart of the reduced model y'' + eta*delta*y' + delta*y = b*y(t - tau) (Fig. 8), as
/// `swimfsi stability`; an argument left None takes that command's default (delta = 45.3 s^-2,
/// eta_delta = [0, 0.1, 0.2, 0.3] s^-1, tau_max = 3 T1, tau_step = 0.05 T1, sd_order = 1,
/// sd_steps = 200 per T1, b_limit = 10 delta, b_grid = 0 gains, grid_steps = 20 per T1).
///
/// Returns `delta` (s^-2), `t1_s` (T1 = 2 pi / sqrt(delta), s), `eta_delta` (n,), `tau_over_t1`
/// (m,), `b_crit_pos` and `b_crit_neg` (n, m) in s^-2 by semi-discretization, NaN where there is none,
/// `check_pos`/`check_neg` the D-subdivision's, `fine` (the same on the picture's finer delay grid),
/// `agreement` (per eta_delta: max relative difference of the two methods), with `b_grid` > 0
/// `growth` (`tau_over_t1`, `b` in s^-2, `spectral_radius` (dimensionless) and `growth_rate` (1/s), of shape
/// (n, delays, gains)), and `wall_seconds`. ValueError names the argument, value and rule.
#[pyfunction]
#[pyo3(signature = (delta = None, eta_delta = None, tau_max = None, tau_step = None, sd_order = None,
    sd_steps = None, b_limit = None, b_grid = None, grid_steps = None))]
#[allow(clippy::too_many_arguments)]
pub fn stability(
    py: Python<'_>,
    delta: Option<f64>,
    eta_delta: Option<Vec<f64>>,
    tau_max: Option<f64>,
    tau_step: Option<f64>,
    sd_order: Option<usize>,
    sd_steps: Option<usize>,
    b_limit: Option<f64>,
    b_grid: Option<usize>,
    grid_steps: Option<usize>,
) -> PyResult<Py<PyDict>> {
    let d = ChartSpec::default();
    let spec = ChartSpec {
        delta: delta.unwrap_or(d.delta),
        eta_delta: eta_delta.unwrap_or(d.eta_delta),
        tau_max: tau_max.unwrap_or(d.tau_max),
        tau_step: tau_step.unwrap_or(d.tau_step),
        sd_order: sd_order.unwrap_or(d.sd_order),
        sd_steps: sd_steps.unwrap_or(d.sd_steps),
        b_limit: b_limit.unwrap_or(d.b_limit),
        b_grid: b_grid.unwrap_or(d.b_grid),
        grid_steps: grid_steps.unwrap_or(d.grid_steps),
        ..d
    };
    let chart = py.detach(|| Chart::compute(&spec)).map_err(|e| match e {
        // The library names the command-line flag; Python names the argument.
        ChartError::InvalidInput { flag, value, rule } => PyValueError::new_err(format!(
            "{} = {value}: {rule}",
            flag.trim_start_matches("--").replace('-', "_")
        )),
        other => PyRuntimeError::new_err(other.to_string()),
    })?;
    let out = PyDict::new(py);
    out.set_item("delta", spec.delta)?;
    out.set_item("t1_s", spec.t1())?;
    out.set_item("eta_delta", spec.eta_delta.clone().into_pyarray(py))?;
    curves_into(py, &out, &chart.grid)?;
    let fine = PyDict::new(py);
    curves_into(py, &fine, &chart.fine)?;
    out.set_item("fine", fine)?;
    out.set_item("agreement", json_to_python(py, &chart.agreement)?)?;
    if let Some(first) = chart.growth.first() {
        let g = PyDict::new(py);
        g.set_item("tau_over_t1", first.tau_over_t1.clone().into_pyarray(py))?;
        g.set_item("b", first.b.clone().into_pyarray(py))?;
        let stack = |rows: fn(&swimfsi::delay::GrowthGrid) -> &Vec<Vec<f64>>| {
            let (m, n) = (first.tau_over_t1.len(), first.b.len());
            let flat: Vec<f64> = chart
                .growth
                .iter()
                .flat_map(|grid| rows(grid).iter().flatten().copied())
                .collect();
            numpy::ndarray::Array3::from_shape_vec((chart.growth.len(), m, n), flat).expect("one value per grid point")
        };
        g.set_item("spectral_radius", stack(|grid| &grid.spectral_radius).into_pyarray(py))?;
        g.set_item("growth_rate", stack(|grid| &grid.growth_rate).into_pyarray(py))?;
        out.set_item("growth", g)?;
    }
    out.set_item("wall_seconds", chart.wall_seconds)?;
    Ok(out.unbind())
}

/// The curves' delays and critical gains as (eta_delta, delay) arrays, NaN where there is none.
fn curves_into(py: Python<'_>, out: &Bound<'_, PyDict>, curves: &[Curve]) -> PyResult<()> {
    let taus = curves.first().map(|c| c.tau_over_t1.clone()).unwrap_or_default();
    out.set_item("tau_over_t1", taus.clone().into_pyarray(py))?;
    let field = |pick: fn(&Curve) -> &Vec<Option<f64>>| {
        let flat: Vec<f64> = curves
            .iter()
            .flat_map(|c| pick(c).iter().map(|v| v.unwrap_or(f64::NAN)))
            .collect();
        Array2::from_shape_vec((curves.len(), taus.len()), flat).expect("one value per delay")
    };
    out.set_item("b_crit_pos", field(|c| &c.b_crit_pos).into_pyarray(py))?;
    out.set_item("b_crit_neg", field(|c| &c.b_crit_neg).into_pyarray(py))?;
    out.set_item("check_pos", field(|c| &c.check_pos).into_pyarray(py))?;
    out.set_item("check_neg", field(|c| &c.check_neg).into_pyarray(py))?;
    Ok(())
}

/// Wall time between two of Python's signal checks during a sweep: Ctrl-C is acted on within about this long.
const POLL_INTERVAL: Duration = Duration::from_millis(100);

/// Wall time between two looks at whether the sweep has returned.
const NAP: Duration = Duration::from_millis(2);

/// Most parallel runs of a sweep: each is a thread of its own.
const MAX_JOBS: usize = 1024;

/// Prints a sweep's progress on Python's sys.stderr, one line per finished point.
struct SweepLines;

impl SweepProgress for SweepLines {
    fn start(&self, points: usize, to_run: usize) {
        Python::attach(|py| {
            let line = format!("swimfsi: sweep of {points} points, {to_run} to run\n");
            let _ = py
                .import("sys")
                .and_then(|sys| sys.getattr("stderr")?.call_method1("write", (line,)));
        });
    }

    fn point(&self, done: usize, to_run: usize, id: &str, outcome: &PointOutcome) {
        let what = match outcome {
            PointOutcome::Failed(m) => format!("failed: {m}"),
            PointOutcome::Interrupted => "stopped with a checkpoint".to_string(),
            _ => "finished".to_string(),
        };
        Python::attach(|py| {
            let line = format!("swimfsi: point {done}/{to_run} ({id}) {what}\n");
            let _ = py
                .import("sys")
                .and_then(|sys| sys.getattr("stderr")?.call_method1("write", (line,)));
        });
    }
}

/// A parameter study: every combination of `parameters` ({dotted key: values}, the first key varying
/// fastest; the pseudo-keys `actuation.feedback.delay_over_t1` and `actuation.heave.frequency_over_f1`
/// included) over `base`, run `jobs` at a time (1 to 1024; default: one per core) into `out` as `swimfsi
/// sweep` does: `points/<id>/` and `results.csv`, the point ids those of the command line's for the
/// same cases, finished points never rerun (failed ones only with `retry_failed`), so calling it again
/// on the same `out` resumes. Without `out` it runs in a temporary directory removed afterwards.
///
/// Returns results.csv as a dict of arrays (no pandas): `index`, `id`, one column per parameter
/// (its effective value), `status` ("finished", "failed" or "missing"), then `mean_velocity` (m/s),
/// `frequency_hz`, `period_s`, `period_over_t1`, `tail_amplitude_m`, `amplitude_ratio`, ...,
/// `wall_time_s`, `cpu_time_s`, then the swimming metrics of summary.json (`mean_power_actuator_w_per_m`,
/// ..., `cost_of_transport_j_per_kg_m`, `strouhal`, ..., `reynolds`, `swimming_number`,
/// `curvature_amplitude_max_1_m`); numbers as float64 with NaN where empty (a null metric).
/// KeyboardInterrupt (Ctrl-C, checked every 0.1 s of wall time) starts no more points and stops the
/// running ones after their step with a checkpoint; it is raised naming `out`, and the same call there
/// continues the sweep (a temporary directory is then kept).
/// extend_to: run every point to numerics.duration = extend_to (s), each continued from the finished
/// shorter run of its case in `out` where there is one (`swimfsi sweep --extend-to`): the sweep ends as
/// that longer sweep run afresh, its point ids and results.csv included.
#[pyfunction]
#[pyo3(signature = (base = None, parameters = None, out = None, jobs = None, retry_failed = false, progress = true, extend_to = None))]
#[allow(clippy::too_many_arguments)]
pub fn sweep(
    py: Python<'_>,
    base: Option<PyCase>,
    parameters: Option<&Bound<'_, PyDict>>,
    out: Option<PathBuf>,
    jobs: Option<usize>,
    retry_failed: bool,
    progress: bool,
    extend_to: Option<f64>,
) -> PyResult<Py<PyDict>> {
    let base = base.map_or_else(Case::default, |c| c.inner);
    let Some(parameters) = parameters.filter(|p| !p.is_empty()) else {
        return Err(PyValueError::new_err(
            "parameters: give at least one {dotted key: values}, e.g. {\"actuation.feedback.delay_over_t1\": [0.5, 1.0]}",
        ));
    };
    let mut specs = Vec::new();
    for (key, values) in parameters.iter() {
        let key: String = key
            .extract()
            .map_err(|_| PyTypeError::new_err(format!("parameters: keys are dotted case keys, not {key}")))?;
        let values = crate::numbers(&format!("parameters[{key:?}]"), &values)?;
        let mut spec = toml::Table::new();
        spec.insert("key".into(), toml::Value::String(key));
        spec.insert(
            "values".into(),
            toml::Value::Array(values.into_iter().map(toml::Value::Float).collect()),
        );
        specs.push(toml::Value::Table(spec));
    }
    // The sweep file the command line would read: the same points, the same point ids.
    let case_table: toml::Table = base.to_toml_string().parse().expect("a case's own TOML parses");
    let file = toml::Table::from_iter([
        (
            "sweep".to_string(),
            toml::Value::Table(toml::Table::from_iter([(
                "parameter".to_string(),
                toml::Value::Array(specs),
            )])),
        ),
        ("case".to_string(), toml::Value::Table(case_table)),
    ]);
    let text = toml::to_string(&file).map_err(|e| PyValueError::new_err(e.to_string()))?;
    let sweep = Sweep::from_toml_str(&text, "sweep", None).map_err(|e| PyValueError::new_err(e.to_string()))?;
    let sweep = match extend_to {
        Some(duration) => sweep
            .with_duration(duration)
            .map_err(|e| PyValueError::new_err(e.to_string()))?,
        None => sweep,
    };
    let jobs = match jobs {
        Some(j) if !(1..=MAX_JOBS).contains(&j) => {
            return Err(PyValueError::new_err(format!("jobs = {j}: must be in [1, {MAX_JOBS}]")));
        }
        Some(j) => j,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    }
    // More threads than points would only idle.
    .min(sweep.points.len());
    let (dir, temporary) = match out {
        Some(d) => (d, false),
        None => (temporary_dir()?, true),
    };
    let stop = Arc::new(AtomicBool::new(false));
    let options = SweepOptions {
        out: dir.clone(),
        jobs,
        shard: None,
        retry_failed,
        progress: progress.then(|| Arc::new(SweepLines) as Arc<dyn SweepProgress>),
        stop: Some(Arc::clone(&stop)),
    };
    // The sweep runs on a thread of its own while this one, Python's main thread, checks for Ctrl-C.
    let mut interrupt = None;
    let ran = py.detach(|| {
        std::thread::scope(|s| {
            let sweep = s.spawn(|| match extend_to {
                Some(_) => extend_sweep(&sweep, &options),
                None => run_sweep(&sweep, &options),
            });
            // Short naps, so that a sweep with nothing to run returns at once; the signals every POLL_INTERVAL.
            let mut checked = Instant::now();
            while !sweep.is_finished() {
                std::thread::sleep(NAP);
                if interrupt.is_none() && checked.elapsed() >= POLL_INTERVAL {
                    checked = Instant::now();
                    if let Err(e) = Python::attach(|py| py.check_signals()) {
                        stop.store(true, Ordering::Relaxed);
                        interrupt = Some(e);
                    }
                }
            }
            sweep.join().unwrap_or_else(|panic| std::panic::resume_unwind(panic))
        })
    });
    if let Some(e) = interrupt {
        if !e.is_instance_of::<PyKeyboardInterrupt>(py) {
            return Err(e);
        }
        let how = match &ran {
            Ok(outcomes) => SweepInterrupted::of(&dir, outcomes.iter().map(|(_, o)| o)).map_or_else(
                || format!("the sweep had finished: its results are in {}", dir.display()),
                |stopped| format!("{stopped}, in Python swimfsi.sweep(..., out={dir:?})"),
            ),
            Err(e) => e.to_string(),
        };
        return Err(PyKeyboardInterrupt::new_err(how));
    }
    let table = ran
        .map_err(|e| PyOSError::new_err(e.to_string()))
        .and_then(|_| read_results(py, &dir.join("results.csv")));
    if temporary {
        let _ = std::fs::remove_dir_all(&dir);
    }
    table
}

/// A CSV table of a sweep (`results.csv`, `labels.csv`) as a dict of NumPy arrays, one per column: numbers as
/// float64 (NaN where empty; `index`, `steps` and `mode` as int64 when complete), `true`/`false` columns as
/// bool when complete, others as str.
fn read_results(py: Python<'_>, path: &std::path::Path) -> PyResult<Py<PyDict>> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| PyOSError::new_err(format!("cannot read {}: {e}", path.display())))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().map(|h| h.split(',').collect()).unwrap_or_default();
    let mut cells: Vec<Vec<&str>> = vec![Vec::new(); header.len()];
    for line in lines {
        for (column, field) in cells.iter_mut().zip(line.split(',')) {
            column.push(field);
        }
    }
    let numpy = py.import("numpy")?;
    let out = PyDict::new(py);
    for (name, column) in header.iter().zip(&cells) {
        let complete = column.iter().all(|c| !c.is_empty());
        let numbers: Option<Vec<f64>> = column
            .iter()
            .map(|c| if c.is_empty() { Some(f64::NAN) } else { c.parse().ok() })
            .collect();
        let bools: Option<Vec<bool>> = column.iter().map(|c| c.parse().ok()).collect();
        let array = match (numbers, bools) {
            (Some(x), _) if complete && matches!(*name, "index" | "steps" | "mode") => x
                .into_iter()
                .map(|v| v as i64)
                .collect::<Vec<_>>()
                .into_pyarray(py)
                .into_any(),
            (Some(x), _) => x.into_pyarray(py).into_any(),
            (None, Some(b)) => b.into_pyarray(py).into_any(),
            (None, None) => numpy.call_method1("array", (column.clone(),))?,
        };
        out.set_item(*name, array)?;
    }
    Ok(out.unbind())
}

/// The tables of the sweep in `dir` (of `swimfsi sweep`, `swimfsi.sweep` or a swept figure of `swimfsi
/// reproduce`), as `sweep` returns them: results.csv as a dict of arrays (one entry per point, `status`
/// "finished", "failed" or "missing"), and under `labels`, when the directory has one, labels.csv (one entry
/// per finished point: `mode`, the bending mode it swims in, `swims`, `quasi_steady`, `window_rise`,
/// `takeover_s`, `end_state` (how its run ended: terminal or which way not) with its evidence, ...;
/// docs/reproduction.md). ValueError for a directory that is not a sweep's.
#[pyfunction]
pub fn results(py: Python<'_>, dir: PathBuf) -> PyResult<Py<PyDict>> {
    // Sweeps committed before the marker have none: the table itself is what is needed.
    let marker = swimfsi::io::read_marker(&dir);
    if let Some(m) = marker.as_ref().filter(|m| m.command != "sweep") {
        return Err(PyValueError::new_err(format!(
            "{}: holds the output of `swimfsi {}`, not a sweep{}",
            dir.display(),
            m.command,
            if m.command == "run" {
                " (swimfsi.load reads a run)"
            } else {
                ""
            }
        )));
    }
    if !dir.join("results.csv").is_file() {
        let why = match marker {
            Some(_) => {
                "a sweep without its results.csv yet (a sweep writes it when it returns; `swimfsi sweep \
                        --collect DIR` writes it now)"
            }
            None => "not a sweep directory (it has no results.csv)",
        };
        return Err(PyValueError::new_err(format!("{}: {why}", dir.display())));
    }
    let table = read_results(py, &dir.join("results.csv"))?;
    let labels = dir.join("labels.csv");
    if labels.is_file() {
        table.bind(py).set_item("labels", read_results(py, &labels)?)?;
    }
    Ok(table)
}

/// Where the sweep in `dir` stands, as `swimfsi status DIR` reports it (it reads the directory only, so it
/// can watch a sweep running elsewhere): `points` (int), `finished`, `failed`, `started` and `not_started`
/// (counts), `started_points` (a list of dicts: `index`, `id`, `checkpoint_step`, `total_steps`,
/// `recorded_s` (s, the time its time series reaches so far) and `duration_s` (s), None where unknown),
/// `finished_cpu_s` (s, over the finished points that record it) and `report`, the command line's text.
/// ValueError for a directory that is not a sweep's.
#[pyfunction]
pub fn status(py: Python<'_>, dir: PathBuf) -> PyResult<Py<PyDict>> {
    use swimfsi::sweep::status::{PointState, SweepStatus};
    let s = SweepStatus::of(&dir).map_err(|e| PyValueError::new_err(e.to_string()))?;
    let (finished, failed, started, not_started) = s.counts();
    let d = PyDict::new(py);
    d.set_item("points", s.points.len())?;
    d.set_item("finished", finished)?;
    d.set_item("failed", failed)?;
    d.set_item("started", started)?;
    d.set_item("not_started", not_started)?;
    let list = pyo3::types::PyList::empty(py);
    for (index, id, state) in &s.points {
        if let PointState::Started {
            checkpoint_step,
            total_steps,
            recorded_s,
            duration_s,
        } = state
        {
            let p = PyDict::new(py);
            p.set_item("index", index)?;
            p.set_item("id", id)?;
            p.set_item("checkpoint_step", checkpoint_step)?;
            p.set_item("total_steps", total_steps)?;
            p.set_item("recorded_s", recorded_s)?;
            p.set_item("duration_s", duration_s)?;
            list.append(p)?;
        }
    }
    d.set_item("started_points", list)?;
    d.set_item("finished_cpu_s", s.finished_cpu_s().0)?;
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    d.set_item("report", s.report(&dir, cores))?;
    Ok(d.unbind())
}

/// Copies the result directory `dir` (a run's or a sweep's) into `dest` without its time series,
/// checkpoints and snapshots, as `swimfsi keep DIR DEST` does ([`swimfsi::io::keep::keep`]): a sweep kept so
/// is the same sweep, and `sweep(..., out=dest)` there runs only the points it lacks. Returns `files`,
/// `bytes` (copied), `left_out` (entries) and `unfinished` (points of a sweep neither finished nor failed,
/// not copied); raises OSError, naming the directory, where the command line
/// refuses.
#[pyfunction]
pub fn keep(py: Python<'_>, dir: PathBuf, dest: PathBuf) -> PyResult<Py<PyDict>> {
    let kept = py
        .detach(|| swimfsi::io::keep::keep(&dir, &dest))
        .map_err(|e| PyOSError::new_err(e.to_string()))?;
    let d = PyDict::new(py);
    d.set_item("files", kept.files)?;
    d.set_item("bytes", kept.bytes)?;
    d.set_item("left_out", kept.left_out)?;
    d.set_item("unfinished", kept.unfinished)?;
    Ok(d.unbind())
}
