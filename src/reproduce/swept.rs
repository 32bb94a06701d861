//! The swimmer's swept figures (Fig. 5, 6a, 6b, 7): every finished point labelled with what it is
//! ([`crate::analysis::labels`]: mode, swims or not, quasi-steady or not, when its final mode took over) in
//! `labels.csv`, and the figure drawn with the mode of each point as its marker.

use crate::Case;
use crate::analysis::METRIC_NAMES;
use crate::analysis::compare::SampledRun;
use crate::analysis::labels::{RunLabels, SWIMMING_SPEED, label_run, window_rise};
use crate::analysis::terminal::{EndContext, EndReport, classify_end};
use crate::coupling::fluid_loaded_frequencies;
use crate::plot::{Marker, MarkerShape};
use crate::sweep::Sweep;
use crate::viz::energetics::re_sw_chart;
use crate::viz::{SweepCurves, sweep_curves_chart};
use anyhow::Context;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// A finished point and its labels.
#[derive(Debug, Clone)]
pub struct LabelledPoint {
    /// The point's id (its directory under `points/`).
    pub id: String,
    /// The effective value of each swept parameter, in the sweep's order.
    pub values: Vec<f64>,
    /// `summary.json`.
    pub summary: serde_json::Value,
    /// What the point is.
    pub labels: RunLabels,
}

/// The header of `labels.csv` after the swept keys, before the swimming metrics ([`METRIC_NAMES`]; empty where
/// null).
const LABEL_COLUMNS: [&str; 21] = [
    "mean_velocity",
    "frequency_hz",
    "frequency_over_f1",
    "period_over_t1",
    "mode",
    "swims",
    "quasi_steady",
    "window_rise",
    "takeover_s",
    "stop_reason",
    "stopped_at_s",
    "end_state",
    "trend_per_s",
    "projected_drift",
    "settles_at_s",
    "linear_growth_rate_per_s",
    "growth_wait_s",
    "second_frequency_hz",
    "frequency_ratio",
    "wake_particles",
    "cpu_time_s",
];

/// The fluid-loaded natural frequencies of a point's free body (Hz), computed once per distinct body.
struct NaturalFrequencies(Vec<(String, Vec<f64>)>);

impl NaturalFrequencies {
    fn of(&mut self, case: &Case) -> anyhow::Result<&[f64]> {
        // The frequencies depend on the structure and the fluid's density only.
        let key = format!("{:?} {}", case.structure, case.fluid.density);
        let at = match self.0.iter().position(|(k, _)| *k == key) {
            Some(i) => i,
            None => {
                let f = fluid_loaded_frequencies(case)?;
                anyhow::ensure!(!f.is_empty(), "the body has no fluid-loaded bending mode");
                self.0.push((key, f));
                self.0.len() - 1
            }
        };
        Ok(&self.0[at].1)
    }
}

/// The file of a point's labels, beside its `summary.json`.
const LABELS_FILE: &str = "labels.json";

/// Labels every finished point of `sweep` in `out` (a point is finished when its `summary.json` exists)
/// and writes `out/labels.csv`; returns the labelled points in the sweep's order. A point's labels are
/// computed from its `timeseries.csv` and written to its `labels.json`; a point kept without its time series
/// (as the committed results under `results/` are, the series being too large to keep) has its labels read
/// back from that file, so a figure can be redrawn, or a sweep continued elsewhere, from the small files.
pub fn label_points(sweep: &Sweep, out: &Path) -> anyhow::Result<Vec<LabelledPoint>> {
    let mut natural = NaturalFrequencies(Vec::new());
    let mut points = Vec::new();
    for p in &sweep.points {
        if !crate::sweep::is_finished(out, p) {
            continue;
        }
        let dir = crate::sweep::point_dir(out, p);
        let kept = dir.join(LABELS_FILE);
        let (labels, summary) = match dir.join("timeseries.csv").exists() || !kept.exists() {
            true => {
                let (series, summary) = super::load_run(&dir, f64::INFINITY)?;
                let number = |k: &str| summary[k].as_f64().unwrap_or(f64::NAN);
                let natural_hz = natural.of(&p.case)?;
                let mut labels = label_run(number("mean_velocity"), number("frequency_hz"), &series, natural_hz);
                labels.end = Some(end_of(&series, &summary, &p.case, natural_hz));
                let json = serde_json::to_string(&labels).expect("labels serialise");
                crate::io::write_atomic(&kept, json.as_bytes())
                    .with_context(|| format!("writing {}", kept.display()))?;
                (labels, summary)
            }
            false => (super::read_json(&kept)?, super::read_json(&dir.join("summary.json"))?),
        };
        points.push(LabelledPoint {
            id: p.id.clone(),
            values: p.values.clone(),
            summary,
            labels,
        });
    }
    let header: Vec<&str> = std::iter::once("id")
        .chain(sweep.parameters.iter().map(|p| p.key.as_str()))
        .chain(LABEL_COLUMNS)
        .chain(METRIC_NAMES)
        .collect();
    let mut csv = header.join(",") + "\n";
    for p in &points {
        csv.push_str(&p.id);
        for v in &p.values {
            write!(csv, ",{v}").expect("writing to a string");
        }
        let field = |k: &str| match &p.summary[k] {
            serde_json::Value::Null => String::new(),
            serde_json::Value::String(s) => s.clone(),
            v => v.to_string(),
        };
        let optional = |v: Option<String>| v.unwrap_or_default();
        let number = |v: &serde_json::Value| v.as_f64().unwrap_or(f64::NAN);
        let halves = &p.summary["mean_velocity_halves"];
        let rise = window_rise(
            [number(&halves[0]), number(&halves[1])],
            number(&p.summary["mean_velocity"]),
        );
        let l = &p.labels;
        let end = |f: fn(&EndReport) -> Option<f64>| optional(l.end.as_ref().and_then(f).map(|v| v.to_string()));
        let row = [
            field("mean_velocity"),
            field("frequency_hz"),
            l.frequency_over_f1.to_string(),
            field("period_over_t1"),
            optional(l.mode.map(|m| m.to_string())),
            l.swims.to_string(),
            field("quasi_steady"),
            optional(rise.map(|r| r.to_string())),
            optional(l.takeover_s.map(|t| t.to_string())),
            field("stop_reason"),
            field("stopped_at_s"),
            optional(l.end.map(|e| e.state.name().to_string())),
            end(|e| e.trend_per_s),
            end(|e| e.projected_drift),
            end(|e| e.settles_at_s),
            field("linear_growth_rate_per_s"),
            end(|e| e.growth_wait_s),
            end(|e| e.second_frequency_hz),
            end(|e| e.frequency_ratio),
            field("wake_particles"),
            field("cpu_time_s"),
        ];
        for f in row.into_iter().chain(METRIC_NAMES.map(field)) {
            write!(csv, ",{f}").expect("writing to a string");
        }
        csv.push('\n');
    }
    let path = out.join("labels.csv");
    crate::io::write_atomic(&path, csv.as_bytes()).with_context(|| format!("writing {}", path.display()))?;
    Ok(points)
}

/// Whether a point's marker is filled: it reached its terminal state ([`crate::analysis::terminal::EndState::is_terminal`]), or, labelled
/// before the end was classified, its summary's window was quasi-steady.
fn settled(p: &LabelledPoint) -> bool {
    match &p.labels.end {
        Some(end) => end.state.is_terminal(),
        None => p.summary["quasi_steady"].as_bool() == Some(true),
    }
}

/// How the run of a finished point ended ([`classify_end`]), from its time series (`series`, as written:
/// every `output.timeseries_every` steps), its summary and its case.
fn end_of(series: &SampledRun, summary: &serde_json::Value, case: &Case, natural_hz: &[f64]) -> EndReport {
    let window_steps = summary["window_steps"]
        .as_u64()
        .unwrap_or(case.analysis.window_steps as u64) as usize;
    let context = EndContext {
        stop_reason: summary["stop_reason"].as_str().unwrap_or("duration"),
        window: window_steps / case.output.timeseries_every.max(1),
        tolerance: case.numerics.steady_tolerance,
        linear_growth: summary["linear_growth_rate_per_s"].as_f64(),
        rest_tail: case.numerics.rest_tolerance * case.structure.length,
        length: case.structure.length,
        natural_hz,
    };
    classify_end(&series.v_par, &series.tail_lateral, series.dt, series.end_s(), &context)
}

/// Replaces the chart's curves by those of the swimming points of each group, broken at the points that do not
/// swim (a segment per run of swimmers, the legend entry on the first), and fits the y range to them and 0.
fn swimmers_only(
    chart: &mut crate::plot::LineChart,
    groups: &[(f64, (u8, u8, u8))],
    curves: &SweepCurves,
    points: &[LabelledPoint],
) {
    let labels: Vec<String> = chart.series.iter().map(|s| s.label.clone()).collect();
    chart.series.clear();
    let (mut lo, mut hi) = (0.0f64, 0.0f64);
    for (k, (g, colour)) in groups.iter().enumerate() {
        let mut members: Vec<&LabelledPoint> = points
            .iter()
            .filter(|p| p.values.get(1).copied().unwrap_or(0.0).to_bits() == g.to_bits())
            .collect();
        members.sort_by(|a, b| a.values[0].total_cmp(&b.values[0]));
        let mut label = labels.get(k).cloned().unwrap_or_default();
        for run in members.split(|p| !p.labels.swims) {
            let pts: Vec<(f64, f64)> = run
                .iter()
                .filter_map(|p| Some((p.values[0] * curves.x_scale, p.summary[curves.y_column].as_f64()?)))
                .collect();
            if pts.is_empty() {
                continue;
            }
            for &(_, y) in &pts {
                (lo, hi) = (lo.min(y), hi.max(y));
            }
            chart
                .series
                .push(crate::plot::Series::new(std::mem::take(&mut label), *colour, pts));
        }
        if !label.is_empty() {
            // A group none of whose points swims keeps its legend entry.
            chart.series.push(crate::plot::Series::new(label, *colour, Vec::new()));
        }
    }
    let span = (hi - lo).max(1e-12);
    chart.y_range = (lo - 0.08 * span, hi + 0.08 * span);
}

/// The marker of a mode: a disc for mode 1, a triangle for 2, a square for 3 and above, a cross for a point
/// that does not swim.
fn marker_shape(labels: &RunLabels) -> MarkerShape {
    match (labels.swims, labels.mode) {
        (false, _) | (_, None) => MarkerShape::Cross,
        (true, Some(1)) => MarkerShape::Circle,
        (true, Some(2)) => MarkerShape::Triangle,
        (true, Some(_)) => MarkerShape::Square,
    }
}

/// The legend of [`marker_shape`]'s markers.
fn mode_legend() -> Vec<(String, MarkerShape)> {
    vec![
        ("mode 1".into(), MarkerShape::Circle),
        ("mode 2".into(), MarkerShape::Triangle),
        ("mode 3+".into(), MarkerShape::Square),
        (format!("V-bar <= {SWIMMING_SPEED} m/s"), MarkerShape::Cross),
    ]
}

/// Draws the labelled points of the sweep in `out` in the (Sw, Re) plane ([`re_sw_chart`], with Gazzola et
/// al.'s two laws fitted to them) into `stem.{png,svg}`, each marker's shape its mode ([`marker_shape`]), its
/// colour its group's, filled when the point reached its terminal state ([`settled`]). `Ok(None)` when no point has both numbers.
pub fn plot_labelled_re_sw(
    out: &Path,
    stem: &Path,
    title: &str,
    points: &[LabelledPoint],
) -> anyhow::Result<Option<Vec<PathBuf>>> {
    let plane = |p: &LabelledPoint| {
        let (sw, re) = (p.summary["swimming_number"].as_f64()?, p.summary["reynolds"].as_f64()?);
        (sw > 0.0 && re > 0.0).then(|| (sw.log10(), re.log10()))
    };
    if !points.iter().any(|p| plane(p).is_some()) {
        return Ok(None);
    }
    let (mut chart, groups) = re_sw_chart(out, title)?;
    chart.markers.clear();
    for p in points {
        let Some(at) = plane(p) else { continue };
        let group = p.values.get(1).copied().unwrap_or(0.0);
        let k = groups.iter().position(|(g, _)| g.to_bits() == group.to_bits());
        chart.markers.push(Marker {
            at,
            shape: marker_shape(&p.labels),
            color: k.map_or((0, 0, 0), |k| groups[k].1),
            filled: settled(p),
            size: 5,
        });
    }
    chart.marker_legend = mode_legend();
    chart.write_png_and_svg(stem)?;
    Ok(Some(vec![stem.with_extension("png"), stem.with_extension("svg")]))
}

/// Draws `curves` of the sweep in `out` into `stem.{png,svg}` ([`labelled_chart`]), with the finished points
/// of the sweep directory `beside` (another sweep of the same figure: the 60 s sweep under a terminal one)
/// drawn faintly under them ([`add_beside`]).
pub fn plot_labelled(
    out: &Path,
    stem: &Path,
    title: &str,
    curves: &SweepCurves,
    points: &[LabelledPoint],
    gait_only: bool,
    beside: Option<&Path>,
) -> anyhow::Result<Vec<PathBuf>> {
    let mut chart = labelled_chart(out, title, curves, points, gait_only)?;
    if let Some(dir) = beside {
        add_beside(&mut chart, dir, curves)?;
    }
    chart.write_png_and_svg(stem)?;
    Ok(vec![stem.with_extension("png"), stem.with_extension("svg")])
}

/// How far a faint colour is mixed towards white (0: the colour, 1: white).
const FAINT: f64 = 0.65;

/// Adds the curves of the sweep directory `dir` ([`sweep_curves_chart`] of its results.csv) to `chart`,
/// under its own and in the same colours mixed towards white ([`FAINT`]), thin, with one legend entry that
/// names the directory; the axes stay the chart's. Nothing where its results.csv has no column of the curves'
/// quantity (a sweep of before the energetics, under a cost-of-transport chart).
fn add_beside(chart: &mut crate::plot::LineChart, dir: &Path, curves: &SweepCurves) -> anyhow::Result<()> {
    let table = dir.join("results.csv");
    let text = std::fs::read_to_string(&table).with_context(|| format!("--beside: reading {}", table.display()))?;
    if !text
        .lines()
        .next()
        .is_some_and(|h| h.split(',').any(|c| c == curves.y_column))
    {
        return Ok(());
    }
    let (faint, _) = sweep_curves_chart(dir, "", curves).with_context(|| format!("--beside {}", dir.display()))?;
    let name = dir
        .file_name()
        .map_or_else(|| dir.display().to_string(), |n| n.to_string_lossy().into_owned());
    let light = |c: u8| (c as f64 + FAINT * (255.0 - c as f64)).round() as u8;
    for (i, mut series) in faint.series.into_iter().enumerate() {
        series.color = (light(series.color.0), light(series.color.1), light(series.color.2));
        series.label = if i == 0 {
            format!("faint: {name}")
        } else {
            String::new()
        };
        series.width = 1;
        series.z = -1;
        chart.series.push(series);
    }
    Ok(())
}

/// The height of a row of crosses below the zero line, as a fraction of the chart's top (its y above zero).
const CROSS_ROW: f64 = 0.03;

/// The chart of `curves` of the sweep in `out` with a marker per labelled point: its shape the mode
/// ([`marker_shape`]), its colour its curve's, filled when the point reached its terminal state ([`settled`]).
///
/// `gait_only`: the y value belongs to a swimming gait (the period of Fig. 7), so it is drawn for the points
/// that swim only, as curves broken where a point does not; those are crosses below the x axis, a row per
/// curve (the first curve's nearest), so that one curve's crosses do not hide another's (the dominant
/// frequency of a body that does not swim can be that of its drift, T/T1 = 44 at one Fig. 6a point).
fn labelled_chart(
    out: &Path,
    title: &str,
    curves: &SweepCurves,
    points: &[LabelledPoint],
    gait_only: bool,
) -> anyhow::Result<crate::plot::LineChart> {
    let (mut chart, groups) = sweep_curves_chart(out, title, curves)?;
    if gait_only {
        swimmers_only(&mut chart, &groups, curves, points);
    }
    // Room above the data for the legend (six rows in the upper right), which would otherwise hide a peak.
    chart.y_range.1 += 0.4 * (chart.y_range.1 - chart.y_range.0);
    let row = CROSS_ROW * chart.y_range.1;
    if gait_only {
        chart.y_range.0 = chart.y_range.0.min(-(groups.len() as f64 + 0.5) * row);
    }
    for p in points {
        let swims = p.labels.swims;
        let group = p.values.get(1).copied().unwrap_or(0.0);
        let k = groups.iter().position(|(g, _)| g.to_bits() == group.to_bits());
        let y = match p.summary[curves.y_column].as_f64() {
            Some(_) if gait_only && !swims => -(k.unwrap_or(0) as f64 + 1.0) * row,
            Some(y) => y,
            None => f64::NAN,
        };
        chart.markers.push(Marker {
            at: (p.values[0] * curves.x_scale, y),
            shape: marker_shape(&p.labels),
            color: k.map_or((0, 0, 0), |k| groups[k].1),
            filled: settled(p),
            size: 5,
        });
    }
    chart.marker_legend = mode_legend();
    chart.labels.push(crate::plot::Label {
        at: (
            chart.x_range.0 + 0.2 * (chart.x_range.1 - chart.x_range.0),
            chart.y_range.1 - 0.04 * (chart.y_range.1 - chart.y_range.0),
        ),
        text: "hollow: not at its terminal state".into(),
        size: 18,
        color: (90, 90, 90),
    });
    Ok(chart)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::viz::SweepCurves;

    /// A point's files as a run leaves them: a tail moving at `f_hz` (after `switch_s` at `f_late_hz`) and
    /// a summary with the window's statistics.
    fn write_point(dir: &Path, f_hz: f64, f_late_hz: f64, switch_s: f64, v_bar: f64, quasi_steady: bool) {
        std::fs::create_dir_all(dir).unwrap();
        let mut csv = String::from("t_s,v_par_m_s,tail_lateral_m\n");
        for i in 0..3000 {
            let t = i as f64 * 0.01;
            let f = if t < switch_s { f_hz } else { f_late_hz };
            writeln!(csv, "{t},{v_bar},{}", 0.01 * (std::f64::consts::TAU * f * t).sin()).unwrap();
        }
        std::fs::write(dir.join("timeseries.csv"), csv).unwrap();
        let summary = serde_json::json!({
            "mean_velocity": v_bar, "mean_velocity_halves": [0.9 * v_bar, 1.1 * v_bar],
            "frequency_hz": f_late_hz, "period_over_t1": 1.0,
            "quasi_steady": quasi_steady, "stop_reason": "duration", "stopped_at_s": 30.0, "window_steps": 8000,
            "wake_particles": 1000, "cpu_time_s": 1.5,
            "strouhal": 0.3 / v_bar, "cost_of_transport_j_per_kg_m": null,
        });
        std::fs::write(dir.join("summary.json"), summary.to_string()).unwrap();
    }

    /// Three finished points (mode 1, mode 2 after a switch at 15 s, at rest) and one unfinished: labels.csv
    /// has a row per finished point with the labels computed from the case's own natural frequencies, and the
    /// picture's legend names the markers.
    #[test]
    fn finished_points_are_labelled_and_drawn_with_their_modes() {
        let out = std::env::temp_dir().join(format!("swimfsi-swept-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&out);
        let text = "[sweep]\n[[sweep.parameter]]\nkey = \"actuation.feedback.delay_over_t1\"\n\
                    values = [0.5, 1.0, 1.5, 2.0]\n[case]\nactuation.kind = \"feedback\"\n";
        let sweep = Sweep::from_toml_str(text, "test sweep", None).unwrap();
        let natural = fluid_loaded_frequencies(&sweep.points[0].case).unwrap();
        let (f1, f2) = (natural[0], natural[1]);
        let dir = |i: usize| out.join("points").join(&sweep.points[i].id);
        write_point(&dir(0), f1, f1, f64::INFINITY, 0.2, true);
        write_point(&dir(1), f1, f2, 15.0, 1.3, false);
        write_point(&dir(2), f1, f1, f64::INFINITY, 0.001, true);
        let points = label_points(&sweep, &out).unwrap();
        assert_eq!(points.len(), 3);
        let rows: Vec<Vec<String>> = std::fs::read_to_string(out.join("labels.csv"))
            .unwrap()
            .lines()
            .map(|l| l.split(',').map(str::to_string).collect())
            .collect();
        assert_eq!(rows.len(), 4);
        let col = |name: &str| rows[0].iter().position(|h| h == name).unwrap();
        let (mode, swims, takeover) = (col("mode"), col("swims"), col("takeover_s"));
        assert_eq!(rows[1][col("id")], sweep.points[0].id);
        assert_eq!((rows[1][mode].as_str(), rows[1][swims].as_str()), ("1", "true"));
        assert_eq!((rows[2][mode].as_str(), rows[2][swims].as_str()), ("2", "true"));
        let at: f64 = rows[2][takeover].parse().unwrap();
        assert!(
            (at - 15.0).abs() <= 0.5 * crate::analysis::labels::TAKEOVER_WINDOW_S,
            "{at}"
        );
        assert_eq!((rows[3][mode].as_str(), rows[3][swims].as_str()), ("1", "false"));
        // Two 10 s windows (8,000 steps a window, a row every 8): every point's last two windows pass the
        // rule's own tests (the one that changed mode at 15 s beats at F2 in most of the window before), so
        // each is quasi-steady though the duration ended it.
        let end = col("end_state");
        let ends: Vec<&str> = rows[1..].iter().map(|r| r[end].as_str()).collect();
        assert_eq!(ends, ["quasi-steady"; 3]);
        assert!(rows[1][takeover].is_empty() && rows[3][takeover].is_empty());
        let ratio: f64 = rows[2][col("frequency_over_f1")].parse().unwrap();
        assert!((ratio - f2 / f1).abs() < 1e-12);
        for row in &rows[1..] {
            let rise: f64 = row[col("window_rise")].parse().unwrap();
            assert!((rise - 0.2).abs() < 1e-12, "{rise}");
        }
        // The swimming metrics follow the labels, each as its summary has it, empty where null or absent.
        assert_eq!(rows[0][rows[0].len() - METRIC_NAMES.len()..], METRIC_NAMES);
        assert_eq!(
            rows[0][col("id") + 2..col("id") + 2 + LABEL_COLUMNS.len()],
            LABEL_COLUMNS
        );
        assert_eq!(rows[2][col("strouhal")], (0.3f64 / 1.3).to_string());
        assert!(rows[2][col("cost_of_transport_j_per_kg_m")].is_empty() && rows[2][col("reynolds")].is_empty());

        // A point kept without its time series, as a committed result is, keeps its labels from labels.json.
        let csv = std::fs::read(out.join("labels.csv")).unwrap();
        std::fs::remove_file(dir(1).join("timeseries.csv")).unwrap();
        let again = label_points(&sweep, &out).unwrap();
        assert_eq!(again[1].labels, points[1].labels);
        assert_eq!(std::fs::read(out.join("labels.csv")).unwrap(), csv);
        std::fs::remove_file(dir(1).join("labels.json")).unwrap();
        assert!(label_points(&sweep, &out).is_err());
        write_point(&dir(1), f1, f2, 15.0, 1.3, false);

        let mut results = String::from("index,id,actuation.feedback.delay_over_t1,status,mean_velocity\n");
        for (i, p) in sweep.points.iter().enumerate() {
            let (status, v) = if i < 3 {
                ("finished", [0.2, 1.3, 0.001][i].to_string())
            } else {
                ("failed", String::new())
            };
            writeln!(results, "{i},{},{},{status},{v}", p.id, p.values[0]).unwrap();
        }
        std::fs::write(out.join("results.csv"), results).unwrap();
        let curves = SweepCurves {
            y_column: "mean_velocity",
            y_label: "V-bar (m/s)",
            x_label: Some("tau / T1"),
            x_scale: 1.0,
        };
        let files = plot_labelled(&out, &out.join("fig"), "test", &curves, &points, false, None).unwrap();
        let svg = std::fs::read_to_string(&files[1]).unwrap();
        for text in ["mode 1", "mode 2", "mode 3+", "hollow: not at its terminal state"] {
            assert!(svg.contains(text), "{text}");
        }
        assert!(std::fs::read(&files[0]).unwrap().starts_with(b"\x89PNG"));

        // Another sweep's curves beside (here the same sweep's): under the chart's own, in their colours mixed
        // FAINT of the way to white, with one legend entry; nothing where its table lacks the quantity.
        let mut chart = labelled_chart(&out, "test", &curves, &points, false).unwrap();
        let own = chart.series.clone();
        add_beside(&mut chart, &out, &curves).unwrap();
        assert_eq!(chart.series.len(), 2 * own.len());
        for (faint, series) in chart.series[own.len()..].iter().zip(&own) {
            assert_eq!(faint.points, series.points);
            assert!(faint.z < series.z);
            let light = |c: u8| (c as f64 + FAINT * (255.0 - c as f64)).round() as u8;
            assert_eq!(faint.color.0, light(series.color.0));
        }
        let name = out.file_name().unwrap().to_string_lossy();
        assert_eq!(chart.series[own.len()].label, format!("faint: {name}"));
        let other = SweepCurves {
            y_column: "strouhal",
            ..curves
        };
        let mut chart = labelled_chart(&out, "test", &curves, &points, false).unwrap();
        add_beside(&mut chart, &out, &other).unwrap();
        assert_eq!(chart.series.len(), own.len());

        // No summary has a Reynolds and a swimming number: no (Sw, Re) picture. With them (the swimmers' Sw
        // from their V-bar), the points are drawn with the mode markers beside the two laws.
        assert!(
            plot_labelled_re_sw(&out, &out.join("re_sw"), "test", &points)
                .unwrap()
                .is_none()
        );
        let mut plane = points.clone();
        let mut results = String::from("index,id,actuation.feedback.delay_over_t1,status,reynolds,swimming_number\n");
        for (i, p) in plane.iter_mut().enumerate() {
            let v = p.summary["mean_velocity"].as_f64().unwrap();
            let (re, sw) = (v * 1e6, 1e7 * v.powf(0.75));
            p.summary["reynolds"] = serde_json::json!(re);
            p.summary["swimming_number"] = serde_json::json!(sw);
            writeln!(results, "{i},{},{},finished,{re},{sw}", p.id, p.values[0]).unwrap();
        }
        std::fs::write(out.join("results.csv"), results).unwrap();
        let files = plot_labelled_re_sw(&out, &out.join("re_sw"), "test", &plane)
            .unwrap()
            .expect("a (Sw, Re) picture");
        let svg = std::fs::read_to_string(&files[1]).unwrap();
        for text in ["mode 1", "mode 2", "laminar: Re = ", "turbulent: Re = ", "log10 Sw"] {
            assert!(svg.contains(text), "{text}");
        }
        // Re = 1e6 V, Sw = 1e7 V^(3/4): Re = 1e6 (Sw / 1e7)^(4/3) = 1e6 / 1e7^(4/3) Sw^(4/3) exactly.
        let laminar = 1e6 / 1e7f64.powf(4.0 / 3.0);
        assert!(
            svg.contains(&format!("laminar: Re = {laminar:.3e} Sw^(4/3)")),
            "{laminar:.3e}"
        );

        // A period belongs to a gait: the point that does not swim, given a drift's period, leaves the curves
        // and the y range alone.
        let mut points = points;
        points[2].summary["period_over_t1"] = serde_json::json!(44.0);
        let period = SweepCurves {
            y_column: "period_over_t1",
            y_label: "T / T1",
            x_label: None,
            x_scale: 1.0,
        };
        let mut chart = crate::plot::LineChart::new("t", "x", "y", (0.0, 3.0), (0.0, 50.0));
        chart
            .series
            .push(crate::plot::Series::new("curve", (0, 0, 0), vec![(1.5, 44.0)]));
        chart
            .series
            .push(crate::plot::Series::new("no point", (9, 9, 9), Vec::new()));
        swimmers_only(&mut chart, &[(0.0, (0, 0, 0)), (1.0, (9, 9, 9))], &period, &points);
        let drawn: Vec<(f64, f64)> = chart.series.iter().flat_map(|c| c.points.clone()).collect();
        assert_eq!(drawn, vec![(points[0].values[0], 1.0), (points[1].values[0], 1.0)]);
        assert_eq!(chart.series[0].label, "curve");
        // A group without a swimming point (here without any point) keeps its legend entry.
        let last = chart.series.last().unwrap();
        assert_eq!((last.label.as_str(), last.points.len()), ("no point", 0));
        assert!(chart.y_range.1 < 2.0, "{:?}", chart.y_range);
        std::fs::remove_dir_all(&out).unwrap();
    }

    /// In a chart of a gait's period, the points that do not swim are crosses in a row per curve below the
    /// zero line, inside the y range: the first curve's at one row, the second's at two.
    #[test]
    fn the_crosses_of_each_curve_have_their_own_row() {
        let out = std::env::temp_dir().join(format!("swimfsi-swept-rows-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&out);
        let text = "[sweep]\n[[sweep.parameter]]\nkey = \"actuation.feedback.delay_over_t1\"\n\
                    values = [0.5, 1.0]\n[[sweep.parameter]]\nkey = \"structure.damping\"\n\
                    values = [0.005, 0.01]\n[case]\nactuation.kind = \"feedback\"\n";
        let sweep = Sweep::from_toml_str(text, "test sweep", None).unwrap();
        let f1 = fluid_loaded_frequencies(&sweep.points[0].case).unwrap()[0];
        // (delay index, damping index): (0, 0) and (1, 1) swim, (1, 0) and (0, 1) do not.
        let mut results =
            String::from("index,id,actuation.feedback.delay_over_t1,structure.damping,status,period_over_t1\n");
        for (i, p) in sweep.points.iter().enumerate() {
            let v_bar = if i == 0 || i == 3 { 0.3 } else { 0.001 };
            write_point(&out.join("points").join(&p.id), f1, f1, f64::INFINITY, v_bar, true);
            writeln!(results, "{i},{},{},{},finished,1.0", p.id, p.values[0], p.values[1]).unwrap();
        }
        std::fs::write(out.join("results.csv"), results).unwrap();
        let points = label_points(&sweep, &out).unwrap();
        let period = SweepCurves {
            y_column: "period_over_t1",
            y_label: "T / T1",
            x_label: None,
            x_scale: 1.0,
        };
        let chart = labelled_chart(&out, "t", &period, &points, true).unwrap();
        std::fs::remove_dir_all(&out).unwrap();
        let row = CROSS_ROW * chart.y_range.1;
        let crosses: Vec<&Marker> = chart.markers.iter().filter(|m| m.shape == MarkerShape::Cross).collect();
        assert_eq!(crosses.len(), 2);
        // The cross at each delay is the one damping's that does not swim there.
        let y_of = |damping: f64| {
            let p = points
                .iter()
                .find(|p| p.values[1] == damping && !p.labels.swims)
                .unwrap();
            let m = crosses.iter().find(|m| m.at.0 == p.values[0] * period.x_scale).unwrap();
            m.at.1
        };
        let (first, second) = (y_of(0.005), y_of(0.01));
        assert!((first + row).abs() < 1e-12 * row, "{first} {row}");
        assert!((second + 2.0 * row).abs() < 1e-12 * row, "{second} {row}");
        assert!(chart.y_range.0 < second, "{:?}", chart.y_range);
    }
}
