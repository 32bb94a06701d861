//! The stability chart of the reduced delayed oscillator (the paper's Fig. 8, computed by
//! [`crate::delay::chart`]) as files: `swimfsi stability` and `swimfsi reproduce fig8`.
//!
//! Files written by [`write_stability_chart`] (each atomically):
//! - `stability.csv`: [`Chart::csv`], header `eta_delta,tau_over_t1,b_crit_pos,b_crit_neg`; eta_delta in
//!   s^-1, tau_over_t1 dimensionless, b_crit_pos / b_crit_neg in s^-2, an empty field where there is none
//!   (the small-b side is unstable, or no loss of stability within |b| <= b_limit); one row per eta*delta
//!   and grid delay.
//! - `chart.json`: [`Chart::json`], parameters, method and resolution, the same values, the cross-check and
//!   the wall time.
//! - `chart.png`, `chart.svg`: [`stability_chart`].
//! - `grid.csv` (only with `b_grid > 0`): [`Chart::grid_csv`], spectral radius and growth rate of the dense
//!   one-step map on the (tau/T1, b) grid, columns eta_delta, tau_over_t1, b (s^-2), spectral_radius,
//!   growth_rate (s^-1).

use super::VizError;
use crate::delay::chart::{Chart, Curve};
use crate::io::write_atomic;
use crate::plot::{Fill, Label, LineChart, Series};
use std::path::Path;

/// Writes stability.csv, chart.json, chart.png and chart.svg (and grid.csv with a growth grid) into `dir`
/// (created if missing).
pub fn write_stability_chart(chart: &Chart, dir: &Path) -> Result<(), VizError> {
    write_atomic(&dir.join("stability.csv"), chart.csv().as_bytes())?;
    let text = serde_json::to_string_pretty(&chart.json()).unwrap_or_default();
    write_atomic(&dir.join("chart.json"), text.as_bytes())?;
    if let Some(g) = chart.grid_csv() {
        write_atomic(&dir.join("grid.csv"), g.as_bytes())?;
    }
    stability_chart(chart).write_png_and_svg(&dir.join("chart"))?;
    Ok(())
}

/// The Fig. 8 style picture of `chart`: the marginal curves per eta*delta on the fine delay grid, stable
/// bands shaded, regions labelled S (stable) and U (unstable).
pub fn stability_chart(chart: &Chart) -> LineChart {
    let spec = &chart.spec;
    let d = spec.delta;
    let ymax = 1.25 * d;
    let mut ch = LineChart::new(
        format!("Stability of y'' + ηδ y' + δ y = b y(t − τ),  δ = {} s⁻²", spec.delta),
        "delay τ/T₁ (–),  T₁ = 2π/√δ",
        "feedback gain b (s⁻²)",
        (0.0, spec.tau_max),
        (-ymax, ymax),
    );
    ch.hlines.push((0.0, (90, 90, 90)));
    let palette = [
        (31, 119, 180),
        (44, 160, 44),
        (196, 160, 90),
        (255, 127, 14),
        (148, 103, 189),
        (214, 39, 40),
    ];
    // Widest stable region first, so that narrower ones stay visible on top.
    let mut order: Vec<usize> = (0..chart.fine.len()).collect();
    order.sort_by(|&i, &j| chart.fine[j].eta_delta.total_cmp(&chart.fine[i].eta_delta));
    for &i in &order {
        let cv = &chart.fine[i];
        let color = palette[i % palette.len()];
        for run in stable_runs(cv) {
            let mut poly: Vec<(f64, f64)> = run
                .iter()
                .map(|&k| (cv.tau_over_t1[k], cv.b_crit_pos[k].unwrap_or(0.0)))
                .collect();
            poly.extend(
                run.iter()
                    .rev()
                    .map(|&k| (cv.tau_over_t1[k], cv.b_crit_neg[k].unwrap_or(0.0))),
            );
            ch.fills.push(Fill {
                color,
                opacity: 0.10,
                polygon: poly,
            });
        }
    }
    for (i, cv) in chart.fine.iter().enumerate() {
        let color = palette[i % palette.len()];
        // Least damped (innermost) curves on top.
        let z = order.iter().position(|&j| j == i).unwrap_or(0) as i32;
        let pts = |v: &Vec<Option<f64>>| -> Vec<(f64, f64)> {
            cv.tau_over_t1
                .iter()
                .zip(v)
                .map(|(&x, b)| (x, b.unwrap_or(f64::NAN)))
                .collect()
        };
        let mut pos = Series::new(format!("ηδ = {} s⁻¹", cv.eta_delta), color, pts(&cv.b_crit_pos));
        pos.width = 3;
        pos.z = z;
        let mut neg = Series::new("", color, pts(&cv.b_crit_neg));
        neg.width = 3;
        neg.z = z;
        ch.series.push(pos);
        ch.series.push(neg);
    }
    if spec.tau_max >= 0.4 {
        ch.labels.push(Label {
            // Centred so that the text (about a sixth of the width) starts just right of the y axis.
            at: (0.12 * spec.tau_max, d + 0.08 * d),
            text: "b = δ (static divergence)".into(),
            size: 18,
            color: (60, 60, 60),
        });
    }
    add_region_labels(chart, &mut ch, ymax);
    ch
}

/// "S" inside the stable band of the least damped curve, "U" beyond the most damped one, in every half
/// period of the delay.
fn add_region_labels(chart: &Chart, ch: &mut LineChart, ymax: f64) {
    let spec = &chart.spec;
    let lo = chart.fine.iter().min_by(|a, b| a.eta_delta.total_cmp(&b.eta_delta));
    let hi = chart.fine.iter().max_by(|a, b| a.eta_delta.total_cmp(&b.eta_delta));
    let (Some(lo), Some(hi)) = (lo, hi) else { return };
    let at = |cv: &Curve, x: f64| -> (Option<f64>, Option<f64>) {
        let k = cv
            .tau_over_t1
            .iter()
            .enumerate()
            .min_by(|a, b| (a.1 - x).abs().total_cmp(&(b.1 - x).abs()))
            .map_or(0, |p| p.0);
        (cv.b_crit_pos[k], cv.b_crit_neg[k])
    };
    let mut k = 0;
    loop {
        let x = 0.5 * k as f64 + 0.25;
        if x > spec.tau_max - 0.05 {
            break;
        }
        let (lp, ln) = at(lo, x);
        let (hp, hn) = at(hi, x);
        let label = |text: &str, y: f64| Label {
            at: (x, y),
            text: text.into(),
            size: 34,
            color: if text == "S" { (20, 90, 20) } else { (160, 20, 20) },
        };
        // S where the least damped system is stable: halfway into its band.
        let s = match (lp, ln) {
            (Some(p), _) => Some(0.5 * p),
            (None, Some(n)) => Some(0.5 * n),
            _ => None,
        };
        if let Some(y) = s {
            ch.labels.push(label("S", y));
        }
        // U beyond the most damped system's band on both sides, when it fits in the picture.
        for b in [hp, hn].into_iter().flatten() {
            let y = b + b.signum() * 0.2 * spec.delta;
            if y.abs() < 0.92 * ymax {
                ch.labels.push(label("U", y));
            }
        }
        k += 1;
    }
}

/// Index runs where a stable band exists (at least one side has a critical b).
fn stable_runs(cv: &Curve) -> Vec<Vec<usize>> {
    let mut runs = Vec::new();
    let mut cur = Vec::new();
    for k in 0..cv.tau_over_t1.len() {
        if cv.b_crit_pos[k].is_some() || cv.b_crit_neg[k].is_some() {
            cur.push(k);
        } else if !cur.is_empty() {
            runs.push(std::mem::take(&mut cur));
        }
    }
    if !cur.is_empty() {
        runs.push(cur);
    }
    runs
}
