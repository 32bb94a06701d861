//! The wake's vorticity as a field (the paper's Fig. 3 as a picture of the flow rather than of the
//! particles): each particle's Gaussian core summed on a grid, drawn with a diverging colour map.
//!
//! A particle of circulation Gamma (m^2/s) at x_k with the Gaussian kernel of core radius delta
//! ([`crate::wake::Kernel`]: induced velocity factor 1 - exp(-r^2/delta^2)) carries the vorticity
//! omega(x) = Gamma / (pi delta^2) exp(-|x - x_k|^2 / delta^2) (1/s), whose integral over the plane is Gamma.
//! A picture's cells are coarser than the swimmer's core (2.5 mm against a body of 1 m), and the far wake's
//! particles, merged and coarsened, lie further apart than their cores, so that the exact field would show
//! separate dots. For display, each particle's core is widened to the largest of delta,
//! [`DISPLAY_CORE_CELLS`] cells, and the distance to its nearest neighbour ([`display_cores`]); the
//! circulation of every particle, and so the field's integral, is kept.

use super::VizError;
use crate::plot::{FAMILY, ensure_font};
use plotters::prelude::*;
use std::path::Path;

/// The smallest display core, in grid cells: a core narrower than this would alias on the grid.
pub const DISPLAY_CORE_CELLS: f64 = 1.5;

/// Gaussian cores are summed out to this many display core radii (the tail beyond holds e^-16 of the
/// circulation).
const REACH: f64 = 4.0;

/// Vorticity (1/s) on a regular grid of cell centres.
#[derive(Debug, Clone, PartialEq)]
pub struct VorticityGrid {
    /// Centre of the cell (0, 0), bottom left (m).
    pub origin: (f64, f64),
    /// Cell size in x and y (m).
    pub cell: f64,
    /// Cells along x and along y.
    pub nx: usize,
    /// Cells along y.
    pub ny: usize,
    /// Vorticity of cell (i, j) at index j * nx + i (1/s).
    pub omega: Vec<f64>,
}

/// The display core of each particle (m): the largest of the wake's core radius `core`, `min_core` and
/// the distance to the nearest other particle.
pub fn display_cores(x: &[f64], y: &[f64], core: f64, min_core: f64) -> Vec<f64> {
    (0..x.len())
        .map(|k| {
            let nearest = (0..x.len())
                .filter(|&j| j != k)
                .map(|j| (x[j] - x[k]).hypot(y[j] - y[k]))
                .fold(f64::INFINITY, f64::min);
            let nearest = if nearest.is_finite() { nearest } else { 0.0 };
            core.max(min_core).max(nearest)
        })
        .collect()
}

impl VorticityGrid {
    /// The vorticity of the particles (x, y, gamma) (m, m, m^2/s), particle k with a Gaussian core of radius
    /// `cores[k]` (m), on `nx` x `ny` square cells of size `cell` (m) whose bottom-left cell is centred at
    /// `origin`.
    pub fn sample(
        (x, y, gamma): (&[f64], &[f64], &[f64]),
        cores: &[f64],
        origin: (f64, f64),
        cell: f64,
        (nx, ny): (usize, usize),
    ) -> VorticityGrid {
        let mut omega = vec![0.0; nx * ny];
        for (((&xk, &yk), &g), &core) in x.iter().zip(y).zip(gamma).zip(cores) {
            let inv_d2 = 1.0 / (core * core);
            let peak = g * inv_d2 / std::f64::consts::PI;
            let reach = (REACH * core / cell).ceil() as i64;
            let (ci, cj) = (
                ((xk - origin.0) / cell).round() as i64,
                ((yk - origin.1) / cell).round() as i64,
            );
            let (i0, i1) = ((ci - reach).max(0), (ci + reach).min(nx as i64 - 1));
            let (j0, j1) = ((cj - reach).max(0), (cj + reach).min(ny as i64 - 1));
            for j in j0..=j1 {
                let dy = origin.1 + j as f64 * cell - yk;
                for i in i0..=i1 {
                    let dx = origin.0 + i as f64 * cell - xk;
                    omega[j as usize * nx + i as usize] += peak * (-(dx * dx + dy * dy) * inv_d2).exp();
                }
            }
        }
        VorticityGrid {
            origin,
            cell,
            nx,
            ny,
            omega,
        }
    }

    /// The integral of the vorticity over the grid (m^2/s): the circulation it holds.
    pub fn circulation(&self) -> f64 {
        self.omega.iter().sum::<f64>() * self.cell * self.cell
    }
}

/// A diverging colour map: blue (negative, clockwise) through white (0) to red (positive,
/// counter-clockwise), for `v` in [-1, 1] (clamped).
pub fn diverging(v: f64) -> RGBColor {
    let v = v.clamp(-1.0, 1.0);
    let (end, t) = if v >= 0.0 {
        ((178.0, 24.0, 43.0), v)
    } else {
        ((33.0, 102.0, 172.0), -v)
    };
    let mix = |e: f64| (255.0 + (e - 255.0) * t).round() as u8;
    RGBColor(mix(end.0), mix(end.1), mix(end.2))
}

/// What to draw: the body and the wake at one instant, in a window of the plane.
pub struct VorticityPicture<'a> {
    /// Body nodes (m).
    pub body: (&'a [f64], &'a [f64]),
    /// Wake particles: x, y (m), circulation (m^2/s).
    pub wake: (&'a [f64], &'a [f64], &'a [f64]),
    /// The wake's core radius (m).
    pub core: f64,
    /// Window: x range and y range (m); the cells are square, so one of them is widened to fit.
    pub window: ((f64, f64), (f64, f64)),
    /// The title.
    pub title: &'a str,
}

/// Draws `picture` as a PNG at `path` (atomically): the field on one cell per pixel, the colour scale
/// symmetric at the 99.5th percentile of |omega| over the cells that hold vorticity, the body in black.
pub fn write_vorticity_png(picture: &VorticityPicture, path: &Path) -> Result<(), VizError> {
    ensure_font()?;
    let size = (1600u32, 700u32);
    let draw_err = |message: String| VizError::Draw {
        path: path.to_path_buf(),
        message,
    };
    let tmp = path.with_file_name(format!(
        ".{}.tmp-{}.png",
        path.file_stem().and_then(|s| s.to_str()).unwrap_or("vorticity"),
        std::process::id()
    ));
    {
        let root = BitMapBackend::new(&tmp, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| draw_err(e.to_string()))?;
        let build = |caption: &str, (x0, x1): (f64, f64), (y0, y1): (f64, f64)| {
            ChartBuilder::on(&root)
                .margin(20)
                .caption(caption, (FAMILY, 20))
                .x_label_area_size(50)
                .y_label_area_size(70)
                .build_cartesian_2d(x0..x1, y0..y1)
                .map_err(|e| draw_err(e.to_string()))
        };
        // One cell per pixel of the plot area, square: the window is widened along one axis to fit it.
        let ((x0, x1), (y0, y1)) = picture.window;
        let (pw, ph) = build("", (x0, x1), (y0, y1))?.plotting_area().dim_in_pixel();
        let (pw, ph) = (pw.max(1), ph.max(1));
        let cell = ((x1 - x0) / pw as f64).max((y1 - y0) / ph as f64);
        let (xc, yc) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
        let (x0, x1) = (xc - 0.5 * cell * pw as f64, xc + 0.5 * cell * pw as f64);
        let (y0, y1) = (yc - 0.5 * cell * ph as f64, yc + 0.5 * cell * ph as f64);
        // Particles beyond the window's reach add nothing to it and would only slow the neighbour search.
        let margin = 0.1 * (x1 - x0);
        let (wx, wy, wg) = picture.wake;
        let inside: Vec<usize> = (0..wx.len())
            .filter(|&k| wx[k] > x0 - margin && wx[k] < x1 + margin && wy[k] > y0 - margin && wy[k] < y1 + margin)
            .collect();
        let pick = |v: &[f64]| inside.iter().map(|&k| v[k]).collect::<Vec<f64>>();
        let (px, py, pg) = (pick(wx), pick(wy), pick(wg));
        let cores = display_cores(&px, &py, picture.core, DISPLAY_CORE_CELLS * cell);
        let origin = (x0 + 0.5 * cell, y0 + 0.5 * cell);
        let grid = VorticityGrid::sample((&px, &py, &pg), &cores, origin, cell, (pw as usize, ph as usize));
        let mut magnitudes: Vec<f64> = grid.omega.iter().map(|w| w.abs()).filter(|&w| w > 0.0).collect();
        magnitudes.sort_by(f64::total_cmp);
        let scale = magnitudes
            .get(((magnitudes.len() as f64 * 0.995) as usize).min(magnitudes.len().saturating_sub(1)))
            .copied()
            .unwrap_or(1.0)
            .max(1e-300);
        let caption = format!(
            "{}: vorticity, full colour at +-{scale:.3} 1/s (cores widened to the particle spacing)",
            picture.title
        );
        root.fill(&WHITE).map_err(|e| draw_err(e.to_string()))?;
        let mut chart = build(&caption, (x0, x1), (y0, y1))?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("x (m)")
            .y_desc("y (m)")
            .label_style((FAMILY, 16))
            .axis_desc_style((FAMILY, 18))
            .draw()
            .map_err(|e| draw_err(e.to_string()))?;
        let pixels = chart.plotting_area().strip_coord_spec();
        for j in 0..grid.ny {
            for i in 0..grid.nx {
                let w = grid.omega[j * grid.nx + i];
                if w != 0.0 {
                    // Pixel rows count down from the top.
                    let at = (i as i32, (grid.ny - 1 - j) as i32);
                    pixels
                        .draw_pixel(at, &diverging(w / scale))
                        .map_err(|e| draw_err(e.to_string()))?;
                }
            }
        }
        let body: Vec<(f64, f64)> = picture
            .body
            .0
            .iter()
            .copied()
            .zip(picture.body.1.iter().copied())
            .collect();
        chart
            .draw_series(std::iter::once(PathElement::new(body, BLACK.stroke_width(3))))
            .map_err(|e| draw_err(e.to_string()))?;
        root.present().map_err(|e| draw_err(e.to_string()))?;
    }
    std::fs::rename(&tmp, path).map_err(|source| VizError::Io {
        path: path.to_path_buf(),
        source,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One particle on a grid finer than its core: the peak is Gamma / (pi delta^2) and the integral Gamma.
    #[test]
    fn a_resolved_core_has_its_peak_and_its_circulation() {
        let (g, d) = (0.3, 0.01);
        let cell = d / 20.0;
        let n = 201;
        let c = 100.0 * cell;
        let grid = VorticityGrid::sample((&[c], &[c], &[g]), &[d], (0.0, 0.0), cell, (n, n));
        let peak = grid.omega[100 * n + 100];
        let exact = g / (std::f64::consts::PI * d * d);
        assert!((peak - exact).abs() < 1e-12 * exact, "{peak} vs {exact}");
        assert!((grid.circulation() - g).abs() < 1e-6 * g, "{}", grid.circulation());
    }

    /// Particles further apart than their cores get cores as wide as their spacing, never narrower than the
    /// floor; the field keeps the circulation of each sign.
    #[test]
    fn widened_cores_keep_the_circulation_of_each_sign() {
        let (x, y, g) = ([0.3, 0.7], [0.5, 0.5], [0.2, -0.1]);
        let cores = display_cores(&x, &y, 0.0025, 0.015);
        assert!(cores.iter().all(|&c| (c - 0.4).abs() < 1e-12), "{cores:?}");
        assert_eq!(display_cores(&[0.0], &[0.0], 0.0025, 0.015), vec![0.015]);
        let cell = 0.01;
        let grid = VorticityGrid::sample((&x, &y, &g), &[0.015, 0.015], (0.0, 0.0), cell, (101, 101));
        assert!((grid.circulation() - 0.1).abs() < 1e-6, "{}", grid.circulation());
        let positive: f64 = grid.omega.iter().filter(|w| **w > 0.0).sum::<f64>() * cell * cell;
        assert!((positive - 0.2).abs() < 1e-6, "{positive}");
    }

    #[test]
    fn the_colour_map_is_white_at_zero_and_saturates() {
        assert_eq!(diverging(0.0), RGBColor(255, 255, 255));
        assert_eq!(diverging(1.0), diverging(5.0));
        assert_eq!(diverging(-1.0), RGBColor(33, 102, 172));
    }
}
