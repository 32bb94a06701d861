//! `swimfsi stability`: stability chart of the reduced model y'' + eta*delta*y' + delta*y = b*y(t - tau)
//! (the paper's §3.4, Fig. 8). See [`crate::viz::stability`] for the files and their columns.

use crate::delay::{Chart, ChartSpec};
use crate::viz::write_stability_chart;
use std::path::PathBuf;

/// Flags of `swimfsi stability`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Stiffness-to-inertia ratio delta (s^-2); T1 = 2 pi / sqrt(delta).
    #[arg(long, default_value_t = 45.3, allow_negative_numbers = true)]
    pub delta: f64,
    /// Damping values eta*delta (s^-1), comma separated.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "0,0.1,0.2,0.3",
        allow_negative_numbers = true
    )]
    pub eta_delta: Vec<f64>,
    /// Largest delay tau/T1.
    #[arg(long, default_value_t = 3.0, allow_negative_numbers = true)]
    pub tau_max: f64,
    /// Grid step of tau/T1 in stability.csv.
    #[arg(long, default_value_t = 0.05, allow_negative_numbers = true)]
    pub tau_step: f64,
    /// Semi-discretization order (degree of the delayed-term interpolant); error O(dt^(order+1)).
    #[arg(long, default_value_t = 1)]
    pub sd_order: usize,
    /// Semi-discretization steps per T1.
    #[arg(long, default_value_t = 200)]
    pub sd_steps: usize,
    /// Search range |b| <= b_limit * delta.
    #[arg(long, default_value_t = 10.0, allow_negative_numbers = true)]
    pub b_limit: f64,
    /// Gains of an optional growth-rate grid over b in [-1.25 delta, 1.25 delta], written to grid.csv
    /// (0: none).
    #[arg(long, default_value_t = 0)]
    pub b_grid: usize,
    /// Semi-discretization steps per T1 of the growth-rate grid.
    #[arg(long, default_value_t = 20)]
    pub grid_steps: usize,
    /// Output folder (created if missing).
    #[arg(long)]
    pub out: PathBuf,
}

pub fn run(a: &Args) -> anyhow::Result<()> {
    let spec = ChartSpec {
        delta: a.delta,
        eta_delta: a.eta_delta.clone(),
        tau_max: a.tau_max,
        tau_step: a.tau_step,
        sd_order: a.sd_order,
        sd_steps: a.sd_steps,
        b_limit: a.b_limit,
        b_grid: a.b_grid,
        grid_steps: a.grid_steps,
        ..ChartSpec::default()
    };
    // Bad flags first, then the directory, both before the chart is computed.
    spec.validate()?;
    crate::io::claim_unforced_dir(&a.out, "stability", "", false)?;
    let chart = Chart::compute(&spec)?;
    write_stability_chart(&chart, &a.out)?;
    println!(
        "stability chart: {} eta*delta values x {} delays in {:.2} s -> {}/{{stability.csv, chart.json, chart.png, chart.svg}}",
        spec.eta_delta.len(),
        spec.grid().len(),
        chart.wall_seconds,
        a.out.display()
    );
    for ag in &chart.agreement {
        println!(
            "  eta*delta = {}: semi-discretization vs D-subdivision, max relative difference {:.2e} (tau/T1 = {}), {} presence mismatches",
            ag.eta_delta, ag.max_relative_difference, ag.at_tau_over_t1, ag.presence_mismatches
        );
    }
    Ok(())
}
