//! The `swimfsi` command line: one file per subcommand.

mod animate;
mod check;
mod fluid;
mod init;
mod modes;
pub mod onset;
mod plot;
mod progress;
mod run;
mod stability;
mod sweep;

use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "swimfsi",
    version,
    about = "Flexible self-propelled swimmer: beam + panel method + vortex wake"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Print the default case as a commented TOML file to start from.
    Init,
    /// Validate a case file without running it.
    Check {
        /// Case file (TOML); without one, the embedded default.
        case: Option<PathBuf>,
    },
    /// Natural frequencies of the body (free-free; clamped at the head for a heave case), in still fluid (default)
    /// or in vacuum (flexible bending modes, Hz).
    Modes {
        /// Case file (TOML); without one, the embedded default.
        case: Option<PathBuf>,
        /// The dry beam in vacuum instead of the body loaded by the fluid's added mass.
        #[arg(long)]
        vacuum: bool,
        /// Print only `{"medium": ..., "support": ..., "frequencies_hz": [..]}` as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Run a case (default: the paper's Fig. 2 swimmer) and write timeseries.csv, summary.json, case.toml.
    Run {
        /// Case file (TOML); without one, the embedded default.
        case: Option<PathBuf>,
        /// Output directory.
        #[arg(long, default_value = "swimfsi-run")]
        out: PathBuf,
        /// Overwrite the results of a previous run in --out.
        #[arg(long)]
        force: bool,
        /// No progress output.
        #[arg(long)]
        quiet: bool,
        /// Continue the interrupted run in DIR from its newest good checkpoint, with DIR/case.toml as the case.
        #[arg(long, value_name = "DIR", conflicts_with_all = ["case", "out", "force"])]
        resume: Option<PathBuf>,
        /// Continue the finished run in DIR to the longer --duration from its final state (DIR/final.ckpt),
        /// appending to its time series and rewriting its summary and case.toml.
        #[arg(long, value_name = "DIR", requires = "duration", conflicts_with_all = ["case", "out", "force", "resume"])]
        extend: Option<PathBuf>,
        /// With --extend: the new numerics.duration (s), longer than the run's.
        #[arg(long, value_name = "T", requires = "extend")]
        duration: Option<f64>,
    },
    /// Run a parameter sweep in parallel (resumable: only missing points run), or merge shards with --collect.
    #[command(after_long_help = SWEEP_FORMAT)]
    Sweep {
        /// Sweep file (TOML).
        sweep: Option<PathBuf>,
        /// Sweep directory.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Parallel runs (default: one per core).
        #[arg(long)]
        jobs: Option<usize>,
        /// Run only the I-th of N disjoint slices of the points (1-based), e.g. for a SLURM job array.
        #[arg(long, value_name = "I/N")]
        shard: Option<String>,
        /// Rebuild DIR/results.csv from the point directories (e.g. after shards ran elsewhere).
        #[arg(long, value_name = "DIR", conflicts_with_all = ["sweep", "out", "jobs", "shard", "extend_to"])]
        collect: Option<PathBuf>,
        /// Run again the points that failed before.
        #[arg(long)]
        retry_failed: bool,
        /// Run every point to numerics.duration = T (s), taking each from a finished shorter run of its case
        /// in DIR where there is one, extended instead of recomputed: the sweep ends as a sweep of duration T.
        #[arg(long, value_name = "T")]
        extend_to: Option<f64>,
        /// No progress output.
        #[arg(long)]
        quiet: bool,
    },
    /// Reproduce a table or figure of the paper from its preset (data and picture), or check the wake's
    /// accuracy against the uncoarsened wake (wake-accuracy).
    Reproduce {
        /// Which one.
        #[arg(value_enum)]
        figure: crate::reproduce::Figure,
        /// Output directory (a sweep directory for the swept figures, DIR/reference and DIR/default for
        /// wake-accuracy: resumable).
        #[arg(long)]
        out: PathBuf,
        /// Coarse grid and short runs (wake-accuracy: 15 s, the first-mode criteria only).
        #[arg(long)]
        quick: bool,
        /// Parallel runs (default: one per core).
        #[arg(long)]
        jobs: Option<usize>,
        /// Run no point: draw the swept item from the points that have finished in --out (a sweep still
        /// running elsewhere, or stopped), and say what the rest would cost.
        #[arg(long)]
        finished_only: bool,
        /// Fig. 5, 6a, 6b, 7: draw the finished points of this sweep directory of the same figure faintly
        /// under the figure's own (e.g. `results/fig6a`, the 60 s sweep, under the terminal states).
        #[arg(long)]
        beside: Option<PathBuf>,
    },
    /// Stability chart of the reduced delayed oscillator (the paper's Fig. 8) by semi-discretization,
    /// checked against the D-subdivision: writes stability.csv, chart.json, chart.png, chart.svg.
    ///
    /// stability.csv has the columns eta_delta (s^-1), tau_over_t1, b_crit_pos, b_crit_neg (s^-2), one row
    /// per eta*delta and grid delay. b_crit_pos (b_crit_neg) is the b > 0 (b < 0) closest to 0 at which
    /// y = 0 loses stability: the end of the stable interval of b that starts at b = 0 on that side. A field
    /// is empty when small b of that sign is already unstable (undamped case: the side opposite to the
    /// stable one, and both at tau/T1 = k/2) or no loss occurs within |b| <= b_limit * delta.
    Stability(stability::Args),
    /// Linear stability of the straight body under the delayed feedback: growth rate and frequency of each
    /// bending mode along tau/T1 (onset.csv, windows.csv, onset.json, plots/).
    Onset(onset::Args),
    /// Draw a finished run (velocity, spine, wake, spectrum) or a sweep (V-bar per parameter), PNG + SVG.
    ///
    /// A run directory (has timeseries.csv) gives velocity, spectrum and, with snapshots, spine, wake and
    /// wake_full; a sweep directory (has results.csv) gives mean_velocity: V-bar against the first swept
    /// parameter, one line per value of the second.
    Plot {
        /// Run or sweep directory.
        dir: PathBuf,
        /// Where the pictures go (default DIR/plots).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Of a sweep: also draw this summary metric (e.g. cost_of_transport_j_per_kg_m, strouhal) against the
        /// swept parameter, one line per value of the second, into OUT/NAME.png; repeatable.
        #[arg(long = "metric", value_name = "NAME")]
        metrics: Vec<String>,
    },
    /// Animated GIF of the swimmer and its wake from a run's snapshots.
    Animate(animate::Args),
    /// Where a sweep (or a swept figure, or a run) stands: finished, failed, started points with how far their
    /// checkpoints reach, and what the rest would cost at the finished points' mean CPU time. Reads only,
    /// so it can watch a running sweep.
    Status {
        /// The --out directory of a sweep, a swept figure or a run.
        dir: PathBuf,
        /// Cores the rest would run on, for the wall-time estimate (default: this machine's).
        #[arg(long)]
        jobs: Option<usize>,
    },
    /// Copy a result directory (a run's, a sweep's, a swept figure's) without its time series (a decimated one,
    /// every 16th row of six columns, in its place), checkpoints and snapshots, and of a sweep only its
    /// finished and failed points: what a sweep needs to be drawn again
    /// and continued elsewhere (the way `results/` keeps the paper's sweeps). DEST must be new, empty, or an
    /// earlier copy of the same result.
    Keep {
        /// The result directory (the --out of the command that wrote it).
        dir: PathBuf,
        /// Where the copy goes.
        dest: PathBuf,
    },
    /// Run the panel method on a rigid flat plate with the prescribed motion of the case's [plate] section.
    Fluid {
        /// Case file (TOML), with fluid.stream_velocity non-zero.
        case: PathBuf,
        /// Output directory for timeseries.csv and summary.json.
        #[arg(long)]
        out: PathBuf,
        /// Replace what a previous command wrote in --out (only files swimfsi wrote).
        #[arg(long)]
        force: bool,
    },
}

/// The sweep file format, shown by `swimfsi sweep --help`.
const SWEEP_FORMAT: &str = r#"Sweep file (TOML):

  [sweep]
  base = "case.toml"          # optional, relative to the sweep file; default: the embedded case
  [[sweep.parameter]]         # the first parameter is the x axis of `swimfsi plot`
  key = "actuation.feedback.delay_over_t1"   # any numeric case key, or the pseudo-keys
  start = 0.1                 #   actuation.feedback.delay_over_t1 (tau/T1, snapped to whole steps) and
  stop = 3.0                  #   actuation.heave.frequency_over_f1 (f over the rig's own F1)
  count = 30                  # or: values = [0.1, 0.2, 0.5]
  [[sweep.parameter]]         # further parameters: one curve per value
  key = "structure.damping"
  values = [0.005, 0.01, 0.02]
  [case]                      # overrides applied to every point, as in a case file
  numerics.duration = 40.0

Points are the Cartesian product, the first parameter fastest; two points that are one case after snapping
run once. DIR gets points/<id>/ (a run directory per point, the id a hash of its case), sweep.json (the
resolved points) and results.csv (one row per point). Exit status 1 when a point failed; 130 when a signal
stopped the sweep (its running points checkpointed: the same command again continues it)."#;

/// Runs the command line and turns any error into a message on stderr and a non-zero exit.
pub fn main() -> ExitCode {
    // Output piped into `head` and the like ends the process quietly instead of panicking on EPIPE.
    // SAFETY: restoring the default disposition of SIGPIPE before any thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Init => init::run(),
        Command::Check { case } => check::run(case.as_deref()),
        Command::Modes { case, vacuum, json } => modes::run(case.as_deref(), vacuum, json),
        Command::Stability(a) => stability::run(&a),
        Command::Onset(a) => onset::run(&a),
        Command::Reproduce {
            figure,
            out,
            quick,
            jobs,
            finished_only,
            beside,
        } => {
            // Only what runs simulations takes the signals: elsewhere the first Ctrl-C ends the process.
            let stop = match !finished_only && figure.runs_simulations() {
                true => run::stop_on_signals().map(|control| control.stop),
                false => Ok(None),
            };
            stop.and_then(|stop| {
                crate::reproduce::reproduce(
                    figure,
                    &out,
                    quick,
                    jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get())),
                    finished_only,
                    beside.as_deref(),
                    &crate::reproduce::Watch {
                        progress: Some(progress::PointProgress::shared()),
                        stop,
                    },
                )
            })
            .map(|table| print!("{table}"))
        }
        Command::Run {
            case,
            out,
            force,
            quiet,
            resume,
            extend,
            duration,
        } => match (resume, extend.zip(duration)) {
            (Some(dir), _) => run::resume(dir, quiet),
            (None, Some((dir, duration))) => run::extend(dir, duration, quiet),
            (None, None) => run::run(case.as_deref(), out, force, quiet),
        },
        Command::Sweep {
            sweep,
            out,
            jobs,
            shard,
            collect,
            retry_failed,
            extend_to,
            quiet,
        } => sweep::run(sweep::Args {
            sweep: sweep.as_deref(),
            out,
            jobs,
            shard: shard.as_deref(),
            collect,
            retry_failed,
            extend_to,
            quiet,
        }),
        Command::Fluid { case, out, force } => fluid::run(&case, &out, force),
        Command::Plot { dir, out, metrics } => plot::run(&dir, out, &metrics),
        Command::Animate(a) => animate::run(&a),
        Command::Status { dir, jobs } => status(&dir, jobs),
        Command::Keep { dir, dest } => crate::io::keep::keep(&dir, &dest)
            .map(|k| {
                println!(
                    "kept {} files ({:.1} MB) of {} in {}; left out {} time series, checkpoint and snapshot entries \
                     and {} unfinished points",
                    k.files,
                    k.bytes as f64 / 1e6,
                    dir.display(),
                    dest.display(),
                    k.left_out,
                    k.unfinished
                )
            })
            .map_err(anyhow::Error::from),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", error_chain(&e));
            // 130 = 128 + SIGINT, the shell's code for a run stopped by a signal, so scripts can tell an
            // interrupted (resumable) run or sweep from a failed one.
            let interrupted = matches!(
                e.downcast_ref::<crate::run::RunError>(),
                Some(crate::run::RunError::Interrupted { .. })
            ) || e.downcast_ref::<crate::sweep::SweepInterrupted>().is_some();
            match interrupted {
                true => ExitCode::from(130),
                false => ExitCode::FAILURE,
            }
        }
    }
}

/// `swimfsi status DIR`: the sweep's report, or one line for a run directory.
fn status(dir: &std::path::Path, jobs: Option<usize>) -> anyhow::Result<()> {
    use crate::sweep::status::{PointState, SweepStatus};
    if jobs == Some(0) {
        anyhow::bail!("--jobs 0: must be at least 1");
    }
    // A run: its marker says so, or (written before the markers) it has a case and no points/.
    let run = match crate::io::read_marker(dir) {
        Some(m) => m.command == "run",
        None => !dir.join("points").is_dir() && dir.join("case.toml").is_file(),
    };
    if run {
        let what = match PointState::of(dir) {
            PointState::Finished { cpu_time_s } => format!(
                "finished ({}; summary.json)",
                cpu_time_s.map_or("its CPU time not recorded".to_string(), |c| format!("{c:.0} s of CPU"))
            ),
            PointState::Failed => "failed (failure.json says where and why)".to_string(),
            PointState::Started {
                checkpoint_step: Some(step),
                total_steps,
                recorded_s,
                ..
            } => format!(
                "not finished: checkpoint at step {step}{}{}; if it is not running, `swimfsi run --resume {}` \
                 continues it from the checkpoint (a case that writes snapshots starts over)",
                total_steps.map_or(String::new(), |t| format!(" of at most {t}")),
                recorded_s.map_or(String::new(), |t| format!(", time series to t = {t} s")),
                dir.display()
            ),
            PointState::Started { recorded_s, .. } => format!(
                "not finished, no checkpoint yet{}",
                recorded_s.map_or(String::new(), |t| format!(" (time series to t = {t} s)"))
            ),
            PointState::NotStarted => "its case.toml is missing: not started, or not a run's".to_string(),
        };
        println!("{}: a run, {what}", dir.display());
        return Ok(());
    }
    let cores = jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    print!("{}", SweepStatus::of(dir)?.report(dir, cores));
    Ok(())
}

/// The error and its causes joined by ": ", each cause left out when the message before it already says it
/// (an I/O error is often both a field of the message and its source: said once).
fn error_chain(e: &anyhow::Error) -> String {
    let mut text = String::new();
    for cause in e.chain() {
        let c = cause.to_string();
        if !text.contains(&c) {
            if !text.is_empty() {
                text.push_str(": ");
            }
            text.push_str(&c);
        }
    }
    text
}
