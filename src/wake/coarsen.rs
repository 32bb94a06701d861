//! Coarsening of the wake: runs of four same-sign particles, consecutive in shedding order, replaced by two,
//! so that the particles' spacing grows with their distance from the body.
//!
//! Why: a slow trailing edge sheds one particle per step a small fraction of a core radius apart, and the wake
//! of a swimmer that barely moves stays around the body (after 10 s of the default case, 5,144 particles all
//! within 1.5 body lengths of its centre). Where the wake is far from the body, the velocity it induces there
//! depends on it only through a smooth field: the field of a row of vortices a spacing h apart, seen from a
//! distance d, differs from the continuous sheet's by a relative O(exp(-2 pi d / h)), so a spacing that grows in
//! proportion to d, h = ratio d, keeps that error fixed and the particle count grows only with the logarithm
//! of the wake's extent. Close to the body the spacing stays at least `min_spacing`.
//!
//! What a replacement conserves, exactly (to round-off): for the four particles z_k of circulations g_k, all
//! of one sign, with G = sum g_k, centroid c = sum g_k z_k / G and spread J = sum g_k |z_k - c|^2, the two new
//! particles carry G / 2 each at c +- a e, a = sqrt(J / G), with e the principal axis of the spread tensor
//! sum g_k (z_k - c)(z_k - c)^T. So the circulation G, the linear impulse sum g z = G c and the angular impulse
//! sum g |z|^2 = G |c|^2 + J are those of the four, about any origin (a merge of two into one, which keeps the
//! first two, loses g1 g2 / (g1 + g2) |z1 - z2|^2 of the third). The per-particle histories (the
//! Adams–Bashforth velocities) of both new particles are the circulation-weighted means of the four.

/// Settings of the coarsening (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Coarsening {
    /// Particles closer than this to a body node are never replaced (body lengths).
    pub distance: f64,
    /// Target spacing per unit distance from the nearest body node, h = ratio d (dimensionless).
    pub spacing_ratio: f64,
    /// The smallest target spacing, where ratio d is smaller (m).
    pub min_spacing: f64,
    /// The newest this-many particles (one is shed per step, so: steps) are never replaced.
    pub after: usize,
}

/// The two particles that replace a run: positions (m) and the common circulation (m^2/s), ordered along the
/// run (the first nearer the run's first particle).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Replacement {
    /// First new particle (x, y) (m).
    pub first: [f64; 2],
    /// Second new particle (x, y) (m).
    pub second: [f64; 2],
    /// Circulation of each (m^2/s): half the run's.
    pub gamma: f64,
}

/// The two particles that conserve the circulation, linear and angular impulse of the run (x, y, gamma)
/// (all gamma of one sign; see the module docs). A run whose particles coincide gives two coincident ones.
pub fn replace_run(x: &[f64], y: &[f64], gamma: &[f64]) -> Replacement {
    let total: f64 = gamma.iter().sum();
    let cx = gamma.iter().zip(x).map(|(g, x)| g * x).sum::<f64>() / total;
    let cy = gamma.iter().zip(y).map(|(g, y)| g * y).sum::<f64>() / total;
    // The spread tensor per unit circulation (weights g_k / G, positive for a run of one sign).
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for k in 0..x.len() {
        let (w, dx, dy) = (gamma[k] / total, x[k] - cx, y[k] - cy);
        sxx += w * dx * dx;
        sxy += w * dx * dy;
        syy += w * dy * dy;
    }
    // The principal axis of [[sxx, sxy], [sxy, syy]].
    let angle = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    let (mut ex, mut ey) = (angle.cos(), angle.sin());
    // Along the run: the first new particle on the side of the run's first particle.
    if (x[0] - cx) * ex + (y[0] - cy) * ey < 0.0 {
        (ex, ey) = (-ex, -ey);
    }
    let a = (sxx + syy).max(0.0).sqrt();
    Replacement {
        first: [cx + a * ex, cy + a * ey],
        second: [cx - a * ex, cy - a * ey],
        gamma: 0.5 * total,
    }
}

/// One coarsening pass over `particles` (x, y, gamma in shedding order), in place, relative to the body whose
/// nodes are at (`body_x`, `body_y`) (m) and whose length is `body_length` (m): every run of four consecutive
/// particles that qualifies (one sign; all older than the newest `after`; all with history or all without;
/// all farther than `distance` from every node; each separation at most the target spacing at the run's
/// smallest node distance) becomes two ([`replace_run`]), from the oldest on, a particle taking part in one
/// replacement per pass at most. `history` arrays cover the oldest `with_history` particles and are kept in
/// step. Returns (replacements made, the new length of the history prefix). Allocates nothing.
#[allow(clippy::too_many_arguments)]
pub(super) fn coarsen(
    params: &Coarsening,
    x: &mut Vec<f64>,
    y: &mut Vec<f64>,
    gamma: &mut Vec<f64>,
    history: &mut [&mut Vec<f64>],
    with_history: usize,
    body_x: &[f64],
    body_y: &[f64],
    body_length: f64,
) -> (usize, usize) {
    const RUN: usize = 4;
    let n = x.len();
    let eligible = n.saturating_sub(params.after);
    let near = params.distance * body_length;
    let (lo_x, hi_x) = super::far::min_max(body_x);
    let (lo_y, hi_y) = super::far::min_max(body_y);
    // A lower bound of the distance to the nearest node: the distance to the nodes' bounding box.
    let box_distance = |px: f64, py: f64| {
        let dx = (lo_x - px).max(px - hi_x).max(0.0);
        let dy = (lo_y - py).max(py - hi_y).max(0.0);
        dx.hypot(dy)
    };
    let node_distance = |px: f64, py: f64| {
        body_x
            .iter()
            .zip(body_y)
            .map(|(bx, by)| (px - bx) * (px - bx) + (py - by) * (py - by))
            .fold(f64::INFINITY, f64::min)
            .sqrt()
    };
    let spacing = |d: f64| (params.spacing_ratio * d).max(params.min_spacing);
    let qualifies = |x: &[f64], y: &[f64], gamma: &[f64], i: usize| {
        let run = i..i + RUN;
        let positive = gamma[i] > 0.0;
        if !run
            .clone()
            .all(|k| if positive { gamma[k] > 0.0 } else { gamma[k] < 0.0 })
        {
            return false;
        }
        if (i < with_history) != (i + RUN - 1 < with_history) {
            return false;
        }
        let widest = (i..i + RUN - 1)
            .map(|k| (x[k + 1] - x[k]).hypot(y[k + 1] - y[k]))
            .fold(0.0, f64::max);
        // The cheap bound first: far enough from the box is far enough from every node.
        let boxed = run
            .clone()
            .map(|k| box_distance(x[k], y[k]))
            .fold(f64::INFINITY, f64::min);
        if boxed > near && widest <= spacing(boxed) {
            return true;
        }
        let d = run.map(|k| node_distance(x[k], y[k])).fold(f64::INFINITY, f64::min);
        d > near && widest <= spacing(d)
    };

    let (mut i, mut keep, mut kept_with_history, mut replaced) = (0, 0, 0, 0);
    while i < n {
        if i + RUN <= eligible && qualifies(x, y, gamma, i) {
            let r = replace_run(&x[i..i + RUN], &y[i..i + RUN], &gamma[i..i + RUN]);
            let total: f64 = gamma[i..i + RUN].iter().sum();
            if i < with_history {
                for h in history.iter_mut() {
                    let mean = (i..i + RUN).map(|k| gamma[k] / total * h[k]).sum::<f64>();
                    h[keep] = mean;
                    h[keep + 1] = mean;
                }
                kept_with_history += 2;
            }
            for (k, [px, py]) in [(keep, r.first), (keep + 1, r.second)] {
                x[k] = px;
                y[k] = py;
                gamma[k] = r.gamma;
            }
            keep += 2;
            i += RUN;
            replaced += 1;
        } else {
            x[keep] = x[i];
            y[keep] = y[i];
            gamma[keep] = gamma[i];
            if i < with_history {
                for h in history.iter_mut() {
                    h[keep] = h[i];
                }
                kept_with_history += 1;
            }
            keep += 1;
            i += 1;
        }
    }
    x.truncate(keep);
    y.truncate(keep);
    gamma.truncate(keep);
    (replaced, kept_with_history)
}
