//! The onset chart ([`crate::onset`]) as files: `swimfsi onset`.
//!
//! Files written by [`write_onset`] (each atomically):
//! - `onset.csv`: [`OnsetChart::csv`], one row per (eta, chi, grid delay, mode): eta (s), chi, tau_over_t1
//!   (the grid's), tau_steps and tau_s (the delay rounded to whole steps, as a run rounds it), mode (1-based),
//!   growth_rate_per_s and frequency_hz of the mode's rightmost characteristic root.
//! - `windows.csv`: [`OnsetChart::windows_csv`], per (eta, chi): the tau/T1 intervals where each mode is
//!   unstable (`kind = unstable`) and where it grows fastest of all modes (`kind = leading`).
//! - `onset.json`: what the caller hands in (parameters, model, the case's own point) and the windows.
//! - `plots/growth_eta{eta}_chi{chi}.png` and `.svg` (the dots of the numbers written as `p`, e.g.
//!   `growth_eta0p005_chi7p5.png`): [`growth_chart`] for each (eta, chi).

use super::VizError;
use crate::io::write_atomic;
use crate::onset::{OnsetChart, WindowKind};
use crate::plot::{Fill, Label, LineChart, Series};
use std::path::{Path, PathBuf};

/// The delays where the paper's Fig. 6a has a landmark (tau/T1): the first peak of V-bar, its drop, its
/// third peak and its second drop (§3.3).
pub const PAPER_LANDMARKS: [(f64, &str); 4] = [(0.63, "0.63"), (0.85, "0.85"), (1.15, "1.15"), (1.40, "1.40")];

const PALETTE: [(u8, u8, u8); 6] = [
    (31, 119, 180),
    (214, 39, 40),
    (44, 160, 44),
    (148, 103, 189),
    (255, 127, 14),
    (140, 86, 75),
];

/// Writes onset.csv, windows.csv, onset.json (`json` with the windows added) and the pictures into `dir`;
/// returns the pictures' paths (PNG).
pub fn write_onset(chart: &OnsetChart, mut json: serde_json::Value, dir: &Path) -> Result<Vec<PathBuf>, VizError> {
    write_atomic(&dir.join("onset.csv"), chart.csv().as_bytes())?;
    write_atomic(&dir.join("windows.csv"), chart.windows_csv().as_bytes())?;
    json["windows"] = serde_json::to_value(&chart.windows).unwrap_or_default();
    let text = serde_json::to_string_pretty(&json).unwrap_or_default();
    write_atomic(&dir.join("onset.json"), text.as_bytes())?;
    let plots = dir.join("plots");
    std::fs::create_dir_all(&plots).map_err(|source| VizError::Io {
        path: plots.clone(),
        source,
    })?;
    let mut written = Vec::new();
    for &eta in &chart.spec.damping {
        for &chi in &chart.spec.gain {
            // No dot in the stem: the extension is added after it.
            let stem = plots.join(format!("growth_eta{eta}_chi{chi}").replace('.', "p"));
            if let Some(ch) = growth_chart(chart, eta, chi) {
                ch.write_png_and_svg(&stem)?;
                written.push(stem.with_extension("png"));
            }
        }
    }
    Ok(written)
}

/// Growth rate of each mode's rightmost root against tau/T1 at one (eta, chi); the tau/T1 windows where a
/// mode grows fastest shaded in its colour, the paper's landmarks as vertical lines.
pub fn growth_chart(chart: &OnsetChart, eta: f64, chi: f64) -> Option<LineChart> {
    let spec = &chart.spec;
    let modes = chart.rows.iter().map(|r| r.mode).max()?;
    let curves: Vec<Vec<(f64, f64)>> = (1..=modes).filter_map(|n| chart.curve(eta, chi, n)).collect();
    let (xmin, xmax) = (*spec.tau_over_t1.first()?, *spec.tau_over_t1.last()?);
    let finite = curves.iter().flatten().map(|p| p.1).filter(|g| g.is_finite());
    let top = finite.clone().fold(0.1_f64, f64::max);
    // The picture is about which mode grows: show the positive side whole and the negative down to as much.
    let bottom = finite.fold(0.0_f64, f64::min).max(-1.2 * top);
    let (ylo, yhi) = (bottom - 0.05 * top, 1.1 * top);
    let mut ch = LineChart::new(
        format!("Onset: growth rate of each mode, η = {eta} s, χ = {chi}"),
        "delay τ/T₁ (–)",
        "growth rate Re λ (s⁻¹)",
        (xmin, xmax),
        (ylo, yhi),
    );
    ch.hlines.push((0.0, (90, 90, 90)));
    for w in chart
        .windows
        .iter()
        .filter(|w| w.eta == eta && w.chi == chi && w.kind == WindowKind::Leading)
    {
        let color = PALETTE[(w.mode - 1) % PALETTE.len()];
        ch.fills.push(Fill {
            color,
            opacity: 0.12,
            polygon: vec![
                (w.from_tau_over_t1, ylo),
                (w.to_tau_over_t1, ylo),
                (w.to_tau_over_t1, yhi),
                (w.from_tau_over_t1, yhi),
            ],
        });
    }
    for (x, text) in PAPER_LANDMARKS {
        if x > xmin && x < xmax {
            let mut line = Series::new("", (120, 120, 120), vec![(x, ylo), (x, yhi)]);
            line.width = 1;
            ch.series.push(line);
            ch.labels.push(Label {
                at: (x, yhi - 0.04 * (yhi - ylo)),
                text: text.into(),
                size: 16,
                color: (80, 80, 80),
            });
        }
    }
    for (n, pts) in curves.into_iter().enumerate() {
        let color = PALETTE[n % PALETTE.len()];
        // Below the picture's floor the curve is clipped rather than drawn off the axis.
        let pts = pts
            .into_iter()
            .map(|(x, g)| (x, if g < ylo { f64::NAN } else { g }))
            .collect();
        let mut s = Series::new(format!("mode {}", n + 1), color, pts);
        s.width = 3;
        s.z = 1;
        ch.series.push(s);
    }
    Some(ch)
}
