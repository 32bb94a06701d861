//! `swimfsi reproduce sensitivity`: are the Fig. 6a landmarks resolved? The paper's resolution (20 elements,
//! dt = 1.25 ms) against a body of 40 elements and a time step of 0.625 ms, at the delays the paper names
//! and the Fig. 2 delay (presets `sensitivity*.toml`, eta = 0.005 s, chi = 7.5, run as the Fig. 6a points
//! are). Writes each sweep into DIR/base, DIR/elements, DIR/dt (with its labels.csv) and the table of
//! V-bar, frequency and mode of every delay under the three resolutions into DIR/sensitivity.csv and .md.

use super::swept::{LabelledPoint, label_points};
use crate::sweep::Sweep;
use anyhow::Context;
use std::fmt::Write as _;
use std::path::Path;

/// The three resolutions: name (the sub-directory), what differs, preset.
const VARIANTS: [(&str, &str, &str); 3] = [
    (
        "base",
        "20 elements, dt = 1.25 ms",
        include_str!("presets/sensitivity.toml"),
    ),
    (
        "elements",
        "40 elements",
        include_str!("presets/sensitivity_elements.toml"),
    ),
    ("dt", "dt = 0.625 ms", include_str!("presets/sensitivity_dt.toml")),
];

/// `quick`: 8 s runs with windows an eighth as long (two of them fit, as the stopping rule needs), a check of the pipeline, not of the resolution.
fn variant_text(preset: &str, quick: bool) -> anyhow::Result<String> {
    if !quick {
        return Ok(preset.to_string());
    }
    let mut text = String::new();
    for line in preset.lines() {
        let line = match line.split_once(" = ") {
            Some(("numerics.duration", _)) => "numerics.duration = 8.0".to_string(),
            Some(("analysis.window_steps", n)) => {
                let n: usize = n.trim().parse().context("a sensitivity preset's window_steps")?;
                format!("analysis.window_steps = {}", n / 8)
            }
            _ => line.to_string(),
        };
        text.push_str(&line);
        text.push('\n');
    }
    Ok(text)
}

/// Runs the three sweeps into `out` and writes the table; returns it as text.
pub(super) fn sensitivity(
    out: &Path,
    quick: bool,
    jobs: usize,
    finished_only: bool,
    watch: &super::Watch,
) -> anyhow::Result<String> {
    let mut labelled: Vec<(Sweep, Vec<LabelledPoint>)> = Vec::new();
    let mut failed = 0;
    for (name, _, preset) in VARIANTS {
        let sweep = Sweep::from_toml_str(
            &variant_text(preset, quick)?,
            &format!("sensitivity preset {name}"),
            None,
        )?;
        let dir = out.join(name);
        let figure = super::Figure::Sensitivity;
        if finished_only && !dir.join("points").is_dir() {
            // A resolution not yet started: its column says "not finished".
            labelled.push((sweep, Vec::new()));
            continue;
        }
        failed += super::run_or_draw(figure, &sweep, &dir, jobs, finished_only, watch)?;
        let points = label_points(&sweep, &dir)?;
        labelled.push((sweep, points));
    }
    let (base, _) = &labelled[0];
    let mut csv = String::from("tau_over_t1");
    let mut md = String::from("| tau/T1 |");
    let mut rule = String::from("|---|");
    for (name, what, _) in VARIANTS {
        write!(
            csv,
            ",{name}_mean_velocity,{name}_frequency_hz,{name}_mode,{name}_quasi_steady"
        )?;
        write!(md, " {what}: V-bar (m/s), f (Hz), mode |")?;
        rule.push_str("---|");
    }
    csv.push('\n');
    md.push('\n');
    md.push_str(&rule);
    md.push('\n');
    for (k, point) in base.points.iter().enumerate() {
        let tau = point.values[0];
        write!(csv, "{tau}")?;
        write!(md, "| {tau:.4} |")?;
        for (sweep, points) in &labelled {
            let found = points.iter().find(|p| p.id == sweep.points[k].id);
            match found {
                Some(p) => {
                    let number = |key: &str| p.summary[key].as_f64().unwrap_or(f64::NAN);
                    let mode = p.labels.mode.map_or(String::new(), |m| m.to_string());
                    let steady = p.summary["quasi_steady"].as_bool().unwrap_or(false);
                    write!(
                        csv,
                        ",{},{},{mode},{steady}",
                        number("mean_velocity"),
                        number("frequency_hz")
                    )?;
                    write!(
                        md,
                        " {:.4}, {:.3}, {}{} |",
                        number("mean_velocity"),
                        number("frequency_hz"),
                        if mode.is_empty() { "-" } else { &mode },
                        if steady { "" } else { " (not quasi-steady)" }
                    )?;
                }
                None => {
                    csv.push_str(",,,,");
                    md.push_str(" not finished |");
                }
            }
        }
        csv.push('\n');
        md.push('\n');
    }
    crate::io::write_atomic(&out.join("sensitivity.csv"), csv.as_bytes())?;
    crate::io::write_atomic(&out.join("sensitivity.md"), md.as_bytes())?;
    match failed {
        0 => Ok(md),
        n => {
            print!("{md}");
            Err(super::failed_points(super::Figure::Sensitivity, out, n))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The three presets differ from the base in exactly the resolution they name, and the quick variant
    /// shortens every one of them the same way.
    #[test]
    fn the_variants_differ_only_in_their_resolution() {
        let cases: Vec<crate::Case> = VARIANTS
            .iter()
            .map(|(name, _, text)| Sweep::from_toml_str(text, name, None).unwrap().points[0].case.clone())
            .collect();
        let (base, elements, dt) = (&cases[0], &cases[1], &cases[2]);
        assert_eq!(elements.structure.elements, 2 * base.structure.elements);
        assert_eq!(dt.numerics.dt, 0.5 * base.numerics.dt);
        assert_eq!(dt.analysis.window_steps, 2 * base.analysis.window_steps);
        let mut undone = elements.clone();
        undone.structure.elements = base.structure.elements;
        assert_eq!(&undone, base);
        let mut undone = dt.clone();
        undone.numerics.dt = base.numerics.dt;
        undone.analysis.window_steps = base.analysis.window_steps;
        // The delay is whole steps of the case's own dt, so it is compared in seconds.
        assert!((undone.actuation.feedback.delay - base.actuation.feedback.delay).abs() < 1e-12);
        undone.actuation.feedback.delay = base.actuation.feedback.delay;
        assert_eq!(&undone, base);
        for (name, _, text) in VARIANTS {
            let quick = Sweep::from_toml_str(&variant_text(text, true).unwrap(), name, None).unwrap();
            let full = Sweep::from_toml_str(text, name, None).unwrap();
            assert_eq!(quick.points.len(), full.points.len());
            assert_eq!(quick.points[0].case.numerics.duration, 8.0);
            assert_eq!(
                quick.points[0].case.analysis.window_steps * 8,
                full.points[0].case.analysis.window_steps
            );
        }
    }
}
