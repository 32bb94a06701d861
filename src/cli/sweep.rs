//! `swimfsi sweep SWEEP.toml --out DIR [--jobs N] [--shard I/N] [--extend-to T]` and
//! `swimfsi sweep --collect DIR`.

use super::progress::PointProgress;
use crate::sweep::{PointOutcome, Sweep, SweepInterrupted, SweepOptions, collect_points, extend_sweep, run_sweep};
use anyhow::{Context, bail};
use std::path::{Path, PathBuf};

pub struct Args<'a> {
    pub sweep: Option<&'a Path>,
    pub out: Option<PathBuf>,
    pub jobs: Option<usize>,
    pub shard: Option<&'a str>,
    pub collect: Option<PathBuf>,
    pub retry_failed: bool,
    pub extend_to: Option<f64>,
    pub quiet: bool,
}

pub fn run(a: Args<'_>) -> anyhow::Result<()> {
    if let Some(dir) = a.collect {
        let c = collect_points(&dir)?;
        println!("collected {} points into {}/results.csv", c.rows, dir.display());
        report_foreign(&dir, c.foreign);
        return Ok(());
    }
    let Some(file) = a.sweep else {
        bail!("give a sweep file, or --collect DIR")
    };
    let Some(out) = a.out else {
        bail!("--out DIR is required with a sweep file")
    };
    let sweep = match a.extend_to {
        Some(duration) => Sweep::from_file(file)?.with_duration(duration)?,
        None => Sweep::from_file(file)?,
    };
    let shard = a.shard.map(parse_shard).transpose()?;
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let jobs = match a.jobs {
        Some(0) => bail!("--jobs 0: must be at least 1"),
        Some(j) if j > cores => {
            // Each point is a CPU-bound run: more at once than cores only share them, and thousands of threads
            // exhaust the machine before any point runs.
            eprintln!("note: --jobs {j}: this machine runs {cores} at once; {cores} parallel runs");
            cores
        }
        Some(j) => j,
        None => cores,
    };
    report_duplicates(&sweep);
    refuse_under_resolved_points(&sweep)?;
    let distinct = sweep.distinct().len();
    if let Some((i, n)) = shard
        && sweep.shard(i, n).is_empty()
    {
        eprintln!("note: --shard {i}/{n}: no point falls in this shard (the sweep has {distinct} distinct points)");
    }
    let options = SweepOptions {
        out: out.clone(),
        jobs,
        shard,
        retry_failed: a.retry_failed,
        progress: (!a.quiet).then(PointProgress::shared),
        stop: super::run::stop_on_signals()?.stop,
    };
    let outcomes = match a.extend_to {
        Some(_) => extend_sweep(&sweep, &options),
        None => run_sweep(&sweep, &options),
    }
    .with_context(|| format!("sweep into {}", out.display()))?;
    let count = |f: fn(&PointOutcome) -> bool| outcomes.iter().filter(|(_, o)| f(o)).count();
    let failed = count(|o| matches!(o, PointOutcome::Failed(_)));
    let extended = count(|o| *o == PointOutcome::Extended);
    let ran = count(|o| matches!(o, PointOutcome::Finished | PointOutcome::Failed(_))) + extended;
    let of_them = match a.extend_to {
        Some(_) => format!(", {extended} of them extended from shorter runs"),
        None => String::new(),
    };
    println!(
        "{} points: {ran} run now ({} finished{of_them}, {failed} failed), {} done before; results in {}/results.csv",
        outcomes.len(),
        ran - failed,
        count(|o| *o == PointOutcome::Skipped),
        out.display()
    );
    for (i, o) in &outcomes {
        if let PointOutcome::Failed(m) = o {
            eprintln!("point {i} failed: {m}");
        }
    }
    if let Some(stopped) = SweepInterrupted::of(&out, outcomes.iter().map(|(_, o)| o)) {
        return Err(stopped.into());
    }
    report_foreign(&out, collect_points(&out).map_or(0, |c| c.foreign));
    // Points that failed before and were not retried count too: the sweep is not complete.
    let failed_before = outcomes
        .iter()
        .filter(|(i, o)| {
            *o == PointOutcome::Skipped && out.join("points").join(&sweep.points[*i].id).join("error.txt").exists()
        })
        .count();
    if failed + failed_before > 0 {
        bail!(
            "{} of the {} points failed ({failed} now, {failed_before} before and not retried); each has its \
             message in {}/points/<id>/error.txt and status `failed` in results.csv; rerun them with --retry-failed",
            failed + failed_before,
            outcomes.len(),
            out.display()
        );
    }
    Ok(())
}

/// Refuses a sweep with a point whose `numerics.dt` does not resolve its modes
/// ([`crate::run::refuse_under_resolved`]) before any point runs, naming the first few.
fn refuse_under_resolved_points(sweep: &Sweep) -> anyhow::Result<()> {
    let refused: Vec<String> = sweep
        .distinct()
        .iter()
        .filter_map(|p| {
            let e = crate::run::refuse_under_resolved(&p.case).err()?;
            let values: Vec<String> = sweep
                .parameters
                .iter()
                .zip(&p.values)
                .map(|(k, v)| format!("{} = {v}", k.key))
                .collect();
            Some(format!("point {} ({}): {e}", p.index, values.join(", ")))
        })
        .collect();
    if let Some(first) = refused.first() {
        bail!(
            "{} of the {} points do not resolve their modes, the first: {first}",
            refused.len(),
            sweep.distinct().len()
        );
    }
    Ok(())
}

/// Says which requested points are the same case as an earlier one after snapping (each runs once).
fn report_duplicates(sweep: &Sweep) {
    let duplicates = sweep.duplicates();
    if duplicates.is_empty() {
        return;
    }
    eprintln!(
        "note: {} of the {} requested points are the same case as an earlier point (equal values, or delays that \
         snap to the same whole number of steps); each case runs once and has one row in results.csv:",
        duplicates.len(),
        sweep.points.len()
    );
    for (i, first) in duplicates.iter().take(10) {
        eprintln!("  point {i} is point {first}");
    }
    if duplicates.len() > 10 {
        eprintln!("  ... and {} more", duplicates.len() - 10);
    }
}

fn report_foreign(dir: &Path, foreign: usize) {
    if foreign > 0 {
        eprintln!(
            "note: {foreign} point directories in {}/points are not points of this sweep (an earlier sweep file \
             run into the same directory); they are left out of results.csv",
            dir.display()
        );
    }
}

/// `I/N` with 1 <= I <= N.
fn parse_shard(s: &str) -> anyhow::Result<(usize, usize)> {
    let parsed = s
        .split_once('/')
        .and_then(|(i, n)| Some((i.trim().parse().ok()?, n.trim().parse().ok()?)));
    match parsed {
        Some((i, n)) if n >= 1 && (1..=n).contains(&i) => Ok((i, n)),
        _ => bail!("--shard {s}: must be I/N with whole numbers 1 <= I <= N (e.g. --shard 3/8)"),
    }
}
