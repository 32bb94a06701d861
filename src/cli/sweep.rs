//! `swimfsi sweep SWEEP.toml --out DIR [--jobs N] [--shard I/N]` and `swimfsi sweep --collect DIR`.

use super::progress::PointProgress;
use crate::sweep::{PointOutcome, Sweep, SweepOptions, collect, run_sweep};
use anyhow::{Context, bail};
use std::path::{Path, PathBuf};

pub struct Args<'a> {
    pub sweep: Option<&'a Path>,
    pub out: Option<PathBuf>,
    pub jobs: Option<usize>,
    pub shard: Option<&'a str>,
    pub collect: Option<PathBuf>,
    pub retry_failed: bool,
    pub quiet: bool,
}

pub fn run(a: Args<'_>) -> anyhow::Result<()> {
    if let Some(dir) = a.collect {
        let n = collect(&dir)?;
        println!("collected {n} points into {}/results.csv", dir.display());
        return Ok(());
    }
    let Some(file) = a.sweep else {
        bail!("give a sweep file, or --collect DIR")
    };
    let Some(out) = a.out else {
        bail!("--out DIR is required with a sweep file")
    };
    let sweep = Sweep::from_file(file)?;
    let shard = a.shard.map(parse_shard).transpose()?;
    let jobs = match a.jobs {
        Some(0) => bail!("--jobs 0: must be at least 1"),
        Some(j) => j,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    let options = SweepOptions {
        out: out.clone(),
        jobs,
        shard,
        retry_failed: a.retry_failed,
        progress: (!a.quiet).then(PointProgress::shared),
    };
    let outcomes = run_sweep(&sweep, &options).with_context(|| format!("sweep into {}", out.display()))?;
    let count = |f: fn(&PointOutcome) -> bool| outcomes.iter().filter(|(_, o)| f(o)).count();
    let failed = count(|o| matches!(o, PointOutcome::Failed(_)));
    println!(
        "{} points: {} run, {} already done, {} failed; results in {}/results.csv",
        outcomes.len(),
        count(|o| *o == PointOutcome::Finished),
        count(|o| *o == PointOutcome::Skipped),
        failed,
        out.display()
    );
    for (i, o) in &outcomes {
        if let PointOutcome::Failed(m) = o {
            eprintln!("point {i} failed: {m}");
        }
    }
    Ok(())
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
