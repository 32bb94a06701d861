//! The cost of a run: CPU seconds per simulated second, with the step's breakdown into its
//! phases, for the three cases whose cost is watched:
//! - `default`: the embedded default case (the paper's Fig. 2 swimmer, 3.04 Hz, V-bar 1.33 m/s);
//! - `fig5`: a Fig. 5 point, the travelling moment wave at 1.25 Hz with structure.damping = 0.005 s, which
//!   swims slowly (V-bar 0.13 m/s at 240 s);
//! - `fig6b`: a slow Fig. 6b point, the feedback at chi = 3.25 with tau/T1 = 0.70 (523 steps), eta = 0.005 s.
//!
//! ```sh
//! cargo run --release --example run_cost                  # default case, 10 s and 60 s
//! cargo run --release --example run_cost -- default 10    # 10 s only
//! cargo run --release --example run_cost -- fig5          # the Fig. 5 point, 240 s
//! cargo run --release --example run_cost -- fig6b         # the Fig. 6b point, 120 s
//! cargo run --release --example run_cost -- all           # default 60 s, fig5 240 s, fig6b 120 s
//! ```
//!
//! Each DURATION (s) runs the case to that time (stop = "duration") on one core (rayon's pool is built with one
//! thread, which does the wake's parallel evaluations while the stepping thread waits), with the analysis window
//! shortened to the run when the run is shorter than the default 2^14 steps, checkpoints off and
//! `output.step_cost` on, into a temporary directory that is removed afterwards.
//!
//! The total is CPU time (`summary.json`'s `cpu_time_s`: the stepping thread's and the pool's,
//! [`swimfsi::cost::run_cpu_time`]). The phases are wall time on the stepping thread (`phase_wall_time`, [`swimfsi::cost::StepCost`]): on a busy machine the thread waits for
//! a core inside its phases and wall exceeds CPU. The CPU column spreads the CPU total over the phases in
//! proportion to their wall time, which is exact when the waiting falls evenly on the phases.

use anyhow::{Context, bail};
use swimfsi::Case;
use swimfsi::config::ActuationKind;
use swimfsi::run::{RunOptions, run_case};

/// The watched cases: name, the case, and its default durations (s).
fn watched(name: &str) -> anyhow::Result<(Case, Vec<f64>)> {
    let mut case = Case::default();
    let durations = match name {
        "default" => vec![10.0, 60.0],
        "fig5" => {
            case.actuation.kind = ActuationKind::Wave;
            case.actuation.wave.frequency = 1.25;
            case.structure.damping = 0.005;
            vec![240.0]
        }
        "fig6b" => {
            case.structure.damping = 0.005;
            case.actuation.feedback.gain = 3.25;
            // tau/T1 = 0.70 snapped to whole steps, as the sweep's pseudo-key does.
            let steps = (0.70 / case.analysis.first_natural_frequency / case.numerics.dt).round();
            case.actuation.feedback.delay = steps * case.numerics.dt;
            vec![120.0]
        }
        _ => bail!("CASE {name:?} is not one of default, fig5, fig6b, all"),
    };
    Ok((case, durations))
}

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (names, given): (Vec<&str>, &[String]) = match args.first().map(String::as_str) {
        None => (vec!["default"], &[]),
        Some("all") => (vec!["default", "fig5", "fig6b"], &args[1..]),
        Some(n) if n.parse::<f64>().is_err() => (vec![n], &args[1..]),
        Some(_) => (vec!["default"], &args[..]),
    };
    let given: Vec<f64> = given
        .iter()
        .map(|a| {
            a.parse::<f64>()
                .with_context(|| format!("DURATION {a:?} is not a number of seconds"))
        })
        .collect::<anyhow::Result<_>>()?;
    let all = args.first().is_some_and(|a| a == "all");
    let mut runs = Vec::new();
    for name in names {
        let (case, defaults) = watched(name)?;
        let durations = match (&given[..], all) {
            ([], true) => vec![*defaults.last().expect("every case has a duration")],
            ([], false) => defaults,
            (d, _) => d.to_vec(),
        };
        runs.extend(durations.into_iter().map(|d| (name, case.clone(), d)));
    }
    rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build_global()
        .context("building the one-thread pool")?;
    for (name, case, duration) in runs {
        report(name, case, duration)?;
    }
    Ok(())
}

/// Runs `case` (named `name`) to `duration` (s) and prints its cost.
fn report(name: &str, mut case: Case, duration: f64) -> anyhow::Result<()> {
    case.numerics.duration = duration;
    case.numerics.stop = swimfsi::config::StopRule::Duration;
    case.analysis.window_steps = case.analysis.window_steps.min(case.total_steps());
    case.output.checkpoint_interval = 0.0;
    case.output.step_cost = true;
    case.validate()?;
    let out = std::env::temp_dir().join(format!("swimfsi-run-cost-{name}-{}-{duration}", std::process::id()));
    let options = RunOptions {
        out: out.clone(),
        force: true,
        progress: None,
    };
    eprintln!(
        "running the {name} case to {duration} s ({} steps) on one thread ...",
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
        "{name} case to {simulated} s ({} steps, {} wake particles at the end, {:.2} coupling iterations per step; \
         V-bar {:.5} m/s, {:.4} Hz, tail amplitude {:.5} m):",
        summary.steps,
        summary.wake_particles,
        summary.coupling_iterations_mean,
        summary.mean_velocity,
        summary.frequency_hz,
        summary.tail_amplitude_m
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
