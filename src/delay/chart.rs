//! Stability charts of the delayed oscillator y'' + eta*delta*y' + delta*y = b*y(t - tau) in the
//! (tau/T1, b) plane, T1 = 2 pi / sqrt(delta): the paper's Fig. 8.
//!
//! For each eta*delta and each grid delay tau/T1 = 0, step, 2 step, ..., the critical gains b_crit_pos and
//! b_crit_neg (see [`super`] for their precise meaning) are computed by the semi-discretization
//! ([`RankOneFamily::sd_critical`]) and checked against the D-subdivision ([`super::dsubdivision`]); the
//! largest relative difference is part of the output.
//!
//! The results are data: [`Chart::csv`] (`stability.csv`: header `eta_delta,tau_over_t1,b_crit_pos,b_crit_neg`;
//! eta_delta in s^-1, tau_over_t1 dimensionless, b_crit_pos / b_crit_neg in s^-2, an empty field where there
//! is none (the small-b side is unstable, or no loss of stability within |b| <= b_limit); one row per
//! eta*delta and grid delay), [`Chart::json`] (parameters, method and resolution, the same values, the
//! cross-check and the wall time) and [`Chart::grid_csv`] (the growth-rate grid); the finer curves of
//! [`Chart::fine`] are for the picture. Files and pictures are the command line's (`swimfsi stability`).

use super::{Critical, DelayError, RankOneFamily, SdConfig, dsubdivision};
use rayon::prelude::*;
use serde::Serialize;
use std::time::Instant;

/// Errors of chart computation.
#[derive(Debug, thiserror::Error)]
pub enum ChartError {
    /// A user input breaks its rule; `flag` names the command-line flag.
    #[error("{flag} = {value}: {rule}")]
    InvalidInput {
        flag: &'static str,
        value: String,
        rule: &'static str,
    },
    /// The delay-system tools failed.
    #[error(transparent)]
    Delay(#[from] DelayError),
}

/// What to chart. Delays are in units of T1 = 2 pi / sqrt(delta).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ChartSpec {
    /// Stiffness-to-inertia ratio delta (s^-2), > 0; the paper's 45.3.
    pub delta: f64,
    /// Damping values eta*delta (s^-1), each >= 0.
    pub eta_delta: Vec<f64>,
    /// Largest delay tau/T1, > 0.
    pub tau_max: f64,
    /// Grid step of tau/T1 for the CSV, in (0, tau_max].
    pub tau_step: f64,
    /// Semi-discretization order (interpolation degree, 0..=4).
    pub sd_order: usize,
    /// Semi-discretization steps per T1 (largest dt = T1 / sd_steps), >= 4.
    pub sd_steps: usize,
    /// Search range |b| <= b_limit * delta.
    pub b_limit: f64,
    /// Points of the finer delay grid of the picture.
    pub picture_points: usize,
    /// Gains of the optional growth-rate grid over b in [-1.25 delta, 1.25 delta] (0: no grid).
    pub b_grid: usize,
    /// Semi-discretization steps per T1 of the growth-rate grid (dense eigenvalues, so coarser).
    pub grid_steps: usize,
}

impl Default for ChartSpec {
    fn default() -> Self {
        Self {
            delta: 45.3,
            eta_delta: vec![0.0, 0.1, 0.2, 0.3],
            tau_max: 3.0,
            tau_step: 0.05,
            sd_order: 1,
            sd_steps: 200,
            b_limit: 10.0,
            picture_points: 601,
            b_grid: 0,
            grid_steps: 20,
        }
    }
}

impl ChartSpec {
    /// Checks every input against its rule; errors name the command-line flag.
    pub fn validate(&self) -> Result<(), ChartError> {
        let bad = |flag, value: String, rule| Err(ChartError::InvalidInput { flag, value, rule });
        if !(self.delta.is_finite() && self.delta > 0.0) {
            return bad("--delta", self.delta.to_string(), "must be finite and > 0 (s^-2)");
        }
        if self.eta_delta.is_empty() {
            return bad("--eta-delta", String::new(), "needs at least one value");
        }
        for &c in &self.eta_delta {
            if !(c.is_finite() && c >= 0.0) {
                return bad(
                    "--eta-delta",
                    c.to_string(),
                    "each value must be finite and >= 0 (s^-1)",
                );
            }
        }
        if !(self.tau_max.is_finite() && self.tau_max > 0.0) {
            return bad(
                "--tau-max",
                self.tau_max.to_string(),
                "must be finite and > 0 (units of T1)",
            );
        }
        if !(self.tau_step.is_finite() && self.tau_step > 0.0 && self.tau_step <= self.tau_max) {
            return bad(
                "--tau-step",
                self.tau_step.to_string(),
                "must satisfy 0 < tau-step <= tau-max",
            );
        }
        if self.tau_max / self.tau_step > 1e6 {
            return bad(
                "--tau-step",
                self.tau_step.to_string(),
                "gives more than 10^6 grid delays",
            );
        }
        if self.sd_order > super::semidiscretization::MAX_ORDER {
            return bad("--sd-order", self.sd_order.to_string(), "must be 0, 1, 2, 3 or 4");
        }
        if !(4..=100_000).contains(&self.sd_steps) {
            return bad(
                "--sd-steps",
                self.sd_steps.to_string(),
                "must be in 4..=100000 steps per T1",
            );
        }
        if self.tau_max * self.sd_steps as f64 > 1e5 {
            return bad(
                "--tau-max",
                self.tau_max.to_string(),
                "times --sd-steps must stay <= 10^5 steps per delay",
            );
        }
        if !(self.b_limit.is_finite() && self.b_limit > 0.0) {
            return bad(
                "--b-limit",
                self.b_limit.to_string(),
                "must be finite and > 0 (units of delta)",
            );
        }
        if self.b_grid == 1 || self.b_grid > 10_000 {
            return bad(
                "--b-grid",
                self.b_grid.to_string(),
                "must be 0 (no grid) or in 2..=10000",
            );
        }
        if !(4..=1000).contains(&self.grid_steps) {
            return bad(
                "--grid-steps",
                self.grid_steps.to_string(),
                "must be in 4..=1000 steps per T1",
            );
        }
        if self.picture_points < 2 {
            return bad("picture_points", self.picture_points.to_string(), "must be >= 2");
        }
        Ok(())
    }

    /// T1 = 2 pi / sqrt(delta) (s).
    pub fn t1(&self) -> f64 {
        2.0 * std::f64::consts::PI / self.delta.sqrt()
    }

    /// The grid delays tau/T1 = 0, step, ..., up to tau_max (included within rounding).
    pub fn grid(&self) -> Vec<f64> {
        let n = (self.tau_max / self.tau_step * (1.0 + 1e-12)).floor() as usize;
        // Rounded to 12 decimals so that 3 * 0.05 is written 0.15.
        (0..=n)
            .map(|k| ((k as f64 * self.tau_step) * 1e12).round() / 1e12)
            .collect()
    }

    fn sd_config(&self) -> SdConfig {
        SdConfig::new(self.sd_order, self.t1() / self.sd_steps as f64)
    }
}

/// The critical gains along a delay grid for one eta*delta.
#[derive(Debug, Clone, Serialize)]
pub struct Curve {
    /// eta*delta (s^-1).
    pub eta_delta: f64,
    /// Delays tau/T1.
    pub tau_over_t1: Vec<f64>,
    /// Semi-discretization b_crit_pos (s^-2), None where empty.
    pub b_crit_pos: Vec<Option<f64>>,
    /// Semi-discretization b_crit_neg (s^-2), None where empty.
    pub b_crit_neg: Vec<Option<f64>>,
    /// D-subdivision b_crit_pos at the same delays.
    pub check_pos: Vec<Option<f64>>,
    /// D-subdivision b_crit_neg at the same delays.
    pub check_neg: Vec<Option<f64>>,
}

/// Agreement of the semi-discretization with the D-subdivision for one eta*delta.
#[derive(Debug, Clone, Serialize)]
pub struct Agreement {
    /// eta*delta (s^-1).
    pub eta_delta: f64,
    /// Largest |b_sd - b_dsub| / |b_dsub| over both sides and all grid and picture delays.
    pub max_relative_difference: f64,
    /// The delay tau/T1 where it occurs.
    pub at_tau_over_t1: f64,
    /// Values compared.
    pub compared: usize,
    /// Delays where one method finds a critical b and the other none.
    pub presence_mismatches: usize,
}

/// A computed chart.
#[derive(Debug, Clone)]
pub struct Chart {
    /// The inputs.
    pub spec: ChartSpec,
    /// One curve per eta*delta on the CSV grid.
    pub grid: Vec<Curve>,
    /// The same on the picture's finer grid.
    pub fine: Vec<Curve>,
    /// Cross-check per eta*delta.
    pub agreement: Vec<Agreement>,
    /// Growth-rate grids per eta*delta (empty unless `b_grid > 0`).
    pub growth: Vec<GrowthGrid>,
    /// Wall time of [`Chart::compute`] (s).
    pub wall_seconds: f64,
}

/// Spectral radius and growth rate of the semi-discretized oscillator on a (tau/T1, b) grid, the raw
/// material of contour-style charts.
#[derive(Debug, Clone, Serialize)]
pub struct GrowthGrid {
    /// eta*delta (s^-1).
    pub eta_delta: f64,
    /// Delays tau/T1.
    pub tau_over_t1: Vec<f64>,
    /// Gains b (s^-2).
    pub b: Vec<f64>,
    /// Spectral radius of the one-step map, `[tau index][b index]`; < 1 is stable.
    pub spectral_radius: Vec<Vec<f64>>,
    /// ln(rho) / dt (s^-1), same layout.
    pub growth_rate: Vec<Vec<f64>>,
}

/// Computes a [`GrowthGrid`] of the oscillator (delta in s^-2, eta_delta in s^-1) with the dense map.
pub fn growth_grid(
    delta: f64,
    eta_delta: f64,
    tau_over_t1: &[f64],
    b: &[f64],
    cfg: &SdConfig,
) -> Result<GrowthGrid, ChartError> {
    let fam = RankOneFamily::oscillator(delta, eta_delta)?;
    let t1 = 2.0 * std::f64::consts::PI / delta.sqrt();
    let rows: Vec<Vec<(f64, f64)>> = tau_over_t1
        .par_iter()
        .map(|&x| {
            b.iter()
                .map(|&bb| {
                    let map = fam.system(bb, x * t1)?.semi_discretize(cfg)?;
                    let rho = map.spectral_radius();
                    Ok((rho, rho.ln() / map.dt()))
                })
                .collect::<Result<Vec<_>, DelayError>>()
        })
        .collect::<Result<_, DelayError>>()?;
    Ok(GrowthGrid {
        eta_delta,
        tau_over_t1: tau_over_t1.to_vec(),
        b: b.to_vec(),
        spectral_radius: rows.iter().map(|r| r.iter().map(|p| p.0).collect()).collect(),
        growth_rate: rows.iter().map(|r| r.iter().map(|p| p.1).collect()).collect(),
    })
}

fn curve(spec: &ChartSpec, c: f64, taus: &[f64]) -> Result<Curve, ChartError> {
    let fam = RankOneFamily::oscillator(spec.delta, c)?;
    let cfg = spec.sd_config();
    let t1 = spec.t1();
    let limit = spec.b_limit * spec.delta;
    let pairs: Vec<(Critical, Critical)> = taus
        .par_iter()
        .map(|&x| {
            let tau = x * t1;
            let sd = fam.sd_critical(tau, &cfg, limit)?;
            Ok((sd, dsubdivision::critical(spec.delta, c, tau, limit)))
        })
        .collect::<Result<_, DelayError>>()?;
    Ok(Curve {
        eta_delta: c,
        tau_over_t1: taus.to_vec(),
        b_crit_pos: pairs.iter().map(|p| p.0.pos).collect(),
        b_crit_neg: pairs.iter().map(|p| p.0.neg).collect(),
        check_pos: pairs.iter().map(|p| p.1.pos).collect(),
        check_neg: pairs.iter().map(|p| p.1.neg).collect(),
    })
}

fn agreement(curves: &[&Curve]) -> Agreement {
    let mut a = Agreement {
        eta_delta: curves[0].eta_delta,
        max_relative_difference: 0.0,
        at_tau_over_t1: 0.0,
        compared: 0,
        presence_mismatches: 0,
    };
    for cv in curves {
        for i in 0..cv.tau_over_t1.len() {
            for (s, d) in [(cv.b_crit_pos[i], cv.check_pos[i]), (cv.b_crit_neg[i], cv.check_neg[i])] {
                match (s, d) {
                    (Some(s), Some(d)) => {
                        a.compared += 1;
                        let r = (s - d).abs() / d.abs();
                        if r > a.max_relative_difference {
                            a.max_relative_difference = r;
                            a.at_tau_over_t1 = cv.tau_over_t1[i];
                        }
                    }
                    (None, None) => {}
                    _ => a.presence_mismatches += 1,
                }
            }
        }
    }
    a
}

impl Chart {
    /// Validates the spec and computes the grid curves, the picture curves and the cross-check.
    pub fn compute(spec: &ChartSpec) -> Result<Self, ChartError> {
        spec.validate()?;
        let start = Instant::now();
        let grid_taus = spec.grid();
        let np = spec.picture_points;
        let fine_taus: Vec<f64> = (0..np).map(|k| spec.tau_max * k as f64 / (np - 1) as f64).collect();
        let mut grid = Vec::new();
        let mut fine = Vec::new();
        let mut agree = Vec::new();
        for &c in &spec.eta_delta {
            let g = curve(spec, c, &grid_taus)?;
            let f = curve(spec, c, &fine_taus)?;
            agree.push(agreement(&[&g, &f]));
            grid.push(g);
            fine.push(f);
        }
        let mut growth = Vec::new();
        if spec.b_grid >= 2 {
            let n = spec.b_grid;
            let bs: Vec<f64> = (0..n)
                .map(|j| spec.delta * 1.25 * (2.0 * j as f64 / (n - 1) as f64 - 1.0))
                .collect();
            let cfg = SdConfig::new(spec.sd_order, spec.t1() / spec.grid_steps as f64);
            for &c in &spec.eta_delta {
                growth.push(growth_grid(spec.delta, c, &grid_taus, &bs, &cfg)?);
            }
        }
        Ok(Self {
            spec: spec.clone(),
            grid,
            fine,
            agreement: agree,
            growth,
            wall_seconds: start.elapsed().as_secs_f64(),
        })
    }

    /// The CSV text (see the module docs for the columns).
    pub fn csv(&self) -> String {
        let mut s = String::from("eta_delta,tau_over_t1,b_crit_pos,b_crit_neg\n");
        let f = |b: Option<f64>| b.map_or(String::new(), |v| format!("{v}"));
        for cv in &self.grid {
            for i in 0..cv.tau_over_t1.len() {
                s += &format!(
                    "{},{},{},{}\n",
                    cv.eta_delta,
                    cv.tau_over_t1[i],
                    f(cv.b_crit_pos[i]),
                    f(cv.b_crit_neg[i])
                );
            }
        }
        s
    }

    /// The growth-rate grid as CSV: eta_delta (s^-1), tau_over_t1, b (s^-2), spectral_radius, growth_rate
    /// (s^-1); None without a grid.
    pub fn grid_csv(&self) -> Option<String> {
        if self.growth.is_empty() {
            return None;
        }
        let mut s = String::from("eta_delta,tau_over_t1,b,spectral_radius,growth_rate\n");
        for g in &self.growth {
            for (i, x) in g.tau_over_t1.iter().enumerate() {
                for (j, b) in g.b.iter().enumerate() {
                    s += &format!(
                        "{},{},{},{},{}\n",
                        g.eta_delta, x, b, g.spectral_radius[i][j], g.growth_rate[i][j]
                    );
                }
            }
        }
        Some(s)
    }

    /// The JSON summary.
    pub fn json(&self) -> serde_json::Value {
        let spec = &self.spec;
        let cfg = spec.sd_config();
        serde_json::json!({
            "model": "y'' + eta_delta*y' + delta*y = b*y(t - tau)",
            "delta_s2": spec.delta,
            "t1_s": spec.t1(),
            "eta_delta_s1": spec.eta_delta,
            "tau_over_t1": { "max": spec.tau_max, "step": spec.tau_step },
            "b_limit_s2": spec.b_limit * spec.delta,
            "definition": "b_crit_pos (b_crit_neg): the b > 0 (b < 0) closest to 0 at which y = 0 loses stability, \
                i.e. the end of the stable interval of b starting at b = 0 on that side; null when small b of that \
                sign is unstable or no loss occurs within |b| <= b_limit. For eta_delta = 0, stable means no root \
                with Re > 0 (b = 0 itself is neutral).",
            "method": {
                "name": "semi-discretization (Insperger & Stepan 2002), exact exponential of A, Lagrange interpolation of the delayed term",
                "order": spec.sd_order,
                "convergence_order": spec.sd_order + 1,
                "steps_per_t1": spec.sd_steps,
                "dt_max_s": cfg.dt,
            },
            "check": {
                "method": "D-subdivision of lambda^2 + eta_delta*lambda + delta = b*exp(-lambda*tau), roots to machine precision",
                "per_eta_delta": self.agreement,
                "picture_points": spec.picture_points,
            },
            "curves": self.grid.iter().map(|cv| serde_json::json!({
                "eta_delta": cv.eta_delta,
                "tau_over_t1": cv.tau_over_t1,
                "b_crit_pos": cv.b_crit_pos,
                "b_crit_neg": cv.b_crit_neg,
            })).collect::<Vec<_>>(),
            "growth_grid": if self.growth.is_empty() { serde_json::Value::Null } else { serde_json::json!({
                "file": "grid.csv",
                "b_points": spec.b_grid,
                "steps_per_t1": spec.grid_steps,
            }) },
            "wall_seconds": self.wall_seconds,
        })
    }
}
