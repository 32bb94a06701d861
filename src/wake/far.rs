//! Far-wake management: freezing, removing and merging particles far from the body, each optional.
//!
//! Far from the body a particle's influence on the loads decays while its cost does not. [`FarWake::apply`]
//! (called once per step, after shedding and convection) does, in order:
//! 1. **remove** particles farther than `remove_distance` body lengths from the body centre; their count and
//!    circulation are accumulated, so that body + wake + removed circulation stays exactly the Kelvin total;
//! 2. **merge** pairs of particles consecutive in the particle order (the shedding order, so neighbours along
//!    the sheet) that are both farther than `merge_distance` body lengths from every body node, older than the newest `merge_after` particles, of the
//!    same sign and at most `merge_radius` apart into one particle carrying their summed circulation at their
//!    circulation-weighted centroid (so circulation and linear impulse sum Gamma z are conserved). Repeated
//!    every step, merging coarsens an over-resolved sheet (one particle per step at a slow trailing edge puts
//!    them a small fraction of a core radius apart) until neighbours are about `merge_radius` apart;
//! 3. **coarsen**: four same-sign particles within a cell no wider than a spacing that grows with their
//!    distance from the body become two, conserving circulation, linear and angular impulse
//!    ([`super::coarsen`]);
//! 4. **freeze**: flags the particles beyond `freeze_distance`; they still induce velocity, but the convection
//!    should skip them ([`FarWake::frozen`], [`FarWake::active`]).
//!
//! Removal and merging keep the relative order of the remaining particles, and carry per-particle history
//! along (the previous convection velocities of the Adams–Bashforth scheme: a merged particle gets the
//! circulation-weighted mean, the velocity of the centroid). The velocity error each causes at the body is
//! measured in tests/wake.rs (`far_wake_*`), their effect on a whole run in tests/fluid.rs.

use super::Particles;
use super::coarsen::{ClusterScratch, Coarsening, coarsen};
use crate::Case;

/// Settings of [`FarWake`]; a `None` switches that action off.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FarWakeParams {
    /// Freeze particles beyond this distance from the body centre (body lengths).
    pub freeze_distance: Option<f64>,
    /// Remove particles beyond this distance from the body centre (body lengths).
    pub remove_distance: Option<f64>,
    /// Merge particles farther than this from every body node (body lengths) ...
    pub merge_distance: Option<f64>,
    /// ... when they are at most this far apart (m) ...
    pub merge_radius: f64,
    /// ... and older than the newest this-many particles (one is shed per step, so: steps).
    pub merge_after: usize,
    /// Coarsening of four particles into two ([`super::coarsen`]).
    pub coarsen: Option<Coarsening>,
}

impl FarWakeParams {
    /// The settings of a case (`wake.freeze`, `wake.remove`, `wake.merge` and their distances).
    pub fn from_case(case: &Case) -> Self {
        let w = &case.wake;
        FarWakeParams {
            freeze_distance: w.freeze.then_some(w.freeze_distance),
            remove_distance: w.remove.then_some(w.remove_distance),
            merge_distance: w.merge.then_some(w.merge_distance),
            merge_radius: w.merge_radius * w.core_radius,
            merge_after: w.merge_after,
            coarsen: w.coarsen.then_some(Coarsening {
                distance: w.coarsen_distance,
                spacing_ratio: w.coarsen_spacing_ratio,
                min_spacing: w.coarsen_min_spacing * w.core_radius,
                after: w.coarsen_after,
            }),
        }
    }

    /// Whether any action is switched on.
    pub fn is_active(&self) -> bool {
        self.freeze_distance.is_some()
            || self.remove_distance.is_some()
            || self.merge_distance.is_some()
            || self.coarsen.is_some()
    }
}

/// What one [`FarWake::apply`] did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FarWakeReport {
    /// Particles frozen after this call.
    pub frozen: usize,
    /// Particles removed by this call.
    pub removed: usize,
    /// Circulation removed by this call (m^2/s).
    pub removed_circulation: f64,
    /// Merges done by this call (each takes one particle away).
    pub merged: usize,
    /// Fours replaced by twos by this call (each takes two particles away).
    pub coarsened: usize,
    /// Circulation removed since the start (m^2/s).
    pub total_removed_circulation: f64,
    /// Particles removed since the start.
    pub total_removed: usize,
}

/// Far-wake manager; holds the frozen mask and the removed-circulation account between steps.
#[derive(Debug, Clone, Default)]
pub struct FarWake {
    params: FarWakeParams,
    frozen: Vec<bool>,
    active: Vec<usize>,
    total_removed_circulation: f64,
    total_removed: usize,
    clusters: ClusterScratch,
}

impl FarWake {
    /// A manager with the given settings, with room for `capacity` particles in its masks.
    pub fn new(params: FarWakeParams, capacity: usize) -> Self {
        FarWake {
            params,
            frozen: Vec::with_capacity(capacity),
            active: Vec::with_capacity(capacity),
            total_removed_circulation: 0.0,
            total_removed: 0,
            clusters: ClusterScratch::with_capacity(capacity),
        }
    }

    /// The settings in use.
    pub fn params(&self) -> FarWakeParams {
        self.params
    }

    /// Circulation removed since the start (m^2/s).
    pub fn removed_circulation(&self) -> f64 {
        self.total_removed_circulation
    }

    /// Per particle (after the last [`apply`](Self::apply)): whether it is frozen, i.e. not to be convected.
    pub fn frozen(&self) -> &[bool] {
        &self.frozen
    }

    /// Indices (ascending) of the particles to convect after the last [`apply`](Self::apply).
    pub fn active(&self) -> &[usize] {
        &self.active
    }

    /// Removes, merges and flags particles relative to the body whose nodes are at (`body_x`, `body_y`) (m);
    /// see the module docs for the order.
    pub fn apply(&mut self, particles: &mut Particles, body_x: &[f64], body_y: &[f64]) -> FarWakeReport {
        self.apply_with_history(particles, &mut [], body_x, body_y)
    }

    /// [`apply`](Self::apply), keeping per-particle `history` arrays in step: each covers the oldest
    /// particles (a prefix, as long as the shortest array); removed entries go, merged ones are averaged with
    /// the circulation weights, and only particles that both have history (or both have none) are merged. The
    /// arrays are truncated to the new prefix length. Allocates nothing.
    pub fn apply_with_history(
        &mut self,
        particles: &mut Particles,
        history: &mut [&mut Vec<f64>],
        body_x: &[f64],
        body_y: &[f64],
    ) -> FarWakeReport {
        let mut report = FarWakeReport::default();
        let (body_centre, body_length) = centre_and_length(body_x, body_y);
        let n = particles.len();
        // Particles [0, with_history) have history entries; without arrays every particle counts as having.
        let mut with_history = history.iter().map(|h| h.len()).min().unwrap_or(n).min(n);
        let [cx, cy] = body_centre;
        let dist2 = |x: f64, y: f64| (x - cx) * (x - cx) + (y - cy) * (y - cy);

        if let Some(d) = self.params.remove_distance {
            let lim2 = (d * body_length).powi(2);
            let (mut keep, mut kept_with_history) = (0, 0);
            for i in 0..particles.len() {
                let (x, y, g) = (particles.x[i], particles.y[i], particles.gamma[i]);
                if dist2(x, y) > lim2 {
                    report.removed += 1;
                    report.removed_circulation += g;
                    continue;
                }
                particles.x[keep] = x;
                particles.y[keep] = y;
                particles.gamma[keep] = g;
                if i < with_history {
                    for h in history.iter_mut() {
                        h[keep] = h[i];
                    }
                    kept_with_history += 1;
                }
                keep += 1;
            }
            truncate(particles, keep);
            with_history = kept_with_history;
        }

        if let Some(d) = self.params.merge_distance {
            let lim = d * body_length;
            let (lo_x, hi_x) = min_max(body_x);
            let (lo_y, hi_y) = min_max(body_y);
            let away = |x: f64, y: f64| {
                x < lo_x - lim
                    || x > hi_x + lim
                    || y < lo_y - lim
                    || y > hi_y + lim
                    || body_x
                        .iter()
                        .zip(body_y)
                        .all(|(bx, by)| (x - bx).powi(2) + (y - by).powi(2) > lim * lim)
            };
            let r2 = self.params.merge_radius * self.params.merge_radius;
            let n = particles.len();
            let mergeable = n.saturating_sub(self.params.merge_after);
            let (mut i, mut keep, mut kept_with_history) = (0, 0, 0);
            while i < n {
                let (x, y, g) = (particles.x[i], particles.y[i], particles.gamma[i]);
                let mut out = (x, y, g);
                let mut partner = None;
                let same_history = (i + 1 < with_history) || (i >= with_history);
                if i + 1 < mergeable && same_history && away(x, y) {
                    let (x2, y2, g2) = (particles.x[i + 1], particles.y[i + 1], particles.gamma[i + 1]);
                    let same_sign = (g > 0.0 && g2 > 0.0) || (g < 0.0 && g2 < 0.0);
                    if same_sign && (x2 - x).powi(2) + (y2 - y).powi(2) <= r2 && away(x2, y2) {
                        let gs = g + g2;
                        out = ((g * x + g2 * x2) / gs, (g * y + g2 * y2) / gs, gs);
                        partner = Some((g / gs, g2 / gs));
                        report.merged += 1;
                    }
                }
                particles.x[keep] = out.0;
                particles.y[keep] = out.1;
                particles.gamma[keep] = out.2;
                if i < with_history {
                    for h in history.iter_mut() {
                        h[keep] = match partner {
                            Some((w1, w2)) => w1 * h[i] + w2 * h[i + 1],
                            None => h[i],
                        };
                    }
                    kept_with_history += 1;
                }
                keep += 1;
                i += if partner.is_some() { 2 } else { 1 };
            }
            truncate(particles, keep);
            with_history = kept_with_history;
        }
        if let Some(c) = &self.params.coarsen {
            let Particles { x, y, gamma } = particles;
            (report.coarsened, with_history) = coarsen(
                c,
                x,
                y,
                gamma,
                history,
                with_history,
                body_x,
                body_y,
                body_length,
                &mut self.clusters,
            );
        }
        for h in history.iter_mut() {
            h.truncate(with_history);
        }

        report.frozen = self.flag_frozen(particles, body_x, body_y);

        self.total_removed_circulation += report.removed_circulation;
        self.total_removed += report.removed;
        report.total_removed_circulation = self.total_removed_circulation;
        report.total_removed = self.total_removed;
        report
    }
}

impl FarWake {
    /// Recomputes the frozen mask (step 4 of [`apply`](Self::apply)) alone and returns the frozen count,
    /// e.g. after a restart: it depends only on the particles and the body.
    pub fn flag_frozen(&mut self, particles: &Particles, body_x: &[f64], body_y: &[f64]) -> usize {
        let ([cx, cy], body_length) = centre_and_length(body_x, body_y);
        self.frozen.clear();
        self.active.clear();
        let lim2 = self
            .params
            .freeze_distance
            .map_or(f64::INFINITY, |d| (d * body_length).powi(2));
        for i in 0..particles.len() {
            let f = (particles.x[i] - cx).powi(2) + (particles.y[i] - cy).powi(2) > lim2;
            self.frozen.push(f);
            if !f {
                self.active.push(i);
            }
        }
        particles.len() - self.active.len()
    }

    /// Particles removed since the start.
    pub fn removed_count(&self) -> usize {
        self.total_removed
    }

    /// Forgets the masks and the removed-circulation account (a new wake replaces the old one).
    pub fn reset(&mut self) {
        self.frozen.clear();
        self.active.clear();
        self.total_removed_circulation = 0.0;
        self.total_removed = 0;
    }

    /// Sets the removed-particle account, e.g. from a checkpoint.
    pub fn set_removed(&mut self, count: usize, circulation: f64) {
        self.total_removed = count;
        self.total_removed_circulation = circulation;
    }
}

/// Centre (mean of the nodes, m) and length (sum of the chords, m) of the body curve.
fn centre_and_length(x: &[f64], y: &[f64]) -> ([f64; 2], f64) {
    let n = x.len().max(1) as f64;
    let centre = [x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n];
    let length = (1..x.len()).map(|i| (x[i] - x[i - 1]).hypot(y[i] - y[i - 1])).sum();
    (centre, length)
}

/// (smallest, largest) of `v`; (inf, -inf) when empty.
pub(crate) fn min_max(v: &[f64]) -> (f64, f64) {
    v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| {
        (lo.min(x), hi.max(x))
    })
}

fn truncate(p: &mut Particles, n: usize) {
    p.x.truncate(n);
    p.y.truncate(n);
    p.gamma.truncate(n);
}
