//! Running, resuming and collecting a sweep.
//!
//! Layout of a sweep directory: `points/<id>/point.json` (index, keys, values), the point's run files
//! (`case.toml`, `timeseries.csv`, `summary.json` once finished, or `error.txt` if it failed), and
//! `results.csv`, one row per point, rebuilt from the point directories after every run and by `--collect`.

use super::{Point, Sweep};
use crate::Case;
use crate::io::{self, OutputError};
use crate::run::{RunControl, RunError, RunOptions, RunSummary, resume_run, run_case};
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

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
}

impl std::fmt::Debug for SweepOptions {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SweepOptions")
            .field("out", &self.out)
            .field("jobs", &self.jobs)
            .field("shard", &self.shard)
            .field("retry_failed", &self.retry_failed)
            .field("progress", &self.progress.is_some())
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
    /// Run now and failed with this message.
    Failed(String),
}

/// Summary fields copied into `results.csv` (a text field such as `stop_reason` without quotes).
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

/// Runs the missing points of `sweep` (or of its shard) and rebuilds `results.csv`.
pub fn run_sweep(sweep: &Sweep, options: &SweepOptions) -> Result<Vec<(usize, PointOutcome)>, OutputError> {
    let points: Vec<&Point> = match options.shard {
        Some((i, n)) => sweep.shard(i, n),
        None => sweep.points.iter().collect(),
    };
    let keys: Vec<String> = sweep.parameters.iter().map(|p| p.key.clone()).collect();
    let todo: Vec<&Point> = points
        .iter()
        .copied()
        .filter(|p| needs_run(&options.out, p, options.retry_failed))
        .collect();
    let done = AtomicUsize::new(0);
    let total = todo.len();
    let progress = options.progress.as_deref().unwrap_or(&());
    progress.start(points.len(), total);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(options.jobs.max(1))
        .build()
        .expect("thread pool");
    let outcomes: Vec<(usize, PointOutcome)> = pool.install(|| {
        todo.par_iter()
            .with_max_len(1)
            .map(|p| {
                let outcome = run_point(&options.out, p, &keys);
                let k = done.fetch_add(1, Ordering::Relaxed) + 1;
                progress.point(k, total, &p.id, &outcome);
                (p.index, outcome)
            })
            .collect()
    });
    progress.finish();
    let mut all: Vec<(usize, PointOutcome)> = outcomes;
    for p in points {
        if !all.iter().any(|(i, _)| *i == p.index) {
            all.push((p.index, PointOutcome::Skipped));
        }
    }
    all.sort_by_key(|(i, _)| *i);
    collect(&options.out)?;
    Ok(all)
}

fn point_dir(out: &Path, p: &Point) -> PathBuf {
    out.join("points").join(&p.id)
}

fn needs_run(out: &Path, p: &Point, retry_failed: bool) -> bool {
    let d = point_dir(out, p);
    !(d.join("summary.json").exists() || (!retry_failed && d.join("error.txt").exists()))
}

fn run_point(out: &Path, p: &Point, keys: &[String]) -> PointOutcome {
    let dir = point_dir(out, p);
    let meta = serde_json::json!({ "index": p.index, "id": p.id, "keys": keys, "values": p.values });
    if let Err(e) = io::write_atomic(&dir.join("point.json"), meta.to_string().as_bytes()) {
        return PointOutcome::Failed(e.to_string());
    }
    let _ = std::fs::remove_file(dir.join("error.txt"));
    match run_or_resume(&p.case, &dir) {
        Ok(_) => PointOutcome::Finished,
        Err(e) => {
            let msg = e.to_string();
            let _ = io::write_atomic(&dir.join("error.txt"), msg.as_bytes());
            PointOutcome::Failed(msg)
        }
    }
}

/// Runs `case` into `dir`, replacing an earlier attempt's files, or continues it from its checkpoint when an
/// earlier run of the same case there was interrupted (not failed); if that checkpoint is refused, it starts
/// over. Reports no progress.
pub fn run_or_resume(case: &Case, dir: &Path) -> Result<RunSummary, RunError> {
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
        true => resume_run(&options, &RunControl::default()).or_else(|_| run_case(case, &options)),
        false => run_case(case, &options),
    }
}

/// Rebuilds `DIR/results.csv` from every point directory under `DIR/points` (e.g. after shards ran on
/// several machines into one shared directory). Returns the number of rows.
pub fn collect(out: &Path) -> Result<usize, OutputError> {
    let points = out.join("points");
    let mut rows: Vec<(u64, serde_json::Value, Option<serde_json::Value>, Option<String>)> = Vec::new();
    let entries = match std::fs::read_dir(&points) {
        Ok(e) => e,
        Err(source) => return Err(OutputError::Io { path: points, source }),
    };
    for entry in entries.flatten() {
        let d = entry.path();
        let Some(meta) = read_json(&d.join("point.json")) else {
            continue;
        };
        let index = meta["index"].as_u64().unwrap_or(u64::MAX);
        let summary = read_json(&d.join("summary.json"));
        let error = std::fs::read_to_string(d.join("error.txt")).ok();
        rows.push((index, meta, summary, error));
    }
    rows.sort_by_key(|r| r.0);
    let mut text = String::new();
    if let Some((_, meta, _, _)) = rows.first() {
        let keys: Vec<String> = meta["keys"]
            .as_array()
            .into_iter()
            .flatten()
            .filter_map(|k| k.as_str().map(str::to_string))
            .collect();
        text.push_str("index,id,");
        for k in &keys {
            text.push_str(k);
            text.push(',');
        }
        text.push_str("status,");
        text.push_str(&RESULT_FIELDS.join(","));
        text.push('\n');
    }
    for (index, meta, summary, error) in &rows {
        text.push_str(&format!("{index},{},", meta["id"].as_str().unwrap_or("")));
        for v in meta["values"].as_array().into_iter().flatten() {
            text.push_str(&format!("{},", v.as_f64().unwrap_or(f64::NAN)));
        }
        let status = if summary.is_some() {
            "finished"
        } else if error.is_some() {
            "failed"
        } else {
            "missing"
        };
        text.push_str(status);
        for f in RESULT_FIELDS {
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
    Ok(rows.len())
}

fn read_json(path: &Path) -> Option<serde_json::Value> {
    serde_json::from_str(&std::fs::read_to_string(path).ok()?).ok()
}
