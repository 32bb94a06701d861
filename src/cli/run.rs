//! `swimfsi run [CASE] --out DIR`: the main job; `swimfsi run --resume DIR` continues an interrupted one.

use super::progress::StepProgress;
use crate::Case;
use crate::run::{RunControl, RunOptions, RunSummary, resume_run, run_case_with};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

pub fn run(case: Option<&Path>, out: PathBuf, force: bool, quiet: bool) -> anyhow::Result<()> {
    let case = Case::load(case)?;
    let options = RunOptions {
        out: out.clone(),
        force,
        progress: (!quiet).then(StepProgress::shared),
    };
    if !quiet {
        eprintln!(
            "running {:?} actuation to t = {} s ({} steps) into {}",
            case.actuation.kind,
            case.numerics.duration,
            case.total_steps(),
            out.display()
        );
    }
    let control = stop_on_signals()?;
    let s = run_case_with(&case, &options, &control)?;
    report(&s, &out);
    Ok(())
}

pub fn resume(dir: PathBuf, quiet: bool) -> anyhow::Result<()> {
    let options = RunOptions {
        out: dir.clone(),
        force: false,
        progress: (!quiet).then(StepProgress::shared),
    };
    let control = stop_on_signals()?;
    let s = resume_run(&options, &control)?;
    report(&s, &dir);
    Ok(())
}

/// The first SIGINT or SIGTERM raises the stop flag (the run checkpoints after its step and exits); a
/// second one while the flag is up ends the process at once with the shell's code 130.
fn stop_on_signals() -> anyhow::Result<RunControl> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let flag = Arc::new(AtomicBool::new(false));
    for sig in [SIGINT, SIGTERM] {
        signal_hook::flag::register_conditional_shutdown(sig, 130, Arc::clone(&flag))?;
        signal_hook::flag::register(sig, Arc::clone(&flag))?;
    }
    Ok(RunControl { stop: Some(flag) })
}

fn report(s: &RunSummary, out: &Path) {
    println!(
        "V-bar = {:.5} m/s, f = {:.4} Hz (T/T1 = {:.3}), tail amplitude = {:.4} m, quasi-steady: {}, {} steps in {:.1} s, {:.2} coupling iterations per step",
        s.mean_velocity,
        s.frequency_hz,
        s.period_over_t1,
        s.tail_amplitude_m,
        s.quasi_steady,
        s.steps,
        s.wall_time_s,
        s.coupling_iterations_mean
    );
    println!("wrote {}/timeseries.csv, summary.json, case.toml", out.display());
}
