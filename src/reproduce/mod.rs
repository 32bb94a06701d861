//! `swimfsi reproduce FIGURE`: the paper's tables and figures from presets (Table 1 and the figures of the paper's §3), each writing its
//! data and its picture. Full presets use the paper's resolution and 2^14-step windows; `--quick` variants use
//! coarse grids and short runs. Two items are the project's own: `wake-accuracy` measures
//! the default case against the default swimmer with its wake uncoarsened, and `sensitivity` the Fig. 6a
//! landmarks under refinement in space and time.
//!
//! Part of the application (feature `cli`), not of the library: every item ends in a picture, and its data
//! are the library's sweeps, natural frequencies and stability chart put together for one figure.

use crate::Case;
use crate::analysis::compare::SampledRun;
use crate::coupling::fluid_loaded_frequencies;
use crate::sweep::{Sweep, SweepInterrupted, SweepOptions, SweepProgress, run_sweep};
use crate::viz::{SweepCurves, Table};
use anyhow::{Context, bail};
use std::fmt::Write as _;
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

/// What the caller of [`reproduce`] hears of its runs, and how it stops them.
#[derive(Clone, Default)]
pub struct Watch {
    /// Told of each point (the command line's progress bars); None reports nothing.
    pub progress: Option<Arc<dyn SweepProgress>>,
    /// When raised (the command line's SIGINT or SIGTERM), no run starts any more and each running one stops
    /// after its step with a checkpoint, which the same command continues; None: the runs go to their end.
    pub stop: Option<Arc<AtomicBool>>,
}

impl Watch {
    /// The runs' control: the stop flag.
    fn control(&self) -> crate::run::RunControl {
        crate::run::RunControl {
            stop: self.stop.clone(),
        }
    }
}

pub mod counts;
mod fig2;
mod sensitivity;
mod swept;
mod wake_accuracy;

/// The reproducible items.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Figure {
    /// Table 1: fluid-loaded natural frequencies.
    Table1,
    /// Fig. 2 and 3: the Fig. 2 case's spine, velocities and vorticity, first-mode phase and final state.
    Fig2,
    /// Fig. 4: the heave rig's tail-to-head amplitude ratio.
    Fig4,
    /// Fig. 5: V-bar of the travelling wave against its frequency.
    Fig5,
    /// Fig. 6a: V-bar of the feedback swimmer against tau/T1, three dampings.
    Fig6a,
    /// Fig. 6b: the same for several gains.
    Fig6b,
    /// Fig. 7: T/T1 against tau/T1 (the Fig. 6a sweep).
    Fig7,
    /// Fig. 8: stability chart of the reduced model.
    Fig8,
    /// The linear stability of the full model (`swimfsi onset`) over the paper's Fig. 6 grid: gains 2.5,
    /// 3.25, 5, 6.25, 7.5 N m^2 at dampings 0.005, 0.01, 0.02 s, tau/T1 = 0.02 to 3 (quick: in steps of 0.05).
    Onset,
    /// The Fig. 6a landmarks at the paper's resolution, with 40 elements and with dt halved: sensitivity.csv, .md.
    Sensitivity,
    /// The default case against the preset reference_wake (its wake uncoarsened): accuracy.json, .md.
    WakeAccuracy,
}

impl Figure {
    /// Whether reproducing it runs simulations (the others compute in seconds, so a stop flag has nothing to
    /// stop there).
    pub fn runs_simulations(self) -> bool {
        !matches!(self, Figure::Table1 | Figure::Fig8 | Figure::Onset)
    }
}

/// The embedded sweep preset of a figure.
fn preset(figure: Figure, quick: bool) -> Option<&'static str> {
    Some(match (figure, quick) {
        (Figure::Fig4, false) => include_str!("presets/fig4.toml"),
        (Figure::Fig4, true) => include_str!("presets/fig4_quick.toml"),
        (Figure::Fig5, false) => include_str!("presets/fig5.toml"),
        (Figure::Fig5, true) => include_str!("presets/fig5_quick.toml"),
        (Figure::Fig6a | Figure::Fig7, false) => include_str!("presets/fig6a.toml"),
        (Figure::Fig6a | Figure::Fig7, true) => include_str!("presets/fig6a_quick.toml"),
        (Figure::Fig6b, false) => include_str!("presets/fig6b.toml"),
        (Figure::Fig6b, true) => include_str!("presets/fig6b_quick.toml"),
        _ => return None,
    })
}

/// Runs the sweep preset of a swept figure into `out` (or, `finished_only`, none of its points); returns the
/// sweep and how many of its points failed.
fn run_preset(
    figure: Figure,
    out: &Path,
    quick: bool,
    jobs: usize,
    finished_only: bool,
    watch: &Watch,
) -> anyhow::Result<(Sweep, usize)> {
    let text = preset(figure, quick).expect("swept figures have presets");
    let sweep = Sweep::from_toml_str(text, &format!("{figure:?} preset"), None)?;
    let failed = run_or_draw(figure, &sweep, out, jobs, finished_only, watch)?;
    Ok((sweep, failed))
}

/// The error of a swept item drawn although `failed` of its points failed (a script must see it).
fn failed_points(figure: Figure, out: &Path, failed: usize) -> anyhow::Error {
    anyhow::anyhow!(
        "{failed} points of the {figure:?} preset failed (status `failed` in {}/results.csv, the message in each \
         point's error.txt); the item was drawn from the others",
        out.display()
    )
}

/// Runs the missing points of `sweep` into `out` and returns how many failed; or, `finished_only`, says how
/// many are finished and what the rest would cost, and rebuilds `results.csv` from the finished ones,
/// running none (to draw a sweep that is still running elsewhere; returns 0).
fn run_or_draw(
    figure: Figure,
    sweep: &Sweep,
    out: &Path,
    jobs: usize,
    finished_only: bool,
    watch: &Watch,
) -> anyhow::Result<usize> {
    let announce = ExpectedCost::new(figure, out, sweep, jobs, watch.progress.clone());
    if finished_only {
        let finished = sweep
            .points
            .iter()
            .filter(|p| crate::sweep::is_finished(out, p))
            .count();
        if finished == 0 {
            bail!(
                "--finished-only: no point of the {figure:?} preset has finished in {}",
                out.display()
            );
        }
        let left = sweep.points.len() - finished;
        let rest = match left {
            0 => "every point has finished".to_string(),
            _ => format!(
                "{left} not run (--finished-only), expected for them: {}",
                announce.estimate(left)
            ),
        };
        eprintln!(
            "{figure:?}: {finished} of {} points finished in {}, drawn; {rest}.",
            sweep.points.len(),
            out.display(),
        );
        crate::sweep::collect(out)?;
        return Ok(0);
    }
    let options = SweepOptions {
        out: out.to_path_buf(),
        jobs,
        shard: None,
        retry_failed: false,
        progress: Some(Arc::new(announce)),
        stop: watch.stop.clone(),
    };
    let outcomes = run_sweep(sweep, &options)?;
    if let Some(stopped) = SweepInterrupted::of(out, outcomes.iter().map(|(_, o)| o)) {
        return Err(stopped.into());
    }
    let failed = outcomes
        .iter()
        .filter(|(_, o)| matches!(o, crate::sweep::PointOutcome::Failed(_)))
        .count();
    Ok(failed)
}

/// CPU seconds per simulated second of a swimmer point on one core: the 130 swimming points (V-bar above
/// 0.01 m/s) of the full Fig. 6a sweep (`results/fig6a`) at the paper's resolution with the coarsening 0.01
/// body lengths from the nodes (9,116 s of CPU for 7,800 s, 41-198 s a point of 60 s). The default case alone
/// takes 43 s for its 60 s.
const CPU_PER_SIMULATED_SECOND: f64 = 1.2;

/// The time step (s) at which [`CPU_PER_SIMULATED_SECOND`] and [`CPU_PER_SIMULATED_SECOND_AT_REST`] were
/// measured (the paper's); a point at another dt costs in proportion to its steps.
const PAPER_DT: f64 = 0.00125;

/// CPU seconds per simulated second, over its whole run, of a point whose body does not swim (stays nearly
/// at rest or beats in place): its wake stays by the body and the near-field sums over it cost more than a
/// swimmer's, which leaves its wake behind. The 50 such points of the same sweep: 4,787 s for 2,196 s (25-190 s
/// a point; with the coarsening kept 0.05 body lengths from the nodes, the first of them cost 651-3,248 s).
const CPU_PER_SIMULATED_SECOND_AT_REST: f64 = 2.2;

/// Says, before a swept figure's first point runs, how many points it will run and their expected CPU time
/// (from the CPU time of the points already finished in the directory, or before any has, from
/// [`CPU_PER_SIMULATED_SECOND`]); forwards everything to the command line's progress.
struct ExpectedCost {
    figure: Figure,
    out: std::path::PathBuf,
    /// A point's case: its duration, stopping rule and window bound a point's length.
    case: Case,
    /// The finished points of the sweep in `out` that say their CPU time: how many, and their mean (s).
    finished: Option<(usize, f64)>,
    jobs: usize,
    inner: Option<Arc<dyn SweepProgress>>,
}

impl ExpectedCost {
    /// The announcement of `sweep` run into `out` by `jobs` parallel runs, forwarding to `inner`.
    fn new(figure: Figure, out: &Path, sweep: &Sweep, jobs: usize, inner: Option<Arc<dyn SweepProgress>>) -> Self {
        let cpu: Vec<f64> = sweep
            .distinct()
            .iter()
            .filter_map(|p| {
                let summary: serde_json::Value =
                    read_json(&crate::sweep::point_dir(out, p).join("summary.json")).ok()?;
                summary["cpu_time_s"].as_f64()
            })
            .collect();
        ExpectedCost {
            figure,
            out: out.to_path_buf(),
            case: sweep.points.first().map(|p| p.case.clone()).unwrap_or_default(),
            finished: (!cpu.is_empty()).then(|| (cpu.len(), cpu.iter().sum::<f64>() / cpu.len() as f64)),
            jobs: jobs.max(1),
            inner,
        }
    }

    /// The shortest and longest run of a point (s): a quasi-steady point stops at the earliest when its body is
    /// at rest after one window, or when two windows agree.
    fn run_length_s(&self) -> (f64, f64) {
        let n = &self.case.numerics;
        let window_s = self.case.analysis.window_steps as f64 * n.dt;
        match n.stop {
            crate::config::StopRule::Duration => (n.duration, n.duration),
            _ => (window_s.min(n.duration), n.duration),
        }
    }
}

/// A CPU or wall time (s) in the unit that reads best: minutes below two hours, hours above.
fn hours_or_minutes(seconds: f64) -> String {
    if seconds < 7200.0 {
        format!("{:.0} min", (seconds / 60.0).ceil())
    } else {
        format!("{:.1} h", seconds / 3600.0)
    }
}

impl ExpectedCost {
    /// The expected CPU time of `to_run` points and the wall time at `jobs` parallel runs, as a sentence.
    fn estimate(&self, to_run: usize) -> String {
        let jobs = self.jobs.min(to_run.max(1));
        if let Some((count, mean_s)) = self.finished {
            // The sweep's own points know what the Fig. 6a rates below do not: the figure's actuation (a slow
            // travelling wave keeps its wake near the body, whose near-field sums are the cost) and the machine.
            return format!(
                "about {} of CPU, {} of wall time {} at a time, from the mean CPU time of the {count} points \
                 finished in {} ({mean_s:.0} s a point, on the machine that ran them)",
                hours_or_minutes(to_run as f64 * mean_s),
                hours_or_minutes(to_run as f64 * mean_s / jobs as f64),
                self.jobs,
                self.out.display(),
            );
        }
        let (shortest, longest) = self.run_length_s();
        // The rates are those measured at the paper's time step; a point's cost is its steps'.
        let per_step = PAPER_DT / self.case.numerics.dt;
        let cpu_s = |s: f64| to_run as f64 * s * CPU_PER_SIMULATED_SECOND * per_step;
        let span = if shortest < longest {
            format!(
                "{} to {} of CPU (each point {shortest:.2} to {longest:.0} s of simulated time)",
                hours_or_minutes(cpu_s(shortest)),
                hours_or_minutes(cpu_s(longest))
            )
        } else {
            format!(
                "{} of CPU ({longest:.0} s of simulated time a point)",
                hours_or_minutes(cpu_s(longest))
            )
        };
        format!(
            "{span}, at most about {} of wall time {} at a time, from {CPU_PER_SIMULATED_SECOND} CPU s per \
             simulated second at dt = {PAPER_DT} s (in proportion to the steps at another), the mean of \
             swimming Fig. 6a points on one core of the machine that ran them (a slower machine takes longer); a \
             point whose body does not swim costs about {CPU_PER_SIMULATED_SECOND_AT_REST} CPU s per simulated \
             second, up to {} more each",
            hours_or_minutes(cpu_s(longest) / jobs as f64),
            self.jobs,
            hours_or_minutes(longest * (CPU_PER_SIMULATED_SECOND_AT_REST - CPU_PER_SIMULATED_SECOND) * per_step),
        )
    }
}

impl SweepProgress for ExpectedCost {
    fn start(&self, points: usize, to_run: usize) {
        match to_run {
            0 => eprintln!(
                "{:?}: {points} points in {}, all done before; nothing to run.",
                self.figure,
                self.out.display()
            ),
            _ => eprintln!(
                "{:?}: {points} points in {}, {} already done; {to_run} to run. Expected: {}. The sweep is \
                 resumable: rerun the command to continue.",
                self.figure,
                self.out.display(),
                points - to_run,
                self.estimate(to_run),
            ),
        }
        if let Some(p) = &self.inner {
            p.start(points, to_run);
        }
    }

    fn point(&self, done: usize, to_run: usize, id: &str, outcome: &crate::sweep::PointOutcome) {
        if let Some(p) = &self.inner {
            p.point(done, to_run, id, outcome);
        }
    }

    fn finish(&self) {
        if let Some(p) = &self.inner {
            p.finish();
        }
    }
}

/// Reproduces `figure` into `out` with `jobs` parallel runs (a swept figure drawn over the faint curves of the
/// sweep directory `beside`, if given); returns the text to show (the table of Table 1,
/// of Fig. 4's peaks, of the sensitivity and of the wake accuracy, empty for the others). `finished_only`
/// (the swept items: Fig. 4, 5, 6a, 6b, 7 and the sensitivity) runs no point and draws the finished ones.
pub fn reproduce(
    figure: Figure,
    out: &Path,
    quick: bool,
    jobs: usize,
    finished_only: bool,
    beside: Option<&Path>,
    watch: &Watch,
) -> anyhow::Result<String> {
    let swept = preset(figure, quick).is_some() || figure == Figure::Sensitivity;
    if let Some(dir) = beside {
        let drawn = matches!(figure, Figure::Fig5 | Figure::Fig6a | Figure::Fig6b | Figure::Fig7);
        if !drawn {
            bail!("--beside: {figure:?} has no swept curves to draw beside; it applies to fig5, fig6a, fig6b and fig7");
        }
        if !dir.join("results.csv").is_file() {
            bail!(
                "--beside {}: no results.csv there; give a sweep directory of the same figure (e.g. results/fig6a)",
                dir.display()
            );
        }
    }
    if finished_only && !swept {
        bail!(
            "--finished-only: {figure:?} is not a sweep; it applies to fig4, fig5, fig6a, fig6b, fig7 and sensitivity"
        );
    }
    if matches!(figure, Figure::Table1 | Figure::Fig8 | Figure::Onset) {
        // The swept figures' directories are sweep directories ([`run_sweep`] claims them).
        crate::io::claim_unforced_dir(out, "reproduce", &format!("{figure:?}").to_lowercase(), false)?;
    }
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    match figure {
        Figure::Table1 => table1(out),
        Figure::Fig2 => fig2::fig2(out, quick, &watch.control()),
        Figure::Fig8 => {
            let spec = crate::delay::chart::ChartSpec::default();
            let chart = crate::delay::chart::Chart::compute(&spec)?;
            crate::viz::write_stability_chart(&chart, out)?;
            Ok(String::new())
        }
        Figure::Fig4 => {
            let (sweep, failed) = run_preset(figure, out, quick, jobs, finished_only, watch)?;
            let table = fig4(&sweep, out)?;
            match failed {
                0 => Ok(table),
                n => {
                    print!("{table}");
                    Err(failed_points(figure, out, n))
                }
            }
        }
        Figure::WakeAccuracy => wake_accuracy::wake_accuracy(out, quick, jobs, watch),
        Figure::Onset => {
            let args = onset_args(out, quick)?;
            crate::cli::onset::run_claimed(&args, |_| Ok(()))?;
            Ok(String::new())
        }
        Figure::Sensitivity => sensitivity::sensitivity(out, quick, jobs, finished_only, watch),
        _ => {
            let (sweep, failed) = run_preset(figure, out, quick, jobs, finished_only, watch)?;
            let points = swept::label_points(&sweep, out)?;
            let f1 = Case::default().analysis.first_natural_frequency;
            let (y_column, y_label, x_label, x_scale) = match figure {
                Figure::Fig5 => ("mean_velocity", "V-bar (m/s)", "f / F1", 1.0 / f1),
                Figure::Fig7 => ("period_over_t1", "T / T1", "tau / T1", 1.0),
                _ => ("mean_velocity", "V-bar (m/s)", "tau / T1", 1.0),
            };
            let name = format!("{figure:?}").to_lowercase();
            let curves = SweepCurves {
                y_column,
                y_label,
                x_label: Some(x_label),
                x_scale,
            };
            swept::plot_labelled(
                out,
                &out.join(&name),
                &swept_title(figure, points.len(), sweep.points.len()),
                &curves,
                &points,
                figure == Figure::Fig7,
                beside,
            )?;
            // The energetics of the same points, drawn where their summaries have them.
            for metric in REPRODUCED_METRICS {
                if !points.iter().any(|p| p.summary[metric].is_number()) {
                    continue;
                }
                let y_label = crate::viz::energetics::metric_label(metric);
                let curves = SweepCurves {
                    y_column: metric,
                    y_label: &y_label,
                    x_label: Some(x_label),
                    x_scale,
                };
                swept::plot_labelled(
                    out,
                    &out.join(format!("{name}_{metric}")),
                    &format!("{y_label} of {}", swept_title(figure, points.len(), sweep.points.len())),
                    &curves,
                    &points,
                    true,
                    beside,
                )?;
            }
            swept::plot_labelled_re_sw(
                out,
                &out.join(format!("{name}_re_sw")),
                &format!("(Sw, Re) of {}", swept_title(figure, points.len(), sweep.points.len())),
                &points,
            )?;
            match failed {
                0 => Ok(String::new()),
                n => Err(failed_points(figure, out, n)),
            }
        }
    }
}

/// The swimming metrics a swept figure draws against its parameter besides its own quantity, with the mode
/// markers (`<figure>_<metric>.png`), for the points whose summaries have them.
const REPRODUCED_METRICS: [&str; 2] = ["cost_of_transport_j_per_kg_m", "strouhal"];

/// The `swimfsi onset` arguments of the onset item: the paper's Fig. 6 grid (gains 2.5-7.5 N m^2, the three
/// dampings, tau/T1 every 0.01, or 0.05 `quick`), every other option the command's own default.
fn onset_args(out: &Path, quick: bool) -> anyhow::Result<crate::cli::onset::Args> {
    let grid = if quick { "0.05:3:0.05" } else { "0.02:3:0.01" };
    let argv: [&std::ffi::OsStr; 9] = [
        "onset".as_ref(),
        "--out".as_ref(),
        out.as_os_str(),
        "--tau-over-t1".as_ref(),
        grid.as_ref(),
        "--gain".as_ref(),
        "2.5,3.25,5.0,6.25,7.5".as_ref(),
        "--damping".as_ref(),
        "0.005,0.01,0.02".as_ref(),
    ];
    let onset = <OnsetCommand as clap::Parser>::try_parse_from(argv).context("the onset item's arguments")?;
    Ok(onset.args)
}

/// `swimfsi onset`'s arguments as a command of their own, parsed with the command's defaults.
#[derive(clap::Parser)]
struct OnsetCommand {
    #[command(flatten)]
    args: crate::cli::onset::Args,
}

/// The title of a swept figure drawn from `finished` of its `total` points: what it is (swimfsi's run of the
/// figure's sweep, not a verdict on the reproduction, which docs/reproduction.md gives), and a sweep drawn
/// before it is complete says so on its face.
fn swept_title(figure: Figure, finished: usize, total: usize) -> String {
    match finished == total {
        true => format!("{figure:?}: swimfsi's sweep, all {total} points"),
        false => format!("{figure:?}: swimfsi's sweep, {finished} of {total} points finished"),
    }
}

/// A finished run's sampled V_par and tail motion up to `duration_s` (s) and its `summary.json`.
fn load_run(dir: &Path, duration_s: f64) -> anyhow::Result<(SampledRun, serde_json::Value)> {
    let path = dir.join("timeseries.csv");
    let table = Table::read(&path)?;
    let column = |name: &str| -> anyhow::Result<Vec<f64>> { Ok(table.column(table.col(name, &path)?)) };
    let t = column("t_s")?;
    // A reused longer run's samples after the item's end are left out.
    let n = t.partition_point(|&t| t <= duration_s * (1.0 + 1e-12));
    let run = SampledRun::from_columns(&t[..n], &column("v_par_m_s")?[..n], &column("tail_lateral_m")?[..n])
        .with_context(|| format!("{}", path.display()))?;
    Ok((run, read_json(&dir.join("summary.json"))?))
}

/// The JSON file at `path`, parsed as a `T`.
fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> anyhow::Result<T> {
    let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("{}", path.display()))
}

/// Table 1 at the paper's resolution and refined, next to the paper's values; returns the table.
fn table1(out: &Path) -> anyhow::Result<String> {
    let paper = [1.071, 3.126, 6.397];
    let mut csv = String::from("elements,f1_hz,f2_hz,f3_hz\npaper,1.071,3.126,6.397\n");
    let mut rows = Vec::new();
    for n in [20, 40, 80, 160] {
        let case = Case::from_toml_str(&format!("[structure]\nelements = {n}\n"), "table1")?;
        let f = fluid_loaded_frequencies(&case)?;
        csv.push_str(&format!("{n},{},{},{}\n", f[0], f[1], f[2]));
        rows.push((n, [f[0], f[1], f[2]]));
    }
    crate::io::write_atomic(&out.join("table1.csv"), csv.as_bytes())?;
    let json = serde_json::json!({
        "paper_hz": paper,
        "computed_hz": rows.iter().map(|(n, f)| serde_json::json!({"elements": n, "frequencies_hz": f})).collect::<Vec<_>>(),
        "method": "K phi = omega^2 (M + M_add) phi about the straight body; M_add: potential-flow added mass of the body alone, zero net circulation",
    });
    crate::io::write_atomic(
        &out.join("table1.json"),
        serde_json::to_string_pretty(&json)?.as_bytes(),
    )?;
    let mut chart = crate::plot::LineChart::new(
        "Table 1: fluid-loaded natural frequencies",
        "elements",
        "f (Hz)",
        (10.0, 170.0),
        (0.0, 7.5),
    );
    let colours = [(230, 120, 20), (40, 150, 60), (30, 90, 200)];
    for k in 0..3 {
        chart.series.push(crate::plot::Series::new(
            format!("F{} (paper: {} Hz, thin line)", k + 1, paper[k]),
            colours[k],
            rows.iter().map(|(n, f)| (*n as f64, f[k])).collect(),
        ));
        chart.hlines.push((paper[k], colours[k]));
    }
    chart.write_png_and_svg(&out.join("table1"))?;
    Ok(format!("{csv}\n"))
}

/// One stiffness of Fig. 4: the rig's computed natural frequencies and the peaks of its scan.
#[derive(Debug, Clone, serde::Serialize)]
pub struct RigCurve {
    /// EI (N m^2, per unit span: N m).
    pub bending_stiffness: f64,
    /// F1, F2 (Hz): the clamped rig's fluid-loaded natural frequencies (still fluid, body-alone added mass).
    pub f1_hz: f64,
    /// See `f1_hz`.
    pub f2_hz: f64,
    /// (f (Hz), A_tail/A_head) of the finished points, ascending in f: `amplitude_ratio` (peak-to-peak).
    pub points: Vec<(f64, f64)>,
    /// The same with `amplitude_ratio_harmonic` (first harmonic at the heave frequency).
    pub harmonic: Vec<(f64, f64)>,
    /// The highest point below sqrt(F1 F2) and above it, refined by the parabola through it and its two
    /// neighbours (f (Hz), ratio); `None` when that side has no bracketed local maximum.
    pub peak1: Option<(f64, f64)>,
    /// See `peak1`.
    pub peak2: Option<(f64, f64)>,
    /// `peak1` and `peak2` of `harmonic`.
    pub peak1_harmonic: Option<(f64, f64)>,
    /// See `peak1_harmonic`.
    pub peak2_harmonic: Option<(f64, f64)>,
}

/// The maximum of `pts` (ascending in x) within `range`, refined by the parabola through it and its
/// neighbours; `None` when that maximum sits at an end of `pts` or is not a local maximum (no bracketed
/// peak).
pub fn refined_peak(pts: &[(f64, f64)], range: std::ops::Range<f64>) -> Option<(f64, f64)> {
    let k = (0..pts.len())
        .filter(|&i| range.contains(&pts[i].0))
        .max_by(|&a, &b| pts[a].1.total_cmp(&pts[b].1))?;
    if k == 0 || k + 1 >= pts.len() {
        return None;
    }
    let ((x0, y0), (x1, y1), (x2, y2)) = (pts[k - 1], pts[k], pts[k + 1]);
    if y0 > y1 || y2 > y1 {
        // The range cuts a slope: its highest point is not a local maximum.
        return None;
    }
    // Vertex of the Lagrange parabola through three points with uneven spacing.
    let d = (x0 - x1) * (x0 - x2) * (x1 - x2);
    let a = (x2 * (y1 - y0) + x1 * (y0 - y2) + x0 * (y2 - y1)) / d;
    let b = (x2 * x2 * (y0 - y1) + x1 * x1 * (y2 - y0) + x0 * x0 * (y1 - y2)) / d;
    let c = y1 - a * x1 * x1 - b * x1;
    if a >= 0.0 {
        return Some((x1, y1));
    }
    let xv = (-b / (2.0 * a)).clamp(x0, x2);
    Some((xv, a * xv * xv + b * xv + c))
}

/// Reads the finished points' (EI, f / F1, amplitude ratio, first-harmonic ratio) of a fig4 sweep's
/// results.csv.
fn rig_results(out: &Path) -> anyhow::Result<Vec<(f64, f64, f64, f64)>> {
    let path = out.join("results.csv");
    let text = std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    let col = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .with_context(|| format!("{}: no column {name}", path.display()))
    };
    let (xr, ei, st, ar, hr) = (
        col(crate::sweep::HEAVE_FREQUENCY_OVER_F1)?,
        col("structure.bending_stiffness")?,
        col("status")?,
        col("amplitude_ratio")?,
        col("amplitude_ratio_harmonic")?,
    );
    let mut rows = Vec::new();
    for line in lines {
        let f: Vec<&str> = line.split(',').collect();
        if f.get(st) != Some(&"finished") {
            continue;
        }
        let num = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok());
        if let (Some(x), Some(e), Some(a)) = (num(xr), num(ei), num(ar)) {
            rows.push((e, x, a, num(hr).unwrap_or(f64::NAN)));
        }
    }
    Ok(rows)
}

/// Fig. 4 from a finished sweep: per EI the rig's F1, F2 and the scan's peaks (fig4.csv, fig4.json) and the
/// pictures A_tail/A_head against f / F1 (fig4.png/svg, the paper's axis) and against f (fig4_hz.png/svg);
/// returns fig4.csv's text.
fn fig4(sweep: &Sweep, out: &Path) -> anyhow::Result<String> {
    let rows = rig_results(out)?;
    let mut curves: Vec<RigCurve> = Vec::new();
    let mut stiffnesses: Vec<f64> = sweep
        .points
        .iter()
        .map(|p| p.case.structure.bending_stiffness)
        .collect();
    stiffnesses.sort_by(f64::total_cmp);
    stiffnesses.dedup();
    for ei in stiffnesses {
        let case = &sweep
            .points
            .iter()
            .find(|p| p.case.structure.bending_stiffness == ei)
            .expect("a point of this EI")
            .case;
        let f = crate::coupling::fluid_loaded_frequencies_supported(case, crate::beam::Support::ClampedHead)?;
        if f.len() < 2 {
            bail!("the rig with EI = {ei} has fewer than two bending modes");
        }
        let mut mine: Vec<&(f64, f64, f64, f64)> = rows.iter().filter(|r| r.0 == ei).collect();
        mine.sort_by(|a, b| a.1.total_cmp(&b.1));
        let points: Vec<(f64, f64)> = mine.iter().map(|r| (r.1 * f[0], r.2)).collect();
        let harmonic: Vec<(f64, f64)> = mine
            .iter()
            .filter(|r| r.3.is_finite())
            .map(|r| (r.1 * f[0], r.3))
            .collect();
        let split = (f[0] * f[1]).sqrt();
        curves.push(RigCurve {
            bending_stiffness: ei,
            f1_hz: f[0],
            f2_hz: f[1],
            peak1: refined_peak(&points, 0.0..split),
            peak2: refined_peak(&points, split..f64::INFINITY),
            peak1_harmonic: refined_peak(&harmonic, 0.0..split),
            peak2_harmonic: refined_peak(&harmonic, split..f64::INFINITY),
            points,
            harmonic,
        });
    }
    if curves.iter().all(|c| c.points.is_empty()) {
        bail!("no finished point in {}", out.join("results.csv").display());
    }
    let mut csv = String::from(
        "bending_stiffness_n_m2,f1_hz,f2_hz,ratio,peak1_hz,peak1_ratio,peak1_over_f1,peak2_hz,peak2_ratio,peak2_over_f2\n",
    );
    let opt = |v: Option<f64>| v.map_or(String::new(), |v| v.to_string());
    for c in &curves {
        for (name, p1, p2) in [
            ("peak_to_peak", c.peak1, c.peak2),
            ("first_harmonic", c.peak1_harmonic, c.peak2_harmonic),
        ] {
            let _ = writeln!(
                csv,
                "{},{},{},{name},{},{},{},{},{},{}",
                c.bending_stiffness,
                c.f1_hz,
                c.f2_hz,
                opt(p1.map(|p| p.0)),
                opt(p1.map(|p| p.1)),
                opt(p1.map(|p| p.0 / c.f1_hz)),
                opt(p2.map(|p| p.0)),
                opt(p2.map(|p| p.1)),
                opt(p2.map(|p| p.0 / c.f2_hz)),
            );
        }
    }
    crate::io::write_atomic(&out.join("fig4.csv"), csv.as_bytes())?;
    let json = serde_json::json!({
        "curves": curves,
        "amplitude_ratio": "points: half the peak-to-peak excursion of the tail's absolute y over the analysis window, over the heave amplitude A; harmonic: its first harmonic at the heave frequency, over A",
        "natural_frequencies": "clamped head, still fluid, potential-flow added mass of the body alone, undamped (the stream is ignored)",
        "peaks": "highest scan point below / above sqrt(F1 F2), refined by the parabola through it and its neighbours",
    });
    crate::io::write_atomic(&out.join("fig4.json"), serde_json::to_string_pretty(&json)?.as_bytes())?;

    let colours = [(230, 120, 20), (40, 150, 60), (30, 90, 200)];
    let ymax = curves
        .iter()
        .flat_map(|c| c.points.iter().map(|p| p.1))
        .fold(1.0f64, f64::max)
        * 1.08;
    for (stem, by_f1) in [("fig4", true), ("fig4_hz", false)] {
        let scale = |c: &RigCurve| if by_f1 { 1.0 / c.f1_hz } else { 1.0 };
        let xmax = curves
            .iter()
            .flat_map(|c| c.points.iter().map(|p| p.0 * scale(c)).chain([c.f2_hz * scale(c)]))
            .fold(0.0f64, f64::max)
            * 1.05;
        let mut chart = crate::plot::LineChart::new(
            "Fig. 4, heave rig (thick: peak-to-peak, thin: 1st harmonic, vertical: F1, F2)",
            if by_f1 { "f / F1" } else { "f (Hz)" },
            "A_tail / A_head",
            (0.0, xmax),
            (0.0, ymax),
        );
        for (c, col) in curves.iter().zip(colours.iter().cycle()) {
            let s = scale(c);
            chart.series.push(crate::plot::Series::new(
                format!(
                    "EI = {} N m (F1 = {:.3} Hz, F2 = {:.3} Hz)",
                    c.bending_stiffness, c.f1_hz, c.f2_hz
                ),
                *col,
                c.points.iter().map(|p| (p.0 * s, p.1)).collect(),
            ));
            let mut h = crate::plot::Series::new("", *col, c.harmonic.iter().map(|p| (p.0 * s, p.1)).collect());
            h.width = 1;
            chart.series.push(h);
            for f in [c.f1_hz, c.f2_hz] {
                let mut line = crate::plot::Series::new("", *col, vec![(f * s, 0.0), (f * s, ymax)]);
                line.width = 1;
                chart.series.push(line);
            }
        }
        chart.hlines.push((1.0, (150, 150, 150)));
        chart.write_png_and_svg(&out.join(stem))?;
    }
    Ok(csv)
}

#[cfg(test)]
mod tests {
    use super::{Figure, Watch, hours_or_minutes, refined_peak, reproduce, swept_title};

    /// `--finished-only` runs nothing: it refuses an item that is not a sweep, and a directory without a
    /// finished point, saying so.
    #[test]
    fn finished_only_runs_nothing_and_says_why_it_cannot_draw() {
        let out = std::env::temp_dir().join(format!("swimfsi-finished-only-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&out);
        let e = reproduce(Figure::Fig2, &out, true, 1, true, None, &Watch::default())
            .unwrap_err()
            .to_string();
        assert!(e.contains("--finished-only") && e.contains("not a sweep"), "{e}");
        assert!(!out.exists(), "a refused item wrote {}", out.display());
        let e = reproduce(Figure::Fig6a, &out, true, 1, true, None, &Watch::default())
            .unwrap_err()
            .to_string();
        assert!(e.contains("--finished-only") && e.contains("no point"), "{e}");
        assert!(!out.join("points").exists());
        let _ = std::fs::remove_dir_all(&out);
    }

    /// The onset item sets the grid and leaves every other option at the command's default.
    #[test]
    fn the_onset_item_sets_its_grid_and_keeps_the_command_defaults() {
        let out = std::path::Path::new("some dir");
        let args = super::onset_args(out, false).unwrap();
        assert_eq!(args.out, out);
        assert_eq!(args.tau_over_t1, "0.02:3:0.01");
        assert_eq!(args.gain, Some(vec![2.5, 3.25, 5.0, 6.25, 7.5]));
        assert_eq!(args.damping, Some(vec![0.005, 0.01, 0.02]));
        assert_eq!(super::onset_args(out, true).unwrap().tau_over_t1, "0.05:3:0.05");
        let bare = <super::OnsetCommand as clap::Parser>::parse_from(["onset", "--out", "some dir"]).args;
        assert_eq!(
            (args.case, args.modes, args.speed, args.wake_panels, args.force),
            (bare.case, bare.modes, bare.speed, bare.wake_panels, bare.force)
        );
        assert_eq!(
            (
                args.measure,
                args.measure_modes,
                args.measure_duration,
                args.no_calibration
            ),
            (
                bare.measure,
                bare.measure_modes,
                bare.measure_duration,
                bare.no_calibration
            )
        );
    }

    /// Every swept preset, full and quick, is a sweep whose cases validate, and the full ones run to the
    /// maxima the README states: Fig. 4's 24 s, the feedback figures' 300 s (their terminal states) and
    /// Fig. 5's 240 s (its slow swimmers' time to settle, docs/reproduction.md, "The 60 s cap").
    #[test]
    fn every_swept_preset_is_a_sweep_of_valid_cases_with_its_stated_longest_run() {
        use super::preset;
        let full = [
            (Figure::Fig4, 24.0),
            (Figure::Fig5, 240.0),
            (Figure::Fig6a, 300.0),
            (Figure::Fig6b, 300.0),
        ];
        for (figure, longest) in full {
            for quick in [false, true] {
                let text = preset(figure, quick).unwrap();
                let sweep = crate::sweep::Sweep::from_toml_str(text, &format!("{figure:?} preset"), None)
                    .unwrap_or_else(|e| panic!("{figure:?} (quick: {quick}): {e}"));
                assert!(!sweep.points.is_empty());
                for p in &sweep.points {
                    p.case
                        .validate()
                        .unwrap_or_else(|e| panic!("{figure:?} point {}: {e}", p.index));
                    if !quick {
                        assert_eq!(p.case.numerics.duration, longest, "{figure:?} point {}", p.index);
                    }
                }
            }
        }
    }

    #[test]
    fn a_partly_finished_sweep_is_titled_as_one() {
        assert_eq!(
            swept_title(Figure::Fig5, 81, 81),
            "Fig5: swimfsi's sweep, all 81 points"
        );
        assert_eq!(
            swept_title(Figure::Fig6b, 60, 300),
            "Fig6b: swimfsi's sweep, 60 of 300 points finished"
        );
    }

    /// The full Fig. 6a preset's announcement: 180 points of 20.48 s (one window of 2^14 steps, after which a
    /// body at rest stops) to 300 s each at the measured rate per simulated second, the wall time split over
    /// the jobs; at half the time step the points cost twice as much.
    #[test]
    fn the_fig6a_preset_announces_its_cpu_time_from_its_points_durations_and_time_step() {
        use super::{CPU_PER_SIMULATED_SECOND, CPU_PER_SIMULATED_SECOND_AT_REST, ExpectedCost, preset};
        let text = preset(Figure::Fig6a, false).unwrap();
        let sweep = crate::sweep::Sweep::from_toml_str(text, "fig6a", None).unwrap();
        let out = std::path::Path::new("unused");
        let announce = ExpectedCost::new(Figure::Fig6a, out, &sweep, 2, None);
        let (points, window_s, duration_s) = (180.0, 16384.0 * 0.00125, 300.0);
        let says = announce.estimate(180);
        for expected in [
            hours_or_minutes(points * window_s * CPU_PER_SIMULATED_SECOND),
            hours_or_minutes(points * duration_s * CPU_PER_SIMULATED_SECOND),
            hours_or_minutes(points * duration_s * CPU_PER_SIMULATED_SECOND / 2.0),
            hours_or_minutes(duration_s * (CPU_PER_SIMULATED_SECOND_AT_REST - CPU_PER_SIMULATED_SECOND)),
        ] {
            assert!(says.contains(&expected), "{expected:?} not in {says:?}");
        }
        let mut fine = sweep.clone();
        for p in &mut fine.points {
            p.case.numerics.dt /= 2.0;
        }
        let says_fine = ExpectedCost::new(Figure::Fig6a, out, &fine, 2, None).estimate(180);
        let doubled = hours_or_minutes(2.0 * points * duration_s * CPU_PER_SIMULATED_SECOND);
        assert!(says_fine.contains(&doubled), "{doubled:?} not in {says_fine:?}");
    }

    /// Once points of the sweep have finished in the directory, the announcement is their mean CPU time
    /// times the points left, split over the jobs.
    #[test]
    fn a_continued_sweep_announces_the_cpu_time_of_its_finished_points() {
        use super::{ExpectedCost, preset};
        let text = preset(Figure::Fig6a, false).unwrap();
        let sweep = crate::sweep::Sweep::from_toml_str(text, "fig6a", None).unwrap();
        let out = std::env::temp_dir().join(format!("swimfsi-expected-cost-{}", std::process::id()));
        for (p, cpu) in sweep.distinct().iter().zip([100.0, 300.0]) {
            let dir = crate::sweep::point_dir(&out, p);
            std::fs::create_dir_all(&dir).unwrap();
            let summary = serde_json::json!({ "cpu_time_s": cpu, "mean_velocity": 0.1 });
            std::fs::write(dir.join("summary.json"), summary.to_string()).unwrap();
        }
        let says = ExpectedCost::new(Figure::Fig6a, &out, &sweep, 2, None).estimate(178);
        std::fs::remove_dir_all(&out).unwrap();
        let (cpu, wall) = (178.0 * 200.0, 178.0 * 200.0 / 2.0);
        for expected in [
            format!("about {} of CPU", hours_or_minutes(cpu)),
            format!("{} of wall time 2 at a time", hours_or_minutes(wall)),
            "of the 2 points finished".to_string(),
            "200 s a point".to_string(),
        ] {
            assert!(says.contains(&expected), "{expected:?} not in {says:?}");
        }
    }

    #[test]
    fn expected_times_read_in_minutes_then_hours() {
        assert_eq!(hours_or_minutes(59.0), "1 min");
        assert_eq!(hours_or_minutes(3600.0), "60 min");
        assert_eq!(hours_or_minutes(7200.0), "2.0 h");
        assert_eq!(hours_or_minutes(9.0 * 3600.0), "9.0 h");
    }

    #[test]
    fn refined_peak_finds_the_vertex_of_a_parabola_on_an_uneven_grid() {
        let y = |x: f64| 3.0 - 2.0 * (x - 1.07) * (x - 1.07);
        let pts: Vec<(f64, f64)> = [0.5, 0.8, 0.9, 1.0, 1.2, 1.7, 3.0].iter().map(|&x| (x, y(x))).collect();
        let (x, v) = refined_peak(&pts, 0.0..2.0).unwrap();
        assert!((x - 1.07).abs() < 1e-12 && (v - 3.0).abs() < 1e-12, "{x} {v}");
        // A maximum at the end of the points is not a bracketed peak.
        assert_eq!(refined_peak(&pts[..3], 0.0..2.0), None);
        // The range selects the side.
        assert_eq!(refined_peak(&pts, 1.5..10.0), None);
    }
}
