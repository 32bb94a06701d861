//! `swimfsi reproduce fig2`: the paper's Fig. 2 case (the default: eta = 0.005 s, tau/T1 = 0.63, chi = 7.5)
//! drawn in the style of its Fig. 2 and 3, in the first-mode phase and in the final state: the spine over one
//! period with rigid-body motion removed, V_par and V_perp against time, and the wake's vorticity as a field.
//!
//! The run (`DIR/run`, 60 s, snapshots every 10 steps with the wake in every 20th) is reused when it has
//! finished with the same case. The first-mode phase is the window of the wake-accuracy gait criteria (6.9-12 s,
//! [`crate::analysis::compare::AccuracyCriteria`]); its period is the tail's dominant one there.

use crate::Case;
use crate::analysis::compare::AccuracyCriteria;
use crate::analysis::labels::label_run;
use crate::coupling::fluid_loaded_frequencies;
use crate::viz::vorticity::{VorticityPicture, write_vorticity_png};
use crate::viz::{RunData, spine_chart, spine_chart_ending, velocity_chart};
use anyhow::Context;
use std::fmt::Write as _;
use std::path::Path;

/// The case of the item: the default with snapshots every 10 steps (T/8 of the mode-2 gait is 41 steps)
/// and the wake in every 20th (every 0.25 s); `quick`: the first-mode phase only (15 s).
fn fig2_case(quick: bool) -> anyhow::Result<Case> {
    let mut case = Case::default();
    case.output.snapshot_every = 10;
    case.output.snapshot_wake_every = 20;
    case.output.vtk = false;
    if quick {
        case.numerics.duration = 15.0;
        case.analysis.window_steps = case.analysis.window_steps.min(case.total_steps());
    }
    case.validate()?;
    Ok(case)
}

/// Runs (or reuses) the Fig. 2 case into `out/run` and draws its pictures into `out`; returns the text to
/// show.
pub fn fig2(out: &Path, quick: bool, control: &crate::run::RunControl) -> anyhow::Result<String> {
    let case = fig2_case(quick)?;
    let dir = out.join("run");
    let finished =
        dir.join("summary.json").is_file() && Case::from_file(&dir.join("case.toml")).is_ok_and(|c| c == case);
    if !finished {
        eprintln!(
            "fig2: running the default case for {} s with snapshots into {}: at most about {:.0} CPU s on one core",
            case.numerics.duration,
            dir.display(),
            super::CPU_PER_SIMULATED_SECOND * case.numerics.duration
        );
        crate::sweep::run_or_resume_with(&case, &dir, control).with_context(|| format!("running {}", dir.display()))?;
    }
    let run = RunData::load(&dir)?;
    let (series, summary) = super::load_run(&dir, f64::INFINITY)?;
    let natural = fluid_loaded_frequencies(&case)?;
    let [start, end] = AccuracyCriteria::default().gait_window_s;
    let gait = series.summary(series.window(start, end)?);
    let labels = label_run(
        summary["mean_velocity"].as_f64().unwrap_or(f64::NAN),
        summary["frequency_hz"].as_f64().unwrap_or(f64::NAN),
        &series,
        &natural,
    );
    let mut files = Vec::new();
    let mut write = |chart: crate::plot::LineChart, name: &str| -> anyhow::Result<()> {
        chart.write_png_and_svg(&out.join(name))?;
        files.push(format!("{name}.png"));
        Ok(())
    };
    let first_period = 1.0 / gait.frequency_hz;
    let (chart, _) = spine_chart_ending(&run, end, Some(first_period), "a first-mode period")?;
    write(chart, "fig2a_first_mode")?;
    write(velocity_chart(&run)?, "fig2b_velocity")?;
    let late = case.numerics.duration > 2.0 * end;
    if late {
        let (chart, _) = spine_chart(&run)?;
        write(chart, "fig2a_final")?;
    }
    let snaps = run.snapshots.as_ref().context("the run has no snapshots")?;
    let wake_near = |t: f64| {
        snaps
            .entries
            .iter()
            .filter(|e| e.has_wake)
            .min_by(|a, b| (a.t - t).abs().total_cmp(&(b.t - t).abs()))
            .copied()
    };
    let mut instants = vec![("fig3_first_mode", end, "first-mode phase")];
    if late {
        instants.push(("fig3_final", case.numerics.duration, "final state"));
    }
    for (name, t, which) in instants {
        let e = wake_near(t).context("the run has no snapshot with the wake")?;
        let body = snaps.body(e.snapshot)?;
        let wake = snaps.wake(e.snapshot)?;
        let frame = crate::analysis::BodyFrame::from_nodes(&body.x, &body.y);
        let l = case.structure.length;
        let (cx, cy) = (frame.centroid[0], frame.centroid[1]);
        // The body and the wake within 3 body lengths of its centre, as the particle picture's near view.
        let near = |j: usize| (wake.x[j] - cx).hypot(wake.y[j] - cy) <= 3.0 * l;
        let xs = body
            .x
            .iter()
            .copied()
            .chain((0..wake.len()).filter(|&j| near(j)).map(|j| wake.x[j]));
        let ys = body
            .y
            .iter()
            .copied()
            .chain((0..wake.len()).filter(|&j| near(j)).map(|j| wake.y[j]));
        let range = |v: &mut dyn Iterator<Item = f64>| {
            let (lo, hi) = v.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| (lo.min(x), hi.max(x)));
            let pad = 0.1 * l;
            (lo - pad, hi + pad)
        };
        let title = format!("Vorticity at t = {:.2} s ({which})", e.t);
        let picture = VorticityPicture {
            body: (&body.x, &body.y),
            wake: (&wake.x, &wake.y, &wake.gamma),
            core: case.wake.core_radius,
            window: (range(&mut { xs }), range(&mut { ys })),
            title: &title,
        };
        write_vorticity_png(&picture, &out.join(format!("{name}.png")))?;
        files.push(format!("{name}.png"));
    }
    let mut text = String::new();
    writeln!(
        text,
        "Fig. 2 case: first-mode phase ({start}-{end} s): f = {:.4} Hz, T/T1 = {:.4}, V-bar = {:.4} m/s, tail amplitude {:.4} m",
        gait.frequency_hz,
        case.analysis.first_natural_frequency / gait.frequency_hz,
        gait.mean_velocity,
        gait.tail_amplitude_m
    )?;
    writeln!(
        text,
        "final window: f = {:.4} Hz, V-bar = {:.4} m/s, mode {}, {}",
        summary["frequency_hz"].as_f64().unwrap_or(f64::NAN),
        summary["mean_velocity"].as_f64().unwrap_or(f64::NAN),
        labels.mode.map_or("none".to_string(), |m| m.to_string()),
        labels.takeover_s.map_or("no change of mode".to_string(), |t| format!(
            "which took over at {t:.2} s"
        ))
    )?;
    writeln!(text, "pictures in {}: {}", out.display(), files.join(", "))?;
    Ok(text)
}
