//! A whole run of a case: step to the configured time, record the time series and the analysis window, and
//! write `timeseries.csv`, `summary.json` and the effective `case.toml`, and the snapshots of the case's
//! schedule ([`crate::io::snapshot`]).
//!
//! ## When a run ends
//!
//! By `numerics.stop` ([`StopRule`](crate::config::StopRule)): at `numerics.duration`, or, with
//! `"quasi-steady"`, as soon as the last analysis window (the last `analysis.window_steps` steps) and the one
//! before agree ([`crate::analysis::windows_agree`], `numerics.steady_tolerance`) at [`STEADY_CHECKS`] checks
//! in a row, or the body is at rest over the last window ([`crate::analysis::at_rest`],
//! `numerics.rest_tolerance`), tested every [`StopRule::check_every`](crate::config::StopRule::check_every)
//! steps (at whole multiples of it, so a resumed run tests at the same steps) and at `numerics.duration` at
//! the latest. `summary.json` says which ended the run (`stop_reason`) and when
//! (`stopped_at_s`); its window statistics are those of the last window either way.
//!
//! Files are written atomically; `summary.json` only for a run that finished. A failing run keeps its partial
//! time series, writes `failure.json` (what failed, at which step and time, the body nodes and the last
//! observation) and returns the error.
//!
//! ## Checkpoints and resuming
//!
//! A run writes `checkpoints/step-N.ckpt` ([`crate::checkpoint`]) every `output.checkpoint_every` steps,
//! whenever `output.checkpoint_interval` wall seconds passed since the last one (the first one already after
//! [`FIRST_CHECKPOINT_AFTER_S`] when the interval is longer), and when the
//! [`RunControl::stop`] flag is raised (Ctrl-C or SIGTERM at the command line): then it finishes the current
//! step, checkpoints, keeps the partial time series and returns [`RunError::Interrupted`]. [`resume_run`]
//! continues a run directory from its newest good checkpoint with `DIR/case.toml` as the case; the resumed
//! run's `timeseries.csv` and `summary.json` are byte-identical to an uninterrupted run's (the stopping
//! rule's decision included: the checkpoint holds the samples it tests), except `summary.json`'s
//! `wall_time_s` and `cpu_time_s` (the wall and CPU time of all segments together, which no two runs share)
//! and `phase_wall_time` (of the last segment). The checkpoints are deleted when the run finishes.
//!
//! ## Extending a finished run
//!
//! A finished run keeps its final state in `DIR/final.ckpt` ([`FINAL_STATE`]), a checkpoint written just
//! before `summary.json`. [`extend_run`] continues it to a longer `numerics.duration`: it turns the
//! finished run into an interrupted run of the longer case ([`prepare_extension`]) and resumes that, so the
//! extended run's files are those of an uninterrupted run of the longer duration, as a resumed run's are,
//! and an extension killed part way continues with [`resume_run`]. Under `numerics.stop = "duration"` the
//! recorded history moves with the end of the run (the last `analysis.window_steps` steps), so the final
//! state's samples the longer run would not have recorded by then are dropped; a run its stopping rule
//! ended records which rule in its state and takes no further step.
//!
//! ## The parts
//!
//! This module drives the run and writes its summary; `resolution` checks the time step before it starts,
//! `record` keeps the time series and the samples the analysis needs, `stopping` applies the stopping rule,
//! `checkpoints` writes and holds the checkpoints, `failure` writes `failure.json`.

mod checkpoints;
mod energetics;
mod failure;
mod record;
mod resolution;
mod stopping;

pub use checkpoints::{FIRST_CHECKPOINT_AFTER_S, RunState};
pub use energetics::ENVELOPE_COLUMNS;
pub use record::{
    BODY_SAMPLE_EVERY, BodySamplesState, RecorderState, TIMESERIES_COLUMNS, WINDOW_ENERGETICS, timeseries_row,
};
pub use resolution::{MIN_STEPS_PER_PERIOD, refuse_under_resolved, resolution_warnings};
pub use stopping::{HALVES_TOLERANCE, STEADY_CHECKS};

use checkpoints::Checkpointer;
use failure::write_failure;
use record::{BodySamples, History, Recorder};
use resolution::fmt_short;
use stopping::{Stopper, halves_agree};

use crate::Case;
use crate::analysis::{
    BudgetReport, EnergyBudget, HeaveResponse, MIN_PERIODS, SwimmingMetrics, WindowSummary, heave_response,
    projected_drift, summarise_window,
};
use crate::checkpoint::{self, CheckpointError};
use crate::cost::{StepCost, run_cpu_time};
use crate::coupling::NOISE_FLOOR_MARGIN;
use crate::io::CsvPosition;
use crate::io::snapshot::SnapshotRecorder;
use crate::io::{self, CsvWriter, OutputError};
use crate::sim::{Observation, SimError, Simulation, StateError};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// A run that failed.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The simulation failed; the partial time series and `failure.json` were written.
    #[error(
        "{error}\n(partial time series kept in {timeseries}, diagnostics in failure.json; no summary.json was written)"
    )]
    Simulation { error: SimError, timeseries: PathBuf },
    /// The run was asked to stop (a signal) and left a checkpoint to resume from.
    #[error(
        "interrupted at step {step} of {total} (t = {t} s): checkpoint written to {}, partial time series kept; \
         continue with `swimfsi run --resume {}`",
        checkpoint.display(), dir.display()
    )]
    Interrupted {
        step: usize,
        total: usize,
        t: f64,
        checkpoint: PathBuf,
        dir: PathBuf,
    },
    /// A run could not be resumed.
    #[error("cannot resume {}: {why}", dir.display())]
    Resume { dir: PathBuf, why: String },
    /// A finished run could not be extended ([`extend_run`]); nothing in its directory was changed.
    #[error("cannot extend {}: {why}", dir.display())]
    Extend { dir: PathBuf, why: String },
    /// A checkpoint could not be written.
    #[error(transparent)]
    Checkpoint(#[from] CheckpointError),
    /// Output could not be written.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// The simulation could not be set up.
    #[error(transparent)]
    Setup(SimError),
    /// The time step does not resolve the body's modes ([`resolution_warnings`]); nothing was written.
    #[error("{0}")]
    UnderResolved(String),
}

/// How to run.
#[derive(Clone)]
pub struct RunOptions {
    /// Output directory.
    pub out: PathBuf,
    /// Overwrite a previous run's files.
    pub force: bool,
    /// Told of each step (the command line's progress bar); `None` reports nothing.
    pub progress: Option<Arc<dyn RunProgress>>,
}

impl std::fmt::Debug for RunOptions {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RunOptions")
            .field("out", &self.out)
            .field("force", &self.force)
            .field("progress", &self.progress.is_some())
            .finish()
    }
}

/// Outside control of a running case.
#[derive(Debug, Clone, Default)]
pub struct RunControl {
    /// When raised, the run finishes its step, writes a checkpoint and returns [`RunError::Interrupted`].
    pub stop: Option<Arc<AtomicBool>>,
}

impl RunControl {
    /// Whether the stop flag is up.
    pub fn stopped(&self) -> bool {
        self.stop.as_ref().is_some_and(|f| f.load(Ordering::SeqCst))
    }
}

/// What `summary.json` holds.
#[derive(Debug, Clone, Serialize)]
pub struct RunSummary {
    /// V-bar over the analysis window (m/s).
    pub mean_velocity: f64,
    /// V-bar of the window's first and second halves (m/s).
    pub mean_velocity_halves: [f64; 2],
    /// Whether the window is quasi-steady: it holds at least [`MIN_PERIODS`] periods of the tail's dominant
    /// frequency, and its two halves' V-bar agree within [`HALVES_TOLERANCE`] of the RMS of V_par over the
    /// window (the velocity's own scale). False for a window too short to judge.
    pub quasi_steady: bool,
    /// Periods of the dominant frequency the analysis window holds (f times the window's duration).
    pub window_periods: f64,
    /// The change of V-bar that the trend of V_par over the last two analysis windows projects from the end
    /// of the run to twice its time, relative to the RMS of V_par over them ([`projected_drift`], the
    /// quasi-steady rule's terminal test; dimensionless). `None` when the run kept fewer than two windows
    /// (`numerics.stop = "duration"`, or a run shorter than two windows).
    pub projected_drift: Option<f64>,
    /// Why the figures above may not be results: a time step that does not resolve the modes the run can
    /// excite (run anyway with `numerics.allow_under_resolved`), a window too short to judge. Empty when
    /// nothing is known to be wrong.
    pub warnings: Vec<String>,
    /// Dominant frequency of the tail's lateral motion over the window (Hz).
    pub frequency_hz: f64,
    /// 1 / frequency_hz (s).
    pub period_s: f64,
    /// T / T1 with T1 = 1 / analysis.first_natural_frequency.
    pub period_over_t1: f64,
    /// Half the peak-to-peak tail lateral displacement over the window (m).
    pub tail_amplitude_m: f64,
    /// Steps in the analysis window.
    pub window_steps: usize,
    /// Steps run.
    pub steps: usize,
    /// Which rule ended the run (`numerics.stop`).
    pub stop_reason: StopReason,
    /// When it ended: steps run times numerics.dt (s).
    pub stopped_at_s: f64,
    /// Wake particles at the end.
    pub wake_particles: usize,
    /// Particles removed by far-wake management over the run.
    pub wake_removed_particles: usize,
    /// Their circulation (m^2/s): bound + wake + removed circulation is zero (Kelvin).
    pub wake_removed_circulation: f64,
    /// Wake particles mirrored back across the body after crossing it in a step (`wake.reflect_crossings`).
    pub wake_reflections: usize,
    /// Wake particles absorbed into the body's bound circulation (`wake.absorb_distance`).
    pub wake_absorbed: usize,
    /// Wall-clock time of the run (s), all segments of a resumed run together: with `cpu_time_s` (and
    /// `phase_wall_time` when measured) the fields in which two runs of the same case (or a resumed and an
    /// uninterrupted one) differ.
    pub wall_time_s: f64,
    /// CPU time charged to the run (s), all segments together ([`run_cpu_time`]: the stepping thread's and,
    /// for a run not on a rayon worker, the global pool's; a sweep point's worker's own); `None` where the
    /// system does not tell.
    pub cpu_time_s: Option<f64>,
    /// With `output.step_cost`: the wall time (not CPU time) of the step's phases on the stepping thread over
    /// the steps of this segment (of a resumed run: since the resume).
    pub phase_wall_time: Option<StepCost>,
    /// Mean fluid–structure iterations per step.
    pub coupling_iterations_mean: f64,
    /// Largest fluid–structure iteration count of a step.
    pub coupling_iterations_max: usize,
    /// Feedback delay over T1 (when the actuator is feedback).
    pub delay_over_t1: Option<f64>,
    /// The growth rate of the straight body's rightmost linear mode at the case's damping, gain and delay
    /// (1/s; [`crate::onset::case_growth_rate`]), when the actuator is feedback: positive, the straight body
    /// is unstable, and the quasi-steady rule never judges it at rest.
    pub linear_growth_rate_per_s: Option<f64>,
    /// Heave rig only (`actuation.kind = "heave"` with A > 0): A_tail / A_head, half the peak-to-peak
    /// excursion of the tail node's absolute y over the analysis window divided by the heave amplitude A
    /// (dimensionless; see [`HeaveResponse`]).
    pub amplitude_ratio: Option<f64>,
    /// Heave rig only: the first-harmonic amplitude of the tail's y at the heave frequency over A
    /// ([`HeaveResponse::amplitude_ratio_harmonic`]).
    pub amplitude_ratio_harmonic: Option<f64>,
    /// The swimming metrics of the analysis window: mean powers, cost of transport, Strouhal number, body
    /// wave, efficiencies ([`SwimmingMetrics`]; flattened into the summary).
    #[serde(flatten)]
    pub metrics: SwimmingMetrics,
    /// The energy budget of the whole run ([`BudgetReport`]).
    pub energy_budget: BudgetReport,
    /// The effective case.
    pub parameters: Case,
}

/// Which rule ended a run ([`StopRule`](crate::config::StopRule)).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum StopReason {
    /// It ran to `numerics.duration`.
    Duration,
    /// The last analysis window and the one before agreed.
    QuasiSteady,
    /// The body was at rest over the last analysis window.
    AtRest,
}

/// Runs `case` until its stopping rule ends it (`numerics.stop`), writing into `options.out`.
pub fn run_case(case: &Case, options: &RunOptions) -> Result<RunSummary, RunError> {
    run_case_with(case, options, &RunControl::default())
}

/// The case's hash as a directory marker and sweep point id name it: [`checkpoint::case_hash`] in 16 hex digits.
pub fn case_id(case: &Case) -> String {
    format!("{:016x}", checkpoint::case_hash(case))
}

/// [`run_case`] under outside control (a stop flag).
pub fn run_case_with(case: &Case, options: &RunOptions, control: &RunControl) -> Result<RunSummary, RunError> {
    refuse_under_resolved(case)?;
    let out = &options.out;
    io::claim_output_dir(out, "run", &case_id(case), options.force)?;
    io::write_atomic(&out.join("case.toml"), case.to_toml_string().as_bytes())?;
    let started = Instant::now();
    let cpu_started = run_cpu_time();
    let mut sim = Simulation::new(case).map_err(RunError::Setup)?;
    let mut recorder = Recorder::new(&out.join("timeseries.csv"), case)?;
    let start = sim.observe();
    recorder.record(&start, 0, case.output.timeseries_every)?;
    let mut snapshots = SnapshotRecorder::create(case, out, case.total_steps(), options.force)?;
    snapshots.record(&sim, 0)?;
    // The setup counts towards the wall and CPU time, as the time already spent does for a resumed run.
    let tally = Tally {
        wall_time_s: started.elapsed().as_secs_f64(),
        cpu_time_s: cpu_since(Some(0.0), cpu_started),
        budget: EnergyBudget::starting(&start.energetics, sim.power_forces()),
        ..Tally::default()
    };
    drive(case, options, control, sim, recorder, snapshots, tally)
}

/// Continues the run in `options.out` from its newest good checkpoint, with `DIR/case.toml` as the case
/// (`options.force` is ignored). A checkpoint that is damaged, of another format version, of another case
/// or that does not match the partial time series is skipped with a warning for an older one; with none
/// left the resume fails, listing why each was refused.
pub fn resume_run(options: &RunOptions, control: &RunControl) -> Result<RunSummary, RunError> {
    let dir = &options.out;
    let refuse = |why: String| RunError::Resume { dir: dir.clone(), why };
    if let Some(m) = io::read_marker(dir).filter(|m| m.command != "run") {
        return Err(refuse(format!(
            "it holds the output of `swimfsi {}`, not a run",
            m.command
        )));
    }
    let found = checkpoint::list(&checkpoint::dir_of(dir));
    // A summary beside checkpoints is that of the run before them: a finished run being extended.
    let finished = dir.join("summary.json").exists();
    if finished && found.is_empty() {
        return Err(refuse(
            "the run already finished (summary.json is there); continue it to a longer duration with \
             `swimfsi run --extend DIR --duration T`"
                .into(),
        ));
    }
    let case = Case::from_file(&dir.join("case.toml")).map_err(|e| refuse(e.to_string()))?;
    if SnapshotRecorder::enabled(&case) {
        // The snapshot index and ParaView collection are not in the checkpoint yet.
        return Err(refuse(
            "the case writes snapshots, whose schedule cannot be resumed yet".into(),
        ));
    }
    let hash = checkpoint::case_hash(&case);
    if found.is_empty() {
        return Err(refuse(format!(
            "no checkpoint in {} (the run stopped before its first one, written after {FIRST_CHECKPOINT_AFTER_S} s \
             of wall time or output.checkpoint_every steps); start it again with `swimfsi run {} --out {} --force`",
            checkpoint::dir_of(dir).display(),
            dir.join("case.toml").display(),
            dir.display()
        )));
    }
    // Temporary files of atomic writes a killed run left behind.
    for d in [dir.clone(), checkpoint::dir_of(dir)] {
        for e in std::fs::read_dir(&d).into_iter().flatten().flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if name.starts_with('.') && name.ends_with(".tmp") {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
    let mut refused = Vec::new();
    for (_, path) in &found {
        match restore(&case, dir, path, hash) {
            Ok((sim, recorder, tally)) => {
                for r in &refused {
                    eprintln!("warning: skipped {r}");
                }
                if let Some(progress) = &options.progress {
                    progress.resumed(dir, sim.steps(), case.total_steps(), path);
                }
                // A failure after this checkpoint (of a swimfsi since fixed) is superseded by this segment, as
                // are the summary and final state of the shorter run an extension continues.
                for stale in ["failure.json", "summary.json", FINAL_STATE] {
                    let _ = std::fs::remove_file(dir.join(stale));
                }
                let id = case_id(&case);
                if io::read_marker(dir).and_then(|m| m.case).as_deref() != Some(id.as_str()) {
                    io::write_marker(dir, "run", &id)?;
                }
                return drive(&case, options, control, sim, recorder, SnapshotRecorder::none(), tally);
            }
            Err(e) => refused.push(e.to_string()),
        }
    }
    let why = match finished {
        true => "the run already finished (summary.json is there) and no checkpoint continues it",
        false => "no usable checkpoint",
    };
    Err(refuse(format!("{why}:\n  {}", refused.join("\n  "))))
}

/// The file in which a finished run keeps its final state, `DIR/final.ckpt`: a [`crate::checkpoint`] file
/// of its [`RunState`] after the last step, written before `summary.json`, from which [`extend_run`]
/// continues the run.
pub const FINAL_STATE: &str = "final.ckpt";

/// Continues the finished run in `options.out` to the longer `duration` (s) from its final state
/// ([`FINAL_STATE`]): `numerics.duration` becomes `duration` in `case.toml`, the time series is appended
/// to and the summary rewritten, as an uninterrupted run of the longer case would have written them
/// (byte for byte but the wall and CPU times; `options.force` is ignored). A run its stopping rule ended
/// (`stop_reason` `quasi-steady` or `at-rest`) takes no further step: a run of the longer duration stops
/// at the same step, so only `case.toml`, the summary's `parameters` and the final state change.
///
/// Refused before anything is written ([`RunError::Extend`]) when `duration` is not longer than the run's,
/// the run failed or has not finished, the directory has no final state (or no time series matching it),
/// or `case.toml` is not the case that ran. Once started, the extension is an interrupted run of the
/// longer case: killed or stopped, it continues with [`resume_run`].
pub fn extend_run(duration: f64, options: &RunOptions, control: &RunControl) -> Result<RunSummary, RunError> {
    prepare_extension(&options.out, duration)?;
    resume_run(options, control)
}

/// The first half of [`extend_run`]: checks the finished run in `dir`, then turns it into an interrupted
/// run of its case with `numerics.duration = duration`: a checkpoint of the final state for that case, then
/// its `case.toml` and marker, then the shorter run's summary and final state removed. Returns the longer
/// case. A sweep extending a point moves the directory between this and the resume.
pub fn prepare_extension(dir: &Path, duration: f64) -> Result<Case, RunError> {
    let refuse = |why: String| RunError::Extend {
        dir: dir.to_path_buf(),
        why,
    };
    if !dir.is_dir() {
        return Err(refuse("no such directory".into()));
    }
    let marker = match io::read_marker(dir) {
        Some(m) if m.command == "run" => m,
        Some(m) => {
            return Err(refuse(format!(
                "it holds the output of `swimfsi {}`, not a run",
                m.command
            )));
        }
        None => return Err(refuse(format!("it has no {} marker, so no run wrote it", io::MARKER))),
    };
    if dir.join("failure.json").exists() {
        return Err(refuse(
            "the run failed (failure.json is there): a failed run has no final state to continue".into(),
        ));
    }
    let interrupted = !checkpoint::list(&checkpoint::dir_of(dir)).is_empty();
    if interrupted || !dir.join("summary.json").exists() {
        return Err(refuse(match interrupted {
            true => format!(
                "the run has not finished (it has checkpoints): continue it with `swimfsi run --resume {}`, \
                 then extend it",
                dir.display()
            ),
            false => "the run has not finished (no summary.json)".into(),
        }));
    }
    let case = Case::from_file(&dir.join("case.toml")).map_err(|e| refuse(e.to_string()))?;
    let id = case_id(&case);
    if let Some(ran) = marker.case.filter(|ran| *ran != id) {
        return Err(refuse(format!(
            "case.toml is not the case that ran (its case hash is {id}, the run's {ran}): it was edited after \
             the run; restore it, or run the edited case anew"
        )));
    }
    if SnapshotRecorder::enabled(&case) {
        return Err(refuse(
            "the case writes snapshots, whose schedule cannot be continued yet".into(),
        ));
    }
    let mut long = case.clone();
    long.numerics.duration = duration;
    long.validate()
        .map_err(|e| refuse(format!("--duration {duration}: {e}")))?;
    if long.total_steps() <= case.total_steps() {
        return Err(refuse(format!(
            "--duration {duration}: must be longer than the run's numerics.duration = {} s ({} steps)",
            case.numerics.duration,
            case.total_steps()
        )));
    }
    let final_path = dir.join(FINAL_STATE);
    let series = dir.join("timeseries.csv");
    if !series.exists() {
        return Err(refuse(
            "no timeseries.csv to continue (a copy made by `swimfsi keep` has neither it nor the final state)".into(),
        ));
    }
    if !final_path.exists() {
        return Err(refuse(format!(
            "no final state ({FINAL_STATE}): the run finished before swimfsi kept it; run the case again with \
             numerics.duration = {duration}"
        )));
    }
    let file =
        checkpoint::read::<RunState>(&final_path, checkpoint::case_hash(&case)).map_err(|e| refuse(e.to_string()))?;
    let step = file.step as usize;
    let mut state = file.state;
    state.recorder.trim_history_for(&long, step);
    // Everything a resume checks, checked now: after this the directory changes.
    let (sim, mut history) =
        rebuild(&long, &final_path, file.step, state.simulation.clone()).map_err(|e| refuse(e.to_string()))?;
    history
        .restore(&state.recorder, sim.steps())
        .map_err(|e| refuse(format!("{}: {e}", final_path.display())))?;
    CsvWriter::check_prefix(&series, series_position(&state.recorder)).map_err(|e| refuse(e.to_string()))?;
    let checkpoints = checkpoint::dir_of(dir);
    let start = checkpoints.join(checkpoint::file_name(step));
    checkpoint::write(&start, &state, checkpoint::case_hash(&long), file.step, &mut Vec::new())?;
    io::write_atomic(&dir.join("case.toml"), long.to_toml_string().as_bytes())?;
    io::write_marker(dir, "run", &case_id(&long))?;
    for stale in [FINAL_STATE, "summary.json"] {
        let path = dir.join(stale);
        std::fs::remove_file(&path).map_err(|source| OutputError::Io { path, source })?;
    }
    Ok(long)
}

/// Why a checkpoint was not resumed from.
#[derive(Debug, thiserror::Error)]
enum Refusal {
    /// The file was refused.
    #[error(transparent)]
    File(#[from] CheckpointError),
    /// The simulation of the case could not be built.
    #[error("{path}: {source}")]
    Setup { path: PathBuf, source: SimError },
    /// The saved state does not fit the case.
    #[error("checkpoint {path}: the state does not fit the case: {source}")]
    State { path: PathBuf, source: StateError },
    /// The header and the state disagree on the step.
    #[error("checkpoint {path}: the header says step {header}, the state is at step {state}")]
    Step { path: PathBuf, header: u64, state: usize },
    /// The partial time series is not the one the checkpoint recorded.
    #[error(transparent)]
    Series(#[from] OutputError),
}

/// Rebuilds the run of `case` from the checkpoint at `path`: a fresh simulation restored from it, the
/// recorder continuing the partial time series. Nothing on disk changes unless everything checked out.
fn restore(case: &Case, dir: &Path, path: &Path, hash: u64) -> Result<(Simulation, Recorder, Tally), Refusal> {
    let file = checkpoint::read::<RunState>(path, hash)?;
    let (sim, mut history) = rebuild(case, path, file.step, file.state.simulation)?;
    let recorder = file.state.recorder;
    history.restore(&recorder, sim.steps()).map_err(|e| Refusal::State {
        path: path.to_path_buf(),
        source: e.into(),
    })?;
    let csv = CsvWriter::resume(&dir.join("timeseries.csv"), series_position(&recorder))?;
    let mut body = BodySamples::new(case);
    body.restore(&recorder.body_samples).map_err(|e| Refusal::State {
        path: path.to_path_buf(),
        source: e.into(),
    })?;
    let recorder_now = Recorder {
        csv,
        history,
        body,
        last: None,
    };
    let tally = Tally {
        iterations_sum: recorder.iterations_sum,
        iterations_max: recorder.iterations_max,
        wall_time_s: recorder.wall_time_s,
        cpu_time_s: recorder.cpu_time_s,
        steady_checks: recorder.steady_checks,
        budget: recorder.budget.clone(),
        stopped_by: recorder.stopped_by,
    };
    Ok((sim, recorder_now, tally))
}

/// A fresh simulation of `case` set to the `simulation` state that the checkpoint at `path` holds for step
/// `step`, and an empty history of the case; changes nothing on disk.
fn rebuild(
    case: &Case,
    path: &Path,
    step: u64,
    simulation: crate::sim::SimulationState,
) -> Result<(Simulation, History), Refusal> {
    let path = || path.to_path_buf();
    let mut sim = Simulation::new(case).map_err(|source| Refusal::Setup { path: path(), source })?;
    sim.set_state(simulation)
        .map_err(|source| Refusal::State { path: path(), source })?;
    if sim.steps() as u64 != step {
        return Err(Refusal::Step {
            path: path(),
            header: step,
            state: sim.steps(),
        });
    }
    Ok((sim, History::new(case)))
}

/// Where the recorder state says `timeseries.csv` stood.
fn series_position(recorder: &RecorderState) -> CsvPosition {
    CsvPosition {
        bytes: recorder.timeseries_bytes,
        rows: recorder.timeseries_rows,
        hash: recorder.timeseries_hash,
    }
}

/// The step loop shared by a fresh and a resumed run, from the simulation's current step to the end.
fn drive(
    case: &Case,
    options: &RunOptions,
    control: &RunControl,
    mut sim: Simulation,
    mut recorder: Recorder,
    mut snapshots: SnapshotRecorder,
    mut tally: Tally,
) -> Result<RunSummary, RunError> {
    let started = Instant::now() - std::time::Duration::from_secs_f64(tally.wall_time_s);
    let (cpu_before, cpu_started) = (tally.cpu_time_s, run_cpu_time());
    let out = &options.out;
    let total = case.total_steps();
    let window = case.analysis.window_steps;
    let mut checkpoints = Checkpointer::new(case, out);
    let (linear_growth, growth_warning) = match crate::onset::case_growth_rate(case) {
        Ok(g) => (g, None),
        Err(e) => (
            None,
            Some(format!(
                "the linear growth rate of the straight body is not known ({e}): the at-rest stop trusts the motion \
                 alone"
            )),
        ),
    };
    let mut stopper = Stopper::new(case, linear_growth);
    let progress = options.progress.as_deref().unwrap_or(&());
    if case.output.step_cost {
        sim.measure_cost(true);
    }
    // A state the stopping rule ended (the final state of such a run, extended) takes no further step: a
    // run of the longer duration stops at the same step.
    let next = match tally.stopped_by {
        Some(_) => total + 1,
        None => sim.steps() + 1,
    };
    for step in next..=total {
        match sim.step() {
            Ok(obs) => {
                tally.iterations_sum += obs.coupling_iterations;
                tally.iterations_max = tally.iterations_max.max(obs.coupling_iterations);
                recorder.record(&obs, step, case.output.timeseries_every)?;
                let (x, y, _, _) = sim.nodes();
                recorder.history.push(step, &obs, y[y.len() - 1]);
                recorder.body.push(step, x, y, sim.curvature());
                tally.budget.add(case.numerics.dt, &obs.energetics, sim.power_forces());
                let stopping = stopper.decide(step, &recorder.history, &mut tally.steady_checks);
                match stopping {
                    Some(_) => snapshots.record_last(&sim, step)?,
                    None => snapshots.record(&sim, step)?,
                }
                recorder.last = Some(obs);
                progress.step(step, total, &obs);
                if stopping.is_some() {
                    tally.stopped_by = stopping;
                    break;
                }
            }
            Err(error) => {
                progress.finish();
                write_failure(out, &error, &sim, recorder.last.as_ref())?;
                recorder.csv.finish()?;
                snapshots.finish()?;
                return Err(RunError::Simulation {
                    error,
                    timeseries: out.join("timeseries.csv"),
                });
            }
        }
        let stop = control.stopped();
        if step < total && (stop || checkpoints.due(step)) {
            tally.wall_time_s = started.elapsed().as_secs_f64();
            tally.cpu_time_s = cpu_since(cpu_before, cpu_started);
            let path = checkpoints.write(&sim, &mut recorder, &tally)?;
            if stop {
                progress.finish();
                recorder.csv.finish()?;
                return Err(RunError::Interrupted {
                    step,
                    total,
                    t: sim.time(),
                    checkpoint: path,
                    dir: out.clone(),
                });
            }
        }
    }
    progress.finish();
    tally.wall_time_s = started.elapsed().as_secs_f64();
    tally.cpu_time_s = cpu_since(cpu_before, cpu_started);
    let final_state = RunState {
        simulation: sim.state(),
        recorder: RecorderState::of(&recorder, &tally),
    };
    recorder.csv.finish()?;
    snapshots.finish()?;
    let stop_reason = tally.stopped_by.unwrap_or(StopReason::Duration);
    let steps = sim.steps();
    let h = &recorder.history;
    let last_window = |series: &[f64]| h.unrolled_last(series, window);
    let w: WindowSummary = summarise_window(&last_window(&h.v_par), &last_window(&h.tail), case.numerics.dt);
    let heave = &case.actuation.heave;
    let rig: Option<HeaveResponse> =
        (case.actuation.kind == crate::config::ActuationKind::Heave && heave.amplitude > 0.0).then(|| {
            heave_response(
                &last_window(&h.tail_y),
                heave.amplitude,
                heave.frequency,
                case.numerics.dt,
            )
        });
    let t1 = 1.0 / case.analysis.first_natural_frequency;
    let window_periods = w.frequency_hz * window as f64 * case.numerics.dt;
    let mut warnings = resolution_warnings(case);
    warnings.extend(growth_warning);
    if window_periods < MIN_PERIODS {
        warnings.push(format!(
            "the analysis window (analysis.window_steps = {window} steps, {} s) holds {} periods of the dominant \
             frequency {} Hz, fewer than {MIN_PERIODS}: V-bar, f and the amplitude are not those of a steady beat, \
             and quasi_steady is false; lengthen analysis.window_steps (and numerics.duration)",
            fmt_short(window as f64 * case.numerics.dt),
            fmt_short(window_periods),
            fmt_short(w.frequency_hz)
        ));
    }
    if tally.iterations_max >= case.numerics.coupling_max_iterations {
        warnings.push(format!(
            "some steps took all numerics.coupling_max_iterations = {} coupling iterations: such a step either \
             met numerics.coupling_tolerance at the last one or was accepted at the structure's noise floor (its \
             change of the accelerations within {NOISE_FLOOR_MARGIN} times what the structural Newton tolerance \
             resolves, the body nearly at rest)",
            case.numerics.coupling_max_iterations
        ));
    }
    let energetics = energetics::summarise(
        case,
        &recorder.history,
        &recorder.body,
        &tally,
        &w,
        steps,
        stop_reason == StopReason::AtRest,
    );
    warnings.extend(energetics.warnings);
    if let Some(wave) = &energetics.wave {
        energetics::write_envelope(out, wave)?;
    }
    let summary = RunSummary {
        mean_velocity: w.mean_velocity,
        mean_velocity_halves: w.mean_velocity_halves,
        quasi_steady: halves_agree(&last_window(&h.v_par), w.mean_velocity_halves) && window_periods >= MIN_PERIODS,
        window_periods,
        projected_drift: (h.v_par.len() >= 2 * window).then(|| {
            let both = h.unrolled_last(&h.v_par, 2 * window);
            projected_drift(&both, case.numerics.dt, w.frequency_hz, steps as f64 * case.numerics.dt)
        }),
        warnings,
        frequency_hz: w.frequency_hz,
        period_s: w.period_s,
        period_over_t1: w.period_s / t1,
        tail_amplitude_m: w.tail_amplitude_m,
        window_steps: window,
        steps,
        stop_reason,
        stopped_at_s: sim.time(),
        wake_particles: sim.fluid().wake().len(),
        wake_removed_particles: sim.fluid().far_wake().removed_count(),
        wake_removed_circulation: sim.fluid().far_wake().removed_circulation(),
        wake_reflections: sim.fluid().reflections(),
        wake_absorbed: sim.fluid().absorbed().0,
        wall_time_s: tally.wall_time_s,
        cpu_time_s: tally.cpu_time_s,
        phase_wall_time: sim.step_cost(),
        coupling_iterations_mean: tally.iterations_sum as f64 / steps.max(1) as f64,
        coupling_iterations_max: tally.iterations_max,
        delay_over_t1: (case.actuation.kind == crate::config::ActuationKind::Feedback)
            .then(|| case.actuation.feedback.delay / t1),
        linear_growth_rate_per_s: linear_growth,
        amplitude_ratio: rig.map(|r| r.amplitude_ratio),
        amplitude_ratio_harmonic: rig.and_then(|r| r.amplitude_ratio_harmonic),
        metrics: energetics.metrics,
        energy_budget: energetics.budget,
        parameters: case.clone(),
    };
    // The final state before the summary: a run with its summary always has it ([`extend_run`]).
    let final_path = out.join(FINAL_STATE);
    checkpoint::write(
        &final_path,
        &final_state,
        checkpoint::case_hash(case),
        steps as u64,
        &mut Vec::new(),
    )?;
    let json = serde_json::to_string_pretty(&summary).expect("summary serialises");
    io::write_atomic(&out.join("summary.json"), json.as_bytes())?;
    // A finished run needs no checkpoints; a resume of it is refused by summary.json without them.
    let _ = std::fs::remove_dir_all(checkpoint::dir_of(out));
    Ok(summary)
}

/// `before` (s, the CPU time of earlier segments) plus the run's CPU time since the reading `started` (s);
/// `None` if either is unknown.
fn cpu_since(before: Option<f64>, started: Option<f64>) -> Option<f64> {
    Some(before? + (run_cpu_time()? - started?))
}

/// Counters of the whole run carried across checkpoints.
#[derive(Debug, Clone, Default)]
struct Tally {
    iterations_sum: usize,
    iterations_max: usize,
    /// Wall time of the run so far, all segments (s).
    wall_time_s: f64,
    /// CPU time charged to the run so far, all segments (s); `None` if unknown.
    cpu_time_s: Option<f64>,
    /// Consecutive checks of the quasi-steady rule so far at which the two windows agreed.
    steady_checks: usize,
    /// The energy budget so far.
    budget: EnergyBudget,
    /// The rule that ended the run, once one did.
    stopped_by: Option<StopReason>,
}

/// Watches a run step by step: the command line draws its progress bar from it; `()` ignores everything.
/// Called on the stepping thread after every step, so it should be cheap.
pub trait RunProgress: Send + Sync {
    /// The run in `dir` continues from step `step` of `total`, restored from `checkpoint`.
    fn resumed(&self, _dir: &Path, _step: usize, _total: usize, _checkpoint: &Path) {}
    /// Step `step` of `total` finished with `observation`. The run reads its [`RunControl::stop`] flag right
    /// after this call, so a watcher that raises it here (the Python module's callback asking to stop) ends
    /// the run after this very step, with a checkpoint, unless it is the last step.
    fn step(&self, _step: usize, _total: usize, _observation: &Observation) {}
    /// The run stopped stepping: finished, failed or interrupted.
    fn finish(&self) {}
}

impl RunProgress for () {}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Mutex;

    /// Raises the stop flag from inside `step` at `at`, as the Python module's callback does.
    struct StopAt {
        at: usize,
        flag: Arc<AtomicBool>,
        seen: Mutex<Vec<usize>>,
    }

    impl RunProgress for StopAt {
        fn step(&self, step: usize, _total: usize, _observation: &Observation) {
            self.seen.lock().unwrap().push(step);
            if step == self.at {
                self.flag.store(true, Ordering::SeqCst);
            }
        }
    }

    #[test]
    fn a_watcher_that_raises_the_stop_flag_ends_the_run_after_that_step() {
        let mut case = Case::default();
        case.numerics.duration = 40.0 * case.numerics.dt;
        case.analysis.window_steps = 16;
        let every = case.output.timeseries_every;
        let at = 3 * every;
        let out = std::env::temp_dir().join(format!("swimfsi-run-stop-hook-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&out);
        let flag = Arc::new(AtomicBool::new(false));
        let watcher = Arc::new(StopAt {
            at,
            flag: Arc::clone(&flag),
            seen: Mutex::new(Vec::new()),
        });
        let options = RunOptions {
            out: out.clone(),
            force: false,
            progress: Some(watcher.clone()),
        };
        let control = RunControl { stop: Some(flag) };
        match run_case_with(&case, &options, &control) {
            Err(RunError::Interrupted { step, checkpoint, .. }) => {
                assert_eq!(step, at);
                assert!(checkpoint.exists(), "{}", checkpoint.display());
            }
            other => panic!("expected an interruption at step {at}, got {other:?}"),
        }
        assert_eq!(*watcher.seen.lock().unwrap(), (1..=at).collect::<Vec<_>>());
        let csv = std::fs::read_to_string(out.join("timeseries.csv")).unwrap();
        // The header and the rows of steps 0, every, 2 every, 3 every.
        assert_eq!(csv.lines().count(), 1 + at / every + 1);
        let last_t: f64 = csv.lines().last().unwrap().split(',').next().unwrap().parse().unwrap();
        assert_eq!(last_t, at as f64 * case.numerics.dt);
        std::fs::remove_dir_all(&out).unwrap();
    }
}
