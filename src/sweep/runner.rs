//! Running, resuming and collecting a sweep.
//!
//! Layout of a sweep directory: `points/<id>/point.json` (index, keys, values), the point's run files
//! (`case.toml`, `timeseries.csv`, `summary.json` once finished, or `error.txt` if it failed), and
//! `results.csv`, one row per point, rebuilt from the point directories after every run and by `--collect`.
//!
//! ## Extending a sweep
//!
//! A point's id is the hash of its case, `numerics.duration` included, so the points of a sweep run to a
//! longer duration are new ids, new directories. [`extend_sweep`] runs such a sweep taking each new point
//! from the finished shorter run of its case in the directory: that run's directory is turned into an
//! extension under way ([`prepare_extension`]: its `case.toml`, marker and checkpoint those of the longer
//! case), renamed to the new point's directory and resumed there. The sweep then holds what the longer sweep
//! run afresh would: the new ids and directories, their files (each time series and summary byte for byte
//! but the wall and CPU times), `sweep.json` and `results.csv`, and no directory of a shorter run that
//! finished. A point whose shorter run had not finished (failed, or stopped part way) runs from the start;
//! that run's directory stays, counted as not of the sweep.

use super::{Point, Sweep};
use crate::Case;
use crate::analysis::METRIC_NAMES;
use crate::io::{self, OutputError};
use crate::run::{
    FINAL_STATE, RunControl, RunError, RunOptions, RunSummary, prepare_extension, resume_run, run_case_with,
};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

/// How to run a sweep.
#[derive(Clone)]
pub struct SweepOptions {
    /// Sweep directory.
    pub out: PathBuf,
    /// Parallel runs (one per core by default).
    pub jobs: usize,
    /// Run only shard (index, count), 1-based.
    pub shard: Option<(usize, usize)>,
    /// Run again the points that failed before.
    pub retry_failed: bool,
    /// Told of each finished point (the command line's progress bar); `None` reports nothing.
    pub progress: Option<Arc<dyn SweepProgress>>,
    /// When raised (a signal, Ctrl-C in Python), no point starts any more and each running one finishes its
    /// step, writes a checkpoint and stops ([`PointOutcome::Interrupted`]): the next sweep into the directory
    /// resumes it where it stopped (a case that writes snapshots starts over: they cannot be resumed yet).
    /// `None`: the sweep runs to its end.
    pub stop: Option<Arc<AtomicBool>>,
}

impl std::fmt::Debug for SweepOptions {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SweepOptions")
            .field("out", &self.out)
            .field("jobs", &self.jobs)
            .field("shard", &self.shard)
            .field("retry_failed", &self.retry_failed)
            .field("progress", &self.progress.is_some())
            .field("stop", &self.stop)
            .finish()
    }
}

/// Watches a sweep point by point: the command line draws its progress bar from it; `()` ignores
/// everything. Called from the worker threads.
pub trait SweepProgress: Send + Sync {
    /// The sweep starts: `points` points (of the shard), `to_run` of them still to run.
    fn start(&self, _points: usize, _to_run: usize) {}
    /// Point `id` ended with `outcome`, the `done`-th of the `to_run` points to run.
    fn point(&self, _done: usize, _to_run: usize, _id: &str, _outcome: &PointOutcome) {}
    /// All points to run ended.
    fn finish(&self) {}
}

impl SweepProgress for () {}

/// What became of a point in this invocation.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PointOutcome {
    /// Already finished (or failed) in an earlier invocation: not run.
    Skipped,
    /// Run now and finished.
    Finished,
    /// Continued now from a finished shorter run of its case ([`extend_sweep`]) and finished.
    Extended,
    /// Run now and failed with this message.
    Failed(String),
    /// Not finished because the sweep's stop flag was raised: stopped with a checkpoint if it had started,
    /// not started otherwise. Status `missing` in results.csv; the next sweep into the directory runs it,
    /// from its checkpoint (from the start for a case that writes snapshots).
    Interrupted,
}

/// A sweep stopped by its stop flag before every point had finished ([`SweepOptions::stop`]): the running
/// points stopped with a checkpoint, and the same sweep into the same directory continues them.
#[derive(Debug)]
pub struct SweepInterrupted {
    /// The sweep directory.
    pub dir: PathBuf,
    /// Points run now to their end.
    pub finished: usize,
    /// Points run now that failed (the next sweep skips them unless told to retry failed points).
    pub failed: usize,
    /// Points left to run ([`PointOutcome::Interrupted`]).
    pub unfinished: usize,
}

impl SweepInterrupted {
    /// The interruption of the sweep into `dir` whose points' `outcomes` these are, if any was interrupted.
    pub fn of<'a>(dir: &Path, outcomes: impl Iterator<Item = &'a PointOutcome> + Clone) -> Option<SweepInterrupted> {
        let count = |f: fn(&PointOutcome) -> bool| outcomes.clone().filter(|o| f(o)).count();
        let unfinished = count(|o| *o == PointOutcome::Interrupted);
        (unfinished > 0).then(|| SweepInterrupted {
            dir: dir.to_path_buf(),
            finished: count(|o| matches!(o, PointOutcome::Finished | PointOutcome::Extended)),
            failed: count(|o| matches!(o, PointOutcome::Failed(_))),
            unfinished,
        })
    }
}

impl std::fmt::Display for SweepInterrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "sweep into {} interrupted: {} not finished (those running stopped with a checkpoint), {} finished now",
            self.dir.display(),
            points_text(self.unfinished),
            self.finished
        )?;
        if self.failed > 0 {
            write!(
                f,
                ", {} failed (run again only when retrying failed points)",
                self.failed
            )?;
        }
        write!(f, "; the same command again continues it")
    }
}

impl std::error::Error for SweepInterrupted {}

/// "n point" or "n points", for messages.
pub(super) fn points_text(n: usize) -> String {
    format!("{n} point{}", if n == 1 { "" } else { "s" })
}

/// Summary fields copied into `results.csv` (a text field such as `stop_reason` without quotes), before the
/// swimming metrics ([`METRIC_NAMES`]; empty where null).
const RESULT_FIELDS: [&str; 14] = [
    "mean_velocity",
    "frequency_hz",
    "period_s",
    "period_over_t1",
    "tail_amplitude_m",
    "amplitude_ratio",
    "amplitude_ratio_harmonic",
    "quasi_steady",
    "coupling_iterations_mean",
    "steps",
    "stop_reason",
    "stopped_at_s",
    "wall_time_s",
    "cpu_time_s",
];

/// Runs the missing points of `sweep` (or of its shard), coarse to fine ([`Sweep::coarse_to_fine`]: a sweep
/// stopped part way has covered every axis evenly), and rebuilds `results.csv`. Returns the outcome of
/// each distinct point of the shard ([`Sweep::distinct`]; a duplicate after snapping runs once, under the
/// first index that names it).
///
/// The directory is claimed first (a directory of another command, or a run's, is refused); `DIR/sweep.json`
/// then lists this sweep's keys and resolved points, and `results.csv` holds those points only (a point
/// directory of another sweep is left out, and counted by [`collect_points`]).
pub fn run_sweep(sweep: &Sweep, options: &SweepOptions) -> Result<Vec<(usize, PointOutcome)>, OutputError> {
    run_points(sweep, options, false)
}

/// [`run_sweep`] of `sweep` (of the longer duration, [`Sweep::with_duration`]) into a directory that holds
/// an earlier sweep of a shorter one: each point with no directory of its own is continued from the
/// finished shorter run of its case there, when there is one (module docs; [`PointOutcome::Extended`]),
/// and run from the start otherwise (a shorter run without its final state or its time series, say).
pub fn extend_sweep(sweep: &Sweep, options: &SweepOptions) -> Result<Vec<(usize, PointOutcome)>, OutputError> {
    run_points(sweep, options, true)
}

/// [`run_sweep`], continuing points from shorter runs where `extend` ([`extend_sweep`]).
fn run_points(sweep: &Sweep, options: &SweepOptions, extend: bool) -> Result<Vec<(usize, PointOutcome)>, OutputError> {
    claim_sweep_dir(&options.out, sweep)?;
    let points: Vec<&Point> = sweep.coarse_to_fine(match options.shard {
        Some((i, n)) => sweep.shard(i, n),
        None => sweep.distinct(),
    });
    let keys: Vec<String> = sweep.parameters.iter().map(|p| p.key.clone()).collect();
    let (todo, skipped): (Vec<&Point>, Vec<&Point>) = points
        .iter()
        .partition(|p| needs_run(&options.out, p, options.retry_failed));
    // A point not run now keeps this sweep's point.json: one taken over from another sweep of the same case
    // (the id is the case's) is this sweep's now.
    for p in skipped {
        let dir = point_dir(&options.out, p);
        let meta = point_meta(p, &keys);
        if read_json(&dir.join(POINT_FILE)).as_ref() != Some(&meta) {
            io::write_atomic(&dir.join(POINT_FILE), meta.to_string().as_bytes())?;
        }
    }
    let shorter = match extend {
        true => shorter_runs(&options.out, &todo),
        false => HashMap::new(),
    };
    let done = AtomicUsize::new(0);
    let total = todo.len();
    let progress = options.progress.as_deref().unwrap_or(&());
    progress.start(points.len(), total);
    // No more workers than points to run: a thread per job would be created whether it has a point or not.
    let workers = options.jobs.max(1).min(total.max(1));
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(workers)
        .build()
        .expect("thread pool");
    // Each worker takes the next point of the coarse-to-fine order, so points start in that order.
    let next = AtomicUsize::new(0);
    let outcomes = Mutex::new(Vec::with_capacity(total));
    let control = RunControl {
        stop: options.stop.clone(),
    };
    pool.scope(|s| {
        for _ in 0..workers.min(total) {
            s.spawn(|_| {
                while !control.stopped()
                    && let Some(p) = todo.get(next.fetch_add(1, Ordering::Relaxed))
                {
                    let outcome = run_point(&options.out, p, &keys, &control, shorter.get(&p.id));
                    let k = done.fetch_add(1, Ordering::Relaxed) + 1;
                    progress.point(k, total, &p.id, &outcome);
                    outcomes
                        .lock()
                        .unwrap_or_else(|e| e.into_inner())
                        .push((p.index, outcome));
                }
            });
        }
    });
    progress.finish();
    let mut all: Vec<(usize, PointOutcome)> = outcomes.into_inner().unwrap_or_else(|e| e.into_inner());
    for p in points {
        if !all.iter().any(|(i, _)| *i == p.index) {
            // Not run now: done before, or (when the sweep was stopped) not started.
            let not_started = todo.iter().any(|t| t.index == p.index);
            all.push((
                p.index,
                match not_started {
                    true => PointOutcome::Interrupted,
                    false => PointOutcome::Skipped,
                },
            ));
        }
    }
    all.sort_by_key(|(i, _)| *i);
    collect(&options.out)?;
    Ok(all)
}

/// Files of a run directory: a markerless directory holding one is a run's, not a sweep's.
const RUN_RESULT_FILES: [&str; 4] = [
    "timeseries.csv",
    "timeseries.csv.partial",
    "summary.json",
    "failure.json",
];

/// The sweep directory contract: `dir` must be a directory (created if missing) that holds a sweep or
/// nothing; one marked by another command, holding a run's results, or holding files without the marker
/// and without a sweep's `points/` folder, is refused (a sweep never clears anything, nor writes among
/// files it did not write). A directory of an earlier sweep is taken over: its finished points are reused
/// where this sweep has them, and its other points are left out of `results.csv`. Writes the marker and
/// `DIR/sweep.json` (the keys and the resolved points: index, id, values).
fn claim_sweep_dir(dir: &Path, sweep: &Sweep) -> Result<(), OutputError> {
    if dir.exists() && !dir.is_dir() {
        return Err(OutputError::NotADirectory(dir.to_path_buf()));
    }
    let marker = io::read_marker(dir);
    let other = match &marker {
        Some(m) if m.command != "sweep" => Some((m.command.clone(), m.case.clone())),
        None if RUN_RESULT_FILES.iter().any(|f| dir.join(f).exists()) && !dir.join("points").is_dir() => {
            Some(("run".to_string(), None))
        }
        _ => None,
    };
    if let Some((found, case)) = other {
        return Err(OutputError::OtherKind {
            dir: dir.to_path_buf(),
            found,
            case,
            wanted: "sweep",
            forceable: false,
        });
    }
    // Without the marker only a sweep kept before there was one is taken over, and it has its points; any
    // other file there is the user's (a results.csv or sweep.json of theirs would be replaced).
    if marker.is_none() && !dir.join("points").is_dir() {
        io::refuse_if_not_empty(dir, "sweep", "give a new or empty directory, or an earlier sweep's")?;
    }
    let points = dir.join("points");
    std::fs::create_dir_all(&points).map_err(|source| OutputError::Io { path: points, source })?;
    let list: Vec<serde_json::Value> = sweep
        .distinct()
        .iter()
        .map(|p| serde_json::json!({ "index": p.index, "id": p.id, "values": p.values }))
        .collect();
    let keys: Vec<&str> = sweep.parameters.iter().map(|p| p.key.as_str()).collect();
    let json = serde_json::json!({ "keys": keys, "points": list });
    io::write_atomic(&dir.join(SWEEP_FILE), json.to_string().as_bytes())?;
    io::write_marker(dir, "sweep", &sweep.hash())
}

/// The list of a sweep directory's resolved points.
const SWEEP_FILE: &str = "sweep.json";

/// Where point `p` of a sweep into `out` runs: `out/points/<id>`.
pub fn point_dir(out: &Path, p: &Point) -> PathBuf {
    out.join("points").join(&p.id)
}

/// Whether point `p` of a sweep into `out` has finished: its `summary.json` exists, with no checkpoint
/// beside it (which would be that of an extension under way, the summary the shorter run's).
pub fn is_finished(out: &Path, p: &Point) -> bool {
    let dir = point_dir(out, p);
    dir.join("summary.json").is_file() && crate::checkpoint::list(&crate::checkpoint::dir_of(&dir)).is_empty()
}

fn needs_run(out: &Path, p: &Point, retry_failed: bool) -> bool {
    !(is_finished(out, p) || (!retry_failed && point_dir(out, p).join("error.txt").exists()))
}

/// A point's file of its place in the sweep, `points/<id>/point.json`.
const POINT_FILE: &str = "point.json";

/// What `point.json` says of point `p` of a sweep of `keys`.
fn point_meta(p: &Point, keys: &[String]) -> serde_json::Value {
    serde_json::json!({ "index": p.index, "id": p.id, "keys": keys, "values": p.values })
}

fn run_point(out: &Path, p: &Point, keys: &[String], control: &RunControl, shorter: Option<&PathBuf>) -> PointOutcome {
    let dir = point_dir(out, p);
    let extended = shorter.is_some_and(|from| take_over(from, &dir, p.case.numerics.duration));
    if let Err(e) = io::write_atomic(&dir.join(POINT_FILE), point_meta(p, keys).to_string().as_bytes()) {
        return PointOutcome::Failed(e.to_string());
    }
    let _ = std::fs::remove_file(dir.join("error.txt"));
    match run_or_resume_with(&p.case, &dir, control) {
        Ok(_) if extended => PointOutcome::Extended,
        Ok(_) => PointOutcome::Finished,
        // Not a failure: its checkpoint is resumed by the next sweep (an error.txt would skip it).
        Err(RunError::Interrupted { .. }) => PointOutcome::Interrupted,
        Err(e) => {
            let msg = e.to_string();
            let _ = io::write_atomic(&dir.join("error.txt"), msg.as_bytes());
            PointOutcome::Failed(msg)
        }
    }
}

/// The directories under `out/points` holding a shorter run of the case of one of `points` that has no
/// directory of its own, by that point's id: a finished run with its final state ([`FINAL_STATE`]), or one
/// whose extension to the point's duration was started (its `case.toml` is the point's case, and it has a
/// checkpoint). Of two runs of one point, the longer.
fn shorter_runs(out: &Path, points: &[&Point]) -> HashMap<String, PathBuf> {
    let wanted: HashMap<&str, &Point> = points
        .iter()
        .filter(|p| !point_dir(out, p).exists())
        .map(|p| (p.id.as_str(), *p))
        .collect();
    let mut durations: Vec<f64> = wanted.values().map(|p| p.case.numerics.duration).collect();
    durations.sort_by(f64::total_cmp);
    durations.dedup();
    let mut found: HashMap<String, (f64, PathBuf)> = HashMap::new();
    let dirs = std::fs::read_dir(out.join("points")).into_iter().flatten().flatten();
    for d in dirs.map(|e| e.path()) {
        let Ok(case) = Case::from_file(&d.join("case.toml")) else {
            continue;
        };
        let ran = case.numerics.duration;
        for &duration in durations.iter().filter(|&&t| ran <= t) {
            let mut longer = case.clone();
            longer.numerics.duration = duration;
            let id = super::point_id(&longer);
            if !wanted.contains_key(id.as_str()) {
                continue;
            }
            let finished = ran < duration && d.join("summary.json").is_file() && d.join(FINAL_STATE).is_file();
            let started = ran == duration && !crate::checkpoint::list(&crate::checkpoint::dir_of(&d)).is_empty();
            let longest = found.get(&id).is_none_or(|(other, _)| *other < ran);
            if (finished || started) && longest {
                found.insert(id, (ran, d.clone()));
            }
        }
    }
    found.into_iter().map(|(id, (_, d))| (id, d)).collect()
}

/// Moves the shorter run in `from` ([`shorter_runs`]) to `to` as its extension to `duration` (s), started
/// there ([`prepare_extension`]) unless it was already; false if that is refused (then `from` is as it
/// was, and the point runs from the start).
fn take_over(from: &Path, to: &Path, duration: f64) -> bool {
    let started = Case::from_file(&from.join("case.toml")).is_ok_and(|c| c.numerics.duration == duration);
    if !started && prepare_extension(from, duration).is_err() {
        return false;
    }
    std::fs::rename(from, to).is_ok()
}

/// Runs `case` into `dir`, replacing an earlier attempt's files, or continues it from its checkpoint when an
/// earlier run of the same case there was interrupted (not failed); if that checkpoint is refused, it starts
/// over. Reports no progress; runs to its end ([`run_or_resume_with`] takes a stop flag).
pub fn run_or_resume(case: &Case, dir: &Path) -> Result<RunSummary, RunError> {
    run_or_resume_with(case, dir, &RunControl::default())
}

/// [`run_or_resume`] under `control`: raising its stop flag stops the run after its step with a checkpoint
/// ([`RunError::Interrupted`]), which the next call resumes.
pub fn run_or_resume_with(case: &Case, dir: &Path, control: &RunControl) -> Result<RunSummary, RunError> {
    let options = RunOptions {
        out: dir.to_path_buf(),
        force: true,
        progress: None,
    };
    let same_case = Case::from_file(&dir.join("case.toml")).is_ok_and(|c| c == *case);
    let interrupted = same_case
        && !dir.join("failure.json").exists()
        && !crate::checkpoint::list(&crate::checkpoint::dir_of(dir)).is_empty();
    match interrupted {
        // Only a refused checkpoint starts over: a resumed segment stopped or failed says so.
        true => match resume_run(&options, control) {
            Err(RunError::Resume { .. }) => run_case_with(case, &options, control),
            resumed => resumed,
        },
        false => run_case_with(case, &options, control),
    }
}

/// Rebuilds `DIR/results.csv` (e.g. after shards ran on several machines into one shared directory);
/// returns the number of rows. See [`collect_points`].
pub fn collect(out: &Path) -> Result<usize, OutputError> {
    collect_points(out).map(|c| c.rows)
}

/// What [`collect_points`] found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Collected {
    /// Rows written to `results.csv`: one per resolved point of the sweep.
    pub rows: usize,
    /// Point directories under `DIR/points` that are not points of the sweep in `DIR/sweep.json` (another
    /// sweep's, run into the same directory): left out of `results.csv`.
    pub foreign: usize,
}

/// The points a sweep directory lists: its keys, each point's (index, id, values) by index, and the point
/// directories that are not the sweep's.
pub(super) struct Listed {
    pub keys: Vec<String>,
    pub points: Vec<(u64, String, Vec<f64>)>,
    pub foreign: usize,
    /// Whether the points are `sweep.json`'s (else the point directories', `sweep.json` absent or unreadable).
    pub from_sweep_file: bool,
}

/// The points of the sweep in `out`: those `DIR/sweep.json` lists, or in a directory from before
/// `sweep.json`, one per point directory. Refuses a directory without `points/`, saying what it is.
pub(super) fn listed_points(out: &Path) -> Result<Listed, OutputError> {
    let points = out.join("points");
    if !points.is_dir() {
        let holds = if out.join("timeseries.csv").exists() || out.join("summary.json").exists() {
            "it holds a run's results"
        } else if out.is_dir() {
            "it has no points/ folder"
        } else {
            "it does not exist"
        };
        return Err(OutputError::Inconsistent {
            path: out.to_path_buf(),
            what: format!("not a sweep directory ({holds}); give the --out directory of a sweep"),
        });
    }
    // (index, id, values) of every point to list.
    let mut listed: Vec<(u64, String, Vec<f64>)> = Vec::new();
    let mut keys: Vec<String> = Vec::new();
    let dirs: Vec<String> = std::fs::read_dir(&points)
        .map_err(|source| OutputError::Io {
            path: points.clone(),
            source,
        })?
        .flatten()
        .filter(|e| e.path().join(POINT_FILE).is_file())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    let numbers = |v: &serde_json::Value| -> Vec<f64> {
        v.as_array()
            .into_iter()
            .flatten()
            .map(|x| x.as_f64().unwrap_or(f64::NAN))
            .collect()
    };
    let strings = |v: &serde_json::Value| -> Vec<String> {
        v.as_array()
            .into_iter()
            .flatten()
            .filter_map(|k| k.as_str().map(str::to_string))
            .collect()
    };
    let mut foreign = 0;
    let list = read_json(&out.join(SWEEP_FILE));
    let from_sweep_file = list.is_some();
    match list {
        Some(list) => {
            keys = strings(&list["keys"]);
            for p in list["points"].as_array().into_iter().flatten() {
                let id = p["id"].as_str().unwrap_or("").to_string();
                listed.push((p["index"].as_u64().unwrap_or(u64::MAX), id, numbers(&p["values"])));
            }
            let ids: std::collections::HashSet<&str> = listed.iter().map(|(_, id, _)| id.as_str()).collect();
            foreign = dirs.iter().filter(|d| !ids.contains(d.as_str())).count();
        }
        None => {
            for d in &dirs {
                let Some(meta) = read_json(&points.join(d).join(POINT_FILE)) else {
                    continue;
                };
                if keys.is_empty() {
                    keys = strings(&meta["keys"]);
                }
                listed.push((
                    meta["index"].as_u64().unwrap_or(u64::MAX),
                    d.clone(),
                    numbers(&meta["values"]),
                ));
            }
        }
    }
    listed.sort_by_key(|r| r.0);
    Ok(Listed {
        keys,
        points: listed,
        foreign,
        from_sweep_file,
    })
}

/// Rebuilds `DIR/results.csv`, one row per resolved point of the sweep `DIR/sweep.json` lists (status
/// `finished`, `failed` or `missing`), from the point directories under `DIR/points`; in a directory from
/// before `sweep.json`, one row per point directory.
pub fn collect_points(out: &Path) -> Result<Collected, OutputError> {
    let Listed {
        keys,
        points: listed,
        foreign,
        ..
    } = listed_points(out)?;
    let points = out.join("points");
    let mut text = String::from("index,id,");
    for k in &keys {
        text.push_str(k);
        text.push(',');
    }
    text.push_str("status,");
    text.push_str(&RESULT_FIELDS.join(","));
    for f in METRIC_NAMES {
        text.push(',');
        text.push_str(f);
    }
    text.push('\n');
    for (index, id, values) in &listed {
        let d = points.join(id);
        let summary = read_json(&d.join("summary.json"));
        let failed = d.join("error.txt").exists();
        text.push_str(&format!("{index},{id},"));
        for v in values {
            text.push_str(&format!("{v},"));
        }
        let status = match (&summary, failed) {
            (Some(_), _) => "finished",
            (None, true) => "failed",
            (None, false) => "missing",
        };
        text.push_str(status);
        for f in RESULT_FIELDS.into_iter().chain(METRIC_NAMES) {
            text.push(',');
            match summary.as_ref().map(|s| &s[f]) {
                Some(serde_json::Value::String(v)) => text.push_str(v),
                Some(v) if !v.is_null() => text.push_str(&v.to_string()),
                _ => {}
            }
        }
        text.push('\n');
    }
    io::write_atomic(&out.join("results.csv"), text.as_bytes())?;
    Ok(Collected {
        rows: listed.len(),
        foreign,
    })
}

fn read_json(path: &Path) -> Option<serde_json::Value> {
    serde_json::from_str(&std::fs::read_to_string(path).ok()?).ok()
}
