//! The cost of a run of the default case (issue 17): CPU seconds per simulated second, with the step's
//! breakdown into its phases.
//!
//! ```sh
//! cargo run --release --example run_cost              # 10 s and 60 s
//! cargo run --release --example run_cost -- 10        # 10 s only
//! cargo run --release --example run_cost -- 2.5 10 20
//! ```
//!
//! Each DURATION (s) runs the embedded default case to that time on one core (rayon's pool is built with one
//! thread, which does the wake's parallel evaluations while the stepping thread waits), with the analysis window
//! shortened to the run when the run is shorter than the default 2^14 steps, checkpoints off and
//! `output.step_cost` on, into a temporary directory that is removed afterwards. The 60 s run is long: about
//! 24 CPU minutes at the commit of issue 17 (95e20c6), against about 90 s for the 10 s one.
//!
//! The total is CPU time (`summary.json`'s `cpu_time_s`: the stepping thread's and the pool's,
//! [`swimfsi::cost::run_cpu_time`]). The phases are wall time on the stepping thread (`phase_wall_time`, [`swimfsi::cost::StepCost`]): on a busy machine the thread waits for
//! a core inside its phases and wall exceeds CPU. The CPU column spreads the CPU total over the phases in
//! proportion to their wall time, which is exact when the waiting falls evenly on the phases.

use anyhow::{Context, bail};
use swimfsi::Case;
use swimfsi::run::{RunOptions, run_case};

fn main() -> anyhow::Result<()> {
    let durations: Vec<f64> = match std::env::args().skip(1).collect::<Vec<_>>() {
        args if args.is_empty() => vec![10.0, 60.0],
        args => args
            .iter()
            .map(|a| {
                a.parse::<f64>()
                    .with_context(|| format!("DURATION {a:?} is not a number of seconds"))
            })
            .collect::<anyhow::Result<_>>()?,
    };
    rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build_global()
        .context("building the one-thread pool")?;
    for duration in durations {
        report(duration)?;
    }
    Ok(())
}

/// Runs the default case to `duration` (s) and prints its cost.
fn report(duration: f64) -> anyhow::Result<()> {
    let mut case = Case::default();
    case.numerics.duration = duration;
    case.analysis.window_steps = case.analysis.window_steps.min(case.total_steps());
    case.output.checkpoint_interval = 0.0;
    case.output.step_cost = true;
    case.validate()?;
    let out = std::env::temp_dir().join(format!("swimfsi-run-cost-{}-{duration}", std::process::id()));
    let options = RunOptions {
        out: out.clone(),
        force: true,
        progress: None,
    };
    eprintln!(
        "running the default case to {duration} s ({} steps) on one thread ...",
        case.total_steps()
    );
    let summary = run_case(&case, &options);
    let _ = std::fs::remove_dir_all(&out);
    let summary = summary?;
    let Some(cpu) = summary.cpu_time_s else {
        bail!("this system does not tell the thread's CPU time (/proc/thread-self/schedstat)");
    };
    let phases = summary.phase_wall_time.context("the run measured no phases")?;
    let simulated = summary.stopped_at_s;
    println!(
        "default case to {simulated} s ({} steps, {} wake particles at the end, {:.2} coupling iterations per step):",
        summary.steps, summary.wake_particles, summary.coupling_iterations_mean
    );
    println!(
        "  {:.2} CPU s per simulated s ({cpu:.1} s of CPU; wall {:.1} s, of which the steps {:.1} s)",
        cpu / simulated,
        summary.wall_time_s,
        phases.step_s
    );
    println!(
        "  {:<31} {:>14} {:>8} {:>14}",
        "phase", "wall s / sim s", "share", "CPU s / sim s"
    );
    for (name, seconds) in phases.phases() {
        let share = seconds / phases.step_s;
        println!(
            "  {name:<31} {:>14.3} {:>7.1}% {:>14.3}",
            seconds / simulated,
            100.0 * share,
            share * cpu / simulated
        );
    }
    Ok(())
}
