//! Coarsening of the wake: four same-sign particles that lie in one grid cell no wider than a target spacing
//! are replaced by two, so that the particles' spacing grows with their distance from the body.
//!
//! Why: a slow trailing edge sheds one particle per step a small fraction of a core radius apart, and the wake
//! of a swimmer that barely moves stays around the body: after 10 s of the default case, 5,144 particles all
//! within 1.5 body lengths of its centre, rolled up into clusters (at 5 s, 93% of the particles had three or
//! more of their sign within a tenth of their distance from the body) while neighbours in shedding order
//! were a median 10 core radii apart, so the clusters are found in space (a grid), not along the sheet. Where
//! the wake is away from the body, the velocity it induces there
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

/// Scratch of [`coarsen`], allocated once with the wake's capacity.
#[derive(Debug, Clone, Default)]
pub(super) struct ClusterScratch {
    keys: Vec<(u64, u32)>,
    removed: Vec<bool>,
}

impl ClusterScratch {
    pub(super) fn with_capacity(capacity: usize) -> Self {
        ClusterScratch {
            keys: Vec::with_capacity(capacity),
            removed: Vec::with_capacity(capacity),
        }
    }
}

/// One coarsening pass over `particles` (x, y, gamma, in wake order: the oldest first), in place, relative to
/// the body whose nodes are at (`body_x`, `body_y`) (m) and whose length is `body_length` (m). The particles
/// older than the newest `after` and farther than `distance` from every node are binned by sign, by whether
/// they have history (`history` arrays cover the oldest `with_history` particles and are kept in step) and
/// by a grid cell whose diagonal is at most their target spacing max(ratio d, min_spacing) at their node
/// distance d (square cells of side min_spacing 2^k / sqrt 2, the largest k that fits, aligned on the
/// origin); every four particles of one bin, in wake order, become two ([`replace_run`]) in the slots of the
/// first two. Returns (replacements made, the new length of the history prefix). Allocates nothing.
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
    scratch: &mut ClusterScratch,
) -> (usize, usize) {
    const OFFSET: f64 = (1u64 << 27) as f64;
    let n = x.len();
    let eligible = n.saturating_sub(params.after);
    let near = params.distance * body_length;
    let (lo_x, hi_x) = super::far::min_max(body_x);
    let (lo_y, hi_y) = super::far::min_max(body_y);
    let node_distance = |px: f64, py: f64| {
        let dx = (lo_x - px).max(px - hi_x).max(0.0);
        let dy = (lo_y - py).max(py - hi_y).max(0.0);
        let boxed = dx.hypot(dy);
        // Far outside the box the box distance is within a few percent of the nodes' (and below it).
        if boxed > body_length {
            return boxed;
        }
        body_x
            .iter()
            .zip(body_y)
            .map(|(bx, by)| (px - bx) * (px - bx) + (py - by) * (py - by))
            .fold(f64::INFINITY, f64::min)
            .sqrt()
    };
    let base = params.min_spacing / std::f64::consts::SQRT_2;
    scratch.keys.clear();
    for i in 0..eligible {
        let d = node_distance(x[i], y[i]);
        if d <= near || gamma[i] == 0.0 {
            continue;
        }
        let h = (params.spacing_ratio * d).max(params.min_spacing);
        let level = (h / params.min_spacing).log2().floor().clamp(0.0, 30.0);
        let cell = base * level.exp2();
        let (cx, cy) = ((x[i] / cell).floor() + OFFSET, (y[i] / cell).floor() + OFFSET);
        if !(0.0..2.0 * OFFSET).contains(&cx) || !(0.0..2.0 * OFFSET).contains(&cy) {
            continue;
        }
        let key = (level as u64) << 58
            | u64::from(gamma[i] > 0.0) << 57
            | u64::from(i < with_history) << 56
            | (cx as u64) << 28
            | cy as u64;
        scratch.keys.push((key, i as u32));
    }
    scratch.keys.sort_unstable();
    scratch.removed.clear();
    scratch.removed.resize(n, false);
    let mut replaced = 0;
    let keys = &scratch.keys;
    let mut start = 0;
    while start < keys.len() {
        let mut end = start + 1;
        while end < keys.len() && keys[end].0 == keys[start].0 {
            end += 1;
        }
        let mut q = start;
        while q + 4 <= end {
            let m = [keys[q].1, keys[q + 1].1, keys[q + 2].1, keys[q + 3].1].map(|k| k as usize);
            let (qx, qy, qg) = (m.map(|k| x[k]), m.map(|k| y[k]), m.map(|k| gamma[k]));
            let r = replace_run(&qx, &qy, &qg);
            let total: f64 = qg.iter().sum();
            if m[0] < with_history {
                for h in history.iter_mut() {
                    let mean = (0..4).map(|j| qg[j] / total * h[m[j]]).sum::<f64>();
                    h[m[0]] = mean;
                    h[m[1]] = mean;
                }
            }
            for (k, [px, py]) in [(m[0], r.first), (m[1], r.second)] {
                x[k] = px;
                y[k] = py;
                gamma[k] = r.gamma;
            }
            scratch.removed[m[2]] = true;
            scratch.removed[m[3]] = true;
            replaced += 1;
            q += 4;
        }
        start = end;
    }
    if replaced == 0 {
        return (0, with_history);
    }
    let (mut keep, mut kept_with_history) = (0, 0);
    for i in 0..n {
        if scratch.removed[i] {
            continue;
        }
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
    }
    x.truncate(keep);
    y.truncate(keep);
    gamma.truncate(keep);
    (replaced, kept_with_history)
}
